//! The thesis's "Image Comparison": the same view in the four modes, as a labelled 2×2 grid.
use super::font;
use super::render::RenderedFrame;
use crate::lightwave::settings::{Mode, RenderSettings};
use image::{Rgba, RgbaImage};

/// The four panels, in reading order: direct; indirect without shadows; accurate with
/// 20 maps; integrated with 2 steps (the thesis's defaults). Everything else (size, wave,
/// shadow-map ratio, seed) comes from `base`.
pub fn grid_settings(base: &RenderSettings) -> Vec<RenderSettings> {
    let with = |mode, maps, steps| RenderSettings { mode, indirect_shadow_maps: maps, steps, ..base.clone() };
    vec![
        with(Mode::Direct, 0, 0),
        with(Mode::IndirectNoShadows, 0, 0),
        with(Mode::Accurate, 20, 0),
        with(Mode::Integrated, 0, 2),
    ]
}

/// A panel's label: the mode and its shadow count.
pub fn label(settings: &RenderSettings) -> String {
    match settings.mode {
        Mode::Direct => "DIRECT ONLY".into(),
        Mode::IndirectNoShadows => "INDIRECT, NO INDIRECT SHADOWS".into(),
        Mode::Accurate => format!(
            "ACCURATE: {} MAPS, {} SHADOWS",
            settings.indirect_shadow_maps,
            settings.num_indirect_shadows()
        ),
        Mode::Integrated => {
            format!("INTEGRATED: {} STEPS, {} SHADOWS", settings.steps, settings.num_indirect_shadows())
        }
        Mode::Reference => "REFERENCE: EXACT VISIBILITY".into(),
    }
}

/// Lays the frames out two per row, each with its label in a band above it.
pub fn grid_image(frames: &[RenderedFrame]) -> RgbaImage {
    let (w, h) = (frames[0].image.width(), frames[0].image.height());
    let scale = (w / 320).max(1);
    let band = 7 * scale + 6 * scale;
    let rows = frames.len().div_ceil(2) as u32;
    let mut grid = RgbaImage::from_pixel(2 * w, rows * (h + band), Rgba([24, 24, 24, 255]));
    for (i, frame) in frames.iter().enumerate() {
        let (x, y) = ((i as u32 % 2) * w, (i as u32 / 2) * (h + band));
        font::draw_text(
            &mut grid,
            x + 3 * scale,
            y + 3 * scale,
            &label(&frame.settings),
            scale,
            Rgba([255, 255, 255, 255]),
        );
        image::imageops::replace(&mut grid, &frame.image, x as i64, (y + band) as i64);
    }
    grid
}
