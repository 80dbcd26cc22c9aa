//! Writing scenes as glTF 2.0: `NAME.gltf` (JSON) beside `NAME.bin` (the buffer).
//!
//! One node and one mesh per [`Object`], with one primitive: POSITION and NORMAL (with
//! min/max) and u32 indices relative to the object's first vertex. Objects of one albedo
//! get one of the materials (one per distinct albedo, as `baseColorFactor`, metallic 0
//! so that other viewers show them diffuse too); an object whose albedo varies gets
//! COLOR_0 and a white material. An object with a base-colour texture gets TEXCOORD_0
//! and a material that names the texture, which is written beside the file as
//! `NAME-TEXTURE.png`. The primary light is a KHR_lights_punctual spot on a node rotated
//! so that its -Z is the light's direction, the camera a perspective camera on a node
//! whose -Z looks at the target with +Y up. Positions are the rest pose (object
//! transforms are not written).
//!
//! Floats are written with the shortest decimal that reads back as the same `f32`, so a
//! load reproduces every value bit for bit.

use std::path::{Path, PathBuf};

use glam::{Mat3, Quat, Vec3};
use serde_json::{json, Value};

use super::{Object, Scene, Texture, BUILTIN_SCENES, NO_TEXTURE};

const ARRAY_BUFFER: u32 = 34_962;
const ELEMENT_ARRAY_BUFFER: u32 = 34_963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;

/// Writes the built-in scene `name` into `dir` (created if missing) and returns the two
/// paths written.
pub fn export_builtin(name: &str, dir: &Path) -> Result<Vec<PathBuf>, String> {
    let scene = super::builtin(name).ok_or_else(|| {
        format!("unknown built-in scene '{name}': the built-in scenes are {}", BUILTIN_SCENES.join(", "))
    })?;
    export_scene(&scene, dir)
}

/// Writes any scene as `dir/NAME.gltf` + `dir/NAME.bin` (NAME is the scene's name, with
/// anything but letters, digits and dashes replaced, so that it names a file in `dir`
/// and the .gltf's URIs need no escaping), and its textures as PNGs beside them; returns
/// the paths, the .gltf first. A scene the renderer would refuse, or whose normals,
/// colours or texture coordinates are not finite (JSON has no NaN: its min/max would be
/// written as null), is refused before anything is written.
pub fn export_scene(scene: &Scene, dir: &Path) -> Result<Vec<PathBuf>, String> {
    scene.check().map_err(|e| e.to_string())?;
    check_finite_attributes(scene)?;
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create the folder {}: {e}", dir.display()))?;
    let files = encoded_files(scene, dir)?;
    write_all_or_nothing(&files)?;
    Ok(files.into_iter().map(|(path, _)| path).collect())
}

/// The attributes `Scene::check` does not look at must be finite too.
fn check_finite_attributes(scene: &Scene) -> Result<(), String> {
    let mesh = &scene.mesh;
    let bad = |what: &str, vertex: usize| {
        format!("cannot export scene '{}': vertex {vertex}'s {what} is not finite", scene.name)
    };
    if let Some(v) = mesh.normals.iter().position(|n| !n.is_finite()) {
        return Err(bad("normal", v));
    }
    if let Some(v) = mesh.albedo.iter().position(|a| !a.is_finite()) {
        return Err(bad("albedo", v));
    }
    match mesh.uvs.iter().position(|uv| !uv.is_finite()) {
        Some(v) => Err(bad("texture coordinate", v)),
        None => Ok(()),
    }
}

/// Letters, digits and dashes kept, anything else a dash: safe as a file name anywhere,
/// and as a URI without escaping.
fn file_safe(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '-' }).collect()
}

/// Every file's bytes, encoded before anything is written: the .gltf, the .bin, then
/// each texture's PNG.
fn encoded_files(scene: &Scene, dir: &Path) -> Result<Vec<(PathBuf, Vec<u8>)>, String> {
    let stem = file_safe(&scene.name);
    let bin_name = format!("{stem}.bin");
    let (document, bin) = document(scene, &bin_name);
    let text = serde_json::to_string_pretty(&document).map_err(|e| e.to_string())? + "\n";
    let mut files = vec![(dir.join(format!("{stem}.gltf")), text.into_bytes()), (dir.join(&bin_name), bin)];
    for texture in &scene.textures {
        let image = image::RgbaImage::from_raw(texture.width, texture.height, texture.rgba.clone())
            .ok_or_else(|| {
                format!("texture {} is not {}x{} RGBA8", texture.name, texture.width, texture.height)
            })?;
        let mut png = Vec::new();
        image
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .map_err(|e| format!("cannot encode texture {} as PNG: {e}", texture.name))?;
        files.push((dir.join(texture_file(scene, texture)), png));
    }
    Ok(files)
}

/// Writes every file under a temporary name beside its place, then renames them all,
/// the .gltf (first in `files`) last: a failure leaves none of them half-written, and
/// no .gltf appears whose buffer or textures are missing. A folder in a file's place is
/// refused before anything is written.
fn write_all_or_nothing(files: &[(PathBuf, Vec<u8>)]) -> Result<(), String> {
    if let Some((path, _)) = files.iter().find(|(path, _)| path.is_dir()) {
        return Err(format!(
            "{} is a folder: remove or rename it, or export into another folder",
            path.display()
        ));
    }
    let temporary = |path: &Path| {
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        path.with_file_name(format!("{name}.partial-{}", std::process::id()))
    };
    let mut written = Vec::new();
    let result = files.iter().try_for_each(|(path, bytes)| {
        let at = temporary(path);
        written.push(at.clone());
        std::fs::write(&at, bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))
    });
    let result = result.and_then(|()| {
        files.iter().rev().try_for_each(|(path, _)| {
            std::fs::rename(temporary(path), path)
                .map_err(|e| format!("cannot write {}: {e}", path.display()))
        })
    });
    if result.is_err() {
        for at in &written {
            let _ = std::fs::remove_file(at);
        }
    }
    result
}

/// `NAME-TEXTURE.png`, with anything but letters, digits and dashes in the texture's name
/// replaced, so the file name is safe everywhere.
fn texture_file(scene: &Scene, texture: &Texture) -> String {
    format!("{}-{}.png", file_safe(&scene.name), file_safe(&texture.name))
}

/// The glTF JSON and the buffer's bytes.
fn document(scene: &Scene, bin_name: &str) -> (Value, Vec<u8>) {
    let mut writer = BinWriter::default();
    let mut materials = Materials::default();
    let mut meshes = Vec::new();
    let mut nodes = Vec::new();
    for (i, object) in scene.objects.iter().enumerate() {
        meshes.push(json!({ "name": object.name, "primitives": [primitive(scene, object, &mut writer, &mut materials)] }));
        nodes.push(json!({ "name": object.name, "mesh": i }));
    }
    nodes.push(light_node(scene));
    nodes.push(camera_node(scene));
    let l = &scene.light;
    let light = json!({
        "name": "light",
        "type": "spot",
        "color": vec3(l.color),
        "intensity": num(l.intensity),
        "spot": { "innerConeAngle": num(l.inner_cone), "outerConeAngle": num(l.outer_cone) },
    });
    let document = json!({
        "asset": { "version": "2.0", "generator": "lightwave export-scene" },
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": { "KHR_lights_punctual": { "lights": [light] } },
        "scene": 0,
        "scenes": [{ "name": scene.name, "nodes": (0..nodes.len()).collect::<Vec<_>>() }],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials.values,
        "cameras": [camera(scene)],
        "accessors": writer.accessors,
        "bufferViews": writer.views,
        "buffers": [{ "uri": bin_name, "byteLength": writer.bytes.len() }],
    });
    let mut document = document;
    // glTF arrays may not be empty: a scene without textures has no such keys at all.
    if !scene.textures.is_empty() {
        document["textures"] = (0..scene.textures.len()).map(|i| json!({ "source": i })).collect();
        document["images"] =
            scene.textures.iter().map(|t| json!({ "uri": texture_file(scene, t) })).collect();
    }
    (document, writer.bytes)
}

/// One object's primitive: its vertices, its triangles (relative to its first vertex)
/// and its material (or COLOR_0 when its albedo varies).
fn primitive(scene: &Scene, object: &Object, writer: &mut BinWriter, materials: &mut Materials) -> Value {
    let m = &scene.mesh;
    let vertices = object.first_vertex..object.first_vertex + object.vertex_count;
    let triangles = 3 * object.first_triangle..3 * (object.first_triangle + object.triangle_count);
    let base = object.first_vertex as u32;
    let indices: Vec<u32> = m.indices[triangles].iter().map(|&i| i - base).collect();
    let albedo = &m.albedo[vertices.clone()];
    let mut attributes = json!({
        "POSITION": writer.vec3s(&m.positions[vertices.clone()]),
        "NORMAL": writer.vec3s(&m.normals[vertices.clone()]),
    });
    // The object's texture, if it has one (the loader gives a primitive one material).
    let texture = m.texture.get(object.first_vertex).copied().filter(|&t| t != NO_TEXTURE);
    if texture.is_some() {
        attributes["TEXCOORD_0"] = writer.vec2s(&m.uvs[vertices.clone()]).into();
    }
    let uniform = albedo.first().filter(|&&a| albedo.iter().all(|&b| b == a));
    let material = match uniform {
        Some(&a) => materials.index(a, texture),
        None => {
            attributes["COLOR_0"] = writer.vec3s(albedo).into();
            materials.index(Vec3::ONE, texture)
        }
    };
    json!({ "attributes": attributes, "indices": writer.u32s(&indices), "material": material, "mode": 4 })
}

/// The spot on a node whose rotation takes -Z to the light's direction.
fn light_node(scene: &Scene) -> Value {
    let l = &scene.light;
    let rotation = Quat::from_rotation_arc(Vec3::NEG_Z, l.direction.normalize());
    json!({
        "name": "light",
        "translation": vec3(l.position),
        "rotation": quat(rotation),
        "extensions": { "KHR_lights_punctual": { "light": 0 } },
    })
}

/// The camera on a node whose -Z looks at the target and whose +Y is as near the
/// camera's up as the view direction allows (what a look-at view matrix does).
fn camera_node(scene: &Scene) -> Value {
    let c = &scene.camera;
    let forward = (c.target - c.position).normalize();
    let right = forward.cross(c.up).normalize();
    let up = right.cross(forward);
    let rotation = Quat::from_mat3(&Mat3::from_cols(right, up, -forward)).normalize();
    json!({
        "name": "camera",
        "translation": vec3(c.position),
        "rotation": quat(rotation),
        "camera": 0,
    })
}

/// No aspect ratio: the renderer takes it from the image.
fn camera(scene: &Scene) -> Value {
    let c = &scene.camera;
    json!({
        "name": "camera",
        "type": "perspective",
        "perspective": { "yfov": num(c.fov_y), "znear": num(c.near), "zfar": num(c.far) },
    })
}

/// The materials, one per distinct albedo and texture, in order of first use.
#[derive(Default)]
struct Materials {
    keys: Vec<(Vec3, Option<u32>)>,
    values: Vec<Value>,
}

impl Materials {
    fn index(&mut self, albedo: Vec3, texture: Option<u32>) -> usize {
        if let Some(i) = self.keys.iter().position(|&k| k == (albedo, texture)) {
            return i;
        }
        self.keys.push((albedo, texture));
        let mut pbr = json!({
            "baseColorFactor": [num(albedo.x), num(albedo.y), num(albedo.z), 1.0],
            "metallicFactor": 0.0,
            "roughnessFactor": 1.0,
        });
        let mut name = format!("albedo {} {} {}", albedo.x, albedo.y, albedo.z);
        if let Some(t) = texture {
            pbr["baseColorTexture"] = json!({ "index": t });
            name += &format!(" texture {t}");
        }
        self.values.push(json!({ "name": name, "pbrMetallicRoughness": pbr }));
        self.keys.len() - 1
    }
}

/// The buffer being written, with one view and one accessor per array.
#[derive(Default)]
struct BinWriter {
    bytes: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl BinWriter {
    /// Appends a tightly packed view and returns its index (every element here is made
    /// of 4-byte components, so views stay 4-byte aligned).
    fn view(&mut self, data: &[u8], target: u32) -> usize {
        self.views.push(json!({
            "buffer": 0,
            "byteOffset": self.bytes.len(),
            "byteLength": data.len(),
            "target": target,
        }));
        self.bytes.extend_from_slice(data);
        self.views.len() - 1
    }

    /// A VEC3 float accessor with min and max (required for POSITION, kept for all).
    fn vec3s(&mut self, data: &[Vec3]) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_array()).flat_map(f32::to_le_bytes).collect();
        let view = self.view(&bytes, ARRAY_BUFFER);
        let lo = data.iter().copied().fold(Vec3::splat(f32::INFINITY), Vec3::min);
        let hi = data.iter().copied().fold(Vec3::splat(f32::NEG_INFINITY), Vec3::max);
        self.accessor(json!({
            "bufferView": view,
            "componentType": FLOAT,
            "count": data.len(),
            "type": "VEC3",
            "min": vec3(lo),
            "max": vec3(hi),
        }))
    }

    fn vec2s(&mut self, data: &[glam::Vec2]) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_array()).flat_map(f32::to_le_bytes).collect();
        let view = self.view(&bytes, ARRAY_BUFFER);
        self.accessor(
            json!({ "bufferView": view, "componentType": FLOAT, "count": data.len(), "type": "VEC2" }),
        )
    }

    fn u32s(&mut self, data: &[u32]) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes, ELEMENT_ARRAY_BUFFER);
        self.accessor(json!({ "bufferView": view, "componentType": UNSIGNED_INT, "count": data.len(), "type": "SCALAR" }))
    }

    fn accessor(&mut self, value: Value) -> usize {
        self.accessors.push(value);
        self.accessors.len() - 1
    }
}

/// An `f32` as the JSON number with the shortest decimal that reads back as the same
/// `f32` (serde_json would otherwise write the widened f64's digits, 0.7300000190734863).
fn num(x: f32) -> Value {
    x.to_string().parse::<f64>().map(Value::from).unwrap_or(Value::Null)
}

fn vec3(v: Vec3) -> Value {
    Value::Array(v.to_array().map(num).to_vec())
}

fn quat(q: Quat) -> Value {
    Value::Array(q.to_array().map(num).to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scene_name_that_is_a_path_still_writes_inside_the_folder() {
        let dir = std::env::temp_dir().join(format!("lightwave-export-name-{}", std::process::id()));
        let mut scene = super::super::builtin("cornell").expect("built-in");
        scene.name = "../escaped box".into();
        let written = export_scene(&scene, &dir).expect("export");
        let names: Vec<String> =
            written.iter().map(|p| p.file_name().unwrap().to_string_lossy().into()).collect();
        let inside = written.iter().all(|p| p.parent() == Some(dir.as_path()));
        let text = std::fs::read_to_string(&written[0]).expect("the .gltf");
        let _ = std::fs::remove_dir_all(&dir);
        assert!(inside, "{written:?}");
        assert_eq!(names, ["---escaped-box.gltf", "---escaped-box.bin"]);
        assert!(text.contains("\"uri\": \"---escaped-box.bin\""), "the buffer's URI needs no escaping");
    }

    #[test]
    fn a_scene_with_a_non_finite_normal_is_refused_before_anything_is_written() {
        let dir = std::env::temp_dir().join(format!("lightwave-export-nan-{}", std::process::id()));
        let mut scene = super::super::builtin("cornell").expect("built-in");
        scene.mesh.normals[7] = Vec3::new(f32::NAN, 0.0, 1.0);
        let refused = export_scene(&scene, &dir).expect_err("a NaN normal is refused");
        let existed = dir.exists();
        let _ = std::fs::remove_dir_all(&dir);
        assert!(refused.contains("vertex 7's normal is not finite"), "{refused}");
        assert!(!existed, "nothing was written, not even the folder");
    }
}
