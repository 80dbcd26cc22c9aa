//! `bench --table shape`: the figures docs/performance.md reports, measured side by side in one
//! run on one device, so their ratios compare like with like:
//! * integrated at 10 steps (120 shadows) against accurate with 20 maps (the thesis: 1.6×
//!   slower for integrated, 55 against 34 FPS; the target: ≤ 0.6×), from their rows and
//!   again timed in turns ([`InTurns`]);
//! * a static frame against a dynamic one, accurate with 20 maps (target: ≤ 5%), and a
//!   frame in which only the camera moved (the lighting reused, the raster re-run);
//! * the frame time against the VPL count (K = 1..6 VPLs per ray, a = 5°) and against the
//!   vertex count (cornell, a refined cornell, cornell-dense): least-squares lines, called
//!   near-linear when R² ≥ [`NEAR_LINEAR_R2`].
//!
//! Everything runs on the thesis's default frame (1280×720, shadow maps 3×, 6485 VPLs),
//! screens scaled as `--quick` says.
use super::thesis::{self, ThesisTable};
use super::{estimate_ms as row_estimate_ms, markdown_preamble, plot, Bench, BenchOptions};
use crate::app::profile::{Motion, Stats, Summary};
use crate::app::table::{Align, Cell, Table, NOTHING};
use crate::app::AppError;
use crate::lightwave::renderer::pass;
use crate::lightwave::settings::{Mode, RenderSettings, Wave};
use crate::lightwave::vpl::vpl_count;
use crate::scene::Scene;
use serde::Serialize;

/// The scene between cornell and cornell-dense for the vertex sweep.
pub const REFINED: &str = "cornell-refined";
/// Splitting every edge of cornell's 0.125 m cells once: about 4× its vertices.
pub const REFINE_MAX_EDGE: f32 = 0.1;
/// A sweep whose least-squares line explains this much of the variance is near-linear.
pub const NEAR_LINEAR_R2: f64 = 0.95;
/// Rounds of integrated against accurate timed in turns ([`InTurns`]).
pub const TURN_ROUNDS: usize = 5;
/// The targets docs/performance.md states.
pub const TARGET_INTEGRATED_OVER_ACCURATE: f64 = 0.6;
pub const TARGET_STATIC_OVER_DYNAMIC: f64 = 0.05;
/// VPLs per ray of the VPL sweep (K = 5 is the accurate default, measured once).
const SWEEP_K: [u32; 6] = [1, 2, 3, 4, 5, 6];

/// cornell with every cell split into four (see [`REFINE_MAX_EDGE`]).
pub fn refined_cornell() -> Result<Scene, AppError> {
    let base = crate::scene::builtin("cornell").expect("a built-in scene");
    let (mesh, objects, _) = crate::scene::refine::refine(&base.mesh, &base.objects, REFINE_MAX_EDGE)
        .map_err(|e| AppError::Runtime(format!("refining cornell: {e}")))?;
    Ok(Scene { name: REFINED.to_owned(), mesh, objects, ..base })
}

/// One renderer of the plan and the motions it is measured with.
struct Step {
    group: &'static str,
    label: String,
    scene: &'static str,
    settings: RenderSettings,
    motions: &'static [Motion],
}

/// The accurate default (20 maps) at the sweep's screen.
/// The thesis's configuration, its volume wave included, so that the shapes compare
/// with its tables.
fn accurate(options: &BenchOptions, vpls_per_ray: u32) -> RenderSettings {
    let (width, height) = options.screen((1280, 720));
    let wave = Wave::Volume;
    RenderSettings { width, height, mode: Mode::Accurate, wave, vpls_per_ray, ..RenderSettings::default() }
}

fn plan(options: &BenchOptions) -> Vec<Step> {
    let step = |group, label: &str, scene, settings, motions| Step {
        group,
        label: label.to_owned(),
        scene,
        settings,
        motions,
    };
    let integrated = RenderSettings { mode: Mode::Integrated, steps: 10, ..accurate(options, 5) };
    let mut steps = vec![
        step(
            "methods",
            "accurate 20 maps",
            "cornell",
            accurate(options, 5),
            &[Motion::Dynamic, Motion::Static, Motion::Camera],
        ),
        step("methods", "integrated 10 steps", "cornell", integrated, &[Motion::Dynamic]),
    ];
    for k in SWEEP_K.into_iter().filter(|&k| k != 5) {
        steps.push(step("vpls", &format!("K = {k}"), "cornell", accurate(options, k), &[Motion::Dynamic]));
    }
    for scene in [REFINED, "cornell-dense"] {
        steps.push(step("vertices", scene, scene, accurate(options, 5), &[Motion::Dynamic]));
    }
    steps
}

/// The estimated cost of the whole plan, for the progress bar: its rows, and the rounds
/// in turns, about one more row of each method.
pub fn estimate_ms(bench: &mut Bench) -> Result<u64, AppError> {
    let mut total = 0;
    for s in plan(&bench.options) {
        let row = row_estimate_ms(&bench.scene(s.scene)?, &s.settings, &bench.options, s.motions);
        total += if s.group == "methods" { 2 * row } else { row };
    }
    Ok(total)
}

/// One measurement (one renderer, one motion).
#[derive(Clone, Debug, Serialize)]
pub struct Measurement {
    pub group: String,
    pub label: String,
    pub scene: String,
    pub vertices: usize,
    pub triangles: usize,
    pub mode: Mode,
    pub width: u32,
    pub height: u32,
    pub vpls_per_ray: u32,
    pub vpls: usize,
    pub shadows: u32,
    pub motion: Motion,
    pub gpu_frame_ms: f64,
    pub gather_ms: Option<f64>,
    pub cpu_frame_ms: f64,
    pub fps: f64,
}

/// A ratio of two frame times beside the thesis's and the target.
#[derive(Clone, Debug, Serialize)]
pub struct Ratio {
    pub numerator_ms: f64,
    pub denominator_ms: f64,
    pub ratio: f64,
    pub thesis: Option<f64>,
    /// Met when the ratio is at most this.
    pub target: f64,
    pub met: bool,
}

impl Ratio {
    fn new(numerator_ms: f64, denominator_ms: f64, thesis: Option<f64>, target: f64) -> Ratio {
        let ratio = numerator_ms / denominator_ms;
        Ratio { numerator_ms, denominator_ms, ratio, thesis, target, met: ratio <= target }
    }
}

/// A least-squares line y = intercept + slope · x.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Fit {
    pub intercept: f64,
    pub slope: f64,
    /// 1 − SS_res / SS_tot (1 for two points).
    pub r2: f64,
}

impl Fit {
    /// # Panics
    /// With fewer than two distinct x.
    pub fn of(points: &[(f64, f64)]) -> Fit {
        let n = points.len() as f64;
        let (mx, my) =
            (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
        let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
        let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        assert!(sxx > 0.0, "a line needs two distinct x");
        let slope = sxy / sxx;
        let intercept = my - slope * mx;
        let ss_res: f64 = points.iter().map(|p| (p.1 - intercept - slope * p.0).powi(2)).sum();
        let ss_tot: f64 = points.iter().map(|p| (p.1 - my).powi(2)).sum();
        Fit { intercept, slope, r2: if ss_tot > 0.0 { 1.0 - ss_res / ss_tot } else { 1.0 } }
    }

    pub fn at(&self, x: f64) -> f64 {
        self.intercept + self.slope * x
    }
}

/// How the frame time grows with a count (VPLs or vertices).
#[derive(Clone, Debug, Serialize)]
pub struct Scaling {
    /// (count, GPU frame ms, gather ms), by count.
    pub points: Vec<(f64, f64, Option<f64>)>,
    pub frame_fit: Fit,
    pub gather_fit: Option<Fit>,
    /// Last over first: how much the frame time and the count grew.
    pub time_ratio: f64,
    pub count_ratio: f64,
    /// The thesis's (count, frame ms = 1000 / FPS), and its line if it has 3 points or more.
    pub thesis_points: Vec<(f64, f64)>,
    pub thesis_fit: Option<Fit>,
    pub near_linear: bool,
}

impl Scaling {
    fn new(mut points: Vec<(f64, f64, Option<f64>)>, thesis_points: Vec<(f64, f64)>) -> Scaling {
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let frame_fit = Fit::of(&points.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>());
        let gathers: Option<Vec<(f64, f64)>> = points.iter().map(|p| p.2.map(|g| (p.0, g))).collect();
        let (first, last) = (points[0], points[points.len() - 1]);
        Scaling {
            frame_fit,
            gather_fit: gathers.map(|g| Fit::of(&g)),
            time_ratio: last.1 / first.1,
            count_ratio: last.0 / first.0,
            thesis_fit: (thesis_points.len() >= 3).then(|| Fit::of(&thesis_points)),
            thesis_points,
            near_linear: frame_fit.r2 >= NEAR_LINEAR_R2,
            points,
        }
    }
}

/// One frame time over another, the two timed in turns: both renderers built once, then
/// [`TURN_ROUNDS`] rounds, each a block of frames of the numerator's and then of the
/// denominator's; the ratio is the median of the rounds' ratios of their median GPU
/// frames. Rows timed one after the other see this machine's speed drift (lavapipe on a
/// shared host: up to 2× within minutes); in turns both sides of each ratio see it alike,
/// as `bench --gather`'s cut growth does.
#[derive(Clone, Debug, Serialize)]
pub struct InTurns {
    /// Per round, the numerator's and the denominator's median GPU frame ms.
    pub rounds: Vec<(f64, f64)>,
    pub ratio: f64,
    pub target: f64,
    pub met: bool,
}

impl InTurns {
    fn new(rounds: Vec<(f64, f64)>, target: f64) -> InTurns {
        let ratios = round_ratios(&rounds);
        let ratio = Stats::of(&ratios).map_or(f64::NAN, |s| s.median_ms);
        InTurns { rounds, ratio, target, met: ratio <= target }
    }

    /// Each round's ratio.
    pub fn ratios(&self) -> Vec<f64> {
        round_ratios(&self.rounds)
    }
}

fn round_ratios(rounds: &[(f64, f64)]) -> Vec<f64> {
    rounds.iter().map(|(n, d)| n / d).collect()
}

/// Integrated's and accurate's methods rows, timed in turns ([`InTurns`]).
fn in_turns(bench: &mut Bench, numerator: &Step, denominator: &Step) -> Result<InTurns, AppError> {
    let scene = bench.scene(denominator.scene)?;
    let what = "table shape: integrated and accurate in turns";
    let medians =
        bench.measure_in_turns(&scene, &[&numerator.settings, &denominator.settings], TURN_ROUNDS, what)?;
    Ok(InTurns::new(medians.iter().map(|m| (m[0], m[1])).collect(), TARGET_INTEGRATED_OVER_ACCURATE))
}

/// Everything `--table shape` measured and derived.
#[derive(Clone, Debug, Serialize)]
pub struct ShapeResult {
    pub device: String,
    pub options: BenchOptions,
    pub measurements: Vec<Measurement>,
    pub integrated_over_accurate: Ratio,
    pub integrated_over_accurate_in_turns: InTurns,
    pub static_over_dynamic: Ratio,
    /// Held to the same target, though the raster it re-runs is the frame's whole cost.
    pub camera_over_dynamic: Ratio,
    pub vpls: Scaling,
    pub vertices: Scaling,
}

pub fn run(bench: &mut Bench) -> Result<ShapeResult, AppError> {
    let mut measurements = Vec::new();
    let steps = plan(&bench.options);
    for (i, step) in steps.iter().enumerate() {
        let scene = bench.scene(step.scene)?;
        let what = format!("table shape {}/{}: {}", i + 1, steps.len(), step.label);
        let summaries = bench.measure(&scene, &step.settings, step.motions, &what)?;
        for (motion, summary) in step.motions.iter().zip(&summaries) {
            measurements.push(measurement(step, &scene, *motion, summary));
        }
    }
    let step = |label: &str| {
        steps
            .iter()
            .find(|s| s.label == label)
            .ok_or_else(|| AppError::Runtime(format!("the shape plan lost its '{label}' step")))
    };
    let in_turns = in_turns(bench, step("integrated 10 steps")?, step("accurate 20 maps")?)?;
    derive(bench, measurements, in_turns)
}

fn measurement(step: &Step, scene: &Scene, motion: Motion, summary: &Summary) -> Measurement {
    let s = &step.settings;
    Measurement {
        group: step.group.to_owned(),
        label: step.label.clone(),
        scene: step.scene.to_owned(),
        vertices: scene.mesh.vertex_count(),
        triangles: scene.mesh.triangle_count(),
        mode: s.mode,
        width: s.width,
        height: s.height,
        vpls_per_ray: s.vpls_per_ray,
        vpls: vpl_count(s.angle, s.vpls_per_ray),
        shadows: s.num_indirect_shadows(),
        motion,
        gpu_frame_ms: summary.gpu_frame.median_ms,
        gather_ms: summary.pass(pass::GATHER).map(|p| p.stats.median_ms),
        cpu_frame_ms: summary.cpu_frame_ms,
        fps: summary.fps,
    }
}

/// The thesis's (count, frame ms) of some rows of a table.
fn thesis_ms(
    table: &ThesisTable,
    rows: &[usize],
    count: impl Fn(&thesis::ThesisRow) -> f64,
) -> Vec<(f64, f64)> {
    rows.iter().map(|&i| &table.rows[i]).map(|r| (count(r), 1000.0 / r.fps)).collect()
}

fn derive(bench: &Bench, m: Vec<Measurement>, in_turns: InTurns) -> Result<ShapeResult, AppError> {
    let find = |label: &str, motion: Motion| {
        m.iter().find(|x| x.label == label && x.motion == motion).ok_or_else(|| {
            AppError::Runtime(format!("the shape plan lost its '{label}' {motion:?} measurement"))
        })
    };
    let accurate = find("accurate 20 maps", Motion::Dynamic)?;
    let still = find("accurate 20 maps", Motion::Static)?;
    let flying = find("accurate 20 maps", Motion::Camera)?;
    let integrated = find("integrated 10 steps", Motion::Dynamic)?;
    let point = |x: &Measurement, count: f64| (count, x.gpu_frame_ms, x.gather_ms);
    let vpl_points = m
        .iter()
        .filter(|x| x.group == "vpls" || std::ptr::eq(*x, accurate))
        .map(|x| point(x, x.vpls as f64))
        .collect();
    let vertex_points = m
        .iter()
        .filter(|x| x.group == "vertices" || std::ptr::eq(*x, accurate))
        .map(|x| point(x, x.vertices as f64))
        .collect();
    let thesis_55_over_34 = thesis::TABLE_5_4.rows[0].fps / thesis::TABLE_5_11.rows[3].fps;
    let complexity = &thesis::COMPLEXITY_ACCURATE;
    Ok(ShapeResult {
        device: format!("{} ({})", bench.gpu.name(), bench.gpu.device_type()),
        options: bench.options,
        integrated_over_accurate: Ratio::new(
            integrated.gpu_frame_ms,
            accurate.gpu_frame_ms,
            Some(thesis_55_over_34),
            TARGET_INTEGRATED_OVER_ACCURATE,
        ),
        integrated_over_accurate_in_turns: in_turns,
        static_over_dynamic: Ratio::new(
            still.gpu_frame_ms,
            accurate.gpu_frame_ms,
            None,
            TARGET_STATIC_OVER_DYNAMIC,
        ),
        camera_over_dynamic: Ratio::new(
            flying.gpu_frame_ms,
            accurate.gpu_frame_ms,
            None,
            TARGET_STATIC_OVER_DYNAMIC,
        ),
        vpls: Scaling::new(vpl_points, thesis_ms(&thesis::TABLE_5_2, &[4, 3, 2, 1, 0, 5], |r| r.vpls as f64)),
        vertices: Scaling::new(vertex_points, thesis_ms(complexity, &[0, 8], |r| thesis_vertices(r.scene))),
        measurements: m,
    })
}

fn thesis_vertices(scene: thesis::ThesisScene) -> f64 {
    match scene {
        thesis::ThesisScene::Small => 6565.0,
        thesis::ThesisScene::Dense => 65542.0,
    }
}

fn yes(met: bool) -> &'static str {
    if met {
        "yes"
    } else {
        "no"
    }
}

fn fit_cell(f: &Fit, per: f64, unit: &str) -> String {
    format!("{:.1} ms + {:.2} ms per {per} {unit}, R² {:.3}", f.intercept, f.slope * per, f.r2)
}

/// The Markdown: the ratios, then every measurement.
pub fn markdown(r: &ShapeResult) -> String {
    let (w, h) = r.options.screen((1280, 720));
    let mut md = format!(
        "## Shape: the documented ratios, measured in one run\n\n{}\nAll on cornell at 1280x720 (ran {w}x{h}) \
         with 6485 VPLs unless stated; accurate = 20 maps, integrated = 10 steps (120 shadows). Near-linear: \
         R² ≥ {NEAR_LINEAR_R2} for a least-squares line through the GPU frame times.\n\n",
        markdown_preamble(&r.device, &r.options)
    );
    md += &figures(r).markdown();
    md += "\n### Every measurement\n\n";
    md += &measurements(r).markdown();
    md
}

/// The CSV: one line per measurement, then one per ratio (in `value`).
pub fn csv(r: &ShapeResult) -> String {
    measurements(r).csv()
}

/// The figures against the thesis's and the targets (Markdown only: the CSV has the
/// ratios as rows of [`measurements`]).
fn figures(r: &ShapeResult) -> Table {
    let mut table = Table::new();
    for header in ["figure", "here", "thesis GTX 465", "target", "met"] {
        table = table.markdown_column(header, Align::Left);
    }
    let ia = &r.integrated_over_accurate;
    table.row([
        Cell::text("integrated 10 steps / accurate 20 maps, GPU frame time"),
        Cell::text(format!("{:.2}× ({:.1} / {:.1} ms)", ia.ratio, ia.numerator_ms, ia.denominator_ms)),
        Cell::text(format!("{:.2}× (55 / 34 FPS)", ia.thesis.unwrap_or(f64::NAN))),
        Cell::text(format!("≤ {}×", ia.target)),
        Cell::text(yes(ia.met)),
    ]);
    let turns = &r.integrated_over_accurate_in_turns;
    let (low, high) =
        turns.ratios().iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| (l.min(x), h.max(x)));
    table.row([
        Cell::text(format!("the same, timed in turns ({} rounds)", turns.rounds.len())),
        Cell::text(format!("{:.2}× (median of the rounds; {low:.2}–{high:.2}×)", turns.ratio)),
        Cell::text(format!("{:.2}× (55 / 34 FPS)", ia.thesis.unwrap_or(f64::NAN))),
        Cell::text(format!("≤ {}×", turns.target)),
        Cell::text(yes(turns.met)),
    ]);
    table.row(percent_row("static / dynamic frame (nothing moved: readback only)", &r.static_over_dynamic));
    table.row(percent_row(
        "camera moves / dynamic frame (lighting reused, raster re-run)",
        &r.camera_over_dynamic,
    ));
    table.row(scaling_row("frame time against VPL count (K = 1..6)", &r.vpls, 1000.0, "VPLs"));
    table.row(scaling_row("frame time against vertex count (3 scenes)", &r.vertices, 10_000.0, "vertices"));
    table
}

fn percent_row(what: &str, r: &Ratio) -> [Cell; 5] {
    [
        Cell::text(format!("{what}, accurate 20 maps")),
        Cell::text(format!("{:.1}% ({:.2} / {:.1} ms)", 100.0 * r.ratio, r.numerator_ms, r.denominator_ms)),
        Cell::text(NOTHING),
        Cell::text(format!("≤ {:.0}%", 100.0 * r.target)),
        Cell::text(yes(r.met)),
    ]
}

fn scaling_row(what: &str, s: &Scaling, per: f64, unit: &str) -> [Cell; 5] {
    let thesis = match &s.thesis_fit {
        Some(f) => fit_cell(f, per, unit),
        None => {
            let (a, b) = (s.thesis_points[0], s.thesis_points[s.thesis_points.len() - 1]);
            format!(
                "×{:.1} time for ×{:.1} {unit} ({:.0} → {:.0} FPS)",
                b.1 / a.1,
                b.0 / a.0,
                1000.0 / a.1,
                1000.0 / b.1
            )
        }
    };
    let gather = s.gather_fit.map_or(String::new(), |g| format!("; gather alone R² {:.3}", g.r2));
    [
        Cell::text(what),
        Cell::text(format!(
            "{}; ×{:.2} time for ×{:.1} {unit}{gather}",
            fit_cell(&s.frame_fit, per, unit),
            s.time_ratio,
            s.count_ratio
        )),
        Cell::text(thesis),
        Cell::text("near-linear"),
        Cell::text(yes(s.near_linear)),
    ]
}

/// Every measurement, one row each; the CSV adds the ratios as rows of their own, their
/// figure in `value` (the column the measurements leave empty).
fn measurements(r: &ShapeResult) -> Table {
    use Align::{Left, Right};
    let mut table = Table::new()
        .column("group", "group", Left)
        .column("label", "label", Left)
        .column("scene", "scene", Left)
        .column("vertices", "vertices", Right)
        .column("mode", "mode", Left)
        .markdown_column("screen", Left)
        .csv_column("width")
        .csv_column("height")
        .column("K", "vpls_per_ray", Right)
        .column("VPLs", "vpls", Right)
        .column("shadows", "shadows", Right)
        .column("motion", "motion", Left)
        .column("GPU frame ms", "gpu_frame_ms", Right)
        .column("gather ms", "gather_ms", Right)
        .column("CPU frame ms", "cpu_frame_ms", Right)
        .column("FPS", "fps", Right)
        .csv_column("value");
    for x in &r.measurements {
        table.row([
            Cell::text(&x.group),
            Cell::text(&x.label),
            Cell::text(&x.scene),
            Cell::text(x.vertices),
            Cell::text(x.mode.as_str()),
            Cell::text(format!("{}x{}", x.width, x.height)),
            Cell::text(x.width),
            Cell::text(x.height),
            Cell::text(x.vpls_per_ray),
            Cell::text(x.vpls),
            Cell::text(x.shadows),
            Cell::text(format!("{:?}", x.motion)),
            Cell::fixed(x.gpu_frame_ms, 2, 4),
            Cell::fixed_or_nothing(x.gather_ms, 2, 4),
            Cell::fixed(x.cpu_frame_ms, 1, 4),
            Cell::fixed(x.fps, 2, 4),
            Cell::empty(),
        ]);
    }
    let ratios = [
        ("integrated_over_accurate", r.integrated_over_accurate.ratio),
        ("integrated_over_accurate_in_turns", r.integrated_over_accurate_in_turns.ratio),
        ("static_over_dynamic", r.static_over_dynamic.ratio),
        ("camera_over_dynamic", r.camera_over_dynamic.ratio),
        ("vpls_frame_r2", r.vpls.frame_fit.r2),
        ("vpls_frame_ms_per_vpl", r.vpls.frame_fit.slope),
        ("vertices_frame_r2", r.vertices.frame_fit.r2),
        ("vertices_frame_ms_per_vertex", r.vertices.frame_fit.slope),
    ];
    let between = table.column_count() - 3; // all but group, label and value
    for (name, value) in ratios {
        let (group, label) = (Cell::text("ratio"), Cell::text(name));
        let empty = std::iter::repeat_n(Cell::empty(), between);
        // Shortest round-trip form: the per-VPL and per-vertex slopes are small enough
        // on a GPU that six decimals would keep one digit of them.
        table.csv_row([group, label].into_iter().chain(empty).chain([Cell::text(format!("{value}"))]));
    }
    table
}

/// Frame time against VPLs (`table-shape.png`) and against vertices (`-vertices`), each
/// with its fit and the thesis's times scaled to the first measured point.
pub fn charts(r: &ShapeResult) -> Vec<(&'static str, plot::Chart)> {
    let quick = if r.options.screen_divisor > 1 { " (quick)" } else { "" };
    vec![
        ("", scaling_chart(&format!("Shape: frame time vs VPLs{quick}"), "VPLs (K = 1..6)", &r.vpls)),
        (
            "-vertices",
            scaling_chart(&format!("Shape: frame time vs vertices{quick}"), "Vertices", &r.vertices),
        ),
    ]
}

fn scaling_chart(title: &str, x_label: &str, s: &Scaling) -> plot::Chart {
    let measured: Vec<(f64, f64)> = s.points.iter().map(|p| (p.0, p.1)).collect();
    let fit = measured.iter().map(|p| (p.0, s.frame_fit.at(p.0))).collect();
    let scale = measured[0].1 / s.thesis_points[0].1;
    let thesis = s.thesis_points.iter().map(|p| (p.0, p.1 * scale)).collect();
    plot::Chart {
        title: title.to_owned(),
        x_label: x_label.to_owned(),
        y_label: "GPU frame (ms)".into(),
        series: vec![
            plot::Series::measured_here(measured),
            plot::Series {
                name: format!("Linear fit, R² {:.3}", s.frame_fit.r2),
                color: [120, 120, 120],
                dashed: true,
                markers: false,
                points: fit,
            },
            plot::Series {
                name: format!("Thesis, GTX 465 × {scale:.2}"),
                color: plot::THESIS,
                dashed: true,
                markers: true,
                points: thesis,
            },
        ],
        log_y: false,
        x_ticks: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_recover_a_line_and_score_noise_lower() {
        let f = Fit::of(&[(1.0, 3.0), (2.0, 5.0), (4.0, 9.0)]);
        assert!(
            (f.slope - 2.0).abs() < 1e-12 && (f.intercept - 1.0).abs() < 1e-12 && (f.r2 - 1.0).abs() < 1e-12
        );
        let noisy = Fit::of(&[(1.0, 3.0), (2.0, 9.0), (3.0, 4.0), (4.0, 10.0)]);
        assert!(noisy.r2 < 0.8);
    }

    #[test]
    fn the_plan_measures_each_figure_once() {
        let steps = plan(&BenchOptions::QUICK);
        assert_eq!(steps.len(), 2 + 5 + 2);
        assert!(steps.iter().all(|s| (s.settings.width, s.settings.height) == (320, 180)));
        assert_eq!(steps[1].settings.num_indirect_shadows(), 120);
        assert_eq!(steps[0].settings.num_indirect_shadows(), 20);
    }

    #[test]
    fn the_refined_cornell_sits_between_the_two_builtins() {
        let v = |s: &Scene| s.mesh.vertex_count();
        let (small, dense) =
            (crate::scene::builtin("cornell").unwrap(), crate::scene::builtin("cornell-dense").unwrap());
        let mid = refined_cornell().unwrap();
        assert!(
            v(&small) * 2 < v(&mid) && v(&mid) * 2 < v(&dense),
            "{} {} {}",
            v(&small),
            v(&mid),
            v(&dense)
        );
    }
}
