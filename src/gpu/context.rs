//! Physical-device choice, logical device and queue, on the instance of [`super::instance`].
//!
//! [`Gpu`] is a cheap handle (`Rc`) to the device. Every resource keeps a clone, so the
//! device outlives everything made from it, and Rust's drop order destroys resources
//! before the device: teardown is reverse creation order by construction, on success
//! and on every error path alike.
use super::debug::ValidationCounts;
use super::devices::HeapInfo;
use super::inlining::Settle;
use super::instance::{GpuOptions, PartialInstance};
use super::memory::{AllocationLimits, Budget, BudgetOrigin, MemoryManager};
use super::pipeline_cache::{CacheOrigin, PipelineCache};
use super::GpuError;
use ash::vk;
use std::cell::RefCell;
use std::ffi::{c_char, CStr};
use std::rc::Rc;
use std::sync::Arc;

/// A handle to the device; clone it freely.
#[derive(Clone)]
pub struct Gpu(pub(crate) Rc<GpuInner>);

pub(crate) struct GpuInner {
    /// The loader's entry points (also what keeps the library loaded).
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    pub physical: vk::PhysicalDevice,
    pub device: ash::Device,
    pub queue: vk::Queue,
    pub queue_family: u32,
    pub properties: vk::PhysicalDeviceProperties,
    pub memory: RefCell<MemoryManager>,
    pub validation: Arc<ValidationCounts>,
    pub upload_pool: vk::CommandPool,
    /// `VK_EXT_memory_budget` was enabled.
    pub memory_budget: bool,
    /// lavapipe's per-bind shader recompiles, settled once per pipeline (see `inlining`).
    pub settle: Settle,
    /// Every pipeline is created through it; saved to disk at teardown.
    pub pipeline_cache: RefCell<PipelineCache>,
}

impl Gpu {
    /// Opens the best device: discrete, then integrated, then virtual, then CPU (lavapipe).
    pub fn new(options: &GpuOptions) -> Result<Gpu, GpuError> {
        let validation = Arc::new(ValidationCounts::default());
        // SAFETY: loading the system's Vulkan loader; failure is reported, not assumed.
        let entry = unsafe { ash::Entry::load() }.map_err(|_| GpuError::NoLoader)?;
        // From here on, a failure must destroy what exists: `PartialInstance` does it.
        let partial = PartialInstance::create(&entry, options, &validation)?;
        let (physical, queue_family) = pick_device(&partial.instance, options.device_name.as_deref())?;
        let surface = !options.extra_instance_extensions.is_empty();
        let (device, memory_budget) = create_device(&partial.instance, physical, queue_family, surface)?;
        // SAFETY: the device was created with one queue in `queue_family`.
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        // One-shot buffers are freed, never reset one by one, so the pool does not ask for
        // RESET_COMMAND_BUFFER (best practices: vkCreateCommandPool-command-buffer-reset).
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(queue_family)
            .flags(vk::CommandPoolCreateFlags::TRANSIENT);
        // SAFETY: valid device and create info.
        let upload_pool = match unsafe { device.create_command_pool(&pool_info, None) } {
            Ok(pool) => pool,
            Err(e) => {
                unsafe { device.destroy_device(None) };
                return Err(GpuError::vk("vkCreateCommandPool", e));
            }
        };
        let (instance, debug) = partial.release();
        // SAFETY: plain queries on a valid physical device.
        let properties = unsafe { instance.get_physical_device_properties(physical) };
        let memory_properties = unsafe { instance.get_physical_device_memory_properties(physical) };
        let heaps = super::devices::heaps_of(&instance, physical, true, memory_budget);
        let mut ledger = MemoryManager::new(memory_properties, Some(ledger_budget(&heaps, options.budget)));
        ledger.fail_allocation(crate::fault::failing_allocation());
        ledger.limit_allocations(allocation_limits(&instance, physical, &properties));
        let memory = RefCell::new(ledger);
        let pipeline_cache = RefCell::new(PipelineCache::open(&device, &properties));
        let settle = Settle::new(driver_properties(&instance, physical).0 == vk::DriverId::MESA_LLVMPIPE);
        log::info!("device: {}", device_name(&properties));
        Ok(Gpu(Rc::new(GpuInner {
            entry,
            instance,
            debug,
            physical,
            device,
            queue,
            queue_family,
            properties,
            memory,
            validation,
            upload_pool,
            memory_budget,
            settle,
            pipeline_cache,
        })))
    }

    pub fn device(&self) -> &ash::Device {
        &self.0.device
    }
    pub fn name(&self) -> String {
        device_name(&self.0.properties)
    }
    pub fn device_type(&self) -> String {
        format!("{:?}", self.0.properties.device_type)
    }
    /// A CPU implementation (lavapipe, SwiftShader): work is scheduled differently there.
    pub fn is_cpu(&self) -> bool {
        self.0.properties.device_type == vk::PhysicalDeviceType::CPU
    }
    pub fn limits(&self) -> &vk::PhysicalDeviceLimits {
        &self.0.properties.limits
    }
    /// The validation counters; keep the `Arc` to read them after the device is gone.
    pub fn validation(&self) -> Arc<ValidationCounts> {
        self.0.validation.clone()
    }
    pub fn validation_enabled(&self) -> bool {
        self.0.debug.is_some()
    }
    /// A snapshot of the memory ledger.
    pub fn ledger(&self) -> super::memory::LedgerReport {
        self.0.memory.borrow().report()
    }
    /// Waits until the queue is idle (used at teardown and by one-shot work).
    pub fn wait_idle(&self) -> Result<(), GpuError> {
        // SAFETY: valid device.
        unsafe { self.0.device.device_wait_idle() }.map_err(|e| GpuError::vk("vkDeviceWaitIdle", e))
    }
    /// The memory type the ledger would pick for `type_bits` at `location`.
    pub fn memory_type_for(&self, type_bits: u32, location: super::MemoryLocation) -> Option<u32> {
        self.0.memory.borrow().memory_type(type_bits, location)
    }
    /// Whether the ledger maps memory of this type (host-visible and coherent), so
    /// buffers in it are written directly rather than through a staging copy.
    pub fn is_host_visible(&self, memory_type: u32) -> bool {
        self.0.memory.borrow().is_host_visible(memory_type)
    }

    /// Whether the device is lavapipe, where pipelines are settled after their first draw
    /// so the driver stops recompiling their shaders at every bind (see `gpu::inlining`).
    pub fn inlining_settle(&self) -> bool {
        self.0.settle.enabled()
    }

    /// The driver's own description of its version (`VkPhysicalDeviceDriverProperties::
    /// driverInfo`), e.g. "Mesa 22.3.6" for lavapipe, whose `driverVersion` is just 1.
    pub fn driver_info(&self) -> String {
        driver_properties(&self.0.instance, self.0.physical).1
    }

    /// Turns the settle off (or back on) for pipelines not yet settled. Only for the
    /// reproducer in tests/soak.rs, which shows the memory lavapipe holds without it.
    #[doc(hidden)]
    pub fn set_inlining_settle(&self, on: bool) {
        self.0.settle.set_enabled(on);
    }

    /// Whether `VK_EXT_memory_budget` is enabled (lavapipe does not have it).
    pub fn memory_budget_supported(&self) -> bool {
        self.0.memory_budget
    }

    /// The device's memory heaps, with the driver's budget and usage where
    /// `VK_EXT_memory_budget` exists (else `None`: no figure is better than a guess).
    pub fn memory_heaps(&self) -> Vec<HeapInfo> {
        super::devices::heaps_of(&self.0.instance, self.0.physical, true, self.0.memory_budget)
    }

    /// Test hook: the `k`-th `vkAllocateMemory` from now fails as on a full device
    /// (`None` disarms it). Returns the calls made so far.
    #[doc(hidden)]
    pub fn fail_allocation(&self, k: Option<u64>) -> u64 {
        self.0.memory.borrow_mut().fail_allocation(k)
    }

    /// Where the pipeline cache's data came from (loaded, empty, ignored or off).
    pub fn pipeline_cache_origin(&self) -> CacheOrigin {
        self.0.pipeline_cache.borrow().origin.clone()
    }

    pub(crate) fn pipeline_cache(&self) -> vk::PipelineCache {
        self.0.pipeline_cache.borrow().handle
    }

    /// `vkAllocateMemory` calls made so far, failed ones included.
    pub fn allocation_attempts(&self) -> u64 {
        self.0.memory.borrow().allocation_attempts()
    }

    /// The device's `maxMemoryAllocationSize` and `maxMemoryAllocationCount`, as the
    /// ledger enforces them.
    pub fn allocation_limits(&self) -> Option<AllocationLimits> {
        self.0.memory.borrow().allocation_limits()
    }

    /// Lowers the limits the ledger (and the estimate, which reads them here) enforces:
    /// for tests, and to see what a device with smaller limits would refuse.
    pub fn limit_allocations(&self, limits: AllocationLimits) {
        self.0.memory.borrow_mut().limit_allocations(limits);
    }

    /// Whether a depth format can be sampled with linear filtering (for hardware PCF).
    pub fn supports_linear_depth_filter(&self, format: vk::Format) -> bool {
        // SAFETY: plain query.
        let props = unsafe { self.0.instance.get_physical_device_format_properties(self.0.physical, format) };
        props.optimal_tiling_features.contains(vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR)
    }
}

impl Drop for GpuInner {
    fn drop(&mut self) {
        // SAFETY: every resource holds an `Rc<GpuInner>`, so when this runs nothing made
        // from the device is alive except the memory blocks the manager itself owns.
        unsafe {
            let _ = self.device.device_wait_idle();
            self.pipeline_cache.get_mut().save_and_destroy(&self.device);
            self.device.destroy_command_pool(self.upload_pool, None);
            self.memory.get_mut().free_all(&self.device);
            self.device.destroy_device(None);
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

/// The driver's `VkDriverId` and `driverInfo` (core in Vulkan 1.2).
fn driver_properties(instance: &ash::Instance, physical: vk::PhysicalDevice) -> (vk::DriverId, String) {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut props = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
    // SAFETY: plain query with a chained struct the 1.3 device knows.
    unsafe { instance.get_physical_device_properties2(physical, &mut props) };
    let info = driver.driver_info_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    (driver.driver_id, info)
}

fn device_name(props: &vk::PhysicalDeviceProperties) -> String {
    props.device_name_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
}

/// Ranks devices (discrete > integrated > virtual > CPU) among those with Vulkan 1.3 and a
/// graphics+compute queue; `wanted` narrows the choice to names containing it.
fn pick_device(
    instance: &ash::Instance,
    wanted: Option<&str>,
) -> Result<(vk::PhysicalDevice, u32), GpuError> {
    // SAFETY: plain enumeration.
    let devices = unsafe { instance.enumerate_physical_devices() }
        .map_err(|e| GpuError::vk("vkEnumeratePhysicalDevices", e))?;
    let mut candidates = Vec::new();
    for pd in devices {
        // SAFETY: plain query.
        let props = unsafe { instance.get_physical_device_properties(pd) };
        let name = device_name(&props);
        if vk::api_version_minor(props.api_version) < 3 && vk::api_version_major(props.api_version) == 1 {
            log::warn!(
                "skipping {name}: Vulkan {}.{} < 1.3",
                vk::api_version_major(props.api_version),
                vk::api_version_minor(props.api_version)
            );
            continue;
        }
        let Some(family) = graphics_compute_family(instance, pd) else { continue };
        let rank = match props.device_type {
            vk::PhysicalDeviceType::DISCRETE_GPU => 0,
            vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
            vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
            vk::PhysicalDeviceType::CPU => 3,
            _ => 4,
        };
        candidates.push((rank, name, pd, family));
    }
    if candidates.is_empty() {
        return Err(GpuError::NoDevice(String::new()));
    }
    candidates.sort_by_key(|c| c.0);
    let names: Vec<String> = candidates.iter().map(|c| c.1.clone()).collect();
    let chosen = match wanted {
        None => candidates.first(),
        Some(w) => candidates.iter().find(|c| c.1.to_lowercase().contains(&w.to_lowercase())),
    };
    match chosen {
        Some(c) => Ok((c.2, c.3)),
        None => Err(GpuError::DeviceNotFound {
            wanted: wanted.unwrap_or_default().into(),
            available: names.join(", "),
        }),
    }
}

fn graphics_compute_family(instance: &ash::Instance, pd: vk::PhysicalDevice) -> Option<u32> {
    // SAFETY: plain query.
    let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    super::devices::graphics_compute_family(&families)
}

fn create_device(
    instance: &ash::Instance,
    pd: vk::PhysicalDevice,
    family: u32,
    surface: bool,
) -> Result<(ash::Device, bool), GpuError> {
    let priorities = [1.0f32];
    let queues =
        [vk::DeviceQueueCreateInfo::default().queue_family_index(family).queue_priorities(&priorities)];
    // Dynamic rendering (no render-pass objects) and synchronization2 (explicit stage and
    // access masks per barrier) are the two 1.3 features the passes are written against.
    let mut v13 =
        vk::PhysicalDeviceVulkan13Features::default().dynamic_rendering(true).synchronization2(true);
    let names = device_extensions(instance, pd, surface);
    let memory_budget = names.contains(&ash::ext::memory_budget::NAME);
    let extensions: Vec<*const c_char> = names.iter().map(|n| n.as_ptr()).collect();
    let info = vk::DeviceCreateInfo::default()
        .queue_create_infos(&queues)
        .enabled_extension_names(&extensions)
        .push_next(&mut v13);
    // SAFETY: every pointer in `info` outlives this call.
    let device =
        unsafe { instance.create_device(pd, &info, None) }.map_err(|e| GpuError::vk("vkCreateDevice", e))?;
    Ok((device, memory_budget))
}

/// Optional device extensions that are enabled where present; the swapchain only for a
/// window (it needs the instance's surface extensions).
fn device_extensions(instance: &ash::Instance, pd: vk::PhysicalDevice, surface: bool) -> Vec<&'static CStr> {
    // SAFETY: plain enumeration.
    let available = unsafe { instance.enumerate_device_extension_properties(pd) }.unwrap_or_default();
    let has = |name: &CStr| available.iter().any(|e| e.extension_name_as_c_str() == Ok(name));
    let wanted = [(ash::ext::memory_budget::NAME, true), (ash::khr::swapchain::NAME, surface)];
    wanted.into_iter().filter(|(n, want)| *want && has(n)).map(|(n, _)| n).collect()
}

/// The ledger's budget: the largest device-local heap (its driver budget where known,
/// else its size), lowered by `--budget`. The whole configuration is counted against that
/// one heap, host-visible buffers included: conservative on a discrete card, where those
/// few MiB live in system memory, and exact on lavapipe and integrated GPUs, which have
/// one heap. A `--budget` above the device's limit cannot raise it, and is said so.
fn ledger_budget(heaps: &[HeapInfo], flag: Option<u64>) -> Budget {
    let local = heaps.iter().filter(|h| h.device_local).max_by_key(|h| h.size);
    let device = local.or(heaps.iter().max_by_key(|h| h.size)).map(|h| Budget {
        bytes: h.budget.unwrap_or(h.size),
        origin: BudgetOrigin::Device { heap: h.index, driver_budget: h.budget.is_some() },
    });
    match (device, flag) {
        (Some(d), Some(f)) if f > d.bytes => {
            log::warn!(
                "--budget {f} B is over {} of {} B, which applies instead: --budget can only lower it",
                d.describe(),
                d.bytes
            );
            d
        }
        (_, Some(f)) => Budget::flag(f),
        (Some(d), None) => d,
        (None, None) => Budget::flag(u64::MAX),
    }
}

/// The device's `maxMemoryAllocationSize` (core since Vulkan 1.1, in the maintenance-3
/// properties) and `maxMemoryAllocationCount`.
fn allocation_limits(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    properties: &vk::PhysicalDeviceProperties,
) -> AllocationLimits {
    let mut largest = vk::PhysicalDeviceMaintenance3Properties::default();
    let mut query = vk::PhysicalDeviceProperties2::default().push_next(&mut largest);
    // SAFETY: a plain query on a valid physical device of a Vulkan 1.3 instance.
    unsafe { instance.get_physical_device_properties2(physical, &mut query) };
    super::memory::AllocationLimits {
        max_size: largest.max_memory_allocation_size,
        max_count: properties.limits.max_memory_allocation_count,
    }
}
