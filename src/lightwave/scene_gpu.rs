//! The scene on the GPU: structure-of-arrays vertex buffers (one `vec4` per vertex and
//! attribute, so neighbouring threads load neighbouring 16 bytes), indices, the object
//! each vertex belongs to, and the base-colour textures packed into one atlas.
use crate::gpu::image::Sampler;
use crate::gpu::{
    readback, vk, Buffer, BufferDesc, Gpu, GpuResult, Image, ImageDesc, MemoryKind, MemoryLocation,
};
use crate::scene::material::{linear_to_srgb, srgb_to_linear};
use crate::scene::{Scene, Texture, NO_TEXTURE};
use glam::Vec3;

pub struct SceneBuffers {
    pub positions: Buffer,
    pub normals: Buffer,
    pub albedo: Buffer,
    /// xy = uv, z = texture index or -1.
    pub texcoords: Buffer,
    pub object_of_vertex: Buffer,
    pub indices: Buffer,
    pub index_count: u32,
    pub vertex_count: u32,
    pub object_count: u32,
}

/// The scene's buffers, in the order [`SceneBuffers::upload`] creates them: the one
/// description the upload and the memory estimate both use.
pub fn scene_buffer_plan(scene: &Scene) -> [BufferDesc<'static>; 6] {
    let vertices = scene.mesh.vertex_count() as u64;
    let ssbo = vk::BufferUsageFlags::STORAGE_BUFFER;
    let buffer = |name, size, usage| BufferDesc {
        name,
        kind: MemoryKind::SceneBuffer,
        size,
        usage,
        location: MemoryLocation::GpuOnly,
    };
    [
        buffer("scene positions", vertices * 16, ssbo),
        buffer("scene normals", vertices * 16, ssbo),
        buffer("scene albedo", vertices * 16, ssbo),
        buffer("scene texcoords", vertices * 16, ssbo),
        buffer("scene object ids", vertices * 4, ssbo),
        buffer("scene indices", scene.mesh.indices.len() as u64 * 4, vk::BufferUsageFlags::INDEX_BUFFER),
    ]
}

impl SceneBuffers {
    pub fn upload(gpu: &Gpu, scene: &Scene) -> GpuResult<SceneBuffers> {
        let mesh = &scene.mesh;
        let vec4s = |v: &[Vec3]| -> Vec<[f32; 4]> { v.iter().map(|p| p.extend(0.0).to_array()).collect() };
        let [positions, normals, albedo, texcoords_desc, ids, indices] = scene_buffer_plan(scene);
        let upload = |desc: BufferDesc, data: &[u8]| {
            debug_assert_eq!(desc.size, data.len() as u64, "{}: the plan's size", desc.name);
            Buffer::with_data(gpu, &desc, data)
        };
        Ok(SceneBuffers {
            positions: upload(positions, bytemuck::cast_slice(&vec4s(&mesh.positions)))?,
            normals: upload(normals, bytemuck::cast_slice(&vec4s(&mesh.normals)))?,
            albedo: upload(albedo, bytemuck::cast_slice(&vec4s(&mesh.albedo)))?,
            texcoords: upload(texcoords_desc, bytemuck::cast_slice(&texcoords(scene)))?,
            object_of_vertex: upload(ids, bytemuck::cast_slice(&object_of_vertex(scene)))?,
            indices: upload(indices, bytemuck::cast_slice(&mesh.indices))?,
            index_count: mesh.indices.len() as u32,
            vertex_count: mesh.vertex_count() as u32,
            object_count: scene.objects.len().max(1) as u32,
        })
    }
}

fn texcoords(scene: &Scene) -> Vec<[f32; 4]> {
    let mesh = &scene.mesh;
    (0..mesh.vertex_count())
        .map(|v| {
            let uv = mesh.uvs.get(v).copied().unwrap_or_default();
            let t = mesh.texture.get(v).copied().unwrap_or(NO_TEXTURE);
            let index = if t == NO_TEXTURE || t as usize >= scene.textures.len() { -1.0 } else { t as f32 };
            [uv.x, uv.y, index, 0.0]
        })
        .collect()
}

/// Each vertex's object index; vertices outside every object use object 0's transform
/// (a scene without objects has one implicit identity object).
fn object_of_vertex(scene: &Scene) -> Vec<u32> {
    let mut ids = vec![0u32; scene.mesh.vertex_count()];
    for (i, o) in scene.objects.iter().enumerate() {
        ids[o.first_vertex..o.first_vertex + o.vertex_count].fill(i as u32);
    }
    ids
}

/// Padding around each texture in the atlas, so bilinear filtering never reads a
/// neighbour's texels.
const ATLAS_PADDING: u32 = 2;

/// Where each texture sits in the atlas: (x, y) in texels, every texture at
/// 1/2^`shrink` of its size (at least a texel a side).
#[derive(Clone, Debug, PartialEq)]
pub struct AtlasLayout {
    pub width: u32,
    pub height: u32,
    pub offsets: Vec<(u32, u32)>,
    pub shrink: u32,
}

impl AtlasLayout {
    /// A texture's size in the atlas: 1/2^shrink of its own, rounded up, so that a last
    /// partial block keeps its texel and the texture is not stretched.
    pub fn size_of(&self, t: &Texture) -> (u32, u32) {
        shrunk_size(t, self.shrink)
    }
}

/// Shelf packing: textures left to right in rows, a new row when one is full. All
/// textures share one sampler and one binding this way: lavapipe (like other drivers)
/// cannot index an array of textures with a per-fragment value. The atlas is one image,
/// at most `max` a side: where the textures at their size would pass that (twelve
/// 2048² textures already take 8,208 rows), every texture is halved until they fit,
/// rather than losing the rows past the limit and, with them, every texture's place.
pub fn pack_atlas(textures: &[Texture], max: u32) -> AtlasLayout {
    let fits = |l: &AtlasLayout| l.width <= max && l.height <= max;
    (0..u32::BITS).map(|shrink| pack_shelves(textures, max, shrink)).find(fits).unwrap_or_else(|| {
        // Even at one texel each (five with their padding) they pass the side: over 2.6
        // million distinct images at 8192, which only a file made for it holds. The last
        // try, clipped by the image: those textures' colours are wrong, nothing worse.
        pack_shelves(textures, max, u32::BITS - 1)
    })
}

fn pack_shelves(textures: &[Texture], max_width: u32, shrink: u32) -> AtlasLayout {
    let mut layout = AtlasLayout { width: 1, height: 1, offsets: Vec::with_capacity(textures.len()), shrink };
    let (mut x, mut y, mut row_height) = (0u32, 0u32, 0u32);
    for t in textures {
        let (tw, th) = layout.size_of(t);
        let (w, h) = (tw + 2 * ATLAS_PADDING, th + 2 * ATLAS_PADDING);
        if x > 0 && x + w > max_width {
            (x, y, row_height) = (0, y + row_height, 0);
        }
        layout.offsets.push((x + ATLAS_PADDING, y + ATLAS_PADDING));
        (x, row_height, layout.width) = (x + w, row_height.max(h), layout.width.max(x + w));
    }
    layout.height = (y + row_height).max(1);
    layout
}

/// The texels of the atlas: each texture copied in at the layout's size (each texel the
/// mean of the block of 2^shrink × 2^shrink it stands for, taken in linear light), its
/// border texels repeated into the padding.
fn atlas_texels(textures: &[Texture], layout: &AtlasLayout) -> Vec<u8> {
    let mut out = vec![255u8; (layout.width * layout.height * 4) as usize];
    for (t, &(ox, oy)) in textures.iter().zip(&layout.offsets) {
        let (w, h) = layout.size_of(t);
        let shrunk = if layout.shrink == 0 { t.rgba.clone() } else { shrink_texture(t, layout.shrink) };
        let p = ATLAS_PADDING as i64;
        for y in -p..h as i64 + p {
            for x in -p..w as i64 + p {
                let (sx, sy) = (x.clamp(0, w as i64 - 1) as u32, y.clamp(0, h as i64 - 1) as u32);
                let src = ((sy * w + sx) * 4) as usize;
                let (dx, dy) = ((ox as i64 + x) as u32, (oy as i64 + y) as u32);
                let dst = ((dy * layout.width + dx) * 4) as usize;
                out[dst..dst + 4].copy_from_slice(&shrunk[src..src + 4]);
            }
        }
    }
    out
}

/// `t`'s size at 1/2^`shrink`, rounded up.
fn shrunk_size(t: &Texture, shrink: u32) -> (u32, u32) {
    let side = |s: u32| (u64::from(s).div_ceil(1 << shrink) as u32).max(1);
    (side(t.width), side(t.height))
}

/// `t` at 1/2^`shrink` of its size: each texel the mean of its block of the original (the
/// last blocks of a side that 2^shrink does not divide are partial), in linear light for
/// the colour (the texels are sRGB-encoded) and as stored for alpha.
fn shrink_texture(t: &Texture, shrink: u32) -> Vec<u8> {
    let (w, h) = shrunk_size(t, shrink);
    let block = 1u32 << shrink;
    let mut out = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h {
        for x in 0..w {
            let mut sum = [0f64; 4];
            let mut count = 0f64;
            for sy in (y * block)..((y + 1) * block).min(t.height) {
                for sx in (x * block)..((x + 1) * block).min(t.width) {
                    let i = ((sy * t.width + sx) * 4) as usize;
                    for (c, total) in sum[..3].iter_mut().enumerate() {
                        *total += f64::from(srgb_to_linear(t.rgba[i + c]));
                    }
                    sum[3] += f64::from(t.rgba[i + 3]);
                    count += 1.0;
                }
            }
            out.extend((0..3).map(|c| linear_to_srgb((sum[c] / count) as f32)));
            out.push((sum[3] / count).round() as u8);
        }
    }
    out
}

/// The atlas image, its sampler and each texture's rectangle in uv units.
pub struct TextureAtlas {
    pub rects: Buffer,
    pub sampler: Sampler,
    pub image: Image,
}

/// The texture atlas as [`TextureAtlas::upload`] creates it: the packing, the image, the
/// size of the staging copy its texels go through, and the rectangles' buffer.
pub struct AtlasPlan {
    pub layout: AtlasLayout,
    pub image: ImageDesc<'static>,
    pub upload_bytes: u64,
    pub rects: BufferDesc<'static>,
}

impl AtlasPlan {
    /// `max`: the largest side an image may have on the device (at most 8192).
    pub fn new(textures: &[Texture], max: u32) -> AtlasPlan {
        let layout = pack_atlas(textures, max);
        let image = ImageDesc {
            name: "texture atlas",
            kind: MemoryKind::SceneBuffer,
            width: layout.width.min(max),
            height: layout.height.min(max),
            format: vk::Format::R8G8B8A8_SRGB,
            usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
        };
        let rects = BufferDesc {
            name: "texture rectangles",
            kind: MemoryKind::SceneBuffer,
            // One more than the textures: a storage buffer needs at least one element.
            size: (textures.len() as u64 + 1) * 16,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER,
            location: MemoryLocation::GpuOnly,
        };
        let upload_bytes = layout.width as u64 * layout.height as u64 * 4;
        AtlasPlan { layout, image, upload_bytes, rects }
    }

    /// The device's limit on an image's side, as the atlas uses it.
    pub fn max_side(gpu: &Gpu) -> u32 {
        gpu.limits().max_image_dimension2_d.min(8192)
    }
}

impl TextureAtlas {
    pub fn upload(gpu: &Gpu, textures: &[Texture]) -> GpuResult<TextureAtlas> {
        let plan = AtlasPlan::new(textures, AtlasPlan::max_side(gpu));
        let layout = &plan.layout;
        let image = Image::new(gpu, &plan.image)?;
        readback::upload_image(gpu, &image, &atlas_texels(textures, layout))?;
        if layout.shrink > 0 {
            log::warn!(
                "the scene's {} textures do not fit one {}² atlas at their size: each is drawn at 1/{} of it",
                textures.len(),
                AtlasPlan::max_side(gpu),
                1u32 << layout.shrink
            );
        }
        let (aw, ah) = (layout.width as f32, layout.height as f32);
        let rect = |t: &Texture, (x, y): (u32, u32)| {
            let (w, h) = layout.size_of(t);
            [x as f32 / aw, y as f32 / ah, w as f32 / aw, h as f32 / ah]
        };
        let mut rects: Vec<[f32; 4]> =
            textures.iter().zip(&layout.offsets).map(|(t, &at)| rect(t, at)).collect();
        rects.push([0.0; 4]);
        debug_assert_eq!(plan.rects.size, rects.len() as u64 * 16);
        let rects = Buffer::with_data(gpu, &plan.rects, bytemuck::cast_slice(&rects))?;
        Ok(TextureAtlas { rects, sampler: Sampler::linear_clamp(gpu)?, image })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texture(w: u32, h: u32, value: u8) -> Texture {
        Texture { name: String::new(), width: w, height: h, rgba: vec![value; (w * h * 4) as usize] }
    }

    #[test]
    fn shelves_do_not_overlap_and_fit_the_width() {
        let textures = [texture(10, 4, 1), texture(10, 6, 2), texture(10, 2, 3)];
        let layout = pack_atlas(&textures, 30);
        let rects: Vec<(u32, u32, u32, u32)> = textures
            .iter()
            .zip(&layout.offsets)
            .map(|(t, &(x, y))| (x, y, x + t.width, y + t.height))
            .collect();
        for (i, a) in rects.iter().enumerate() {
            assert!(a.2 <= layout.width && a.3 <= layout.height);
            for b in &rects[i + 1..] {
                let apart = a.2 + ATLAS_PADDING <= b.0
                    || b.2 + ATLAS_PADDING <= a.0
                    || a.3 + ATLAS_PADDING <= b.1
                    || b.3 + ATLAS_PADDING <= a.1;
                assert!(apart, "{a:?} and {b:?} overlap");
            }
        }
        assert!(layout.width <= 30);
    }

    #[test]
    fn textures_that_pass_the_atlas_side_are_halved_until_they_fit() {
        // Twelve 2048² textures take 4 shelves of 2,052 rows: 8,208 > 8,192. Packing only
        // reads the sizes, so the textures hold no texels.
        let big = |_| Texture { name: String::new(), width: 2048, height: 2048, rgba: Vec::new() };
        let textures: Vec<Texture> = (0..12).map(big).collect();
        assert!(pack_shelves(&textures, 8192, 0).height > 8192, "at their size they do not fit");
        let layout = pack_atlas(&textures, 8192);
        assert_eq!(layout.shrink, 1);
        assert!(layout.width <= 8192 && layout.height <= 8192, "{}x{}", layout.width, layout.height);
        assert_eq!(layout.size_of(&textures[0]), (1024, 1024));
        // An odd side rounds up: its last partial block keeps a texel.
        let odd = [Texture { name: String::new(), width: 8193, height: 3, rgba: Vec::new() }];
        assert_eq!(pack_atlas(&odd, 8192).size_of(&odd[0]), (4097, 2));
        // A 16,384-wide texture (the loader's largest) fits only at a quarter.
        let wide = [Texture { name: String::new(), width: 16384, height: 16, rgba: Vec::new() }];
        let layout = pack_atlas(&wide, 8192);
        assert_eq!((layout.shrink, layout.size_of(&wide[0])), (2, (4096, 4)));
        assert!(layout.width <= 8192);
    }

    #[test]
    fn a_halved_texture_is_the_mean_of_its_blocks_in_linear_light() {
        // 4×2 texels: a black-and-white block, a grey block; alpha averaged as stored.
        let texel = |v: u8, a: u8| [v, v, v, a];
        let rows = [[texel(0, 0), texel(255, 255), texel(100, 10), texel(100, 20)]; 2];
        let t = Texture { name: String::new(), width: 4, height: 2, rgba: rows.concat().concat() };
        let half = shrink_texture(&t, 1);
        // (0 + 1) / 2 in linear light is 0.5, which sRGB encodes as 0.7354 × 255 = 188.
        let mid = 1.055 * 0.5f64.powf(1.0 / 2.4) - 0.055;
        assert_eq!(
            half[..4],
            [(mid * 255.0).round() as u8; 3].iter().copied().chain([128]).collect::<Vec<_>>()[..]
        );
        assert_eq!(half[4..], [100, 100, 100, 15]);
    }

    #[test]
    fn texels_land_at_their_offsets_with_repeated_borders() {
        let textures = [texture(2, 2, 7), texture(3, 1, 9)];
        let layout = pack_atlas(&textures, 64);
        let texels = atlas_texels(&textures, &layout);
        let at = |x: u32, y: u32| texels[((y * layout.width + x) * 4) as usize];
        let (x1, y1) = layout.offsets[1];
        assert_eq!(at(x1, y1), 9);
        assert_eq!(at(x1 - 1, y1), 9, "padding repeats the border");
        let (x0, y0) = layout.offsets[0];
        assert_eq!(at(x0 + 1, y0 + 1), 7);
    }
}
