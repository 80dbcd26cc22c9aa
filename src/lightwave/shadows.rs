//! Shadow maps: depth-only renders of the scene, one from the primary spot (the direct
//! map) and one from each VPL chosen for indirect shadows (the indirect maps).
//!
//! All of them go through one depth pass ([`ShadowPass`]); what differs is the
//! projection ([`LightProjection`]): the spot's cone for the direct map, and for an
//! indirect map a frustum that depends on the VPL's lobe, each along its own VPL
//! (accurate) or all in one shared frame (integrated, [`MapFrame`]). The indirect maps
//! and what the shaders read of each live in [`IndirectShadowMaps`]. Every map is its
//! own `D32_SFLOAT` image with a dedicated allocation, so the ledger names each one.
use super::vpl::Lobe;
use crate::gpu::{
    self, vk, Buffer, Gpu, GpuResult, GraphicsPipeline, GraphicsPipelineDesc, Image, ImageDesc, MemoryKind,
    SetLayout,
};
use crate::scene::{vulkan_perspective, Aabb, SpotLight};
use glam::{Mat4, Vec3, Vec4Swizzles};

pub const SHADOW_FORMAT: vk::Format = vk::Format::D32_SFLOAT;
/// Vertical field of view of an indirect (VPL) shadow map.
pub const VPL_FOV_Y: f32 = 120.0 * std::f32::consts::PI / 180.0;
/// Vertical field of view of a surface VPL's shadow map (see [`LightProjection::surface_vpl`]).
pub const SURFACE_VPL_FOV_Y: f32 = 140.0 * std::f32::consts::PI / 180.0;
/// Vertical field of view of the integrated method's shared frame for the volume wave.
/// Its five VPLs float near the light and light every direction, so their shared maps
/// look down as wide as a perspective map usefully can: receivers outside count as lit,
/// and at 120° the walls' middles, where the boxes' shadows fall, were outside (the
/// visibility error at S = 0 fell from 0.34 to 0.30 going to 150°, `compare --wave volume`).
pub const SHARED_VOLUME_FOV_Y: f32 = 150.0 * std::f32::consts::PI / 180.0;
/// Normal offset in texel footprints at the far plane: enough to clear acne everywhere
/// in the frustum, small enough not to lift shadows off their casters.
pub const NORMAL_OFFSET_TEXELS: f32 = 1.5;

/// A perspective frustum from a light position along an axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightProjection {
    pub view: Mat4,
    pub proj: Mat4,
    pub near: f32,
    pub far: f32,
    pub fov_y: f32,
    pub aspect: f32,
}

impl LightProjection {
    /// The spot's frustum. It covers the outer cone on the map's short side plus a few
    /// degrees, so the PCF kernel never reads outside the map at the cone's edge. Near and
    /// far are fitted to the scene bounds: far reaches the farthest corner along the
    /// axis, and near is a fixed fraction of far, which keeps D32 precision where the
    /// receivers are instead of wasting it on empty space.
    pub fn spot(light: &SpotLight, bounds: &Aabb, aspect: f32) -> LightProjection {
        let fov_y = (2.0 * light.outer_cone + 4f32.to_radians()).min(170f32.to_radians());
        Self::looking(light.position, light.direction, bounds, fov_y, aspect)
    }

    /// An indirect shadow map's frustum. A VPL emits over the whole sphere
    /// (O(χ) = (1 + cos χ)/2) and no single frustum covers a sphere, so the map looks
    /// where the VPL's light goes:
    /// - inside the scene's bounds, along the VPL's own direction ω, 120° wide: the
    ///   forward cone where O ≥ 0.75, which gets most of its light;
    /// - outside them, at the scene, framing its bounding sphere (capped at 120°): such a
    ///   VPL lights the scene from outside, and behind a wall its map sees the wall's
    ///   back and so correctly shadows the room.
    ///
    /// Receivers outside the frustum count as lit.
    pub fn vpl(position: Vec3, direction: Vec3, bounds: &Aabb, aspect: f32) -> LightProjection {
        let inside = position.cmpge(bounds.min).all() && position.cmple(bounds.max).all();
        let to_center = bounds.center() - position;
        let (distance, radius) = (to_center.length(), bounds.diagonal() * 0.5);
        if inside || distance < 1e-6 {
            return Self::looking(position, direction, bounds, VPL_FOV_Y, aspect);
        }
        // The sphere's angular diameter (with a margin for its silhouette texels), or
        // the widest frustum when the VPL is within the sphere but outside the box.
        let fov_y = if distance > radius { 2.0 * (radius / distance).asin() * 1.05 } else { VPL_FOV_Y };
        let fov_y = fov_y.min(VPL_FOV_Y);
        Self::looking(position, to_center / distance, bounds, fov_y, aspect)
    }

    /// A surface VPL's frustum. Such a VPL lights only the hemisphere its normal faces,
    /// with cos θ, so its map looks along the normal, as wide as a perspective map can
    /// usefully be: [`SURFACE_VPL_FOV_Y`] vertically, and wider across on a landscape
    /// map. A cone of half angle α holds sin²α of a cosine lobe's power: 88% at 70°. A
    /// paraboloid map would cover the whole hemisphere, but it bends straight edges, so
    /// coarse triangles would need tessellating before its depth could be trusted; the
    /// missing rim is where the VPL's light is weakest, and receivers there count as lit.
    pub fn surface_vpl(position: Vec3, normal: Vec3, bounds: &Aabb, aspect: f32) -> LightProjection {
        Self::looking(position, normal, bounds, SURFACE_VPL_FOV_Y, aspect)
    }

    /// The integrated method's frusta: one per eye, all with one orientation (along
    /// `axis`) and one set of intrinsics (`fov_y`, and near and far fitted to `bounds`
    /// from the farthest eye). Every map then measures depth along the same axis, so a
    /// blocker one map sees can be looked for along an in-between eye's ray and tested
    /// in both maps of a pair (see visibility/integrated.rs, `Integrated::step_test`).
    pub fn shared_frame(
        eyes: &[Vec3],
        axis: Vec3,
        bounds: &Aabb,
        fov_y: f32,
        aspect: f32,
    ) -> Vec<LightProjection> {
        let own: Vec<LightProjection> =
            eyes.iter().map(|&e| Self::looking(e, axis, bounds, fov_y, aspect)).collect();
        let far = own.iter().map(|p| p.far).fold(1e-3, f32::max);
        let near = far / 500.0;
        let proj = vulkan_perspective(fov_y, aspect, near, far);
        own.into_iter().map(|p| LightProjection { proj, near, far, ..p }).collect()
    }

    /// The eye the frustum looks from.
    pub fn eye(&self) -> Vec3 {
        self.view.inverse().w_axis.xyz()
    }

    /// A frustum from `eye` along `axis` with its depth range fitted to `bounds`.
    pub fn looking(eye: Vec3, axis: Vec3, bounds: &Aabb, fov_y: f32, aspect: f32) -> LightProjection {
        let up = if axis.normalize().y.abs() > 0.99 { Vec3::Z } else { Vec3::Y };
        let view = glam::camera::rh::view::look_to_mat4(eye, axis.normalize(), up);
        let farthest = bounds.corners().iter().map(|c| -(view * c.extend(1.0)).z).fold(0.0, f32::max);
        let far = (farthest * 1.01).max(1e-3);
        let near = far / 500.0;
        LightProjection { view, proj: vulkan_perspective(fov_y, aspect, near, far), near, far, fov_y, aspect }
    }

    pub fn view_proj(&self) -> Mat4 {
        self.proj * self.view
    }

    /// Texture coordinates (u, v in [0, 1], v down) and depth of a world point, exactly as
    /// the depth pass and the shaders compute them.
    pub fn project(&self, p: Vec3) -> Vec3 {
        let clip = self.view_proj() * p.extend(1.0);
        let ndc = clip.xyz() / clip.w;
        Vec3::new(ndc.x * 0.5 + 0.5, ndc.y * 0.5 + 0.5, ndc.z)
    }

    /// Distance from the light along its axis (view-space depth) for a stored depth value.
    pub fn linear_depth(&self, depth: f32) -> f32 {
        linear_depth((self.near, self.far), depth)
    }

    /// World size of one texel at the far plane, for a map `height` texels tall: the
    /// upper bound of the depth-sampling error that the normal-offset bias must cover.
    pub fn texel_footprint(&self, height: u32) -> f32 {
        2.0 * self.far * (self.fov_y * 0.5).tan() / height as f32
    }
}

/// The view-space depth (distance along the axis) that a stored depth stands for in a
/// projection with depth range (`near`, `far`): the inverse of
/// z_ndc = far (d - near) / (d (far - near)), the right-handed [0, 1] projection's.
pub fn linear_depth((near, far): (f32, f32), depth: f32) -> f32 {
    near * far / (far - depth * (far - near))
}

/// A `D32_SFLOAT` shadow map (dedicated allocation; sampled, and copyable for readback).
pub fn new_shadow_map(gpu: &Gpu, name: &str, width: u32, height: u32) -> GpuResult<Image> {
    Image::new(gpu, &shadow_map_desc(name, width, height))
}

pub fn shadow_map_desc(name: &str, width: u32, height: u32) -> ImageDesc<'_> {
    ImageDesc {
        name,
        kind: MemoryKind::ShadowMap,
        width,
        height,
        format: SHADOW_FORMAT,
        usage: vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT
            | vk::ImageUsageFlags::SAMPLED
            | vk::ImageUsageFlags::TRANSFER_SRC,
    }
}

/// The depth-only pipeline. Its descriptor sets ([`ShadowPass::new_set`]) point at the
/// positions, the vertices' objects and a frame's object transforms.
pub struct ShadowPass {
    gpu: Gpu,
    pipeline: GraphicsPipeline,
    layout: SetLayout,
}

impl ShadowPass {
    pub fn new(gpu: &Gpu) -> GpuResult<ShadowPass> {
        let vertex = vk::ShaderStageFlags::VERTEX;
        use super::interface::shadow;
        let bindings = [shadow::POSITIONS, shadow::OBJECT_OF_VERTEX, shadow::OBJECT_TRANSFORMS]
            .map(|b| gpu::pipeline::Binding::storage(b, vertex));
        let layout = SetLayout::new(gpu, &bindings, Some((vertex, 64)))?;
        // No culling: the room's walls are single-sided, yet they must cast shadows seen
        // from either side.
        let desc = GraphicsPipelineDesc {
            vertex: gpu::shaders::SHADOW_DEPTH_VERT,
            fragment: None,
            color_format: None,
            depth_format: SHADOW_FORMAT,
            cull: vk::CullModeFlags::NONE,
            blend: false,
        };
        let pipeline = GraphicsPipeline::new(gpu, &desc, &layout)?;
        Ok(ShadowPass { gpu: gpu.clone(), pipeline, layout })
    }

    /// A descriptor set for one frame slot.
    pub fn new_set(
        &self,
        positions: &Buffer,
        object_of_vertex: &Buffer,
        transforms: &Buffer,
    ) -> GpuResult<gpu::DescriptorSet> {
        use super::interface::shadow;
        let set = gpu::DescriptorSet::new(&self.gpu, &self.layout)?;
        let buffers = [
            (shadow::POSITIONS, positions),
            (shadow::OBJECT_OF_VERTEX, object_of_vertex),
            (shadow::OBJECT_TRANSFORMS, transforms),
        ];
        for (binding, buffer) in buffers {
            set.write_storage(binding, buffer);
        }
        Ok(set)
    }

    /// Records the depth render of the scene into `map`, leaving it ready for sampling by
    /// fragment and compute shaders.
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        set: &gpu::DescriptorSet,
        map: &Image,
        view_proj: Mat4,
        indices: &Buffer,
        index_count: u32,
    ) {
        let gpu = &self.gpu;
        // The previous contents are not needed (UNDEFINED); the wait is for earlier
        // frames' readers of the map (in submission order) before it is overwritten.
        gpu::commands::image_barrier(
            gpu,
            cmd,
            map,
            gpu::ImageBarrier {
                src_stage: vk::PipelineStageFlags2::FRAGMENT_SHADER | vk::PipelineStageFlags2::COMPUTE_SHADER,
                src_access: vk::AccessFlags2::NONE,
                dst_stage: vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS
                    | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
                dst_access: vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE
                    | vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_READ,
                old_layout: vk::ImageLayout::UNDEFINED,
                new_layout: vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL,
            },
        );
        gpu::commands::begin_rendering(gpu, cmd, None, map);
        self.pipeline.bind(cmd);
        set.bind(cmd, vk::PipelineBindPoint::GRAPHICS, &self.layout);
        self.layout.push(cmd, bytemuck::bytes_of(&view_proj.to_cols_array()));
        if index_count > 0 {
            gpu::commands::draw_indexed(gpu, cmd, indices, index_count);
        }
        gpu::commands::end_rendering(gpu, cmd);
        gpu::commands::image_barrier(
            gpu,
            cmd,
            map,
            gpu::ImageBarrier {
                src_stage: vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
                src_access: vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE,
                dst_stage: vk::PipelineStageFlags2::FRAGMENT_SHADER | vk::PipelineStageFlags2::COMPUTE_SHADER,
                dst_access: vk::AccessFlags2::SHADER_SAMPLED_READ,
                old_layout: vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL,
                new_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            },
        );
    }
}

/// How a set of indirect maps is oriented.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapFrame {
    /// Each along its own VPL, where that VPL's light goes (accurate).
    PerVpl,
    /// All in one orientation and with one set of intrinsics (integrated).
    Shared,
}

impl MapFrame {
    /// Integrated steps between its maps, so they share a frame; the rest do not.
    pub fn for_mode(mode: super::settings::Mode) -> MapFrame {
        match mode {
            super::settings::Mode::Integrated => MapFrame::Shared,
            _ => MapFrame::PerVpl,
        }
    }
}

/// The one frame of the integrated maps: along the mean of their VPLs' normals (for the
/// volume wave, the light's axis, by the symmetry of the five rays; for the surface wave,
/// the way the surface they landed on faces), [`SURFACE_VPL_FOV_Y`] wide for surface
/// VPLs and [`SHARED_VOLUME_FOV_Y`] for the volume wave's. Where the normals cancel out,
/// straight along the first VPL's.
fn shared_axis_and_fov(vpls: &[&super::vpl::Vpl]) -> (Vec3, f32) {
    let sum: Vec3 = vpls.iter().map(|v| v.direction()).sum();
    let axis = sum.try_normalize().unwrap_or(vpls[0].direction());
    let lambertian = vpls.iter().any(|v| v.lobe() == Lobe::Lambertian);
    (axis, if lambertian { SURFACE_VPL_FOV_Y } else { SHARED_VOLUME_FOV_Y })
}

/// Where each indirect map looks from: one frame per VPL (accurate), or one frame shared
/// by all (integrated, so its in-between tests can step between the maps).
pub fn map_projections(
    vpls: &[super::vpl::Vpl],
    chosen: &[usize],
    bounds: &Aabb,
    frame: MapFrame,
    aspect: f32,
) -> Vec<LightProjection> {
    let chosen: Vec<&super::vpl::Vpl> = chosen.iter().map(|&v| &vpls[v]).collect();
    match frame {
        MapFrame::PerVpl => chosen
            .iter()
            .map(|v| match v.lobe() {
                Lobe::Obliquity => LightProjection::vpl(v.position(), v.direction(), bounds, aspect),
                Lobe::Lambertian => LightProjection::surface_vpl(v.position(), v.direction(), bounds, aspect),
            })
            .collect(),
        MapFrame::Shared if chosen.is_empty() => Vec::new(),
        MapFrame::Shared => {
            let eyes: Vec<Vec3> = chosen.iter().map(|v| v.position()).collect();
            let (axis, fov_y) = shared_axis_and_fov(&chosen);
            LightProjection::shared_frame(&eyes, axis, bounds, fov_y, aspect)
        }
    }
}

/// `IndirectMap` of visibility.glsl: a map's view-projection, its normal offset and eye,
/// and its depth range (near, far, 0, 0: what the integrated method's in-between tests
/// turn a stored depth back into a distance with).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct IndirectMapInfo {
    pub view_proj: [f32; 16],
    pub params: [f32; 4],
    pub depth_range: [f32; 4],
}

/// The indirect shadow maps: one `D32_SFLOAT` image per chosen VPL, and where each
/// looks from.
pub struct IndirectShadowMaps {
    pub maps: Vec<Image>,
    /// The VPLs (indices into the wave) the maps were rendered from.
    pub vpl_indices: Vec<usize>,
    pub projections: Vec<LightProjection>,
}

impl IndirectShadowMaps {
    pub fn new(gpu: &Gpu, count: u32, width: u32, height: u32) -> GpuResult<IndirectShadowMaps> {
        let maps = (0..count)
            .map(|i| new_shadow_map(gpu, &format!("indirect shadow map {i}"), width, height))
            .collect::<GpuResult<Vec<_>>>()?;
        Ok(IndirectShadowMaps { maps, vpl_indices: Vec::new(), projections: Vec::new() })
    }

    /// Bytes of the projections buffer the shaders read (never empty).
    pub fn info_bytes(&self) -> u64 {
        (self.maps.len().max(1) * std::mem::size_of::<IndirectMapInfo>()) as u64
    }

    /// Points each map at its VPL (`vpl_indices[i]` for map i) and returns what the
    /// shaders need of each: its view-projection, normal offset and eye. `frame` is how
    /// the maps are oriented: each along its own VPL (accurate), or all in one frame
    /// (integrated).
    pub fn aim(
        &mut self,
        vpls: &[super::vpl::Vpl],
        vpl_indices: &[usize],
        bounds: &Aabb,
        frame: MapFrame,
    ) -> Vec<IndirectMapInfo> {
        self.vpl_indices = vpl_indices.iter().copied().take(self.maps.len()).collect();
        // Every map of a renderer has the same size, so one aspect serves them all.
        let aspect = self.maps.first().map_or(1.0, |m| m.width as f32 / m.height as f32);
        self.projections = map_projections(vpls, &self.vpl_indices, bounds, frame, aspect);
        (0..self.projections.len())
            .map(|i| {
                let p = &self.projections[i];
                let eye = p.eye();
                IndirectMapInfo {
                    view_proj: p.view_proj().to_cols_array(),
                    params: [self.normal_offset(i), eye.x, eye.y, eye.z],
                    depth_range: [p.near, p.far, 0.0, 0.0],
                }
            })
            .collect()
    }

    /// The normal offset map `i` is read with (the same the shader uses).
    pub fn normal_offset(&self, i: usize) -> f32 {
        NORMAL_OFFSET_TEXELS * self.projections[i].texel_footprint(self.maps[i].height)
    }

    /// Records one depth pass per map. Maps without a VPL (more were asked for than
    /// VPLs carry light) are cleared to "far" instead, so every map the shaders may bind
    /// is in a readable layout and answers "lit".
    pub fn record(
        &self,
        pass: &ShadowPass,
        set: &gpu::DescriptorSet,
        cmd: vk::CommandBuffer,
        indices: &Buffer,
        index_count: u32,
    ) {
        for (i, map) in self.maps.iter().enumerate() {
            match self.projections.get(i) {
                Some(projection) => pass.record(cmd, set, map, projection.view_proj(), indices, index_count),
                None => pass.record(cmd, set, map, Mat4::IDENTITY, indices, 0),
            }
        }
    }
}
