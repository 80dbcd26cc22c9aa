//! Shading: the per-vertex VPL gather (compute) and the final raster.
//!
//! Both passes share one descriptor set, the "frame set" declared in
//! `shaders-glsl/common.glsl`: the frame uniforms, the scene's structure-of-arrays
//! buffers, the per-vertex irradiance, the VPLs and the direct shadow map.
use super::settings::MAX_INDIRECT_MAPS;
use crate::gpu::pipeline::Binding;
use crate::gpu::{
    self, vk, Buffer, ComputePipeline, DescriptorSet, Gpu, GpuResult, GraphicsPipeline, GraphicsPipelineDesc,
    Image, SetLayout,
};
use bytemuck::{Pod, Zeroable};

/// Threads per workgroup of `gather.comp` (its TILE).
pub const GATHER_GROUP: u32 = 128;
pub const COLOR_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// `FrameUniforms` of common.glsl, std140 (every member is 16-byte aligned).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct FrameUniforms {
    pub view_proj: [f32; 16],
    pub light_view_proj: [f32; 16],
    pub light_position: [f32; 4],
    pub light_direction: [f32; 4],
    pub light_radiance: [f32; 4],
    pub cone: [f32; 4],
    pub shadow: [f32; 4],
    pub counts: [u32; 4],
    pub gather: [f32; 4],
    pub shadows: [u32; 4],
    pub indirect_size: [f32; 4],
}

/// The buffers and images the frame set points at.
pub struct FrameInputs<'a> {
    pub uniforms: &'a Buffer,
    pub positions: &'a Buffer,
    pub normals: &'a Buffer,
    pub albedo: &'a Buffer,
    pub irradiance: &'a Buffer,
    pub vpls: &'a Buffer,
    pub direct_shadow_map: &'a Image,
    pub shadow_sampler: vk::Sampler,
    /// Per indirect map: its view-projection and normal offset.
    pub indirect_info: &'a Buffer,
    /// The indirect shadow maps (may be empty).
    pub indirect_maps: &'a [Image],
    pub nearest_sampler: vk::Sampler,
    pub visibility: &'a Buffer,
}

/// The shared layout and set of both passes.
pub struct FrameSet {
    pub set: DescriptorSet,
    pub layout: SetLayout,
}

impl FrameSet {
    pub fn new(gpu: &Gpu, inputs: &FrameInputs) -> GpuResult<FrameSet> {
        use vk::ShaderStageFlags as S;
        let all = S::VERTEX | S::FRAGMENT | S::COMPUTE;
        let bindings = [
            Binding::uniform(0, all),
            Binding::storage(1, S::VERTEX | S::COMPUTE),
            Binding::storage(2, S::VERTEX | S::COMPUTE),
            Binding::storage(3, S::VERTEX | S::COMPUTE),
            Binding::storage(4, S::VERTEX | S::COMPUTE),
            Binding::storage(5, S::COMPUTE),
            Binding::sampled(6, S::FRAGMENT, 1),
            Binding::storage(7, S::COMPUTE),
            Binding::images(8, S::COMPUTE, MAX_INDIRECT_MAPS),
            Binding::sampler(9, S::COMPUTE),
            Binding::storage(10, S::COMPUTE),
        ];
        let layout = SetLayout::new(gpu, &bindings, None)?;
        let set = DescriptorSet::new(gpu, &layout)?;
        set.write_uniform(0, inputs.uniforms);
        for (binding, buffer) in
            [inputs.positions, inputs.normals, inputs.albedo, inputs.irradiance, inputs.vpls]
                .into_iter()
                .enumerate()
        {
            set.write_storage(binding as u32 + 1, buffer);
        }
        let read_only = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;
        set.write_images(6, &[inputs.direct_shadow_map.view], inputs.shadow_sampler, read_only);
        set.write_storage(7, inputs.indirect_info);
        // Every slot of the map array needs a valid image; unused slots repeat the direct
        // map, which the shader never reads through them.
        let views: Vec<vk::ImageView> = (0..MAX_INDIRECT_MAPS as usize)
            .map(|i| inputs.indirect_maps.get(i).unwrap_or(inputs.direct_shadow_map).view)
            .collect();
        set.write_sampled_images(8, &views, read_only);
        set.write_sampler(9, inputs.nearest_sampler);
        set.write_storage(10, inputs.visibility);
        Ok(FrameSet { set, layout })
    }
}

/// The per-vertex gather: one thread per vertex, VPLs tiled through shared memory.
pub struct GatherPass {
    gpu: Gpu,
    pipeline: ComputePipeline,
}

impl GatherPass {
    pub fn new(gpu: &Gpu, frame_set: &FrameSet) -> GpuResult<GatherPass> {
        let pipeline = ComputePipeline::new(gpu, gpu::shaders::GATHER_COMP, &frame_set.layout)?;
        Ok(GatherPass { gpu: gpu.clone(), pipeline })
    }

    /// Records the gather and makes its output visible to the raster's vertex stage.
    pub fn record(&self, cmd: vk::CommandBuffer, frame_set: &FrameSet, vertex_count: u32) {
        let gpu = &self.gpu;
        // Last frame's vertex shader read the irradiance this pass overwrites (WAR).
        gpu::commands::memory_barrier(
            gpu,
            cmd,
            (vk::PipelineStageFlags2::VERTEX_SHADER, vk::AccessFlags2::NONE),
            (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::NONE),
        );
        self.pipeline.bind(cmd);
        frame_set.set.bind(cmd, vk::PipelineBindPoint::COMPUTE, &frame_set.layout);
        gpu::commands::dispatch(gpu, cmd, vertex_count.div_ceil(GATHER_GROUP));
        gpu::commands::memory_barrier(
            gpu,
            cmd,
            (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::SHADER_STORAGE_WRITE),
            (vk::PipelineStageFlags2::VERTEX_SHADER, vk::AccessFlags2::SHADER_STORAGE_READ),
        );
    }
}

/// The final raster: direct light per fragment, interpolated per-vertex indirect light.
pub struct ShadePass {
    gpu: Gpu,
    pipeline: GraphicsPipeline,
}

impl ShadePass {
    pub fn new(gpu: &Gpu, frame_set: &FrameSet) -> GpuResult<ShadePass> {
        // No culling: the camera looks into an open box whose walls are single-sided.
        let desc = GraphicsPipelineDesc {
            vertex: gpu::shaders::SHADE_VERT,
            fragment: Some(gpu::shaders::SHADE_FRAG),
            color_format: Some(COLOR_FORMAT),
            depth_format: DEPTH_FORMAT,
            cull: vk::CullModeFlags::NONE,
        };
        let pipeline = GraphicsPipeline::new(gpu, &desc, &frame_set.layout)?;
        Ok(ShadePass { gpu: gpu.clone(), pipeline })
    }

    /// Records the raster into `color` and `depth`; `color` ends in TRANSFER_SRC for
    /// readback.
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        frame_set: &FrameSet,
        color: &Image,
        depth: &Image,
        indices: &Buffer,
        index_count: u32,
    ) {
        let gpu = &self.gpu;
        gpu::commands::image_barriers(
            gpu,
            cmd,
            &[
                (
                    color,
                    gpu::ImageBarrier {
                        src_stage: vk::PipelineStageFlags2::ALL_TRANSFER,
                        src_access: vk::AccessFlags2::NONE,
                        dst_stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
                        dst_access: vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
                        old_layout: vk::ImageLayout::UNDEFINED,
                        new_layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                    },
                ),
                (
                    depth,
                    gpu::ImageBarrier {
                        src_stage: vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
                        src_access: vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE,
                        dst_stage: vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS
                            | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
                        dst_access: vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE
                            | vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_READ,
                        old_layout: vk::ImageLayout::UNDEFINED,
                        new_layout: vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL,
                    },
                ),
            ],
        );
        gpu::commands::begin_rendering(gpu, cmd, Some((color, [0.0, 0.0, 0.0, 1.0])), depth);
        self.pipeline.bind(cmd);
        frame_set.set.bind(cmd, vk::PipelineBindPoint::GRAPHICS, &frame_set.layout);
        gpu::commands::draw_indexed(gpu, cmd, indices, index_count);
        gpu::commands::end_rendering(gpu, cmd);
        gpu::commands::image_barrier(
            gpu,
            cmd,
            color,
            gpu::ImageBarrier {
                src_stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
                src_access: vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
                dst_stage: vk::PipelineStageFlags2::ALL_TRANSFER,
                dst_access: vk::AccessFlags2::TRANSFER_READ,
                old_layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                new_layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            },
        );
    }
}
