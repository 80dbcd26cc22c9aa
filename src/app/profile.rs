//! `lightwave profile`: each pass's GPU time over many frames, as median, p5, p95 and mean.
//!
//! The renderer already times every pass (one timestamp query pool per frame in flight,
//! reset inside the command buffer, read after that frame's fence: `gpu::timestamps`).
//! This loop keeps two frames in flight with [`Renderer::submit`], takes each frame's
//! report as it comes back, and drains the rest with [`Renderer::finish`], so reading the
//! timings never stalls the loop.
//!
//! * Dynamic (default), as the thesis measured: the light moves 1 mm along x every frame
//!   (alternately either side of where it was), which recomputes the VPLs, every shadow
//!   map and the gather. A frame that did not recompute all of it is an error.
//! * `--static`: one frame computes everything, then nothing moves, so the picture in the
//!   colour target is still right and only the readback runs. A frame that recomputed
//!   anything is an error.
//! * `--camera-moves`: the lighting is static but the camera moves 1 mm a frame (the
//!   viewer's frame while flying): the maps and the gather are reused, the final raster
//!   and the readback run. A frame that recomputed lighting or skipped the raster is an
//!   error.
//!
//! FPS = 1000 / the median GPU frame time (the sum of the passes' timestamps). The CPU
//! frame time is the wall clock of the measured loop over the frames (two in flight).
use super::render::RenderArgs;
use super::session::{load_scene_args, parse_budget};
use super::table::{Cell, Table};
use super::AppError;
use super::ValidationReport;
use crate::gpu::Gpu;
use crate::lightwave::renderer::{pass, FrameReport, Renderer};
use crate::lightwave::settings::{Mode, RenderSettings};
use crate::scene::{Camera, Scene, SpotLight};
use glam::Vec3;
use serde::Serialize;
use std::time::Instant;

/// `--frames` and `--warmup` past these are taken for typos (hours on lavapipe).
pub const MAX_FRAMES: u32 = 100_000;
pub const MAX_WARMUP: u32 = 1_000;
/// How far a dynamic frame moves the light, or a `--camera-moves` frame the camera
/// (metres, along x, alternately ±).
pub const JITTER_M: f32 = 1e-3;

/// The render flags plus `--warmup`, `--static`, `--camera-moves` and `--csv`. `--frames`
/// is the render flags' own (the length of an `--animate` sequence there), given the
/// default and the meaning of measured frames here: clap allows one argument per name.
#[derive(Debug, Clone)]
pub struct ProfileArgs {
    pub render: RenderArgs,
    pub profile: ProfileFlags,
}

/// The flags `profile` adds to the render flags.
#[derive(clap::Args, Debug, Clone)]
pub struct ProfileFlags {
    /// Frames rendered first and left out of the figures (0..=1000).
    #[arg(long, default_value_t = 5)]
    pub warmup: u32,
    /// Measure frames in which nothing moved (the picture is reused: only the readback
    /// runs), after one frame that computes everything.
    #[arg(long = "static", conflicts_with = "camera_moves")]
    pub static_frames: bool,
    /// Measure frames in which only the camera moves (1 mm a frame): the shadow maps and
    /// the gather are reused, the final raster and the readback run.
    #[arg(long)]
    pub camera_moves: bool,
    /// Print the summary as CSV on stdout (one row per pass, then the GPU and CPU frame).
    #[arg(long)]
    pub csv: bool,
}

/// `--frames` of `profile`, unless given.
pub const DEFAULT_FRAMES: &str = "100";

impl clap::FromArgMatches for ProfileArgs {
    fn from_arg_matches(matches: &clap::ArgMatches) -> Result<Self, clap::Error> {
        Ok(ProfileArgs {
            render: RenderArgs::from_arg_matches(matches)?,
            profile: ProfileFlags::from_arg_matches(matches)?,
        })
    }
    fn update_from_arg_matches(&mut self, matches: &clap::ArgMatches) -> Result<(), clap::Error> {
        self.render.update_from_arg_matches(matches)?;
        self.profile.update_from_arg_matches(matches)
    }
}

impl clap::Args for ProfileArgs {
    fn augment_args(cmd: clap::Command) -> clap::Command {
        ProfileFlags::augment_args(RenderArgs::augment_args(cmd).mut_args(adapt_render_arg))
    }
    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        ProfileFlags::augment_args_for_update(
            RenderArgs::augment_args_for_update(cmd).mut_args(adapt_render_arg),
        )
    }
}

/// `--frames` counts measured frames here; the render flags that write pictures or
/// animate are hidden (and refused if given: [`ProfileArgs::check_flags`]).
fn adapt_render_arg(arg: clap::Arg) -> clap::Arg {
    match arg.get_id().as_str() {
        "frames" => arg.default_value(DEFAULT_FRAMES).help(format!("Frames measured (1..={MAX_FRAMES})")),
        "out" | "out_dir" | "animate" | "compare" => arg.hide(true),
        _ => arg,
    }
}

/// Whether anything moves between the measured frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Motion {
    /// The light moves every frame: everything is recomputed (the thesis's measurements).
    Dynamic,
    /// Only the camera moves: the lighting is reused, the final raster runs.
    Camera,
    /// Nothing moves: the picture is reused, only the readback runs.
    Static,
}

/// How many frames to render and what moves.
#[derive(Clone, Copy, Debug)]
pub struct Run {
    pub frames: u32,
    pub warmup: u32,
    pub motion: Motion,
}

impl Run {
    /// Refuses frame counts that measure nothing or would take hours.
    pub fn validate(&self) -> Result<(), AppError> {
        if self.frames == 0 || self.frames > MAX_FRAMES {
            return Err(frames_out_of_range(self.frames as usize));
        }
        if self.warmup > MAX_WARMUP {
            return Err(AppError::Input(format!(
                "--warmup {} is out of range: use 0..={MAX_WARMUP} warm-up frames",
                self.warmup
            )));
        }
        Ok(())
    }
}

/// `--frames N` refused, with N as the user typed it.
fn frames_out_of_range(frames: usize) -> AppError {
    AppError::Input(format!("--frames {frames} is out of range: measure 1..={MAX_FRAMES} frames"))
}

/// The reports of the measured frames and the wall clock they took.
#[derive(Clone, Debug)]
pub struct Measured {
    pub reports: Vec<FrameReport>,
    /// From the first measured submit until the last measured frame finished.
    pub wall_ms: f64,
    pub motion: Motion,
    pub mode: Mode,
    /// The first frame this renderer drew, cold (shader variants compiled on first use),
    /// which is never among the figures.
    pub first_frame_gpu_ms: Option<f64>,
    /// The memory ledger after the first frame and after the last: a long run holds its
    /// memory still, so the two are equal.
    pub ledger: LedgerSteadiness,
}

/// The ledger's allocations and bytes after the first frame and after the last.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct LedgerSteadiness {
    pub first_allocations: usize,
    pub first_bytes: u64,
    pub last_allocations: usize,
    pub last_bytes: u64,
}

impl LedgerSteadiness {
    pub fn steady(&self) -> bool {
        (self.first_allocations, self.first_bytes) == (self.last_allocations, self.last_bytes)
    }
}

fn ledger_now(renderer: &Renderer) -> (usize, u64) {
    let ledger = renderer.gpu().ledger();
    (ledger.allocations.len(), ledger.total_bytes)
}

/// Renders `run.warmup` frames, then measures `run.frames`, two in flight (a `Run` that
/// [`Run::validate`] refuses renders nothing). The light and the camera are back where
/// they were afterwards.
pub fn measure(renderer: &mut Renderer, run: &Run) -> Result<Measured, AppError> {
    // Callers other than the CLI (bench) build a Run themselves: 0 frames would come back
    // as Ok with no reports, and `summary()` would then panic.
    run.validate()?;
    let base = Poses { light: renderer.scene.light, camera: renderer.scene.camera };
    let mut moves = 0u64;
    // One frame that computes everything, never measured: it pays the cold start (lavapipe
    // compiles shader variants when a pipeline is first used), the frames of --static and
    // --camera-moves reuse what it computed, and the ledger after it is the baseline.
    let first_frame = renderer.render()?;
    let after_first = ledger_now(renderer);
    let frames = (|| {
        frames_in_flight(renderer, run.warmup, run.motion, base, &mut moves)?;
        let started = Instant::now();
        let reports = frames_in_flight(renderer, run.frames, run.motion, base, &mut moves)?;
        Ok::<_, AppError>((reports, started.elapsed().as_secs_f64() * 1e3))
    })();
    (renderer.scene.light, renderer.scene.camera) = (base.light, base.camera);
    let (reports, wall_ms) = frames?;
    let first_frame_gpu_ms = Some(first_frame.gpu_frame_ms);
    let (motion, mode) = (run.motion, renderer.settings.mode);
    let after_last = ledger_now(renderer);
    let ledger = LedgerSteadiness {
        first_allocations: after_first.0,
        first_bytes: after_first.1,
        last_allocations: after_last.0,
        last_bytes: after_last.1,
    };
    let measured = Measured { reports, wall_ms, motion, mode, first_frame_gpu_ms, ledger };
    measured.check()?;
    Ok(measured)
}

/// Submits `count` frames, collecting each report as its slot comes round again, then
/// waits for the rest.
fn frames_in_flight(
    renderer: &mut Renderer,
    count: u32,
    motion: Motion,
    base: Poses,
    moves: &mut u64,
) -> Result<Vec<FrameReport>, AppError> {
    let mut reports = Vec::with_capacity(count as usize);
    for _ in 0..count {
        match motion {
            Motion::Dynamic => renderer.scene.light = jittered(base.light, *moves),
            Motion::Camera => renderer.scene.camera = jittered_camera(base.camera, *moves),
            Motion::Static => {}
        }
        *moves += 1;
        reports.extend(renderer.submit()?);
    }
    reports.extend(renderer.finish()?);
    Ok(reports)
}

/// Where the light and the camera were before measuring.
#[derive(Clone, Copy)]
struct Poses {
    light: SpotLight,
    camera: Camera,
}

/// Frame `n`'s offset: 1 mm either side, alternately, so that each frame's pose differs
/// from the last one's (which is all it takes to redo what depends on it).
fn jitter(n: u64) -> Vec3 {
    let side = if n.is_multiple_of(2) { 0.5 } else { -0.5 };
    Vec3::X * (side * JITTER_M)
}

/// The light of dynamic frame `n`.
pub fn jittered(base: SpotLight, n: u64) -> SpotLight {
    SpotLight { position: base.position + jitter(n), ..base }
}

/// The camera of `--camera-moves` frame `n`, moved with what it looks at.
fn jittered_camera(base: Camera, n: u64) -> Camera {
    let offset = jitter(n);
    Camera { position: base.position + offset, target: base.target + offset, ..base }
}

/// Whether a frame recomputed everything its mode has (the direct mode has no gather).
pub fn recomputed_everything(report: &FrameReport, mode: Mode) -> bool {
    let r = report.recomputed;
    r.vpls && r.shadow_maps && r.gather == mode.has_indirect()
}

/// Whether a frame reused the lighting (VPLs, maps and gather).
fn reused_lighting(report: &FrameReport) -> bool {
    let r = report.recomputed;
    !(r.vpls || r.shadow_maps || r.gather)
}

/// Whether a frame did what its motion promises.
fn recomputed_as_promised(report: &FrameReport, motion: Motion, mode: Mode) -> bool {
    match motion {
        Motion::Dynamic => recomputed_everything(report, mode),
        Motion::Camera => reused_lighting(report) && report.recomputed.shading,
        Motion::Static => reused_lighting(report) && !report.recomputed.shading,
    }
}

impl Measured {
    /// The frames did what the motion promises, and the queue could time them.
    fn check(&self) -> Result<(), AppError> {
        if self.reports.iter().any(|r| r.passes.is_empty()) {
            return Err(AppError::Runtime(
                "no GPU timestamps: this device's queue cannot time (timestampValidBits = 0)".into(),
            ));
        }
        let wrong =
            self.reports.iter().filter(|r| !recomputed_as_promised(r, self.motion, self.mode)).count();
        if wrong > 0 {
            return Err(AppError::Runtime(format!(
                "{wrong} of {} {:?} frame(s) did not recompute what they should have",
                self.reports.len(),
                self.motion
            )));
        }
        Ok(())
    }

    /// The figures: per pass, for the GPU frame and the CPU side.
    pub fn summary(&self) -> Summary {
        let passes = pass::ALL
            .iter()
            .filter_map(|&name| {
                let samples: Vec<f64> = self.reports.iter().filter_map(|r| r.pass_ms(name)).collect();
                Stats::of(&samples).map(|stats| PassSummary {
                    pass: name.to_owned(),
                    frames: samples.len(),
                    stats,
                })
            })
            .collect();
        let gpu: Vec<f64> = self.reports.iter().map(|r| r.gpu_frame_ms).collect();
        let cpu: Vec<f64> = self.reports.iter().map(|r| r.cpu_ms).collect();
        let waves: Vec<f64> =
            self.reports.iter().filter(|r| r.recomputed.vpls).map(|r| r.vpl_cpu_ms).collect();
        let gpu_frame = Stats::of(&gpu).expect("at least one measured frame");
        let frames = self.reports.len();
        Summary {
            frames,
            passes,
            fps: 1000.0 / gpu_frame.median_ms,
            gpu_frame,
            cpu_submit: Stats::of(&cpu).expect("at least one measured frame"),
            cpu_wave: Stats::of(&waves),
            cpu_frame_ms: self.wall_ms / frames as f64,
            recomputed_everything: self
                .reports
                .iter()
                .filter(|r| recomputed_everything(r, self.mode))
                .count(),
        }
    }
}

/// Median, 5th and 95th percentiles, mean, min and max of a set of timings (ms).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Stats {
    pub median_ms: f64,
    pub p5_ms: f64,
    pub p95_ms: f64,
    pub mean_ms: f64,
    pub min_ms: f64,
    pub max_ms: f64,
}

impl Stats {
    /// `None` for no samples. Percentiles interpolate linearly between the closest ranks.
    pub fn of(samples: &[f64]) -> Option<Stats> {
        if samples.is_empty() {
            return None;
        }
        let mut s = samples.to_vec();
        s.sort_by(f64::total_cmp);
        Some(Stats {
            median_ms: percentile(&s, 0.5),
            p5_ms: percentile(&s, 0.05),
            p95_ms: percentile(&s, 0.95),
            mean_ms: s.iter().sum::<f64>() / s.len() as f64,
            min_ms: s[0],
            max_ms: s[s.len() - 1],
        })
    }
}

/// The `q` quantile of sorted, non-empty `s`.
fn percentile(s: &[f64], q: f64) -> f64 {
    let at = q * (s.len() - 1) as f64;
    let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
    s[lo] + (s[hi] - s[lo]) * (at - lo as f64)
}

#[derive(Clone, Debug, Serialize)]
pub struct PassSummary {
    pub pass: String,
    /// Measured frames that ran this pass.
    pub frames: usize,
    #[serde(flatten)]
    pub stats: Stats,
}

/// What `profile` prints.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub frames: usize,
    /// The passes that ran, in recording order.
    pub passes: Vec<PassSummary>,
    /// The sum of the passes' GPU times, per frame.
    pub gpu_frame: Stats,
    /// 1000 / the median GPU frame time.
    pub fps: f64,
    /// CPU time to update the inputs, record and submit a frame.
    pub cpu_submit: Stats,
    /// Of that, recomputing the VPLs, over the frames that did (none when the light
    /// stood still): for the surface wave, tracing its rays through the scene.
    pub cpu_wave: Option<Stats>,
    /// Wall clock of the measured loop / frames (two frames in flight).
    pub cpu_frame_ms: f64,
    /// Frames that recomputed the VPLs, the shadow maps and (if any) the gather.
    pub recomputed_everything: usize,
}

impl Summary {
    pub fn pass(&self, name: &str) -> Option<&PassSummary> {
        self.passes.iter().find(|p| p.pass == name)
    }
}

/// The JSON of `profile --json`.
#[derive(Serialize)]
pub struct ProfileReport {
    pub scene: String,
    pub vertices: usize,
    pub triangles: usize,
    pub device: String,
    pub vpl_count: usize,
    pub num_indirect_shadows: u32,
    pub settings: RenderSettings,
    pub motion: Motion,
    pub warmup: u32,
    /// The first frame's GPU time, cold (see `Measured::first_frame_gpu_ms`).
    pub first_frame_gpu_ms: Option<f64>,
    /// The ledger after the first frame and after the last (equal when memory holds still).
    pub ledger: LedgerSteadiness,
    /// Where the pipeline cache's data came from (`loaded`, `empty`, `ignored`, `off`).
    pub pipeline_cache: crate::gpu::pipeline_cache::CacheOrigin,
    pub summary: Summary,
    pub validation: ValidationReport,
    /// Every measured frame's report, oldest first.
    pub samples: Vec<FrameReport>,
}

impl ProfileArgs {
    fn run_spec(&self) -> Run {
        let motion = match (self.profile.static_frames, self.profile.camera_moves) {
            (true, _) => Motion::Static,
            (_, true) => Motion::Camera,
            _ => Motion::Dynamic,
        };
        // Past u32 is past MAX_FRAMES too: saturate (check_flags refuses it as typed).
        let frames = u32::try_from(self.render.frames).unwrap_or(u32::MAX);
        Run { frames, warmup: self.profile.warmup, motion }
    }

    /// Refuses the render flags that mean nothing here.
    fn check_flags(&self) -> Result<(), AppError> {
        if self.render.compare {
            return Err(AppError::Input("--compare applies to render, not profile".into()));
        }
        if self.render.out != std::path::Path::new("lightwave.png") {
            return Err(AppError::Input(
                "--out applies to render: profile writes no picture (use --json or --csv for a file)".into(),
            ));
        }
        if self.render.animate.is_some() || self.render.out_dir.is_some() {
            return Err(AppError::Input(
                "--animate and --out-dir apply to render: profile moves the light itself (see --static)"
                    .into(),
            ));
        }
        if self.render.json && self.profile.csv {
            return Err(AppError::Input("--json and --csv are exclusive: choose one".into()));
        }
        // run_spec() saturates past u32::MAX: refuse those here, echoing what was typed.
        if self.render.frames > MAX_FRAMES as usize {
            return Err(frames_out_of_range(self.render.frames));
        }
        self.run_spec().validate()
    }
}

pub fn run(args: &ProfileArgs) -> Result<(), AppError> {
    args.check_flags()?;
    let settings = args.render.settings()?;
    settings.validate()?;
    let budget = parse_budget(&args.render.frame.budget)?;
    let scene = load_scene_args(&args.render.scene)?.scene;
    let options = args.render.gpu.options(budget);
    let gpu = Gpu::new(&options)?;
    let counts = gpu.validation();
    let device = gpu.name();
    let pipeline_cache = gpu.pipeline_cache_origin();
    let measured = profile_on(&gpu, &scene, &settings, &args.run_spec());
    drop(gpu); // teardown first, so leaks reported at vkDestroyDevice count too
    let (measured, vpl_count) = measured?;
    let validation = ValidationReport {
        enabled: args.render.gpu.validate,
        errors: counts.errors(),
        warnings: counts.warnings(),
    };
    let report = ProfileReport {
        scene: args.render.scene.scene.clone(),
        vertices: scene.mesh.vertex_count(),
        triangles: scene.mesh.triangle_count(),
        device,
        vpl_count,
        num_indirect_shadows: settings.num_indirect_shadows(),
        settings,
        motion: measured.motion,
        warmup: args.profile.warmup,
        first_frame_gpu_ms: measured.first_frame_gpu_ms,
        ledger: measured.ledger,
        pipeline_cache,
        summary: measured.summary(),
        validation,
        samples: measured.reports,
    };
    if args.render.json {
        let text = serde_json::to_string_pretty(&report).map_err(|e| AppError::Runtime(e.to_string()))?;
        println!("{text}");
    } else if args.profile.csv {
        print!("{}", summary_csv(&report.summary));
    } else {
        print_human(&report);
    }
    if validation.errors > 0 {
        return Err(AppError::Runtime(format!(
            "{} validation error(s); rerun with RUST_LOG=warn to see them",
            validation.errors
        )));
    }
    Ok(())
}

/// Builds the renderer and measures; returns the frames and the VPL count.
fn profile_on(
    gpu: &Gpu,
    scene: &Scene,
    settings: &RenderSettings,
    run: &Run,
) -> Result<(Measured, usize), AppError> {
    let mut renderer = super::session::checked_renderer(gpu, scene.clone(), settings)?;
    let measured = measure(&mut renderer, run)?;
    let vpls = if settings.mode.has_indirect() { renderer.vpls().len() } else { 0 };
    Ok((measured, vpls))
}

/// The summary as CSV: `metric,frames,median_ms,p5_ms,p95_ms,mean_ms`; the last row,
/// the wall-clock CPU frame, has only a mean.
pub fn summary_csv(s: &Summary) -> String {
    let mut table = Table::new();
    for header in ["metric", "frames", "median_ms", "p5_ms", "p95_ms", "mean_ms"] {
        table = table.csv_column(header);
    }
    let mut row = |name: &str, frames: usize, t: &Stats| {
        let figures = [t.median_ms, t.p5_ms, t.p95_ms, t.mean_ms].map(|ms| Cell::fixed(ms, 4, 4));
        table.row([Cell::text(name), Cell::text(frames)].into_iter().chain(figures));
    };
    for p in &s.passes {
        row(&p.pass, p.frames, &p.stats);
    }
    row("gpu_frame", s.frames, &s.gpu_frame);
    row("cpu_submit", s.frames, &s.cpu_submit);
    if let Some(wave) = &s.cpu_wave {
        row("cpu_wave", s.frames, wave);
    }
    let no_percentiles = [Cell::empty(), Cell::empty(), Cell::empty()];
    let (name, frames, mean) =
        (Cell::text("cpu_frame_wall"), Cell::text(s.frames), Cell::fixed(s.cpu_frame_ms, 4, 4));
    table.row([name, frames].into_iter().chain(no_percentiles).chain([mean]));
    table.csv()
}

fn print_human(r: &ProfileReport) {
    let s = &r.settings;
    println!(
        "{} ({} vertices, {} triangles), {}x{} (shadow maps {}x), mode {}, {} wave, {} VPLs, {} indirect shadows, on {}",
        r.scene,
        r.vertices,
        r.triangles,
        s.width,
        s.height,
        s.sm_ratio,
        s.mode.as_str(),
        s.wave.as_str(),
        r.vpl_count,
        r.num_indirect_shadows,
        r.device
    );
    let sum = &r.summary;
    match r.motion {
        Motion::Dynamic => println!(
            "{} frames after 1 full frame and {} warm-up, dynamic: the light moves 1 mm a frame; {}/{} frames recomputed everything",
            sum.frames, r.warmup, sum.recomputed_everything, sum.frames
        ),
        Motion::Camera => println!(
            "{} frames after 1 full frame and {} warm-up, camera moves: the camera moves 1 mm a frame, the lighting is reused",
            sum.frames, r.warmup
        ),
        Motion::Static => println!(
            "{} frames after 1 full frame and {} warm-up, static: nothing moved, nothing was recomputed",
            sum.frames, r.warmup
        ),
    }
    if let Some(first) = r.first_frame_gpu_ms {
        let cache = r.pipeline_cache.describe();
        println!(
            "cold start: the first frame took {first:.3} ms on the GPU ({cache}), left out of the figures"
        );
    }
    let l = &r.ledger;
    println!(
        "ledger: {} allocations, {} B after the first frame; {} allocations, {} B after the last{}",
        l.first_allocations,
        l.first_bytes,
        l.last_allocations,
        l.last_bytes,
        if l.steady() { ": steady" } else { ": IT GREW (a leak: please report it)" }
    );
    println!(
        "{:<24} {:>6} {:>10} {:>10} {:>10} {:>10}",
        "pass", "frames", "median ms", "p5 ms", "p95 ms", "mean ms"
    );
    let line = |name: &str, frames: usize, t: &Stats| {
        println!(
            "{name:<24} {frames:>6} {:>10.3} {:>10.3} {:>10.3} {:>10.3}",
            t.median_ms, t.p5_ms, t.p95_ms, t.mean_ms
        )
    };
    for p in &sum.passes {
        line(&p.pass, p.frames, &p.stats);
    }
    line("GPU frame (sum)", sum.frames, &sum.gpu_frame);
    line("CPU record+submit", sum.frames, &sum.cpu_submit);
    if let Some(wave) = &sum.cpu_wave {
        line(&format!("  of it, {} wave", s.wave.as_str()), sum.frames, wave);
    }
    let skipped: Vec<&str> = pass::ALL.iter().copied().filter(|p| sum.pass(p).is_none()).collect();
    if !skipped.is_empty() {
        println!("not run: {}", skipped.join(", "));
    }
    let fallbacks = r.samples.last().map_or(0, |f| f.cut_fallback_tiles);
    if fallbacks > 0 {
        let tiles = r.vertices.div_ceil(crate::lightwave::light_tree::CUT_TILE);
        println!(
            "note: {fallbacks} of {tiles} tiles gathered every VPL: their cuts did not fit the cut-list buffer (a larger --cut-error shortens them)"
        );
    }
    println!(
        "GPU frame: median {:.3} ms = {:.2} FPS (FPS = 1000 / median GPU frame ms)",
        sum.gpu_frame.median_ms, sum.fps
    );
    println!(
        "CPU frame: {:.3} ms = {:.2} FPS (wall clock of the frame loop / {} frames, 2 in flight)",
        sum.cpu_frame_ms,
        1000.0 / sum.cpu_frame_ms,
        sum.frames
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate_between_ranks() {
        let s = Stats::of(&[4.0, 0.0, 2.0, 1.0, 3.0]).unwrap();
        assert_eq!((s.median_ms, s.min_ms, s.max_ms, s.mean_ms), (2.0, 0.0, 4.0, 2.0));
        assert!((s.p5_ms - 0.2).abs() < 1e-12 && (s.p95_ms - 3.8).abs() < 1e-12);
        assert_eq!(Stats::of(&[7.0]).unwrap().p95_ms, 7.0);
        assert!(Stats::of(&[]).is_none());
    }

    #[test]
    fn jitter_alternates_so_consecutive_lights_differ() {
        let base = crate::scene::builtin("cornell").unwrap().light;
        let (a, b, c) = (jittered(base, 0), jittered(base, 1), jittered(base, 2));
        assert_ne!(a, b);
        assert_eq!(a, c);
        assert!((a.position - b.position).length() <= JITTER_M * 1.0001);
        assert_eq!(a.direction, base.direction);
    }

    #[test]
    fn frame_counts_are_checked() {
        let run = |frames, warmup| Run { frames, warmup, motion: Motion::Dynamic }.validate();
        assert!(run(1, 0).is_ok());
        assert_eq!(run(0, 0).unwrap_err().exit_code(), 2);
        assert_eq!(run(10, MAX_WARMUP + 1).unwrap_err().exit_code(), 2);
    }
}
