//! Bad input on the command line: one clear line on stderr, exit code 2, no panic, and
//! (where a device was opened) no validation error or leak.
mod common;

use common::lightwave;

/// Runs `render` with `extra` flags (small and validated) and checks the refusal.
fn refused(extra: &[&str], expect_in_message: &str) {
    let out_png = std::env::temp_dir().join(format!("lightwave-bad-{}.png", std::process::id()));
    let out_arg = out_png.display().to_string();
    let mut args = vec!["render", "--validate", "--out", &out_arg];
    for (flag, small) in [("--width", "64"), ("--height", "36")] {
        if !extra.contains(&flag) {
            args.extend([flag, small]);
        }
    }
    args.extend_from_slice(extra);
    let (code, _stdout, stderr) = lightwave(&args);
    assert_eq!(code, 2, "{extra:?}: exit code {code}, stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "{extra:?} panicked: {stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{extra:?}: one line expected, got: {stderr}");
    assert!(
        lines[0].contains(expect_in_message),
        "{extra:?}: '{}' should mention '{expect_in_message}'",
        lines[0]
    );
    assert!(!stderr.contains("Validation Error"), "{extra:?}: {stderr}");
}

#[test]
fn zero_and_huge_sizes_are_refused() {
    refused(&["--width", "0"], "--width 0");
    refused(&["--height", "0"], "--height 0");
    refused(&["--width", "100000"], "--width 100000");
    refused(&["--width", "-5"], "-5");
    refused(&["--height", "lots"], "lots");
}

#[test]
fn unknown_scene_is_refused_with_the_list() {
    refused(&["--scene", "sponza"], "cornell, cornell-dense");
}

#[test]
fn sm_ratio_outside_the_set_is_refused() {
    refused(&["--sm-ratio", "1.5"], "--sm-ratio 1.5");
    refused(&["--sm-ratio", "0"], "--sm-ratio 0");
}

#[test]
fn unwritable_or_non_png_out_is_refused() {
    let (code, _, stderr) =
        lightwave(&["render", "--width", "64", "--height", "36", "--out", "/nonexistent-dir/x.png"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("cannot write --out /nonexistent-dir/x.png"), "{stderr}");
    let (code, _, stderr) = lightwave(&["render", "--out", "picture.jpg"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("must end in .png"), "{stderr}");
}

#[test]
fn bad_wave_parameters_are_refused() {
    refused(&["--angle", "7"], "--angle 7");
    refused(&["--angle", "0"], "--angle");
    refused(&["--vpls-per-ray", "0"], "--vpls-per-ray");
    refused(&["--vpls-per-ray", "17"], "--vpls-per-ray");
}

#[test]
fn unknown_device_is_refused_after_a_clean_teardown() {
    // This fails after the instance exists: the error path must destroy it cleanly, and the
    // validation layer (on) must have nothing to say.
    refused(&["--device", "no-such-gpu"], "no-such-gpu");
}

#[test]
fn a_good_render_reports_zero_validation_errors_in_json() {
    let out_png = std::env::temp_dir().join(format!("lightwave-good-{}.png", std::process::id()));
    let out = out_png.display().to_string();
    let (code, stdout, stderr) =
        lightwave(&["render", "--validate", "--json", "--width", "96", "--height", "54", "--out", &out]);
    assert_eq!(code, 0, "{stderr}");
    let json: serde_json::Value = serde_json::from_str(&stdout).expect("stdout is one JSON object");
    assert_eq!(json["validation"]["enabled"], true);
    assert_eq!(json["validation"]["errors"], 0);
    assert_eq!(json["shadow_maps"]["width"], 288);
    assert_eq!(json["shadow_maps"]["count"], 1);
    assert_eq!(json["vertices"], 6520);
    let total: u64 =
        json["allocations"].as_array().unwrap().iter().map(|a| a["bytes"].as_u64().unwrap()).sum();
    assert_eq!(total, json["total_bytes"].as_u64().unwrap());
    let png = image::open(&out_png).expect("a valid PNG");
    assert_eq!((png.width(), png.height()), (96, 54));
    let _ = std::fs::remove_file(out_png);
}

#[test]
fn no_vulkan_device_names_the_packages_to_install() {
    // Point the loader at a driver manifest that does not exist: no device at all.
    let out = common::lightwave_without_driver(&[
        "render",
        "--width",
        "64",
        "--height",
        "36",
        "--out",
        "/tmp/lightwave-no-device.png",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("mesa-vulkan-drivers"), "{stderr}");
    assert!(!std::path::Path::new("/tmp/lightwave-no-device.png").exists(), "no PNG is left behind");
}

#[test]
fn the_gltf_refinement_flags_are_refused_for_a_built_in_scene() {
    // Nothing would read them; and the two contradict each other.
    refused(&["--max-edge", "0.1"], "apply to .gltf/.glb scenes only");
    refused(&["--no-refine"], "apply to .gltf/.glb scenes only");
    let (code, _, stderr) = lightwave(&["render", "--max-edge", "0.1", "--no-refine"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("cannot be used with"), "{stderr}");
}

#[test]
fn a_cut_error_without_the_cut_gather_is_refused() {
    // Nothing would read it: the full gather sums every VPL.
    refused(&["--cut-error", "0.01"], "--cut-error applies to --gather cut only");
    refused(&["--gather", "full", "--cut-error", "0.01"], "--cut-error applies to --gather cut only");
    refused(&["--gather", "cut", "--cut-error", "0"], "--cut-error 0 is out of range");
    let (code, _, stderr) = lightwave(&["compare", "--cut-error", "0.01", "--out", "/tmp/never-compare"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--cut-error applies to --gather cut only"), "{stderr}");
    assert!(!std::path::Path::new("/tmp/never-compare").exists(), "nothing half-written");
}
