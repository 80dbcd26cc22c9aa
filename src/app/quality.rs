//! `lightwave compare`: one view in every mode, scored against a truth (`--truth`).
//!
//! - `--truth vpl` (the default): against the exact-visibility reference of the same
//!   wave. Every mode renders the same view with the same VPLs; the reference (`--mode
//!   reference`) replaces the GPU gather with the CPU's ray-cast one, so the differences
//!   are the visibility approximations alone.
//! - `--truth path`: against an independent CPU path tracer ([`crate::truth`]), for every
//!   mode of both waves. This judges the whole light model, not only visibility; each
//!   row keeps its error against its own wave's VPL reference beside it, as the yardstick
//!   of the visibility approximations. The truth is written as `truth.png` and, linear,
//!   as `truth.pfm`, so others can score against it too.
//!
//! Written into `--out`:
//! - `grid.png`: the frames, labelled;
//! - `heat/<mode>.png` and `heatmaps.png`: each mode's per-pixel FLIP error against the
//!   reference (black 0 → yellow 1);
//! - `table.md`, `table.csv`: cost, memory and error per mode;
//! - `plot.png`: cost against error.
//!
//! Errors: RMSE and PSNR on the 8-bit sRGB frames (the renderer reads back only those),
//! FLIP ([`crate::truth::flip`]) on the same, and the relative RMSE of the per-vertex indirect
//! irradiance V·E_ind (read back from the renderer), which isolates the indirect light
//! from rasterization and from the direct light that all modes share.
//!
//! This file holds the flags and the run, in order: `modes` (what is compared, and its
//! names), `measure` (render and time each), `scores` (the errors), `output` (the
//! files), `truth` (the path-traced truth) and `plot`.
mod measure;
mod modes;
mod output;
mod plot;
mod scores;
mod truth;

pub use modes::{slug, variants};
pub use scores::{relative_rmse, Yardstick};

use super::flags::GpuArgs;
use super::session::{load_scene_args, SceneArgs};
use super::AppError;
use crate::gpu::Gpu;
use crate::lightwave::settings::{GatherMethod, RenderSettings, Wave, DEFAULT_CUT_ERROR};
use std::path::PathBuf;

#[derive(clap::Args, Debug, Clone)]
pub struct CompareArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Frame width [default: 640, or 320 with --quick].
    #[arg(long)]
    pub width: Option<u32>,
    /// Frame height [default: 360, or 180 with --quick].
    #[arg(long)]
    pub height: Option<u32>,
    /// Shadow-map size as a multiple of the screen: 0.5, 1, 2 or 3.
    #[arg(long, default_value_t = 2.0)]
    pub sm_ratio: f32,
    /// Folder to write into (created if missing).
    #[arg(long, default_value = "cmp")]
    pub out: PathBuf,
    /// What every mode is scored against: vpl (the same wave's VPLs with exact ray-cast
    /// visibility: the visibility approximations alone) or path (an independent CPU path
    /// tracer: the whole light model, for every mode of both waves).
    #[arg(long, value_enum, default_value_t = Truth::Vpl)]
    pub truth: Truth,
    /// The wave compared with --truth vpl (--truth path compares both).
    #[arg(long, value_enum)]
    pub wave: Option<Wave>,
    /// --truth path: the diffuse bounces the path tracer follows (1 = direct light plus
    /// one bounce), 1..=16 [default: 1].
    #[arg(long)]
    pub bounces: Option<u32>,
    /// --truth path: paths per pixel, 1..=65536 [default: 16].
    #[arg(long)]
    pub spp: Option<u32>,
    /// --truth path: cosine-distributed rays per vertex for the per-vertex truth,
    /// 1..=65536 [default: 1024].
    #[arg(long)]
    pub vertex_samples: Option<u32>,
    /// VPL angle step in degrees; must divide 90.
    #[arg(long, default_value_t = 5)]
    pub angle: u32,
    /// VPLs per ray, 1..=16 [default: 5; for the surface wave against --truth path,
    /// --bounces, so that both follow the same number of bounces].
    #[arg(long)]
    pub vpls_per_ray: Option<u32>,
    /// Seed of the accurate modes' random VPL choice.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Frames timed per GPU mode after the first (the cost is the median of all). Each
    /// redoes the shadow maps and the gather, as a frame in which the light moved.
    #[arg(long, default_value_t = 3)]
    pub frames: u32,
    /// How every compared mode's gather sums its VPLs: full (every VPL, the thesis's) or
    /// cut (a light-tree cut per vertex within --cut-error); the truth is unaffected.
    #[arg(long, value_enum, default_value_t = GatherMethod::Full)]
    pub gather: GatherMethod,
    /// With --gather cut: the error bound a cluster may keep, as a fraction of the
    /// vertex's light, above 0 and at most 1 [default: 0.006].
    #[arg(long)]
    pub cut_error: Option<f32>,
    #[command(flatten)]
    pub gpu: GpuArgs,
    /// Fewer modes (N = 5, S = 2 and their clustered twins) and a smaller default frame.
    #[arg(long)]
    pub quick: bool,
}

/// What `compare` scores against (`--truth`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Truth {
    /// The same VPLs with exact visibility, ray-cast on the CPU.
    Vpl,
    /// An independent CPU path tracer.
    Path,
}

impl CompareArgs {
    /// The waves compared: both against the path tracer, one against its VPL reference.
    fn waves(&self) -> Vec<Wave> {
        match self.truth {
            Truth::Path => vec![Wave::Surface, Wave::Volume],
            Truth::Vpl => vec![self.wave.unwrap_or_default()],
        }
    }

    fn bounces(&self) -> u32 {
        self.bounces.unwrap_or(1)
    }

    /// The settings every mode of `wave` shares.
    fn base(&self, wave: Wave) -> RenderSettings {
        let (w, h) = if self.quick { (320, 180) } else { (640, 360) };
        let same_bounces = wave == Wave::Surface && self.truth == Truth::Path;
        let vpls_per_ray = self.vpls_per_ray.unwrap_or(if same_bounces { self.bounces() } else { 5 });
        RenderSettings {
            width: self.width.unwrap_or(w),
            height: self.height.unwrap_or(h),
            sm_ratio: self.sm_ratio,
            wave,
            angle: self.angle,
            vpls_per_ray,
            seed: self.seed,
            gather: self.gather,
            cut_error: self.cut_error.unwrap_or(DEFAULT_CUT_ERROR),
            ..Default::default()
        }
    }

    /// Refuses flags that the chosen truth would ignore, and out-of-range truth flags.
    fn check_truth_flags(&self) -> Result<(), AppError> {
        let path_only =
            [("--bounces", self.bounces), ("--spp", self.spp), ("--vertex-samples", self.vertex_samples)];
        for (flag, value) in path_only {
            match (self.truth, value) {
                (Truth::Vpl, Some(_)) => {
                    return Err(AppError::Input(format!(
                        "{flag} applies to --truth path only (add --truth path)"
                    )))
                }
                (Truth::Path, Some(v)) if !(1..=truth::max_of(flag)).contains(&v) => {
                    return Err(AppError::Input(format!(
                        "{flag} {v} is out of range: use 1..={}",
                        truth::max_of(flag)
                    )))
                }
                _ => {}
            }
        }
        if self.cut_error.is_some() && self.gather != GatherMethod::Cut {
            return Err(AppError::Input(crate::app::flags::cut_error_without_cut()));
        }
        if self.truth == Truth::Path && self.wave.is_some() {
            return Err(AppError::Input(
                "--wave applies to --truth vpl only: --truth path compares both waves".into(),
            ));
        }
        Ok(())
    }
}

pub fn run(args: &CompareArgs) -> Result<(), AppError> {
    args.check_truth_flags()?;
    let all: Vec<RenderSettings> =
        args.waves().into_iter().flat_map(|wave| variants(&args.base(wave), args.quick)).collect();
    for s in &all {
        s.validate()?;
    }
    let scene = load_scene_args(&args.scene)?.scene;
    output::create_out_dir(&args.out)?;
    let base = &all[0];
    let path_truth = match args.truth {
        Truth::Path => Some(truth::PathTruth::compute(&scene, base, &truth::options(args))?),
        Truth::Vpl => None,
    };
    let gpu = Gpu::new(&args.gpu.options(None))?;
    let counts = gpu.validation();
    eprintln!(
        "{} ({} vertices), {}x{}, on {}",
        scene.name,
        scene.mesh.vertex_count(),
        base.width,
        base.height,
        gpu.name()
    );
    let measured = measure::measure_all(&gpu, &scene, &all, args.frames);
    drop(gpu);
    let results = scores::score(measured?, path_truth.as_ref());
    let mut written = match &path_truth {
        Some(t) => t.write(&args.out)?,
        None => Vec::new(),
    };
    let panel = path_truth.as_ref().map(|t| (t.label(), t.srgb.clone()));
    written.extend(output::write_outputs(&args.out, &results, args.truth, panel)?);
    print!("{}", output::markdown_table(&results));
    for path in written {
        println!("wrote {}", path.display());
    }
    if counts.errors() > 0 {
        return Err(AppError::Runtime(format!(
            "{} validation error(s); rerun with RUST_LOG=warn to see them",
            counts.errors()
        )));
    }
    Ok(())
}
