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

/// `textured_doc` with primitive 0 repeated once per material, so that each of `n`
/// materials (material k samples texture k, which names image k) is used.
fn one_primitive_per_material(images: Vec<Value>) -> (Doc, Value) {
    let (doc, mut rest) = textured_doc(json!({}));
    let n = images.len();
    let textured = rest["meshes"][0]["primitives"][0].clone();
    let primitives: Vec<Value> = (0..n)
        .map(|k| {
            let mut p = textured.clone();
            p["material"] = k.into();
            p
        })
        .collect();
    let material = rest["materials"][0].clone();
    rest["materials"] = (0..n)
        .map(|k| {
            let mut m = material.clone();
            m["pbrMetallicRoughness"]["baseColorTexture"]["index"] = k.into();
            m
        })
        .collect();
    rest["textures"] = (0..n).map(|k| json!({ "source": k })).collect();
    rest["images"] = images.into();
    rest["meshes"][0]["primitives"] = primitives.into();
    (doc, rest)
}

#[test]
fn images_that_name_one_uri_or_one_buffer_view_are_decoded_once() {
    let dir = temp_dir("texture-shared");
    let img = checkerboard();
    img.save(dir.join("checker.png")).unwrap();
    let (doc, rest) = one_primitive_per_material(vec![json!({ "uri": "checker.png" }); 6]);
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "six", rest), &no_refine());
    assert_eq!((report.textures, scene.textures.len()), (1, 1), "six images, one source");
    assert_eq!(scene.textures[0].rgba, img.as_raw().as_slice());
    assert!(scene.mesh.texture.iter().all(|&t| t == 0), "every primitive samples the one texture");

    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
    let mut doc = one_primitive_per_material(vec![]).0;
    let view = doc.view(&png);
    let image = json!({ "bufferView": view, "mimeType": "image/png" });
    let (_, rest) = one_primitive_per_material(vec![image.clone(), image]);
    let (scene, _) = load_ok(&write(&dir, "two.glb", &doc.glb(rest)), &no_refine());
    assert_eq!(scene.textures.len(), 1, "two images, one bufferView");
}

/// A PNG that is only its header, claiming `width × height` RGBA8 pixels: its size can
/// be read, but it cannot be decoded.
fn header_only_png(width: u32, height: u32) -> Vec<u8> {
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = !0u32;
        for &b in bytes {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
            }
        }
        !c
    }
    let chunk = |kind: &[u8], data: &[u8]| {
        let mut out = (data.len() as u32).to_be_bytes().to_vec();
        let body = [kind, data].concat();
        out.extend(&body);
        out.extend(crc32(&body).to_be_bytes());
        out
    };
    let mut ihdr = [width.to_be_bytes(), height.to_be_bytes()].concat();
    ihdr.extend([8, 6, 0, 0, 0]); // 8-bit RGBA, no interlacing
    [b"\x89PNG\r\n\x1a\n".to_vec(), chunk(b"IHDR", &ihdr), chunk(b"IDAT", b"\x78\x9c"), chunk(b"IEND", b"")]
        .concat()
}

#[test]
fn textures_past_max_texture_bytes_in_all_are_refused_before_any_is_decoded() {
    // Two 16384² images: each within MAX_TEXTURE_SIDE, 2 GiB together. Their data is
    // only a header, so a loader that decoded first would warn (cannot decode), not refuse.
    let dir = temp_dir("texture-bytes");
    std::fs::write(dir.join("a.png"), header_only_png(16_384, 16_384)).unwrap();
    std::fs::write(dir.join("b.png"), header_only_png(16_384, 16_384)).unwrap();
    let images = vec![json!({ "uri": "a.png" }), json!({ "uri": "b.png" })];
    let (doc, rest) = one_primitive_per_material(images);
    let e = refusal_of(&doc.write_gltf(&dir, "huge", rest), GltfErrorKind::Limit);
    for part in [
        "2 base-colour textures",
        "2.00 GiB",
        "image 0, is 16384 × 16384",
        "than the 1 GiB",
        "MAX_TEXTURE_BYTES",
        "downscale",
    ] {
        assert!(e.contains(part), "'{part}' in: {e}");
    }
}

#[test]
fn a_texture_on_a_primitive_without_its_texcoord_set_is_not_decoded() {
    let dir = temp_dir("texture-no-uvs");
    checkerboard().save(dir.join("checker.png")).unwrap();
    let (doc, mut rest) = textured_doc(json!({ "uri": "checker.png" }));
    rest["meshes"][0]["primitives"][0]["attributes"].as_object_mut().unwrap().remove("TEXCOORD_0");
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "no-uvs", rest), &no_refine());
    assert_eq!((report.textures, scene.textures.len()), (0, 0), "nothing samples it");
    assert_eq!(warnings_with(&report, "no TEXCOORD_0").len(), 1, "{:?}", report.warnings);
}

#[test]
fn a_texture_without_a_source_is_warned_about_by_name() {
    let dir = temp_dir("texture-no-source");
    checkerboard().save(dir.join("checker.png")).unwrap();
    let (doc, mut rest) = textured_doc(json!({ "uri": "checker.png" }));
    rest["textures"] = json!([{ "name": "wood" }]);
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "no-source", rest.clone()), &no_refine());
    assert!(scene.textures.is_empty());
    let found = warnings_with(&report, "texture 0 'wood' has no source");
    assert_eq!(found.len(), 1, "{:?}", report.warnings);
    assert!(found[0].contains("no extension supplies") && !found[0].contains("4294967295"), "{}", found[0]);

    // glTF allows it where an extension gives the image; this loader reads none of them.
    rest["textures"] = json!([{ "extensions": { "EXT_texture_webp": { "source": 0 } } }]);
    rest["extensionsUsed"] = json!(["EXT_texture_webp"]);
    let (scene, report) = load_ok(&doc.write_gltf(&dir, "webp", rest), &no_refine());
    assert!(scene.textures.is_empty());
    let found = warnings_with(&report, "texture 0 has no source");
    assert_eq!(found.len(), 1, "{:?}", report.warnings);
    assert!(found[0].contains("EXT_texture_webp, which this loader does not read"), "{}", found[0]);
}
