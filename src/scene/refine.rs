//! Subdividing coarse meshes so per-vertex lighting has enough samples.
//!
//! LightWave gathers indirect light per vertex, so a wall made of two triangles would be
//! shaded from its four corners. [`refine`] splits triangles until no edge is longer than
//! a target length.
//!
//! The scheme is crack-free: whether an edge is split depends only on the edge itself
//! (its length), so the two triangles that share it always agree, and both use the same
//! midpoint vertex (a cache keyed by the edge's vertex pair). Triangles that share an
//! edge geometrically but not by index (unshared vertices, seams) still agree, because
//! the length and the midpoint `(a + b) / 2` are computed bit-identically from either
//! side. A triangle with k long edges becomes k + 1 triangles; passes repeat until every
//! edge is short enough.

use std::collections::HashMap;

use glam::Vec3;

use super::{Aabb, Mesh, Object};

/// Refinement refuses to make more triangles than this: a gather over that many vertices
/// is far past interactive, and it bounds the memory (about 0.5 GiB of vertex and index
/// data) that a tiny `--max-edge` can take.
pub const MAX_TRIANGLES: usize = 4_000_000;

/// The default target is the bounds diagonal over this. The built-in Cornell box (tuned
/// to the thesis' 6.5k-vertex scene) has 0.125 m cells in a room of diagonal √12 m, so
/// its cells' diagonals are diagonal / 19.6: with / 16 (0.217 m there) an exported
/// Cornell box is left as it is, and a room whose walls are two triangles each refines to
/// exactly the built-in's 0.125 m grid (edges halve: 2 m → 0.125 m, whose cell diagonal
/// 0.177 m is under the target).
pub const DEFAULT_EDGE_DIVISOR: f32 = 16.0;

/// Halving an edge 64 times makes it 2⁻⁶⁴ of its length: far past any useful target, so
/// a scene that has not converged by then has something degenerate in it (we stop).
const MAX_PASSES: usize = 64;

/// Why a mesh was not refined.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RefineError {
    #[error("the maximum edge length must be a positive number of metres, not {0}")]
    MaxEdge(f32),
    #[error("the mesh's attribute arrays differ in length")]
    Attributes,
    #[error("object '{0}' does not own a contiguous range of the mesh")]
    NotContiguous(String),
    #[error("some triangles belong to no object")]
    Orphans,
    /// The mesh would pass [`MAX_TRIANGLES`] at this edge length.
    #[error(
        "refining to edges of at most {0} m would make more than {MAX_TRIANGLES} triangles; pass a larger --max-edge (or --no-refine)"
    )]
    TooManyTriangles(f32),
}

/// The default `max_edge` for a scene with these bounds, or `None` when the bounds are a
/// point (nothing to measure against).
pub fn default_max_edge(bounds: &Aabb) -> Option<f32> {
    let d = bounds.diagonal();
    (d.is_finite() && d > 0.0).then_some(d / DEFAULT_EDGE_DIVISOR)
}

/// What [`refine`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RefineStats {
    /// The most passes any object needed (0 when nothing was split).
    pub passes: usize,
    /// Edges split, over all passes and objects.
    pub split_edges: usize,
}

/// Splits triangles until no edge is longer than `max_edge`, object by object so every
/// object keeps contiguous vertex and triangle ranges. Every triangle must belong to an
/// object and use only that object's vertices (what [`Object`] promises).
pub fn refine(
    mesh: &Mesh,
    objects: &[Object],
    max_edge: f32,
) -> Result<(Mesh, Vec<Object>, RefineStats), RefineError> {
    if !(max_edge.is_finite() && max_edge > 0.0) {
        return Err(RefineError::MaxEdge(max_edge));
    }
    check_objects(mesh, objects)?;
    let mut out = Mesh { indices: Vec::with_capacity(mesh.indices.len()), ..Mesh::default() };
    let mut stats = RefineStats::default();
    let mut refined = Vec::with_capacity(objects.len());
    for object in objects {
        refined.push(refine_object(mesh, object, max_edge, &mut out, &mut stats)?);
    }
    Ok((out, refined, stats))
}

/// The objects must tile the triangles in order and reference only their own vertices.
fn check_objects(mesh: &Mesh, objects: &[Object]) -> Result<(), RefineError> {
    let n = mesh.vertex_count();
    let optional = |len: usize| len == 0 || len == n;
    if mesh.normals.len() != n
        || mesh.albedo.len() != n
        || !optional(mesh.uvs.len())
        || !optional(mesh.texture.len())
    {
        return Err(RefineError::Attributes);
    }
    let mut next = 0;
    for o in objects {
        let vertices = o.first_vertex..o.first_vertex + o.vertex_count;
        let inside = (o.first_triangle..o.first_triangle + o.triangle_count).all(|t| {
            3 * t + 2 < mesh.indices.len()
                && mesh.triangle(t).iter().all(|&i| vertices.contains(&(i as usize)))
        });
        if o.first_triangle != next || vertices.end > mesh.vertex_count() || !inside {
            return Err(RefineError::NotContiguous(o.name.clone()));
        }
        next += o.triangle_count;
    }
    if next != mesh.triangle_count() {
        return Err(RefineError::Orphans);
    }
    Ok(())
}

/// Copies one object's vertices into `out`, splits its triangles pass by pass, and
/// returns the object with its new ranges.
fn refine_object(
    src: &Mesh,
    object: &Object,
    max_edge: f32,
    out: &mut Mesh,
    stats: &mut RefineStats,
) -> Result<Object, RefineError> {
    let first_vertex = out.vertex_count();
    let first_triangle = out.triangle_count();
    copy_vertices(src, object.first_vertex..object.first_vertex + object.vertex_count, out);
    let shift = |i: u32| i - object.first_vertex as u32 + first_vertex as u32;
    let mut triangles: Vec<[u32; 3]> = (object.first_triangle..object.first_triangle + object.triangle_count)
        .map(|t| src.triangle(t).map(shift))
        .collect();
    let limit = max_edge * max_edge;
    for pass in 1..=MAX_PASSES {
        let long =
            |a: u32, b: u32| out.positions[a as usize].distance_squared(out.positions[b as usize]) > limit;
        let splits: usize =
            triangles.iter().map(|t| long_edges(t, &long).iter().filter(|&&l| l).count()).sum();
        if splits == 0 {
            break;
        }
        let pieces = triangles.len() + splits;
        if first_triangle + pieces > MAX_TRIANGLES {
            return Err(RefineError::TooManyTriangles(max_edge));
        }
        triangles = split_pass(&triangles, pieces, limit, out, &mut stats.split_edges);
        stats.passes = stats.passes.max(pass);
    }
    out.indices.extend(triangles.iter().flatten());
    Ok(Object {
        name: object.name.clone(),
        first_triangle,
        triangle_count: out.triangle_count() - first_triangle,
        first_vertex,
        vertex_count: out.vertex_count() - first_vertex,
        transform: object.transform,
    })
}

fn copy_vertices(src: &Mesh, range: std::ops::Range<usize>, out: &mut Mesh) {
    out.positions.extend_from_slice(&src.positions[range.clone()]);
    out.normals.extend_from_slice(&src.normals[range.clone()]);
    out.albedo.extend_from_slice(&src.albedo[range.clone()]);
    if !src.uvs.is_empty() {
        out.uvs.extend_from_slice(&src.uvs[range.clone()]);
    }
    if !src.texture.is_empty() {
        out.texture.extend_from_slice(&src.texture[range]);
    }
}

/// Which of the edges (v0 v1), (v1 v2), (v2 v0) are too long.
fn long_edges(t: &[u32; 3], long: &impl Fn(u32, u32) -> bool) -> [bool; 3] {
    [long(t[0], t[1]), long(t[1], t[2]), long(t[2], t[0])]
}

/// One pass: every long edge gets a midpoint (shared through the cache), and every
/// triangle is replaced by the pieces its split edges cut it into.
fn split_pass(
    triangles: &[[u32; 3]],
    pieces: usize,
    limit: f32,
    out: &mut Mesh,
    split_edges: &mut usize,
) -> Vec<[u32; 3]> {
    let mut next = Vec::with_capacity(pieces);
    let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
    for t in triangles {
        let long =
            |a: u32, b: u32| out.positions[a as usize].distance_squared(out.positions[b as usize]) > limit;
        let split = long_edges(t, &long);
        let mut mid = [None; 3];
        for e in 0..3 {
            if split[e] {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                let key = (a.min(b), a.max(b));
                let before = midpoints.len();
                let m = *midpoints.entry(key).or_insert_with(|| push_midpoint(out, key.0, key.1));
                *split_edges += usize::from(midpoints.len() > before);
                mid[e] = Some(m);
            }
        }
        cut(t, mid, &out.positions, &mut next);
    }
    next
}

/// A new vertex halfway along (a, b): every attribute interpolated, the normal
/// renormalised, the texture index of `a` (a triangle's vertices share one).
fn push_midpoint(out: &mut Mesh, a: u32, b: u32) -> u32 {
    let (a, b) = (a as usize, b as usize);
    let index = out.positions.len() as u32;
    out.positions.push((out.positions[a] + out.positions[b]) * 0.5);
    let n = (out.normals[a] + out.normals[b]).try_normalize().unwrap_or(out.normals[a]);
    out.normals.push(n);
    out.albedo.push((out.albedo[a] + out.albedo[b]) * 0.5);
    if !out.uvs.is_empty() {
        out.uvs.push((out.uvs[a] + out.uvs[b]) * 0.5);
    }
    if !out.texture.is_empty() {
        out.texture.push(out.texture[a]);
    }
    index
}

/// Cuts triangle `t` along its midpoints `mid[e]` (edge e runs from t[e] to t[e + 1]),
/// keeping the winding. Rotating the triangle first leaves three cases.
fn cut(t: &[u32; 3], mid: [Option<u32>; 3], positions: &[Vec3], next: &mut Vec<[u32; 3]>) {
    let count = mid.iter().filter(|m| m.is_some()).count();
    // Rotate so that, with one split, it is edge 0; with two, the unsplit one is edge 2.
    let r = match count {
        1 => mid.iter().position(Option::is_some).unwrap_or(0),
        2 => (mid.iter().position(Option::is_none).unwrap_or(2) + 1) % 3,
        _ => 0,
    };
    let v = [t[r], t[(r + 1) % 3], t[(r + 2) % 3]];
    let m = [mid[r], mid[(r + 1) % 3], mid[(r + 2) % 3]];
    match (count, m) {
        (1, [Some(m0), _, _]) => next.extend([[v[0], m0, v[2]], [m0, v[1], v[2]]]),
        (2, [Some(m0), Some(m1), None]) => {
            // The corner at v1 comes off; the quad v0 m0 m1 v2 is cut along its shorter
            // diagonal, which keeps the pieces as round as the choice allows.
            next.push([m0, v[1], m1]);
            let d = |a: u32, b: u32| positions[a as usize].distance_squared(positions[b as usize]);
            if d(v[0], m1) <= d(m0, v[2]) {
                next.extend([[v[0], m0, m1], [v[0], m1, v[2]]]);
            } else {
                next.extend([[v[0], m0, v[2]], [m0, m1, v[2]]]);
            }
        }
        (3, [Some(m0), Some(m1), Some(m2)]) => {
            next.extend([[v[0], m0, m2], [m0, v[1], m1], [m2, m1, v[2]], [m0, m1, m2]]);
        }
        _ => next.push(*t),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Mat4;

    /// A square of side `size` in the xz plane, two triangles, normals +y.
    fn quad(size: f32) -> (Mesh, Vec<Object>) {
        let s = size;
        let mesh = Mesh {
            positions: vec![Vec3::ZERO, Vec3::new(0.0, 0.0, s), Vec3::new(s, 0.0, s), Vec3::new(s, 0.0, 0.0)],
            normals: vec![Vec3::Y; 4],
            albedo: vec![Vec3::splat(0.5); 4],
            indices: vec![0, 1, 2, 0, 2, 3],
            ..Mesh::default()
        };
        let object = Object {
            name: "quad".into(),
            first_triangle: 0,
            triangle_count: 2,
            first_vertex: 0,
            vertex_count: 4,
            transform: Mat4::IDENTITY,
        };
        (mesh, vec![object])
    }

    fn longest_edge(mesh: &Mesh) -> f32 {
        (0..mesh.triangle_count())
            .flat_map(|t| {
                let [a, b, c] = mesh.triangle(t).map(|i| mesh.positions[i as usize]);
                [a.distance(b), b.distance(c), c.distance(a)]
            })
            .fold(0.0, f32::max)
    }

    fn area(mesh: &Mesh) -> f32 {
        (0..mesh.triangle_count())
            .map(|t| {
                let [a, b, c] = mesh.triangle(t).map(|i| mesh.positions[i as usize]);
                (b - a).cross(c - a).length() * 0.5
            })
            .sum()
    }

    #[test]
    fn a_two_triangle_square_becomes_a_grid() {
        let (mesh, objects) = quad(2.0);
        let (out, objs, stats) = refine(&mesh, &objects, 0.2).unwrap();
        assert!(longest_edge(&out) <= 0.2);
        assert!((area(&out) - 4.0).abs() < 1e-4);
        // Legs halve to 0.125 (the 0.177 diagonal is short enough): a shared 17×17 grid.
        assert_eq!(out.vertex_count(), 17 * 17);
        assert_eq!(out.triangle_count(), 2 * 16 * 16);
        assert_eq!(objs[0].vertex_count, out.vertex_count());
        assert!(stats.passes >= 4);
    }

    #[test]
    fn every_interior_edge_is_shared_by_two_triangles() {
        let (mesh, objects) = quad(1.0);
        let (out, _, _) = refine(&mesh, &objects, 0.3).unwrap();
        let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
        for t in 0..out.triangle_count() {
            let v = out.triangle(t);
            for e in 0..3 {
                let (a, b) = (v[e], v[(e + 1) % 3]);
                *edges.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        for (&(a, b), &n) in &edges {
            let (pa, pb) = (out.positions[a as usize], out.positions[b as usize]);
            let mid = (pa + pb) * 0.5;
            let on_border = [mid.x, mid.z].iter().any(|&c| c.abs() < 1e-6 || (c - 1.0).abs() < 1e-6);
            assert_eq!(n, if on_border { 1 } else { 2 }, "edge {pa} {pb}");
        }
    }

    #[test]
    fn nothing_changes_when_edges_are_short() {
        let (mesh, objects) = quad(1.0);
        let (out, objs, stats) = refine(&mesh, &objects, 2.0).unwrap();
        assert_eq!(out.positions, mesh.positions);
        assert_eq!(out.indices, mesh.indices);
        assert_eq!(objs, objects);
        assert_eq!(stats, RefineStats::default());
    }

    #[test]
    fn a_tiny_target_is_refused_before_it_allocates() {
        let (mesh, objects) = quad(100.0);
        let err = refine(&mesh, &objects, 1e-4).unwrap_err();
        assert_eq!(err, RefineError::TooManyTriangles(1e-4));
        assert!(err.to_string().contains("--max-edge"), "{err}");
        assert!(refine(&mesh, &objects, 0.0).is_err());
        assert!(refine(&mesh, &objects, f32::NAN).is_err());
    }
}
