//! Lights and cameras.
use super::*;

#[test]
fn a_spot_light_and_a_camera_follow_their_nodes() {
    let dir = temp_dir("spot");
    let (doc, mut rest) = floor_doc(2.0);
    let s = std::f32::consts::FRAC_1_SQRT_2;
    rest["extensionsUsed"] = json!(["KHR_lights_punctual"]);
    rest["extensions"] = json!({ "KHR_lights_punctual": { "lights": [
        { "name": "key", "type": "spot", "intensity": 12.5, "color": [1.0, 0.5, 0.25],
          "spot": { "innerConeAngle": 0.3, "outerConeAngle": 0.6 } } ] } });
    rest["cameras"] = json!([{ "name": "eye", "type": "perspective", "perspective": { "yfov": 0.8, "znear": 0.1, "zfar": 50.0 } }]);
    rest["nodes"] = json!([
        { "name": "floor", "mesh": 0 },
        { "translation": [0.5, 3.0, 0.0], "rotation": [-s, 0.0, 0.0, s],
          "extensions": { "KHR_lights_punctual": { "light": 0 } } },
        { "translation": [0.0, 1.0, 6.0], "camera": 0 },
    ]);
    rest["scenes"] = json!([{ "nodes": [0, 1, 2] }]);
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "lit", rest), &no_refine());
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    let l = scene.light;
    assert!(l.position.abs_diff_eq(Vec3::new(0.5, 3.0, 0.0), 1e-6));
    assert!(l.direction.abs_diff_eq(Vec3::NEG_Y, 1e-6), "{}", l.direction);
    assert_eq!(
        (l.inner_cone, l.outer_cone, l.intensity, l.color),
        (0.3, 0.6, 12.5, Vec3::new(1.0, 0.5, 0.25))
    );
    let c = scene.camera;
    assert_eq!((c.position, c.fov_y, c.near, c.far), (Vec3::new(0.0, 1.0, 6.0), 0.8, 0.1, 50.0));
    assert!((c.target - c.position).normalize().abs_diff_eq(Vec3::NEG_Z, 1e-6));
    assert_eq!(c.up, Vec3::Y);
    assert_eq!((report.light.as_str(), report.camera.as_str()), ("spot 'key'", "perspective 'eye'"));
}

#[test]
fn a_point_light_becomes_a_spot_aimed_at_the_scene() {
    let dir = temp_dir("point");
    let (doc, mut rest) = floor_doc(2.0);
    rest["extensions"] = json!({ "KHR_lights_punctual": { "lights": [{ "name": "bulb", "type": "point", "intensity": 3.0 }] } });
    rest["nodes"] = json!([{ "mesh": 0 }, { "translation": [0.0, 1.8, 0.0], "extensions": { "KHR_lights_punctual": { "light": 0 } } }]);
    rest["scenes"] = json!([{ "nodes": [0, 1] }]);
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "bulb", rest), &no_refine());
    let l = scene.light;
    assert!(l.position.abs_diff_eq(Vec3::new(0.0, 1.8, 0.0), 1e-6));
    assert!(l.direction.abs_diff_eq(Vec3::NEG_Y, 1e-6));
    assert!((l.outer_cone - 80f32.to_radians()).abs() < 1e-6 && l.inner_cone < l.outer_cone);
    assert_eq!((l.intensity, l.color), (3.0, Vec3::ONE));
    assert_eq!(warnings_with(&report, "point light 'bulb'").len(), 1, "{:?}", report.warnings);
    assert_eq!(warnings_with(&report, "camera").len(), 1, "no camera in this file");
}

#[test]
fn without_light_or_camera_defaults_are_placed_with_warnings() {
    let dir = temp_dir("defaults");
    let (doc, rest) = floor_doc(2.0);
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "bare", rest), &no_refine());
    assert_eq!(report.warnings.len(), 2, "{:?}", report.warnings);
    assert_eq!(warnings_with(&report, "no spot or point light").len(), 1);
    assert_eq!(warnings_with(&report, "no perspective camera").len(), 1);
    assert_eq!((report.light.as_str(), report.camera.as_str()), ("default", "framed"));
    let l = scene.light;
    assert!(l.position.y > 0.5 && l.position.x == 0.0 && l.position.z == 0.0, "{l:?}");
    assert_eq!(l.direction, Vec3::NEG_Y);
    // The framed camera sees all four corners of the floor.
    let vp = scene.camera.view_projection(16.0 / 9.0);
    for corner in floor_corners(2.0).0 {
        let clip = vp * Vec3::from(corner).extend(1.0);
        let ndc = clip.xyz() / clip.w;
        assert!(
            clip.w > 0.0 && ndc.x.abs() < 1.0 && ndc.y.abs() < 1.0 && (0.0..1.0).contains(&ndc.z),
            "{ndc}"
        );
    }
}

#[test]
fn a_spot_and_a_camera_on_zero_scale_nodes_are_warned_about_and_aimed_at_the_scene() {
    let dir = temp_dir("singular-view");
    let (doc, mut rest) = floor_doc(2.0);
    rest["extensionsUsed"] = json!(["KHR_lights_punctual"]);
    rest["extensions"] = json!({ "KHR_lights_punctual": { "lights": [{ "name": "key", "type": "spot" }] } });
    rest["cameras"] =
        json!([{ "name": "eye", "type": "perspective", "perspective": { "yfov": 0.8, "znear": 0.1 } }]);
    rest["scenes"] = json!([{ "nodes": [0, 1, 2] }]);
    let nodes = |camera_scale: [f32; 3]| {
        json!([{ "name": "floor", "mesh": 0 },
            { "name": "lamp", "translation": [0.5, 3.0, 0.0], "scale": [0.0, 0.0, 0.0],
              "extensions": { "KHR_lights_punctual": { "light": 0 } } },
            { "name": "eye", "translation": [0.0, 1.0, 6.0], "scale": camera_scale, "camera": 0 }])
    };
    rest["nodes"] = nodes([0.0; 3]);
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "flat", rest.clone()), &no_refine());
    let light = warnings_with(&report, "node 1 'lamp' has a singular transform");
    assert_eq!(light.len(), 1, "{:?}", report.warnings);
    assert!(light[0].contains("spot 'key' on it has no direction"), "{}", light[0]);
    let camera = warnings_with(&report, "node 2 'eye' has a singular transform");
    assert_eq!(camera.len(), 1, "{:?}", report.warnings);
    assert!(camera[0].contains("camera 'eye' on it has no view direction"), "{}", camera[0]);
    // The floor's centre is the origin.
    let l = scene.light;
    assert!(l.direction.abs_diff_eq(-l.position.normalize(), 1e-6), "{}", l.direction);
    let c = scene.camera;
    assert!((c.target - c.position).normalize().abs_diff_eq(-c.position.normalize(), 1e-6));

    // Flattened along y only, the camera still has its view direction but no up.
    rest["nodes"] = nodes([1.0, 0.0, 1.0]);
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "no-up", rest), &no_refine());
    let camera = warnings_with(&report, "node 2 'eye' has a singular transform");
    assert!(camera.len() == 1 && camera[0].contains("no up direction: +Y is used"), "{:?}", report.warnings);
    let c = scene.camera;
    assert!((c.target - c.position).normalize().abs_diff_eq(Vec3::NEG_Z, 1e-6) && c.up == Vec3::Y);
}
