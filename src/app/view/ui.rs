//! Immediate-mode widgets drawn on the CPU into the overlay's RGBA canvas: text (the
//! 5×7 font), buttons, radio buttons and sliders, all plain rectangles, hit-tested with
//! the mouse as they are drawn. Drawing and interaction are one pass, so a widget that
//! is not drawn cannot be clicked.
use crate::app::font;
use image::{Rgba, RgbaImage};

pub const TEXT: Rgba<u8> = Rgba([232, 232, 236, 255]);
pub const DIM: Rgba<u8> = Rgba([150, 154, 168, 255]);
pub const ACCENT: Rgba<u8> = Rgba([255, 196, 64, 255]);
pub const WARN: Rgba<u8> = Rgba([255, 110, 90, 255]);
const BACKGROUND: Rgba<u8> = Rgba([14, 16, 24, 200]);
const TRACK: Rgba<u8> = Rgba([80, 84, 104, 255]);
const HOVER: Rgba<u8> = Rgba([120, 126, 150, 255]);

/// Glyph advance and line height at scale 1, in pixels.
pub const CHAR_W: i32 = 6;
pub const LINE_H: i32 = 10;
/// Space between a panel's edge and its content, at scale 1.
pub const PAD: i32 = 4;

/// The mouse as the UI sees it, latched between two UI passes so a click that starts and
/// ends between them still counts.
#[derive(Clone, Copy, Debug, Default)]
pub struct UiInput {
    /// Canvas pixel under the mouse, if it is over the window.
    pub mouse: Option<(i32, i32)>,
    pub down: bool,
    pub pressed: bool,
    pub released: bool,
}

/// What a slider did this pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SliderEvent {
    Idle,
    /// Being dragged: the value shown changed or may change.
    Dragging,
    /// Let go: apply the value.
    Released,
}

/// A rectangle in canvas pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Rect {
    pub x: i32,
    pub y: i32,
    pub w: i32,
    pub h: i32,
}

impl Rect {
    pub fn contains(&self, (x, y): (i32, i32)) -> bool {
        x >= self.x && y >= self.y && x < self.x + self.w && y < self.y + self.h
    }
}

/// One pass of drawing and interaction over a canvas.
pub struct Ui<'a> {
    canvas: &'a mut RgbaImage,
    input: UiInput,
    /// The widget being dragged, kept between passes by the owner.
    active: &'a mut Option<u32>,
    scale: i32,
    panel: Rect,
    left: i32,
    x: i32,
    y: i32,
    next_id: u32,
}

impl<'a> Ui<'a> {
    pub fn new(canvas: &'a mut RgbaImage, input: UiInput, active: &'a mut Option<u32>, scale: u32) -> Self {
        Ui {
            canvas,
            input,
            active,
            scale: scale.max(1) as i32,
            panel: Rect::default(),
            left: 0,
            x: 0,
            y: 0,
            next_id: 0,
        }
    }

    pub fn scale(&self) -> i32 {
        self.scale
    }

    /// Starts laying out a panel `width` pixels wide at (x, y), one padding in; its
    /// background is filled in by [`end_panel`](Self::end_panel), under what was drawn.
    pub fn begin_panel(&mut self, x: i32, y: i32, width: i32) {
        self.panel = Rect { x, y, w: width, h: 0 };
        self.left = x + PAD * self.scale;
        self.x = self.left;
        self.y = y + PAD * self.scale;
    }

    /// Ends the panel below the current line: fills its still transparent pixels with
    /// the translucent background, and returns its rectangle.
    pub fn end_panel(&mut self) -> Rect {
        if self.x != self.left {
            self.newline();
        }
        let rect = Rect { h: self.y - self.panel.y + PAD * self.scale, ..self.panel };
        let (w, h) = (self.canvas.width() as i32, self.canvas.height() as i32);
        for y in rect.y.max(0)..(rect.y + rect.h).min(h) {
            for x in rect.x.max(0)..(rect.x + rect.w).min(w) {
                let p = self.canvas.get_pixel_mut(x as u32, y as u32);
                if p[3] == 0 {
                    *p = BACKGROUND;
                }
            }
        }
        rect
    }

    /// Moves to the start of the next line.
    pub fn newline(&mut self) {
        self.x = self.left;
        self.y += LINE_H * self.scale;
    }

    /// Leaves `chars` character widths of space on the current line.
    pub fn space(&mut self, chars: i32) {
        self.x += chars * CHAR_W * self.scale;
    }

    /// Text on the current line (upper-cased by the font; '_' shows as a space).
    pub fn text(&mut self, text: &str, color: Rgba<u8>) {
        let shown = text.replace('_', " ");
        if self.x >= 0 && self.y >= 0 {
            font::draw_text(self.canvas, self.x as u32, self.y as u32, &shown, self.scale as u32, color);
        }
        self.x += shown.chars().count() as i32 * CHAR_W * self.scale;
    }

    /// A line of text.
    pub fn line(&mut self, text: &str, color: Rgba<u8>) {
        self.text(text, color);
        self.newline();
    }

    /// A radio button with its label; `true` when clicked.
    pub fn radio(&mut self, label: &str, selected: bool) -> bool {
        let s = self.scale;
        let box_rect = Rect { x: self.x, y: self.y, w: 7 * s, h: 7 * s };
        let width = 9 * s + label.chars().count() as i32 * CHAR_W * s;
        let hit = Rect { x: self.x, y: self.y - s, w: width, h: 9 * s };
        let hovered = self.hovered(hit);
        outline(self.canvas, box_rect, if hovered { ACCENT } else { TEXT });
        if selected {
            fill(
                self.canvas,
                Rect { x: box_rect.x + 2 * s, y: box_rect.y + 2 * s, w: 3 * s, h: 3 * s },
                ACCENT,
            );
        }
        self.x += 9 * s;
        self.text(label, if selected { ACCENT } else { TEXT });
        self.space(1);
        hovered && self.input.pressed
    }

    /// A button; `true` when clicked.
    pub fn button(&mut self, label: &str) -> bool {
        let s = self.scale;
        let rect =
            Rect { x: self.x, y: self.y - s, w: (label.chars().count() as i32 * CHAR_W + 3) * s, h: 9 * s };
        let hovered = self.hovered(rect);
        fill(self.canvas, rect, if hovered { HOVER } else { TRACK });
        self.x += 2 * s;
        self.text(label, TEXT);
        self.x += 2 * s;
        hovered && self.input.pressed
    }

    /// A slider over `count` steps, `chars` characters wide; `index` follows the mouse
    /// while it is dragged.
    pub fn slider(&mut self, index: &mut usize, count: usize, chars: i32) -> SliderEvent {
        let id = self.next_id;
        self.next_id += 1;
        let s = self.scale;
        let track = Rect { x: self.x, y: self.y + 2 * s, w: chars * CHAR_W * s, h: 3 * s };
        let hit = Rect { x: track.x - 2 * s, y: self.y - s, w: track.w + 4 * s, h: 9 * s };
        let mut event = SliderEvent::Idle;
        if self.input.pressed && self.hovered(hit) {
            *self.active = Some(id);
        }
        if *self.active == Some(id) {
            if let Some((mx, _)) = self.input.mouse {
                *index = step_at(mx - track.x, track.w, count);
            }
            event = if self.input.released || !self.input.down {
                *self.active = None;
                SliderEvent::Released
            } else {
                SliderEvent::Dragging
            };
        }
        let knob_x = track.x + knob_offset(*index, count, track.w);
        fill(self.canvas, track, TRACK);
        fill(self.canvas, Rect { w: knob_x - track.x, ..track }, ACCENT);
        let knob_color = if event == SliderEvent::Idle && !self.hovered(hit) { TEXT } else { ACCENT };
        fill(self.canvas, Rect { x: knob_x - s, y: self.y - s, w: 3 * s, h: 9 * s }, knob_color);
        self.x += track.w + 2 * CHAR_W * s / 2;
        event
    }

    fn hovered(&self, rect: Rect) -> bool {
        self.input.mouse.is_some_and(|m| rect.contains(m))
    }
}

/// The step under `dx` pixels along a `width`-pixel track of `count` steps.
fn step_at(dx: i32, width: i32, count: usize) -> usize {
    if count <= 1 || width <= 0 {
        return 0;
    }
    let t = dx.clamp(0, width) as f32 / width as f32;
    ((t * (count - 1) as f32).round() as usize).min(count - 1)
}

fn knob_offset(index: usize, count: usize, width: i32) -> i32 {
    if count <= 1 {
        return 0;
    }
    (index.min(count - 1) as f32 / (count - 1) as f32 * width as f32).round() as i32
}

/// Fills `rect` (clipped to the canvas) with `color`, replacing what is there.
pub fn fill(canvas: &mut RgbaImage, rect: Rect, color: Rgba<u8>) {
    let (w, h) = (canvas.width() as i32, canvas.height() as i32);
    for y in rect.y.max(0)..(rect.y + rect.h).min(h) {
        for x in rect.x.max(0)..(rect.x + rect.w).min(w) {
            canvas.put_pixel(x as u32, y as u32, color);
        }
    }
}

fn outline(canvas: &mut RgbaImage, r: Rect, color: Rgba<u8>) {
    let t = (r.w / 7).max(1);
    fill(canvas, Rect { h: t, ..r }, color);
    fill(canvas, Rect { y: r.y + r.h - t, h: t, ..r }, color);
    fill(canvas, Rect { w: t, ..r }, color);
    fill(canvas, Rect { x: r.x + r.w - t, w: t, ..r }, color);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pass(
        canvas: &mut RgbaImage,
        input: UiInput,
        active: &mut Option<u32>,
        index: &mut usize,
    ) -> SliderEvent {
        let mut ui = Ui::new(canvas, input, active, 1);
        ui.begin_panel(0, 0, 200);
        ui.slider(index, 11, 10)
    }

    #[test]
    fn a_slider_follows_a_drag_and_reports_the_release() {
        let mut canvas = RgbaImage::new(200, 40);
        let (mut active, mut index) = (None, 0);
        // The track starts at x = 4 and is 60 pixels wide: x = 34 is its middle.
        let press = UiInput { mouse: Some((34, 6)), down: true, pressed: true, released: false };
        assert_eq!(pass(&mut canvas, press, &mut active, &mut index), SliderEvent::Dragging);
        assert_eq!(index, 5);
        let drag = UiInput { mouse: Some((300, 6)), down: true, ..Default::default() };
        assert_eq!(pass(&mut canvas, drag, &mut active, &mut index), SliderEvent::Dragging);
        assert_eq!(index, 10, "clamped to the end");
        let release = UiInput { mouse: Some((4, 6)), down: false, released: true, ..Default::default() };
        assert_eq!(pass(&mut canvas, release, &mut active, &mut index), SliderEvent::Released);
        assert_eq!((index, active), (0, None));
        let idle = UiInput { mouse: Some((34, 6)), ..Default::default() };
        assert_eq!(pass(&mut canvas, idle, &mut active, &mut index), SliderEvent::Idle);
    }

    #[test]
    fn a_radio_button_is_clicked_only_under_the_mouse() {
        let mut canvas = RgbaImage::new(200, 40);
        let mut active = None;
        let click = |x, y| UiInput { mouse: Some((x, y)), down: true, pressed: true, released: false };
        let mut ui = Ui::new(&mut canvas, click(6, 6), &mut active, 1);
        ui.begin_panel(0, 0, 200);
        assert!(ui.radio("ONE", false));
        let mut ui = Ui::new(&mut canvas, click(150, 30), &mut active, 1);
        ui.begin_panel(0, 0, 200);
        assert!(!ui.radio("ONE", false));
        ui.newline();
        let rect = ui.end_panel();
        assert_eq!(rect, Rect { x: 0, y: 0, w: 200, h: PAD + LINE_H + PAD });
        let opaque = |x, y| canvas.get_pixel(x, y)[3] > 0;
        assert!(opaque(199, 17) && !opaque(199, 18), "the background ends with the panel");
    }

    #[test]
    fn fills_clip_to_the_canvas() {
        let mut canvas = RgbaImage::new(4, 4);
        fill(&mut canvas, Rect { x: -2, y: 2, w: 10, h: 10 }, ACCENT);
        assert_eq!(canvas.pixels().filter(|p| **p == ACCENT).count(), 8);
    }
}
