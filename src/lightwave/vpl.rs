//! The wave of virtual point lights (the thesis's "Implementation Specifics — VPL
//! Organization").
//!
//! Rays leave the primary spot light over the hemisphere around its axis: the pole ray,
//! then elevation rings θ = a, 2a, …, 90° each with 360/a azimuths. Along every ray sit K
//! VPLs on logarithmically spaced shells, so the set reads as wave fronts spreading from
//! the light (Huygens: every point of a front is a secondary source). Each VPL faces
//! outward along its ray and emits with the thesis's "extended viewable range", the
//! obliquity factor O(χ) = (1 + cos χ)/2 over the whole sphere.
//!
//! Pure math, no Vulkan: the renderer uploads [`Vpl`]s as a std430 storage buffer, and
//! `wave::WaveCache` keeps it from redoing the work while the light is still.
//!
//! This file holds the VPL itself ([`Vpl`], its [`Lobe`]); the wave is built in steps,
//! one file each: `params` (a, K, the reach, checked), `rays` (the rays and their
//! cells), `volume` (the thesis's volume wave: shells along every ray) and `integrated`
//! (the five VPLs of the integrated method's shadows). The surface wave, which shares
//! the rays, is `surface_wave`.
mod integrated;
mod params;
mod rays;
#[cfg(test)]
mod tests;
mod volume;

pub use integrated::{
    in_between_vpls, integrated_shadow_vpls, integrated_shadow_vpls_among, INTEGRATED_SHELL,
};
pub use params::{rays_per_shell, validate_angle, vpl_count, WaveError, WaveParams, VALID_ANGLES};
pub use rays::{ray_frame, ray_index, rays, vpl_index, Ray};
pub use volume::{generate_wave, light_power, ray_power, shell_radius, shell_weight};

use glam::Vec3;

/// The largest K the shaders are sized for.
pub const MAX_VPLS_PER_RAY: u32 = 16;

/// ∫ over the sphere of O(χ) = (1 + cos χ)/2, in steradians. A VPL that emits
/// I₀·O(χ) radiates I₀ times this, so dividing a VPL's power by it conserves energy.
pub const OBLIQUITY_INTEGRAL: f32 = 2.0 * std::f32::consts::PI;

/// How a VPL spreads its light over directions: the emission is I₀·max(0, a + b·cos χ),
/// χ from the VPL's normal. Stored per VPL (in `intensity.w`), so one gather serves both
/// waves with no branch: the lobe is two multiply-adds either way.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lobe {
    /// The thesis's "extended viewable range" of a free-floating VPL: (1 + cos χ)/2
    /// over the whole sphere (a = b = ½).
    Obliquity,
    /// A diffuse surface's: cos θ over the hemisphere its normal faces (a = 0, b = 1).
    Lambertian,
}

impl Lobe {
    /// The value stored in `Vpl::intensity[3]`, which the shaders read as w in
    /// a = (1 − w)/2, b = (1 + w)/2.
    fn code(self) -> f32 {
        match self {
            Lobe::Obliquity => 0.0,
            Lobe::Lambertian => 1.0,
        }
    }
    /// ∫ of the lobe over the sphere (sr): 2π for the obliquity, π for cos θ. A VPL of
    /// power P stores I₀ = P / this, which conserves energy.
    pub fn integral(self) -> f32 {
        match self {
            Lobe::Obliquity => OBLIQUITY_INTEGRAL,
            Lobe::Lambertian => std::f32::consts::PI,
        }
    }
}

/// GPU-ready layout (std430): 3 vec4 per VPL, 48 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vpl {
    /// xyz; w = shell index k (1..=K) as f32 (for the surface wave: the bounce).
    pub position: [f32; 4],
    /// xyz = unit normal: the ray direction ω (outward) for the volume wave, the surface's
    /// normal for the surface wave; w = ray index as f32.
    pub normal: [f32; 4],
    /// rgb = radiant intensity at χ = 0 in W/sr (power / the lobe's integral); w = the
    /// lobe's code (0 obliquity, 1 Lambertian).
    pub intensity: [f32; 4],
}

impl Vpl {
    /// A volume-wave VPL: it faces along its ray and emits through the obliquity.
    pub fn new(position: Vec3, direction: Vec3, radiant_intensity: Vec3, shell: u32, ray: usize) -> Self {
        Self::with_lobe(position, direction, radiant_intensity, shell, ray, Lobe::Obliquity)
    }

    /// A VPL with any lobe (the surface wave's are [`Lobe::Lambertian`]).
    pub fn with_lobe(
        position: Vec3,
        normal: Vec3,
        radiant_intensity: Vec3,
        shell: u32,
        ray: usize,
        lobe: Lobe,
    ) -> Self {
        Self {
            position: position.extend(shell as f32).to_array(),
            normal: normal.extend(ray as f32).to_array(),
            intensity: radiant_intensity.extend(lobe.code()).to_array(),
        }
    }

    pub fn lobe(&self) -> Lobe {
        if self.intensity[3] == 0.0 {
            Lobe::Obliquity
        } else {
            Lobe::Lambertian
        }
    }

    /// The emission factor at angle χ from the normal: (1 + cos χ)/2 or max(0, cos χ),
    /// as the shaders compute it from the stored code.
    pub fn emission(&self, cos_chi: f32) -> f32 {
        let w = self.intensity[3];
        (0.5 * (1.0 - w) + 0.5 * (1.0 + w) * cos_chi).max(0.0)
    }
    pub fn position(&self) -> Vec3 {
        Vec3::from_slice(&self.position[..3])
    }
    /// The VPL's normal: the outward ray direction ω (volume) or the surface's normal.
    pub fn direction(&self) -> Vec3 {
        Vec3::from_slice(&self.normal[..3])
    }
    /// Radiant intensity at χ = 0 (W/sr); at angle χ it is this times O(χ).
    pub fn radiant_intensity(&self) -> Vec3 {
        Vec3::from_slice(&self.intensity[..3])
    }
    /// Total power radiated over the sphere (W).
    pub fn power(&self) -> Vec3 {
        self.radiant_intensity() * self.lobe().integral()
    }
    pub fn shell(&self) -> u32 {
        self.position[3] as u32
    }
    pub fn ray(&self) -> usize {
        self.normal[3] as usize
    }
}

/// The thesis's extended viewable range: (1 + cos χ)/2, 1 straight ahead, 0 straight behind.
pub fn obliquity(cos_chi: f32) -> f32 {
    0.5 * (1.0 + cos_chi)
}
