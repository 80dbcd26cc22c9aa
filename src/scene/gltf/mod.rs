//! glTF 2.0 loading: `.gltf` (external or `data:` buffers) and `.glb`, into a world-space
//! [`Scene`].
//!
//! Read: the default scene (else the first; else every parentless node) with its node
//! tree, TRS and matrix transforms baked into positions and normals (inverse transpose;
//! winding flipped under a mirror); triangle, strip and fan primitives, indexed or not;
//! any accessor component type, normalised or not, strided or sparse (so
//! KHR_mesh_quantization too); NORMAL (generated flat when missing, as glTF asks);
//! COLOR_0 times `baseColorFactor` as the albedo; `baseColorTexture` (PNG, decoded to
//! sRGB RGBA8, once per image source, after the walk) with its TEXCOORD_n; the first
//! KHR_lights_punctual spot or point light and the first perspective camera, with
//! defaults framed from the bounds when there are none. Each node with a mesh becomes one [`Object`](super::Object). Then [`refine`]
//! subdivides.
//!
//! What the renderer cannot show (points and lines, skins, morph targets, animations,
//! directional lights, orthographic cameras, alpha modes, emission, other extensions) is
//! skipped with one warning per kind, in [`LoadReport::warnings`]; what makes the file
//! unreadable is a [`GltfError`]: its kind (a bad option, a file that cannot be read, a
//! breach of the specification, something unsupported, a limit passed) and one line that
//! names the file. Before the scene is walked, the
//! whole document is checked against the specification's rules (`check`,
//! `check_scene`): nothing the Khronos glTF-Validator calls an error passes silently
//! (tests/gltf-corpus/ holds a file for each kind; docs/gltf.md lists them).
//!
//! Parts: `container` (the .glb or JSON, buffers, URIs, from the disk or memory),
//! `accessor` (bounds-checked reads), `nodes` (the graph and meshes), `textures`,
//! `view` (the light and camera), `limits` (world space), `check` and `check_scene`.
//!
//! The JSON is parsed into `gltf::json`'s typed structures, and nothing else of the
//! `gltf` crate is used: its validation indexes arrays without bounds checks (a dangling
//! POSITION index panics there), and this loader must answer every broken file with one
//! line. So every index is looked up with `get`, every byte range is checked with
//! overflow-checked arithmetic before it is read, and every count is checked against the
//! limits below before anything is allocated.

use std::collections::HashMap;
use std::path::Path;

use gltf::json;

use super::{refine, Scene, NO_TEXTURE};

mod accessor;
mod check;
mod check_scene;
mod container;
mod limits;
mod nodes;
mod textures;
mod view;

use accessor::Source;
use container::{check_asset, check_size, load_buffers, read_file, split_container, Files};
use nodes::Loader;

/// More vertices than this (after instancing, before refinement) is "a scene of absurd
/// size": refused before the attribute arrays are allocated (10 M vertices are ~0.5 GiB).
pub const MAX_VERTICES: usize = 10_000_000;
/// The same for triangles.
pub const MAX_TRIANGLES: usize = 20_000_000;
/// Most elements an accessor may have that the file does not store: one without a
/// bufferView is zeros but for its sparse values, so a few bytes of JSON could otherwise
/// make the loader build millions of vertices (9 million took 4.5 s under the fuzzer)
/// out of nothing. A sparse base that large has no use in a scene.
const MAX_IMPLIED_ELEMENTS: usize = 65_536;
/// Largest file (a .gltf, .glb, .bin or image) that is read at all.
const MAX_FILE_BYTES: u64 = 2 << 30;
/// Largest texture side decoded (the Vulkan limit of common desktop drivers).
const MAX_TEXTURE_SIDE: u32 = 16_384;
/// Most bytes the base-colour textures of one file may take decoded (RGBA8), in all:
/// past it the file is refused before any is decoded. 1 GiB is one texture of the
/// largest side, or sixteen of 4096²; the renderer packs every texture into one atlas of
/// at most 8192² (256 MiB), so a scene past this could not show its textures at their
/// size anyway, and the CPU reference keeps them again as f32 (three times the bytes).
const MAX_TEXTURE_BYTES: u64 = 4 * (MAX_TEXTURE_SIDE as u64).pow(2);

/// The farthest a vertex, light or camera may be from the origin, in metres, and the
/// widest the scene's bounds may be corner to corner; past it the file is refused. f32
/// has a 24-bit significand: at 1e7 m one step is a whole metre, nothing finer survives
/// there, and the renderer's squared distances and shadow-map depths have lost every
/// digit that matters (at ~1e19 m they overflow and the frame is NaN). 1e7 m, about the
/// Earth's diameter, is far past any scene this renderer is for, yet leaves room for a
/// units mistake (a millimetre file read as metres is only 1000× too big). It is the
/// renderer's own limit (`Scene::check`), so what the loader passes the renderer takes.
pub const MAX_WORLD_EXTENT: f32 = crate::scene::MAX_SCENE_EXTENT_M;

/// Warned past (not refused: the scene still draws): the scene's size, or its distance
/// from the origin where that is larger, divided by its smallest non-zero triangle edge.
/// f32 positions and depths resolve about one part in 1.7e7 (2^24); at 1e6 the smallest
/// feature is only ~16 steps wide, where depth tests, shadow-map comparisons and normals
/// taken from edges start to fail on it (flicker, light leaking through thin walls).
pub const MAX_DEPTH_RATIO: f32 = 1e6;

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

/// Loads a `.gltf` or `.glb` file (told apart by content, not by name); relative URIs
/// are read from the file's folder. Every error is one line that starts with the file's
/// path, and so does every warning.
pub fn load(path: &Path, options: &LoadOptions) -> Result<(Scene, LoadReport), GltfError> {
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    with_prefix(&path.display().to_string(), |warnings| {
        check_options(options)?;
        let bytes = read_file(path, "the file")?;
        load_bytes(&stem(path), &bytes, &Files::Disk(dir), options, warnings)
    })
}

/// [`load`] without a disk: `bytes` is the `.gltf` or `.glb` itself, and relative URIs
/// of external buffers and images are looked up in `files` (keyed by the URI with its
/// %XX escapes undone, e.g. `"scene.bin"` or `"textures/wood.png"`). `name` stands for
/// the file's path in messages (each starts with it) and gives the scene its name (its
/// stem). The same limits and messages as [`load`]; nothing is read from the disk.
pub fn load_from_memory(
    name: &str,
    bytes: &[u8],
    files: &HashMap<String, Vec<u8>>,
    options: &LoadOptions,
) -> Result<(Scene, LoadReport), GltfError> {
    with_prefix(name, |warnings| {
        check_options(options)?;
        check_size(bytes.len() as u64, "the file", name)?;
        load_bytes(&stem(Path::new(name)), bytes, &Files::Memory(files), options, warnings)
    })
}

/// Runs a load and makes each error and warning one line that starts with `label`.
fn with_prefix(
    label: &str,
    run: impl FnOnce(&mut Warnings) -> Result<(Scene, LoadReport), Refused>,
) -> Result<(Scene, LoadReport), GltfError> {
    let label = label.replace(['\n', '\r'], " ");
    let prefix = |e: String| format!("{label}: {}", e.replace(['\n', '\r'], " "));
    let mut warnings = Warnings::default();
    let (scene, mut report) =
        run(&mut warnings).map_err(|r| GltfError { kind: r.kind, message: prefix(r.message) })?;
    report.warnings = warnings.lines().into_iter().map(prefix).collect();
    Ok((scene, report))
}

fn stem(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
}

fn check_options(options: &LoadOptions) -> Result<(), Refused> {
    match options.max_edge.filter(|e| !(e.is_finite() && *e > 0.0)) {
        Some(e) => Err(Refused::new(
            GltfErrorKind::Options,
            format!("--max-edge {e} must be a positive length in metres"),
        )),
        None => Ok(()),
    }
}

fn load_bytes(
    name: &str,
    bytes: &[u8],
    files: &Files,
    options: &LoadOptions,
    warnings: &mut Warnings,
) -> Result<(Scene, LoadReport), Refused> {
    let (json_bytes, bin) = split_container(bytes, warnings)?;
    let glb = bytes.starts_with(b"glTF");
    // Untyped first: its syntax errors say where they are, and the checks need what the
    // typed structures drop.
    let value: serde_json::Value = serde_json::from_slice(json_bytes).map_err(|e| json_error(&e, glb))?;
    let root = <json::Root as serde::Deserialize>::deserialize(&value)
        .map_err(|e| typed_json_error(json_bytes, e, glb))?;
    check_asset(&root, warnings)?;
    check::document(&value, &root, warnings)?;
    drop(value);
    let buffers = load_buffers(&root, files, bin)?;
    let source = Source { root, buffers, files, notes: Default::default() };
    let mut loader = Loader::new(&source, warnings);
    loader.load_scene()?;
    let result = finish(name.to_owned(), loader, options);
    warnings.merge(source.notes.take());
    result
}

/// `invalid glTF JSON: …`, with serde_json's line and column where it has them.
fn json_error(e: &serde_json::Error, glb: bool) -> Refused {
    let chunk = if glb && e.line() > 0 { " of the .glb's JSON chunk" } else { "" };
    format!("invalid glTF JSON: {e}{chunk}").into()
}

/// A value of the wrong type or range (a string where a count belongs). Read from the
/// untyped `Value`, serde_json knows no place for it, so the text is read again, typed,
/// for its line and column: on this path only, where the file is refused anyway. The
/// second error is used only where it is the same error, now with its place.
fn typed_json_error(json_bytes: &[u8], from_value: serde_json::Error, glb: bool) -> Refused {
    let placed = serde_json::from_slice::<json::Root>(json_bytes).err();
    let same = placed.filter(|p| p.to_string().starts_with(&from_value.to_string()));
    json_error(&same.unwrap_or(from_value), glb)
}

/// Geometry, light and camera together, refined, with the report.
fn finish(name: String, mut loader: Loader, options: &LoadOptions) -> Result<(Scene, LoadReport), Refused> {
    if loader.mesh.triangle_count() == 0 {
        return Err(loader.no_triangles_message().into());
    }
    loader.decode_textures()?;
    if loader.mesh.texture.iter().all(|&t| t == NO_TEXTURE) {
        // Nothing samples them: the built-in scenes' shape (empty arrays).
        loader.mesh.uvs.clear();
        loader.mesh.texture.clear();
    }
    let bounds = loader.mesh.bounds();
    if let Some(warning) = limits::check_scene(&loader.mesh, &bounds)? {
        loader.warnings.add("depth ratio", || warning);
    }
    let (light, light_origin) = loader.resolve_light(&bounds)?;
    let (camera, camera_origin) = loader.resolve_camera(&bounds)?;
    // Each is within the limit of the origin, but may still be far from the geometry.
    for (what, p) in [
        (format!("the light ({light_origin})"), light.position),
        (format!("the camera ({camera_origin})"), camera.position),
    ] {
        let distance = p.distance(bounds.center());
        if distance > MAX_WORLD_EXTENT {
            let message = format!(
                "{what} is {distance:e} m from the scene's centre, more than the {MAX_WORLD_EXTENT:e} m the loader \
                 accepts (MAX_WORLD_EXTENT)"
            );
            return Err(Refused::new(GltfErrorKind::Limit, message));
        }
    }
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
/// `node 3 'name'` or `node 3`: how messages name an object of a kind.
pub(super) fn label(kind: &str, index: usize, name: &Option<String>) -> String {
    match name {
        Some(name) => format!("{kind} {index} '{name}'"),
        None => format!("{kind} {index}"),
    }
}

/// Why a glTF file was refused: what kind of problem, and one line that says it,
/// starting with the file's path.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct GltfError {
    pub kind: GltfErrorKind,
    pub message: String,
}

/// The kinds of refusal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GltfErrorKind {
    /// A loading option (`--max-edge`) is out of range.
    Options,
    /// The file, or a file it names, cannot be read.
    Read,
    /// The file breaks the glTF specification, or is not glTF at all.
    Invalid,
    /// The file needs what this loader does not implement (a required extension, a
    /// glTF version other than 2.x, URIs other than files and base64 data).
    Unsupported,
    /// The scene is beyond what is accepted: a file or buffer too large, too many
    /// vertices or triangles, coordinates that f32 cannot resolve.
    Limit,
}

/// A refusal on its way out, before the file's path is put in front. A plain message
/// (`From<String>`) is a breach of the specification; the other kinds say so.
#[derive(Debug)]
pub(super) struct Refused {
    kind: GltfErrorKind,
    message: String,
}

impl Refused {
    pub(super) fn new(kind: GltfErrorKind, message: impl Into<String>) -> Self {
        Refused { kind, message: message.into() }
    }
}

impl Refused {
    /// The same refusal, said of `context` (what was being read when it happened).
    pub(super) fn within(self, context: &str) -> Self {
        Refused { kind: self.kind, message: format!("{context}: {}", self.message) }
    }
}

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl From<String> for Refused {
    fn from(message: String) -> Self {
        Refused::new(GltfErrorKind::Invalid, message)
    }
}

impl From<&str> for Refused {
    fn from(message: &str) -> Self {
        Refused::new(GltfErrorKind::Invalid, message)
    }
}

impl From<refine::RefineError> for Refused {
    fn from(e: refine::RefineError) -> Self {
        let kind = match e {
            refine::RefineError::TooManyTriangles(_) => GltfErrorKind::Limit,
            _ => GltfErrorKind::Invalid,
        };
        Refused::new(kind, e.to_string())
    }
}

// Warnings: one line per kind, with a count when the kind happened more than once.

#[derive(Default)]
pub(super) struct Warnings {
    kinds: Vec<(String, String, usize)>,
}

impl Warnings {
    /// Records one occurrence of `kind`; the message of its first occurrence is kept.
    pub(super) fn add(&mut self, kind: &str, message: impl FnOnce() -> String) {
        match self.kinds.iter_mut().find(|(k, _, _)| k == kind) {
            Some((_, _, n)) => *n += 1,
            None => self.kinds.push((kind.to_owned(), message(), 1)),
        }
    }
    pub(super) fn count(&self, kind: &str) -> usize {
        self.kinds.iter().find(|(k, _, _)| k == kind).map_or(0, |(_, _, n)| *n)
    }
    /// Adds `other`'s kinds and counts after this one's.
    pub(super) fn merge(&mut self, other: Warnings) {
        for (kind, message, n) in other.kinds {
            match self.kinds.iter_mut().find(|(k, _, _)| *k == kind) {
                Some((_, _, count)) => *count += n,
                None => self.kinds.push((kind, message, n)),
            }
        }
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

#[cfg(test)]
mod tests {
    use super::container::{decode_base64, percent_decode, split_glb};
    use super::nodes::assemble;
    use super::Warnings;
    use gltf::json::mesh::Mode;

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
        let w = &mut Warnings::default();
        assert!(split_glb(b"glTF", w).is_err());
        let mut glb = b"glTF".to_vec();
        glb.extend(2u32.to_le_bytes());
        glb.extend(4u32.to_le_bytes()); // shorter than its own header
        assert!(split_glb(&glb, w).is_err());
        glb.truncate(8);
        glb.extend(1000u32.to_le_bytes());
        assert!(split_glb(&glb, w).unwrap_err().to_string().contains("truncated"));
    }
}
