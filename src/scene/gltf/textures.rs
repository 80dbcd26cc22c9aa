//! Materials and base-colour textures.

use glam::{Vec2, Vec3};
use gltf::json;
use json::validation::Checked;

use super::accessor::{to_f32, Expect};
use super::container::data_uri_mime;
use super::container::{read_uri, short};
use super::nodes::{Loader, Primitive};
use super::Refused;
use super::MAX_TEXTURE_SIDE;
use crate::scene::Texture;

impl Loader<'_> {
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

    /// Decodes the texture (once per image) and gives the primitive its uvs.
    pub(super) fn add_texture(
        &mut self,
        prim: &mut Primitive,
        texture: usize,
        set: u32,
        uvs: Option<usize>,
        what: &str,
    ) -> Result<(), Refused> {
        let Some(slot) = self.texture_slot(texture)? else { return Ok(()) };
        let Some(uvs) = uvs else {
            self.warnings
                .add("no uvs", || format!("{what} has a texture but no TEXCOORD_{set}: drawn without it"));
            return Ok(());
        };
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

    /// The scene texture for a glTF texture, decoding its image the first time.
    fn texture_slot(&mut self, texture: usize) -> Result<Option<u32>, Refused> {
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
    fn decode_image(&self, index: usize) -> Result<Result<Texture, String>, Refused> {
        let image = self.root().images.get(index).ok_or_else(|| format!("image {index} does not exist"))?;
        let label = format!("image {index}");
        let bytes = match (&image.buffer_view, &image.uri) {
            (Some(view), _) => self.src.view_bytes(view.value())?.to_vec(),
            (None, Some(uri)) => match read_uri(uri, self.src.files, &label) {
                Ok(bytes) => bytes,
                Err(e) => return Ok(Err(e.to_string())),
            },
            (None, None) => return Err(format!("{label} has neither a uri nor a bufferView").into()),
        };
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
        let name =
            image.name.clone().or_else(|| image.uri.as_deref().map(short)).unwrap_or_else(|| label.clone());
        Ok(decode_rgba(&bytes)
            .map(|(width, height, rgba)| Texture { name, width, height, rgba })
            .map_err(|e| format!("cannot decode {label}: {e}")))
    }
}

/// Decodes PNG (and JPEG where the `image` crate has it) into RGBA8, as stored: glTF
/// base-colour images are sRGB-encoded and so is [`Texture::rgba`].
fn decode_rgba(bytes: &[u8]) -> Result<(u32, u32, Vec<u8>), Refused> {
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
