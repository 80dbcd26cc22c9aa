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
        // The falloff is scene data (glTF's definition), not the renderer's gather.
        let falloff = light.angular_falloff(-l);
        if cos <= 0.0 || falloff <= 0.0 || self.occluded(shadow_origin, light.position) {
            return Vec3::ZERO;
        }
        light.color * (light.intensity * falloff * cos / distance2)
    }
}
