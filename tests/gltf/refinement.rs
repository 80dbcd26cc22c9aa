//! Refinement.
use super::*;

#[test]
fn a_two_triangle_floor_is_refined_until_no_edge_is_too_long() {
    let dir = temp_dir("refine");
    let (doc, rest) = floor_doc(2.0);
    let path = doc.write_gltf(&dir, "floor", rest);
    let options = LoadOptions { max_edge: Some(0.3), no_refine: false };
    let (scene, report) = load_ok(&path, &options);
    assert_eq!((report.vertices_before, report.triangles_before), (4, 2));
    assert_eq!((report.vertices, report.triangles), (scene.mesh.vertex_count(), scene.mesh.triangle_count()));
    assert!(report.vertices > 100, "{report:?}");
    assert_eq!(report.max_edge, Some(0.3));
    assert!(longest_edge(&scene) <= 0.3);
    let area: f32 = (0..scene.mesh.triangle_count())
        .map(|t| {
            let [a, b, c] = scene.mesh.triangle(t).map(|i| scene.mesh.positions[i as usize]);
            (b - a).cross(c - a).length() * 0.5
        })
        .sum();
    assert!((area - 16.0).abs() < 1e-3, "area {area}");
    assert!(scene.mesh.normals.iter().all(|n| n.abs_diff_eq(Vec3::Y, 1e-6)));
    let o = &scene.objects[0];
    assert_eq!((o.first_vertex, o.vertex_count), (0, scene.mesh.vertex_count()));
    assert_eq!((o.first_triangle, o.triangle_count), (0, scene.mesh.triangle_count()));
    // The default target comes from the size; --no-refine keeps the file's triangles.
    let (scene, report) = load_ok(&path, &LoadOptions::default());
    let default = scene.bounds().diagonal() / 16.0;
    assert_eq!(report.max_edge, Some(default));
    assert!(longest_edge(&scene) <= default && scene.mesh.vertex_count() > 4);
    let (scene, report) = load_ok(&path, &no_refine());
    assert_eq!((scene.mesh.vertex_count(), report.vertices, report.max_edge), (4, 4, None));
}

#[test]
fn a_cornell_room_of_two_triangle_walls_refines_to_the_builtin_cells() {
    // The built-in walls, as files usually have them: one quad each.
    let dir = temp_dir("coarse-room");
    let mut doc = Doc::default();
    let walls: [[[f32; 3]; 4]; 5] = [
        [[-1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0]], // floor
        [[-1.0, 2.0, -1.0], [1.0, 2.0, -1.0], [1.0, 2.0, 1.0], [-1.0, 2.0, 1.0]], // ceiling
        [[-1.0, 0.0, -1.0], [1.0, 0.0, -1.0], [1.0, 2.0, -1.0], [-1.0, 2.0, -1.0]], // back
        [[-1.0, 0.0, -1.0], [-1.0, 2.0, -1.0], [-1.0, 2.0, 1.0], [-1.0, 0.0, 1.0]], // left
        [[1.0, 0.0, -1.0], [1.0, 0.0, 1.0], [1.0, 2.0, 1.0], [1.0, 2.0, -1.0]],   // right
    ];
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3]);
    let primitives: Vec<Value> = walls
        .iter()
        .map(|w| json!({ "attributes": { "POSITION": doc.vec3s(w) }, "indices": indices }))
        .collect();
    let rest = json!({ "scenes": [{ "nodes": [0] }], "nodes": [{ "mesh": 0 }], "meshes": [{ "primitives": primitives }] });
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "room", rest), &LoadOptions::default());
    let builtin = scene::builtin("cornell").unwrap();
    let builtin_walls: usize = builtin.objects[..5].iter().map(|o| o.triangle_count).sum();
    assert_eq!(report.triangles_before, 10);
    assert_eq!(scene.mesh.triangle_count(), builtin_walls, "the built-in's 16×16 cells per wall");
    let shortest = (0..scene.mesh.triangle_count())
        .flat_map(|t| {
            let [a, b, c] = scene.mesh.triangle(t).map(|i| scene.mesh.positions[i as usize]);
            [a.distance(b), b.distance(c), c.distance(a)]
        })
        .fold(f32::INFINITY, f32::min);
    assert_eq!(shortest, 0.125);
}

#[test]
fn refinement_keeps_neighbouring_objects_crack_free() {
    // Two floors side by side as separate nodes (so separate vertices) sharing the edge
    // x = 0: every vertex refinement puts on that edge must exist in both, bit for bit.
    let dir = temp_dir("cracks");
    let mut doc = Doc::default();
    let left = doc.vec3s(&[[-1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]);
    let right = doc.vec3s(&[[0.0, 0.0, -1.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0]]);
    let normal = doc.vec3s(&[[0.0, 1.0, 0.0]; 4]);
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3]);
    let prim = |p: usize| json!({ "attributes": { "POSITION": p, "NORMAL": normal }, "indices": indices });
    let rest = json!({
        "scenes": [{ "nodes": [0, 1] }],
        "nodes": [{ "mesh": 0 }, { "mesh": 1 }],
        "meshes": [{ "primitives": [prim(left)] }, { "primitives": [prim(right)] }],
    });
    let path = doc.write_gltf(&dir, "two", rest);
    let (scene, _) = load_ok(&path, &LoadOptions { max_edge: Some(0.1), no_refine: false });
    let on_seam = |o: &scene::Object| {
        let vertices = &scene.mesh.positions[o.first_vertex..o.first_vertex + o.vertex_count];
        let mut zs: Vec<u32> = vertices.iter().filter(|p| p.x == 0.0).map(|p| p.z.to_bits()).collect();
        zs.sort_unstable();
        zs
    };
    let (a, b) = (on_seam(&scene.objects[0]), on_seam(&scene.objects[1]));
    assert!(a.len() > 10);
    assert_eq!(a, b);
    assert_eq!(scene.objects[0].name, "node 0");
}

#[test]
fn a_tiny_max_edge_is_refused_not_allocated() {
    let dir = temp_dir("tiny");
    let (doc, rest) = floor_doc(50.0);
    let path = doc.write_gltf(&dir, "big-floor", rest);
    let err = load(&path, &LoadOptions { max_edge: Some(1e-4), no_refine: false }).unwrap_err();
    assert_eq!(err.kind, GltfErrorKind::Limit, "{err}");
    assert!(err.message.contains("--max-edge") && err.message.contains("big-floor.gltf"), "{err}");
    let err = load(&path, &LoadOptions { max_edge: Some(-1.0), no_refine: false }).unwrap_err();
    assert_eq!(err.kind, GltfErrorKind::Options, "{err}");
    assert!(err.message.contains("--max-edge"), "{err}");
}
