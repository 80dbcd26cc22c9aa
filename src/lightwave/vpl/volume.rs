//! The thesis's volume wave: K VPLs on logarithmically spaced shells along every ray,
//! sharing the light's power in the ray's cell by an exponential drop per shell.
use super::params::{assert_valid, WaveParams};
use super::rays::{rays, Ray};
use super::{Vpl, OBLIQUITY_INTEGRAL};
use crate::scene::SpotLight;
use glam::{DVec3, Vec3};

/// r_k = R ln(1+k)/ln(1+K): shells crowd near the light, where the wave is densest,
/// and the outermost one (k = K) lies exactly at R.
pub fn shell_radius(k: u32, vpls_per_ray: u32, reach: f32) -> f32 {
    reach * ((1.0 + k as f32).ln() / (1.0 + vpls_per_ray as f32).ln())
}

/// w_k = exp(−λ(k−1)): the thesis's exponential drop in intensity per shell.
pub fn shell_weight(k: u32, lambda: f32) -> f32 {
    (-lambda * (k as f32 - 1.0)).exp()
}

/// w_k / Σ w for k = 1..=K, so that the shells of one ray share its power exactly.
fn shell_shares(vpls_per_ray: u32, lambda: f32) -> Vec<f32> {
    let weights: Vec<f32> = (1..=vpls_per_ray).map(|k| shell_weight(k, lambda)).collect();
    let total: f32 = weights.iter().sum();
    weights.iter().map(|w| w / total).collect()
}

/// The light's power in the ray's cell: I·color·S(ω)·ΔΩ (W).
pub fn ray_power(light: &SpotLight, ray: &Ray) -> Vec3 {
    light.color * (light.intensity * light.angular_falloff(ray.direction) * ray.solid_angle)
}

/// The light's power, discretised over the wave's cells: Σ_rays I·color·S(ω)·ΔΩ (W).
/// Summed in f64 so that it is the exact total that [`generate_wave`] distributes.
pub fn light_power(light: &SpotLight, angle_deg: u32) -> Vec3 {
    let rays = rays(light, angle_deg);
    rays.iter().map(|r| ray_power(light, r).as_dvec3()).sum::<DVec3>().as_vec3()
}

/// The VPLs, ray-major: all K shells of ray 0, then ray 1, …
///
/// VPL power P_v = f·I·color·S(ω)·ΔΩ·w_k/Σw, so Σ P_v = f·[`light_power`]. The VPL emits
/// I₀·O(χ), whose integral over the sphere is 2π·I₀; storing I₀ = P_v/2π conserves energy.
///
/// # Panics
/// If `params` do not [validate](WaveParams::validate).
pub fn generate_wave(light: &SpotLight, params: &WaveParams) -> Vec<Vpl> {
    assert_valid(params);
    let k_count = params.vpls_per_ray;
    let shares = shell_shares(k_count, params.lambda);
    let rays = rays(light, params.angle_deg);
    let mut vpls = Vec::with_capacity(params.vpl_count());
    for (index, ray) in rays.iter().enumerate() {
        let intensity = ray_power(light, ray) * (params.power_fraction / OBLIQUITY_INTEGRAL);
        for (k, share) in (1..=k_count).zip(&shares) {
            let position = light.position + ray.direction * shell_radius(k, k_count, params.reach);
            vpls.push(Vpl::new(position, ray.direction, intensity * *share, k, index));
        }
    }
    vpls
}
