//! The flags several commands share, declared once so that `render`, `profile`, `memory`,
//! `view`, `bench` and `compare` spell, default and document them alike.
use super::AppError;
use crate::gpu::GpuOptions;
use crate::lightwave::settings::{
    GatherMethod, GatherSchedule, Mode, NearField, OutsideMap, RenderSettings, Visibility, Wave,
    DEFAULT_CUT_ERROR,
};

/// Which device runs the command, and whether the validation layer watches it.
#[derive(clap::Args, Debug, Clone)]
pub struct GpuArgs {
    /// Enable VK_LAYER_KHRONOS_validation with synchronization validation; any error
    /// makes the exit status 1.
    #[arg(long)]
    pub validate: bool,
    /// Pick the Vulkan device whose name contains this.
    #[arg(long)]
    pub device: Option<String>,
}

impl GpuArgs {
    /// The device options, with the ledger's budget (bytes) if there is one.
    pub fn options(&self, budget: Option<u64>) -> GpuOptions {
        GpuOptions { validate: self.validate, device_name: self.device.clone(), budget, ..Default::default() }
    }
}

/// A frame's configuration, every mode's parameters included, and the budget it must fit.
/// The mode itself is each command's own flag, since their defaults differ.
#[derive(clap::Args, Debug, Clone)]
pub struct FrameArgs {
    /// Refuse a configuration that needs more device memory than this: bytes, or KB/MB/GB
    /// (powers of 1000, 1 MB = 1,000,000 B) or KiB/MiB/GiB (powers of 1024,
    /// 1 MiB = 1,048,576 B).
    #[arg(long, allow_hyphen_values = true)]
    pub budget: Option<String>,
    /// Frame width (the viewer's window width).
    #[arg(long, default_value_t = 1280)]
    pub width: u32,
    #[arg(long, default_value_t = 720)]
    pub height: u32,
    /// Shadow-map size as a multiple of the screen: 0.5, 1, 2 or 3.
    #[arg(long, default_value_t = 3.0)]
    pub sm_ratio: f32,
    /// Where the VPLs sit: surface (the wave's rays traced into the scene; VPL k where a
    /// ray lands after k − 1 bounces, in the surface's colour) or volume (the thesis's
    /// shells in the air around the light).
    #[arg(long, value_enum, default_value_t = Wave::Surface)]
    pub wave: Wave,
    /// The surface wave's near field: on (light from surfaces nearer than d_min, 3% of
    /// the scene's diagonal, is traced per vertex where VPLs cannot resolve it) or off
    /// (VPLs only, clamped at d_min). No effect on the volume wave.
    #[arg(long, value_enum, default_value_t = NearField::On)]
    pub near_field: NearField,
    /// VPL angle step in degrees; must divide 90.
    #[arg(long, default_value_t = 5)]
    pub angle: u32,
    /// VPLs per ray, 1..=16: bounces of light for the surface wave, stacked shells for the
    /// volume wave.
    #[arg(long, default_value_t = 5)]
    pub vpls_per_ray: u32,
    /// Accurate mode: shadow maps from N randomly chosen VPLs, 0..=64 [default: 20].
    #[arg(long)]
    pub indirect_shadow_maps: Option<u32>,
    /// Integrated mode: in-between eyes (tests) between each pair of its five shadow VPLs, 0..=64 [default: 2].
    #[arg(long)]
    pub steps: Option<u32>,
    /// How shadow tests become visibility: the thesis's one V_ind per vertex (global), or
    /// per VPL from its nearest shadow-mapped VPL or in-between eye (clustered).
    #[arg(long, value_enum, default_value_t = Visibility::Global)]
    pub visibility: Visibility,
    /// The gather shader's schedule: auto (blocked on CPU devices, tiled on GPUs),
    /// tiled (shared-memory VPL tiles, one vertex per thread) or blocked (8 vertices per
    /// thread).
    #[arg(long, value_enum, default_value_t = GatherSchedule::Auto)]
    pub gather_schedule: GatherSchedule,
    /// How the gather sums each vertex's VPLs: full (every VPL, the thesis's) or cut (a
    /// light-tree cut per vertex, each cluster within --cut-error of the vertex's light).
    #[arg(long, value_enum, default_value_t = GatherMethod::Full)]
    pub gather: GatherMethod,
    /// With --gather cut: the error bound a cluster may keep, as a fraction of the
    /// vertex's light, above 0 and at most 1 [default: 0.006].
    #[arg(long)]
    pub cut_error: Option<f32>,
    /// What an indirect-shadow test outside its map's frustum counts as: lit (the thesis's
    /// clamp-to-border rule) or left out of the mean.
    #[arg(long, value_enum, default_value_t = OutsideMap::Lit)]
    pub outside_map: OutsideMap,
    /// Seed of the accurate mode's random VPL choice.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Evaluate direct light per vertex, as the thesis does (default: per fragment).
    #[arg(long)]
    pub direct_per_vertex: bool,
}

impl FrameArgs {
    /// Every parameter as given, for a viewer whose mode changes live: accurate's N and
    /// integrated's steps both stay meaningful there.
    pub fn settings(&self, mode: Mode) -> RenderSettings {
        let defaults = RenderSettings::default();
        RenderSettings {
            width: self.width,
            height: self.height,
            sm_ratio: self.sm_ratio,
            mode,
            wave: self.wave,
            near_field: self.near_field,
            angle: self.angle,
            vpls_per_ray: self.vpls_per_ray,
            direct_per_vertex: self.direct_per_vertex,
            indirect_shadow_maps: self.indirect_shadow_maps.unwrap_or(defaults.indirect_shadow_maps),
            steps: self.steps.unwrap_or(defaults.steps),
            seed: self.seed,
            visibility: self.visibility,
            gather_schedule: self.gather_schedule,
            outside_map: self.outside_map,
            gather: self.gather,
            cut_error: self.cut_error.unwrap_or(DEFAULT_CUT_ERROR),
        }
    }

    /// The settings of a command that renders one mode: a flag of another mode is refused
    /// rather than silently ignored.
    pub fn settings_for_one_mode(&self, mode: Mode) -> Result<RenderSettings, AppError> {
        if self.steps.is_some() && mode != Mode::Integrated {
            return Err(AppError::Input(format!(
                "--steps applies to --mode integrated only, not {} (remove it, or use --indirect-shadow-maps for accurate)",
                mode.as_str()
            )));
        }
        if self.indirect_shadow_maps.is_some() && mode != Mode::Accurate {
            return Err(AppError::Input(format!(
                "--indirect-shadow-maps applies to --mode accurate only, not {} (integrated always uses 5 maps)",
                mode.as_str()
            )));
        }
        if self.cut_error.is_some() && self.gather != GatherMethod::Cut {
            return Err(AppError::Input(cut_error_without_cut()));
        }
        Ok(self.settings(mode))
    }
}

/// The refusal of `--cut-error` where no cut gather would read it.
pub fn cut_error_without_cut() -> String {
    "--cut-error applies to --gather cut only (add --gather cut, or remove --cut-error)".to_string()
}
