//! The plots' text: DejaVu Sans (`assets/DejaVuSans.ttf`, its licence beside it in
//! `assets/DejaVuSans-LICENSE`), compiled into the binary and handed to plotters'
//! ab_glyph renderer, so that no system font is needed. (The viewer's overlay still
//! writes with the 5×7 bitmap font, `super::font`.)
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, IntoFont, TextStyle};
use std::sync::Once;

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
