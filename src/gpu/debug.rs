//! The validation layer's messenger: counts errors and warnings and forwards every
//! message to `log`. It is attached at instance creation (chained into
//! `VkInstanceCreateInfo`), so instance creation and destruction are validated too.
use ash::vk;
use std::ffi::CStr;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};

/// What the validation layer reported. Shared with the caller through an `Arc`, so it
/// can still be read after the device and instance are gone (that is when leaks are
/// reported).
#[derive(Debug, Default)]
pub struct ValidationCounts {
    errors: AtomicU32,
    warnings: AtomicU32,
    first_errors: Mutex<Vec<String>>,
}

impl ValidationCounts {
    pub fn errors(&self) -> u32 {
        self.errors.load(Ordering::SeqCst)
    }
    pub fn warnings(&self) -> u32 {
        self.warnings.load(Ordering::SeqCst)
    }
    /// The first few error messages, to make a failing test say why.
    pub fn first_errors(&self) -> Vec<String> {
        self.first_errors.lock().map(|v| v.clone()).unwrap_or_default()
    }
    fn record(&self, severity: vk::DebugUtilsMessageSeverityFlagsEXT, message: &str) {
        if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
            self.errors.fetch_add(1, Ordering::SeqCst);
            if let Ok(mut v) = self.first_errors.lock() {
                if v.len() < 8 {
                    v.push(message.to_owned());
                }
            }
        } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
            self.warnings.fetch_add(1, Ordering::SeqCst);
        }
    }
}

/// The create info for the messenger; `counts` must outlive the messenger, which the
/// caller guarantees by keeping the `Arc` alive in the instance owner.
pub fn messenger_info(counts: &Arc<ValidationCounts>) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(
            vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                | vk::DebugUtilsMessageSeverityFlagsEXT::INFO,
        )
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(on_message))
        .user_data(Arc::as_ptr(counts) as *mut std::ffi::c_void)
}

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    kind: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user_data: *mut std::ffi::c_void,
) -> vk::Bool32 {
    let message = if data.is_null() || (*data).p_message.is_null() {
        "(no message)".into()
    } else {
        CStr::from_ptr((*data).p_message).to_string_lossy()
    };
    if !user_data.is_null() {
        let counts = &*(user_data as *const ValidationCounts);
        // Loader chatter arrives as GENERAL; only the layer's VALIDATION messages count.
        if kind.contains(vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION) {
            counts.record(severity, &message);
        }
    }
    if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        log::error!(target: "vulkan", "{message}");
    } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
        log::warn!(target: "vulkan", "{message}");
    } else {
        log::debug!(target: "vulkan", "{message}");
    }
    vk::FALSE
}
