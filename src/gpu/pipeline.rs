//! Shader modules, descriptor-set layouts and sets, graphics and compute pipelines.
//!
//! Each pipeline has one descriptor set (set 0) and an optional push-constant block; the
//! passes are small enough that this keeps binding trivial to read.
use super::{Buffer, Gpu, GpuError, GpuResult};
use ash::vk;
use std::cell::Cell;
use std::rc::Rc;

/// One binding of set 0.
#[derive(Clone, Copy)]
pub struct Binding {
    pub binding: u32,
    pub ty: vk::DescriptorType,
    pub stages: vk::ShaderStageFlags,
    pub count: u32,
}

impl Binding {
    pub fn storage(binding: u32, stages: vk::ShaderStageFlags) -> Self {
        Binding { binding, ty: vk::DescriptorType::STORAGE_BUFFER, stages, count: 1 }
    }
    pub fn uniform(binding: u32, stages: vk::ShaderStageFlags) -> Self {
        Binding { binding, ty: vk::DescriptorType::UNIFORM_BUFFER, stages, count: 1 }
    }
    pub fn sampled(binding: u32, stages: vk::ShaderStageFlags, count: u32) -> Self {
        Binding { binding, ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER, stages, count }
    }
    /// Separate images (`texture2D`): they count against the sampled-image limit only,
    /// not the much lower sampler limit (32 on lavapipe).
    pub fn images(binding: u32, stages: vk::ShaderStageFlags, count: u32) -> Self {
        Binding { binding, ty: vk::DescriptorType::SAMPLED_IMAGE, stages, count }
    }
    pub fn sampler(binding: u32, stages: vk::ShaderStageFlags) -> Self {
        Binding { binding, ty: vk::DescriptorType::SAMPLER, stages, count: 1 }
    }
}

/// A descriptor-set layout plus the pipeline layout built on it.
pub struct SetLayout {
    gpu: Gpu,
    pub set_layout: vk::DescriptorSetLayout,
    pub pipeline_layout: vk::PipelineLayout,
    bindings: Vec<Binding>,
    push_stages: vk::ShaderStageFlags,
}

impl SetLayout {
    pub fn new(
        gpu: &Gpu,
        bindings: &[Binding],
        push: Option<(vk::ShaderStageFlags, u32)>,
    ) -> GpuResult<SetLayout> {
        let device = gpu.device();
        let vk_bindings: Vec<_> = bindings
            .iter()
            .map(|b| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b.binding)
                    .descriptor_type(b.ty)
                    .descriptor_count(b.count)
                    .stage_flags(b.stages)
            })
            .collect();
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&vk_bindings);
        // SAFETY: valid device and create infos; `layout` destroys both handles.
        let set_layout = unsafe { device.create_descriptor_set_layout(&info, None) }
            .map_err(|e| GpuError::vk("vkCreateDescriptorSetLayout", e))?;
        let mut layout = SetLayout {
            gpu: gpu.clone(),
            set_layout,
            pipeline_layout: vk::PipelineLayout::null(),
            bindings: bindings.to_vec(),
            push_stages: push.map(|p| p.0).unwrap_or_default(),
        };
        let ranges: Vec<_> = push
            .iter()
            .map(|(stages, size)| vk::PushConstantRange::default().stage_flags(*stages).size(*size))
            .collect();
        let sets = [set_layout];
        let pl_info =
            vk::PipelineLayoutCreateInfo::default().set_layouts(&sets).push_constant_ranges(&ranges);
        layout.pipeline_layout = unsafe { device.create_pipeline_layout(&pl_info, None) }
            .map_err(|e| GpuError::vk("vkCreatePipelineLayout", e))?;
        Ok(layout)
    }

    /// Records push constants for this layout.
    pub fn push(&self, cmd: vk::CommandBuffer, data: &[u8]) {
        // SAFETY: recording state; the range was declared at creation.
        unsafe { self.gpu.device().cmd_push_constants(cmd, self.pipeline_layout, self.push_stages, 0, data) };
    }
}

impl Drop for SetLayout {
    fn drop(&mut self) {
        // SAFETY: pipelines and sets using it are dropped first by their owners.
        unsafe {
            self.gpu.device().destroy_pipeline_layout(self.pipeline_layout, None);
            self.gpu.device().destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

/// One descriptor set with its own small pool.
pub struct DescriptorSet {
    gpu: Gpu,
    pool: vk::DescriptorPool,
    pub set: vk::DescriptorSet,
}

impl DescriptorSet {
    pub fn new(gpu: &Gpu, layout: &SetLayout) -> GpuResult<DescriptorSet> {
        let device = gpu.device();
        let sizes: Vec<_> = layout
            .bindings
            .iter()
            .map(|b| vk::DescriptorPoolSize::default().ty(b.ty).descriptor_count(b.count))
            .collect();
        let info = vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes);
        // SAFETY: valid device and create info; freed with the pool on drop.
        let pool = unsafe { device.create_descriptor_pool(&info, None) }
            .map_err(|e| GpuError::vk("vkCreateDescriptorPool", e))?;
        let mut me = DescriptorSet { gpu: gpu.clone(), pool, set: vk::DescriptorSet::null() };
        let layouts = [layout.set_layout];
        let alloc = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
        me.set = unsafe { device.allocate_descriptor_sets(&alloc) }
            .map_err(|e| GpuError::vk("vkAllocateDescriptorSets", e))?[0];
        Ok(me)
    }

    pub fn write_buffer(&self, binding: u32, ty: vk::DescriptorType, buffer: &Buffer) {
        let infos = [buffer.descriptor()];
        let write = vk::WriteDescriptorSet::default()
            .dst_set(self.set)
            .dst_binding(binding)
            .descriptor_type(ty)
            .buffer_info(&infos);
        // SAFETY: the set is not in use by a pending command buffer.
        unsafe { self.gpu.device().update_descriptor_sets(&[write], &[]) };
    }

    pub fn write_storage(&self, binding: u32, buffer: &Buffer) {
        self.write_buffer(binding, vk::DescriptorType::STORAGE_BUFFER, buffer);
    }

    pub fn write_uniform(&self, binding: u32, buffer: &Buffer) {
        self.write_buffer(binding, vk::DescriptorType::UNIFORM_BUFFER, buffer);
    }

    /// Writes an array of combined image samplers, all in `layout`.
    pub fn write_images(
        &self,
        binding: u32,
        views: &[vk::ImageView],
        sampler: vk::Sampler,
        layout: vk::ImageLayout,
    ) {
        self.write_image_infos(binding, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, views, sampler, layout);
    }

    /// Writes an array of separate sampled images, all in `layout`.
    pub fn write_sampled_images(&self, binding: u32, views: &[vk::ImageView], layout: vk::ImageLayout) {
        self.write_image_infos(
            binding,
            vk::DescriptorType::SAMPLED_IMAGE,
            views,
            vk::Sampler::null(),
            layout,
        );
    }

    pub fn write_sampler(&self, binding: u32, sampler: vk::Sampler) {
        let no_view = [vk::ImageView::null()];
        self.write_image_infos(
            binding,
            vk::DescriptorType::SAMPLER,
            &no_view,
            sampler,
            vk::ImageLayout::UNDEFINED,
        );
    }

    fn write_image_infos(
        &self,
        binding: u32,
        ty: vk::DescriptorType,
        views: &[vk::ImageView],
        sampler: vk::Sampler,
        layout: vk::ImageLayout,
    ) {
        let infos: Vec<_> = views
            .iter()
            .map(|v| vk::DescriptorImageInfo::default().image_view(*v).sampler(sampler).image_layout(layout))
            .collect();
        let write = vk::WriteDescriptorSet::default()
            .dst_set(self.set)
            .dst_binding(binding)
            .descriptor_type(ty)
            .image_info(&infos);
        // SAFETY: the set is not in use by a pending command buffer.
        unsafe { self.gpu.device().update_descriptor_sets(&[write], &[]) };
    }

    pub fn bind(&self, cmd: vk::CommandBuffer, point: vk::PipelineBindPoint, layout: &SetLayout) {
        // SAFETY: recording state; layout matches the set.
        unsafe {
            self.gpu.device().cmd_bind_descriptor_sets(
                cmd,
                point,
                layout.pipeline_layout,
                0,
                &[self.set],
                &[],
            )
        };
    }
}

impl Drop for DescriptorSet {
    fn drop(&mut self) {
        // SAFETY: the owner waited for the GPU; destroying the pool frees the set.
        unsafe { self.gpu.device().destroy_descriptor_pool(self.pool, None) };
    }
}

struct ShaderModule<'a> {
    device: &'a ash::Device,
    handle: vk::ShaderModule,
}

impl<'a> ShaderModule<'a> {
    fn new(device: &'a ash::Device, spirv: &[u8]) -> GpuResult<Self> {
        let words = ash::util::read_spv(&mut std::io::Cursor::new(spirv))
            .map_err(|e| GpuError::Unsupported(format!("bad SPIR-V: {e}")))?;
        let info = vk::ShaderModuleCreateInfo::default().code(&words);
        // SAFETY: valid SPIR-V words compiled by build.rs.
        let handle = unsafe { device.create_shader_module(&info, None) }
            .map_err(|e| GpuError::vk("vkCreateShaderModule", e))?;
        Ok(ShaderModule { device, handle })
    }
}

impl Drop for ShaderModule<'_> {
    fn drop(&mut self) {
        // SAFETY: modules are only needed during pipeline creation.
        unsafe { self.device.destroy_shader_module(self.handle, None) };
    }
}

pub struct ComputePipeline {
    gpu: Gpu,
    pub handle: vk::Pipeline,
}

impl ComputePipeline {
    /// A compute pipeline whose specialization constants take `constants`, as (constant
    /// id, 32-bit value) pairs (a `bool` constant takes 0 or 1); the rest keep their
    /// defaults.
    pub fn new(
        gpu: &Gpu,
        spirv: &[u8],
        layout: &SetLayout,
        constants: &[(u32, u32)],
    ) -> GpuResult<ComputePipeline> {
        let device = gpu.device();
        let module = ShaderModule::new(device, spirv)?;
        let entries: Vec<vk::SpecializationMapEntry> = (0u32..)
            .zip(constants)
            .map(|(i, &(constant_id, _))| vk::SpecializationMapEntry { constant_id, offset: 4 * i, size: 4 })
            .collect();
        let values: Vec<u32> = constants.iter().map(|&(_, value)| value).collect();
        let data: &[u8] = bytemuck::cast_slice(&values);
        let specialization = vk::SpecializationInfo::default().map_entries(&entries).data(data);
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module.handle)
            .name(c"main")
            .specialization_info(&specialization);
        let info = vk::ComputePipelineCreateInfo::default().stage(stage).layout(layout.pipeline_layout);
        // SAFETY: valid module and layout.
        let handle = unsafe { device.create_compute_pipelines(gpu.pipeline_cache(), &[info], None) }
            .map_err(|(_, e)| GpuError::vk("vkCreateComputePipelines", e))?[0];
        Ok(ComputePipeline { gpu: gpu.clone(), handle })
    }

    pub fn bind(&self, cmd: vk::CommandBuffer) {
        // SAFETY: recording state.
        unsafe { self.gpu.device().cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.handle) };
    }
}

impl Drop for ComputePipeline {
    fn drop(&mut self) {
        // SAFETY: the owner waited for the GPU.
        unsafe { self.gpu.device().destroy_pipeline(self.handle, None) };
    }
}

/// What a graphics pipeline draws into (dynamic rendering: formats, no render pass).
pub struct GraphicsPipelineDesc<'a> {
    pub vertex: &'a [u8],
    /// `None` for depth-only passes.
    pub fragment: Option<&'a [u8]>,
    pub color_format: Option<vk::Format>,
    /// `UNDEFINED` for passes without depth (screen-space overlays).
    pub depth_format: vk::Format,
    pub cull: vk::CullModeFlags,
    /// Premultiplied-alpha blending into the colour attachment (its alpha is kept).
    pub blend: bool,
}

pub struct GraphicsPipeline {
    gpu: Gpu,
    pub handle: vk::Pipeline,
    /// Whether lavapipe's inlining has been settled for it (see `gpu::inlining`).
    settled: Rc<Cell<bool>>,
}

impl GraphicsPipeline {
    pub fn new(gpu: &Gpu, desc: &GraphicsPipelineDesc, layout: &SetLayout) -> GpuResult<GraphicsPipeline> {
        let device = gpu.device();
        let vs = ShaderModule::new(device, desc.vertex)?;
        let fs = desc.fragment.map(|f| ShaderModule::new(device, f)).transpose()?;
        let mut stages = vec![vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::VERTEX)
            .module(vs.handle)
            .name(c"main")];
        if let Some(fs) = &fs {
            stages.push(
                vk::PipelineShaderStageCreateInfo::default()
                    .stage(vk::ShaderStageFlags::FRAGMENT)
                    .module(fs.handle)
                    .name(c"main"),
            );
        }
        // Vertices are pulled from storage buffers by gl_VertexIndex: no vertex input state.
        let vertex_input = vk::PipelineVertexInputStateCreateInfo::default();
        let assembly = vk::PipelineInputAssemblyStateCreateInfo::default()
            .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
        let viewport = vk::PipelineViewportStateCreateInfo::default().viewport_count(1).scissor_count(1);
        let raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(vk::PolygonMode::FILL)
            .cull_mode(desc.cull)
            .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
            .line_width(1.0);
        let multisample = vk::PipelineMultisampleStateCreateInfo::default()
            .rasterization_samples(vk::SampleCountFlags::TYPE_1);
        let has_depth = desc.depth_format != vk::Format::UNDEFINED;
        let depth = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(has_depth)
            .depth_write_enable(has_depth)
            .depth_compare_op(vk::CompareOp::LESS_OR_EQUAL);
        let attachments: Vec<_> = desc.color_format.iter().map(|_| color_attachment(desc.blend)).collect();
        let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&attachments);
        let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
        let color_formats: Vec<_> = desc.color_format.into_iter().collect();
        let mut rendering = vk::PipelineRenderingCreateInfo::default()
            .color_attachment_formats(&color_formats)
            .depth_attachment_format(desc.depth_format);
        let info = vk::GraphicsPipelineCreateInfo::default()
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&assembly)
            .viewport_state(&viewport)
            .rasterization_state(&raster)
            .multisample_state(&multisample)
            .depth_stencil_state(&depth)
            .color_blend_state(&blend)
            .dynamic_state(&dynamic)
            .layout(layout.pipeline_layout)
            .push_next(&mut rendering);
        // SAFETY: every pointer in `info` outlives the call.
        let handle = unsafe { device.create_graphics_pipelines(gpu.pipeline_cache(), &[info], None) }
            .map_err(|(_, e)| GpuError::vk("vkCreateGraphicsPipelines", e))?[0];
        Ok(GraphicsPipeline { gpu: gpu.clone(), handle, settled: Rc::new(Cell::new(false)) })
    }

    pub fn bind(&self, cmd: vk::CommandBuffer) {
        // SAFETY: recording state.
        unsafe { self.gpu.device().cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.handle) };
        self.gpu.0.settle.bound(cmd, self.handle, &self.settled);
    }
}

/// Writes RGBA as is, or blends premultiplied colour, colour = src + dst·(1 − α),
/// keeping dst's alpha (the overlay's meshes come premultiplied, as egui makes them).
fn color_attachment(blend: bool) -> vk::PipelineColorBlendAttachmentState {
    let plain =
        vk::PipelineColorBlendAttachmentState::default().color_write_mask(vk::ColorComponentFlags::RGBA);
    if !blend {
        return plain;
    }
    plain
        .blend_enable(true)
        .src_color_blend_factor(vk::BlendFactor::ONE)
        .dst_color_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
        .color_blend_op(vk::BlendOp::ADD)
        .src_alpha_blend_factor(vk::BlendFactor::ZERO)
        .dst_alpha_blend_factor(vk::BlendFactor::ONE)
        .alpha_blend_op(vk::BlendOp::ADD)
}

impl Drop for GraphicsPipeline {
    fn drop(&mut self) {
        // SAFETY: the owner waited for the GPU.
        unsafe { self.gpu.device().destroy_pipeline(self.handle, None) };
    }
}
