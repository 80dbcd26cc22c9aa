//! Materials and base-colour textures.
//!
//! The walk only gives each primitive that can sample its texture (it has the texture's
//! TEXCOORD set) a slot per distinct image source, a URI or a bufferView however many
//! images and textures name it; [`Loader::decode_textures`] then reads every slot's size
//! from its image's header and refuses a file whose textures would take more than
//! [`MAX_TEXTURE_BYTES`] before it decodes any, and decodes each source once.

use std::borrow::Cow;
use std::collections::HashMap;

use glam::{Vec2, Vec3};
use gltf::json;
use json::validation::Checked;

use super::accessor::{to_f32, Expect, Source};
use super::container::data_uri_mime;
use super::container::{read_uri, short};
use super::nodes::{Loader, Primitive};
use super::{GltfErrorKind, Refused};
use super::{MAX_TEXTURE_BYTES, MAX_TEXTURE_SIDE};
use crate::scene::{Texture, NO_TEXTURE};

/// The index `gltf::json` gives a texture without a `source` (glTF allows one where an
/// extension supplies the image).
pub(super) const NO_SOURCE: usize = u32::MAX as usize;

/// Where an image's bytes come from: what is decoded once, whichever images name it.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub(super) enum ImageSource<'a> {
    View(usize),
    Uri(&'a str),
}

/// The distinct image sources the walk found, each with the first image that names it;
/// a source's position is the slot primitives carry until the textures are decoded.
#[derive(Default)]
pub(super) struct PendingImages<'a> {
    /// Looked up first, for every primitive: a data URI may be megabytes long, and is
    /// hashed only once per image.
    by_image: HashMap<usize, u32>,
    by_source: HashMap<ImageSource<'a>, u32>,
    images: Vec<usize>,
}

impl<'a> PendingImages<'a> {
    fn known(&self, image: usize) -> Option<u32> {
        self.by_image.get(&image).copied()
    }

    fn add(&mut self, image: usize, source: ImageSource<'a>) -> u32 {
        let next = self.images.len() as u32;
        let slot = *self.by_source.entry(source).or_insert(next);
        if slot == next {
            self.images.push(image);
        }
        self.by_image.insert(image, slot);
        slot
    }
}

/// An image's size in texels, read from its header.
#[derive(Clone, Copy)]
struct Size {
    image: usize,
    width: u32,
    height: u32,
}

impl Size {
    /// Bytes once decoded (RGBA8).
    fn bytes(self) -> u64 {
        4 * self.width as u64 * self.height as u64
    }
}

impl<'a> Loader<'a> {
    /// The base colour factor (linear RGB) and the base-colour texture with its TEXCOORD
    /// set. `None` is glTF's default material: white.
    pub(super) fn material(&mut self, index: Option<usize>) -> Result<(Vec3, Option<(usize, u32)>), Refused> {
        let Some(index) = index else { return Ok((Vec3::ONE, None)) };
        let material =
            self.root().materials.get(index).ok_or_else(|| format!("material {index} does not exist"))?;
        if matches!(material.alpha_mode, Checked::Valid(m) if m != json::material::AlphaMode::Opaque) {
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

    /// Gives the primitive its uvs and its texture's slot (decoded after the walk).
    pub(super) fn add_texture(
        &mut self,
        prim: &mut Primitive,
        texture: usize,
        set: u32,
        uvs: Option<usize>,
        what: &str,
    ) -> Result<(), Refused> {
        // Without its TEXCOORD set nothing samples the texture, so it is not decoded.
        let Some(uvs) = uvs else {
            self.warnings
                .add("no uvs", || format!("{what} has a texture but no TEXCOORD_{set}: drawn without it"));
            return Ok(());
        };
        let Some(slot) = self.texture_slot(texture)? else { return Ok(()) };
        let label = format!("TEXCOORD_{set} of {what}");
        let n = prim.positions.len();
        let (flat, _) = self.src.read(uvs, &label, &[2], Expect::Exactly(n), to_f32)?;
        let bad = flat.iter().filter(|v| !v.is_finite()).count();
        if bad > 0 {
            self.warnings.add("uv finite", || {
                format!("{label}: {bad} of its values are not finite (glTF forbids it): 0 is used instead")
            });
        }
        let finite = |v: f32| if v.is_finite() { v } else { 0.0 };
        prim.uvs = Some(flat.chunks_exact(2).map(|c| Vec2::new(finite(c[0]), finite(c[1]))).collect());
        prim.texture = slot;
        Ok(())
    }

    /// The slot of a glTF texture's image source (`None`: the texture has no source).
    fn texture_slot(&mut self, texture: usize) -> Result<Option<u32>, Refused> {
        let root = self.root();
        let tex = root.textures.get(texture).ok_or_else(|| format!("texture {texture} does not exist"))?;
        let index = tex.source.value();
        if index == NO_SOURCE {
            return Ok(None); // Warned about where the document is checked.
        }
        if let Some(slot) = self.pending.known(index) {
            return Ok(Some(slot));
        }
        let image = root.images.get(index).ok_or_else(|| format!("image {index} does not exist"))?;
        let source = match (&image.buffer_view, &image.uri) {
            (Some(view), _) => ImageSource::View(view.value()),
            (None, Some(uri)) => ImageSource::Uri(uri),
            (None, None) => return Err(format!("image {index} has neither a uri nor a bufferView").into()),
        };
        Ok(Some(self.pending.add(index, source)))
    }

    /// Decodes every image source a primitive samples, once each, after checking their
    /// total size; primitives whose image cannot be used are drawn without it.
    pub(super) fn decode_textures(&mut self) -> Result<(), Refused> {
        let images = std::mem::take(&mut self.pending).images;
        let mut sizes = Vec::with_capacity(images.len());
        for &image in &images {
            sizes.push(self.usable_size(image)?);
        }
        check_texture_bytes(&sizes)?;
        let mut remap = vec![NO_TEXTURE; images.len()];
        for (slot, size) in sizes.iter().enumerate() {
            let Some(size) = size else { continue };
            if let Some(texture) = self.decode_image(size.image)? {
                self.textures.push(texture);
                remap[slot] = self.textures.len() as u32 - 1;
            }
        }
        for t in self.mesh.texture.iter_mut().filter(|t| **t != NO_TEXTURE) {
            *t = remap[*t as usize];
        }
        Ok(())
    }

    /// The size its header gives an image, or `None` (with a warning) when it cannot be
    /// read or is too large to decode.
    fn usable_size(&mut self, image: usize) -> Result<Option<Size>, Refused> {
        let label = format!("image {image}");
        let size = match self.image_bytes(image)? {
            Ok(bytes) => dimensions(&bytes).map_err(|e| format!("cannot decode {label}: {e}")),
            Err(e) => Err(e),
        };
        let size = size.and_then(|(width, height)| {
            if width.max(height) <= MAX_TEXTURE_SIDE {
                return Ok(Size { image, width, height });
            }
            Err(format!(
                "cannot decode {label}: it is {width} × {height} pixels, more than the {MAX_TEXTURE_SIDE} a side \
                 the loader decodes (MAX_TEXTURE_SIDE)"
            ))
        });
        match size {
            Ok(size) => Ok(Some(size)),
            Err(why) => {
                self.image_unusable(why);
                Ok(None)
            }
        }
    }

    fn image_unusable(&mut self, why: String) {
        self.warnings.add("image", || format!("{why}: drawn with the base colour factor only"));
    }

    /// The bytes of an image: borrowed from its bufferView, or read from its URI. The
    /// outer error is a broken file; the inner one an image we cannot use.
    fn image_bytes(&self, index: usize) -> Result<Result<Cow<'a, [u8]>, String>, Refused> {
        let image = self.root().images.get(index).ok_or_else(|| format!("image {index} does not exist"))?;
        let src: &'a Source<'a> = self.src; // so that a view's bytes outlive `self`
        Ok(match (&image.buffer_view, &image.uri) {
            (Some(view), _) => Ok(Cow::Borrowed(src.view_bytes(view.value())?)),
            (None, Some(uri)) => {
                read_uri(uri, src.files, &format!("image {index}")).map(Cow::Owned).map_err(|e| e.to_string())
            }
            (None, None) => return Err(format!("image {index} has neither a uri nor a bufferView").into()),
        })
    }

    /// Decodes an image into a texture; `None` (with a warning) when it cannot be.
    fn decode_image(&mut self, index: usize) -> Result<Option<Texture>, Refused> {
        let bytes = match self.image_bytes(index)? {
            Ok(bytes) => bytes,
            Err(e) => {
                self.image_unusable(e);
                return Ok(None);
            }
        };
        let image = &self.root().images[index];
        let label = format!("image {index}");
        self.check_mime(image, &label, &bytes);
        let name =
            image.name.clone().or_else(|| image.uri.as_deref().map(short)).unwrap_or_else(|| label.clone());
        match decode_rgba(&bytes) {
            Ok((width, height, rgba)) => Ok(Some(Texture { name, width, height, rgba })),
            Err(e) => {
                self.image_unusable(format!("cannot decode {label}: {e}"));
                Ok(None)
            }
        }
    }

    /// Warns where an image's declared type is not its data's.
    fn check_mime(&self, image: &json::Image, label: &str, bytes: &[u8]) {
        let declared = image.mime_type.as_ref().map(|m| m.0.as_str());
        let declared = declared.or_else(|| image.uri.as_deref().and_then(data_uri_mime));
        let actual = match bytes.get(..4) {
            Some(b"\x89PNG") => Some("image/png"),
            Some([0xFF, 0xD8, 0xFF, _]) => Some("image/jpeg"),
            _ => None,
        };
        if let (Some(declared), Some(actual)) = (declared, actual) {
            if declared != actual && matches!(declared, "image/png" | "image/jpeg") {
                self.src.notes.borrow_mut().add("image mime mismatch", || {
                    format!("{label} is declared {declared} but its data is {actual}: read as what it is")
                });
            }
        }
    }
}

/// Refuses textures that would take more than [`MAX_TEXTURE_BYTES`] decoded in all.
fn check_texture_bytes(sizes: &[Option<Size>]) -> Result<(), Refused> {
    let sizes: Vec<Size> = sizes.iter().flatten().copied().collect();
    let total: u64 = sizes.iter().map(|s| s.bytes()).sum();
    if total <= MAX_TEXTURE_BYTES {
        return Ok(());
    }
    // `rev`: the first of the largest, which `max_by_key` would give last.
    let Some(largest) = sizes.iter().rev().max_by_key(|s| s.bytes()) else { return Ok(()) };
    let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
    let message = format!(
        "the scene's {} base-colour textures take {:.2} GiB decoded ({total} bytes of RGBA8; the largest, image \
         {}, is {} × {}), more than the {} GiB the loader accepts in all (MAX_TEXTURE_BYTES): downscale the textures \
         (4096 × 4096 is 64 MiB each) or let materials share images",
        sizes.len(),
        gib(total),
        largest.image,
        largest.width,
        largest.height,
        gib(MAX_TEXTURE_BYTES)
    );
    Err(Refused::new(GltfErrorKind::Limit, message))
}

/// An image's width and height from its header, without decoding it.
fn dimensions(bytes: &[u8]) -> Result<(u32, u32), String> {
    let reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| e.to_string())?;
    reader.into_dimensions().map_err(|e| e.to_string())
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
    // `into_`, not `to_`: an RGBA8 image is kept as decoded rather than copied.
    let rgba = reader.decode().map_err(|e| e.to_string())?.into_rgba8();
    Ok((rgba.width(), rgba.height(), rgba.into_raw()))
}
