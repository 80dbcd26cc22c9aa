//! Rules of the glTF specification that the loader does not need in order to read a
//! file, checked over the whole document so that breaking one is never silent: each
//! broken rule is refused (where the loader could only guess at what the file means, e.g.
//! a dangling index) or warned about (where it substitutes or ignores something), naming
//! the object and the property. The Khronos glTF-Validator reports these as errors;
//! tests/gltf-corpus/ holds a file for each, with the validator's verdict. The rules on
//! the scene itself (nodes, cameras, lights, materials) are in [`super::check_scene`].

use gltf::json;
use json::accessor::{ComponentType, Type as AccessorType};
use json::mesh::Semantic;
use json::validation::Checked;
use serde_json::Value;

use super::check_scene;
use super::container::data_uri_mime;
use super::textures::NO_SOURCE;
use super::{label, Warnings, MAX_VERTICES};
use super::{GltfErrorKind, Refused};

/// Every document-wide check, before the scene is walked. `value` is the same JSON as
/// `root`, untyped: it still has what the typed structures drop (empty arrays, attribute
/// names that glTF does not define).
pub(super) fn document(value: &Value, root: &json::Root, warnings: &mut Warnings) -> Result<(), Refused> {
    untyped(value, warnings);
    extensions(root, warnings);
    references(root)?;
    texture_sources(value, root, warnings);
    buffers_and_views(root, warnings)?;
    accessors(root, warnings)?;
    meshes(root, warnings)?;
    check_scene::graph(root, warnings);
    check_scene::cameras(root, warnings);
    check_scene::lights(root, warnings);
    check_scene::materials(root, warnings);
    check_scene::textures(root, warnings)
}

/// What only the untyped JSON shows.
fn untyped(value: &Value, warnings: &mut Warnings) {
    let Some(top) = value.as_object() else { return };
    // glTF arrays hold at least one item when present; the typed structures read an
    // empty one as an absent one.
    for (key, v) in top {
        if v.as_array().is_some_and(Vec::is_empty) {
            warnings.add("empty array", || {
                format!(
                    "the file has an empty '{key}' array (glTF requires at least one item, or none): ignored"
                )
            });
        }
    }
    let meshes = top.get("meshes").and_then(Value::as_array).into_iter().flatten();
    for (m, mesh) in meshes.enumerate() {
        let primitives = mesh.get("primitives").and_then(Value::as_array).into_iter().flatten();
        for (p, primitive) in primitives.enumerate() {
            let names = primitive.get("attributes").and_then(Value::as_object).into_iter().flatten();
            for (name, _) in names.filter(|(n, _)| !known_attribute(n)) {
                warnings.add("attribute name", || {
                    format!(
                        "mesh {m} primitive {p} has an attribute named '{name}', which glTF does not define \
                         (application-specific ones start with '_'): ignored"
                    )
                });
            }
        }
    }
}

fn known_attribute(name: &str) -> bool {
    let set = |prefix: &str| name.strip_prefix(prefix).is_some_and(|n| n.parse::<u32>().is_ok());
    matches!(name, "POSITION" | "NORMAL" | "TANGENT")
        || ["TEXCOORD_", "COLOR_", "JOINTS_", "WEIGHTS_"].iter().any(|p| set(p))
        || name.starts_with('_')
}

/// The asset's version format and the extension lists.
fn extensions(root: &json::Root, warnings: &mut Warnings) {
    let version = &root.asset.version;
    if !is_version(version) {
        warnings.add("version format", || {
            format!("asset.version '{version}' is not MAJOR.MINOR (e.g. '2.0'): read as glTF 2")
        });
    }
    if let Some(min) = &root.asset.min_version {
        let newer = is_version(min) && version_key(min) > version_key(version);
        if !is_version(min) || newer {
            warnings.add("min version", || {
                format!("asset.minVersion '{min}' is not a version no greater than asset.version '{version}': ignored")
            });
        }
    }
    for ext in root.extensions_required.iter().filter(|e| !root.extensions_used.contains(e)) {
        warnings.add("required not used", || {
            format!("extensionsRequired lists {ext}, which extensionsUsed does not (glTF requires it to): read as used")
        });
    }
    let lights = root.extensions.as_ref().is_some_and(|e| e.khr_lights_punctual.is_some())
        || root.nodes.iter().any(|n| n.extensions.as_ref().is_some_and(|e| e.khr_lights_punctual.is_some()));
    if lights && !root.extensions_used.iter().any(|e| e == "KHR_lights_punctual") {
        warnings.add("undeclared extension", || {
            "the file uses KHR_lights_punctual but does not list it in extensionsUsed (glTF requires it): \
             read anyway"
                .into()
        });
    }
}

fn is_version(v: &str) -> bool {
    let mut parts = v.split('.');
    let digits = |p: Option<&str>| p.is_some_and(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()));
    digits(parts.next()) && digits(parts.next()) && parts.next().is_none()
}

fn version_key(v: &str) -> (u64, u64) {
    let mut parts = v.split('.').map(|p| p.parse().unwrap_or(u64::MAX));
    (parts.next().unwrap_or(0), parts.next().unwrap_or(0))
}

/// Every index in the document refers to something that exists: a dangling one means a
/// corrupt file, so it is refused even where the scene does not use it.
fn references(root: &json::Root) -> Result<(), Refused> {
    let check = |kind: &str, index: usize, len: usize, from: &dyn Fn() -> String| -> Result<(), Refused> {
        if index < len {
            Ok(())
        } else {
            Err(format!("{kind} {index} does not exist ({len} in the file; referenced by {})", from()).into())
        }
    };
    let (nodes, meshes, accessors) = (root.nodes.len(), root.meshes.len(), root.accessors.len());
    let (views, materials, textures) = (root.buffer_views.len(), root.materials.len(), root.textures.len());
    if let Some(s) = root.scene {
        check("scene", s.value(), root.scenes.len(), &|| "the file's 'scene'".into())?;
    }
    for (s, scene) in root.scenes.iter().enumerate() {
        for node in &scene.nodes {
            check("node", node.value(), nodes, &|| format!("scene {s}"))?;
        }
    }
    for (i, node) in root.nodes.iter().enumerate() {
        let who = || label("node", i, &node.name);
        for child in node.children.iter().flatten() {
            check("node", child.value(), nodes, &|| format!("the children of {}", who()))?;
        }
        if let Some(m) = node.mesh {
            check("mesh", m.value(), meshes, &who)?;
        }
        if let Some(c) = node.camera {
            check("camera", c.value(), root.cameras.len(), &who)?;
        }
        if let Some(s) = node.skin {
            check("skin", s.value(), root.skins.len(), &who)?;
        }
        if let Some(l) = node.extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref()) {
            let lights = root.extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref());
            check("light", l.light.value(), lights.map_or(0, |l| l.lights.len()), &who)?;
        }
    }
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let who = || format!("mesh {m} primitive {p}");
            for accessor in primitive.attributes.values() {
                check("accessor", accessor.value(), accessors, &who)?;
            }
            if let Some(i) = primitive.indices {
                check("accessor", i.value(), accessors, &|| format!("the indices of {}", who()))?;
            }
            if let Some(material) = primitive.material {
                check("material", material.value(), materials, &who)?;
            }
            for target in primitive.targets.iter().flatten() {
                for a in [target.positions, target.normals, target.tangents].into_iter().flatten() {
                    check("accessor", a.value(), accessors, &|| format!("a morph target of {}", who()))?;
                }
            }
        }
    }
    for (a, accessor) in root.accessors.iter().enumerate() {
        let who = || format!("accessor {a}");
        if let Some(v) = accessor.buffer_view {
            check("bufferView", v.value(), views, &who)?;
        }
        if let Some(sparse) = &accessor.sparse {
            check("bufferView", sparse.indices.buffer_view.value(), views, &|| {
                format!("{}'s sparse indices", who())
            })?;
            check("bufferView", sparse.values.buffer_view.value(), views, &|| {
                format!("{}'s sparse values", who())
            })?;
        }
    }
    for (v, view) in root.buffer_views.iter().enumerate() {
        check("buffer", view.buffer.value(), root.buffers.len(), &|| format!("bufferView {v}"))?;
    }
    for (i, image) in root.images.iter().enumerate() {
        if let Some(v) = image.buffer_view {
            check("bufferView", v.value(), views, &|| label("image", i, &image.name))?;
        }
    }
    for (t, texture) in root.textures.iter().enumerate() {
        let who = || label("texture", t, &texture.name);
        if texture.source.value() != NO_SOURCE {
            check("image", texture.source.value(), root.images.len(), &who)?;
        }
        if let Some(s) = texture.sampler {
            check("sampler", s.value(), root.samplers.len(), &who)?;
        }
    }
    for (m, material) in root.materials.iter().enumerate() {
        let pbr = &material.pbr_metallic_roughness;
        let infos = [&pbr.base_color_texture, &pbr.metallic_roughness_texture, &material.emissive_texture];
        let mut used: Vec<usize> = infos.iter().filter_map(|t| t.as_ref().map(|t| t.index.value())).collect();
        used.extend(material.normal_texture.as_ref().map(|t| t.index.value()));
        used.extend(material.occlusion_texture.as_ref().map(|t| t.index.value()));
        for t in used {
            check("texture", t, textures, &|| label("material", m, &material.name))?;
        }
    }
    for (s, skin) in root.skins.iter().enumerate() {
        for joint in skin.joints.iter().chain(&skin.skeleton) {
            check("node", joint.value(), nodes, &|| format!("skin {s}"))?;
        }
        if let Some(a) = skin.inverse_bind_matrices {
            check("accessor", a.value(), accessors, &|| format!("skin {s}"))?;
        }
    }
    for (a, animation) in root.animations.iter().enumerate() {
        for channel in &animation.channels {
            check("node", channel.target.node.value(), nodes, &|| format!("animation {a}"))?;
            check("sampler", channel.sampler.value(), animation.samplers.len(), &|| {
                format!("animation {a}")
            })?;
        }
        for sampler in &animation.samplers {
            for acc in [sampler.input, sampler.output] {
                check("accessor", acc.value(), accessors, &|| format!("animation {a}"))?;
            }
        }
    }
    Ok(())
}

/// Textures without a `source`. glTF allows one where an extension supplies the image
/// (EXT_texture_webp, KHR_texture_basisu, …), which this loader does not read, and
/// leaves one without undefined; either way the texture is drawn without (the base
/// colour factor only), which is what its material means without the image.
fn texture_sources(value: &Value, root: &json::Root, warnings: &mut Warnings) {
    let untyped = value.get("textures").and_then(Value::as_array);
    for (t, texture) in root.textures.iter().enumerate().filter(|(_, t)| t.source.value() == NO_SOURCE) {
        let extensions = untyped.and_then(|u| u.get(t)?.get("extensions")?.as_object());
        let names: Vec<&str> = extensions.into_iter().flat_map(|e| e.keys()).map(String::as_str).collect();
        let who = label("texture", t, &texture.name);
        let why = match names.as_slice() {
            [] => "and no extension supplies its image (glTF leaves such a texture undefined)".to_owned(),
            names => format!("its image comes from {}, which this loader does not read", names.join(", ")),
        };
        warnings.add("texture source", || {
            format!("{who} has no source; {why}: drawn with the base colour factor only")
        });
    }
}

/// Buffers' declared lengths and data URIs' media types; views inside their buffers,
/// with strides glTF allows.
fn buffers_and_views(root: &json::Root, warnings: &mut Warnings) -> Result<(), Refused> {
    for (b, buffer) in root.buffers.iter().enumerate() {
        if buffer.byte_length.0 == 0 {
            warnings
                .add("empty buffer", || format!("buffer {b} has byteLength 0 (glTF requires at least 1)"));
        }
        let mime = buffer.uri.as_deref().and_then(data_uri_mime);
        if let Some(mime) =
            mime.filter(|m| !matches!(*m, "application/octet-stream" | "application/gltf-buffer"))
        {
            warnings.add("buffer mime", || {
                format!(
                    "buffer {b}'s data URI has media type '{mime}' (glTF allows application/octet-stream or \
                     application/gltf-buffer): read anyway"
                )
            });
        }
    }
    for (v, view) in root.buffer_views.iter().enumerate() {
        let buffer = &root.buffers[view.buffer.value()];
        let start = view.byte_offset.map_or(0, |o| o.0);
        let end = start.checked_add(view.byte_length.0);
        if end.is_none_or(|e| e > buffer.byte_length.0) {
            return Err(format!(
                "bufferView {v} (bytes {start}..{}) runs past the end of buffer {} ({} bytes)",
                start.saturating_add(view.byte_length.0),
                view.buffer.value(),
                buffer.byte_length.0
            )
            .into());
        }
        let Some(stride) = view.byte_stride.map(|s| s.0) else { continue };
        if !(4..=252).contains(&stride) || !stride.is_multiple_of(4) {
            warnings.add("stride rule", || {
                format!("bufferView {v} has byteStride {stride} (glTF allows multiples of 4 from 4 to 252): used as it is")
            });
        }
        if stride as u64 > view.byte_length.0 {
            warnings.add("stride length", || {
                format!(
                    "bufferView {v}'s byteStride {stride} is greater than its byteLength {}",
                    view.byte_length.0
                )
            });
        }
    }
    Ok(())
}

pub(super) fn component_name(c: ComponentType) -> &'static str {
    match c {
        ComponentType::I8 => "BYTE",
        ComponentType::U8 => "UNSIGNED_BYTE",
        ComponentType::I16 => "SHORT",
        ComponentType::U16 => "UNSIGNED_SHORT",
        ComponentType::U32 => "UNSIGNED_INT",
        ComponentType::F32 => "FLOAT",
    }
}

/// Counts, normalisation and alignment of every accessor.
fn accessors(root: &json::Root, warnings: &mut Warnings) -> Result<(), Refused> {
    for (a, acc) in root.accessors.iter().enumerate() {
        if acc.count.0 == 0 {
            return Err(format!("accessor {a} has count 0 (glTF requires at least 1)").into());
        }
        if let Some(sparse) = &acc.sparse {
            sparse_views(root, a, sparse)?;
        }
        let Checked::Valid(component) = acc.component_type else { continue };
        let c = component.0;
        if acc.normalized && matches!(c, ComponentType::F32 | ComponentType::U32) {
            warnings.add("normalized", || {
                format!(
                    "accessor {a} is {} and marked normalized (glTF allows it only for 8- and 16-bit \
                     integers): read as it is",
                    component_name(c)
                )
            });
        }
        let Some(view) = acc.buffer_view.map(|v| &root.buffer_views[v.value()]) else { continue };
        let offset = acc.byte_offset.map_or(0, |o| o.0);
        // Offsets come straight from the file: wrapping is the same as past the end,
        // which the accessor's read refuses.
        let total = offset.wrapping_add(view.byte_offset.map_or(0, |o| o.0));
        let size = c.size() as u64;
        if !offset.is_multiple_of(size) || !total.is_multiple_of(size) {
            warnings.add("alignment", || {
                format!(
                    "accessor {a} starts at byteOffset {offset} (byte {total} of its buffer), not a multiple of \
                     its {size}-byte {} components (glTF requires it): read anyway",
                    component_name(c)
                )
            });
        }
    }
    Ok(())
}

/// The views of a sparse accessor's indices and values hold tightly packed elements:
/// glTF requires that they define neither byteStride nor target. A view that does was
/// written by a tool that does not lay sparse data out as glTF does, so whether its
/// stride or the packing holds would be a guess: refused.
fn sparse_views(root: &json::Root, a: usize, sparse: &json::accessor::sparse::Sparse) -> Result<(), Refused> {
    for (part, v) in [("indices", sparse.indices.buffer_view), ("values", sparse.values.buffer_view)] {
        let view = &root.buffer_views[v.value()]; // in range: checked in `references`
        let defined: Vec<&str> =
            [("byteStride", view.byte_stride.is_some()), ("target", view.target.is_some())]
                .into_iter()
                .filter_map(|(field, set)| set.then_some(field))
                .collect();
        if !defined.is_empty() {
            let (v, fields) = (v.value(), defined.join(" and "));
            return Err(format!(
                "accessor {a}'s sparse {part} lie in bufferView {v}, which defines {fields} (glTF forbids \
                 byteStride and target on the views of sparse data): remove {fields} from bufferView {v}"
            )
            .into());
        }
    }
    Ok(())
}

/// Meshes: at least one primitive each; attribute formats, counts and sets as glTF
/// defines them; index and vertex views laid out as it requires.
fn meshes(root: &json::Root, warnings: &mut Warnings) -> Result<(), Refused> {
    let quantized = root.extensions_used.iter().any(|e| e == "KHR_mesh_quantization");
    for (m, mesh) in root.meshes.iter().enumerate() {
        if mesh.primitives.is_empty() {
            let users: Vec<String> = (root.nodes.iter().enumerate())
                .filter(|(_, n)| n.mesh.is_some_and(|i| i.value() == m))
                .map(|(i, n)| label("node", i, &n.name))
                .collect();
            let users = if users.is_empty() { "no node uses it".to_owned() } else { users.join(", ") };
            warnings.add("no primitives", || {
                format!(
                    "{} has no primitives (glTF requires at least one): it draws nothing ({users})",
                    label("mesh", m, &mesh.name)
                )
            });
        }
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let what = format!("mesh {m} primitive {p}");
            attributes(root, primitive, &what, quantized, warnings)?;
            if let Some(i) = primitive.indices {
                let acc = &root.accessors[i.value()];
                let stride = acc.buffer_view.and_then(|v| root.buffer_views[v.value()].byte_stride);
                if stride.is_some() {
                    warnings.add("index stride", || {
                        format!("the indices of {what} (accessor {}) lie in a bufferView with a byteStride (glTF forbids it): read anyway", i.value())
                    });
                }
            }
        }
    }
    Ok(())
}

fn semantic_name(s: &Semantic) -> String {
    match s {
        Semantic::Positions => "POSITION".into(),
        Semantic::Normals => "NORMAL".into(),
        Semantic::Tangents => "TANGENT".into(),
        Semantic::Colors(n) => format!("COLOR_{n}"),
        Semantic::TexCoords(n) => format!("TEXCOORD_{n}"),
        Semantic::Joints(n) => format!("JOINTS_{n}"),
        Semantic::Weights(n) => format!("WEIGHTS_{n}"),
    }
}

/// The formats glTF 2.0 §3.7.2.1 (and KHR_mesh_quantization) allow for an attribute.
fn format_allowed(
    s: &Semantic,
    ty: AccessorType,
    c: ComponentType,
    normalized: bool,
    quantized: bool,
) -> bool {
    use ComponentType::{F32, I16, I8, U16, U8};
    let small = matches!(c, I8 | U8 | I16 | U16);
    let float = c == F32;
    match s {
        Semantic::Positions => ty == AccessorType::Vec3 && (float || (quantized && small)),
        Semantic::Normals => {
            ty == AccessorType::Vec3 && (float || (quantized && normalized && matches!(c, I8 | I16)))
        }
        Semantic::Tangents => {
            ty == AccessorType::Vec4 && (float || (quantized && normalized && matches!(c, I8 | I16)))
        }
        Semantic::TexCoords(_) => {
            ty == AccessorType::Vec2
                && (float || (normalized && matches!(c, U8 | U16)) || (quantized && small))
        }
        Semantic::Colors(_) => {
            matches!(ty, AccessorType::Vec3 | AccessorType::Vec4)
                && (float || (normalized && matches!(c, U8 | U16)))
        }
        Semantic::Joints(_) => ty == AccessorType::Vec4 && !normalized && matches!(c, U8 | U16),
        Semantic::Weights(_) => ty == AccessorType::Vec4 && (float || (normalized && matches!(c, U8 | U16))),
    }
}

fn attributes(
    root: &json::Root,
    primitive: &json::mesh::Primitive,
    what: &str,
    quantized: bool,
    warnings: &mut Warnings,
) -> Result<(), Refused> {
    let position = primitive.attributes.get(&Checked::Valid(Semantic::Positions)).map(|a| a.value());
    if let Some((a, Checked::Valid(ty))) = position.map(|a| (a, root.accessors[a].type_)) {
        // Refused here, before its count is compared with the others'.
        if ty != AccessorType::Vec3 {
            return Err(format!(
                "accessor {a} (POSITION of {what}) has {} components per element ({ty:?}), expected 3",
                ty.multiplicity()
            )
            .into());
        }
    }
    let vertices = position.map(|a| root.accessors[a].count.0);
    if let Some((a, n)) = position.zip(vertices).filter(|&(_, n)| n > MAX_VERTICES as u64) {
        // The same words as when it is read: the size is the news, not the mismatch.
        let message = format!(
            "accessor {a} (POSITION of {what}) has {n} elements: more than this loader accepts ({MAX_VERTICES} \
             vertices in all)"
        );
        return Err(Refused::new(GltfErrorKind::Limit, message));
    }
    let mut shared_views = Vec::new();
    for (semantic, index) in &primitive.attributes {
        let Checked::Valid(semantic) = semantic else { continue }; // named in `untyped`
        let (a, name) = (index.value(), semantic_name(semantic));
        let acc = &root.accessors[a];
        if let Some(n) = vertices.filter(|&n| n != acc.count.0) {
            return Err(format!(
                "accessor {a} ({name} of {what}) has {} elements but POSITION has {n}",
                acc.count.0
            )
            .into());
        }
        if let (Checked::Valid(ty), Checked::Valid(c)) = (acc.type_, acc.component_type) {
            if !format_allowed(semantic, ty, c.0, acc.normalized, quantized) {
                let needs = if c.0 == ComponentType::U32 {
                    "which glTF does not allow for vertex attributes"
                } else if !quantized && format_allowed(semantic, ty, c.0, acc.normalized, true) {
                    "which glTF allows only with KHR_mesh_quantization"
                } else {
                    "which glTF does not allow for it"
                };
                let norm = if acc.normalized { "normalized " } else { "" };
                warnings.add(&format!("format {name}"), || {
                    format!(
                        "{name} of {what} (accessor {a}) is {ty:?} of {norm}{}, {needs}: read anyway",
                        component_name(c.0)
                    )
                });
            }
        }
        if *semantic == Semantic::Positions && (acc.min.is_none() || acc.max.is_none()) {
            warnings.add("no bounds", || {
                format!("POSITION of {what} (accessor {a}) has no min and max (glTF requires them): bounds come from the data")
            });
        }
        if let Some(v) = acc.buffer_view {
            let view = &root.buffer_views[v.value()];
            let start = view.byte_offset.map_or(0, |o| o.0).wrapping_add(acc.byte_offset.map_or(0, |o| o.0));
            if !start.is_multiple_of(4) || view.byte_stride.is_some_and(|s| !s.0.is_multiple_of(4)) {
                warnings.add("vertex alignment", || {
                    format!("{name} of {what} (accessor {a}) is not aligned to 4 bytes (glTF requires it): read anyway")
                });
            }
            if view.byte_stride.is_none() {
                shared_views.push(v.value());
            }
        }
        for (set, kind) in [(set_of(semantic, "TEXCOORD"), "TEXCOORD"), (set_of(semantic, "COLOR"), "COLOR")]
        {
            let Some(set) = set else { continue };
            let previous = |k: u32| match kind {
                "TEXCOORD" => Semantic::TexCoords(k),
                _ => Semantic::Colors(k),
            };
            if let Some(missing) =
                (0..set).find(|&k| !primitive.attributes.contains_key(&Checked::Valid(previous(k))))
            {
                warnings.add("attribute gap", || {
                    format!(
                        "{what} has {name} without {kind}_{missing} (glTF numbers sets from 0 without gaps)"
                    )
                });
            }
        }
    }
    shared_views.sort_unstable();
    if let Some(w) = shared_views.windows(2).find(|w| w[0] == w[1]) {
        warnings.add("shared view", || {
            format!(
                "two attributes of {what} share bufferView {} without a byteStride (glTF requires one): read \
                 anyway",
                w[0]
            )
        });
    }
    Ok(())
}

fn set_of(s: &Semantic, kind: &str) -> Option<u32> {
    match (s, kind) {
        (Semantic::TexCoords(n), "TEXCOORD") | (Semantic::Colors(n), "COLOR") => Some(*n),
        _ => None,
    }
}
