//! `lightwave score CANDIDATE REFERENCE`: FLIP, RMSE and PSNR of any two images of one
//! size, so that a render can be scored against any reference (ours, another renderer's,
//! a path tracer's `truth.pfm`).
//!
//! PNG (8-bit sRGB) by default: LDR-FLIP (`truth::flip`, checked against NVIDIA's
//! flip-evaluator by `tests/flip.rs`), and RMSE/PSNR exactly as `compare` computes them.
//! With `--hdr`: linear PFM or OpenEXR, HDR-FLIP as NVIDIA defines it (checked against
//! flip-evaluator's HDR mode by `tests/score.rs`), RMSE on linear values and PSNR against
//! the reference's peak.
use super::AppError;
use crate::truth::flip;
use glam::Vec3;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct ScoreArgs {
    /// The image to score: a PNG (8-bit sRGB), or with --hdr a PFM or OpenEXR (linear).
    pub candidate: PathBuf,
    /// The image it is scored against (FLIP's reference; with --hdr its luminances set
    /// the exposures): same kind and size as CANDIDATE.
    pub reference: PathBuf,
    /// Score only this rectangle of both images: pixels X0 ≤ x < X1, Y0 ≤ y < Y1 from the
    /// top-left corner. FLIP is that of the cropped images.
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = parse_crop, allow_hyphen_values = true)]
    pub crop: Option<Crop>,
    /// Linear HDR images (PFM, OpenEXR): HDR-FLIP, RMSE on linear values, PSNR against
    /// the reference's largest value.
    #[arg(long)]
    pub hdr: bool,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    pub json: bool,
}

/// A half-open pixel rectangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Crop {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

/// `X0,Y0,X1,Y1`, whole numbers with X0 < X1 and Y0 < Y1.
pub fn parse_crop(text: &str) -> Result<Crop, String> {
    const FORM: &str = "expected X0,Y0,X1,Y1: four whole numbers, X0 < X1 and Y0 < Y1 (e.g. 0,0,64,48)";
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let numbers: Option<Vec<u32>> = parts.iter().map(|p| p.parse().ok()).collect();
    match numbers.as_deref() {
        Some(&[x0, y0, x1, y1]) if x0 < x1 && y0 < y1 => Ok(Crop { x0, y0, x1, y1 }),
        Some(&[_, _, _, _]) => Err(format!("the rectangle is empty; {FORM}")),
        _ => Err(FORM.into()),
    }
}

/// What `score --json` prints.
#[derive(Debug, serde::Serialize)]
pub struct Score {
    pub candidate: String,
    pub reference: String,
    /// The images' size.
    pub width: u32,
    pub height: u32,
    /// The rectangle scored (`null`: the whole image) and its size.
    pub crop: Option<Crop>,
    pub scored_width: u32,
    pub scored_height: u32,
    pub hdr: bool,
    /// The mean of the FLIP map: LDR-FLIP, or HDR-FLIP with `--hdr`.
    pub flip: f64,
    pub rmse: f64,
    /// `null` when RMSE is 0 (identical images: PSNR is infinite, which JSON cannot hold).
    pub psnr: Option<f64>,
    /// The peak PSNR uses: 1 for PNG, the reference's largest channel value with `--hdr`.
    pub psnr_peak: f64,
    pub pixels_per_degree: f32,
    /// HDR-FLIP's exposures, in stops (`--hdr` only).
    pub exposures: Option<flip::Exposures>,
}

/// An image as the score command sees it: linear RGB for `--hdr`, 8-bit sRGB otherwise.
enum Loaded {
    Ldr(image::RgbaImage),
    Hdr { width: u32, height: u32, pixels: Vec<Vec3> },
}

impl Loaded {
    fn size(&self) -> (u32, u32) {
        match self {
            Loaded::Ldr(img) => img.dimensions(),
            Loaded::Hdr { width, height, .. } => (*width, *height),
        }
    }
}

/// What a file holds, from its first bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Pfm,
    GreyPfm,
    Exr,
    Other,
}

fn sniff(bytes: &[u8]) -> Format {
    let pfm = |tag: &[u8]| bytes.starts_with(tag) && bytes.get(2).is_some_and(u8::is_ascii_whitespace);
    if pfm(b"PF") {
        Format::Pfm
    } else if pfm(b"Pf") {
        Format::GreyPfm
    } else if bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        Format::Exr
    } else {
        Format::Other
    }
}

fn load(role: &str, path: &Path, hdr: bool) -> Result<Loaded, AppError> {
    let shown = path.display();
    let bytes = std::fs::read(path)
        .map_err(|e| AppError::Input(format!("cannot read {role} {shown}: {e} (check the path)")))?;
    match (sniff(&bytes), hdr) {
        (Format::GreyPfm, _) => Err(AppError::Input(format!(
            "{role} {shown} is a greyscale PFM (Pf); score reads colour PFM (PF): write it with three channels"
        ))),
        (Format::Pfm, false) | (Format::Exr, false) => Err(AppError::Input(format!(
            "{role} {shown} is a linear HDR image ({}); pass --hdr to score HDR images",
            if sniff(&bytes) == Format::Pfm { "PFM" } else { "OpenEXR" }
        ))),
        (Format::Pfm, true) => {
            let img = crate::truth::HdrImage::read_pfm(path)
                .map_err(|e| AppError::Input(format!("cannot read {role} {shown}: {e} (is it a whole PFM?)")))?;
            checked_hdr(role, path, img.width, img.height, img.pixels)
        }
        (Format::Exr, true) => {
            let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::OpenExr)
                .map_err(|e| AppError::Input(format!("cannot read {role} {shown} as OpenEXR: {e}")))?
                .to_rgb32f();
            let pixels = img.pixels().map(|p| Vec3::from_array(p.0)).collect();
            checked_hdr(role, path, img.width(), img.height(), pixels)
        }
        (Format::Other, hdr) => {
            let img = image::load_from_memory(&bytes).map_err(|e| {
                AppError::Input(format!(
                    "{role} {shown} is not an image score reads ({e}); give a PNG, or with --hdr a PFM or OpenEXR"
                ))
            })?;
            if hdr {
                return Err(AppError::Input(format!(
                    "--hdr scores linear PFM or OpenEXR images, and {role} {shown} is an 8-bit image: drop --hdr to score PNGs"
                )));
            }
            Ok(Loaded::Ldr(img.to_rgba8()))
        }
    }
}

/// HDR-FLIP, as NVIDIA defines it, takes finite values ≥ 0.
fn checked_hdr(
    role: &str,
    path: &Path,
    width: u32,
    height: u32,
    pixels: Vec<Vec3>,
) -> Result<Loaded, AppError> {
    let bad = pixels.iter().position(|p| !p.is_finite() || p.min_element() < 0.0);
    if let Some(i) = bad {
        let (x, y) = (i as u32 % width.max(1), i as u32 / width.max(1));
        let p = pixels[i];
        let what = if p.is_finite() { "a negative value" } else { "a NaN or infinite value" };
        return Err(AppError::Input(format!(
            "{role} {} has {what} at pixel ({x}, {y}): {p}; HDR-FLIP needs finite values ≥ 0 (clamp the image first)",
            path.display()
        )));
    }
    Ok(Loaded::Hdr { width, height, pixels })
}

/// RMSE over the RGB channels of two 8-bit images, on [0, 1]; `compare` scores its modes
/// with it too.
pub fn image_rmse(a: &image::RgbaImage, b: &image::RgbaImage) -> f64 {
    let sum: f64 = a
        .pixels()
        .zip(b.pixels())
        .flat_map(|(p, q)| (0..3).map(move |c| (f64::from(p[c]) - f64::from(q[c])) / 255.0))
        .map(|d| d * d)
        .sum();
    (sum / (3 * a.width() * a.height()).max(1) as f64).sqrt()
}

/// RMSE over the RGB channels of two linear images.
pub fn linear_rmse(a: &[Vec3], b: &[Vec3]) -> f64 {
    let sum: f64 = a
        .iter()
        .zip(b)
        .flat_map(|(p, q)| (0..3).map(move |c| f64::from(p[c]) - f64::from(q[c])))
        .map(|d| d * d)
        .sum();
    (sum / (3 * a.len()).max(1) as f64).sqrt()
}

/// 20·log10(peak / RMSE) in dB; infinite (`None`) for RMSE 0.
pub fn psnr(rmse: f64, peak: f64) -> Option<f64> {
    (rmse > 0.0).then(|| 20.0 * (peak / rmse).log10())
}

fn crop_pixels(pixels: &[Vec3], width: u32, c: Crop) -> Vec<Vec3> {
    (c.y0..c.y1).flat_map(|y| (c.x0..c.x1).map(move |x| pixels[(y * width + x) as usize])).collect()
}

pub fn run(args: &ScoreArgs) -> Result<(), AppError> {
    let candidate = load("CANDIDATE", &args.candidate, args.hdr)?;
    let reference = load("REFERENCE", &args.reference, args.hdr)?;
    let (width, height) = reference.size();
    if candidate.size() != (width, height) {
        let (cw, ch) = candidate.size();
        return Err(AppError::Input(format!(
            "the images differ in size: CANDIDATE {} is {cw}×{ch}, REFERENCE {} is {width}×{height} (score images of one size)",
            args.candidate.display(),
            args.reference.display()
        )));
    }
    let crop = args.crop.unwrap_or(Crop { x0: 0, y0: 0, x1: width, y1: height });
    if crop.x1 > width || crop.y1 > height {
        return Err(AppError::Input(format!(
            "--crop {},{},{},{} reaches outside the {width}×{height} images (X1 ≤ {width}, Y1 ≤ {height})",
            crop.x0, crop.y0, crop.x1, crop.y1
        )));
    }
    let (w, h) = (crop.x1 - crop.x0, crop.y1 - crop.y0);
    let ppd = flip::default_pixels_per_degree();
    let (flip_mean, rmse, peak, exposures) = match (&candidate, &reference) {
        (Loaded::Ldr(c), Loaded::Ldr(r)) => {
            let (c, r) = if args.crop.is_some() {
                let view = |img: &image::RgbaImage| {
                    image::imageops::crop_imm(img, crop.x0, crop.y0, w, h).to_image()
                };
                (view(c), view(r))
            } else {
                (c.clone(), r.clone())
            };
            (flip::mean(&flip::flip_map(&r, &c, ppd)), image_rmse(&c, &r), 1.0, None)
        }
        (Loaded::Hdr { pixels: c, .. }, Loaded::Hdr { pixels: r, .. }) => {
            let (c, r) = (crop_pixels(c, width, crop), crop_pixels(r, width, crop));
            let (map, exposures) =
                flip::hdr_flip_map(&r, &c, w as usize, h as usize, ppd).map_err(|e| match e {
                    flip::ExposureError::Black => AppError::Input(format!(
                        "REFERENCE {} is black everywhere{}: HDR-FLIP takes its exposures from the reference's luminance (score a lit image or region)",
                        args.reference.display(),
                        if args.crop.is_some() { " in the crop" } else { "" }
                    )),
                    flip::ExposureError::DarkMedian => AppError::Input(format!(
                        "at least half of REFERENCE {}{} is black, so HDR-FLIP's exposure range (up to the median luminance) is unbounded; --crop to a lit region",
                        args.reference.display(),
                        if args.crop.is_some() { " (in the crop)" } else { "" }
                    )),
                })?;
            let peak = r.iter().map(|p| f64::from(p.max_element())).fold(0.0, f64::max);
            (flip::mean(&map), linear_rmse(&c, &r), peak, Some(exposures))
        }
        _ => unreachable!("load gives both images the kind --hdr asks for"),
    };
    let score = Score {
        candidate: args.candidate.display().to_string(),
        reference: args.reference.display().to_string(),
        width,
        height,
        crop: args.crop,
        scored_width: w,
        scored_height: h,
        hdr: args.hdr,
        flip: flip_mean,
        rmse,
        psnr: psnr(rmse, peak),
        psnr_peak: peak,
        pixels_per_degree: ppd,
        exposures,
    };
    super::emit(args.json, &score, print_summary)
}

fn print_summary(s: &Score) {
    let region = match s.crop {
        Some(c) => format!(
            "crop {},{},{},{} ({}×{}) of {}×{}",
            c.x0, c.y0, c.x1, c.y1, s.scored_width, s.scored_height, s.width, s.height
        ),
        None => format!("{}×{}", s.width, s.height),
    };
    println!("{} against {}, {region}", s.candidate, s.reference);
    match s.exposures {
        Some(e) => println!(
            "FLIP {:.6}  (HDR-FLIP, {:.2} pixels per degree, ACES, {} exposures from {:+.3} to {:+.3} stops)",
            s.flip, s.pixels_per_degree, e.count, e.start, e.stop
        ),
        None => println!("FLIP {:.6}  (LDR-FLIP, {:.2} pixels per degree)", s.flip, s.pixels_per_degree),
    }
    if s.hdr {
        println!("RMSE {:.6}  (linear RGB)", s.rmse);
    } else {
        println!("RMSE {:.6}  (RGB on [0, 1])", s.rmse);
    }
    let psnr = s.psnr.map_or("inf".to_string(), |p| format!("{p:.2}"));
    let peak =
        if s.psnr_peak.fract() == 0.0 { format!("{}", s.psnr_peak) } else { format!("{:.4}", s.psnr_peak) };
    println!("PSNR {psnr} dB  (peak {peak})");
}
