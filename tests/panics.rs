//! A panic anywhere in `Renderer::new` or in a frame, between a fence's reset and its
//! submission included, ends the process no later than the same render run to the end
//! would (within a margin of seconds): one line on stderr that
//! names it, exit code 101, every Vulkan object destroyed (the validation layer, which
//! reports leaks at vkDestroyDevice, stays silent) and no picture half-written. The panics
//! are injected through `lightwave::fault`'s test-only hook. A render killed outright
//! leaves nothing either.
mod common;

use lightwave::fault::{PANIC_AT_VAR, PANIC_POINTS};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// "Promptly": a panicking run may take at most this much longer than the same render run
/// to the end and its picture written. Startup under the validation layer alone takes about
/// 4 s here, and more on a loaded machine, so a fixed bound would measure the machine; the
/// margin still catches a teardown that waits on a fence nobody will signal, or sleeps.
const PROMPT_MARGIN: Duration = Duration::from_secs(3);
/// Past this the process is taken to hang, and killed so the test itself cannot (long
/// enough for the warm-up render's cold compile on a busy machine).
const HANG: Duration = Duration::from_secs(240);

struct Run {
    code: Option<i32>,
    stderr: String,
    took: Duration,
    png_written: bool,
}

fn render_with_panic_at(point: &str, backtrace: bool) -> Run {
    let slug: String = point.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '-' }).collect();
    // A name of its own per run: the tests run in parallel, and two of them panic at the
    // same point (and two render with none), so a name per point let one run's stderr
    // file be read, or removed, by the other.
    static RUNS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let run = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let png = std::env::temp_dir().join(format!("lightwave-panic-{}-{run}-{slug}.png", std::process::id()));
    let _ = std::fs::remove_file(&png);
    // Stderr goes to a file, not a pipe: a child that filled a pipe nobody reads would
    // block, and look like a hang.
    let stderr_path = png.with_extension("stderr.txt");
    let stderr_file = std::fs::File::create(&stderr_path).expect("a stderr file");
    let started = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_lightwave"))
        .args(["render", "--validate", "--mode", "integrated", "--width", "32", "--height", "18"])
        .args(["--angle", "30", "--vpls-per-ray", "1", "--out"])
        .arg(&png)
        .env(PANIC_AT_VAR, point)
        .env("RUST_BACKTRACE", if backtrace { "1" } else { "0" })
        .stdout(Stdio::null())
        .stderr(stderr_file)
        .spawn()
        .expect("run lightwave");
    let status = common::wait_or_kill(&mut child, HANG);
    let took = started.elapsed();
    let stderr = std::fs::read_to_string(&stderr_path).unwrap_or_default();
    let _ = std::fs::remove_file(&stderr_path);
    let png_written = png.exists();
    let _ = std::fs::remove_file(&png);
    Run { code: status.and_then(|s| s.code()), stderr, took, png_written }
}

#[test]
fn a_panic_at_every_stage_exits_promptly_with_one_line_and_no_leak() {
    // On an empty Mesa shader cache lavapipe compiles inside the first frame, for far
    // longer than "a few seconds": one ordinary render first makes every run below warm.
    assert_eq!(render_with_panic_at("not a point", false).code, Some(0), "the warm-up render");
    let ordinary = render_with_panic_at("not a point", false);
    assert_eq!(ordinary.code, Some(0), "the ordinary render: {}", ordinary.stderr);
    let prompt = ordinary.took + PROMPT_MARGIN;
    let mut failures = Vec::new();
    for point in PANIC_POINTS {
        let run = render_with_panic_at(point, false);
        let lines: Vec<&str> = run.stderr.lines().collect();
        let one_line = lines.len() == 1
            && lines[0].starts_with("error: internal error")
            && lines[0].contains(point)
            && lines[0].contains(".rs:");
        let ok = run.code == Some(101)
            && run.took < prompt
            && one_line
            && !run.stderr.contains("Validation Error")
            && !run.png_written;
        if !ok {
            failures.push(format!(
                "'{point}': exit {:?} after {:.1} s (the ordinary render took {:.1} s), png written {}, stderr: {}",
                run.code,
                run.took.as_secs_f64(),
                ordinary.took.as_secs_f64(),
                run.png_written,
                run.stderr
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} points failed:\n{}",
        failures.len(),
        PANIC_POINTS.len(),
        failures.join("\n")
    );
}

#[test]
fn rust_backtrace_adds_the_backtrace_after_the_line() {
    let run = render_with_panic_at("frame: between fence reset and submit", true);
    assert_eq!(run.code, Some(101), "{}", run.stderr);
    let first = run.stderr.lines().next().unwrap_or_default();
    assert!(first.starts_with("error: internal error") && first.contains("fence reset"), "{}", run.stderr);
    assert!(
        run.stderr.lines().count() > 3 && run.stderr.contains("lightwave::"),
        "a backtrace: {}",
        run.stderr
    );
    assert!(!run.stderr.contains("Validation Error"), "{}", run.stderr);
}

#[test]
fn without_the_variable_the_same_render_succeeds() {
    // The hook's control: every point above is on the path of an ordinary render.
    let run = render_with_panic_at("not a point", false);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    assert!(run.png_written);
}

#[test]
fn a_render_killed_while_it_renders_leaves_nothing_in_its_directory() {
    // A kill (Ctrl-C, SIGTERM, SIGKILL) runs no destructor, so the picture's temporary
    // file must not exist while the render runs: it is made only to write the picture.
    // The full gather of 162,005 VPLs with every one ray-cast takes minutes here; the
    // kill comes 3 s after the start, well before the picture could be written.
    let dir = std::env::temp_dir().join(format!("lightwave-killed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a fresh directory");
    let mut child = Command::new(env!("CARGO_BIN_EXE_lightwave"))
        .args(["render", "--mode", "reference", "--angle", "1", "--width", "320", "--height", "180"])
        .arg("--out")
        .arg(dir.join("killed.png"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("run lightwave");
    std::thread::sleep(Duration::from_secs(3));
    let running = child.try_wait().expect("poll the child").is_none();
    let _ = child.kill();
    let _ = child.wait();
    let left: Vec<_> =
        std::fs::read_dir(&dir).expect("list the directory").map(|e| e.unwrap().file_name()).collect();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(running, "the render was still running when it was killed");
    assert!(left.is_empty(), "a killed render left {left:?}");
}
