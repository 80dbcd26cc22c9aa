//! `lightwave bench`: the thesis's results tables re-measured on this device (`--table`),
//! or the gather's throughput against the CPU reference (`--gather`, [`gather`]).
//!
//! A table runs each of the thesis's rows with the thesis's parameters ([`thesis`]), measures it
//! as `profile` does ([`super::profile::measure`]: dynamic frames, two in flight, per-pass
//! GPU timestamps), and writes, into `--out`:
//! * `table-<id>.md`: the thesis's parameters, its GTX 465 FPS, the FPS measured here, the
//!   GPU ms per pass (also printed on stdout);
//! * `table-<id>.csv`: the same, one row per thesis row;
//! * `table-<id>.png`: measured FPS against the parameter, beside the thesis's FPS scaled so
//!   that its first row equals the measured first row ([`plot`]);
//! * `summary.md`: every table of the run, one after the other.
//!
//! `--table shape` ([`shape`]) measures the ratios docs/performance.md reports, side by side in one run.
//! `--quick` divides each screen side by 4 (shadow maps stay 3× the screen) and measures
//! 5 frames after 1 warm-up, so `--table all --quick` takes minutes on lavapipe.
//!
//! This file holds the flags, the plan of a run and the files it writes; `sweep` what
//! every table shares (the device, the scenes, the progress bar), `measured` a thesis table
//! run and written out, [`shape`] the ratios, [`plot`] the charts.
pub mod gather;
mod measured;
use crate::chart as plot;
pub mod shape;
mod sweep;
pub mod thesis;

pub use measured::{
    estimate_table_ms, markdown_preamble, row_settings, run_table, table_chart, table_csv, table_markdown,
    RowResult, TableResult,
};
pub use sweep::{estimate_ms, progress_bar, Bench, BenchOptions};

use super::profile::Motion;
use super::AppError;
use crate::gpu::Gpu;
use gather::GatherBenchArgs;
use indicatif::ProgressBar;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;
use thesis::ThesisTable;

/// What `--table` accepts.
pub const TABLE_IDS: &str =
    "5.1, 5.2, 5.3, 5.4, 5.11, 5.12, 5.13, complexity-accurate, complexity-integrated, shape, all";

#[derive(clap::Args, Debug, Clone)]
pub struct BenchArgs {
    /// The thesis table to re-measure: 5.1|5.2|5.3|5.4|5.11|5.12|5.13|complexity-accurate|
    /// complexity-integrated|shape|all.
    #[arg(long)]
    pub table: Option<String>,
    /// Screens ÷4 (shadow maps stay 3× the screen) and 5 frames after 1 warm-up a row, so
    /// that a sweep takes minutes on lavapipe.
    #[arg(long)]
    pub quick: bool,
    /// Frames measured per row [default: 20; with --quick: 5].
    #[arg(long)]
    pub frames: Option<u32>,
    /// Warm-up frames per row [default: 3; with --quick: 1].
    #[arg(long)]
    pub warmup: Option<u32>,
    /// Folder for the Markdown, CSV and PNG files, created if missing [default: bench].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Measure the gather's throughput against the CPU reference instead (its flags:
    /// --scenes, --runs, --angles, --vpls-per-ray, --cut-error, --wave, --plot, --json).
    #[arg(long)]
    pub gather: bool,
    #[command(flatten)]
    pub gather_args: GatherBenchArgs,
}

/// A `--table` choice.
#[derive(Clone, Copy, Debug)]
pub enum TableChoice {
    Thesis(&'static ThesisTable),
    Shape,
}

impl TableChoice {
    pub fn id(&self) -> &'static str {
        match self {
            TableChoice::Thesis(t) => t.id,
            TableChoice::Shape => "shape",
        }
    }
}

/// The tables `--table` names: one, or every thesis table then `shape` for `all`.
pub fn parse_tables(id: &str) -> Result<Vec<TableChoice>, AppError> {
    match id {
        "all" => {
            Ok(thesis::THESIS_TABLES.iter().map(TableChoice::Thesis).chain([TableChoice::Shape]).collect())
        }
        "shape" => Ok(vec![TableChoice::Shape]),
        _ => thesis::find(id)
            .map(|t| vec![TableChoice::Thesis(t)])
            .ok_or_else(|| AppError::Input(format!("unknown --table '{id}': use one of {TABLE_IDS}"))),
    }
}

/// The output folder, created and probed before anything is measured.
pub fn prepare_out(dir: &Path) -> Result<(), AppError> {
    let refuse = |e: std::io::Error| {
        AppError::Input(format!("cannot write --out {}: {e} (choose a writable folder)", dir.display()))
    };
    std::fs::create_dir_all(dir).map_err(refuse)?;
    let probe = dir.join(".lightwave-bench-probe");
    std::fs::write(&probe, b"").map_err(refuse)?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

fn write_file(path: &Path, text: &str) -> Result<(), AppError> {
    std::fs::write(path, text).map_err(|e| AppError::Runtime(format!("writing {}: {e}", path.display())))
}

/// Writes `table-<id>.md`, `.csv` and the charts (`table-<id><suffix>.png`); returns the paths.
pub fn write_outputs(
    dir: &Path,
    id: &str,
    markdown: &str,
    csv: &str,
    charts: &[(&str, plot::Chart)],
) -> Result<Vec<PathBuf>, AppError> {
    let base = format!("table-{id}");
    let (md_path, csv_path) = (dir.join(format!("{base}.md")), dir.join(format!("{base}.csv")));
    write_file(&md_path, markdown)?;
    write_file(&csv_path, csv)?;
    let mut written = vec![md_path, csv_path];
    for (suffix, chart) in charts {
        let path = dir.join(format!("{base}{suffix}.png"));
        plot::write_png(chart, &path).map_err(AppError::Runtime)?;
        written.push(path);
    }
    Ok(written)
}

/// What one `--table` produced.
#[derive(Serialize)]
#[serde(untagged)]
pub enum Outcome {
    Thesis(TableResult),
    Shape(Box<shape::ShapeResult>),
}

/// The checked plan of a `--table` run.
struct TablePlan {
    tables: Vec<TableChoice>,
    options: BenchOptions,
    out: PathBuf,
}

impl BenchArgs {
    /// `--gather`'s flags and the tables' flags are refused in the other mode.
    fn check_modes(&self) -> Result<(), AppError> {
        let table_flags = self.table.is_some()
            || self.quick
            || self.frames.is_some()
            || self.warmup.is_some()
            || self.out.is_some();
        if self.gather && table_flags {
            return Err(AppError::Input(
                "--gather takes none of --table, --quick, --frames, --warmup, --out: run them separately"
                    .into(),
            ));
        }
        let g = &self.gather_args;
        let gather_only = g.scenes != "cornell,cornell-dense"
            || g.runs != 7
            || g.angles != "5"
            || g.cut_error != crate::lightwave::settings::DEFAULT_CUT_ERROR
            || g.vpls_per_ray != 5
            || g.wave.is_some()
            || g.plot.is_some();
        if !self.gather && gather_only {
            return Err(AppError::Input(
                "--scenes, --runs, --angles, --cut-error, --vpls-per-ray, --wave and --plot apply to bench --gather only (the tables \
                 reproduce the thesis's, with its volume wave)"
                    .into(),
            ));
        }
        if !self.gather && self.table.is_none() {
            return Err(AppError::Input(format!("bench needs --table ({TABLE_IDS}) or --gather")));
        }
        Ok(())
    }

    fn plan(&self) -> Result<TablePlan, AppError> {
        let tables = parse_tables(self.table.as_deref().unwrap_or_default())?;
        let base = if self.quick { BenchOptions::QUICK } else { BenchOptions::FULL };
        let options = BenchOptions {
            frames: self.frames.unwrap_or(base.frames),
            warmup: self.warmup.unwrap_or(base.warmup),
            ..base
        };
        options.run(Motion::Dynamic).validate()?;
        let out = self.out.clone().unwrap_or_else(|| PathBuf::from("bench"));
        prepare_out(&out)?;
        Ok(TablePlan { tables, options, out })
    }
}

pub fn run(args: &BenchArgs) -> Result<(), AppError> {
    args.check_modes()?;
    if args.gather {
        return gather::run(&args.gather_args);
    }
    let plan = args.plan()?;
    let g = &args.gather_args;
    if g.gpu.validate {
        eprintln!("note: --validate slows every pass; these timings are not representative");
    }
    let gpu = Gpu::new(&g.gpu.options(None))?;
    let counts = gpu.validation();
    let outcomes = run_plan(&gpu, &plan, g.json);
    drop(gpu); // teardown first, so leaks reported at vkDestroyDevice count too
    let outcomes = outcomes?;
    if g.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&outcomes).map_err(|e| AppError::Runtime(e.to_string()))?
        );
    }
    if counts.errors() > 0 {
        return Err(AppError::Runtime(format!(
            "{} validation error(s); rerun with RUST_LOG=warn to see them",
            counts.errors()
        )));
    }
    Ok(())
}

/// Runs the tables in order, writing each one's files as soon as it is done, then the
/// summary. Markdown goes to stdout unless `quiet` (the JSON is printed instead).
fn run_plan(gpu: &Gpu, plan: &TablePlan, quiet: bool) -> Result<Vec<Outcome>, AppError> {
    let started = Instant::now();
    let mut bench = Bench::new(gpu, plan.options, ProgressBar::hidden());
    let mut total = 0;
    for t in &plan.tables {
        total += match t {
            TableChoice::Thesis(table) => estimate_table_ms(&mut bench, table)?,
            TableChoice::Shape => shape::estimate_ms(&mut bench)?,
        };
    }
    bench.set_progress(progress_bar(total));
    let mut outcomes = Vec::new();
    let mut summary = String::new();
    for t in &plan.tables {
        let (outcome, markdown, csv, charts) = run_choice(&mut bench, t)?;
        write_outputs(&plan.out, t.id(), &markdown, &csv, &charts)?;
        if !quiet {
            bench.print(&markdown);
        }
        summary += &markdown;
        summary.push('\n');
        outcomes.push(outcome);
    }
    bench.finish_progress();
    let took = started.elapsed().as_secs_f64();
    let header = format!(
        "# lightwave bench --table {}\n\n{} table(s) in {:.0} s ({:.1} min).\n\n",
        plan.tables.iter().map(|t| t.id()).collect::<Vec<_>>().join(","),
        plan.tables.len(),
        took,
        took / 60.0
    );
    write_file(&plan.out.join("summary.md"), &(header.clone() + &summary))?;
    if !quiet {
        println!("{}", header.trim_end());
        println!("wrote {} (table-<id>.md, .csv, .png and summary.md)", plan.out.display());
    }
    Ok(outcomes)
}

type Rendered = (Outcome, String, String, Vec<(&'static str, plot::Chart)>);

fn run_choice(bench: &mut Bench, choice: &TableChoice) -> Result<Rendered, AppError> {
    match choice {
        TableChoice::Thesis(table) => {
            let result = run_table(bench, table)?;
            let (md, csv) = (table_markdown(&result), table_csv(&result));
            let chart = table_chart(&result, table.param);
            Ok((Outcome::Thesis(result), md, csv, vec![("", chart)]))
        }
        TableChoice::Shape => {
            let result = shape::run(bench)?;
            let (md, csv, charts) = (shape::markdown(&result), shape::csv(&result), shape::charts(&result));
            Ok((Outcome::Shape(Box::new(result)), md, csv, charts))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_ids_parse_and_all_ends_with_shape() {
        assert_eq!(parse_tables("5.11").unwrap()[0].id(), "5.11");
        let all: Vec<&str> = parse_tables("all").unwrap().iter().map(|t| t.id()).collect();
        assert_eq!(all.len(), 10);
        assert_eq!(all.last(), Some(&"shape"));
        assert_eq!(parse_tables("5.5").unwrap_err().exit_code(), 2);
    }
}
