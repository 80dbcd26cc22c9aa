//! glTF loading, refinement and export (CPU only: the renderer is not involved, except
//! that the broken-file corpus runs the binary, which refuses the files before it opens
//! a device).
//!
//! Every file is generated here, into a temporary folder, from a small in-test builder:
//! nothing binary is committed except `assets/cornell.*`, which `export-scene` writes
//! (and a test checks that it still does, byte for byte).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{Quat, Vec2, Vec3, Vec4Swizzles};
use lightwave::scene::gltf::{load, load_from_memory, GltfErrorKind, LoadOptions, LoadReport};
use lightwave::scene::{self, export, Scene, NO_TEXTURE};
use serde_json::{json, Value};

#[path = "../common/mod.rs"]
mod common;

mod broken;
mod cornell_export;
mod defects;
mod graph;
mod lights;
mod limits;
mod on_gpu;
mod refinement;
mod textures;
mod unsupported;

// ---------------------------------------------------------------------------------------
// Building test files.

/// A fresh, empty folder for one test, removed afterwards unless the test failed (so
/// the files that made it fail are there to look at).
struct TempDir(PathBuf);

impl TempDir {
    fn new(test: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("lightwave-gltf-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create a temporary folder");
        TempDir(dir)
    }
}

impl std::ops::Deref for TempDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn temp_dir(test: &str) -> TempDir {
    TempDir::new(test)
}

/// One glTF buffer with its views and accessors, and the JSON around it.
#[derive(Default, Clone)]
struct Doc {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Doc {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views.push(json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() }));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    fn accessor(&mut self, value: Value) -> usize {
        self.accessors.push(value);
        self.accessors.len() - 1
    }

    /// A float accessor of `dims` components (VEC3 ones get the min/max glTF requires).
    fn floats(&mut self, data: &[f32], dims: usize) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes);
        let ty = ["SCALAR", "VEC2", "VEC3", "VEC4"][dims - 1];
        let mut acc =
            json!({ "bufferView": view, "componentType": 5126, "count": data.len() / dims, "type": ty });
        if dims == 3 {
            let lo = (0..3).map(|c| data.iter().skip(c).step_by(3).copied().fold(f32::INFINITY, f32::min));
            let hi =
                (0..3).map(|c| data.iter().skip(c).step_by(3).copied().fold(f32::NEG_INFINITY, f32::max));
            acc["min"] = lo.map(|v| if v.is_finite() { v } else { 0.0 }).collect::<Vec<_>>().into();
            acc["max"] = hi.map(|v| if v.is_finite() { v } else { 0.0 }).collect::<Vec<_>>().into();
        }
        self.accessor(acc)
    }

    fn vec3s(&mut self, data: &[[f32; 3]]) -> usize {
        self.floats(&data.concat(), 3)
    }

    fn vec2s(&mut self, data: &[[f32; 2]]) -> usize {
        self.floats(&data.concat(), 2)
    }

    fn indices(&mut self, data: &[u32]) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessor(
            json!({ "bufferView": view, "componentType": 5125, "count": data.len(), "type": "SCALAR" }),
        )
    }

    /// The whole document: `rest` (meshes, nodes, …) plus the accessors and the buffer.
    fn json(&self, rest: Value, buffer: Value) -> Value {
        let mut doc = json!({
            "asset": { "version": "2.0" },
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [buffer],
        });
        for (k, v) in rest.as_object().expect("an object").clone() {
            doc[k] = v;
        }
        doc
    }

    /// `dir/NAME.gltf` with its buffer in `dir/NAME.bin`.
    fn write_gltf(&self, dir: &Path, name: &str, rest: Value) -> PathBuf {
        let bin = format!("{name}.bin");
        std::fs::write(dir.join(&bin), &self.bin).unwrap();
        let doc = self.json(rest, json!({ "uri": bin, "byteLength": self.bin.len() }));
        write(dir, &format!("{name}.gltf"), serde_json::to_string_pretty(&doc).unwrap().as_bytes())
    }

    /// `dir/NAME.gltf` with its buffer in a base64 data URI.
    fn write_embedded(&self, dir: &Path, name: &str, rest: Value) -> PathBuf {
        let uri = format!("data:application/octet-stream;base64,{}", base64(&self.bin));
        let doc = self.json(rest, json!({ "uri": uri, "byteLength": self.bin.len() }));
        write(dir, &format!("{name}.gltf"), serde_json::to_string(&doc).unwrap().as_bytes())
    }

    /// A binary glTF: header, JSON chunk (space-padded), BIN chunk (zero-padded).
    fn glb(&self, rest: Value) -> Vec<u8> {
        let doc = self.json(rest, json!({ "byteLength": self.bin.len() }));
        let mut json = serde_json::to_vec(&doc).unwrap();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let mut bin = self.bin.clone();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = b"glTF".to_vec();
        for word in [2, total as u32, json.len() as u32] {
            out.extend(word.to_le_bytes());
        }
        out.extend(b"JSON");
        out.extend(&json);
        out.extend((bin.len() as u32).to_le_bytes());
        out.extend(b"BIN\0");
        out.extend(&bin);
        out
    }
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let n = chunk.iter().enumerate().fold(0u32, |acc, (i, &b)| acc | (b as u32) << (16 - 8 * i));
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The corners of a square floor of half-size `h` at height 0, counter-clockwise from
/// above, and their uvs (u along x, v along z).
fn floor_corners(h: f32) -> ([[f32; 3]; 4], [[f32; 2]; 4]) {
    (
        [[-h, 0.0, -h], [-h, 0.0, h], [h, 0.0, h], [h, 0.0, -h]],
        [[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]],
    )
}

/// A two-triangle floor with normals, as mesh 0 on node 0.
fn floor_doc(h: f32) -> (Doc, Value) {
    let mut doc = Doc::default();
    let (corners, _) = floor_corners(h);
    let position = doc.vec3s(&corners);
    let normal = doc.vec3s(&[[0.0, 1.0, 0.0]; 4]);
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3]);
    let rest = json!({
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "name": "floor", "mesh": 0 }],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": position, "NORMAL": normal }, "indices": indices }] }],
    });
    (doc, rest)
}

fn no_refine() -> LoadOptions {
    LoadOptions { no_refine: true, ..Default::default() }
}

fn load_ok(path: &Path, options: &LoadOptions) -> (Scene, LoadReport) {
    load(path, options).unwrap_or_else(|e| panic!("{e}"))
}

/// The error of a file that must be refused with `kind`: one line, starting with its path.
fn refusal_of(path: &Path, kind: GltfErrorKind) -> String {
    let e = load(path, &no_refine()).err().unwrap_or_else(|| panic!("{} should be refused", path.display()));
    assert_eq!(e.kind, kind, "{e}");
    let e = e.to_string();
    assert!(e.starts_with(&*path.to_string_lossy()) && !e.contains('\n'), "{e}");
    e
}

fn warnings_with(report: &LoadReport, word: &str) -> Vec<String> {
    report.warnings.iter().filter(|w| w.contains(word)).cloned().collect()
}

fn longest_edge(scene: &Scene) -> f32 {
    let m = &scene.mesh;
    (0..m.triangle_count())
        .flat_map(|t| {
            let [a, b, c] = m.triangle(t).map(|i| m.positions[i as usize]);
            [a.distance(b), b.distance(c), c.distance(a)]
        })
        .fold(0.0, f32::max)
}

fn face_normal(scene: &Scene, t: usize) -> Vec3 {
    let [a, b, c] = scene.mesh.triangle(t).map(|i| scene.mesh.positions[i as usize]);
    (b - a).cross(c - a).normalize()
}

/// An 8×8 checkerboard of 2×2-pixel red and white squares, with a blue top-left pixel
/// to pin the orientation.
fn checkerboard() -> image::RgbaImage {
    let mut img = image::RgbaImage::from_fn(8, 8, |x, y| {
        if (x / 2 + y / 2) % 2 == 0 {
            image::Rgba([255, 255, 255, 255])
        } else {
            image::Rgba([200, 30, 20, 255])
        }
    });
    img.put_pixel(0, 0, image::Rgba([0, 0, 255, 255]));
    img
}

/// A textured floor (primitive 0) beside an untextured one (primitive 1), one mesh.
fn textured_doc(image: Value) -> (Doc, Value) {
    let mut doc = Doc::default();
    let (corners, uvs) = floor_corners(1.0);
    let position = doc.vec3s(&corners);
    let moved: Vec<[f32; 3]> = corners.iter().map(|c| [c[0] + 3.0, c[1], c[2]]).collect();
    let other = doc.vec3s(&moved);
    let normal = doc.vec3s(&[[0.0, 1.0, 0.0]; 4]);
    let uv = doc.vec2s(&uvs);
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3]);
    let rest = json!({
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "images": [image],
        "textures": [{ "source": 0 }],
        "materials": [{ "pbrMetallicRoughness": { "baseColorFactor": [0.5, 0.5, 0.5, 1.0],
                                                  "baseColorTexture": { "index": 0 } } }],
        "meshes": [{ "primitives": [
            { "attributes": { "POSITION": position, "NORMAL": normal, "TEXCOORD_0": uv }, "indices": indices, "material": 0 },
            { "attributes": { "POSITION": other, "NORMAL": normal }, "indices": indices },
        ] }],
    });
    (doc, rest)
}

fn asset(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join(name)
}
