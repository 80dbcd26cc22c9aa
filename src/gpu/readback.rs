//! One-shot readbacks and uploads outside the frame loop (tests, reports, scene upload):
//! each stalls the CPU on purpose, so none of them belongs in a frame.
use super::{commands, Buffer, BufferDesc, Gpu, GpuResult, Image, ImageBarrier, MemoryKind, MemoryLocation};
use ash::vk;

/// The name of the staging buffer [`upload_image`] copies through.
pub const IMAGE_UPLOAD: &str = "image upload";
/// The name of the staging buffer [`write_buffer`] copies through.
pub const BUFFER_UPLOAD: &str = "buffer upload";

/// A host-visible buffer holding `data`, to copy from.
fn upload_staging(gpu: &Gpu, name: &str, data: &[u8]) -> GpuResult<Buffer> {
    let host = Buffer::new(gpu, &BufferDesc::upload_staging(name, data.len() as u64))?;
    host.write(0, data);
    Ok(host)
}

/// A host-visible (preferably cached) buffer of `size` bytes, to copy into and read.
fn readback_staging(gpu: &Gpu, name: &str, size: u64) -> GpuResult<Buffer> {
    let desc = BufferDesc {
        name,
        kind: MemoryKind::Staging,
        size,
        usage: vk::BufferUsageFlags::TRANSFER_DST,
        location: MemoryLocation::GpuToCpu,
    };
    Buffer::new(gpu, &desc)
}

/// Copies a device buffer last written by `written_by` shaders into a host-visible one
/// and reads it.
pub fn read_buffer<T: bytemuck::Pod>(
    gpu: &Gpu,
    buffer: &Buffer,
    written_by: vk::PipelineStageFlags2,
) -> GpuResult<Vec<T>> {
    let host = readback_staging(gpu, "readback staging", buffer.size)?;
    commands::one_shot(gpu, |cmd| {
        commands::memory_barrier(
            gpu,
            cmd,
            (written_by, vk::AccessFlags2::SHADER_STORAGE_WRITE),
            (vk::PipelineStageFlags2::ALL_TRANSFER, vk::AccessFlags2::TRANSFER_READ),
        );
        commands::copy_buffer(gpu, cmd, buffer, &host);
        commands::transfer_to_host_barrier(gpu, cmd);
    })?;
    Ok(host.read())
}

/// Reads a depth image that is in SHADER_READ_ONLY_OPTIMAL, and puts it back there.
pub fn read_depth_image(gpu: &Gpu, image: &Image) -> GpuResult<Vec<f32>> {
    let host = readback_staging(gpu, "depth readback", image.packed_bytes())?;
    let shaders = vk::PipelineStageFlags2::FRAGMENT_SHADER | vk::PipelineStageFlags2::COMPUTE_SHADER;
    commands::one_shot(gpu, |cmd| {
        commands::image_barrier(
            gpu,
            cmd,
            image,
            ImageBarrier {
                src_stage: shaders,
                src_access: vk::AccessFlags2::NONE,
                dst_stage: vk::PipelineStageFlags2::ALL_TRANSFER,
                dst_access: vk::AccessFlags2::TRANSFER_READ,
                old_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                new_layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            },
        );
        commands::copy_image_to_buffer(gpu, cmd, image, &host);
        commands::image_barrier(
            gpu,
            cmd,
            image,
            ImageBarrier {
                src_stage: vk::PipelineStageFlags2::ALL_TRANSFER,
                src_access: vk::AccessFlags2::NONE,
                dst_stage: shaders,
                dst_access: vk::AccessFlags2::SHADER_SAMPLED_READ,
                old_layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                new_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            },
        );
        commands::transfer_to_host_barrier(gpu, cmd);
    })?;
    Ok(host.read())
}

/// Fills a freshly created image (UNDEFINED) with tightly packed texels and leaves it in
/// SHADER_READ_ONLY_OPTIMAL for fragment shaders.
pub fn upload_image(gpu: &Gpu, image: &Image, texels: &[u8]) -> GpuResult<()> {
    let host = upload_staging(gpu, IMAGE_UPLOAD, texels)?;
    commands::one_shot(gpu, |cmd| {
        let nothing_read_it = vk::PipelineStageFlags2::NONE;
        commands::upload_texture(gpu, cmd, &host, image, vk::ImageLayout::UNDEFINED, nothing_read_it);
    })
}

/// Overwrites a device buffer that shaders of earlier submissions may still read
/// (`read_by`), through a staging copy ordered after them and before later readers.
pub fn write_buffer(
    gpu: &Gpu,
    buffer: &Buffer,
    data: &[u8],
    read_by: vk::PipelineStageFlags2,
) -> GpuResult<()> {
    let host = upload_staging(gpu, BUFFER_UPLOAD, data)?;
    commands::one_shot(gpu, |cmd| {
        let transfer = (vk::PipelineStageFlags2::ALL_TRANSFER, vk::AccessFlags2::TRANSFER_WRITE);
        commands::memory_barrier(gpu, cmd, (read_by, vk::AccessFlags2::NONE), transfer);
        commands::copy_buffer(gpu, cmd, &host, buffer);
        commands::memory_barrier(gpu, cmd, transfer, (read_by, vk::AccessFlags2::SHADER_STORAGE_READ));
    })
}
