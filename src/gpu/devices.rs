//! Every Vulkan device the loader offers, described without opening any of them: an
//! instance, `vkEnumeratePhysicalDevices`, and per-device queries only. No logical device
//! is created, so listing works even where a device could not be opened, and costs
//! nothing on the devices themselves. `lightwave devices` formats what this returns.
use super::debug::ValidationCounts;
use super::instance::{GpuOptions, PartialInstance};
use super::GpuError;
use ash::vk;
use std::ffi::CStr;
use std::sync::Arc;

/// The device extensions lightwave enables where a device has them (`context.rs`'s
/// `device_extensions`), with what each is for.
pub const USED_EXTENSIONS: [(&CStr, &str); 2] = [
    (ash::ext::memory_budget::NAME, "the driver's budget and usage per heap"),
    (ash::khr::swapchain::NAME, "the viewer's window"),
];

/// One memory heap of the device.
#[derive(Clone, Debug, serde::Serialize)]
pub struct HeapInfo {
    pub index: u32,
    pub size: u64,
    pub device_local: bool,
    /// From `VK_EXT_memory_budget`, where the device has it.
    pub budget: Option<u64>,
    pub usage: Option<u64>,
}

/// What the loader and its devices said.
#[derive(Clone, Debug)]
pub struct DeviceSurvey {
    /// The loader's instance version, e.g. 1.3.239.
    pub instance_version: u32,
    /// In enumeration order: `index` is the position in `vkEnumeratePhysicalDevices`.
    pub devices: Vec<DeviceDescription>,
    /// Index into `devices` of the one `Gpu::new` opens without `--device`.
    pub default_device: Option<usize>,
    /// Whether the instance carried the validation layer.
    pub validated: bool,
    /// What the layer reported, read after the instance was destroyed (so messages from
    /// `vkDestroyInstance` count too).
    pub validation: Arc<ValidationCounts>,
}

/// One physical device.
#[derive(Clone, Debug)]
pub struct DeviceDescription {
    pub index: usize,
    pub name: String,
    pub device_type: vk::PhysicalDeviceType,
    pub vendor_id: u32,
    pub device_id: u32,
    /// `VkPhysicalDeviceProperties::apiVersion`.
    pub api_version: u32,
    /// `VkPhysicalDeviceDriverProperties` (core in 1.2); `None` on older devices
    /// without `VK_KHR_driver_properties`, where the struct may not be queried.
    pub driver: Option<DriverDescription>,
    pub heaps: Vec<HeapInfo>,
    /// Whether the device has `VK_EXT_memory_budget` (then `heaps` carry budget and usage).
    pub memory_budget: bool,
    pub max_image_dimension_2d: u32,
    pub timestamp_compute_and_graphics: bool,
    /// Nanoseconds per timestamp tick.
    pub timestamp_period: f32,
    /// The queue family `Gpu::new` would use (graphics + compute, one with timestamps
    /// first) and its `timestampValidBits`; `None` without such a family.
    pub queue_family: Option<u32>,
    pub timestamp_valid_bits: Option<u32>,
    /// `USED_EXTENSIONS`, in that order, with whether this device has each.
    pub extensions: Vec<(String, bool)>,
    /// Why `Gpu::new` would pass this device over; `None` when it can open it.
    pub unusable: Option<String>,
}

#[derive(Clone, Debug)]
pub struct DriverDescription {
    /// `VkDriverId`, e.g. `MESA_LLVMPIPE`.
    pub id: String,
    pub name: String,
    pub info: String,
}

/// Lists every device. With `validate`, the instance is made as `Gpu::new` makes it with
/// `validate: true`: the layer, synchronization validation, and the messenger both
/// chained into the create info and created after it.
pub fn survey(validate: bool) -> Result<DeviceSurvey, GpuError> {
    let validation = Arc::new(ValidationCounts::default());
    // SAFETY: loading the system's Vulkan loader; failure is reported, not assumed.
    let entry = unsafe { ash::Entry::load() }.map_err(|_| GpuError::NoLoader)?;
    // SAFETY: plain query; a 1.0 loader has no vkEnumerateInstanceVersion (then `None`).
    let instance_version =
        unsafe { entry.try_enumerate_instance_version() }.ok().flatten().unwrap_or(vk::API_VERSION_1_0);
    let options = GpuOptions { validate, ..Default::default() };
    let instance = PartialInstance::create(&entry, &options, &validation)?;
    let described = describe_all(&instance.instance);
    // Destroy before returning, whatever `described` is, so that what the layer says at
    // vkDestroyInstance is counted before anyone reads the counts.
    drop(instance);
    let devices = described?;
    if devices.is_empty() {
        return Err(GpuError::NoDevice(String::new()));
    }
    let default_device = default_choice(&devices);
    Ok(DeviceSurvey { instance_version, devices, default_device, validated: validate, validation })
}

fn describe_all(instance: &ash::Instance) -> Result<Vec<DeviceDescription>, GpuError> {
    // SAFETY: plain enumeration.
    let physicals = unsafe { instance.enumerate_physical_devices() }
        .map_err(|e| GpuError::vk("vkEnumeratePhysicalDevices", e))?;
    Ok(physicals.into_iter().enumerate().map(|(i, pd)| describe(instance, i, pd)).collect())
}

fn describe(instance: &ash::Instance, index: usize, pd: vk::PhysicalDevice) -> DeviceDescription {
    // SAFETY: plain queries on a physical device of this instance.
    let props = unsafe { instance.get_physical_device_properties(pd) };
    let available = unsafe { instance.enumerate_device_extension_properties(pd) }.unwrap_or_default();
    let has = |name: &CStr| available.iter().any(|e| e.extension_name_as_c_str() == Ok(name));
    let api = props.api_version;
    let at_least = |minor: u32| vk::api_version_major(api) > 1 || vk::api_version_minor(api) >= minor;
    // A struct of a newer core version or of an extension may only be chained when the
    // device has it (the layer reports anything else), hence the version checks.
    let driver = (at_least(2) || has(ash::khr::driver_properties::NAME)).then(|| driver_of(instance, pd));
    let memory_budget = has(ash::ext::memory_budget::NAME);
    let heaps = heaps_of(instance, pd, at_least(1), memory_budget);
    // SAFETY: plain query.
    let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    let queue_family = graphics_compute_family(&families);
    let timestamp_valid_bits = queue_family.map(|f| families[f as usize].timestamp_valid_bits);
    let name = props.device_name_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    // The same two tests as `pick_device` in context.rs, in the same order.
    let unusable = if vk::api_version_major(api) == 1 && vk::api_version_minor(api) < 3 {
        Some(format!("Vulkan {}.{} < 1.3", vk::api_version_major(api), vk::api_version_minor(api)))
    } else if queue_family.is_none() {
        Some("no graphics+compute queue".to_owned())
    } else {
        None
    };
    DeviceDescription {
        index,
        name,
        device_type: props.device_type,
        vendor_id: props.vendor_id,
        device_id: props.device_id,
        api_version: api,
        driver,
        heaps,
        memory_budget,
        max_image_dimension_2d: props.limits.max_image_dimension2_d,
        timestamp_compute_and_graphics: props.limits.timestamp_compute_and_graphics == vk::TRUE,
        timestamp_period: props.limits.timestamp_period,
        queue_family,
        timestamp_valid_bits,
        extensions: USED_EXTENSIONS.iter().map(|(n, _)| (n.to_string_lossy().into_owned(), has(n))).collect(),
        unusable,
    }
}

fn driver_of(instance: &ash::Instance, pd: vk::PhysicalDevice) -> DriverDescription {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut props = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
    // SAFETY: plain query; the caller checked the device knows the chained struct.
    unsafe { instance.get_physical_device_properties2(pd, &mut props) };
    let text = |s: Result<&CStr, _>| s.map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    DriverDescription {
        id: format!("{:?}", driver.driver_id),
        name: text(driver.driver_name_as_c_str()),
        info: text(driver.driver_info_as_c_str()),
    }
}

/// The heaps, with the driver's budget and usage only where the device has
/// `VK_EXT_memory_budget` (as `Gpu::memory_heaps`: no figure rather than a guess).
pub(super) fn heaps_of(
    instance: &ash::Instance,
    pd: vk::PhysicalDevice,
    v11: bool,
    budget_ext: bool,
) -> Vec<HeapInfo> {
    let mut budget = vk::PhysicalDeviceMemoryBudgetPropertiesEXT::default();
    let props = if v11 {
        let mut props2 = vk::PhysicalDeviceMemoryProperties2::default();
        if budget_ext {
            props2 = props2.push_next(&mut budget);
        }
        // SAFETY: plain query (core 1.1); the budget struct is chained only with the
        // extension, which a physical-device query may use without a logical device.
        unsafe { instance.get_physical_device_memory_properties2(pd, &mut props2) };
        props2.memory_properties
    } else {
        // SAFETY: plain query (1.0), for devices the 1.1 query does not cover.
        unsafe { instance.get_physical_device_memory_properties(pd) }
    };
    let with_budget = v11 && budget_ext;
    (0..props.memory_heap_count as usize)
        .map(|i| HeapInfo {
            index: i as u32,
            size: props.memory_heaps[i].size,
            device_local: props.memory_heaps[i].flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL),
            budget: with_budget.then(|| budget.heap_budget[i]),
            usage: with_budget.then(|| budget.heap_usage[i]),
        })
        .collect()
}

/// The queue family `Gpu::new` uses: a graphics+compute family with timestamps, else
/// any graphics+compute family.
pub(super) fn graphics_compute_family(families: &[vk::QueueFamilyProperties]) -> Option<u32> {
    let needed = vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE;
    families
        .iter()
        .position(|f| f.queue_flags.contains(needed) && f.timestamp_valid_bits > 0)
        .or_else(|| families.iter().position(|f| f.queue_flags.contains(needed)))
        .map(|i| i as u32)
}

/// The device `Gpu::new` opens without `--device`: among usable ones, discrete before
/// integrated before virtual before CPU, ties in enumeration order (a stable sort there).
fn default_choice(devices: &[DeviceDescription]) -> Option<usize> {
    let rank = |t: vk::PhysicalDeviceType| match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => 0,
        vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
        vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
        vk::PhysicalDeviceType::CPU => 3,
        _ => 4,
    };
    devices
        .iter()
        .filter(|d| d.unusable.is_none())
        .min_by_key(|d| (rank(d.device_type), d.index))
        .map(|d| d.index)
}

/// "discrete", "integrated", "virtual", "CPU" or "other", as people call them.
pub fn type_name(t: vk::PhysicalDeviceType) -> &'static str {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => "discrete",
        vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated",
        vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual",
        vk::PhysicalDeviceType::CPU => "CPU",
        _ => "other",
    }
}

/// "major.minor.patch" of a Vulkan version number.
pub fn version_string(v: u32) -> String {
    format!("{}.{}.{}", vk::api_version_major(v), vk::api_version_minor(v), vk::api_version_patch(v))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn device(index: usize, t: vk::PhysicalDeviceType, unusable: bool) -> DeviceDescription {
        DeviceDescription {
            index,
            name: format!("d{index}"),
            device_type: t,
            vendor_id: 0,
            device_id: 0,
            api_version: vk::API_VERSION_1_3,
            driver: None,
            heaps: Vec::new(),
            memory_budget: false,
            max_image_dimension_2d: 0,
            timestamp_compute_and_graphics: false,
            timestamp_period: 1.0,
            queue_family: Some(0),
            timestamp_valid_bits: Some(64),
            extensions: Vec::new(),
            unusable: unusable.then(|| "old".to_owned()),
        }
    }

    #[test]
    fn the_default_is_the_best_ranked_usable_device_first_enumerated() {
        use vk::PhysicalDeviceType as T;
        let d = [
            device(0, T::CPU, false),
            device(1, T::INTEGRATED_GPU, false),
            device(2, T::INTEGRATED_GPU, false),
        ];
        assert_eq!(default_choice(&d), Some(1));
        let d = [device(0, T::CPU, false), device(1, T::DISCRETE_GPU, true)];
        assert_eq!(default_choice(&d), Some(0), "an unusable discrete GPU is passed over");
        assert_eq!(default_choice(&[device(0, T::CPU, true)]), None);
    }
}
