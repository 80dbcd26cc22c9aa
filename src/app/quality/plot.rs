//! The cost-versus-error scatter plot of `lightwave compare`: two panels (image FLIP and
//! per-vertex relative RMSE) against the cost per frame on a log axis. plotters draws
//! the marks in pixel coordinates and the text in DejaVu Sans ([`crate::chart::text`]).
use crate::chart::text as plot_text;
use image::{RgbImage, RgbaImage};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

/// Which curve a point belongs to (one colour each).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    Baseline,
    Accurate,
    Integrated,
    ClusteredAccurate,
    ClusteredIntegrated,
    Reference,
}

impl Family {
    const ALL: [Family; 6] = [
        Family::Baseline,
        Family::Accurate,
        Family::Integrated,
        Family::ClusteredAccurate,
        Family::ClusteredIntegrated,
        Family::Reference,
    ];
    fn color(self) -> (u8, u8, u8) {
        match self {
            Family::Baseline => (128, 128, 128),
            Family::Accurate => (31, 100, 200),
            Family::Integrated => (235, 130, 20),
            Family::ClusteredAccurate => (20, 160, 120),
            Family::ClusteredIntegrated => (200, 40, 90),
            Family::Reference => (0, 0, 0),
        }
    }
    fn name(self) -> &'static str {
        match self {
            Family::Baseline => "Direct / no shadows",
            Family::Accurate => "Accurate",
            Family::Integrated => "Integrated",
            Family::ClusteredAccurate => "Clustered accurate",
            Family::ClusteredIntegrated => "Clustered integrated",
            Family::Reference => "Reference (CPU)",
        }
    }
}

/// One mode on the plot.
#[derive(Clone, Debug)]
pub struct Point {
    /// A short tag drawn beside the mark (e.g. "A20").
    pub tag: String,
    pub family: Family,
    pub cost_ms: f64,
    pub flip: f64,
    pub vertex_error: f64,
}

const PANEL_W: u32 = 620;
const HEIGHT: u32 = 600;
const LEGEND_H: u32 = 60;
/// Plot area inside a panel: left, right, top, bottom margins.
const MARGINS: (u32, u32, u32, u32) = (70, 44, 40, 56);
/// Text size in pixels (plotters' size, about the line height).
const TEXT_SIZE: f64 = 17.0;

fn text_style(h: HPos, v: VPos) -> TextStyle<'static> {
    plot_text::style(TEXT_SIZE, h, v)
}

/// A tag's width and height in pixels.
fn tag_size(tag: &str) -> (i32, i32) {
    plot_text::size(tag, &text_style(HPos::Left, VPos::Top))
}

/// An axis: the data range drawn and its tick values.
struct Axis {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
    log: bool,
    /// Decimals of the tick labels.
    digits: usize,
}

impl Axis {
    /// Decades (and 2, 5 between them) around the positive values.
    fn log(values: impl Iterator<Item = f64> + Clone) -> Axis {
        let lo = values.clone().filter(|v| *v > 0.0).fold(f64::INFINITY, f64::min).max(1e-3);
        let hi = values.fold(0.0, f64::max).max(lo * 10.0);
        let (lo, hi) = (lo.log10().floor(), hi.log10().ceil());
        let ticks = (lo as i32..=hi as i32).map(|e| 10f64.powi(e)).collect();
        Axis { lo, hi, ticks, log: true, digits: 0 }
    }
    /// 0 to a round number above the values, five steps.
    fn linear(values: impl Iterator<Item = f64>) -> Axis {
        let max = values.fold(0.0, f64::max).max(1e-6);
        let step = nice_step(max / 5.0);
        let hi = (max / step).ceil() * step;
        Axis {
            lo: 0.0,
            hi,
            ticks: (0..=(hi / step).round() as i32).map(|i| i as f64 * step).collect(),
            log: false,
            digits: (-step.log10().floor()).max(0.0) as usize,
        }
    }
    /// Where `v` falls, 0..1 along the axis.
    fn fraction(&self, v: f64) -> f64 {
        let v = if self.log { v.max(1e-9).log10() } else { v };
        (v - self.lo) / (self.hi - self.lo)
    }
}

/// 1, 2 or 5 times a power of ten, at least `raw`.
fn nice_step(raw: f64) -> f64 {
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * p).find(|s| *s >= raw).unwrap_or(10.0 * p)
}

fn tick_text(v: f64, digits: usize) -> String {
    if v == 0.0 {
        "0".into()
    } else {
        format!("{v:.digits$}")
    }
}

/// A text's box in pixels: x, y, width, height.
type Rect = (i32, i32, i32, i32);

fn overlaps(a: Rect, b: Rect) -> bool {
    a.0 < b.0 + b.2 && b.0 < a.0 + a.2 && a.1 < b.1 + b.3 && b.1 < a.1 + a.3
}

/// Top-left corners for the tags beside their marks: per mark, the first of sixteen
/// positions around it that overlaps no tag placed yet and no mark (the first position
/// when all collide), so clustered points stay readable.
fn place_tags(marks: &[(i32, i32)], tags: &[String]) -> Vec<(i32, i32)> {
    let mark_boxes: Vec<Rect> = marks.iter().map(|&(x, y)| (x - 6, y - 6, 12, 12)).collect();
    let mut placed: Vec<Rect> = Vec::new();
    marks
        .iter()
        .zip(tags)
        .map(|(&(x, y), tag)| {
            let (w, h) = tag_size(tag);
            // Two rings of eight positions, the nearer first.
            let candidates: Vec<(i32, i32)> = [0, 16]
                .iter()
                .flat_map(|&r| {
                    [
                        (x + 8 + r, y - h - 2 - r),
                        (x + 8 + r, y + 4 + r),
                        (x - w - 8 - r, y - h - 2 - r),
                        (x - w - 8 - r, y + 4 + r),
                        (x + 10 + r, y - h / 2),
                        (x - w - 10 - r, y - h / 2),
                        (x - w / 2, y - h - 10 - r),
                        (x - w / 2, y + 10 + r),
                    ]
                })
                .collect();
            let free = |&(cx, cy): &(i32, i32)| {
                let r = (cx, cy, w, h);
                !placed.iter().chain(&mark_boxes).any(|o| overlaps(r, *o))
            };
            let (cx, cy) = candidates.iter().copied().find(free).unwrap_or(candidates[0]);
            placed.push((cx, cy, w, h));
            (cx, cy)
        })
        .collect()
}

/// A panel's plot area in image pixels and its two axes.
struct Panel {
    x0: i32,
    y0: i32,
    w: i32,
    h: i32,
    x: Axis,
    y: Axis,
}

impl Panel {
    fn new(index: u32, x: Axis, y: Axis) -> Panel {
        let (l, r, t, b) = MARGINS;
        Panel {
            x0: (index * PANEL_W + l) as i32,
            y0: (LEGEND_H + t) as i32,
            w: (PANEL_W - l - r) as i32,
            h: (HEIGHT - LEGEND_H - t - b) as i32,
            x,
            y,
        }
    }
    fn pixel(&self, x: f64, y: f64) -> (i32, i32) {
        let px = self.x0 + (self.x.fraction(x) * self.w as f64).round() as i32;
        let py = self.y0 + self.h - (self.y.fraction(y) * self.h as f64).round() as i32;
        (px, py)
    }
}

/// Which value of a point a panel plots.
type Metric = fn(&Point) -> f64;

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;
type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn rgb((r, g, b): (u8, u8, u8)) -> RGBColor {
    RGBColor(r, g, b)
}

/// The frame and the tick grid of one panel.
fn draw_axes(area: &Area, p: &Panel) -> DrawResult {
    let grid = RGBColor(225, 225, 225);
    for &t in &p.x.ticks {
        let (x, _) = p.pixel(t, p.y.ticks[0]);
        area.draw(&PathElement::new(vec![(x, p.y0), (x, p.y0 + p.h)], grid))?;
    }
    for &t in &p.y.ticks {
        let (_, y) = p.pixel(p.x.ticks[0], t);
        area.draw(&PathElement::new(vec![(p.x0, y), (p.x0 + p.w, y)], grid))?;
    }
    area.draw(&Rectangle::new([(p.x0, p.y0), (p.x0 + p.w, p.y0 + p.h)], BLACK))?;
    Ok(())
}

/// Each family's points, joined in order of cost, and their marks.
fn draw_points(area: &Area, p: &Panel, points: &[Point], value: Metric) -> DrawResult {
    for family in Family::ALL {
        let mut members: Vec<&Point> = points.iter().filter(|q| q.family == family).collect();
        members.sort_by(|a, b| a.cost_ms.total_cmp(&b.cost_ms));
        let color = rgb(family.color());
        let path: Vec<(i32, i32)> = members.iter().map(|q| p.pixel(q.cost_ms, value(q))).collect();
        if family != Family::Baseline && path.len() > 1 {
            area.draw(&PathElement::new(path.clone(), color.stroke_width(2)))?;
        }
        for c in path {
            area.draw(&Circle::new(c, 6, color.filled()))?;
        }
    }
    Ok(())
}

/// Draws the marks and the text with plotters into an RGB buffer.
fn draw_graphics(
    buffer: &mut [u8],
    panels: &[(Panel, Metric)],
    titles: [&str; 2],
    points: &[Point],
) -> DrawResult {
    let area = BitMapBackend::with_buffer(buffer, (2 * PANEL_W, HEIGHT)).into_drawing_area();
    area.fill(&WHITE)?;
    for (panel, value) in panels {
        draw_axes(&area, panel)?;
        draw_points(&area, panel, points, *value)?;
    }
    for (i, family) in Family::ALL.iter().enumerate() {
        let (x, y) = legend_position(i);
        area.draw(&Rectangle::new([(x, y), (x + 14, y + 14)], rgb(family.color()).filled()))?;
    }
    draw_labels(&area, panels, titles, points)?;
    area.present()?;
    Ok(())
}

/// Legend entries in three columns of two rows.
fn legend_position(i: usize) -> (i32, i32) {
    (20 + (i as i32 / 2) * 400, 10 + (i as i32 % 2) * 22)
}

/// Tick labels, titles, tags and the legend's names.
fn draw_labels(area: &Area, panels: &[(Panel, Metric)], titles: [&str; 2], points: &[Point]) -> DrawResult {
    let top_left = text_style(HPos::Left, VPos::Top);
    for ((p, value), title) in panels.iter().zip(titles) {
        area.draw_text(title, &text_style(HPos::Left, VPos::Bottom), (p.x0, p.y0 - 8))?;
        for &t in &p.x.ticks {
            let (x, _) = p.pixel(t, p.y.lo);
            area.draw_text(
                &tick_text(t, p.x.digits),
                &text_style(HPos::Center, VPos::Top),
                (x, p.y0 + p.h + 8),
            )?;
        }
        for &t in &p.y.ticks {
            let (_, y) = p.pixel(p.x.ticks[0], t);
            area.draw_text(&tick_text(t, p.y.digits), &text_style(HPos::Right, VPos::Center), (p.x0 - 6, y))?;
        }
        let axis = "ms per frame (log)";
        area.draw_text(axis, &text_style(HPos::Center, VPos::Top), (p.x0 + p.w / 2, p.y0 + p.h + 30))?;
        let marks: Vec<(i32, i32)> = points.iter().map(|q| p.pixel(q.cost_ms, value(q))).collect();
        let tags: Vec<String> = points.iter().map(|q| q.tag.clone()).collect();
        for ((x, y), tag) in place_tags(&marks, &tags).into_iter().zip(&tags) {
            area.draw_text(tag, &top_left, (x, y))?;
        }
    }
    for (i, family) in Family::ALL.iter().enumerate() {
        let (x, y) = legend_position(i);
        area.draw_text(family.name(), &text_style(HPos::Left, VPos::Center), (x + 22, y + 7))?;
    }
    Ok(())
}

/// The two-panel plot of `points`.
pub fn cost_error_plot(points: &[Point]) -> Result<RgbaImage, String> {
    let cost = || points.iter().map(|p| p.cost_ms);
    let flip = |p: &Point| p.flip;
    let vertex = |p: &Point| p.vertex_error;
    let panels = [
        (Panel::new(0, Axis::log(cost()), Axis::linear(points.iter().map(flip))), flip as Metric),
        (Panel::new(1, Axis::log(cost()), Axis::linear(points.iter().map(vertex))), vertex as Metric),
    ];
    let mut buffer = vec![0u8; (2 * PANEL_W * HEIGHT * 3) as usize];
    let titles = ["Image FLIP", "Per-vertex relative RMSE, indirect"];
    draw_graphics(&mut buffer, &panels, titles, points).map_err(|e| format!("drawing the plot: {e}"))?;
    let rgb_image = RgbImage::from_raw(2 * PANEL_W, HEIGHT, buffer).expect("w*h*3 bytes");
    Ok(image::DynamicImage::ImageRgb8(rgb_image).to_rgba8())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_cover_their_values() {
        let log = Axis::log([3.0, 150.0, 2500.0].into_iter());
        assert_eq!((log.lo, log.hi), (0.0, 4.0));
        assert_eq!(log.ticks, [1.0, 10.0, 100.0, 1000.0, 10000.0]);
        assert!((log.fraction(100.0) - 0.5).abs() < 1e-12);
        let lin = Axis::linear([0.0, 0.13, 0.41].into_iter());
        assert_eq!(lin.hi, 0.5);
        assert_eq!(lin.ticks.len(), 6);
        assert_eq!(lin.digits, 1);
        assert_eq!(tick_text(0.15, 2), "0.15");
        assert_eq!(tick_text(1000.0, 0), "1000");
        assert_eq!(Axis::linear([0.0, 0.16].into_iter()).digits, 2);
    }

    #[test]
    fn tags_of_nearby_marks_do_not_overlap() {
        let marks = [(100, 100), (104, 102), (98, 97)];
        let tags = ["A10".to_string(), "CA10".to_string(), "I2".to_string()];
        let at = place_tags(&marks, &tags);
        let rect = |i: usize| (at[i].0, at[i].1, tag_size(&tags[i]).0, tag_size(&tags[i]).1);
        for i in 0..3 {
            for j in 0..i {
                assert!(!overlaps(rect(i), rect(j)), "{i} and {j}: {at:?}");
            }
        }
    }

    #[test]
    fn the_plot_draws_every_family() {
        let points: Vec<Point> = Family::ALL
            .iter()
            .enumerate()
            .map(|(i, &family)| Point {
                tag: format!("P{i}"),
                family,
                cost_ms: 10.0 * (i + 1) as f64,
                flip: 0.1 * i as f64,
                vertex_error: 0.05 * i as f64,
            })
            .collect();
        let img = cost_error_plot(&points).unwrap();
        assert_eq!(img.dimensions(), (2 * PANEL_W, HEIGHT));
        for family in Family::ALL {
            let (r, g, b) = family.color();
            assert!(img.pixels().any(|p| p.0 == [r, g, b, 255]), "{family:?} drawn");
        }
    }
}
