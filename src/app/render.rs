//! `lightwave render`: one headless frame to a PNG, with an optional JSON report.
use super::AppError;
use crate::gpu::{Gpu, GpuOptions, LedgerReport, PassTiming};
use crate::lightwave::renderer::{FrameReport, Renderer};
use crate::lightwave::settings::{Mode, RenderSettings};
use crate::scene::{self, Scene};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug, Clone)]
pub struct RenderArgs {
    /// Built-in scene: cornell (6.5k vertices) or cornell-dense (65k vertices).
    #[arg(long, default_value = "cornell")]
    pub scene: String,
    #[arg(long, default_value_t = 1280)]
    pub width: u32,
    #[arg(long, default_value_t = 720)]
    pub height: u32,
    /// Shadow-map size as a multiple of the screen: 0.5, 1, 2 or 3.
    #[arg(long, default_value_t = 3.0)]
    pub sm_ratio: f32,
    #[arg(long, value_enum, default_value_t = Mode::IndirectNoShadows)]
    pub mode: Mode,
    /// VPL angle step in degrees; must divide 90.
    #[arg(long, default_value_t = 5)]
    pub angle: u32,
    /// VPLs per ray (stacked hemispherical shells), 1..=16.
    #[arg(long, default_value_t = 5)]
    pub vpls_per_ray: u32,
    /// Accurate mode: shadow maps from N randomly chosen VPLs, 0..=64 [default: 20].
    #[arg(long)]
    pub indirect_shadow_maps: Option<u32>,
    /// Integrated mode: steps between each pair's projections, 0..=64 [default: 2].
    #[arg(long)]
    pub steps: Option<u32>,
    /// Seed of the accurate mode's random VPL choice.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Evaluate direct light per vertex, as the seed does (default: per fragment).
    #[arg(long)]
    pub direct_per_vertex: bool,
    /// Output PNG (8-bit sRGB).
    #[arg(long, default_value = "lightwave.png")]
    pub out: PathBuf,
    /// Enable VK_LAYER_KHRONOS_validation with synchronization validation.
    #[arg(long)]
    pub validate: bool,
    /// Pick the Vulkan device whose name contains this.
    #[arg(long)]
    pub device: Option<String>,
    /// Print a JSON report on stdout.
    #[arg(long)]
    pub json: bool,
}

impl RenderArgs {
    /// The frame's settings; flags that do not apply to the chosen mode are refused
    /// rather than silently ignored.
    pub fn settings(&self) -> Result<RenderSettings, AppError> {
        if self.steps.is_some() && self.mode != Mode::Integrated {
            return Err(AppError::Input(format!(
                "--steps applies to --mode integrated only, not {} (remove it, or use --indirect-shadow-maps for accurate)",
                self.mode.as_str()
            )));
        }
        if self.indirect_shadow_maps.is_some() && self.mode != Mode::Accurate {
            return Err(AppError::Input(format!(
                "--indirect-shadow-maps applies to --mode accurate only, not {} (integrated always uses 5 maps)",
                self.mode.as_str()
            )));
        }
        let defaults = RenderSettings::default();
        Ok(RenderSettings {
            width: self.width,
            height: self.height,
            sm_ratio: self.sm_ratio,
            mode: self.mode,
            angle: self.angle,
            vpls_per_ray: self.vpls_per_ray,
            direct_per_vertex: self.direct_per_vertex,
            indirect_shadow_maps: self.indirect_shadow_maps.unwrap_or(defaults.indirect_shadow_maps),
            steps: self.steps.unwrap_or(defaults.steps),
            seed: self.seed,
        })
    }
}

/// Looks up a built-in scene, or says which exist.
pub fn load_scene(name: &str) -> Result<Scene, AppError> {
    scene::builtin(name).ok_or_else(|| {
        AppError::Input(format!(
            "unknown --scene '{name}': built-in scenes are {}",
            scene::BUILTIN_SCENES.join(", ")
        ))
    })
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
    pub device: String,
    pub vpl_count: usize,
    pub angle: u32,
    pub vpls_per_ray: u32,
    pub shadow_map: ShadowMapReport,
    pub allocations: Vec<AllocationRow>,
    pub total_bytes: u64,
    pub gpu_ms: Vec<PassTiming>,
    pub gpu_frame_ms: f64,
    pub validation: ValidationReport,
    pub output: String,
}

#[derive(Serialize)]
pub struct ShadowMapReport {
    pub width: u32,
    pub height: u32,
    pub count: u32,
}

#[derive(Serialize)]
pub struct AllocationRow {
    pub name: String,
    pub kind: crate::gpu::MemoryKind,
    pub detail: String,
    pub bytes: u64,
}

#[derive(Serialize)]
pub struct ValidationReport {
    pub enabled: bool,
    pub errors: u32,
    pub warnings: u32,
}

pub fn run(args: &RenderArgs) -> Result<(), AppError> {
    let settings = args.settings()?;
    settings.validate()?;
    let scene = load_scene(&args.scene)?;
    let out = OutputFile::create(&args.out)?;
    let options =
        GpuOptions { validate: args.validate, device_name: args.device.clone(), ..Default::default() };
    let result = render_frame(&options, scene, settings);
    let (frame, validation_counts) = match result {
        Ok(ok) => ok,
        Err(e) => {
            out.discard();
            return Err(e);
        }
    };
    out.write_png(&frame.image)?;
    let report = RenderReport {
        scene: args.scene.clone(),
        vertices: frame.vertices,
        triangles: frame.triangles,
        width: args.width,
        height: args.height,
        mode: args.mode,
        device: frame.device,
        vpl_count: if args.mode.has_indirect() { frame.vpl_count } else { 0 },
        angle: args.angle,
        vpls_per_ray: args.vpls_per_ray,
        shadow_map: ShadowMapReport { width: frame.shadow_map.0, height: frame.shadow_map.1, count: 1 },
        allocations: frame
            .ledger
            .allocations
            .iter()
            .map(|a| AllocationRow {
                name: a.name.clone(),
                kind: a.kind,
                detail: a.detail.clone(),
                bytes: a.bytes,
            })
            .collect(),
        total_bytes: frame.ledger.total_bytes,
        gpu_ms: frame.report.passes.clone(),
        gpu_frame_ms: frame.report.gpu_frame_ms,
        validation: ValidationReport {
            enabled: args.validate,
            errors: validation_counts.0,
            warnings: validation_counts.1,
        },
        output: args.out.display().to_string(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report).map_err(|e| AppError::Runtime(e.to_string()))?);
    } else {
        print_summary(&report);
    }
    if report.validation.errors > 0 {
        return Err(AppError::Runtime(format!(
            "{} validation error(s); rerun with RUST_LOG=warn to see them",
            report.validation.errors
        )));
    }
    Ok(())
}

fn print_summary(r: &RenderReport) {
    println!(
        "{} ({} vertices, {} triangles), {}x{}, mode {}, {} VPLs, on {}",
        r.scene,
        r.vertices,
        r.triangles,
        r.width,
        r.height,
        r.mode.as_str(),
        r.vpl_count,
        r.device
    );
    for p in &r.gpu_ms {
        println!("  {:<18} {:>9.3} ms", p.pass, p.ms);
    }
    println!(
        "  memory: {:.2} MiB in {} allocations",
        r.total_bytes as f64 / (1 << 20) as f64,
        r.allocations.len()
    );
    println!("wrote {}", r.output);
}

/// What a headless frame produced, read back before the device was destroyed.
pub struct RenderedFrame {
    pub image: image::RgbaImage,
    pub report: FrameReport,
    pub ledger: LedgerReport,
    pub vertices: usize,
    pub triangles: usize,
    pub vpl_count: usize,
    pub shadow_map: (u32, u32),
    pub device: String,
}

/// Opens the device, renders one frame, tears everything down, and returns the frame with
/// the validation counts taken *after* teardown (so leaks would count as errors).
pub fn render_frame(
    options: &GpuOptions,
    scene: Scene,
    settings: RenderSettings,
) -> Result<(RenderedFrame, (u32, u32)), AppError> {
    let gpu = Gpu::new(options)?;
    let counts = gpu.validation();
    let frame = (|| -> Result<RenderedFrame, AppError> {
        settings.check_device_limit(gpu.limits().max_image_dimension2_d)?;
        let (vertices, triangles) = (scene.mesh.vertex_count(), scene.mesh.triangle_count());
        let mut renderer = Renderer::new(&gpu, scene, settings.clone())?;
        let report = renderer.render()?;
        let ledger = gpu.ledger();
        Ok(RenderedFrame {
            image: renderer.read_color(),
            report,
            ledger,
            vertices,
            triangles,
            vpl_count: renderer.vpls().len(),
            shadow_map: settings.shadow_map_size(),
            device: gpu.name(),
        })
    })();
    drop(gpu);
    Ok((frame?, (counts.errors(), counts.warnings())))
}

/// The output file, created before any rendering so an unwritable path fails at once;
/// removed again if rendering fails.
struct OutputFile {
    path: PathBuf,
    file: std::fs::File,
}

impl OutputFile {
    fn create(path: &Path) -> Result<OutputFile, AppError> {
        if path.extension().and_then(|e| e.to_str()).map(|e| e.eq_ignore_ascii_case("png")) != Some(true) {
            return Err(AppError::Input(format!("--out {} must end in .png", path.display())));
        }
        let file = std::fs::File::create(path).map_err(|e| {
            AppError::Input(format!("cannot write --out {}: {e} (choose a writable path)", path.display()))
        })?;
        Ok(OutputFile { path: path.to_owned(), file })
    }

    fn write_png(self, image: &image::RgbaImage) -> Result<(), AppError> {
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
