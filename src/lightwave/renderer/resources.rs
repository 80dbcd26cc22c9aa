//! What a renderer allocates: the shared targets (colour, depth, the shadow maps, the
//! per-vertex results) and each frame slot's own buffers and descriptor sets. Kept apart
//! from the frame logic in `renderer.rs`, which only reads and writes them. Their
//! descriptions ([`TargetPlan`], [`SlotPlan`]) are what `budget` replays to estimate a
//! configuration, so the estimate and the allocations share every name and size.
use super::super::light_tree::{self, LightNode};
use super::super::near_field::{self, NearSample};
use super::super::scene_gpu::{SceneBuffers, TextureAtlas};
use super::super::settings::{GatherMethod, Mode, RenderSettings};
use super::super::shading::{self, FrameInputs, FrameUniforms, COLOR_FORMAT, DEPTH_FORMAT};
use super::super::shadows::{self, IndirectShadowMaps, ShadowPass};
use super::super::visibility::Clusters;
use super::super::vpl::Vpl;
use super::{pass, Recomputed};
use crate::gpu::image::texel_bytes;
use crate::gpu::{
    vk, Buffer, BufferDesc, DescriptorSet, Frame, Gpu, GpuResult, Image, ImageDesc, MemoryKind,
    MemoryLocation, SetLayout, Timestamps,
};

pub(super) struct Submitted {
    pub(super) frame: u64,
    pub(super) cpu_ms: f64,
    pub(super) vpl_cpu_ms: f64,
    pub(super) near_field_cpu_ms: f64,
    /// The cut's tiles that gather every VPL, as chosen for this frame.
    pub(super) cut_fallback_tiles: usize,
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
    /// The cut gather's per-tile cuts, chosen on the host (light_tree::tile_cuts).
    pub(super) cut_lists: Buffer,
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

/// The shared targets' colour and depth images and their buffers, as `Targets::new`
/// creates them (the shadow maps come from `shadows::shadow_map_desc`). The memory
/// estimate replays the same descriptions, so the two cannot disagree on a size.
pub(crate) struct TargetPlan {
    pub(crate) colour: ImageDesc<'static>,
    pub(crate) readback: BufferDesc<'static>,
    pub(crate) camera_depth: ImageDesc<'static>,
    pub(crate) visibility: BufferDesc<'static>,
    pub(crate) irradiance: BufferDesc<'static>,
}

impl TargetPlan {
    pub(crate) fn new(settings: &RenderSettings, vertex_count: u32) -> TargetPlan {
        let (width, height) = (settings.width, settings.height);
        let image = |name, format, usage| ImageDesc {
            name,
            kind: MemoryKind::RenderTarget,
            width,
            height,
            format,
            usage,
        };
        let per_vertex = |name| BufferDesc {
            name,
            kind: MemoryKind::PerVertexBuffer,
            size: vertex_count as u64 * 16,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC,
            location: MemoryLocation::GpuOnly,
        };
        TargetPlan {
            colour: image(
                "colour target",
                COLOR_FORMAT,
                vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            ),
            readback: BufferDesc {
                name: "colour readback",
                kind: MemoryKind::Staging,
                size: width as u64 * height as u64 * texel_bytes(COLOR_FORMAT),
                usage: vk::BufferUsageFlags::TRANSFER_DST,
                location: MemoryLocation::GpuToCpu,
            },
            camera_depth: image("camera depth", DEPTH_FORMAT, vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT),
            visibility: per_vertex("per-vertex visibility"),
            irradiance: per_vertex("per-vertex irradiance"),
        }
    }
}

impl Targets {
    /// Creates, in this order: the colour target, its readback, the camera depth, the
    /// direct and the indirect shadow maps, the per-vertex buffers (`budget`'s steps
    /// replay the same order).
    pub(super) fn new(gpu: &Gpu, settings: &RenderSettings, vertex_count: u32) -> GpuResult<Targets> {
        let plan = TargetPlan::new(settings, vertex_count);
        let (sm_w, sm_h) = settings.shadow_map_size();
        let color = Image::new(gpu, &plan.colour)?;
        debug_assert_eq!(color.packed_bytes(), plan.readback.size);
        Ok(Targets {
            readback: Buffer::new(gpu, &plan.readback)?,
            camera_depth: Image::new(gpu, &plan.camera_depth)?,
            color,
            direct_map: shadows::new_shadow_map(gpu, "direct shadow map", sm_w, sm_h)?,
            indirect: IndirectShadowMaps::new(gpu, settings.indirect_map_count(), sm_w, sm_h)?,
            visibility: Buffer::new(gpu, &plan.visibility)?,
            irradiance: Buffer::new(gpu, &plan.irradiance)?,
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

/// Words of the cut-list buffer with the cut gather: per tile of `CUT_TILE` vertices a
/// header and a share of the packed lists, and the list of every leaf
/// ([`cut_list_layout`]); one otherwise, as a storage buffer cannot be empty.
pub(crate) fn cut_list_words(settings: &RenderSettings, vertices: usize, vpl_count: usize) -> u64 {
    match settings.gather {
        GatherMethod::Cut if settings.mode.has_indirect() => {
            cut_list_layout(settings, vpl_count).words(vertices) as u64
        }
        _ => 1,
    }
}

/// The cut-list buffer's layout, for as many trees as the forest can have.
pub(crate) fn cut_list_layout(settings: &RenderSettings, vpl_count: usize) -> light_tree::CutListLayout {
    light_tree::CutListLayout::new(vpl_count, cluster_capacity(settings) as usize)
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

/// A frame slot's own buffers, as `FrameSlot::new` creates them: the one description the
/// slot and the memory estimate both use.
pub(crate) struct SlotPlan {
    uniforms: BufferDesc<'static>,
    vpls: BufferDesc<'static>,
    indirect_info: BufferDesc<'static>,
    clusters: BufferDesc<'static>,
    transforms: BufferDesc<'static>,
    near_ranges: BufferDesc<'static>,
    near_samples: BufferDesc<'static>,
    step_eyes: BufferDesc<'static>,
    light_tree: BufferDesc<'static>,
    cut_lists: BufferDesc<'static>,
}

impl SlotPlan {
    /// For a scene of (vertices, objects) and a wave of `vpl_count` VPLs. Every buffer is
    /// host-visible: the CPU rewrites them between frames.
    pub(crate) fn new(
        settings: &RenderSettings,
        (vertices, objects): (u32, u32),
        vpl_count: usize,
    ) -> SlotPlan {
        let ssbo = |name, kind, size| BufferDesc {
            name,
            kind,
            size,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER,
            location: MemoryLocation::CpuToGpu,
        };
        let vertices = vertices as usize;
        let maps = settings.indirect_map_count().max(1) as u64;
        let vpl_bytes = size_of::<Vpl>() as u64;
        SlotPlan {
            uniforms: BufferDesc {
                usage: vk::BufferUsageFlags::UNIFORM_BUFFER,
                ..ssbo("frame uniforms", MemoryKind::Uniform, size_of::<FrameUniforms>() as u64)
            },
            vpls: ssbo("VPLs", MemoryKind::VplBuffer, vpl_count as u64 * vpl_bytes),
            indirect_info: ssbo(
                "indirect shadow-map projections",
                MemoryKind::Uniform,
                maps * size_of::<shadows::IndirectMapInfo>() as u64,
            ),
            clusters: ssbo("visibility clusters", MemoryKind::VplBuffer, cluster_capacity(settings) * 16),
            transforms: ssbo("object transforms", MemoryKind::SceneBuffer, objects as u64 * 64),
            near_ranges: ssbo(
                "near-field ranges",
                MemoryKind::PerVertexBuffer,
                near_field::range_capacity(settings, vertices) * 8,
            ),
            near_samples: ssbo(
                "near-field samples",
                MemoryKind::PerVertexBuffer,
                near_field::sample_capacity(settings, vertices) * size_of::<NearSample>() as u64,
            ),
            step_eyes: ssbo(
                "in-between VPLs",
                MemoryKind::VplBuffer,
                step_eye_capacity(settings) * vpl_bytes,
            ),
            light_tree: ssbo(
                "light tree",
                MemoryKind::VplBuffer,
                light_tree_capacity(settings, vpl_count) * size_of::<LightNode>() as u64,
            ),
            cut_lists: ssbo(
                "cut lists",
                MemoryKind::VplBuffer,
                cut_list_words(settings, vertices, vpl_count) * 4,
            ),
        }
    }

    /// In the order they are allocated.
    pub(crate) fn in_order(&self) -> [&BufferDesc<'static>; 10] {
        [
            &self.uniforms,
            &self.vpls,
            &self.indirect_info,
            &self.clusters,
            &self.transforms,
            &self.near_ranges,
            &self.near_samples,
            &self.step_eyes,
            &self.light_tree,
            &self.cut_lists,
        ]
    }
}

impl FrameSlot {
    pub(super) fn new(gpu: &Gpu, c: &SlotContext, vpl_count: usize) -> GpuResult<FrameSlot> {
        let vertices = c.buffers.vertex_count;
        let plan = SlotPlan::new(c.settings, (vertices, c.buffers.object_count), vpl_count);
        let created =
            plan.in_order().into_iter().map(|desc| Buffer::new(gpu, desc)).collect::<GpuResult<Vec<_>>>()?;
        let [uniforms, vpls, indirect_info, clusters, transforms, near_ranges, near_samples, step_eyes, light_tree, cut_lists] =
            <[Buffer; 10]>::try_from(created).ok().expect("one buffer per planned one");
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
            cut_lists: &cut_lists,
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
            cut_lists,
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
