//! LightWave frames: the passes in order, their barriers, timings and dirty tracking.
//!
//! A frame = direct shadow map → indirect shadow maps → per-vertex gather → final raster
//! → readback. What moved decides what runs (seed: "CPU Responsibilities"):
//! - the VPLs are recomputed on the CPU only when the light moved;
//! - the shadow maps and the gather only when the light or an object moved;
//! - a frame in which nothing moved only rasterizes.
//!
//! Two frames can be in flight. Each frame slot owns what the CPU rewrites every frame
//! (uniforms, VPLs, map projections, object transforms, command buffer, fence, query
//! pool); the GPU-side results (maps, per-vertex buffers, targets) are shared, and the
//! passes' barriers order the second frame's writes after the first frame's reads (on
//! one queue, barriers cover everything submitted earlier).
use super::light_tree::LightTree;
use super::near_field::{self, NearFieldCache};
use super::reference::Falloff;
use super::scene_gpu::{SceneBuffers, TextureAtlas};
use super::settings::{GatherMethod, Mode, OutsideMap, RenderSettings, Visibility};
use super::shading::{self, FrameUniforms, GatherPass, ShadePass};
use super::shadows::{self, IndirectShadowMaps, LightProjection, ShadowPass, NORMAL_OFFSET_TEXELS};
use super::visibility::{self, Clusters};
use super::vpl::{Vpl, WaveParams};
use super::wave::WaveCache;
use crate::gpu::image::Sampler;
use crate::gpu::readback::{read_buffer, read_depth_image};
use crate::gpu::{self, vk, Gpu, GpuError, GpuResult, Image, PassTiming, SetLayout};
use crate::scene::{Aabb, Scene, SpotLight};
use glam::{Mat4, Vec3};
use std::time::Instant;

mod resources;
use resources::{FrameSlot, SlotContext, Submitted, Targets};
pub(crate) use resources::{SlotPlan, TargetPlan};

/// Frames the CPU may record ahead of the GPU.
pub const FRAMES_IN_FLIGHT: usize = 2;

/// Pass names, as they appear in timings and JSON.
pub mod pass {
    pub const DIRECT_SHADOW_MAP: &str = "direct_shadow_map";
    pub const INDIRECT_SHADOW_MAPS: &str = "indirect_shadow_maps";
    pub const GATHER: &str = "gather";
    pub const FINAL: &str = "final";
    pub const READBACK: &str = "readback";
    /// In recording order.
    pub const ALL: [&str; 5] = [DIRECT_SHADOW_MAP, INDIRECT_SHADOW_MAPS, GATHER, FINAL, READBACK];
}

/// What one frame recomputed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Recomputed {
    pub vpls: bool,
    /// The near field was traced again (an object moved, or the first frame).
    pub near_field: bool,
    pub shadow_maps: bool,
    pub gather: bool,
    /// The final raster: whenever anything it reads changed (the camera, the light, an
    /// object, a parameter); otherwise the colour target still holds this very picture.
    pub shading: bool,
}

/// What one frame did and how long it took.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FrameReport {
    /// The frame's number, from 0.
    pub frame: u64,
    pub passes: Vec<PassTiming>,
    /// The sum of the passes' GPU times.
    pub gpu_frame_ms: f64,
    /// CPU time to update the inputs, record and submit the frame.
    pub cpu_ms: f64,
    /// Of `cpu_ms`, the time spent recomputing the VPLs (0 when they were reused): for the
    /// surface wave, tracing its rays through the scene.
    pub vpl_cpu_ms: f64,
    /// Of `cpu_ms`, the time spent tracing the near field (0 when it was reused: it is
    /// traced again only when an object moved).
    pub near_field_cpu_ms: f64,
    /// With the cut gather, the tiles of `CUT_TILE` vertices whose cut, as last chosen,
    /// did not fit the cut-list buffer and which gather every VPL instead; else 0.
    pub cut_fallback_tiles: usize,
    pub recomputed: Recomputed,
}

impl FrameReport {
    pub fn pass_ms(&self, pass: &str) -> Option<f64> {
        self.passes.iter().find(|p| p.pass == pass).map(|p| p.ms)
    }
}

/// Where everything was when the maps and the gather were last computed.
#[derive(Clone, PartialEq)]
struct Pose {
    light: SpotLight,
    transforms: Vec<Mat4>,
}

/// The resources and passes of LightWave frames. Fields drop top to bottom: the slots
/// (waiting on their fences) first; the device handle inside each outlives them all.
pub struct Renderer {
    slots: Vec<FrameSlot>,
    shade: ShadePass,
    gather: GatherPass,
    shadow_pass: ShadowPass,
    frame_layout: SetLayout,
    _shadow_sampler: Sampler,
    _nearest_sampler: Sampler,
    targets: Targets,
    /// Referenced by the frame sets; kept alive with them.
    _atlas: TextureAtlas,
    buffers: SceneBuffers,
    wave: WaveCache,
    near: NearFieldCache,
    computed_for: Option<Pose>,
    /// The uniforms the colour target was last shaded with.
    shaded_with: Option<FrameUniforms>,
    clusters: Option<Clusters>,
    cluster_count: u32,
    /// The cut gather's light forest over the VPLs in the slot's order (empty with the
    /// full gather).
    light_tree: LightTree,
    /// The host's time choosing the last recomputed frame's tile cuts, and the most
    /// entries a tile's list has (the cut gather's dispatches cover them).
    cut_selection_ms: f64,
    cut_entries: u32,
    /// The tiles that gather every VPL, as the cuts were last chosen.
    cut_fallback_tiles: usize,
    /// The integrated method's in-between VPLs of the last recomputed frame (see
    /// [`in_between_eyes`]); empty in the other modes.
    in_between: Vec<Vpl>,
    next_slot: usize,
    frames_submitted: u64,
    gpu: Gpu,
    pub scene: Scene,
    pub settings: RenderSettings,
    /// The VPLs' falloff: d_min, and whether the near field cuts out the VPLs nearer.
    pub falloff: Falloff,
}

impl Renderer {
    /// Refuses (as [`GpuError::Input`]) settings and scenes it cannot render before it
    /// allocates anything, so nothing downstream meets a value it would panic on.
    pub fn new(gpu: &Gpu, scene: Scene, settings: RenderSettings) -> GpuResult<Renderer> {
        settings.validate().map_err(|e| GpuError::Input(e.to_string()))?;
        scene.check().map_err(|e| GpuError::Input(e.to_string()))?;
        let fault = crate::fault::point;
        let buffers = SceneBuffers::upload(gpu, &scene)?;
        fault("renderer: scene buffers");
        let atlas = TextureAtlas::upload(gpu, &scene.textures)?;
        fault("renderer: texture atlas");
        let targets = Targets::new(gpu, &settings, buffers.vertex_count)?;
        fault("renderer: targets");
        let shadow_sampler = Sampler::shadow(gpu, gpu.supports_linear_depth_filter(shadows::SHADOW_FORMAT))?;
        let nearest_sampler = Sampler::nearest(gpu)?;
        let frame_layout = shading::frame_layout(gpu)?;
        let shadow_pass = ShadowPass::new(gpu)?;
        fault("renderer: samplers and layouts");
        let samplers = (shadow_sampler.handle, nearest_sampler.handle);
        let slot_context = SlotContext {
            layout: &frame_layout,
            shadow_pass: &shadow_pass,
            buffers: &buffers,
            atlas: &atlas,
            targets: &targets,
            samplers,
            settings: &settings,
        };
        let vpl_count = super::vpl::vpl_count(settings.angle, settings.vpls_per_ray);
        let slots = (0..FRAMES_IN_FLIGHT)
            .map(|_| FrameSlot::new(gpu, &slot_context, vpl_count))
            .collect::<GpuResult<Vec<_>>>()?;
        fault("renderer: frame slots");
        let d_min = super::reference::default_d_min(&scene.bounds());
        let falloff = if settings.uses_near_field() {
            Falloff::with_near_field(d_min)
        } else {
            Falloff::clamped(d_min)
        };
        let shade = ShadePass::new(gpu, &frame_layout)?;
        let gather = GatherPass::new(gpu, &frame_layout, &settings)?;
        fault("renderer: passes");
        Ok(Renderer {
            slots,
            shade,
            gather,
            shadow_pass,
            frame_layout,
            _shadow_sampler: shadow_sampler,
            _nearest_sampler: nearest_sampler,
            targets,
            _atlas: atlas,
            buffers,
            wave: WaveCache::new(),
            near: NearFieldCache::default(),
            computed_for: None,
            shaded_with: None,
            clusters: None,
            light_tree: LightTree::default(),
            cut_selection_ms: 0.0,
            cut_entries: 0,
            cut_fallback_tiles: 0,
            cluster_count: 0,
            in_between: Vec::new(),
            next_slot: 0,
            frames_submitted: 0,
            gpu: gpu.clone(),
            scene,
            settings,
            falloff,
        })
    }

    /// The scene's bounds with every object where it is now.
    pub fn world_bounds(&self) -> Aabb {
        if self.scene.objects.iter().all(|o| o.transform == Mat4::IDENTITY) {
            return self.scene.bounds();
        }
        Aabb::from_points(self.scene.world_positions())
    }

    /// The spot's shadow-map frustum for the current light.
    pub fn light_projection(&self) -> LightProjection {
        let (w, h) = self.settings.shadow_map_size();
        LightProjection::spot(&self.scene.light, &self.world_bounds(), w as f32 / h as f32)
    }

    pub fn wave_params(&self) -> WaveParams {
        let reach = self.scene.bounds().farthest_corner_distance(self.scene.light.position);
        WaveParams::new(self.settings.angle, self.settings.vpls_per_ray, reach)
    }

    /// The VPLs of the last frame (empty before the first).
    pub fn vpls(&self) -> &[Vpl] {
        self.wave.vpls()
    }

    /// Renders one frame and waits for it; the picture is then in the readback buffer.
    pub fn render(&mut self) -> GpuResult<FrameReport> {
        self.submit()?;
        let mut reports = self.finish()?;
        Ok(reports.pop().expect("the frame just submitted"))
    }

    /// Records and submits the next frame without waiting for it. Returns the report of
    /// the frame that used this slot before (its fence is waited first, which with two
    /// slots is the frame before last, normally done already: no stall).
    pub fn submit(&mut self) -> GpuResult<Option<FrameReport>> {
        let index = self.next_slot;
        self.next_slot = (index + 1) % self.slots.len();
        let earlier = self.collect(index)?;
        let started = Instant::now();
        let cmd = self.slots[index].frame.begin()?;
        let recomputed = self.update_inputs(index)?;
        crate::fault::point("frame: inputs written");
        self.record(index, cmd, recomputed);
        crate::fault::point("frame: recorded");
        self.slots[index].frame.submit(&[], &[])?;
        crate::fault::point("frame: submitted");
        let frame = self.frames_submitted;
        self.frames_submitted += 1;
        let cpu_ms = started.elapsed().as_secs_f64() * 1e3;
        let vpl_cpu_ms = if recomputed.vpls { self.wave.last_cpu_ms } else { 0.0 };
        let near_field_cpu_ms = if recomputed.near_field { self.near.last_cpu_ms } else { 0.0 };
        let cut_fallback_tiles = self.cut_fallback_tiles;
        let done = Submitted { frame, cpu_ms, vpl_cpu_ms, near_field_cpu_ms, cut_fallback_tiles, recomputed };
        self.slots[index].submitted = Some(done);
        Ok(earlier)
    }

    /// Waits for every frame in flight and returns their reports, oldest first.
    pub fn finish(&mut self) -> GpuResult<Vec<FrameReport>> {
        let mut reports = Vec::new();
        for index in 0..self.slots.len() {
            if let Some(r) = self.collect(index)? {
                reports.push(r);
            }
        }
        reports.sort_by_key(|r| r.frame);
        Ok(reports)
    }

    /// Waits for slot `index`'s frame, if one is pending, and reads its timestamps.
    fn collect(&mut self, index: usize) -> GpuResult<Option<FrameReport>> {
        let slot = &mut self.slots[index];
        let Some(done) = slot.submitted.take() else { return Ok(None) };
        slot.frame.wait()?;
        let passes = slot.timestamps.results()?;
        crate::fault::point("frame: collected");
        let gpu_frame_ms = passes.iter().map(|p| p.ms).sum();
        Ok(Some(FrameReport {
            frame: done.frame,
            passes,
            gpu_frame_ms,
            cpu_ms: done.cpu_ms,
            vpl_cpu_ms: done.vpl_cpu_ms,
            near_field_cpu_ms: done.near_field_cpu_ms,
            cut_fallback_tiles: done.cut_fallback_tiles,
            recomputed: done.recomputed,
        }))
    }

    /// Forces the next frame to recompute everything.
    pub fn invalidate(&mut self) {
        self.computed_for = None;
        self.shaded_with = None;
    }

    /// Decides what this frame recomputes and writes the slot's inputs. Runs after the
    /// slot's fence, so the GPU no longer reads any of them.
    fn update_inputs(&mut self, index: usize) -> GpuResult<Recomputed> {
        // The light may have moved since `new` checked the scene: a reach that is no longer
        // a finite distance is the caller's input, refused here rather than in the wave.
        let params = self.wave_params();
        params.validate().map_err(|e| GpuError::Input(format!("this frame's light: {e}")))?;
        let vpls_recomputed = self.wave.get_wave(self.settings.wave, &self.scene, &params).1;
        let pose = Pose { light: self.scene.light, transforms: self.object_transforms() };
        let moved = self.computed_for.as_ref() != Some(&pose);
        self.slots[index].transforms.write(0, bytemuck::cast_slice(&pose.transforms));
        let mut near_field_traced = false;
        if moved {
            near_field_traced = self.update_near_field(index);
            let (vpls, light) = (self.wave.vpls(), &self.scene.light);
            let chosen = shadow_casting_vpls(&self.settings, vpls, light);
            self.in_between =
                in_between_eyes(&self.settings, vpls, &chosen, light, self.wave.built_surfaces());
            if !self.in_between.is_empty() {
                self.slots[index].step_eyes.write(0, bytemuck::cast_slice(&self.in_between));
            }
            self.write_vpls(index, &chosen);
            let frame = shadows::MapFrame::for_mode(self.settings.mode);
            let infos = self.targets.indirect.aim(self.wave.vpls(), &chosen, &self.world_bounds(), frame);
            if !infos.is_empty() {
                self.slots[index].indirect_info.write(0, bytemuck::cast_slice(&infos));
            }
            if self.settings.mode == Mode::Reference {
                self.upload_reference_irradiance()?;
            }
            self.computed_for = Some(pose);
        }
        let uniforms = self.frame_uniforms(self.wave.vpls().len() as u32);
        self.slots[index].uniforms.write(0, bytemuck::bytes_of(&uniforms));
        // The uniforms carry the camera and every parameter the raster reads; with the
        // pose unchanged as well, shading again would write the same picture.
        let same_picture = !moved
            && self.shaded_with.is_some_and(|u| bytemuck::bytes_of(&u) == bytemuck::bytes_of(&uniforms));
        self.shaded_with = Some(uniforms);
        Ok(Recomputed {
            vpls: vpls_recomputed,
            near_field: near_field_traced,
            shadow_maps: moved,
            gather: moved && self.settings.mode.has_indirect(),
            shading: !same_picture,
        })
    }

    /// Traces the near field again if an object moved, and brings the slot's copy up to
    /// date; returns whether it traced. Nothing to do without the near field.
    fn update_near_field(&mut self, index: usize) -> bool {
        if !self.settings.uses_near_field() {
            return false;
        }
        let vertices = self.scene.mesh.vertex_count();
        let capacity = near_field::sample_capacity(&self.settings, vertices);
        let surfaces = self.wave.surfaces(&self.scene);
        let traced = self.near.get(&self.scene, surfaces, self.falloff.d_min, capacity).1;
        let slot = &mut self.slots[index];
        if slot.near_generation != self.near.generation {
            let field = self.near.field();
            slot.near_ranges.write(0, bytemuck::cast_slice(&field.ranges));
            if !field.samples.is_empty() {
                slot.near_samples.write(0, bytemuck::cast_slice(&field.samples));
            }
            slot.near_generation = self.near.generation;
        }
        traced
    }

    /// The slot's VPLs: in wave order, or, for the clustered estimator, in cluster order
    /// with the cluster table beside them.
    fn write_vpls(&mut self, index: usize, chosen: &[usize]) {
        let clustered = self.settings.visibility == Visibility::Clustered;
        let clusters = match self.settings.mode {
            Mode::Accurate if clustered => Some(Clusters::accurate(self.wave.vpls(), chosen)),
            Mode::Integrated if clustered => Some(Clusters::integrated(
                self.wave.vpls(),
                &self.in_between,
                chosen.len() as u32,
                self.settings.steps,
            )),
            _ => None,
        };
        let (vpls, generation) = (self.wave.vpls(), self.wave.generation);
        let slot = &mut self.slots[index];
        self.cluster_count = match &clusters {
            Some(c) => slot.write_clusters(vpls, c),
            None => {
                if slot.vpl_generation != generation {
                    slot.vpl_buffer_write(vpls, generation);
                }
                0
            }
        };
        self.light_tree = match self.settings.gather {
            GatherMethod::Cut if self.settings.mode.has_indirect() => light_tree_of(vpls, clusters.as_ref()),
            _ => LightTree::default(),
        };
        if !self.light_tree.nodes.is_empty() {
            slot.light_tree.write(0, bytemuck::cast_slice(&self.light_tree.nodes));
        }
        self.clusters = clusters;
        self.write_tile_cuts(index);
    }

    /// The cut gather's tiles' cuts, chosen on the host from the new light forest and
    /// the vertices where they now are (light_tree::tile_cuts), into the slot; the time
    /// it took is [`Renderer::cut_selection_ms`].
    fn write_tile_cuts(&mut self, index: usize) {
        if self.light_tree.nodes.is_empty() {
            // No forest (the full gather, or no VPLs): for the cut gather one dispatch of
            // no entries, and headers that count nothing (the shader reports the coarse
            // cut and the bounds from them).
            (self.cut_selection_ms, self.cut_fallback_tiles, self.cut_entries) = (0.0, 0, 0);
            if self.settings.gather == GatherMethod::Cut {
                let headers = self.cut_list_layout().header_words(self.scene.mesh.vertex_count());
                self.slots[index].cut_lists.mapped_mut::<u32>()[..headers].fill(0);
            }
            return;
        }
        let started = std::time::Instant::now();
        let (positions, normals) = (self.scene.world_positions(), self.scene.world_normals());
        let layout = self.cut_list_layout();
        let words = self.slots[index].cut_lists.mapped_mut::<u32>();
        let (longest, fallbacks) = super::light_tree::tile_cuts(
            &self.light_tree,
            (&positions, &normals),
            self.falloff,
            self.settings.cut_error,
            (layout, words),
        );
        (self.cut_entries, self.cut_fallback_tiles) = (longest, fallbacks);
        self.cut_selection_ms = started.elapsed().as_secs_f64() * 1e3;
    }

    /// The cut-list buffer's layout, as the slots were planned.
    fn cut_list_layout(&self) -> super::light_tree::CutListLayout {
        let vpl_count = super::vpl::vpl_count(self.settings.angle, self.settings.vpls_per_ray);
        resources::cut_list_layout(&self.settings, vpl_count)
    }

    /// The host's time choosing the tiles' cuts in the last frame that recomputed them
    /// (the coarse estimates and one walk of the forest per tile), in ms; 0 without the
    /// cut gather. Part of the cut gather's cost beside its GPU time.
    pub fn cut_selection_ms(&self) -> f64 {
        self.cut_selection_ms
    }

    /// The cut gather's light forest of the last recomputed frame (empty with the full
    /// gather), over the VPLs in the order the GPU has them.
    pub fn light_tree(&self) -> &LightTree {
        &self.light_tree
    }

    /// The integrated method's in-between VPLs of the last recomputed frame, pair-major,
    /// S + 2 a pair (empty in the other modes).
    pub fn step_eyes(&self) -> &[Vpl] {
        &self.in_between
    }

    /// The clustered estimator's grouping of the last recomputed frame, if it is on.
    pub fn clusters(&self) -> Option<&Clusters> {
        self.clusters.as_ref()
    }

    /// The reference mode's "gather": every VPL's visibility to every vertex by a ray
    /// cast on the CPU, uploaded in place of the GPU gather's result.
    fn upload_reference_irradiance(&self) -> GpuResult<()> {
        let mut world = self.scene.mesh.clone();
        world.positions = self.scene.world_positions();
        world.normals = self.scene.world_normals();
        let mut e = super::ground_truth::reference_irradiance(
            &world,
            &world.positions,
            &world.normals,
            self.wave.vpls(),
            self.falloff,
        );
        if let Some(surfaces) = self.wave.built_surfaces().filter(|_| self.settings.uses_near_field()) {
            let near = near_field::near_irradiance_exact(self.near.field(), surfaces, &self.scene.light);
            e.iter_mut().zip(near).for_each(|(e, near)| *e += near);
        }
        let data: Vec<[f32; 4]> = e.iter().map(|v| v.extend(0.0).to_array()).collect();
        let shaders = vk::PipelineStageFlags2::VERTEX_SHADER | vk::PipelineStageFlags2::COMPUTE_SHADER;
        gpu::readback::write_buffer(&self.gpu, &self.targets.irradiance, bytemuck::cast_slice(&data), shaders)
    }
    /// One transform per object (at least one: a scene without objects has an identity).
    fn object_transforms(&self) -> Vec<Mat4> {
        let mut t: Vec<Mat4> = self.scene.objects.iter().map(|o| o.transform).collect();
        if t.is_empty() {
            t.push(Mat4::IDENTITY);
        }
        t
    }

    /// Records the frame's passes into `cmd`, each between two timestamps.
    fn record(&mut self, index: usize, cmd: vk::CommandBuffer, recomputed: Recomputed) {
        let view_proj = self.light_projection_for(&self.targets.direct_map).view_proj();
        let slot = &mut self.slots[index];
        let (b, t) = (&self.buffers, &self.targets);
        let stamps = &mut slot.timestamps;
        stamps.begin_frame(cmd);
        if recomputed.shadow_maps {
            stamps.scope(cmd, pass::DIRECT_SHADOW_MAP, || {
                self.shadow_pass.record(
                    cmd,
                    &slot.shadow_set,
                    &t.direct_map,
                    view_proj,
                    &b.indices,
                    b.index_count,
                )
            });
            if !t.indirect.maps.is_empty() {
                stamps.scope(cmd, pass::INDIRECT_SHADOW_MAPS, || {
                    t.indirect.record(&self.shadow_pass, &slot.shadow_set, cmd, &b.indices, b.index_count)
                });
            }
        }
        if recomputed.gather && self.settings.mode != Mode::Reference {
            let set = (&self.frame_layout, &slot.frame_set);
            let count = match self.settings.gather {
                GatherMethod::Full => self.wave.vpls().len() as u32,
                GatherMethod::Cut => self.cut_entries,
            };
            stamps.scope(cmd, pass::GATHER, || self.gather.record(cmd, set, b.vertex_count, count));
        }
        if recomputed.shading {
            stamps.scope(cmd, pass::FINAL, || {
                let set = (&self.frame_layout, &slot.frame_set);
                self.shade.record(cmd, set, &t.color, &t.camera_depth, &b.indices, b.index_count)
            });
        }
        let gpu = &self.gpu;
        stamps.scope(cmd, pass::READBACK, || {
            // The previous frame's copy into the same buffer must land first (WAW).
            let transfer = (vk::PipelineStageFlags2::ALL_TRANSFER, vk::AccessFlags2::TRANSFER_WRITE);
            gpu::commands::memory_barrier(gpu, cmd, transfer, transfer);
            gpu::commands::copy_image_to_buffer(gpu, cmd, &t.color, &t.readback);
            gpu::commands::transfer_to_host_barrier(gpu, cmd);
        });
    }

    fn light_projection_for(&self, map: &Image) -> LightProjection {
        LightProjection::spot(&self.scene.light, &self.world_bounds(), map.width as f32 / map.height as f32)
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
            falloff_scale: scale,
            falloff_offset: offset,
            direct_texel_u: 1.0 / sm_w as f32,
            direct_texel_v: 1.0 / sm_h as f32,
            direct_normal_offset: normal_offset,
            vertex_count: self.buffers.vertex_count,
            vpl_count,
            mode: s.mode.raster_mode(),
            direct_per_vertex: s.direct_per_vertex as u32,
            d_min2: self.falloff.d_min * self.falloff.d_min,
            near_cut2: self.falloff.cut2(),
            near_weight: self.near_field_weight(),
            indirect_map_count: self.targets.indirect.projections.len() as u32,
            steps: s.steps,
            indirect_width: sm_w as f32,
            indirect_height: sm_h as f32,
            outside_lit: (s.outside_map == OutsideMap::Lit) as u32,
            cluster_count: self.cluster_count,
            cut_gather: !self.light_tree.nodes.is_empty() as u32,
            cut_error: s.cut_error,
            cut_list_stride: self.cut_list_layout().stride as u32,
            tree_nodes: self.light_tree.nodes.len() as u32,
            unused_0: 0,
            unused_1: 0,
        }
    }

    /// What one near sample weighs in the gather: 1 / its rays, or 0 with the near field
    /// off (the shader then reads no sample).
    fn near_field_weight(&self) -> f32 {
        if self.settings.uses_near_field() {
            self.near.field().weight()
        } else {
            0.0
        }
    }

    /// The spot's shadow map as the CPU models it, on `depths` (from
    /// [`read_direct_shadow_map`](Self::read_direct_shadow_map)).
    pub fn direct_depth_map<'a>(&self, depths: &'a [f32]) -> visibility::DepthMap<'a> {
        let projection = self.light_projection();
        let (width, height) = self.settings.shadow_map_size();
        visibility::DepthMap {
            view_proj: projection.view_proj(),
            eye: self.scene.light.position,
            depth_range: (projection.near, projection.far),
            normal_offset: NORMAL_OFFSET_TEXELS * projection.texel_footprint(height),
            width,
            height,
            depths,
        }
    }

    /// The near field of the last frame that traced it (empty without one).
    pub fn near_field(&self) -> &near_field::NearField {
        self.near.field()
    }

    /// The picture of the last frame that finished, as 8-bit sRGB. Call after
    /// [`render`](Self::render) or [`finish`](Self::finish).
    pub fn read_color(&self) -> image::RgbaImage {
        let bytes = self.targets.readback.read_bytes();
        image::RgbaImage::from_raw(self.settings.width, self.settings.height, bytes)
            .expect("readback holds w*h*4 bytes")
    }

    /// The per-vertex indirect irradiance from the last gather (rgb, V_ind applied).
    pub fn read_irradiance(&self) -> GpuResult<Vec<Vec3>> {
        let raw: Vec<[f32; 4]> =
            read_buffer(&self.gpu, &self.targets.irradiance, vk::PipelineStageFlags2::COMPUTE_SHADER)?;
        Ok(raw.iter().map(|v| Vec3::new(v[0], v[1], v[2])).collect())
    }

    /// The per-vertex buffer the gather writes beside the irradiance: (V_ind, depth
    /// tests, evaluations, cut group), as floats.
    fn read_visibility_buffer(&self) -> GpuResult<Vec<[f32; 4]>> {
        read_buffer(&self.gpu, &self.targets.visibility, vk::PipelineStageFlags2::COMPUTE_SHADER)
    }

    /// The per-vertex (V_ind, number of depth tests) from the last gather.
    pub fn read_visibility(&self) -> GpuResult<Vec<(f32, u32)>> {
        let raw = self.read_visibility_buffer()?;
        Ok(raw.iter().map(|v| (v[0], v[1] as u32)).collect())
    }

    /// The VPL-sized evaluations each vertex's gather made, as the shader counted them:
    /// every VPL for the full gather; for the cut, its coarse estimate's, its
    /// representatives and its share of its tile's bounds.
    pub fn read_gather_evaluations(&self) -> GpuResult<Vec<f32>> {
        let raw = self.read_visibility_buffer()?;
        Ok(raw.iter().map(|v| v[2]).collect())
    }

    /// The tile each vertex's cut was shared in (the cut gather's workgroup, of
    /// `CUT_TILE` consecutive vertices, as the oracle, `light_tree::gather_cut_tiles`,
    /// takes them).
    pub fn read_gather_tiles(&self) -> GpuResult<Vec<u32>> {
        let raw = self.read_visibility_buffer()?;
        Ok(raw.iter().map(|v| v[3] as u32).collect())
    }

    /// The indirect shadow maps' depths (as for the direct one), one `Vec` per map.
    pub fn read_indirect_shadow_maps(&self) -> GpuResult<Vec<Vec<f32>>> {
        self.targets.indirect.maps.iter().map(|m| read_depth_image(&self.gpu, m)).collect()
    }

    /// The indirect maps: VPL indices, projections, normal offsets and sizes.
    pub fn indirect_maps(&self) -> &IndirectShadowMaps {
        &self.targets.indirect
    }

    /// The direct shadow map's depths, row-major from the top-left texel.
    pub fn read_direct_shadow_map(&self) -> GpuResult<Vec<f32>> {
        read_depth_image(&self.gpu, &self.targets.direct_map)
    }

    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// The colour target (R8G8B8A8_SRGB, screen size). After a frame's final pass it is
    /// in TRANSFER_SRC_OPTIMAL, written at COLOR_ATTACHMENT_OUTPUT: a presenter blits it
    /// from there in a later submission (the next frame's barrier waits for transfers).
    pub fn color_target(&self) -> &Image {
        &self.targets.color
    }
}

/// The VPLs whose shadow maps the mode renders (indices into the wave).
pub fn shadow_casting_vpls(settings: &RenderSettings, vpls: &[Vpl], light: &SpotLight) -> Vec<usize> {
    match settings.mode {
        Mode::Accurate => {
            visibility::accurate_shadow_vpls(vpls, settings.indirect_shadow_maps, settings.seed)
        }
        Mode::Integrated => super::vpl::integrated_shadow_vpls_among(vpls, light, settings.angle),
        Mode::Direct | Mode::IndirectNoShadows | Mode::Reference => Vec::new(),
    }
}

/// The integrated method's in-between VPLs for its `chosen` maps (`vpl::in_between_vpls`),
/// pair-major, S + 2 a pair: the volume wave's on the shell between the pair's radii,
/// facing out along the ray; the surface wave's where the in-between ray from the light
/// lands on `surfaces`. Empty in the other modes.
pub fn in_between_eyes(
    settings: &RenderSettings,
    vpls: &[Vpl],
    chosen: &[usize],
    light: &SpotLight,
    surfaces: Option<&super::surface_wave::SurfaceScene>,
) -> Vec<Vpl> {
    if settings.mode != Mode::Integrated {
        return Vec::new();
    }
    let origin = light.position;
    let land = |dir: glam::Vec3, radius: f32| match (settings.wave, surfaces) {
        (super::settings::Wave::Surface, Some(surfaces)) => surfaces.landing(origin, dir),
        _ => Some((origin + dir * radius, dir)),
    };
    super::vpl::in_between_vpls(vpls, chosen, settings.steps, origin, land)
}

/// One light tree per visibility cluster over the VPLs in cluster order, or one over all
/// of them in wave order (global visibility, which multiplies after the gather).
fn light_tree_of(vpls: &[Vpl], clusters: Option<&Clusters>) -> LightTree {
    match clusters {
        Some(c) => {
            let ordered: Vec<Vpl> = c.order.iter().map(|&i| vpls[i]).collect();
            let ranges: Vec<(usize, usize)> = c.ranges.iter().map(|r| (r.0 as usize, r.1 as usize)).collect();
            LightTree::build(&ordered, &ranges)
        }
        None => LightTree::build(vpls, &[(0, vpls.len())]),
    }
}
