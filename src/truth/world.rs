//! The scene as the truth sees it: world-space triangles in a BVH, materials, the spot,
//! and what a ray hit (position, normals facing the ray, albedo).
use super::material::Materials;
use crate::scene::bvh::{Bvh, Hit};
use crate::scene::{Mesh, Scene, SpotLight};
use glam::Vec3;

/// Ray origins are pushed this fraction of the scene's bounding-box diagonal off a
/// surface: far above f32 rounding at the scene's scale, far below any gap in it.
const EPSILON_FRACTION: f32 = 1e-4;

/// Everything the path tracer reads, in world space (every object's transform applied).
pub struct TruthScene {
    pub(super) positions: Vec<Vec3>,
    pub(super) normals: Vec<Vec3>,
    pub(super) indices: Vec<u32>,
    pub(super) bvh: Bvh,
    pub(super) materials: Materials,
    pub(super) light: SpotLight,
    /// The ray-origin offset off a surface (see [`EPSILON_FRACTION`]).
    pub(super) epsilon: f32,
}

/// A ray's hit, prepared for shading. Both normals face the side the ray came from: a
/// Lambertian surface reflects on that side, whichever way the mesh's normals point.
#[derive(Clone, Copy, Debug)]
pub(super) struct SurfacePoint {
    pub(super) position: Vec3,
    /// The triangle's plane normal: the side rays leave from.
    pub(super) geometric_normal: Vec3,
    /// The interpolated vertex normal, normalised: the cosines use it, as the raster does.
    pub(super) shading_normal: Vec3,
    pub(super) albedo: Vec3,
}

impl TruthScene {
    pub fn new(scene: &Scene) -> TruthScene {
        let normals = scene.world_normals().iter().map(|n| n.normalize_or_zero()).collect();
        let world = Mesh {
            positions: scene.world_positions(),
            indices: scene.mesh.indices.clone(),
            ..Mesh::default()
        };
        let bvh = Bvh::new(&world);
        let diagonal = world.bounds().diagonal();
        let epsilon = if diagonal.is_finite() { EPSILON_FRACTION * diagonal } else { 0.0 };
        TruthScene {
            positions: world.positions,
            normals,
            indices: world.indices,
            bvh,
            materials: Materials::new(&scene.mesh, &scene.textures),
            light: scene.light,
            epsilon,
        }
    }

    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// World-space position of every vertex.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// World-space unit normal of every vertex.
    pub fn normals(&self) -> &[Vec3] {
        &self.normals
    }

    pub(super) fn triangle(&self, t: usize) -> [u32; 3] {
        [self.indices[3 * t], self.indices[3 * t + 1], self.indices[3 * t + 2]]
    }

    /// The nearest hit along `origin + t·dir` (unit `dir`) for t in (0, t_max).
    pub(super) fn trace(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<SurfacePoint> {
        let hit = self.bvh.closest_hit(origin, dir, 0.0, t_max)?;
        Some(self.surface_at(hit, origin, dir))
    }

    /// Whether anything lies between `origin` and `to`.
    pub(super) fn occluded(&self, origin: Vec3, to: Vec3) -> bool {
        let d = to - origin;
        let len = d.length();
        len > 0.0 && self.bvh.any_hit(origin, d / len, 0.0, len)
    }

    fn surface_at(&self, hit: Hit, origin: Vec3, dir: Vec3) -> SurfacePoint {
        let corners = self.triangle(hit.triangle);
        let [a, b, c] = corners.map(|v| self.positions[v as usize]);
        let position = origin + dir * hit.t;
        let bary = barycentric(position, [a, b, c]);
        let mut geometric_normal = (b - a).cross(c - a).normalize_or_zero();
        if geometric_normal.dot(dir) > 0.0 {
            geometric_normal = -geometric_normal;
        }
        let [na, nb, nc] = corners.map(|v| self.normals[v as usize]);
        let mut shading_normal = (na * bary.x + nb * bary.y + nc * bary.z).normalize_or(geometric_normal);
        if shading_normal.dot(geometric_normal) < 0.0 {
            shading_normal = -shading_normal;
        }
        let albedo = self.materials.albedo(corners, bary);
        SurfacePoint { position, geometric_normal, shading_normal, albedo }
    }

    /// The ray origin for leaving `surface`: ε along its (facing) geometric normal.
    pub(super) fn leave(&self, surface: &SurfacePoint) -> Vec3 {
        surface.position + surface.geometric_normal * self.epsilon
    }
}

/// Barycentric coordinates (weights of a, b, c) of `p` projected onto the triangle's
/// plane, clamped into the triangle: a hit found by the BVH lies in it up to rounding.
fn barycentric(p: Vec3, [a, b, c]: [Vec3; 3]) -> Vec3 {
    let (e1, e2, d) = (b - a, c - a, p - a);
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (dp1, dp2) = (d.dot(e1), d.dot(e2));
    let det = d11 * d22 - d12 * d12;
    if det <= 0.0 {
        return Vec3::splat(1.0 / 3.0); // degenerate: no preferred corner
    }
    let v = ((d22 * dp1 - d12 * dp2) / det).max(0.0);
    let w = ((d11 * dp2 - d12 * dp1) / det).max(0.0);
    let u = (1.0 - v - w).max(0.0);
    Vec3::new(u, v, w) / (u + v + w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn barycentrics_reproduce_the_point() {
        let tri = [Vec3::new(0.1, 0.2, 0.3), Vec3::new(2.0, -0.5, 0.7), Vec3::new(-0.4, 1.5, 1.1)];
        for want in [Vec3::new(0.2, 0.3, 0.5), Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 0.6, 0.4)] {
            let p = tri[0] * want.x + tri[1] * want.y + tri[2] * want.z;
            let got = barycentric(p, tri);
            assert!((got - want).abs().max_element() < 1e-5, "{got} != {want}");
        }
        // A point off the plane projects onto it; one outside is clamped to the edge.
        let normal = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize();
        let centroid = (tri[0] + tri[1] + tri[2]) / 3.0;
        assert!((barycentric(centroid + normal, tri) - Vec3::splat(1.0 / 3.0)).length() < 1e-5);
        let outside = barycentric(tri[0] * 1.5 - tri[1] * 0.5, tri);
        assert!(outside.min_element() >= 0.0 && (outside.element_sum() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn normals_face_the_incoming_ray_from_either_side() {
        let scene = crate::scene::builtin("cornell").unwrap();
        let ts = TruthScene::new(&scene);
        // The floor (y = 0, normals up) seen from above and, through it, from below.
        for (origin, dir) in
            [(Vec3::new(0.01, 1.0, 0.02), Vec3::NEG_Y), (Vec3::new(0.01, -1.0, 0.02), Vec3::Y)]
        {
            let s = ts.trace(origin, dir, f32::INFINITY).unwrap();
            assert!(s.position.y.abs() < 1e-5, "{:?}", s.position);
            assert!((s.geometric_normal - -dir).length() < 1e-6, "{s:?}");
            assert!((s.shading_normal - -dir).length() < 1e-6, "{s:?}");
            assert!((s.albedo - Vec3::splat(0.73)).length() < 1e-6);
        }
    }
}
