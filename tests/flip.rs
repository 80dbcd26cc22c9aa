//! The project's LDR-FLIP (`lightwave::truth::flip`) against NVIDIA's reference
//! implementation (the `flip-evaluator` package), on the fixed image pairs in
//! `tests/data/flip/`. NVIDIA's figures were recorded once by
//! `scripts/flip-reference.sh` into `reference.json` (means for every pair, whole
//! per-pixel maps for a few), so this test needs neither Python nor the package.
//! docs/flip.md has the table and how to regenerate it.
use image::RgbaImage;
use lightwave::truth::flip;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// |ours − NVIDIA's| allowed for a mean, against the float64 mean of NVIDIA's own map.
/// Both run the same float32 pipeline, so what is left is rounding: at most 2.5e-6 on
/// these pairs (docs/flip.md); the bound leaves room for another CPU's libm.
const MEAN_TOLERANCE: f64 = 1e-5;
/// Against the mean the package reports, which it sums in float32: that sum drifts by
/// up to 2.3e-5 here (on the uniform black/white map).
const REPORTED_MEAN_TOLERANCE: f64 = 1e-4;
/// The 99th percentile of the per-pixel |ours − NVIDIA's|, and the largest one
/// (measured: 4.1e-4 and 7.2e-4, float32 rounding where the colour error is all but 0;
/// docs/flip.md).
const MAP_P99_TOLERANCE: f32 = 1e-3;
const MAP_MAX_TOLERANCE: f32 = 2e-3;

#[derive(Deserialize)]
struct Reference {
    version: String,
    pixels_per_degree: f64,
    pairs: Vec<Pair>,
}

#[derive(Deserialize)]
struct Pair {
    name: String,
    width: u32,
    height: u32,
    /// As the package reports it (summed in float32).
    mean: f64,
    /// The float64 mean of the package's map.
    map_mean: f64,
    map: Option<String>,
}

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/flip")
}

fn reference() -> Reference {
    let text =
        std::fs::read_to_string(data_dir().join("reference.json")).expect("tests/data/flip/reference.json");
    serde_json::from_str(&text).expect("reference.json parses")
}

fn load(pair: &Pair, which: &str) -> RgbaImage {
    let path = data_dir().join(format!("{}.{which}.png", pair.name));
    let img = image::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgba8();
    assert_eq!(img.dimensions(), (pair.width, pair.height), "{}", path.display());
    img
}

fn ours(pair: &Pair) -> Vec<f32> {
    flip::flip_map(&load(pair, "ref"), &load(pair, "test"), flip::default_pixels_per_degree())
}

fn read_map(file: &str, len: usize) -> Vec<f32> {
    let bytes = std::fs::read(data_dir().join(file)).expect(file);
    assert_eq!(bytes.len(), 4 * len, "{file}: size");
    bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()
}

#[test]
fn the_observer_is_nvidias_default() {
    // The recorded figures are only comparable if both saw the pairs from the same
    // distance: 0.7 m from a 0.7 m wide 3840-pixel monitor, ≈ 67.02 pixels per degree.
    let r = reference();
    let ppd = f64::from(flip::default_pixels_per_degree());
    assert!((ppd - r.pixels_per_degree).abs() < 1e-4, "ours {ppd}, NVIDIA's {}", r.pixels_per_degree);
    assert!(r.pairs.len() >= 8, "{} pairs", r.pairs.len());
}

#[test]
fn means_match_nvidias() {
    let r = reference();
    let mut failures = Vec::new();
    println!("pair               ours       NVIDIA {} (its map)  difference", r.version);
    for pair in &r.pairs {
        let mean = flip::mean(&ours(pair));
        let diff = mean - pair.map_mean;
        println!("{:18} {mean:.7}  {:.7} ({:.7})  {diff:+.1e}", pair.name, pair.mean, pair.map_mean);
        if diff.abs() > MEAN_TOLERANCE {
            failures.push(format!("{}: ours {mean:.7}, NVIDIA's map {:.7}", pair.name, pair.map_mean));
        }
        if (mean - pair.mean).abs() > REPORTED_MEAN_TOLERANCE {
            failures.push(format!("{}: ours {mean:.7}, NVIDIA's reported {:.7}", pair.name, pair.mean));
        }
    }
    assert!(failures.is_empty(), "means off: {failures:#?}");
}

#[test]
fn maps_match_nvidias() {
    let r = reference();
    let mut checked = 0;
    for pair in &r.pairs {
        let Some(file) = &pair.map else { continue };
        let ours = ours(pair);
        let theirs = read_map(file, ours.len());
        let mut diffs: Vec<f32> = ours.iter().zip(&theirs).map(|(a, b)| (a - b).abs()).collect();
        diffs.sort_by(f32::total_cmp);
        let p99 = diffs[(diffs.len() * 99) / 100];
        let max = diffs[diffs.len() - 1];
        println!("{:18} per-pixel |Δ|: p99 {p99:.2e}, max {max:.2e}", pair.name);
        assert!(p99 <= MAP_P99_TOLERANCE, "{}: p99 |Δ| {p99}", pair.name);
        assert!(max <= MAP_MAX_TOLERANCE, "{}: max |Δ| {max}", pair.name);
        checked += 1;
    }
    assert!(checked >= 2, "only {checked} maps recorded");
}
