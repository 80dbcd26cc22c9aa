//! A bounding-volume hierarchy over a mesh's triangles, for what casts rays by the
//! million: the exact-visibility reference, the surface wave's trace and the path
//! tracer, where the brute-force [`super::raycast`] (the oracle it is tested against)
//! would test every triangle for every ray.
//!
//! Built top-down with the surface area heuristic (SAH) evaluated over a fixed number of
//! centroid bins per axis, which is close to a full sweep in quality at a fraction of the
//! cost. Nodes are stored depth-first in one array (a node's left child follows it; the
//! right child's index is stored), and traversal is an explicit stack that visits the
//! nearer child first and, for shadow rays, stops at the first hit.
use super::raycast::EDGE_TOLERANCE;
use super::Mesh;
use glam::{Vec3, Vec3A};

/// Centroid bins per axis for the SAH.
const BINS: usize = 16;
/// A node with this many triangles or fewer may become a leaf.
const MAX_LEAF: usize = 4;
/// Traversal cost relative to one triangle test, in the SAH.
const TRAVERSAL_COST: f32 = 1.0;
/// Deeper than this the build stops splitting. With SAH on real meshes the depth stays
/// far below; the limit only guards against pathological input (many coincident
/// triangles) and sizes the traversal stack.
const MAX_DEPTH: usize = 60;
/// Below this |det| the ray is parallel to the triangle (as in `raycast::ray_triangle`).
const PARALLEL_DET: f32 = 1e-12;

/// An axis-aligned box; empty when min > max. SIMD vectors (`Vec3A`) throughout the
/// hot path: the slab test is then a handful of vector instructions.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Bounds {
    min: Vec3A,
    max: Vec3A,
}

impl Bounds {
    const EMPTY: Bounds = Bounds { min: Vec3A::splat(f32::INFINITY), max: Vec3A::splat(f32::NEG_INFINITY) };

    fn grow(self, p: Vec3A) -> Bounds {
        Bounds { min: self.min.min(p), max: self.max.max(p) }
    }
    fn union(self, o: Bounds) -> Bounds {
        Bounds { min: self.min.min(o.min), max: self.max.max(o.max) }
    }
    /// Half the surface area (the SAH only compares ratios); 0 when empty.
    fn half_area(&self) -> f32 {
        let d = (self.max - self.min).max(Vec3A::ZERO);
        d.x * d.y + d.y * d.z + d.z * d.x
    }
    /// The ray's parametric entry into the box if it enters within [t_min, t_max].
    /// `inv_dir` must be finite (see [`safe_inverse`]).
    #[inline]
    fn entry(&self, origin: Vec3A, inv_dir: Vec3A, t_min: f32, t_max: f32) -> Option<f32> {
        let t0 = (self.min - origin) * inv_dir;
        let t1 = (self.max - origin) * inv_dir;
        let near = t0.min(t1).max_element().max(t_min);
        let far = t0.max(t1).min_element().min(t_max);
        (near <= far).then_some(near)
    }
}

/// One node: its box, and either a leaf's triangle range or an interior node's children
/// (left = this index + 1, right = `first`).
#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Bounds,
    /// Leaf: first triangle in `Bvh::triangles`. Interior: index of the right child.
    first: u32,
    /// Triangles in the leaf; 0 for an interior node.
    count: u32,
}

/// A triangle prepared for Möller–Trumbore: one corner and the two edges from it.
#[derive(Clone, Copy, Debug)]
struct Triangle {
    a: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
}

impl Triangle {
    fn new([a, b, c]: [Vec3; 3]) -> Self {
        let (a, b, c) = (Vec3A::from(a), Vec3A::from(b), Vec3A::from(c));
        Triangle { a, e1: b - a, e2: c - a }
    }

    /// The hit distance in (t_min, t_max), two-sided.
    #[inline]
    fn intersect(&self, origin: Vec3A, dir: Vec3A, t_min: f32, t_max: f32) -> Option<f32> {
        let p = dir.cross(self.e2);
        let det = self.e1.dot(p);
        if det.abs() < PARALLEL_DET {
            return None;
        }
        let inv = 1.0 / det;
        let s = origin - self.a;
        // Closed at the edges with the brute-force caster's tolerance, so that rays
        // through an edge two triangles share do not slip between them.
        let u = s.dot(p) * inv;
        if !(-EDGE_TOLERANCE..=1.0 + EDGE_TOLERANCE).contains(&u) {
            return None;
        }
        let q = s.cross(self.e1);
        let v = dir.dot(q) * inv;
        if v < -EDGE_TOLERANCE || u + v > 1.0 + EDGE_TOLERANCE {
            return None;
        }
        let t = self.e2.dot(q) * inv;
        (t > t_min && t < t_max).then_some(t)
    }
}

/// The nearest hit: distance and the mesh's triangle index.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub triangle: usize,
}

/// The hierarchy over one mesh's triangles (a snapshot: rebuild when the mesh moves).
pub struct Bvh {
    nodes: Vec<Node>,
    /// Triangles in leaf order.
    triangles: Vec<Triangle>,
    /// The mesh's index of each triangle in `triangles`.
    original: Vec<u32>,
}

/// What the build sorts: a triangle's box, centroid and mesh index.
#[derive(Clone, Copy)]
struct Primitive {
    bounds: Bounds,
    centroid: Vec3A,
    index: u32,
}

/// The best split the SAH found for a range.
struct Split {
    axis: usize,
    /// Primitives whose centroid bin is below this go left.
    bin: usize,
    cost: f32,
}

impl Bvh {
    /// Builds the hierarchy over every triangle of `mesh` (its `positions` as they are).
    pub fn new(mesh: &Mesh) -> Bvh {
        let corners = |t: usize| mesh.triangle(t).map(|i| mesh.positions[i as usize]);
        let mut prims: Vec<Primitive> = (0..mesh.triangle_count())
            .map(|t| {
                let c = corners(t).map(Vec3A::from);
                let bounds = c.iter().fold(Bounds::EMPTY, |b, &p| b.grow(p));
                Primitive { bounds, centroid: (c[0] + c[1] + c[2]) / 3.0, index: t as u32 }
            })
            .collect();
        let mut nodes = Vec::with_capacity(2 * prims.len().max(1));
        if !prims.is_empty() {
            build(&mut nodes, &mut prims, 0, 0);
        }
        let triangles = prims.iter().map(|p| Triangle::new(corners(p.index as usize))).collect();
        let original = prims.iter().map(|p| p.index).collect();
        Bvh { nodes, triangles, original }
    }

    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The deepest leaf's depth (the root is 0); 0 for an empty hierarchy.
    pub fn depth(&self) -> usize {
        fn walk(nodes: &[Node], i: usize) -> usize {
            let n = nodes[i];
            if n.count > 0 {
                return 0;
            }
            1 + walk(nodes, i + 1).max(walk(nodes, n.first as usize))
        }
        if self.nodes.is_empty() {
            0
        } else {
            walk(&self.nodes, 0)
        }
    }

    /// Whether any triangle is hit at a distance in (t_min, t_max) along `origin + t·dir`
    /// (`dir` need not be unit; t is in its units). Stops at the first hit found.
    pub fn any_hit(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> bool {
        let (origin, dir) = (Vec3A::from(origin), Vec3A::from(dir));
        let mut found = false;
        self.traverse(origin, dir, t_min, t_max, |tri, _| {
            found = tri.intersect(origin, dir, t_min, t_max).is_some();
            found.then_some(t_min)
        });
        found
    }

    /// The nearest triangle hit at a distance in (t_min, t_max), if any.
    pub fn closest_hit(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> Option<Hit> {
        let (origin, dir) = (Vec3A::from(origin), Vec3A::from(dir));
        let mut best: Option<Hit> = None;
        let original = &self.original;
        self.traverse(origin, dir, t_min, t_max, |tri, slot| {
            let limit = best.map_or(t_max, |h| h.t);
            let t = tri.intersect(origin, dir, t_min, limit)?;
            best = Some(Hit { t, triangle: original[slot] as usize });
            Some(t)
        });
        best
    }

    /// Whether the open segment `from`→`to` is blocked, ignoring `epsilon` at both ends:
    /// the BVH counterpart of `raycast::occluded`, with the same answer.
    pub fn segment_occluded(&self, from: Vec3, to: Vec3, epsilon: f32) -> bool {
        let d = to - from;
        let len = d.length();
        if len <= 2.0 * epsilon {
            return false;
        }
        self.any_hit(from, d / len, epsilon, len - epsilon)
    }

    /// Visits the leaves' triangles along the ray, nearer child first. `visit` gets a
    /// triangle and its slot; returning `Some(t)` shortens the ray to t (a hit), and
    /// `Some(t_min)` ends the traversal (no interval is left).
    #[inline]
    fn traverse(
        &self,
        origin: Vec3A,
        dir: Vec3A,
        t_min: f32,
        mut t_max: f32,
        mut visit: impl FnMut(&Triangle, usize) -> Option<f32>,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let inv_dir = safe_inverse(dir);
        let mut stack = [0u32; MAX_DEPTH + 2];
        let mut top = 0;
        let mut node = 0usize;
        loop {
            let n = &self.nodes[node];
            if n.count > 0 {
                let first = n.first as usize;
                for slot in first..first + n.count as usize {
                    if let Some(t) = visit(&self.triangles[slot], slot) {
                        t_max = t;
                        if t_max <= t_min {
                            return;
                        }
                    }
                }
            } else {
                let (left, right) = (node + 1, n.first as usize);
                let hit_l = self.nodes[left].bounds.entry(origin, inv_dir, t_min, t_max);
                let hit_r = self.nodes[right].bounds.entry(origin, inv_dir, t_min, t_max);
                match (hit_l, hit_r) {
                    (Some(l), Some(r)) => {
                        let (near, far) = if l <= r { (left, right) } else { (right, left) };
                        stack[top] = far as u32;
                        top += 1;
                        node = near;
                        continue;
                    }
                    (Some(_), None) => {
                        node = left;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = right;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            if top == 0 {
                return;
            }
            top -= 1;
            node = stack[top] as usize;
        }
    }
}

/// 1/dir with each zero component replaced by a tiny one of the same sign. A true
/// infinity would give 0·∞ = NaN in the slab test for an origin on a box's face, and
/// reject a ray that runs along the face, e.g. one grazing a wall along a triangle edge
/// that the triangle test itself counts as a hit; a huge finite inverse gives 0 there.
fn safe_inverse(dir: Vec3A) -> Vec3A {
    const TINY: f32 = 1e-30;
    let nudge = |d: f32| if d.abs() < TINY { TINY.copysign(d) } else { d };
    Vec3A::new(nudge(dir.x), nudge(dir.y), nudge(dir.z)).recip()
}

/// Builds the subtree over `prims` (reordering them into leaf order) and returns its
/// root's index in `nodes`. `offset` is `prims[0]`'s position in the whole array.
fn build(nodes: &mut Vec<Node>, prims: &mut [Primitive], offset: usize, depth: usize) -> usize {
    let bounds = prims.iter().fold(Bounds::EMPTY, |b, p| b.union(p.bounds));
    let index = nodes.len();
    nodes.push(Node { bounds, first: offset as u32, count: prims.len() as u32 });
    if prims.len() <= 1 || depth >= MAX_DEPTH {
        return index;
    }
    let centroids = prims.iter().fold(Bounds::EMPTY, |b, p| b.grow(p.centroid));
    let leaf_cost = prims.len() as f32;
    let split = best_split(prims, &centroids, bounds.half_area());
    let mid = match split {
        Some(s) if s.cost < leaf_cost || prims.len() > MAX_LEAF => partition(prims, &centroids, &s),
        None if prims.len() > MAX_LEAF => 0,
        _ => return index,
    };
    // No usable split (coincident centroids): halve the range instead, which still
    // terminates and bounds the leaf size.
    let mid = if mid == 0 || mid == prims.len() { prims.len() / 2 } else { mid };
    let (left, right) = prims.split_at_mut(mid);
    build(nodes, left, offset, depth + 1);
    let right_index = build(nodes, right, offset + mid, depth + 1);
    nodes[index].first = right_index as u32;
    nodes[index].count = 0;
    index
}

/// The bin of a centroid along `axis`, 0..BINS.
fn bin_of(c: Vec3A, centroids: &Bounds, axis: usize) -> usize {
    let extent = centroids.max[axis] - centroids.min[axis];
    let b = ((c[axis] - centroids.min[axis]) / extent * BINS as f32) as usize;
    b.min(BINS - 1)
}

/// The cheapest binned SAH split over all three axes, in units of one triangle test;
/// `None` when the centroids coincide.
fn best_split(prims: &[Primitive], centroids: &Bounds, parent_area: f32) -> Option<Split> {
    let mut best: Option<Split> = None;
    for axis in 0..3 {
        if centroids.max[axis] - centroids.min[axis] <= 0.0 {
            continue;
        }
        let mut bins = [(Bounds::EMPTY, 0usize); BINS];
        for p in prims {
            let b = &mut bins[bin_of(p.centroid, centroids, axis)];
            *b = (b.0.union(p.bounds), b.1 + 1);
        }
        // Sweep from the right, then from the left, summing area × count per side.
        let mut right_cost = [0.0f32; BINS];
        let (mut acc, mut count) = (Bounds::EMPTY, 0usize);
        for i in (1..BINS).rev() {
            (acc, count) = (acc.union(bins[i].0), count + bins[i].1);
            right_cost[i] = acc.half_area() * count as f32;
        }
        let (mut acc, mut count) = (Bounds::EMPTY, 0usize);
        for i in 1..BINS {
            (acc, count) = (acc.union(bins[i - 1].0), count + bins[i - 1].1);
            let cost = TRAVERSAL_COST + (acc.half_area() * count as f32 + right_cost[i]) / parent_area;
            if best.as_ref().is_none_or(|b| cost < b.cost) {
                best = Some(Split { axis, bin: i, cost });
            }
        }
    }
    best
}

/// Moves the primitives that go left to the front; returns how many there are.
fn partition(prims: &mut [Primitive], centroids: &Bounds, split: &Split) -> usize {
    let mut mid = 0;
    for i in 0..prims.len() {
        if bin_of(prims[i].centroid, centroids, split.axis) < split.bin {
            prims.swap(i, mid);
            mid += 1;
        }
    }
    mid
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::raycast;

    /// A tiny deterministic generator for test rays.
    fn lcg(state: &mut u64) -> f32 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*state >> 40) as f32 / (1u64 << 24) as f32
    }

    fn random_point(state: &mut u64, lo: f32, hi: f32) -> Vec3 {
        Vec3::new(lcg(state), lcg(state), lcg(state)) * (hi - lo) + Vec3::splat(lo)
    }

    #[test]
    fn every_triangle_is_in_exactly_one_leaf() {
        let scene = crate::scene::builtin("cornell").unwrap();
        let bvh = Bvh::new(&scene.mesh);
        let mut seen: Vec<u32> = bvh
            .nodes
            .iter()
            .filter(|n| n.count > 0)
            .flat_map(|n| bvh.original[n.first as usize..(n.first + n.count) as usize].to_vec())
            .collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..scene.mesh.triangle_count() as u32).collect::<Vec<_>>());
        assert!(bvh.depth() < MAX_DEPTH, "depth {}", bvh.depth());
    }

    #[test]
    fn children_lie_inside_their_parents() {
        let scene = crate::scene::builtin("cornell").unwrap();
        let bvh = Bvh::new(&scene.mesh);
        for (i, n) in bvh.nodes.iter().enumerate().filter(|(_, n)| n.count == 0) {
            for child in [i + 1, n.first as usize] {
                let c = bvh.nodes[child].bounds;
                assert!(c.min.cmpge(n.bounds.min).all() && c.max.cmple(n.bounds.max).all());
            }
        }
    }

    #[test]
    fn agrees_with_brute_force_on_random_segments_in_the_cornell_box() {
        let scene = crate::scene::builtin("cornell").unwrap();
        let bvh = Bvh::new(&scene.mesh);
        let mut state = 7u64;
        let (mut blocked, mut hits) = (0, 0);
        for _ in 0..2000 {
            let (a, b) = (random_point(&mut state, -1.5, 2.5), random_point(&mut state, -1.5, 2.5));
            let expected = raycast::occluded(&scene.mesh, a, b, 1e-3);
            assert_eq!(bvh.segment_occluded(a, b, 1e-3), expected, "{a} -> {b}");
            blocked += expected as u32;
            let dir = (b - a).normalize();
            let brute = raycast::cast(&scene.mesh, a, dir, 100.0);
            let fast = bvh.closest_hit(a, dir, 1e-5, 100.0);
            assert_eq!(fast.map(|h| h.t), brute.map(|h| h.t), "{a} dir {dir}");
            hits += brute.is_some() as u32;
        }
        assert!(blocked > 200 && blocked < 1800, "{blocked} blocked: the test must discriminate");
        assert!(hits > 200, "{hits} hits");
    }

    #[test]
    fn axis_parallel_rays_and_an_empty_mesh_work() {
        let scene = crate::scene::builtin("cornell").unwrap();
        let bvh = Bvh::new(&scene.mesh);
        // Straight down from the middle of the room hits the floor (y = 0) at t = 1.
        let hit = bvh.closest_hit(Vec3::new(0.013, 1.0, 0.017), Vec3::NEG_Y, 0.0, 10.0).unwrap();
        assert!((hit.t - 1.0).abs() < 1e-5, "{hit:?}");
        let empty = Bvh::new(&Mesh::default());
        assert!(!empty.any_hit(Vec3::ZERO, Vec3::X, 0.0, 1.0));
        assert_eq!(empty.closest_hit(Vec3::ZERO, Vec3::X, 0.0, 1.0), None);
        assert_eq!(empty.depth(), 0);
    }

    #[test]
    fn a_ray_in_a_box_face_plane_is_not_culled() {
        // dir.z = 0 with the origin at z = 0: the ray runs in the face plane z = 0 of the
        // left wall's leaf boxes and hits the wall on a triangle edge. An infinite 1/dir.z
        // would make the slab test NaN there and cull the leaf (as it once did).
        let scene = crate::scene::builtin("cornell").unwrap();
        let bvh = Bvh::new(&scene.mesh);
        let (from, to) = (Vec3::new(-0.5, 1.9996536, 0.0), Vec3::new(-1.0637656, 0.05750382, 0.0));
        assert!(raycast::occluded(&scene.mesh, from, to, 3e-4));
        assert!(bvh.segment_occluded(from, to, 3e-4));
    }

    #[test]
    fn coincident_triangles_still_build_small_leaves() {
        let mut mesh = Mesh::default();
        for _ in 0..100 {
            let base = mesh.positions.len() as u32;
            mesh.positions.extend([Vec3::ZERO, Vec3::X, Vec3::Y]);
            mesh.indices.extend([base, base + 1, base + 2]);
        }
        let bvh = Bvh::new(&mesh);
        assert!(bvh.nodes.iter().all(|n| n.count as usize <= MAX_LEAF), "coincident centroids split in half");
        assert!(bvh.any_hit(Vec3::new(0.2, 0.2, 1.0), Vec3::NEG_Z, 0.0, 2.0));
    }

    #[test]
    fn a_ray_through_the_edge_two_triangles_share_hits_what_brute_force_hits() {
        // The wave's ray at θ = 20°, φ = 90° from the Cornell light runs in the plane
        // x = 0, where the floor's cells meet (raycast's edge tolerance closes the crack).
        let scene = crate::scene::builtin("cornell").unwrap();
        let dir = Vec3::new(-2.0942696e-17, -0.9396926, -0.34202015);
        let brute = raycast::cast(&scene.mesh, scene.light.position, dir, 100.0).expect("the floor");
        let bvh = Bvh::new(&scene.mesh);
        assert_eq!(
            bvh.closest_hit(scene.light.position, dir, 0.0, f32::INFINITY).map(|h| h.t),
            Some(brute.t)
        );
    }
}
