//! Command buffers: the per-frame one (with its fence), one-shot submits, barriers and
//! readback copies.
use super::image::texel_bytes;
use super::{Buffer, Gpu, GpuError, GpuResult, Image, FENCE_TIMEOUT_S};
use ash::vk;
use std::cell::Cell;

/// Waits for `fence` at most [`FENCE_TIMEOUT_S`]; a time-out is [`GpuError::Hung`].
fn wait_for(gpu: &Gpu, fence: vk::Fence, what: &'static str) -> GpuResult<()> {
    // SAFETY: valid fence of this device.
    match unsafe { gpu.device().wait_for_fences(&[fence], true, FENCE_TIMEOUT_S * 1_000_000_000) } {
        Ok(()) => Ok(()),
        Err(vk::Result::TIMEOUT) => Err(GpuError::Hung(what)),
        Err(e) => Err(GpuError::vk("vkWaitForFences", e)),
    }
}

/// Where a frame's fence is. A fence that was reset but whose submission never happened
/// (recording failed, or a panic came between `begin` and `submit`) will never signal:
/// waiting for it would block forever, so only a submitted fence is waited for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FenceState {
    /// Signalled: nothing in flight.
    Idle,
    /// Reset by `begin`, not yet submitted: nothing in flight either.
    Recording,
    /// Submitted: signals when the GPU is done.
    InFlight,
}

/// One frame's command pool, command buffer and fence. The fence starts signalled so the
/// first `begin` does not wait.
pub struct Frame {
    gpu: Gpu,
    pool: vk::CommandPool,
    pub cmd: vk::CommandBuffer,
    fence: vk::Fence,
    state: Cell<FenceState>,
}

impl Frame {
    pub fn new(gpu: &Gpu) -> GpuResult<Frame> {
        let device = gpu.device();
        let info = vk::CommandPoolCreateInfo::default().queue_family_index(gpu.0.queue_family);
        // SAFETY: valid device and create infos; `frame` owns and destroys each handle.
        let pool = unsafe { device.create_command_pool(&info, None) }
            .map_err(|e| GpuError::vk("vkCreateCommandPool", e))?;
        let mut frame = Frame {
            gpu: gpu.clone(),
            pool,
            cmd: vk::CommandBuffer::null(),
            fence: vk::Fence::null(),
            state: Cell::new(FenceState::Idle),
        };
        let alloc = vk::CommandBufferAllocateInfo::default().command_pool(pool).command_buffer_count(1);
        frame.cmd = unsafe { device.allocate_command_buffers(&alloc) }
            .map_err(|e| GpuError::vk("vkAllocateCommandBuffers", e))?[0];
        let fence_info = vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED);
        frame.fence = unsafe { device.create_fence(&fence_info, None) }
            .map_err(|e| GpuError::vk("vkCreateFence", e))?;
        Ok(frame)
    }

    /// Waits for this frame's previous submission, then starts recording anew.
    pub fn begin(&self) -> GpuResult<vk::CommandBuffer> {
        self.wait()?;
        self.gpu.0.settle.forget(self.cmd);
        let device = self.gpu.device();
        // SAFETY: the fence says the GPU is done with the pool's command buffer.
        unsafe {
            device.reset_fences(&[self.fence]).map_err(|e| GpuError::vk("vkResetFences", e))?;
            self.state.set(FenceState::Recording);
            crate::fault::point("frame: between fence reset and submit");
            device
                .reset_command_pool(self.pool, vk::CommandPoolResetFlags::empty())
                .map_err(|e| GpuError::vk("vkResetCommandPool", e))?;
            let begin =
                vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            device
                .begin_command_buffer(self.cmd, &begin)
                .map_err(|e| GpuError::vk("vkBeginCommandBuffer", e))?;
        }
        Ok(self.cmd)
    }

    /// Ends recording and submits; the fence signals when the GPU is done.
    pub fn submit(
        &self,
        wait: &[(vk::Semaphore, vk::PipelineStageFlags2)],
        signal: &[vk::Semaphore],
    ) -> GpuResult<()> {
        let device = self.gpu.device();
        let waits: Vec<_> = wait
            .iter()
            .map(|(s, stage)| vk::SemaphoreSubmitInfo::default().semaphore(*s).stage_mask(*stage))
            .collect();
        let signals: Vec<_> = signal
            .iter()
            .map(|s| {
                vk::SemaphoreSubmitInfo::default()
                    .semaphore(*s)
                    .stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
            })
            .collect();
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(self.cmd)];
        let submit = vk::SubmitInfo2::default()
            .wait_semaphore_infos(&waits)
            .command_buffer_infos(&cmds)
            .signal_semaphore_infos(&signals);
        // SAFETY: the command buffer is fully recorded; the fence is unsignalled.
        unsafe {
            device.end_command_buffer(self.cmd).map_err(|e| GpuError::vk("vkEndCommandBuffer", e))?;
            device
                .queue_submit2(self.gpu.0.queue, &[submit], self.fence)
                .map_err(|e| GpuError::vk("vkQueueSubmit2", e))?;
        }
        self.state.set(FenceState::InFlight);
        Ok(())
    }

    /// Blocks until this frame's last submission finished (at most [`FENCE_TIMEOUT_S`]);
    /// returns at once when nothing was submitted.
    pub fn wait(&self) -> GpuResult<()> {
        if self.state.get() != FenceState::InFlight {
            return Ok(());
        }
        wait_for(&self.gpu, self.fence, "a frame")?;
        self.state.set(FenceState::Idle);
        Ok(())
    }

    /// Whether the last submission finished (never blocks); true when none is in flight.
    pub fn is_done(&self) -> bool {
        // SAFETY: valid fence.
        self.state.get() != FenceState::InFlight
            || unsafe { self.gpu.device().get_fence_status(self.fence) }.unwrap_or(false)
    }
}

impl Drop for Frame {
    fn drop(&mut self) {
        let device = self.gpu.device();
        // Only a submitted fence is waited for, and not forever: a device that never
        // finishes is reported and its objects are left to the driver rather than hang.
        if let Err(e) = self.wait() {
            log::error!("{e}");
            return;
        }
        // SAFETY: nothing of this frame is in flight; destroy what `new` made.
        unsafe {
            if self.fence != vk::Fence::null() {
                device.destroy_fence(self.fence, None);
            }
            device.destroy_command_pool(self.pool, None);
        }
    }
}

/// Records with `record` into a fresh command buffer, submits it and waits. For uploads
/// and readbacks outside the frame loop only: it stalls the CPU.
pub fn one_shot(gpu: &Gpu, record: impl FnOnce(vk::CommandBuffer)) -> GpuResult<()> {
    let device = gpu.device();
    let alloc =
        vk::CommandBufferAllocateInfo::default().command_pool(gpu.0.upload_pool).command_buffer_count(1);
    // SAFETY: the pool belongs to this thread's device; the buffer is freed below.
    let cmd = unsafe { device.allocate_command_buffers(&alloc) }
        .map_err(|e| GpuError::vk("vkAllocateCommandBuffers", e))?[0];
    let result = (|| unsafe {
        let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        device.begin_command_buffer(cmd, &begin).map_err(|e| GpuError::vk("vkBeginCommandBuffer", e))?;
        record(cmd);
        device.end_command_buffer(cmd).map_err(|e| GpuError::vk("vkEndCommandBuffer", e))?;
        let fence = device
            .create_fence(&vk::FenceCreateInfo::default(), None)
            .map_err(|e| GpuError::vk("vkCreateFence", e))?;
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
        let submit = vk::SubmitInfo2::default().command_buffer_infos(&cmds);
        let submitted = device
            .queue_submit2(gpu.0.queue, &[submit], fence)
            .map_err(|e| GpuError::vk("vkQueueSubmit2", e));
        let waited = submitted.and_then(|_| wait_for(gpu, fence, "an upload or readback"));
        device.destroy_fence(fence, None);
        waited
    })();
    // SAFETY: the submission finished (or never started).
    unsafe { device.free_command_buffers(gpu.0.upload_pool, &[cmd]) };
    result
}

/// An image layout transition with the exact stages and accesses on both sides
/// (synchronization2), instead of a wait-on-everything barrier.
#[derive(Clone, Copy)]
pub struct ImageBarrier {
    pub src_stage: vk::PipelineStageFlags2,
    pub src_access: vk::AccessFlags2,
    pub dst_stage: vk::PipelineStageFlags2,
    pub dst_access: vk::AccessFlags2,
    pub old_layout: vk::ImageLayout,
    pub new_layout: vk::ImageLayout,
}

pub fn image_barrier(gpu: &Gpu, cmd: vk::CommandBuffer, image: &Image, b: ImageBarrier) {
    image_barriers(gpu, cmd, &[(image, b)]);
}

pub fn image_barriers(gpu: &Gpu, cmd: vk::CommandBuffer, images: &[(&Image, ImageBarrier)]) {
    let barriers: Vec<_> = images
        .iter()
        .map(|(image, b)| {
            vk::ImageMemoryBarrier2::default()
                .src_stage_mask(b.src_stage)
                .src_access_mask(b.src_access)
                .dst_stage_mask(b.dst_stage)
                .dst_access_mask(b.dst_access)
                .old_layout(b.old_layout)
                .new_layout(b.new_layout)
                .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .image(image.handle)
                .subresource_range(image.full_range())
        })
        .collect();
    let dep = vk::DependencyInfo::default().image_memory_barriers(&barriers);
    // SAFETY: recording state; the images are alive for the submission.
    unsafe { gpu.device().cmd_pipeline_barrier2(cmd, &dep) };
}

/// A global memory dependency (buffers written by one pass and read by the next).
pub fn memory_barrier(
    gpu: &Gpu,
    cmd: vk::CommandBuffer,
    src: (vk::PipelineStageFlags2, vk::AccessFlags2),
    dst: (vk::PipelineStageFlags2, vk::AccessFlags2),
) {
    let barrier = [vk::MemoryBarrier2::default()
        .src_stage_mask(src.0)
        .src_access_mask(src.1)
        .dst_stage_mask(dst.0)
        .dst_access_mask(dst.1)];
    let dep = vk::DependencyInfo::default().memory_barriers(&barrier);
    // SAFETY: recording state.
    unsafe { gpu.device().cmd_pipeline_barrier2(cmd, &dep) };
}

/// Records a copy of a whole image (in TRANSFER_SRC_OPTIMAL) into a tightly packed buffer.
pub fn copy_image_to_buffer(gpu: &Gpu, cmd: vk::CommandBuffer, image: &Image, buffer: &Buffer) {
    let region = vk::BufferImageCopy::default()
        .image_subresource(vk::ImageSubresourceLayers::default().aspect_mask(image.aspect).layer_count(1))
        .image_extent(vk::Extent3D { width: image.width, height: image.height, depth: 1 });
    // SAFETY: the caller transitioned the image and sized the buffer (`packed_bytes`).
    unsafe {
        gpu.device().cmd_copy_image_to_buffer(
            cmd,
            image.handle,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            buffer.handle,
            &[region],
        )
    };
}

/// Makes host reads of `buffer` see what transfers wrote to it.
pub fn transfer_to_host_barrier(gpu: &Gpu, cmd: vk::CommandBuffer) {
    memory_barrier(
        gpu,
        cmd,
        (vk::PipelineStageFlags2::ALL_TRANSFER, vk::AccessFlags2::TRANSFER_WRITE),
        (vk::PipelineStageFlags2::HOST, vk::AccessFlags2::HOST_READ),
    );
}

/// Starts dynamic rendering into an optional colour target (cleared to `clear`) and a
/// depth target (cleared to 1 = far), with the viewport and scissor covering the depth
/// target.
pub fn begin_rendering(gpu: &Gpu, cmd: vk::CommandBuffer, color: Option<(&Image, [f32; 4])>, depth: &Image) {
    let colors: Vec<_> = color
        .iter()
        .map(|(image, clear)| {
            vk::RenderingAttachmentInfo::default()
                .image_view(image.view)
                .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                .load_op(vk::AttachmentLoadOp::CLEAR)
                .store_op(vk::AttachmentStoreOp::STORE)
                .clear_value(vk::ClearValue { color: vk::ClearColorValue { float32: *clear } })
        })
        .collect();
    let depth_attachment = vk::RenderingAttachmentInfo::default()
        .image_view(depth.view)
        .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
        .load_op(vk::AttachmentLoadOp::CLEAR)
        .store_op(vk::AttachmentStoreOp::STORE)
        .clear_value(vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 1.0, stencil: 0 } });
    let area = vk::Rect2D { offset: vk::Offset2D::default(), extent: depth.extent() };
    let info = vk::RenderingInfo::default()
        .render_area(area)
        .layer_count(1)
        .color_attachments(&colors)
        .depth_attachment(&depth_attachment);
    start_rendering(gpu, cmd, &info);
}

/// Begins `info` and sets the viewport and scissor to its render area (depth 0..1): the
/// pipelines take both as dynamic state.
pub(crate) fn start_rendering(gpu: &Gpu, cmd: vk::CommandBuffer, info: &vk::RenderingInfo) {
    let area = info.render_area;
    let viewport = vk::Viewport {
        x: area.offset.x as f32,
        y: area.offset.y as f32,
        width: area.extent.width as f32,
        height: area.extent.height as f32,
        min_depth: 0.0,
        max_depth: 1.0,
    };
    let device = gpu.device();
    // SAFETY: recording state; the caller put the attachments in the layouts `info` names.
    unsafe {
        device.cmd_begin_rendering(cmd, info);
        device.cmd_set_viewport(cmd, 0, &[viewport]);
        device.cmd_set_scissor(cmd, 0, &[area]);
    }
}

pub fn end_rendering(gpu: &Gpu, cmd: vk::CommandBuffer) {
    // SAFETY: inside a rendering scope begun by `begin_rendering`.
    unsafe { gpu.device().cmd_end_rendering(cmd) };
}

/// Draws `index_count` indices of a u32 index buffer.
pub fn draw_indexed(gpu: &Gpu, cmd: vk::CommandBuffer, indices: &Buffer, index_count: u32) {
    // SAFETY: recording state inside a rendering scope with a pipeline bound.
    unsafe {
        gpu.device().cmd_bind_index_buffer(cmd, indices.handle, 0, vk::IndexType::UINT32);
        gpu.device().cmd_draw_indexed(cmd, index_count, 1, 0, 0, 0);
    }
    gpu.0.settle.after_draw(gpu.device(), cmd);
}

/// Draws `index_count` indices of a u32 index buffer from `first_index` on, each
/// offset by `vertex_offset` (which `gl_VertexIndex` includes): one of several meshes
/// packed into the same buffers.
pub fn draw_indexed_range(
    gpu: &Gpu,
    cmd: vk::CommandBuffer,
    indices: &Buffer,
    (first_index, index_count): (u32, u32),
    vertex_offset: i32,
) {
    // SAFETY: recording state inside a rendering scope with a pipeline bound; the range
    // lies in the index buffer (the caller packed it).
    unsafe {
        gpu.device().cmd_bind_index_buffer(cmd, indices.handle, 0, vk::IndexType::UINT32);
        gpu.device().cmd_draw_indexed(cmd, index_count, 1, first_index, vertex_offset, 0);
    }
    gpu.0.settle.after_draw(gpu.device(), cmd);
}

/// Sets the scissor (dynamic state) for the draws that follow.
pub fn set_scissor(gpu: &Gpu, cmd: vk::CommandBuffer, rect: vk::Rect2D) {
    // SAFETY: recording state; the pipelines take the scissor as dynamic state.
    unsafe { gpu.device().cmd_set_scissor(cmd, 0, &[rect]) };
}

pub fn dispatch(gpu: &Gpu, cmd: vk::CommandBuffer, groups_x: u32) {
    // SAFETY: recording state with a compute pipeline bound.
    unsafe { gpu.device().cmd_dispatch(cmd, groups_x, 1, 1) };
}

/// Records a copy of all of `src` into the start of `dst`.
pub fn copy_buffer(gpu: &Gpu, cmd: vk::CommandBuffer, src: &Buffer, dst: &Buffer) {
    let region = vk::BufferCopy::default().size(src.size.min(dst.size));
    // SAFETY: recording state; both buffers outlive the submission.
    unsafe { gpu.device().cmd_copy_buffer(cmd, src.handle, dst.handle, &[region]) };
}

/// Records a texture upload: `staging` (tightly packed) replaces all of `image`, whose
/// old contents in `old_layout` are not needed, and the image ends in
/// SHADER_READ_ONLY_OPTIMAL for fragment shaders. Overwriting what `last_reader` read is
/// write after read, so an execution dependency on that stage is all the first barrier
/// needs (NONE when nothing read it).
pub fn upload_texture(
    gpu: &Gpu,
    cmd: vk::CommandBuffer,
    staging: &Buffer,
    image: &Image,
    old_layout: vk::ImageLayout,
    last_reader: vk::PipelineStageFlags2,
) {
    let whole = vk::Rect2D { offset: vk::Offset2D::default(), extent: image.extent() };
    upload_texture_region(gpu, cmd, staging, image, whole, old_layout, last_reader);
}

/// [`upload_texture`] of one rectangle: `staging` holds `region`'s texels tightly packed,
/// and the rest of the image keeps its contents (so `old_layout` must be the one they
/// are in, unless `region` is the whole image).
pub fn upload_texture_region(
    gpu: &Gpu,
    cmd: vk::CommandBuffer,
    staging: &Buffer,
    image: &Image,
    region: vk::Rect2D,
    old_layout: vk::ImageLayout,
    last_reader: vk::PipelineStageFlags2,
) {
    let to_transfer = ImageBarrier {
        src_stage: last_reader,
        src_access: vk::AccessFlags2::NONE,
        dst_stage: vk::PipelineStageFlags2::ALL_TRANSFER,
        dst_access: vk::AccessFlags2::TRANSFER_WRITE,
        old_layout,
        new_layout: vk::ImageLayout::TRANSFER_DST_OPTIMAL,
    };
    image_barrier(gpu, cmd, image, to_transfer);
    copy_buffer_to_image_region(gpu, cmd, staging, image, region);
    let to_shader = ImageBarrier {
        src_stage: vk::PipelineStageFlags2::ALL_TRANSFER,
        src_access: vk::AccessFlags2::TRANSFER_WRITE,
        dst_stage: vk::PipelineStageFlags2::FRAGMENT_SHADER,
        dst_access: vk::AccessFlags2::SHADER_SAMPLED_READ,
        old_layout: vk::ImageLayout::TRANSFER_DST_OPTIMAL,
        new_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
    };
    image_barrier(gpu, cmd, image, to_shader);
}

/// Records a copy of a tightly packed buffer into a whole image in TRANSFER_DST_OPTIMAL.
pub fn copy_buffer_to_image(gpu: &Gpu, cmd: vk::CommandBuffer, buffer: &Buffer, image: &Image) {
    let whole = vk::Rect2D { offset: vk::Offset2D::default(), extent: image.extent() };
    copy_buffer_to_image_region(gpu, cmd, buffer, image, whole);
}

/// Records a copy of a tightly packed buffer into `region` of an image in
/// TRANSFER_DST_OPTIMAL.
fn copy_buffer_to_image_region(
    gpu: &Gpu,
    cmd: vk::CommandBuffer,
    buffer: &Buffer,
    image: &Image,
    region: vk::Rect2D,
) {
    assert!(
        buffer.size >= region.extent.width as u64 * region.extent.height as u64 * texel_bytes(image.format),
        "the staging buffer holds the region"
    );
    let copy = vk::BufferImageCopy::default()
        .image_subresource(vk::ImageSubresourceLayers::default().aspect_mask(image.aspect).layer_count(1))
        .image_offset(vk::Offset3D { x: region.offset.x, y: region.offset.y, z: 0 })
        .image_extent(vk::Extent3D { width: region.extent.width, height: region.extent.height, depth: 1 });
    // SAFETY: the caller transitioned the image; the assertion checked the buffer's size,
    // and Vulkan's validation checks the region against the image.
    unsafe {
        gpu.device().cmd_copy_buffer_to_image(
            cmd,
            buffer.handle,
            image.handle,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            &[copy],
        )
    };
}
