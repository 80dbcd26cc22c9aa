//! What the viewer does with its input: the [`Action`]s that keys and the mouse map to
//! (`input.rs`), the held keys' motion each frame, and the `--script` commands.
use super::controls;
use super::input::{Action, Drag};
use super::panel::Params;
use super::script::Command;
use super::viewer::Viewer;
use crate::app::AppError;
use crate::lightwave::settings::{Wave, ALL_MODES};
use crate::scene::Camera;
use glam::Vec3;
use winit::dpi::PhysicalSize;
use winit::event::MouseButton;
use winit::keyboard::{KeyCode, ModifiersState};

impl Viewer {
    pub fn on_modifiers(&mut self, modifiers: ModifiersState) {
        self.input.modifiers_changed(modifiers);
    }

    pub fn on_focus_lost(&mut self) {
        self.input.focus_lost();
    }

    pub fn on_key(&mut self, key: KeyCode, pressed: bool, repeat: bool) -> Result<(), AppError> {
        match self.input.key(key, pressed, repeat) {
            Some(action) => self.apply(action),
            None => Ok(()),
        }
    }

    pub fn on_cursor(&mut self, x: f64, y: f64) {
        if let Some(action) = self.input.cursor_moved(x, y) {
            self.apply_infallible(action);
        }
    }

    pub fn on_button(&mut self, button: MouseButton, pressed: bool) {
        // egui has the same event (through `on_overlay_event`) and works its widgets.
        let over_panel = self.over_panel();
        if let Some(action) = self.input.button(button, pressed, over_panel) {
            self.apply_infallible(action);
        }
    }

    pub fn on_scroll(&mut self, notches: f32) {
        if let Some(action) = self.input.scroll(notches, self.over_panel()) {
            self.apply_infallible(action);
        }
    }

    fn over_panel(&self) -> bool {
        self.input.cursor().is_some_and(|at| self.panel_wants_mouse(at))
    }

    /// The mouse's actions, which cannot fail (only a mode or wave change rebuilds).
    fn apply_infallible(&mut self, action: Action) {
        if let Err(e) = self.apply(action) {
            log::warn!("{}", e.message());
        }
    }

    fn apply(&mut self, action: Action) -> Result<(), AppError> {
        match action {
            Action::Quit => self.quit = true,
            Action::Mode(i) => {
                return self.apply_params(Params { mode: ALL_MODES[i], ..Params::of(&self.settings) })
            }
            Action::ToggleWave => {
                let wave = match self.settings.wave {
                    Wave::Surface => Wave::Volume,
                    Wave::Volume => Wave::Surface,
                };
                return self.apply_params(Params { wave, ..Params::of(&self.settings) });
            }
            Action::ToggleStats => self.ui.panel.show_stats ^= true,
            Action::ToggleHelp => self.ui.panel.show_help ^= true,
            Action::Screenshot => {
                self.shot_request = Some(self.next_shot_path());
                self.shot_from_key = true;
            }
            Action::SelectNext => self.select_next(),
            Action::Deselect => self.selected = None,
            Action::Pick { x, y } => {
                let drag = self.pick(x, y);
                self.input.grab(drag);
            }
            Action::Drag { drag, dx, dy } => self.drag(drag, dx, dy),
            Action::Scroll(notches) => self.fly.scroll(notches),
        }
        Ok(())
    }

    /// `--screenshot` if given (F12 then overwrites it), else a new numbered file.
    fn next_shot_path(&self) -> std::path::PathBuf {
        if let (Some(path), None) = (&self.config.screenshot, self.config.frames) {
            return path.clone();
        }
        (1..)
            .map(|n| format!("lightwave-view-{n:03}.png").into())
            .find(|p: &std::path::PathBuf| !p.exists())
            .expect("a free name")
    }

    fn select_next(&mut self) {
        let count = self.scene_mut().objects.len();
        self.selected = match self.selected {
            None if count > 0 => Some(0),
            Some(i) if i + 1 < count => Some(i + 1),
            _ => None,
        };
    }

    fn drag(&mut self, drag: Drag, dx: f32, dy: f32) {
        let height = self.window_size().1;
        let camera = self.scene_mut().camera;
        match drag {
            Drag::Panel => {}
            Drag::Look => {
                self.fly.look(dx, dy);
                self.fly_moved();
            }
            Drag::MoveLight => {
                let light = &mut self.scene_mut().light;
                let depth = controls::depth_of(&camera, light.position);
                light.position += controls::drag_motion(&camera, height, depth, dx, dy);
            }
            Drag::AimLight => controls::aim_light_by_drag(&mut self.scene_mut().light, dx, dy),
            Drag::MoveObject { index, depth } => {
                let delta = controls::drag_motion(&camera, height, depth, dx, dy);
                controls::move_object(self.scene_mut(), index, delta);
            }
        }
    }

    /// Selects the object under window pixel (x, y), and returns its drag (`None` where
    /// the pixel shows no object).
    fn pick(&mut self, x: f64, y: f64) -> Option<Drag> {
        // The picture fills the window even while it lags a resize (the blit stretches
        // it), so the window's pixel is the picture's at the same fraction of the size.
        let (w, h) = self.window_size();
        let (rw, rh) = (self.settings.width, self.settings.height);
        let (px, py) = ((x as f32 + 0.5) * rw as f32 / w as f32, (y as f32 + 0.5) * rh as f32 / h as f32);
        let scene = self.scene();
        let (origin, dir) = controls::pixel_ray(&scene.camera, rw, rh, px, py);
        let hit = controls::pick(scene, origin, dir);
        let drag =
            hit.map(|(index, at)| Drag::MoveObject { index, depth: controls::depth_of(&scene.camera, at) });
        self.selected = hit.map(|(index, _)| index);
        drag
    }

    /// Moves what held keys move, for `seconds` of holding.
    pub(super) fn apply_held_keys(&mut self, seconds: f32) {
        let axes = self.input.held_axes();
        if !axes.any() || seconds <= 0.0 {
            return;
        }
        if axes.fly != Vec3::ZERO {
            self.fly.fly(axes.fly, seconds);
            self.fly_moved();
        }
        let speed = self.fly.speed;
        let light = &mut self.scene_mut().light;
        light.position += axes.light * speed * seconds;
        controls::aim_light_by_keys(light, axes.aim.0, axes.aim.1, seconds);
    }

    /// Puts the fly camera into the scene (the renderer reads it every frame).
    fn fly_moved(&mut self) {
        let fly = self.fly;
        let camera: &mut Camera = &mut self.scene_mut().camera;
        fly.apply(camera);
    }

    /// Runs the script's commands that are due before the next frame.
    pub(super) fn run_script(&mut self) -> Result<(), AppError> {
        for timed in self.script.due(self.frames) {
            log::info!("script line {}: frame {}: {:?}", timed.line, self.frames, timed.command);
            self.run_command(timed.command)?;
        }
        Ok(())
    }

    fn run_command(&mut self, command: Command) -> Result<(), AppError> {
        let params = Params::of(&self.settings);
        match command {
            Command::LightMove(d) => self.scene_mut().light.position += d,
            Command::LightPos(p) => self.scene_mut().light.position = p,
            Command::LightDir(d) => self.scene_mut().light.direction = d,
            Command::CameraMove(d) => {
                self.fly.position += d;
                self.fly_moved();
            }
            Command::ObjectMove(name, d) => {
                let index = self.scene_mut().objects.iter().position(|o| o.name == name);
                let index =
                    index.ok_or_else(|| AppError::Input(format!("script: no object named '{name}'")))?;
                controls::move_object(self.scene_mut(), index, d);
            }
            Command::Mode(mode) => return self.apply_params(Params { mode, ..params }),
            Command::Wave(wave) => return self.apply_params(Params { wave, ..params }),
            Command::Set(param, value) => return self.apply_params(params.with(param, value)),
            Command::Resize(w, h) => {
                // X11 answers the request later, with a Resized event, but the surface
                // already reports the size once the server applied it (the request goes
                // first on the same connection): recreating the swapchain in this very
                // frame draws it at the new size, as the script says (where no window
                // manager holds the request back: under Xvfb, as the tests run).
                let _ = self.window.request_inner_size(PhysicalSize::new(w, h));
                self.resize_pending = true;
                // Cleared by the rebuild, which a size the renderer already has never needs.
                self.immediate_resize = (w, h) != (self.settings.width, self.settings.height);
            }
            Command::Overlay(on) => self.ui.panel.show_stats = on,
            Command::Help(on) => self.ui.panel.show_help = on,
            Command::Screenshot(path) => {
                self.shot_request = Some(path);
                self.shot_from_key = false;
            }
            Command::Close => self.quit = true,
            Command::FailAllocation(k) => {
                self.gpu.fail_allocation(Some(k));
            }
        }
        Ok(())
    }
}
