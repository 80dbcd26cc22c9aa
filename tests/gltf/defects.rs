//! Silent defects (issue 15): each is warned about, naming the object and the field.
use super::*;

#[test]
fn a_camera_with_a_zero_fov_negative_aspect_or_zero_near_plane_is_warned_about() {
    let dir = temp_dir("bad-camera");
    let (doc, mut rest) = floor_doc(1.0);
    rest["nodes"] = json!([{ "name": "floor", "mesh": 0 }, { "translation": [0.0, 1.0, 4.0], "camera": 0 }]);
    rest["scenes"] = json!([{ "nodes": [0, 1] }]);
    for (field, value, instead) in [
        ("yfov", 0.0, "40°"),
        ("aspectRatio", -1.5, "ignored"),
        ("znear", 0.0, "0.05 m"),
        ("zfar", 0.05, "bounds"),
    ] {
        let mut perspective = json!({ "yfov": 0.7, "znear": 0.1, "zfar": 100.0 });
        perspective[field] = json!(value);
        rest["cameras"] = json!([{ "name": "eye", "type": "perspective", "perspective": perspective }]);
        let (scene, report) = load_ok(&doc.write_gltf(&dir, field, rest.clone()), &no_refine());
        let found = warnings_with(&report, &format!("camera 0 'eye' has {field} {value}"));
        assert_eq!(found.len(), 1, "{field}: {:?}", report.warnings);
        assert!(found[0].contains(instead), "{}", found[0]);
        let c = scene.camera;
        assert!(c.fov_y > 0.0 && c.near > 0.0 && c.far > c.near, "{c:?}");
    }
}

#[test]
fn index_counts_that_do_not_fit_the_mode_are_warned_about() {
    let dir = temp_dir("corners");
    let mut doc = Doc::default();
    let position = doc.vec3s(&floor_corners(1.0).0);
    let seven = doc.indices(&[0, 1, 2, 0, 2, 3, 1]);
    let two = doc.indices(&[0, 1]);
    let rest = |mode: u32, indices: usize| {
        json!({ "scenes": [{ "nodes": [0] }], "nodes": [{ "mesh": 0 }],
            "meshes": [{ "primitives": [
                { "attributes": { "POSITION": position }, "indices": seven },
                { "attributes": { "POSITION": position }, "indices": indices, "mode": mode }] }] })
    };
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "seven", rest(4, seven)), &no_refine());
    assert_eq!(scene.mesh.triangle_count(), 4);
    let found = warnings_with(&report, "mesh 0 primitive 0 has 7 indices, not a multiple of 3");
    assert_eq!(found.len(), 1, "{:?}", report.warnings);
    for (mode, name) in [(5, "TRIANGLE_STRIP"), (6, "TRIANGLE_FAN")] {
        let (_, report) = load_ok(&doc.write_gltf(&dir, name, rest(mode, two)), &no_refine());
        let found =
            warnings_with(&report, &format!("mesh 0 primitive 1 has 2 indices, fewer than the 3 a {name}"));
        assert_eq!(found.len(), 1, "{:?}", report.warnings);
    }
}

#[test]
fn a_mesh_without_primitives_is_warned_about_naming_its_node() {
    let dir = temp_dir("no-primitives");
    let (doc, mut rest) = floor_doc(1.0);
    rest["meshes"].as_array_mut().unwrap().push(json!({ "name": "ghost", "primitives": [] }));
    rest["nodes"].as_array_mut().unwrap().push(json!({ "name": "haunt", "mesh": 1 }));
    rest["scenes"] = json!([{ "nodes": [0, 1] }]);
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "ghost", rest), &no_refine());
    assert_eq!(scene.objects.len(), 1);
    let found = warnings_with(&report, "mesh 1 'ghost' has no primitives");
    assert_eq!(found.len(), 1, "{:?}", report.warnings);
    assert!(found[0].contains("node 1 'haunt'"), "{}", found[0]);
}
