//! What a frame is asked to do, checked before any Vulkan object exists, so bad input
//! costs nothing and leaks nothing.
use serde::Serialize;

/// The seed's comparison rows (later issues add the indirect-shadow modes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Direct light from the spot only, with its shadow map.
    Direct,
    /// Direct plus the per-vertex VPL gather, without indirect shadows (V_ind = 1).
    IndirectNoShadows,
}

impl Mode {
    pub fn has_indirect(self) -> bool {
        self != Mode::Direct
    }
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Direct => "direct",
            Mode::IndirectNoShadows => "indirect-no-shadows",
        }
    }
}

/// Shadow-map size as a multiple of the screen (the seed: 0.5, 1, 2 or 3; default 3).
pub const SM_RATIOS: [f32; 4] = [0.5, 1.0, 2.0, 3.0];
pub const MAX_SCREEN: u32 = 8192;

/// A frame's parameters.
#[derive(Clone, Debug, Serialize)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub sm_ratio: f32,
    pub mode: Mode,
    /// VPL angle step `a` in degrees.
    pub angle: u32,
    /// VPLs per ray `K`.
    pub vpls_per_ray: u32,
    /// The seed computes all lighting per vertex; by default direct light is per fragment.
    pub direct_per_vertex: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: 1280,
            height: 720,
            sm_ratio: 3.0,
            mode: Mode::Direct,
            angle: 5,
            vpls_per_ray: 5,
            direct_per_vertex: false,
        }
    }
}

/// A problem with the user's input: one line that says what and how to fix it.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SettingsError {
    #[error("--width {0} and --height {1} must each be between 1 and {MAX_SCREEN}")]
    ScreenSize(u32, u32),
    #[error("--sm-ratio {0} is not one of 0.5, 1, 2, 3")]
    SmRatio(f32),
    #[error("--sm-ratio {ratio} gives a {w}x{h} shadow map, past this device's limit of {limit}: lower --sm-ratio or the resolution")]
    ShadowMapTooLarge { ratio: f32, w: u32, h: u32, limit: u32 },
    #[error("{0}")]
    Wave(#[from] crate::lightwave::vpl::WaveError),
}

impl RenderSettings {
    /// Checks everything that does not need the device.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let screen_ok = |v: u32| (1..=MAX_SCREEN).contains(&v);
        if !screen_ok(self.width) || !screen_ok(self.height) {
            return Err(SettingsError::ScreenSize(self.width, self.height));
        }
        if !SM_RATIOS.contains(&self.sm_ratio) {
            return Err(SettingsError::SmRatio(self.sm_ratio));
        }
        crate::lightwave::vpl::WaveParams::new(self.angle, self.vpls_per_ray, 1.0).validate()?;
        Ok(())
    }

    /// The shadow-map size: `sm_ratio` × the screen, at least 1×1.
    pub fn shadow_map_size(&self) -> (u32, u32) {
        let scale = |v: u32| ((v as f32 * self.sm_ratio).round() as u32).max(1);
        (scale(self.width), scale(self.height))
    }

    /// Checks the shadow-map size against the device's `maxImageDimension2D`.
    pub fn check_device_limit(&self, max_dimension: u32) -> Result<(), SettingsError> {
        let (w, h) = self.shadow_map_size();
        if w > max_dimension || h > max_dimension {
            return Err(SettingsError::ShadowMapTooLarge {
                ratio: self.sm_ratio,
                w,
                h,
                limit: max_dimension,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_shadow_map_is_three_times_the_screen() {
        assert_eq!(RenderSettings::default().shadow_map_size(), (3840, 2160));
    }

    #[test]
    fn bad_sizes_and_ratios_are_refused() {
        let bad = |f: fn(&mut RenderSettings)| {
            let mut s = RenderSettings::default();
            f(&mut s);
            s.validate().is_err()
        };
        assert!(bad(|s| s.width = 0));
        assert!(bad(|s| s.height = 100_000));
        assert!(bad(|s| s.sm_ratio = 1.5));
        assert!(bad(|s| s.angle = 7));
        assert!(!bad(|_| {}));
    }
}
