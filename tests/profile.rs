//! `lightwave profile`: the machinery, not the speed. Every pass gets a non-negative
//! duration, the durations add up to no more than the frame (and the frames to no more
//! than the wall clock), dynamic frames recompute everything, camera-only ones the raster
//! and static ones nothing, and the JSON and CSV parse. Tiny frames, validation on.
mod common;

use common::lightwave;

use common::with_renderer;
use lightwave::app::profile::{measure, Motion, Run, Stats};
use lightwave::gpu::timestamps::{elapsed_ms, valid_mask};
use lightwave::lightwave::renderer::pass;
use lightwave::lightwave::settings::{Mode, RenderSettings};
use lightwave::scene::builtin;
use std::time::Instant;

/// 80×45, maps 1× the screen, 185 VPLs, 3 accurate maps: every pass runs, quickly.
fn tiny() -> RenderSettings {
    RenderSettings {
        width: 80,
        height: 45,
        sm_ratio: 1.0,
        mode: Mode::Accurate,
        angle: 30,
        indirect_shadow_maps: 3,
        ..Default::default()
    }
}

#[test]
fn every_pass_is_timed_and_the_passes_fit_in_the_frame() {
    let (measured, single, wall_ms) = with_renderer(builtin("cornell").unwrap(), tiny(), |r| {
        let measured = measure(r, &Run { frames: 4, warmup: 1, motion: Motion::Dynamic }).unwrap();
        r.invalidate();
        let started = Instant::now();
        let single = r.render().unwrap();
        (measured, single, started.elapsed().as_secs_f64() * 1e3)
    });
    assert_eq!(measured.reports.len(), 4);
    for report in measured.reports.iter().chain([&single]) {
        let names: Vec<&str> = report.passes.iter().map(|p| p.pass.as_str()).collect();
        assert_eq!(names, pass::ALL, "frame {}: every pass runs in a dynamic frame", report.frame);
        for p in &report.passes {
            assert!(p.ms.is_finite() && p.ms >= 0.0, "frame {}: {} took {} ms", report.frame, p.pass, p.ms);
        }
        let sum: f64 = report.passes.iter().map(|p| p.ms).sum();
        assert!(sum <= report.gpu_frame_ms + 1e-9, "passes {sum} ms > frame {} ms", report.gpu_frame_ms);
        assert!(report.gpu_frame_ms > 0.0);
    }
    // One queue runs the frames one after another, inside the measured wall clock.
    let gpu_total: f64 = measured.reports.iter().map(|r| r.gpu_frame_ms).sum();
    assert!(gpu_total <= measured.wall_ms, "GPU {gpu_total} ms > wall {} ms", measured.wall_ms);
    assert!(single.gpu_frame_ms <= wall_ms, "GPU {} ms > wall {wall_ms} ms", single.gpu_frame_ms);
}

#[test]
fn dynamic_frames_recompute_everything_camera_frames_only_raster_and_static_ones_nothing() {
    let (dynamic, flying, still, after, before) = with_renderer(builtin("cornell").unwrap(), tiny(), |r| {
        let before = (r.scene.light, r.scene.camera);
        let dynamic = measure(r, &Run { frames: 3, warmup: 1, motion: Motion::Dynamic }).unwrap();
        let flying = measure(r, &Run { frames: 3, warmup: 1, motion: Motion::Camera }).unwrap();
        let still = measure(r, &Run { frames: 3, warmup: 1, motion: Motion::Static }).unwrap();
        (dynamic, flying, still, (r.scene.light, r.scene.camera), before)
    });
    assert_eq!(after, before, "the light and the camera are put back after measuring");
    let d = dynamic.summary();
    assert_eq!((d.frames, d.recomputed_everything), (3, 3));
    assert_eq!(d.passes.len(), pass::ALL.len());
    let c = flying.summary();
    assert_eq!((c.frames, c.recomputed_everything), (3, 0));
    let names: Vec<&str> = c.passes.iter().map(|p| p.pass.as_str()).collect();
    assert_eq!(names, [pass::FINAL, pass::READBACK]);
    assert!(c.gpu_frame.median_ms < d.gpu_frame.median_ms, "reusing the lighting costs less");
    let s = still.summary();
    assert_eq!((s.frames, s.recomputed_everything), (3, 0));
    let names: Vec<&str> = s.passes.iter().map(|p| p.pass.as_str()).collect();
    assert_eq!(names, [pass::READBACK]);
    for stats in [d.gpu_frame, s.gpu_frame, d.cpu_submit] {
        assert!(stats.p5_ms <= stats.median_ms && stats.median_ms <= stats.p95_ms, "{stats:?}");
        assert!(stats.min_ms <= stats.mean_ms && stats.mean_ms <= stats.max_ms, "{stats:?}");
    }
    assert!((d.fps - 1000.0 / d.gpu_frame.median_ms).abs() < 1e-9);
    assert!(d.cpu_frame_ms > 0.0);
}

const TINY_FLAGS: [&str; 16] = [
    "profile",
    "--validate",
    "--width",
    "64",
    "--height",
    "36",
    "--sm-ratio",
    "1",
    "--mode",
    "accurate",
    "--indirect-shadow-maps",
    "2",
    "--angle",
    "30",
    "--warmup",
    "1",
];

/// The `q` quantile of `x` by its definition (numpy's default, Excel's PERCENTILE.INC):
/// rank h = (n − 1)·q from 0, then the straight line between the values either side of h.
fn quantile_oracle(x: &[f64], q: f64) -> f64 {
    let mut x = x.to_vec();
    x.sort_by(f64::total_cmp);
    let h = (x.len() - 1) as f64 * q;
    let below = x[h as usize];
    let above = x.get(h as usize + 1).copied().unwrap_or(below);
    below + (h - h.trunc()) * (above - below)
}

/// `summary`-style figures (median_ms, p5_ms, p95_ms, mean_ms) against the oracle.
fn assert_stats_match(figures: &serde_json::Value, x: &[f64], what: &str) {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    for (key, want) in [
        ("median_ms", quantile_oracle(x, 0.5)),
        ("p5_ms", quantile_oracle(x, 0.05)),
        ("p95_ms", quantile_oracle(x, 0.95)),
        ("mean_ms", mean),
    ] {
        let got = figures[key].as_f64().unwrap();
        assert!((got - want).abs() <= 1e-9 * want.abs().max(1.0), "{what} {key}: {got} != {want}");
    }
}

#[test]
fn the_json_parses_and_holds_every_frame() {
    let mut args = TINY_FLAGS.to_vec();
    args.extend(["--frames", "4", "--json"]);
    let (code, stdout, stderr) = lightwave(&args);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("profile --json is JSON");
    assert_eq!(v["summary"]["frames"], 4);
    let samples = v["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 4);
    // Frame 0 is the full frame, frame 1 the warm-up: the figures start at frame 2.
    let numbers: Vec<u64> = samples.iter().map(|s| s["frame"].as_u64().unwrap()).collect();
    assert_eq!(numbers, [2, 3, 4, 5], "the first frame and the warm-up are left out");
    // The summary is the statistics of the samples (an even count: the median is the
    // mean of the middle two), and FPS comes from the median GPU frame.
    let gpu: Vec<f64> = samples.iter().map(|s| s["gpu_frame_ms"].as_f64().unwrap()).collect();
    assert_stats_match(&v["summary"]["gpu_frame"], &gpu, "gpu_frame");
    let fps = v["summary"]["fps"].as_f64().unwrap();
    assert!((fps - 1000.0 / quantile_oracle(&gpu, 0.5)).abs() < 1e-9 * fps, "fps {fps}");
    for p in v["summary"]["passes"].as_array().unwrap() {
        let name = p["pass"].as_str().unwrap();
        let ms = |s: &serde_json::Value| {
            s["passes"]
                .as_array()
                .unwrap()
                .iter()
                .find(|t| t["pass"] == name)
                .map(|t| t["ms"].as_f64().unwrap())
        };
        let x: Vec<f64> = samples.iter().filter_map(ms).collect();
        assert_eq!(p["frames"], x.len(), "{name}");
        assert_stats_match(p, &x, name);
    }
    assert_eq!(v["motion"], "dynamic");
    assert_eq!(v["validation"]["errors"], 0);
    let passes = v["summary"]["passes"].as_array().unwrap();
    assert_eq!(passes.len(), pass::ALL.len());
    for p in passes {
        for key in ["median_ms", "p5_ms", "p95_ms", "mean_ms"] {
            assert!(p[key].as_f64().unwrap() >= 0.0, "{p}");
        }
    }
    assert!(v["summary"]["fps"].as_f64().unwrap() > 0.0);
}

#[test]
fn the_csv_parses_with_a_row_per_pass_that_ran() {
    let mut args = TINY_FLAGS.to_vec();
    args.extend(["--frames", "2", "--camera-moves", "--csv"]);
    let (code, stdout, stderr) = lightwave(&args);
    assert_eq!(code, 0, "{stderr}");
    let mut lines = stdout.lines();
    assert_eq!(lines.next(), Some("metric,frames,median_ms,p5_ms,p95_ms,mean_ms"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let metrics: Vec<&str> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(metrics, ["final", "readback", "gpu_frame", "cpu_submit", "cpu_frame_wall"]);
    for row in &rows {
        assert_eq!(row.len(), 6, "{row:?}");
        assert_eq!(row[1], "2");
        let mean: f64 = row[5].parse().unwrap();
        assert!(mean >= 0.0);
    }
}

#[test]
fn bad_counts_and_flags_are_one_line_exit_2() {
    for (extra, expect) in [
        (&["--frames", "0"][..], "--frames 0"),
        (&["--warmup", "5000"][..], "--warmup 5000"),
        (&["--json", "--csv"][..], "--json and --csv"),
        (&["--out", "x.png"][..], "--out"),
        (&["--compare"][..], "--compare"),
        (&["--static", "--camera-moves"][..], "'--static' cannot be used with '--camera-moves'"),
    ] {
        let mut args = vec!["profile", "--width", "64", "--height", "36"];
        args.extend_from_slice(extra);
        let (code, _, stderr) = lightwave(&args);
        assert_eq!(code, 2, "{extra:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{extra:?}: {stderr}");
        assert!(stderr.contains(expect), "{extra:?}: {stderr}");
    }
}

#[test]
fn frames_past_u32_are_refused_as_typed() {
    // run_spec() saturates to u32::MAX: the message once said 4294967295 for either.
    for typed in ["4294967296", "18446744073709551615"] {
        let (code, _, stderr) = lightwave(&["profile", "--width", "64", "--height", "36", "--frames", typed]);
        assert_eq!(code, 2, "{typed}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{typed}: {stderr}");
        assert!(stderr.contains(&format!("--frames {typed} is out of range")), "{typed}: {stderr}");
    }
}

#[test]
fn measure_refuses_a_run_that_measures_nothing() {
    // bench builds its Run itself: 0 frames came back Ok with no reports, and summary()
    // then panicked ("at least one measured frame").
    let refused = with_renderer(builtin("cornell").unwrap(), tiny(), |r| {
        measure(r, &Run { frames: 0, warmup: 0, motion: Motion::Dynamic }).map(|m| m.reports.len())
    });
    let e = refused.expect_err("0 frames measure nothing");
    assert_eq!(e.exit_code(), 2);
    assert!(e.message().contains("--frames 0 is out of range"), "{e:?}");
}

#[test]
fn percentiles_of_one_to_four_frames_are_the_hand_computed_ones() {
    // Linear interpolation between closest ranks, rank (n − 1)·q, worked by hand.
    for (x, median, p5, p95) in [
        (&[5.0][..], 5.0, 5.0, 5.0),
        (&[20.0, 10.0][..], 15.0, 10.5, 19.5),
        (&[3.0, 1.0, 2.0][..], 2.0, 1.1, 2.9),
        (&[4.0, 1.0, 3.0, 2.0][..], 2.5, 1.15, 3.85),
    ] {
        let s = Stats::of(x).unwrap();
        let near = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(near(s.median_ms, median) && near(s.p5_ms, p5) && near(s.p95_ms, p95), "{x:?}: {s:?}");
        assert!(near(s.mean_ms, x.iter().sum::<f64>() / x.len() as f64), "{x:?}: {s:?}");
    }
}

#[test]
fn timestamp_ticks_wrap_at_the_valid_bits() {
    // lavapipe has 64 valid bits and never wraps: this is the path of a 36-bit counter.
    let m36 = valid_mask(36);
    assert_eq!(m36, (1u64 << 36) - 1);
    assert_eq!((valid_mask(0), valid_mask(64)), (0, u64::MAX));
    let top = 1u64 << 36;
    // 10 ticks before the wrap, 5 after: 15 ticks of 1 ns.
    assert_eq!(elapsed_ms(top - 10, 5, m36, 1.0), 15e-6);
    // Bits above the valid ones (zero by the spec) would not count.
    assert_eq!(elapsed_ms(top - 10, top | 5, m36, 1.0), 15e-6);
    assert_eq!(elapsed_ms(u64::MAX - 1, 3, u64::MAX, 1.0), 5e-6);
    // timestampPeriod is nanoseconds per tick: 1000 ticks of 52.5 ns = 0.0525 ms.
    assert!((elapsed_ms(7, 1007, m36, 52.5) - 0.0525).abs() < 1e-15);
}

/// Median of the GPU frame times of `samples[range]`.
fn median_gpu_ms(samples: &[serde_json::Value], range: std::ops::Range<usize>) -> f64 {
    let mut t: Vec<f64> = samples[range].iter().map(|s| s["gpu_frame_ms"].as_f64().unwrap()).collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

#[test]
fn a_thousand_moving_frames_hold_the_ledger_still() {
    // The soak of the issue: the light moves every frame (and so the wave, the maps and
    // the gather are recomputed), under validation, in both shadow methods.
    for mode in ["accurate", "integrated"] {
        let mut args = vec![
            "profile",
            "--validate",
            "--json",
            "--frames",
            "1000",
            "--warmup",
            "0",
            "--width",
            "32",
            "--height",
            "18",
            "--sm-ratio",
            "1",
            "--angle",
            "30",
            "--vpls-per-ray",
            "1",
            "--mode",
            mode,
        ];
        if mode == "accurate" {
            args.extend(["--indirect-shadow-maps", "2"]); // integrated always has its 5
        }
        let (code, stdout, stderr) = lightwave(&args);
        assert_eq!(code, 0, "{mode}: {stderr}");
        let v: serde_json::Value = serde_json::from_str(&stdout).expect("profile --json is JSON");
        assert_eq!(v["validation"]["errors"], 0, "{mode}");
        let l = &v["ledger"];
        assert!(l["first_allocations"].as_u64().unwrap() > 0, "{mode}: {l}");
        assert_eq!(l["first_allocations"], l["last_allocations"], "{mode}: {l}");
        assert_eq!(l["first_bytes"], l["last_bytes"], "{mode}: no growth after the first frame: {l}");
        let samples = v["samples"].as_array().unwrap();
        assert_eq!(samples.len(), 1000);
        assert!(samples.iter().all(|s| s["recomputed"]["vpls"] == true), "{mode}: every frame moved");
        // The frame time is reported, not asserted (a timed test fails on a busy machine);
        // docs/long-runs.md has the figures of a quiet one.
        let (early, late) = (median_gpu_ms(samples, 100..300), median_gpu_ms(samples, 800..1000));
        eprintln!("{mode}: median GPU frame {early:.2} ms over frames 100-300, {late:.2} ms over 800-1000");
    }
}
