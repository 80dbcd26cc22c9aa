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
//! FLIP ([`flip`]) on the same, and the relative RMSE of the per-vertex indirect
//! irradiance V·E_ind (read back from the renderer), which isolates the indirect light
//! from rasterization and from the direct light that all modes share.
pub mod flip;
mod plot;
mod truth;

use super::flags::GpuArgs;
use super::font;
use super::render::{load_scene_args, SceneArgs};
use super::AppError;
use crate::gpu::Gpu;
use crate::lightwave::renderer::Renderer;
use crate::lightwave::settings::{Mode, RenderSettings, Visibility, Wave};
use crate::scene::Scene;
use glam::Vec3;
use image::{Rgba, RgbaImage};
use plot::{Family, Point};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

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
        if self.truth == Truth::Path && self.wave.is_some() {
            return Err(AppError::Input(
                "--wave applies to --truth vpl only: --truth path compares both waves".into(),
            ));
        }
        Ok(())
    }
}

/// The modes compared, cheapest first within each family; the reference comes last.
pub fn variants(base: &RenderSettings, quick: bool) -> Vec<RenderSettings> {
    // S = 0 is the thesis's "why not just use 5 shadows?": the five maps alone.
    let (maps, steps): (&[u32], &[u32]) =
        if quick { (&[5], &[2]) } else { (&[1, 5, 10, 20], &[0, 2, 6, 10]) };
    let with = |mode, n, s, visibility| RenderSettings {
        mode,
        indirect_shadow_maps: n,
        steps: s,
        visibility,
        ..base.clone()
    };
    let mut all = vec![
        with(Mode::Direct, 0, 0, Visibility::Global),
        with(Mode::IndirectNoShadows, 0, 0, Visibility::Global),
    ];
    for visibility in [Visibility::Global, Visibility::Clustered] {
        all.extend(maps.iter().map(|&n| with(Mode::Accurate, n, 0, visibility)));
        all.extend(steps.iter().map(|&s| with(Mode::Integrated, 0, s, visibility)));
    }
    all.push(with(Mode::Reference, 0, 0, Visibility::Global));
    all
}

fn has_shadows(s: &RenderSettings) -> bool {
    matches!(s.mode, Mode::Accurate | Mode::Integrated)
}

fn clustered(s: &RenderSettings) -> bool {
    has_shadows(s) && s.visibility == Visibility::Clustered
}

/// A file-name-safe name: `surface-accurate-n20`, `volume-integrated-s2-clustered`, …
pub fn slug(s: &RenderSettings) -> String {
    let base = match s.mode {
        Mode::Accurate => format!("accurate-n{}", s.indirect_shadow_maps),
        Mode::Integrated => format!("integrated-s{}", s.steps),
        m => m.as_str().to_owned(),
    };
    let wave = s.wave.as_str();
    if clustered(s) {
        format!("{wave}-{base}-clustered")
    } else {
        format!("{wave}-{base}")
    }
}

/// The mode as the table names it: `accurate N=20`, `integrated S=2`, …
fn mode_name(s: &RenderSettings) -> String {
    match s.mode {
        Mode::Accurate => format!("accurate N={}", s.indirect_shadow_maps),
        Mode::Integrated => format!("integrated S={}", s.steps),
        m => m.as_str().to_owned(),
    }
}

fn visibility_name(s: &RenderSettings) -> &'static str {
    match (has_shadows(s), s.visibility) {
        (false, _) => "-",
        (true, Visibility::Global) => "global",
        (true, Visibility::Clustered) => "clustered",
    }
}

/// A panel's label, in the bitmap font's upper case.
fn label(s: &RenderSettings) -> String {
    let wave = s.wave.as_str().to_uppercase();
    format!("{wave}: {}", mode_label(s))
}

fn mode_label(s: &RenderSettings) -> String {
    let shadows = s.num_indirect_shadows();
    let prefix = if clustered(s) { "CLUSTERED " } else { "" };
    match s.mode {
        Mode::Direct => "DIRECT ONLY".into(),
        Mode::IndirectNoShadows => "INDIRECT, NO SHADOWS".into(),
        Mode::Accurate => format!("{prefix}ACCURATE N={} ({shadows} SHADOWS)", s.indirect_shadow_maps),
        Mode::Integrated => format!("{prefix}INTEGRATED S={} ({shadows} SHADOWS)", s.steps),
        Mode::Reference => "REFERENCE: RAY-CAST VISIBILITY".into(),
    }
}

/// A short tag for the plot: S:D, S:NS, V:A20, S:CI6, V:REF (S surface, V volume).
fn tag(s: &RenderSettings) -> String {
    let c = if clustered(s) { "C" } else { "" };
    let mode = match s.mode {
        Mode::Direct => "D".into(),
        Mode::IndirectNoShadows => "NS".into(),
        Mode::Accurate => format!("{c}A{}", s.indirect_shadow_maps),
        Mode::Integrated => format!("{c}I{}", s.steps),
        Mode::Reference => "REF".into(),
    };
    let wave = match s.wave {
        Wave::Surface => "S",
        Wave::Volume => "V",
    };
    format!("{wave}:{mode}")
}

fn family(s: &RenderSettings) -> Family {
    match (s.mode, clustered(s)) {
        (Mode::Direct | Mode::IndirectNoShadows, _) => Family::Baseline,
        (Mode::Accurate, false) => Family::Accurate,
        (Mode::Accurate, true) => Family::ClusteredAccurate,
        (Mode::Integrated, false) => Family::Integrated,
        (Mode::Integrated, true) => Family::ClusteredIntegrated,
        (Mode::Reference, _) => Family::Reference,
    }
}

/// What one mode produced and cost.
struct Measured {
    settings: RenderSettings,
    image: RgbaImage,
    /// Per-vertex V·E_ind (zero for direct, which has no indirect light).
    irradiance: Vec<Vec3>,
    /// GPU ms per frame; for the reference, the CPU ms of its frame (the ray casts).
    cost_ms: f64,
    memory_bytes: u64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Renders one mode: a first frame, then `frames` more with everything recomputed.
fn measure(gpu: &Gpu, scene: &Scene, s: &RenderSettings, frames: u32) -> Result<Measured, AppError> {
    s.check_device_limit(gpu.limits().max_image_dimension2_d)?;
    let mut renderer = Renderer::new(gpu, scene.clone(), s.clone())?;
    let first = renderer.render()?;
    let cost_ms = if s.mode == Mode::Reference {
        first.cpu_ms
    } else {
        let mut times = vec![first.gpu_frame_ms];
        for _ in 0..frames {
            renderer.invalidate();
            times.push(renderer.render()?.gpu_frame_ms);
        }
        median(times)
    };
    let irradiance = if s.mode.has_indirect() {
        renderer.read_irradiance()?
    } else {
        vec![Vec3::ZERO; scene.mesh.vertex_count()]
    };
    Ok(Measured {
        settings: s.clone(),
        image: renderer.read_color(),
        irradiance,
        cost_ms,
        memory_bytes: gpu.ledger().total_bytes,
    })
}

/// Every mode, on one device; clustered modes the renderer refuses are left out with a
/// note (the estimator may not be built), any other failure ends the command.
fn measure_all(
    gpu: &Gpu,
    scene: &Scene,
    all: &[RenderSettings],
    frames: u32,
) -> Result<Vec<Measured>, AppError> {
    let mut measured = Vec::new();
    for s in all {
        match measure(gpu, scene, s, frames) {
            Ok(m) => {
                let clock = if s.mode == Mode::Reference { "CPU" } else { "GPU" };
                eprintln!("  {:<40} {:>10.1} ms ({clock})", label(s), m.cost_ms);
                measured.push(m);
            }
            Err(e) if clustered(s) => eprintln!("  skipping {}: {}", label(s), e.message()),
            Err(e) => return Err(e),
        }
    }
    Ok(measured)
}

/// What a mode is scored against: a picture and the per-vertex indirect irradiance.
pub struct Yardstick<'a> {
    pub image: &'a RgbaImage,
    pub irradiance: &'a [Vec3],
}

impl<'a> Yardstick<'a> {
    fn of(m: &'a Measured) -> Self {
        Yardstick { image: &m.image, irradiance: &m.irradiance }
    }
}

/// One mode's errors against the truth, and against its own wave's VPL reference.
struct Row {
    rmse: f64,
    psnr: f64,
    flip: f64,
    flip_map: Vec<f32>,
    vertex_rel_rmse: f64,
    /// Per-vertex relative RMSE against the same wave's exact-visibility reference: the
    /// visibility approximation's share of the error (the same as `vertex_rel_rmse` with
    /// `--truth vpl`).
    visibility_rel_rmse: f64,
}

/// RMSE over the RGB channels of two 8-bit images, on [0, 1].
fn image_rmse(a: &RgbaImage, b: &RgbaImage) -> f64 {
    let sum: f64 = a
        .pixels()
        .zip(b.pixels())
        .flat_map(|(p, q)| (0..3).map(move |c| (f64::from(p[c]) - f64::from(q[c])) / 255.0))
        .map(|d| d * d)
        .sum();
    (sum / (3 * a.width() * a.height()).max(1) as f64).sqrt()
}

/// sqrt(Σ|a − r|² / Σ|r|²) over vertices (rgb vectors): 0 exact, 1 for all-zero `a`.
pub fn relative_rmse(a: &[Vec3], r: &[Vec3]) -> f64 {
    let err: f64 = a.iter().zip(r).map(|(x, y)| f64::from((*x - *y).length_squared())).sum();
    let norm: f64 = r.iter().map(|y| f64::from(y.length_squared())).sum();
    if norm == 0.0 {
        return if err == 0.0 { 0.0 } else { f64::INFINITY };
    }
    (err / norm).sqrt()
}

impl Row {
    fn new(m: &Measured, truth: &Yardstick, vpl_reference: &Measured) -> Row {
        let rmse = image_rmse(&m.image, truth.image);
        let flip_map = flip::flip_map(truth.image, &m.image, flip::default_pixels_per_degree());
        Row {
            rmse,
            psnr: if rmse == 0.0 { f64::INFINITY } else { -20.0 * rmse.log10() },
            flip: flip::mean(&flip_map),
            flip_map,
            vertex_rel_rmse: relative_rmse(&m.irradiance, truth.irradiance),
            visibility_rel_rmse: relative_rmse(&m.irradiance, &vpl_reference.irradiance),
        }
    }
}

fn mib(bytes: u64) -> f64 {
    bytes as f64 / (1u64 << 20) as f64
}

const CSV_HEADER: &str =
    "variant,wave,mode,visibility,maps,shadows,cost_ms,cost_clock,memory_mib,rmse,psnr_db,flip,\
vertex_rel_rmse,visibility_rel_rmse";

fn csv_table(results: &[(Measured, Row)]) -> String {
    let mut out = format!("{CSV_HEADER}\n");
    for (m, r) in results {
        let s = &m.settings;
        let clock = if s.mode == Mode::Reference { "cpu" } else { "gpu" };
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{:.3},{clock},{:.3},{:.6},{:.3},{:.6},{:.6},{:.6}",
            slug(s),
            s.wave.as_str(),
            s.mode.as_str(),
            visibility_name(s),
            s.indirect_map_count(),
            s.num_indirect_shadows(),
            m.cost_ms,
            mib(m.memory_bytes),
            r.rmse,
            r.psnr,
            r.flip,
            r.vertex_rel_rmse,
            r.visibility_rel_rmse
        );
    }
    out
}

fn markdown_table(results: &[(Measured, Row)]) -> String {
    let mut out = String::from(
        "| Wave | Mode | Visibility | Shadow maps | Shadows | ms / frame | Memory (MiB) | RMSE | PSNR (dB) | FLIP | \
         Per-vertex rel. RMSE | vs own VPL reference |\n\
         |---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for (m, r) in results {
        let s = &m.settings;
        let cost = if s.mode == Mode::Reference {
            format!("{:.0} (CPU)", m.cost_ms)
        } else {
            format!("{:.1}", m.cost_ms)
        };
        let psnr = if r.psnr.is_finite() { format!("{:.2}", r.psnr) } else { "inf".into() };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {cost} | {:.1} | {:.4} | {psnr} | {:.4} | {:.4} | {:.4} |",
            s.wave.as_str(),
            mode_name(s),
            visibility_name(s),
            s.shadow_map_count(),
            s.num_indirect_shadows(),
            mib(m.memory_bytes),
            r.rmse,
            r.flip,
            r.vertex_rel_rmse,
            r.visibility_rel_rmse
        );
    }
    out
}

/// Frames of one size side by side, `columns` per row, each under its label.
fn labelled_grid(panels: &[(String, RgbaImage)], columns: usize) -> RgbaImage {
    let (w, h) = panels[0].1.dimensions();
    let scale = (w / 320).max(1);
    let band = 13 * scale;
    let columns = columns.min(panels.len()).max(1) as u32;
    let rows = panels.len().div_ceil(columns as usize) as u32;
    let mut grid = RgbaImage::from_pixel(columns * w, rows * (h + band), Rgba([24, 24, 24, 255]));
    for (i, (text, img)) in panels.iter().enumerate() {
        let (x, y) = ((i as u32 % columns) * w, (i as u32 / columns) * (h + band));
        font::draw_text(&mut grid, x + 3 * scale, y + 3 * scale, text, scale, Rgba([255, 255, 255, 255]));
        image::imageops::replace(&mut grid, img, x as i64, (y + band) as i64);
    }
    grid
}

/// A black–purple–orange–yellow ramp for values in [0, 1] (hand-made, magma-like).
fn heat_color(v: f32) -> Rgba<u8> {
    const STOPS: [[f32; 3]; 5] = [
        [0.0, 0.0, 4.0],
        [80.0, 18.0, 123.0],
        [183.0, 55.0, 121.0],
        [252.0, 137.0, 97.0],
        [252.0, 253.0, 191.0],
    ];
    let t = v.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f32;
    let c = |k: usize| (STOPS[i][k] + (STOPS[i + 1][k] - STOPS[i][k]) * f).round() as u8;
    Rgba([c(0), c(1), c(2), 255])
}

fn heat_map(map: &[f32], w: u32, h: u32) -> RgbaImage {
    RgbaImage::from_fn(w, h, |x, y| heat_color(map[(y * w + x) as usize]))
}

fn write_png(img: &RgbaImage, path: &Path) -> Result<(), AppError> {
    let rgb = image::DynamicImage::ImageRgba8(img.clone()).to_rgb8();
    rgb.save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| AppError::Runtime(format!("writing {}: {e}", path.display())))
}

fn write_text(text: &str, path: &Path) -> Result<(), AppError> {
    std::fs::write(path, text).map_err(|e| AppError::Runtime(format!("writing {}: {e}", path.display())))
}

/// Creates `--out` and its `heat` folder before anything is rendered.
fn create_out_dir(dir: &Path) -> Result<(), AppError> {
    std::fs::create_dir_all(dir.join("heat")).map_err(|e| {
        AppError::Input(format!("cannot create --out {}: {e} (choose a writable folder)", dir.display()))
    })
}

/// Images with their labels, for [`labelled_grid`].
type Labelled = Vec<(String, RgbaImage)>;

/// Writes each mode's FLIP map as a heat map; returns the labelled maps and the paths.
/// The VPL reference has one too when it is not itself the truth.
fn write_heat_maps(
    dir: &Path,
    results: &[(Measured, Row)],
    truth: Truth,
) -> Result<(Labelled, Vec<PathBuf>), AppError> {
    let (w, h) = results[0].0.image.dimensions();
    let (mut maps, mut written) = (Vec::new(), Vec::new());
    let scored = results.iter().filter(|(m, _)| truth == Truth::Path || m.settings.mode != Mode::Reference);
    for (m, r) in scored {
        let img = heat_map(&r.flip_map, w, h);
        let path = dir.join("heat").join(format!("{}.png", slug(&m.settings)));
        write_png(&img, &path)?;
        maps.push((format!("{}: FLIP {:.3}", label(&m.settings), r.flip), img));
        written.push(path);
    }
    Ok((maps, written))
}

fn plot_points(results: &[(Measured, Row)]) -> Vec<Point> {
    results
        .iter()
        .map(|(m, r)| Point {
            tag: tag(&m.settings),
            family: family(&m.settings),
            cost_ms: m.cost_ms,
            flip: r.flip,
            vertex_error: r.vertex_rel_rmse,
        })
        .collect()
}

/// Writes every output file; returns their paths. `truth_panel` leads the grid when the
/// truth is a picture of its own.
fn write_outputs(
    dir: &Path,
    results: &[(Measured, Row)],
    truth: Truth,
    truth_panel: Option<(String, RgbaImage)>,
) -> Result<Vec<PathBuf>, AppError> {
    let (heat, mut written) = write_heat_maps(dir, results, truth)?;
    let mut frames: Labelled = truth_panel.into_iter().collect();
    frames.extend(results.iter().map(|(m, _)| (label(&m.settings), m.image.clone())));
    let plot = plot::cost_error_plot(&plot_points(results)).map_err(AppError::Runtime)?;
    let mut path = |name: &str| {
        let p = dir.join(name);
        written.push(p.clone());
        p
    };
    write_png(&labelled_grid(&frames, 4), &path("grid.png"))?;
    write_png(&labelled_grid(&heat, 4), &path("heatmaps.png"))?;
    write_png(&plot, &path("plot.png"))?;
    write_text(&markdown_table(results), &path("table.md"))?;
    write_text(&csv_table(results), &path("table.csv"))?;
    Ok(written)
}

/// Scores every mode: against the path tracer's truth if there is one, else against its
/// own wave's VPL reference, and always against that reference for the visibility share.
fn score(measured: Vec<Measured>, path_truth: Option<&truth::PathTruth>) -> Vec<(Measured, Row)> {
    let rows: Vec<Row> = measured
        .iter()
        .map(|m| {
            let own_reference = measured
                .iter()
                .find(|r| r.settings.mode == Mode::Reference && r.settings.wave == m.settings.wave)
                .expect("every wave has its reference");
            let yardstick = match path_truth {
                Some(t) => t.yardstick(),
                None => Yardstick::of(own_reference),
            };
            Row::new(m, &yardstick, own_reference)
        })
        .collect();
    measured.into_iter().zip(rows).collect()
}

pub fn run(args: &CompareArgs) -> Result<(), AppError> {
    args.check_truth_flags()?;
    let all: Vec<RenderSettings> =
        args.waves().into_iter().flat_map(|wave| variants(&args.base(wave), args.quick)).collect();
    for s in &all {
        s.validate()?;
    }
    let scene = load_scene_args(&args.scene)?.scene;
    create_out_dir(&args.out)?;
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
    let measured = measure_all(&gpu, &scene, &all, args.frames);
    drop(gpu);
    let results = score(measured?, path_truth.as_ref());
    let mut written = match &path_truth {
        Some(t) => t.write(&args.out)?,
        None => Vec::new(),
    };
    let panel = path_truth.as_ref().map(|t| (t.label(), t.srgb.clone()));
    written.extend(write_outputs(&args.out, &results, args.truth, panel)?);
    print!("{}", markdown_table(&results));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_full_comparison_has_every_mode_and_the_reference_last() {
        let all = variants(&RenderSettings::default(), false);
        let slugs: Vec<String> = all.iter().map(slug).collect();
        assert_eq!(slugs.len(), 2 + 2 * 8 + 1);
        for s in [
            "direct",
            "indirect-no-shadows",
            "accurate-n1",
            "accurate-n20",
            "integrated-s0",
            "integrated-s10",
        ] {
            assert!(slugs.contains(&format!("surface-{s}")), "{s}");
        }
        assert!(slugs.contains(&"surface-integrated-s6-clustered".to_string()));
        assert_eq!(slugs.last().unwrap(), "surface-reference");
        assert_eq!(variants(&RenderSettings::default(), true).len(), 7);
    }

    #[test]
    fn errors_of_identical_and_different_frames() {
        let a = RgbaImage::from_pixel(4, 4, Rgba([10, 20, 30, 255]));
        let b = RgbaImage::from_pixel(4, 4, Rgba([10, 20, 81, 255]));
        assert_eq!(image_rmse(&a, &a), 0.0);
        assert!((image_rmse(&a, &b) - (51.0 / 255.0) / 3f64.sqrt()).abs() < 1e-12);
        let r = [Vec3::ONE, Vec3::X];
        assert_eq!(relative_rmse(&r, &r), 0.0);
        assert_eq!(relative_rmse(&[Vec3::ZERO; 2], &r), 1.0);
    }

    #[test]
    fn heat_colors_run_from_black_to_pale_yellow() {
        assert_eq!(heat_color(0.0), Rgba([0, 0, 4, 255]));
        assert_eq!(heat_color(1.0), Rgba([252, 253, 191, 255]));
        assert_eq!(heat_color(2.0), heat_color(1.0));
        let lum = |c: Rgba<u8>| c[0] as u32 + c[1] as u32 + c[2] as u32;
        assert!((0..10).all(|i| lum(heat_color(i as f32 / 10.0)) < lum(heat_color((i + 1) as f32 / 10.0))));
    }

    #[test]
    fn tables_have_a_line_per_mode() {
        let s = RenderSettings { width: 2, height: 2, ..Default::default() };
        let m = |mode| Measured {
            settings: RenderSettings { mode, ..s.clone() },
            image: RgbaImage::new(2, 2),
            irradiance: vec![Vec3::ONE],
            cost_ms: 1.5,
            memory_bytes: 1 << 20,
        };
        let results: Vec<(Measured, Row)> = [Mode::Direct, Mode::Reference]
            .into_iter()
            .map(|mode| {
                let (a, b) = (m(mode), m(Mode::Reference));
                let row = Row::new(&a, &Yardstick::of(&b), &b);
                (a, row)
            })
            .collect();
        let csv = csv_table(&results);
        assert_eq!(csv.lines().count(), 3);
        assert!(csv.lines().all(|l| l.split(',').count() == CSV_HEADER.split(',').count()));
        let md = markdown_table(&results);
        assert!(
            md.contains("| surface | reference | - | 1 | 0 | 2 (CPU) | 1.0 | 0.0000 | inf | 0.0000 | 0.0000 | 0.0000 |"),
            "{md}"
        );
    }
}
