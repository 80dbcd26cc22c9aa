//! The rays of the wave: the pole, then rings θ = a, 2a, …, 90° of 360/a azimuths each,
//! every ray standing for a cell of the hemisphere (its solid angle), and the indices
//! that find a ray or a VPL in the wave's order.
use super::params::assert_valid_angle;
use crate::scene::SpotLight;
use glam::Vec3;
use std::f64::consts::PI;

/// Index into [`rays`] of ring `ring` (θ = ring·a, 1-based) at azimuth step `step`
/// (φ = step·a, 0-based); the pole is index 0.
pub fn ray_index(angle_deg: u32, ring: u32, step: u32) -> usize {
    (1 + (ring - 1) * (360 / angle_deg) + step) as usize
}

/// Index into [`generate_wave`](super::generate_wave)'s output of shell `k` (1-based) on ray `ray`.
pub fn vpl_index(ray: usize, k: u32, vpls_per_ray: u32) -> usize {
    ray * vpls_per_ray as usize + (k - 1) as usize
}

/// One ray of the wave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Unit direction ω.
    pub direction: Vec3,
    /// ΔΩ: the solid angle of the cell this ray stands for (sr).
    pub solid_angle: f32,
    /// θ, from the light's axis (degrees).
    pub elevation_deg: u32,
    /// φ, around the axis from the frame's T (degrees).
    pub azimuth_deg: u32,
}

/// The orthonormal pair (T, B) around `axis` (unit) that φ is measured in, with
/// T × B = axis. T = normalize(axis × helper), helper = +Z unless the axis is within
/// ~25° of ±Z (where the cross product would lose precision), then +X. A fixed rule
/// keeps the wave, and so the integrated shadow VPLs, the same from run to run.
pub fn ray_frame(axis: Vec3) -> (Vec3, Vec3) {
    let helper = if axis.z.abs() > 0.9 { Vec3::X } else { Vec3::Z };
    let t = axis.cross(helper).normalize();
    (t, axis.cross(t))
}

/// ω(θ, φ) = cos θ·axis + sin θ·(cos φ·T + sin φ·B). Trigonometry in f64 so that the
/// ring angles hold to f32 precision.
fn ray_direction(axis: Vec3, (t, b): (Vec3, Vec3), theta_deg: u32, phi_deg: u32) -> Vec3 {
    let (st, ct) = f64::from(theta_deg).to_radians().sin_cos();
    let (sp, cp) = f64::from(phi_deg).to_radians().sin_cos();
    let side = t * cp as f32 + b * sp as f32;
    (axis * ct as f32 + side * st as f32).normalize()
}

/// The pole's cell: the cap θ ∈ [0, a/2], 2π(1 − cos(a/2)).
fn pole_solid_angle(angle_deg: u32) -> f32 {
    let half = f64::from(angle_deg).to_radians() / 2.0;
    (2.0 * PI * (1.0 - half.cos())) as f32
}

/// A ring cell: θ ± a/2 (clamped to the hemisphere) by φ ± a/2. Cells tile the
/// hemisphere, so the wave's power does not depend on the ray density and the pole
/// ray, which stands for a small cap, is not over-weighted.
fn ring_cell_solid_angle(theta_deg: u32, angle_deg: u32) -> f32 {
    let (theta, a) = (f64::from(theta_deg).to_radians(), f64::from(angle_deg).to_radians());
    let lo = (theta - a / 2.0).max(0.0);
    let hi = (theta + a / 2.0).min(PI / 2.0);
    ((lo.cos() - hi.cos()) * a) as f32
}

/// All rays of one shell: the pole first (θ = 0), then rings θ = a, 2a, …, 90°, each with
/// azimuths φ = 0, a, 2a, …
///
/// # Panics
/// If `angle_deg` is 0 or does not divide 90.
pub fn rays(light: &SpotLight, angle_deg: u32) -> Vec<Ray> {
    assert_valid_angle(angle_deg);
    let a = angle_deg;
    let axis = light.direction.normalize();
    let frame = ray_frame(axis);
    let pole = Ray { direction: axis, solid_angle: pole_solid_angle(a), elevation_deg: 0, azimuth_deg: 0 };
    let rings = (1..=90 / a).flat_map(|ring| {
        let theta = ring * a;
        let solid_angle = ring_cell_solid_angle(theta, a);
        (0..360 / a).map(move |step| Ray {
            direction: ray_direction(axis, frame, theta, step * a),
            solid_angle,
            elevation_deg: theta,
            azimuth_deg: step * a,
        })
    });
    std::iter::once(pole).chain(rings).collect()
}
