//! The thesis's "Image Comparison": the same view in the four modes, as a labelled 2×2 grid.
use crate::chart::text as plot_text;
use crate::lightwave::settings::{Mode, RenderSettings};
use image::RgbaImage;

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
    let shadows = settings.num_indirect_shadows();
    match settings.mode {
        Mode::Direct => "Direct only".into(),
        Mode::IndirectNoShadows => "Indirect, no indirect shadows".into(),
        Mode::Accurate => format!("Accurate: {} maps, {shadows} shadows", settings.indirect_shadow_maps),
        Mode::Integrated => format!("Integrated: {} steps, {shadows} shadows", settings.steps),
        Mode::Reference => "Reference: exact visibility".into(),
    }
}

/// Lays the panels (each frame's settings and picture) out two per row, each with its
/// label in a band above it.
pub fn grid_image(panels: &[(&RenderSettings, &RgbaImage)]) -> RgbaImage {
    let (w, h) = (panels[0].1.width(), panels[0].1.height());
    let scale = (w / 320).max(1);
    let band = 15 * scale;
    let rows = panels.len().div_ceil(2) as u32;
    let mut grid = RgbaImage::from_pixel(2 * w, rows * (h + band), plot_text::GRID_BACKGROUND);
    for (i, &(settings, image)) in panels.iter().enumerate() {
        let (x, y) = ((i as u32 % 2) * w, (i as u32 / 2) * (h + band));
        let text = plot_text::label_band(w, band, &label(settings), 11.0 * scale as f64);
        image::imageops::replace(&mut grid, &text, x as i64, y as i64);
        image::imageops::replace(&mut grid, image, x as i64, (y + band) as i64);
    }
    grid
}
