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
//! - **Receivers are bounded in blocks**: the vertices one GPU invocation gathers (eight
//!   neighbours on a CPU device, one on a GPU) share the costly part of a node's bound,
//!   its receiver cosine and lobe over the box of their positions and the cone of their
//!   normals ([`direction_bound`]); each vertex divides it by its own clamped squared
//!   distance to the node's box ([`bound`]), a clamp and a dot product, and holds it to
//!   its own threshold. On lavapipe a whole bound costs about three VPLs' work, so
//!   sharing it roughly halves the evaluations; the distance, kept per vertex, is the
//!   factor that decides the nodes beside a vertex, so the cut stays as fine as each
//!   vertex's own (bounding the distance over the block too made the cut at 162,005
//!   VPLs three times as deep).
//! - **The threshold** is lightcuts' relative one: a node is accepted when its bound is
//!   at most `cut_error` × the vertex's light. That light is what the cut computes, so
//!   the loop runs in passes: the first with `cut_error` × the roots' bounds (an upper
//!   bound of the light), each next one with `cut_error` × what the last one found,
//!   until a pass finds at least [`SETTLED`] of what it assumed. Lightcuts' own order
//!   (split the largest bound first, from a heap) needs a per-invocation heap, which on
//!   lavapipe cost 30 times a VPL per split; the passes reach the same error (1.8% at
//!   a 2% bound on cornell-dense) for 10× fewer evaluations than the full gather.
//!
//! [`cut_group`] is the CPU oracle of the GPU's cut (`gather.glsl`), step for step, for
//! a group of vertices that walk the tree together as a GPU subgroup does.
use super::reference::Falloff;
use super::vpl::Vpl;
use bytemuck::{Pod, Zeroable};
use glam::Vec3;

/// One node, as the shader reads it (std430, 80 bytes). A leaf is its VPL exactly.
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
    /// xyz: the box's lower corner; w: the summed intensity's luminance.
    pub lower: [f32; 4],
    /// xyz: the box's upper corner; w: the cosine of the normal cone's half-angle about
    /// the mean normal's direction (−1: any direction).
    pub upper: [f32; 4],
}

impl LightNode {
    /// The first node after this one's subtree.
    pub fn skip(&self) -> usize {
        self.position[3].to_bits() as usize
    }
    fn luminance(&self) -> f32 {
        self.lower[3]
    }
    fn cluster(&self) -> usize {
        self.normal[3] as usize
    }
    /// The representative as a VPL (the gather's own formula then evaluates it).
    fn representative(&self) -> Vpl {
        Vpl { position: self.position, normal: self.normal, intensity: self.intensity }
    }
    fn lower(&self) -> Vec3 {
        Vec3::from_slice(&self.lower[..3])
    }
    fn upper(&self) -> Vec3 {
        Vec3::from_slice(&self.upper[..3])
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
    /// Trees in the forest (the first root is node 0, each next one its predecessor's
    /// skip).
    pub roots: usize,
}

impl LightTree {
    /// One tree per range of `vpls` (`clusters`: start and count; one range over all
    /// VPLs for global visibility), named by its range's index. Empty ranges get no
    /// tree; a forest of no VPLs is empty.
    pub fn build(vpls: &[Vpl], clusters: &[(usize, usize)]) -> LightTree {
        let mut nodes = Vec::with_capacity(2 * vpls.len());
        let mut order: Vec<usize> = (0..vpls.len()).collect();
        let mut roots = 0;
        for (cluster, &(start, count)) in clusters.iter().enumerate() {
            if count > 0 {
                build_node(vpls, &mut order[start..start + count], cluster, &mut nodes);
                roots += 1;
            }
        }
        LightTree { nodes, roots }
    }

    fn is_leaf(&self, i: usize) -> bool {
        self.nodes[i].skip() == i + 1
    }
}

/// Appends the subtree of `indices` (reordered) in depth-first order: the node, its
/// left subtree, its right subtree; then sets the node's skip link past them.
fn build_node(vpls: &[Vpl], indices: &mut [usize], cluster: usize, nodes: &mut Vec<LightNode>) {
    let at = nodes.len();
    nodes.push(summarise(vpls, indices, cluster));
    if indices.len() > 1 {
        let extent = nodes[at].upper() - nodes[at].lower();
        let axis = if extent.x >= extent.y && extent.x >= extent.z {
            0
        } else if extent.y >= extent.z {
            1
        } else {
            2
        };
        indices.sort_by(|&a, &b| vpls[a].position[axis].total_cmp(&vpls[b].position[axis]).then(a.cmp(&b)));
        let (low, high) = indices.split_at_mut(indices.len() / 2);
        build_node(vpls, low, cluster, nodes);
        build_node(vpls, high, cluster, nodes);
    }
    nodes[at].position[3] = f32::from_bits(nodes.len() as u32);
}

/// The representative and box of a set of VPLs (a leaf: the VPL itself).
fn summarise(vpls: &[Vpl], indices: &[usize], cluster: usize) -> LightNode {
    let (mut lower, mut upper) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    let (mut intensity, mut weight) = (Vec3::ZERO, 0.0f32);
    let (mut centroid, mut normal) = (Vec3::ZERO, Vec3::ZERO);
    for &i in indices {
        let v = &vpls[i];
        let p = v.position();
        (lower, upper) = (lower.min(p), upper.max(p));
        let w = luminance(v.radiant_intensity()).max(0.0);
        intensity += v.radiant_intensity();
        weight += w;
        centroid += p * w;
        normal += v.direction() * w;
    }
    let first = &vpls[indices[0]];
    let (position, normal) = if indices.len() == 1 || weight <= 0.0 {
        (first.position(), first.direction())
    } else {
        (centroid / weight, normal / weight)
    };
    // The cone about the mean normal's direction that holds every VPL's normal.
    let cone = match normal.try_normalize() {
        Some(axis) => indices.iter().map(|&i| axis.dot(vpls[i].direction())).fold(1.0f32, f32::min),
        None => -1.0,
    };
    LightNode {
        position: position.extend(0.0).to_array(),
        normal: normal.extend(cluster as f32).to_array(),
        intensity: intensity.extend(first.intensity[3]).to_array(),
        lower: lower.extend(luminance(intensity)).to_array(),
        upper: upper.extend(cone.clamp(-1.0, 1.0)).to_array(),
    }
}

/// The receivers that share the direction part of each node's bound
/// ([`direction_bound`]): the vertices one GPU invocation gathers (eight neighbours on a
/// CPU device, one elsewhere). It halves the cut's evaluations on lavapipe, though not
/// its time, which follows the nodes visited (docs/performance.md).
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

    /// One receiver alone.
    pub fn point(x: Vec3, n: Vec3) -> ReceiverBlock {
        ReceiverBlock::new(std::iter::once((x, n)))
    }
}

/// The most a node's VPLs can give any receiver of the block, in luminance, but for the
/// inverse square: its luminance × the largest receiver cosine × the largest lobe
/// factor, each over every receiver and VPL. [`bound`] divides it by each receiver's own
/// clamped squared distance, which is cheap and, for the nodes beside a receiver that
/// decide most of a cut, by far the tightest factor. Every offset d from a receiver to
/// a VPL lies in one box, the node's box less the block's (their Minkowski difference),
/// so the bounds of one receiver apply with that box: the cosine along the block's
/// axis, z/√(r² + z²), grows with z and falls with r, so over the box it is at most
/// z_max / √(r_min² + z_max²), with z along the axis and r across it (0 when the box is
/// wholly behind the plane); a receiver's own normal adds at most the chord to it.
pub fn direction_bound(node: &LightNode, block: &ReceiverBlock) -> f32 {
    let (lower, upper) = (node.lower(), node.upper());
    let (centre, half) = ((lower + upper) * 0.5 - block.centre, (upper - lower) * 0.5 + block.half);
    let extent = |axis: Vec3| {
        let (mid, reach) = (axis.dot(centre), axis.abs().dot(half));
        (mid - reach, mid + reach)
    };
    let (z_max, (t0, t1), (b0, b1)) = (extent(block.axes[2]).1, extent(block.axes[0]), extent(block.axes[1]));
    let across = |lo: f32, hi: f32| 0f32.clamp(lo, hi);
    let r2 = across(t0, t1).powi(2) + across(b0, b1).powi(2);
    let facing = if z_max > 0.0 { z_max / (r2 + z_max * z_max).sqrt() } else { 0.0 };
    let cosine = (facing + block.chord).min(1.0);
    if cosine <= 0.0 {
        return 0.0;
    }
    node.luminance() * cosine * emission_bound(node, block.centre, block.radius)
}

/// The most a node's VPLs can give a receiver at `x` in a block whose
/// [`direction_bound`] is `direction`: that over the clamped squared distance from `x`
/// to the node's box.
pub fn bound(node: &LightNode, direction: f32, x: Vec3, d_min2: f32) -> f32 {
    if direction <= 0.0 {
        return 0.0;
    }
    let nearest = x.clamp(node.lower(), node.upper()) - x;
    direction / nearest.length_squared().max(d_min2)
}

/// The largest lobe factor any of the node's VPLs sends towards any point within
/// `reach` of `x`: the lobe at the smallest angle between a normal in the cone and a
/// direction from the box to such a point. That angle is at least the one between the
/// cone's axis and the box centre's direction to `x`, less the cone's half-angle θ and
/// the angular radius β of a sphere about the box's centre that holds both the box and
/// the points (its radius is the box's bounding radius plus `reach`).
fn emission_bound(node: &LightNode, x: Vec3, reach: f32) -> f32 {
    let lobe =
        |cos_chi: f32| (0.5 * (1.0 - node.intensity[3]) + 0.5 * (1.0 + node.intensity[3]) * cos_chi).max(0.0);
    let (lower, upper) = (node.lower(), node.upper());
    let to_x = x - (lower + upper) * 0.5;
    let (distance, radius) = (to_x.length(), (upper - lower).length() * 0.5 + reach);
    let Some(axis) = Vec3::from_slice(&node.normal[..3]).try_normalize() else { return lobe(1.0) };
    let cos_theta = node.upper[3];
    if distance <= radius || cos_theta <= -1.0 {
        return lobe(1.0);
    }
    let (sin_beta, sin_theta) = (radius / distance, (1.0 - cos_theta * cos_theta).max(0.0).sqrt());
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

/// The most passes a cut makes: the first from an upper bound of the vertex's light,
/// each next one from the light the last one found, until a pass finds at least
/// [`SETTLED`] of what its threshold assumed. Measured on the Cornell box (2% error
/// bound): most vertices settle in two passes, the ones beside the light in four.
pub const CUT_PASSES: usize = super::interface::CUT_PASSES as usize;
/// A pass settles the cut when it finds at least this fraction of the light its
/// threshold assumed (below it, the threshold was too loose for this vertex).
pub const SETTLED: f32 = 0.7;

/// One vertex's cut: its irradiance and the work it took.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CutResult {
    pub irradiance: Vec3,
    /// VPL-sized evaluations, every pass: the representatives it summed, and its share
    /// of its block's bounds (each bound serves the whole block). Each costs about one
    /// VPL of the full gather.
    pub evaluations: f32,
    /// Of them, the representatives (and leaves) it summed.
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

/// The cut gather at one vertex alone.
pub fn cut_vertex(
    tree: &LightTree,
    x: Vec3,
    n: Vec3,
    falloff: Falloff,
    visibility: &[f32],
    cut_error: f32,
) -> CutResult {
    cut_group(tree, &[vec![Receiver { x, n, visibility }]], falloff, cut_error)[0][0]
}

/// A block's state in a pass: the receivers still in it (their cut not yet settled).
struct BlockPass<'a> {
    receivers: &'a [Receiver<'a>],
    shape: ReceiverBlock,
    /// Per receiver: the light its threshold assumes, and whether its cut has settled.
    estimates: Vec<f32>,
    settled: Vec<bool>,
    /// Direction bounds taken for the block, and per receiver the representatives it
    /// summed.
    bounds: u32,
    representatives: Vec<u32>,
    irradiance: Vec<Vec3>,
}

impl BlockPass<'_> {
    fn active(&self) -> bool {
        self.settled.iter().any(|&s| !s)
    }
}

/// The cut gather at a group of blocks that walk the tree together, as a GPU's subgroup
/// of invocations does: each block bounds a node's direction once for its receivers
/// ([`direction_bound`]), each receiver divides that by its own distance, and the group
/// splits the node when any receiver still in the pass finds its bound above its own
/// threshold, and accepts it when none does. Every receiver's cut is then at least as
/// fine as its own bound would make it. Each receiver keeps its own estimate and
/// passes; one whose pass has settled no longer votes.
pub fn cut_group(
    tree: &LightTree,
    group: &[Vec<Receiver>],
    falloff: Falloff,
    cut_error: f32,
) -> Vec<Vec<CutResult>> {
    let d_min2 = falloff.d_min * falloff.d_min;
    let mut blocks: Vec<BlockPass> =
        group.iter().map(|receivers| start_block(tree, receivers, d_min2)).collect();
    // Each pass's threshold comes from the light the last one found (the first from the
    // upper bound); a pass that finds much less than it assumed is redone.
    for _ in 0..CUT_PASSES {
        if !blocks.iter().any(BlockPass::active) {
            break;
        }
        let sums = cut_pass(tree, &mut blocks, falloff, cut_error);
        for (block, sums) in blocks.iter_mut().zip(sums) {
            for (k, sum) in sums.into_iter().enumerate() {
                let Some(sum) = sum else { continue };
                block.irradiance[k] = sum;
                let found = luminance(sum);
                if found >= SETTLED * block.estimates[k] {
                    block.settled[k] = true;
                } else {
                    block.estimates[k] = found;
                }
            }
        }
    }
    blocks.iter().map(block_results).collect()
}

/// A block before its first pass: each receiver's estimate is an upper bound of its
/// light, its bounds of the roots.
fn start_block<'a>(tree: &LightTree, receivers: &'a [Receiver<'a>], d_min2: f32) -> BlockPass<'a> {
    let shape = ReceiverBlock::new(receivers.iter().map(|r| (r.x, r.n)));
    let mut estimates = vec![0.0f32; receivers.len()];
    let (mut root, mut bounds) = (0, 0);
    while root < tree.nodes.len() {
        let node = &tree.nodes[root];
        let direction = direction_bound(node, &shape);
        bounds += 1;
        for (estimate, r) in estimates.iter_mut().zip(receivers) {
            *estimate += r.visibility[node.cluster()] * bound(node, direction, r.x, d_min2);
        }
        root = node.skip();
    }
    let n = receivers.len();
    BlockPass {
        receivers,
        shape,
        estimates,
        settled: vec![false; n],
        bounds,
        representatives: vec![0; n],
        irradiance: vec![Vec3::ZERO; n],
    }
}

/// Each receiver's light and its evaluations: its representatives, and its share of the
/// block's direction bounds (as the shader counts them; the distances are not counted).
fn block_results(block: &BlockPass) -> Vec<CutResult> {
    let share = block.bounds as f32 / block.receivers.len() as f32;
    let results = block.irradiance.iter().zip(&block.representatives);
    results
        .map(|(&irradiance, &r)| CutResult { irradiance, evaluations: r as f32 + share, representatives: r })
        .collect()
}

/// One depth-first pass of the group: a node is split when any receiver still in the
/// pass finds its bound (× its visibility factor) above its threshold, else accepted by
/// all (its representative's light added where the bound is not 0, its subtree
/// skipped); leaves are their VPL, exactly. A receiver whose cut has settled neither
/// votes nor sums.
fn cut_pass(
    tree: &LightTree,
    blocks: &mut [BlockPass],
    falloff: Falloff,
    cut_error: f32,
) -> Vec<Vec<Option<Vec3>>> {
    let d_min2 = falloff.d_min * falloff.d_min;
    let mut sums: Vec<Vec<Option<Vec3>>> =
        blocks.iter().map(|b| b.settled.iter().map(|&s| (!s).then_some(Vec3::ZERO)).collect()).collect();
    let mut keys: Vec<Vec<f32>> = blocks.iter().map(|b| vec![0.0; b.receivers.len()]).collect();
    let mut i = 0;
    while i < tree.nodes.len() {
        let node = &tree.nodes[i];
        let leaf = tree.is_leaf(i);
        let mut split = false;
        for (block, keys) in blocks.iter_mut().zip(&mut keys) {
            let bounding = !leaf && block.active();
            let direction = if bounding { direction_bound(node, &block.shape) } else { 0.0 };
            block.bounds += bounding as u32;
            for (k, key) in keys.iter_mut().enumerate() {
                let r = &block.receivers[k];
                let voting = bounding && !block.settled[k];
                *key = if voting {
                    r.visibility[node.cluster()] * bound(node, direction, r.x, d_min2)
                } else {
                    0.0
                };
                split |= voting && *key > cut_error * block.estimates[k];
            }
        }
        if split {
            i += 1;
            continue;
        }
        for ((block, sums), keys) in blocks.iter_mut().zip(&mut sums).zip(&keys) {
            for (k, sum) in sums.iter_mut().enumerate() {
                let Some(sum) = sum.as_mut() else { continue };
                if !(leaf || keys[k] > 0.0) {
                    continue;
                }
                let r = &block.receivers[k];
                let light = super::reference::vpl_irradiance(&node.representative(), r.x, r.n, falloff);
                *sum += r.visibility[node.cluster()] * light;
                block.representatives[k] += 1;
            }
        }
        i = node.skip();
    }
    sums
}

/// The cut gather at every vertex, each walking the tree alone (global visibility).
pub fn gather_cut(
    positions: &[Vec3],
    normals: &[Vec3],
    tree: &LightTree,
    falloff: Falloff,
    cut_error: f32,
) -> Vec<CutResult> {
    use rayon::prelude::*;
    let ones = vec![1.0; tree.roots.max(1)];
    positions
        .par_iter()
        .zip(normals.par_iter())
        .map(|(&x, &n)| cut_vertex(tree, x, n, falloff, &ones, cut_error))
        .collect()
}

/// The cut gather at every vertex in the groups the GPU walked the tree in
/// (`groups[v]`: vertex v's group, as the shader reports it; `block`: the vertices an
/// invocation takes, consecutive), global visibility.
pub fn gather_cut_grouped(
    positions: &[Vec3],
    normals: &[Vec3],
    groups: &[u32],
    block: usize,
    tree: &LightTree,
    falloff: Falloff,
    cut_error: f32,
) -> Vec<CutResult> {
    let ones = vec![1.0; tree.roots.max(1)];
    let receivers: Vec<Receiver> =
        positions.iter().zip(normals).map(|(&x, &n)| Receiver { x, n, visibility: &ones }).collect();
    gather_in_groups(&receivers, groups, block, tree, falloff, cut_error)
}

/// [`cut_group`] over the vertices sharing each group id, in blocks of the vertices
/// v / `block` names (an invocation's: the shader's vertices `block`·i .. `block`·(i + 1)),
/// in parallel over groups.
pub fn gather_in_groups(
    receivers: &[Receiver],
    groups: &[u32],
    block: usize,
    tree: &LightTree,
    falloff: Falloff,
    cut_error: f32,
) -> Vec<CutResult> {
    use rayon::prelude::*;
    use std::collections::BTreeMap;
    let mut members: BTreeMap<u32, BTreeMap<usize, Vec<usize>>> = Default::default();
    for (v, &g) in groups.iter().enumerate() {
        members.entry(g).or_default().entry(v / block.max(1)).or_default().push(v);
    }
    let members: Vec<Vec<Vec<usize>>> = members.into_values().map(|b| b.into_values().collect()).collect();
    // Per group: its blocks' vertices, and their cuts.
    type GroupCut = (Vec<Vec<usize>>, Vec<Vec<CutResult>>);
    let cuts: Vec<GroupCut> = members
        .into_par_iter()
        .map(|blocks| {
            let group: Vec<Vec<Receiver>> =
                blocks.iter().map(|b| b.iter().map(|&v| receivers[v]).collect()).collect();
            let cut = cut_group(tree, &group, falloff, cut_error);
            (blocks, cut)
        })
        .collect();
    let mut results =
        vec![CutResult { irradiance: Vec3::ZERO, evaluations: 0.0, representatives: 0 }; receivers.len()];
    for (blocks, cut) in cuts {
        for (v, c) in blocks.into_iter().flatten().zip(cut.into_iter().flatten()) {
            results[v] = c;
        }
    }
    results
}

/// The per-vertex relative RMSE of `cut` against `full`, √(mean |c − f|² / |f|²), over
/// the vertices `full` lights (luminance above 1e-6 of the brightest: a relative error
/// of an unlit vertex means nothing).
pub fn relative_rmse(cut: &[Vec3], full: &[Vec3]) -> f64 {
    let brightest = full.iter().map(|f| luminance(*f)).fold(0.0, f32::max);
    let lit: Vec<f64> = cut
        .iter()
        .zip(full)
        .filter(|(_, f)| luminance(**f) > 1e-6 * brightest)
        .map(|(c, f)| ((*c - *f).length_squared() / f.length_squared()) as f64)
        .collect();
    (lit.iter().sum::<f64>() / lit.len().max(1) as f64).sqrt()
}

#[cfg(test)]
mod tests;
