//! Line charts as PNG: plotters draws the grid, the lines and the markers; our 5×7 bitmap
//! font ([`super::super::font`]) writes the title, the tick labels and the legend (plotters
//! is built without a font backend, so it never draws text itself).
//!
//! Every chart is [`PLOT_WIDTH`]×[`PLOT_HEIGHT`] pixels: the title on top, the legend in
//! one row at the bottom (outside the data, so it never hides a point). A log y axis plots
//! log10(y) on a linear axis and labels the ticks with the original values.
use crate::app::font::{draw_text, text_size};
use image::{Rgba, RgbaImage};
use plotters::prelude::*;
use std::path::Path;

pub const PLOT_WIDTH: u32 = 800;
pub const PLOT_HEIGHT: u32 = 500;

/// Margins around the plotting area: room for the title, tick labels and axis labels.
const TOP: u32 = 48;
const BOTTOM: u32 = 84;
const LEFT: u32 = 72;
const RIGHT: u32 = 24;

pub const MEASURED: [u8; 3] = [31, 119, 180];
pub const SEED: [u8; 3] = [255, 127, 14];
const GRID: RGBColor = RGBColor(225, 225, 225);
const INK: Rgba<u8> = Rgba([0, 0, 0, 255]);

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
        Series { name: "MEASURED HERE".into(), color: MEASURED, dashed: false, markers: true, points }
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
    let labels = draw_graphics(chart, &frame, &mut rgb).map_err(|e| format!("plotting: {e}"))?;
    let image = image::RgbImage::from_raw(PLOT_WIDTH, PLOT_HEIGHT, rgb).expect("w*h*3 bytes");
    let mut image = image::DynamicImage::ImageRgb8(image).to_rgba8();
    draw_labels(&mut image, chart, &labels);
    Ok(image)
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

/// Where the text goes, in pixels, once plotters is done.
struct Labels {
    x_ticks: Vec<(i32, String)>,
    y_ticks: Vec<(i32, String)>,
    /// Top-left of each legend entry's text.
    legend: Vec<(i32, i32)>,
}

fn draw_graphics(chart: &Chart, frame: &Frame, rgb: &mut [u8]) -> Result<Labels, Box<dyn std::error::Error>> {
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
    let legend = draw_legend(&root, chart)?;
    let x_ticks = frame.x_ticks.iter().map(|(x, l)| (plot.backend_coord(&(*x, y0)).0, l.clone())).collect();
    let y_ticks = frame.y_ticks.iter().map(|(y, l)| (plot.backend_coord(&(x0, *y)).1, l.clone())).collect();
    root.present()?;
    Ok(Labels { x_ticks, y_ticks, legend })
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

/// The legend's swatches, in one centred row at the bottom; returns where each name goes.
fn draw_legend(
    root: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    chart: &Chart,
) -> Result<Vec<(i32, i32)>, Box<dyn std::error::Error>> {
    const SWATCH: i32 = 24;
    const GAP: i32 = 28;
    let widths: Vec<i32> = chart.series.iter().map(|s| SWATCH + 6 + text_size(&s.name, 1).0 as i32).collect();
    let total = widths.iter().sum::<i32>() + GAP * (widths.len() as i32 - 1).max(0);
    let mut x = (PLOT_WIDTH as i32 - total).max(0) / 2;
    let y = PLOT_HEIGHT as i32 - 22;
    let mut spots = Vec::new();
    for (s, w) in chart.series.iter().zip(&widths) {
        let color = RGBColor(s.color[0], s.color[1], s.color[2]);
        root.draw(&PathElement::new(vec![(x, y + 3), (x + SWATCH, y + 3)], color.stroke_width(2)))?;
        spots.push((x + SWATCH + 6, y));
        x += w + GAP;
    }
    Ok(spots)
}

fn draw_labels(image: &mut RgbaImage, chart: &Chart, labels: &Labels) {
    let (title_w, _) = text_size(&chart.title, 2);
    draw_text(image, PLOT_WIDTH.saturating_sub(title_w) / 2, 12, &chart.title, 2, INK);
    draw_text(image, 8, TOP - 14, &chart.y_label, 1, INK);
    let (xl_w, _) = text_size(&chart.x_label, 1);
    let axis_y = PLOT_HEIGHT - BOTTOM;
    draw_text(image, (PLOT_WIDTH.saturating_sub(xl_w)) / 2, axis_y + 26, &chart.x_label, 1, INK);
    for (x, label) in &labels.x_ticks {
        let (w, _) = text_size(label, 1);
        draw_text(image, (*x - w as i32 / 2).max(0) as u32, axis_y + 8, label, 1, INK);
    }
    for (y, label) in &labels.y_ticks {
        let (w, _) = text_size(label, 1);
        draw_text(image, LEFT.saturating_sub(w + 6), (*y - 3).max(0) as u32, label, 1, INK);
    }
    for (s, (x, y)) in chart.series.iter().zip(&labels.legend) {
        draw_text(image, *x as u32, *y as u32, &s.name, 1, INK);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart(log_y: bool) -> Chart {
        Chart {
            title: "TEST".into(),
            x_label: "X".into(),
            y_label: "FPS".into(),
            series: vec![
                Series {
                    name: "MEASURED".into(),
                    color: MEASURED,
                    dashed: false,
                    markers: true,
                    points: vec![(1.0, 3.0), (2.0, 30.0)],
                },
                Series {
                    name: "SEED".into(),
                    color: SEED,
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
