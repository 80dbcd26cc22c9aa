//! The overlay's content: the stats panel (figures, then the parameters as radio
//! buttons and sliders) and the help panel (the controls). Laid out at fixed places, so
//! the canvas has a fixed size for a given scale.
use super::script::Param;
use super::ui::{self, Rect, SliderEvent, Ui, UiInput, ACCENT, DIM, TEXT, WARN};
use crate::gpu::PassTiming;
use crate::lightwave::settings::{
    Mode, RenderSettings, Wave, ALL_MODES, MAX_INDIRECT_MAPS, MAX_STEPS, SM_RATIOS,
};
use crate::lightwave::vpl::MAX_VPLS_PER_RAY;
use image::RgbaImage;

/// Every angle step the wave accepts (the divisors of 90).
pub const ANGLES: [u32; 12] = [1, 2, 3, 5, 6, 9, 10, 15, 18, 30, 45, 90];

/// Panel sizes at scale 1, in characters and lines.
const STATS_CHARS: i32 = 46;
const STATS_LINES: i32 = 25;
const HELP_CHARS: i32 = 56;
const GAP: i32 = 4;
/// Lines kept for the last refusal (a budget message can be long).
const MESSAGE_LINES: usize = 5;

/// The controls, as the help panel lists them (key, what it does).
pub const CONTROLS: [(&str, &str); 19] = [
    ("W A S D", "FLY; Q / E DOWN / UP"),
    ("RIGHT DRAG", "LOOK AROUND"),
    ("WHEEL", "FLYING SPEED"),
    ("SHIFT-DRAG", "MOVE THE LIGHT IN THE VIEW PLANE"),
    ("CTRL-DRAG", "AIM THE LIGHT"),
    ("ARROWS", "MOVE THE LIGHT IN X AND Z"),
    ("PGUP / PGDN", "MOVE THE LIGHT UP / DOWN"),
    ("J L / I K", "AIM THE LIGHT: TURN / TILT"),
    ("CLICK", "SELECT AN OBJECT (EMPTY: NONE)"),
    ("DRAG", "MOVE THE SELECTED OBJECT"),
    ("O / BACKSPACE", "NEXT OBJECT / SELECT NONE"),
    ("1 2 3 4", "DIRECT, NO SHADOWS, ACCURATE, INTEGRATED"),
    ("V", "WAVE: SURFACE / VOLUME"),
    ("PANEL", "SLIDERS: ANGLE, K, N, STEPS (ON RELEASE)"),
    ("", "RADIOS: MODE, SM RATIO, WAVE"),
    ("TAB", "SHOW / HIDE THE STATS PANEL"),
    ("F1", "SHOW / HIDE THIS HELP"),
    ("F12", "SCREENSHOT (PNG OF THE WINDOW)"),
    ("ESC", "QUIT"),
];

/// The parameters the panel changes; everything else of the settings stays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    pub mode: Mode,
    pub wave: Wave,
    pub angle: u32,
    pub vpls_per_ray: u32,
    pub indirect_shadow_maps: u32,
    pub steps: u32,
    pub sm_ratio: f32,
}

impl Params {
    pub fn of(s: &RenderSettings) -> Params {
        Params {
            mode: s.mode,
            wave: s.wave,
            angle: s.angle,
            vpls_per_ray: s.vpls_per_ray,
            indirect_shadow_maps: s.indirect_shadow_maps,
            steps: s.steps,
            sm_ratio: s.sm_ratio,
        }
    }

    /// `base` with these parameters.
    pub fn apply(&self, base: &RenderSettings) -> RenderSettings {
        RenderSettings {
            mode: self.mode,
            wave: self.wave,
            angle: self.angle,
            vpls_per_ray: self.vpls_per_ray,
            indirect_shadow_maps: self.indirect_shadow_maps,
            steps: self.steps,
            sm_ratio: self.sm_ratio,
            ..base.clone()
        }
    }

    /// These parameters with one changed (a script's `set`).
    pub fn with(mut self, param: Param, value: f32) -> Params {
        match param {
            Param::Angle => self.angle = value as u32,
            Param::VplsPerRay => self.vpls_per_ray = value as u32,
            Param::IndirectShadowMaps => self.indirect_shadow_maps = value as u32,
            Param::Steps => self.steps = value as u32,
            Param::SmRatio => self.sm_ratio = value,
        }
        self
    }
}

/// The figures the stats panel shows.
#[derive(Clone, Debug, Default)]
pub struct Stats {
    pub fps: f64,
    pub cpu_ms: f64,
    /// The last GPU time of each pass, and whether it ran in the last frame measured.
    pub passes: Vec<(PassTiming, bool)>,
    pub vpls: usize,
    pub indirect_shadows: u32,
    pub memory_bytes: u64,
    pub budget_bytes: Option<u64>,
    pub device: String,
    pub extent: (u32, u32),
    pub present_mode: String,
    pub selected: Option<String>,
}

/// What the panels show and what the mouse is doing with them.
pub struct Panel {
    pub show_stats: bool,
    pub show_help: bool,
    pub scale: u32,
    /// The values on the widgets: the applied ones, except while a slider is dragged.
    shown: Option<Params>,
    active: Option<u32>,
    /// The last refused change, shown until the next change.
    pub message: Option<String>,
    /// Where the panels were drawn last (for the mouse, and to report the overlay).
    drawn: Vec<Rect>,
}

impl Panel {
    pub fn new(show_stats: bool, show_help: bool) -> Panel {
        Panel { show_stats, show_help, scale: 1, shown: None, active: None, message: None, drawn: Vec::new() }
    }

    /// The canvas that holds both panels at `scale`.
    pub fn canvas_size(scale: u32) -> (u32, u32) {
        let s = scale as i32;
        let w = stats_rect(s).w + GAP * s + help_rect(s).w;
        let h = stats_rect(s).h.max(help_rect(s).h);
        (w as u32, h as u32)
    }

    /// Whether the mouse at `at` (window pixels) is the panels' (so it must not also fly
    /// the camera or pick an object).
    pub fn wants_mouse(&self, at: (i32, i32)) -> bool {
        self.active.is_some() || self.drawn.iter().any(|r| r.contains(at))
    }

    /// The smallest rectangle holding what was drawn last, if anything was.
    pub fn drawn_bounds(&self) -> Option<Rect> {
        let x1 = self.drawn.iter().map(|r| r.x + r.w).max()?;
        let y1 = self.drawn.iter().map(|r| r.y + r.h).max()?;
        let (x0, y0) = (self.drawn.iter().map(|r| r.x).min()?, self.drawn.iter().map(|r| r.y).min()?);
        Some(Rect { x: x0, y: y0, w: x1 - x0, h: y1 - y0 })
    }

    /// Whether anything is drawn at all.
    pub fn visible(&self) -> bool {
        self.show_stats || self.show_help
    }

    /// Draws the panels on a transparent `canvas`, handling `input`; returns parameters
    /// to apply when a radio button was clicked or a slider let go.
    pub fn draw(
        &mut self,
        canvas: &mut RgbaImage,
        input: UiInput,
        stats: &Stats,
        applied: Params,
    ) -> Option<Params> {
        canvas.fill(0);
        if self.active.is_none() {
            self.shown = Some(applied);
        }
        let mut shown = self.shown.unwrap_or(applied);
        let mut apply = None;
        self.drawn.clear();
        let s = self.scale as i32;
        if self.show_help {
            let mut ui = Ui::new(canvas, input, &mut self.active, self.scale);
            let rect = help_rect(s);
            ui.begin_panel(rect.x, rect.y, rect.w);
            draw_help(&mut ui);
            self.drawn.push(ui.end_panel());
        }
        if self.show_stats {
            let mut ui = Ui::new(canvas, input, &mut self.active, self.scale);
            ui.begin_panel(0, 0, stats_rect(s).w);
            draw_stats(&mut ui, stats);
            apply = draw_params(&mut ui, &mut shown);
            draw_message(&mut ui, self.message.as_deref());
            self.drawn.push(ui.end_panel());
        }
        self.shown = Some(shown);
        apply.filter(|p| *p != applied)
    }
}

/// The largest the stats panel gets (with a message), and where it is.
fn stats_rect(s: i32) -> Rect {
    let pad = 2 * ui::PAD;
    Rect { x: 0, y: 0, w: (STATS_CHARS * ui::CHAR_W + pad) * s, h: (STATS_LINES * ui::LINE_H + pad) * s }
}

fn help_rect(s: i32) -> Rect {
    let (pad, lines) = (2 * ui::PAD, CONTROLS.len() as i32 + 2);
    let x = stats_rect(s).w + GAP * s;
    Rect { x, y: 0, w: (HELP_CHARS * ui::CHAR_W + pad) * s, h: (lines * ui::LINE_H + pad) * s }
}

fn draw_help(ui: &mut Ui) {
    ui.line("CONTROLS", ACCENT);
    ui.newline();
    for (key, what) in CONTROLS {
        ui.text(key, ACCENT);
        ui.space(15 - key.chars().count() as i32);
        ui.line(what, TEXT);
    }
}

fn draw_stats(ui: &mut Ui, s: &Stats) {
    ui.text("LIGHTWAVE", ACCENT);
    ui.line(&format!("  {}X{} {}  F1 HELP", s.extent.0, s.extent.1, s.present_mode), DIM);
    ui.line(&format!("FPS {:.1}   CPU {:.2} MS/FRAME", s.fps, s.cpu_ms), TEXT);
    ui.line("GPU MS PER PASS (TIMESTAMPS)", DIM);
    for (pass, fresh) in &s.passes {
        ui.space(1);
        ui.text(&format!("{:<22}", pass.pass), if *fresh { TEXT } else { DIM });
        ui.line(&format!("{:>9.3}", pass.ms), if *fresh { TEXT } else { DIM });
    }
    for _ in s.passes.len()..5 {
        ui.newline();
    }
    ui.line(&format!("VPLS {}   INDIRECT SHADOWS {}", s.vpls, s.indirect_shadows), TEXT);
    let mib = |b: u64| b as f64 / (1u64 << 20) as f64;
    let memory = match s.budget_bytes {
        Some(b) => format!("MEMORY {:.1} OF {:.1} MIB BUDGET", mib(s.memory_bytes), mib(b)),
        None => format!("MEMORY {:.1} MIB (NO BUDGET)", mib(s.memory_bytes)),
    };
    ui.line(&memory, TEXT);
    ui.line(&truncate(&s.device, STATS_CHARS as usize), DIM);
    let selected = s.selected.as_deref().unwrap_or("NONE");
    ui.line(&format!("SELECTED {selected}"), DIM);
}

/// The mode radios, the sliders and the ratio radios; parameters to apply, if any.
fn draw_params(ui: &mut Ui, shown: &mut Params) -> Option<Params> {
    let mut apply = None;
    for row in ALL_MODES.chunks(2) {
        for (i, &mode) in row.iter().enumerate() {
            let label = match mode {
                Mode::IndirectNoShadows => "NO SHADOWS",
                m => m.as_str(),
            };
            if ui.radio(&format!("{:<12}", label), shown.mode == mode) {
                shown.mode = mode;
                apply = Some(*shown);
            }
            if i == 0 {
                ui.space(2);
            }
        }
        ui.newline();
    }
    let mut a = ANGLES.iter().position(|&a| a == shown.angle).unwrap_or(0);
    let mut released = slider(ui, "ANGLE", &mut a, ANGLES.len(), |i| format!("{}", ANGLES[i]));
    shown.angle = ANGLES[a];
    let mut k = shown.vpls_per_ray.saturating_sub(1) as usize;
    released |= slider(ui, "K", &mut k, MAX_VPLS_PER_RAY as usize, |i| format!("{}", i + 1));
    shown.vpls_per_ray = k as u32 + 1;
    let mut n = shown.indirect_shadow_maps as usize;
    released |= slider(ui, "N", &mut n, MAX_INDIRECT_MAPS as usize + 1, |i| format!("{i} (ACCURATE)"));
    shown.indirect_shadow_maps = n as u32;
    let mut st = shown.steps as usize;
    released |= slider(ui, "STEPS", &mut st, MAX_STEPS as usize + 1, |i| format!("{i} (INTEGRATED)"));
    shown.steps = st as u32;
    if released {
        apply = Some(*shown);
    }
    ui.text("SM RATIO  ", TEXT);
    for ratio in SM_RATIOS {
        if ui.radio(&format!("{ratio}"), shown.sm_ratio == ratio) {
            shown.sm_ratio = ratio;
            apply = Some(*shown);
        }
    }
    ui.newline();
    ui.text("WAVE      ", TEXT);
    for wave in [Wave::Surface, Wave::Volume] {
        if ui.radio(&format!("{:<9}", wave.as_str().to_uppercase()), shown.wave == wave) {
            shown.wave = wave;
            apply = Some(*shown);
        }
    }
    ui.newline();
    apply
}

/// A labelled slider with its value after it; `true` when let go.
fn slider(ui: &mut Ui, name: &str, index: &mut usize, count: usize, value: impl Fn(usize) -> String) -> bool {
    ui.text(&format!("{name:<6}"), TEXT);
    let event = ui.slider(index, count, 22);
    ui.line(&value(*index), ACCENT);
    event == SliderEvent::Released
}

fn draw_message(ui: &mut Ui, message: Option<&str>) {
    let Some(message) = message else { return };
    for line in wrap(message, STATS_CHARS as usize).into_iter().take(MESSAGE_LINES) {
        ui.line(&line, WARN);
    }
}

fn truncate(text: &str, chars: usize) -> String {
    text.chars().take(chars).collect()
}

/// Greedy word wrap at `width` characters (a longer word is cut).
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        let word = truncate(word, width);
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line += &word;
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_angle_on_the_slider_is_one_the_wave_accepts() {
        for a in ANGLES {
            assert!(crate::lightwave::vpl::validate_angle(a).is_ok(), "{a}");
        }
        assert_eq!(ANGLES.len(), (1..=90).filter(|a| 90 % a == 0).count());
    }

    #[test]
    fn params_round_trip_through_settings() {
        let base = RenderSettings::default();
        let p = Params::of(&base).with(Param::Angle, 15.0).with(Param::SmRatio, 0.5);
        let s = p.apply(&base);
        assert_eq!((s.angle, s.sm_ratio, s.width), (15, 0.5, base.width));
        assert_eq!(Params::of(&s), p);
    }

    #[test]
    fn clicking_a_mode_radio_applies_that_mode() {
        let mut panel = Panel::new(true, false);
        let (w, h) = Panel::canvas_size(1);
        let mut canvas = RgbaImage::new(w, h);
        let applied = Params::of(&RenderSettings::default());
        // The mode radios are on lines 12 and 13 (after 12 lines of figures); "accurate"
        // is the first of the second row.
        let y = 4 + 13 * ui::LINE_H + 3;
        let click = UiInput { mouse: Some((7, y)), down: true, pressed: true, released: false };
        let got = panel.draw(&mut canvas, click, &Stats::default(), applied);
        assert_eq!(got.map(|p| p.mode), Some(Mode::Accurate));
        assert!(panel.wants_mouse((7, y)) && !panel.wants_mouse((w as i32 - 1, h as i32 - 1)));
    }

    #[test]
    fn clicking_the_volume_radio_switches_the_wave() {
        let mut panel = Panel::new(true, false);
        let (w, h) = Panel::canvas_size(1);
        let mut canvas = RgbaImage::new(w, h);
        let applied = Params::of(&RenderSettings::default());
        assert_eq!(applied.wave, Wave::Surface);
        // After the mode radios (lines 12, 13), four sliders and the ratio radios comes
        // the wave's row (line 19): "WAVE" and 6 spaces, then SURFACE's radio (9 + 9
        // characters wide at 6 px), a space, then VOLUME's.
        let (x, y) = (4 + 10 * 6 + 9 + 9 * 6 + 6 + 3, 4 + 19 * ui::LINE_H + 3);
        let click = UiInput { mouse: Some((x, y)), down: true, pressed: true, released: false };
        let got = panel.draw(&mut canvas, click, &Stats::default(), applied);
        assert_eq!(got.map(|p| p.wave), Some(Wave::Volume));
        assert_eq!(got.map(|p| p.apply(&RenderSettings::default()).wave), Some(Wave::Volume));
    }

    #[test]
    fn long_messages_wrap_at_word_boundaries() {
        let lines = wrap("the quick brown fox jumps over the lazy dog", 10);
        assert_eq!(lines, ["the quick", "brown fox", "jumps over", "the lazy", "dog"]);
        assert!(wrap("", 10).is_empty());
    }
}
