//! What is not supported: one warning per kind, and the rest loads.
use super::*;

#[test]
fn unsupported_features_give_one_warning_per_kind() {
    let dir = temp_dir("unsupported");
    let (mut doc, mut rest) = floor_doc(1.0);
    let line = doc.vec3s(&[[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]);
    let lines = json!({ "attributes": { "POSITION": line }, "mode": 1 });
    let target = rest["meshes"][0]["primitives"][0]["attributes"]["POSITION"].clone();
    rest["meshes"][0]["primitives"][0]["targets"] = json!([{ "POSITION": target }]);
    for _ in 0..2 {
        rest["meshes"][0]["primitives"].as_array_mut().unwrap().push(lines.clone());
    }
    rest["extensionsUsed"] = json!(["KHR_texture_transform", "KHR_materials_clearcoat"]);
    rest["skins"] = json!([{ "joints": [0] }]);
    rest["nodes"][0]["skin"] = 0.into();
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "odd", rest), &no_refine());
    assert_eq!(scene.mesh.triangle_count(), 2);
    let kinds = ["LINES", "KHR_texture_transform", "KHR_materials_clearcoat", "skinning", "morph targets"];
    for kind in kinds {
        assert_eq!(warnings_with(&report, kind).len(), 1, "{kind}: {:?}", report.warnings);
    }
    assert!(warnings_with(&report, "LINES")[0].contains("2 times"));
    assert_eq!(report.warnings.len(), kinds.len() + 2, "plus no light and no camera: {:?}", report.warnings);
    let json = serde_json::to_value(&report).unwrap();
    for field in ["vertices_before", "triangles_before", "vertices", "triangles", "max_edge", "warnings"] {
        assert!(json.get(field).is_some(), "{field}");
    }
}

#[test]
fn a_required_unsupported_extension_is_an_error() {
    let dir = temp_dir("required");
    let (doc, mut rest) = floor_doc(1.0);
    rest["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    let err = load(&doc.write_gltf(&dir, "draco", rest), &no_refine()).unwrap_err();
    assert_eq!(err.kind, GltfErrorKind::Unsupported, "{err}");
    assert!(
        err.message.contains("draco.gltf") && err.message.contains("KHR_draco_mesh_compression"),
        "{err}"
    );
}
