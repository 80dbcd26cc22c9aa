//! The viewer's command buffer for one frame: the renderer's picture blit onto the
//! swapchain image, the overlay drawn over it, an optional copy out (screenshot), and
//! the transition to presentation. Each barrier names exactly the stages and accesses on
//! both sides; the image's state is tracked through the sequence, so whichever steps run
//! the next barrier starts from the right place.
use super::painter::OverlayPainter;
use crate::app::AppError;
use crate::gpu::swapchain::{composite, Swapchain};
use crate::gpu::{commands, vk, Buffer, BufferDesc, Gpu, Image, ImageBarrier, MemoryKind, MemoryLocation};
use std::path::PathBuf;

/// The swapchain image a frame draws.
pub struct Target {
    pub image: vk::Image,
    pub view: vk::ImageView,
    pub extent: vk::Extent2D,
}

/// Where a swapchain image is: its layout and the last stage and access that touched it.
struct State {
    layout: vk::ImageLayout,
    stage: vk::PipelineStageFlags2,
    access: vk::AccessFlags2,
}

impl State {
    /// Records the barrier from where the image is to (`layout`, `stage`, `access`).
    fn to(
        &mut self,
        gpu: &Gpu,
        cmd: vk::CommandBuffer,
        image: vk::Image,
        (layout, stage, access): (vk::ImageLayout, vk::PipelineStageFlags2, vk::AccessFlags2),
    ) {
        let b = ImageBarrier {
            src_stage: self.stage,
            src_access: self.access,
            dst_stage: stage,
            dst_access: access,
            old_layout: self.layout,
            new_layout: layout,
        };
        composite::barrier(gpu, cmd, image, b);
        *self = State { layout, stage, access };
    }
}

const TRANSFER: vk::PipelineStageFlags2 = vk::PipelineStageFlags2::ALL_TRANSFER;
const ATTACHMENT: vk::PipelineStageFlags2 = vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT;

/// Records the frame's composite into `cmd`. `frame` is the renderer's colour target,
/// in TRANSFER_SRC_OPTIMAL after the renderer's final pass (submitted just before on the
/// same queue); the overlay (with the frame slot it stages for) is drawn if given; a
/// screenshot buffer receives the finished image if given.
pub fn record(
    gpu: &Gpu,
    cmd: vk::CommandBuffer,
    frame: &Image,
    target: &Target,
    overlay: Option<(&mut OverlayPainter, usize)>,
    shot: Option<&Shot>,
) {
    // The renderer's final pass wrote the colour target, and its copy into the readback
    // buffer reads it: the blit reads after both (the layout stays as it is).
    let after_renderer = ImageBarrier {
        src_stage: ATTACHMENT | TRANSFER,
        src_access: vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
        dst_stage: TRANSFER,
        dst_access: vk::AccessFlags2::TRANSFER_READ,
        old_layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
        new_layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
    };
    commands::image_barrier(gpu, cmd, frame, after_renderer);
    // The acquire semaphore is waited at the transfer stage; starting the transition
    // there chains it after the wait.
    let mut state =
        State { layout: vk::ImageLayout::UNDEFINED, stage: TRANSFER, access: vk::AccessFlags2::NONE };
    let image = target.image;
    state.to(
        gpu,
        cmd,
        image,
        (vk::ImageLayout::TRANSFER_DST_OPTIMAL, TRANSFER, vk::AccessFlags2::TRANSFER_WRITE),
    );
    composite::blit(gpu, cmd, frame, image, target.extent);
    if let Some((overlay, slot)) = overlay {
        overlay.record_upload(cmd, slot);
        let access = vk::AccessFlags2::COLOR_ATTACHMENT_READ | vk::AccessFlags2::COLOR_ATTACHMENT_WRITE;
        state.to(gpu, cmd, image, (vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL, ATTACHMENT, access));
        overlay.record_draw(cmd, slot, target.view, target.extent);
    }
    if let Some(shot) = shot {
        state.to(
            gpu,
            cmd,
            image,
            (vk::ImageLayout::TRANSFER_SRC_OPTIMAL, TRANSFER, vk::AccessFlags2::TRANSFER_READ),
        );
        composite::copy_to_buffer(gpu, cmd, image, target.extent, &shot.buffer);
        commands::transfer_to_host_barrier(gpu, cmd);
    }
    // Presentation waits on the semaphore signalled at the end of the submission, which
    // orders everything before it: the last barrier needs no destination stage.
    let present = (vk::ImageLayout::PRESENT_SRC_KHR, vk::PipelineStageFlags2::NONE, vk::AccessFlags2::NONE);
    state.to(gpu, cmd, image, present);
}

/// A screenshot on its way: the host buffer the swapchain image is copied into.
pub struct Shot {
    buffer: Buffer,
    extent: vk::Extent2D,
    path: PathBuf,
}

impl Shot {
    pub fn new(gpu: &Gpu, chain: &Swapchain, path: PathBuf) -> Result<Shot, AppError> {
        if !chain.readable {
            return Err(AppError::Runtime("this surface's images cannot be read back: no screenshot".into()));
        }
        let extent = chain.extent;
        let buffer = Buffer::new(
            gpu,
            &BufferDesc {
                name: "screenshot readback",
                kind: MemoryKind::Staging,
                size: extent.width as u64 * extent.height as u64 * 4,
                usage: vk::BufferUsageFlags::TRANSFER_DST,
                location: MemoryLocation::GpuToCpu,
            },
        )?;
        Ok(Shot { buffer, extent, path })
    }

    /// Writes the PNG (after the frame's fence), swizzling BGRA swapchains to RGB; says
    /// what it wrote, with the rectangle `[x0, y0, x1, y1]` the overlay may have drawn
    /// on (outside it the picture is the renderer's, untouched).
    pub fn save(self, format: vk::Format, overlay: Option<[u32; 4]>) -> Result<String, AppError> {
        let mut bytes = self.buffer.read_bytes();
        if matches!(format, vk::Format::B8G8R8A8_SRGB | vk::Format::B8G8R8A8_UNORM) {
            bytes.chunks_exact_mut(4).for_each(|p| p.swap(0, 2));
        }
        let (w, h) = (self.extent.width, self.extent.height);
        let rgba = image::RgbaImage::from_raw(w, h, bytes).expect("w*h*4 bytes");
        let rgb = image::DynamicImage::ImageRgba8(rgba).to_rgb8();
        rgb.save_with_format(&self.path, image::ImageFormat::Png)
            .map_err(|e| AppError::Runtime(format!("writing {}: {e}", self.path.display())))?;
        let overlay = match overlay {
            Some([x0, y0, x1, y1]) => format!("overlay {}x{} at {x0},{y0}", x1 - x0, y1 - y0),
            None => "no overlay".into(),
        };
        Ok(format!("{} ({w}x{h}, {overlay})", self.path.display()))
    }
}
