//! `lightwave render`: one headless frame to a PNG, with an optional JSON report.
use super::flags::{FrameArgs, GpuArgs};
use super::AppError;
use crate::gpu::{Gpu, GpuOptions, LedgerReport, MemoryKind, PassTiming};
use crate::lightwave::renderer::{FrameReport, Renderer};
use crate::lightwave::settings::{Mode, RenderSettings, Wave};
use crate::scene::{self, Scene};
use serde::Serialize;
use std::io::Write;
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
    pub animate: Option<super::animate::Animate>,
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

/// The scene flags every command shares.
#[derive(clap::Args, Debug, Clone)]
pub struct SceneArgs {
    /// A built-in scene (cornell: 6.5k vertices; cornell-dense: 65k) or a .gltf/.glb file.
    #[arg(long, default_value = "cornell")]
    pub scene: String,
    /// glTF: subdivide triangles until no edge is longer than this (metres); default from
    /// the scene's size.
    #[arg(long)]
    pub max_edge: Option<f32>,
    /// glTF: keep the file's triangles as they are.
    #[arg(long)]
    pub no_refine: bool,
}

/// A loaded scene and, for glTF files, what loading did.
pub struct LoadedScene {
    pub scene: Scene,
    pub gltf: Option<scene::gltf::LoadReport>,
}

/// A built-in scene or a glTF file (with default loading options), by name.
pub fn load_scene(name: &str) -> Result<Scene, AppError> {
    let args = SceneArgs { scene: name.to_owned(), max_edge: None, no_refine: false };
    load_scene_args(&args).map(|loaded| loaded.scene)
}

/// A built-in scene by name, or a glTF file by path; unknown names list what exists.
pub fn load_scene_args(args: &SceneArgs) -> Result<LoadedScene, AppError> {
    let name = &args.scene;
    if let Some(scene) = scene::builtin(name) {
        return Ok(LoadedScene { scene, gltf: None });
    }
    let lower = name.to_ascii_lowercase();
    if lower.ends_with(".gltf") || lower.ends_with(".glb") {
        let options = scene::gltf::LoadOptions { max_edge: args.max_edge, no_refine: args.no_refine };
        let (scene, report) = scene::gltf::load(Path::new(name), &options).map_err(AppError::Input)?;
        for warning in &report.warnings {
            log::warn!("{warning}");
        }
        return Ok(LoadedScene { scene, gltf: Some(report) });
    }
    Err(AppError::Input(format!(
        "unknown --scene '{name}': use a built-in scene ({}) or a .gltf/.glb file",
        scene::BUILTIN_SCENES.join(", ")
    )))
}

/// Parses `--budget`, if given.
pub fn parse_budget(budget: &Option<String>) -> Result<Option<u64>, AppError> {
    budget.as_deref().map(crate::lightwave::budget::parse_size).transpose().map_err(AppError::Input)
}

/// The JSON report of `render --json` (documented in the README).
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
    pub gpu_ms: Vec<PassTiming>,
    pub gpu_frame_ms: f64,
    pub validation: ValidationReport,
    pub output: String,
    /// For glTF scenes: counts before and after refinement, and the warnings.
    pub gltf: Option<scene::gltf::LoadReport>,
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

#[derive(Serialize, Clone, Copy)]
pub struct ValidationReport {
    pub enabled: bool,
    pub errors: u32,
    pub warnings: u32,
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
        return super::animate::run(args, what, scene, settings, &options);
    }
    let out = OutputFile::create(&args.out)?;
    let all = if args.compare { super::compare::grid_settings(&settings) } else { vec![settings.clone()] };
    let rendered = render_frames(&options, &scene, &all);
    let (frames, (errors, warnings)) = match rendered {
        Ok(ok) => ok,
        Err(e) => {
            out.discard();
            return Err(e);
        }
    };
    let image = if args.compare { super::compare::grid_image(&frames) } else { frames[0].image.clone() };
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
    pub report: FrameReport,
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

fn render_one(gpu: &Gpu, scene: &Scene, settings: &RenderSettings) -> Result<RenderedFrame, AppError> {
    settings.check_device_limit(gpu.limits().max_image_dimension2_d)?;
    // Refuse before anything large exists: the budget check asks the driver for the
    // images' requirements without allocating them.
    if let Some(budget) = gpu.ledger().budget_bytes {
        crate::lightwave::budget::check(gpu, scene, settings, budget).map_err(AppError::Input)?;
    }
    let mut renderer = Renderer::new(gpu, scene.clone(), settings.clone())?;
    let report = renderer.render()?;
    Ok(RenderedFrame {
        settings: settings.clone(),
        image: renderer.read_color(),
        report,
        ledger: gpu.ledger(),
        vertices: scene.mesh.vertex_count(),
        triangles: scene.mesh.triangle_count(),
        vpl_count: renderer.vpls().len(),
        device: gpu.name(),
    })
}

/// The output file, created before any rendering so an unwritable path fails at once;
/// removed again if rendering fails.
pub struct OutputFile {
    path: PathBuf,
    file: std::fs::File,
}

impl OutputFile {
    pub fn create(path: &Path) -> Result<OutputFile, AppError> {
        if path.extension().and_then(|e| e.to_str()).map(|e| e.eq_ignore_ascii_case("png")) != Some(true) {
            return Err(AppError::Input(format!("--out {} must end in .png", path.display())));
        }
        let file = std::fs::File::create(path).map_err(|e| {
            AppError::Input(format!("cannot write --out {}: {e} (choose a writable path)", path.display()))
        })?;
        Ok(OutputFile { path: path.to_owned(), file })
    }

    pub fn write_png(self, image: &image::RgbaImage) -> Result<(), AppError> {
        let rgb = image::DynamicImage::ImageRgba8(image.clone()).to_rgb8();
        let mut writer = std::io::BufWriter::new(&self.file);
        let result = rgb
            .write_to(&mut writer, image::ImageFormat::Png)
            .map_err(|e| e.to_string())
            .and_then(|_| writer.flush().map_err(|e| e.to_string()));
        drop(writer);
        result.map_err(|e| {
            let _ = std::fs::remove_file(&self.path);
            AppError::Runtime(format!("writing {}: {e}", self.path.display()))
        })
    }

    fn discard(self) {
        drop(self.file);
        let _ = std::fs::remove_file(&self.path);
    }
}
