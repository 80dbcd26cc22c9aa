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
use glam::{Vec2, Vec3};
use image::RgbaImage;
use lightwave::app::quality::flip;
use lightwave::lightwave::ground_truth::reference_irradiance;
use lightwave::lightwave::reference::default_d_min;
use lightwave::lightwave::settings::{Mode, RenderSettings, Visibility, Wave};
use lightwave::lightwave::surface_wave::{trace_surface_wave, SurfaceScene};
use lightwave::scene::{builtin, Scene};
use lightwave::truth::{self, PathOptions, TruthScene};
use serde_json::json;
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
    assert!(
        rel < 0.25,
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
    // The CPU reference of the same gather (exact visibility), K = 1 and K = 3, against
    // the path tracer's three-bounce irradiance: K = 3 must be closer.
    let scene = builtin("cornell").unwrap();
    let traced = TruthScene::new(&scene);
    let opts = PathOptions { bounces: 3, spp: 1, seed: 3 };
    let truth: Vec<Vec3> =
        truth::vertex_irradiance(&traced, 1024, &opts).into_iter().map(|v| v.indirect).collect();
    let surfaces = SurfaceScene::new(&scene);
    let d_min = default_d_min(&scene.bounds());
    let error = |k: u32| {
        let vpls = trace_surface_wave(&scene.light, 5, k, &surfaces);
        let mesh = &scene.mesh;
        relative_rmse(&reference_irradiance(mesh, &mesh.positions, &mesh.normals, &vpls, d_min), &truth)
    };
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

/// The Cornell box written as a glTF 2.0 file with a texture: one mesh primitive per
/// object, a material of the object's albedo, and the tall box textured with a 4×4
/// blue/yellow checker through TEXCOORD_0. The light and camera are set from the
/// built-in scene after loading (the file carries geometry and materials only).
fn write_textured_room(dir: &std::path::Path) -> PathBuf {
    let scene = builtin("cornell").unwrap();
    let m = &scene.mesh;
    let uv_of = |p: Vec3| Vec2::new(p.x * 2.0 + p.z * 2.0, p.y * 2.0);
    let (mut bin, mut views, mut accessors, mut primitives, mut materials) =
        (Vec::<u8>::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut push = |bytes: &[u8], accessor: serde_json::Value, bin: &mut Vec<u8>| {
        views.push(json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len() }));
        bin.extend_from_slice(bytes);
        let mut a = accessor;
        a["bufferView"] = json!(views.len() - 1);
        accessors.push(a);
        accessors.len() - 1
    };
    for (i, o) in scene.objects.iter().enumerate() {
        let verts = o.first_vertex..o.first_vertex + o.vertex_count;
        let f32s = |v: Vec<f32>| bytemuck::cast_slice::<f32, u8>(&v).to_vec();
        let positions: Vec<f32> = m.positions[verts.clone()].iter().flat_map(|p| p.to_array()).collect();
        let (lo, hi) = (
            m.positions[verts.clone()].iter().fold(Vec3::MAX, |a, p| a.min(*p)),
            m.positions[verts.clone()].iter().fold(Vec3::MIN, |a, p| a.max(*p)),
        );
        let pos = push(
            &f32s(positions),
            json!({ "componentType": 5126, "count": o.vertex_count, "type": "VEC3", "min": lo.to_array(), "max": hi.to_array() }),
            &mut bin,
        );
        let normals: Vec<f32> = m.normals[verts.clone()].iter().flat_map(|n| n.to_array()).collect();
        let nrm = push(
            &f32s(normals),
            json!({ "componentType": 5126, "count": o.vertex_count, "type": "VEC3" }),
            &mut bin,
        );
        let uvs: Vec<f32> = m.positions[verts.clone()].iter().flat_map(|p| uv_of(*p).to_array()).collect();
        let uv = push(
            &f32s(uvs),
            json!({ "componentType": 5126, "count": o.vertex_count, "type": "VEC2" }),
            &mut bin,
        );
        let tris = o.first_triangle * 3..(o.first_triangle + o.triangle_count) * 3;
        let indices: Vec<u32> = m.indices[tris].iter().map(|&v| v - o.first_vertex as u32).collect();
        let idx = push(
            bytemuck::cast_slice(&indices),
            json!({ "componentType": 5125, "count": indices.len(), "type": "SCALAR" }),
            &mut bin,
        );
        let albedo = m.albedo[o.first_vertex];
        let mut pbr =
            json!({ "baseColorFactor": [albedo.x, albedo.y, albedo.z, 1.0], "metallicFactor": 0.0 });
        if o.name == "tall-box" {
            pbr["baseColorTexture"] = json!({ "index": 0 });
        }
        materials.push(json!({ "name": o.name, "pbrMetallicRoughness": pbr }));
        primitives.push(json!({ "name": o.name, "primitives": [{ "attributes": { "POSITION": pos, "NORMAL": nrm, "TEXCOORD_0": uv }, "indices": idx, "material": i }] }));
    }
    let checker = RgbaImage::from_fn(4, 4, |x, y| {
        if (x + y) % 2 == 0 {
            image::Rgba([40, 60, 230, 255])
        } else {
            image::Rgba([240, 220, 40, 255])
        }
    });
    checker.save(dir.join("checker.png")).unwrap();
    std::fs::write(dir.join("room.bin"), &bin).unwrap();
    let nodes: Vec<_> =
        (0..primitives.len()).map(|i| json!({ "mesh": i, "name": scene.objects[i].name })).collect();
    let doc = json!({
        "asset": { "version": "2.0", "generator": "lightwave tests" },
        "scene": 0,
        "scenes": [{ "nodes": (0..nodes.len()).collect::<Vec<_>>() }],
        "nodes": nodes,
        "meshes": primitives,
        "materials": materials,
        "textures": [{ "source": 0 }],
        "images": [{ "uri": "checker.png" }],
        "buffers": [{ "uri": "room.bin", "byteLength": bin.len() }],
        "bufferViews": views,
        "accessors": accessors,
    });
    let path = dir.join("room.gltf");
    std::fs::write(&path, serde_json::to_string_pretty(&doc).unwrap()).unwrap();
    path
}

#[test]
fn the_surface_wave_is_close_to_the_truth_on_a_textured_gltf_room() {
    let dir = TempDir(std::env::temp_dir().join(format!("lw-truth-room-{}", std::process::id())));
    std::fs::create_dir_all(&dir.0).unwrap();
    let path = write_textured_room(&dir.0);
    let options = lightwave::scene::gltf::LoadOptions { no_refine: true, ..Default::default() };
    let (mut scene, _) = lightwave::scene::gltf::load(&path, &options).unwrap_or_else(|e| panic!("{e}"));
    let builtin = builtin("cornell").unwrap();
    (scene.light, scene.camera) = (builtin.light, builtin.camera);
    assert_eq!(scene.textures.len(), 1, "the tall box is textured");
    let truth = path_truth(&scene, 1);
    let (surface, e_surface) = render(&scene, settings(Wave::Surface, Mode::Reference, 1));
    let (volume, _) = render(&scene, settings(Wave::Volume, Mode::Reference, 5));
    let (f_surface, f_volume) = (flip_against(&truth.image, &surface), flip_against(&truth.image, &volume));
    assert!(f_surface <= 0.08, "surface wave FLIP {f_surface:.4} (volume {f_volume:.4})");
    assert!(f_surface < f_volume, "surface {f_surface:.4}, volume {f_volume:.4}");
    let rel = relative_rmse(&e_surface, &truth.indirect);
    assert!(rel < 0.25, "per-vertex relative RMSE {rel:.4}");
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
