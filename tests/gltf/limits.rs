//! World-space limits (issue 18): what f32 can still resolve.
use super::*;

/// The error of a file that must be refused for a limit: one line, starting with its path.
fn refusal(path: &Path) -> String {
    let e = load(path, &no_refine()).err().unwrap_or_else(|| panic!("{} should be refused", path.display()));
    assert_eq!(e.kind, GltfErrorKind::Limit, "{e}");
    let e = e.to_string();
    assert!(e.starts_with(&*path.to_string_lossy()) && !e.contains('\n'), "{e}");
    e
}

#[test]
fn a_node_translated_by_1e30_is_refused_naming_the_node_and_the_limit() {
    let dir = temp_dir("far-node");
    let (doc, mut rest) = floor_doc(1.0);
    rest["nodes"][0]["translation"] = json!([1e30, 0.0, 0.0]);
    let e = refusal(&doc.write_gltf(&dir, "far", rest.clone()));
    assert!(e.contains("node 0 'floor'") && e.contains("1e7 m") && e.contains("MAX_WORLD_EXTENT"), "{e}");

    // A floor 1000 km away still loads: at 1e6 m f32 steps are 6 cm, finer than the floor.
    rest["nodes"][0]["translation"] = json!([1e6, 0.0, 0.0]);
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "1000km", rest), &no_refine());
    assert!(scene.bounds().min.abs_diff_eq(Vec3::new(1e6 - 1.0, 0.0, -1.0), 1e-3));
    assert!(warnings_with(&report, "MAX_").is_empty(), "{:?}", report.warnings);
}

#[test]
fn lights_cameras_and_bounds_past_the_world_limit_are_refused() {
    let dir = temp_dir("far-things");
    let (doc, mut rest) = floor_doc(1.0);
    rest["extensions"] = json!({ "KHR_lights_punctual": { "lights": [{ "type": "point" }] } });
    rest["cameras"] = json!([{ "type": "perspective", "perspective": { "yfov": 0.8, "znear": 0.1 } }]);
    rest["scenes"] = json!([{ "nodes": [0, 1, 2] }]);
    let nodes = |light: [f32; 3], camera: [f32; 3]| {
        json!([{ "name": "floor", "mesh": 0 },
            { "name": "lamp", "translation": light, "extensions": { "KHR_lights_punctual": { "light": 0 } } },
            { "name": "eye", "translation": camera, "camera": 0 }])
    };
    rest["nodes"] = nodes([1e30, 2.0, 0.0], [0.0, 1.0, 5.0]);
    let e = refusal(&doc.write_gltf(&dir, "far-light", rest.clone()));
    assert!(e.contains("node 1 'lamp' puts light 0") && e.contains("MAX_WORLD_EXTENT"), "{e}");
    rest["nodes"] = nodes([0.0, 2.0, 0.0], [0.0, 1.0, -2e7]);
    let e = refusal(&doc.write_gltf(&dir, "far-camera", rest.clone()));
    assert!(e.contains("node 2 'eye' puts camera 0") && e.contains("MAX_WORLD_EXTENT"), "{e}");
    // Each within 1e7 m of the origin, but 1.8e7 m from the scene.
    rest["nodes"] = nodes([0.0, 2.0, 0.0], [9e6, 9e6, 9e6]);
    let e = refusal(&doc.write_gltf(&dir, "camera-far-from-scene", rest.clone()));
    assert!(e.contains("the camera") && e.contains("from the scene's centre"), "{e}");

    // Two floors, each at 6e6 m from the origin, 1.2e7 m apart: bounds too wide.
    rest["nodes"] = json!([{ "mesh": 0, "translation": [-6e6, 0.0, 0.0] }, { "mesh": 0, "translation": [6e6, 0.0, 0.0] }]);
    rest["scenes"] = json!([{ "nodes": [0, 1] }]);
    let e = refusal(&doc.write_gltf(&dir, "wide", rest.clone()));
    assert!(e.contains("corner to corner") && e.contains("MAX_WORLD_EXTENT"), "{e}");

    // A 1 m floor beside a 1e-4 m one, 100 km apart: loads, with the depth-ratio warning.
    rest["nodes"] =
        json!([{ "mesh": 0 }, { "mesh": 0, "translation": [1e5, 0.0, 0.0], "scale": [1e-4, 1e-4, 1e-4] }]);
    let (_, report) = load_ok(&doc.write_gltf(&dir, "ratio", rest), &no_refine());
    assert_eq!(warnings_with(&report, "MAX_DEPTH_RATIO").len(), 1, "{:?}", report.warnings);
}
