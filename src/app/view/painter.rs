//! The overlay's GPU side: egui's meshes drawn over the swapchain image by our own
//! painter, so that its font atlas and its mesh and upload buffers are ledger
//! allocations like every other (the published egui renderers for Vulkan allocate their
//! own memory, which the budget and the memory report would never see).
//!
//! - **One atlas texture, allocated once.** egui's font atlas is never wider than the
//!   `max_texture_side` it is given ([`ATLAS_SIDE`]) nor taller than it is wide, so every
//!   atlas it makes fits in the top-left corner of one `ATLAS_SIDE`² texture. A growing
//!   atlas is then a region upload, never a new allocation; the shader scales egui's UVs
//!   (fractions of its atlas) to the texture's.
//! - **Buffers per frame in flight.** Each slot has its own vertex, index and staging
//!   buffers, grown by powers of two when egui's meshes or an upload outgrow them. A
//!   slot is written only after its fence was waited, so the CPU never writes what the
//!   GPU may still read.
//! - **Uploads before the draw, in the same frame.** What a frame staged is copied in
//!   that frame's command buffer, outside the rendering scope.
//! - The CPU copy of the atlas ([`FontAtlas`]) outlives the painter: a painter made anew
//!   (a swapchain of another format, or after a full device took the overlay away)
//!   uploads the whole atlas once, since egui sends each change only once. A resize
//!   keeps the painter: nothing in it depends on the size.
use crate::gpu::pipeline::Binding;
use crate::gpu::swapchain::composite;
use crate::gpu::{
    self, image::Sampler, shaders, vk, Buffer, BufferDesc, DescriptorSet, Gpu, GpuResult, GraphicsPipeline,
    Image, ImageDesc, MemoryKind, MemoryLocation, SetLayout,
};
use crate::lightwave::interface::overlay;
use egui::epaint::{ClippedPrimitive, ImageDelta, Primitive, TextureId, Vertex};
use egui::TexturesDelta;

/// The side of the atlas texture, and the `max_texture_side` egui is told.
pub const ATLAS_SIDE: usize = 1024;
/// The least a grown buffer holds, so the first few frames do not reallocate.
const MIN_BUFFER_BYTES: u64 = 64 << 10;
/// Bytes of one egui vertex (two points, two UVs, four colour bytes).
const VERTEX_BYTES: usize = std::mem::size_of::<Vertex>();
/// Texels in the atlas are RGBA8, premultiplied, sRGB-encoded: what egui's `Color32` is.
const ATLAS_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;

/// egui's font atlas as the CPU holds it, with the rectangle changed since the painter
/// last uploaded it.
#[derive(Default)]
pub struct FontAtlas {
    image: Option<egui::ColorImage>,
    /// `[x0, y0, x1, y1]` in texels, or `None` when the texture is up to date.
    dirty: Option<[usize; 4]>,
}

impl FontAtlas {
    /// Applies egui's texture changes of one pass. The font atlas is the only texture
    /// the overlay's panels use (they show no images).
    pub fn apply(&mut self, delta: &TexturesDelta) {
        for (id, change) in &delta.set {
            debug_assert_eq!(*id, TextureId::default(), "the overlay uses no texture but egui's font atlas");
            if *id == TextureId::default() {
                self.apply_one(change);
            }
        }
    }

    fn apply_one(&mut self, change: &ImageDelta) {
        let egui::ImageData::Color(new) = &change.image;
        let [w, h] = new.size;
        assert!(w <= ATLAS_SIDE && h <= ATLAS_SIDE, "egui keeps its atlas within max_texture_side");
        match (change.pos, self.image.as_mut()) {
            (Some([x, y]), Some(image)) => {
                for row in 0..h {
                    let to = (y + row) * image.size[0] + x;
                    image.pixels[to..to + w].copy_from_slice(&new.pixels[row * w..(row + 1) * w]);
                }
                self.mark([x, y, x + w, y + h]);
            }
            _ => {
                self.image = Some((**new).clone());
                self.dirty = Some([0, 0, w, h]);
            }
        }
    }

    fn mark(&mut self, [x0, y0, x1, y1]: [usize; 4]) {
        self.dirty = Some(match self.dirty {
            Some([a, b, c, d]) => [a.min(x0), b.min(y0), c.max(x1), d.max(y1)],
            None => [x0, y0, x1, y1],
        });
    }

    /// egui's atlas size in texels (zero before egui sent it).
    fn size(&self) -> [usize; 2] {
        self.image.as_ref().map_or([0, 0], |i| i.size)
    }

    /// The texels of `[x0, y0, x1, y1]`, row by row, as RGBA bytes.
    fn region_bytes(&self, [x0, y0, x1, y1]: [usize; 4]) -> Vec<u8> {
        let image = self.image.as_ref().expect("a region of an atlas that exists");
        let mut bytes = Vec::with_capacity((x1 - x0) * (y1 - y0) * 4);
        for y in y0..y1 {
            let row = &image.pixels[y * image.size[0] + x0..y * image.size[0] + x1];
            bytes.extend_from_slice(bytemuck::cast_slice(row));
        }
        bytes
    }
}

/// One mesh of a frame: its scissor in pixels and its range of the packed buffers.
struct Draw {
    scissor: vk::Rect2D,
    indices: (u32, u32),
    vertex_offset: i32,
}

/// What one frame in flight owns.
struct Slot {
    set: DescriptorSet,
    vertices: Option<Buffer>,
    indices: Option<Buffer>,
    staging: Option<Buffer>,
    draws: Vec<Draw>,
    /// An atlas region staged for this slot's next command buffer.
    upload: Option<vk::Rect2D>,
    push: [u8; 32],
}

/// The pipeline, the atlas texture and the slots. Drop it only after the frames that
/// used it finished (the viewer waits for the device first).
pub struct OverlayPainter {
    slots: Vec<Slot>,
    pipeline: GraphicsPipeline,
    layout: SetLayout,
    atlas: Image,
    /// Alive as long as the descriptor sets that name it.
    _sampler: Sampler,
    /// Whether the texture holds the atlas at all (before that nothing is drawn, and
    /// the first upload is the whole atlas).
    uploaded: bool,
    /// The targets' format, which the pipeline was made for.
    format: vk::Format,
    /// Whether the target is sRGB (the shader then outputs linear colour).
    srgb_target: bool,
    gpu: Gpu,
}

impl OverlayPainter {
    /// A painter drawing into `color_format` targets with `slots` frames in flight.
    pub fn new(gpu: &Gpu, color_format: vk::Format, slots: usize) -> GpuResult<OverlayPainter> {
        let atlas = Image::new(
            gpu,
            &ImageDesc {
                name: "overlay font atlas",
                kind: MemoryKind::Overlay,
                width: ATLAS_SIDE as u32,
                height: ATLAS_SIDE as u32,
                format: ATLAS_FORMAT,
                usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
            },
        )?;
        let sampler = Sampler::linear_clamp(gpu)?;
        let bindings = [
            Binding::storage(overlay::VERTICES, vk::ShaderStageFlags::VERTEX),
            Binding::sampled(overlay::ATLAS, vk::ShaderStageFlags::FRAGMENT, 1),
        ];
        let push = (vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT, 32);
        let layout = SetLayout::new(gpu, &bindings, Some(push))?;
        let pipeline = composite::blend_pipeline(
            gpu,
            shaders::OVERLAY_VERT,
            shaders::OVERLAY_FRAG,
            &layout,
            color_format,
        )?;
        let slots = (0..slots)
            .map(|_| {
                let set = DescriptorSet::new(gpu, &layout)?;
                set.write_images(
                    overlay::ATLAS,
                    &[atlas.view],
                    sampler.handle,
                    vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                );
                let (vertices, indices, staging) = (None, None, None);
                Ok(Slot { set, vertices, indices, staging, draws: Vec::new(), upload: None, push: [0; 32] })
            })
            .collect::<GpuResult<Vec<_>>>()?;
        let srgb_target = is_srgb(color_format);
        Ok(OverlayPainter {
            slots,
            pipeline,
            layout,
            atlas,
            _sampler: sampler,
            uploaded: false,
            format: color_format,
            srgb_target,
            gpu: gpu.clone(),
        })
    }

    /// The format of the targets it draws into.
    pub fn format(&self) -> vk::Format {
        self.format
    }

    /// Writes a frame's meshes (in points, `pixels_per_point` to the pixel) and any
    /// change of the atlas into `slot`, which must be the frame recorded next: its fence
    /// has been waited. `extent` is the target's size in pixels.
    pub fn stage(
        &mut self,
        slot: usize,
        primitives: &[ClippedPrimitive],
        pixels_per_point: f32,
        extent: vk::Extent2D,
        atlas: &mut FontAtlas,
    ) -> GpuResult<()> {
        self.stage_atlas(slot, atlas)?;
        let (vertices, indices, draws) = pack(primitives, pixels_per_point, extent);
        let s = &mut self.slots[slot];
        s.draws = draws;
        if s.draws.is_empty() {
            return Ok(());
        }
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER;
        if grow(&self.gpu, &mut s.vertices, "overlay vertices", usage, vertices.len() as u64)? {
            s.set.write_storage(overlay::VERTICES, s.vertices.as_ref().expect("just grown"));
        }
        let usage = vk::BufferUsageFlags::INDEX_BUFFER;
        grow(&self.gpu, &mut s.indices, "overlay indices", usage, indices.len() as u64 * 4)?;
        s.vertices.as_ref().expect("grown").write(0, &vertices);
        s.indices.as_ref().expect("grown").write(0, bytemuck::cast_slice(&indices));
        let [w, h] = atlas.size();
        let points = [extent.width as f32 / pixels_per_point, extent.height as f32 / pixels_per_point];
        let uv_scale = [w as f32 / ATLAS_SIDE as f32, h as f32 / ATLAS_SIDE as f32];
        s.push = push_constants(points, uv_scale, self.srgb_target as u32);
        Ok(())
    }

    /// Stages the atlas's changed rectangle (all of it for a new painter) for `slot`.
    fn stage_atlas(&mut self, slot: usize, atlas: &mut FontAtlas) -> GpuResult<()> {
        let [w, h] = atlas.size();
        let region = match (self.uploaded, atlas.dirty) {
            _ if w == 0 => return Ok(()),
            (false, _) => [0, 0, w, h],
            (true, Some(r)) => r,
            (true, None) => return Ok(()),
        };
        let bytes = atlas.region_bytes(region);
        let s = &mut self.slots[slot];
        grow(
            &self.gpu,
            &mut s.staging,
            "overlay atlas staging",
            vk::BufferUsageFlags::TRANSFER_SRC,
            bytes.len() as u64,
        )?;
        s.staging.as_ref().expect("grown").write(0, &bytes);
        let [x0, y0, x1, y1] = region.map(|v| v as u32);
        let rect = vk::Rect2D {
            offset: vk::Offset2D { x: x0 as i32, y: y0 as i32 },
            extent: vk::Extent2D { width: x1 - x0, height: y1 - y0 },
        };
        // A region staged earlier for this slot but never recorded (the panels were
        // hidden) is inside this one: the atlas's dirty rectangle only grows until read.
        s.upload = Some(rect);
        atlas.dirty = None;
        Ok(())
    }

    /// Records the atlas upload `slot` staged, if any, outside any rendering scope.
    pub fn record_upload(&mut self, cmd: vk::CommandBuffer, slot: usize) {
        let Some(region) = self.slots[slot].upload.take() else { return };
        // Before the first upload the texture's contents are undefined and unneeded:
        // UNDEFINED lets the transition discard them. Texels outside egui's atlas stay
        // undefined; egui's UVs never reach them (its glyphs are padded).
        let old_layout = if self.uploaded {
            vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL
        } else {
            vk::ImageLayout::UNDEFINED
        };
        let staging = self.slots[slot].staging.as_ref().expect("staged with the upload");
        // The previous frame's draw read the texture in its fragment shader.
        let last_reader = vk::PipelineStageFlags2::FRAGMENT_SHADER;
        gpu::commands::upload_texture_region(
            &self.gpu,
            cmd,
            staging,
            &self.atlas,
            region,
            old_layout,
            last_reader,
        );
        self.uploaded = true;
    }

    /// Draws `slot`'s meshes over `target` (COLOR_ATTACHMENT_OPTIMAL, `extent`).
    pub fn record_draw(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        target: vk::ImageView,
        extent: vk::Extent2D,
    ) {
        let s = &self.slots[slot];
        if !self.uploaded || s.draws.is_empty() {
            return;
        }
        let area = whole_extent(extent);
        composite::begin_rendering(&self.gpu, cmd, target, area);
        self.pipeline.bind(cmd);
        s.set.bind(cmd, vk::PipelineBindPoint::GRAPHICS, &self.layout);
        self.layout.push(cmd, &s.push);
        let indices = s.indices.as_ref().expect("drawn meshes have indices");
        for draw in &s.draws {
            gpu::commands::set_scissor(&self.gpu, cmd, draw.scissor);
            gpu::commands::draw_indexed_range(&self.gpu, cmd, indices, draw.indices, draw.vertex_offset);
        }
        gpu::commands::end_rendering(&self.gpu, cmd);
    }
}

/// Whether the hardware encodes to sRGB when writing `format`.
fn is_srgb(format: vk::Format) -> bool {
    matches!(format, vk::Format::B8G8R8A8_SRGB | vk::Format::R8G8B8A8_SRGB | vk::Format::A8B8G8R8_SRGB_PACK32)
}

/// egui's meshes packed into one vertex and one index array, with a draw per mesh
/// clipped to its rectangle (in pixels, within `extent`). Empty or clipped-away meshes
/// are left out.
fn pack(
    primitives: &[ClippedPrimitive],
    pixels_per_point: f32,
    extent: vk::Extent2D,
) -> (Vec<u8>, Vec<u32>, Vec<Draw>) {
    let (mut vertices, mut indices, mut draws) = (Vec::new(), Vec::new(), Vec::new());
    for clipped in primitives {
        let Primitive::Mesh(mesh) = &clipped.primitive else { continue };
        let Some(scissor) = scissor(clipped.clip_rect, pixels_per_point, extent) else { continue };
        if mesh.indices.is_empty() || mesh.texture_id != TextureId::default() {
            continue;
        }
        let vertex_offset = (vertices.len() / VERTEX_BYTES) as i32;
        let first = indices.len() as u32;
        vertices.extend_from_slice(bytemuck::cast_slice(&mesh.vertices));
        indices.extend_from_slice(&mesh.indices);
        draws.push(Draw { scissor, indices: (first, mesh.indices.len() as u32), vertex_offset });
    }
    (vertices, indices, draws)
}

/// A clip rectangle in points as a scissor in pixels, rounded outwards and clamped to
/// the target; `None` when nothing of it is on the target.
fn scissor(clip: egui::Rect, pixels_per_point: f32, extent: vk::Extent2D) -> Option<vk::Rect2D> {
    let x0 = (clip.min.x * pixels_per_point).floor().clamp(0.0, extent.width as f32) as u32;
    let y0 = (clip.min.y * pixels_per_point).floor().clamp(0.0, extent.height as f32) as u32;
    let x1 = (clip.max.x * pixels_per_point).ceil().clamp(0.0, extent.width as f32) as u32;
    let y1 = (clip.max.y * pixels_per_point).ceil().clamp(0.0, extent.height as f32) as u32;
    (x1 > x0 && y1 > y0).then_some(vk::Rect2D {
        offset: vk::Offset2D { x: x0 as i32, y: y0 as i32 },
        extent: vk::Extent2D { width: x1 - x0, height: y1 - y0 },
    })
}

/// The smallest rectangle of pixels, `[x0, y0, x1, y1]`, that the meshes' triangles
/// may touch: their vertices' bounds within each scissor. This is where the overlay
/// can differ from the picture under it.
pub fn drawn_bounds(
    primitives: &[ClippedPrimitive],
    pixels_per_point: f32,
    extent: vk::Extent2D,
) -> Option<[u32; 4]> {
    let mut bounds: Option<[u32; 4]> = None;
    for clipped in primitives {
        let Primitive::Mesh(mesh) = &clipped.primitive else { continue };
        let mut rect = egui::Rect::NOTHING;
        mesh.vertices.iter().for_each(|v| rect.extend_with(v.pos));
        let Some(s) = scissor(rect.intersect(clipped.clip_rect), pixels_per_point, extent) else { continue };
        let (x0, y0) = (s.offset.x as u32, s.offset.y as u32);
        let (x1, y1) = (x0 + s.extent.width, y0 + s.extent.height);
        bounds = Some(match bounds {
            Some([a, b, c, d]) => [a.min(x0), b.min(y0), c.max(x1), d.max(y1)],
            None => [x0, y0, x1, y1],
        });
    }
    bounds
}

/// The overlay block as the shaders declare it (std430 push constants: two vec2 and a
/// uint at offsets 0, 8 and 16).
fn push_constants(points: [f32; 2], uv_scale: [f32; 2], srgb_target: u32) -> [u8; 32] {
    let mut bytes = [0u8; 32];
    bytes[0..8].copy_from_slice(bytemuck::cast_slice(&points));
    bytes[8..16].copy_from_slice(bytemuck::cast_slice(&uv_scale));
    bytes[16..20].copy_from_slice(&srgb_target.to_le_bytes());
    bytes
}

/// Makes `buffer` hold at least `bytes` (host-visible), replacing it by one a power of
/// two larger when it is too small; whether it was replaced. The caller knows the GPU
/// no longer reads the old one (its slot's fence was waited).
fn grow(
    gpu: &Gpu,
    buffer: &mut Option<Buffer>,
    name: &'static str,
    usage: vk::BufferUsageFlags,
    bytes: u64,
) -> GpuResult<bool> {
    if buffer.as_ref().is_some_and(|b| b.size >= bytes) {
        return Ok(false);
    }
    *buffer = None; // freed before the larger one is allocated
    let size = bytes.max(MIN_BUFFER_BYTES).next_power_of_two();
    let desc =
        BufferDesc { name, kind: MemoryKind::Overlay, size, usage, location: MemoryLocation::CpuToGpu };
    *buffer = Some(Buffer::new(gpu, &desc)?);
    Ok(true)
}

fn whole_extent(extent: vk::Extent2D) -> vk::Rect2D {
    vk::Rect2D { offset: vk::Offset2D::default(), extent }
}

#[cfg(test)]
mod tests {
    use super::*;
    use egui::{Color32, ColorImage, ImageData, TextureOptions};
    use std::sync::Arc;

    fn delta(pos: Option<[usize; 2]>, size: [usize; 2], color: Color32) -> TexturesDelta {
        let image = ColorImage::new(size, vec![color; size[0] * size[1]]);
        let change =
            ImageDelta { image: ImageData::Color(Arc::new(image)), options: TextureOptions::LINEAR, pos };
        TexturesDelta { set: vec![(TextureId::default(), change)], free: Vec::new() }
    }

    #[test]
    fn the_atlas_applies_full_and_partial_deltas_and_tracks_what_changed() {
        let mut atlas = FontAtlas::default();
        atlas.apply(&delta(None, [8, 4], Color32::from_gray(10)));
        assert_eq!((atlas.size(), atlas.dirty), ([8, 4], Some([0, 0, 8, 4])));
        atlas.dirty = None;
        atlas.apply(&delta(Some([2, 1]), [3, 2], Color32::WHITE));
        atlas.apply(&delta(Some([6, 3]), [1, 1], Color32::RED));
        assert_eq!(atlas.dirty, Some([2, 1, 7, 4]), "the union of both regions");
        let row1 = atlas.region_bytes([0, 1, 8, 2]);
        let texel = |x: usize| &row1[x * 4..x * 4 + 4];
        assert_eq!(
            (texel(1), texel(2), texel(4), texel(5)),
            (&[10, 10, 10, 255][..], &[255; 4][..], &[255; 4][..], &[10, 10, 10, 255][..])
        );
        assert_eq!(&atlas.region_bytes([6, 3, 7, 4])[..], &[255, 0, 0, 255]);
    }

    #[test]
    fn scissors_round_outwards_and_clip_to_the_target() {
        let extent = vk::Extent2D { width: 100, height: 50 };
        let clip = egui::Rect::from_min_max(egui::pos2(10.2, -5.0), egui::pos2(30.6, 20.1));
        let s = scissor(clip, 2.0, extent).expect("on the target");
        assert_eq!((s.offset.x, s.offset.y, s.extent.width, s.extent.height), (20, 0, 42, 41));
        let off = egui::Rect::from_min_max(egui::pos2(60.0, 0.0), egui::pos2(80.0, 10.0));
        assert!(scissor(off, 2.0, extent).is_none(), "wholly right of a 100-pixel target at 2x");
    }

    #[test]
    fn meshes_pack_with_their_offsets_and_the_push_block_matches_the_shader() {
        let mut mesh = egui::Mesh::default();
        mesh.colored_vertex(egui::pos2(0.0, 0.0), Color32::WHITE);
        mesh.colored_vertex(egui::pos2(4.0, 0.0), Color32::WHITE);
        mesh.colored_vertex(egui::pos2(0.0, 4.0), Color32::WHITE);
        mesh.add_triangle(0, 1, 2);
        let clip = egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(10.0, 10.0));
        let prim = |m: egui::Mesh| ClippedPrimitive { clip_rect: clip, primitive: Primitive::Mesh(m) };
        let extent = vk::Extent2D { width: 64, height: 64 };
        let (vertices, indices, draws) = pack(&[prim(mesh.clone()), prim(mesh)], 1.0, extent);
        assert_eq!((vertices.len(), indices, draws.len()), (6 * 20, vec![0, 1, 2, 0, 1, 2], 2));
        assert_eq!((draws[1].indices, draws[1].vertex_offset), ((3, 3), 3));
        let push = push_constants([640.0, 360.0], [1.0, 0.5], 1);
        assert_eq!(f32::from_le_bytes(push[4..8].try_into().unwrap()), 360.0);
        assert_eq!((f32::from_le_bytes(push[12..16].try_into().unwrap()), push[16]), (0.5, 1));
    }
}
