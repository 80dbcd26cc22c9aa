//! The Vulkan instance: the validation layer with synchronization validation and the
//! messenger that counts what it reports, and how to open the device ([`GpuOptions`]).
//! Both `Gpu::new` and the device survey start here.
use super::debug::{messenger_info, ValidationCounts};
use super::GpuError;
use ash::vk;
use std::ffi::{c_char, CStr};
use std::sync::Arc;

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// How to open the device.
#[derive(Clone, Debug, Default)]
pub struct GpuOptions {
    /// Enable `VK_LAYER_KHRONOS_validation` with synchronization validation.
    pub validate: bool,
    /// Pick the device whose name contains this (case-insensitive).
    pub device_name: Option<String>,
    /// Refuse allocations past this many bytes in total (`--budget`). It can only lower
    /// the device's own limit, which is the ledger's budget without it.
    pub budget: Option<u64>,
    /// Instance extensions a window system needs (the viewer adds its surface ones).
    pub extra_instance_extensions: Vec<&'static CStr>,
}

/// An instance (and messenger) not yet owned by a `GpuInner`; destroys them if
/// device creation fails half way (and `lightwave devices`, which needs no device,
/// keeps one for its survey).
pub(super) struct PartialInstance {
    pub(super) instance: ash::Instance,
    pub(super) debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
}

impl PartialInstance {
    /// The instance, with the validation layer, synchronization validation and the
    /// messenger when `options.validate` asks for them.
    pub(super) fn create(
        entry: &ash::Entry,
        options: &GpuOptions,
        validation: &Arc<ValidationCounts>,
    ) -> Result<Self, GpuError> {
        let instance = create_instance(entry, options, validation)?;
        let mut partial = PartialInstance { instance, debug: None };
        if options.validate {
            partial.debug = Some(create_messenger(entry, &partial.instance, validation)?);
        }
        Ok(partial)
    }

    pub(super) fn release(
        self,
    ) -> (ash::Instance, Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>) {
        let me = std::mem::ManuallyDrop::new(self);
        // SAFETY: `me` is never dropped, so each field is moved out exactly once.
        unsafe { (std::ptr::read(&me.instance), std::ptr::read(&me.debug)) }
    }
}

impl Drop for PartialInstance {
    fn drop(&mut self) {
        // SAFETY: nothing else refers to these handles yet.
        unsafe {
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

fn create_instance(
    entry: &ash::Entry,
    options: &GpuOptions,
    validation: &Arc<ValidationCounts>,
) -> Result<ash::Instance, GpuError> {
    let app = vk::ApplicationInfo::default()
        .application_name(c"lightwave")
        .engine_name(c"lightwave")
        .api_version(vk::API_VERSION_1_3);
    let mut layers: Vec<*const c_char> = Vec::new();
    let mut extensions: Vec<*const c_char> =
        options.extra_instance_extensions.iter().map(|e| e.as_ptr()).collect();
    if options.validate {
        if !has_layer(entry, VALIDATION_LAYER) {
            return Err(GpuError::NoValidationLayer);
        }
        layers.push(VALIDATION_LAYER.as_ptr());
        extensions.push(ash::ext::debug_utils::NAME.as_ptr());
    }
    // Synchronization validation is off by default in the layer; it is the check that
    // catches missing barriers between our passes, so it is always on with --validate.
    let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
    let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
    let mut messenger = messenger_info(validation);
    let mut info = vk::InstanceCreateInfo::default()
        .application_info(&app)
        .enabled_layer_names(&layers)
        .enabled_extension_names(&extensions);
    if options.validate {
        info = info.push_next(&mut features).push_next(&mut messenger);
    }
    // SAFETY: every pointer in `info` outlives this call.
    unsafe { entry.create_instance(&info, None) }.map_err(|e| match e {
        vk::Result::ERROR_INCOMPATIBLE_DRIVER => GpuError::NoDevice(String::new()),
        e => GpuError::vk("vkCreateInstance", e),
    })
}

fn has_layer(entry: &ash::Entry, name: &CStr) -> bool {
    // SAFETY: plain enumeration.
    let layers = unsafe { entry.enumerate_instance_layer_properties() }.unwrap_or_default();
    layers.iter().any(|l| l.layer_name_as_c_str() == Ok(name))
}

fn create_messenger(
    entry: &ash::Entry,
    instance: &ash::Instance,
    validation: &Arc<ValidationCounts>,
) -> Result<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT), GpuError> {
    let loader = ash::ext::debug_utils::Instance::new(entry, instance);
    // SAFETY: `validation` lives in the GpuInner that owns this messenger.
    let messenger = unsafe { loader.create_debug_utils_messenger(&messenger_info(validation), None) }
        .map_err(|e| GpuError::vk("vkCreateDebugUtilsMessengerEXT", e))?;
    Ok((loader, messenger))
}
