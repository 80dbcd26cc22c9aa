//! Direct light from the spot: KHR_lights_punctual's intensity and angular falloff, the
//! inverse square law and Lambert's cosine, times a shadow ray's verdict.
use super::world::TruthScene;
use glam::Vec3;

impl TruthScene {
    /// Irradiance (W/m², rgb) at `x` with unit normal `n` straight from the spot, zero
    /// where anything lies between `shadow_origin` (x pushed off its surface) and the
    /// light. The geometry is taken at `x` itself, so the push does not bias it.
    pub(super) fn direct_irradiance(&self, x: Vec3, n: Vec3, shadow_origin: Vec3) -> Vec3 {
        let light = &self.light;
        let to_light = light.position - x;
        let distance2 = to_light.length_squared();
        if distance2 <= 0.0 {
            return Vec3::ZERO;
        }
        let l = to_light / distance2.sqrt();
        let cos = n.dot(l);
        let falloff = spot_falloff(light, -l);
        if cos <= 0.0 || falloff <= 0.0 || self.occluded(shadow_origin, light.position) {
            return Vec3::ZERO;
        }
        light.color * (light.intensity * falloff * cos / distance2)
    }
}

/// KHR_lights_punctual's angular falloff, written here from the extension's definition
/// (the squared linear ramp in cos θ from the outer cone to the inner one, the cones'
/// cosines at least 1e-3 apart) rather than taken from the scene module, whose falloff
/// the renderer's waves and gather use: the truth shares only the scene's data and its
/// BVH. `to_point` is the unit vector from the light to the lit point.
fn spot_falloff(light: &crate::scene::SpotLight, to_point: Vec3) -> f32 {
    let (cos_outer, cos_inner) = (light.outer_cone.cos(), light.inner_cone.cos());
    let ramp = (light.direction.dot(to_point) - cos_outer) / (cos_inner - cos_outer).max(1e-3);
    let t = ramp.clamp(0.0, 1.0);
    t * t
}
