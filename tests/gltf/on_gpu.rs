//! On the GPU: glTF scenes render, textures show, refinement smooths, sequences animate.
use super::*;

use super::common;
use lightwave::lightwave::settings::{Mode, RenderSettings};

fn frame(scene: Scene, mode: Mode) -> image::RgbaImage {
    let settings = RenderSettings { width: 160, height: 90, sm_ratio: 1.0, mode, ..Default::default() };
    common::with_renderer(scene, settings, |r| {
        r.render().unwrap();
        r.read_color()
    })
}

#[test]
fn the_cornell_asset_renders_like_the_builtin_scene() {
    let (loaded, _) = load_ok(&asset("cornell.gltf"), &LoadOptions::default());
    for mode in [Mode::Direct, Mode::IndirectNoShadows] {
        let (a, b) = (frame(loaded.clone(), mode), frame(scene::builtin("cornell").unwrap(), mode));
        // The same triangles with positions equal to 1e-6 and the same light: the pictures
        // agree to within one 8-bit step on average; the worst pixel may differ where a
        // triangle edge passes exactly through a pixel centre.
        let diffs: Vec<i32> =
            a.as_raw().iter().zip(b.as_raw()).map(|(x, y)| (*x as i32 - *y as i32).abs()).collect();
        let mean = diffs.iter().sum::<i32>() as f64 / diffs.len() as f64;
        assert!(mean < 0.5, "{mode:?}: mean absolute difference {mean}");
    }
}

/// A square floor (half-size 1) seen straight down by a camera, lit by a spot above it.
fn lit_floor_doc(textured: bool) -> (Doc, Value) {
    let mut doc = Doc::default();
    let (corners, uvs) = floor_corners(1.0);
    let position = doc.vec3s(&corners);
    let normal = doc.vec3s(&[[0.0, 1.0, 0.0]; 4]);
    let uv = doc.vec2s(&uvs);
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3]);
    // -Z (a camera's and a light's forward) turned onto -Y: a quarter turn about +X.
    let down = [-std::f32::consts::FRAC_1_SQRT_2, 0.0, 0.0, std::f32::consts::FRAC_1_SQRT_2];
    let mut primitive =
        json!({ "attributes": { "POSITION": position, "NORMAL": normal }, "indices": indices });
    let mut rest = json!({
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": { "KHR_lights_punctual": { "lights": [
            { "type": "spot", "intensity": 8.0, "spot": { "innerConeAngle": 0.9, "outerConeAngle": 1.1 } } ] } },
        "scenes": [{ "nodes": [0, 1, 2] }],
        "nodes": [
            { "name": "floor", "mesh": 0 },
            { "name": "eye", "camera": 0, "translation": [0.0, 2.6, 0.0], "rotation": down },
            { "name": "lamp", "translation": [0.0, 1.5, 0.0], "rotation": down,
              "extensions": { "KHR_lights_punctual": { "light": 0 } } },
        ],
        "cameras": [{ "type": "perspective", "perspective": { "yfov": 0.9, "znear": 0.05, "zfar": 10.0 } }],
    });
    if textured {
        primitive["attributes"]["TEXCOORD_0"] = json!(uv);
        primitive["material"] = json!(0);
        rest["images"] = json!([{ "uri": "checker.png" }]);
        rest["textures"] = json!([{ "source": 0 }]);
        rest["materials"] = json!([{ "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } } }]);
    }
    rest["meshes"] = json!([{ "primitives": [primitive] }]);
    (doc, rest)
}

#[test]
fn a_textured_quad_shows_its_checker_in_the_render() {
    let dir = temp_dir("texture-render");
    checkerboard().save(dir.join("checker.png")).unwrap();
    let (doc, rest) = lit_floor_doc(true);
    let (scene, _) = load_ok(&doc.write_gltf(&dir, "checker", rest), &LoadOptions::default());
    let settings =
        RenderSettings { width: 160, height: 90, sm_ratio: 1.0, mode: Mode::Direct, ..Default::default() };
    let image = frame(scene.clone(), Mode::Direct);
    // Each 2×2-texel square of the checker covers a quarter of the floor's width; its
    // centre is at uv ((2i + 1) / 8, (2j + 1) / 8), i.e. x = 2u − 1, z = 2v − 1.
    let (mut red, mut white) = (0, 0);
    for j in 0..4 {
        for i in 0..4 {
            let (u, v) = ((2 * i + 1) as f32 / 8.0, (2 * j + 1) as f32 / 8.0);
            let px =
                common::project_to_pixel(&scene, &settings, Vec3::new(2.0 * u - 1.0, 0.0, 2.0 * v - 1.0))
                    .unwrap();
            let c = common::mean_rgb(&image, px);
            if (i + j) % 2 == 0 {
                assert!(
                    c.x > 20.0 && (c.x - c.y).abs() < 0.1 * c.x,
                    "square ({i}, {j}) should be white: {c}"
                );
                white += 1;
            } else {
                assert!(c.x > 2.0 * c.y, "square ({i}, {j}) should be red: {c}");
                red += 1;
            }
        }
    }
    assert_eq!((red, white), (8, 8));
}

#[test]
fn a_two_triangle_floor_gets_smooth_indirect_light_once_refined() {
    let dir = temp_dir("refined-light");
    let (doc, rest) = lit_floor_doc(false);
    let path = doc.write_gltf(&dir, "floor", rest);
    // The volume wave: its VPLs float above the floor and light it. (The surface wave's
    // would lie on the floor itself, which then gets no indirect light at all, rightly.)
    let settings = RenderSettings {
        width: 160,
        height: 90,
        sm_ratio: 1.0,
        mode: Mode::IndirectNoShadows,
        wave: lightwave::lightwave::settings::Wave::Volume,
        ..Default::default()
    };
    let gathered = |options: &LoadOptions| {
        let (scene, _) = load_ok(&path, options);
        let irradiance = common::with_renderer(scene.clone(), settings.clone(), |r| {
            r.render().unwrap();
            r.read_irradiance().unwrap()
        });
        (scene, irradiance)
    };
    let (coarse, coarse_e) = gathered(&no_refine());
    let (fine, fine_e) = gathered(&LoadOptions::default());
    assert_eq!(coarse.mesh.vertex_count(), 4, "two triangles: four samples");
    assert!(fine.mesh.vertex_count() > 100, "refined: {} samples", fine.mesh.vertex_count());
    // The truth at the centre is the refined vertex there; the coarse mesh can only
    // interpolate its four corners, which all lie far from the light's foot.
    let at_centre = |s: &Scene, e: &[Vec3]| {
        let v = (0..s.mesh.vertex_count())
            .min_by(|&a, &b| s.mesh.positions[a].length().total_cmp(&s.mesh.positions[b].length()))
            .unwrap();
        (s.mesh.positions[v], e[v].y)
    };
    let (centre, truth) = at_centre(&fine, &fine_e);
    assert!(centre.length() < 0.1);
    let coarse_centre = coarse_e.iter().map(|e| e.y).sum::<f32>() / 4.0;
    assert!(
        truth > 1.5 * coarse_centre,
        "centre: refined {truth}, two triangles can only give {coarse_centre}"
    );
    // Smooth: along the refined floor (edges of diagonal / 16 ≈ 18 cm), neighbouring
    // samples differ by a fraction, the most under the light where the gradient peaks.
    let m = &fine.mesh;
    let worst = (0..m.triangle_count())
        .flat_map(|t| {
            let [a, b, c] = m.triangle(t).map(|i| fine_e[i as usize].y);
            [(a, b), (b, c), (c, a)]
        })
        .map(|(a, b)| (a - b).abs() / a.max(b).max(1e-9))
        .fold(0.0, f32::max);
    assert!(worst < 0.25, "largest jump between neighbouring vertices: {:.1}%", 100.0 * worst);
}

#[test]
fn an_animated_sequence_recomputes_only_what_moved() {
    let dir = temp_dir("animate");
    let out = dir.join("frames");
    let args = [
        "render",
        "--animate",
        "both",
        "--wave",
        "volume",
        "--frames",
        "6",
        "--mode",
        "accurate",
        "--indirect-shadow-maps",
        "4",
        "--width",
        "96",
        "--height",
        "54",
        "--sm-ratio",
        "1",
        "--validate",
        "--json",
        "--out-dir",
    ];
    let output = Command::new(env!("CARGO_BIN_EXE_lightwave")).args(args).arg(&out).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let frames: Value = serde_json::from_slice(&output.stdout).unwrap();
    let recomputed: Vec<(bool, bool, bool)> = frames
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            let r = &f["recomputed"];
            (
                r["vpls"].as_bool().unwrap(),
                r["shadow_maps"].as_bool().unwrap(),
                r["gather"].as_bool().unwrap(),
            )
        })
        .collect();
    // Frame 0 computes everything; odd frames move the light (VPLs, maps, gather); even
    // frames move the box (maps and gather, the same VPLs: the volume wave's depend on
    // the light alone, the surface wave's on the objects too, see tests/frames.rs); the
    // last repeats frame 4.
    let everything = (true, true, true);
    let object_only = (false, true, true);
    assert_eq!(
        recomputed,
        [everything, everything, object_only, everything, object_only, (false, false, false)]
    );
    let shaded: Vec<bool> =
        frames.as_array().unwrap().iter().map(|f| f["recomputed"]["shading"].as_bool().unwrap()).collect();
    assert_eq!(shaded, [true, true, true, true, true, false], "the repeated frame reuses its picture");
    for f in 0..6 {
        let png = image::open(out.join(format!("frame_{f:03}.png"))).unwrap();
        assert_eq!((png.width(), png.height()), (96, 54));
    }
    let (a, b) =
        (image::open(out.join("frame_001.png")).unwrap(), image::open(out.join("frame_002.png")).unwrap());
    assert_ne!(a.as_bytes(), b.as_bytes(), "the box moved between frames 1 and 2");
}
