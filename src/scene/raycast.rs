//! Brute-force ray casting against a mesh's triangles: an independent geometric oracle for
//! tests (what a pixel sees, whether a point sees the light). O(triangles) per ray; the
//! reference renderer uses a BVH instead.
use super::Mesh;
use glam::Vec3;

/// The nearest hit along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub triangle: usize,
}

/// How far outside a triangle's edges (in barycentric units) a hit still counts. The
/// barycentrics of a point on an edge two triangles share are computed in f32 from each
/// side, and both can round out of [0, 1]: a ray that runs exactly through a shared edge,
/// as the wave's rays at azimuths 0°, 90°, 180° and 270° do through the Cornell box's
/// cell grid, would slip through the crack and miss the surface. Counting hits this
/// little outside closes the crack; it widens a triangle by a millionth of its size.
pub const EDGE_TOLERANCE: f32 = 1e-6;

/// Möller–Trumbore intersection of the ray `origin + t·dir` (t in (t_min, t_max)) with
/// one triangle; two-sided, closed at its edges (see [`EDGE_TOLERANCE`]).
pub fn ray_triangle(origin: Vec3, dir: Vec3, [a, b, c]: [Vec3; 3], t_min: f32, t_max: f32) -> Option<f32> {
    let (e1, e2) = (b - a, c - a);
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None; // parallel to the triangle's plane
    }
    let inv = 1.0 / det;
    let s = origin - a;
    let u = s.dot(p) * inv;
    if !(-EDGE_TOLERANCE..=1.0 + EDGE_TOLERANCE).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = dir.dot(q) * inv;
    if v < -EDGE_TOLERANCE || u + v > 1.0 + EDGE_TOLERANCE {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t > t_min && t < t_max).then_some(t)
}

pub fn triangle_positions(mesh: &Mesh, t: usize) -> [Vec3; 3] {
    mesh.triangle(t).map(|i| mesh.positions[i as usize])
}

/// The nearest triangle hit by the ray, if any.
pub fn cast(mesh: &Mesh, origin: Vec3, dir: Vec3, t_max: f32) -> Option<Hit> {
    (0..mesh.triangle_count())
        .filter_map(|tri| {
            ray_triangle(origin, dir, triangle_positions(mesh, tri), 1e-5, t_max)
                .map(|t| Hit { t, triangle: tri })
        })
        .min_by(|a, b| a.t.total_cmp(&b.t))
}

/// Whether the open segment from `from` to `to` is blocked, ignoring `epsilon` at both
/// ends (so a point does not shadow itself).
pub fn occluded(mesh: &Mesh, from: Vec3, to: Vec3, epsilon: f32) -> bool {
    let d = to - from;
    let len = d.length();
    if len <= 2.0 * epsilon {
        return false;
    }
    let dir = d / len;
    (0..mesh.triangle_count())
        .any(|tri| ray_triangle(from, dir, triangle_positions(mesh, tri), epsilon, len - epsilon).is_some())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ray_through_the_edge_two_triangles_share_hits_one_of_them() {
        // The wave's ray at θ = 20°, φ = 90° from the Cornell light runs in the plane
        // x = 0, where the floor's cells meet: without the edge tolerance it hit neither.
        let scene = crate::scene::builtin("cornell").unwrap();
        let dir = Vec3::new(-2.0942696e-17, -0.9396926, -0.34202015);
        let hit = cast(&scene.mesh, scene.light.position, dir, 100.0).expect("the floor");
        assert!((hit.t - 1.9 / 0.9396926).abs() < 1e-4, "{hit:?}");
    }

    #[test]
    fn hits_the_inside_of_a_triangle_and_misses_outside() {
        let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let t = ray_triangle(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z, tri, 0.0, 10.0);
        assert!((t.unwrap() - 1.0).abs() < 1e-6);
        assert_eq!(ray_triangle(Vec3::new(0.8, 0.8, 1.0), -Vec3::Z, tri, 0.0, 10.0), None);
        assert_eq!(
            ray_triangle(Vec3::new(0.2, 0.2, 1.0), Vec3::Z, tri, 0.0, 10.0),
            None,
            "behind the origin"
        );
    }

    #[test]
    fn the_cornell_floor_below_the_light_sees_it_and_the_floor_behind_the_tall_box_does_not() {
        let scene = crate::scene::builtin("cornell").unwrap();
        let light = scene.light.position;
        assert!(!occluded(&scene.mesh, Vec3::new(0.0, 0.0, 0.0), light, 1e-3));
        // Behind the tall box, seen from the light: straight down through its middle.
        let tall = scene.object("tall-box").unwrap();
        let top_center = (0..tall.triangle_count)
            .flat_map(|i| triangle_positions(&scene.mesh, tall.first_triangle + i))
            .fold(Vec3::ZERO, |acc, p| acc + p)
            / (3 * tall.triangle_count) as f32;
        let beyond = light + (Vec3::new(top_center.x, 0.6, top_center.z) - light) * 3.0;
        let floor_point = light + (beyond - light) * (light.y / (light.y - beyond.y));
        assert!(occluded(&scene.mesh, floor_point + Vec3::Y * 1e-3, light, 1e-3));
    }
}
