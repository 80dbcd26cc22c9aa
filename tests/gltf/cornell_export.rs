//! The Cornell box as a file, and the exporter.
use super::*;

/// Everything but the mesh arrays' storage must match: counts, attributes, objects,
/// light and camera.
fn assert_same_scene(loaded: &Scene, builtin: &Scene) {
    let (a, b) = (&loaded.mesh, &builtin.mesh);
    assert_eq!(a.vertex_count(), b.vertex_count());
    assert_eq!(a.triangle_count(), b.triangle_count());
    assert_eq!(a.indices, b.indices);
    for i in 0..a.vertex_count() {
        assert!(a.positions[i].abs_diff_eq(b.positions[i], 1e-6), "position {i}");
        assert!(a.normals[i].abs_diff_eq(b.normals[i], 1e-6), "normal {i}");
        assert_eq!(a.albedo[i], b.albedo[i], "albedo {i}");
    }
    // Textures: the same images, and the same uvs where a vertex is textured (the loader
    // gives an untextured vertex no uv of its own; the export writes none for it).
    assert_eq!(
        loaded.textures.iter().map(|t| &t.rgba).collect::<Vec<_>>(),
        builtin.textures.iter().map(|t| &t.rgba).collect::<Vec<_>>()
    );
    if b.texture.is_empty() {
        assert!(a.uvs.is_empty() && a.texture.is_empty());
    } else {
        assert_eq!(a.texture, b.texture);
        for i in (0..b.vertex_count()).filter(|&i| b.texture[i] != lightwave::scene::NO_TEXTURE) {
            assert!(a.uvs[i].abs_diff_eq(b.uvs[i], 1e-6), "uv {i}");
        }
    }
    assert_eq!(loaded.objects, builtin.objects);
    let (l, m) = (&loaded.light, &builtin.light);
    assert!(l.position.abs_diff_eq(m.position, 1e-6) && l.direction.abs_diff_eq(m.direction, 1e-6), "{l:?}");
    assert_eq!(
        (l.inner_cone, l.outer_cone, l.intensity, l.color),
        (m.inner_cone, m.outer_cone, m.intensity, m.color)
    );
    let (c, d) = (&loaded.camera, &builtin.camera);
    assert!(c.position.abs_diff_eq(d.position, 1e-6) && c.target.abs_diff_eq(d.target, 1e-5), "{c:?}");
    assert!(c.up.abs_diff_eq(d.up, 1e-6));
    assert_eq!((c.fov_y, c.near, c.far), (d.fov_y, d.near, d.far));
}

#[test]
fn cornell_asset_loads_as_the_builtin_scene() {
    let (scene, report) = load_ok(&asset("cornell.gltf"), &LoadOptions::default());
    let builtin = scene::builtin("cornell").unwrap();
    // The default refinement target leaves the built-in density alone.
    assert_eq!((report.vertices, report.triangles), (report.vertices_before, report.triangles_before));
    assert_eq!(report.vertices, builtin.mesh.vertex_count());
    assert_eq!(report.triangles, builtin.mesh.triangle_count());
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    assert_eq!((report.light.as_str(), report.camera.as_str()), ("spot 'light'", "perspective 'camera'"));
    // Per object: the same name, ranges and albedo (red left wall, green right wall).
    for (a, b) in scene.objects.iter().zip(&builtin.objects) {
        assert_eq!(a, b);
        assert_eq!(scene.mesh.albedo[a.first_vertex], builtin.mesh.albedo[b.first_vertex], "{}", a.name);
    }
    assert_same_scene(&scene, &builtin);
    assert_eq!(scene.name, "cornell");
}

/// The in-memory entry point reads the same scene, takes its side files from the map,
/// and names the file it was given in every message.
#[test]
fn load_from_memory_reads_what_load_reads_from_the_disk() {
    let gltf = std::fs::read(asset("cornell.gltf")).unwrap();
    let files = HashMap::from([("cornell.bin".to_owned(), std::fs::read(asset("cornell.bin")).unwrap())]);
    let (scene, report) = load_from_memory("mem/cornell.gltf", &gltf, &files, &LoadOptions::default())
        .unwrap_or_else(|e| panic!("{e}"));
    assert_same_scene(&scene, &scene::builtin("cornell").unwrap());
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    assert_eq!(scene.name, "cornell");

    let e =
        load_from_memory("mem/cornell.gltf", &gltf, &HashMap::new(), &LoadOptions::default()).unwrap_err();
    assert_eq!(e.kind, GltfErrorKind::Read, "the .bin is not among the files given: {e}");
    let e = e.to_string();
    assert!(e.starts_with("mem/cornell.gltf: ") && e.contains("cornell.bin") && !e.contains('\n'), "{e}");
    let e = load_from_memory("x.glb", b"glTF\x02\0\0\0", &files, &LoadOptions::default()).unwrap_err();
    assert_eq!(e.kind, GltfErrorKind::Invalid, "{e}");
    assert!(e.to_string().starts_with("x.glb: truncated .glb"), "{e}");
}

#[test]
fn cornell_asset_is_what_export_scene_writes() {
    let dir = temp_dir("asset");
    let written = export::export_builtin("cornell", &dir).unwrap();
    assert_eq!(written, [dir.join("cornell.gltf"), dir.join("cornell.bin")]);
    for name in ["cornell.gltf", "cornell.bin"] {
        let fresh = std::fs::read(dir.join(name)).unwrap();
        let committed = std::fs::read(asset(name)).unwrap();
        assert!(
            fresh == committed,
            "assets/{name} is stale: run `cargo run -q -- export-scene cornell assets/`"
        );
    }
}

#[test]
fn export_and_load_reproduce_the_builtin_scenes() {
    let dir = temp_dir("round-trip");
    for name in scene::BUILTIN_SCENES {
        let paths = export::export_builtin(name, &dir.join(name)).unwrap();
        let (scene, report) = load_ok(&paths[0], &no_refine());
        assert_same_scene(&scene, &scene::builtin(name).unwrap());
        assert_eq!(report.max_edge, None);
        // With the default target nothing changes either.
        let (refined, _) = load_ok(&paths[0], &LoadOptions::default());
        assert_eq!(refined.mesh.vertex_count(), scene.mesh.vertex_count(), "{name}");
    }
}

#[test]
fn export_writes_one_material_per_albedo_and_the_light_and_camera_nodes() {
    let dir = temp_dir("export-json");
    let paths = export::export_builtin("cornell", &dir).unwrap();
    let doc: Value = serde_json::from_slice(&std::fs::read(&paths[0]).unwrap()).unwrap();
    assert_eq!(doc["materials"].as_array().unwrap().len(), 3, "white, red, green");
    assert_eq!(doc["meshes"].as_array().unwrap().len(), 7);
    let light = &doc["extensions"]["KHR_lights_punctual"]["lights"][0];
    assert_eq!(light["type"], "spot");
    let nodes = doc["nodes"].as_array().unwrap();
    let light_node = nodes.iter().find(|n| n.get("extensions").is_some()).unwrap();
    let q: Vec<f32> =
        light_node["rotation"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap() as f32).collect();
    let down = Quat::from_slice(&q) * Vec3::NEG_Z;
    assert!(down.abs_diff_eq(Vec3::NEG_Y, 1e-6), "{down}");
    assert!(nodes.iter().any(|n| n["camera"] == 0));
    for accessor in doc["accessors"].as_array().unwrap().iter().filter(|a| a["type"] == "VEC3") {
        assert!(accessor["min"].is_array() && accessor["max"].is_array());
    }
}

#[test]
fn export_refuses_unknown_names_and_unwritable_folders() {
    let err = export::export_builtin("sponza", &temp_dir("export-bad")).unwrap_err();
    assert!(err.contains("sponza") && err.contains("cornell, cornell-dense"), "{err}");
    let dir = temp_dir("export-unwritable");
    let file = write(&dir, "a-file", b"x");
    let err = export::export_builtin("cornell", &file.join("sub")).unwrap_err();
    assert!(err.contains("a-file"), "{err}");
    let nested = dir.join("new").join("folder");
    export::export_builtin("cornell", &nested).unwrap();
    assert!(nested.join("cornell.bin").exists());
}

#[test]
fn an_export_that_cannot_write_one_file_writes_none() {
    // A folder where the buffer should go: refused before anything is written, and
    // no .gltf is left behind pointing at a buffer that is not there.
    let dir = temp_dir("export-blocked");
    std::fs::create_dir_all(dir.join("cornell-textured.bin")).unwrap();
    let e = export::export_builtin("cornell-textured", &dir).expect_err("refused");
    assert!(e.contains("cornell-textured.bin is a folder") && e.contains("remove or rename it"), "{e}");
    let left: Vec<String> = std::fs::read_dir(&*dir)
        .unwrap()
        .map(|f| f.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| name != "cornell-textured.bin")
        .collect();
    assert!(left.is_empty(), "nothing else written: {left:?}");
    // Once the folder is gone, the same export writes every file.
    std::fs::remove_dir(dir.join("cornell-textured.bin")).unwrap();
    let written = export::export_builtin("cornell-textured", &dir).unwrap();
    assert!(written.len() >= 3 && written.iter().all(|p| p.is_file()), "{written:?}");
    let partial = std::fs::read_dir(&*dir)
        .unwrap()
        .any(|f| f.unwrap().file_name().to_string_lossy().contains(".partial-"));
    assert!(!partial, "no temporary file left");
}
