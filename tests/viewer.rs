//! `lightwave view` under Xvfb with lavapipe and the validation layer: its screenshot
//! matches `render` of the same view, scripted mode switches and resizes survive, a
//! scripted light move changes the picture where the geometry says, closing the window
//! tears everything down, and the errors (no display, a bad script) are clear.
//!
//! Each run starts its own X server (`xvfb-run -a`), so the tests need no DISPLAY; they
//! run one at a time, because two viewers on lavapipe's two cores would crawl.
mod common;

use common::{camera_sees, mean_rgb, project_to_pixel};
use glam::Vec3;
use lightwave::lightwave::settings::{Mode, RenderSettings};
use lightwave::scene::{builtin, raycast, Scene, SpotLight};
use std::path::PathBuf;
use std::process::Command;
use std::sync::Mutex;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Small enough for lavapipe to keep up under validation.
const SMALL: [&str; 6] = ["--width", "320", "--height", "180", "--sm-ratio", "1"];

struct Run {
    code: i32,
    stdout: String,
    stderr: String,
}

impl Run {
    /// The line of stdout that starts with `start`.
    fn line(&self, start: &str) -> &str {
        self.stdout
            .lines()
            .find(|l| l.starts_with(start))
            .unwrap_or_else(|| panic!("no `{start}` line in:\n{}\n{}", self.stdout, self.stderr))
    }

    /// Exit 0, and the validation layer and the ledger found nothing at teardown.
    fn assert_clean(&self) {
        assert_eq!(self.code, 0, "exit {}:\n{}\n{}", self.code, self.stdout, self.stderr);
        assert!(self.line("validation:").starts_with("validation: 0 errors"), "{}", self.stdout);
        assert_eq!(self.line("teardown:"), "teardown: 0 allocation(s) alive before the device was destroyed");
    }

    /// The overlay rectangle a `screenshot:` line reports, if any: (x, y, w, h).
    fn overlay_of(&self, shot: &str) -> Option<(u32, u32, u32, u32)> {
        let line = self.stdout.lines().find(|l| l.starts_with("screenshot:") && l.contains(shot))?;
        let rest = line.split("overlay ").nth(1)?.trim_end_matches(')');
        let (size, at) = rest.split_once(" at ")?;
        let (w, h) = size.split_once('x')?;
        let (x, y) = at.split_once(',')?;
        Some((x.parse().ok()?, y.parse().ok()?, w.parse().ok()?, h.parse().ok()?))
    }
}

fn lightwave() -> &'static str {
    env!("CARGO_BIN_EXE_lightwave")
}

/// Runs `lightwave view <args>` under its own Xvfb server.
fn view(args: &[&str]) -> Run {
    view_logging(args, "warn")
}

/// [`view`] with `RUST_LOG` set to `log`.
fn view_logging(args: &[&str], log: &str) -> Run {
    let _serial = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x1024x24", lightwave(), "view"])
        .args(args)
        .env("RUST_LOG", log)
        .output()
        .expect("xvfb-run (apt-get install xvfb xauth) runs");
    run_of(out)
}

fn run_of(out: std::process::Output) -> Run {
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("lightwave-viewer-{}-{name}", std::process::id()))
}

fn script(name: &str, text: &str) -> PathBuf {
    let path = temp(name);
    std::fs::write(&path, text).expect("write the script");
    path
}

fn load(path: &PathBuf) -> image::RgbImage {
    image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8()
}

fn s(path: &std::path::Path) -> String {
    path.display().to_string()
}

/// Mean absolute difference per channel (0..255) over the pixels `keep` accepts.
fn mean_abs_diff(a: &image::RgbImage, b: &image::RgbImage, keep: impl Fn(u32, u32) -> bool) -> (f64, u8) {
    assert_eq!(a.dimensions(), b.dimensions());
    let (mut sum, mut n, mut max) = (0u64, 0u64, 0u8);
    for (x, y, p) in a.enumerate_pixels() {
        if !keep(x, y) {
            continue;
        }
        for c in 0..3 {
            let d = p[c].abs_diff(b.get_pixel(x, y)[c]);
            sum += d as u64;
            n += 1;
            max = max.max(d);
        }
    }
    (sum as f64 / n.max(1) as f64, max)
}

/// The tolerance of "the same picture". The viewer blits the renderer's R8G8B8A8_SRGB
/// target onto a B8G8R8A8_SRGB swapchain image at the same size (nearest): an sRGB blit
/// decodes to linear and encodes again, and under the overlay's transparent pixels the
/// blend does the same. Both round-trip exactly on lavapipe, but the spec allows the
/// sRGB conversions a little error, so a small tolerance keeps the test about the
/// picture, not the driver's rounding.
const SAME_MEAN: f64 = 0.5;
const SAME_MAX: u8 = 3;

#[test]
fn the_viewers_screenshot_is_the_render_of_the_same_view_with_the_overlay_on_top() {
    let (shot, bare) = (temp("shot.png"), temp("bare.png"));
    let with_overlay =
        view(&[&SMALL[..], &["--frames", "4", "--validate", "--screenshot", &s(&shot)]].concat());
    with_overlay.assert_clean();
    let without = view(
        &[&SMALL[..], &["--frames", "2", "--validate", "--no-overlay", "--screenshot", &s(&bare)]].concat(),
    );
    without.assert_clean();
    // render exits non-zero on any validation error.
    let (shot_img, bare_img, render_img) = (load(&shot), load(&bare), render_at("render.png", (320, 180)));
    assert_eq!(shot_img.dimensions(), (320, 180), "the renderer renders at the window's size");

    let (mean, max) = mean_abs_diff(&bare_img, &render_img, |_, _| true);
    assert!(mean <= SAME_MEAN && max <= SAME_MAX, "no overlay: mean {mean}, max {max}");

    let (ox, oy, ow, oh) = with_overlay.overlay_of(&s(&shot)).expect("the overlay is reported");
    assert!(ow > 0 && oh > 0 && ox + ow <= 320 && oy + oh <= 180, "{:?}", (ox, oy, ow, oh));
    let outside = |x: u32, y: u32| !(x >= ox && x < ox + ow && y >= oy && y < oy + oh);
    assert!((0..320).any(|x| outside(x, 90)), "some of the picture is outside the overlay");
    let (mean, max) = mean_abs_diff(&shot_img, &render_img, outside);
    assert!(mean <= SAME_MEAN && max <= SAME_MAX, "outside the overlay: mean {mean}, max {max}");
    let (inside, _) = mean_abs_diff(&shot_img, &render_img, |x, y| !outside(x, y));
    assert!(inside > 5.0, "the overlay is visible (mean difference {inside} under it)");
}

/// Pixels of `image` within 2 of `color` in every channel.
fn pixels_of(image: &image::RgbImage, color: [u8; 3]) -> usize {
    image.pixels().filter(|p| p.0.iter().zip(color).all(|(a, b)| a.abs_diff(b) <= 2)).count()
}

#[test]
fn three_hundred_frames_with_the_egui_overlay_are_clean_and_its_memory_is_in_the_ledger() {
    // The light moves for the first 60 frames, so the renderer re-gathers and the
    // frame-time graph has columns to show.
    let moves: String = (0..60).map(|i| format!("at {i} light-move 0.002 0 0\n")).collect();
    let (path, shot) = (script("graph.txt", &moves), temp("graph.png"));
    let size = ["--width", "480", "--height", "270", "--sm-ratio", "1"];
    let run = view(
        &[&size[..], &["--frames", "300", "--validate", "--script", &s(&path), "--screenshot", &s(&shot)]]
            .concat(),
    );
    run.assert_clean();
    assert!(run.line("view:").starts_with("view: 300 frames"), "{}", run.stdout);
    // The painter's texture and buffers are the ledger's: the atlas is one 1024² RGBA8
    // image (at least its 4 MiB), and each frame in flight has its own mesh buffers.
    let memory = run.line("overlay memory (ledger):");
    let atlas: u64 = memory
        .split("overlay font atlas ")
        .nth(1)
        .and_then(|r| r.split(' ').next()?.parse().ok())
        .unwrap_or(0);
    assert!(atlas >= 1024 * 1024 * 4, "{memory}");
    for (name, at_least) in [("overlay vertices", 2), ("overlay indices", 2), ("overlay atlas staging", 1)] {
        assert!(memory.matches(&format!("{name} ")).count() >= at_least, "{name}: {memory}");
    }
    // The graph: the gather's colour (egui draws it opaque, so the bytes survive the
    // sRGB round trip) covers far more than its 9×9 swatch in the pass list.
    let image = load(&shot);
    let gather = pixels_of(&image, [90, 160, 240]);
    assert!(gather > 6 * 81, "{gather} pixels of the gather's colour");
}

#[test]
fn a_scripted_run_through_all_four_modes_with_resizes_has_no_validation_errors() {
    let names = ["direct", "no-shadows", "accurate", "integrated", "resized"];
    let shots: Vec<PathBuf> = names.iter().map(|m| temp(&format!("{m}.png"))).collect();
    // The panels are up (and rebuilt at each resize) except for the screenshots, which
    // compare the modes' pictures.
    let text = format!(
        "# light, the four modes, two resizes\n\
         at 0 help on\n\
         at 1 resize 256 144\n\
         at 2 light-move 0.2 0 0.1\n\
         at 3 mode direct\n\
         at 5 overlay off\nat 5 help off\nat 5 screenshot {}\nat 6 overlay on\n\
         at 6 mode indirect-no-shadows\n\
         at 8 overlay off\nat 8 screenshot {}\nat 9 overlay on\n\
         at 9 mode accurate\n\
         at 9 set n 4\n\
         at 11 overlay off\nat 11 screenshot {}\nat 12 overlay on\n\
         at 12 light-move -0.1 -0.2 0\n\
         at 13 mode integrated\n\
         at 15 overlay off\nat 15 screenshot {}\nat 16 overlay on\nat 16 help on\n\
         at 16 resize 288 160\n\
         at 19 screenshot {}\n",
        s(&shots[0]),
        s(&shots[1]),
        s(&shots[2]),
        s(&shots[3]),
        s(&shots[4])
    );
    let path = script("modes.txt", &text);
    let run = view(&[&SMALL[..], &["--frames", "20", "--validate", "--script", &s(&path)]].concat());
    run.assert_clean();
    assert!(run.line("view:").starts_with("view: 20 frames"), "{}", run.stdout);
    let images: Vec<image::RgbImage> = shots.iter().map(load).collect();
    for ((image, shot), name) in images.iter().zip(&shots).zip(names).take(4) {
        assert_eq!(image.dimensions(), (256, 144), "{name}: the first resize took");
        assert!(run.overlay_of(&s(shot)).is_none(), "{name}: taken without the overlay");
    }
    assert_eq!(images[4].dimensions(), (288, 160), "the second resize took");
    assert!(run.overlay_of(&s(&shots[4])).is_some(), "the overlay came back after the resize");
    // Each mode is its own picture: indirect light brightens the direct-only one, and
    // indirect shadows change the no-shadows one.
    let brightness =
        |i: &image::RgbImage| i.pixels().map(|p| p.0.iter().map(|&c| c as u64).sum::<u64>()).sum::<u64>();
    assert!(
        brightness(&images[1]) as f64 > 1.02 * brightness(&images[0]) as f64,
        "indirect light adds light"
    );
    for (shadowed, name) in images[2..4].iter().zip(&names[2..4]) {
        assert_ne!(shadowed, &images[1], "{name}: indirect shadows change the picture");
    }
}

/// Direct irradiance (up to constant factors) of a floor point from `light`.
fn direct_on_floor(scene: &Scene, light: &SpotLight, p: Vec3) -> f32 {
    let to_light = light.position - p;
    let d2 = to_light.length_squared();
    let l = to_light / d2.sqrt();
    if raycast::occluded(&scene.mesh, light.position, p, 2e-3) {
        return 0.0;
    }
    light.angular_falloff(-l) * l.y.max(0.0) / d2
}

/// Floor points whose direct light changes by more than 4× when the light moves, in the
/// same way at their neighbours 3 cm away (so none sits on a shadow's edge): (pixel,
/// brighter?).
fn floor_changes(
    scene: &Scene,
    before: &SpotLight,
    after: &SpotLight,
    settings: &RenderSettings,
) -> Vec<((u32, u32), bool)> {
    let change = |p: Vec3| {
        let (a, b) = (direct_on_floor(scene, before, p), direct_on_floor(scene, after, p));
        let floor = 0.05 * direct_on_floor(scene, before, Vec3::new(0.0, 0.0, 0.0));
        if b > 4.0 * a + floor {
            Some(true)
        } else if a > 4.0 * b + floor {
            Some(false)
        } else {
            None
        }
    };
    let mut out = Vec::new();
    for i in -18..=18 {
        for j in -18..=18 {
            let p = Vec3::new(i as f32 * 0.05, 1e-3, j as f32 * 0.05);
            let Some(brighter) = change(p) else { continue };
            let around = [Vec3::X, Vec3::NEG_X, Vec3::Z, Vec3::NEG_Z].map(|d| change(p + d * 0.03));
            if around.iter().all(|c| *c == Some(brighter)) && camera_sees(scene, p) {
                if let Some(pixel) = project_to_pixel(scene, settings, p) {
                    out.push((pixel, brighter));
                }
            }
        }
    }
    out
}

#[test]
fn a_scripted_light_move_changes_the_picture_where_the_geometry_says() {
    let (before, after) = (temp("light-before.png"), temp("light-after.png"));
    let delta = Vec3::new(0.6, 0.0, 0.3);
    let text = format!(
        "at 1 screenshot {}\nat 2 light-move {} {} {}\nat 4 screenshot {}\n",
        s(&before),
        delta.x,
        delta.y,
        delta.z,
        s(&after)
    );
    let path = script("light.txt", &text);
    let args = ["--mode", "direct", "--no-overlay", "--validate", "--frames", "5", "--script", &s(&path)];
    view(&[&SMALL[..], &args].concat()).assert_clean();

    let scene = builtin("cornell").unwrap();
    let settings = RenderSettings { width: 320, height: 180, mode: Mode::Direct, ..Default::default() };
    let moved = SpotLight { position: scene.light.position + delta, ..scene.light };
    let expected = floor_changes(&scene, &scene.light, &moved, &settings);
    let (darker, brighter): (Vec<_>, Vec<_>) = expected.iter().partition(|(_, b)| !b);
    assert!(
        darker.len() >= 10 && brighter.len() >= 10,
        "{} darker, {} brighter",
        darker.len(),
        brighter.len()
    );
    eprintln!("{} floor points newly shadowed, {} newly lit", darker.len(), brighter.len());
    let (a, b) = (
        image::DynamicImage::ImageRgb8(load(&before)).to_rgba8(),
        image::DynamicImage::ImageRgb8(load(&after)).to_rgba8(),
    );
    let luma = |v: Vec3| v.x + v.y + v.z;
    let agree = |set: &[&((u32, u32), bool)], sign: f32| {
        let ok = set
            .iter()
            .filter(|(px, _)| sign * (luma(mean_rgb(&b, *px)) - luma(mean_rgb(&a, *px))) > 30.0)
            .count();
        ok as f64 / set.len() as f64
    };
    eprintln!("agreement: darker {:.3}, brighter {:.3}", agree(&darker, -1.0), agree(&brighter, 1.0));
    assert!(agree(&darker, -1.0) >= 0.9, "newly shadowed floor got darker: {}", agree(&darker, -1.0));
    assert!(agree(&brighter, 1.0) >= 0.9, "newly lit floor got brighter: {}", agree(&brighter, 1.0));
}

/// `render` of cornell at `size` with the view's defaults (`SMALL` at 320×180), under
/// validation, for comparing screenshots.
fn render_at(name: &str, (w, h): (u32, u32)) -> image::RgbImage {
    let out = temp(name);
    let (w, h) = (w.to_string(), h.to_string());
    let render = Command::new(lightwave())
        .args(["render", "--validate", "--sm-ratio", "1", "--width", &w, "--height", &h, "--out", &s(&out)])
        .output()
        .expect("render runs");
    assert!(render.status.success(), "{}", String::from_utf8_lossy(&render.stderr));
    load(&out)
}

#[test]
fn a_screenshot_in_the_frame_that_closes_is_still_saved() {
    // Both orders: the screenshot is asked for before or after the close in the file.
    for (name, order) in [("shot-then-close", true), ("close-then-shot", false)] {
        let shot = temp(&format!("{name}.png"));
        let _ = std::fs::remove_file(&shot);
        let (a, b) = (format!("at 2 screenshot {}\n", s(&shot)), "at 2 close\n".to_string());
        let text = if order { a + &b } else { b + &a };
        let path = script(&format!("{name}.txt"), &text);
        let run = view(&[&SMALL[..], &["--no-overlay", "--validate", "--script", &s(&path)]].concat());
        run.assert_clean();
        // Frames 0 and 1, then frame 2, the screenshot's, and no more.
        assert!(run.line("view:").starts_with("view: 3 frames"), "{name}: {}", run.stdout);
        let (mean, max) =
            mean_abs_diff(&load(&shot), &render_at("closing-render.png", (320, 180)), |_, _| true);
        assert!(mean <= SAME_MEAN && max <= SAME_MAX, "{name}: the saved frame: mean {mean}, max {max}");
    }
}

#[test]
fn a_scripted_resize_is_the_size_of_the_frame_it_is_scheduled_before() {
    let (at2, at3) = (temp("resize-at-2.png"), temp("resize-at-3.png"));
    let text = format!("at 2 resize 256 144\nat 2 screenshot {}\nat 3 screenshot {}\n", s(&at2), s(&at3));
    let path = script("resize-now.txt", &text);
    let run =
        view(&[&SMALL[..], &["--no-overlay", "--validate", "--frames", "4", "--script", &s(&path)]].concat());
    run.assert_clean();
    // The command runs just before frame 2 is drawn: frame 2 is 256×144, and rendered
    // at that size (not the 320×180 picture stretched), as `render` draws it.
    let expected = render_at("resize-render.png", (256, 144));
    for (shot, frame) in [(&at2, 2), (&at3, 3)] {
        let image = load(shot);
        assert_eq!(image.dimensions(), (256, 144), "frame {frame}");
        let (mean, max) = mean_abs_diff(&image, &expected, |_, _| true);
        assert!(mean <= SAME_MEAN && max <= SAME_MAX, "frame {frame}: mean {mean}, max {max}");
    }
}

#[test]
fn an_unreachable_display_is_named_in_one_line_with_exit_2() {
    // A display number no X server listens on.
    let free = (90..200).find(|n| !std::path::Path::new(&format!("/tmp/.X11-unix/X{n}")).exists()).unwrap();
    let display = format!(":{free}");
    let line = refusal_with_display(Some(&display));
    assert!(line.contains(&format!("DISPLAY={display} ")), "{line}");
    assert!(line.contains("xvfb-run") && !line.contains(".rs:"), "{line}");
}

/// `view --frames 1` with `DISPLAY` set to `display` (or unset) and no Wayland display:
/// it must be refused with exit 2 in one line, which is returned.
fn refusal_with_display(display: Option<&str>) -> String {
    let mut command = Command::new(lightwave());
    command.args(["view", "--frames", "1"]).env_remove("WAYLAND_DISPLAY");
    match display {
        Some(d) => command.env("DISPLAY", d),
        None => command.env_remove("DISPLAY"),
    };
    let run = run_of(command.output().expect("run lightwave"));
    assert_eq!(run.code, 2, "{}", run.stderr);
    let lines: Vec<&str> = run.stderr.lines().collect();
    assert_eq!(lines.len(), 1, "one line: {}", run.stderr);
    lines[0].to_owned()
}

/// The VPLs cornell's renderer for `settings` makes in its first frame: the oracle of
/// the stats panel's VPL figure.
fn first_frame_vpls(settings: RenderSettings) -> usize {
    common::with_renderer(builtin("cornell").unwrap(), settings, |r| {
        r.render().expect("a frame");
        r.vpls().len()
    })
}

/// The stats panel's figures as the viewer logs them: (frame, VPLs, indirect shadows).
fn panel_figures(stderr: &str) -> Vec<(i64, usize, u32)> {
    let figures = |l: &str| {
        let rest = l.split("panel figures after frame ").nth(1)?;
        let (frame, rest) = rest.split_once(": ")?;
        let (vpls, rest) = rest.split_once(" VPLs, ")?;
        let shadows = rest.split(' ').next()?;
        Some((frame.parse().ok()?, vpls.parse().ok()?, shadows.parse().ok()?))
    };
    stderr.lines().filter_map(figures).collect()
}

#[test]
fn the_stats_panel_counts_the_vpls_of_the_frame_drawn_even_right_after_a_mode_change() {
    let settings = RenderSettings { width: 320, height: 180, sm_ratio: 1.0, ..Default::default() };
    // The surface wave's VPLs do not depend on the mode: one count before and after.
    let vpls = first_frame_vpls(RenderSettings { mode: Mode::Accurate, ..settings.clone() });
    assert!(vpls > 100, "{vpls} VPLs");
    let path = script("panel-mode.txt", "at 3 mode accurate\n");
    let log = "warn,lightwave::app::view::viewer=debug";
    let run =
        view_logging(&[&SMALL[..], &["--frames", "7", "--validate", "--script", &s(&path)]].concat(), log);
    run.assert_clean();
    let figures = panel_figures(&run.stderr);
    // The figures are retaken for the frame the new renderer drew first.
    assert!(figures.iter().any(|f| f.0 == 3), "{figures:?}\n{}", run.stderr);
    // Indirect-no-shadows has no indirect shadow; accurate has --indirect-shadow-maps (20).
    for &(frame, shown, shadows) in &figures {
        let expected = if frame < 3 { 0 } else { settings.indirect_shadow_maps };
        assert_eq!((shown, shadows), (vpls, expected), "after frame {frame}: {figures:?}");
    }
}

#[test]
fn closing_the_window_destroys_everything() {
    // `close` goes through what the window's close button does (CloseRequested).
    let path = script("close.txt", "at 3 close\n");
    let run = view(&[&SMALL[..], &["--validate", "--script", &s(&path)]].concat());
    run.assert_clean();
    assert!(run.line("view:").starts_with("view: 3 frames"), "{}", run.stdout);
}

#[test]
fn without_a_display_view_says_what_to_do_instead() {
    let line = refusal_with_display(None);
    assert!(line.contains("render") && line.contains("xvfb-run"), "{line}");
}

#[test]
fn a_bad_script_is_refused_with_its_line_before_anything_opens() {
    let path = script("bad.txt", "at 1 mode direct\n# fine so far\nat 2 lihgt-move 0 0 0\n");
    let out = Command::new(lightwave()).args(["view", "--script", &s(&path)]).env_remove("DISPLAY").output();
    let run = run_of(out.expect("run lightwave"));
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains(&format!("{}:3: unknown command `lihgt-move`", s(&path))), "{}", run.stderr);
    let path = script("bad-object.txt", "at 1 object-move teapot 0 1 0\n");
    let out = Command::new(lightwave()).args(["view", "--script", &s(&path)]).env_remove("DISPLAY").output();
    let run = run_of(out.expect("run lightwave"));
    assert_eq!(run.code, 2);
    assert!(
        run.stderr.contains(":1: no object named 'teapot'") && run.stderr.contains("tall-box"),
        "{}",
        run.stderr
    );
    // A light the script would send past the renderer's limits is refused at its line.
    let path = script("far-light.txt", "at 1 light-move 0 0.1 0\nat 2 light-pos 1e30 0 0\n");
    let out = Command::new(lightwave()).args(["view", "--script", &s(&path)]).env_remove("DISPLAY").output();
    let run = run_of(out.expect("run lightwave"));
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert_eq!(run.stderr.lines().count(), 1, "{}", run.stderr);
    assert!(run.stderr.contains(":2: scene 'cornell': the light is not usable"), "{}", run.stderr);
}

/// `vkAllocateMemory` calls of `Renderer::new` for `settings` on cornell: the oracle of
/// how many allocations a viewer rebuild to those settings makes before its overlay.
fn renderer_allocations(settings: RenderSettings) -> u64 {
    let gpu = lightwave::gpu::Gpu::new(&lightwave::gpu::GpuOptions::default()).expect("a Vulkan device");
    let before = gpu.allocation_attempts();
    let renderer = lightwave::lightwave::renderer::Renderer::new(&gpu, builtin("cornell").unwrap(), settings)
        .expect("a renderer");
    let n = gpu.allocation_attempts() - before;
    drop(renderer);
    n
}

#[test]
fn a_live_change_that_runs_out_of_memory_keeps_the_current_settings() {
    // Every allocation of the rebuild to accurate fails in turn (the k-th from the
    // command on). Each failed rebuild must put back the integrated renderer it
    // replaced; the frames go on, and the overlay, which stays alive through rebuilds,
    // with them. Then a resize whose first allocation fails: the overlay keeps the
    // painter it has (a resize needs no new one), so that allocation is the renderer's,
    // and the resize is refused like the mode changes, with the panels still up.
    let accurate =
        RenderSettings { width: 320, height: 180, sm_ratio: 1.0, mode: Mode::Accurate, ..Default::default() };
    let n = renderer_allocations(accurate);
    assert!(n >= 5, "{n} allocations: too few to test");
    let mut text = String::from("at 0 mode integrated\n");
    for k in 1..=n {
        // In one frame: the failing rebuild, then back to integrated if it did succeed.
        text += &format!("at {k} fail-allocation {k}\nat {k} mode accurate\nat {k} mode integrated\n");
    }
    text += &format!("at {} fail-allocation 1\nat {} resize 336 192\n", n + 1, n + 1);
    let shot = temp("oom-resized.png");
    text += &format!("at {} screenshot {}\n", n + 3, s(&shot));
    let frames = n + 6;
    let path = script("oom.txt", &text);
    let frames_arg = frames.to_string();
    let run = view(&[&SMALL[..], &["--frames", &frames_arg, "--validate", "--script", &s(&path)]].concat());
    run.assert_clean();
    assert!(run.line("view:").starts_with(&format!("view: {frames} frames")), "{}", run.stdout);
    let kept = run.stderr.lines().filter(|l| l.contains("keeping the current settings")).count() as u64;
    assert_eq!(kept, n + 1, "one refusal per allocation of the renderer, and the resize's:\n{}", run.stderr);
    assert!(
        run.stderr
            .lines()
            .filter(|l| l.contains("keeping the current settings"))
            .all(|l| l.contains("out of memory")),
        "each names the cause:\n{}",
        run.stderr
    );
    assert!(!run.stderr.contains("no overlay"), "the resize kept the overlay:\n{}", run.stderr);
    // The swapchain took the window's new size; the overlay is drawn on it.
    assert_eq!(load(&shot).dimensions(), (336, 192), "the window was resized");
    assert!(run.overlay_of(&s(&shot)).is_some(), "the overlay is still drawn:\n{}", run.stdout);
}

/// The ledger's total once cornell's renderer for `settings` exists on a fresh device:
/// what the viewer holds before its overlay.
fn renderer_bytes(settings: RenderSettings) -> u64 {
    let gpu = lightwave::gpu::Gpu::new(&lightwave::gpu::GpuOptions::default()).expect("a Vulkan device");
    let renderer = lightwave::lightwave::renderer::Renderer::new(&gpu, builtin("cornell").unwrap(), settings)
        .expect("a renderer");
    let bytes = gpu.ledger().total_bytes;
    drop(renderer);
    bytes
}

#[test]
fn a_budget_with_no_room_for_the_overlay_leaves_it_out_not_the_picture() {
    // 1 MiB over what the renderer holds: the overlay's 4 MiB atlas cannot fit.
    let settings = RenderSettings { width: 320, height: 180, sm_ratio: 1.0, ..Default::default() };
    let budget = (renderer_bytes(settings) + (1 << 20)).to_string();
    let shot = temp("no-room.png");
    let args = ["--frames", "3", "--validate", "--budget", &budget, "--screenshot", &s(&shot)];
    let run = view(&[&SMALL[..], &args].concat());
    run.assert_clean();
    assert!(run.stderr.contains("no overlay") && run.stderr.contains("overlay font atlas"), "{}", run.stderr);
    assert!(run.stdout.contains("no overlay)"), "the screenshot has no overlay:\n{}", run.stdout);
    let rendered = render_at("no-room-render.png", (320, 180));
    let (mean, max) = mean_abs_diff(&load(&shot), &rendered, |_, _| true);
    assert!(mean <= SAME_MEAN && max <= SAME_MAX, "the picture is render's: mean {mean}, max {max}");
}
