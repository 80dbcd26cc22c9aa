//! Lambertian albedo at a surface point: interpolated vertex albedo times the base-colour
//! texture, decoded to linear and filtered bilinearly with REPEAT wrapping.
//!
//! Written here on purpose rather than borrowed from the renderer (its atlas, its
//! sampler, its upload code): the truth must not share the code it judges, or a bug there
//! would be in both and cancel out of every comparison.
use crate::scene::{Mesh, Texture, NO_TEXTURE};
use glam::{Vec2, Vec3};

/// The sRGB decoding function (IEC 61966-2-1), from an 8-bit code to linear [0, 1].
pub(super) fn srgb_decode(code: u8) -> f32 {
    let c = code as f32 / 255.0;
    if c <= 0.040_45 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// A base-colour texture with every texel decoded to linear RGB (alpha is not used: the
/// raster multiplies by `.rgb` only).
pub(super) struct LinearTexture {
    width: u32,
    height: u32,
    texels: Vec<Vec3>,
}

impl LinearTexture {
    pub(super) fn new(texture: &Texture) -> LinearTexture {
        let decode: Vec<f32> = (0..=255u8).map(srgb_decode).collect();
        let texels = texture
            .rgba
            .chunks_exact(4)
            .map(|t| Vec3::new(decode[t[0] as usize], decode[t[1] as usize], decode[t[2] as usize]))
            .collect::<Vec<_>>();
        assert_eq!(
            texels.len(),
            (texture.width * texture.height) as usize,
            "texture {:?} size",
            texture.name
        );
        LinearTexture { width: texture.width, height: texture.height, texels }
    }

    /// The texel at integer coordinates, wrapped (REPEAT) into the image.
    fn texel(&self, x: i64, y: i64) -> Vec3 {
        let (x, y) = (x.rem_euclid(self.width as i64), y.rem_euclid(self.height as i64));
        self.texels[(y * self.width as i64 + x) as usize]
    }

    /// Bilinear filtering of the linear texels at `uv` with REPEAT wrapping. uv (0, 0) is
    /// the top-left corner of the first texel of the first row (glTF), so texel (i, j) has
    /// its centre at ((i + ½)/w, (j + ½)/h); between centres the four nearest blend, across
    /// an edge with the texels of the opposite edge.
    pub(super) fn sample(&self, uv: Vec2) -> Vec3 {
        let wrapped = uv - uv.floor();
        let x = wrapped.x * self.width as f32 - 0.5;
        let y = wrapped.y * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (i, j) = (x0 as i64, y0 as i64);
        let top = self.texel(i, j).lerp(self.texel(i + 1, j), fx);
        let bottom = self.texel(i, j + 1).lerp(self.texel(i + 1, j + 1), fx);
        top.lerp(bottom, fy)
    }
}

/// Every vertex's albedo, uv and texture, and the decoded textures.
pub(super) struct Materials {
    albedo: Vec<Vec3>,
    uvs: Vec<Vec2>,
    texture: Vec<u32>,
    textures: Vec<LinearTexture>,
}

impl Materials {
    pub(super) fn new(mesh: &Mesh, textures: &[Texture]) -> Materials {
        assert_eq!(mesh.albedo.len(), mesh.vertex_count(), "one albedo per vertex");
        for &t in mesh.texture.iter().filter(|&&t| t != NO_TEXTURE) {
            assert!((t as usize) < textures.len(), "texture index {t} with {} textures", textures.len());
            assert_eq!(mesh.uvs.len(), mesh.vertex_count(), "a textured mesh has one uv per vertex");
        }
        Materials {
            albedo: mesh.albedo.clone(),
            uvs: mesh.uvs.clone(),
            texture: mesh.texture.clone(),
            textures: textures.iter().map(LinearTexture::new).collect(),
        }
    }

    /// The diffuse reflectance at barycentric `bary` of the triangle with `corners`. The
    /// texture is the first corner's: the raster passes the index `flat`, and Vulkan's
    /// provoking vertex is a triangle's first.
    pub(super) fn albedo(&self, corners: [u32; 3], bary: Vec3) -> Vec3 {
        let [a, b, c] = corners.map(|v| v as usize);
        let base = self.albedo[a] * bary.x + self.albedo[b] * bary.y + self.albedo[c] * bary.z;
        match self.texture.get(a) {
            Some(&t) if t != NO_TEXTURE => {
                let uv = self.uvs[a] * bary.x + self.uvs[b] * bary.y + self.uvs[c] * bary.z;
                base * self.textures[t as usize].sample(uv)
            }
            _ => base,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2 × 2: red, green / blue, white, in sRGB codes; (x, y) from the top left.
    fn checker() -> Texture {
        let rgba = [[255, 0, 0, 255], [0, 255, 0, 255], [0, 0, 255, 255], [128, 128, 128, 255]];
        Texture { name: "checker".into(), width: 2, height: 2, rgba: rgba.concat() }
    }

    fn assert_close(got: Vec3, want: Vec3) {
        assert!((got - want).abs().max_element() < 1e-5, "{got} != {want}");
    }

    #[test]
    fn srgb_decoding_matches_the_standard() {
        assert_eq!(srgb_decode(0), 0.0);
        assert_eq!(srgb_decode(255), 1.0);
        assert!((srgb_decode(128) - 0.215_861).abs() < 1e-6);
        assert!((srgb_decode(10) - 10.0 / 255.0 / 12.92).abs() < 1e-9); // linear segment
    }

    #[test]
    fn texel_centres_give_the_decoded_texels() {
        let t = LinearTexture::new(&checker());
        let grey = Vec3::splat(srgb_decode(128));
        assert_close(t.sample(Vec2::new(0.25, 0.25)), Vec3::X);
        assert_close(t.sample(Vec2::new(0.75, 0.25)), Vec3::Y);
        assert_close(t.sample(Vec2::new(0.25, 0.75)), Vec3::Z);
        assert_close(t.sample(Vec2::new(0.75, 0.75)), grey);
    }

    #[test]
    fn between_centres_the_linear_values_blend() {
        let t = LinearTexture::new(&checker());
        let grey = Vec3::splat(srgb_decode(128));
        // Halfway between red and green (linear, not sRGB, values average).
        assert_close(t.sample(Vec2::new(0.5, 0.25)), Vec3::new(0.5, 0.5, 0.0));
        // A quarter of the way from red to green.
        assert_close(t.sample(Vec2::new(0.375, 0.25)), Vec3::new(0.75, 0.25, 0.0));
        // The middle of all four.
        assert_close(t.sample(Vec2::splat(0.5)), (Vec3::X + Vec3::Y + Vec3::Z + grey) / 4.0);
    }

    #[test]
    fn repeat_wraps_across_edges_and_whole_periods() {
        let t = LinearTexture::new(&checker());
        // uv.x = 0 lies between the last column and the first: green and red blend.
        assert_close(t.sample(Vec2::new(0.0, 0.25)), Vec3::new(0.5, 0.5, 0.0));
        // uv.y = 1 between the bottom row and the top row: red and blue.
        assert_close(t.sample(Vec2::new(0.25, 1.0)), Vec3::new(0.5, 0.0, 0.5));
        for shift in [Vec2::new(1.0, 0.0), Vec2::new(-3.0, 2.0), Vec2::new(7.0, -5.0)] {
            for uv in [Vec2::new(0.25, 0.25), Vec2::new(0.6, 0.1), Vec2::new(0.9, 0.8)] {
                assert_close(t.sample(uv + shift), t.sample(uv));
            }
        }
    }

    #[test]
    fn albedo_multiplies_interpolated_colour_by_the_texture() {
        let mesh = Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            normals: vec![Vec3::Z; 3],
            albedo: vec![Vec3::splat(0.5), Vec3::ONE, Vec3::ONE],
            indices: vec![0, 1, 2],
            uvs: vec![Vec2::new(0.25, 0.25), Vec2::new(0.75, 0.25), Vec2::new(0.25, 0.75)],
            texture: vec![0; 3],
        };
        let materials = Materials::new(&mesh, &[checker()]);
        // At the first corner: its albedo 0.5 times red.
        assert_close(materials.albedo([0, 1, 2], Vec3::X), Vec3::new(0.5, 0.0, 0.0));
        // Halfway along the first edge: albedo 0.75, texture red/green blend.
        let mid = materials.albedo([0, 1, 2], Vec3::new(0.5, 0.5, 0.0));
        assert_close(mid, Vec3::new(0.5, 0.5, 0.0) * 0.75);
        // Without a texture the vertex colour alone.
        let plain = Materials { texture: vec![NO_TEXTURE; 3], ..Materials::new(&mesh, &[checker()]) };
        assert_close(plain.albedo([0, 1, 2], Vec3::new(0.5, 0.5, 0.0)), Vec3::splat(0.75));
    }
}
