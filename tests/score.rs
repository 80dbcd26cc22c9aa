//! `lightwave score`: FLIP against NVIDIA's flip-evaluator (LDR and HDR, whole images and
//! crops, figures recorded once by `scripts/flip-reference.sh` into `tests/data/flip/`),
//! RMSE and PSNR against hand-computed pairs, and every kind of bad input refused with
//! one line and exit 2.
mod common;

use common::lightwave;
use glam::Vec3;
use lightwave::truth::flip;
use serde::Deserialize;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// |ours − NVIDIA's| allowed on an LDR mean (against the float64 mean of NVIDIA's map):
/// measured within 2.5e-6 (docs/flip.md).
const LDR_TOLERANCE: f64 = 1e-5;
/// The same for HDR-FLIP: each exposure is an LDR-FLIP of tone-mapped f32 images, so the
/// rounding is of the same size (measured within 1e-6, docs/flip.md).
const HDR_TOLERANCE: f64 = 1e-5;
/// The same for a crop's mean (fewer pixels, so one pixel's rounding weighs more):
/// measured within 1.1e-5 since glam 0.34, whose SIMD paths fuse multiply-adds.
const CROP_TOLERANCE: f64 = 3e-5;
/// The task's bound on any mean, far above what either needs.
const MEAN_BOUND: f64 = 0.002;

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/flip")
}

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("lightwave-score-{}-{name}", std::process::id()))
}

fn arg(p: &Path) -> String {
    p.display().to_string()
}

/// Runs `score … --json` and returns the object; the command must succeed.
fn score_json(args: &[&str]) -> Value {
    let mut all = vec!["score", "--json"];
    all.extend_from_slice(args);
    let (code, stdout, stderr) = lightwave(&all);
    assert_eq!(code, 0, "{args:?}: {stderr}");
    serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{args:?}: {e}: {stdout}"))
}

#[derive(Deserialize)]
struct Reference {
    pairs: Vec<Pair>,
}

#[derive(Deserialize)]
struct Pair {
    name: String,
    width: u32,
    height: u32,
    map_mean: f64,
    #[serde(default)]
    start_exposure: f32,
    #[serde(default)]
    stop_exposure: f32,
    #[serde(default)]
    num_exposures: u32,
    map: Option<String>,
}

fn reference(file: &Path) -> Reference {
    serde_json::from_str(&std::fs::read_to_string(file).expect("reference json")).expect("parses")
}

#[test]
fn ldr_flip_of_every_pair_is_nvidias() {
    let r = reference(&data().join("reference.json"));
    assert!(r.pairs.len() >= 10);
    let mut worst: f64 = 0.0;
    for pair in &r.pairs {
        let test = arg(&data().join(format!("{}.test.png", pair.name)));
        let refr = arg(&data().join(format!("{}.ref.png", pair.name)));
        let s = score_json(&[&test, &refr]);
        assert_eq!(
            (s["width"].as_u64(), s["height"].as_u64()),
            (Some(pair.width.into()), Some(pair.height.into()))
        );
        assert_eq!(s["hdr"], false);
        let diff = s["flip"].as_f64().unwrap() - pair.map_mean;
        println!(
            "{:18} ours {:.7}  NVIDIA {:.7}  {diff:+.1e}",
            pair.name,
            s["flip"].as_f64().unwrap(),
            pair.map_mean
        );
        assert!(diff.abs() <= LDR_TOLERANCE.min(MEAN_BOUND), "{}: {diff:+e}", pair.name);
        worst = worst.max(diff.abs());
    }
    println!("largest |difference| {worst:.1e}");
}

#[test]
fn hdr_flip_of_every_pair_is_nvidias() {
    let r = reference(&data().join("hdr/reference.json"));
    assert!(r.pairs.len() >= 4);
    for pair in &r.pairs {
        let test = arg(&data().join(format!("hdr/{}.test.pfm", pair.name)));
        let refr = arg(&data().join(format!("hdr/{}.ref.pfm", pair.name)));
        let s = score_json(&["--hdr", &test, &refr]);
        assert_eq!(s["hdr"], true);
        let flip = s["flip"].as_f64().unwrap();
        let diff = flip - pair.map_mean;
        let e = &s["exposures"];
        println!(
            "{:14} ours {flip:.7}  NVIDIA {:.7}  {diff:+.1e}; exposures {}..{} x{} (NVIDIA {}..{} x{})",
            pair.name,
            pair.map_mean,
            e["start"],
            e["stop"],
            e["count"],
            pair.start_exposure,
            pair.stop_exposure,
            pair.num_exposures
        );
        assert!(diff.abs() <= HDR_TOLERANCE.min(MEAN_BOUND), "{}: {diff:+e}", pair.name);
        assert_eq!(e["count"].as_u64(), Some(pair.num_exposures.into()), "{}", pair.name);
        assert!(
            (e["start"].as_f64().unwrap() - f64::from(pair.start_exposure)).abs() < 1e-5,
            "{}",
            pair.name
        );
        assert!((e["stop"].as_f64().unwrap() - f64::from(pair.stop_exposure)).abs() < 1e-5, "{}", pair.name);
    }
}

/// Top-down linear RGB from a colour PFM, read here independently of the crate's reader.
fn read_pfm(path: &Path) -> (usize, usize, Vec<Vec3>) {
    let bytes = std::fs::read(path).unwrap();
    let mut fields = Vec::new();
    let mut at = 0;
    while fields.len() < 4 {
        let start = at + bytes[at..].iter().position(|b| !b.is_ascii_whitespace()).unwrap();
        let len = bytes[start..].iter().position(u8::is_ascii_whitespace).unwrap();
        fields.push(String::from_utf8(bytes[start..start + len].to_vec()).unwrap());
        at = start + len;
    }
    assert_eq!(fields[0], "PF");
    let (w, h): (usize, usize) = (fields[1].parse().unwrap(), fields[2].parse().unwrap());
    assert!(fields[3].starts_with('-'), "little-endian");
    let floats: Vec<f32> =
        bytes[at + 1..].chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    let rows: Vec<Vec3> = floats.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
    (w, h, rows.chunks(w).rev().flatten().copied().collect())
}

#[test]
fn hdr_flip_maps_match_nvidias_per_pixel() {
    let r = reference(&data().join("hdr/reference.json"));
    let mut checked = 0;
    for pair in r.pairs.iter().filter(|p| p.map.is_some()) {
        let (w, h, refr) = read_pfm(&data().join(format!("hdr/{}.ref.pfm", pair.name)));
        let (_, _, test) = read_pfm(&data().join(format!("hdr/{}.test.pfm", pair.name)));
        let (ours, _) = flip::hdr_flip_map(&refr, &test, w, h, flip::default_pixels_per_degree()).unwrap();
        let bytes = std::fs::read(data().join("hdr").join(pair.map.as_ref().unwrap())).unwrap();
        let theirs: Vec<f32> =
            bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
        assert_eq!(theirs.len(), ours.len());
        let mut diffs: Vec<f32> = ours.iter().zip(&theirs).map(|(a, b)| (a - b).abs()).collect();
        diffs.sort_by(f32::total_cmp);
        let (p99, max) = (diffs[diffs.len() * 99 / 100], diffs[diffs.len() - 1]);
        println!("{}: per-pixel |Δ| p99 {p99:.1e}, max {max:.1e}", pair.name);
        // As for LDR (tests/flip.rs): float32 rounding where the colour error is all but 0.
        assert!(p99 <= 1e-3 && max <= 2e-3, "{}: p99 {p99}, max {max}", pair.name);
        checked += 1;
    }
    assert!(checked >= 1);
}

#[test]
fn openexr_is_read_as_linear_values() {
    // The same values as a PFM pair, written as 32-bit float OpenEXR: NVIDIA's figure for
    // the pair holds for them too.
    let r = reference(&data().join("hdr/reference.json"));
    let pair = r.pairs.iter().find(|p| p.name == "hdr-noise").expect("hdr-noise");
    let mut paths = Vec::new();
    for which in ["test", "ref"] {
        let (w, h, px) = read_pfm(&data().join(format!("hdr/{}.{which}.pfm", pair.name)));
        let raw: Vec<f32> = px.iter().flat_map(|p| p.to_array()).collect();
        let img = image::Rgb32FImage::from_raw(w as u32, h as u32, raw).unwrap();
        let path = tmp(&format!("{which}.exr"));
        img.save(&path).expect("write exr");
        paths.push(arg(&path));
    }
    let s = score_json(&["--hdr", &paths[0], &paths[1]]);
    let diff = s["flip"].as_f64().unwrap() - pair.map_mean;
    assert!(diff.abs() <= HDR_TOLERANCE, "EXR: {diff:+e}");
    // And an EXR against the PFM of the same picture.
    let pfm = arg(&data().join(format!("hdr/{}.ref.pfm", pair.name)));
    let s = score_json(&["--hdr", &paths[1], &pfm]);
    assert_eq!((s["flip"].as_f64(), s["rmse"].as_f64()), (Some(0.0), Some(0.0)));
    for p in paths {
        let _ = std::fs::remove_file(p);
    }
}

#[test]
fn an_image_against_itself_scores_zero() {
    let img = arg(&data().join("render-accurate.ref.png"));
    let s = score_json(&[&img, &img]);
    assert_eq!(s["flip"].as_f64(), Some(0.0));
    assert_eq!(s["rmse"].as_f64(), Some(0.0));
    // Infinity is not JSON: PSNR is null for identical images.
    assert!(s["psnr"].is_null(), "{}", s["psnr"]);
    let (code, stdout, _) = lightwave(&["score", &img, &img]);
    assert_eq!(code, 0);
    assert!(stdout.contains("PSNR inf dB"), "{stdout}");
    assert!(stdout.contains("FLIP 0.000000"), "{stdout}");
    let hdr = arg(&data().join("hdr/hdr-render.ref.pfm"));
    let s = score_json(&["--hdr", &hdr, &hdr]);
    assert_eq!((s["flip"].as_f64(), s["rmse"].as_f64()), (Some(0.0), Some(0.0)));
    assert!(s["psnr"].is_null());
}

fn write_png(name: &str, pixels: &[[u8; 3]], w: u32, h: u32) -> PathBuf {
    let raw: Vec<u8> = pixels.iter().flatten().copied().collect();
    let path = tmp(name);
    image::RgbImage::from_raw(w, h, raw).unwrap().save(&path).unwrap();
    path
}

/// A colour PFM written byte by byte: top-down `rows` of RGB.
fn write_pfm(name: &str, w: usize, pixels: &[[f32; 3]]) -> PathBuf {
    let h = pixels.len() / w;
    let mut bytes = format!("PF\n{w} {h}\n-1.0\n").into_bytes();
    for row in pixels.chunks(w).rev() {
        for c in row.iter().flatten() {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    let path = tmp(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn rmse_and_psnr_of_a_hand_computed_pair() {
    // 2×2: reference black; the candidate has 0.2 red, 0.4 green and 1.0 blue in three
    // pixels (51, 102, 255 of 255). Squared channel errors: 0.04 + 0.16 + 1 = 1.2 over
    // 12 channels, mean 0.1: RMSE √0.1 = 0.316228, PSNR −20·log10(√0.1) = 10 dB.
    let reference = write_png("hand-ref.png", &[[0, 0, 0]; 4], 2, 2);
    let candidate = write_png("hand-cand.png", &[[51, 0, 0], [0, 102, 0], [0, 0, 0], [0, 0, 255]], 2, 2);
    let s = score_json(&[&arg(&candidate), &arg(&reference)]);
    assert!((s["rmse"].as_f64().unwrap() - 0.1f64.sqrt()).abs() < 1e-12, "{}", s["rmse"]);
    assert!((s["psnr"].as_f64().unwrap() - 10.0).abs() < 1e-9, "{}", s["psnr"]);
    assert_eq!(s["psnr_peak"].as_f64(), Some(1.0));
    // The top-left pixel alone: 0.04 over 3 channels, RMSE 0.115470, PSNR 18.7506 dB.
    let s = score_json(&["--crop", "0,0,1,1", &arg(&candidate), &arg(&reference)]);
    assert!((s["rmse"].as_f64().unwrap() - (0.04f64 / 3.0).sqrt()).abs() < 1e-12);
    assert!((s["psnr"].as_f64().unwrap() - 18.750_612_633_917).abs() < 1e-9, "{}", s["psnr"]);
    assert_eq!((s["scored_width"].as_u64(), s["scored_height"].as_u64()), (Some(1), Some(1)));

    // HDR, 2×1: reference (1, 2, 3), (0, 0, 8); candidate (1, 2, 5), (0, 4, 8). Errors
    // 2 and 4: (4 + 16) / 6 = 10/3, RMSE 1.825742; peak 8: PSNR 20·log10(8/1.825742) =
    // 12.833012 dB.
    let reference = write_pfm("hand-ref.pfm", 2, &[[1.0, 2.0, 3.0], [0.0, 0.0, 8.0]]);
    let candidate = write_pfm("hand-cand.pfm", 2, &[[1.0, 2.0, 5.0], [0.0, 4.0, 8.0]]);
    let s = score_json(&["--hdr", &arg(&candidate), &arg(&reference)]);
    let rmse = (10.0f64 / 3.0).sqrt();
    assert!((s["rmse"].as_f64().unwrap() - rmse).abs() < 1e-12, "{}", s["rmse"]);
    assert_eq!(s["psnr_peak"].as_f64(), Some(8.0));
    assert!((s["psnr"].as_f64().unwrap() - 12.833_012_287).abs() < 1e-6, "{}", s["psnr"]);
}

#[derive(Deserialize)]
struct Crops {
    pairs: Vec<CropPair>,
}

#[derive(Deserialize)]
struct CropPair {
    name: String,
    hdr: bool,
    crop: [u32; 4],
    map_mean: f64,
}

#[test]
fn crops_score_the_rectangle_as_nvidia_scores_the_cropped_images() {
    let crops: Crops =
        serde_json::from_str(&std::fs::read_to_string(data().join("crops.json")).unwrap()).unwrap();
    assert!(crops.pairs.iter().any(|c| c.hdr) && crops.pairs.iter().any(|c| !c.hdr));
    for c in &crops.pairs {
        let (dir, ext) = if c.hdr { ("hdr/", "pfm") } else { ("", "png") };
        let test = arg(&data().join(format!("{dir}{}.test.{ext}", c.name)));
        let refr = arg(&data().join(format!("{dir}{}.ref.{ext}", c.name)));
        let crop = c.crop.map(|v| v.to_string()).join(",");
        let mut args = vec!["--crop", crop.as_str(), &test, &refr];
        if c.hdr {
            args.insert(0, "--hdr");
        }
        let s = score_json(&args);
        let diff = s["flip"].as_f64().unwrap() - c.map_mean;
        println!("{} crop {crop}: ours {}, NVIDIA {:.7} ({diff:+.1e})", c.name, s["flip"], c.map_mean);
        assert!(diff.abs() <= CROP_TOLERANCE, "{} {crop}: {diff:+e}", c.name);
        let [x0, y0, x1, y1] = c.crop;
        assert_eq!(s["crop"], serde_json::json!({"x0": x0, "y0": y0, "x1": x1, "y1": y1}));
        assert_eq!(
            (s["scored_width"].as_u64(), s["scored_height"].as_u64()),
            (Some((x1 - x0).into()), Some((y1 - y0).into()))
        );
    }
}

/// Runs `score` with `args`; it must fail with exit 2, one line on stderr naming `expect`.
fn refused(args: &[&str], expect: &str) {
    let mut all = vec!["score"];
    all.extend_from_slice(args);
    let (code, stdout, stderr) = lightwave(&all);
    assert_eq!(code, 2, "{args:?}: exit {code}, stderr: {stderr}");
    assert!(stdout.is_empty(), "{args:?}: {stdout}");
    assert!(!stderr.contains("panicked") && !stderr.contains("internal error"), "{args:?}: {stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{args:?}: one line expected: {stderr}");
    assert!(lines[0].starts_with("error: "), "{args:?}: {stderr}");
    assert!(lines[0].contains(expect), "{args:?}: '{}' should mention '{expect}'", lines[0]);
}

#[test]
fn bad_input_is_refused_with_one_line() {
    let png = arg(&data().join("noise.ref.png"));
    let other_size = arg(&data().join("edges.ref.png"));
    let pfm = arg(&data().join("hdr/hdr-noise.ref.pfm"));
    refused(&["/nonexistent/a.png", &png], "cannot read CANDIDATE /nonexistent/a.png");
    refused(&[&png, "/nonexistent/b.png"], "cannot read REFERENCE /nonexistent/b.png");
    let text = tmp("not-an-image.png");
    std::fs::write(&text, "hello, not a picture\n").unwrap();
    refused(&[&arg(&text), &png], "is not an image score reads");
    refused(&[&png, &other_size], "differ in size: CANDIDATE");
    refused(&[&png, &other_size], "96×64, REFERENCE");
    refused(&["--crop", "1,2,3", &png, &png], "expected X0,Y0,X1,Y1");
    refused(&["--crop", "a,b,c,d", &png, &png], "expected X0,Y0,X1,Y1");
    refused(&["--crop", "5,0,5,10", &png, &png], "the rectangle is empty");
    refused(&["--crop", "-1,0,5,10", &png, &png], "X0,Y0,X1,Y1");
    refused(&["--crop", "0,0,97,10", &png, &png], "--crop 0,0,97,10 reaches outside the 96×64 images");
    refused(&["--crop", "0,60,10,65", &png, &png], "outside");
    refused(&[&pfm, &pfm], "is a linear HDR image (PFM); pass --hdr");
    refused(&["--hdr", &png, &png], "drop --hdr");
    // A NaN, and a reference with more than half its pixels black.
    let nan = write_pfm("nan.pfm", 2, &[[1.0, f32::NAN, 0.0], [1.0, 1.0, 1.0]]);
    let ok = write_pfm("ok.pfm", 2, &[[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]);
    refused(&["--hdr", &arg(&nan), &arg(&ok)], "NaN or infinite value at pixel (0, 0)");
    let negative = write_pfm("negative.pfm", 2, &[[1.0, 1.0, 1.0], [1.0, -0.5, 1.0]]);
    refused(&["--hdr", &arg(&negative), &arg(&ok)], "negative value at pixel (1, 0)");
    let dark = write_pfm("dark.pfm", 3, &[[0.0; 3], [0.0; 3], [2.0, 2.0, 2.0]]);
    refused(&["--hdr", &arg(&ok3()), &arg(&dark)], "exposure range");
    let black = write_pfm("black.pfm", 2, &[[0.0; 3], [0.0; 3]]);
    refused(&["--hdr", &arg(&ok), &arg(&black)], "black everywhere");
    let truncated = tmp("short.pfm");
    std::fs::write(&truncated, b"PF\n4 4\n-1.0\n\0\0\0\0").unwrap();
    refused(&["--hdr", &arg(&truncated), &arg(&ok)], "cannot read CANDIDATE");
}

fn ok3() -> PathBuf {
    write_pfm("ok3.pfm", 3, &[[1.0; 3], [1.0; 3], [1.0; 3]])
}
