//! Broken files.
use super::*;

/// Every way of cutting or scribbling over a file is an error or a scene, never a panic.
#[test]
fn truncated_and_corrupted_files_never_panic() {
    let dir = temp_dir("fuzz");
    let (doc, rest) = textured_doc(json!({ "bufferView": 0, "mimeType": "image/png" }));
    let glb = doc.glb(rest.clone());
    let gltf = serde_json::to_vec(&doc.json(rest, json!({ "uri": "fuzz.bin", "byteLength": doc.bin.len() })))
        .unwrap();
    std::fs::write(dir.join("fuzz.bin"), &doc.bin).unwrap();
    let mut seed = 0x2545_f491_u32;
    let mut random = move || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        seed
    };
    // LIGHTWAVE_GLTF_FUZZ=N tries N times as many variants (the default takes a second).
    let depth: usize = std::env::var("LIGHTWAVE_GLTF_FUZZ").ok().and_then(|v| v.parse().ok()).unwrap_or(1);
    for (name, bytes) in [("fuzz.glb", &glb), ("fuzz.gltf", &gltf)] {
        let step = (bytes.len() / (150 * depth)).max(1);
        for len in (0..bytes.len()).step_by(step) {
            let _ = load(&write(&dir, name, &bytes[..len]), &LoadOptions::default());
        }
        // Digits changed into other digits keep the JSON valid and so reach the indices,
        // counts, offsets and lengths; any byte changed reaches the parsers.
        let digits: Vec<usize> = (0..bytes.len()).filter(|&i| bytes[i].is_ascii_digit()).collect();
        for round in 0..300 * depth {
            let mut scribbled = bytes.clone();
            for _ in 0..1 + round % 3 {
                if round % 2 == 0 {
                    let at = digits[random() as usize % digits.len()];
                    scribbled[at] = b'0' + (random() % 10) as u8;
                } else {
                    let at = random() as usize % scribbled.len();
                    scribbled[at] = random() as u8;
                }
            }
            let _ = load(&write(&dir, name, &scribbled), &LoadOptions::default());
        }
    }
}

/// Runs `render --validate` on `file` and checks the refusal: exit 2, one line on stderr
/// naming the file and saying `expect`, no panic, no validation error.
fn refused(file: &Path, extra: &[&str], expect: &str) {
    let out = file.with_extension("out.png");
    let output = Command::new(env!("CARGO_BIN_EXE_lightwave"))
        .args(["render", "--validate", "--width", "64", "--height", "36", "--scene"])
        .arg(file)
        .arg("--out")
        .arg(&out)
        .args(extra)
        .output()
        .expect("run lightwave");
    let stderr = String::from_utf8_lossy(&output.stderr);
    let name = file.file_name().unwrap().to_string_lossy();
    assert_eq!(output.status.code(), Some(2), "{name}: {stderr}");
    assert!(!stderr.contains("panicked") && !stderr.contains("Validation Error"), "{name}: {stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{name}: one line expected: {stderr}");
    assert!(lines[0].contains(&*name), "{name}: the message should name the file: {}", lines[0]);
    assert!(lines[0].contains(expect), "{name}: '{}' should say '{expect}'", lines[0]);
    assert!(!out.exists(), "{name}: no image for a refused scene");
}

#[test]
fn broken_files_are_refused_in_one_line() {
    let dir = temp_dir("broken");
    let (doc, rest) = floor_doc(1.0);
    let good = serde_json::to_string(
        &doc.json(rest.clone(), json!({ "uri": "floor.bin", "byteLength": doc.bin.len() })),
    )
    .unwrap();
    std::fs::write(dir.join("floor.bin"), &doc.bin).unwrap();
    let case = |name: &str, bytes: &[u8]| write(&dir, name, bytes);

    refused(&case("truncated.gltf", &good.as_bytes()[..good.len() / 2]), &[], "invalid glTF JSON");
    let glb = doc.glb(rest.clone());
    refused(&case("truncated.glb", &glb[..glb.len() - 10]), &[], "truncated .glb");
    refused(&case("header.glb", &glb[..7]), &[], "truncated .glb");
    refused(&case("missing-bin.gltf", good.replace("floor.bin", "gone.bin").as_bytes()), &[], "gone.bin");

    let mut past_end = doc.clone();
    past_end.accessors[0]["byteOffset"] = 40.into();
    refused(&past_end.write_gltf(&dir, "past-end", rest.clone()), &[], "runs past the end");

    let mut out_of_range = Doc::default();
    let position = out_of_range.vec3s(&floor_corners(1.0).0);
    let indices = out_of_range.indices(&[0, 1, 2, 0, 2, 7]);
    let mut r = rest.clone();
    r["meshes"][0]["primitives"][0] = json!({ "attributes": { "POSITION": position }, "indices": indices });
    refused(&out_of_range.write_gltf(&dir, "indices", r), &[], "only 4 vertices");

    let mut lines = rest.clone();
    lines["meshes"][0]["primitives"][0]["mode"] = 1.into();
    refused(&doc.write_gltf(&dir, "lines", lines), &[], "LINES");

    let mut nan = Doc::default();
    let position = nan.vec3s(&[[0.0, 0.0, 0.0], [f32::NAN, 0.0, 1.0], [1.0, 0.0, 1.0]]);
    let mut r = rest.clone();
    r["meshes"][0]["primitives"][0] = json!({ "attributes": { "POSITION": position } });
    refused(&nan.write_gltf(&dir, "nan", r), &[], "not finite");

    let mut empty = Doc::default();
    let position = empty.vec3s(&[[0.0, 0.0, 0.0], [1.0, 0.0, 1.0]]);
    let mut r = rest.clone();
    r["meshes"][0]["primitives"][0] = json!({ "attributes": { "POSITION": position } });
    refused(&empty.write_gltf(&dir, "zero-triangles", r), &[], "no triangles");

    let mut png = Vec::new();
    checkerboard().write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
    refused(&case("picture.gltf", &png), &[], "not a glTF file");

    let mut absurd = doc.clone();
    absurd.accessors[0]["count"] = 100_000_000.into();
    refused(&absurd.write_gltf(&dir, "absurd", rest.clone()), &[], "more than this loader accepts");

    let mut dangling = rest.clone();
    dangling["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 99.into();
    refused(&doc.write_gltf(&dir, "dangling", dangling), &[], "accessor 99 does not exist");

    let (big, big_rest) = floor_doc(50.0);
    refused(&big.write_gltf(&dir, "big", big_rest), &["--max-edge", "0.0001"], "--max-edge");
}

#[test]
fn a_file_without_triangles_is_refused_saying_why() {
    let dir = temp_dir("why-no-triangles");
    let (doc, rest) = floor_doc(1.0);
    let attributes = rest["meshes"][0]["primitives"][0]["attributes"].clone();
    let normal = attributes["NORMAL"].clone();
    let cases = [
        (
            "flat",
            json!({ "nodes": [{ "name": "floor", "mesh": 0, "scale": [0.0, 0.0, 0.0] }] }),
            "node 0 'floor' has a singular transform (e.g. a zero scale)",
        ),
        (
            "no-position",
            json!({ "meshes": [{ "primitives": [{ "attributes": { "NORMAL": normal } }] }] }),
            "no primitive has a POSITION attribute",
        ),
        (
            "points",
            json!({ "meshes": [{ "primitives": [{ "attributes": attributes, "mode": 0 }] }] }),
            "the scene has only POINTS primitives",
        ),
        (
            "no-mesh-node",
            json!({ "scenes": [{ "name": "main", "nodes": [1] }], "nodes": [{ "mesh": 0 }, { "name": "empty" }] }),
            "none of the nodes of the default scene 0 'main' has a mesh (1 reached)",
        ),
        (
            "empty-scene",
            json!({ "scenes": [{ "nodes": [] }, { "nodes": [0] }] }),
            "the default scene 0 has no nodes",
        ),
    ];
    for (name, change, why) in cases {
        let mut r = rest.clone();
        for (k, v) in change.as_object().unwrap() {
            r[k] = v.clone();
        }
        let e = refusal_of(&doc.write_gltf(&dir, name, r), GltfErrorKind::Invalid);
        assert!(e.contains(&format!("no triangles to draw: {why}")), "{name}: {e}");
    }
}

#[test]
fn sparse_data_in_a_view_with_a_byte_stride_or_target_is_refused_naming_the_accessor() {
    let dir = temp_dir("sparse-stride");
    let (mut doc, rest) = floor_doc(1.0);
    let indices = doc.view(&1u32.to_le_bytes());
    let values = doc.view(&[0.0f32, 0.0, 1.0].iter().flat_map(|f| f.to_le_bytes()).collect::<Vec<u8>>());
    doc.accessors[0]["sparse"] = json!({
        "count": 1,
        "indices": { "bufferView": indices, "componentType": 5125 },
        "values": { "bufferView": values },
    });
    load_ok(&doc.write_gltf(&dir, "plain", rest.clone()), &no_refine());
    for (view, part, field, value) in
        [(values, "values", "byteStride", json!(12)), (indices, "indices", "target", json!(34962))]
    {
        let mut broken = doc.clone();
        broken.views[view][field] = value;
        let e = refusal_of(&broken.write_gltf(&dir, field, rest.clone()), GltfErrorKind::Invalid);
        let expect = format!("accessor 0's sparse {part} lie in bufferView {view}, which defines {field}");
        assert!(e.contains(&expect), "{e}");
    }
}

#[test]
fn a_value_of_the_wrong_type_is_refused_with_its_line_and_column() {
    let dir = temp_dir("json-type");
    let (mut doc, rest) = floor_doc(1.0);
    doc.accessors[0]["count"] = json!("four");
    let path = doc.write_gltf(&dir, "typed", rest.clone());
    let text = std::fs::read_to_string(&path).unwrap();
    let line = 1 + text.lines().position(|l| l.contains("\"four\"")).unwrap();
    let e = refusal_of(&path, GltfErrorKind::Invalid);
    assert!(
        e.contains("invalid type: string \"four\"") && e.contains(&format!("at line {line} column")),
        "{e}"
    );
    // In a .glb the place is in its JSON chunk.
    let e = refusal_of(&write(&dir, "typed.glb", &doc.glb(rest)), GltfErrorKind::Invalid);
    assert!(e.contains("at line 1 column") && e.contains("of the .glb's JSON chunk"), "{e}");
}
