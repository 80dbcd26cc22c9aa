//! The scene graph and the attributes.
use super::*;

#[test]
fn trs_and_matrix_transforms_are_baked_into_positions_and_normals() {
    let dir = temp_dir("transforms");
    let mut doc = Doc::default();
    let position = doc.vec3s(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let normal = doc.vec3s(&[[0.0, 0.0, 1.0]; 3]);
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let rest = json!({
        "scenes": [{ "nodes": [0, 2] }],
        "nodes": [
            // Parent: T(1, 2, 3) · R_y(90°) · S(2); child: a matrix that moves up by 1.
            { "translation": [1.0, 2.0, 3.0], "rotation": [0.0, s, 0.0, s], "scale": [2.0, 2.0, 2.0], "children": [1] },
            { "name": "child", "mesh": 0,
              "matrix": [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0] },
            // A mirror in x: the winding must be flipped to keep facing the normal.
            { "name": "mirrored", "mesh": 0, "scale": [-1.0, 1.0, 1.0], "translation": [5.0, 0.0, 0.0] },
        ],
        "meshes": [{ "name": "tri", "primitives": [{ "attributes": { "POSITION": position, "NORMAL": normal } }] }],
    });
    let (scene, _) = load_ok(&doc.write_gltf(&dir, "nodes", rest), &no_refine());
    let child = scene.object("child").unwrap();
    let p = &scene.mesh.positions[child.first_vertex..child.first_vertex + 3];
    // (x, y, z) → up 1 → ×2 → turned 90° about y: (z, y, -x) → moved by (1, 2, 3).
    let expected = [Vec3::new(1.0, 4.0, 3.0), Vec3::new(1.0, 4.0, 1.0), Vec3::new(1.0, 6.0, 3.0)];
    for (got, want) in p.iter().zip(expected) {
        assert!(got.abs_diff_eq(want, 1e-5), "{got} != {want}");
    }
    let n = scene.mesh.normals[child.first_vertex];
    assert!(n.abs_diff_eq(Vec3::X, 1e-6), "{n}");
    assert!(face_normal(&scene, child.first_triangle).abs_diff_eq(Vec3::X, 1e-5));
    let mirrored = scene.object("mirrored").unwrap();
    assert!(scene.mesh.positions[mirrored.first_vertex + 1].abs_diff_eq(Vec3::new(4.0, 0.0, 0.0), 1e-6));
    let n = scene.mesh.normals[mirrored.first_vertex];
    assert!(n.abs_diff_eq(Vec3::Z, 1e-6), "{n}");
    assert!(face_normal(&scene, mirrored.first_triangle).dot(n) > 0.99, "winding flipped");
}

#[test]
fn missing_normals_are_generated_flat_with_one_warning() {
    let dir = temp_dir("normals");
    let mut doc = Doc::default();
    // A tent: two faces sharing the ridge, indexed, no normals, in two primitives.
    let position = doc.vec3s(&[[-1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [0.0, 1.0, 1.0], [0.0, 1.0, -1.0]]);
    let other = doc.vec3s(&[[0.0, 1.0, -1.0], [0.0, 1.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0]]);
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3]);
    let prim = |p: usize| json!({ "attributes": { "POSITION": p }, "indices": indices });
    let rest = json!({
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "name": "tent", "primitives": [prim(position), prim(other)] }],
    });
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "tent", rest), &no_refine());
    let warnings = warnings_with(&report, "NORMAL");
    assert_eq!(warnings.len(), 1, "{:?}", report.warnings);
    assert!(warnings[0].contains("tent.gltf") && warnings[0].contains("2 times"), "{}", warnings[0]);
    // Flat: three vertices per triangle, each with its face's normal.
    assert_eq!(scene.mesh.vertex_count(), 3 * scene.mesh.triangle_count());
    assert_eq!(scene.objects[0].name, "tent");
    for t in 0..scene.mesh.triangle_count() {
        let f = face_normal(&scene, t);
        for i in scene.mesh.triangle(t) {
            assert!(scene.mesh.normals[i as usize].abs_diff_eq(f, 1e-6));
        }
    }
    let left = Vec3::new(-1.0, 1.0, 0.0).normalize();
    assert!(scene.mesh.normals[0].abs_diff_eq(left, 1e-6), "{}", scene.mesh.normals[0]);
}

#[test]
fn non_indexed_strips_and_fans_load() {
    let dir = temp_dir("non-indexed");
    let mut doc = Doc::default();
    let (c, _) = floor_corners(1.0);
    let list = doc.vec3s(&[c[0], c[1], c[2], c[0], c[2], c[3]]);
    let strip = doc.vec3s(&[c[1], c[2], c[0], c[3]]); // 1 2 0, then 0 2 3 (reversed back)
    let fan = doc.vec3s(&c);
    let prim = |p: usize, mode: u32| json!({ "attributes": { "POSITION": p }, "mode": mode });
    let rest = json!({
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [prim(list, 4), prim(strip, 5), prim(fan, 6)] }],
    });
    let (scene, _) = load_ok(&doc.write_gltf(&dir, "lists", rest), &no_refine());
    assert_eq!(scene.mesh.triangle_count(), 6);
    for t in 0..6 {
        assert!(face_normal(&scene, t).abs_diff_eq(Vec3::Y, 1e-6), "triangle {t} faces down");
    }
}

#[test]
fn glb_and_data_uri_files_load_like_gltf_with_a_bin() {
    let dir = temp_dir("containers");
    let (doc, rest) = floor_doc(1.0);
    let a = load_ok(&doc.write_gltf(&dir, "floor", rest.clone()), &no_refine()).0;
    let b = load_ok(&doc.write_embedded(&dir, "embedded", rest.clone()), &no_refine()).0;
    let c = load_ok(&write(&dir, "floor.glb", &doc.glb(rest)), &no_refine()).0;
    for other in [&b, &c] {
        assert_eq!(a.mesh.positions, other.mesh.positions);
        assert_eq!(a.mesh.indices, other.mesh.indices);
    }
}

#[test]
fn sparse_accessors_and_vertex_colours_are_read() {
    let dir = temp_dir("sparse");
    let (mut doc, mut rest) = floor_doc(1.0);
    // Positions over zeros: all four corners given sparsely.
    let (corners, _) = floor_corners(1.0);
    let index_view = doc.view(&[0u8, 1, 2, 3]);
    let value_view = doc.view(&corners.concat().iter().flat_map(|f| f.to_le_bytes()).collect::<Vec<u8>>());
    let sparse = doc.accessor(json!({
        "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, 0, -1], "max": [1, 0, 1],
        "sparse": { "count": 4, "indices": { "bufferView": index_view, "componentType": 5121 },
                    "values": { "bufferView": value_view } },
    }));
    let colours = doc.floats(&[0.5, 0.25, 1.0, 1.0].repeat(4), 4);
    rest["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = sparse.into();
    rest["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = colours.into();
    rest["materials"] = json!([{ "pbrMetallicRoughness": { "baseColorFactor": [0.5, 1.0, 1.0, 1.0] } }]);
    rest["meshes"][0]["primitives"][0]["material"] = 0.into();
    let (scene, _) = load_ok(&doc.write_gltf(&dir, "sparse", rest), &no_refine());
    let expected: Vec<Vec3> = corners.iter().map(|&c| Vec3::from(c)).collect();
    assert_eq!(scene.mesh.positions, expected);
    assert!(scene.mesh.albedo.iter().all(|&a| a == Vec3::new(0.25, 0.25, 1.0)), "{:?}", scene.mesh.albedo[0]);
}
