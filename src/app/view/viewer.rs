//! The viewer's frame loop and the GPU objects it owns.
//!
//! Per frame: wait for the frame slot's fence (its command buffer and "image available"
//! semaphore are then free), acquire a swapchain image, let the renderer submit its
//! frame (its own command buffer and fence), then submit the viewer's command buffer:
//! blit the renderer's colour target onto the image, draw the overlay, present. One
//! queue, so the blit follows the renderer's frame in submission order; the barriers
//! make its writes visible. Everything a frame in flight may use is destroyed only
//! after the device is idle (resize, settings change, exit).
use super::controls::FlyCamera;
use super::input::InputState;
use super::measures::{present_mode_name, Measures};
use super::painter::{self, FontAtlas, OverlayPainter, ATLAS_SIDE};
use super::panel::{self, Panel, Params, Stats};
use super::present::{self, Shot, Target};
use super::script::Script;
use super::ViewConfig;
use crate::app::AppError;
use crate::gpu::swapchain::{self, Acquired, Semaphore, Surface, Swapchain};
use crate::gpu::{vk, Frame, Gpu, GpuError, GpuOptions};
use crate::lightwave::renderer::{Renderer, FRAMES_IN_FLIGHT};
use crate::lightwave::settings::RenderSettings;
use crate::scene::Scene;
use egui::epaint::ClippedPrimitive;
use raw_window_handle::HasDisplayHandle;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use winit::window::Window;

/// How often the panel's figures are refreshed (the panels themselves, the graph and
/// the widgets, are laid out every frame).
const STATS_PERIOD: Duration = Duration::from_millis(250);
/// How long the window's size must stay put before the renderer follows it.
const RESIZE_SETTLE: Duration = Duration::from_millis(200);

/// One frame in flight of the viewer: its command buffer and fence, and the semaphore
/// its acquire signals.
struct PresentSlot {
    frame: Frame,
    image_available: Semaphore,
}

/// The overlay's CPU side: egui, its input from the window, the panels, the CPU copy
/// of the font atlas, and the last pass's meshes.
pub(super) struct OverlayState {
    pub panel: Panel,
    ctx: egui::Context,
    /// The window's pointer, size and scale factor as egui-winit turns them into input.
    winit: egui_winit::State,
    atlas: FontAtlas,
    primitives: Vec<ClippedPrimitive>,
    /// Pixels per egui point: the window's scale factor.
    pub pixels_per_point: f32,
    stats: Stats,
    stats_taken: Option<Instant>,
}

impl OverlayState {
    fn new(window: &Window, panel: Panel) -> OverlayState {
        let ctx = egui::Context::default();
        panel::style(&ctx);
        let scale = window.scale_factor() as f32;
        let viewport = egui::ViewportId::ROOT;
        let winit =
            egui_winit::State::new(ctx.clone(), viewport, window, Some(scale), None, Some(ATLAS_SIDE));
        OverlayState {
            panel,
            ctx,
            winit,
            atlas: FontAtlas::default(),
            primitives: Vec::new(),
            pixels_per_point: scale,
            stats: Stats::default(),
            stats_taken: None,
        }
    }
}

/// The window, the GPU objects and the viewer's state. Drop it through [`shutdown`]
/// (`Viewer::shutdown`), which waits for the device before anything is destroyed.
pub struct Viewer {
    slots: Vec<PresentSlot>,
    pub(super) overlay: Option<OverlayPainter>,
    renderer: Option<Renderer>,
    pub(super) swapchain: Option<Swapchain>,
    surface: Surface,
    pub(super) gpu: Gpu,
    pub(super) window: Arc<Window>,
    pub(super) config: ViewConfig,
    pub(super) script: Script,
    pub(super) settings: RenderSettings,
    pub(super) fly: FlyCamera,
    pub(super) selected: Option<usize>,
    pub(super) input: InputState,
    pub(super) ui: OverlayState,
    measures: Measures,
    next_slot: usize,
    /// Frames presented so far; script times count these.
    pub(super) frames: u64,
    pub(super) quit: bool,
    pub(super) resize_pending: bool,
    /// When the window system last reported a new size.
    pub(super) last_resize: Option<Instant>,
    /// A script asked for a size: the renderer follows without waiting.
    pub(super) immediate_resize: bool,
    /// A window size the budget refused to render at (not retried every frame).
    refused_size: Option<(u32, u32)>,
    pub(super) shot_request: Option<PathBuf>,
    /// The requested screenshot is F12's: if it cannot be taken or saved, the session
    /// goes on and says why, where a script's or `--screenshot`'s failure ends it.
    pub(super) shot_from_key: bool,
    /// Ticks since the script or the user closed the viewer with a screenshot pending.
    ticks_since_quit: u32,
    pub(super) shots: Vec<String>,
    last_tick: Option<Instant>,
}

/// What a finished session reports.
pub struct Outcome {
    pub frames: u64,
    pub seconds: f64,
    /// Allocations the ledger still held once everything but the device was gone.
    pub leaked_allocations: usize,
    pub shots: Vec<String>,
    /// What the overlay held in the ledger at the end: each allocation or
    /// sub-allocation's name and bytes.
    pub overlay_memory: Vec<(String, u64)>,
    pub device: String,
    /// Counted after the device and instance were destroyed, so leaks count too.
    pub validation_errors: u32,
    pub validation_warnings: u32,
}

impl Viewer {
    /// Opens the device with the window's surface extensions, then the surface, the
    /// swapchain, the renderer (at the swapchain's size) and the overlay.
    pub fn new(config: ViewConfig, script: Script, window: Arc<Window>) -> Result<Viewer, AppError> {
        let display =
            window.display_handle().map_err(|e| AppError::Runtime(format!("display handle: {e}")))?;
        let options = GpuOptions {
            validate: config.validate,
            device_name: config.device.clone(),
            budget: config.budget,
            extra_instance_extensions: swapchain::required_instance_extensions(display.as_raw())?,
        };
        let gpu = Gpu::new(&options)?;
        let surface = Surface::new(&gpu, window.clone())?;
        let slots = (0..FRAMES_IN_FLIGHT)
            .map(|_| Ok(PresentSlot { frame: Frame::new(&gpu)?, image_available: Semaphore::new(&gpu)? }))
            .collect::<Result<Vec<_>, AppError>>()?;
        let scene = &config.scene;
        let fly = FlyCamera::from_camera(&scene.camera, scene.bounds().diagonal());
        let ui = OverlayState::new(&window, Panel::new(config.overlay, config.overlay && config.show_help));
        let mut viewer = Viewer {
            slots,
            overlay: None,
            renderer: None,
            swapchain: None,
            surface,
            gpu,
            window,
            settings: config.settings.clone(),
            ui,
            config,
            script,
            fly,
            selected: None,
            input: InputState::default(),
            measures: Measures::default(),
            next_slot: 0,
            frames: 0,
            quit: false,
            resize_pending: false,
            last_resize: None,
            immediate_resize: false,
            refused_size: None,
            shot_request: None,
            shot_from_key: false,
            ticks_since_quit: 0,
            shots: Vec::new(),
            last_tick: None,
        };
        viewer.recreate_swapchain()?;
        if viewer.renderer.is_none() {
            // Minimised from the start: render at the asked size until the window shows.
            viewer.rebuild_renderer(viewer.settings.clone())?;
        }
        Ok(viewer)
    }

    pub fn renderer(&mut self) -> &mut Renderer {
        self.renderer.as_mut().expect("a renderer exists between frames")
    }

    pub fn scene_mut(&mut self) -> &mut Scene {
        &mut self.renderer().scene
    }

    pub fn scene(&self) -> &Scene {
        &self.renderer.as_ref().expect("a renderer exists between frames").scene
    }

    /// The window's size in pixels, as the swapchain has it (the mouse's coordinates).
    pub fn window_size(&self) -> (u32, u32) {
        match &self.swapchain {
            Some(c) => (c.extent.width, c.extent.height),
            None => (self.settings.width, self.settings.height),
        }
    }

    /// The renderer for `settings`, if the settings, the device limits and the budget
    /// allow it; else the one-line reason.
    fn make_renderer(&self, scene: Scene, settings: &RenderSettings) -> Result<Renderer, String> {
        crate::app::session::checked_renderer(&self.gpu, scene, settings).map_err(|e| e.message().to_owned())
    }

    /// Replaces the renderer by one for `wanted`; if that is refused (budget, limits,
    /// memory), puts back one with the current settings and shows why in the panel.
    /// Rebuilds always render at the swapchain's size (when there is one). The overlay
    /// stays alive: the budget's estimate starts from what the ledger holds, so it
    /// counts the overlay's memory and places the renderer's small buffers in the
    /// overlay's arena block where they fit, as the ledger then does.
    pub(super) fn rebuild_renderer(&mut self, wanted: RenderSettings) -> Result<(), AppError> {
        self.gpu.wait_idle()?;
        self.replace_renderer(wanted)
    }

    fn replace_renderer(&mut self, wanted: RenderSettings) -> Result<(), AppError> {
        let wanted = match &self.swapchain {
            Some(c) => RenderSettings { width: c.extent.width, height: c.extent.height, ..wanted },
            None => wanted,
        };
        let resized = (wanted.width, wanted.height) != (self.settings.width, self.settings.height);
        self.immediate_resize = false;
        let (scene, first) = match self.renderer.take() {
            Some(old) => (old.scene.clone(), false),
            None => (self.config.scene.clone(), true),
        };
        // The old renderer is gone before the new one is checked and allocated, so the
        // budget sees the memory it freed.
        match self.make_renderer(scene.clone(), &wanted) {
            Ok(renderer) => {
                self.renderer = Some(renderer);
                self.settings = wanted;
                self.ui.panel.message = None;
                self.refused_size = None;
                self.measures.passes.clear(); // the new settings may run other passes
            }
            // The first renderer has nothing to fall back to: a refusal is the user's to fix.
            Err(why) if first => return Err(AppError::Input(why)),
            Err(why) => {
                log::warn!("keeping the current settings: {why}");
                let current = self.settings.clone();
                let renderer = self.make_renderer(scene, &current).map_err(AppError::Runtime)?;
                self.renderer = Some(renderer);
                self.ui.panel.message = Some(why);
                if resized {
                    self.refused_size = Some((wanted.width, wanted.height));
                }
            }
        }
        // The panel's figures are the old renderer's: retaken after the new one's frame.
        self.ui.stats_taken = None;
        Ok(())
    }

    /// Applies new panel parameters (a radio, a released slider, a key, a script).
    pub(super) fn apply_params(&mut self, params: Params) -> Result<(), AppError> {
        if params == Params::of(&self.settings) {
            return Ok(());
        }
        self.rebuild_renderer(params.apply(&self.settings))
    }

    /// Recreates the swapchain for the window as it is now, and the overlay if the
    /// format changed (the renderer follows the size in `tick`, once it settles). With
    /// no area (minimised) there is no swapchain until the window shows again.
    pub(super) fn recreate_swapchain(&mut self) -> Result<(), AppError> {
        self.resize_pending = false;
        self.gpu.wait_idle()?;
        let size = self.window.inner_size();
        let wanted = vk::Extent2D { width: size.width, height: size.height };
        let old = self.swapchain.take();
        self.swapchain =
            Swapchain::new(&self.gpu, &self.surface, wanted, &self.config.present_modes, old.as_ref())?;
        if old.is_none() && self.frames == 0 {
            self.say_if_present_mode_fell_back();
        }
        drop(old);
        if self.renderer.is_none() {
            self.rebuild_renderer(self.settings.clone())?;
        }
        self.restore_overlay()
    }

    /// `--present` or `--no-vsync` asked for a mode the surface does not offer: the
    /// swapchain presents with FIFO (vsync), which every surface has; said once, at the
    /// first swapchain, as the panel's header alone would not make it plain.
    fn say_if_present_mode_fell_back(&self) {
        let (Some(chain), Some(&asked)) = (&self.swapchain, self.config.present_modes.first()) else {
            return;
        };
        if !self.config.present_modes.contains(&chain.present_mode) {
            log::warn!(
                "this surface does not offer {}: presenting with {}",
                present_mode_name(asked),
                present_mode_name(chain.present_mode)
            );
        }
    }

    /// The overlay for the current swapchain; one the budget refuses, or that the device
    /// has no memory left for, is left out (the picture matters more than the panels).
    /// The painter depends on the images' format alone, so a resize keeps it: its atlas
    /// is allocated once, and a resize on a full device cannot lose the panels.
    fn restore_overlay(&mut self) -> Result<(), AppError> {
        let Some(chain) = &self.swapchain else { return Ok(()) };
        if self.overlay.as_ref().is_some_and(|o| o.format() == chain.format) {
            return Ok(());
        }
        match self.rebuild_overlay(chain.format) {
            Ok(()) => Ok(()),
            Err(e) => self.leave_overlay_out(e),
        }
    }

    /// After an overlay allocation failed: a device too full for it loses the overlay,
    /// not the picture (once the frame in flight that may still draw it is done); any
    /// other failure ends the viewer.
    fn leave_overlay_out(&mut self, e: GpuError) -> Result<(), AppError> {
        let why = overlay_left_out(e)?;
        log::warn!("no overlay: {why}");
        self.gpu.wait_idle()?;
        self.overlay = None;
        Ok(())
    }

    /// Whether the renderer should now follow the window's size: the size differs, it
    /// was not refused before, and the window system stopped resizing a moment ago
    /// (dragging a window's edge sends many sizes; the blit scales in between). A
    /// script's resize is followed at once, so scripted frames are deterministic.
    fn renderer_size_due(&self) -> bool {
        let Some(chain) = &self.swapchain else { return false };
        let size = (chain.extent.width, chain.extent.height);
        if size == (self.settings.width, self.settings.height) || self.refused_size == Some(size) {
            return false;
        }
        self.immediate_resize || self.last_resize.is_none_or(|t| t.elapsed() >= RESIZE_SETTLE)
    }

    fn rebuild_overlay(&mut self, format: vk::Format) -> Result<(), GpuError> {
        if !self.config.overlay {
            return Ok(());
        }
        self.overlay = None;
        self.overlay = Some(OverlayPainter::new(&self.gpu, format, FRAMES_IN_FLIGHT)?);
        Ok(())
    }

    /// One turn of the loop: scripted inputs, the panel, held keys, then a frame.
    /// Whether a screenshot is asked for and not drawn yet.
    pub fn shot_pending(&self) -> bool {
        self.shot_request.is_some()
    }

    pub fn tick(&mut self) -> Result<(), AppError> {
        let started = Instant::now();
        let seconds = self.last_tick.map_or(0.0, |t| started.duration_since(t).as_secs_f32().min(0.1));
        self.last_tick = Some(started);
        self.run_script()?;
        self.update_panel()?;
        self.apply_held_keys(seconds);
        // A screenshot asked for in the frame that closes (a script's `screenshot` and
        // `close` at the same frame) is still drawn and saved: quitting waits for it,
        // through an out-of-date swapchain or a minimised window, for so many ticks.
        if self.quit && self.shot_request.is_none() {
            return Ok(());
        }
        if self.quit {
            self.ticks_since_quit += 1;
            if self.ticks_since_quit > SHOT_AT_CLOSE_TICKS {
                let path = self.shot_request.take().unwrap_or_default();
                return Err(AppError::Runtime(format!(
                    "screenshot {} not saved: the window could not draw a frame before it closed",
                    path.display()
                )));
            }
        }
        if self.resize_pending || self.swapchain.is_none() {
            self.recreate_swapchain()?;
        }
        if self.swapchain.is_none() {
            std::thread::sleep(Duration::from_millis(20)); // minimised: nothing to draw
            return Ok(());
        }
        if self.renderer_size_due() {
            self.rebuild_renderer(self.settings.clone())?;
        }
        if self.config.frames.is_some_and(|n| self.frames + 1 == n) {
            if let Some(path) = &self.config.screenshot {
                self.shot_request = Some(path.clone());
                self.shot_from_key = false;
            }
        }
        if let Some(blocked) = self.draw_frame()? {
            // The CPU's own work: the loop's minus its waits (fences, acquire, present,
            // and the renderer's submit, of which its report's CPU time is the work).
            let own = started.elapsed().saturating_sub(blocked).as_secs_f64() * 1e3;
            self.measures.presented(own + self.measures.renderer_cpu_ms);
            self.refresh_stats();
        }
        if self.config.frames.is_some_and(|n| self.frames >= n) {
            self.quit = true;
        }
        Ok(())
    }

    /// Lays the panels out (one egui pass) with the input since the last frame, and
    /// applies what the widgets changed. The figures are those of the frame before
    /// ([`Self::refresh_stats`]).
    fn update_panel(&mut self) -> Result<(), AppError> {
        let input = self.ui.winit.take_egui_input(&self.window);
        if self.overlay.is_none() || !self.ui.panel.visible() {
            self.ui.primitives.clear(); // the input since the last pass is dropped with it
            return Ok(());
        }
        let applied = Params::of(&self.settings);
        let OverlayState { panel, ctx, stats, .. } = &mut self.ui;
        let history = &self.measures.history;
        let mut apply = None;
        let output = ctx.run(input, |ctx| apply = apply.or(panel.show(ctx, stats, history, applied)));
        self.ui.atlas.apply(&output.textures_delta);
        self.ui.winit.handle_platform_output(&self.window, output.platform_output);
        self.ui.pixels_per_point = output.pixels_per_point;
        self.ui.primitives = self.ui.ctx.tessellate(output.shapes, output.pixels_per_point);
        match apply {
            Some(params) => self.apply_params(params),
            None => Ok(()),
        }
    }

    /// Hands a window event to egui (all but the keyboard's: the viewer's keys are its
    /// own, and the panels have no text fields).
    pub(super) fn on_overlay_event(&mut self, event: &winit::event::WindowEvent) {
        if !matches!(
            event,
            winit::event::WindowEvent::KeyboardInput { .. } | winit::event::WindowEvent::Ime(_)
        ) {
            let _ = self.ui.winit.on_window_event(&self.window, event);
        }
    }

    /// Whether the mouse at `at` (window pixels) is the panels'.
    pub(super) fn panel_wants_mouse(&self, (x, y): (f64, f64)) -> bool {
        let ppp = self.ui.pixels_per_point as f64;
        let shown = self.overlay.is_some() && self.ui.panel.visible();
        shown && self.ui.panel.wants_mouse(egui::pos2((x / ppp) as f32, (y / ppp) as f32))
    }

    /// Retakes the panel's figures after a frame was drawn, every `STATS_PERIOD` and at
    /// once after the renderer changed, so the next frame's panel shows the frame just
    /// drawn. Taken before the frame, as the panel is laid out, a renderer made in that
    /// turn would show 0 VPLs (it has none before its first frame) until the next period.
    fn refresh_stats(&mut self) {
        if self.ui.stats_taken.is_some_and(|t| t.elapsed() < STATS_PERIOD) {
            return;
        }
        self.ui.stats = self.stats();
        self.ui.stats_taken = Some(Instant::now());
        let s = &self.ui.stats;
        let frame = self.frames - 1;
        log::debug!(
            "panel figures after frame {frame}: {} VPLs, {} indirect shadows",
            s.vpls,
            s.indirect_shadows
        );
    }

    fn stats(&mut self) -> Stats {
        let ledger = self.gpu.ledger();
        let extent = self.swapchain.as_ref().map_or((0, 0), |c| (c.extent.width, c.extent.height));
        let present_mode =
            self.swapchain.as_ref().map_or(String::new(), |c| present_mode_name(c.present_mode));
        let selected = self.selected.map(|i| self.renderer().scene.objects[i].name.clone());
        let settings = &self.settings;
        let vpls = if settings.mode.has_indirect() { self.renderer().vpls().len() } else { 0 };
        Stats {
            fps: self.measures.fps(),
            cpu_ms: self.measures.cpu_ms(),
            passes: self.measures.passes.clone(),
            vpls,
            indirect_shadows: self.settings.num_indirect_shadows(),
            memory_bytes: ledger.total_bytes,
            budget_bytes: ledger.budget_bytes,
            device: self.gpu.name(),
            extent,
            present_mode,
            selected,
        }
    }

    /// Draws and presents one frame; returns the time spent blocked or in the renderer,
    /// or `None` if the swapchain was out of date (nothing drawn).
    fn draw_frame(&mut self) -> Result<Option<Duration>, AppError> {
        let slot = self.next_slot;
        let blocked = Instant::now();
        self.slots[slot].frame.wait()?;
        let chain = self.swapchain.as_ref().expect("checked by tick");
        let (index, suboptimal) = match chain.acquire(&self.slots[slot].image_available)? {
            Acquired::OutOfDate => {
                self.resize_pending = true;
                return Ok(None);
            }
            Acquired::Image { index, suboptimal } => (index, suboptimal),
        };
        let mut waited = blocked.elapsed();
        let submitting = Instant::now();
        self.submit_renderer()?;
        waited += submitting.elapsed();
        let from_key = std::mem::take(&mut self.shot_from_key);
        let shot = match self.shot_request.take() {
            Some(path) => match Shot::new(&self.gpu, self.swapchain.as_ref().expect("checked"), path) {
                Ok(shot) => Some(shot),
                Err(e) => skip_if_from_key(from_key, e).map(|()| None)?,
            },
            None => None,
        };
        let overlay_drawn = self.stage_overlay(slot)?;
        self.compose(slot, index, overlay_drawn, shot.as_ref())?;
        let presenting = Instant::now();
        let chain = self.swapchain.as_ref().expect("checked by tick");
        self.resize_pending |= chain.present(index)? || suboptimal;
        waited += presenting.elapsed();
        if let Some(shot) = shot {
            self.slots[slot].frame.wait()?;
            let extent = chain.extent;
            let bounds = overlay_drawn
                .then(|| painter::drawn_bounds(&self.ui.primitives, self.ui.pixels_per_point, extent))
                .flatten();
            match shot.save(chain.format, bounds) {
                Ok(saved) => self.shots.push(saved),
                Err(e) => skip_if_from_key(from_key, e)?,
            }
        }
        self.next_slot = (slot + 1) % self.slots.len();
        self.frames += 1;
        Ok(Some(waited))
    }

    /// Records and submits the viewer's command buffer for swapchain image `index`:
    /// waits for its acquire, signals its render-finished semaphore.
    fn compose(
        &mut self,
        slot: usize,
        index: u32,
        overlay: bool,
        shot: Option<&Shot>,
    ) -> Result<(), AppError> {
        let chain = self.swapchain.as_ref().expect("checked by tick");
        let i = index as usize;
        let target = Target { image: chain.images[i], view: chain.views[i], extent: chain.extent };
        let frame = &self.slots[slot];
        let cmd = frame.frame.begin()?;
        let color = self.renderer.as_ref().expect("a renderer between frames").color_target();
        let overlay = self.overlay.as_mut().filter(|_| overlay).map(|o| (o, slot));
        present::record(&self.gpu, cmd, color, &target, overlay, shot);
        let wait = [(frame.image_available.handle, vk::PipelineStageFlags2::ALL_TRANSFER)];
        frame.frame.submit(&wait, &[chain.render_finished(index).handle])?;
        Ok(())
    }

    /// Submits the renderer's frame; keeps the timings of the one it finished.
    fn submit_renderer(&mut self) -> Result<(), AppError> {
        if let Some(report) = self.renderer().submit()? {
            // A new renderer's first timings: the pass list shows them without waiting
            // for the period.
            if self.measures.passes.is_empty() && !report.passes.is_empty() {
                self.ui.stats_taken = None;
            }
            self.measures.record(&report);
        }
        Ok(())
    }

    /// Hands the panels' meshes (and any atlas change) to the overlay for `slot` (its
    /// fence was just waited); whether the overlay is drawn this frame. A device too
    /// full for the overlay's growing buffers (or a budget they would exceed) loses the
    /// overlay, not the picture.
    fn stage_overlay(&mut self, slot: usize) -> Result<bool, AppError> {
        let Some(overlay) = self.overlay.as_mut() else { return Ok(false) };
        if !self.ui.panel.visible() || self.ui.primitives.is_empty() {
            return Ok(false);
        }
        let extent = self.swapchain.as_ref().expect("checked by tick").extent;
        let ui = &mut self.ui;
        match overlay.stage(slot, &ui.primitives, ui.pixels_per_point, extent, &mut ui.atlas) {
            Ok(()) => Ok(true),
            Err(e) => self.leave_overlay_out(e).map(|()| false),
        }
    }

    /// Waits for the device, destroys everything in reverse order of creation, and
    /// reports what the ledger still held before the device itself went.
    pub fn shutdown(self, started: Instant) -> Outcome {
        if let Err(e) = self.gpu.wait_idle() {
            log::warn!("waiting for the device at exit: {e}");
        }
        let Viewer { slots, overlay, renderer, swapchain, surface, gpu, window, frames, shots, .. } = self;
        let overlay_memory = overlay_memory(&gpu.ledger());
        drop(slots);
        drop(overlay);
        drop(renderer);
        drop(swapchain);
        drop(surface);
        let leaked_allocations = gpu.ledger().allocations.len();
        let (validation, device) = (gpu.validation(), gpu.name());
        drop(gpu);
        drop(window);
        Outcome {
            frames,
            seconds: started.elapsed().as_secs_f64(),
            leaked_allocations,
            shots,
            overlay_memory,
            device,
            validation_errors: validation.errors(),
            validation_warnings: validation.warnings(),
        }
    }
}

/// The picture matters more than the panels: an overlay allocation that the device has
/// no memory for, or that the budget refuses, leaves the overlay out (`Ok`: why, to
/// log); any other failure is the viewer's error. Painting and growing the overlay's
/// buffers go through this one rule alike.
fn overlay_left_out(e: GpuError) -> Result<String, AppError> {
    match e {
        GpuError::OutOfMemory { .. } | GpuError::OverBudget { .. } => Ok(e.to_string()),
        e => Err(e.into()),
    }
}

/// The overlay's allocations and sub-allocations in the ledger, by name.
fn overlay_memory(ledger: &crate::gpu::LedgerReport) -> Vec<(String, u64)> {
    let kind = crate::gpu::MemoryKind::Overlay;
    let whole = ledger.allocations.iter().filter(|a| a.kind == kind).map(|a| (a.name.clone(), a.bytes));
    let parts = ledger.sub_allocations.iter().filter(|a| a.kind == kind).map(|a| (a.name.clone(), a.bytes));
    whole.chain(parts).collect()
}

/// How many ticks a screenshot asked for as the viewer closes may wait for a frame: a
/// swapchain out of date is recreated in the next tick, a minimised window sleeps 20 ms
/// a tick, so this is a few seconds.
const SHOT_AT_CLOSE_TICKS: u32 = 200;

/// An F12 screenshot that fails (the readback refused by the budget, a folder not
/// writable) is said and skipped: the session the user is looking at goes on. A
/// script's or `--screenshot`'s is the run's result, so its failure ends the run.
fn skip_if_from_key(from_key: bool, e: AppError) -> Result<(), AppError> {
    if !from_key {
        return Err(e);
    }
    log::warn!("screenshot not saved: {}", e.message());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_device_or_budget_leaves_the_overlay_out_and_other_failures_end_the_viewer() {
        // A mesh buffer growing past the budget, as `OverlayPainter::stage` can meet it.
        let over = GpuError::OverBudget {
            name: "overlay vertices".into(),
            bytes: 1 << 17,
            in_use: 60 << 20,
            budget: 60 << 20,
            origin: "the --budget".into(),
        };
        assert!(overlay_left_out(over).expect("left out").contains("'overlay vertices'"));
        let full = GpuError::OutOfMemory { bytes: 1 << 22, held: "40 MiB".into() };
        assert!(overlay_left_out(full).expect("left out").contains("out of memory"));
        let broken = GpuError::Vk("vkCreateGraphicsPipelines", vk::Result::ERROR_UNKNOWN);
        assert!(matches!(overlay_left_out(broken), Err(AppError::Runtime(_))));
    }

    #[test]
    fn an_f12_screenshot_that_fails_is_skipped_and_a_scripted_one_ends_the_run() {
        let unwritable =
            || AppError::Runtime("writing /nonexistent/shot.png: No such file or directory".into());
        assert!(skip_if_from_key(true, unwritable()).is_ok(), "F12: the session goes on");
        let ended = skip_if_from_key(false, unwritable()).expect_err("a script's shot is its result");
        assert!(ended.message().contains("/nonexistent/shot.png"), "{}", ended.message());
    }
}
