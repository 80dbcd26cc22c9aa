//! Memory budgets: what a configuration needs on the device, known *before* anything
//! large is allocated, and which configurations fit a budget.
//!
//! The estimate asks the driver for every image's and buffer's `VkMemoryRequirements`
//! ([`Image::query_requirements`], [`Buffer::query_requirements`]: an unbound resource,
//! no memory) and replays the ledger's placement, so it names every allocation
//! `Renderer::new` makes for the same configuration and every buffer's place in the arena
//! blocks, exactly ([`Estimate::differences`]; the `memory` tests check it). It starts
//! from what the ledger already holds.
//!
//! Sizes are printed by [`crate::gpu::bytes`] (MiB = 1024², as the thesis's "MB" is);
//! `--budget` is parsed by the command line (`app::sizes`), not here.
//!
//! It reads in five parts, four of them submodules:
//!
//! * `steps`: what `Renderer::new` allocates, in order, from the same descriptions the
//!   renderer creates its resources from;
//! * `replay`: the ledger's placement rules without the driver, to replay those steps;
//! * here: the [`Estimator`], which runs the replay with the driver's image requirements;
//! * `plan`: configurations as [`Candidate`]s, and the search for those that fit;
//! * `assess`: one configuration against a budget, and the refusal message that says
//!   what fits instead.
mod assess;
mod plan;
mod replay;
mod steps;

pub use assess::{assess, check, check_ledger, Assessment, BudgetError, Refusal, Suggestion};
pub use plan::{plan, Candidate, PLAN_MAP_COUNTS, PLAN_STEPS};

use crate::gpu::buffer::STAGING_UPLOAD;
use crate::gpu::{vk, Buffer, BufferDesc, Gpu, GpuResult, Image, ImageDesc, LedgerReport, MemoryKind};
use crate::lightwave::settings::RenderSettings;
use crate::scene::Scene;
use replay::{buffer_memory_type, Replay};
use serde::Serialize;
use std::collections::HashMap;
use steps::{renderer_steps, Step};

/// One `vkAllocateMemory` the renderer will make, as the ledger will record it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlannedAllocation {
    pub name: String,
    pub kind: MemoryKind,
    pub detail: String,
    pub bytes: u64,
    pub alignment: u64,
}

/// One buffer placed in an arena block, as the ledger will record it: the block by its
/// ledger name, the offset and size the driver's requirements give.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub struct PlannedSub {
    pub name: String,
    pub kind: MemoryKind,
    pub block: String,
    pub offset: u64,
    pub bytes: u64,
}

/// What a configuration needs.
#[derive(Clone, Debug, Serialize)]
pub struct Estimate {
    /// What `Renderer::new` adds to the ledger and leaves there.
    pub allocations: Vec<PlannedAllocation>,
    /// The buffers it places in arena blocks, new or already there.
    pub sub_allocations: Vec<PlannedSub>,
    /// 16 MiB arena blocks among `allocations`.
    pub arena_blocks: u32,
    /// The sum of `allocations`: what the ledger's total grows by.
    pub bytes: u64,
    /// The most the ledger's total rises above where it started while `Renderer::new`
    /// runs (transient staging buffers included); this, beside what the ledger already
    /// holds, is what must fit the budget.
    pub peak_bytes: u64,
}

impl Estimate {
    /// Where the ledger, from `before` to `after` a renderer was built, differs from this
    /// estimate of it: each allocation added (in order, with its name, kind, detail,
    /// size and alignment) and each buffer placed in an arena block (its block, offset
    /// and size). Empty when the estimate is exact.
    pub fn differences(&self, before: &LedgerReport, after: &LedgerReport) -> Vec<String> {
        let existed = |id: u64| before.allocations.iter().any(|a| a.id == id);
        let added: Vec<PlannedAllocation> = after
            .allocations
            .iter()
            .filter(|a| !existed(a.id))
            .map(|a| PlannedAllocation {
                name: a.name.clone(),
                kind: a.kind,
                detail: a.detail.clone(),
                bytes: a.bytes,
                alignment: a.alignment,
            })
            .collect();
        let block_name = |id: u64| after.allocations.iter().find(|a| a.id == id).map(|a| a.name.clone());
        let was_there = |s: &crate::gpu::memory::SubAllocation| {
            before
                .sub_allocations
                .iter()
                .any(|b| (b.block_id, b.offset, &b.name) == (s.block_id, s.offset, &s.name))
        };
        let mut placed: Vec<PlannedSub> = after
            .sub_allocations
            .iter()
            .filter(|s| !was_there(s))
            .map(|s| PlannedSub {
                name: s.name.clone(),
                kind: s.kind,
                block: block_name(s.block_id).unwrap_or_default(),
                offset: s.offset,
                bytes: s.bytes,
            })
            .collect();
        let mut planned = self.sub_allocations.clone();
        placed.sort();
        planned.sort();
        let mut out = Vec::new();
        if added != self.allocations {
            out.push(format!("allocations: estimated {:?}, allocated {:?}", self.allocations, added));
        }
        if placed != planned {
            let only = |a: &[PlannedSub], b: &[PlannedSub]| {
                a.iter().filter(|x| !b.contains(x)).cloned().collect::<Vec<_>>()
            };
            out.push(format!(
                "sub-allocations: only estimated {:?}, only allocated {:?}",
                only(&planned, &placed),
                only(&placed, &planned)
            ));
        }
        out
    }
}

/// Estimates configurations, asking the driver once per distinct image or buffer.
pub struct Estimator<'a> {
    gpu: &'a Gpu,
    scene: &'a Scene,
    /// What the ledger holds beside the renderer to come.
    ledger: LedgerReport,
    images: HashMap<(u32, u32, i32, u32), vk::MemoryRequirements>,
    buffers: HashMap<(u64, u32), vk::MemoryRequirements>,
}

impl<'a> Estimator<'a> {
    /// Estimates for an empty ledger.
    pub fn new(gpu: &'a Gpu, scene: &'a Scene) -> Self {
        Self::beside(gpu, scene, LedgerReport::default())
    }

    /// Estimates of what a renderer adds to a ledger that holds what `ledger` reports
    /// (`gpu.ledger()`: what is alive now, such as the viewer's overlay).
    pub fn beside(gpu: &'a Gpu, scene: &'a Scene, ledger: LedgerReport) -> Self {
        Estimator { gpu, scene, ledger, images: HashMap::new(), buffers: HashMap::new() }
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

    /// The driver's requirements for a buffer, without allocating it.
    fn buffer_requirements(&mut self, desc: &BufferDesc) -> GpuResult<vk::MemoryRequirements> {
        let key = (desc.size, desc.usage.as_raw());
        if let Some(r) = self.buffers.get(&key) {
            return Ok(*r);
        }
        let r = Buffer::query_requirements(self.gpu, desc)?;
        self.buffers.insert(key, r);
        Ok(r)
    }

    /// Everything `Renderer::new` would add for `settings` to the ledger, replayed
    /// through the ledger's rules with the driver's requirements: small buffers go
    /// where they will, into the blocks already there.
    pub fn estimate(&mut self, settings: &RenderSettings) -> GpuResult<Estimate> {
        let mut replay = Replay::beside(&self.ledger);
        for step in renderer_steps(self.gpu, self.scene, settings) {
            match step {
                Step::Buffer(desc) => {
                    self.place_buffer(&mut replay, &desc)?;
                }
                Step::Uploaded(desc) => {
                    let (_, memory_type) = self.place_buffer(&mut replay, &desc)?;
                    if !self.gpu.is_host_visible(memory_type) {
                        // `Buffer::with_data` copies through a staging buffer, freed after.
                        let staging = BufferDesc::upload_staging(STAGING_UPLOAD, desc.size);
                        let (staging, _) = self.place_buffer(&mut replay, &staging)?;
                        replay.free(staging);
                    }
                }
                Step::Staging(desc) => {
                    let (staging, _) = self.place_buffer(&mut replay, &desc)?;
                    replay.free(staging);
                }
                Step::Image { name, desc } => {
                    let r = self.image_requirements(&desc)?;
                    replay.dedicated(PlannedAllocation {
                        name,
                        kind: desc.kind,
                        detail: desc.detail(),
                        bytes: r.size,
                        alignment: r.alignment,
                    });
                }
            }
        }
        let added = replay.added();
        self.check_allocation_limits(&added.allocations)?;
        let arena_blocks = added.allocations.iter().filter(|a| a.kind == MemoryKind::Arena).count() as u32;
        let bytes = added.allocations.iter().map(|a| a.bytes).sum();
        Ok(Estimate {
            allocations: added.allocations,
            sub_allocations: added.sub_allocations,
            arena_blocks,
            bytes,
            peak_bytes: added.peak_above_start,
        })
    }

    /// Refuses what the ledger would refuse by the device's limits on allocations: each
    /// planned allocation's size, and their count beside what is alive already.
    fn check_allocation_limits(&self, planned: &[PlannedAllocation]) -> GpuResult<()> {
        let Some(limits) = self.gpu.allocation_limits() else { return Ok(()) };
        let alive = self.ledger.allocations.len();
        planned.iter().enumerate().try_for_each(|(i, a)| limits.check(&a.name, a.bytes, alive + i))
    }

    /// Places `desc` as the ledger will; also returns the memory type it gets, whose
    /// host visibility decides whether an upload into it is staged.
    fn place_buffer(&mut self, replay: &mut Replay, desc: &BufferDesc) -> GpuResult<(replay::Placed, u32)> {
        let r = self.buffer_requirements(desc)?;
        let memory_type = buffer_memory_type(self.gpu, r.memory_type_bits, desc.location);
        Ok((replay.buffer((desc.name, desc.kind, desc.detail()), r, memory_type), memory_type))
    }
}
