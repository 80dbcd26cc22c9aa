//! The plots' text: DejaVu Sans (`assets/DejaVuSans.ttf`, its licence beside it in
//! `assets/DejaVuSans-LICENSE`), compiled into the binary and handed to plotters'
//! ab_glyph renderer, so that no system font is needed. The picture grids' labels
//! (`compare`'s grids) are written with it too.
use image::{Rgba, RgbaImage};
use plotters::prelude::{BitMapBackend, IntoDrawingArea};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, IntoFont, TextStyle};
use std::sync::Once;

/// The grids' background, behind the pictures' labels.
pub const GRID_BACKGROUND: Rgba<u8> = Rgba([24, 24, 24, 255]);

/// The family name the font is registered under.
const FAMILY: &str = "sans-serif";
static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Registers the font with plotters (once per process).
fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if plotters::style::register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS).is_err() {
            panic!("assets/DejaVuSans.ttf is not a font ab_glyph reads");
        }
    });
}

/// Black text of `size` pixels (plotters' size: about the line height), anchored at
/// (`h`, `v`) of its box.
pub fn style(size: f64, h: HPos, v: VPos) -> TextStyle<'static> {
    register();
    (FAMILY, size).into_font().color(&plotters::style::BLACK).pos(Pos::new(h, v))
}

/// Width and height in pixels of `text` in `style`.
pub fn size(text: &str, style: &TextStyle) -> (i32, i32) {
    register();
    style.font.box_size(text).map(|(w, h)| (w as i32, h as i32)).unwrap_or((0, 0))
}

/// A `width`×`height` band of the grids' background with `text` in white, left-aligned
/// and vertically centred at `size` pixels: a picture's label in a grid.
pub fn label_band(width: u32, height: u32, text: &str, size: f64) -> RgbaImage {
    register();
    let [r, g, b, _] = GRID_BACKGROUND.0;
    let mut rgb: Vec<u8> = [r, g, b].repeat((width * height) as usize);
    {
        let area = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        let white = plotters::style::WHITE;
        let style = (FAMILY, size).into_font().color(&white).pos(Pos::new(HPos::Left, VPos::Center));
        let at = ((size / 3.0).round() as i32, height as i32 / 2);
        if let Err(e) = area.draw_text(text, &style, at).and_then(|()| area.present()) {
            log::warn!("label '{text}' left out: {e}");
        }
    }
    let rgba = rgb.chunks_exact(3).flat_map(|p| [p[0], p[1], p[2], 255]).collect();
    RgbaImage::from_raw(width, height, rgba).expect("width × height pixels")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_label_band_has_white_text_on_the_background_and_nothing_else() {
        let band = label_band(200, 16, "Accurate N=20 (mixed case, [brackets]!)", 11.0);
        let is = |p: &Rgba<u8>, c: [u8; 3]| p.0[..3] == c;
        let inked = band.pixels().filter(|p| !is(p, [24, 24, 24])).count();
        assert!(inked > 200, "{inked} pixels of text");
        assert!(band.pixels().any(|p| is(p, [255, 255, 255])), "some pixels wholly inside glyphs");
        assert!(band.pixels().all(|p| p.0[0] == p.0[1] && p.0[1] == p.0[2]), "grey only: white over grey");
        // The text starts near the left edge and ends well before the right one.
        let last_inked_column =
            (0..200).rev().find(|&x| (0..16).any(|y| !is(band.get_pixel(x, y), [24, 24, 24])));
        assert!(last_inked_column.is_some_and(|x| x > 100 && x < 199), "{last_inked_column:?}");
    }
}
