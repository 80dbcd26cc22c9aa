//! How far each mode is from the truth: RMSE and PSNR of the 8-bit frames, FLIP ([`crate::truth::flip`]),
//! and the relative RMSE of the per-vertex indirect irradiance.
use super::measure::Measured;
use super::truth::PathTruth;
use crate::app::score::image_rmse;
use crate::lightwave::settings::Mode;
use crate::truth::flip;
use glam::Vec3;
use image::RgbaImage;

/// What a mode is scored against: a picture and the per-vertex indirect irradiance.
pub struct Yardstick<'a> {
    pub image: &'a RgbaImage,
    pub irradiance: &'a [Vec3],
}

impl<'a> Yardstick<'a> {
    pub(super) fn of(m: &'a Measured) -> Self {
        Yardstick { image: &m.image, irradiance: &m.irradiance }
    }
}

/// One mode's errors against the truth, and against its own wave's VPL reference.
pub(super) struct Row {
    pub(super) rmse: f64,
    pub(super) psnr: f64,
    pub(super) flip: f64,
    pub(super) flip_map: Vec<f32>,
    pub(super) vertex_rel_rmse: f64,
    /// Per-vertex relative RMSE against the same wave's exact-visibility reference: the
    /// visibility approximation's share of the error (the same as `vertex_rel_rmse` with
    /// `--truth vpl`).
    pub(super) visibility_rel_rmse: f64,
}

/// sqrt(Σ|a − r|² / Σ|r|²) over vertices (rgb vectors): 0 exact, 1 for all-zero `a`.
pub fn relative_rmse(a: &[Vec3], r: &[Vec3]) -> f64 {
    let err: f64 = a.iter().zip(r).map(|(x, y)| f64::from((*x - *y).length_squared())).sum();
    let norm: f64 = r.iter().map(|y| f64::from(y.length_squared())).sum();
    if norm == 0.0 {
        return if err == 0.0 { 0.0 } else { f64::INFINITY };
    }
    (err / norm).sqrt()
}

impl Row {
    pub(super) fn new(m: &Measured, truth: &Yardstick, vpl_reference: &Measured) -> Row {
        let rmse = image_rmse(&m.image, truth.image);
        let flip_map = flip::flip_map(truth.image, &m.image, flip::default_pixels_per_degree());
        Row {
            rmse,
            psnr: if rmse == 0.0 { f64::INFINITY } else { -20.0 * rmse.log10() },
            flip: flip::mean(&flip_map),
            flip_map,
            vertex_rel_rmse: relative_rmse(&m.irradiance, truth.irradiance),
            visibility_rel_rmse: relative_rmse(&m.irradiance, &vpl_reference.irradiance),
        }
    }
}

/// Scores every mode: against the path tracer's truth if there is one, else against its
/// own wave's VPL reference, and always against that reference for the visibility share.
pub(super) fn score(measured: Vec<Measured>, path_truth: Option<&PathTruth>) -> Vec<(Measured, Row)> {
    let rows: Vec<Row> = measured
        .iter()
        .map(|m| {
            let own_reference = measured
                .iter()
                .find(|r| r.settings.mode == Mode::Reference && r.settings.wave == m.settings.wave)
                .expect("every wave has its reference");
            let yardstick = match path_truth {
                Some(t) => t.yardstick(),
                None => Yardstick::of(own_reference),
            };
            Row::new(m, &yardstick, own_reference)
        })
        .collect();
    measured.into_iter().zip(rows).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgba;

    #[test]
    fn errors_of_identical_and_different_frames() {
        let a = RgbaImage::from_pixel(4, 4, Rgba([10, 20, 30, 255]));
        let b = RgbaImage::from_pixel(4, 4, Rgba([10, 20, 81, 255]));
        assert_eq!(image_rmse(&a, &a), 0.0);
        assert!((image_rmse(&a, &b) - (51.0 / 255.0) / 3f64.sqrt()).abs() < 1e-12);
        let r = [Vec3::ONE, Vec3::X];
        assert_eq!(relative_rmse(&r, &r), 0.0);
        assert_eq!(relative_rmse(&[Vec3::ZERO; 2], &r), 1.0);
    }
}
