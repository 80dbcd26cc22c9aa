//! What keys and the mouse mean: a pure mapping from window events to the viewer's
//! [`Action`]s, with the state kept between events ([`InputState`]: held keys, modifiers,
//! the cursor, the drag). Nothing here touches the viewer, so it is tested without a
//! window or a GPU; the viewer applies the actions (`actions.rs`).
use super::controls::HeldAxes;
use glam::Vec3;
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

/// What an event asks the viewer to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    Quit,
    /// The 1–4 keys: the mode at this index of `ALL_MODES`.
    Mode(usize),
    /// V: the other wave.
    ToggleWave,
    /// Tab: the stats panel.
    ToggleStats,
    /// F1: the help panel.
    ToggleHelp,
    /// F12.
    Screenshot,
    /// O: the next object (none after the last).
    SelectNext,
    /// Backspace.
    Deselect,
    /// A plain left press outside the panels, at this window pixel: select the object
    /// there and drag it ([`InputState::grab`]), or select nothing.
    Pick {
        x: f64,
        y: f64,
    },
    /// The cursor moved by (dx, dy) window pixels during a drag.
    Drag {
        drag: Drag,
        dx: f32,
        dy: f32,
    },
    /// Scroll notches outside the panels: fly faster (up) or slower.
    Scroll(f32),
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

/// Mouse and keyboard state between events.
#[derive(Default)]
pub struct InputState {
    modifiers: ModifiersState,
    held: std::collections::HashSet<KeyCode>,
    cursor: Option<(f64, f64)>,
    drag: Option<Drag>,
}

impl InputState {
    pub fn modifiers_changed(&mut self, modifiers: ModifiersState) {
        self.modifiers = modifiers;
    }

    /// Forgets held keys and drags (the window lost focus: their releases go elsewhere).
    pub fn focus_lost(&mut self) {
        self.held.clear();
        self.drag = None;
    }

    /// Where the cursor is in the window, once it has moved there.
    pub fn cursor(&self) -> Option<(f64, f64)> {
        self.cursor
    }

    /// Starts dragging what a [`Action::Pick`] found (`None`: nothing).
    pub fn grab(&mut self, drag: Option<Drag>) {
        self.drag = drag;
    }

    /// A key went down (`pressed`) or up. Held keys only change [`Self::held_axes`];
    /// the others act once, on their first press (not on the keyboard's repeats).
    pub fn key(&mut self, key: KeyCode, pressed: bool, repeat: bool) -> Option<Action> {
        if HELD.contains(&key) {
            if pressed {
                self.held.insert(key);
            } else {
                self.held.remove(&key);
            }
            return None;
        }
        if !pressed || repeat {
            return None;
        }
        const MODE_KEYS: [KeyCode; 4] = [KeyCode::Digit1, KeyCode::Digit2, KeyCode::Digit3, KeyCode::Digit4];
        if let Some(i) = MODE_KEYS.iter().position(|&k| k == key) {
            return Some(Action::Mode(i));
        }
        match key {
            KeyCode::Escape => Some(Action::Quit),
            KeyCode::KeyV => Some(Action::ToggleWave),
            KeyCode::Tab => Some(Action::ToggleStats),
            KeyCode::F1 => Some(Action::ToggleHelp),
            KeyCode::F12 => Some(Action::Screenshot),
            KeyCode::KeyO => Some(Action::SelectNext),
            KeyCode::Backspace => Some(Action::Deselect),
            _ => None,
        }
    }

    /// The cursor moved to (x, y): during a drag, by how much.
    pub fn cursor_moved(&mut self, x: f64, y: f64) -> Option<Action> {
        let previous = self.cursor.replace((x, y));
        let ((px, py), drag) = (previous?, self.drag?);
        Some(Action::Drag { drag, dx: (x - px) as f32, dy: (y - py) as f32 })
    }

    /// A mouse button went down or up; `over_panel`: whether the panels want the mouse
    /// where the cursor is (they then get the press, through egui). A left press
    /// outside them moves the light with Shift, turns it with Ctrl, else picks; the
    /// right button looks around.
    pub fn button(&mut self, button: MouseButton, pressed: bool, over_panel: bool) -> Option<Action> {
        match (button, pressed) {
            (MouseButton::Left, true) if over_panel => self.drag = Some(Drag::Panel),
            (MouseButton::Left, true) if self.modifiers.shift_key() => self.drag = Some(Drag::MoveLight),
            (MouseButton::Left, true) if self.modifiers.control_key() => self.drag = Some(Drag::AimLight),
            (MouseButton::Left, true) => {
                self.drag = None;
                let (x, y) = self.cursor?;
                return Some(Action::Pick { x, y });
            }
            (MouseButton::Right, true) if !over_panel => self.drag = Some(Drag::Look),
            (MouseButton::Left, false) => self.drag = None,
            (MouseButton::Right, false) if self.drag == Some(Drag::Look) => self.drag = None,
            _ => {}
        }
        None
    }

    /// Scroll wheel notches (up is positive); the panels' own outside them.
    pub fn scroll(&self, notches: f32, over_panel: bool) -> Option<Action> {
        (!over_panel).then_some(Action::Scroll(notches))
    }

    /// What the held keys move: the camera (WASD, Q/E), the light (arrows, Page Up/Down)
    /// and its aim (IJKL), each axis +1, 0 or −1.
    pub fn held_axes(&self) -> HeldAxes {
        let held = |k| if self.held.contains(&k) { 1.0 } else { 0.0 };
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_act_once_on_their_first_press_and_held_keys_only_move() {
        let mut input = InputState::default();
        assert_eq!(input.key(KeyCode::Digit3, true, false), Some(Action::Mode(2)));
        assert_eq!(input.key(KeyCode::Digit3, true, true), None, "a repeat");
        assert_eq!(input.key(KeyCode::Digit3, false, false), None, "a release");
        assert_eq!(input.key(KeyCode::Escape, true, false), Some(Action::Quit));
        assert_eq!(input.key(KeyCode::KeyW, true, false), None);
        assert_eq!(input.key(KeyCode::ArrowLeft, true, false), None);
        let axes = input.held_axes();
        assert_eq!((axes.fly, axes.light), (Vec3::Z, -Vec3::X));
        input.key(KeyCode::KeyW, false, false);
        assert_eq!(input.held_axes().fly, Vec3::ZERO);
        input.focus_lost();
        assert!(!input.held_axes().any(), "focus lost forgets the arrow key");
    }

    #[test]
    fn a_drag_reports_the_cursor_motion_until_its_button_is_released() {
        let mut input = InputState::default();
        assert_eq!(input.cursor_moved(10.0, 10.0), None, "no drag yet");
        assert_eq!(input.button(MouseButton::Right, true, false), None);
        assert_eq!(input.cursor_moved(13.0, 8.0), Some(Action::Drag { drag: Drag::Look, dx: 3.0, dy: -2.0 }));
        assert!(input.cursor_moved(14.0, 8.0).is_some(), "still looking");
        input.button(MouseButton::Right, false, false);
        assert_eq!(input.cursor_moved(20.0, 8.0), None);
    }

    #[test]
    fn a_left_press_picks_moves_the_light_or_goes_to_the_panels() {
        let mut input = InputState::default();
        assert_eq!(input.button(MouseButton::Left, true, false), None, "no cursor yet: nothing to pick");
        input.cursor_moved(5.0, 6.0);
        assert_eq!(input.button(MouseButton::Left, true, false), Some(Action::Pick { x: 5.0, y: 6.0 }));
        input.grab(Some(Drag::MoveObject { index: 1, depth: 2.0 }));
        let moved = input.cursor_moved(6.0, 6.0);
        assert_eq!(
            moved,
            Some(Action::Drag { drag: Drag::MoveObject { index: 1, depth: 2.0 }, dx: 1.0, dy: 0.0 })
        );
        input.button(MouseButton::Left, false, false);
        input.modifiers_changed(ModifiersState::SHIFT);
        input.button(MouseButton::Left, true, false);
        assert_eq!(
            input.cursor_moved(6.0, 7.0),
            Some(Action::Drag { drag: Drag::MoveLight, dx: 0.0, dy: 1.0 })
        );
        input.button(MouseButton::Left, false, false);
        assert_eq!(input.button(MouseButton::Left, true, true), None, "on the panels");
        assert_eq!(input.cursor_moved(6.0, 9.0), Some(Action::Drag { drag: Drag::Panel, dx: 0.0, dy: 2.0 }));
        assert_eq!(input.scroll(1.0, true), None);
        assert_eq!(input.scroll(1.0, false), Some(Action::Scroll(1.0)));
    }
}
