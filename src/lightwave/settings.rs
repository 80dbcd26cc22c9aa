//! What a frame is asked to do, checked before any Vulkan object exists, so bad input
//! costs nothing and leaks nothing.
use serde::Serialize;

/// The thesis's comparison rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Direct light from the spot only, with its shadow map.
    Direct,
    /// Direct plus the per-vertex VPL gather, without indirect shadows (V_ind = 1).
    IndirectNoShadows,
    /// Indirect shadows from N shadow maps of randomly chosen VPLs (one shadow each).
    Accurate,
    /// Indirect shadows from 5 maps of fixed VPLs, stepping between the 10 pairs.
    Integrated,
    /// Ground truth: every VPL's visibility to every vertex by a ray cast on the CPU.
    Reference,
}

/// Where the wave's VPLs sit (`--wave`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Wave {
    /// Ours: the wave's rays traced into the scene; VPL k where a ray lands after k − 1
    /// diffuse bounces, Lambertian, carrying the surfaces' colours (see surface_wave.rs).
    /// The default: it is the one that matches a path-traced truth.
    #[default]
    Surface,
    /// The thesis's: VPLs on shells in the air around the light, facing outward, with the
    /// "extended viewable range" (see vpl.rs).
    Volume,
}

impl Wave {
    pub fn as_str(self) -> &'static str {
        match self {
            Wave::Surface => "surface",
            Wave::Volume => "volume",
        }
    }
}

/// Whether the surface wave traces its near field (`--near-field`, see near_field.rs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum NearField {
    /// Light from surfaces nearer than d_min is traced per vertex, and VPLs there left
    /// out: the default, since the VPLs cannot resolve where two surfaces meet.
    #[default]
    On,
    /// VPLs only, clamped at d_min, as the gather alone computes.
    Off,
}

/// How the shadow tests become visibility (`--visibility`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Visibility {
    /// The thesis's: one V_ind per vertex, the mean of all its tests, times the whole gather.
    #[default]
    Global,
    /// Ours: each VPL takes the test of its nearest shadow-mapped VPL (accurate) or of
    /// its nearest in-between eye (integrated).
    Clustered,
}

/// The modes in the thesis's comparison order.
pub const ALL_MODES: [Mode; 4] = [Mode::Direct, Mode::IndirectNoShadows, Mode::Accurate, Mode::Integrated];

impl Mode {
    pub fn has_indirect(self) -> bool {
        self != Mode::Direct
    }
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Direct => "direct",
            Mode::IndirectNoShadows => "indirect-no-shadows",
            Mode::Accurate => "accurate",
            Mode::Integrated => "integrated",
            Mode::Reference => "reference",
        }
    }
    /// The method number the gather's pipeline is specialised for (`GATHER_VISIBILITY`).
    pub fn visibility_method(self) -> u32 {
        use super::interface::{VIS_ACCURATE, VIS_INTEGRATED, VIS_NONE};
        match self {
            Mode::Direct | Mode::IndirectNoShadows | Mode::Reference => VIS_NONE,
            Mode::Accurate => VIS_ACCURATE,
            Mode::Integrated => VIS_INTEGRATED,
        }
    }
    /// What the raster shades (`FrameUniforms.mode`): direct light alone, or with the
    /// gather's indirect light.
    pub fn raster_mode(self) -> u32 {
        use super::interface::{MODE_DIRECT, MODE_INDIRECT};
        if self.has_indirect() {
            MODE_INDIRECT
        } else {
            MODE_DIRECT
        }
    }
}

/// What a depth test outside a map's frustum counts as (`--outside-map`): the map knows
/// nothing there.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum OutsideMap {
    /// Lit, as a clamp-to-border shadow map answers: the thesis's implied rule.
    #[default]
    Lit,
    /// No answer: left out of the mean (V_ind = 1 when no test answers).
    LeftOut,
}

/// Which schedule of the gather shader runs (`--gather-schedule`); both compute the same
/// values (see shaders-glsl/gather.glsl).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum GatherSchedule {
    /// Blocked on CPU devices, tiled on GPUs.
    #[default]
    Auto,
    /// One thread per vertex, VPLs tiled through shared memory: for GPUs.
    Tiled,
    /// Eight vertices per thread, no barriers: for CPU devices such as lavapipe.
    Blocked,
}

/// How the gather sums a vertex's VPLs (`--gather`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum GatherMethod {
    /// Every VPL at every vertex: vertices × VPLs evaluations (the thesis's).
    #[default]
    Full,
    /// A cut through a light tree per vertex, each cluster's error bound under
    /// `--cut-error` of the vertex's light (lightcuts; see light_tree.rs).
    Cut,
}

impl GatherMethod {
    pub fn as_str(self) -> &'static str {
        match self {
            GatherMethod::Full => "full",
            GatherMethod::Cut => "cut",
        }
    }
}

/// `--cut-error`'s default: a cluster is split while its error bound exceeds 0.6% of the
/// vertex's estimated light. Walter et al. chose 2%, but each receiver's own bound lets
/// more clusters through right at it, and at 2% the cut's per-vertex error against the
/// full gather was 2.8–3.6% (`bench --gather`); at 0.6% it is 1.1–1.7%, under the 2%
/// this project holds the cut to.
pub const DEFAULT_CUT_ERROR: f32 = 0.006;

/// Shadow maps the integrated method always uses (the thesis's five).
pub const INTEGRATED_MAPS: u32 = 5;
/// Pairs of integrated maps: C(5, 2).
pub const INTEGRATED_PAIRS: u32 = 10;
/// Upper bound of `--indirect-shadow-maps` and `--steps` (the shader's map array size).
pub const MAX_INDIRECT_MAPS: u32 = super::interface::MAX_INDIRECT_MAPS;
pub const MAX_STEPS: u32 = 64;

/// Shadow-map size as a multiple of the screen (the thesis: 0.5, 1, 2 or 3; default 3).
pub const SM_RATIOS: [f32; 4] = [0.5, 1.0, 2.0, 3.0];
pub const MAX_SCREEN: u32 = 8192;

/// A frame's parameters.
#[derive(Clone, Debug, Serialize)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub sm_ratio: f32,
    pub mode: Mode,
    /// Where the VPLs sit: on the surfaces the wave's rays reach, or in the air.
    pub wave: Wave,
    /// The surface wave's traced near field (no effect on the volume wave).
    pub near_field: NearField,
    /// VPL angle step `a` in degrees.
    pub angle: u32,
    /// VPLs per ray `K`.
    pub vpls_per_ray: u32,
    /// The thesis computes all lighting per vertex; by default direct light is per fragment.
    pub direct_per_vertex: bool,
    /// Accurate: N shadow maps from random VPLs.
    pub indirect_shadow_maps: u32,
    /// Integrated: S in-between eyes (steps) between each pair of the five shadow VPLs.
    pub steps: u32,
    /// Seed of the accurate method's VPL choice (reproducible).
    pub seed: u64,
    pub visibility: Visibility,
    pub gather_schedule: GatherSchedule,
    pub outside_map: OutsideMap,
    /// Every VPL at every vertex, or a light-tree cut per vertex.
    pub gather: GatherMethod,
    /// The cut's error bound per cluster, relative to the vertex's light.
    pub cut_error: f32,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: 1280,
            height: 720,
            sm_ratio: 3.0,
            mode: Mode::Direct,
            wave: Wave::Surface,
            near_field: NearField::On,
            angle: 5,
            vpls_per_ray: 5,
            direct_per_vertex: false,
            indirect_shadow_maps: 20,
            steps: 2,
            seed: 1,
            visibility: Visibility::Global,
            gather_schedule: GatherSchedule::Auto,
            outside_map: OutsideMap::Lit,
            gather: GatherMethod::Full,
            cut_error: DEFAULT_CUT_ERROR,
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
    #[error("--indirect-shadow-maps {0} is out of range: use 0..={MAX_INDIRECT_MAPS}")]
    ShadowMapCount(u32),
    #[error("--steps {0} is out of range: use 0..={MAX_STEPS}")]
    Steps(u32),
    #[error("--cut-error {0} is out of range: use a fraction above 0 and at most 1 (0.02: each cluster within 2% of a vertex's light)")]
    CutError(f32),
    #[error("{0}")]
    Wave(#[from] crate::lightwave::vpl::WaveError),
}

impl RenderSettings {
    /// Whether frames trace and gather the near field: the surface wave's, with
    /// indirect light, unless `--near-field off`.
    pub fn uses_near_field(&self) -> bool {
        self.wave == Wave::Surface && self.near_field == NearField::On && self.mode.has_indirect()
    }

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
        if self.indirect_shadow_maps > MAX_INDIRECT_MAPS {
            return Err(SettingsError::ShadowMapCount(self.indirect_shadow_maps));
        }
        if self.steps > MAX_STEPS {
            return Err(SettingsError::Steps(self.steps));
        }
        if !(self.cut_error > 0.0 && self.cut_error <= 1.0) {
            return Err(SettingsError::CutError(self.cut_error));
        }
        Ok(())
    }

    /// Indirect shadow maps this mode renders (besides the direct one).
    pub fn indirect_map_count(&self) -> u32 {
        match self.mode {
            Mode::Accurate => self.indirect_shadow_maps,
            Mode::Integrated => INTEGRATED_MAPS,
            Mode::Direct | Mode::IndirectNoShadows | Mode::Reference => 0,
        }
    }

    /// All shadow maps: the direct one plus the indirect ones (the thesis's 21 and 6).
    pub fn shadow_map_count(&self) -> u32 {
        1 + self.indirect_map_count()
    }

    /// Indirect shadows per vertex: N for accurate, (S + 2)·10 for integrated.
    pub fn num_indirect_shadows(&self) -> u32 {
        match self.mode {
            Mode::Accurate => self.indirect_shadow_maps,
            Mode::Integrated => (self.steps + 2) * INTEGRATED_PAIRS,
            Mode::Direct | Mode::IndirectNoShadows | Mode::Reference => 0,
        }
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
        assert!(bad(|s| s.indirect_shadow_maps = 65));
        assert!(bad(|s| s.cut_error = 0.0));
        assert!(bad(|s| s.cut_error = f32::NAN));
        assert!(bad(|s| s.cut_error = 1.5));
        assert!(bad(|s| s.steps = 65));
        assert!(!bad(|_| {}));
    }

    #[test]
    fn shadow_counts_follow_the_seed() {
        let with = |mode, steps| RenderSettings { mode, steps, ..Default::default() };
        assert_eq!(with(Mode::Accurate, 2).shadow_map_count(), 21);
        assert_eq!(with(Mode::Integrated, 2).shadow_map_count(), 6);
        for (s, shadows) in [(2, 40), (4, 60), (6, 80), (10, 120)] {
            assert_eq!(with(Mode::Integrated, s).num_indirect_shadows(), shadows);
        }
        assert_eq!(with(Mode::Accurate, 2).num_indirect_shadows(), 20);
        assert_eq!(with(Mode::IndirectNoShadows, 2).num_indirect_shadows(), 0);
    }
}
