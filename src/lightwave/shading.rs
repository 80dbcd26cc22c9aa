//! Shading: the per-vertex VPL gather (compute) and the final raster.
//!
//! Both passes share one descriptor set, the "frame set" declared in
//! `shaders-glsl/common.glsl`: the frame uniforms, the scene's structure-of-arrays
//! buffers, the per-vertex irradiance, the VPLs and the direct shadow map.
use super::scene_gpu::{SceneBuffers, TextureAtlas};
use super::settings::{GatherSchedule, MAX_INDIRECT_MAPS};
use crate::gpu::pipeline::Binding;
use crate::gpu::{
    self, vk, Buffer, ComputePipeline, DescriptorSet, Gpu, GpuResult, GraphicsPipeline, GraphicsPipelineDesc,
    Image, SetLayout,
};
use bytemuck::{Pod, Zeroable};

impl GatherSchedule {
    /// `Auto` resolved for the device: blocked on CPU devices, tiled elsewhere.
    pub fn resolve(self, gpu: &Gpu) -> GatherSchedule {
        match self {
            GatherSchedule::Auto if gpu.is_cpu() => GatherSchedule::Blocked,
            GatherSchedule::Auto => GatherSchedule::Tiled,
            chosen => chosen,
        }
    }
    /// Vertices one workgroup gathers.
    fn vertices_per_group(self) -> u32 {
        match self {
            GatherSchedule::Tiled | GatherSchedule::Auto => 128,
            GatherSchedule::Blocked => 64 * 8,
        }
    }
    fn spirv(self) -> &'static [u8] {
        match self {
            GatherSchedule::Tiled | GatherSchedule::Auto => gpu::shaders::GATHER_TILED_COMP,
            GatherSchedule::Blocked => gpu::shaders::GATHER_BLOCKED_COMP,
        }
    }
}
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
    pub clusters: [u32; 4],
}

/// The buffers and images a frame set points at. A frame slot owns `uniforms`, `vpls`,
/// `indirect_info` and `transforms` (the CPU rewrites them while the other slot is in
/// flight); the rest is shared.
pub struct FrameInputs<'a> {
    pub uniforms: &'a Buffer,
    pub scene: &'a SceneBuffers,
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
    pub transforms: &'a Buffer,
    pub atlas: &'a TextureAtlas,
    /// The clustered estimator's table (one uvec4 per cluster).
    pub clusters: &'a Buffer,
    /// The near field: per vertex its range of samples, and the samples.
    pub near_ranges: &'a Buffer,
    pub near_samples: &'a Buffer,
}

/// The layout of the frame set (common.glsl's bindings), shared by both passes.
pub fn frame_layout(gpu: &Gpu) -> GpuResult<SetLayout> {
    use vk::ShaderStageFlags as S;
    let (all, vc) = (S::VERTEX | S::FRAGMENT | S::COMPUTE, S::VERTEX | S::COMPUTE);
    let bindings = [
        Binding::uniform(0, all),
        Binding::storage(1, vc),
        Binding::storage(2, vc),
        Binding::storage(3, vc),
        Binding::storage(4, vc),
        Binding::storage(5, S::COMPUTE),
        Binding::sampled(6, S::FRAGMENT, 1),
        Binding::storage(7, S::COMPUTE),
        Binding::images(8, S::COMPUTE, MAX_INDIRECT_MAPS),
        Binding::sampler(9, S::COMPUTE),
        Binding::storage(10, S::COMPUTE),
        Binding::storage(11, vc),
        Binding::storage(12, vc),
        Binding::storage(13, S::VERTEX),
        Binding::storage(14, S::FRAGMENT),
        Binding::sampled(15, S::FRAGMENT, 1),
        Binding::storage(16, S::COMPUTE),
        Binding::storage(17, S::COMPUTE),
        Binding::storage(18, S::COMPUTE),
        // The direct shadow map again, unfiltered: the near field's visibility.
        Binding::images(19, S::COMPUTE, 1),
    ];
    SetLayout::new(gpu, &bindings, None)
}

/// One frame slot's descriptor set on [`frame_layout`].
pub fn frame_set(gpu: &Gpu, layout: &SetLayout, inputs: &FrameInputs) -> GpuResult<DescriptorSet> {
    let set = DescriptorSet::new(gpu, layout)?;
    let scene = inputs.scene;
    set.write_uniform(0, inputs.uniforms);
    let storage = [
        (1, &scene.positions),
        (2, &scene.normals),
        (3, &scene.albedo),
        (4, inputs.irradiance),
        (5, inputs.vpls),
        (7, inputs.indirect_info),
        (10, inputs.visibility),
        (11, &scene.object_of_vertex),
        (12, inputs.transforms),
        (13, &scene.texcoords),
        (14, &inputs.atlas.rects),
        (16, inputs.clusters),
        (17, inputs.near_ranges),
        (18, inputs.near_samples),
    ];
    for (binding, buffer) in storage {
        set.write_storage(binding, buffer);
    }
    let read_only = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;
    set.write_images(6, &[inputs.direct_shadow_map.view], inputs.shadow_sampler, read_only);
    // Every slot of the map array needs a valid image; unused slots repeat the direct
    // map, which the shader never reads through them.
    let views: Vec<vk::ImageView> = (0..MAX_INDIRECT_MAPS as usize)
        .map(|i| inputs.indirect_maps.get(i).unwrap_or(inputs.direct_shadow_map).view)
        .collect();
    set.write_sampled_images(8, &views, read_only);
    set.write_sampler(9, inputs.nearest_sampler);
    set.write_sampled_images(19, &[inputs.direct_shadow_map.view], read_only);
    set.write_images(15, &[inputs.atlas.image.view], inputs.atlas.sampler.handle, read_only);
    Ok(set)
}

/// The per-vertex gather: one thread per vertex, VPLs tiled through shared memory.
pub struct GatherPass {
    gpu: Gpu,
    pipeline: ComputePipeline,
    pub schedule: GatherSchedule,
}

impl GatherPass {
    pub fn new(gpu: &Gpu, layout: &SetLayout, schedule: GatherSchedule) -> GpuResult<GatherPass> {
        let schedule = schedule.resolve(gpu);
        let pipeline = ComputePipeline::new(gpu, schedule.spirv(), layout)?;
        Ok(GatherPass { gpu: gpu.clone(), pipeline, schedule })
    }

    /// Records the gather and makes its output visible to the raster's vertex stage.
    pub fn record(&self, cmd: vk::CommandBuffer, layout: &SetLayout, set: &DescriptorSet, vertex_count: u32) {
        let gpu = &self.gpu;
        // Last frame's vertex shader read the irradiance this pass overwrites (WAR).
        gpu::commands::memory_barrier(
            gpu,
            cmd,
            (vk::PipelineStageFlags2::VERTEX_SHADER, vk::AccessFlags2::NONE),
            (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::NONE),
        );
        self.pipeline.bind(cmd);
        set.bind(cmd, vk::PipelineBindPoint::COMPUTE, layout);
        gpu::commands::dispatch(gpu, cmd, vertex_count.div_ceil(self.schedule.vertices_per_group()));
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
    pub fn new(gpu: &Gpu, layout: &SetLayout) -> GpuResult<ShadePass> {
        // No culling: the camera looks into an open box whose walls are single-sided.
        let desc = GraphicsPipelineDesc {
            vertex: gpu::shaders::SHADE_VERT,
            fragment: Some(gpu::shaders::SHADE_FRAG),
            color_format: Some(COLOR_FORMAT),
            depth_format: DEPTH_FORMAT,
            cull: vk::CullModeFlags::NONE,
            blend: false,
        };
        let pipeline = GraphicsPipeline::new(gpu, &desc, layout)?;
        Ok(ShadePass { gpu: gpu.clone(), pipeline })
    }

    /// Records the raster into `color` and `depth`; `color` ends in TRANSFER_SRC for
    /// readback.
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        (layout, set): (&SetLayout, &DescriptorSet),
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
        set.bind(cmd, vk::PipelineBindPoint::GRAPHICS, layout);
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
