//! Textures.
use super::*;

fn assert_textured(scene: &Scene, img: &image::RgbaImage) {
    assert_eq!(scene.textures.len(), 1);
    let t = &scene.textures[0];
    assert_eq!((t.width, t.height), (8, 8));
    assert_eq!(t.rgba, img.as_raw().as_slice());
    let m = &scene.mesh;
    assert_eq!((m.uvs.len(), m.texture.len()), (m.vertex_count(), m.vertex_count()));
    for i in 0..m.vertex_count() {
        let p = m.positions[i];
        if p.x < 1.5 {
            // The uvs map the floor linearly (u along x, v along z), refined or not.
            assert_eq!(m.texture[i], 0);
            let expected = Vec2::new((p.x + 1.0) / 2.0, (p.z + 1.0) / 2.0);
            assert!(m.uvs[i].abs_diff_eq(expected, 1e-6), "uv {} at {p}", m.uvs[i]);
            assert_eq!(m.albedo[i], Vec3::splat(0.5));
        } else {
            assert_eq!(m.texture[i], NO_TEXTURE);
            assert_eq!(m.albedo[i], Vec3::ONE);
        }
    }
}

#[test]
fn a_textured_quad_loads_its_texture_uvs_and_texture_indices() {
    let dir = temp_dir("texture");
    let img = checkerboard();
    img.save(dir.join("checker.png")).unwrap();
    let (doc, rest) = textured_doc(json!({ "uri": "checker.png" }));
    let path = doc.write_gltf(&dir, "textured", rest);
    let (scene, report) = load_ok(&path, &no_refine());
    assert_eq!(report.textures, 1);
    assert_eq!(scene.mesh.vertex_count(), 8);
    assert_textured(&scene, &img);
    let (refined, _) = load_ok(&path, &LoadOptions { max_edge: Some(0.2), no_refine: false });
    assert!(refined.mesh.vertex_count() > 50);
    assert_textured(&refined, &img);
}

#[test]
fn a_glb_with_its_png_in_a_buffer_view_loads_the_texture() {
    let dir = temp_dir("texture-glb");
    let img = checkerboard();
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
    let mut doc = textured_doc(json!({})).0;
    let view = doc.view(&png);
    let (_, rest) = textured_doc(json!({ "bufferView": view, "mimeType": "image/png" }));
    let (scene, _) = load_ok(&write(&dir, "textured.glb", &doc.glb(rest)), &no_refine());
    assert_textured(&scene, &img);
}

#[test]
fn a_missing_image_is_a_warning_not_an_error() {
    let dir = temp_dir("texture-missing");
    let (doc, rest) = textured_doc(json!({ "uri": "nowhere.png" }));
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "lost", rest), &no_refine());
    assert!(scene.textures.is_empty() && scene.mesh.texture.is_empty());
    assert_eq!(warnings_with(&report, "nowhere.png").len(), 1, "{:?}", report.warnings);
}
