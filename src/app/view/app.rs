//! The winit side: the event loop's handler, which opens the window on `resumed`, turns
//! window events into viewer input, draws a frame whenever the loop is idle, and tears
//! the viewer down (device idle first) when it is done, before the window goes.
use super::script::Script;
use super::viewer::{Outcome, Viewer};
use super::ViewConfig;
use crate::app::AppError;
use std::sync::Arc;
use std::time::Instant;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow};
use winit::keyboard::PhysicalKey;
use winit::window::{Window, WindowId};

/// Pixels of a touchpad's scroll that count as one notch.
const PIXELS_PER_NOTCH: f64 = 40.0;

pub struct App {
    /// Taken when the window opens.
    start: Option<(ViewConfig, Script)>,
    viewer: Option<Viewer>,
    started: Instant,
    pub error: Option<AppError>,
    pub outcome: Option<Outcome>,
}

impl App {
    pub fn new(config: ViewConfig, script: Script) -> App {
        App {
            start: Some((config, script)),
            viewer: None,
            started: Instant::now(),
            error: None,
            outcome: None,
        }
    }

    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<(), AppError> {
        let Some((config, script)) = self.start.take() else { return Ok(()) };
        let (w, h) = (config.settings.width, config.settings.height);
        let attributes = Window::default_attributes()
            .with_title(format!("lightwave: {}", config.scene.name))
            .with_inner_size(PhysicalSize::new(w, h))
            .with_resizable(true);
        let window = event_loop
            .create_window(attributes)
            .map_err(|e| AppError::Runtime(format!("cannot open a window: {e}")))?;
        self.viewer = Some(Viewer::new(config, script, Arc::new(window))?);
        self.started = Instant::now();
        Ok(())
    }

    /// Ends the session: the viewer is destroyed now, while the event loop still runs.
    fn finish(&mut self, event_loop: &ActiveEventLoop, error: Option<AppError>) {
        if let Some(viewer) = self.viewer.take() {
            self.outcome = Some(viewer.shutdown(self.started));
        }
        if self.error.is_none() {
            self.error = error;
        }
        event_loop.exit();
    }

    fn on_window_event(viewer: &mut Viewer, event: WindowEvent) -> Result<(), AppError> {
        viewer.on_overlay_event(&event);
        match event {
            WindowEvent::CloseRequested | WindowEvent::Destroyed => viewer.quit = true,
            WindowEvent::Resized(_) | WindowEvent::ScaleFactorChanged { .. } => {
                viewer.resize_pending = true;
                viewer.last_resize = Some(Instant::now());
            }
            WindowEvent::Focused(false) => viewer.on_focus_lost(),
            WindowEvent::ModifiersChanged(m) => viewer.on_modifiers(m.state()),
            WindowEvent::KeyboardInput { event, .. } => {
                if let PhysicalKey::Code(code) = event.physical_key {
                    viewer.on_key(code, event.state == ElementState::Pressed, event.repeat)?;
                }
            }
            WindowEvent::CursorMoved { position, .. } => viewer.on_cursor(position.x, position.y),
            WindowEvent::MouseInput { state, button, .. } => {
                viewer.on_button(button, state == ElementState::Pressed)
            }
            WindowEvent::MouseWheel { delta, .. } => viewer.on_scroll(match delta {
                MouseScrollDelta::LineDelta(_, y) => y,
                MouseScrollDelta::PixelDelta(p) => (p.y / PIXELS_PER_NOTCH) as f32,
            }),
            _ => {}
        }
        Ok(())
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        event_loop.set_control_flow(ControlFlow::Poll);
        if let Err(e) = self.open(event_loop) {
            self.finish(event_loop, Some(e));
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(viewer) = self.viewer.as_mut() else { return };
        if let Err(e) = Self::on_window_event(viewer, event) {
            self.finish(event_loop, Some(e));
        }
    }

    /// The loop is idle: draw the next frame (Poll keeps it coming, vsync paces it).
    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let Some(viewer) = self.viewer.as_mut() else { return };
        // A screenshot asked for as it closes keeps the loop going until it is drawn.
        let result = if viewer.quit && !viewer.shot_pending() { Ok(()) } else { viewer.tick() };
        match result {
            Err(e) => self.finish(event_loop, Some(e)),
            Ok(()) if viewer.quit && !viewer.shot_pending() => self.finish(event_loop, None),
            Ok(()) => {}
        }
    }

    fn exiting(&mut self, event_loop: &ActiveEventLoop) {
        self.finish(event_loop, None);
    }
}
