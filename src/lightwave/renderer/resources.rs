//! What a renderer allocates: the shared targets (colour, depth, the shadow maps, the
//! per-vertex results) and each frame slot's own buffers and descriptor sets. Kept apart
//! from the frame logic in `renderer.rs`, which only reads and writes them;
//! `budget.rs` replays these allocations, in this order, to estimate a configuration.
use super::super::light_tree::LightNode;
use super::super::near_field::{self, NearSample};
use super::super::scene_gpu::{SceneBuffers, TextureAtlas};
use super::super::settings::{GatherMethod, Mode, RenderSettings};
use super::super::shading::{self, FrameInputs, FrameUniforms, COLOR_FORMAT, DEPTH_FORMAT};
use super::super::shadows::{self, IndirectShadowMaps, ShadowPass};
use super::super::visibility::Clusters;
use super::super::vpl::Vpl;
use super::{pass, Recomputed};
use crate::gpu::{
    vk, Buffer, BufferDesc, DescriptorSet, Frame, Gpu, GpuResult, Image, ImageDesc, MemoryKind,
    MemoryLocation, SetLayout, Timestamps,
};

pub(super) struct Submitted {
    pub(super) frame: u64,
    pub(super) cpu_ms: f64,
    pub(super) vpl_cpu_ms: f64,
    pub(super) near_field_cpu_ms: f64,
    pub(super) recomputed: Recomputed,
}

/// What one frame in flight owns. `frame` is first so dropping a slot waits for its
/// fence before anything it used is destroyed.
pub(super) struct FrameSlot {
    pub(super) frame: Frame,
    pub(super) frame_set: DescriptorSet,
    pub(super) shadow_set: DescriptorSet,
    pub(super) timestamps: Timestamps,
    pub(super) uniforms: Buffer,
    pub(super) vpls: Buffer,
    pub(super) indirect_info: Buffer,
    pub(super) transforms: Buffer,
    pub(super) clusters: Buffer,
    /// Per vertex, its range of `near_samples` (see near_field.rs).
    pub(super) near_ranges: Buffer,
    pub(super) near_samples: Buffer,
    /// The integrated method's in-between VPLs.
    pub(super) step_eyes: Buffer,
    /// The cut gather's light forest over the slot's VPLs.
    pub(super) light_tree: Buffer,
    /// The wave generation `vpls` holds (0: none yet, or clustered order).
    pub(super) vpl_generation: u64,
    /// The near-field generation the near buffers hold (0: none yet).
    pub(super) near_generation: u64,
    pub(super) submitted: Option<Submitted>,
}

/// The shared images and per-vertex buffers of a renderer.
pub(super) struct Targets {
    pub(super) readback: Buffer,
    pub(super) color: Image,
    pub(super) camera_depth: Image,
    pub(super) direct_map: Image,
    pub(super) indirect: IndirectShadowMaps,
    pub(super) visibility: Buffer,
    pub(super) irradiance: Buffer,
}

fn buffer(
    gpu: &Gpu,
    name: &str,
    kind: MemoryKind,
    size: u64,
    usage: vk::BufferUsageFlags,
    location: MemoryLocation,
) -> GpuResult<Buffer> {
    Buffer::new(gpu, &BufferDesc { name, kind, size, usage, location })
}

impl Targets {
    pub(super) fn new(gpu: &Gpu, settings: &RenderSettings, vertex_count: u32) -> GpuResult<Targets> {
        let per_vertex = vertex_count as u64 * 16;
        let readable = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC;
        let (sm_w, sm_h) = settings.shadow_map_size();
        let (w, h) = (settings.width, settings.height);
        let target = |name, format, usage| {
            Image::new(
                gpu,
                &ImageDesc { name, kind: MemoryKind::RenderTarget, width: w, height: h, format, usage },
            )
        };
        let color = target(
            "colour target",
            COLOR_FORMAT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
        )?;
        Ok(Targets {
            readback: buffer(
                gpu,
                "colour readback",
                MemoryKind::Staging,
                color.packed_bytes(),
                vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )?,
            camera_depth: target(
                "camera depth",
                DEPTH_FORMAT,
                vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            )?,
            color,
            direct_map: shadows::new_shadow_map(gpu, "direct shadow map", sm_w, sm_h)?,
            indirect: IndirectShadowMaps::new(gpu, settings.indirect_map_count(), sm_w, sm_h)?,
            visibility: buffer(
                gpu,
                "per-vertex visibility",
                MemoryKind::PerVertexBuffer,
                per_vertex,
                readable,
                MemoryLocation::GpuOnly,
            )?,
            irradiance: buffer(
                gpu,
                "per-vertex irradiance",
                MemoryKind::PerVertexBuffer,
                per_vertex,
                readable,
                MemoryLocation::GpuOnly,
            )?,
        })
    }
}

/// What a frame slot's descriptor sets point at, besides its own buffers.
pub(super) struct SlotContext<'a> {
    pub(super) layout: &'a SetLayout,
    pub(super) shadow_pass: &'a ShadowPass,
    pub(super) buffers: &'a SceneBuffers,
    pub(super) atlas: &'a TextureAtlas,
    pub(super) targets: &'a Targets,
    pub(super) samplers: (vk::Sampler, vk::Sampler),
    pub(super) settings: &'a RenderSettings,
}

/// In-between VPLs the integrated method steps through: S + 2 for each of its 10 pairs;
/// one in the other modes, as a storage buffer cannot be empty.
pub(crate) fn step_eye_capacity(settings: &RenderSettings) -> u64 {
    match settings.mode {
        Mode::Integrated => settings.num_indirect_shadows() as u64,
        _ => 1,
    }
}

/// Light-forest nodes the cut gather can need: fewer than two per VPL (a tree of n
/// leaves has 2n − 1 nodes); one otherwise, as a storage buffer cannot be empty.
pub(crate) fn light_tree_capacity(settings: &RenderSettings, vpl_count: usize) -> u64 {
    match settings.gather {
        GatherMethod::Cut if settings.mode.has_indirect() => 2 * vpl_count.max(1) as u64,
        _ => 1,
    }
}

/// Clusters the clustered estimator can have: one per map (accurate) or per test
/// (integrated); at least one, as a storage buffer cannot be empty.
pub(crate) fn cluster_capacity(settings: &RenderSettings) -> u64 {
    match settings.mode {
        Mode::Accurate => settings.indirect_shadow_maps.max(1) as u64,
        Mode::Integrated => settings.num_indirect_shadows() as u64,
        _ => 1,
    }
}

impl FrameSlot {
    pub(super) fn new(gpu: &Gpu, c: &SlotContext, vpl_count: usize) -> GpuResult<FrameSlot> {
        let host = MemoryLocation::CpuToGpu;
        let ssbo = vk::BufferUsageFlags::STORAGE_BUFFER;
        let uniforms = buffer(
            gpu,
            "frame uniforms",
            MemoryKind::Uniform,
            std::mem::size_of::<FrameUniforms>() as u64,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            host,
        )?;
        let vpls = buffer(
            gpu,
            "VPLs",
            MemoryKind::VplBuffer,
            (vpl_count * std::mem::size_of::<Vpl>()) as u64,
            ssbo,
            host,
        )?;
        let indirect_info = buffer(
            gpu,
            "indirect shadow-map projections",
            MemoryKind::Uniform,
            c.targets.indirect.info_bytes(),
            ssbo,
            host,
        )?;
        let clusters = buffer(
            gpu,
            "visibility clusters",
            MemoryKind::VplBuffer,
            cluster_capacity(c.settings) * 16,
            ssbo,
            host,
        )?;
        let transforms = buffer(
            gpu,
            "object transforms",
            MemoryKind::SceneBuffer,
            c.buffers.object_count as u64 * 64,
            ssbo,
            host,
        )?;
        let vertices = c.buffers.vertex_count as usize;
        let near_ranges = buffer(
            gpu,
            "near-field ranges",
            MemoryKind::PerVertexBuffer,
            near_field::range_capacity(c.settings, vertices) * 8,
            ssbo,
            host,
        )?;
        let near_samples = buffer(
            gpu,
            "near-field samples",
            MemoryKind::PerVertexBuffer,
            near_field::sample_capacity(c.settings, vertices) * std::mem::size_of::<NearSample>() as u64,
            ssbo,
            host,
        )?;
        let step_eyes = buffer(
            gpu,
            "in-between VPLs",
            MemoryKind::VplBuffer,
            step_eye_capacity(c.settings) * std::mem::size_of::<Vpl>() as u64,
            ssbo,
            host,
        )?;
        let light_tree = buffer(
            gpu,
            "light tree",
            MemoryKind::VplBuffer,
            light_tree_capacity(c.settings, vpl_count) * std::mem::size_of::<LightNode>() as u64,
            ssbo,
            host,
        )?;
        let t = c.targets;
        let inputs = FrameInputs {
            uniforms: &uniforms,
            scene: c.buffers,
            irradiance: &t.irradiance,
            vpls: &vpls,
            direct_shadow_map: &t.direct_map,
            shadow_sampler: c.samplers.0,
            indirect_info: &indirect_info,
            indirect_maps: &t.indirect.maps,
            nearest_sampler: c.samplers.1,
            visibility: &t.visibility,
            transforms: &transforms,
            atlas: c.atlas,
            clusters: &clusters,
            near_ranges: &near_ranges,
            near_samples: &near_samples,
            step_eyes: &step_eyes,
            light_tree: &light_tree,
        };
        Ok(FrameSlot {
            frame_set: shading::frame_set(gpu, c.layout, &inputs)?,
            shadow_set: c.shadow_pass.new_set(
                &c.buffers.positions,
                &c.buffers.object_of_vertex,
                &transforms,
            )?,
            frame: Frame::new(gpu)?,
            timestamps: Timestamps::new(gpu, pass::ALL.len() as u32)?,
            uniforms,
            vpls,
            indirect_info,
            transforms,
            clusters,
            near_ranges,
            near_samples,
            step_eyes,
            light_tree,
            vpl_generation: 0,
            near_generation: 0,
            submitted: None,
        })
    }

    pub(super) fn vpl_buffer_write(&mut self, vpls: &[Vpl], generation: u64) {
        self.vpls.write(0, bytemuck::cast_slice(vpls));
        self.vpl_generation = generation;
    }

    /// Writes the VPLs in cluster order and the cluster table; returns the cluster count.
    pub(super) fn write_clusters(&mut self, vpls: &[Vpl], clusters: &Clusters) -> u32 {
        let ordered: Vec<Vpl> = clusters.order.iter().map(|&i| vpls[i]).collect();
        self.vpls.write(0, bytemuck::cast_slice(&ordered));
        self.vpl_generation = 0; // not the wave's order
        let table: Vec<[u32; 4]> = clusters
            .ranges
            .iter()
            .map(|&(first, count, test)| {
                let [z, w] = test.encode();
                [first, count, z, w]
            })
            .collect();
        if !table.is_empty() {
            self.clusters.write(0, bytemuck::cast_slice(&table));
        }
        table.len() as u32
    }
}
