//! The frame-time graph: the GPU milliseconds of each of the last few hundred frames,
//! one column per frame with the passes stacked in recording order, under a scale line
//! at a round number of milliseconds. Drawn with egui's painter, so it costs no texture.
use super::measures::HISTORY_FRAMES;
use crate::lightwave::renderer::pass;
use egui::{Align2, Color32, FontId, Rect, Sense, Stroke, Ui, Vec2};
use std::collections::VecDeque;

/// One colour per pass, in `pass::ALL`'s order; also the swatches of the pass list.
pub const PASS_COLORS: [Color32; pass::ALL.len()] = [
    Color32::from_rgb(250, 190, 70),  // direct shadow map
    Color32::from_rgb(230, 110, 90),  // indirect shadow maps
    Color32::from_rgb(90, 160, 240),  // gather
    Color32::from_rgb(120, 210, 130), // final
    Color32::from_rgb(190, 150, 230), // readback
];

/// The graph's height in points.
const HEIGHT: f32 = 56.0;

/// The colour of pass `name` (grey for a pass the renderer does not list).
pub fn pass_color(name: &str) -> Color32 {
    pass::ALL.iter().position(|&p| p == name).map_or(Color32::GRAY, |i| PASS_COLORS[i])
}

/// Draws the graph across the panel's width.
pub fn draw(ui: &mut Ui, history: &VecDeque<[f32; pass::ALL.len()]>) {
    let width = ui.available_width();
    let (rect, _) = ui.allocate_exact_size(Vec2::new(width, HEIGHT), Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, Color32::from_black_alpha(120));
    let top = scale_ms(typical_tallest(history));
    let column = rect.width() / HISTORY_FRAMES as f32;
    // The newest frame is at the right edge; a history not yet full starts further right.
    let first_x = rect.right() - history.len() as f32 * column;
    for (i, frame) in history.iter().enumerate() {
        let x = first_x + i as f32 * column;
        let mut y = rect.bottom();
        for (ms, color) in frame.iter().zip(PASS_COLORS) {
            // A spike above the scale is cut at the top (it still shows as a full column).
            let h = (ms / top * rect.height()).min(y - rect.top());
            if h > 0.0 {
                painter.rect_filled(Rect::from_x_y_ranges(x..=x + column.max(1.0), y - h..=y), 0.0, color);
                y -= h;
            }
        }
    }
    let line = Stroke::new(1.0, Color32::from_white_alpha(90));
    painter.line_segment([rect.left_top(), rect.right_top()], line);
    let label = format!("{} ms", round_label(top));
    let text = ui.visuals().text_color();
    painter.text(
        rect.left_top() + Vec2::new(3.0, 2.0),
        Align2::LEFT_TOP,
        label,
        FontId::proportional(10.0),
        text,
    );
}

/// The tallest frame but for the odd spike (the 98th percentile of the frames' totals),
/// so that one slow frame (the first, a rebuild) does not flatten all the others.
fn typical_tallest(history: &VecDeque<[f32; pass::ALL.len()]>) -> f32 {
    let mut totals: Vec<f32> = history.iter().map(|f| f.iter().sum()).collect();
    totals.sort_by(f32::total_cmp);
    totals.get((totals.len() as f32 * 0.98) as usize).or(totals.last()).copied().unwrap_or(0.0)
}

/// The graph's top: the smallest 1, 2 or 5 × 10ⁿ ms at or above the tallest frame, so
/// the scale line reads as a round number and steps rarely.
pub fn scale_ms(tallest: f32) -> f32 {
    if tallest.is_nan() || tallest <= 0.0 {
        return 1.0;
    }
    let decade = 10f32.powf(tallest.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * decade)
        .find(|&top| top >= tallest * 0.999_9)
        .unwrap_or(10.0 * decade)
}

/// A scale value without trailing zeros (0.5, 2, 50).
fn round_label(ms: f32) -> String {
    let text = format!("{ms:.3}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_is_the_next_round_number() {
        let cases = [(0.0, 1.0), (0.3, 0.5), (1.0, 1.0), (1.2, 2.0), (4.9, 5.0), (7.0, 10.0), (230.0, 500.0)];
        for (tallest, top) in cases {
            assert!((scale_ms(tallest) - top).abs() < 1e-4 * top, "{tallest} ms: {}", scale_ms(tallest));
        }
        assert_eq!((round_label(0.5), round_label(20.0)), ("0.5".to_string(), "20".to_string()));
    }

    #[test]
    fn one_spike_does_not_set_the_scale() {
        let mut history: VecDeque<_> =
            (0..100).map(|i| [0.0, 0.0, 3.0 + (i % 7) as f32 * 0.1, 0.5, 0.0]).collect();
        history[10] = [0.0, 0.0, 480.0, 0.5, 0.0];
        assert_eq!(scale_ms(typical_tallest(&history)), 5.0, "4.1 ms frames and one of 480 ms");
        assert_eq!(typical_tallest(&VecDeque::new()), 0.0);
    }

    #[test]
    fn every_pass_has_its_own_colour() {
        for (i, a) in PASS_COLORS.iter().enumerate() {
            assert!(PASS_COLORS[i + 1..].iter().all(|b| b != a));
        }
        assert_eq!(pass_color(pass::GATHER), PASS_COLORS[2]);
    }
}
