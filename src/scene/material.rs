//! Surface properties at any point of a triangle, not only at its vertices: what a ray
//! that lands somewhere on the mesh needs (the surface wave's bounces).
//!
//! The albedo there is what the final raster would shade that point with: the
//! vertices' albedo interpolated, times the base-colour texture sampled as the shader
//! samples its atlas (sRGB decoded to linear first, bilinear, glTF's REPEAT wrapping).
use super::{Mesh, Texture, NO_TEXTURE};
use glam::{Vec2, Vec3};

/// A base-colour texture decoded to linear RGB, for sampling on the CPU.
struct LinearTexture {
    width: usize,
    height: usize,
    texels: Vec<Vec3>,
}

/// The sRGB electro-optical transfer function (IEC 61966-2-1), as R8G8B8A8_SRGB decodes.
pub fn srgb_to_linear(encoded: u8) -> f32 {
    let c = f32::from(encoded) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Its inverse, rounded to the nearest code: what a linear value is stored as.
pub fn linear_to_srgb(linear: f32) -> u8 {
    let c = if linear <= 0.0031308 { linear * 12.92 } else { 1.055 * linear.powf(1.0 / 2.4) - 0.055 };
    (c * 255.0).round().clamp(0.0, 255.0) as u8
}

impl LinearTexture {
    fn new(t: &Texture) -> Self {
        let texels = t
            .rgba
            .chunks_exact(4)
            .map(|p| Vec3::new(srgb_to_linear(p[0]), srgb_to_linear(p[1]), srgb_to_linear(p[2])))
            .collect();
        LinearTexture { width: t.width as usize, height: t.height as usize, texels }
    }

    fn texel(&self, x: i64, y: i64) -> Vec3 {
        let (x, y) = (x.rem_euclid(self.width as i64) as usize, y.rem_euclid(self.height as i64) as usize);
        self.texels[y * self.width + x]
    }

    /// Bilinear between the four texel centres around `uv`, wrapping at the edges.
    fn sample(&self, uv: Vec2) -> Vec3 {
        let wrapped = uv - uv.floor();
        let px = wrapped.x * self.width as f32 - 0.5;
        let py = wrapped.y * self.height as f32 - 0.5;
        let (x0, y0) = (px.floor(), py.floor());
        let (fx, fy) = (px - x0, py - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let top = self.texel(x0, y0).lerp(self.texel(x0 + 1, y0), fx);
        let bottom = self.texel(x0, y0 + 1).lerp(self.texel(x0 + 1, y0 + 1), fx);
        top.lerp(bottom, fy)
    }
}

/// The scene's textures, decoded once, and the lookup of albedo on a triangle.
pub struct Materials {
    textures: Vec<LinearTexture>,
}

impl Materials {
    pub fn new(textures: &[Texture]) -> Self {
        Materials { textures: textures.iter().map(LinearTexture::new).collect() }
    }

    /// The albedo at barycentric coordinates `bary` (weights of the triangle's three
    /// corners, in index order) of triangle `t`. A triangle takes its first corner's
    /// texture, as the raster's flat-interpolated texture index does.
    pub fn albedo(&self, mesh: &Mesh, t: usize, bary: Vec3) -> Vec3 {
        let corners = mesh.triangle(t).map(|i| i as usize);
        let mix = |f: &dyn Fn(usize) -> Vec3| {
            f(corners[0]) * bary.x + f(corners[1]) * bary.y + f(corners[2]) * bary.z
        };
        let albedo = mix(&|i| mesh.albedo[i]);
        let texture = mesh.texture.get(corners[0]).copied().unwrap_or(NO_TEXTURE);
        match self.textures.get(texture as usize) {
            Some(tex) if !mesh.uvs.is_empty() => {
                let uv = mix(&|i| mesh.uvs[i].extend(0.0));
                albedo * tex.sample(uv.truncate())
            }
            _ => albedo,
        }
    }
}

/// Barycentric coordinates of `p` (on or near the triangle's plane) in triangle `t`.
pub fn barycentric(mesh: &Mesh, t: usize, p: Vec3) -> Vec3 {
    let [a, b, c] = mesh.triangle(t).map(|i| mesh.positions[i as usize]);
    let (e1, e2, ep) = (b - a, c - a, p - a);
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (dp1, dp2) = (ep.dot(e1), ep.dot(e2));
    let det = d11 * d22 - d12 * d12;
    if det.abs() <= f32::MIN_POSITIVE {
        return Vec3::splat(1.0 / 3.0); // degenerate: no direction is better than another
    }
    let v = (d22 * dp1 - d12 * dp2) / det;
    let w = (d11 * dp2 - d12 * dp1) / det;
    Vec3::new(1.0 - v - w, v, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker() -> Texture {
        // 2×2: black, white / white, black (sRGB 0 and 255 decode to 0 and 1).
        let (k, w) = ([0, 0, 0, 255], [255, 255, 255, 255]);
        Texture { name: "checker".into(), width: 2, height: 2, rgba: [k, w, w, k].concat() }
    }

    fn textured_triangle() -> Mesh {
        Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            normals: vec![Vec3::Z; 3],
            albedo: vec![Vec3::new(1.0, 0.5, 0.25); 3],
            indices: vec![0, 1, 2],
            uvs: vec![Vec2::ZERO, Vec2::X, Vec2::Y],
            texture: vec![0; 3],
        }
    }

    #[test]
    fn srgb_decoding_matches_the_standard_at_known_points() {
        assert_eq!(srgb_to_linear(0), 0.0);
        assert_eq!(srgb_to_linear(255), 1.0);
        assert!((srgb_to_linear(188) - 0.5029).abs() < 1e-3);
        assert!((srgb_to_linear(10) - 10.0 / 255.0 / 12.92).abs() < 1e-7, "linear segment");
    }

    #[test]
    fn texel_centres_give_their_texel_and_midpoints_blend_them() {
        let tex = LinearTexture::new(&checker());
        assert_eq!(tex.sample(Vec2::new(0.25, 0.25)), Vec3::ZERO);
        assert_eq!(tex.sample(Vec2::new(0.75, 0.25)), Vec3::ONE);
        assert!((tex.sample(Vec2::new(0.5, 0.25)) - Vec3::splat(0.5)).abs().max_element() < 1e-6);
        // REPEAT: one period over is the same texel.
        assert_eq!(tex.sample(Vec2::new(1.25, -0.75)), Vec3::ZERO);
    }

    #[test]
    fn albedo_is_the_vertex_colour_times_the_texture_at_the_interpolated_uv() {
        let (mesh, materials) = (textured_triangle(), Materials::new(&[checker()]));
        // uv = (0.75, 0.25) is a white texel's centre.
        let p = Vec3::new(0.75, 0.25, 0.0);
        let bary = barycentric(&mesh, 0, p);
        assert!((bary - Vec3::new(0.0, 0.75, 0.25)).abs().max_element() < 1e-6, "{bary}");
        assert!((materials.albedo(&mesh, 0, bary) - Vec3::new(1.0, 0.5, 0.25)).abs().max_element() < 1e-6);
        let plain = Mesh { texture: vec![NO_TEXTURE; 3], ..textured_triangle() };
        assert_eq!(materials.albedo(&plain, 0, Vec3::new(0.2, 0.3, 0.5)), Vec3::new(1.0, 0.5, 0.25));
    }
}
