//! The scene on the GPU: structure-of-arrays vertex buffers (one `vec4` per vertex and
//! attribute, so neighbouring threads load neighbouring 16 bytes), indices, the object
//! each vertex belongs to, and the base-colour textures packed into one atlas.
use crate::gpu::image::Sampler;
use crate::gpu::{
    readback, vk, Buffer, BufferDesc, Gpu, GpuResult, Image, ImageDesc, MemoryKind, MemoryLocation,
};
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

/// Where each texture sits in the atlas: (x, y) in texels.
#[derive(Clone, Debug, PartialEq)]
pub struct AtlasLayout {
    pub width: u32,
    pub height: u32,
    pub offsets: Vec<(u32, u32)>,
}

/// Shelf packing: textures left to right in rows, a new row when one is full. All
/// textures share one sampler and one binding this way: lavapipe (like other drivers)
/// cannot index an array of textures with a per-fragment value.
pub fn pack_atlas(textures: &[Texture], max_width: u32) -> AtlasLayout {
    let (mut x, mut y, mut row_height, mut width) = (0u32, 0u32, 0u32, 1u32);
    let mut offsets = Vec::with_capacity(textures.len());
    for t in textures {
        let (w, h) = (t.width + 2 * ATLAS_PADDING, t.height + 2 * ATLAS_PADDING);
        if x > 0 && x + w > max_width {
            (x, y, row_height) = (0, y + row_height, 0);
        }
        offsets.push((x + ATLAS_PADDING, y + ATLAS_PADDING));
        (x, row_height, width) = (x + w, row_height.max(h), width.max(x + w));
    }
    AtlasLayout { width, height: (y + row_height).max(1), offsets }
}

/// The texels of the atlas: each texture copied in, its border texels repeated into the
/// padding.
fn atlas_texels(textures: &[Texture], layout: &AtlasLayout) -> Vec<u8> {
    let mut out = vec![255u8; (layout.width * layout.height * 4) as usize];
    for (t, &(ox, oy)) in textures.iter().zip(&layout.offsets) {
        let p = ATLAS_PADDING as i64;
        for y in -p..t.height as i64 + p {
            for x in -p..t.width as i64 + p {
                let (sx, sy) =
                    (x.clamp(0, t.width as i64 - 1) as u32, y.clamp(0, t.height as i64 - 1) as u32);
                let src = ((sy * t.width + sx) * 4) as usize;
                let (dx, dy) = ((ox as i64 + x) as u32, (oy as i64 + y) as u32);
                let dst = ((dy * layout.width + dx) * 4) as usize;
                out[dst..dst + 4].copy_from_slice(&t.rgba[src..src + 4]);
            }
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
        let (aw, ah) = (layout.width as f32, layout.height as f32);
        let mut rects: Vec<[f32; 4]> = textures
            .iter()
            .zip(&layout.offsets)
            .map(|(t, &(x, y))| [x as f32 / aw, y as f32 / ah, t.width as f32 / aw, t.height as f32 / ah])
            .collect();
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
