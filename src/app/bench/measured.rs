//! A thesis table measured here: each of its rows run with the thesis's parameters
//! ([`run_table`]), then written as Markdown and CSV from one [`Table`] of the rows, and
//! plotted against the thesis's FPS ([`table_chart`]).
use super::thesis::{Param, ThesisRow, ThesisTable};
use super::{plot, Bench, BenchOptions};
use crate::app::profile::Motion;
use crate::app::table::{Align, Cell, Table};
use crate::app::AppError;
use crate::lightwave::renderer::pass;
use crate::lightwave::settings::{Mode, RenderSettings, Wave};
use serde::Serialize;

/// One thesis row as measured here.
#[derive(Clone, Debug, Serialize)]
pub struct RowResult {
    /// The thesis's label of the row.
    pub label: String,
    pub thesis_scene: String,
    pub scene: String,
    pub vertices: usize,
    pub mode: Mode,
    pub thesis_width: u32,
    pub thesis_height: u32,
    /// The screen it ran at (the thesis's unless --quick).
    pub width: u32,
    pub height: u32,
    pub angle: u32,
    pub vpls_per_ray: u32,
    pub vpls: usize,
    /// Indirect shadow maps rendered (N for accurate, 5 for integrated).
    pub indirect_maps: u32,
    pub steps: Option<u32>,
    /// Indirect shadows per vertex.
    pub shadows: u32,
    pub thesis_fps: f64,
    /// 1000 / the median GPU frame ms.
    pub fps: f64,
    /// This row's FPS over the first row's, the thesis's and ours.
    pub thesis_rel: f64,
    pub rel: f64,
    pub gpu_frame_ms: f64,
    pub cpu_frame_ms: f64,
    /// Median GPU ms of each pass, in `pass::ALL` order (`None`: not run).
    pub pass_ms: Vec<Option<f64>>,
    /// The plot's x.
    pub x: f64,
}

/// A thesis table as measured here.
#[derive(Clone, Debug, Serialize)]
pub struct TableResult {
    pub id: String,
    pub title: String,
    pub device: String,
    pub options: BenchOptions,
    pub rows: Vec<RowResult>,
}

/// The settings of a thesis row, at the sweep's screen size.
/// The thesis's rows run the thesis's own wave (`--wave volume`): its VPL counts are
/// the tables' columns, which the surface wave, tracing only lit rays, does not keep.
pub fn row_settings(row: &ThesisRow, options: &BenchOptions) -> RenderSettings {
    let (width, height) = options.screen((row.width, row.height));
    RenderSettings {
        width,
        height,
        mode: row.mode,
        wave: Wave::Volume,
        angle: row.angle,
        vpls_per_ray: row.vpls_per_ray,
        indirect_shadow_maps: if row.mode == Mode::Accurate { row.maps } else { 20 },
        steps: if row.mode == Mode::Integrated { row.steps } else { 2 },
        ..RenderSettings::default()
    }
}

/// The estimated cost of a whole thesis table, for the progress bar.
pub fn estimate_table_ms(bench: &mut Bench, table: &ThesisTable) -> Result<u64, AppError> {
    let mut total = 0;
    for row in table.rows {
        let scene = bench.scene(row.scene.builtin())?;
        total += super::estimate_ms(
            &scene,
            &row_settings(row, &bench.options),
            &bench.options,
            &[Motion::Dynamic],
        );
    }
    Ok(total)
}

/// Runs every row of `table` and fills in the relative columns.
pub fn run_table(bench: &mut Bench, table: &ThesisTable) -> Result<TableResult, AppError> {
    let mut rows = Vec::with_capacity(table.rows.len());
    for (i, row) in table.rows.iter().enumerate() {
        rows.push(run_row(bench, table, i, row)?);
    }
    let (thesis0, fps0) = (rows[0].thesis_fps, rows[0].fps);
    for r in &mut rows {
        r.thesis_rel = r.thesis_fps / thesis0;
        r.rel = r.fps / fps0;
    }
    Ok(TableResult {
        id: table.id.to_owned(),
        title: table.title.to_owned(),
        device: format!("{} ({})", bench.gpu.name(), bench.gpu.device_type()),
        options: bench.options,
        rows,
    })
}

fn run_row(
    bench: &mut Bench,
    table: &ThesisTable,
    index: usize,
    row: &ThesisRow,
) -> Result<RowResult, AppError> {
    let scene = bench.scene(row.scene.builtin())?;
    let settings = row_settings(row, &bench.options);
    let what = format!("table {} row {}/{}: {}", table.id, index + 1, table.rows.len(), row.label);
    let summary = bench.measure(&scene, &settings, &[Motion::Dynamic], &what)?.remove(0);
    let median = |p: &str| summary.pass(p).map(|p| p.stats.median_ms);
    Ok(RowResult {
        label: row.label.to_owned(),
        thesis_scene: row.scene.thesis_label().to_owned(),
        scene: row.scene.builtin().to_owned(),
        vertices: scene.mesh.vertex_count(),
        mode: row.mode,
        thesis_width: row.width,
        thesis_height: row.height,
        width: settings.width,
        height: settings.height,
        angle: row.angle,
        vpls_per_ray: row.vpls_per_ray,
        vpls: if row.mode.has_indirect() {
            crate::lightwave::vpl::vpl_count(row.angle, row.vpls_per_ray)
        } else {
            0
        },
        indirect_maps: settings.indirect_map_count(),
        steps: (row.mode == Mode::Integrated).then_some(row.steps),
        shadows: settings.num_indirect_shadows(),
        thesis_fps: row.fps,
        fps: summary.fps,
        thesis_rel: 1.0,
        rel: 1.0,
        gpu_frame_ms: summary.gpu_frame.median_ms,
        cpu_frame_ms: summary.cpu_frame_ms,
        pass_ms: pass::ALL.iter().map(|p| median(p)).collect(),
        x: plot_x(table.param, row, index),
    })
}

fn plot_x(param: Param, row: &ThesisRow, index: usize) -> f64 {
    match param {
        Param::Angle => row.angle as f64,
        Param::VplsPerRay => row.vpls_per_ray as f64,
        Param::Width => row.width as f64,
        Param::IndirectMaps => row.maps as f64,
        Param::Steps => row.steps as f64,
        Param::Row => (index + 1) as f64,
    }
}

/// The header every table's Markdown starts with: device, frames, what FPS means.
pub fn markdown_preamble(device: &str, options: &BenchOptions) -> String {
    format!(
        "Measured on {device}. {} FPS = 1000 / median GPU frame ms, the GPU frame being the sum of the \
         passes' timestamps; CPU frame ms = wall clock of the frame loop / frames (2 in flight). \
         \"rel.\" = FPS / the table's first row. Pass columns: median GPU ms (– = not run).\n",
        options.describe()
    )
}

/// The Markdown names of the passes' columns, in `pass::ALL` order (the CSV's are
/// `<pass>_ms`).
const PASS_HEADERS: [&str; 5] = ["direct SM", "indirect SMs", "gather", "final", "readback"];

/// A thesis table's rows. The Markdown folds the scene and the screen into one cell each
/// and rounds for reading; the CSV keeps the table's id, every field apart and 4 decimals.
fn thesis_table(t: &TableResult) -> Table {
    use Align::{Left, Right};
    let mut table = Table::new()
        .csv_column("table")
        .column("#", "row", Right)
        .column("thesis row", "label", Left)
        .markdown_column("scene", Left)
        .csv_column("thesis_scene")
        .csv_column("scene")
        .csv_column("vertices")
        .column("method", "mode", Left)
        .markdown_column("resolution", Left)
        .csv_column("thesis_width")
        .csv_column("thesis_height")
        .csv_column("width")
        .csv_column("height")
        .column("angle", "angle", Right)
        .column("K", "vpls_per_ray", Right)
        .column("VPLs", "vpls", Right)
        .column("ISMs", "indirect_maps", Right)
        .column("steps", "steps", Right)
        .column("shadows", "shadows", Right)
        .column("thesis GTX 465 FPS", "thesis_fps", Right)
        .column("FPS here", "fps", Right)
        .column("thesis rel.", "thesis_rel", Right)
        .column("rel. here", "rel", Right)
        .column("GPU frame ms", "gpu_frame_ms", Right)
        .column("CPU frame ms", "cpu_frame_ms", Right);
    for (header, name) in PASS_HEADERS.iter().zip(pass::ALL) {
        table = table.column(header, &format!("{name}_ms"), Right);
    }
    for (i, r) in t.rows.iter().enumerate() {
        let cells = [
            Cell::text(&t.id),
            Cell::text(i + 1),
            Cell::text(&r.label),
            Cell::text(format!("{} ({}, {} v)", r.thesis_scene, r.scene, r.vertices)),
            Cell::text(&r.thesis_scene),
            Cell::text(&r.scene),
            Cell::text(r.vertices),
            Cell::text(r.mode.as_str()),
            Cell::text(resolution_cell(r)),
            Cell::text(r.thesis_width),
            Cell::text(r.thesis_height),
            Cell::text(r.width),
            Cell::text(r.height),
            Cell::text(r.angle),
            Cell::text(r.vpls_per_ray),
            Cell::text(r.vpls),
            Cell::text(r.indirect_maps),
            Cell::text_or_nothing(r.steps),
            Cell::text(r.shadows),
            Cell::text(r.thesis_fps),
            Cell::fixed(r.fps, 2, 4),
            Cell::fixed(r.thesis_rel, 2, 4),
            Cell::fixed(r.rel, 2, 4),
            Cell::fixed(r.gpu_frame_ms, 1, 4),
            Cell::fixed(r.cpu_frame_ms, 1, 4),
        ];
        table.row(cells.into_iter().chain(r.pass_ms.iter().map(|&ms| Cell::fixed_or_nothing(ms, 2, 4))));
    }
    table
}

fn resolution_cell(r: &RowResult) -> String {
    let thesis = format!("{}x{}", r.thesis_width, r.thesis_height);
    if (r.width, r.height) == (r.thesis_width, r.thesis_height) {
        thesis
    } else {
        format!("{thesis} (ran {}x{})", r.width, r.height)
    }
}

/// The Markdown of a thesis table: its title, the preamble, the rows.
pub fn table_markdown(t: &TableResult) -> String {
    let heading = format!("## Table {}: {}\n\n{}\n", t.id, t.title, markdown_preamble(&t.device, &t.options));
    heading + &thesis_table(t).markdown()
}

/// The CSV of a thesis table (header + one line per row; empty cell = pass not run).
pub fn table_csv(t: &TableResult) -> String {
    thesis_table(t).csv()
}

/// The plot of a thesis table: measured FPS, and the thesis's scaled to the first row.
pub fn table_chart(t: &TableResult, param: Param) -> plot::Chart {
    let scale = t.rows[0].fps / t.rows[0].thesis_fps;
    let measured = t.rows.iter().map(|r| (r.x, r.fps)).collect();
    let thesis = t.rows.iter().map(|r| (r.x, r.thesis_fps * scale)).collect();
    let quick = if t.options.screen_divisor > 1 { " (quick)" } else { "" };
    let complexity = param == Param::Row;
    plot::Chart {
        title: format!("Table {}{quick}", t.id),
        x_label: param.axis_label().to_owned(),
        y_label: if complexity { "FPS (log)".into() } else { "FPS".into() },
        series: vec![
            plot::Series::measured_here(measured),
            plot::Series {
                name: format!("Thesis (GTX 465) × {scale:.3}"),
                color: plot::THESIS,
                dashed: true,
                markers: true,
                points: thesis,
            },
        ],
        // The complexity tables span two orders of magnitude (direct only vs the dense scene).
        log_y: complexity,
        x_ticks: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::bench::thesis;

    #[test]
    fn quick_divides_the_screen_and_keeps_the_rest() {
        let q = BenchOptions::QUICK;
        assert_eq!(q.screen((1280, 720)), (320, 180));
        assert_eq!(q.screen((1440, 810)), (360, 203));
        let s = row_settings(&thesis::TABLE_5_4.rows[1], &q);
        assert_eq!((s.width, s.height, s.sm_ratio, s.indirect_shadow_maps), (320, 180, 3.0, 15));
        let s = row_settings(&thesis::TABLE_5_13.rows[2], &BenchOptions::FULL);
        assert_eq!(
            (s.width, s.mode, s.angle, s.steps, s.num_indirect_shadows()),
            (1280, Mode::Integrated, 30, 10, 120)
        );
    }
}
