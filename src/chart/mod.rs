//! Line charts as PNG: plotters draws the grid, the lines, the markers and the text (the
//! title, the tick labels and the legend) in DejaVu Sans ([`text`]).
//!
//! Every chart is [`PLOT_WIDTH`]×[`PLOT_HEIGHT`] pixels: the title on top, the legend in
//! one row at the bottom (outside the data, so it never hides a point). A log y axis plots
//! log10(y) on a linear axis and labels the ticks with the original values.
pub mod text;

use image::RgbaImage;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use std::path::Path;
use text as plot_text;

pub const PLOT_WIDTH: u32 = 800;
pub const PLOT_HEIGHT: u32 = 500;

/// Margins around the plotting area: room for the title, tick labels and axis labels.
const TOP: u32 = 48;
const BOTTOM: u32 = 84;
const LEFT: u32 = 72;
const RIGHT: u32 = 24;

pub const MEASURED: [u8; 3] = [31, 119, 180];
pub const THESIS: [u8; 3] = [255, 127, 14];
const GRID: RGBColor = RGBColor(225, 225, 225);
/// Text sizes in pixels: the title, and everything else.
const TITLE_SIZE: f64 = 22.0;
const LABEL_SIZE: f64 = 15.0;

/// One line of a chart.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub color: [u8; 3],
    /// Drawn dashed (the thesis's curve, a fit) rather than solid (what was measured).
    pub dashed: bool,
    /// A marker on every point (squares when dashed, dots when solid).
    pub markers: bool,
    /// (x, y), drawn in x order.
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// What this device measured: solid, with dots.
    pub fn measured_here(points: Vec<(f64, f64)>) -> Series {
        Series { name: "Measured here".into(), color: MEASURED, dashed: false, markers: true, points }
    }
}

#[derive(Clone, Debug)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub log_y: bool,
    /// Tick labels for x; `None`: a tick at every distinct x of the data.
    pub x_ticks: Option<Vec<(f64, String)>>,
}

/// The chart's pixels.
pub fn render(chart: &Chart) -> Result<RgbaImage, String> {
    let mut rgb = vec![255u8; (PLOT_WIDTH * PLOT_HEIGHT * 3) as usize];
    let frame = Frame::of(chart);
    draw(chart, &frame, &mut rgb).map_err(|e| format!("plotting: {e}"))?;
    let image = image::RgbImage::from_raw(PLOT_WIDTH, PLOT_HEIGHT, rgb).expect("w*h*3 bytes");
    Ok(image::DynamicImage::ImageRgb8(image).to_rgba8())
}

/// Renders `chart` and writes it as a PNG.
pub fn write_png(chart: &Chart, path: &Path) -> Result<(), String> {
    let image = render(chart)?;
    image.save(path).map_err(|e| format!("writing {}: {e}", path.display()))
}

/// The data ranges (in plotted units: log10 for a log axis) and the ticks.
struct Frame {
    x: (f64, f64),
    y: (f64, f64),
    x_ticks: Vec<(f64, String)>,
    /// (plotted y, label).
    y_ticks: Vec<(f64, String)>,
}

impl Frame {
    fn of(chart: &Chart) -> Frame {
        let points = || chart.series.iter().flat_map(|s| s.points.iter().copied());
        let (x_min, x_max) = min_max(points().map(|p| p.0));
        let (y_min, y_max) = min_max(points().map(|p| p.1));
        let x_ticks = chart.x_ticks.clone().unwrap_or_else(|| data_ticks(chart));
        let pad = ((x_max - x_min) * 0.05).max(0.5);
        let (y, y_ticks) = if chart.log_y { log_ticks(y_min, y_max) } else { linear_ticks(y_max) };
        Frame { x: (x_min - pad, x_max + pad), y, x_ticks, y_ticks }
    }

    /// A data point in plotted units.
    fn at(&self, log_y: bool, (x, y): (f64, f64)) -> (f64, f64) {
        (x, if log_y { y.max(1e-9).log10() } else { y })
    }
}

fn min_max(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo.is_finite() {
        (lo, hi)
    } else {
        (0.0, 1.0)
    }
}

/// A tick at each distinct x of the first series (what was measured): other series may
/// sit at nearby x (the thesis's vertex counts), whose labels would overprint.
fn data_ticks(chart: &Chart) -> Vec<(f64, String)> {
    let mut xs: Vec<f64> =
        chart.series.first().map(|s| s.points.iter().map(|p| p.0).collect()).unwrap_or_default();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    xs.into_iter().map(|x| (x, tick_label(x))).collect()
}

/// From 0 to a round number above `max`, in 1, 2 or 5 × 10^k steps.
fn linear_ticks(max: f64) -> ((f64, f64), Vec<(f64, String)>) {
    let max = if max > 0.0 { max } else { 1.0 };
    let raw = max / 5.0;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * magnitude).find(|s| *s >= raw).unwrap_or(raw);
    let top = (max * 1.1 / step).ceil() * step;
    let count = (top / step).round() as usize;
    let ticks = (0..=count).map(|i| i as f64 * step).map(|v| (v, tick_label(v))).collect();
    ((0.0, top), ticks)
}

/// Whole decades around [min, max], with 2× and 5× ticks when they span few decades.
fn log_ticks(min: f64, max: f64) -> ((f64, f64), Vec<(f64, String)>) {
    let lo = min.max(1e-6).log10().floor();
    let hi = max.max(1e-6).log10().ceil().max(lo + 1.0);
    let mut ticks = Vec::new();
    for decade in lo as i32..=hi as i32 {
        let base = 10f64.powi(decade);
        let multiples: &[f64] = if hi - lo <= 2.0 { &[1.0, 2.0, 5.0] } else { &[1.0] };
        for m in multiples {
            let v = base * m;
            if v.log10() <= hi + 1e-9 {
                ticks.push((v.log10(), tick_label(v)));
            }
        }
    }
    ((lo, hi), ticks)
}

/// A short label: whole numbers without decimals.
pub fn tick_label(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{v:.0}")
    } else if v.abs() < 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.1}")
    }
}

fn draw(chart: &Chart, frame: &Frame, rgb: &mut [u8]) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::with_buffer(rgb, (PLOT_WIDTH, PLOT_HEIGHT)).into_drawing_area();
    root.fill(&WHITE)?;
    let area = root.margin(TOP, BOTTOM, LEFT, RIGHT);
    let mut plot = ChartBuilder::on(&area).build_cartesian_2d(frame.x.0..frame.x.1, frame.y.0..frame.y.1)?;
    let (x0, x1, y0, y1) = (frame.x.0, frame.x.1, frame.y.0, frame.y.1);
    for (y, _) in &frame.y_ticks {
        plot.draw_series(LineSeries::new([(x0, *y), (x1, *y)], GRID))?;
    }
    for (x, _) in &frame.x_ticks {
        plot.draw_series(LineSeries::new([(*x, y0), (*x, y1)], GRID))?;
    }
    plot.draw_series(LineSeries::new([(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)], BLACK))?;
    // Last to first, so that the first series (what was measured) lies on top.
    for s in chart.series.iter().rev() {
        draw_series(&mut plot, chart.log_y, frame, s)?;
    }
    draw_legend(&root, chart)?;
    // The text: title, axis labels, ticks.
    let (w, h) = (PLOT_WIDTH as i32, PLOT_HEIGHT as i32);
    let (left, top, bottom) = (LEFT as i32, TOP as i32, h - BOTTOM as i32);
    root.draw_text(&chart.title, &plot_text::style(TITLE_SIZE, HPos::Center, VPos::Top), (w / 2, 10))?;
    let label = |h, v| plot_text::style(LABEL_SIZE, h, v);
    root.draw_text(&chart.y_label, &label(HPos::Left, VPos::Bottom), (8, top - 6))?;
    root.draw_text(&chart.x_label, &label(HPos::Center, VPos::Top), (w / 2, bottom + 30))?;
    for (x, text) in &frame.x_ticks {
        let px = plot.backend_coord(&(*x, y0)).0;
        root.draw_text(text, &label(HPos::Center, VPos::Top), (px, bottom + 7))?;
    }
    for (y, text) in &frame.y_ticks {
        let py = plot.backend_coord(&(x0, *y)).1;
        root.draw_text(text, &label(HPos::Right, VPos::Center), (left - 6, py))?;
    }
    root.present()?;
    Ok(())
}

type Plot<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn draw_series(
    plot: &mut Plot,
    log_y: bool,
    frame: &Frame,
    s: &Series,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut points: Vec<(f64, f64)> = s.points.iter().map(|&p| frame.at(log_y, p)).collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    let color = RGBColor(s.color[0], s.color[1], s.color[2]);
    if s.dashed {
        plot.draw_series(DashedLineSeries::new(points.clone(), 8, 5, color.stroke_width(2)))?;
    } else {
        plot.draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))?;
    }
    if s.markers && s.dashed {
        plot.draw_series(
            points.iter().map(|&p| EmptyElement::at(p) + Rectangle::new([(-3, -3), (3, 3)], color.filled())),
        )?;
    } else if s.markers {
        plot.draw_series(points.iter().map(|&p| Circle::new(p, 4, color.filled())))?;
    }
    Ok(())
}

/// The legend: a swatch and the series' name per entry, in one centred row at the bottom.
fn draw_legend(
    root: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    chart: &Chart,
) -> Result<(), Box<dyn std::error::Error>> {
    const SWATCH: i32 = 24;
    const GAP: i32 = 28;
    let style = plot_text::style(LABEL_SIZE, HPos::Left, VPos::Center);
    let widths: Vec<i32> =
        chart.series.iter().map(|s| SWATCH + 6 + plot_text::size(&s.name, &style).0).collect();
    let total = widths.iter().sum::<i32>() + GAP * (widths.len() as i32 - 1).max(0);
    let mut x = (PLOT_WIDTH as i32 - total).max(0) / 2;
    let y = PLOT_HEIGHT as i32 - 18;
    for (s, w) in chart.series.iter().zip(&widths) {
        let color = RGBColor(s.color[0], s.color[1], s.color[2]);
        root.draw(&PathElement::new(vec![(x, y), (x + SWATCH, y)], color.stroke_width(2)))?;
        root.draw_text(&s.name, &style, (x + SWATCH + 6, y))?;
        x += w + GAP;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart(log_y: bool) -> Chart {
        Chart {
            title: "Test".into(),
            x_label: "x".into(),
            y_label: "FPS".into(),
            series: vec![
                Series {
                    name: "Measured".into(),
                    color: MEASURED,
                    dashed: false,
                    markers: true,
                    points: vec![(1.0, 3.0), (2.0, 30.0)],
                },
                Series {
                    name: "Thesis".into(),
                    color: THESIS,
                    dashed: true,
                    markers: true,
                    points: vec![(1.0, 3.0), (2.0, 300.0)],
                },
            ],
            log_y,
            x_ticks: None,
        }
    }

    #[test]
    fn charts_have_the_documented_size_and_ink() {
        for log_y in [false, true] {
            let image = render(&chart(log_y)).unwrap();
            assert_eq!(image.dimensions(), (PLOT_WIDTH, PLOT_HEIGHT));
            let blue = image.pixels().filter(|p| p.0[..3] == MEASURED).count();
            assert!(blue > 50, "the measured line is drawn ({blue} pixels)");
        }
    }

    #[test]
    fn ticks_are_round() {
        let ((lo, hi), ticks) = linear_ticks(55.0);
        assert_eq!((lo, hi), (0.0, 80.0));
        assert_eq!(ticks.iter().map(|t| t.1.as_str()).collect::<Vec<_>>(), ["0", "20", "40", "60", "80"]);
        let ((lo, hi), ticks) = log_ticks(1.0, 502.0);
        assert_eq!((lo, hi), (0.0, 3.0));
        assert_eq!(ticks.len(), 4);
        assert_eq!(tick_label(0.25), "0.25");
    }
}
