//! `lightwave view`: the native interactive viewer (winit window, ash-window surface).
//!
//! - `viewer`: the frame loop and the GPU objects (swapchain, frames in flight);
//! - `present`: the per-frame blit, overlay and presentation commands;
//! - `app`: the winit event loop's handler;
//! - `input`, [`controls`]: what keys, the mouse and script commands do;
//! - [`panel`], `graph`: the overlay's content, laid out by egui, and its frame-time graph;
//! - [`painter`]: egui's meshes and font atlas on the GPU, through the memory ledger;
//! - `measures`: the figures the stats panel shows;
//! - [`script`]: `--script` files of timed inputs.
//!
//! Everything the user can get wrong (flags, scene, script, paths, no display) is
//! checked before any window or Vulkan object exists.
mod actions;
mod app;
pub mod controls;
mod graph;
mod input;
mod measures;
pub mod painter;
pub mod panel;
mod present;
pub mod script;
mod viewer;

use super::flags::{FrameArgs, GpuArgs};
use super::session::{load_scene_args, parse_budget, SceneArgs};
use super::AppError;
use crate::gpu::vk;
use crate::lightwave::settings::{Mode, RenderSettings};
use crate::scene::Scene;
use script::{Command, Script};
use std::path::{Path, PathBuf};

/// How frames are presented (`--present`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PresentMode {
    /// Wait for vertical blank; never tears (the default).
    Fifo,
    /// Replace the queued frame; no tearing, no waiting.
    Mailbox,
    /// Present at once; may tear.
    Immediate,
}

#[derive(clap::Args, Debug, Clone)]
pub struct ViewArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[arg(long, value_enum, default_value_t = Mode::IndirectNoShadows)]
    pub mode: Mode,
    /// The starting configuration (the window's size, every mode's parameters, since the
    /// mode changes live) and --budget, checked at start and on every live change.
    #[command(flatten)]
    pub frame: FrameArgs,
    #[command(flatten)]
    pub gpu: GpuArgs,
    /// Present mode [default: fifo, i.e. vsync].
    #[arg(long, value_enum, conflicts_with = "no_vsync")]
    pub present: Option<PresentMode>,
    /// Do not wait for vsync (immediate, else mailbox): for measuring.
    #[arg(long)]
    pub no_vsync: bool,
    /// Draw this many frames, then exit.
    #[arg(long)]
    pub frames: Option<u64>,
    /// With --frames: save the last frame (the swapchain image, overlay included) as
    /// this PNG. Without: where F12 saves.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// Replay timed inputs from this file (`at <frame> <command> …`; docs/viewer.md lists the commands).
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// No overlay at all (no stats, no widgets, no help).
    #[arg(long)]
    pub no_overlay: bool,
    /// Show the help panel from the start (F1 toggles it).
    #[arg(long)]
    pub show_help: bool,
}

/// What the viewer starts with, checked.
#[derive(Clone)]
pub struct ViewConfig {
    pub settings: RenderSettings,
    pub scene: Scene,
    pub budget: Option<u64>,
    /// Wanted present modes, best first (FIFO when none is offered).
    pub present_modes: Vec<vk::PresentModeKHR>,
    pub overlay: bool,
    pub show_help: bool,
    pub frames: Option<u64>,
    pub screenshot: Option<PathBuf>,
    pub validate: bool,
    pub device: Option<String>,
}

impl ViewArgs {
    pub fn settings(&self) -> RenderSettings {
        self.frame.settings(self.mode)
    }

    fn present_modes(&self) -> Vec<vk::PresentModeKHR> {
        use vk::PresentModeKHR as P;
        match (self.no_vsync, self.present) {
            (true, _) => vec![P::IMMEDIATE, P::MAILBOX],
            (false, Some(PresentMode::Mailbox)) => vec![P::MAILBOX],
            (false, Some(PresentMode::Immediate)) => vec![P::IMMEDIATE],
            (false, Some(PresentMode::Fifo) | None) => vec![P::FIFO],
        }
    }
}

pub fn run(args: &ViewArgs) -> Result<(), AppError> {
    let (config, script) = check_inputs(args)?;
    check_display()?;
    let event_loop = winit::event_loop::EventLoop::new().map_err(unreachable_display)?;
    let validate = config.validate;
    let mut app = app::App::new(config, script);
    let ran = event_loop.run_app(&mut app).map_err(|e| AppError::Runtime(format!("event loop: {e}")));
    let outcome = app.outcome.take();
    if let Some(outcome) = &outcome {
        report(outcome, validate);
    }
    ran?;
    if let Some(e) = app.error.take() {
        return Err(e);
    }
    match outcome {
        Some(o) if o.leaked_allocations > 0 => {
            Err(AppError::Runtime(format!("{} allocation(s) outlived the viewer", o.leaked_allocations)))
        }
        Some(o) if o.validation_errors > 0 => Err(AppError::Runtime(format!(
            "{} validation error(s); rerun with RUST_LOG=warn to see them",
            o.validation_errors
        ))),
        _ => Ok(()),
    }
}

fn report(o: &viewer::Outcome, validate: bool) {
    let fps = if o.seconds > 0.0 { o.frames as f64 / o.seconds } else { 0.0 };
    println!("view: {} frames in {:.2} s ({fps:.1} fps) on {}", o.frames, o.seconds, o.device);
    for shot in &o.shots {
        println!("screenshot: {shot}");
    }
    if !o.overlay_memory.is_empty() {
        let parts: Vec<String> =
            o.overlay_memory.iter().map(|(name, bytes)| format!("{name} {bytes} B")).collect();
        println!("overlay memory (ledger): {}", parts.join(", "));
    }
    println!("teardown: {} allocation(s) alive before the device was destroyed", o.leaked_allocations);
    if validate {
        println!("validation: {} errors, {} warnings", o.validation_errors, o.validation_warnings);
    }
}

/// Everything about the input that can be checked without a window or a device.
fn check_inputs(args: &ViewArgs) -> Result<(ViewConfig, Script), AppError> {
    let settings = args.settings();
    settings.validate()?;
    let budget = parse_budget(&args.frame.budget)?;
    let scene = load_scene_args(&args.scene)?.scene;
    if args.frames == Some(0) {
        return Err(AppError::Input("--frames 0 draws nothing: use 1 or more".into()));
    }
    if args.screenshot.is_some() && args.frames.is_none() {
        log::info!("--screenshot without --frames: F12 saves there");
    }
    if let Some(path) = &args.screenshot {
        check_png_path("--screenshot", path)?;
    }
    let script = match &args.script {
        Some(path) => {
            let script = Script::load(path).map_err(AppError::Input)?;
            check_script(&script, &scene, &settings)
                .map_err(|e| AppError::Input(format!("{}:{e}", path.display())))?;
            if let (Some(last), Some(frames)) = (script.last_frame(), args.frames) {
                if last >= frames {
                    log::warn!(
                        "--script has commands at frame {last}, after the last frame ({})",
                        frames - 1
                    );
                }
            }
            script
        }
        None => Script::default(),
    };
    let config = ViewConfig {
        settings,
        scene,
        budget,
        present_modes: args.present_modes(),
        overlay: !args.no_overlay,
        show_help: args.show_help,
        frames: args.frames,
        screenshot: args.screenshot.clone(),
        validate: args.gpu.validate,
        device: args.gpu.device.clone(),
    };
    Ok((config, script))
}

/// What a script refers to must exist: objects, valid parameter values, writable paths.
/// Errors are `line: what`.
fn check_script(script: &Script, scene: &Scene, settings: &RenderSettings) -> Result<(), String> {
    let mut params = panel::Params::of(settings);
    let bounds = scene.bounds();
    let (mut light, mut camera) = (scene.light, scene.camera);
    for timed in script.commands() {
        let at = |e: String| format!("{}: {e}", timed.line);
        // Where the light and the camera will be: a move that takes them out of what the
        // renderer accepts is refused here, with its line, not in the middle of the run.
        match &timed.command {
            Command::LightMove(d) => light.position += *d,
            Command::LightPos(p) => light.position = *p,
            Command::LightDir(d) => light.direction = *d,
            Command::CameraMove(d) => {
                (camera.position, camera.target) = (camera.position + *d, camera.target + *d)
            }
            _ => {}
        }
        scene.check_pose(&bounds, &light, &camera).map_err(|e| at(e.to_string()))?;
        match &timed.command {
            Command::ObjectMove(name, _) if scene.object(name).is_none() => {
                let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
                return Err(at(format!("no object named '{name}' (the scene has: {})", names.join(", "))));
            }
            Command::Set(param, value) => {
                params = params.with(*param, *value);
                params.apply(settings).validate().map_err(|e| at(format!("set: {e}")))?;
            }
            Command::Screenshot(path) => {
                check_png_path("screenshot", path).map_err(|e| at(e.message().to_owned()))?
            }
            _ => {}
        }
    }
    Ok(())
}

fn check_png_path(what: &str, path: &Path) -> Result<(), AppError> {
    if path.extension().and_then(|e| e.to_str()).map(|e| e.eq_ignore_ascii_case("png")) != Some(true) {
        return Err(AppError::Input(format!("{what} {} must end in .png", path.display())));
    }
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(AppError::Input(format!(
            "{what} {}: folder {} does not exist",
            path.display(),
            dir.display()
        )));
    }
    Ok(())
}

/// DISPLAY is set but no X server answers there (none runs, or it refuses us): as with
/// no display at all, the user's to fix (exit 2), with the display named and without
/// the source location winit puts in its OS errors ("os error at <file>:<line>: …").
fn unreachable_display(e: winit::error::EventLoopError) -> AppError {
    let text = e.to_string();
    let winit::error::EventLoopError::Os(_) = e else {
        return AppError::Runtime(format!("cannot start the event loop: {text}"));
    };
    let what = text.strip_prefix("os error at ").and_then(|r| r.split_once(": ")).map_or(&*text, |w| w.1);
    let display = std::env::var("DISPLAY").unwrap_or_default();
    AppError::Input(format!(
        "cannot connect to the X display DISPLAY={display} ({what}): check that an X server runs there, \
         use `lightwave render` for pictures without a window, or run `xvfb-run -a lightwave view …`"
    ))
}

/// A window needs a display; without one, say what to do instead.
fn check_display() -> Result<(), AppError> {
    let set = |name: &str| std::env::var_os(name).is_some_and(|v| !v.is_empty());
    if set("DISPLAY") {
        return Ok(());
    }
    if set("WAYLAND_DISPLAY") {
        return Err(AppError::Input(
            "`lightwave view` talks X11 only and DISPLAY is not set: run it under XWayland (set DISPLAY), \
             use `lightwave render` for pictures without a window, or `xvfb-run -a lightwave view …`"
                .into(),
        ));
    }
    Err(AppError::Input(
        "no display: `lightwave view` opens a window, but neither DISPLAY nor WAYLAND_DISPLAY is set; \
         use `lightwave render` for pictures without a window, or run `xvfb-run -a lightwave view …`"
            .into(),
    ))
}
