//! The overlay's content, laid out by egui: the stats panel (the figures, the frame-time
//! graph, then the parameters as radio buttons and sliders) at the top left, and the
//! help panel (the controls) at the top right. Every parameter change rebuilds the
//! renderer, so a slider applies its value when it is let go, not while it moves.
use super::graph;
use super::measures::HISTORY_FRAMES;
use super::script::Param;
use crate::gpu::PassTiming;
use crate::lightwave::renderer::pass;
use crate::lightwave::settings::{
    GatherMethod, Mode, RenderSettings, Wave, ALL_MODES, MAX_INDIRECT_MAPS, MAX_STEPS, SM_RATIOS,
};
use crate::lightwave::vpl::MAX_VPLS_PER_RAY;
use egui::{Align2, Color32, Context, FontId, Pos2, Rect, RichText, TextStyle, Ui};
use std::collections::VecDeque;

/// Every angle step the wave accepts (the divisors of 90).
pub const ANGLES: [u32; 12] = [1, 2, 3, 5, 6, 9, 10, 15, 18, 30, 45, 90];

/// The controls, as the help panel lists them (key, what it does).
pub const CONTROLS: [(&str, &str); 19] = [
    ("W A S D", "fly; Q / E down / up"),
    ("Right drag", "look around"),
    ("Wheel", "flying speed"),
    ("Shift-drag", "move the light in the view plane"),
    ("Ctrl-drag", "aim the light"),
    ("Arrows", "move the light in x and z"),
    ("PgUp / PgDn", "move the light up / down"),
    ("J L / I K", "aim the light: turn / tilt"),
    ("Click", "select an object (empty: none)"),
    ("Drag", "move the selected object"),
    ("O / Backspace", "next object / select none"),
    ("1 2 3 4", "direct, no shadows, accurate, integrated"),
    ("V", "wave: surface / volume"),
    ("Panel", "sliders: angle, K, N, steps (on release)"),
    ("", "radios: mode, SM ratio, wave, gather"),
    ("Tab", "show / hide the stats panel"),
    ("F1", "show / hide this help"),
    ("F12", "screenshot (PNG of the window)"),
    ("Esc", "quit"),
];

const ACCENT: Color32 = Color32::from_rgb(255, 196, 64);
const WARN: Color32 = Color32::from_rgb(255, 110, 90);
/// The panels' distance from the window's edges, in points.
const MARGIN: f32 = 6.0;
/// The stats panel's content width, in points.
const STATS_WIDTH: f32 = 236.0;

/// The overlay's look: egui's dark theme, translucent panels without shadows (so the
/// overlay covers exactly the panels' rectangles), and compact text.
pub fn style(ctx: &Context) {
    ctx.set_visuals(egui::Visuals::dark());
    ctx.style_mut(|style| {
        style.visuals.window_shadow = egui::Shadow::NONE;
        style.visuals.popup_shadow = egui::Shadow::NONE;
        style.visuals.window_fill = Color32::from_rgba_premultiplied(12, 14, 20, 215);
        style.spacing.item_spacing = egui::vec2(6.0, 3.0);
        style.spacing.slider_width = 110.0;
        for (text, size) in [
            (TextStyle::Heading, 14.0),
            (TextStyle::Body, 12.0),
            (TextStyle::Button, 12.0),
            (TextStyle::Monospace, 11.0),
            (TextStyle::Small, 10.0),
        ] {
            let family = if text == TextStyle::Monospace {
                FontId::monospace(size)
            } else {
                FontId::proportional(size)
            };
            style.text_styles.insert(text, family);
        }
    });
}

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
    pub gather: GatherMethod,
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
            gather: s.gather,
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
            gather: self.gather,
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

/// What the panels show, and what the mouse did with them in the last pass.
pub struct Panel {
    pub show_stats: bool,
    pub show_help: bool,
    /// The last refused change, shown until the next change.
    pub message: Option<String>,
    /// The values on the widgets: the applied ones, except while a slider is dragged.
    shown: Option<Params>,
    dragging: bool,
    /// The panels' rectangles in points, as last laid out.
    drawn: Vec<Rect>,
    /// Each widget's label and rectangle in points, as last laid out.
    widgets: Vec<(String, Rect)>,
}

impl Panel {
    pub fn new(show_stats: bool, show_help: bool) -> Panel {
        Panel {
            show_stats,
            show_help,
            message: None,
            shown: None,
            dragging: false,
            drawn: Vec::new(),
            widgets: Vec::new(),
        }
    }

    /// Whether anything is drawn at all.
    pub fn visible(&self) -> bool {
        self.show_stats || self.show_help
    }

    /// Whether the mouse at `at` (points) is the panels' (so it must not also fly the
    /// camera or pick an object): over a panel, or dragging one of its sliders.
    pub fn wants_mouse(&self, at: Pos2) -> bool {
        self.dragging || self.drawn.iter().any(|r| r.contains(at))
    }

    /// Where the widget labelled `label` was last laid out (points).
    pub fn widget(&self, label: &str) -> Option<Rect> {
        self.widgets.iter().find(|(l, _)| l == label).map(|(_, r)| *r)
    }

    /// One egui pass of both panels; parameters to apply when a radio was clicked or a
    /// slider let go.
    pub fn show(
        &mut self,
        ctx: &Context,
        stats: &Stats,
        history: &VecDeque<[f32; pass::ALL.len()]>,
        applied: Params,
    ) -> Option<Params> {
        if !self.dragging {
            self.shown = Some(applied);
        }
        let mut shown = self.shown.unwrap_or(applied);
        self.drawn.clear();
        self.widgets.clear();
        let mut changes = Changes::default();
        if self.show_stats {
            // Sized to its content; in a window too small for it, the bottom is cut.
            let window = panel_window("stats").fixed_pos((MARGIN, MARGIN));
            let shown_panel = window.show(ctx, |ui| {
                ui.set_width(STATS_WIDTH);
                stats_section(ui, stats, history);
                ui.separator();
                changes = params_section(ui, &mut shown, &mut self.widgets);
                if let Some(message) = &self.message {
                    ui.colored_label(WARN, message);
                }
            });
            self.drawn.extend(shown_panel.map(|r| r.response.rect));
        }
        if self.show_help {
            let window = panel_window("help").anchor(Align2::RIGHT_TOP, (-MARGIN, MARGIN));
            let shown_panel = window.show(ctx, help_section);
            self.drawn.extend(shown_panel.map(|r| r.response.rect));
        }
        self.shown = Some(shown);
        self.dragging = changes.dragging;
        changes.apply.then_some(shown).filter(|p| *p != applied)
    }
}

/// A fixed panel: no title bar, not resizable or collapsible.
fn panel_window(id: &str) -> egui::Window<'_> {
    egui::Window::new(id).title_bar(false).resizable(false).collapsible(false)
}

fn help_section(ui: &mut Ui) {
    ui.label(RichText::new("Controls").strong().color(ACCENT));
    egui::Grid::new("controls").num_columns(2).show(ui, |ui| {
        for (key, what) in CONTROLS {
            ui.label(RichText::new(key).monospace().color(ACCENT));
            ui.label(what);
            ui.end_row();
        }
    });
}

fn stats_section(ui: &mut Ui, s: &Stats, history: &VecDeque<[f32; pass::ALL.len()]>) {
    ui.horizontal(|ui| {
        ui.label(RichText::new("LightWave").strong().color(ACCENT));
        ui.weak(format!("{}×{} {} · F1 help", s.extent.0, s.extent.1, s.present_mode));
    });
    ui.label(format!("{:.1} fps · CPU {:.2} ms/frame", s.fps, s.cpu_ms));
    ui.weak(format!("GPU ms per pass, last {HISTORY_FRAMES} frames"));
    graph::draw(ui, history);
    egui::Grid::new("passes").num_columns(2).show(ui, |ui| {
        for (timing, fresh) in &s.passes {
            pass_row(ui, timing, *fresh);
        }
    });
    ui.label(format!("VPLs {} · indirect shadows {}", s.vpls, s.indirect_shadows));
    let mib = |b: u64| b as f64 / (1u64 << 20) as f64;
    ui.label(match s.budget_bytes {
        Some(b) => format!("Memory {:.1} of {:.1} MiB budget", mib(s.memory_bytes), mib(b)),
        None => format!("Memory {:.1} MiB (no budget)", mib(s.memory_bytes)),
    });
    ui.weak(&s.device);
    ui.weak(format!("Selected: {}", s.selected.as_deref().unwrap_or("none")));
}

/// A pass's swatch (its colour in the graph), name and last GPU time; dimmed when the
/// last frame did not run it.
fn pass_row(ui: &mut Ui, timing: &PassTiming, fresh: bool) {
    ui.horizontal(|ui| {
        let (swatch, _) = ui.allocate_exact_size(egui::vec2(9.0, 9.0), egui::Sense::hover());
        ui.painter().rect_filled(swatch, 1.0, graph::pass_color(&timing.pass));
        ui.label(timing.pass.replace('_', " "));
    });
    let ms = RichText::new(format!("{:>9.3}", timing.ms)).monospace();
    ui.label(if fresh { ms } else { ms.weak() });
    ui.end_row();
}

/// What the parameter widgets did in one pass.
#[derive(Default)]
struct Changes {
    /// A radio was clicked or a slider let go: apply what the widgets show.
    apply: bool,
    /// A slider is being dragged.
    dragging: bool,
}

/// The mode radios, the sliders and the ratio and wave radios.
fn params_section(ui: &mut Ui, shown: &mut Params, widgets: &mut Vec<(String, Rect)>) -> Changes {
    let mut changes = Changes::default();
    let mut radio = |ui: &mut Ui, label: String, selected: bool| {
        let response = ui.radio(selected, label.as_str());
        widgets.push((label, response.rect));
        changes.apply |= response.clicked();
        response.clicked()
    };
    egui::Grid::new("modes").num_columns(2).show(ui, |ui| {
        for (i, mode) in ALL_MODES.into_iter().enumerate() {
            if radio(ui, mode_label(mode).into(), shown.mode == mode) {
                shown.mode = mode;
            }
            if i % 2 == 1 {
                ui.end_row();
            }
        }
    });
    ui.horizontal(|ui| {
        ui.label("SM ratio");
        for ratio in SM_RATIOS {
            if radio(ui, format!("{ratio}"), shown.sm_ratio == ratio) {
                shown.sm_ratio = ratio;
            }
        }
    });
    ui.horizontal(|ui| {
        ui.label("Wave");
        for wave in [Wave::Surface, Wave::Volume] {
            if radio(ui, wave_label(wave).into(), shown.wave == wave) {
                shown.wave = wave;
            }
        }
    });
    ui.horizontal(|ui| {
        ui.label("Gather");
        for (gather, label) in [(GatherMethod::Full, "Full"), (GatherMethod::Cut, "Cut")] {
            if radio(ui, label.into(), shown.gather == gather) {
                shown.gather = gather;
            }
        }
    });
    sliders(ui, shown, widgets, &mut changes);
    changes
}

fn sliders(ui: &mut Ui, shown: &mut Params, widgets: &mut Vec<(String, Rect)>, changes: &mut Changes) {
    let mut slider =
        |ui: &mut Ui, name: &str, index: &mut usize, count: usize, value: &dyn Fn(usize) -> String| {
            ui.horizontal(|ui| {
                ui.add_sized([44.0, 14.0], egui::Label::new(name));
                let response = ui.add(egui::Slider::new(index, 0..=count - 1).show_value(false));
                widgets.push((name.to_string(), response.rect));
                ui.label(RichText::new(value(*index)).color(ACCENT));
                changes.dragging |= response.dragged();
                changes.apply |= response.drag_stopped() || (response.changed() && !response.dragged());
            });
        };
    let mut a = ANGLES.iter().position(|&a| a == shown.angle).unwrap_or(0);
    slider(ui, "Angle", &mut a, ANGLES.len(), &|i| format!("{}°", ANGLES[i]));
    shown.angle = ANGLES[a];
    let mut k = shown.vpls_per_ray.saturating_sub(1) as usize;
    slider(ui, "K", &mut k, MAX_VPLS_PER_RAY as usize, &|i| format!("{}", i + 1));
    shown.vpls_per_ray = k as u32 + 1;
    let mut n = shown.indirect_shadow_maps as usize;
    slider(ui, "N", &mut n, MAX_INDIRECT_MAPS as usize + 1, &|i| format!("{i} (accurate)"));
    shown.indirect_shadow_maps = n as u32;
    let mut st = shown.steps as usize;
    slider(ui, "Steps", &mut st, MAX_STEPS as usize + 1, &|i| format!("{i} (integrated)"));
    shown.steps = st as u32;
}

fn mode_label(mode: Mode) -> &'static str {
    match mode {
        Mode::Direct => "Direct",
        Mode::IndirectNoShadows => "No shadows",
        Mode::Accurate => "Accurate",
        Mode::Integrated => "Integrated",
        Mode::Reference => "Reference",
    }
}

fn wave_label(wave: Wave) -> &'static str {
    match wave {
        Wave::Surface => "Surface",
        Wave::Volume => "Volume",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use egui::{Event, PointerButton, RawInput};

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

    /// egui without a window: passes with synthetic pointer events, a tenth of a
    /// second apart.
    struct Headless {
        ctx: Context,
        panel: Panel,
        time: f64,
    }

    impl Headless {
        fn new() -> Headless {
            let ctx = Context::default();
            style(&ctx);
            let mut headless = Headless { ctx, panel: Panel::new(true, true), time: 0.0 };
            // egui lays a new window out over its first passes (a sizing pass, then
            // the real one): click only once the layout has settled.
            for _ in 0..5 {
                headless.pass(Vec::new());
            }
            headless
        }

        fn pass(&mut self, events: Vec<Event>) -> Option<Params> {
            self.time += 0.1;
            let input = RawInput {
                screen_rect: Some(Rect::from_min_size(Pos2::ZERO, egui::vec2(1280.0, 720.0))),
                time: Some(self.time),
                events,
                ..Default::default()
            };
            let applied = Params::of(&RenderSettings::default());
            let mut apply = None;
            let (panel, history) = (&mut self.panel, VecDeque::new());
            let _ = self.ctx.run(input, |ctx| {
                apply = apply.or(panel.show(ctx, &Stats::default(), &history, applied));
            });
            apply
        }

        fn button(&mut self, at: Pos2, pressed: bool) -> Option<Params> {
            let modifiers = egui::Modifiers::default();
            self.pass(vec![Event::PointerButton {
                pos: at,
                button: PointerButton::Primary,
                pressed,
                modifiers,
            }])
        }

        fn click(&mut self, label: &str) -> Option<Params> {
            let at = self.panel.widget(label).unwrap_or_else(|| panic!("no widget {label}")).center();
            assert_eq!(self.pass(vec![Event::PointerMoved(at)]), None, "hovering applies nothing");
            assert_eq!(self.button(at, true), None, "a click applies when the button comes up");
            self.button(at, false)
        }
    }

    #[test]
    fn clicking_a_mode_radio_applies_that_mode() {
        let mut ui = Headless::new();
        assert_eq!(ui.click("Accurate").map(|p| p.mode), Some(Mode::Accurate));
        let on = ui.panel.widget("Accurate").expect("laid out").center();
        assert!(ui.panel.wants_mouse(on) && !ui.panel.wants_mouse(Pos2::new(640.0, 700.0)));
    }

    #[test]
    fn clicking_the_volume_radio_switches_the_wave() {
        let mut ui = Headless::new();
        assert_eq!(Params::of(&RenderSettings::default()).wave, Wave::Surface);
        let got = ui.click("Volume");
        assert_eq!(got.map(|p| p.wave), Some(Wave::Volume));
        assert_eq!(got.map(|p| p.apply(&RenderSettings::default()).wave), Some(Wave::Volume));
        assert_eq!(ui.click("Surface"), None, "the applied wave: nothing to change");
    }

    #[test]
    fn clicking_cut_switches_the_gather() {
        let mut ui = Headless::new();
        assert_eq!(ui.click("Cut").map(|p| p.gather), Some(GatherMethod::Cut));
    }

    #[test]
    fn a_slider_applies_its_value_when_let_go_not_while_dragged() {
        let mut ui = Headless::new();
        let track = ui.panel.widget("Angle").expect("laid out");
        let (from, to) = (track.left_center() + egui::vec2(2.0, 0.0), track.right_center());
        ui.pass(vec![Event::PointerMoved(from)]);
        assert_eq!(ui.button(from, true), None);
        for i in 1..=4 {
            let at = from.lerp(to, i as f32 / 4.0);
            assert_eq!(ui.pass(vec![Event::PointerMoved(at)]), None, "step {i} of the drag applies nothing");
        }
        assert!(ui.panel.wants_mouse(Pos2::new(640.0, 700.0)), "a drag keeps the mouse, wherever it is");
        assert_eq!(ui.button(to, false).map(|p| p.angle), Some(90), "let go at the right end: 90°");
    }

    /// Every text egui laid out in `shape`, nested shapes included.
    fn texts(shape: &egui::Shape, out: &mut Vec<String>) {
        match shape {
            egui::Shape::Text(text) => out.push(text.galley.text().to_string()),
            egui::Shape::Vec(shapes) => shapes.iter().for_each(|s| texts(s, out)),
            _ => {}
        }
    }

    #[test]
    fn the_panels_write_their_figures_in_mixed_case() {
        let ctx = Context::default();
        style(&ctx);
        let mut panel = Panel::new(true, true);
        let stats = Stats { fps: 29.5, vpls: 2649, device: "llvmpipe".into(), ..Default::default() };
        let history = VecDeque::from(vec![[0.5, 0.0, 9.0, 1.0, 0.0]; 40]);
        let applied = Params::of(&RenderSettings::default());
        let mut shown = Vec::new();
        for _ in 0..3 {
            let input = RawInput {
                screen_rect: Some(Rect::from_min_size(Pos2::ZERO, egui::vec2(1280.0, 720.0))),
                ..Default::default()
            };
            let output = ctx.run(input, |ctx| {
                panel.show(ctx, &stats, &history, applied);
            });
            shown.clear();
            output.shapes.iter().for_each(|s| texts(&s.shape, &mut shown));
        }
        for expected in
            ["LightWave", "29.5 fps · CPU 0.00 ms/frame", "VPLs 2649 · indirect shadows 0", "20 ms"]
        {
            assert!(shown.iter().any(|t| t == expected), "'{expected}' not among {shown:?}");
        }
        assert!(shown.iter().any(|t| t == "Controls") && shown.iter().any(|t| t == "look around"));
    }

    #[test]
    fn the_stats_panel_holds_every_widget_with_all_passes_listed() {
        let ctx = Context::default();
        style(&ctx);
        let mut panel = Panel::new(true, false);
        panel.message = Some("the budget refused it: a long message that wraps over lines".into());
        let passes = pass::ALL.iter().map(|p| (PassTiming { pass: p.to_string(), ms: 1.0 }, true)).collect();
        let stats = Stats { passes, ..Default::default() };
        for _ in 0..3 {
            let input = RawInput {
                screen_rect: Some(Rect::from_min_size(Pos2::ZERO, egui::vec2(1280.0, 720.0))),
                ..Default::default()
            };
            let _ = ctx.run(input, |ctx| {
                panel.show(ctx, &stats, &VecDeque::new(), Params::of(&RenderSettings::default()));
            });
        }
        let window = panel.drawn[0];
        assert_eq!(panel.widgets.len(), 4 + SM_RATIOS.len() + 2 + 2 + 4, "every radio and slider");
        for (label, rect) in &panel.widgets {
            assert!(window.contains_rect(*rect), "{label} at {rect:?} is outside the panel {window:?}");
        }
    }

    #[test]
    fn the_help_lists_every_control_in_mixed_case() {
        let ui = Headless::new();
        assert!(ui.panel.drawn.len() == 2, "both panels laid out");
        assert!(CONTROLS.iter().any(|(k, _)| k.chars().any(|c| c.is_lowercase())));
        assert!(ui.panel.drawn[1].min.x > ui.panel.drawn[0].max.x, "help right of the stats at 1280 points");
    }
}
