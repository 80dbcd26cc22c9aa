//! Shading: the per-vertex VPL gather (compute) and the final raster.
//!
//! Both passes share one descriptor set, the "frame set" (its binding numbers in
//! `interface.rs`, declared in `shaders-glsl/common.glsl` and the shaders): the frame
//! uniforms, the scene's structure-of-arrays buffers, the per-vertex irradiance, the
//! VPLs, the shadow maps and the near field.
use super::interface::VIS_NONE;
use super::scene_gpu::{SceneBuffers, TextureAtlas};
use super::settings::{GatherMethod, GatherSchedule, RenderSettings, Visibility, MAX_INDIRECT_MAPS};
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
    /// Vertices one workgroup gathers: the full gather's tiled shader has 128
    /// invocations, its blocked one 64 of `BLOCKED_VERTICES` each; the cut's workgroup
    /// is one tile of `CUT_TILE` vertices, which share its cut (light_tree.rs).
    fn vertices_per_group(self, method: GatherMethod) -> u32 {
        use super::interface::{BLOCKED_VERTICES, CUT_TILE};
        match (self, method) {
            (_, GatherMethod::Cut) => CUT_TILE,
            (GatherSchedule::Tiled | GatherSchedule::Auto, GatherMethod::Full) => 128,
            (GatherSchedule::Blocked, GatherMethod::Full) => 64 * BLOCKED_VERTICES,
        }
    }
    /// The shader of this schedule for `method`: the cut has pipelines of its own, whose
    /// code a full gather should not wait for lavapipe to compile.
    fn spirv(self, method: GatherMethod) -> &'static [u8] {
        use gpu::shaders as s;
        match (self, method) {
            (GatherSchedule::Tiled | GatherSchedule::Auto, GatherMethod::Full) => s::GATHER_TILED_COMP,
            (GatherSchedule::Blocked, GatherMethod::Full) => s::GATHER_BLOCKED_COMP,
            (GatherSchedule::Tiled | GatherSchedule::Auto, GatherMethod::Cut) => s::GATHER_CUT_TILED_COMP,
            (GatherSchedule::Blocked, GatherMethod::Cut) => s::GATHER_CUT_BLOCKED_COMP,
        }
    }
}
pub const COLOR_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// `FrameUniforms` of the generated `frame_uniforms.glsl` (std140), member for member as
/// `interface::FRAME_UNIFORMS` lists them; the test below holds the offsets to std140's.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct FrameUniforms {
    pub view_proj: [f32; 16],
    pub light_view_proj: [f32; 16],
    pub light_position: [f32; 4],
    pub light_direction: [f32; 4],
    pub light_radiance: [f32; 4],
    pub falloff_scale: f32,
    pub falloff_offset: f32,
    pub direct_texel_u: f32,
    pub direct_texel_v: f32,
    pub direct_normal_offset: f32,
    pub vertex_count: u32,
    pub vpl_count: u32,
    pub mode: u32,
    pub direct_per_vertex: u32,
    pub d_min2: f32,
    pub near_cut2: f32,
    pub near_weight: f32,
    pub indirect_map_count: u32,
    pub steps: u32,
    pub indirect_width: f32,
    pub indirect_height: f32,
    pub outside_lit: u32,
    pub cluster_count: u32,
    pub cut_gather: u32,
    pub cut_error: f32,
    pub cut_list_stride: u32,
    pub tree_nodes: u32,
    /// Pads the struct to a multiple of 16 bytes, as std140 rounds the block.
    pub unused_0: u32,
    pub unused_1: u32,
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
    /// The integrated method's in-between VPLs, pair-major (see vpl::in_between_vpls).
    pub step_eyes: &'a Buffer,
    /// The cut gather's light forest and its tiles' cuts (see light_tree.rs).
    pub light_tree: &'a Buffer,
    pub cut_lists: &'a Buffer,
}

/// The layout of the frame set (common.glsl's bindings), shared by both passes.
pub fn frame_layout(gpu: &Gpu) -> GpuResult<SetLayout> {
    use vk::ShaderStageFlags as S;
    let (all, vc) = (S::VERTEX | S::FRAGMENT | S::COMPUTE, S::VERTEX | S::COMPUTE);
    use super::interface::frame as b;
    let bindings = [
        Binding::uniform(b::UNIFORMS, all),
        Binding::storage(b::POSITIONS, vc),
        Binding::storage(b::NORMALS, vc),
        Binding::storage(b::ALBEDO, vc),
        Binding::storage(b::IRRADIANCE, vc),
        Binding::storage(b::VPLS, S::COMPUTE),
        Binding::sampled(b::DIRECT_SHADOW_MAP, S::FRAGMENT, 1),
        Binding::storage(b::INDIRECT_MAPS, S::COMPUTE),
        Binding::images(b::INDIRECT_DEPTH, S::COMPUTE, MAX_INDIRECT_MAPS),
        Binding::sampler(b::NEAREST_SAMPLER, S::COMPUTE),
        Binding::storage(b::VISIBILITY, S::COMPUTE),
        Binding::storage(b::OBJECT_OF_VERTEX, vc),
        Binding::storage(b::OBJECT_TRANSFORMS, vc),
        Binding::storage(b::TEXCOORDS, S::VERTEX),
        Binding::storage(b::TEXTURE_RECTS, S::FRAGMENT),
        Binding::sampled(b::ATLAS, S::FRAGMENT, 1),
        Binding::storage(b::CLUSTERS, S::COMPUTE),
        Binding::storage(b::NEAR_RANGES, S::COMPUTE),
        Binding::storage(b::NEAR_SAMPLES, S::COMPUTE),
        // The direct shadow map again, unfiltered: the near field's visibility.
        Binding::images(b::DIRECT_DEPTH, S::COMPUTE, 1),
        Binding::storage(b::STEP_EYES, S::COMPUTE),
        Binding::storage(b::LIGHT_TREE, S::COMPUTE),
        Binding::storage(b::CUT_LISTS, S::COMPUTE),
    ];
    // The full gather's push constants: the range of VPLs a dispatch takes.
    SetLayout::new(gpu, &bindings, Some((S::COMPUTE, std::mem::size_of::<VplRange>() as u32)))
}

/// The VPLs one dispatch of the gather takes (gather.glsl's `vpl_range`): the full
/// gather runs in ranges of at most [`GATHER_CHUNK`](super::interface::GATHER_CHUNK), the
/// first writing each vertex's light and the others adding theirs; the cut runs in
/// ranges of its lists' entries the same way (its longest list, which the list of every
/// leaf can make longer than one dispatch may loop).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct VplRange {
    first: u32,
    count: u32,
}

impl VplRange {
    /// The ranges a gather of `count` VPLs (the full gather) or list entries (the cut's
    /// longest list) dispatches (one, empty, for none).
    fn chunks(count: u32) -> Vec<VplRange> {
        let chunk = super::interface::GATHER_CHUNK;
        let starts = (0..count.max(1)).step_by(chunk as usize);
        starts.map(|first| VplRange { first, count: chunk.min(count - first) }).collect()
    }
}

/// One frame slot's descriptor set on [`frame_layout`].
pub fn frame_set(gpu: &Gpu, layout: &SetLayout, inputs: &FrameInputs) -> GpuResult<DescriptorSet> {
    use super::interface::frame as b;
    let set = DescriptorSet::new(gpu, layout)?;
    let scene = inputs.scene;
    set.write_uniform(b::UNIFORMS, inputs.uniforms);
    let storage = [
        (b::POSITIONS, &scene.positions),
        (b::NORMALS, &scene.normals),
        (b::ALBEDO, &scene.albedo),
        (b::IRRADIANCE, inputs.irradiance),
        (b::VPLS, inputs.vpls),
        (b::INDIRECT_MAPS, inputs.indirect_info),
        (b::VISIBILITY, inputs.visibility),
        (b::OBJECT_OF_VERTEX, &scene.object_of_vertex),
        (b::OBJECT_TRANSFORMS, inputs.transforms),
        (b::TEXCOORDS, &scene.texcoords),
        (b::TEXTURE_RECTS, &inputs.atlas.rects),
        (b::CLUSTERS, inputs.clusters),
        (b::NEAR_RANGES, inputs.near_ranges),
        (b::NEAR_SAMPLES, inputs.near_samples),
        (b::STEP_EYES, inputs.step_eyes),
        (b::LIGHT_TREE, inputs.light_tree),
        (b::CUT_LISTS, inputs.cut_lists),
    ];
    for (binding, buffer) in storage {
        set.write_storage(binding, buffer);
    }
    let read_only = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;
    set.write_images(
        b::DIRECT_SHADOW_MAP,
        &[inputs.direct_shadow_map.view],
        inputs.shadow_sampler,
        read_only,
    );
    // Every slot of the map array needs a valid image; unused slots repeat the direct
    // map, which the shader never reads through them.
    let views: Vec<vk::ImageView> = (0..MAX_INDIRECT_MAPS as usize)
        .map(|i| inputs.indirect_maps.get(i).unwrap_or(inputs.direct_shadow_map).view)
        .collect();
    set.write_sampled_images(b::INDIRECT_DEPTH, &views, read_only);
    set.write_sampler(b::NEAREST_SAMPLER, inputs.nearest_sampler);
    set.write_sampled_images(b::DIRECT_DEPTH, &[inputs.direct_shadow_map.view], read_only);
    set.write_images(b::ATLAS, &[inputs.atlas.image.view], inputs.atlas.sampler.handle, read_only);
    Ok(set)
}

/// What a gather pipeline is specialised for (`interface::specialization`): the
/// settings, fixed for a renderer's life, that decide which code the gather runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GatherVariant {
    /// `VIS_NONE`, `VIS_ACCURATE` or `VIS_INTEGRATED`.
    pub visibility: u32,
    /// Clustered visibility (only with a visibility method).
    pub clustered: bool,
    /// The surface wave's near field is gathered.
    pub near_field: bool,
}

impl GatherVariant {
    pub fn of(settings: &RenderSettings) -> GatherVariant {
        let visibility = settings.mode.visibility_method();
        GatherVariant {
            visibility,
            clustered: settings.visibility == Visibility::Clustered && visibility != VIS_NONE,
            near_field: settings.uses_near_field(),
        }
    }

    /// The pipeline's specialization constants, as (constant id, value).
    fn constants(self) -> [(u32, u32); 3] {
        use super::interface::specialization as id;
        [
            (id::VISIBILITY, self.visibility),
            (id::CLUSTERED, self.clustered as u32),
            (id::NEAR_FIELD, self.near_field as u32),
        ]
    }
}

/// The per-vertex gather: one thread per vertex, VPLs tiled through shared memory.
pub struct GatherPass {
    gpu: Gpu,
    pipeline: ComputePipeline,
    pub schedule: GatherSchedule,
    method: GatherMethod,
}

impl GatherPass {
    /// The gather `settings` ask for: its method (full or cut), its schedule (resolved
    /// for the device), specialised for their visibility and near field.
    pub fn new(gpu: &Gpu, layout: &SetLayout, settings: &RenderSettings) -> GpuResult<GatherPass> {
        let (schedule, method) = (settings.gather_schedule.resolve(gpu), settings.gather);
        let constants = GatherVariant::of(settings).constants();
        let pipeline = ComputePipeline::new(gpu, schedule.spirv(method), layout, &constants)?;
        Ok(GatherPass { gpu: gpu.clone(), pipeline, schedule, method })
    }

    /// Records the gather of `count` VPLs (the full gather) or list entries (the cut's
    /// longest list), in ranges of at most `GATHER_CHUNK` (each adding to the last), and
    /// makes its output visible to the raster's vertex stage.
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        (layout, set): (&SetLayout, &DescriptorSet),
        vertex_count: u32,
        count: u32,
    ) {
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
        for (i, range) in VplRange::chunks(count).iter().enumerate() {
            if i > 0 {
                // Each range adds to what the ones before it wrote (RAW and WAW).
                let storage = vk::AccessFlags2::SHADER_STORAGE_READ | vk::AccessFlags2::SHADER_STORAGE_WRITE;
                gpu::commands::memory_barrier(
                    gpu,
                    cmd,
                    (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::SHADER_STORAGE_WRITE),
                    (vk::PipelineStageFlags2::COMPUTE_SHADER, storage),
                );
            }
            layout.push(cmd, bytemuck::bytes_of(range));
            gpu::commands::dispatch(
                gpu,
                cmd,
                vertex_count.div_ceil(self.schedule.vertices_per_group(self.method)),
            );
        }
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

#[cfg(test)]
mod tests {
    use super::FrameUniforms;
    use crate::lightwave::interface::{std140_offsets, FRAME_UNIFORMS};
    use std::mem::{offset_of, size_of};

    #[test]
    fn the_uniform_struct_has_the_generated_blocks_std140_layout() {
        let rust = [
            ("view_proj", offset_of!(FrameUniforms, view_proj)),
            ("light_view_proj", offset_of!(FrameUniforms, light_view_proj)),
            ("light_position", offset_of!(FrameUniforms, light_position)),
            ("light_direction", offset_of!(FrameUniforms, light_direction)),
            ("light_radiance", offset_of!(FrameUniforms, light_radiance)),
            ("falloff_scale", offset_of!(FrameUniforms, falloff_scale)),
            ("falloff_offset", offset_of!(FrameUniforms, falloff_offset)),
            ("direct_texel_u", offset_of!(FrameUniforms, direct_texel_u)),
            ("direct_texel_v", offset_of!(FrameUniforms, direct_texel_v)),
            ("direct_normal_offset", offset_of!(FrameUniforms, direct_normal_offset)),
            ("vertex_count", offset_of!(FrameUniforms, vertex_count)),
            ("vpl_count", offset_of!(FrameUniforms, vpl_count)),
            ("mode", offset_of!(FrameUniforms, mode)),
            ("direct_per_vertex", offset_of!(FrameUniforms, direct_per_vertex)),
            ("d_min2", offset_of!(FrameUniforms, d_min2)),
            ("near_cut2", offset_of!(FrameUniforms, near_cut2)),
            ("near_weight", offset_of!(FrameUniforms, near_weight)),
            ("indirect_map_count", offset_of!(FrameUniforms, indirect_map_count)),
            ("steps", offset_of!(FrameUniforms, steps)),
            ("indirect_width", offset_of!(FrameUniforms, indirect_width)),
            ("indirect_height", offset_of!(FrameUniforms, indirect_height)),
            ("outside_lit", offset_of!(FrameUniforms, outside_lit)),
            ("cluster_count", offset_of!(FrameUniforms, cluster_count)),
            ("cut_gather", offset_of!(FrameUniforms, cut_gather)),
            ("cut_error", offset_of!(FrameUniforms, cut_error)),
            ("cut_list_stride", offset_of!(FrameUniforms, cut_list_stride)),
            ("tree_nodes", offset_of!(FrameUniforms, tree_nodes)),
            ("unused_0", offset_of!(FrameUniforms, unused_0)),
            ("unused_1", offset_of!(FrameUniforms, unused_1)),
        ];
        let generated: Vec<(&str, usize)> =
            FRAME_UNIFORMS.iter().map(|f| f.name).zip(std140_offsets()).collect();
        assert_eq!(rust.to_vec(), generated);
        // std140 rounds a block up to 16 bytes; the struct has no tail to lose.
        assert_eq!(size_of::<FrameUniforms>() % 16, 0);
        assert_eq!(size_of::<FrameUniforms>(), generated.last().unwrap().1 + 4);
    }
}
