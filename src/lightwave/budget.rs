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
//!
//! It reads in five parts, four of them submodules:
//!
//! * `steps`: what `Renderer::new` allocates, in order, as a list of steps mirrored
//!   from the renderer (the part to update when the renderer gains an allocation);
//! * `replay`: the ledger's placement rules without the driver, to replay those steps;
//! * here: the [`Estimator`], which runs the replay with the driver's image requirements;
//! * `plan`: configurations as [`Candidate`]s, and the search for those that fit;
//! * `assess`: one configuration against a budget, and the refusal message that says
//!   what fits instead.
mod assess;
mod plan;
mod replay;
mod steps;

pub use assess::{assess, check, check_ledger, Assessment, Refusal, Suggestion};
pub use plan::{plan, Candidate, PLAN_MAP_COUNTS, PLAN_STEPS};

use crate::gpu::{vk, Gpu, GpuResult, Image, ImageDesc, MemoryKind, MemoryLocation};
use crate::lightwave::settings::RenderSettings;
use crate::scene::Scene;
use replay::{buffer_memory_type, Replay};
use serde::Serialize;
use std::collections::HashMap;
use steps::{renderer_steps, Step};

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
