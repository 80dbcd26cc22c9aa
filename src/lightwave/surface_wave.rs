//! The surface wave (`--wave surface`): the thesis's wave of rays, traced into the scene,
//! with its VPLs where the light lands instead of floating on shells in the air.
//!
//! Why: measured against a path tracer, the thesis's free-floating VPLs put about twice
//! the true indirect light on the floor under the light, almost none on the ceiling, and
//! no colour on anything, whatever the visibility. Indirect light is light that left a
//! surface, so its sources must lie on the surfaces, face away from them and carry their
//! colour. This keeps the thesis's structure and makes its terms physical:
//! - *rays*: the same rays leave the spot (angle step a, the same count and cells);
//! - *shells*: shell k is the k-th bounce: VPL k sits where the ray lands after k − 1
//!   diffuse bounces, so K VPLs per ray are K bounces of light and the thesis's count
//!   formula is the most this wave makes;
//! - *attenuation per shell*: the product of the albedos along the path, in colour;
//! - *emission*: Lambertian about the surface's normal, I(θ) = Φ/π · cos θ.
//!
//! A ray's power is its cell's solid angle × the spot's intensity and falloff. Rays
//! outside the spot's cone carry nothing, so they are not traced (and make no VPL that
//! the gather would spend time on); a ray that leaves the scene makes no VPL.
//!
//! Bounce directions are deterministic, so a still light gives a still picture: ray i's
//! k-th continuation takes the i-th point of a 2D low-discrepancy (R2) sequence, shifted
//! per bounce, mapped to a cosine-distributed direction about the surface's normal.
//! Neighbouring rays land close together and leave in well-spread directions, which
//! stratifies the bounces across the wave. A cosine-distributed continuation carries
//! exactly Φ·ρ: the Lambertian BRDF's cos θ/π is the sampling density.
use super::vpl::{ray_power, rays, Lobe, Vpl};
use crate::scene::bvh::Bvh;
use crate::scene::material::{barycentric, Materials};
use crate::scene::{Mesh, Scene, SpotLight};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::f32::consts::PI;

/// How far a surface VPL sits off its surface, as a fraction of the scene's diagonal
/// (3.5 mm in the 2 m Cornell box). It keeps the VPL's own surface from shadowing it in
/// ray casts (whose own margin is ten times smaller) and in its depth map, and is far
/// below anything the eye could see in the light.
pub const SURFACE_OFFSET_FRACTION: f32 = 1e-3;

/// The scene as rays see it: world-space triangles, their hierarchy and materials. A
/// snapshot: rebuild it when an object moves.
pub struct SurfaceScene {
    mesh: Mesh,
    bvh: Bvh,
    materials: Materials,
    offset: f32,
}

/// Where a ray landed, and what the surface is like there.
pub(super) struct Landing {
    /// The landing point, lifted off the surface by the offset on the side the ray came from.
    pub(super) point: Vec3,
    /// The shading normal (interpolated like the raster's), facing the incoming ray.
    pub(super) normal: Vec3,
    pub(super) albedo: Vec3,
}

impl SurfaceScene {
    pub fn new(scene: &Scene) -> Self {
        let mut mesh = scene.mesh.clone();
        mesh.positions = scene.world_positions();
        mesh.normals = scene.world_normals();
        let diagonal = mesh.bounds().diagonal();
        let offset = if diagonal.is_finite() { SURFACE_OFFSET_FRACTION * diagonal } else { 0.0 };
        SurfaceScene { bvh: Bvh::new(&mesh), materials: Materials::new(&scene.textures), mesh, offset }
    }

    /// The hierarchy over [`mesh`](Self::mesh)'s triangles.
    pub(super) fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// The scene's triangles in world space (its snapshot's poses).
    pub(super) fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Where a ray from `origin` along `dir` first lands, and the normal there, facing it.
    pub fn landing(&self, origin: Vec3, dir: Vec3) -> Option<(Vec3, Vec3)> {
        self.land(origin, dir, f32::INFINITY).map(|l| (l.point, l.normal))
    }

    /// The nearest surface along `origin + t·dir`, 0 < t < `t_max`.
    pub(super) fn land(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<Landing> {
        let hit = self.bvh.closest_hit(origin, dir, 0.0, t_max)?;
        let t = hit.triangle;
        let point = origin + dir * hit.t;
        let bary = barycentric(&self.mesh, t, point);
        let [a, b, c] = self.mesh.triangle(t).map(|i| self.mesh.positions[i as usize]);
        let mut geometric = (b - a).cross(c - a).normalize_or_zero();
        if geometric.dot(dir) > 0.0 {
            geometric = -geometric; // walls are two-sided: face the side the light came from
        }
        let [na, nb, nc] = self.mesh.triangle(t).map(|i| self.mesh.normals[i as usize]);
        let mut normal = (na * bary.x + nb * bary.y + nc * bary.z).normalize_or(geometric);
        if normal.dot(geometric) < 0.0 {
            normal = -normal;
        }
        let albedo = self.materials.albedo(&self.mesh, t, bary);
        Some(Landing { point: point + geometric * self.offset, normal, albedo })
    }
}

/// The i-th point of the R2 sequence (Roberts 2018), shifted per bounce: well spread in
/// [0, 1)² for any run of consecutive i.
pub(super) fn r2_point(i: usize, bounce: u32) -> Vec2 {
    const A1: f64 = 0.754_877_666_246_692_7; // 1/g, g the plastic number
    const A2: f64 = 0.569_840_290_998_053_2; // 1/g²
    let n = i as f64 + f64::from(bounce) * 0.618_033_988_749_895 * 1e3;
    Vec2::new((0.5 + A1 * n).fract() as f32, (0.5 + A2 * n).fract() as f32)
}

/// A cosine-distributed direction about unit `normal` for the point `u` of [0, 1)²
/// (Malley's method: uniform on the disc, lifted to the hemisphere).
pub(super) fn cosine_direction(normal: Vec3, u: Vec2) -> Vec3 {
    let (r, phi) = (u.x.sqrt(), 2.0 * PI * u.y);
    let (t, b) = normal.any_orthonormal_pair();
    let up = (1.0 - u.x).max(0.0).sqrt();
    (t * (r * phi.cos()) + b * (r * phi.sin()) + normal * up).normalize()
}

/// The VPLs of one ray: up to `bounces` landings, each carrying the ray's power times
/// the albedos so far. Stops early where the ray leaves the scene or the light is gone.
fn trace_ray(
    surfaces: &SurfaceScene,
    ray_index: usize,
    origin: Vec3,
    dir: Vec3,
    power: Vec3,
    bounces: u32,
) -> Vec<Vpl> {
    let mut vpls = Vec::with_capacity(bounces as usize);
    let (mut origin, mut dir, mut flux) = (origin, dir, power);
    for k in 1..=bounces {
        let Some(landing) = surfaces.land(origin, dir, f32::INFINITY) else { break };
        flux *= landing.albedo;
        if flux.max_element() <= 0.0 {
            break;
        }
        let intensity = flux / Lobe::Lambertian.integral();
        vpls.push(Vpl::with_lobe(landing.point, landing.normal, intensity, k, ray_index, Lobe::Lambertian));
        (origin, dir) = (landing.point, cosine_direction(landing.normal, r2_point(ray_index, k)));
    }
    vpls
}

/// The surface wave of `light`: angle step `angle_deg`, K = `vpls_per_ray` bounces per
/// ray. Ray-major like the volume wave (every VPL of ray 0, then ray 1, …), with each
/// VPL's ray index and bounce in its `normal.w` and `position.w`.
///
/// # Panics
/// If `angle_deg` is 0 or does not divide 90 (validated with the settings before).
pub fn trace_surface_wave(
    light: &SpotLight,
    angle_deg: u32,
    vpls_per_ray: u32,
    surfaces: &SurfaceScene,
) -> Vec<Vpl> {
    let rays = rays(light, angle_deg);
    let per_ray: Vec<Vec<Vpl>> = rays
        .par_iter()
        .enumerate()
        .map(|(i, ray)| {
            let power = ray_power(light, ray);
            if power.max_element() <= 0.0 {
                return Vec::new(); // outside the cone: nothing to carry
            }
            trace_ray(surfaces, i, light.position, ray.direction, power, vpls_per_ray)
        })
        .collect();
    per_ray.concat()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lightwave::vpl::light_power;
    use crate::scene::NO_TEXTURE;
    use glam::DVec3;

    /// A floor quad (y = 0, 2×2 m, albedo `albedo`, normal up) and nothing else.
    fn floor_scene(albedo: Vec3) -> Scene {
        let mut scene = crate::scene::builtin("cornell").unwrap();
        scene.mesh = Mesh {
            positions: vec![
                Vec3::new(-1.0, 0.0, -1.0),
                Vec3::new(1.0, 0.0, -1.0),
                Vec3::new(1.0, 0.0, 1.0),
                Vec3::new(-1.0, 0.0, 1.0),
            ],
            normals: vec![Vec3::Y; 4],
            albedo: vec![albedo; 4],
            indices: vec![0, 2, 1, 0, 3, 2],
            uvs: Vec::new(),
            texture: vec![NO_TEXTURE; 4],
        };
        scene.objects.clear();
        scene.textures.clear();
        scene.light.position = Vec3::new(0.0, 1.0, 0.0);
        scene.light.direction = Vec3::NEG_Y;
        scene
    }

    #[test]
    fn one_bounce_lands_on_the_floor_with_the_rays_power_times_the_albedo() {
        let albedo = Vec3::new(0.8, 0.4, 0.2);
        let scene = floor_scene(albedo);
        let surfaces = SurfaceScene::new(&scene);
        let light = scene.light;
        let vpls = trace_surface_wave(&light, 5, 1, &surfaces);
        // The cone (60° outer) reaches 1.73 m from the centre at 1 m height: past the
        // floor's 1 m half width, so some rays miss it and make no VPL.
        let lit = rays(&light, 5).iter().filter(|r| ray_power(&light, r).max_element() > 0.0).count();
        assert!(!vpls.is_empty() && vpls.len() < lit, "{} VPLs of {lit} lit rays", vpls.len());
        let all_rays = rays(&light, 5);
        for v in &vpls {
            assert_eq!((v.shell(), v.lobe()), (1, Lobe::Lambertian));
            assert!(
                (v.position().y - surfaces.offset).abs() < 1e-6,
                "lifted off the floor: {}",
                v.position()
            );
            assert!(v.direction().abs_diff_eq(Vec3::Y, 1e-6));
            let ray = all_rays[v.ray()];
            let expected = ray_power(&light, &ray) * albedo / PI;
            assert!((v.radiant_intensity() - expected).abs().max_element() <= 1e-6 * expected.max_element());
            // It sits where its ray meets the floor.
            let on_floor = light.position + ray.direction * (1.0 / -ray.direction.y);
            let xz = |p: Vec3| Vec2::new(p.x, p.z);
            assert!(xz(v.position()).distance(xz(on_floor)) < 1e-4);
        }
    }

    #[test]
    fn a_closed_room_keeps_every_ray_and_each_bounce_multiplies_by_the_albedo() {
        // The Cornell box is closed except behind the camera; the light points down, so
        // every lit ray lands. With K = 3, ray i's VPLs carry Φ_i·ρ₁, Φ_i·ρ₁ρ₂, Φ_i·ρ₁ρ₂ρ₃.
        let scene = crate::scene::builtin("cornell").unwrap();
        let surfaces = SurfaceScene::new(&scene);
        let light = scene.light;
        let vpls = trace_surface_wave(&light, 5, 1, &surfaces);
        let landed: DVec3 = vpls.iter().map(|v| v.power().as_dvec3()).sum();
        // All first landings together carry the light's power times a mean albedo in (0, 1).
        let total = light_power(&light, 5).as_dvec3();
        let ratio = landed / total;
        assert!(ratio.min_element() > 0.3 && ratio.max_element() < 0.9, "{ratio}");
        let three = trace_surface_wave(&light, 5, 3, &surfaces);
        for pair in three.windows(2).filter(|p| p[0].ray() == p[1].ray()) {
            assert_eq!(pair[1].shell(), pair[0].shell() + 1);
            let drop = pair[1].radiant_intensity() / pair[0].radiant_intensity();
            assert!(drop.max_element() <= 1.0 && drop.min_element() > 0.0, "an albedo: {drop}");
        }
    }

    #[test]
    fn the_wave_is_deterministic_and_bounce_directions_are_cosine_distributed() {
        let scene = crate::scene::builtin("cornell").unwrap();
        let surfaces = SurfaceScene::new(&scene);
        let a = trace_surface_wave(&scene.light, 5, 2, &surfaces);
        assert_eq!(a, trace_surface_wave(&scene.light, 5, 2, &surfaces));
        // E[cos θ] of a cosine-distributed direction is 2/3; E[cos² θ] is 1/2.
        let n = Vec3::new(0.3, 0.9, -0.2).normalize();
        let cosines: Vec<f64> =
            (0..4096).map(|i| f64::from(cosine_direction(n, r2_point(i, 1)).dot(n))).collect();
        let mean = cosines.iter().sum::<f64>() / cosines.len() as f64;
        let mean2 = cosines.iter().map(|c| c * c).sum::<f64>() / cosines.len() as f64;
        assert!((mean - 2.0 / 3.0).abs() < 2e-3 && (mean2 - 0.5).abs() < 2e-3, "{mean} {mean2}");
        assert!(cosines.iter().all(|&c| c >= 0.0));
    }
}
