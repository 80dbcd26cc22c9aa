//! `lightwave render`: one headless frame to a PNG, with an optional JSON report.
use super::animate::{Animate, Sequence};
use super::flags::{FrameArgs, GpuArgs};
use super::output::OutputFile;
use super::session::{checked_renderer, load_scene_args, parse_budget, SceneArgs};
use super::{AppError, ValidationReport};
use crate::gpu::{Gpu, GpuOptions, LedgerReport, MemoryKind, PassTiming};
use crate::lightwave::renderer::FrameReport;
use crate::lightwave::settings::{Mode, RenderSettings, Wave};
use crate::scene::{self, Scene};
use indicatif::{ProgressBar, ProgressFinish, ProgressStyle};
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug, Clone)]
pub struct RenderArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[arg(long, value_enum, default_value_t = Mode::IndirectNoShadows)]
    pub mode: Mode,
    #[command(flatten)]
    pub frame: FrameArgs,
    #[command(flatten)]
    pub gpu: GpuArgs,
    /// Output PNG (8-bit sRGB).
    #[arg(long, default_value = "lightwave.png")]
    pub out: PathBuf,
    /// Print a JSON report on stdout.
    #[arg(long)]
    pub json: bool,
    /// Render a sequence instead of one frame: the light orbits, an object slides and
    /// turns, or both (alternating); the last frame repeats the one before it.
    #[arg(long, value_enum)]
    pub animate: Option<Animate>,
    /// Frames of an --animate sequence.
    #[arg(long, default_value_t = 8)]
    pub frames: usize,
    /// Where an --animate sequence writes frame_000.png, frame_001.png, ...
    #[arg(long)]
    pub out_dir: Option<PathBuf>,
    /// Render the thesis's "Image Comparison" instead: direct, indirect without shadows,
    /// accurate (20 maps) and integrated (2 steps) of one view, as a labelled 2×2 grid.
    #[arg(long)]
    pub compare: bool,
}

impl RenderArgs {
    /// The frame's settings; flags that do not apply to the chosen mode are refused.
    pub fn settings(&self) -> Result<RenderSettings, AppError> {
        self.frame.settings_for_one_mode(self.mode)
    }
}

/// The JSON report of `render --json` (documented in docs/commands.md).
#[derive(Serialize)]
pub struct RenderReport {
    pub scene: String,
    pub vertices: usize,
    pub triangles: usize,
    pub width: u32,
    pub height: u32,
    pub mode: Mode,
    /// Where the VPLs sat: `surface` or `volume`.
    pub wave: Wave,
    pub device: String,
    pub vpl_count: usize,
    pub angle: u32,
    pub vpls_per_ray: u32,
    /// Indirect shadow maps rendered (N for accurate, 5 for integrated, else 0).
    pub indirect_shadow_maps: u32,
    /// Indirect shadows per vertex: N for accurate, (S + 2)·10 for integrated, else 0.
    pub num_indirect_shadows: u32,
    pub steps: Option<u32>,
    pub seed: Option<u64>,
    pub shadow_maps: ShadowMapReport,
    pub allocations: Vec<AllocationRow>,
    pub total_bytes: u64,
    /// Per pass, of the steady-state frame (the third; the first is in `cold_start`).
    pub gpu_ms: Vec<PassTiming>,
    pub gpu_frame_ms: f64,
    pub cold_start: ColdStart,
    /// The surface wave's traced near field (absent when it is off or not used).
    pub near_field: Option<NearFieldReport>,
    pub validation: ValidationReport,
    pub output: String,
    /// For glTF scenes: counts before and after refinement, and the warnings.
    pub gltf: Option<scene::gltf::LoadReport>,
}

/// What the first frame cost beyond the steady state: the renderer's setup (pipelines
/// created, through the on-disk pipeline cache) and the first frame on the GPU.
#[derive(Serialize, Clone, Debug)]
pub struct ColdStart {
    /// `Renderer::new`, wall clock: buffers, images and every pipeline.
    pub setup_ms: f64,
    pub first_frame_gpu_ms: f64,
    pub steady_frame_gpu_ms: f64,
    /// Where the pipeline cache's data came from: `loaded`, `empty` (pipelines compiled
    /// from scratch), `ignored` (a corrupt or foreign file) or `off`.
    pub pipeline_cache: crate::gpu::pipeline_cache::CacheOrigin,
}

/// The near field as the first frame traced it (it is reused until an object moves).
#[derive(Serialize, Clone, Copy, Debug)]
pub struct NearFieldReport {
    /// Rays traced per vertex (32, fewer if the samples had to fit the buffer).
    pub rays_per_vertex: u32,
    /// Rays that landed within d_min, over all vertices.
    pub samples: usize,
    /// CPU time of the trace, hierarchy included.
    pub trace_ms: f64,
}

#[derive(Serialize)]
pub struct ShadowMapReport {
    pub width: u32,
    pub height: u32,
    /// The direct map plus the indirect ones.
    pub count: u32,
    /// The driver's bytes for all of them (dedicated allocations, from the ledger).
    pub bytes: u64,
}

#[derive(Serialize)]
pub struct AllocationRow {
    pub name: String,
    pub kind: crate::gpu::MemoryKind,
    pub detail: String,
    pub bytes: u64,
}

impl RenderReport {
    pub fn new(
        scene: &str,
        settings: &RenderSettings,
        frame: &RenderedFrame,
        validation: ValidationReport,
        output: &Path,
    ) -> Self {
        let ledger = &frame.ledger;
        let map_bytes =
            ledger.allocations.iter().filter(|a| a.kind == MemoryKind::ShadowMap).map(|a| a.bytes).sum();
        let (w, h) = settings.shadow_map_size();
        RenderReport {
            scene: scene.to_owned(),
            vertices: frame.vertices,
            triangles: frame.triangles,
            width: settings.width,
            height: settings.height,
            mode: settings.mode,
            wave: settings.wave,
            device: frame.device.clone(),
            vpl_count: if settings.mode.has_indirect() { frame.vpl_count } else { 0 },
            angle: settings.angle,
            vpls_per_ray: settings.vpls_per_ray,
            indirect_shadow_maps: settings.indirect_map_count(),
            num_indirect_shadows: settings.num_indirect_shadows(),
            steps: (settings.mode == Mode::Integrated).then_some(settings.steps),
            seed: (settings.mode == Mode::Accurate).then_some(settings.seed),
            shadow_maps: ShadowMapReport {
                width: w,
                height: h,
                count: settings.shadow_map_count(),
                bytes: map_bytes,
            },
            allocations: ledger
                .allocations
                .iter()
                .map(|a| AllocationRow {
                    name: a.name.clone(),
                    kind: a.kind,
                    detail: a.detail.clone(),
                    bytes: a.bytes,
                })
                .collect(),
            total_bytes: ledger.total_bytes,
            gpu_ms: frame.report.passes.clone(),
            gpu_frame_ms: frame.report.gpu_frame_ms,
            cold_start: frame.cold.clone(),
            near_field: frame.near_field,
            validation,
            output: output.display().to_string(),
            gltf: None,
        }
    }
}

pub fn run(args: &RenderArgs) -> Result<(), AppError> {
    let settings = args.settings()?;
    settings.validate()?;
    let budget = parse_budget(&args.frame.budget)?;
    let loaded = load_scene_args(&args.scene)?;
    let scene = loaded.scene;
    let options = args.gpu.options(budget);
    if let Some(what) = args.animate {
        let sequence = Sequence { what, frames: args.frames, out_dir: args.out_dir.clone(), json: args.json };
        return super::animate::run(&sequence, scene, settings, &options);
    }
    let out = OutputFile::create(&args.out)?;
    let all = if args.compare { super::grid::grid_settings(&settings) } else { vec![settings.clone()] };
    // On an error `out` is dropped, which removes its temporary file.
    let (frames, (errors, warnings)) = render_frames(&options, &scene, &all)?;
    let image = if args.compare {
        let panels: Vec<_> = frames.iter().map(|f| (&f.settings, &f.image)).collect();
        super::grid::grid_image(&panels)
    } else {
        frames[0].image.clone()
    };
    out.write_png(&image)?;
    let validation = ValidationReport { enabled: args.gpu.validate, errors, warnings };
    if args.compare {
        let reports: Vec<RenderReport> = frames
            .iter()
            .map(|f| RenderReport::new(&args.scene.scene, &f.settings, f, validation, &args.out))
            .collect();
        super::emit(args.json, &reports, |rs| rs.iter().for_each(print_summary))?;
    } else {
        let mut report = RenderReport::new(&args.scene.scene, &settings, &frames[0], validation, &args.out);
        report.gltf = loaded.gltf;
        super::emit(args.json, &report, |_| print_summary(&report))?;
    }
    super::check_validation(errors)
}

fn print_summary(r: &RenderReport) {
    println!(
        "{} ({} vertices, {} triangles), {}x{}, mode {}, {} VPLs, {} indirect shadows, on {}",
        r.scene,
        r.vertices,
        r.triangles,
        r.width,
        r.height,
        r.mode.as_str(),
        r.vpl_count,
        r.num_indirect_shadows,
        r.device
    );
    for p in &r.gpu_ms {
        println!("  {:<22} {:>9.3} ms", p.pass, p.ms);
    }
    let c = &r.cold_start;
    let cache = c.pipeline_cache.describe();
    println!(
        "  cold start: setup {:.1} ms ({cache}), first frame {:.3} ms on the GPU; the times above are the third's",
        c.setup_ms, c.first_frame_gpu_ms
    );
    if let Some(n) = &r.near_field {
        println!(
            "  near field: {} samples from {} rays a vertex, traced in {:.1} ms (again only when an object moves)",
            n.samples, n.rays_per_vertex, n.trace_ms
        );
    }
    let mib = |b: u64| b as f64 / (1u64 << 20) as f64;
    println!(
        "  memory: {:.2} MiB in {} allocations ({} shadow maps: {:.2} MiB)",
        mib(r.total_bytes),
        r.allocations.len(),
        r.shadow_maps.count,
        mib(r.shadow_maps.bytes)
    );
    println!("wrote {}", r.output);
}

/// What a headless frame produced, read back before the device was destroyed.
pub struct RenderedFrame {
    pub settings: RenderSettings,
    pub image: image::RgbaImage,
    /// The third frame's: the steady state.
    pub report: FrameReport,
    pub cold: ColdStart,
    pub near_field: Option<NearFieldReport>,
    pub ledger: LedgerReport,
    pub vertices: usize,
    pub triangles: usize,
    pub vpl_count: usize,
    pub device: String,
}

/// Opens the device, renders one frame per settings (one renderer at a time, so memory
/// peaks at the largest), tears everything down, and returns the frames with the
/// validation (errors, warnings) taken *after* teardown, so leaks would count as errors.
pub fn render_frames(
    options: &GpuOptions,
    scene: &Scene,
    all: &[RenderSettings],
) -> Result<(Vec<RenderedFrame>, (u32, u32)), AppError> {
    let gpu = Gpu::new(options)?;
    let counts = gpu.validation();
    let frames: Result<Vec<RenderedFrame>, AppError> =
        all.iter().map(|s| render_one(&gpu, scene, s)).collect();
    drop(gpu);
    Ok((frames?, (counts.errors(), counts.warnings())))
}

/// A spinner on stderr while a frame renders, cleared when it is dropped (also on an
/// error); drawn only on a terminal, so logs and errors stay as they are.
fn progress_spinner() -> ProgressBar {
    let spinner = ProgressBar::new_spinner().with_finish(ProgressFinish::AndClear);
    spinner.set_style(
        ProgressStyle::with_template("{spinner} render: {msg} ({elapsed})").expect("a valid template"),
    );
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    spinner
}

/// Renders the frame three times and reports the third. The first pays for what a driver
/// does once (lavapipe compiles shader variants when a pipeline is first used, which a
/// timestamp counts as GPU time: 45 s against 30 ms on an empty Mesa cache); after such
/// a cold start the second was still 3× slow (99 ms: Mesa was still writing its cache,
/// we think), and the third matched a warm run's (34 against 31 ms). The first frame's
/// time is kept, as the cold start it is.
fn render_one(gpu: &Gpu, scene: &Scene, settings: &RenderSettings) -> Result<RenderedFrame, AppError> {
    let progress = progress_spinner();
    progress.set_message(
        "building the renderer (a first run on this machine compiles lavapipe's shaders: up to a minute)",
    );
    let started = std::time::Instant::now();
    let mut renderer = checked_renderer(gpu, scene.clone(), settings)?;
    let setup_ms = started.elapsed().as_secs_f64() * 1e3;
    progress.set_message("frame 1 of 3 (the cold start)");
    let first = renderer.render()?;
    // Each frame recomputes every pass, as the first did.
    progress.set_message("frame 2 of 3");
    renderer.invalidate();
    renderer.render()?;
    progress.set_message("frame 3 of 3 (the one reported)");
    renderer.invalidate();
    let report = renderer.render()?;
    Ok(RenderedFrame {
        settings: settings.clone(),
        image: renderer.read_color(),
        cold: ColdStart {
            setup_ms,
            first_frame_gpu_ms: first.gpu_frame_ms,
            steady_frame_gpu_ms: report.gpu_frame_ms,
            pipeline_cache: gpu.pipeline_cache_origin(),
        },
        near_field: settings.uses_near_field().then(|| NearFieldReport {
            rays_per_vertex: renderer.near_field().rays_per_vertex,
            samples: renderer.near_field().samples.len(),
            trace_ms: first.near_field_cpu_ms,
        }),
        report,
        ledger: gpu.ledger(),
        vertices: scene.mesh.vertex_count(),
        triangles: scene.mesh.triangle_count(),
        vpl_count: renderer.vpls().len(),
        device: gpu.name(),
    })
}
