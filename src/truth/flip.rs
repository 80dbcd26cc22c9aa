//! LDR-FLIP (Andersson, Nilsson, Akenine-Möller, Oskarsson, Åström, Fairchild: "FLIP:
//! A Difference Evaluator for Alternating Images", HPG 2020), written from the paper's
//! description for `lightwave compare`.
//!
//! Per pixel, for two sRGB images seen at `pixels_per_degree`:
//! - colour: sRGB → linear RGB → XYZ → YCxCz (a linear opponent space), each channel
//!   filtered by its contrast sensitivity function (sums of Gaussians in visual degrees),
//!   back to linear RGB clamped to the unit cube, → CIELAB, Hunt-adjusted (a, b scaled
//!   by 0.01·L), HyAB distance |ΔL| + ‖Δ(a, b)‖, compressed with the power 0.7 and
//!   mapped to [0, 1] against the green–blue distance (95 % of the range below 0.4 of it);
//! - features: edges (first derivative of a Gaussian, 0.082° peak to trough) and points
//!   (second derivative) of the achromatic channel; ΔE_f = (max(|Δ|edge||, |Δ|point||)/√2)^0.5;
//! - FLIP = ΔE_c^(1 − ΔE_f).
//!
//! Checked against NVIDIA's reference implementation (`flip-evaluator` 1.7, the Python
//! bindings to its C++) by `tests/flip.rs`, on 13 fixed pairs whose figures
//! `scripts/flip-reference.sh` recorded: the means agree within 2.5e-6 of the float64
//! mean of NVIDIA's map, per pixel within 7.2e-4 (float32 rounding where the colour
//! error is all but 0). The one change that took (up to 1.4e-5 in a mean) was the
//! RGB → XYZ matrix (`rgb_to_xyz`); the filters, the border handling (edge pixels
//! repeated) and the rest of the pipeline already matched. docs/flip.md has the
//! tables. The unit tests below check properties that follow from the definition.
//!
//! HDR-FLIP (Andersson et al., Eurographics 2021; [`hdr_flip_map`], used by `lightwave
//! score --hdr`) follows NVIDIA's FLIP.h step by step: exposures from the reference
//! ([`hdr_exposures`]), ACES tone mapping, clamping, LDR-FLIP on linear values, the
//! per-pixel maximum. `tests/score.rs` checks it against flip-evaluator's HDR mode on the
//! pairs in `tests/data/flip/hdr/`.
use glam::{Mat3, Vec3};
use image::RgbaImage;
use rayon::prelude::*;

/// The paper's default observer: a 0.7 m wide 3840-pixel monitor seen from 0.7 m.
pub fn default_pixels_per_degree() -> f32 {
    0.7 * (3840.0 / 0.7) * std::f32::consts::PI / 180.0
}

/// Colour exponent q_c, and the redistribution knee p_c and its share p_t.
const QC: f32 = 0.7;
const PC: f32 = 0.4;
const PT: f32 = 0.95;
/// Feature exponent q_f, and the edge detector's peak-to-trough width in degrees.
const QF: f32 = 0.5;
const FEATURE_WIDTH_DEG: f32 = 0.082;

/// Contrast sensitivity, per opponent channel: up to two Gaussians (a, b) in the
/// spatial domain, weight a·√(π/b)·exp(−π²x²/b), x in degrees.
const CSF: [[(f32, f32); 2]; 3] = [
    [(1.0, 0.0047), (0.0, 1e-5)],  // achromatic
    [(1.0, 0.0053), (0.0, 1e-5)],  // red–green
    [(34.1, 0.04), (13.5, 0.025)], // blue–yellow
];

/// One float channel of an image, row-major.
#[derive(Clone)]
struct Plane {
    w: usize,
    h: usize,
    data: Vec<f32>,
}

impl Plane {
    fn new(w: usize, h: usize) -> Plane {
        Plane { w, h, data: vec![0.0; w * h] }
    }
    fn map(&self, f: impl Fn(f32) -> f32 + Sync) -> Plane {
        Plane { w: self.w, h: self.h, data: self.data.par_iter().map(|&v| f(v)).collect() }
    }
}

/// Linear RGB → XYZ (sRGB primaries, D65), and the white it gives for RGB = 1.
///
/// This is the unrounded form of the sRGB matrix that NVIDIA's FLIP uses (its code
/// cites Image Engineering's sRGB/XYZ technote); the 4-digit one of IEC 61966-2-1 that
/// this file had before differs from it by up to 1.3e-4. Every CIELAB value, c_max
/// with them, depends on it: with the 4-digit matrix the means were up to 1.4e-5 off
/// NVIDIA's, with this one they agree to float rounding (docs/flip.md). Column by
/// column (glam's order); each entry is the f32 nearest to NVIDIA's.
fn rgb_to_xyz() -> Mat3 {
    Mat3::from_cols_array(&[
        0.412_386_57,
        0.212_636_83,
        0.019_330_62,
        0.357_591_48,
        0.715_182_96,
        0.119_197_17,
        0.180_450_48,
        0.072_180_2,
        0.950_372_6,
    ])
}

fn white() -> Vec3 {
    rgb_to_xyz() * Vec3::ONE
}

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear XYZ normalised by the white → YCxCz (CIELAB without its cube root).
fn xyz_to_ycxcz(xyz: Vec3) -> Vec3 {
    let n = xyz / white();
    Vec3::new(116.0 * n.y - 16.0, 500.0 * (n.x - n.y), 200.0 * (n.y - n.z))
}

fn ycxcz_to_xyz(c: Vec3) -> Vec3 {
    let y = (c.x + 16.0) / 116.0;
    Vec3::new(y + c.y / 500.0, y, y - c.z / 200.0) * white()
}

/// CIELAB of linear RGB, then the Hunt adjustment (chroma fades in the dark).
fn hunt_lab(rgb: Vec3) -> Vec3 {
    let f = |t: f32| {
        let delta: f32 = 6.0 / 29.0;
        if t > delta.powi(3) {
            t.cbrt()
        } else {
            t / (3.0 * delta * delta) + 4.0 / 29.0
        }
    };
    let n = (rgb_to_xyz() * rgb) / white();
    let (fx, fy, fz) = (f(n.x), f(n.y), f(n.z));
    let l = 116.0 * fy - 16.0;
    Vec3::new(l, 0.01 * l * 500.0 * (fx - fy), 0.01 * l * 200.0 * (fy - fz))
}

fn hyab(a: Vec3, b: Vec3) -> f32 {
    let d = a - b;
    d.x.abs() + (d.y * d.y + d.z * d.z).sqrt()
}

/// The power-compressed colour error mapped to [0, 1]: [0, p_c·c_max] onto [0, p_t],
/// the rest onto (p_t, 1].
fn redistribute(error: f32, cmax: f32) -> f32 {
    let knee = PC * cmax;
    let e = if error < knee { error * PT / knee } else { PT + (error - knee) / (cmax - knee) * (1.0 - PT) };
    e.min(1.0)
}

/// The largest colour distance FLIP expects: Hunt-adjusted green to blue, compressed.
fn cmax() -> f32 {
    hyab(hunt_lab(Vec3::Y), hunt_lab(Vec3::Z)).powf(QC)
}

/// Convolves with the separable kernel kx(x)·ky(y) (both odd-length, centred), with the
/// image's edge pixels repeated outwards.
fn convolve(p: &Plane, kx: &[f32], ky: &[f32]) -> Plane {
    let (rx, ry) = ((kx.len() / 2) as isize, (ky.len() / 2) as isize);
    let clamp = |v: isize, n: usize| v.clamp(0, n as isize - 1) as usize;
    let mut tmp = Plane::new(p.w, p.h);
    tmp.data.par_chunks_mut(p.w).enumerate().for_each(|(y, row)| {
        for (x, out) in row.iter_mut().enumerate() {
            *out = kx
                .iter()
                .enumerate()
                .map(|(i, k)| k * p.data[y * p.w + clamp(x as isize + i as isize - rx, p.w)])
                .sum();
        }
    });
    let mut out = Plane::new(p.w, p.h);
    out.data.par_chunks_mut(p.w).enumerate().for_each(|(y, row)| {
        for (x, o) in row.iter_mut().enumerate() {
            *o = ky
                .iter()
                .enumerate()
                .map(|(i, k)| k * tmp.data[clamp(y as isize + i as isize - ry, p.h) * p.w + x])
                .sum();
        }
    });
    out
}

/// One channel's CSF filter: per Gaussian term, its share of the 2D kernel's total
/// weight and its normalised 1D profile (the 2D kernel is the weighted sum of the
/// terms' outer products, normalised to sum 1 as a whole).
fn csf_terms(channel: usize, ppd: f32) -> Vec<(f32, Vec<f32>)> {
    let b_max = CSF.iter().flatten().map(|t| t.1).fold(0.0, f32::max);
    let radius = (3.0 * (b_max / (2.0 * std::f32::consts::PI.powi(2))).sqrt() * ppd).ceil() as i32;
    let pi2 = std::f32::consts::PI.powi(2);
    let terms: Vec<(f32, Vec<f32>)> = CSF[channel]
        .iter()
        .filter(|(a, _)| *a > 0.0)
        .map(|&(a, b)| {
            let g: Vec<f32> =
                (-radius..=radius).map(|i| (-pi2 * (i as f32 / ppd).powi(2) / b).exp()).collect();
            let sum: f32 = g.iter().sum();
            // The 2D term's total weight, a·√(π/b)·(Σg)², before normalisation.
            let weight = a * (std::f32::consts::PI / b).sqrt() * sum * sum;
            (weight, g.iter().map(|v| v / sum).collect())
        })
        .collect();
    let total: f32 = terms.iter().map(|t| t.0).sum();
    terms.into_iter().map(|(w, g)| (w / total, g)).collect()
}

fn csf_filter(p: &Plane, channel: usize, ppd: f32) -> Plane {
    let mut out = Plane::new(p.w, p.h);
    for (weight, g) in csf_terms(channel, ppd) {
        let filtered = convolve(p, &g, &g);
        out.data.iter_mut().zip(&filtered.data).for_each(|(o, f)| *o += weight * f);
    }
    out
}

/// The YCxCz channels of a linear RGB image (`w`×`h`, row-major).
fn opponent(pixels: &[Vec3], w: usize, h: usize) -> [Plane; 3] {
    let m = rgb_to_xyz();
    let c: Vec<Vec3> = pixels.iter().map(|&rgb| xyz_to_ycxcz(m * rgb)).collect();
    [0, 1, 2].map(|k| Plane { w, h, data: c.iter().map(|v| v[k]).collect() })
}

/// An 8-bit sRGB image as linear RGB in [0, 1] (byte / 255, then the sRGB curve).
fn decode_srgb(img: &RgbaImage) -> Vec<Vec3> {
    img.pixels()
        .map(|p| {
            let rgb = Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) / 255.0;
            Vec3::new(srgb_to_linear(rgb.x), srgb_to_linear(rgb.y), srgb_to_linear(rgb.z))
        })
        .collect()
}

/// Per pixel, the Hunt-adjusted Lab of the CSF-filtered image.
fn filtered_lab(channels: &[Plane; 3], ppd: f32) -> Vec<Vec3> {
    let f = [0, 1, 2].map(|k| csf_filter(&channels[k], k, ppd));
    let to_rgb = rgb_to_xyz().inverse();
    (0..f[0].data.len())
        .into_par_iter()
        .map(|i| {
            let xyz = ycxcz_to_xyz(Vec3::new(f[0].data[i], f[1].data[i], f[2].data[i]));
            hunt_lab((to_rgb * xyz).clamp(Vec3::ZERO, Vec3::ONE))
        })
        .collect()
}

/// The 1D edge (first derivative) or point (second derivative) profile of the feature
/// Gaussian, its positive weights scaled to sum 1 and its negative ones to −1, and the
/// Gaussian itself normalised (the other axis of the separable 2D detector).
fn feature_kernels(ppd: f32, second_derivative: bool) -> (Vec<f32>, Vec<f32>) {
    let sd = 0.5 * FEATURE_WIDTH_DEG * ppd;
    let radius = (3.0 * sd).ceil() as i32;
    let xs: Vec<f32> = (-radius..=radius).map(|i| i as f32).collect();
    let g: Vec<f32> = xs.iter().map(|x| (-x * x / (2.0 * sd * sd)).exp()).collect();
    let d: Vec<f32> = xs
        .iter()
        .zip(&g)
        .map(|(x, g)| if second_derivative { (x * x / (sd * sd) - 1.0) * g } else { -x * g })
        .collect();
    let pos: f32 = d.iter().filter(|v| **v > 0.0).sum();
    let neg: f32 = -d.iter().filter(|v| **v < 0.0).sum::<f32>();
    let d = d.iter().map(|v| if *v > 0.0 { v / pos } else { v / neg }).collect();
    let sum: f32 = g.iter().sum();
    (d, g.iter().map(|v| v / sum).collect())
}

/// |(∂x, ∂y)| of the achromatic channel under the edge or point detector.
fn feature_magnitude(y: &Plane, ppd: f32, second_derivative: bool) -> Plane {
    let (d, g) = feature_kernels(ppd, second_derivative);
    let (fx, fy) = (convolve(y, &d, &g), convolve(y, &g, &d));
    let data = fx.data.iter().zip(&fy.data).map(|(a, b)| (a * a + b * b).sqrt()).collect();
    Plane { w: y.w, h: y.h, data }
}

/// The per-pixel FLIP error of `test` against `reference` (same size), row-major.
///
/// # Panics
/// If the sizes differ.
pub fn flip_map(reference: &RgbaImage, test: &RgbaImage, pixels_per_degree: f32) -> Vec<f32> {
    assert_eq!(reference.dimensions(), test.dimensions(), "FLIP compares images of one size");
    let (w, h) = (reference.width() as usize, reference.height() as usize);
    ldr_flip_linear(&decode_srgb(reference), &decode_srgb(test), w, h, pixels_per_degree)
}

/// LDR-FLIP of two linear RGB images in [0, 1] (`w`×`h`, row-major).
fn ldr_flip_linear(
    reference: &[Vec3],
    test: &[Vec3],
    w: usize,
    h: usize,
    pixels_per_degree: f32,
) -> Vec<f32> {
    let ppd = pixels_per_degree;
    let (r, t) = (opponent(reference, w, h), opponent(test, w, h));
    let (lab_r, lab_t) = (filtered_lab(&r, ppd), filtered_lab(&t, ppd));
    let cmax = cmax();
    // The achromatic channel, normalised to [0, 1]: Y/Y_white.
    let achromatic = |c: &Plane| c.map(|v| (v + 16.0) / 116.0);
    let (y_r, y_t) = (achromatic(&r[0]), achromatic(&t[0]));
    let (edge_r, edge_t) = (feature_magnitude(&y_r, ppd, false), feature_magnitude(&y_t, ppd, false));
    let (point_r, point_t) = (feature_magnitude(&y_r, ppd, true), feature_magnitude(&y_t, ppd, true));
    (0..lab_r.len())
        .into_par_iter()
        .map(|i| {
            let color = redistribute(hyab(lab_r[i], lab_t[i]).powf(QC), cmax);
            let edge = (edge_r.data[i] - edge_t.data[i]).abs();
            let point = (point_r.data[i] - point_t.data[i]).abs();
            let feature = (edge.max(point) / std::f32::consts::SQRT_2).powf(QF).min(1.0);
            color.powf(1.0 - feature)
        })
        .collect()
}

/// HDR-FLIP's exposures (Andersson et al., "Visualizing Errors in Rendered High Dynamic
/// Range Images", Eurographics 2021 short paper), in stops: `count` exposures evenly
/// from `start` to `stop`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Exposures {
    pub start: f32,
    pub stop: f32,
    pub count: u32,
}

/// The ACES filmic fit HDR-FLIP tone-maps with, (x²·A + x·B + C) / (x²·D + x·E + F) per
/// channel, with NVIDIA's 0.6 pre-exposure folded into the coefficients (in f32, in the
/// order NVIDIA's FLIP.h writes them).
const ACES: [f32; 6] = [0.6 * 0.6 * 2.51, 0.6 * 0.03, 0.0, 0.6 * 0.6 * 2.43, 0.6 * 0.59, 0.14];

fn aces(c: f32) -> f32 {
    let [a, b, cc, d, e, f] = ACES;
    ((c * c) * a + c * b + cc) / ((c * c) * d + c * e + f)
}

/// Why HDR-FLIP cannot pick its exposures from a reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExposureError {
    /// Every pixel of the reference is black (or not positive).
    Black,
    /// At least half of the reference is black: its median luminance is 0.
    DarkMedian,
}

/// The exposure range NVIDIA's FLIP computes from the reference: the exposure at which
/// the tone mapper takes the brightest luminance to 0.85 starts it, the one that takes
/// the median luminance (the upper median, element n/2 in order) to 0.85 ends it, with
/// max(2, ⌈stop − start⌉) exposures. Luminance is 0.2126 R + 0.7152 G + 0.0722 B.
pub fn hdr_exposures(reference: &[Vec3]) -> Result<Exposures, ExposureError> {
    let [a, b, c, d, e, f] = ACES;
    let t = 0.85f32;
    let (qa, qb, qc) = (a - t * d, b - t * e, c - t * f);
    // The larger root of qa·x² + qb·x + qc = 0, as FLIP.h's solveSecondDegree has it.
    let d1 = -0.5 * (qb / qa);
    let x_max = d1 + (d1 * d1 - qc / qa).sqrt();
    let mut luminance: Vec<f32> =
        reference.iter().map(|p| 0.2126 * p.x + 0.7152 * p.y + 0.0722 * p.z).collect();
    let y_max = luminance.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    if y_max.is_nan() || y_max <= 0.0 {
        return Err(ExposureError::Black);
    }
    let middle = luminance.len() / 2;
    let (_, &mut y_median, _) = luminance.select_nth_unstable_by(middle, f32::total_cmp);
    if y_median.is_nan() || y_median <= 0.0 {
        return Err(ExposureError::DarkMedian);
    }
    // FLIP.h's log2 of a float is C's log2 (double), rounded back to float.
    let stops = |y: f32| (f64::from(x_max / y)).log2() as f32;
    let (start, stop) = (stops(y_max), stops(y_median));
    let count = 2f32.max((stop - start).ceil()) as u32;
    Ok(Exposures { start, stop, count })
}

/// HDR-FLIP as NVIDIA defines it: both linear RGB images (`w`×`h`, row-major, values
/// ≥ 0) exposed by 2^e for each of the reference's exposures, tone-mapped with ACES,
/// clamped to [0, 1], scored with LDR-FLIP (on linear values: no sRGB curve), and the
/// per-pixel maximum over exposures kept.
pub fn hdr_flip_map(
    reference: &[Vec3],
    test: &[Vec3],
    w: usize,
    h: usize,
    pixels_per_degree: f32,
) -> Result<(Vec<f32>, Exposures), ExposureError> {
    assert_eq!(reference.len(), w * h, "reference is w*h pixels");
    assert_eq!(test.len(), w * h, "test is w*h pixels");
    let exposures = hdr_exposures(reference)?;
    let step = (exposures.stop - exposures.start) / (exposures.count - 1) as f32;
    let mut map = vec![0.0f32; w * h];
    for i in 0..exposures.count {
        let scale = 2f32.powf(exposures.start + i as f32 * step);
        let tone_map = |img: &[Vec3]| -> Vec<Vec3> {
            img.iter()
                .map(|&p| {
                    let p = p * scale;
                    Vec3::new(aces(p.x), aces(p.y), aces(p.z)).clamp(Vec3::ZERO, Vec3::ONE)
                })
                .collect()
        };
        let ldr = ldr_flip_linear(&tone_map(reference), &tone_map(test), w, h, pixels_per_degree);
        map.iter_mut().zip(&ldr).for_each(|(m, &v)| *m = m.max(v));
    }
    Ok((map, exposures))
}

/// The mean of a FLIP map: the number FLIP reports.
pub fn mean(map: &[f32]) -> f64 {
    map.iter().map(|&v| f64::from(v)).sum::<f64>() / map.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgba;

    fn uniform(v: u8) -> RgbaImage {
        RgbaImage::from_pixel(48, 32, Rgba([v, v, v, 255]))
    }

    /// A smooth test picture with edges: a gradient with a bright square.
    fn picture() -> RgbaImage {
        RgbaImage::from_fn(64, 48, |x, y| {
            let inside = (20..40).contains(&x) && (12..30).contains(&y);
            let v = if inside { 220 } else { (x * 2 + y) as u8 };
            Rgba([v, (v / 2).wrapping_add(30), 255 - v, 255])
        })
    }

    /// `picture()` plus deterministic noise of amplitude `amp` (0..=255).
    fn noisy(amp: u32, seed: u64) -> RgbaImage {
        let mut state = seed;
        let mut img = picture();
        for p in img.pixels_mut() {
            for c in 0..3 {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let n = ((state >> 33) % (2 * amp as u64 + 1)) as i32 - amp as i32;
                p[c] = (p[c] as i32 + n).clamp(0, 255) as u8;
            }
        }
        img
    }

    #[test]
    fn identical_images_have_zero_error() {
        let img = picture();
        let map = flip_map(&img, &img, default_pixels_per_degree());
        assert!(map.iter().all(|&v| v == 0.0));
        assert_eq!(mean(&map), 0.0);
    }

    #[test]
    fn errors_lie_in_the_unit_interval_and_grow_with_noise() {
        let ppd = default_pixels_per_degree();
        let reference = picture();
        let mut last = 0.0;
        for amp in [4, 16, 48, 128] {
            let map = flip_map(&reference, &noisy(amp, 3), ppd);
            assert!(map.iter().all(|v| (0.0..=1.0).contains(v)), "amp {amp}");
            let m = mean(&map);
            assert!(m > last, "amp {amp}: mean {m} after {last}");
            last = m;
        }
        let green = RgbaImage::from_pixel(48, 32, Rgba([0, 255, 0, 255]));
        let extreme = flip_map(&green, &uniform(0), ppd);
        assert!(extreme.iter().all(|v| (0.0..=1.0).contains(v)));
    }

    #[test]
    fn black_against_white_has_the_closed_form_value() {
        // Uniform images have no features and are unchanged by the (normalised) CSF
        // filters, so FLIP is the redistributed colour term alone: HyAB(black, white) =
        // ΔL = 100 (a = b = 0 for greys), compressed to 100^0.7.
        let expected = redistribute(100f32.powf(QC), cmax());
        let map = flip_map(&uniform(0), &uniform(255), default_pixels_per_degree());
        assert!(map.iter().all(|v| (v - expected).abs() < 1e-4), "{} vs {expected}", map[0]);
        // c_max is about 203^0.7 ≈ 41, so 100^0.7 ≈ 25.1 lies past the knee (0.4·c_max):
        // just above p_t = 0.95.
        assert!((0.95..0.99).contains(&expected), "{expected}");
        // And the order of the arguments does not matter for uniform images.
        let swapped = flip_map(&uniform(255), &uniform(0), default_pixels_per_degree());
        assert!((swapped[0] - map[0]).abs() < 1e-6);
    }

    #[test]
    fn kernels_are_normalised() {
        let ppd = default_pixels_per_degree();
        for c in 0..3 {
            let total: f32 = csf_terms(c, ppd).iter().map(|t| t.0 * t.1.iter().sum::<f32>().powi(2)).sum();
            assert!((total - 1.0).abs() < 1e-5, "channel {c}: {total}");
        }
        for second in [false, true] {
            let (d, g) = feature_kernels(ppd, second);
            let pos: f32 = d.iter().filter(|v| **v > 0.0).sum();
            let neg: f32 = d.iter().filter(|v| **v < 0.0).sum();
            assert!((pos - 1.0).abs() < 1e-5 && (neg + 1.0).abs() < 1e-5);
            assert!((g.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        }
        // At the default observer the CSF kernel is 21 taps wide, the feature one 19.
        assert_eq!(csf_terms(0, ppd)[0].1.len(), 21);
        assert_eq!(feature_kernels(ppd, false).0.len(), 19);
    }

    #[test]
    fn an_edge_moved_by_a_pixel_is_a_feature_error() {
        // Two step edges one pixel apart: the colour term alone sees a thin line; the
        // feature term lifts it (ΔE_c^(1−ΔE_f) > ΔE_c where the edges differ).
        let step = |at: u32| {
            RgbaImage::from_fn(
                40,
                20,
                |x, _| if x < at { Rgba([0, 0, 0, 255]) } else { Rgba([255, 255, 255, 255]) },
            )
        };
        let map = flip_map(&step(20), &step(21), default_pixels_per_degree());
        let peak = map.iter().cloned().fold(0.0, f32::max);
        assert!(peak > 0.5, "peak {peak}");
        assert!(map[5] < 1e-3, "far from the edge: {}", map[5]);
    }
}
