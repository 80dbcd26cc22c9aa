//! The overlay pass: a CPU-drawn RGBA panel composited over the frame on the swapchain
//! image by one alpha-blended triangle.
//!
//! Why not egui (through egui-ash-renderer)? That renderer makes its own
//! `vkAllocateMemory` calls for its textures and vertex buffers, outside the memory
//! ledger, and the project's rule is that every allocation goes through the one ledger
//! (it is what the budget refuses against and what the memory report adds up). The
//! viewer needs text, a few buttons, radio buttons and sliders: the 5×7 font and plain
//! rectangles drawn on the CPU do that, and the GPU side shrinks to this pass: one
//! texture, one host-visible staging buffer per frame in flight (both from the ledger),
//! and a pipeline without vertex buffers.
//!
//! The panel is uploaded only when its pixels change (the stats refresh a few times a
//! second, widgets when the mouse works them), not every frame. The copy is recorded in
//! the frame that staged it, before the draw, so the two frames in flight never share a
//! staging buffer while the GPU may still read it.
use crate::gpu::pipeline::Binding;
use crate::gpu::swapchain::composite;
use crate::gpu::GraphicsPipeline;
use crate::gpu::{
    self, shaders, vk, Buffer, BufferDesc, DescriptorSet, Gpu, GpuResult, Image, ImageDesc, MemoryKind,
    MemoryLocation, SetLayout,
};

/// sRGB, so the panel's colours (sRGB bytes) are blended in linear light like the frame's.
pub const PANEL_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;

/// The panel texture, its staging buffers and the blended pipeline. Drop it only after
/// the frames that used it finished (the viewer waits for the device first).
pub struct OverlayPass {
    set: DescriptorSet,
    pipeline: GraphicsPipeline,
    layout: SetLayout,
    texture: Image,
    staging: Vec<Buffer>,
    /// The slot whose staging buffer holds content not yet copied into the texture.
    pending: Option<usize>,
    /// Whether the texture has been written at all (before that it must not be drawn).
    uploaded: bool,
    gpu: Gpu,
}

impl OverlayPass {
    /// A `width`×`height` panel drawn into `color_format` targets by `slots` frames in flight.
    pub fn new(
        gpu: &Gpu,
        color_format: vk::Format,
        width: u32,
        height: u32,
        slots: usize,
    ) -> GpuResult<Self> {
        let texture = Image::new(
            gpu,
            &ImageDesc {
                name: "overlay panel",
                kind: MemoryKind::RenderTarget,
                width,
                height,
                format: PANEL_FORMAT,
                usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
            },
        )?;
        let staging = (0..slots)
            .map(|_| {
                Buffer::new(
                    gpu,
                    &BufferDesc {
                        name: "overlay staging",
                        kind: MemoryKind::Staging,
                        size: texture.packed_bytes(),
                        usage: vk::BufferUsageFlags::TRANSFER_SRC,
                        location: MemoryLocation::CpuToGpu,
                    },
                )
            })
            .collect::<GpuResult<Vec<_>>>()?;
        let layout = SetLayout::new(gpu, &[Binding::images(0, vk::ShaderStageFlags::FRAGMENT, 1)], None)?;
        let pipeline = composite::blend_pipeline(
            gpu,
            shaders::OVERLAY_VERT,
            shaders::OVERLAY_FRAG,
            &layout,
            color_format,
        )?;
        let set = DescriptorSet::new(gpu, &layout)?;
        set.write_sampled_images(0, &[texture.view], vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL);
        Ok(OverlayPass {
            set,
            pipeline,
            layout,
            texture,
            staging,
            pending: None,
            uploaded: false,
            gpu: gpu.clone(),
        })
    }

    /// The panel's size in pixels (it is drawn 1:1 from the target's top-left corner).
    pub fn size(&self) -> (u32, u32) {
        (self.texture.width, self.texture.height)
    }

    /// Writes new panel pixels (RGBA8, sRGB, straight alpha, `size()`) for the frame in
    /// slot `slot`, which must be the frame recorded next: its fence has been waited,
    /// so the GPU no longer reads that staging buffer.
    pub fn stage(&mut self, slot: usize, rgba: &[u8]) {
        assert_eq!(rgba.len() as u64, self.texture.packed_bytes(), "panel pixels match the panel size");
        self.staging[slot].write(0, rgba);
        self.pending = Some(slot);
    }

    /// Records the upload (if `slot` staged one) outside any rendering scope. Call before
    /// the target is bound for rendering.
    pub fn record_upload(&mut self, cmd: vk::CommandBuffer, slot: usize) {
        if self.pending != Some(slot) {
            return;
        }
        self.pending = None;
        let old_layout = if self.uploaded {
            vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL
        } else {
            vk::ImageLayout::UNDEFINED
        };
        let gpu = &self.gpu;
        // The previous frame's draw read the texture in its fragment shader.
        let last_reader = vk::PipelineStageFlags2::FRAGMENT_SHADER;
        gpu::commands::upload_texture(gpu, cmd, &self.staging[slot], &self.texture, old_layout, last_reader);
        self.uploaded = true;
    }

    /// Blends the panel over `target` (COLOR_ATTACHMENT_OPTIMAL, `extent`), clipped to
    /// both sizes. Does nothing before the first upload.
    pub fn record_draw(&self, cmd: vk::CommandBuffer, target: vk::ImageView, extent: vk::Extent2D) {
        if !self.uploaded {
            return;
        }
        let (w, h) = self.size();
        let area = vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent: vk::Extent2D { width: w.min(extent.width), height: h.min(extent.height) },
        };
        composite::begin_rendering(&self.gpu, cmd, target, area);
        self.pipeline.bind(cmd);
        self.set.bind(cmd, vk::PipelineBindPoint::GRAPHICS, &self.layout);
        composite::draw(&self.gpu, cmd, 3);
        gpu::commands::end_rendering(&self.gpu, cmd);
    }
}
