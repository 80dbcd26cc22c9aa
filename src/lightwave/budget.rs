//! Memory budgets: what a configuration needs on the device, known *before* anything
//! large is allocated, and which configurations fit a budget.
//!
//! The estimate asks the driver for every image's `VkMemoryRequirements`
//! ([`Image::query_requirements`]: an unbound `VkImage`, no memory) and replays the
//! ledger's arena placement for the small buffers, so it equals the ledger's total after
//! `Renderer::new` for the same configuration (the `memory` tests check it).
//!
//! Sizes are printed by [`crate::gpu::bytes`] (MiB = 1024², as the seed's "MB" is);
//! `--budget` is parsed by the command line (`app::sizes`), not here.
use crate::gpu::bytes::{grouped, mib};
use crate::gpu::image::texel_bytes;
use crate::gpu::memory::{RangeAllocator, ARENA_BLOCK_BYTES, DEDICATED_THRESHOLD};
use crate::gpu::{vk, Budget, Gpu, GpuResult, Image, ImageDesc, MemoryKind, MemoryLocation};
use crate::lightwave::near_field;
use crate::lightwave::renderer::{self, FRAMES_IN_FLIGHT};
use crate::lightwave::scene_gpu;
use crate::lightwave::settings::{Mode, RenderSettings, INTEGRATED_MAPS, SM_RATIOS};
use crate::lightwave::shading::{FrameUniforms, COLOR_FORMAT, DEPTH_FORMAT};
use crate::lightwave::shadows::{self, IndirectMapInfo};
use crate::lightwave::vpl::{self, Vpl};
use crate::scene::Scene;
use serde::Serialize;
use std::collections::HashMap;

/// One `vkAllocateMemory` the renderer will make, as the ledger will record it.
#[derive(Clone, Debug, Serialize)]
pub struct PlannedAllocation {
    pub name: String,
    pub kind: MemoryKind,
    pub detail: String,
    pub bytes: u64,
    pub alignment: u64,
}

/// What a configuration needs.
#[derive(Clone, Debug, Serialize)]
pub struct Estimate {
    /// What is allocated once `Renderer::new` returns.
    pub allocations: Vec<PlannedAllocation>,
    /// 16 MiB arena blocks among `allocations`.
    pub arena_blocks: u32,
    /// The sum of `allocations`: the ledger's total after `Renderer::new`.
    pub bytes: u64,
    /// The highest total while `Renderer::new` runs (transient staging buffers included);
    /// this is what must fit the budget.
    pub peak_bytes: u64,
}

/// One step of `Renderer::new` as the ledger sees it, in order (arena placement and the
/// peak depend on the order).
enum Step {
    Buffer {
        name: &'static str,
        kind: MemoryKind,
        size: u64,
        location: MemoryLocation,
    },
    /// `Buffer::with_data` into device memory: where the CPU cannot map that memory, a
    /// staging buffer of the same size is allocated and freed after the copy.
    Uploaded {
        name: &'static str,
        size: u64,
    },
    Image {
        name: String,
        desc: ImageDesc<'static>,
    },
    /// A staging buffer allocated and freed at once (`readback::upload_image`).
    Staging {
        name: &'static str,
        size: u64,
    },
}

/// The steps of `Renderer::new`, mirrored from it, `SceneBuffers::upload`,
/// `TextureAtlas::upload`, `Targets::new` and `FrameSlot::new`. If one of those gains an
/// allocation, add it here: the test `the_estimate_equals_the_ledger` fails until the two
/// agree.
fn renderer_steps(gpu: &Gpu, scene: &Scene, settings: &RenderSettings) -> Vec<Step> {
    use MemoryKind as K;
    use MemoryLocation as L;
    let mesh = &scene.mesh;
    let vec4s = mesh.vertex_count() as u64 * 16;
    let up = |name, size| Step::Uploaded { name, size };
    let mut steps = vec![
        up("scene positions", vec4s),
        up("scene normals", vec4s),
        up("scene albedo", vec4s),
        up("scene texcoords", vec4s),
        up("scene object ids", mesh.vertex_count() as u64 * 4),
        up("scene indices", mesh.indices.len() as u64 * 4),
    ];
    let max = gpu.limits().max_image_dimension2_d.min(8192);
    let atlas = scene_gpu::pack_atlas(&scene.textures, max);
    let atlas_usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST;
    let atlas_desc = image_desc(
        K::SceneBuffer,
        (atlas.width.min(max), atlas.height.min(max)),
        vk::Format::R8G8B8A8_SRGB,
        atlas_usage,
    );
    steps.push(Step::Image { name: "texture atlas".into(), desc: atlas_desc });
    steps.push(Step::Staging { name: "image upload", size: atlas.width as u64 * atlas.height as u64 * 4 });
    steps.push(up("texture rectangles", (scene.textures.len() as u64 + 1) * 16));
    steps.extend(target_steps(settings, vec4s));
    let maps = settings.indirect_map_count().max(1) as u64;
    let vpls = vpl::vpl_count(settings.angle, settings.vpls_per_ray) as u64 * size_of::<Vpl>() as u64;
    let objects = scene.objects.len().max(1) as u64;
    for _ in 0..FRAMES_IN_FLIGHT {
        let b = |name, kind, size| Step::Buffer { name, kind, size, location: L::CpuToGpu };
        steps.push(b("frame uniforms", K::Uniform, size_of::<FrameUniforms>() as u64));
        steps.push(b("VPLs", K::VplBuffer, vpls));
        steps.push(b(
            "indirect shadow-map projections",
            K::Uniform,
            maps * size_of::<IndirectMapInfo>() as u64,
        ));
        steps.push(b("visibility clusters", K::VplBuffer, renderer::cluster_capacity(settings) * 16));
        steps.push(b("object transforms", K::SceneBuffer, objects * 64));
        let vertices = mesh.vertex_count();
        steps.push(b(
            "near-field ranges",
            K::PerVertexBuffer,
            near_field::range_capacity(settings, vertices) * 8,
        ));
        let sample = size_of::<near_field::NearSample>() as u64;
        steps.push(b(
            "near-field samples",
            K::PerVertexBuffer,
            near_field::sample_capacity(settings, vertices) * sample,
        ));
    }
    steps
}

/// `Targets::new`: colour target, readback, camera depth, the shadow maps, and the
/// per-vertex buffers.
fn target_steps(settings: &RenderSettings, per_vertex: u64) -> Vec<Step> {
    use MemoryKind as K;
    let screen = (settings.width, settings.height);
    let (sm_w, sm_h) = settings.shadow_map_size();
    let colour_usage = vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC;
    let depth_usage = vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT;
    let readback = screen.0 as u64 * screen.1 as u64 * texel_bytes(COLOR_FORMAT);
    let mut steps = vec![
        Step::Image {
            name: "colour target".into(),
            desc: image_desc(K::RenderTarget, screen, COLOR_FORMAT, colour_usage),
        },
        Step::Buffer {
            name: "colour readback",
            kind: K::Staging,
            size: readback,
            location: MemoryLocation::GpuToCpu,
        },
        Step::Image {
            name: "camera depth".into(),
            desc: image_desc(K::RenderTarget, screen, DEPTH_FORMAT, depth_usage),
        },
        Step::Image { name: "direct shadow map".into(), desc: shadows::shadow_map_desc("", sm_w, sm_h) },
    ];
    for i in 0..settings.indirect_map_count() {
        steps.push(Step::Image {
            name: format!("indirect shadow map {i}"),
            desc: shadows::shadow_map_desc("", sm_w, sm_h),
        });
    }
    for name in ["per-vertex visibility", "per-vertex irradiance"] {
        steps.push(Step::Buffer {
            name,
            kind: K::PerVertexBuffer,
            size: per_vertex,
            location: MemoryLocation::GpuOnly,
        });
    }
    steps
}

fn image_desc(
    kind: MemoryKind,
    (width, height): (u32, u32),
    format: vk::Format,
    usage: vk::ImageUsageFlags,
) -> ImageDesc<'static> {
    ImageDesc { name: "", kind, width, height, format, usage }
}

/// The memory type the ledger would give a buffer in `location`, assuming the buffer
/// accepts every type (true of lavapipe's single type and of common desktop drivers).
fn buffer_memory_type(gpu: &Gpu, location: MemoryLocation) -> u32 {
    gpu.memory_type_for(u32::MAX, location).unwrap_or(0)
}

/// Where a replayed allocation went, to free it again.
#[derive(Clone, Copy)]
enum Placed {
    Dedicated(u64),
    Sub { block: u64, offset: u64, size: u64 },
}

struct ReplayBlock {
    id: u64,
    memory_type: u32,
    range: RangeAllocator,
    live: usize,
}

/// The ledger's bookkeeping without the driver: dedicated allocations for images and
/// large buffers, first-fit 16 MiB blocks (one list per memory type) for the rest, a
/// block freed with its last buffer; the running total and its peak.
struct Replay {
    live: Vec<(u64, PlannedAllocation)>,
    blocks: Vec<ReplayBlock>,
    next_id: u64,
    peak: u64,
}

/// Buffer requirements are modelled, not queried (the GPU layer has no query for
/// buffers): size = the buffer's size, at least 4 B as `Buffer::new` creates it (lavapipe's
/// own figure); alignment 256 B, the largest a buffer offset limit may be, so the replay
/// never packs tighter than the driver.
const BUFFER_ALIGNMENT: u64 = 256;

impl Replay {
    fn new() -> Self {
        Replay { live: Vec::new(), blocks: Vec::new(), next_id: 1, peak: 0 }
    }

    fn total(&self) -> u64 {
        self.live.iter().map(|(_, a)| a.bytes).sum()
    }

    fn dedicated(&mut self, entry: PlannedAllocation) -> Placed {
        let id = self.next_id;
        self.next_id += 1;
        self.live.push((id, entry));
        self.peak = self.peak.max(self.total());
        Placed::Dedicated(id)
    }

    fn buffer(&mut self, name: &str, kind: MemoryKind, size: u64, memory_type: u32) -> Placed {
        let size = size.max(4);
        if size >= DEDICATED_THRESHOLD {
            let detail = format!("buffer, {size} B");
            return self.dedicated(PlannedAllocation {
                name: name.into(),
                kind,
                detail,
                bytes: size,
                alignment: BUFFER_ALIGNMENT,
            });
        }
        let fits = self
            .blocks
            .iter_mut()
            .filter(|b| b.memory_type == memory_type)
            .find_map(|b| b.range.allocate(size, BUFFER_ALIGNMENT).map(|offset| (b, offset)));
        let (block, offset) = match fits {
            Some((b, offset)) => (b.id, offset),
            None => self.new_block(memory_type, size),
        };
        let b = self.blocks.iter_mut().find(|b| b.id == block).expect("block exists");
        b.live += 1;
        Placed::Sub { block, offset, size }
    }

    /// A fresh block with the first buffer placed at 0, named as the ledger names it.
    fn new_block(&mut self, memory_type: u32, size: u64) -> (u64, u64) {
        let name = format!("buffer arena {} (type {memory_type})", self.blocks.len());
        let entry = PlannedAllocation {
            name,
            kind: MemoryKind::Arena,
            detail: "sub-allocated small buffers".into(),
            bytes: ARENA_BLOCK_BYTES,
            alignment: 256,
        };
        let Placed::Dedicated(id) = self.dedicated(entry) else { unreachable!() };
        let mut range = RangeAllocator::new(ARENA_BLOCK_BYTES);
        let offset = range.allocate(size, BUFFER_ALIGNMENT).expect("a small buffer fits an empty block");
        self.blocks.push(ReplayBlock { id, memory_type, range, live: 0 });
        (id, offset)
    }

    fn free(&mut self, placed: Placed) {
        let id = match placed {
            Placed::Dedicated(id) => id,
            Placed::Sub { block, offset, size } => {
                let b = self.blocks.iter_mut().find(|b| b.id == block).expect("block exists");
                b.range.release(offset, size);
                b.live -= 1;
                if b.live > 0 {
                    return;
                }
                self.blocks.retain(|b| b.id != block);
                block
            }
        };
        self.live.retain(|(i, _)| *i != id);
    }
}

/// Estimates configurations, asking the driver once per distinct image.
pub struct Estimator<'a> {
    gpu: &'a Gpu,
    scene: &'a Scene,
    images: HashMap<(u32, u32, i32, u32), vk::MemoryRequirements>,
}

impl<'a> Estimator<'a> {
    pub fn new(gpu: &'a Gpu, scene: &'a Scene) -> Self {
        Estimator { gpu, scene, images: HashMap::new() }
    }

    /// The driver's requirements for an image, without allocating it.
    pub fn image_requirements(&mut self, desc: &ImageDesc) -> GpuResult<vk::MemoryRequirements> {
        let key = (desc.width, desc.height, desc.format.as_raw(), desc.usage.as_raw());
        if let Some(r) = self.images.get(&key) {
            return Ok(*r);
        }
        let r = Image::query_requirements(self.gpu, desc)?;
        self.images.insert(key, r);
        Ok(r)
    }

    /// Everything `Renderer::new` allocates for `settings`, replayed through the
    /// ledger's rules with the driver's image requirements.
    pub fn estimate(&mut self, settings: &RenderSettings) -> GpuResult<Estimate> {
        let device_type = buffer_memory_type(self.gpu, MemoryLocation::GpuOnly);
        let host_type = buffer_memory_type(self.gpu, MemoryLocation::CpuToGpu);
        // CpuToGpu memory is host-visible by definition; device memory of another type is
        // taken as not mappable, so `with_data` stages through it.
        let staged_uploads = device_type != host_type;
        let mut replay = Replay::new();
        for step in renderer_steps(self.gpu, self.scene, settings) {
            match step {
                Step::Buffer { name, kind, size, location } => {
                    replay.buffer(name, kind, size, buffer_memory_type(self.gpu, location));
                }
                Step::Uploaded { name, size } => {
                    replay.buffer(name, MemoryKind::SceneBuffer, size, device_type);
                    if staged_uploads {
                        let staging = replay.buffer("staging upload", MemoryKind::Staging, size, host_type);
                        replay.free(staging);
                    }
                }
                Step::Staging { name, size } => {
                    let staging = replay.buffer(name, MemoryKind::Staging, size, host_type);
                    replay.free(staging);
                }
                Step::Image { name, desc } => {
                    let r = self.image_requirements(&desc)?;
                    let detail = format!("{}x{} {:?}", desc.width, desc.height, desc.format);
                    replay.dedicated(PlannedAllocation {
                        name,
                        kind: desc.kind,
                        detail,
                        bytes: r.size,
                        alignment: r.alignment,
                    });
                }
            }
        }
        let allocations: Vec<PlannedAllocation> = replay.live.into_iter().map(|(_, a)| a).collect();
        let arena_blocks = allocations.iter().filter(|a| a.kind == MemoryKind::Arena).count() as u32;
        let bytes = allocations.iter().map(|a| a.bytes).sum();
        Ok(Estimate { allocations, arena_blocks, bytes, peak_bytes: replay.peak })
    }
}

/// A configuration with what it costs and what it gives.
#[derive(Clone, Debug, Serialize)]
pub struct Candidate {
    pub mode: Mode,
    /// N for accurate, 5 for integrated, 0 otherwise.
    pub indirect_shadow_maps: u32,
    pub steps: Option<u32>,
    pub sm_ratio: f32,
    pub shadow_map_width: u32,
    pub shadow_map_height: u32,
    /// Shadow maps in all: the direct one plus the indirect ones.
    pub shadow_maps: u32,
    /// Indirect shadows per vertex: N for accurate, (S + 2)·10 for integrated.
    pub indirect_shadows: u32,
    /// Device memory of the whole configuration once created (the ledger's total).
    pub bytes: u64,
    /// The most it holds at once while being created (= `bytes` unless staging buffers
    /// outgrow what is allocated after them); what must fit a budget.
    pub peak_bytes: u64,
    /// The flags that select it (append to the screen and scene flags).
    pub flags: String,
}

impl Candidate {
    pub fn new(settings: &RenderSettings, estimate: &Estimate) -> Candidate {
        let (w, h) = settings.shadow_map_size();
        let mode = settings.mode;
        Candidate {
            mode,
            indirect_shadow_maps: settings.indirect_map_count(),
            steps: (mode == Mode::Integrated).then_some(settings.steps),
            sm_ratio: settings.sm_ratio,
            shadow_map_width: w,
            shadow_map_height: h,
            shadow_maps: settings.shadow_map_count(),
            indirect_shadows: settings.num_indirect_shadows(),
            bytes: estimate.bytes,
            peak_bytes: estimate.peak_bytes,
            flags: flags(settings),
        }
    }

    /// `base` (screen, wave, scene choices) with this candidate's mode, maps and ratio.
    pub fn settings(&self, base: &RenderSettings) -> RenderSettings {
        let mut s = RenderSettings { mode: self.mode, sm_ratio: self.sm_ratio, ..base.clone() };
        match self.mode {
            Mode::Accurate => s.indirect_shadow_maps = self.indirect_shadow_maps,
            Mode::Integrated => s.steps = self.steps.unwrap_or(PLAN_STEPS),
            _ => {} // no indirect maps to choose
        }
        s
    }

    /// A short description: "accurate, 20 indirect maps, --sm-ratio 3 (21 maps of 3840x2160)".
    pub fn describe(&self) -> String {
        let maps = match self.mode {
            Mode::Accurate => format!("{} indirect maps", self.indirect_shadow_maps),
            Mode::Integrated => format!("5 indirect maps, {} steps", self.steps.unwrap_or(0)),
            _ => "no indirect maps".into(),
        };
        format!(
            "{}, {maps}, --sm-ratio {} ({} shadow maps of {}x{})",
            self.mode.as_str(),
            self.sm_ratio,
            self.shadow_maps,
            self.shadow_map_width,
            self.shadow_map_height
        )
    }

    /// Better first: more indirect shadows, then larger shadow maps, then less memory.
    fn rank(&self) -> (std::cmp::Reverse<u32>, std::cmp::Reverse<u64>, u64) {
        let pixels = self.shadow_map_width as u64 * self.shadow_map_height as u64;
        (std::cmp::Reverse(self.indirect_shadows), std::cmp::Reverse(pixels), self.bytes)
    }
}

fn flags(s: &RenderSettings) -> String {
    match s.mode {
        Mode::Accurate => {
            format!(
                "--mode accurate --indirect-shadow-maps {} --sm-ratio {}",
                s.indirect_shadow_maps, s.sm_ratio
            )
        }
        Mode::Integrated => format!("--mode integrated --steps {} --sm-ratio {}", s.steps, s.sm_ratio),
        m => format!("--mode {} --sm-ratio {}", m.as_str(), s.sm_ratio),
    }
}

/// Indirect map counts the planner tries for accurate.
pub const PLAN_MAP_COUNTS: [u32; 6] = [20, 15, 10, 5, 1, 0];
/// Integrated steps the planner uses: memory does not depend on S, only the gather time.
pub const PLAN_STEPS: u32 = 2;

/// Ratios from the largest down.
fn ratios_descending() -> Vec<f32> {
    let mut r = SM_RATIOS.to_vec();
    r.sort_by(|a, b| b.total_cmp(a));
    r
}

/// The best configurations that fit `available` bytes: for accurate with each N of
/// [`PLAN_MAP_COUNTS`] and for integrated (S = 2), the largest `--sm-ratio` that fits;
/// ordered by indirect shadows, then shadow-map resolution. Screen, wave and scene come
/// from `base`.
pub fn plan(est: &mut Estimator, base: &RenderSettings, available: u64) -> GpuResult<Vec<Candidate>> {
    let mut variants: Vec<RenderSettings> = PLAN_MAP_COUNTS
        .iter()
        .map(|&n| RenderSettings { mode: Mode::Accurate, indirect_shadow_maps: n, ..base.clone() })
        .collect();
    variants.push(RenderSettings { mode: Mode::Integrated, steps: PLAN_STEPS, ..base.clone() });
    let mut out = Vec::new();
    for variant in variants {
        if let Some(c) = largest_ratio_that_fits(est, &variant, f32::INFINITY, available)? {
            out.push(c);
        }
    }
    out.sort_by_key(Candidate::rank);
    Ok(out)
}

/// The largest ratio below `below` at which `s` fits.
fn largest_ratio_that_fits(
    est: &mut Estimator,
    s: &RenderSettings,
    below: f32,
    available: u64,
) -> GpuResult<Option<Candidate>> {
    for ratio in ratios_descending().into_iter().filter(|&r| r < below) {
        let trial = RenderSettings { sm_ratio: ratio, ..s.clone() };
        if let Some(c) = fitting(est, &trial, available)? {
            return Ok(Some(c));
        }
    }
    Ok(None)
}

/// `s` as a candidate, if the device can make its maps and its peak fits `available`.
fn fitting(est: &mut Estimator, s: &RenderSettings, available: u64) -> GpuResult<Option<Candidate>> {
    if s.check_device_limit(est.gpu.limits().max_image_dimension2_d).is_err() {
        return Ok(None);
    }
    let estimate = est.estimate(s)?;
    Ok((estimate.peak_bytes <= available).then(|| Candidate::new(s, &estimate)))
}

/// The most accurate maps, fewer than `below`, that fit at `s`'s ratio.
fn most_maps_that_fit(
    est: &mut Estimator,
    s: &RenderSettings,
    below: u32,
    available: u64,
) -> GpuResult<Option<Candidate>> {
    for n in (0..below).rev() {
        let trial = RenderSettings { mode: Mode::Accurate, indirect_shadow_maps: n, ..s.clone() };
        if let Some(c) = fitting(est, &trial, available)? {
            return Ok(Some(c));
        }
    }
    Ok(None)
}

/// A configuration that fits instead, and what was changed to get it.
#[derive(Clone, Debug, Serialize)]
pub struct Suggestion {
    pub change: String,
    #[serde(flatten)]
    pub candidate: Candidate,
}

/// A configuration that does not fit, with what does.
#[derive(Clone, Debug, Serialize)]
pub struct Refusal {
    pub asked: Candidate,
    pub budget_bytes: u64,
    /// Where the budget comes from: `--budget` or the device's own limit.
    pub budget: Budget,
    /// Already in the ledger when the configuration was checked.
    pub in_use_bytes: u64,
    pub over_bytes: u64,
    /// Best first; the first is "the closest configuration that fits".
    pub suggestions: Vec<Suggestion>,
}

/// Whether a configuration fits a budget.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "verdict", rename_all = "kebab-case")]
pub enum Assessment {
    Fits { need: Candidate, in_use_bytes: u64, budget_bytes: u64, budget: Budget },
    Refused(Refusal),
}

/// Checks `settings` against `budget`, counting what the ledger already holds; on
/// refusal, finds one-parameter changes that fit (lower ratio, fewer maps, the other
/// method), or else the best configuration of the plan.
pub fn assess(gpu: &Gpu, scene: &Scene, settings: &RenderSettings, limit: Budget) -> GpuResult<Assessment> {
    let budget = limit.bytes;
    let mut est = Estimator::new(gpu, scene);
    let in_use = gpu.ledger().total_bytes;
    let estimate = est.estimate(settings)?;
    let need = estimate.peak_bytes;
    let asked = Candidate::new(settings, &estimate);
    if in_use + need <= budget {
        return Ok(Assessment::Fits {
            need: asked,
            in_use_bytes: in_use,
            budget_bytes: budget,
            budget: limit,
        });
    }
    let available = budget.saturating_sub(in_use);
    let mut suggestions = one_change_suggestions(&mut est, settings, available)?;
    if suggestions.is_empty() {
        let best = plan(&mut est, settings, available)?.into_iter().next();
        suggestions
            .extend(best.map(|c| Suggestion { change: "a different configuration".into(), candidate: c }));
    }
    suggestions.sort_by_key(|s| s.candidate.rank());
    let over_bytes = in_use + need - budget;
    Ok(Assessment::Refused(Refusal {
        asked,
        budget_bytes: budget,
        budget: limit,
        in_use_bytes: in_use,
        over_bytes,
        suggestions,
    }))
}

fn one_change_suggestions(
    est: &mut Estimator,
    s: &RenderSettings,
    available: u64,
) -> GpuResult<Vec<Suggestion>> {
    let mut out = Vec::new();
    let mut push = |change: &str, c: Option<Candidate>| {
        out.extend(c.map(|candidate| Suggestion { change: change.into(), candidate }));
    };
    push("a lower --sm-ratio", largest_ratio_that_fits(est, s, s.sm_ratio, available)?);
    match s.mode {
        Mode::Accurate => {
            push("fewer indirect maps", most_maps_that_fit(est, s, s.indirect_shadow_maps, available)?);
            let integrated = RenderSettings { mode: Mode::Integrated, steps: PLAN_STEPS, ..s.clone() };
            push("integrated instead of accurate", fitting(est, &integrated, available)?);
        }
        Mode::Integrated => {
            let fewer = most_maps_that_fit(est, s, INTEGRATED_MAPS, available)?;
            push("accurate with fewer maps", fewer);
        }
        _ => {} // only the ratio changes the memory of the other modes
    }
    Ok(out)
}

impl Refusal {
    /// The one-line refusal: what was asked, what it needs, by how much it is over, and
    /// what fits instead (each with its memory and shadow count).
    pub fn message(&self) -> String {
        let held = match self.in_use_bytes {
            0 => String::new(),
            b => format!(" on top of {} ({} B) already allocated", mib(b), grouped(b)),
        };
        let mut line = format!(
            "{} needs {} ({} B){held}, over {} of {} ({} B) by {} ({} B)",
            self.asked.describe(),
            mib(self.asked.peak_bytes),
            grouped(self.asked.peak_bytes),
            self.budget.describe(),
            mib(self.budget_bytes),
            grouped(self.budget_bytes),
            mib(self.over_bytes),
            grouped(self.over_bytes),
        );
        let mut parts = self.suggestions.iter().map(|s| {
            let c = &s.candidate;
            format!(
                "`{}` ({}: {}, {} indirect shadows)",
                c.flags,
                s.change,
                mib(c.peak_bytes),
                c.indirect_shadows
            )
        });
        match parts.next() {
            Some(first) => {
                line += &format!("; closest that fits: {first}");
                for other in parts {
                    line += &format!("; or {other}");
                }
            }
            None => line += "; nothing fits this budget at this screen size: lower --width/--height",
        }
        line
    }
}

/// Refuses a configuration that does not fit `budget` (with the ledger's current use),
/// before anything large is allocated. The error is [`Refusal::message`].
pub fn check(gpu: &Gpu, scene: &Scene, settings: &RenderSettings, budget: Budget) -> Result<(), String> {
    match assess(gpu, scene, settings, budget) {
        Ok(Assessment::Fits { .. }) => Ok(()),
        Ok(Assessment::Refused(r)) => Err(r.message()),
        Err(e) => Err(format!("estimating the memory of {}: {e}", flags(settings))),
    }
}

/// [`check`] against the ledger's own budget: the device's limit, or `--budget` below it.
pub fn check_ledger(gpu: &Gpu, scene: &Scene, settings: &RenderSettings) -> Result<(), String> {
    match gpu.ledger().budget {
        Some(budget) => check(gpu, scene, settings, budget),
        None => Ok(()),
    }
}
