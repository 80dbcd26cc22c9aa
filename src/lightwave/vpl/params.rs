//! The wave's parameters (a, K, the reach, λ, the power fraction) and why one is refused.
use super::MAX_VPLS_PER_RAY;

/// Every angle step that divides 90°, in the order the error message lists them.
pub const VALID_ANGLES: [u32; 12] = [1, 2, 3, 5, 6, 9, 10, 15, 18, 30, 45, 90];

/// Parameters of the wave (docs/rendering.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaveParams {
    /// a: the angle step in degrees; must divide 90 and be >= 1.
    pub angle_deg: u32,
    /// K: the number of shells, 1..=16.
    pub vpls_per_ray: u32,
    /// R > 0: radius of the outermost shell (metres).
    pub reach: f32,
    /// λ >= 0: exponential attenuation per shell (default 1).
    pub lambda: f32,
    /// Fraction of the light's power that the VPL set carries, in (0, 1] (default 0.5).
    pub power_fraction: f32,
}

impl WaveParams {
    /// Parameters with the default attenuation (λ = 1) and power fraction (0.5).
    pub fn new(angle_deg: u32, vpls_per_ray: u32, reach: f32) -> Self {
        Self { angle_deg, vpls_per_ray, reach, lambda: 1.0, power_fraction: 0.5 }
    }

    /// Checks every field; the error says what to change.
    pub fn validate(&self) -> Result<(), WaveError> {
        validate_angle(self.angle_deg)?;
        if !(1..=MAX_VPLS_PER_RAY).contains(&self.vpls_per_ray) {
            return Err(WaveError::VplsPerRayOutOfRange(self.vpls_per_ray));
        }
        // Written as positive tests so that NaN fails them too.
        if !(self.reach.is_finite() && self.reach > 0.0) {
            return Err(WaveError::ReachNotPositive(self.reach));
        }
        if !(self.lambda.is_finite() && self.lambda >= 0.0) {
            return Err(WaveError::LambdaNegative(self.lambda));
        }
        if !(self.power_fraction > 0.0 && self.power_fraction <= 1.0) {
            return Err(WaveError::PowerFractionOutOfRange(self.power_fraction));
        }
        Ok(())
    }

    /// The number of VPLs these parameters give.
    pub fn vpl_count(&self) -> usize {
        vpl_count(self.angle_deg, self.vpls_per_ray)
    }
}

/// Why a [`WaveParams`] was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WaveError {
    #[error("--angle 0 is not an angle step: use a whole number of degrees >= 1 that divides 90 (5 is the default)")]
    AngleZero,
    #[error("--angle {0} must divide 90 (try 1, 2, 3, 5, 6, 9, 10, 15, 18, 30, 45 or 90)")]
    AngleDoesNotDivide90(u32),
    #[error("--vpls-per-ray {0} is out of range: use 1 to 16 (5 is the default)")]
    VplsPerRayOutOfRange(u32),
    #[error("the wave's reach {0} must be a finite distance > 0 in metres (leave it out to use the distance to the scene's farthest corner)")]
    ReachNotPositive(f32),
    #[error(
        "--lambda {0} must be a finite number >= 0 (1 is the default; 0 gives every shell the same power)"
    )]
    LambdaNegative(f32),
    #[error("--power-fraction {0} must be in (0, 1] (0.5 is the default)")]
    PowerFractionOutOfRange(f32),
}

/// Rays per shell: the pole plus (90/a) rings of (360/a) azimuths.
pub fn rays_per_shell(angle_deg: u32) -> usize {
    ((90 / angle_deg) * (360 / angle_deg) + 1) as usize
}

/// K · ((90/a)·(360/a) + 1): the thesis's "Total #VPL's".
pub fn vpl_count(angle_deg: u32, vpls_per_ray: u32) -> usize {
    vpls_per_ray as usize * rays_per_shell(angle_deg)
}

/// Checks the angle step alone (the ray functions need nothing else).
pub fn validate_angle(angle_deg: u32) -> Result<(), WaveError> {
    match angle_deg {
        0 => Err(WaveError::AngleZero),
        a if 90 % a != 0 => Err(WaveError::AngleDoesNotDivide90(a)),
        _ => Ok(()),
    }
}

// These two guard invariants that input cannot break: `RenderSettings::validate` refuses
// a bad angle or K on every command, and `Renderer::new` / `update_inputs` refuse a scene
// or light whose reach is not a finite distance, each with a one-line error, before a
// wave is generated. A panic here is a bug in a caller, not a bad file.
pub(super) fn assert_valid_angle(angle_deg: u32) {
    if let Err(e) = validate_angle(angle_deg) {
        panic!("invalid wave angle: {e}");
    }
}

pub(super) fn assert_valid(params: &WaveParams) {
    if let Err(e) = params.validate() {
        panic!("invalid wave parameters: {e}");
    }
}
