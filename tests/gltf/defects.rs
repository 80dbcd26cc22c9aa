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

#[test]
fn a_byte_offset_near_the_top_of_u64_is_refused_not_wrapped() {
    // Offsets come straight from the file; their sums must not overflow (a panic in a
    // debug build, a wrapped range that passes its check in a release one).
    let dir = temp_dir("huge-offset");
    let (mut doc, rest) = floor_doc(1.0);
    let huge = u64::MAX - 3;
    doc.accessors[0]["byteOffset"] = json!(huge);
    let e = load(&doc.write_gltf(&dir, "accessor", rest.clone()), &no_refine()).expect_err("refused");
    assert!(e.to_string().contains("runs past the end of its data"), "{e}");
    assert!(!e.to_string().contains('\n'), "one line: {e}");
    // The same offset on a sparse accessor's indices and values.
    let (mut doc, rest) = floor_doc(1.0);
    for part in ["indices", "values"] {
        let mut sparse = json!({
            "count": 1,
            "indices": { "bufferView": 0, "componentType": 5125 },
            "values": { "bufferView": 0 },
        });
        sparse[part]["byteOffset"] = json!(huge);
        doc.accessors[0]["sparse"] = sparse;
        let loaded = load(&doc.write_gltf(&dir, part, rest.clone()), &no_refine());
        let e = loaded.err().unwrap_or_else(|| panic!("sparse {part}: refused"));
        assert!(!e.to_string().contains('\n'), "one line: {e}");
    }
}

#[test]
fn a_buffer_that_is_not_a_regular_file_is_refused_before_it_is_read() {
    // /dev/zero has no size to check first, and reading it never ends.
    let dir = temp_dir("dev-zero");
    let (doc, rest) = floor_doc(1.0);
    let uri = format!("{}dev/zero", "../".repeat(32));
    let json = doc.json(rest, json!({ "uri": uri, "byteLength": doc.bin.len() }));
    let path = write(&dir, "zero.gltf", serde_json::to_string(&json).unwrap().as_bytes());
    let e = load(&path, &no_refine()).expect_err("refused");
    assert!(e.to_string().contains("not a regular file"), "{e}");
}

#[test]
fn a_light_whose_intensity_times_colour_overflows_is_refused() {
    let dir = temp_dir("bright");
    let (doc, mut rest) = floor_doc(1.0);
    let light = |intensity: f64, color: [f64; 3]| json!({ "KHR_lights_punctual": { "lights": [{ "type": "spot", "intensity": intensity, "color": color }] } });
    rest["extensionsUsed"] = json!(["KHR_lights_punctual"]);
    rest["nodes"] = json!([{ "name": "floor", "mesh": 0 },
        { "name": "lamp", "translation": [0.0, 2.0, 0.0], "rotation": [-std::f64::consts::FRAC_1_SQRT_2, 0.0, 0.0, std::f64::consts::FRAC_1_SQRT_2],
          "extensions": { "KHR_lights_punctual": { "light": 0 } } }]);
    rest["scenes"] = json!([{ "nodes": [0, 1] }]);
    // Each finite, their product past f32: the scene's check (which every command runs
    // on a loaded scene) refuses it, naming the limit.
    rest["extensions"] = light(1e30, [1e20, 1.0, 1.0]);
    let (scene, _) = load_ok(&doc.write_gltf(&dir, "bright", rest.clone()), &no_refine());
    let e = scene.check().expect_err("refused").to_string();
    assert!(e.contains("W/sr") && e.contains("lower the intensity"), "{e}");
    rest["extensions"] = light(100.0, [1.0, 0.5, 0.5]);
    let (scene, _) = load_ok(&doc.write_gltf(&dir, "fine", rest), &no_refine());
    assert!(scene.check().is_ok());
}
