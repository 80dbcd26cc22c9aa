//! The cut gather's light tree (lightcuts, Walter et al. 2005): the VPLs as leaves of a
//! binary tree whose inner nodes are clusters, each standing in for all its VPLs as one
//! representative VPL. A vertex gathers from a *cut* through the tree: from the roots
//! down, it splits every cluster whose error bound is above `cut_error` × the vertex's
//! estimated irradiance and takes the others whole.
//!
//! Why lightcuts and not matrix row-column sampling: the gather is per vertex and runs
//! where the VPLs change every frame the light moves. A light tree is built in one CPU
//! pass over the VPLs (no sampled rows to render first), each vertex gets its own cut
//! with a bound that holds for *that* vertex (row-column sampling picks one clustering
//! for all receivers, which a vertex next to a VPL cluster suits badly), and a cut made
//! only of leaves is the full gather exactly, so the method degrades to the truth.
//!
//! - **The tree** is built top down: a node's VPLs are split at the median of its
//!   box's longest axis, so it is balanced (depth ⌈log₂ n⌉) and neighbours share
//!   clusters. Clustered visibility gets one tree per visibility cluster (a forest): a
//!   cluster's VPLs share one depth test, so a light-tree node never mixes two of them.
//! - **Laid out in depth-first order with skip links**: a node's left child follows it,
//!   and its `skip` is the first node after its subtree. A cut is then one loop without
//!   a stack: accept a node (add it, go to its skip) or descend (go to the next node).
//!   That is what a GPU, and above all a CPU device running invocations in SIMD lanes,
//!   does well; a per-invocation heap or stack in private memory is what it does worst.
//! - **A node's representative** sits at its VPLs' luminance-weighted centroid, with the
//!   summed intensity and the luminance-weighted *mean* normal, left unnormalised. The
//!   volume wave's lobe, (1 + cos χ)/2, is linear in the normal, so for it the mean
//!   normal is the cluster's lobe exactly; only the positions are approximated.
//! - **The bound** of a node at a receiver bounds each factor of the gather over the
//!   node's box and normal cone: the receiver cosine (Walter et al.'s box bound), the
//!   VPLs' lobe (the cone's axis, widened by its half-angle and by the box's angular
//!   radius from the receiver), and the clamped inverse square (to the box's nearest
//!   point). A box wholly behind the receiver's plane, or whose VPLs all face away,
//!   bounds to 0 and is skipped.
//! - **A tile of receivers shares one cut**: [`CUT_TILE`] consecutive vertices (a GPU
//!   workgroup), in [`CUT_SUBS`] sub-blocks. A node's bound over a block of receivers
//!   is its receiver cosine and lobe over the box of their positions and the cone of
//!   their normals ([`direction_bound`]), over the clamped squared distance between the
//!   two boxes ([`sub_bound`]). Consecutive vertices mostly share a wall, so a tile's
//!   cut is the union of cuts that differ little, and it is chosen once for 128 vertices.
//! - **The threshold** is lightcuts' relative one: a node is accepted when, for every
//!   receiver of the tile, its bound is at most `cut_error` × that receiver's light. A
//!   sub-block's bound under its least receiver's threshold settles it for all of them;
//!   over it, the sub-block's quarters and then its receivers' own bounds decide
//!   ([`TileBlocks`]), since a box of 32 receivers lies nearer the VPLs beside it than
//!   most of them do. The estimate is a coarse cut's ([`CoarseCut`]: about
//!   [`CUT_COARSE`](super::interface::CUT_COARSE) to twice as many clusters, the same
//!   for every vertex). Lightcuts' own order (split the largest bound first, from a
//!   heap) needs a heap per receiver; the threshold instead lets one depth-first walk
//!   decide the tile's cut.
//! - **The host chooses the cuts, the device sums them** ([`tile_cuts`], whenever the
//!   VPLs change): on lavapipe a node the shader walks costs about four VPLs' work, so
//!   walking the tree on the device (per subgroup, or once per tile in shared memory)
//!   made the cut only 1.7–2× faster than the full gather, while the same walk in Rust
//!   takes about 40 ms for 65k vertices and the device's loop over a list is as plain
//!   as the full gather's (docs/performance.md). The tiles' lists are packed one after
//!   another ([`CutListLayout`]); a tile whose cut would be too long, or whose list no
//!   longer fits what the tiles before it left, reads the list of every leaf: the full
//!   gather, exactly. The
//!   walk reads each node's bound data from a [`NodeBound`] taken at build, decides a
//!   bound from its cheapest factors first, tests first the receiver that split the
//!   node it split last ([`select_cut`]), and bounds each level's blocks at once, in
//!   SIMD lanes: the tile's sub-blocks, a sub-block's quarters, a quarter's eight
//!   receivers (`BlockLanes`; the lanes at the receivers alone made the host's part
//!   22–30% faster, at every level another quarter to third).
//!
//! [`gather_cut_tiles`] is the CPU oracle of what the GPU computes (`gather.glsl`),
//! from the same choice of cut.
use super::reference::Falloff;
use super::vpl::Vpl;
use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use rayon::prelude::*;

/// One node, as the shader reads it (std430, 48 bytes). A leaf is its VPL exactly. What
/// only the host's bounds read (the box, the normal cone, the luminance) is in the
/// node's [`NodeBound`]: the shader reads a node per entry of a cut, and a smaller node
/// makes a large tree's cut 14% faster on lavapipe at 162,005 VPLs.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct LightNode {
    /// xyz: the representative's position; w: the first node after this one's subtree
    /// (its skip link) as u32 bits: the next node for a leaf.
    pub position: [f32; 4],
    /// xyz: the luminance-weighted mean normal (|n| ≤ 1); w: the visibility cluster.
    pub normal: [f32; 4],
    /// rgb: the summed radiant intensity at χ = 0; w: the lobe's code (one per wave).
    pub intensity: [f32; 4],
}

impl LightNode {
    /// The first node after this one's subtree.
    pub fn skip(&self) -> usize {
        self.position[3].to_bits() as usize
    }
    fn cluster(&self) -> usize {
        self.normal[3] as usize
    }
    /// The representative as a VPL (the gather's own formula then evaluates it).
    fn representative(&self) -> Vpl {
        Vpl { position: self.position, normal: self.normal, intensity: self.intensity }
    }
}

/// Rec. 709 luminance: what the error bound compares.
pub fn luminance(rgb: Vec3) -> f32 {
    0.2126 * rgb.x + 0.7152 * rgb.y + 0.0722 * rgb.z
}

/// A forest of light trees, one per visibility cluster, in depth-first order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LightTree {
    pub nodes: Vec<LightNode>,
    /// Per node, what the host's bounds read of it.
    pub bounds: Vec<NodeBound>,
    /// Trees in the forest (the first root is node 0, each next one its predecessor's
    /// skip).
    pub roots: usize,
}

impl LightTree {
    /// One tree per range of `vpls` (`clusters`: start and count; one range over all
    /// VPLs for global visibility), named by its range's index. Empty ranges get no
    /// tree; a forest of no VPLs is empty.
    pub fn build(vpls: &[Vpl], clusters: &[(usize, usize)]) -> LightTree {
        let trees: Vec<(usize, usize, usize)> = clusters
            .iter()
            .enumerate()
            .filter(|(_, r)| r.1 > 0)
            .map(|(c, &(start, count))| (c, start, count))
            .collect();
        // A tree of L leaves has 2L − 1 nodes, so every subtree's place is known before
        // it is built, and subtrees build in parallel into their own parts of `nodes`.
        let total = trees.iter().map(|t| 2 * t.2 - 1).sum();
        let (mut nodes, mut bounds) = (vec![LightNode::default(); total], vec![NodeBound::default(); total]);
        // A build entry holds its VPL's index in 32 bits (vpl_of), and the skip links and
        // cut lists hold node indices (up to 2n − 1) in 32 bits, a skip link as a float's
        // bits (below the NaNs' 0x7F80_0001).
        assert!(total < 0x7F80_0000, "{} VPLs: more nodes than 32-bit indices hold", vpls.len());
        let mut order: Vec<u64> = (0..vpls.len() as u64).collect();
        let (mut rest, mut at) = ((&mut nodes[..], &mut bounds[..]), 0);
        for &(cluster, start, count) in &trees {
            let (own, after) = (rest.0.split_at_mut(2 * count - 1), rest.1.split_at_mut(2 * count - 1));
            build_node(vpls, &mut order[start..start + count], cluster, ((own.0, after.0), at));
            (rest, at) = ((own.1, after.1), at + 2 * count - 1);
        }
        LightTree { nodes, bounds, roots: trees.len() }
    }

    fn is_leaf(&self, i: usize) -> bool {
        self.nodes[i].skip() == i + 1
    }
}

/// Subtrees of more VPLs than this build their halves in parallel.
const PARALLEL_BUILD: usize = 4096;

/// The parts of a forest's nodes and their bounds that a subtree fills, and the index of
/// its first node in the forest.
type Part<'a> = ((&'a mut [LightNode], &'a mut [NodeBound]), usize);

/// Writes the subtree of `indices` (reordered) in depth-first order into its part of
/// the forest: the node, its left subtree, its right subtree, the node's skip link past
/// them, and each node's bound.
fn build_node(vpls: &[Vpl], indices: &mut [u64], cluster: usize, ((nodes, bounds), at): Part) {
    (nodes[0], bounds[0]) = summarise(vpls, indices, cluster);
    if indices.len() > 1 {
        let extent = bounds[0].half;
        let axis = if extent.x >= extent.y && extent.x >= extent.z {
            0
        } else if extent.y >= extent.z {
            1
        } else {
            2
        };
        // A median split needs only the partition, not the order: selecting the median
        // is linear, where sorting each level made the build O(n log² n) (340 ms for
        // 162,005 VPLs). Each entry carries its VPL's coordinate along the axis above
        // its index (sort_key), so the selection compares integers it holds instead of
        // reading VPLs scattered through memory; ties break on the index, so the halves
        // are the same sets as a sort's.
        for entry in indices.iter_mut() {
            let i = vpl_of(*entry);
            *entry = (sort_key(vpls[i].position[axis]) << 32) | i as u64;
        }
        let half = indices.len() / 2;
        indices.select_nth_unstable(half);
        let (low, high) = indices.split_at_mut(half);
        let (left_nodes, right_nodes) = nodes[1..].split_at_mut(2 * half - 1);
        let (left_bounds, right_bounds) = bounds[1..].split_at_mut(2 * half - 1);
        let left = ((left_nodes, left_bounds), at + 1);
        let right = ((right_nodes, right_bounds), at + 2 * half);
        if low.len() + high.len() > PARALLEL_BUILD {
            rayon::join(|| build_node(vpls, low, cluster, left), || build_node(vpls, high, cluster, right));
        } else {
            build_node(vpls, low, cluster, left);
            build_node(vpls, high, cluster, right);
        }
    }
    nodes[0].position[3] = f32::from_bits((at + nodes.len()) as u32);
}

/// The VPL a build entry stands for (its low 32 bits).
fn vpl_of(entry: u64) -> usize {
    (entry & u64::from(u32::MAX)) as usize
}

/// A coordinate's bits, ordered as `f32::total_cmp` orders the coordinates.
fn sort_key(x: f32) -> u64 {
    let bits = x.to_bits();
    u64::from(if bits >> 31 == 1 { !bits } else { bits | 1 << 31 })
}

/// The representative of a set of VPLs (a leaf: the VPL itself), and its bound.
fn summarise(vpls: &[Vpl], indices: &[u64], cluster: usize) -> (LightNode, NodeBound) {
    let (mut lower, mut upper) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    let (mut intensity, mut weight) = (Vec3::ZERO, 0.0f32);
    let (mut centroid, mut normal) = (Vec3::ZERO, Vec3::ZERO);
    for &entry in indices {
        let v = &vpls[vpl_of(entry)];
        let p = v.position();
        (lower, upper) = (lower.min(p), upper.max(p));
        let w = luminance(v.radiant_intensity()).max(0.0);
        intensity += v.radiant_intensity();
        weight += w;
        centroid += p * w;
        normal += v.direction() * w;
    }
    let first = &vpls[vpl_of(indices[0])];
    let (position, normal) = if indices.len() == 1 || weight <= 0.0 {
        (first.position(), first.direction())
    } else {
        (centroid / weight, normal / weight)
    };
    // The cone about the mean normal's direction that holds every VPL's normal.
    let cone = match normal.try_normalize() {
        Some(axis) => indices.iter().map(|&e| axis.dot(vpls[vpl_of(e)].direction())).fold(1.0f32, f32::min),
        None => -1.0,
    };
    let node = LightNode {
        position: position.extend(0.0).to_array(),
        normal: normal.extend(cluster as f32).to_array(),
        intensity: intensity.extend(first.intensity[3]).to_array(),
    };
    let bound = NodeBound::new(
        (lower, upper),
        luminance(intensity),
        (normal, cone.clamp(-1.0, 1.0)),
        first.intensity[3],
    );
    (node, bound)
}

/// The shape of the receivers a bound holds for ([`direction_bound`]): a sub-block of a
/// tile ([`SubBlock`]), or one receiver.
#[derive(Clone, Copy, Debug)]
pub struct ReceiverBlock {
    /// The centre and half-size of the box of their positions.
    centre: Vec3,
    half: Vec3,
    /// The box's bounding radius, |half|.
    radius: f32,
    /// Two tangents and the direction of their normals' sum: the frame whose axes a
    /// box's extent is measured along (Walter et al.'s bound).
    axes: [Vec3; 3],
    /// The farthest any of their normals is from that direction (a chord, 0 when they
    /// are one normal): n·d ≤ axis·d + |n − axis| for every unit d.
    chord: f32,
}

/// A chord below this is the rounding of equal normals: one normal.
const SAME_NORMAL: f32 = 1e-5;

impl ReceiverBlock {
    /// The block of `points` (position, unit normal), at least one.
    pub fn new(points: impl Iterator<Item = (Vec3, Vec3)> + Clone) -> ReceiverBlock {
        let (mut lower, mut upper) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        let mut normal_sum = Vec3::ZERO;
        for (x, n) in points.clone() {
            (lower, upper) = (lower.min(x), upper.max(x));
            normal_sum += n;
        }
        let length = normal_sum.length();
        let (axis, chord) = if length > 1e-6 {
            let axis = normal_sum / length;
            let chord = points.map(|(_, n)| (n - axis).length()).fold(0.0f32, f32::max);
            (axis, if chord < SAME_NORMAL { 0.0 } else { chord })
        } else {
            // Normals that cancel out: any direction, every cosine up to 1.
            (Vec3::Z, 2.0)
        };
        let (t, b) = axis.any_orthonormal_pair();
        let half = (upper - lower) * 0.5;
        ReceiverBlock {
            centre: (lower + upper) * 0.5,
            half,
            radius: half.length(),
            axes: [t, b, axis],
            chord,
        }
    }
}

/// What the host's bounds read of a node, taken when the tree is built so that the walk,
/// which bounds each node against many blocks, does not recompute it: the box of its
/// VPLs as centre and half-size, the box's bounding radius, its summed intensity's
/// luminance, the cone about the mean normal's direction that holds its VPLs' normals
/// (axis, and the cosine and sine of its half-angle), and the lobe's coefficients.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NodeBound {
    centre: Vec3,
    half: Vec3,
    radius: f32,
    luminance: f32,
    /// `None` where the lobe can be 1 in every direction: normals that cancel out, or a
    /// cone that holds every direction.
    cone: Option<(Vec3, f32, f32)>,
    /// The lobe a + b cos χ (the volume wave's (1 + cos χ)/2, the surface wave's cos χ).
    lobe: (f32, f32),
}

impl NodeBound {
    /// From the box's corners, the luminance, the mean normal and the cosine of the
    /// cone's half-angle about its direction (−1: any direction), and the lobe's code
    /// (`Vpl::intensity[3]`).
    fn new(
        (lower, upper): (Vec3, Vec3),
        luminance: f32,
        (normal, cos_theta): (Vec3, f32),
        lobe_code: f32,
    ) -> NodeBound {
        let cone = normal
            .try_normalize()
            .filter(|_| cos_theta > -1.0)
            .map(|axis| (axis, cos_theta, (1.0 - cos_theta * cos_theta).max(0.0).sqrt()));
        let w = lobe_code;
        NodeBound {
            centre: (lower + upper) * 0.5,
            half: (upper - lower) * 0.5,
            radius: (upper - lower).length() * 0.5,
            luminance,
            cone,
            lobe: (0.5 * (1.0 - w), 0.5 * (1.0 + w)),
        }
    }

    /// The box's corners.
    pub fn lower(&self) -> Vec3 {
        self.centre - self.half
    }
    pub fn upper(&self) -> Vec3 {
        self.centre + self.half
    }

    /// The cosine of the normal cone's half-angle (−1: any direction).
    pub fn cone_cosine(&self) -> f32 {
        self.cone.map_or(-1.0, |(_, cos_theta, _)| cos_theta)
    }

    /// The clamped squared distance between the node's box and the block's (the gap
    /// along each axis, 0 where they overlap).
    fn gap2(&self, sub: &SubBlock, d_min2: f32) -> f32 {
        let gap = (self.centre - sub.shape.centre).abs() - self.half - sub.shape.half;
        gap.max(Vec3::ZERO).length_squared().max(d_min2)
    }
}

/// The largest receiver cosine of any of a node's VPLs at any receiver of the block.
/// Every offset d from a receiver to a VPL lies in one box, the node's box less the
/// block's (their Minkowski difference), so the bound of one receiver applies with that
/// box: the cosine along the block's axis, z/√(r² + z²), grows with z and falls with r,
/// so over the box it is at most z_max / √(r_min² + z_max²), with z along the axis and r
/// across it (0 when the box is wholly behind the plane); a receiver's own normal adds at
/// most the chord to it.
fn receiver_cosine(node: &NodeBound, block: &ReceiverBlock) -> f32 {
    let (centre, half) = (node.centre - block.centre, node.half + block.half);
    let extent = |axis: Vec3| {
        let (mid, reach) = (axis.dot(centre), axis.abs().dot(half));
        (mid - reach, mid + reach)
    };
    let (z_max, (t0, t1), (b0, b1)) = (extent(block.axes[2]).1, extent(block.axes[0]), extent(block.axes[1]));
    let across = |lo: f32, hi: f32| 0f32.clamp(lo, hi);
    let r2 = across(t0, t1).powi(2) + across(b0, b1).powi(2);
    let facing = if z_max > 0.0 { z_max / (r2 + z_max * z_max).sqrt() } else { 0.0 };
    (facing + block.chord).clamp(0.0, 1.0)
}

/// The most a node's VPLs can give any receiver of the block, in luminance, but for the
/// inverse square: its luminance × the largest receiver cosine (`receiver_cosine`) ×
/// the largest lobe factor, each over every receiver and VPL. [`sub_bound`] divides it
/// by the clamped squared distance between the boxes, which for the nodes beside the
/// receivers that decide most of a cut is by far the tightest factor.
pub fn direction_bound(node: &NodeBound, block: &ReceiverBlock) -> f32 {
    let cosine = receiver_cosine(node, block);
    if cosine <= 0.0 {
        return 0.0;
    }
    node.luminance * cosine * emission_bound(node, block.centre, block.radius)
}

/// The most a node's VPLs can give any receiver of a sub-block: its luminance over the
/// clamped squared distance between the node's box and the sub-block's, × the
/// receiver cosine and the lobe factor ([`direction_bound`]).
pub fn sub_bound(node: &NodeBound, sub: &SubBlock, d_min2: f32) -> f32 {
    let cosine = receiver_cosine(node, &sub.shape);
    if cosine <= 0.0 {
        return 0.0;
    }
    node.luminance / node.gap2(sub, d_min2)
        * cosine
        * emission_bound(node, sub.shape.centre, sub.shape.radius)
}

/// Whether [`sub_bound`] is over the block's threshold, from as few of its factors as
/// decide it, cheapest first: the receiver cosine and the lobe are at most 1, so the
/// inverse square alone, then with the cosine, often settles a node under it. The walk
/// asks this of many blocks per node; the lobe's bound costs the most.
fn over_threshold(node: &NodeBound, sub: &SubBlock, d_min2: f32) -> bool {
    let scale = node.luminance / node.gap2(sub, d_min2);
    if scale <= sub.threshold {
        return false;
    }
    let cosine = receiver_cosine(node, &sub.shape);
    if scale * cosine <= sub.threshold {
        return false;
    }
    scale * cosine * emission_bound(node, sub.shape.centre, sub.shape.radius) > sub.threshold
}

/// The largest lobe factor any of the node's VPLs sends towards any point within
/// `reach` of `x`: the lobe at the smallest angle between a normal in the cone and a
/// direction from the box to such a point. That angle is at least the one between the
/// cone's axis and the box centre's direction to `x`, less the cone's half-angle θ and
/// the angular radius β of a sphere about the box's centre that holds both the box and
/// the points (its radius is the box's bounding radius plus `reach`).
fn emission_bound(node: &NodeBound, x: Vec3, reach: f32) -> f32 {
    let lobe = |cos_chi: f32| (node.lobe.0 + node.lobe.1 * cos_chi).max(0.0);
    let Some((axis, cos_theta, sin_theta)) = node.cone else { return lobe(1.0) };
    let to_x = x - node.centre;
    let (distance, radius) = (to_x.length(), node.radius + reach);
    if distance <= radius {
        return lobe(1.0);
    }
    let sin_beta = radius / distance;
    let cos_beta = (1.0 - sin_beta * sin_beta).max(0.0).sqrt();
    // φ = β + θ; past π, every direction is within reach.
    let (cos_phi, sin_phi) =
        (cos_beta * cos_theta - sin_beta * sin_theta, sin_beta * cos_theta + cos_beta * sin_theta);
    let cos_a = axis.dot(to_x) / distance;
    if sin_phi < 0.0 || cos_a >= cos_phi {
        return lobe(1.0);
    }
    let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
    lobe(cos_a * cos_phi + sin_a * sin_phi)
}

/// Consecutive vertices that share one cut (a GPU workgroup), the sub-blocks whose
/// bounds decide it, and the most words a tile's list takes in the cut-list buffer.
pub const CUT_TILE: usize = super::interface::CUT_TILE as usize;
pub const CUT_SUBS: usize = super::interface::CUT_SUBS as usize;
pub const CUT_LIST: usize = super::interface::CUT_LIST as usize;
const CUT_HEADER: usize = super::interface::CUT_HEADER as usize;

/// The words the tiles' lists have in the cut-list buffer, per tile, where a tile's own
/// list may take more ([`CutListLayout`]): a tile's cut at 162,005 VPLs on cornell
/// takes 1,480 words on average and 3,792 at most, and a fixed stride of the most a list
/// may take (65,536 words) made the buffer 133 MB per frame in flight on cornell-dense
/// at a = 1°, nearly all of it never written.
pub const CUT_SHARE: usize = 8192;

/// Where things are in the cut-list buffer (gather.glsl's `cut_lists`): a header of
/// `stride` words per tile of [`CUT_TILE`] vertices, then the tiles' lists packed in
/// tile order (into `tiles × share` words, or at least one tile's longest list where
/// the share is [`CUT_SHARE`]: `packed_words`), then the list of every leaf. A tile's list
/// takes at most `tile_words`; one that would take more, or that no longer fits in
/// what the tiles before it left of the packed words, reads the list of every leaf.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CutListLayout {
    pub leaves_words: usize,
    /// A tile's header words: the shader's stride from one tile's header to the next.
    pub stride: usize,
    /// The most words one tile's list takes.
    pub tile_words: usize,
    /// The packed lists' words per tile.
    share: usize,
}

impl CutListLayout {
    /// For a forest of at most `vpl_count` leaves in at most `trees` trees: the list of
    /// every leaf holds a count per tree and every leaf; a tile's list at most as much
    /// (a cut never takes more nodes than its forest has leaves) and at most
    /// [`CUT_LIST`] with its header, and the packed lists [`CUT_SHARE`] words a tile.
    /// Below that every tile's list fits whatever the others take, as with a stride.
    pub fn new(vpl_count: usize, trees: usize) -> CutListLayout {
        let leaves_words = trees.max(1) + vpl_count.max(1);
        let tile_words = leaves_words.min(CUT_LIST - CUT_HEADER);
        CutListLayout { leaves_words, stride: CUT_HEADER, tile_words, share: tile_words.min(CUT_SHARE) }
    }

    /// The packed lists' words for `vertices` ([`CutListLayout::packed_words`]).
    fn lists_words(&self, vertices: usize) -> usize {
        self.packed_words(vertices.div_ceil(CUT_TILE))
    }

    /// The packed lists' words for `tiles`: their shares, and where a share is
    /// [`CUT_SHARE`] never fewer than the longest list [`CUT_LIST`] allows, so that a
    /// mesh of a few tiles still holds one such list. The floor is a constant, not the
    /// forest's own longest list, so that the renderer's buffer (laid out for the most
    /// VPLs and trees its settings allow) and the oracle's (for the forest's own) place
    /// every list alike: lists never pass the forest's own VPLs and trees, and where a
    /// share is less than CUT_SHARE it is that many words, so every list fits either way.
    fn packed_words(&self, tiles: usize) -> usize {
        let floor = if self.share == CUT_SHARE { CUT_LIST - CUT_HEADER } else { 0 };
        (tiles * self.share).max(floor)
    }

    /// The buffer's words for `vertices`.
    pub fn words(&self, vertices: usize) -> usize {
        self.header_words(vertices) + self.lists_words(vertices) + self.leaves_words
    }

    /// The tiles' headers' words for `vertices`, at the start of the buffer.
    pub fn header_words(&self, vertices: usize) -> usize {
        vertices.div_ceil(CUT_TILE) * self.stride
    }

    /// Where each tile's list starts within the packed lists, given the words each
    /// takes (`None`: its cut did not fit `tile_words`), in tile order: where the tiles
    /// before it stopped, if the rest of the packed words holds it; else `None`, and the
    /// tile reads the list of every leaf. Every place is the host's and the oracle's alike.
    pub fn places(&self, lists: &[Option<usize>]) -> Vec<Option<usize>> {
        let (mut next, end) = (0, self.packed_words(lists.len()));
        let mut places = Vec::with_capacity(lists.len());
        for &words in lists {
            let fits = words.filter(|&w| next + w <= end);
            places.push(fits.map(|_| next));
            next += fits.unwrap_or(0);
        }
        places
    }
}

/// The coarse cut that estimates each vertex's light takes every node whose subtree has
/// at most this many nodes: a median-split subtree of L leaves has 2L − 1 nodes, so
/// each coarse cluster holds at most `vpl_count / CUT_COARSE` VPLs, and the coarse cut
/// has between about `CUT_COARSE` and twice as many.
pub fn coarse_span(vpl_count: usize) -> u32 {
    let leaves = (vpl_count / super::interface::CUT_COARSE as usize).max(1);
    (2 * leaves - 1) as u32
}

/// One vertex's cut: its irradiance and the work it took.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CutResult {
    pub irradiance: Vec3,
    /// VPL-sized evaluations: the coarse cut's, the representatives it summed, and its
    /// share of the bounds its tile's walk took (each costs about one VPL of the full gather).
    pub evaluations: f32,
    /// Of them, the representatives (and leaves) it summed: every VPL where the tile's
    /// cut overflowed.
    pub representatives: u32,
}

/// A vertex the cut gathers for: where it is, and `visibility[c]`, the factor of
/// visibility cluster c's light (all 1 for global visibility, which multiplies after
/// the gather).
#[derive(Clone, Copy, Debug)]
pub struct Receiver<'a> {
    pub x: Vec3,
    pub n: Vec3,
    pub visibility: &'a [f32],
}

/// A block of a tile's receivers (a sub-block, a quarter of one, or one receiver), as
/// the bound sees it: the shape of its receivers (box and normal cone), the corners of
/// their box, and its threshold, `cut_error` × the least estimated light of its
/// receivers, so a node under it is within the error bound for every one of them.
#[derive(Clone, Copy, Debug)]
pub struct SubBlock {
    pub shape: ReceiverBlock,
    pub lower: Vec3,
    pub upper: Vec3,
    pub threshold: f32,
}

impl SubBlock {
    /// The sub-block of `points` (position, normal, estimated light), `None` for none.
    pub fn new(points: &[(Vec3, Vec3, f32)], cut_error: f32) -> Option<SubBlock> {
        let first = points.first()?;
        let (mut lower, mut upper, mut least) = (first.0, first.0, f32::INFINITY);
        for &(x, _, estimate) in points {
            (lower, upper, least) = (lower.min(x), upper.max(x), least.min(estimate));
        }
        let shape = ReceiverBlock::new(points.iter().map(|&(x, n, _)| (x, n)));
        Some(SubBlock { shape, lower, upper, threshold: cut_error * least })
    }
}

/// The coarse cut that estimates each vertex's light: every node whose subtree has at
/// most [`coarse_span`] nodes, as its representative (the same for every vertex, so
/// taken once per forest), with each one's luminance, as the estimate needs no colour.
pub struct CoarseCut {
    /// Per node: position, normal (unnormalised mean), intensity's luminance, lobe code.
    lights: Vec<CoarseLight>,
}

impl CoarseCut {
    pub fn new(tree: &LightTree) -> CoarseCut {
        let span = coarse_span((tree.nodes.len() + tree.roots) / 2);
        let (mut lights, mut i) = (Vec::new(), 0);
        while i < tree.nodes.len() {
            let node = &tree.nodes[i];
            if node.skip() - i > span as usize {
                i += 1;
                continue;
            }
            let (p, omega) = (Vec3::from_slice(&node.position[..3]), Vec3::from_slice(&node.normal[..3]));
            lights.push((p, omega, tree.bounds[i].luminance, node.intensity[3]));
            i = node.skip();
        }
        CoarseCut { lights }
    }

    /// The nodes it takes.
    pub fn len(&self) -> u32 {
        self.lights.len() as u32
    }

    pub fn is_empty(&self) -> bool {
        self.lights.is_empty()
    }

    /// The luminance of its light at `x` (normal `n`): the gather's formula per node
    /// (gather.glsl's `vpl_irradiance`), on each node's luminance. The walk takes it in
    /// lanes ([`CoarseCut::estimate_lanes`]); this one-vertex form is what they must equal.
    pub fn estimate(&self, x: Vec3, n: Vec3, falloff: Falloff) -> f32 {
        let (d_min2, near_cut2) = (falloff.d_min * falloff.d_min, falloff.cut2());
        let mut sum = 0.0;
        for &(p, omega, lum, w) in &self.lights {
            let d = p - x;
            let (nd, dist2) = (n.dot(d), d.length_squared());
            if nd <= 0.0 || dist2 < near_cut2 {
                continue;
            }
            let inv = dist2.sqrt().recip();
            let emission = ((0.5 - 0.5 * w) - (0.5 + 0.5 * w) * omega.dot(d) * inv).max(0.0);
            sum += lum * (nd * inv * emission / dist2.max(d_min2));
        }
        sum
    }

    /// [`CoarseCut::estimate`] at eight receivers at once, one to a lane, each lane's
    /// sum in the same order of operations (a skipped node adds 0), so each is the same
    /// number: a tile's estimates were a fifth of the host's walk at 6,485 VPLs.
    pub fn estimate_lanes(&self, x: &[Vec3; LANES], n: &[Vec3; LANES], falloff: Falloff) -> [f32; LANES] {
        let (d_min2, near_cut2) = (falloff.d_min * falloff.d_min, falloff.cut2());
        let lanes = |v: &[Vec3; LANES]| [0, 1, 2].map(|c| v.map(|p| p[c]));
        estimate_in_lanes(&self.lights, (&lanes(x), &lanes(n)), (d_min2, near_cut2))
    }
}

/// The coarse cut's lights: position, normal (unnormalised mean), luminance, lobe code.
type CoarseLight = (Vec3, Vec3, f32, f32);

/// [`CoarseCut::estimate_lanes`], compiled once per instruction set, with the receivers'
/// coordinates lane by lane. No closures: they would lose the instruction set.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+fma", "x86_64+avx2+fma"))]
fn estimate_in_lanes(
    lights: &[CoarseLight],
    (x, n): (&[[f32; LANES]; 3], &[[f32; LANES]; 3]),
    (d_min2, near_cut2): (f32, f32),
) -> [f32; LANES] {
    let mut sum = [0f32; LANES];
    for &(p, omega, lum, w) in lights {
        let (a, b) = (0.5 - 0.5 * w, 0.5 + 0.5 * w);
        for l in 0..LANES {
            let d = [p.x - x[0][l], p.y - x[1][l], p.z - x[2][l]];
            let nd = n[0][l] * d[0] + n[1][l] * d[1] + n[2][l] * d[2];
            let dist2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let inv = 1.0 / dist2.sqrt();
            let emission = (a - b * (omega.x * d[0] + omega.y * d[1] + omega.z * d[2]) * inv).max(0.0);
            let light = lum * (nd * inv * emission / dist2.max(d_min2));
            sum[l] += if nd <= 0.0 || dist2 < near_cut2 { 0.0 } else { light };
        }
    }
    sum
}

fn representative_light(node: &LightNode, x: Vec3, n: Vec3, falloff: Falloff) -> Vec3 {
    super::reference::vpl_irradiance(&node.representative(), x, n, falloff)
}

/// A tile's cut: per tree of the forest, the nodes it takes (`None` when it would not
/// fit in its list's words; the tile then gathers every VPL), and the bounds the walk
/// took.
pub struct TileCut {
    pub trees: Option<Vec<Vec<usize>>>,
    pub bounds: u32,
}

impl TileCut {
    /// The words its list takes (per tree a count and the nodes); `None` if it did not fit.
    fn list_words(&self) -> Option<usize> {
        self.trees.as_ref().map(|trees| trees.iter().map(|nodes| 1 + nodes.len()).sum())
    }
}

/// A tile's receivers as the walk bounds them, coarse to fine: its sub-blocks of
/// `CUT_TILE / CUT_SUBS` receivers, each sub-block's quarters, and each receiver alone (a block
/// of one), every level in SIMD lanes (`BlockLanes`): the walk bounds a node against
/// all the sub-blocks at once, then a sub-block's quarters at once, then a quarter's
/// receivers at once.
pub struct TileBlocks {
    /// The sub-blocks, one to a lane.
    subs: BlockLanes,
    /// Per sub-block, its quarters.
    quarters: Vec<BlockLanes>,
    /// Per quarter (in the tile's order), its receivers.
    receivers: Vec<BlockLanes>,
    /// Each receiver alone, for the hint's single bound.
    alone: Vec<SubBlock>,
}

/// Lanes a [`BlockLanes`] holds: a quarter's receivers, a sub-block's quarters or a
/// tile's sub-blocks.
const LANES: usize = 8;
/// A sub-block's receivers, a quarter's, and a sub-block's quarters.
const SUB_SIZE: usize = CUT_TILE / CUT_SUBS;
const QUARTER_SIZE: usize = SUB_SIZE / 4;
const QUARTERS: usize = SUB_SIZE / QUARTER_SIZE;
const _: () = assert!(QUARTER_SIZE == LANES && CUT_SUBS <= LANES && SUB_SIZE.is_multiple_of(4));

impl TileBlocks {
    /// The blocks of `points` (position, normal, estimated light), at most [`CUT_TILE`].
    pub fn new(points: &[(Vec3, Vec3, f32)], cut_error: f32) -> TileBlocks {
        let blocks = |size: usize, of: &[(Vec3, Vec3, f32)]| -> Vec<SubBlock> {
            of.chunks(size).filter_map(|c| SubBlock::new(c, cut_error)).collect()
        };
        let quarters = points.chunks(SUB_SIZE).map(|s| BlockLanes::new(&blocks(QUARTER_SIZE, s))).collect();
        let alone = blocks(1, points);
        TileBlocks {
            subs: BlockLanes::new(&blocks(SUB_SIZE, points)),
            quarters,
            receivers: alone.chunks(QUARTER_SIZE).map(BlockLanes::new).collect(),
            alone,
        }
    }

    /// The first receiver of sub-block `b` that must see `node` split (its index in the
    /// tile), counting the bounds that took as one block at a time would; `None` when
    /// none must. A quarter under its threshold is within the error for every receiver
    /// in it; one over it lets its receivers' own bounds decide.
    fn receiver_over_within(
        &self,
        node: &NodeBound,
        b: usize,
        d_min2: f32,
        bounds: &mut u32,
    ) -> Option<usize> {
        let quarters = &self.quarters[b];
        let over = quarters.bounds_and_over(node, d_min2).1;
        (0..quarters.count as usize).find_map(|q| {
            *bounds += 1;
            if !over[q] {
                return None;
            }
            let quarter = b * QUARTERS + q;
            let (first, decided) = self.receivers[quarter].first_over(node, d_min2);
            *bounds += decided;
            first.map(|r| quarter * QUARTER_SIZE + r)
        })
    }
}

/// Up to [`LANES`] blocks of a tile's receivers, each quantity lane by lane: the box's
/// centre, half-size and bounding radius, the frame of the normals (two tangents and
/// the axis, as [`ReceiverBlock`] has it), the chord and the threshold. A lane past the
/// last block has an infinite threshold, so nothing is ever over it.
#[derive(Clone, Copy)]
struct BlockLanes {
    centre: [[f32; LANES]; 3],
    half: [[f32; LANES]; 3],
    radius: [f32; LANES],
    axes: [[[f32; LANES]; 3]; 3],
    chord: [f32; LANES],
    threshold: [f32; LANES],
    /// The lanes that hold a block.
    count: u32,
}

impl BlockLanes {
    fn new(blocks: &[SubBlock]) -> BlockLanes {
        assert!(blocks.len() <= LANES, "{} blocks for {LANES} lanes", blocks.len());
        let mut lanes = BlockLanes {
            centre: [[0.0; LANES]; 3],
            half: [[0.0; LANES]; 3],
            radius: [0.0; LANES],
            axes: [[[0.0; LANES]; 3]; 3],
            chord: [0.0; LANES],
            threshold: [f32::INFINITY; LANES],
            count: blocks.len() as u32,
        };
        for (l, block) in blocks.iter().enumerate() {
            let shape = &block.shape;
            for c in 0..3 {
                (lanes.centre[c][l], lanes.half[c][l]) = (shape.centre[c], shape.half[c]);
                for a in 0..3 {
                    lanes.axes[a][c][l] = shape.axes[a][c];
                }
            }
            (lanes.radius[l], lanes.chord[l], lanes.threshold[l]) =
                (shape.radius, shape.chord, block.threshold);
        }
        lanes
    }

    /// Per lane, [`sub_bound`] of `node` over that block, and whether
    /// [`over_threshold`] says it is over the block's threshold.
    fn bounds_and_over(&self, node: &NodeBound, d_min2: f32) -> ([f32; LANES], [bool; LANES]) {
        bounds_in_lanes(node, self, d_min2)
    }

    /// The first block whose bound of `node` is over its threshold, and the bounds that
    /// took as the walk counts them (up to that block, or all of them).
    fn first_over(&self, node: &NodeBound, d_min2: f32) -> (Option<usize>, u32) {
        match self.bounds_and_over(node, d_min2).1[..self.count as usize].iter().position(|&o| o) {
            Some(first) => (Some(first), first as u32 + 1),
            None => (None, self.count),
        }
    }
}

/// [`BlockLanes::bounds_and_over`]: the same bound as [`sub_bound`] and the same decision as
/// [`over_threshold`], in the same order of operations, for all eight lanes without a
/// branch, compiled once per instruction set. Eight lanes cost little more than one
/// bound, and the walk's bounds were most of the host's time.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+fma", "x86_64+avx2+fma"))]
fn bounds_in_lanes(node: &NodeBound, b: &BlockLanes, d_min2: f32) -> ([f32; LANES], [bool; LANES]) {
    let (c, h) = (node.centre.to_array(), node.half.to_array());
    let mut d = [[0f32; LANES]; 3];
    let (mut scale, mut bound) = ([0f32; LANES], [0f32; LANES]);
    // No closures here: they would be compiled without the instruction set's features.
    for l in 0..LANES {
        let mut gap2 = 0f32;
        let mut hh = [0f32; 3];
        for k in 0..3 {
            d[k][l] = c[k] - b.centre[k][l];
            // NodeBound::gap2's gap along each axis, and the boxes' summed half-size.
            let gap = (d[k][l].abs() - h[k] - b.half[k][l]).max(0.0);
            gap2 += gap * gap;
            hh[k] = h[k] + b.half[k][l];
        }
        scale[l] = node.luminance / gap2.max(d_min2);
        // receiver_cosine over the boxes' Minkowski difference.
        let (mut mid, mut reach) = ([0f32; 3], [0f32; 3]);
        for a in 0..3 {
            let axis = &b.axes[a];
            mid[a] = axis[0][l] * d[0][l] + axis[1][l] * d[1][l] + axis[2][l] * d[2][l];
            reach[a] = axis[0][l].abs() * hh[0] + axis[1][l].abs() * hh[1] + axis[2][l].abs() * hh[2];
        }
        let z_max = mid[2] + reach[2];
        let t = 0f32.max(mid[0] - reach[0]).min(mid[0] + reach[0]);
        let u = 0f32.max(mid[1] - reach[1]).min(mid[1] + reach[1]);
        let r2 = t * t + u * u;
        let facing = if z_max > 0.0 { z_max / (r2 + z_max * z_max).sqrt() } else { 0.0 };
        bound[l] = scale[l] * (facing + b.chord[l]).clamp(0.0, 1.0);
    }
    let (lobe_a, lobe_b) = node.lobe;
    let mut emission = [(lobe_a + lobe_b).max(0.0); LANES];
    if let Some((axis, cos_theta, sin_theta)) = node.cone {
        // emission_bound, about each block's centre with its radius as the reach.
        for l in 0..LANES {
            let (tx, ty, tz) = (-d[0][l], -d[1][l], -d[2][l]);
            let distance = (tx * tx + ty * ty + tz * tz).sqrt();
            let radius = node.radius + b.radius[l];
            let sin_beta = radius / distance;
            let cos_beta = (1.0 - sin_beta * sin_beta).max(0.0).sqrt();
            let (cos_phi, sin_phi) =
                (cos_beta * cos_theta - sin_beta * sin_theta, sin_beta * cos_theta + cos_beta * sin_theta);
            let cos_a = (axis.x * tx + axis.y * ty + axis.z * tz) / distance;
            let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
            let wide = distance <= radius || sin_phi < 0.0 || cos_a >= cos_phi;
            let cos_chi = if wide { 1.0 } else { cos_a * cos_phi + sin_a * sin_phi };
            emission[l] = (lobe_a + lobe_b * cos_chi).max(0.0);
        }
    }
    let mut over = [false; LANES];
    for l in 0..LANES {
        let threshold = b.threshold[l];
        over[l] = scale[l] > threshold && bound[l] > threshold && bound[l] * emission[l] > threshold;
        bound[l] *= emission[l];
    }
    (bound, over)
}

/// What the walk decides for a node: whether it must be split for the tile, whether it
/// gives any receiver light, the bounds that took, and the receiver that split it.
struct Verdict {
    split: bool,
    lit: bool,
    bounds: u32,
    splitter: Option<usize>,
}

/// Whether node `node` must be split for the tile ([`Verdict`]). A box of 32 receivers
/// lies nearer the VPLs beside it than most of them do, so where a sub-block's bound is
/// over its threshold, its quarters' and then its receivers' own bounds decide. That
/// keeps the cut's growth with the VPL count near each vertex's own cut's: on cornell
/// from 6,485 to 162,005 VPLs a vertex's evaluations grow 1.9 times this way (966 to
/// 1,859, `bench --gather`), 5.1 times with the sub-blocks' bounds alone (1,030 to
/// 5,228, measured before the walk tested its hint first). Bounding the coarse blocks
/// first spares most of the receivers' bounds. The sub-blocks' bounds also say whether
/// the node gives any receiver light at all.
///
/// `hint` is the receiver that split the node the walk split last: the walk goes depth
/// first, so that was this node's parent or a near relative, and the receiver whose
/// bound split it most often splits this one too, in one bound instead of a search
/// through the blocks. A block's threshold is its receivers' least, and its bound
/// nearly always at least a receiver's own (each bounds the same light, the block's
/// over a larger box), so the hint splits what the search would: the cuts on cornell
/// are the same with it. Where a receiver's own bound is the looser, it splits one node
/// more, which never adds error (the oracle takes the same walk).
///
/// The bounds are counted as a search one block at a time would take them (what
/// `bench --gather`'s evaluations report), though each level's lanes are bounded at once.
fn must_split(node: &NodeBound, blocks: &TileBlocks, d_min2: f32, hint: Option<usize>) -> Verdict {
    let mut bounds = 0u32;
    if let Some(r) = hint {
        bounds += 1;
        if over_threshold(node, &blocks.alone[r], d_min2) {
            return Verdict { split: true, lit: true, bounds, splitter: hint };
        }
    }
    let subs = blocks.subs.count as usize;
    let (light, over) = blocks.subs.bounds_and_over(node, d_min2);
    for (b, &over) in over[..subs].iter().enumerate() {
        bounds += 1;
        let splitter = over.then(|| blocks.receiver_over_within(node, b, d_min2, &mut bounds)).flatten();
        if splitter.is_some() {
            return Verdict { split: true, lit: true, bounds, splitter };
        }
    }
    let lit = light[..subs].iter().any(|&l| l > 0.0);
    Verdict { split: false, lit, bounds, splitter: None }
}

/// The cut of a tile, as the host chooses it: depth first with skip links, a leaf taken
/// as itself, an inner node split when some receiver's bound says so (see
/// [`TileBlocks`]), dropped when every bound is 0 (it gives no receiver anything), else
/// taken. The list holds a header per tree and the nodes; the walk stops at the first
/// word past `capacity`. The receiver that split the last node split is tested first
/// for the next one (`must_split`'s hint).
pub fn select_cut(tree: &LightTree, blocks: &TileBlocks, d_min2: f32, capacity: usize) -> TileCut {
    let (mut trees, mut used, mut bounds) = (Vec::new(), 0usize, 0u32);
    let (mut root, mut hint) = (0, None);
    while root < tree.nodes.len() {
        let end = tree.nodes[root].skip();
        used += 1;
        let (mut taken, mut i) = (Vec::new(), root);
        while i < end {
            let node = &tree.nodes[i];
            let (split, lit) = if tree.is_leaf(i) {
                (false, true)
            } else {
                let verdict = must_split(&tree.bounds[i], blocks, d_min2, hint);
                bounds += verdict.bounds;
                hint = verdict.splitter.or(hint);
                (verdict.split, verdict.lit)
            };
            if split {
                i += 1;
                continue;
            }
            if lit {
                if used >= capacity {
                    return TileCut { trees: None, bounds };
                }
                taken.push(i);
                used += 1;
            }
            i = node.skip();
        }
        trees.push(taken);
        root = end;
        if used >= capacity && root < tree.nodes.len() {
            // The next tree's header would not fit.
            return TileCut { trees: None, bounds };
        }
    }
    TileCut { trees: Some(trees), bounds }
}

/// A tile's cut as the host chooses it (at most [`CUT_TILE`] receivers, consecutive):
/// each receiver's coarse estimate, the sub-blocks of `CUT_TILE / CUT_SUBS` receivers,
/// then one walk for the tile ([`select_cut`]).
fn choose_tile_cut(
    tree: &LightTree,
    coarse: &CoarseCut,
    tile: &[(Vec3, Vec3)],
    falloff: Falloff,
    cut_error: f32,
    capacity: usize,
) -> TileCut {
    let points: Vec<(Vec3, Vec3, f32)> =
        tile.chunks(LANES).flat_map(|eight| coarse_estimates(coarse, eight, falloff)).collect();
    let blocks = TileBlocks::new(&points, cut_error);
    select_cut(tree, &blocks, falloff.d_min * falloff.d_min, capacity)
}

/// Each tile's cut as the host chooses them for a buffer laid out as `layout`, with
/// where its list goes among the packed lists ([`CutListLayout::places`]): the cuts in
/// parallel over tiles of [`CUT_TILE`] consecutive `points`, then the places in tile
/// order. A cut whose list has no place is the list of every leaf (`trees: None`).
fn choose_cuts(
    tree: &LightTree,
    coarse: &CoarseCut,
    points: &[(Vec3, Vec3)],
    falloff: Falloff,
    cut_error: f32,
    layout: CutListLayout,
) -> Vec<(TileCut, Option<usize>)> {
    let choose = |tile| choose_tile_cut(tree, coarse, tile, falloff, cut_error, layout.tile_words);
    let mut cuts: Vec<TileCut> = points.par_chunks(CUT_TILE).map(choose).collect();
    let words: Vec<Option<usize>> = cuts.iter().map(TileCut::list_words).collect();
    let places = layout.places(&words);
    for (cut, place) in cuts.iter_mut().zip(&places) {
        if place.is_none() {
            cut.trees = None;
        }
    }
    cuts.into_iter().zip(places).collect()
}

/// Up to [`LANES`] receivers with their coarse estimates, in lanes ([`CoarseCut::estimate_lanes`]).
fn coarse_estimates(
    coarse: &CoarseCut,
    receivers: &[(Vec3, Vec3)],
    falloff: Falloff,
) -> Vec<(Vec3, Vec3, f32)> {
    // Lanes past the receivers repeat the first, and are dropped.
    let lane = |l: usize| *receivers.get(l).unwrap_or(&receivers[0]);
    let (x, n) = (std::array::from_fn(|l| lane(l).0), std::array::from_fn(|l| lane(l).1));
    let estimates = coarse.estimate_lanes(&x, &n, falloff);
    receivers.iter().zip(estimates).map(|(&(x, n), e)| (x, n, e)).collect()
}

/// The cut gather of one tile, as the GPU computes it from the host's cut: each
/// receiver's sum of the tile's cut, tree by tree with its visibility factor.
fn sum_tile(
    tree: &LightTree,
    coarse: &CoarseCut,
    cut: &TileCut,
    tile: &[Receiver],
    falloff: Falloff,
) -> Vec<CutResult> {
    let bounds_each = cut.bounds as f32 / tile.len().max(1) as f32;
    tile.iter()
        .map(|r| {
            let (irradiance, representatives) = sum_cut(tree, cut.trees.as_deref(), r, falloff);
            let evaluations = coarse.len() as f32 + representatives as f32 + bounds_each;
            CutResult { irradiance, evaluations, representatives }
        })
        .collect()
}

/// Every tile's cut, as the shaders read them (gather.glsl's `cut_lists`, laid out as
/// `layout` says), written into `words` (the mapped buffer itself: only the words the
/// shaders read are written): per tile of [`CUT_TILE`] consecutive vertices its header
/// (where its list starts: among the packed lists, or the list of every leaf where its
/// cut did not fit; the coarse cut's nodes; the bounds the walk took), then the lists,
/// per tree a count and its nodes, then the list of every leaf. Chosen on the host, in
/// parallel over tiles, whenever the VPLs change. Returns the most entries (nodes) a
/// tile's list has, which the gather's dispatches must cover, and the tiles that read
/// the list of every leaf.
pub fn tile_cuts(
    tree: &LightTree,
    (positions, normals): (&[Vec3], &[Vec3]),
    falloff: Falloff,
    cut_error: f32,
    (layout, words): (CutListLayout, &mut [u32]),
) -> (u32, usize) {
    let points: Vec<(Vec3, Vec3)> = positions.iter().copied().zip(normals.iter().copied()).collect();
    let coarse = CoarseCut::new(tree);
    let cuts = choose_cuts(tree, &coarse, &points, falloff, cut_error, layout);
    let lists_at = layout.header_words(points.len());
    let leaves_at = lists_at + layout.lists_words(points.len());
    let (headers, rest) = words[..layout.words(points.len())].split_at_mut(lists_at);
    let (lists, leaves) = rest.split_at_mut(leaves_at - lists_at);
    write_list(leaves, &every_leaf(tree));
    let every = ((tree.nodes.len() + tree.roots) / 2) as u32;
    let mut longest = 0;
    for (header, (cut, place)) in headers.chunks_mut(layout.stride).zip(&cuts) {
        let (start, entries) = match (&cut.trees, place) {
            (Some(trees), Some(at)) => {
                write_list(&mut lists[*at..], trees);
                (lists_at + at, trees.iter().map(Vec::len).sum::<usize>() as u32)
            }
            _ => (leaves_at, every),
        };
        let start = u32::try_from(start).expect("the cut-list buffer's words have 32-bit offsets");
        header[..CUT_HEADER].copy_from_slice(&[start, coarse.len(), cut.bounds]);
        longest = longest.max(entries);
    }
    (longest, cuts.iter().filter(|(cut, _)| cut.trees.is_none()).count())
}

/// Every leaf of each tree, in depth-first order.
fn every_leaf(tree: &LightTree) -> Vec<Vec<usize>> {
    let (mut trees, mut root) = (Vec::new(), 0);
    while root < tree.nodes.len() {
        let end = tree.nodes[root].skip();
        trees.push((root..end).filter(|&i| tree.is_leaf(i)).collect());
        root = end;
    }
    trees
}

/// A list as the shader reads it: per tree its count, then its nodes.
fn write_list(out: &mut [u32], trees: &[Vec<usize>]) {
    let mut at = 0;
    for nodes in trees {
        out[at] = nodes.len() as u32;
        for (slot, &i) in out[at + 1..].iter_mut().zip(nodes) {
            *slot = i as u32;
        }
        at += 1 + nodes.len();
    }
}

/// A receiver's sum of its tile's cut (every VPL where it overflowed), tree by tree.
fn sum_cut(tree: &LightTree, trees: Option<&[Vec<usize>]>, r: &Receiver, falloff: Falloff) -> (Vec3, u32) {
    let (mut sum, mut summed, mut root, mut t) = (Vec3::ZERO, 0, 0, 0);
    while root < tree.nodes.len() {
        let end = tree.nodes[root].skip();
        let nodes: Vec<usize> = match trees {
            Some(trees) => trees[t].clone(),
            None => (root..end).filter(|&i| tree.is_leaf(i)).collect(),
        };
        let part: Vec3 = nodes.iter().map(|&i| representative_light(&tree.nodes[i], r.x, r.n, falloff)).sum();
        sum += r.visibility[tree.nodes[root].cluster()] * part;
        summed += nodes.len() as u32;
        (root, t) = (end, t + 1);
    }
    (sum, summed)
}

/// The cut gather at one vertex alone (a tile of one).
pub fn cut_vertex(
    tree: &LightTree,
    x: Vec3,
    n: Vec3,
    falloff: Falloff,
    visibility: &[f32],
    cut_error: f32,
) -> CutResult {
    gather_cut_tiles(&[Receiver { x, n, visibility }], tree, falloff, cut_error)[0]
}

/// The cut gather at every receiver, the CPU oracle of what the GPU computes
/// (`gather.glsl`): in the GPU's tiles of [`CUT_TILE`] consecutive vertices, each
/// tile's cut chosen as the host chooses it for the GPU, with the packed lists of a
/// buffer laid out for this forest's VPLs and trees, then summed at each receiver.
pub fn gather_cut_tiles(
    receivers: &[Receiver],
    tree: &LightTree,
    falloff: Falloff,
    cut_error: f32,
) -> Vec<CutResult> {
    let layout = CutListLayout::new((tree.nodes.len() + tree.roots) / 2, tree.roots);
    let coarse = CoarseCut::new(tree);
    let points: Vec<(Vec3, Vec3)> = receivers.iter().map(|r| (r.x, r.n)).collect();
    let cuts = choose_cuts(tree, &coarse, &points, falloff, cut_error, layout);
    let tiles = receivers.par_chunks(CUT_TILE).zip(cuts.par_iter());
    tiles.flat_map_iter(|(tile, (cut, _))| sum_tile(tree, &coarse, cut, tile, falloff)).collect()
}

/// The cut gather at every vertex, global visibility (all factors 1).
pub fn gather_cut(
    positions: &[Vec3],
    normals: &[Vec3],
    tree: &LightTree,
    falloff: Falloff,
    cut_error: f32,
) -> Vec<CutResult> {
    let ones = vec![1.0; tree.roots.max(1)];
    let receivers: Vec<Receiver> =
        positions.iter().zip(normals).map(|(&x, &n)| Receiver { x, n, visibility: &ones }).collect();
    gather_cut_tiles(&receivers, tree, falloff, cut_error)
}

/// The per-vertex relative RMSE of `cut` against `full`, √(mean |c − f|² / |f|²), over
/// the vertices `full` lights (luminance above 1e-6 of the brightest: a relative error
/// of an unlit vertex means nothing). NaN where it lights none, rather than a 0 that
/// would read as a perfect cut.
pub fn relative_rmse(cut: &[Vec3], full: &[Vec3]) -> f64 {
    let brightest = full.iter().map(|f| luminance(*f)).fold(0.0, f32::max);
    let lit: Vec<f64> = cut
        .iter()
        .zip(full)
        .filter(|(_, f)| luminance(**f) > 1e-6 * brightest)
        .map(|(c, f)| ((*c - *f).length_squared() / f.length_squared()) as f64)
        .collect();
    if lit.is_empty() {
        return f64::NAN;
    }
    (lit.iter().sum::<f64>() / lit.len() as f64).sqrt()
}

#[cfg(test)]
mod tests;
