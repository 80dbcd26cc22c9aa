//! The GPU layer: the only module with `unsafe` Vulkan calls.
//!
//! - [`context`]: instance (validation + messenger at creation), device choice, queue;
//! - [`memory`]: the ledger every `vkAllocateMemory` goes through;
//! - [`buffer`], [`image`]: resources that free themselves (RAII, device outlives them);
//! - [`commands`]: command buffers, one-shot submits, barriers, readback;
//! - [`pipeline`]: shader modules, descriptor sets, graphics and compute pipelines;
//! - [`timestamps`]: GPU timestamp queries per pass;
//! - [`inlining`]: why long runs on lavapipe held memory, and the settle that stops it;
//! - [`readback`]: one-shot readbacks and uploads outside the frame loop;
//! - [`swapchain`]: the viewer's surface, swapchain and composition onto its images.
pub mod buffer;
pub mod bytes;
pub mod commands;
pub mod context;
pub mod debug;
pub mod devices;
pub mod image;
pub mod inlining;
pub mod instance;
pub mod memory;
pub mod pipeline;
pub mod pipeline_cache;
pub mod placement;
pub mod readback;
pub mod shaders;
pub mod swapchain;
pub mod timestamps;

pub use ash::vk;
pub use buffer::{Buffer, BufferDesc};
pub use commands::{Frame, ImageBarrier};
pub use context::Gpu;
pub use debug::ValidationCounts;
pub use devices::HeapInfo;
pub use image::{Image, ImageDesc};
pub use instance::GpuOptions;
pub use memory::{
    AllocationLimits, Budget, BudgetOrigin, LedgerEntry, LedgerReport, MemoryKind, MemoryLocation,
};
pub use pipeline::{ComputePipeline, DescriptorSet, GraphicsPipeline, GraphicsPipelineDesc, SetLayout};
pub use timestamps::{PassTiming, Timestamps};

/// Everything that can go wrong below the technique.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no Vulkan loader (libvulkan.so.1) found: install it with `apt-get install libvulkan1 mesa-vulkan-drivers` (lavapipe gives a CPU device)")]
    NoLoader,
    #[error("no Vulkan 1.3 device with a graphics+compute queue{0}: install a driver, e.g. `apt-get install mesa-vulkan-drivers` for lavapipe")]
    NoDevice(String),
    #[error("no device name contains '{wanted}'; available: {available} (fix --device)")]
    DeviceNotFound { wanted: String, available: String },
    #[error("--validate needs VK_LAYER_KHRONOS_validation: install it with `apt-get install vulkan-validationlayers`")]
    NoValidationLayer,
    #[error("{0} failed: {1}")]
    Vk(&'static str, vk::Result),
    #[error("no memory type suits '{0}'")]
    NoMemoryType(String),
    #[error(
        "the device is out of memory allocating {bytes} bytes, with {held} already held: lower --sm-ratio or the number of shadow maps"
    )]
    OutOfMemory { bytes: u64, held: String },
    #[error("allocating '{name}' ({bytes} B) would use {} B, over {origin} of {budget} B by {} B", in_use + bytes, in_use + bytes - budget)]
    OverBudget { name: String, bytes: u64, in_use: u64, budget: u64, origin: String },
    #[error("{0}")]
    Unsupported(String),
    #[error("device lost or hung: {0} did not finish within {FENCE_TIMEOUT_S} s")]
    Hung(&'static str),
    /// The caller's input (a scene, settings) cannot be rendered; the message says why.
    #[error("{0}")]
    Input(String),
}

/// How long any wait for the GPU may take before the device counts as hung: far longer
/// than any frame here, and short enough that a lost device ends the program instead of
/// blocking it forever. What sets it is lavapipe's cold start: it compiles shader variants
/// when a pipeline is first used, inside the queue, so on an empty Mesa shader cache the
/// first frame measured 15 s on an idle 2-core machine and 49 s on a busy one (the gather
/// shader is large); a warm frame takes under a second. Three minutes covers that.
pub const FENCE_TIMEOUT_S: u64 = 180;

impl GpuError {
    pub(crate) fn vk(call: &'static str, result: vk::Result) -> Self {
        GpuError::Vk(call, result)
    }
}

/// Shorthand for results of this layer.
pub type GpuResult<T> = Result<T, GpuError>;
