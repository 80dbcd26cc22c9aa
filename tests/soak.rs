//! Long runs hold still (issue #19): thousands of frames at a tiny size, dynamic (the light
//! and an object move) and camera-only, in the accurate and integrated modes, under
//! validation. The process's resident memory may not grow by 1 KB per frame between frame
//! 200 and the end, the GPU memory ledger may not change at all, and the scripted viewer
//! holds the same bound. See docs/long-runs.md for the figures and src/gpu/inlining.rs for
//! what used to grow (lavapipe recompiling a vertex shader at every bind).
//!
//! The tests here run one at a time: resident memory is the whole process's, so a second
//! renderer in another test thread would be counted in the first one's slope.
mod common;

use common::with_renderer;
use glam::{Mat4, Vec3};
use lightwave::lightwave::renderer::Renderer;
use lightwave::lightwave::settings::{Mode, RenderSettings};
use lightwave::scene::builtin;
use std::process::Command;
use std::sync::Mutex;
use std::time::Instant;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Frames per configuration, and the frame after which the baseline is sampled (by then
/// every pipeline has been used, the allocator's arenas have grown to their working size
/// and the validation layer has seen every object). Camera-only frames take about 2 ms
/// here, so they run 2,000; a dynamic frame takes 11 to 15 ms whatever the size (the
/// gather and the shadow maps cover cornell's 6,520 vertices), so 2,000 of them in each
/// mode would take most of a minute alone: they run 1,000, which still measures the
/// slope over 800 frames (the leak this guards against was 280 KB a frame).
const CAMERA_FRAMES: u64 = 2_000;
const DYNAMIC_FRAMES: u64 = 1_000;
const BASELINE_AT: u64 = 200;
/// The bound: under 1 KB of resident memory per frame.
const MAX_SLOPE_BYTES_PER_FRAME: f64 = 1024.0;

/// 32×18, maps 1× the screen, angle 30 and K = 1 (21 VPLs), 2 accurate maps (integrated
/// keeps its 5 maps): every pass runs, fast.
fn tiny(mode: Mode) -> RenderSettings {
    RenderSettings {
        width: 32,
        height: 18,
        sm_ratio: 1.0,
        mode,
        angle: 30,
        vpls_per_ray: 1,
        indirect_shadow_maps: if mode == Mode::Accurate { 2 } else { 20 },
        ..Default::default()
    }
}

/// This process's resident set size in bytes (`VmRSS` of /proc/self/status).
fn resident_bytes() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).expect("a VmRSS line");
    let kb: u64 = line.split_whitespace().nth(1).and_then(|v| v.parse().ok()).expect("VmRSS in kB");
    kb * 1024
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Motion {
    /// The light and the first object move every frame: VPLs, maps, gather and raster.
    Dynamic,
    /// Only the camera moves: the raster and the readback.
    Camera,
}

/// What a soak saw: resident memory and the ledger at the baseline and at the end.
#[derive(Debug)]
struct Soak {
    rss_baseline: u64,
    rss_end: u64,
    ledger_baseline: (usize, u64),
    ledger_end: (usize, u64),
    /// Resident memory every `BASELINE_AT` frames, from the baseline on (MB), to tell a
    /// steady climb from a one-off step when a figure looks off.
    trace_mb: Vec<f64>,
    seconds: f64,
}

impl Soak {
    fn slope(&self, frames: u64) -> f64 {
        (self.rss_end as f64 - self.rss_baseline as f64) / (frames - BASELINE_AT) as f64
    }
}

/// Moves what `motion` moves by a small, alternating step (frame `n`), so every frame
/// differs from the one before and nothing drifts out of the scene.
fn step(r: &mut Renderer, motion: Motion, n: u64) {
    let sign = if n.is_multiple_of(2) { 1.0 } else { -1.0 };
    match motion {
        Motion::Dynamic => {
            r.scene.light.position += Vec3::new(0.002, 0.0, 0.001) * sign;
            let t = Mat4::from_translation(Vec3::new(0.01 * sign, 0.0, 0.0));
            let object = r.scene.objects.first_mut().expect("cornell has objects");
            object.transform = if n.is_multiple_of(2) { t } else { Mat4::IDENTITY };
        }
        Motion::Camera => {
            let d = Vec3::new(0.001, 0.0005, 0.0) * sign;
            r.scene.camera.position += d;
            r.scene.camera.target += d;
        }
    }
}

fn ledger(r: &Renderer) -> (usize, u64) {
    let l = r.gpu().ledger();
    (l.allocations.len() + l.sub_allocations.len(), l.total_bytes)
}

/// Renders `frames` frames of `motion` with two in flight, sampling after `BASELINE_AT`.
fn soak(r: &mut Renderer, motion: Motion, frames: u64) -> Soak {
    let started = Instant::now();
    let mut baseline = None;
    let mut trace_mb = Vec::new();
    for n in 0..frames {
        step(r, motion, n);
        r.submit().expect("frame");
        if n + 1 == BASELINE_AT {
            r.finish().expect("frames in flight");
            baseline = Some((resident_bytes(), ledger(r)));
        }
        if (n + 1) % BASELINE_AT == 0 {
            trace_mb.push(resident_bytes() as f64 / 1e6);
        }
    }
    r.finish().expect("frames in flight");
    let (rss_baseline, ledger_baseline) = baseline.expect("more frames than the baseline");
    Soak {
        rss_baseline,
        rss_end: resident_bytes(),
        ledger_baseline,
        ledger_end: ledger(r),
        trace_mb,
        seconds: started.elapsed().as_secs_f64(),
    }
}

fn assert_holds_still(mode: Mode, motion: Motion) {
    let _serial = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let frames = match motion {
        Motion::Dynamic => DYNAMIC_FRAMES,
        Motion::Camera => CAMERA_FRAMES,
    };
    let s = with_renderer(builtin("cornell").unwrap(), tiny(mode), |r| soak(r, motion, frames));
    let slope = s.slope(frames);
    println!(
        "{mode:?} {motion:?}: {frames} frames in {:.1} s; resident {:.1} MB after frame {BASELINE_AT}, \
         {:.1} MB at the end: {slope:.0} B/frame (every {BASELINE_AT} frames: {:.1?} MB)",
        s.seconds,
        s.rss_baseline as f64 / 1e6,
        s.rss_end as f64 / 1e6,
        s.trace_mb,
    );
    assert!(slope < MAX_SLOPE_BYTES_PER_FRAME, "{mode:?} {motion:?}: {slope:.0} B/frame: {s:?}");
    assert_eq!(s.ledger_end, s.ledger_baseline, "{mode:?} {motion:?}: the ledger moved");
}

#[test]
fn accurate_dynamic_frames_hold_still() {
    assert_holds_still(Mode::Accurate, Motion::Dynamic);
}

#[test]
fn accurate_camera_frames_hold_still() {
    assert_holds_still(Mode::Accurate, Motion::Camera);
}

#[test]
fn integrated_dynamic_frames_hold_still() {
    assert_holds_still(Mode::Integrated, Motion::Dynamic);
}

#[test]
fn integrated_camera_frames_hold_still() {
    assert_holds_still(Mode::Integrated, Motion::Camera);
}

/// The reproducer kept as evidence: the same camera-only frames with the settle of
/// src/gpu/inlining.rs turned off. On Mesa 22 lavapipe every frame then compiles (and
/// keeps) a new vertex shader, some 290 KB each; with it on, nothing grows. Elsewhere
/// (another driver, a Mesa that caches its inlined variants) it only reports the slope.
#[test]
fn lavapipe_recompiles_the_shade_vertex_shader_every_frame_without_the_settle() {
    let _serial = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    const SHORT: u64 = 500;
    let (s, lavapipe, driver) = with_renderer(builtin("cornell").unwrap(), tiny(Mode::Accurate), |r| {
        let lavapipe = r.gpu().inlining_settle();
        r.gpu().set_inlining_settle(false);
        let s = soak(r, Motion::Camera, SHORT);
        r.gpu().set_inlining_settle(lavapipe);
        (s, lavapipe, r.gpu().driver_info())
    });
    let slope = s.slope(SHORT);
    println!("without the settle ({driver}): {slope:.0} B/frame over {} frames", SHORT - BASELINE_AT);
    let mesa_major = driver.strip_prefix("Mesa ").and_then(|v| v.split('.').next()?.parse::<u32>().ok());
    if lavapipe && mesa_major.is_some_and(|m| m <= 22) {
        assert!(slope > 50.0 * 1024.0, "{driver}: expected the per-bind recompile, got {slope:.0} B/frame");
    }
}

/// `lightwave view` under Xvfb: a scripted run moving the camera every frame, its peak
/// resident memory (GNU time) after 300 and after 3,000 frames (about 275 frames a second
/// at 64×36 with validation, so both take some 13 s).
#[test]
fn the_scripted_viewer_holds_still() {
    let _serial = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (short, long) = (300u64, 3_000u64);
    let peak_short = viewer_peak_rss(short);
    let peak_long = viewer_peak_rss(long);
    let slope = (peak_long as f64 - peak_short as f64) / (long - short) as f64;
    println!(
        "viewer: peak {:.1} MB at {short} frames, {:.1} MB at {long}: {slope:.0} B/frame",
        peak_short as f64 / 1e6,
        peak_long as f64 / 1e6
    );
    assert!(slope < MAX_SLOPE_BYTES_PER_FRAME, "viewer: {slope:.0} B/frame");
}

/// Peak resident bytes of `view` over `frames` frames, each moving the camera 1 mm.
fn viewer_peak_rss(frames: u64) -> u64 {
    let script_path =
        std::env::temp_dir().join(format!("lightwave-soak-{}-{frames}.txt", std::process::id()));
    let script: String = (0..frames)
        .map(|n| format!("at {n} camera-move {} 0 0\n", if n % 2 == 0 { 0.001 } else { -0.001 }))
        .collect();
    std::fs::write(&script_path, script).expect("write the script");
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x1024x24", "/usr/bin/time", "-f", "peak-rss-kb %M"])
        .arg(env!("CARGO_BIN_EXE_lightwave"))
        .args(["view", "--width", "64", "--height", "36", "--sm-ratio", "1", "--angle", "30"])
        .args([
            "--mode",
            "accurate",
            "--no-overlay",
            "--no-vsync",
            "--validate",
            "--frames",
            &frames.to_string(),
        ])
        .arg("--script")
        .arg(&script_path)
        .env("RUST_LOG", "warn")
        .output()
        .expect("xvfb-run (apt-get install xvfb xauth) and /usr/bin/time (apt-get install time) run");
    let _ = std::fs::remove_file(&script_path);
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "view exited {:?}:\n{stdout}\n{stderr}", out.status.code());
    assert!(stdout.lines().any(|l| l.starts_with("validation: 0 errors")), "{stdout}");
    let teardown = "teardown: 0 allocation(s) alive before the device was destroyed";
    assert!(stdout.lines().any(|l| l == teardown), "{stdout}");
    let kb: u64 = stderr
        .lines()
        .find_map(|l| l.strip_prefix("peak-rss-kb "))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("no peak RSS in:\n{stderr}"));
    kb * 1024
}
