//! `lightwave bench`: the machinery, not the speed. A tiny sweep gives the thesis's rows with
//! values above 0, its Markdown and CSV have the right rows and columns, the CSV parses,
//! the plot is a PNG of the documented size, the shape ratios come out, and bad input is
//! refused with one line and exit code 2. Validation on wherever a device is opened.
mod common;

use common::lightwave;

use indicatif::ProgressBar;
use lightwave::app::bench::{self, shape, thesis, Bench, BenchOptions};
use lightwave::chart::{PLOT_HEIGHT, PLOT_WIDTH};
use lightwave::gpu::{Gpu, GpuOptions};
use std::path::PathBuf;

/// Screens ÷16 (1280×720 → 80×45), 2 frames after 1 warm-up.
const TINY: BenchOptions = BenchOptions { screen_divisor: 16, frames: 2, warmup: 1 };

/// Runs `f` on a validated device and asserts the layer reported no error (leaks included).
fn with_bench<R>(options: BenchOptions, f: impl FnOnce(&mut Bench) -> R) -> R {
    let gpu =
        Gpu::new(&GpuOptions { validate: true, ..Default::default() }).expect("a Vulkan device (lavapipe)");
    let counts = gpu.validation();
    let result = {
        let mut b = Bench::new(&gpu, options, ProgressBar::hidden());
        f(&mut b)
    };
    drop(gpu);
    assert_eq!(counts.errors(), 0, "validation errors: {:#?}", counts.first_errors());
    result
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lightwave-bench-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn markdown_rows(md: &str) -> Vec<Vec<String>> {
    md.lines()
        .filter(|l| l.starts_with('|'))
        .map(|l| l.trim_matches('|').split('|').map(|c| c.trim().to_owned()).collect())
        .collect()
}

#[test]
fn a_tiny_sweep_gives_the_thesis_rows_and_parseable_files() {
    let table = &thesis::TABLE_5_13;
    let result = with_bench(TINY, |b| bench::run_table(b, table).unwrap());
    let labels: Vec<&str> = result.rows.iter().map(|r| r.label.as_str()).collect();
    assert_eq!(labels, ["2", "6", "10"]);
    for (row, thesis_row) in result.rows.iter().zip(table.rows) {
        assert_eq!((row.width, row.height, row.vpls, row.thesis_fps), (80, 45, 185, thesis_row.fps));
        assert!(row.fps > 0.0 && row.gpu_frame_ms > 0.0 && row.cpu_frame_ms > 0.0, "{row:?}");
        assert_eq!(row.pass_ms.len(), 5);
        assert!(row.pass_ms.iter().all(|p| p.is_some_and(|ms| ms >= 0.0)), "{row:?}");
        assert!(row.pass_ms[2].unwrap() > 0.0, "the gather takes time");
    }
    assert_eq!(result.rows[0].rel, 1.0);

    let md = bench::table_markdown(&result);
    let rows = markdown_rows(&md);
    assert_eq!(rows.len(), 2 + 3, "header, rule, one line per thesis row");
    assert!(rows.iter().all(|r| r.len() == rows[0].len()), "every line has {} cells", rows[0].len());
    assert_eq!(rows[0].len(), 22);
    assert_eq!(rows[2][11], "150", "the thesis's FPS");

    let csv = bench::table_csv(&result);
    let lines: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(lines.len(), 4);
    assert!(lines.iter().all(|l| l.len() == lines[0].len()));
    let fps = lines[0].iter().position(|&c| c == "fps").unwrap();
    for line in &lines[1..] {
        assert!(line[fps].parse::<f64>().unwrap() > 0.0);
    }

    let dir = temp_dir("files");
    bench::prepare_out(&dir).unwrap();
    let chart = bench::table_chart(&result, table.param);
    let written = bench::write_outputs(&dir, table.id, &md, &csv, &[("", chart)]).unwrap();
    assert_eq!(written.len(), 3);
    let png = image::open(dir.join("table-5.13.png")).expect("a valid PNG");
    assert_eq!((png.width(), png.height()), (PLOT_WIDTH, PLOT_HEIGHT));
    assert_eq!(std::fs::read_to_string(dir.join("table-5.13.csv")).unwrap(), csv);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_shape_table_derives_its_ratios_in_one_run() {
    let options = BenchOptions { frames: 1, warmup: 0, ..TINY };
    let r = with_bench(options, |b| shape::run(b).unwrap());
    assert_eq!(r.measurements.len(), 11, "2 methods (accurate three times), 5 more K, 2 more scenes");
    assert!(r.measurements.iter().all(|m| m.gpu_frame_ms > 0.0 && m.fps > 0.0));
    let (ia, sd) = (&r.integrated_over_accurate, &r.static_over_dynamic);
    assert!(ia.ratio > 0.0 && ia.ratio.is_finite() && (ia.thesis.unwrap() - 55.0 / 34.0).abs() < 1e-12);
    // In turns: one ratio per round, the median of them the figure (5 rounds: the third).
    let turns = &r.integrated_over_accurate_in_turns;
    assert_eq!(turns.rounds.len(), shape::TURN_ROUNDS);
    let mut ratios: Vec<f64> = turns.rounds.iter().map(|(n, d)| n / d).collect();
    assert!(ratios.iter().all(|x| *x > 0.0 && x.is_finite()), "{turns:?}");
    ratios.sort_by(f64::total_cmp);
    assert_eq!(turns.ratio, ratios[2]);
    assert_eq!(turns.met, turns.ratio <= shape::TARGET_INTEGRATED_OVER_ACCURATE);
    assert!(sd.ratio > 0.0 && sd.ratio < 1.0, "a static frame is cheaper: {sd:?}");
    let cd = &r.camera_over_dynamic;
    assert!(cd.ratio > sd.ratio && cd.ratio < 1.0, "the raster costs more than nothing: {cd:?}");
    assert_eq!(r.vpls.points.len(), 6);
    assert_eq!(r.vertices.points.len(), 3);
    assert!(r.vpls.frame_fit.r2 <= 1.0 + 1e-12 && r.vertices.count_ratio > 9.0);
    let rows = markdown_rows(&shape::markdown(&r));
    assert_eq!(rows.len(), 2 + 6 + 2 + 11, "the figures, then every measurement");
    let csv = shape::csv(&r);
    let lines: Vec<usize> = csv.lines().map(|l| l.split(',').count()).collect();
    assert!(lines.iter().all(|&n| n == lines[0]), "{csv}");
    for (_, chart) in shape::charts(&r) {
        let image = lightwave::chart::render(&chart).unwrap();
        assert_eq!(image.dimensions(), (PLOT_WIDTH, PLOT_HEIGHT));
    }
}

#[test]
fn the_cli_writes_markdown_csv_png_and_a_summary() {
    let dir = temp_dir("cli");
    let out = dir.display().to_string();
    let args = [
        "bench",
        "--table",
        "5.13",
        "--quick",
        "--frames",
        "1",
        "--warmup",
        "0",
        "--validate",
        "--out",
        &out,
    ];
    let (code, stdout, stderr) = lightwave(&args);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("## Table 5.13"), "{stdout}");
    assert!(stdout.contains("(ran 320x180)"), "quick scaled the screen: {stdout}");
    for file in ["table-5.13.md", "table-5.13.csv", "table-5.13.png", "summary.md"] {
        assert!(dir.join(file).is_file(), "{file} written");
    }
    let summary = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(summary.contains("## Table 5.13"));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bad_input_is_one_line_exit_2() {
    let file = std::env::temp_dir().join(format!("lightwave-bench-file-{}", std::process::id()));
    std::fs::write(&file, b"not a folder").unwrap();
    let under_file = file.join("out").display().to_string();
    for (args, expect) in [
        (vec!["bench", "--table", "5.5"], "unknown --table '5.5'"),
        (vec!["bench", "--table", "5.1", "--frames", "0"], "--frames 0"),
        (vec!["bench", "--table", "5.1", "--warmup", "100000"], "--warmup 100000"),
        (vec!["bench", "--table", "5.1", "--out", &under_file], "cannot write --out"),
        (vec!["bench"], "--table"),
        (vec!["bench", "--gather", "--quick"], "--gather takes none"),
        (vec!["bench", "--table", "5.1", "--runs", "3"], "--gather only"),
        (vec!["bench", "--table", "5.1", "--plot", "x.png"], "--gather only"),
    ] {
        let (code, _, stderr) = lightwave(&args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.contains(expect), "{args:?}: {stderr}");
    }
    let _ = std::fs::remove_file(file);
}
