//! `lightwave bench --gather`: VPL×vertex evaluations per second of the per-vertex gather,
//! the GPU compute shader against the rayon CPU reference, side by side in one run.
//!
//! * GPU: the GPU timestamps around the "gather" pass of [`Renderer::render`]. A frame
//!   recomputes the gather only when something moved, so each sample calls
//!   [`Renderer::invalidate`] first; the frame's other passes (shadow map, raster,
//!   readback) are not counted. The frame is kept small (160×90,
//!   shadow map 1×) because its size does not change the per-vertex work.
//! * CPU, three ways, on the same positions, normals, VPLs and d_min, by the wall clock:
//!   the oracle [`reference::gather_cpu`] (rayon over vertices, f64 sums, written to be
//!   obviously right), [`reference::gather_cpu_fast`] (rayon, the shaders' algebra and
//!   early-out, f32 sums, one VPL at a time), and [`gather_simd::gather_cpu_simd`]
//!   (struct of arrays, 16 VPLs a step in SIMD lanes, AVX-512 or AVX2 chosen at run time,
//!   all cores): the strongest opponent we could write, and the ratio that counts.
//!
//! * The cut gather (`--gather cut`, light_tree.rs) on the same device, timed the same
//!   way, with the evaluations its shader counted, its per-vertex relative RMSE against
//!   the full gather's irradiance (the f64 oracle's), and a check against its CPU oracle
//!   (the same tiles, estimates and cuts): a cut that strays from its oracle fails.
//!
//! `--angles` sweeps the VPL count (a = 1° is 162,005 VPLs at K = 5); each scene and
//! angle is a row. The frame leaves the surface wave's near field off: this measures
//! the VPL gather. Rows are measured minutes apart, and a shared machine's speed drifts
//! in minutes, so the cut's growth over the sweep is timed on its own: each later
//! angle's cut in turns with the first angle's (`cut_growth`).
//!
//! Each side gets one warm-up and then `--runs` timed repetitions; the report gives the
//! median with min and max, and the throughput vertices × VPLs / median. Before a scene's
//! figures count, the GPU's irradiance is checked against the CPU's to 1e-3 relative
//! ([`compare`]): a fast wrong kernel is not a result, so a mismatch fails the run.
use crate::app::flags::GpuArgs;
use crate::app::session::{checked_renderer, load_scene};
use crate::app::table::{Align, Cell, Table};
use crate::app::AppError;
use crate::gpu::Gpu;
use crate::lightwave::renderer::{pass, Renderer};
use crate::lightwave::settings::{GatherMethod, Mode, NearField, RenderSettings, Wave};
use crate::lightwave::{gather_simd, light_tree, reference};
use crate::scene::Scene;
use glam::Vec3;
use serde::Serialize;
use std::time::Instant;

/// GPU and CPU irradiance must agree to this, per channel, relative to the CPU value.
pub const REL_TOLERANCE: f64 = 1e-3;
/// The absolute floor, as a fraction of the largest CPU irradiance of the scene: a vertex
/// that gets (almost) nothing is dominated by the f32 rounding of the many terms summed
/// for its brighter neighbours and by grazing terms that round to 0 on one side and not
/// the other, neither of which says anything about the kernel.
pub const FLOOR_FRACTION: f64 = 1e-6;

#[derive(clap::Args, Debug, Clone)]
pub struct GatherBenchArgs {
    /// Comma-separated built-in scenes.
    #[arg(long, default_value = "cornell,cornell-dense")]
    pub scenes: String,
    /// Timed repetitions of each side per scene (after one warm-up each).
    #[arg(long, default_value_t = 7)]
    pub runs: u32,
    /// Comma-separated VPL angle steps in degrees, each dividing 90: one row per scene
    /// and angle (5: 6,485 VPLs at K = 5; 1: 162,005).
    #[arg(long, default_value = "5")]
    pub angles: String,
    /// The cut gather's error bound per cluster, relative to a vertex's light.
    #[arg(long, default_value_t = crate::lightwave::settings::DEFAULT_CUT_ERROR)]
    pub cut_error: f32,
    /// VPLs per ray (stacked hemispherical shells), 1..=16.
    #[arg(long, default_value_t = 5)]
    pub vpls_per_ray: u32,
    /// The wave gathered [default: volume, whose VPL count is exactly the thesis's; the
    /// surface wave's is what its traced rays make].
    #[arg(long, value_enum)]
    pub wave: Option<Wave>,
    /// --validate slows the GPU side: timings are then not representative.
    #[command(flatten)]
    pub gpu: GpuArgs,
    /// Print a JSON array on stdout (one object per row) instead of the Markdown table.
    #[arg(long)]
    pub json: bool,
    /// Also write a PNG chart of gather time against VPL count (full, cut and the SIMD
    /// CPU gather; log time), one line per scene and gather.
    #[arg(long)]
    pub plot: Option<std::path::PathBuf>,
}

/// Median, min and max of a set of timings (milliseconds).
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Stats {
    pub median_ms: f64,
    pub min_ms: f64,
    pub max_ms: f64,
}

impl Stats {
    /// # Panics
    /// If `samples` is empty.
    pub fn of(samples: &[f64]) -> Stats {
        assert!(!samples.is_empty(), "at least one sample");
        let mut s = samples.to_vec();
        s.sort_by(f64::total_cmp);
        let n = s.len();
        let median = if n % 2 == 1 { s[n / 2] } else { 0.5 * (s[n / 2 - 1] + s[n / 2]) };
        Stats { median_ms: median, min_ms: s[0], max_ms: s[n - 1] }
    }
}

/// How far the GPU's irradiance is from the CPU reference.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Agreement {
    /// max |gpu − cpu| / |cpu| over the channels whose CPU value is above the floor.
    pub worst_relative_error: f64,
    /// The absolute floor used: [`FLOOR_FRACTION`] × the largest CPU channel value.
    pub absolute_floor: f64,
    /// Channels whose CPU value is at or below the floor (held to the floor only).
    pub channels_at_floor: usize,
    /// Channels with |gpu − cpu| > REL_TOLERANCE·|cpu| + floor (or a non-finite GPU value).
    pub failures: usize,
    /// The first failing vertex, if any.
    pub first_failure: Option<usize>,
}

impl Agreement {
    pub fn passes(&self) -> bool {
        self.failures == 0
    }
}

/// Compares per-vertex irradiance channel by channel: pass iff
/// |gpu − cpu| ≤ [`REL_TOLERANCE`]·|cpu| + [`FLOOR_FRACTION`]·max(cpu).
///
/// # Panics
/// If the two have different lengths.
pub fn compare(gpu: &[Vec3], cpu: &[Vec3]) -> Agreement {
    assert_eq!(gpu.len(), cpu.len(), "one GPU value per CPU value");
    let max = cpu.iter().map(|c| f64::from(c.abs().max_element())).fold(0.0, f64::max);
    let floor = FLOOR_FRACTION * max;
    let mut a = Agreement {
        worst_relative_error: 0.0,
        absolute_floor: floor,
        channels_at_floor: 0,
        failures: 0,
        first_failure: None,
    };
    for (v, (g, c)) in gpu.iter().zip(cpu).enumerate() {
        for ch in 0..3 {
            let (g, c) = (f64::from(g[ch]), f64::from(c[ch]));
            let err = (g - c).abs();
            if err.is_nan() || err > REL_TOLERANCE * c.abs() + floor {
                a.failures += 1;
                a.first_failure.get_or_insert(v);
            }
            if c.abs() > floor {
                a.worst_relative_error = a.worst_relative_error.max(err / c.abs());
            } else {
                a.channels_at_floor += 1;
            }
        }
    }
    a
}

/// One scene's figures at one VPL count (a row).
#[derive(Clone, Debug, Serialize)]
pub struct SceneResult {
    pub scene: String,
    pub device: String,
    /// The wave whose VPLs were gathered, and whether validation was on (its timings
    /// are then not representative): each row carries its own context.
    pub wave: Wave,
    pub validation: bool,
    pub angle: u32,
    pub vertices: usize,
    pub vpls: usize,
    /// The full gather's GPU median (ms), and the cut gather's: the median over runs of
    /// its GPU time plus the host's choice of its tiles' cuts (on a CPU device, the same
    /// cores), then each part's own median over the runs (so the two parts need not sum
    /// to `cut_ms` exactly).
    pub full_ms: f64,
    pub cut_ms: f64,
    pub cut_gpu_ms: f64,
    pub cut_host_ms: f64,
    /// full_ms / cut_ms.
    pub speedup: f64,
    /// VPL evaluations of the full gather (vertices × VPLs) over the cut's (bounds and
    /// representatives, as its shader counted them).
    pub evaluations_ratio: f64,
    pub full_evaluations: u64,
    pub cut_evaluations: u64,
    /// The cut's per-vertex relative RMSE against the full gather's irradiance (its f64
    /// CPU oracle's).
    pub rel_rmse: f64,
    pub cut_error: f32,
    /// This row's cut time over the sweep's first angle's on the same scene, the two
    /// timed in turns (the median of `--runs` paired ratios; 1 for the first angle): the
    /// cut's growth with the VPL count, free of the drift a machine's speed has between
    /// rows measured minutes apart.
    pub cut_growth: f64,
    /// The SIMD CPU gather's median (ms).
    pub cpu_simd_ms: f64,
    /// The share of vertices whose GPU cut matches the CPU oracle's to 1e-3.
    pub cut_oracle_share: f64,
    pub gpu: Stats,
    pub cut: Stats,
    /// The f64 oracle.
    pub cpu: Stats,
    /// The same algebra as the shader, f32.
    pub cpu_fast: Stats,
    /// Struct of arrays, SIMD over VPLs, all cores.
    pub cpu_simd: Stats,
    /// Billions of VPL×vertex evaluations per second at the median.
    pub gpu_gevals_per_s: f64,
    pub cpu_gevals_per_s: f64,
    pub cpu_fast_gevals_per_s: f64,
    pub cpu_simd_gevals_per_s: f64,
    /// GPU throughput over the oracle's (= CPU median / GPU median).
    pub gpu_over_cpu: f64,
    /// GPU throughput over the fast CPU gather's.
    pub gpu_over_cpu_fast: f64,
    /// GPU throughput over the SIMD CPU gather's: the fair ratio, whichever way it falls.
    pub gpu_over_cpu_simd: f64,
    pub agreement: Agreement,
}

/// The whole run (its rows are the `--json` array).
#[derive(Clone, Debug, Serialize)]
pub struct GatherBenchReport {
    pub device: String,
    pub device_type: String,
    pub rayon_threads: usize,
    pub angles: Vec<u32>,
    pub vpls_per_ray: u32,
    pub runs: u32,
    pub validation: bool,
    pub relative_tolerance: f64,
    pub scenes: Vec<SceneResult>,
}

/// The frame each GPU sample renders at angle `angle`: small, since only the per-vertex
/// gather is timed.
fn bench_settings(args: &GatherBenchArgs, angle: u32) -> RenderSettings {
    RenderSettings {
        width: 160,
        height: 90,
        sm_ratio: 1.0,
        mode: Mode::IndirectNoShadows,
        // The volume wave has exactly the thesis's VPL count, which is this benchmark's axis.
        wave: args.wave.unwrap_or(Wave::Volume),
        angle,
        vpls_per_ray: args.vpls_per_ray,
        near_field: NearField::Off,
        cut_error: args.cut_error,
        ..Default::default()
    }
}

/// `--angles` as numbers (each then checked with the rest of the settings).
fn parse_angles(text: &str) -> Result<Vec<u32>, AppError> {
    let angles: Vec<u32> = text
        .split(',')
        .map(str::trim)
        .filter(|a| !a.is_empty())
        .map(|a| {
            a.parse()
                .map_err(|_| AppError::Input(format!("--angles: '{a}' is not a whole number of degrees")))
        })
        .collect::<Result<_, _>>()?;
    if angles.is_empty() {
        return Err(AppError::Input(format!("--angles '{text}' names no angle: give a list such as 5,2,1")));
    }
    Ok(angles)
}

/// Checks every flag and loads every scene before the device is opened.
/// What a run measures: the settings of each angle, and each named scene.
type Plan = (Vec<RenderSettings>, Vec<(String, Scene)>);

fn parse(args: &GatherBenchArgs) -> Result<Plan, AppError> {
    if args.runs == 0 {
        return Err(AppError::Input("--runs 0: use at least 1 timed repetition (7 is the default)".into()));
    }
    let settings: Vec<RenderSettings> =
        parse_angles(&args.angles)?.into_iter().map(|a| bench_settings(args, a)).collect();
    for s in &settings {
        s.validate()?;
    }
    let names: Vec<&str> = args.scenes.split(',').map(str::trim).filter(|s| !s.is_empty()).collect();
    if names.is_empty() {
        return Err(AppError::Input(format!(
            "--scenes '{}' names no scene: give a comma-separated list such as cornell,cornell-dense",
            args.scenes
        )));
    }
    let scenes =
        names.iter().map(|&n| Ok((n.to_string(), load_scene(n)?))).collect::<Result<_, AppError>>()?;
    Ok((settings, scenes))
}

pub fn run(args: &GatherBenchArgs) -> Result<(), AppError> {
    let (settings, scenes) = parse(args)?;
    if args.gpu.validate {
        eprintln!("note: --validate slows the GPU side; these timings are not representative");
    }
    let gpu = Gpu::new(&args.gpu.options(None))?;
    let counts = gpu.validation();
    let (device, device_type) = (gpu.name(), gpu.device_type());
    let results = (|| -> Result<Vec<SceneResult>, AppError> {
        let mut results = Vec::with_capacity(scenes.len() * settings.len());
        for (name, scene) in &scenes {
            let first = results.len();
            for s in &settings {
                s.check_device_limit(gpu.limits().max_image_dimension2_d)?;
                eprintln!("bench --gather: {name}, a = {}°", s.angle);
                results.push(bench_scene(
                    &gpu,
                    (name.clone(), scene.clone()),
                    s,
                    args.runs,
                    args.gpu.validate,
                )?);
            }
            if settings.len() > 1 {
                let mut base = cut_renderer(&gpu, scene, &settings[0])?;
                for (row, s) in results[first + 1..].iter_mut().zip(&settings[1..]) {
                    eprintln!(
                        "bench --gather: {name}, the cut at a = {}° and {}° in turns",
                        settings[0].angle, s.angle
                    );
                    row.cut_growth = cut_growth(&mut base, cut_renderer(&gpu, scene, s)?, args.runs)?;
                }
            }
        }
        Ok(results)
    })();
    // Teardown first, so that leaks reported at vkDestroyDevice count too.
    drop(gpu);
    let report = GatherBenchReport {
        device,
        device_type,
        rayon_threads: rayon::current_num_threads(),
        angles: settings.iter().map(|s| s.angle).collect(),
        vpls_per_ray: args.vpls_per_ray,
        runs: args.runs,
        validation: args.gpu.validate,
        relative_tolerance: REL_TOLERANCE,
        scenes: results?,
    };
    if args.json {
        let rows =
            serde_json::to_string_pretty(&report.scenes).map_err(|e| AppError::Runtime(e.to_string()))?;
        println!("{rows}");
    } else {
        print_table(&report);
    }
    if let Some(path) = &args.plot {
        crate::chart::write_png(&time_chart(&report), path).map_err(AppError::Runtime)?;
        eprintln!("wrote {}", path.display());
    }
    if counts.errors() > 0 {
        return Err(AppError::Runtime(format!(
            "{} validation error(s); rerun with RUST_LOG=warn to see them",
            counts.errors()
        )));
    }
    let wrong: Vec<String> = report
        .scenes
        .iter()
        .filter(|s| !s.agreement.passes())
        .map(|s| {
            format!(
                "{} a = {}: {} channel(s) off, first at vertex {:?}, worst relative error {:.3e}",
                s.scene,
                s.angle,
                s.agreement.failures,
                s.agreement.first_failure,
                s.agreement.worst_relative_error
            )
        })
        .collect();
    if !wrong.is_empty() {
        return Err(AppError::Runtime(format!(
            "the GPU gather disagrees with the CPU reference beyond {REL_TOLERANCE:e} relative, so its timings mean nothing: {}",
            wrong.join("; ")
        )));
    }
    let strayed: Vec<String> = report
        .scenes
        .iter()
        .filter(|s| s.cut_oracle_share < CUT_ORACLE_SHARE)
        .map(|s| format!("{} a = {}: {:.1}% of vertices", s.scene, s.angle, 100.0 * s.cut_oracle_share))
        .collect();
    if !strayed.is_empty() {
        return Err(AppError::Runtime(format!(
            "the GPU's cut gather strays from its CPU oracle, so its timings mean nothing: only {} match",
            strayed.join("; ")
        )));
    }
    Ok(())
}

/// Gather time against VPL count: per scene, the full and the cut gather on the device
/// and the SIMD CPU gather, each a line over the sweep's angles.
fn time_chart(report: &GatherBenchReport) -> crate::chart::Chart {
    use crate::chart::{Chart, Series};
    type Gather = (&'static str, [u8; 3], fn(&SceneResult) -> f64);
    let gathers: [Gather; 3] = [
        ("full gather (GPU)", [214, 39, 40], |r| r.full_ms),
        ("cut gather (GPU + host)", [31, 119, 180], |r| r.cut_ms),
        ("SIMD CPU full gather", [44, 160, 44], |r| r.cpu_simd_ms),
    ];
    let mut scenes: Vec<&str> = report.scenes.iter().map(|r| r.scene.as_str()).collect();
    scenes.dedup();
    let series = scenes
        .iter()
        .enumerate()
        .flat_map(|(i, &scene)| {
            gathers.iter().map(move |&(what, color, ms)| {
                let mut points: Vec<(f64, f64)> = report
                    .scenes
                    .iter()
                    .filter(|r| r.scene == scene)
                    .map(|r| (r.vpls as f64 / 1000.0, ms(r)))
                    .collect();
                points.sort_by(|a, b| a.0.total_cmp(&b.0));
                Series { name: format!("{scene}: {what}"), color, dashed: i > 0, markers: true, points }
            })
        })
        .collect();
    Chart {
        title: format!("Gather time against VPL count ({})", report.device),
        x_label: "VPLs (thousands)".into(),
        y_label: "gather ms (log)".into(),
        series,
        log_y: true,
        x_ticks: None,
    }
}

/// The share of vertices whose cut must match the CPU oracle's to 1e-3 (a bound within
/// rounding of its threshold may tip the other way on the GPU; tests/cut_gather.rs).
pub const CUT_ORACLE_SHARE: f64 = 0.99;

/// The gather pass's GPU time of one frame that recomputes it.
fn gather_ms(renderer: &mut Renderer) -> Result<f64, AppError> {
    // A frame recomputes the gather only when something moved, so each sample first
    // invalidates the renderer's results (the VPLs stay cached: the light did not move).
    // The other passes the frame then redoes (shadow map, raster, readback) are not counted.
    renderer.invalidate();
    let report = renderer.render()?;
    if !report.recomputed.gather {
        return Err(AppError::Runtime("the frame skipped the gather after invalidate()".into()));
    }
    report.pass_ms(pass::GATHER).ok_or_else(|| {
        AppError::Runtime(
            "no GPU timestamp for the gather pass: this device's queue cannot time (timestampValidBits = 0)"
                .into(),
        )
    })
}

/// One warm-up (which also computes and uploads the VPLs), then `runs` timed gathers.
fn gpu_samples(renderer: &mut Renderer, runs: u32) -> Result<Vec<f64>, AppError> {
    gather_ms(renderer)?;
    (0..runs).map(|_| gather_ms(renderer)).collect()
}

/// One cut gather's time (ms): its GPU time and the host's choice of its cuts.
fn cut_sample(renderer: &mut Renderer) -> Result<f64, AppError> {
    Ok(gather_ms(renderer)? + renderer.cut_selection_ms())
}

/// A renderer of `scene` with the cut gather and otherwise `settings`.
fn cut_renderer(gpu: &Gpu, scene: &Scene, settings: &RenderSettings) -> Result<Renderer, AppError> {
    checked_renderer(gpu, scene.clone(), &RenderSettings { gather: GatherMethod::Cut, ..settings.clone() })
}

/// `other`'s cut time over `base`'s (one scene at two angles): after a warm-up each,
/// `runs` pairs timed in turns, so that both sides of each ratio see the machine alike,
/// the side that goes first alternating from pair to pair (whatever going first or
/// second costs, each side pays it equally); the median of the pairs' ratios.
fn cut_growth(base: &mut Renderer, mut other: Renderer, runs: u32) -> Result<f64, AppError> {
    // The warm-ups.
    cut_sample(base)?;
    cut_sample(&mut other)?;
    let pair = |k: u32, base: &mut Renderer, other: &mut Renderer| -> Result<f64, AppError> {
        if k.is_multiple_of(2) {
            let o = cut_sample(other)?;
            Ok(o / cut_sample(base)?)
        } else {
            let b = cut_sample(base)?;
            Ok(cut_sample(other)? / b)
        }
    };
    let ratios = (0..runs).map(|k| pair(k, base, &mut other)).collect::<Result<Vec<_>, AppError>>()?;
    // Stats takes the middle of any samples, here ratios.
    Ok(Stats::of(&ratios).median_ms)
}

/// The cut gather's figures on one scene: its timings, evaluations and irradiance, and
/// the share of vertices that match its CPU oracle.
struct CutRun {
    /// Per run: the GPU's time and the host's (choosing the tiles' cuts).
    samples: Vec<(f64, f64)>,
    evaluations: u64,
    irradiance: Vec<Vec3>,
    oracle_share: f64,
}

fn bench_cut(gpu: &Gpu, scene: Scene, settings: &RenderSettings, runs: u32) -> Result<CutRun, AppError> {
    let mut renderer = cut_renderer(gpu, &scene, settings)?;
    gather_ms(&mut renderer)?;
    let samples = (0..runs)
        .map(|_| Ok((gather_ms(&mut renderer)?, renderer.cut_selection_ms())))
        .collect::<Result<Vec<_>, AppError>>()?;
    let irradiance = renderer.read_irradiance()?;
    let evaluations =
        renderer.read_gather_evaluations()?.iter().map(|&e| e as f64).sum::<f64>().round() as u64;
    let (positions, normals) = (&renderer.scene.world_positions(), &renderer.scene.world_normals());
    let (tree, cut_error) = (renderer.light_tree(), renderer.settings.cut_error);
    let oracle = light_tree::gather_cut(positions, normals, tree, renderer.falloff, cut_error);
    let max = oracle.iter().map(|c| c.irradiance.max_element()).fold(0.0, f32::max);
    let matching = irradiance
        .iter()
        .zip(&oracle)
        .filter(|(g, c)| {
            (**g - c.irradiance).abs().max_element() <= 1e-3 * c.irradiance.max_element() + 1e-6 * max
        })
        .count();
    let oracle_share = matching as f64 / irradiance.len().max(1) as f64;
    Ok(CutRun { samples, evaluations, irradiance, oracle_share })
}

/// Times both sides on one scene and checks that they agree; `validation` is whether
/// the device runs with the validation layer (the row says so).
fn bench_scene(
    gpu: &Gpu,
    (name, scene): (String, Scene),
    settings: &RenderSettings,
    runs: u32,
    validation: bool,
) -> Result<SceneResult, AppError> {
    let mut renderer = checked_renderer(gpu, scene.clone(), settings)?;
    let gpu_samples = gpu_samples(&mut renderer, runs)?;
    let gpu_irradiance = renderer.read_irradiance()?;

    // CPU: the same inputs the GPU had.
    let vpls = renderer.vpls().to_vec();
    // World space, as the renderer gathers (the scene's objects may be placed).
    let (positions, normals) = (&renderer.scene.world_positions(), &renderer.scene.world_normals());
    let falloff = renderer.falloff;
    let mut cpu_irradiance = reference::gather_cpu(positions, normals, &vpls, falloff);
    let mut cpu_samples = Vec::with_capacity(runs as usize);
    for _ in 0..runs {
        let start = Instant::now();
        cpu_irradiance = reference::gather_cpu(positions, normals, &vpls, falloff);
        cpu_samples.push(start.elapsed().as_secs_f64() * 1e3);
    }
    let timed = |gather: &dyn Fn() -> Vec<Vec3>| -> (Vec<Vec3>, Vec<f64>) {
        let mut irradiance = gather(); // the warm-up
        let mut samples = Vec::with_capacity(runs as usize);
        for _ in 0..runs {
            let start = Instant::now();
            irradiance = gather();
            samples.push(start.elapsed().as_secs_f64() * 1e3);
        }
        (irradiance, samples)
    };
    let (fast_irradiance, fast_samples) =
        timed(&|| reference::gather_cpu_fast(positions, normals, &vpls, falloff));
    let (simd_irradiance, simd_samples) =
        timed(&|| gather_simd::gather_cpu_simd(positions, normals, &vpls, falloff));
    // The fast CPU sides are checked like the GPU: an opponent that is fast and wrong
    // would make the ratio meaningless.
    for (what, irradiance) in [("fast", &fast_irradiance), ("SIMD", &simd_irradiance)] {
        let agreement = compare(irradiance, &cpu_irradiance);
        if !agreement.passes() {
            return Err(AppError::Runtime(format!(
                "the {what} CPU gather disagrees with the oracle (worst relative error {:.2e})",
                agreement.worst_relative_error
            )));
        }
    }

    let (vertices, vpl_count) = (positions.len(), vpls.len());
    drop(renderer);
    let cut = bench_cut(gpu, scene, settings, runs)?;
    let (gpu_stats, cpu_stats, fast_stats) =
        (Stats::of(&gpu_samples), Stats::of(&cpu_samples), Stats::of(&fast_samples));
    let totals: Vec<f64> = cut.samples.iter().map(|(gpu, host)| gpu + host).collect();
    let part =
        |f: fn(&(f64, f64)) -> f64| Stats::of(&cut.samples.iter().map(f).collect::<Vec<_>>()).median_ms;
    let (simd_stats, cut_stats) = (Stats::of(&simd_samples), Stats::of(&totals));
    let gevals = |ms: f64| (vertices * vpl_count) as f64 / (ms * 1e-3) / 1e9;
    let full_evaluations = (vertices * vpl_count) as u64;
    Ok(SceneResult {
        scene: name,
        device: gpu.name(),
        wave: settings.wave,
        validation,
        angle: settings.angle,
        vertices,
        vpls: vpl_count,
        full_ms: gpu_stats.median_ms,
        cut_ms: cut_stats.median_ms,
        cut_gpu_ms: part(|s| s.0),
        cut_host_ms: part(|s| s.1),
        speedup: gpu_stats.median_ms / cut_stats.median_ms,
        evaluations_ratio: full_evaluations as f64 / cut.evaluations.max(1) as f64,
        full_evaluations,
        cut_evaluations: cut.evaluations,
        // Against the f64 oracle of the full gather, which the GPU's full gather is
        // checked against too: the cut's error, whatever the GPU's full gather did.
        rel_rmse: light_tree::relative_rmse(&cut.irradiance, &cpu_irradiance),
        cut_error: settings.cut_error,
        cut_oracle_share: cut.oracle_share,
        cut_growth: 1.0,
        cpu_simd_ms: simd_stats.median_ms,
        cut: cut_stats,
        gpu: gpu_stats,
        cpu: cpu_stats,
        cpu_fast: fast_stats,
        cpu_simd: simd_stats,
        gpu_gevals_per_s: gevals(gpu_stats.median_ms),
        cpu_gevals_per_s: gevals(cpu_stats.median_ms),
        cpu_fast_gevals_per_s: gevals(fast_stats.median_ms),
        cpu_simd_gevals_per_s: gevals(simd_stats.median_ms),
        gpu_over_cpu: cpu_stats.median_ms / gpu_stats.median_ms,
        gpu_over_cpu_fast: fast_stats.median_ms / gpu_stats.median_ms,
        gpu_over_cpu_simd: simd_stats.median_ms / gpu_stats.median_ms,
        agreement: compare(&gpu_irradiance, &cpu_irradiance),
    })
}

fn print_table(r: &GatherBenchReport) {
    println!(
        "gather throughput on {} ({}), CPU reference on {} rayon thread(s); a = {:?}, K = {}; {} run(s) after 1 warm-up{}",
        r.device,
        r.device_type,
        r.rayon_threads,
        r.angles,
        r.vpls_per_ray,
        r.runs,
        if r.validation { "; validation ON (timings not representative)" } else { "" }
    );
    println!();
    print!("{}", scene_table(&r.scenes).markdown());
    println!();
    println!(
        "GPU time: the \"gather\" pass's timestamps only. Agreement: |gpu − cpu| ≤ {:e}·|cpu| + {:e}·max per channel.",
        REL_TOLERANCE, FLOOR_FRACTION
    );
}

/// One row per scene: the three gathers' medians with their spread, the throughputs, the
/// ratios, and how far the GPU strayed from the oracle.
fn scene_table(scenes: &[SceneResult]) -> Table {
    let mut table = Table::new().markdown_column("scene", Align::Left);
    for header in [
        "a",
        "vertices",
        "VPLs",
        "GPU median ms [min, max]",
        "cut median ms (GPU + host) [min, max]",
        "host ms (own median)",
        "cut growth (in turns)",
        "cut speedup",
        "evaluations full / cut",
        "cut rel. RMSE",
        "CPU oracle median ms",
        "CPU fast median ms",
        "CPU SIMD median ms",
        "GPU Gevals/s",
        "CPU fast Gevals/s",
        "CPU SIMD Gevals/s",
        "GPU / CPU SIMD",
        "GPU / CPU fast",
        "GPU / CPU oracle",
        "worst rel. err",
    ] {
        table = table.markdown_column(header, Align::Right);
    }
    let ms = |t: &Stats| Cell::text(format!("{:.2} [{:.2}, {:.2}]", t.median_ms, t.min_ms, t.max_ms));
    for s in scenes {
        let verdict = if s.agreement.passes() { "" } else { " FAIL" };
        table.row([
            Cell::text(&s.scene),
            Cell::text(format!("{}°", s.angle)),
            Cell::text(s.vertices),
            Cell::text(s.vpls),
            ms(&s.gpu),
            ms(&s.cut),
            Cell::text(format!("{:.2}", s.cut_host_ms)),
            Cell::text(format!("{:.2}×", s.cut_growth)),
            Cell::text(format!("{:.2}×", s.speedup)),
            Cell::text(format!("{:.1}×", s.evaluations_ratio)),
            Cell::text(format!("{:.4}", s.rel_rmse)),
            ms(&s.cpu),
            ms(&s.cpu_fast),
            ms(&s.cpu_simd),
            Cell::text(format!("{:.3}", s.gpu_gevals_per_s)),
            Cell::text(format!("{:.3}", s.cpu_fast_gevals_per_s)),
            Cell::text(format!("{:.3}", s.cpu_simd_gevals_per_s)),
            Cell::text(format!("{:.2}×", s.gpu_over_cpu_simd)),
            Cell::text(format!("{:.2}×", s.gpu_over_cpu_fast)),
            Cell::text(format!("{:.2}×", s.gpu_over_cpu)),
            Cell::text(format!("{:.2e}{verdict}", s.agreement.worst_relative_error)),
        ]);
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_take_the_middle() {
        assert_eq!(Stats::of(&[3.0, 1.0, 2.0]), Stats { median_ms: 2.0, min_ms: 1.0, max_ms: 3.0 });
        assert_eq!(Stats::of(&[4.0, 1.0, 2.0, 3.0]).median_ms, 2.5);
        assert_eq!(Stats::of(&[5.0]).median_ms, 5.0);
    }

    #[test]
    fn compare_holds_each_channel_to_1e3_relative_with_a_floor() {
        let cpu = [Vec3::new(1.0, 2.0, 1000.0), Vec3::ZERO];
        let ok = compare(&[Vec3::new(1.0009, 2.0, 1000.5), Vec3::splat(5e-4)], &cpu);
        assert!(ok.passes(), "{ok:?}");
        assert!((ok.worst_relative_error - 9e-4).abs() < 1e-6);
        assert_eq!((ok.absolute_floor, ok.channels_at_floor), (1e-3, 3));
        let off = compare(&[Vec3::new(1.0, 2.01, 1000.0), Vec3::ZERO], &cpu);
        assert_eq!((off.failures, off.first_failure), (1, Some(0)));
        let nan = compare(&[Vec3::new(f32::NAN, 2.0, 1000.0), Vec3::ZERO], &cpu);
        assert!(!nan.passes());
    }

    #[test]
    fn bad_flags_are_input_errors() {
        let args = GatherBenchArgs {
            scenes: "cornell".into(),
            runs: 7,
            angles: "5".into(),
            cut_error: 0.02,
            vpls_per_ray: 5,
            wave: None,
            gpu: GpuArgs { device: None, validate: false },
            json: false,
            plot: None,
        };
        assert!(parse(&args).is_ok());
        let code = |a: GatherBenchArgs| parse(&a).err().map(|e| e.exit_code());
        assert_eq!(code(GatherBenchArgs { runs: 0, ..args.clone() }), Some(2));
        assert_eq!(code(GatherBenchArgs { angles: "5,7".into(), ..args.clone() }), Some(2));
        assert_eq!(code(GatherBenchArgs { angles: "5,x".into(), ..args.clone() }), Some(2));
        assert_eq!(code(GatherBenchArgs { angles: ",".into(), ..args.clone() }), Some(2));
        assert_eq!(code(GatherBenchArgs { cut_error: 0.0, ..args.clone() }), Some(2));
        assert_eq!(code(GatherBenchArgs { vpls_per_ray: 0, ..args.clone() }), Some(2));
        assert_eq!(code(GatherBenchArgs { scenes: "cornell,nope".into(), ..args.clone() }), Some(2));
        assert_eq!(code(GatherBenchArgs { scenes: " , ".into(), ..args }), Some(2));
    }
}
