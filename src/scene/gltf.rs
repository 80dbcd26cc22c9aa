//! glTF 2.0 loading: `.gltf` (external or `data:` buffers) and `.glb`, into a world-space
//! [`Scene`].
//!
//! Read: the default scene (else the first; else every parentless node) with its node
//! tree, TRS and matrix transforms baked into positions and normals (inverse transpose;
//! winding flipped under a mirror); triangle, strip and fan primitives, indexed or not;
//! any accessor component type, normalised or not, strided or sparse (so
//! KHR_mesh_quantization too); NORMAL (generated flat when missing, as glTF asks);
//! COLOR_0 times `baseColorFactor` as the albedo; `baseColorTexture` (PNG, decoded to
//! sRGB RGBA8) with its TEXCOORD_n; the first KHR_lights_punctual spot or point light and
//! the first perspective camera, with defaults framed from the bounds when there are
//! none. Each node with a mesh becomes one [`Object`]. Then [`refine`] subdivides.
//!
//! What the renderer cannot show (points and lines, skins, morph targets, animations,
//! directional lights, orthographic cameras, alpha modes, emission, other extensions) is
//! skipped with one warning per kind, in [`LoadReport::warnings`]; what makes the file
//! unreadable is one error line that names the file.
//!
//! The JSON is parsed into `gltf::json`'s typed structures, and nothing else of the
//! `gltf` crate is used: its validation indexes arrays without bounds checks (a dangling
//! POSITION index panics there), and this loader must answer every broken file with one
//! line. So every index is looked up with `get`, every byte range is checked with
//! overflow-checked arithmetic before it is read, and every count is checked against the
//! limits below before anything is allocated.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Mat3, Mat4, Quat, Vec2, Vec3, Vec4};
use gltf::json;
use json::accessor::{ComponentType, Type as AccessorType};
use json::extensions::scene::khr_lights_punctual::{Light as JsonLight, Type as LightType};
use json::mesh::{Mode, Semantic};
use json::validation::Checked;

use super::{refine, Aabb, Camera, Mesh, Object, Scene, SpotLight, Texture, NO_TEXTURE};

/// More vertices than this (after instancing, before refinement) is "a scene of absurd
/// size": refused before the attribute arrays are allocated (10 M vertices are ~0.5 GiB).
pub const MAX_VERTICES: usize = 10_000_000;
/// The same for triangles.
pub const MAX_TRIANGLES: usize = 20_000_000;
/// Largest file (a .gltf, .glb, .bin or image) that is read at all.
const MAX_FILE_BYTES: u64 = 2 << 30;
/// Largest texture side decoded (the Vulkan limit of common desktop drivers).
const MAX_TEXTURE_SIDE: u32 = 16_384;

/// A point light becomes a spot with this outer cone (and [`POINT_INNER_CONE_DEG`]),
/// aimed at the centre of the scene's bounds. The renderer's primary light is a spot
/// with one direct shadow map, whose frustum is 2·outer + 4° and at most 170° wide, so
/// 80° is about the widest cone the map still covers; a point light under a ceiling then
/// lights everything below it within 80° of straight down (usually the whole room).
pub const POINT_OUTER_CONE_DEG: f32 = 80.0;
/// See [`POINT_OUTER_CONE_DEG`]: a short soft edge instead of a hard cut.
pub const POINT_INNER_CONE_DEG: f32 = 70.0;
/// Spots wider than this are narrowed to it (the shadow map's 170° limit).
pub const MAX_OUTER_CONE_DEG: f32 = 83.0;

/// Extensions whose meaning the loader implements (mesh quantization: any component
/// type is read and normalised per accessor).
const SUPPORTED_EXTENSIONS: &[&str] = &["KHR_lights_punctual", "KHR_mesh_quantization"];

#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// Subdivide until no edge is longer than this (metres); `None`: from the scene size.
    pub max_edge: Option<f32>,
    /// Keep the file's triangles as they are.
    pub no_refine: bool,
}

/// What loading did (part of `render --json`).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct LoadReport {
    /// Counts as read from the file (after instancing and flat-normal unsharing).
    pub vertices_before: usize,
    pub triangles_before: usize,
    /// Counts after refinement (equal to the above without it).
    pub vertices: usize,
    pub triangles: usize,
    /// The edge length refinement aimed at; `None` when it did not run.
    pub max_edge: Option<f32>,
    /// One line per kind of thing skipped or substituted, each naming the file.
    pub warnings: Vec<String>,
    /// Objects (nodes with triangles) in the scene.
    pub objects: usize,
    /// Base-colour textures decoded.
    pub textures: usize,
    /// Where the primary light came from: "spot 'NAME'", "point 'NAME' as a spot", or
    /// "default".
    pub light: String,
    /// Where the camera came from: "perspective 'NAME'" or "framed".
    pub camera: String,
    /// Refinement passes (0 when nothing was split).
    pub refine_passes: usize,
}

/// Loads a `.gltf` or `.glb` file (told apart by content, not by name). Every error is
/// one line that starts with the file's path.
pub fn load(path: &Path, options: &LoadOptions) -> Result<(Scene, LoadReport), String> {
    let prefix = |e: String| format!("{}: {}", path.display(), e.replace('\n', " "));
    let mut warnings = Warnings::default();
    let result = load_inner(path, options, &mut warnings);
    let (scene, mut report) = result.map_err(prefix)?;
    report.warnings = warnings.lines().into_iter().map(prefix).collect();
    Ok((scene, report))
}

fn load_inner(
    path: &Path,
    options: &LoadOptions,
    warnings: &mut Warnings,
) -> Result<(Scene, LoadReport), String> {
    if let Some(e) = options.max_edge.filter(|e| !(e.is_finite() && *e > 0.0)) {
        return Err(format!("--max-edge {e} must be a positive length in metres"));
    }
    let bytes = read_file(path, "the file")?;
    let (json_bytes, bin) = split_container(&bytes)?;
    let root = json::Root::from_slice(json_bytes).map_err(|e| format!("invalid glTF JSON: {e}"))?;
    check_asset(&root, warnings)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let buffers = load_buffers(&root, &dir, bin)?;
    let source = Source { root, buffers, dir };
    let mut loader = Loader::new(&source, warnings);
    loader.load_scene()?;
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    finish(name, loader, options)
}

/// Geometry, light and camera together, refined, with the report.
fn finish(name: String, mut loader: Loader, options: &LoadOptions) -> Result<(Scene, LoadReport), String> {
    if loader.mesh.triangle_count() == 0 {
        return Err(loader.no_triangles_message());
    }
    if loader.mesh.texture.iter().all(|&t| t == NO_TEXTURE) {
        // Nothing samples them: the built-in scenes' shape (empty arrays).
        loader.mesh.uvs.clear();
        loader.mesh.texture.clear();
    }
    let bounds = loader.mesh.bounds();
    let (light, light_origin) = loader.resolve_light(&bounds)?;
    let (camera, camera_origin) = loader.resolve_camera(&bounds)?;
    let mut report = LoadReport {
        vertices_before: loader.mesh.vertex_count(),
        triangles_before: loader.mesh.triangle_count(),
        textures: loader.textures.len(),
        light: light_origin,
        camera: camera_origin,
        ..LoadReport::default()
    };
    let (mut mesh, mut objects) = (std::mem::take(&mut loader.mesh), std::mem::take(&mut loader.objects));
    let target =
        if options.no_refine { None } else { options.max_edge.or_else(|| refine::default_max_edge(&bounds)) };
    if let Some(max_edge) = target {
        let (m, o, stats) = refine::refine(&mesh, &objects, max_edge)?;
        (mesh, objects) = (m, o);
        report.refine_passes = stats.passes;
    }
    report.max_edge = target;
    report.vertices = mesh.vertex_count();
    report.triangles = mesh.triangle_count();
    report.objects = objects.len();
    let textures = std::mem::take(&mut loader.textures);
    Ok((Scene { name, mesh, objects, light, camera, textures }, report))
}

// ---------------------------------------------------------------------------------------
// Warnings: one line per kind, with a count when the kind happened more than once.

#[derive(Default)]
struct Warnings {
    kinds: Vec<(String, String, usize)>,
}

impl Warnings {
    /// Records one occurrence of `kind`; the message of its first occurrence is kept.
    fn add(&mut self, kind: &str, message: impl FnOnce() -> String) {
        match self.kinds.iter_mut().find(|(k, _, _)| k == kind) {
            Some((_, _, n)) => *n += 1,
            None => self.kinds.push((kind.to_owned(), message(), 1)),
        }
    }
    fn count(&self, kind: &str) -> usize {
        self.kinds.iter().find(|(k, _, _)| k == kind).map_or(0, |(_, _, n)| *n)
    }
    fn lines(&self) -> Vec<String> {
        let line = |(_, m, n): &(String, String, usize)| {
            if *n > 1 {
                format!("{m} ({n} times)")
            } else {
                m.clone()
            }
        };
        self.kinds.iter().map(line).collect()
    }
}

// ---------------------------------------------------------------------------------------
// Files: the container (.glb or JSON), buffers and URIs.

fn read_file(path: &Path, what: &str) -> Result<Vec<u8>, String> {
    let meta =
        std::fs::metadata(path).map_err(|e| format!("cannot read {what} ({}): {e}", path.display()))?;
    if meta.len() > MAX_FILE_BYTES {
        return Err(format!(
            "{what} ({}) has {} bytes, more than the {MAX_FILE_BYTES} accepted",
            path.display(),
            meta.len()
        ));
    }
    std::fs::read(path).map_err(|e| format!("cannot read {what} ({}): {e}", path.display()))
}

fn le_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// The JSON text and, for a .glb, its BIN chunk.
fn split_container(bytes: &[u8]) -> Result<(&[u8], Option<Vec<u8>>), String> {
    if bytes.starts_with(b"glTF") {
        return split_glb(bytes).map(|(json, bin)| (json, bin.map(<[u8]>::to_vec)));
    }
    let text = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    match text.iter().find(|b| !b.is_ascii_whitespace()) {
        Some(b'{') => Ok((text, None)),
        None => Err("not a glTF file: it is empty".into()),
        Some(_) => Err(format!("not a glTF file: {}", sniff(bytes))),
    }
}

/// What a file that is not glTF looks like, for the error message.
fn sniff(bytes: &[u8]) -> &'static str {
    if bytes.starts_with(b"\x89PNG") {
        "it is a PNG image"
    } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        "it is a JPEG image"
    } else {
        "it is neither glTF JSON (which starts with '{') nor a binary .glb (which starts with 'glTF')"
    }
}

/// Splits a binary glTF into its JSON and BIN chunks, checking every length.
fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), String> {
    let truncated = |what: String| format!("truncated .glb: {what}, but the file has {} bytes", bytes.len());
    let (Some(version), Some(length)) = (le_u32(bytes, 4), le_u32(bytes, 8)) else {
        return Err(truncated("the header needs 12 bytes".into()));
    };
    if version != 2 {
        return Err(format!("binary glTF version {version} is not supported (only 2)"));
    }
    let length = length as usize;
    if length > bytes.len() {
        return Err(truncated(format!("the header says {length} bytes")));
    }
    let (mut at, mut json, mut bin) = (12usize, None, None);
    while at + 8 <= length {
        let chunk_len = le_u32(bytes, at).unwrap_or(0) as usize;
        let kind = &bytes[at + 4..at + 8];
        let start = at + 8;
        let end = start.checked_add(chunk_len).filter(|&e| e <= length);
        let end = end.ok_or_else(|| {
            truncated(format!("a chunk at byte {at} says it runs to byte {}", start + chunk_len))
        })?;
        match kind {
            b"JSON" if at == 12 => json = Some(&bytes[start..end]),
            b"BIN\0" if json.is_some() && bin.is_none() => bin = Some(&bytes[start..end]),
            _ if at == 12 => return Err("the .glb's first chunk is not JSON".into()),
            _ => {} // Unknown chunks are to be ignored (glTF 2.0 §4.4.3).
        }
        at = end;
    }
    let json = json.ok_or_else(|| truncated("a .glb needs a JSON chunk after its 12-byte header".into()))?;
    Ok((json, bin))
}

fn check_asset(root: &json::Root, warnings: &mut Warnings) -> Result<(), String> {
    let version = &root.asset.version;
    if !version.starts_with("2.") {
        return Err(format!("glTF version {version} is not supported (only 2.x)"));
    }
    if let Some(ext) = root.extensions_required.iter().find(|e| !SUPPORTED_EXTENSIONS.contains(&e.as_str())) {
        return Err(format!("the file requires extension {ext}, which this loader does not support"));
    }
    for ext in root.extensions_used.iter().filter(|e| !SUPPORTED_EXTENSIONS.contains(&e.as_str())) {
        warnings.add(&format!("extension {ext}"), || {
            format!("extension {ext} is not supported ({})", ignored(ext))
        });
    }
    if !root.animations.is_empty() {
        warnings.add("animations", || {
            format!("{} animation(s) are not loaded: the scene is drawn at rest", root.animations.len())
        });
    }
    Ok(())
}

/// What ignoring an extension means for the picture.
fn ignored(ext: &str) -> &'static str {
    match ext {
        "KHR_texture_transform" => "texture coordinates are used untransformed",
        "KHR_materials_pbrSpecularGlossiness" => "materials use their metallic-roughness base colour",
        e if e.starts_with("KHR_materials_") => "surfaces are diffuse with their base colour",
        _ => "ignored",
    }
}

fn load_buffers(root: &json::Root, dir: &Path, mut bin: Option<Vec<u8>>) -> Result<Vec<Vec<u8>>, String> {
    let mut buffers = Vec::with_capacity(root.buffers.len());
    for (i, buffer) in root.buffers.iter().enumerate() {
        let declared = buffer.byte_length.0;
        if declared > MAX_FILE_BYTES {
            return Err(format!(
                "buffer {i} declares {declared} bytes, more than the {MAX_FILE_BYTES} accepted"
            ));
        }
        let (data, origin) = match &buffer.uri {
            Some(uri) => (read_uri(uri, dir, &format!("buffer {i}"))?, format!("'{}'", short(uri))),
            None if i == 0 => {
                let data = bin.take().ok_or("buffer 0 has no uri and the file has no BIN chunk")?;
                (data, "the BIN chunk".to_owned())
            }
            None => {
                return Err(format!("buffer {i} has no uri (only buffer 0 may use the .glb's BIN chunk)"))
            }
        };
        if (data.len() as u64) < declared {
            return Err(format!(
                "buffer {i} ({origin}) has {} bytes, fewer than its byteLength {declared}",
                data.len()
            ));
        }
        buffers.push(data);
    }
    Ok(buffers)
}

/// A URI for messages: data URIs are shortened to their start.
fn short(uri: &str) -> String {
    if uri.starts_with("data:") && uri.len() > 40 {
        format!("{}…", &uri[..uri.char_indices().nth(37).map_or(uri.len(), |(i, _)| i)])
    } else {
        uri.to_owned()
    }
}

/// The bytes of a `data:…;base64,` URI or of a file relative to the glTF's folder.
fn read_uri(uri: &str, dir: &Path, what: &str) -> Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (_, payload) = rest
            .split_once(";base64,")
            .ok_or_else(|| format!("{what}: only base64 data URIs are supported"))?;
        return decode_base64(payload).ok_or_else(|| format!("{what}: the data URI is not valid base64"));
    }
    let scheme = uri.split_once(':').map(|(s, _)| s).filter(|s| s.len() > 1 && !s.contains('/'));
    let path = match scheme {
        Some("file") => {
            PathBuf::from(percent_decode(uri.trim_start_matches("file:").trim_start_matches("//")))
        }
        Some(s) => return Err(format!("{what}: '{s}:' URIs are not supported (only files and data: URIs)")),
        None => dir.join(percent_decode(uri)),
    };
    read_file(&path, &format!("{what} '{uri}'"))
}

/// Undoes %XX escapes (as in `my%20scene.bin`); anything malformed is kept as it is.
fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok());
        match (bytes[i], hex.and_then(|h| u8::from_str_radix(h, 16).ok())) {
            (b'%', Some(b)) => {
                out.push(b);
                i += 3;
            }
            (b, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Standard or URL-safe base64, padding optional; `None` on any other character.
fn decode_base64(text: &str) -> Option<Vec<u8>> {
    let value = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return None,
        } as u32)
    };
    let digits = text.trim_end().trim_end_matches('=').as_bytes();
    let mut out = Vec::with_capacity(digits.len() / 4 * 3 + 3);
    for group in digits.chunks(4) {
        let n = group.iter().try_fold(0u32, |acc, &c| Some(acc << 6 | value(c)?))?;
        let n = n << (6 * (4 - group.len()));
        let bytes = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        match group.len() {
            4 => out.extend_from_slice(&bytes),
            3 => out.extend_from_slice(&bytes[..2]),
            2 => out.push(bytes[0]),
            _ => return None,
        }
    }
    Some(out)
}

// ---------------------------------------------------------------------------------------
// Accessors: bounds-checked reads of any component type.

/// The parsed document and its buffers' bytes.
struct Source {
    root: json::Root,
    buffers: Vec<Vec<u8>>,
    dir: PathBuf,
}

/// The shape of the elements an accessor or a sparse part of one reads.
#[derive(Clone, Copy)]
struct Layout {
    count: usize,
    dims: usize,
    component: ComponentType,
    normalized: bool,
}

/// How many elements an accessor may have: exactly one per vertex, or up to a limit.
#[derive(Clone, Copy)]
enum Expect {
    Exactly(usize),
    AtMost(usize, &'static str),
}

/// A checked run of elements in a buffer view, ready to be read.
struct Dense<'s> {
    bytes: &'s [u8],
    offset: usize,
    stride: usize,
    layout: Layout,
}

impl Dense<'_> {
    /// Calls `sink(element · dims + component, value)` for every component.
    fn for_each(&self, mut sink: impl FnMut(usize, f64)) {
        let size = self.layout.component.size();
        for e in 0..self.layout.count {
            for c in 0..self.layout.dims {
                let at = self.offset + e * self.stride + c * size;
                sink(
                    e * self.layout.dims + c,
                    component(&self.bytes[at..at + size], self.layout.component, self.layout.normalized),
                );
            }
        }
    }
}

impl Source {
    fn accessor(&self, index: usize) -> Result<&json::Accessor, String> {
        let n = self.root.accessors.len();
        self.root
            .accessors
            .get(index)
            .ok_or_else(|| format!("accessor {index} does not exist ({n} accessors)"))
    }

    /// The element count of an accessor, checked against `expect` before anything is read.
    fn count(&self, index: usize, what: &str, expect: Expect) -> Result<usize, String> {
        let count = self.accessor(index)?.count.0;
        match expect {
            Expect::Exactly(n) if count != n as u64 => {
                Err(format!("accessor {index} ({what}) has {count} elements but POSITION has {n}"))
            }
            Expect::AtMost(limit, unit) if count > limit as u64 => Err(format!(
                "accessor {index} ({what}) has {count} elements: more than this loader accepts ({unit})"
            )),
            _ => Ok(count as usize),
        }
    }

    /// Reads accessor `index` as `count × dims` values (normalised integers become [0, 1]
    /// or [-1, 1]), converted by `conv`. `dims` lists the element sizes allowed. Every
    /// range is checked before the output is allocated.
    fn read<T: Copy + Default>(
        &self,
        index: usize,
        what: &str,
        dims: &[usize],
        expect: Expect,
        conv: fn(f64) -> T,
    ) -> Result<(Vec<T>, usize), String> {
        let count = self.count(index, what, expect)?;
        let acc = self.accessor(index)?;
        let describe = || format!("accessor {index} ({what})");
        let (Checked::Valid(ty), Checked::Valid(component)) = (acc.type_, acc.component_type) else {
            return Err(format!("{} has an unknown type or component type", describe()));
        };
        let d = ty.multiplicity();
        if !dims.contains(&d) || matches!(ty, AccessorType::Mat2 | AccessorType::Mat3 | AccessorType::Mat4) {
            return Err(format!("{} has {d} components per element, expected {dims:?}", describe()));
        }
        let layout = Layout { count, dims: d, component: component.0, normalized: acc.normalized };
        let dense = match acc.buffer_view {
            Some(view) => Some(
                self.dense(view.value(), acc.byte_offset.map_or(0, |o| o.0), layout)
                    .map_err(|e| format!("{}: {e}", describe()))?,
            ),
            None => None, // All zeros (then, usually, sparse).
        };
        let mut out = vec![T::default(); count * d];
        if let Some(dense) = dense {
            dense.for_each(|i, v| out[i] = conv(v));
        }
        if let Some(sparse) = &acc.sparse {
            self.apply_sparse(sparse, layout, &mut out, conv)
                .map_err(|e| format!("{} (sparse): {e}", describe()))?;
        }
        Ok((out, d))
    }

    /// Overwrites the elements a sparse accessor lists (on top of the view or of zeros).
    fn apply_sparse<T: Copy + Default>(
        &self,
        sparse: &json::accessor::sparse::Sparse,
        layout: Layout,
        out: &mut [T],
        conv: fn(f64) -> T,
    ) -> Result<(), String> {
        let n = sparse.count.0;
        if n > layout.count as u64 {
            return Err(format!("{n} sparse elements in an accessor of {}", layout.count));
        }
        let Checked::Valid(index_type) = sparse.indices.component_type else {
            return Err("unknown sparse index component type".into());
        };
        let n = n as usize;
        let index_layout = Layout { count: n, dims: 1, component: index_type.0, normalized: false };
        let (view, offset) = (sparse.indices.buffer_view.value(), sparse.indices.byte_offset.0);
        let indices = self.dense(view, offset, index_layout)?;
        let (view, offset) = (sparse.values.buffer_view.value(), sparse.values.byte_offset.0);
        let values = self.dense(view, offset, Layout { count: n, ..layout })?;
        let mut targets = vec![0usize; n];
        indices.for_each(|i, v| targets[i] = v as usize);
        if let Some(&bad) = targets.iter().find(|&&t| t >= layout.count) {
            return Err(format!("sparse index {bad} is past the accessor's {} elements", layout.count));
        }
        let d = layout.dims;
        values.for_each(|i, v| out[targets[i / d] * d + i % d] = conv(v));
        Ok(())
    }

    /// Checks that the elements lie inside the view (and the view inside its buffer).
    fn dense(&self, view_index: usize, offset: u64, layout: Layout) -> Result<Dense<'_>, String> {
        let bytes = self.view_bytes(view_index)?;
        let view = &self.root.buffer_views[view_index];
        let element = (layout.component.size() * layout.dims) as u64;
        let stride = view.byte_stride.map_or(element, |s| s.0 as u64);
        if stride < element {
            return Err(format!(
                "bufferView {view_index} has a byteStride of {stride}, less than the {element}-byte element"
            ));
        }
        if layout.count > 0 {
            let needed =
                (layout.count as u64 - 1).checked_mul(stride).and_then(|n| n.checked_add(offset + element));
            if needed.is_none_or(|n| n > bytes.len() as u64) {
                return Err(format!(
                    "{} elements from byte {offset} need {} bytes of bufferView {view_index}, which has {}: \
                     the accessor runs past the end of its data",
                    layout.count,
                    needed.map_or("too many".into(), |n| n.to_string()),
                    bytes.len()
                ));
            }
        }
        Ok(Dense { bytes, offset: offset as usize, stride: stride as usize, layout })
    }

    /// The bytes of a buffer view, checked against its buffer.
    fn view_bytes(&self, view_index: usize) -> Result<&[u8], String> {
        let views = self.root.buffer_views.len();
        let view = self
            .root
            .buffer_views
            .get(view_index)
            .ok_or_else(|| format!("bufferView {view_index} does not exist ({views} bufferViews)"))?;
        let b = view.buffer.value();
        let buffer = self
            .buffers
            .get(b)
            .ok_or_else(|| format!("bufferView {view_index}: buffer {b} does not exist"))?;
        let start = view.byte_offset.map_or(0, |o| o.0);
        let end = start.checked_add(view.byte_length.0).filter(|&e| e <= buffer.len() as u64);
        let end = end.ok_or_else(|| {
            format!(
                "bufferView {view_index} (bytes {start}..{}) runs past the end of buffer {b} ({} bytes)",
                start.saturating_add(view.byte_length.0),
                buffer.len()
            )
        })?;
        Ok(&buffer[start as usize..end as usize])
    }
}

/// One little-endian component, normalised as glTF 2.0 §3.11 says when asked.
fn component(b: &[u8], ty: ComponentType, normalized: bool) -> f64 {
    let raw = match ty {
        ComponentType::I8 => b[0] as i8 as f64,
        ComponentType::U8 => b[0] as f64,
        ComponentType::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
        ComponentType::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
        ComponentType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        ComponentType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
    };
    match (normalized, ty) {
        (true, ComponentType::I8) => (raw / 127.0).max(-1.0),
        (true, ComponentType::U8) => raw / 255.0,
        (true, ComponentType::I16) => (raw / 32767.0).max(-1.0),
        (true, ComponentType::U16) => raw / 65535.0,
        _ => raw,
    }
}

fn to_f32(v: f64) -> f32 {
    v as f32
}

fn to_u32(v: f64) -> u32 {
    v as u32
}

fn vec3s(flat: &[f32]) -> Vec<Vec3> {
    flat.chunks_exact(3).map(Vec3::from_slice).collect()
}

// ---------------------------------------------------------------------------------------
// The scene graph, meshes and materials.

/// One primitive's vertices before they join the mesh (object space, then world space).
#[derive(Default)]
struct Primitive {
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    albedo: Vec<Vec3>,
    uvs: Option<Vec<Vec2>>,
    texture: u32,
    triangles: Vec<[u32; 3]>,
}

/// A light or camera found on a node, with the node's world transform.
struct Placed {
    node: usize,
    index: usize,
    world: Mat4,
}

struct Loader<'a> {
    src: &'a Source,
    warnings: &'a mut Warnings,
    mesh: Mesh,
    objects: Vec<Object>,
    textures: Vec<Texture>,
    /// Image index → texture index (`None`: it could not be decoded).
    images: HashMap<usize, Option<u32>>,
    lights: Vec<Placed>,
    cameras: Vec<Placed>,
}

impl<'a> Loader<'a> {
    fn new(src: &'a Source, warnings: &'a mut Warnings) -> Self {
        Loader {
            src,
            warnings,
            mesh: Mesh::default(),
            objects: Vec::new(),
            textures: Vec::new(),
            images: HashMap::new(),
            lights: Vec::new(),
            cameras: Vec::new(),
        }
    }

    fn root(&self) -> &'a json::Root {
        &self.src.root
    }

    /// The root nodes of the default scene, else of the first, else every parentless node.
    fn root_nodes(&mut self) -> Result<Vec<usize>, String> {
        let root = self.root();
        let nodes = |s: &json::Scene| s.nodes.iter().map(|n| n.value()).collect();
        if let Some(index) = root.scene {
            let scene = root.scenes.get(index.value());
            return scene
                .map(nodes)
                .ok_or_else(|| format!("the default scene {} does not exist", index.value()));
        }
        if let Some(first) = root.scenes.first() {
            return Ok(nodes(first));
        }
        self.warnings.add("no scene", || "the file has no scene: drawing every node without a parent".into());
        let mut is_child = vec![false; root.nodes.len()];
        for child in root.nodes.iter().flat_map(|n| n.children.iter().flatten()) {
            if let Some(flag) = is_child.get_mut(child.value()) {
                *flag = true;
            }
        }
        Ok((0..root.nodes.len()).filter(|&i| !is_child[i]).collect())
    }

    /// Walks the node tree depth first, in file order, baking transforms.
    fn load_scene(&mut self) -> Result<(), String> {
        let roots = self.root_nodes()?;
        let count = self.root().nodes.len();
        let mut visited = vec![false; count];
        let mut stack: Vec<(usize, Mat4)> = roots.into_iter().rev().map(|n| (n, Mat4::IDENTITY)).collect();
        while let Some((index, parent)) = stack.pop() {
            let node = self
                .root()
                .nodes
                .get(index)
                .ok_or_else(|| format!("node {index} does not exist ({count} nodes)"))?;
            if std::mem::replace(&mut visited[index], true) {
                self.warnings.add("node twice", || {
                    format!("node {index} is reached twice (the node graph is not a tree): drawn once")
                });
                continue;
            }
            let world = parent * local_transform(node).map_err(|e| format!("node {index}: {e}"))?;
            self.visit_node(index, node, &world)?;
            for child in node.children.iter().flatten().rev() {
                stack.push((child.value(), world));
            }
        }
        Ok(())
    }

    fn visit_node(&mut self, index: usize, node: &json::Node, world: &Mat4) -> Result<(), String> {
        if node.skin.is_some() {
            self.warnings.add("skin", || {
                "skinning is not supported: skinned meshes are drawn in their bind pose".into()
            });
        }
        if let Some(light) = node.extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref()) {
            self.lights.push(Placed { node: index, index: light.light.value(), world: *world });
        }
        if let Some(camera) = node.camera {
            self.cameras.push(Placed { node: index, index: camera.value(), world: *world });
        }
        if let Some(mesh) = node.mesh {
            self.load_mesh(index, node, mesh.value(), world)?;
        }
        Ok(())
    }

    /// One object: every primitive of the node's mesh, baked into world space.
    fn load_mesh(
        &mut self,
        node_index: usize,
        node: &json::Node,
        mesh_index: usize,
        world: &Mat4,
    ) -> Result<(), String> {
        let mesh = self.root().meshes.get(mesh_index);
        let mesh =
            mesh.ok_or_else(|| format!("node {node_index} uses mesh {mesh_index}, which does not exist"))?;
        let linear = Mat3::from_mat4(*world);
        let det = linear.determinant();
        if det == 0.0 || !det.is_finite() {
            self.warnings.add("singular", || {
                format!(
                    "node {node_index} has a transform that flattens it (determinant 0): its mesh is skipped"
                )
            });
            return Ok(());
        }
        let normal_matrix = linear.inverse().transpose();
        let (first_vertex, first_triangle) = (self.mesh.vertex_count(), self.mesh.triangle_count());
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let what = format!("mesh {mesh_index} primitive {p}");
            let Some(mut prim) = self.read_primitive(primitive, &what)? else { continue };
            if prim.normals.is_none() {
                self.warnings.add("no normals", || {
                    format!("{what} has no NORMAL attribute: flat normals are generated (glTF's rule)")
                });
            }
            let repaired =
                bake(&mut prim, world, &normal_matrix, det < 0.0).map_err(|e| format!("{what}: {e}"))?;
            if repaired > 0 {
                self.warnings.add("bad normals", || {
                    format!("{what} has {repaired} zero or non-finite normals: replaced by their triangles' normal")
                });
            }
            self.append(prim)?;
        }
        if self.mesh.triangle_count() > first_triangle {
            let name = node
                .name
                .clone()
                .or_else(|| mesh.name.clone())
                .unwrap_or_else(|| format!("node {node_index}"));
            self.objects.push(Object {
                name,
                first_triangle,
                triangle_count: self.mesh.triangle_count() - first_triangle,
                first_vertex,
                vertex_count: self.mesh.vertex_count() - first_vertex,
                transform: Mat4::IDENTITY,
            });
        }
        Ok(())
    }

    /// Reads a primitive's attributes and triangles; `None` when it is skipped.
    fn read_primitive(
        &mut self,
        primitive: &json::mesh::Primitive,
        what: &str,
    ) -> Result<Option<Primitive>, String> {
        let Some(mode) = self.triangle_mode(primitive.mode) else { return Ok(None) };
        let attribute = |s: Semantic| primitive.attributes.get(&Checked::Valid(s)).map(|i| i.value());
        let Some(position) = attribute(Semantic::Positions) else {
            self.warnings.add("no positions", || format!("{what} has no POSITION attribute: skipped"));
            return Ok(None);
        };
        if primitive.targets.as_ref().is_some_and(|t| !t.is_empty()) {
            self.warnings.add("morph", || {
                "morph targets are not supported: meshes are drawn in their base shape".into()
            });
        }
        let room = Expect::AtMost(MAX_VERTICES - self.mesh.vertex_count(), "10000000 vertices in all");
        let positions = self.vec3s(position, &format!("POSITION of {what}"), room)?;
        let n = positions.len();
        let mut prim = Primitive { positions, texture: NO_TEXTURE, ..Default::default() };
        if let Some(normal) = attribute(Semantic::Normals) {
            prim.normals = Some(self.vec3s(normal, &format!("NORMAL of {what}"), Expect::Exactly(n))?);
        }
        let (factor, texture) = self.material(primitive.material.map(|m| m.value()))?;
        prim.albedo = self.vertex_colours(attribute(Semantic::Colors(0)), n, what)?;
        for a in &mut prim.albedo {
            *a = (*a * factor).clamp(Vec3::ZERO, Vec3::ONE);
        }
        if let Some((slot, set)) = texture {
            self.add_texture(&mut prim, slot, set, attribute(Semantic::TexCoords(set)), what)?;
        }
        let indices = match primitive.indices {
            Some(i) => Some(self.read_indices(i.value(), n, what)?),
            None => None,
        };
        prim.triangles = assemble(mode, indices.as_deref(), n);
        let t = prim.triangles.len();
        if t > MAX_TRIANGLES - self.mesh.triangle_count() {
            return Err(format!(
                "{what} has {t} triangles: more than this loader accepts ({MAX_TRIANGLES} in all)"
            ));
        }
        if prim.normals.is_none() && 3 * t > MAX_VERTICES - self.mesh.vertex_count() {
            return Err(format!(
                "{what}: flat normals need {} vertices, more than {MAX_VERTICES} in all",
                3 * t
            ));
        }
        Ok(Some(prim))
    }

    /// The mode as a triangle mode, or `None` (with a warning) for points and lines.
    fn triangle_mode(&mut self, mode: Checked<Mode>) -> Option<Mode> {
        match mode {
            Checked::Valid(m @ (Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan)) => Some(m),
            Checked::Valid(m) => {
                let name = mode_name(m);
                self.warnings.add(&format!("mode {name}"), || {
                    format!("primitives of mode {name} are not supported (only triangles): skipped")
                });
                None
            }
            Checked::Invalid => {
                self.warnings.add("mode invalid", || "primitives of an unknown mode: skipped".into());
                None
            }
        }
    }

    fn vec3s(&self, index: usize, what: &str, expect: Expect) -> Result<Vec<Vec3>, String> {
        Ok(vec3s(&self.src.read(index, what, &[3], expect, to_f32)?.0))
    }

    fn read_indices(&self, index: usize, n: usize, what: &str) -> Result<Vec<u32>, String> {
        let label = format!("indices of {what}");
        if let Checked::Valid(c) = self.src.accessor(index)?.component_type {
            if matches!(c.0, ComponentType::I8 | ComponentType::I16 | ComponentType::F32) {
                return Err(format!("accessor {index} ({label}) is not of an unsigned integer type"));
            }
        }
        let limit = Expect::AtMost(3 * MAX_TRIANGLES, "60000000 indices");
        let (indices, _) = self.src.read(index, &label, &[1], limit, to_u32)?;
        if let Some((k, &i)) = indices.iter().enumerate().find(|(_, &i)| i as usize >= n) {
            return Err(format!("{label}: index {k} is {i}, but the primitive has only {n} vertices"));
        }
        Ok(indices)
    }

    /// COLOR_0 (RGB or RGBA; alpha ignored) or white.
    fn vertex_colours(&self, colour: Option<usize>, n: usize, what: &str) -> Result<Vec<Vec3>, String> {
        let Some(index) = colour else { return Ok(vec![Vec3::ONE; n]) };
        let label = format!("COLOR_0 of {what}");
        let (flat, dims) = self.src.read(index, &label, &[3, 4], Expect::Exactly(n), to_f32)?;
        Ok(flat.chunks_exact(dims).map(|c| Vec3::new(c[0], c[1], c[2])).collect())
    }

    /// The base colour factor (linear RGB) and the base-colour texture with its TEXCOORD
    /// set. `None` is glTF's default material: white.
    fn material(&mut self, index: Option<usize>) -> Result<(Vec3, Option<(usize, u32)>), String> {
        let Some(index) = index else { return Ok((Vec3::ONE, None)) };
        let material =
            self.root().materials.get(index).ok_or_else(|| format!("material {index} does not exist"))?;
        if !matches!(material.alpha_mode, Checked::Valid(json::material::AlphaMode::Opaque)) {
            self.warnings
                .add("alpha", || "alpha modes MASK and BLEND are not supported: surfaces are opaque".into());
        }
        if material.emissive_factor.0.iter().any(|&e| e > 0.0) || material.emissive_texture.is_some() {
            self.warnings.add("emissive", || {
                "emissive materials do not emit light here (only the primary light does)".into()
            });
        }
        let pbr = &material.pbr_metallic_roughness;
        let [r, g, b, _] = pbr.base_color_factor.0;
        let texture = pbr.base_color_texture.as_ref().map(|t| (t.index.value(), t.tex_coord));
        Ok((Vec3::new(r, g, b), texture))
    }

    /// Decodes the texture (once per image) and gives the primitive its uvs.
    fn add_texture(
        &mut self,
        prim: &mut Primitive,
        texture: usize,
        set: u32,
        uvs: Option<usize>,
        what: &str,
    ) -> Result<(), String> {
        let Some(slot) = self.texture_slot(texture)? else { return Ok(()) };
        let Some(uvs) = uvs else {
            self.warnings
                .add("no uvs", || format!("{what} has a texture but no TEXCOORD_{set}: drawn without it"));
            return Ok(());
        };
        let label = format!("TEXCOORD_{set} of {what}");
        let n = prim.positions.len();
        let (flat, _) = self.src.read(uvs, &label, &[2], Expect::Exactly(n), to_f32)?;
        let finite = |v: f32| if v.is_finite() { v } else { 0.0 };
        prim.uvs = Some(flat.chunks_exact(2).map(|c| Vec2::new(finite(c[0]), finite(c[1]))).collect());
        prim.texture = slot;
        Ok(())
    }

    /// The scene texture for a glTF texture, decoding its image the first time.
    fn texture_slot(&mut self, texture: usize) -> Result<Option<u32>, String> {
        let tex =
            self.root().textures.get(texture).ok_or_else(|| format!("texture {texture} does not exist"))?;
        let image = tex.source.value();
        if let Some(&slot) = self.images.get(&image) {
            return Ok(slot);
        }
        let slot = match self.decode_image(image)? {
            Ok(decoded) => {
                self.textures.push(decoded);
                Some(self.textures.len() as u32 - 1)
            }
            Err(e) => {
                self.warnings.add("image", || format!("{e}: drawn with the base colour factor only"));
                None
            }
        };
        self.images.insert(image, slot);
        Ok(slot)
    }

    /// The outer error is a broken file; the inner one an image we cannot use.
    fn decode_image(&self, index: usize) -> Result<Result<Texture, String>, String> {
        let image = self.root().images.get(index).ok_or_else(|| format!("image {index} does not exist"))?;
        let label = format!("image {index}");
        let bytes = match (&image.buffer_view, &image.uri) {
            (Some(view), _) => self.src.view_bytes(view.value())?.to_vec(),
            (None, Some(uri)) => match read_uri(uri, &self.src.dir, &label) {
                Ok(bytes) => bytes,
                Err(e) => return Ok(Err(e)),
            },
            (None, None) => return Err(format!("{label} has neither a uri nor a bufferView")),
        };
        let name =
            image.name.clone().or_else(|| image.uri.as_deref().map(short)).unwrap_or_else(|| label.clone());
        Ok(decode_rgba(&bytes)
            .map(|(width, height, rgba)| Texture { name, width, height, rgba })
            .map_err(|e| format!("cannot decode {label}: {e}")))
    }

    /// Joins a baked primitive to the mesh.
    fn append(&mut self, prim: Primitive) -> Result<(), String> {
        let n = prim.positions.len();
        if n > MAX_VERTICES - self.mesh.vertex_count() {
            return Err(format!("more than {MAX_VERTICES} vertices (after unsharing for flat normals)"));
        }
        let base = self.mesh.vertex_count() as u32;
        self.mesh.positions.extend(prim.positions);
        self.mesh.normals.extend(prim.normals.unwrap_or_default());
        self.mesh.albedo.extend(prim.albedo);
        self.mesh.uvs.extend(prim.uvs.unwrap_or_else(|| vec![Vec2::ZERO; n]));
        self.mesh.texture.extend(std::iter::repeat_n(prim.texture, n));
        self.mesh.indices.extend(prim.triangles.iter().flatten().map(|i| base + i));
        Ok(())
    }

    fn no_triangles_message(&self) -> String {
        let skipped: Vec<&str> = ["POINTS", "LINES", "LINE_LOOP", "LINE_STRIP"]
            .into_iter()
            .filter(|m| self.warnings.count(&format!("mode {m}")) > 0)
            .collect();
        if skipped.is_empty() {
            "no triangles to draw in the scene".into()
        } else {
            format!(
                "no triangles to draw: the scene has only {} primitives, which are not supported",
                skipped.join("/")
            )
        }
    }
}

fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Points => "POINTS",
        Mode::Lines => "LINES",
        Mode::LineLoop => "LINE_LOOP",
        Mode::LineStrip => "LINE_STRIP",
        Mode::Triangles => "TRIANGLES",
        Mode::TriangleStrip => "TRIANGLE_STRIP",
        Mode::TriangleFan => "TRIANGLE_FAN",
    }
}

/// A node's local matrix: `matrix`, or translation · rotation · scale.
fn local_transform(node: &json::Node) -> Result<Mat4, String> {
    let m = match node.matrix {
        Some(m) => Mat4::from_cols_array(&m),
        None => {
            let q = Quat::from_array(node.rotation.as_ref().map_or([0.0, 0.0, 0.0, 1.0], |r| r.0));
            // Exporters write quaternions rounded to a few digits: renormalise.
            let q = Vec4::from(q)
                .try_normalize()
                .map(Quat::from_vec4)
                .ok_or("its rotation is not a quaternion")?;
            let s = Vec3::from(node.scale.unwrap_or([1.0; 3]));
            Mat4::from_scale_rotation_translation(s, q, Vec3::from(node.translation.unwrap_or([0.0; 3])))
        }
    };
    if !m.is_finite() {
        return Err("its transform is not finite".into());
    }
    Ok(m)
}

/// Triangles from an index list (or 0..n) in the given triangle mode.
fn assemble(mode: Mode, indices: Option<&[u32]>, n: usize) -> Vec<[u32; 3]> {
    let at = |k: usize| indices.map_or(k as u32, |i| i[k]);
    let len = indices.map_or(n, <[u32]>::len);
    let corners = len.saturating_sub(2);
    match mode {
        Mode::TriangleStrip => {
            // Every other triangle is reversed so that they all keep the first one's winding.
            (0..corners)
                .map(
                    |k| {
                        if k % 2 == 0 {
                            [at(k), at(k + 1), at(k + 2)]
                        } else {
                            [at(k + 1), at(k), at(k + 2)]
                        }
                    },
                )
                .collect()
        }
        Mode::TriangleFan => (0..corners).map(|k| [at(0), at(k + 1), at(k + 2)]).collect(),
        _ => (0..len / 3).map(|t| [at(3 * t), at(3 * t + 1), at(3 * t + 2)]).collect(),
    }
}

/// Moves a primitive into world space: positions, normals by the inverse transpose,
/// winding reversed under a mirroring transform, and missing normals made. Returns how
/// many of the file's normals were unusable (and repaired).
fn bake(prim: &mut Primitive, world: &Mat4, normal_matrix: &Mat3, mirrored: bool) -> Result<usize, String> {
    for (k, p) in prim.positions.iter_mut().enumerate() {
        if !p.is_finite() {
            return Err(format!("vertex {k} has a position that is not finite ({p})"));
        }
        *p = world.transform_point3(*p);
        if !p.is_finite() {
            return Err(format!("vertex {k} is not finite after its node's transform ({p})"));
        }
    }
    if mirrored {
        // A mirror turns counter-clockwise into clockwise; glTF 2.0 §3.7.4 asks to flip.
        prim.triangles.iter_mut().for_each(|t| t.swap(1, 2));
    }
    let Some(normals) = prim.normals.as_mut() else {
        unshare(prim);
        return Ok(0);
    };
    for n in normals.iter_mut() {
        *n = (*normal_matrix * *n).try_normalize().unwrap_or(Vec3::ZERO);
    }
    Ok(repair_normals(&prim.positions, &prim.triangles, normals))
}

/// Zero normals (zero or not finite in the file) become the area-weighted mean of the
/// normals of the triangles around the vertex (+Y if those are degenerate too).
fn repair_normals(positions: &[Vec3], triangles: &[[u32; 3]], normals: &mut [Vec3]) -> usize {
    let broken = normals.iter().filter(|n| **n == Vec3::ZERO).count();
    if broken == 0 {
        return 0;
    }
    let mut sums = vec![Vec3::ZERO; normals.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let area_normal = (b - a).cross(c - a);
        t.iter().for_each(|&i| sums[i as usize] += area_normal);
    }
    for (n, sum) in normals.iter_mut().zip(sums).filter(|(n, _)| **n == Vec3::ZERO) {
        *n = sum.try_normalize().unwrap_or(Vec3::Y);
    }
    broken
}

/// Gives every triangle its own three vertices with the face normal: glTF's flat normals
/// for a primitive without NORMAL. Sharing a corner between faces would bend the light
/// of a two-triangle wall by its neighbours' orientation, and per-vertex lighting (and
/// refinement, which interpolates normals) would spread that over the whole face.
fn unshare(prim: &mut Primitive) {
    let corners: Vec<usize> = prim.triangles.iter().flatten().map(|&i| i as usize).collect();
    let pick = |v: &[Vec3]| corners.iter().map(|&i| v[i]).collect::<Vec<_>>();
    let positions = pick(&prim.positions);
    prim.albedo = pick(&prim.albedo);
    prim.uvs = prim.uvs.as_ref().map(|uvs| corners.iter().map(|&i| uvs[i]).collect());
    let mut normals = Vec::with_capacity(positions.len());
    for t in positions.chunks_exact(3) {
        let n = (t[1] - t[0]).cross(t[2] - t[0]).try_normalize().unwrap_or(Vec3::ZERO);
        normals.extend([n; 3]);
    }
    prim.positions = positions;
    prim.normals = Some(normals);
    prim.triangles = (0..corners.len() as u32 / 3).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
}

/// Decodes PNG (and JPEG where the `image` crate has it) into RGBA8, as stored: glTF
/// base-colour images are sRGB-encoded and so is [`Texture::rgba`].
fn decode_rgba(bytes: &[u8]) -> Result<(u32, u32, Vec<u8>), String> {
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| e.to_string())?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_TEXTURE_SIDE);
    limits.max_image_height = Some(MAX_TEXTURE_SIDE);
    limits.max_alloc = Some(4 * (MAX_TEXTURE_SIDE as u64).pow(2));
    reader.limits(limits);
    let rgba = reader.decode().map_err(|e| e.to_string())?.to_rgba8();
    Ok((rgba.width(), rgba.height(), rgba.into_raw()))
}

// ---------------------------------------------------------------------------------------
// Normals that are still missing, the light and the camera.

impl<'a> Loader<'a> {
    fn light(&self, placed: &Placed) -> Result<&'a JsonLight, String> {
        let lights = self.root().extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref());
        let light = lights.and_then(|l| l.lights.get(placed.index));
        light.ok_or_else(|| format!("node {} uses light {}, which does not exist", placed.node, placed.index))
    }

    /// The first spot or point light (in node order), else a default one.
    fn resolve_light(&mut self, bounds: &Aabb) -> Result<(SpotLight, String), String> {
        let mut chosen = None;
        let mut unused = 0;
        for placed in &self.lights {
            let light = self.light(placed)?;
            let usable = matches!(light.type_, Checked::Valid(LightType::Spot | LightType::Point));
            if !usable {
                self.warnings.add("directional", || "directional lights are not supported: skipped".into());
            } else if chosen.is_none() {
                chosen = Some(self.spot_from(placed, light, bounds));
            } else {
                unused += 1;
            }
        }
        if unused > 0 {
            self.warnings.add("more lights", || {
                format!("only the first light is used (the renderer has one primary light): {unused} more ignored")
            });
        }
        match chosen {
            Some((light, origin, note)) => {
                if let Some(note) = note {
                    self.warnings.add("light note", || note);
                }
                Ok((light, origin))
            }
            None => {
                self.warnings.add("no light", || {
                    "no spot or point light (KHR_lights_punctual): a default spot hangs under the top of the \
                     scene, pointing down"
                        .into()
                });
                Ok((default_light(bounds), "default".into()))
            }
        }
    }

    /// A spot from a glTF spot (cone clamped) or point light (see POINT_OUTER_CONE_DEG);
    /// candela are taken as W/sr. The third item is a warning to give, if any.
    fn spot_from(
        &self,
        placed: &Placed,
        light: &JsonLight,
        bounds: &Aabb,
    ) -> (SpotLight, String, Option<String>) {
        let position = placed.world.transform_point3(Vec3::ZERO);
        let name = light.name.clone().unwrap_or_else(|| format!("light {}", placed.index));
        let mut spot = SpotLight {
            position,
            direction: placed.world.transform_vector3(Vec3::NEG_Z).try_normalize().unwrap_or(Vec3::NEG_Y),
            inner_cone: 0.0,
            outer_cone: std::f32::consts::FRAC_PI_4,
            intensity: light.intensity.max(0.0),
            color: Vec3::from(light.color).max(Vec3::ZERO),
        };
        if let Some(s) =
            light.spot.as_ref().filter(|_| matches!(light.type_, Checked::Valid(LightType::Spot)))
        {
            let max = MAX_OUTER_CONE_DEG.to_radians();
            spot.outer_cone = s.outer_cone_angle.clamp(1e-3, max);
            spot.inner_cone = s.inner_cone_angle.clamp(0.0, spot.outer_cone);
            let note = (s.outer_cone_angle > max).then(|| {
                format!("spot '{name}' has an outer cone wider than {MAX_OUTER_CONE_DEG}°: narrowed to it (the shadow map's limit)")
            });
            return (spot, format!("spot '{name}'"), note);
        }
        let to_center = (bounds.center() - position).try_normalize();
        spot.direction = to_center.unwrap_or(Vec3::NEG_Y);
        spot.outer_cone = POINT_OUTER_CONE_DEG.to_radians();
        spot.inner_cone = POINT_INNER_CONE_DEG.to_radians();
        let note = format!(
            "point light '{name}' is drawn as a spot ({POINT_OUTER_CONE_DEG}° cone aimed at the scene's centre): \
             the renderer's primary light is a spot"
        );
        (spot, format!("point '{name}' as a spot"), Some(note))
    }

    /// The first perspective camera (in node order), else one framed from the bounds.
    fn resolve_camera(&mut self, bounds: &Aabb) -> Result<(Camera, String), String> {
        for placed in &self.cameras {
            let camera = self.root().cameras.get(placed.index);
            let camera = camera.ok_or_else(|| {
                format!("node {} uses camera {}, which does not exist", placed.node, placed.index)
            })?;
            let name = camera.name.clone().unwrap_or_else(|| format!("camera {}", placed.index));
            match (&camera.type_, &camera.perspective) {
                (Checked::Valid(json::camera::Type::Perspective), Some(p)) => {
                    return Ok((
                        perspective_camera(p, &placed.world, bounds),
                        format!("perspective '{name}'"),
                    ));
                }
                _ => self.warnings.add("orthographic", || {
                    format!("camera '{name}' is not a perspective camera: not supported, skipped")
                }),
            }
        }
        self.warnings
            .add("no camera", || "no perspective camera: one is framed from the scene's bounds".into());
        Ok((framed_camera(bounds), "framed".into()))
    }
}

/// A glTF perspective camera looks down its node's -Z with +Y up. The target is put
/// where the view axis passes the bounds' centre, so a camera aimed at the centre comes
/// back as exactly the `Camera` it was exported from.
fn perspective_camera(p: &json::camera::Perspective, world: &Mat4, bounds: &Aabb) -> Camera {
    let position = world.transform_point3(Vec3::ZERO);
    let forward = world.transform_vector3(Vec3::NEG_Z).try_normalize().unwrap_or(Vec3::NEG_Z);
    let mut up = world.transform_vector3(Vec3::Y).try_normalize().unwrap_or(Vec3::Y);
    if up.cross(forward).length_squared() < 1e-8 {
        up = forward.any_orthonormal_vector();
    }
    let along = (bounds.center() - position).dot(forward);
    let target = position + forward * if along > 1e-3 { along } else { 1.0 };
    let near = if p.znear.is_finite() && p.znear > 0.0 { p.znear } else { 0.05 };
    let reach = bounds.farthest_corner_distance(position) * 1.5;
    let far = p.zfar.filter(|&f| f.is_finite() && f > near).unwrap_or(reach.max(near * 2.0));
    let fov_y = if p.yfov.is_finite() && p.yfov > 0.0 && p.yfov < 3.1 { p.yfov } else { 40f32.to_radians() };
    Camera { position, target, up, fov_y, near, far }
}

/// Half the bounds' diagonal, or 1 m for a point.
fn radius(bounds: &Aabb) -> f32 {
    let r = bounds.diagonal() * 0.5;
    if r.is_finite() && r > 0.0 {
        r
    } else {
        1.0
    }
}

/// From +Z (glTF's front) and a little above, far enough for the bounding sphere to fit
/// the 40° vertical field of view.
fn framed_camera(bounds: &Aabb) -> Camera {
    let fov_y = 40f32.to_radians();
    let r = radius(bounds);
    let distance = r / (fov_y * 0.5).sin();
    let position = bounds.center() + Vec3::new(0.0, 0.4, 1.0).normalize() * distance;
    Camera {
        position,
        target: bounds.center(),
        up: Vec3::Y,
        fov_y,
        near: distance * 0.01,
        far: distance + 2.0 * r,
    }
}

/// Like the built-in Cornell box's: under the top (or, for a flat scene, above it),
/// straight down, 40°/60° cones, and an intensity that scales with the squared drop so
/// the floor gets what the Cornell floor gets (6 W/sr from 1.9 m).
fn default_light(bounds: &Aabb) -> SpotLight {
    let size = bounds.max - bounds.min;
    let r = radius(bounds);
    let top = if size.y > 0.25 * r { bounds.max.y - 0.05 * size.y } else { bounds.max.y + r };
    let position = Vec3::new(bounds.center().x, top, bounds.center().z);
    let drop = (top - bounds.min.y).max(1e-3);
    SpotLight {
        position,
        direction: Vec3::NEG_Y,
        inner_cone: 40f32.to_radians(),
        outer_cone: 60f32.to_radians(),
        intensity: 6.0 * (drop / 1.9).powi(2),
        color: Vec3::ONE,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips_known_text() {
        assert_eq!(decode_base64("aGVsbG8=").unwrap(), b"hello");
        assert_eq!(decode_base64("aGVsbG8").unwrap(), b"hello");
        assert_eq!(decode_base64("aGk=").unwrap(), b"hi");
        assert_eq!(decode_base64("").unwrap(), b"");
        assert!(decode_base64("a$==").is_none());
        assert!(decode_base64("a").is_none());
    }

    #[test]
    fn percent_escapes_are_decoded() {
        assert_eq!(percent_decode("my%20scene.bin"), "my scene.bin");
        assert_eq!(percent_decode("100%"), "100%");
        assert_eq!(percent_decode("%zz%FF"), "%zz\u{FFFD}");
    }

    #[test]
    fn strips_and_fans_keep_the_winding() {
        let strip = assemble(Mode::TriangleStrip, None, 5);
        assert_eq!(strip, [[0, 1, 2], [2, 1, 3], [2, 3, 4]]);
        let fan = assemble(Mode::TriangleFan, Some(&[4, 3, 2, 1]), 5);
        assert_eq!(fan, [[4, 3, 2], [4, 2, 1]]);
        assert!(assemble(Mode::Triangles, Some(&[0, 1]), 2).is_empty());
    }

    #[test]
    fn broken_glb_headers_are_errors() {
        assert!(split_glb(b"glTF").is_err());
        let mut glb = b"glTF".to_vec();
        glb.extend(2u32.to_le_bytes());
        glb.extend(4u32.to_le_bytes()); // shorter than its own header
        assert!(split_glb(&glb).is_err());
        glb.truncate(8);
        glb.extend(1000u32.to_le_bytes());
        assert!(split_glb(&glb).unwrap_err().contains("truncated"));
    }
}
