//! The path tracer: radiance arriving along a ray, and the picture built from it.
use super::camera::CameraRays;
use super::hdr::HdrImage;
use super::sampling::{cosine_direction, stratified, Rng};
use super::world::TruthScene;
use super::PathOptions;
use crate::scene::Camera;
use glam::Vec3;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::f32::consts::FRAC_1_PI;

/// Separates the pixels' random streams from the vertices' (see [`Rng::new`]).
const PIXEL_STREAM: u64 = 1;

impl TruthScene {
    /// Radiance arriving at `origin` from `dir` (unit), from the first surface hit before
    /// `t_max`: its direct light plus up to `bounces` further diffuse bounces.
    ///
    /// At each vertex of the path, next-event estimation: the spot's direct irradiance
    /// with a shadow ray (a point light cannot be hit by chance, so this is the only way
    /// its light enters). The path then continues in a cosine-weighted direction about
    /// the shading normal, for which BRDF × cos / pdf = (ρ/π)·cos / (cos/π) = ρ, so the
    /// throughput is just the product of the albedos. Exactly `bounces` bounces, no
    /// Russian roulette: the estimate for a given B has no termination noise.
    pub(super) fn incoming_radiance(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_max: f32,
        bounces: u32,
        rng: &mut Rng,
    ) -> Vec3 {
        let (mut origin, mut dir, mut t_max) = (origin, dir, t_max);
        let (mut throughput, mut radiance) = (Vec3::ONE, Vec3::ZERO);
        for depth in 0..=bounces {
            let Some(surface) = self.trace(origin, dir, t_max) else { break };
            let leave = self.leave(&surface);
            let direct = self.direct_irradiance(surface.position, surface.shading_normal, leave);
            radiance += throughput * surface.albedo * FRAC_1_PI * direct;
            throughput *= surface.albedo;
            if depth == bounces || throughput == Vec3::ZERO {
                break;
            }
            dir = cosine_direction(surface.shading_normal, rng.next_vec2());
            // Where the shading normal tilts from the plane, a direction can point into
            // the surface: that light would come from behind it, so it contributes none.
            if dir.dot(surface.geometric_normal) <= 0.0 {
                break;
            }
            (origin, t_max) = (leave, f32::INFINITY);
        }
        radiance
    }
}

/// Renders linear radiance (exposure 1) as the raster's camera sees it: `opts.spp`
/// jittered sub-pixel samples per pixel, `opts.bounces` indirect bounces, rows in
/// parallel. Pixels that hit nothing stay black. With `progress`, a bar on stderr.
pub fn render(
    ts: &TruthScene,
    camera: &Camera,
    width: u32,
    height: u32,
    opts: &PathOptions,
    progress: bool,
) -> HdrImage {
    assert!(opts.spp > 0, "at least one sample per pixel");
    let mut pixels = vec![Vec3::ZERO; width as usize * height as usize];
    if !pixels.is_empty() {
        let rays = CameraRays::new(camera, width, height);
        let bar = progress_bar(height, progress);
        pixels.par_chunks_mut(width as usize).enumerate().for_each(|(y, row)| {
            for (x, pixel) in row.iter_mut().enumerate() {
                *pixel = pixel_radiance(ts, &rays, x as u32, y as u32, opts);
            }
            bar.inc(1);
        });
        bar.finish_and_clear();
    }
    HdrImage { width, height, pixels }
}

/// The mean radiance of `opts.spp` stratified samples over pixel (x, y).
fn pixel_radiance(ts: &TruthScene, rays: &CameraRays, x: u32, y: u32, opts: &PathOptions) -> Vec3 {
    let mut rng = Rng::new(opts.seed, PIXEL_STREAM, (y as u64) << 32 | x as u64);
    let mut sum = Vec3::ZERO;
    for i in 0..opts.spp {
        let jitter = stratified(i, opts.spp, &mut rng);
        let ray = rays.ray(x as f32 + jitter.x, y as f32 + jitter.y);
        sum += ts.incoming_radiance(ray.origin, ray.dir, ray.t_max, opts.bounces, &mut rng);
    }
    sum / opts.spp as f32
}

/// One tick per row, on stderr; hidden unless asked for.
fn progress_bar(rows: u32, visible: bool) -> ProgressBar {
    if !visible {
        return ProgressBar::hidden();
    }
    let style = ProgressStyle::with_template(
        "{spinner} {elapsed_precise} [{wide_bar}] {pos}/{len} rows · about {eta} left",
    )
    .expect("a valid template")
    .progress_chars("=> ");
    ProgressBar::new(rows as u64).with_style(style)
}
