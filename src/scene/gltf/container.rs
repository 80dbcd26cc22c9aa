//! Files: the container (.glb or JSON), buffers and URIs, read from the disk or from
//! memory.

use std::collections::HashMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use gltf::json;

use super::{GltfErrorKind, Refused};
use super::{Warnings, MAX_FILE_BYTES, SUPPORTED_EXTENSIONS};

/// A refusal for what this loader does not implement.
fn unsupported(message: String) -> Refused {
    Refused::new(GltfErrorKind::Unsupported, message)
}

/// Where the files that relative URIs name come from.
pub(super) enum Files<'f> {
    /// The folder of the glTF file.
    Disk(PathBuf),
    /// In memory, keyed by the URI with its %XX escapes undone ([`super::load_from_memory`]).
    Memory(&'f HashMap<String, Vec<u8>>),
}

impl Files<'_> {
    /// The bytes of the file a relative (or `file:`) URI names, `what` being it in messages.
    fn read(&self, relative: &str, what: &str) -> Result<Vec<u8>, Refused> {
        match self {
            Files::Disk(dir) => read_file(&dir.join(relative), what),
            Files::Memory(files) => {
                let bytes = files.get(relative).ok_or_else(|| {
                    let message = format!(
                        "cannot read {what} ({relative}): no such file among the {} given",
                        files.len()
                    );
                    Refused::new(GltfErrorKind::Read, message)
                })?;
                check_size(bytes.len() as u64, what, relative)?;
                Ok(bytes.clone())
            }
        }
    }
}

/// Refuses a file (or buffer) larger than [`MAX_FILE_BYTES`] before it is read.
pub(super) fn check_size(len: u64, what: &str, path: &str) -> Result<(), Refused> {
    if len > MAX_FILE_BYTES {
        let message = format!("{what} ({path}) has {len} bytes, more than the {MAX_FILE_BYTES} accepted");
        return Err(Refused::new(GltfErrorKind::Limit, message));
    }
    Ok(())
}

pub(super) fn read_file(path: &Path, what: &str) -> Result<Vec<u8>, Refused> {
    let cannot = |e: std::io::Error| {
        Refused::new(GltfErrorKind::Read, format!("cannot read {what} ({}): {e}", path.display()))
    };
    let meta = std::fs::metadata(path).map_err(cannot)?;
    if !meta.is_file() {
        // A device (`/dev/zero`), a FIFO or a folder has no size to check first, and
        // reading one may never end.
        return Err(Refused::new(
            GltfErrorKind::Read,
            format!("cannot read {what} ({}): not a regular file; point it at a file", path.display()),
        ));
    }
    check_size(meta.len(), what, &path.display().to_string())?;
    // Read at most one byte past the limit: a file that grows while it is read is still
    // bounded.
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    let file = std::fs::File::open(path).map_err(cannot)?;
    file.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes).map_err(cannot)?;
    check_size(bytes.len() as u64, what, &path.display().to_string())?;
    Ok(bytes)
}

fn le_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// The JSON text and, for a .glb, its BIN chunk.
pub(super) fn split_container<'b>(
    bytes: &'b [u8],
    warnings: &mut Warnings,
) -> Result<(&'b [u8], Option<Vec<u8>>), Refused> {
    if bytes.starts_with(b"glTF") {
        return split_glb(bytes, warnings).map(|(json, bin)| (json, bin.map(<[u8]>::to_vec)));
    }
    let text = match bytes.strip_prefix(b"\xEF\xBB\xBF") {
        Some(text) => {
            warnings
                .add("bom", || "the JSON starts with a byte order mark (glTF forbids it): skipped".into());
            text
        }
        None => bytes,
    };
    match text.iter().find(|b| !b.is_ascii_whitespace()) {
        Some(b'{') => Ok((text, None)),
        None => Err("not a glTF file: it is empty".into()),
        Some(_) => Err(format!("not a glTF file: {}", sniff(bytes)).into()),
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

/// Splits a binary glTF into its JSON and BIN chunks, checking every length. What
/// glTF 2.0 §4.4 forbids but leaves the chunks readable is warned about.
pub(super) fn split_glb<'b>(
    bytes: &'b [u8],
    warnings: &mut Warnings,
) -> Result<(&'b [u8], Option<&'b [u8]>), Refused> {
    let truncated = |what: String| format!("truncated .glb: {what}, but the file has {} bytes", bytes.len());
    let (Some(version), Some(length)) = (le_u32(bytes, 4), le_u32(bytes, 8)) else {
        return Err(truncated("the header needs 12 bytes".into()).into());
    };
    if version != 2 {
        return Err(unsupported(format!("binary glTF version {version} is not supported (only 2)")));
    }
    let length = length as usize;
    if length > bytes.len() {
        return Err(truncated(format!("the header says {length} bytes")).into());
    }
    if length < bytes.len() {
        warnings.add("glb extra", || {
            format!("{} bytes after the .glb's declared length of {length} are ignored", bytes.len() - length)
        });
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
        let name = String::from_utf8_lossy(kind).trim_end_matches('\0').to_owned();
        if !chunk_len.is_multiple_of(4) {
            warnings.add("glb padding", || {
                format!("the .glb's {name} chunk is {chunk_len} bytes long, not a multiple of 4 (glTF requires it)")
            });
        }
        match kind {
            b"JSON" if at == 12 => json = Some(&bytes[start..end]),
            b"BIN\0" if json.is_some() && bin.is_none() => bin = Some(&bytes[start..end]),
            _ if at == 12 => return Err("the .glb's first chunk is not JSON".into()),
            b"JSON" | b"BIN\0" => warnings.add("glb chunk twice", || {
                let nth = if kind == b"JSON" { "second JSON" } else { "second BIN" };
                format!("the .glb has a {nth} chunk (glTF allows one): ignored")
            }),
            _ => {} // Unknown chunks are to be ignored (glTF 2.0 §4.4.3).
        }
        at = end;
    }
    if at < length {
        warnings.add("glb tail", || {
            format!("the .glb ends with {} bytes, too few for a chunk header (8): ignored", length - at)
        });
    }
    let json = json.ok_or_else(|| truncated("a .glb needs a JSON chunk after its 12-byte header".into()))?;
    Ok((json, bin))
}

pub(super) fn check_asset(root: &json::Root, warnings: &mut Warnings) -> Result<(), Refused> {
    let version = &root.asset.version;
    if !version.starts_with("2.") {
        return Err(unsupported(format!("glTF version {version} is not supported (only 2.x)")));
    }
    if let Some(ext) = root.extensions_required.iter().find(|e| !SUPPORTED_EXTENSIONS.contains(&e.as_str())) {
        return Err(unsupported(format!(
            "the file requires extension {ext}, which this loader does not support"
        )));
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

pub(super) fn load_buffers(
    root: &json::Root,
    files: &Files,
    mut bin: Option<Vec<u8>>,
) -> Result<Vec<Vec<u8>>, Refused> {
    let mut buffers = Vec::with_capacity(root.buffers.len());
    for (i, buffer) in root.buffers.iter().enumerate() {
        let declared = buffer.byte_length.0;
        if declared > MAX_FILE_BYTES {
            let message =
                format!("buffer {i} declares {declared} bytes, more than the {MAX_FILE_BYTES} accepted");
            return Err(Refused::new(GltfErrorKind::Limit, message));
        }
        let (data, origin) = match &buffer.uri {
            Some(uri) => (read_uri(uri, files, &format!("buffer {i}"))?, format!("'{}'", short(uri))),
            None if i == 0 => {
                let data = bin.take().ok_or("buffer 0 has no uri and the file has no BIN chunk")?;
                (data, "the BIN chunk".to_owned())
            }
            None => {
                return Err(
                    format!("buffer {i} has no uri (only buffer 0 may use the .glb's BIN chunk)").into()
                )
            }
        };
        if (data.len() as u64) < declared {
            return Err(format!(
                "buffer {i} ({origin}) has {} bytes, fewer than its byteLength {declared}",
                data.len()
            )
            .into());
        }
        buffers.push(data);
    }
    Ok(buffers)
}

/// The media type of a `data:` URI (`""` when it names none).
pub(super) fn data_uri_mime(uri: &str) -> Option<&str> {
    let rest = uri.strip_prefix("data:")?;
    let end = rest.find([';', ',']).unwrap_or(rest.len());
    Some(&rest[..end])
}

/// A URI for messages: data URIs are shortened to their start.
pub(super) fn short(uri: &str) -> String {
    if uri.starts_with("data:") && uri.len() > 40 {
        format!("{}…", &uri[..uri.char_indices().nth(37).map_or(uri.len(), |(i, _)| i)])
    } else {
        uri.to_owned()
    }
}

/// The bytes of a `data:…;base64,` URI or of a file relative to the glTF's folder.
pub(super) fn read_uri(uri: &str, files: &Files, what: &str) -> Result<Vec<u8>, Refused> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (_, payload) = rest
            .split_once(";base64,")
            .ok_or_else(|| unsupported(format!("{what}: only base64 data URIs are supported")))?;
        return decode_base64(payload)
            .ok_or_else(|| format!("{what}: the data URI is not valid base64").into());
    }
    let scheme = uri.split_once(':').map(|(s, _)| s).filter(|s| s.len() > 1 && !s.contains('/'));
    let named = format!("{what} '{uri}'");
    match scheme {
        Some("file") => match files {
            // An absolute path: the in-memory map is looked up by it as written.
            Files::Disk(_) => read_file(
                Path::new(&percent_decode(uri.trim_start_matches("file:").trim_start_matches("//"))),
                &named,
            ),
            Files::Memory(_) => files.read(&percent_decode(uri.trim_start_matches("file:")), &named),
        },
        Some(s) => {
            Err(unsupported(format!("{what}: '{s}:' URIs are not supported (only files and data: URIs)")))
        }
        None => files.read(&percent_decode(uri), &named),
    }
}

/// Undoes %XX escapes (as in `my%20scene.bin`); anything malformed is kept as it is.
pub(super) fn percent_decode(s: &str) -> String {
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
pub(super) fn decode_base64(text: &str) -> Option<Vec<u8>> {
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
