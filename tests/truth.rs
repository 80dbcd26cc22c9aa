//! The light model against the truth: the renderer's waves scored against the
//! independent CPU path tracer (`lightwave::truth`), which shares no code with the VPLs
//! or the gather. Small frames (160×90) keep lavapipe and the path tracer quick.
//!
//! The figures these tests hold, measured when they were written (160×90, a = 5°, K = 1
//! against one bounce; the README's quality section has the full-size ones):
//! - surface wave, exact visibility: FLIP ≈ 0.05 against the truth; volume ≈ 0.17;
//! - per-vertex indirect irradiance: relative RMSE ≈ 0.19 for the surface wave. Its mean
//!   per surface is within a few % of the truth; the error sits on the few hundred
//!   vertices where two surfaces meet (a box on the floor, a wall on the floor), whose
//!   light comes from the other surface's first centimetres, which no VPL at a distance
//!   resolves (the d_min clamp; the thesis's own "singularities at boundary edges").
mod common;

use common::with_renderer;
use glam::Vec3;
use image::RgbaImage;
use lightwave::lightwave::settings::{Mode, RenderSettings, Visibility, Wave};
use lightwave::scene::{builtin, Scene};
use lightwave::truth::flip;
use lightwave::truth::{self, PathOptions, TruthScene};
use std::path::PathBuf;
use std::sync::OnceLock;

const W: u32 = 160;
const H: u32 = 90;

/// The truth of a scene: its picture (sRGB, as the renderer's) and per-vertex indirect.
struct Truth {
    image: RgbaImage,
    indirect: Vec<Vec3>,
}

fn path_truth(scene: &Scene, bounces: u32) -> Truth {
    let traced = TruthScene::new(scene);
    let opts = PathOptions { bounces, spp: 256, seed: 7 };
    let image = truth::render(&traced, &scene.camera, W, H, &opts, false).to_srgb8();
    let indirect = truth::vertex_irradiance(&traced, 1024, &opts).into_iter().map(|v| v.indirect).collect();
    Truth { image, indirect }
}

/// The Cornell box's one-bounce truth, shared by the tests that need it.
fn cornell_truth() -> &'static Truth {
    static TRUTH: OnceLock<Truth> = OnceLock::new();
    TRUTH.get_or_init(|| path_truth(&builtin("cornell").unwrap(), 1))
}

fn settings(wave: Wave, mode: Mode, vpls_per_ray: u32) -> RenderSettings {
    RenderSettings { width: W, height: H, sm_ratio: 1.0, wave, mode, vpls_per_ray, ..Default::default() }
}

/// One frame: the picture and the per-vertex V·E_ind (none in direct mode, which has no
/// gather), under validation.
fn render(scene: &Scene, s: RenderSettings) -> (RgbaImage, Vec<Vec3>) {
    let indirect = s.mode.has_indirect();
    with_renderer(scene.clone(), s, |r| {
        r.render().unwrap();
        (r.read_color(), if indirect { r.read_irradiance().unwrap() } else { Vec::new() })
    })
}

fn flip_against(truth: &RgbaImage, image: &RgbaImage) -> f64 {
    flip::mean(&flip::flip_map(truth, image, flip::default_pixels_per_degree()))
}

fn relative_rmse(a: &[Vec3], truth: &[Vec3]) -> f64 {
    let err: f64 = a.iter().zip(truth).map(|(x, y)| f64::from((*x - *y).length_squared())).sum();
    let norm: f64 = truth.iter().map(|y| f64::from(y.length_squared())).sum();
    (err / norm).sqrt()
}

/// Σ luminance of `a` over Σ that of `truth`, over one object's vertices.
fn mean_ratio(scene: &Scene, object: &str, a: &[Vec3], truth: &[Vec3]) -> f64 {
    let o = scene.object(object).unwrap();
    let range = o.first_vertex..o.first_vertex + o.vertex_count;
    let lum = |v: &Vec3| f64::from(v.dot(Vec3::new(0.2126, 0.7152, 0.0722)));
    a[range.clone()].iter().map(lum).sum::<f64>() / truth[range].iter().map(lum).sum::<f64>()
}

#[test]
fn the_surface_wave_with_exact_visibility_is_close_to_the_path_traced_truth() {
    let scene = builtin("cornell").unwrap();
    let truth = cornell_truth();
    let (surface, e_surface) = render(&scene, settings(Wave::Surface, Mode::Reference, 1));
    let (volume, e_volume) = render(&scene, settings(Wave::Volume, Mode::Reference, 5));
    let (f_surface, f_volume) = (flip_against(&truth.image, &surface), flip_against(&truth.image, &volume));
    assert!(f_surface <= 0.08, "surface wave FLIP {f_surface:.4}");
    assert!(f_volume > f_surface + 0.05, "volume {f_volume:.4} vs surface {f_surface:.4}");
    let rel = relative_rmse(&e_surface, &truth.indirect);
    println!("Cornell box: FLIP {f_surface:.4}, per-vertex relative RMSE {rel:.4}");
    assert!(
        rel <= 0.10,
        "per-vertex relative RMSE {rel:.4} (volume: {:.4})",
        relative_rmse(&e_volume, &truth.indirect)
    );
    // No surface is biased: each gets its share of the true indirect light.
    for object in ["floor", "ceiling", "back-wall", "left-wall", "right-wall", "tall-box", "short-box"] {
        let ratio = mean_ratio(&scene, object, &e_surface, &truth.indirect);
        assert!((0.85..=1.15).contains(&ratio), "{object}: {ratio:.3} of the truth");
    }
    // The ceiling, lit only indirectly, is where the thesis's wave fails most.
    assert!(mean_ratio(&scene, "ceiling", &e_volume, &truth.indirect) < 0.3);
}

#[test]
fn colour_bleeds_from_the_walls_onto_the_tall_box() {
    // The red wall is at x = -1, the green one at x = +1. The tall box's face towards the
    // red wall must be redder (R/G) than its face towards the green wall, by 15% at least,
    // as it is in the truth. The thesis's VPLs carry the light's colour only.
    let scene = builtin("cornell").unwrap();
    let tall = scene.object("tall-box").unwrap();
    let faces = |e: &[Vec3]| {
        let (mut red_side, mut green_side) = (Vec3::ZERO, Vec3::ZERO);
        let range = tall.first_vertex..tall.first_vertex + tall.vertex_count;
        for (n, e) in scene.mesh.normals[range.clone()].iter().zip(&e[range]) {
            if n.x < -0.9 {
                red_side += *e;
            } else if n.x > 0.9 {
                green_side += *e;
            }
        }
        (red_side.x / red_side.y) / (green_side.x / green_side.y)
    };
    let truth = faces(&cornell_truth().indirect);
    let surface = faces(&render(&scene, settings(Wave::Surface, Mode::IndirectNoShadows, 1)).1);
    let volume = faces(&render(&scene, settings(Wave::Volume, Mode::IndirectNoShadows, 5)).1);
    assert!(truth >= 1.15, "the truth bleeds: {truth:.3}");
    assert!(surface >= 1.15, "surface wave: {surface:.3} (truth {truth:.3})");
    assert!((volume - 1.0).abs() < 0.02, "volume wave: no bleeding, {volume:.3}");
}

#[test]
fn more_bounces_of_the_surface_wave_converge_to_the_multi_bounce_truth() {
    // The surface wave with exact visibility (its near field included), K = 1 and K = 3,
    // against the path tracer's three-bounce irradiance: K = 3 must be closer.
    let scene = builtin("cornell").unwrap();
    let traced = TruthScene::new(&scene);
    let opts = PathOptions { bounces: 3, spp: 1, seed: 3 };
    let truth: Vec<Vec3> =
        truth::vertex_irradiance(&traced, 1024, &opts).into_iter().map(|v| v.indirect).collect();
    let error =
        |k: u32| relative_rmse(&render(&scene, settings(Wave::Surface, Mode::Reference, k)).1, &truth);
    let (one, three) = (error(1), error(3));
    assert!(three < 0.8 * one, "K = 3: {three:.4}, K = 1: {one:.4}");
}

#[test]
fn the_best_shadow_mapped_mode_of_the_surface_wave_is_near_the_truth_and_beats_the_volume_waves() {
    let scene = builtin("cornell").unwrap();
    let truth = cornell_truth();
    let best = |wave: Wave, k: u32| {
        let modes = [(Mode::Accurate, Visibility::Global), (Mode::Accurate, Visibility::Clustered)];
        let modes = modes
            .into_iter()
            .chain([(Mode::Integrated, Visibility::Global), (Mode::Integrated, Visibility::Clustered)]);
        modes
            .map(|(mode, visibility)| {
                let s = RenderSettings { visibility, indirect_shadow_maps: 10, ..settings(wave, mode, k) };
                flip_against(&truth.image, &render(&scene, s).0)
            })
            .fold(f64::INFINITY, f64::min)
    };
    let (surface, volume) = (best(Wave::Surface, 1), best(Wave::Volume, 5));
    assert!(surface <= 0.12, "surface wave's best shadow-mapped mode: FLIP {surface:.4}");
    assert!(surface < volume, "surface {surface:.4}, volume {volume:.4}");
}

/// A temporary folder, removed on drop.
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn the_surface_wave_is_close_to_the_truth_on_a_textured_gltf_scene() {
    // The built-in textured Cornell box, written as glTF 2.0 (geometry, materials, the
    // checker PNG, the light and the camera) and loaded back as any file would be.
    let dir = TempDir(std::env::temp_dir().join(format!("lw-truth-textured-{}", std::process::id())));
    let paths = lightwave::scene::export::export_builtin("cornell-textured", &dir.0).unwrap();
    let options = lightwave::scene::gltf::LoadOptions { no_refine: true, ..Default::default() };
    let (scene, _) = lightwave::scene::gltf::load(&paths[0], &options).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.textures.len(), 1, "the tall box is textured");
    let truth = path_truth(&scene, 1);
    let (surface, e_surface) = render(&scene, settings(Wave::Surface, Mode::Reference, 1));
    let (volume, _) = render(&scene, settings(Wave::Volume, Mode::Reference, 5));
    let (f_surface, f_volume) = (flip_against(&truth.image, &surface), flip_against(&truth.image, &volume));
    assert!(f_surface <= 0.08, "surface wave FLIP {f_surface:.4} (volume {f_volume:.4})");
    assert!(f_surface < f_volume, "surface {f_surface:.4}, volume {f_volume:.4}");
    let rel = relative_rmse(&e_surface, &truth.indirect);
    println!("textured glTF box: FLIP {f_surface:.4}, per-vertex relative RMSE {rel:.4}");
    assert!(rel <= 0.10, "per-vertex relative RMSE {rel:.4}");
    // The texture changes the colour of the light the box sends onto the floor: per
    // channel, the floor's light with the checker over its light without, as the truth
    // has it (the untextured truth is the plain Cornell box's).
    let floor = scene.object("floor").unwrap();
    let on_floor =
        |e: &[Vec3]| e[floor.first_vertex..floor.first_vertex + floor.vertex_count].iter().sum::<Vec3>();
    // Ours from the plain box as loaded from glTF too (the committed asset is its
    // export), so both frames trace the same rays: the file's light direction differs
    // from the built-in's in the 7th digit, enough to move a ray that grazes a corner.
    let (plain_scene, _) =
        lightwave::scene::gltf::load(std::path::Path::new("assets/cornell.gltf"), &options)
            .unwrap_or_else(|e| panic!("{e}"));
    let plain = render(&plain_scene, settings(Wave::Surface, Mode::Reference, 1)).1;
    let ours = on_floor(&e_surface) / on_floor(&plain);
    let truths = on_floor(&truth.indirect) / on_floor(&cornell_truth().indirect);
    assert!(
        (ours - truths).abs().max_element() < 0.03,
        "textured / plain on the floor: {ours} vs the truth's {truths}"
    );
    assert!((truths - Vec3::ONE).abs().max_element() > 0.03, "the texture matters: {truths}");
}

#[test]
fn every_mode_of_both_waves_renders_under_validation_with_its_vpls() {
    let scene = builtin("cornell").unwrap();
    for wave in [Wave::Surface, Wave::Volume] {
        for (mode, visibility) in [
            (Mode::Direct, Visibility::Global),
            (Mode::IndirectNoShadows, Visibility::Global),
            (Mode::Accurate, Visibility::Global),
            (Mode::Accurate, Visibility::Clustered),
            (Mode::Integrated, Visibility::Global),
            (Mode::Integrated, Visibility::Clustered),
            (Mode::Reference, Visibility::Global),
        ] {
            let s =
                RenderSettings { width: 64, height: 36, visibility, angle: 15, ..settings(wave, mode, 2) };
            // with_renderer asserts zero validation errors and no leak at device destruction.
            let (image, e) = render(&scene, s);
            let lit = image.pixels().filter(|p| p[0] > 0 || p[1] > 0).count();
            assert!(lit > 64 * 36 / 10, "{wave:?} {mode:?}: the room is lit ({lit} pixels)");
            let indirect: f32 = e.iter().map(|v| v.length()).sum();
            assert_eq!(indirect > 0.0, mode != Mode::Direct, "{wave:?} {mode:?} {visibility:?}");
        }
    }
}

#[test]
fn render_reports_its_wave_and_vpl_count_in_the_json() {
    let out = std::env::temp_dir().join(format!("lw-truth-json-{}.png", std::process::id()));
    let json = |wave: &str| {
        let o = out.display().to_string();
        let args =
            ["render", "--mode", "indirect-no-shadows", "--wave", wave, "--width", "64", "--height", "36"];
        let output = std::process::Command::new(env!("CARGO_BIN_EXE_lightwave"))
            .args(args)
            .args(["--sm-ratio", "1", "--validate", "--json", "--out", &o])
            .output()
            .unwrap();
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
        serde_json::from_slice::<serde_json::Value>(&output.stdout).unwrap()
    };
    let (surface, volume) = (json("surface"), json("volume"));
    assert_eq!((surface["wave"].as_str(), volume["wave"].as_str()), (Some("surface"), Some("volume")));
    assert_eq!(volume["vpl_count"], 6485, "the thesis's count");
    let traced = surface["vpl_count"].as_u64().unwrap();
    assert!(traced > 1000 && traced < 6485, "lit rays that landed, up to 5 bounces: {traced}");
    let _ = std::fs::remove_file(&out);
}

#[test]
fn a_surface_wave_that_lands_nowhere_leaves_no_indirect_light_in_any_mode() {
    // The spot outside the open front, pointing away from the room: every ray leaves the
    // scene, so the wave is empty; every mode must still render, under validation.
    let mut scene = builtin("cornell").unwrap();
    (scene.light.position, scene.light.direction) = (Vec3::new(0.0, 1.0, 3.0), Vec3::Z);
    for (mode, visibility) in [
        (Mode::IndirectNoShadows, Visibility::Global),
        (Mode::Accurate, Visibility::Clustered),
        (Mode::Integrated, Visibility::Global),
        (Mode::Integrated, Visibility::Clustered),
        (Mode::Reference, Visibility::Global),
    ] {
        let s = RenderSettings { width: 64, height: 36, visibility, ..settings(Wave::Surface, mode, 2) };
        let vpls = with_renderer(scene.clone(), s.clone(), |r| {
            r.render().unwrap();
            assert!(r.read_irradiance().unwrap().iter().all(|e| *e == Vec3::ZERO), "{mode:?}");
            r.vpls().len()
        });
        assert_eq!(vpls, 0, "{mode:?} {visibility:?}");
    }
}
