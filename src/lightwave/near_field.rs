//! The near field of the surface wave: the indirect light a vertex gets from surfaces
//! closer than d_min, traced instead of gathered.
//!
//! Why: VPLs are point samples of the lit surfaces, a few centimetres apart. A vertex at
//! the foot of a box or of a wall sees the lit floor fill half its hemisphere, and most
//! of that light comes from the floor's first centimetres, closer than any VPL. The
//! gather cannot resolve it (and the d_min clamp, which keeps a VPL next to a surface
//! from flooding it with 1/d² light, dims it further), so measured against the path
//! tracer those vertices got a tenth of their indirect light and held 90% of the
//! per-vertex error. The thesis names it among its limitations: "singularities at
//! boundary edges".
//!
//! The fix splits the hemisphere by distance, so nothing is counted twice:
//! - *near* (d < d_min): per vertex, [`NEAR_FIELD_RAYS`] cosine-distributed rays are
//!   traced once, when the geometry changes (not when the light moves). A ray that lands
//!   within d_min keeps the landing as a *near sample*: its point, normal and albedo. Each
//!   frame, the gather adds (1/N) Σ ρ·E_direct·V_direct over the vertex's samples, with
//!   V_direct from the direct shadow map: with pdf cos/π, each sample estimates π·L and L
//!   = ρ/π·E_direct for a Lambertian surface lit by the spot. One bounce: near-field light
//!   that bounced twice is left out, a small share (the second bounce of a 2 cm strip).
//! - *far* (d ≥ d_min): the VPLs, as before, but a VPL nearer than d_min gives nothing
//!   (it lies in the traced region) and, beyond it, the clamp never applies.
//!
//! Measured on the Cornell box with exact visibility, this takes the per-vertex relative
//! RMSE against the path tracer from 0.19 to about 0.06 (docs/truth.md).
//!
//! The rays are the same R2 point set at every vertex, in the frame of its normal, so
//! vertices on one wall share directions: their errors are alike and the interpolated
//! picture stays smooth instead of blotchy.
use super::ground_truth::{blocked, inward_directions, ray_epsilon};
use super::settings::{OutsideMap, RenderSettings};
use super::surface_wave::{cosine_direction, r2_point, SurfaceScene};
use super::visibility::{self, DepthMap, Test};
use crate::scene::{Scene, SpotLight};
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3, Vec4};
use rayon::prelude::*;
use std::time::Instant;

/// Rays per vertex: 32 brings the error within 0.005 of 128 rays (measured on the Cornell
/// box), at 1.7 near samples a vertex there.
pub const NEAR_FIELD_RAYS: u32 = 32;

/// Room for near samples per vertex in the GPU buffer. The Cornell box needs 1.7 at 32
/// rays; a denser clutter that needs more is traced with fewer rays until it fits (see
/// [`trace_to_fit`]), so the buffer's size is known before any tracing.
pub const SAMPLES_PER_VERTEX: u64 = 4;

/// One near sample as the gather reads it (`NearSample` in gather.glsl, std430): where
/// the ray landed, lifted off the surface towards the vertex; the surface's albedo as
/// RGBA8 (`unpackUnorm4x8` reads it); and its normal, facing the vertex. 32 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct NearSample {
    position: [f32; 3],
    albedo: u32,
    normal: [f32; 4],
}

impl NearSample {
    pub fn new(point: Vec3, normal: Vec3, albedo: Vec3) -> Self {
        NearSample {
            position: point.to_array(),
            albedo: pack_unorm4x8(albedo.extend(1.0)),
            normal: normal.extend(0.0).to_array(),
        }
    }
    pub fn position(&self) -> Vec3 {
        Vec3::from_array(self.position)
    }
    pub fn normal(&self) -> Vec3 {
        Vec4::from_array(self.normal).truncate()
    }
    /// The albedo as the GPU reads it: quantised to 8 bits a channel.
    pub fn albedo(&self) -> Vec3 {
        Vec3::new(channel(self.albedo, 0), channel(self.albedo, 1), channel(self.albedo, 2))
    }
}

/// GLSL's packUnorm4x8: round(clamp(c, 0, 1) · 255), x in the low byte.
fn pack_unorm4x8(c: Vec4) -> u32 {
    c.to_array()
        .iter()
        .enumerate()
        .map(|(i, v)| ((v.clamp(0.0, 1.0) * 255.0).round() as u32) << (8 * i))
        .sum()
}

fn channel(bits: u32, i: u32) -> f32 {
    ((bits >> (8 * i)) & 0xff) as f32 / 255.0
}

/// Every vertex's near samples: vertex v's are `samples[first..first + count]` with
/// `[first, count] = ranges[v]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NearField {
    pub ranges: Vec<[u32; 2]>,
    pub samples: Vec<NearSample>,
    /// Rays traced per vertex: each sample weighs 1 / this.
    pub rays_per_vertex: u32,
}

impl NearField {
    /// The weight of one sample (0 for an empty field, which adds nothing).
    pub fn weight(&self) -> f32 {
        if self.rays_per_vertex == 0 {
            0.0
        } else {
            1.0 / self.rays_per_vertex as f32
        }
    }
}

/// How many near samples the GPU buffer holds for `settings` (at least one: a storage
/// buffer cannot be empty).
pub fn sample_capacity(settings: &RenderSettings, vertex_count: usize) -> u64 {
    if settings.uses_near_field() {
        (vertex_count as u64 * SAMPLES_PER_VERTEX).max(1)
    } else {
        1
    }
}

/// Vertex ranges the GPU buffer holds (one per vertex, or one placeholder when off).
pub fn range_capacity(settings: &RenderSettings, vertex_count: usize) -> u64 {
    if settings.uses_near_field() {
        (vertex_count as u64).max(1)
    } else {
        1
    }
}

/// The near field of every vertex of `surfaces`' mesh, with `rays` rays each, keeping
/// landings closer than `radius`.
pub fn trace_near_field(surfaces: &SurfaceScene, radius: f32, rays: u32) -> NearField {
    let mesh = surfaces.mesh();
    let epsilon = ray_epsilon(mesh);
    let inward = inward_directions(mesh, &mesh.positions);
    let per_vertex: Vec<Vec<NearSample>> = (0..mesh.vertex_count())
        .into_par_iter()
        .map(|v| {
            let n = mesh.normals[v].normalize_or_zero();
            // Off the surface and into one of the vertex's own triangles, as the exact
            // visibility's rays start: a vertex on the edge where a wall meets the floor
            // must neither hit its own surface nor slip through the other.
            let origin = mesh.positions[v] + (n + inward[v]) * epsilon;
            near_samples_of(surfaces, origin, n, radius, rays)
        })
        .collect();
    let mut field = NearField { rays_per_vertex: rays, ..Default::default() };
    for samples in per_vertex {
        field.ranges.push([field.samples.len() as u32, samples.len() as u32]);
        field.samples.extend(samples);
    }
    field
}

fn near_samples_of(
    surfaces: &SurfaceScene,
    origin: Vec3,
    n: Vec3,
    radius: f32,
    rays: u32,
) -> Vec<NearSample> {
    if n == Vec3::ZERO {
        return Vec::new(); // a vertex without a normal has no hemisphere
    }
    (0..rays as usize)
        .filter_map(|i| {
            let dir = cosine_direction(n, r2_point(i, 0));
            let landing = surfaces.land(origin, dir, radius)?;
            Some(NearSample::new(landing.point, landing.normal, landing.albedo))
        })
        .collect()
}

/// [`trace_near_field`] with [`NEAR_FIELD_RAYS`], halving the rays until the samples fit
/// `capacity`. With one ray a vertex there is at most one sample each, so a capacity of
/// one per vertex always fits.
pub fn trace_to_fit(surfaces: &SurfaceScene, radius: f32, capacity: u64) -> NearField {
    let mut rays = NEAR_FIELD_RAYS;
    loop {
        let field = trace_near_field(surfaces, radius, rays);
        if field.samples.len() as u64 <= capacity || rays == 1 {
            return field;
        }
        rays /= 2;
    }
}

/// The near field's irradiance at every vertex (rgb, W/m²), with each sample's direct
/// light shadowed by `direct_visibility(sample)` in [0, 1]: the CPU side of what the
/// gather adds.
pub fn near_irradiance(
    field: &NearField,
    light: &SpotLight,
    direct_visibility: impl Fn(&NearSample) -> f32 + Sync,
) -> Vec<Vec3> {
    let weight = field.weight();
    field
        .ranges
        .par_iter()
        .map(|&[first, count]| {
            let samples = &field.samples[first as usize..(first + count) as usize];
            let sum: Vec3 = samples
                .iter()
                .map(|s| {
                    let (p, n) = (s.position(), s.normal());
                    s.albedo() * super::reference::direct_irradiance(light, p, n) * direct_visibility(s)
                })
                .sum();
            sum * weight
        })
        .collect()
}

/// [`near_irradiance`] with exact direct visibility, by a shadow ray to the light: the
/// reference mode's near field.
pub fn near_irradiance_exact(field: &NearField, surfaces: &SurfaceScene, light: &SpotLight) -> Vec<Vec3> {
    let epsilon = ray_epsilon(surfaces.mesh());
    let lit = |s: &NearSample| !blocked(surfaces.bvh(), s.position(), light.position, epsilon);
    near_irradiance(field, light, |s| if lit(s) { 1.0 } else { 0.0 })
}

/// The near field's shadow test on the CPU, as gather.glsl's `near_sample_visibility`
/// makes it on `direct` (the spot's shadow map read back): one nearest-texel test from
/// the sample's normal-offset position; behind the map's eye unlit, outside it lit.
/// `Ambiguous` where rounding could tip the GPU's answer either way.
pub fn sample_test(direct: &DepthMap, sample: &NearSample) -> Test {
    match visibility::project(direct, sample.position(), sample.normal()) {
        None => Test::Shadowed,
        Some((uv, z)) => visibility::depth_test(direct, uv, z).under(OutsideMap::Lit),
    }
}

/// The least and the most near-field irradiance per vertex the gather may compute on
/// `direct`: an ambiguous test counts unlit in the first, lit in the second.
pub fn near_irradiance_bounds(field: &NearField, light: &SpotLight, direct: &DepthMap) -> Vec<(Vec3, Vec3)> {
    let answer = |s: &NearSample, ambiguous: f32| match sample_test(direct, s) {
        Test::Lit => 1.0,
        Test::Ambiguous => ambiguous,
        Test::Shadowed | Test::Unanswered => 0.0,
    };
    let lo = near_irradiance(field, light, |s| answer(s, 0.0));
    let hi = near_irradiance(field, light, |s| answer(s, 1.0));
    lo.into_iter().zip(hi).collect()
}

/// The last near field and the object poses it was traced for: it depends on the
/// geometry alone, so a light that moves reuses it.
#[derive(Default)]
pub struct NearFieldCache {
    traced_for: Option<Vec<Mat4>>,
    field: NearField,
    /// Bumped on every trace, so that each frame slot can tell a stale upload.
    pub generation: u64,
    /// CPU time of the last trace (ms); the hierarchy is the surface wave's, built there.
    pub last_cpu_ms: f64,
}

impl NearFieldCache {
    /// The near field of `scene` as its objects are now, traced through `surfaces` (the
    /// same snapshot), and whether this call traced it.
    pub fn get(
        &mut self,
        scene: &Scene,
        surfaces: &SurfaceScene,
        radius: f32,
        capacity: u64,
    ) -> (&NearField, bool) {
        let poses: Vec<Mat4> = scene.objects.iter().map(|o| o.transform).collect();
        let stale = self.traced_for.as_ref() != Some(&poses);
        if stale {
            let started = Instant::now();
            self.field = trace_to_fit(surfaces, radius, capacity);
            self.traced_for = Some(poses);
            self.generation += 1;
            self.last_cpu_ms = started.elapsed().as_secs_f64() * 1e3;
        }
        (&self.field, stale)
    }

    pub fn field(&self) -> &NearField {
        &self.field
    }
}

#[cfg(test)]
mod tests;
