//! The commands that put a finished frame and the overlay onto a swapchain image:
//! barriers on the swapchain's own images (which are not [`Image`]s: the swapchain owns
//! their memory), the scaling blit, the alpha-blended overlay pipeline and its rendering
//! scope (which loads what the blit wrote instead of clearing), and a copy out for
//! screenshots.
use crate::gpu::commands;
use crate::gpu::pipeline::SetLayout;
use crate::gpu::{Buffer, Gpu, GpuResult, GraphicsPipeline, GraphicsPipelineDesc, Image, ImageBarrier};
use ash::vk;

/// One colour mip level and layer: all a swapchain image has.
pub fn color_range() -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange::default()
        .aspect_mask(vk::ImageAspectFlags::COLOR)
        .level_count(1)
        .layer_count(1)
}

fn color_layers() -> vk::ImageSubresourceLayers {
    vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(1)
}

/// A layout transition of a colour image given by handle (a swapchain image).
pub fn barrier(gpu: &Gpu, cmd: vk::CommandBuffer, image: vk::Image, b: ImageBarrier) {
    let barriers = [vk::ImageMemoryBarrier2::default()
        .src_stage_mask(b.src_stage)
        .src_access_mask(b.src_access)
        .dst_stage_mask(b.dst_stage)
        .dst_access_mask(b.dst_access)
        .old_layout(b.old_layout)
        .new_layout(b.new_layout)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image)
        .subresource_range(color_range())];
    let dep = vk::DependencyInfo::default().image_memory_barriers(&barriers);
    // SAFETY: recording state; the image is alive until the submission finishes.
    unsafe { gpu.device().cmd_pipeline_barrier2(cmd, &dep) };
}

/// Blits all of `src` (TRANSFER_SRC_OPTIMAL) over all of `dst` (TRANSFER_DST_OPTIMAL,
/// `dst_extent`). Same sizes copy texel for texel (nearest); different sizes, while a
/// resize is catching up, scale bilinearly.
pub fn blit(gpu: &Gpu, cmd: vk::CommandBuffer, src: &Image, dst: vk::Image, dst_extent: vk::Extent2D) {
    let corner = |w: u32, h: u32| vk::Offset3D { x: w as i32, y: h as i32, z: 1 };
    let region = vk::ImageBlit::default()
        .src_subresource(color_layers())
        .src_offsets([vk::Offset3D::default(), corner(src.width, src.height)])
        .dst_subresource(color_layers())
        .dst_offsets([vk::Offset3D::default(), corner(dst_extent.width, dst_extent.height)]);
    let same = src.extent() == dst_extent;
    let filter = if same { vk::Filter::NEAREST } else { vk::Filter::LINEAR };
    // SAFETY: recording state; the caller put both images in the layouts named here.
    unsafe {
        gpu.device().cmd_blit_image(
            cmd,
            src.handle,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            dst,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            &[region],
            filter,
        )
    };
}

/// Copies a whole colour image in TRANSFER_SRC_OPTIMAL into a tightly packed buffer of
/// `extent.width * extent.height * 4` bytes.
pub fn copy_to_buffer(
    gpu: &Gpu,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    extent: vk::Extent2D,
    buffer: &Buffer,
) {
    assert!(buffer.size >= extent.width as u64 * extent.height as u64 * 4, "screenshot buffer too small");
    let region = vk::BufferImageCopy::default()
        .image_subresource(color_layers())
        .image_extent(vk::Extent3D { width: extent.width, height: extent.height, depth: 1 });
    // SAFETY: recording state; the image is in TRANSFER_SRC_OPTIMAL and the buffer fits it.
    unsafe {
        gpu.device().cmd_copy_image_to_buffer(
            cmd,
            image,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            buffer.handle,
            &[region],
        )
    };
}

/// Starts dynamic rendering into `view` (COLOR_ATTACHMENT_OPTIMAL) over `area`, keeping
/// what is there (load, not clear), without depth; the viewport and scissor are `area`.
pub fn begin_rendering(gpu: &Gpu, cmd: vk::CommandBuffer, view: vk::ImageView, area: vk::Rect2D) {
    let colors = [vk::RenderingAttachmentInfo::default()
        .image_view(view)
        .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
        .load_op(vk::AttachmentLoadOp::LOAD)
        .store_op(vk::AttachmentStoreOp::STORE)];
    let info = vk::RenderingInfo::default().render_area(area).layer_count(1).color_attachments(&colors);
    commands::start_rendering(gpu, cmd, &info);
}

/// The overlay's pipeline: blended (premultiplied alpha) into one colour attachment,
/// with no depth and no culling.
pub fn blend_pipeline(
    gpu: &Gpu,
    vertex: &[u8],
    fragment: &[u8],
    layout: &SetLayout,
    color_format: vk::Format,
) -> GpuResult<GraphicsPipeline> {
    let desc = GraphicsPipelineDesc {
        vertex,
        fragment: Some(fragment),
        color_format: Some(color_format),
        depth_format: vk::Format::UNDEFINED,
        cull: vk::CullModeFlags::NONE,
        blend: true,
    };
    GraphicsPipeline::new(gpu, &desc, layout)
}
