//! One frame of LightWave, headless: the passes in order, their barriers and timings.
//!
//! Frame = direct shadow map → VPL gather (if the mode has indirect light) → final
//! raster → readback. The VPLs are recomputed on the CPU only when the light moved
//! (seed: "CPU Responsibilities"), then uploaded.
use super::settings::Mode;
use super::settings::RenderSettings;
use super::shading::{
    FrameInputs, FrameSet, FrameUniforms, GatherPass, ShadePass, COLOR_FORMAT, DEPTH_FORMAT,
};
use super::shadows::{self, IndirectShadowMaps, LightProjection, ShadowPass, NORMAL_OFFSET_TEXELS};
use super::visibility;
use super::vpl::{Vpl, WaveCache, WaveParams};
use crate::gpu::image::Sampler;
use crate::gpu::{
    self, vk, Buffer, BufferDesc, Frame, Gpu, GpuResult, Image, ImageDesc, MemoryKind, MemoryLocation,
    PassTiming, Timestamps,
};
use crate::scene::Scene;
use glam::Vec3;

/// The scene's geometry on the GPU, structure of arrays (one `vec4` per vertex each).
pub struct SceneBuffers {
    pub positions: Buffer,
    pub normals: Buffer,
    pub albedo: Buffer,
    pub indices: Buffer,
    pub index_count: u32,
    pub vertex_count: u32,
}

impl SceneBuffers {
    pub fn upload(gpu: &Gpu, scene: &Scene) -> GpuResult<SceneBuffers> {
        let mesh = &scene.mesh;
        let vec4s = |v: &[Vec3]| -> Vec<[f32; 4]> { v.iter().map(|p| p.extend(0.0).to_array()).collect() };
        let storage = |name: &str, data: &[u8], usage: vk::BufferUsageFlags| {
            let desc = BufferDesc {
                name,
                kind: MemoryKind::SceneBuffer,
                size: data.len() as u64,
                usage,
                location: MemoryLocation::GpuOnly,
            };
            Buffer::with_data(gpu, &desc, data)
        };
        let ssbo = vk::BufferUsageFlags::STORAGE_BUFFER;
        Ok(SceneBuffers {
            positions: storage("scene positions", bytemuck::cast_slice(&vec4s(&mesh.positions)), ssbo)?,
            normals: storage("scene normals", bytemuck::cast_slice(&vec4s(&mesh.normals)), ssbo)?,
            albedo: storage("scene albedo", bytemuck::cast_slice(&vec4s(&mesh.albedo)), ssbo)?,
            indices: storage(
                "scene indices",
                bytemuck::cast_slice(&mesh.indices),
                vk::BufferUsageFlags::INDEX_BUFFER,
            )?,
            index_count: mesh.indices.len() as u32,
            vertex_count: mesh.vertex_count() as u32,
        })
    }
}

/// What one frame recomputed. The VPLs change when the light moves; the shadow maps and
/// the per-vertex gather when anything moved; a frame in which nothing moved redoes none
/// of it and only rasterizes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Recomputed {
    pub vpls: bool,
    pub shadow_maps: bool,
    pub gather: bool,
}

/// What one frame did and how long each pass took on the GPU.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FrameReport {
    pub passes: Vec<PassTiming>,
    /// The sum of the passes' GPU times.
    pub gpu_frame_ms: f64,
    pub recomputed: Recomputed,
}

impl FrameReport {
    pub fn pass_ms(&self, pass: &str) -> Option<f64> {
        self.passes.iter().find(|p| p.pass == pass).map(|p| p.ms)
    }
}

/// Pass names, as they appear in timings and JSON.
pub mod pass {
    pub const DIRECT_SHADOW_MAP: &str = "direct_shadow_map";
    pub const INDIRECT_SHADOW_MAPS: &str = "indirect_shadow_maps";
    pub const GATHER: &str = "gather";
    pub const FINAL: &str = "final";
    pub const READBACK: &str = "readback";
}

/// The resources and passes of a headless frame. Fields drop top to bottom; the device
/// handle inside each outlives them all.
pub struct Renderer {
    shade: ShadePass,
    gather: GatherPass,
    frame_set: FrameSet,
    shadow_pass: ShadowPass,
    /// Referenced by the frame set's descriptors; kept alive with it.
    _shadow_sampler: Sampler,
    _nearest_sampler: Sampler,
    timestamps: Timestamps,
    frame: Frame,
    readback: Buffer,
    color: Image,
    camera_depth: Image,
    direct_map: Image,
    indirect: IndirectShadowMaps,
    visibility: Buffer,
    vpl_buffer: Buffer,
    irradiance: Buffer,
    uniforms: Buffer,
    buffers: SceneBuffers,
    wave: WaveCache,
    /// The light the shadow maps and the gather were last computed for.
    computed_for: Option<crate::scene::SpotLight>,
    gpu: Gpu,
    pub scene: Scene,
    pub settings: RenderSettings,
    pub d_min: f32,
}

impl Renderer {
    pub fn new(gpu: &Gpu, scene: Scene, settings: RenderSettings) -> GpuResult<Renderer> {
        let buffers = SceneBuffers::upload(gpu, &scene)?;
        let vertex_bytes = buffers.vertex_count as u64 * 16;
        let uniforms = small_buffer(
            gpu,
            "frame uniforms",
            MemoryKind::Uniform,
            std::mem::size_of::<FrameUniforms>() as u64,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        let irradiance = small_buffer(
            gpu,
            "per-vertex irradiance",
            MemoryKind::PerVertexBuffer,
            vertex_bytes,
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::GpuOnly,
        )?;
        let vpl_count = super::vpl::vpl_count(settings.angle, settings.vpls_per_ray) as u64;
        let vpl_bytes = vpl_count * std::mem::size_of::<Vpl>() as u64;
        let vpl_buffer = small_buffer(
            gpu,
            "VPLs",
            MemoryKind::VplBuffer,
            vpl_bytes,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        let (sm_w, sm_h) = settings.shadow_map_size();
        let direct_map = shadows::new_shadow_map(gpu, "direct shadow map", sm_w, sm_h)?;
        let indirect = IndirectShadowMaps::new(gpu, settings.indirect_map_count(), sm_w, sm_h)?;
        let visibility = small_buffer(
            gpu,
            "per-vertex visibility",
            MemoryKind::PerVertexBuffer,
            vertex_bytes,
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::GpuOnly,
        )?;
        let (w, h) = (settings.width, settings.height);
        let camera_depth = Image::new(
            gpu,
            &ImageDesc {
                name: "camera depth",
                kind: MemoryKind::RenderTarget,
                width: w,
                height: h,
                format: DEPTH_FORMAT,
                usage: vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            },
        )?;
        let color = Image::new(
            gpu,
            &ImageDesc {
                name: "colour target",
                kind: MemoryKind::RenderTarget,
                width: w,
                height: h,
                format: COLOR_FORMAT,
                usage: vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            },
        )?;
        let readback = small_buffer(
            gpu,
            "colour readback",
            MemoryKind::Staging,
            color.packed_bytes(),
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let shadow_sampler = Sampler::shadow(gpu, gpu.supports_linear_depth_filter(shadows::SHADOW_FORMAT))?;
        let nearest_sampler = Sampler::nearest(gpu)?;
        let frame_set = FrameSet::new(
            gpu,
            &FrameInputs {
                uniforms: &uniforms,
                positions: &buffers.positions,
                normals: &buffers.normals,
                albedo: &buffers.albedo,
                irradiance: &irradiance,
                vpls: &vpl_buffer,
                direct_shadow_map: &direct_map,
                shadow_sampler: shadow_sampler.handle,
                indirect_info: &indirect.info,
                indirect_maps: &indirect.maps,
                nearest_sampler: nearest_sampler.handle,
                visibility: &visibility,
            },
        )?;
        let d_min = super::reference::default_d_min(&scene.bounds());
        Ok(Renderer {
            shade: ShadePass::new(gpu, &frame_set)?,
            gather: GatherPass::new(gpu, &frame_set)?,
            shadow_pass: ShadowPass::new(gpu, &buffers.positions)?,
            frame_set,
            _shadow_sampler: shadow_sampler,
            _nearest_sampler: nearest_sampler,
            timestamps: Timestamps::new(gpu, 8)?,
            frame: Frame::new(gpu)?,
            readback,
            color,
            camera_depth,
            direct_map,
            indirect,
            visibility,
            vpl_buffer,
            irradiance,
            uniforms,
            buffers,
            wave: WaveCache::new(),
            computed_for: None,
            gpu: gpu.clone(),
            scene,
            settings,
            d_min,
        })
    }

    /// The spot's shadow-map frustum for the current light.
    pub fn light_projection(&self) -> LightProjection {
        let (w, h) = self.settings.shadow_map_size();
        LightProjection::spot(&self.scene.light, &self.scene.bounds(), w as f32 / h as f32)
    }

    pub fn wave_params(&self) -> WaveParams {
        let reach = self.scene.bounds().farthest_corner_distance(self.scene.light.position);
        WaveParams::new(self.settings.angle, self.settings.vpls_per_ray, reach)
    }

    /// The VPLs of the last frame (empty before the first).
    pub fn vpls(&self) -> &[Vpl] {
        self.wave.vpls()
    }

    /// Renders one frame and waits for it; the image is then in the readback buffer.
    pub fn render(&mut self) -> GpuResult<FrameReport> {
        let cmd = self.frame.begin()?;
        let recomputed = self.update_inputs();
        let gpu = self.gpu.clone();
        let b = &self.buffers;
        self.timestamps.begin_frame(cmd);
        if recomputed.shadow_maps {
            let view_proj = self.light_projection().view_proj();
            self.timestamps.scope(cmd, pass::DIRECT_SHADOW_MAP, || {
                self.shadow_pass.record(cmd, &self.direct_map, view_proj, &b.indices, b.index_count)
            });
            if !self.indirect.maps.is_empty() {
                self.timestamps.scope(cmd, pass::INDIRECT_SHADOW_MAPS, || {
                    self.indirect.record(&self.shadow_pass, cmd, &b.indices, b.index_count)
                });
            }
        }
        if recomputed.gather {
            self.timestamps
                .scope(cmd, pass::GATHER, || self.gather.record(cmd, &self.frame_set, b.vertex_count));
        }
        self.timestamps.scope(cmd, pass::FINAL, || {
            self.shade.record(
                cmd,
                &self.frame_set,
                &self.color,
                &self.camera_depth,
                &b.indices,
                b.index_count,
            )
        });
        self.timestamps.scope(cmd, pass::READBACK, || {
            gpu::commands::copy_image_to_buffer(&gpu, cmd, &self.color, &self.readback);
            gpu::commands::transfer_to_host_barrier(&gpu, cmd);
        });
        self.frame.submit(&[], &[])?;
        self.frame.wait()?;
        let passes = self.timestamps.results()?;
        let gpu_frame_ms = passes.iter().map(|p| p.ms).sum();
        Ok(FrameReport { passes, gpu_frame_ms, recomputed })
    }

    /// Forces the next frame to recompute everything (after a change the renderer cannot
    /// see, such as an edited scene).
    pub fn invalidate(&mut self) {
        self.computed_for = None;
    }

    /// Decides what this frame recomputes, and writes the uniforms, the VPLs and the
    /// indirect maps' projections it needs. Called after the frame's fence, so the GPU
    /// no longer reads any of these buffers.
    fn update_inputs(&mut self) -> Recomputed {
        let params = self.wave_params();
        let (vpls, vpls_recomputed) = self.wave.get(&self.scene.light, &params);
        let vpl_count = vpls.len() as u32;
        let moved = self.computed_for != Some(self.scene.light);
        if vpls_recomputed {
            self.vpl_buffer.write(0, bytemuck::cast_slice(vpls));
        }
        if moved {
            let chosen = self.shadow_casting_vpls(&params);
            let vpls = self.wave.vpls();
            self.indirect.aim(vpls, &chosen, &self.scene.bounds());
            self.computed_for = Some(self.scene.light);
        }
        let uniforms = self.frame_uniforms(vpl_count);
        self.uniforms.write(0, bytemuck::bytes_of(&uniforms));
        Recomputed {
            vpls: vpls_recomputed,
            shadow_maps: moved,
            gather: moved && self.settings.mode.has_indirect(),
        }
    }

    /// The VPLs that get indirect shadow maps in this mode.
    fn shadow_casting_vpls(&self, params: &WaveParams) -> Vec<usize> {
        match self.settings.mode {
            Mode::Accurate => visibility::accurate_shadow_vpls(
                self.wave.vpls(),
                self.settings.indirect_shadow_maps,
                self.settings.seed,
            ),
            Mode::Integrated => super::vpl::integrated_shadow_vpls(params).to_vec(),
            Mode::Direct | Mode::IndirectNoShadows => Vec::new(),
        }
    }

    fn frame_uniforms(&self, vpl_count: u32) -> FrameUniforms {
        let s = &self.settings;
        let light = &self.scene.light;
        let projection = self.light_projection();
        let (sm_w, sm_h) = s.shadow_map_size();
        let (scale, offset) = light.cone_scale_offset();
        let normal_offset = NORMAL_OFFSET_TEXELS * projection.texel_footprint(sm_h);
        FrameUniforms {
            view_proj: self.scene.camera.view_projection(s.width as f32 / s.height as f32).to_cols_array(),
            light_view_proj: projection.view_proj().to_cols_array(),
            light_position: light.position.extend(1.0).to_array(),
            light_direction: light.direction.normalize().extend(0.0).to_array(),
            light_radiance: (light.color * light.intensity).extend(0.0).to_array(),
            cone: [scale, offset, 0.0, 0.0],
            shadow: [1.0 / sm_w as f32, 1.0 / sm_h as f32, normal_offset, 0.0],
            counts: [self.buffers.vertex_count, vpl_count, s.mode as u32, s.direct_per_vertex as u32],
            gather: [self.d_min * self.d_min, 0.0, 0.0, 0.0],
            shadows: [s.mode.visibility_method(), self.indirect.projections.len() as u32, s.steps, 0],
            indirect_size: [sm_w as f32, sm_h as f32, 0.0, 0.0],
        }
    }

    /// The last frame's picture, as 8-bit sRGB.
    pub fn read_color(&self) -> image::RgbaImage {
        let bytes = self.readback.read_bytes();
        image::RgbaImage::from_raw(self.settings.width, self.settings.height, bytes)
            .expect("readback holds w*h*4 bytes")
    }

    /// The per-vertex indirect irradiance from the last frame's gather (rgb).
    pub fn read_irradiance(&self) -> GpuResult<Vec<Vec3>> {
        let raw: Vec<[f32; 4]> =
            read_buffer(&self.gpu, &self.irradiance, vk::PipelineStageFlags2::COMPUTE_SHADER)?;
        Ok(raw.iter().map(|v| Vec3::new(v[0], v[1], v[2])).collect())
    }

    /// The per-vertex (V_ind, number of depth tests) from the last gather.
    pub fn read_visibility(&self) -> GpuResult<Vec<(f32, u32)>> {
        let raw: Vec<[f32; 4]> =
            read_buffer(&self.gpu, &self.visibility, vk::PipelineStageFlags2::COMPUTE_SHADER)?;
        Ok(raw.iter().map(|v| (v[0], v[1] as u32)).collect())
    }

    /// The indirect shadow maps' depths (as for the direct one), one `Vec` per map.
    pub fn read_indirect_shadow_maps(&self) -> GpuResult<Vec<Vec<f32>>> {
        self.indirect.maps.iter().map(|m| read_depth_image(&self.gpu, m)).collect()
    }

    /// The indirect maps: VPL indices, projections, normal offsets and sizes.
    pub fn indirect_maps(&self) -> &IndirectShadowMaps {
        &self.indirect
    }

    /// The direct shadow map's depths, row-major from the top-left texel.
    pub fn read_direct_shadow_map(&self) -> GpuResult<Vec<f32>> {
        read_depth_image(&self.gpu, &self.direct_map)
    }

    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }
}

fn small_buffer(
    gpu: &Gpu,
    name: &str,
    kind: MemoryKind,
    size: u64,
    usage: vk::BufferUsageFlags,
    location: MemoryLocation,
) -> GpuResult<Buffer> {
    Buffer::new(gpu, &BufferDesc { name, kind, size, usage, location })
}

/// Copies a device buffer into a host-visible one and reads it (a one-shot stall, for
/// tests and reports, never in the frame loop).
pub fn read_buffer<T: bytemuck::Pod>(
    gpu: &Gpu,
    buffer: &Buffer,
    written_by: vk::PipelineStageFlags2,
) -> GpuResult<Vec<T>> {
    let staging = small_buffer(
        gpu,
        "readback staging",
        MemoryKind::Staging,
        buffer.size,
        vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuToCpu,
    )?;
    gpu::commands::one_shot(gpu, |cmd| {
        gpu::commands::memory_barrier(
            gpu,
            cmd,
            (written_by, vk::AccessFlags2::SHADER_STORAGE_WRITE),
            (vk::PipelineStageFlags2::ALL_TRANSFER, vk::AccessFlags2::TRANSFER_READ),
        );
        gpu::commands::copy_buffer(gpu, cmd, buffer, &staging);
        gpu::commands::transfer_to_host_barrier(gpu, cmd);
    })?;
    Ok(staging.read())
}

/// Reads a depth image that is in SHADER_READ_ONLY_OPTIMAL, and puts it back there.
pub fn read_depth_image(gpu: &Gpu, image: &Image) -> GpuResult<Vec<f32>> {
    let staging = small_buffer(
        gpu,
        "depth readback",
        MemoryKind::Staging,
        image.packed_bytes(),
        vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuToCpu,
    )?;
    gpu::commands::one_shot(gpu, |cmd| {
        let to_transfer = gpu::ImageBarrier {
            src_stage: vk::PipelineStageFlags2::FRAGMENT_SHADER | vk::PipelineStageFlags2::COMPUTE_SHADER,
            src_access: vk::AccessFlags2::NONE,
            dst_stage: vk::PipelineStageFlags2::ALL_TRANSFER,
            dst_access: vk::AccessFlags2::TRANSFER_READ,
            old_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            new_layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
        };
        gpu::commands::image_barrier(gpu, cmd, image, to_transfer);
        gpu::commands::copy_image_to_buffer(gpu, cmd, image, &staging);
        gpu::commands::image_barrier(
            gpu,
            cmd,
            image,
            gpu::ImageBarrier {
                src_stage: vk::PipelineStageFlags2::ALL_TRANSFER,
                src_access: vk::AccessFlags2::NONE,
                dst_stage: vk::PipelineStageFlags2::FRAGMENT_SHADER | vk::PipelineStageFlags2::COMPUTE_SHADER,
                dst_access: vk::AccessFlags2::SHADER_SAMPLED_READ,
                old_layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                new_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            },
        );
        gpu::commands::transfer_to_host_barrier(gpu, cmd);
    })?;
    Ok(staging.read())
}
