//! What keys, the mouse and script commands do to a running viewer.
use super::controls::{self, HeldAxes};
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

/// What a mouse drag is doing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Drag {
    /// Left button on the panels: theirs.
    Panel,
    Look,
    MoveLight,
    AimLight,
    /// Moving object `index`, grabbed `depth` in front of the camera.
    MoveObject {
        index: usize,
        depth: f32,
    },
}

/// The keys that move things while held (the rest act once, on press).
const HELD: [KeyCode; 16] = [
    KeyCode::KeyW,
    KeyCode::KeyA,
    KeyCode::KeyS,
    KeyCode::KeyD,
    KeyCode::KeyQ,
    KeyCode::KeyE,
    KeyCode::ArrowLeft,
    KeyCode::ArrowRight,
    KeyCode::ArrowUp,
    KeyCode::ArrowDown,
    KeyCode::PageUp,
    KeyCode::PageDown,
    KeyCode::KeyI,
    KeyCode::KeyJ,
    KeyCode::KeyK,
    KeyCode::KeyL,
];

impl Viewer {
    pub fn on_modifiers(&mut self, modifiers: ModifiersState) {
        self.input.modifiers = modifiers;
    }

    /// Forgets held keys and drags (the window lost focus: their releases go elsewhere).
    pub fn on_focus_lost(&mut self) {
        self.input.held.clear();
        self.input.drag = None;
    }

    pub fn on_key(&mut self, key: KeyCode, pressed: bool, repeat: bool) -> Result<(), AppError> {
        if HELD.contains(&key) {
            if pressed {
                self.input.held.insert(key);
            } else {
                self.input.held.remove(&key);
            }
            return Ok(());
        }
        if !pressed || repeat {
            return Ok(());
        }
        match key {
            KeyCode::Escape => self.quit = true,
            KeyCode::Digit1 | KeyCode::Digit2 | KeyCode::Digit3 | KeyCode::Digit4 => {
                let i = [KeyCode::Digit1, KeyCode::Digit2, KeyCode::Digit3, KeyCode::Digit4]
                    .iter()
                    .position(|&k| k == key)
                    .expect("one of the four");
                return self.apply_params(Params { mode: ALL_MODES[i], ..Params::of(&self.settings) });
            }
            KeyCode::KeyV => {
                let wave = match self.settings.wave {
                    Wave::Surface => Wave::Volume,
                    Wave::Volume => Wave::Surface,
                };
                return self.apply_params(Params { wave, ..Params::of(&self.settings) });
            }
            KeyCode::Tab => self.toggle_panel(true, false),
            KeyCode::F1 => self.toggle_panel(false, true),
            KeyCode::F12 => self.shot_request = Some(self.next_shot_path()),
            KeyCode::KeyO => self.select_next(),
            KeyCode::Backspace => self.selected = None,
            _ => {}
        }
        Ok(())
    }

    fn toggle_panel(&mut self, stats: bool, help: bool) {
        let panel = &mut self.ui.panel;
        panel.show_stats ^= stats;
        panel.show_help ^= help;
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

    pub fn on_cursor(&mut self, x: f64, y: f64) {
        let previous = self.input.cursor.replace((x, y));
        let (Some((px, py)), Some(drag)) = (previous, self.input.drag) else { return };
        self.drag(drag, (x - px) as f32, (y - py) as f32);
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

    pub fn on_button(&mut self, button: MouseButton, pressed: bool) {
        // egui has the same event (through `on_overlay_event`) and works its widgets.
        let on_panel = self.input.cursor.is_some_and(|at| self.panel_wants_mouse(at));
        match (button, pressed) {
            (MouseButton::Left, true) if on_panel => self.input.drag = Some(Drag::Panel),
            (MouseButton::Left, true) => self.input.drag = self.left_drag(),
            (MouseButton::Right, true) if !on_panel => self.input.drag = Some(Drag::Look),
            (MouseButton::Left, false) => self.input.drag = None,
            (MouseButton::Right, false) if self.input.drag == Some(Drag::Look) => self.input.drag = None,
            _ => {}
        }
    }

    /// What a left press outside the panels starts: with Shift the light moves, with
    /// Ctrl it turns; else the object under the mouse is selected and dragged.
    fn left_drag(&mut self) -> Option<Drag> {
        let modifiers = self.input.modifiers;
        if modifiers.shift_key() {
            return Some(Drag::MoveLight);
        }
        if modifiers.control_key() {
            return Some(Drag::AimLight);
        }
        let (x, y) = self.input.cursor?;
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

    /// One scroll notch up flies faster (outside the panels).
    pub fn on_scroll(&mut self, notches: f32) {
        let over_panel = self.input.cursor.is_some_and(|at| self.panel_wants_mouse(at));
        if !over_panel {
            self.fly.scroll(notches);
        }
    }

    fn held_axes(&self) -> HeldAxes {
        let held = |k| if self.input.held.contains(&k) { 1.0 } else { 0.0 };
        let axis = |plus, minus| held(plus) - held(minus);
        HeldAxes {
            fly: Vec3::new(
                axis(KeyCode::KeyD, KeyCode::KeyA),
                axis(KeyCode::KeyE, KeyCode::KeyQ),
                axis(KeyCode::KeyW, KeyCode::KeyS),
            ),
            light: Vec3::new(
                axis(KeyCode::ArrowRight, KeyCode::ArrowLeft),
                axis(KeyCode::PageUp, KeyCode::PageDown),
                axis(KeyCode::ArrowDown, KeyCode::ArrowUp),
            ),
            aim: (axis(KeyCode::KeyL, KeyCode::KeyJ), axis(KeyCode::KeyK, KeyCode::KeyI)),
        }
    }

    /// Moves what held keys move, for `seconds` of holding.
    pub(super) fn apply_held_keys(&mut self, seconds: f32) {
        let axes = self.held_axes();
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
                self.immediate_resize = true;
                if self.window.request_inner_size(PhysicalSize::new(w, h)).is_some() {
                    self.resize_pending = true;
                }
            }
            Command::Overlay(on) => self.ui.panel.show_stats = on,
            Command::Help(on) => self.ui.panel.show_help = on,
            Command::Screenshot(path) => self.shot_request = Some(path),
            Command::Close => self.quit = true,
            Command::FailAllocation(k) => {
                self.gpu.fail_allocation(Some(k));
            }
        }
        Ok(())
    }
}
