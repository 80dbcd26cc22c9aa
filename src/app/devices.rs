//! `lightwave devices`: every Vulkan device the loader offers, the one lightwave would open
//! by default marked, as aligned text or as JSON (`--json`, documented in docs/devices.md).
//! The Vulkan queries are `gpu::devices::survey`; this module only formats.
use super::AppError;
use super::ValidationReport;
use crate::gpu::devices::{self, DeviceDescription, DeviceSurvey};
use crate::gpu::HeapInfo;
use serde::Serialize;

#[derive(clap::Args, Debug, Clone)]
pub struct DevicesArgs {
    /// Print one JSON document on stdout (documented in docs/devices.md).
    #[arg(long)]
    pub json: bool,
    /// Create the instance with VK_LAYER_KHRONOS_validation (as `render --validate`
    /// does); any validation error makes the exit status 1.
    #[arg(long)]
    pub validate: bool,
}

/// `devices --json`.
#[derive(Serialize)]
pub struct DevicesReport {
    /// The loader's Vulkan version.
    pub instance_version: String,
    /// `index` of the device lightwave opens without `--device`; null if none is usable.
    pub default_device: Option<usize>,
    pub devices: Vec<DeviceRow>,
    pub validation: ValidationReport,
}

#[derive(Serialize)]
pub struct DeviceRow {
    /// Position in `vkEnumeratePhysicalDevices`.
    pub index: usize,
    pub name: String,
    /// "discrete", "integrated", "virtual", "CPU" or "other".
    pub device_type: String,
    /// Whether this is the device lightwave opens without `--device`.
    pub default: bool,
    /// Why lightwave cannot open it (null when it can).
    pub unusable: Option<String>,
    pub vendor_id: u32,
    pub device_id: u32,
    /// The device's Vulkan version, e.g. "1.3.230".
    pub api_version: String,
    /// `VkPhysicalDeviceDriverProperties`; null on a device too old to report it.
    pub driver: Option<DriverRow>,
    /// Whether the device has `VK_EXT_memory_budget`; without it, every heap's `budget`
    /// and `usage` are null.
    pub memory_budget_supported: bool,
    pub heaps: Vec<HeapInfo>,
    pub limits: LimitsRow,
    /// The device extensions lightwave enables where present.
    pub extensions: Vec<ExtensionRow>,
}

#[derive(Serialize)]
pub struct DriverRow {
    pub id: String,
    pub name: String,
    pub info: String,
}

#[derive(Serialize)]
pub struct LimitsRow {
    pub max_image_dimension_2d: u32,
    pub timestamp_compute_and_graphics: bool,
    /// Nanoseconds per timestamp tick.
    pub timestamp_period_ns: f32,
    /// The graphics+compute queue family lightwave would use (null: none).
    pub graphics_queue_family: Option<u32>,
    /// That family's `timestampValidBits` (0: no timestamps there).
    pub timestamp_valid_bits: Option<u32>,
}

#[derive(Serialize)]
pub struct ExtensionRow {
    pub name: String,
    pub supported: bool,
    /// What lightwave uses it for.
    pub used_for: String,
}

impl DevicesReport {
    pub fn new(survey: &DeviceSurvey) -> Self {
        let counts = &survey.validation;
        DevicesReport {
            instance_version: devices::version_string(survey.instance_version),
            default_device: survey.default_device,
            devices: survey.devices.iter().map(|d| row(d, survey.default_device == Some(d.index))).collect(),
            validation: ValidationReport {
                enabled: survey.validated,
                errors: counts.errors(),
                warnings: counts.warnings(),
            },
        }
    }
}

fn row(d: &DeviceDescription, default: bool) -> DeviceRow {
    DeviceRow {
        index: d.index,
        name: d.name.clone(),
        device_type: devices::type_name(d.device_type).to_owned(),
        default,
        unusable: d.unusable.clone(),
        vendor_id: d.vendor_id,
        device_id: d.device_id,
        api_version: devices::version_string(d.api_version),
        driver: d.driver.as_ref().map(|v| DriverRow {
            id: v.id.clone(),
            name: v.name.clone(),
            info: v.info.clone(),
        }),
        memory_budget_supported: d.memory_budget,
        heaps: d.heaps.clone(),
        limits: LimitsRow {
            max_image_dimension_2d: d.max_image_dimension_2d,
            timestamp_compute_and_graphics: d.timestamp_compute_and_graphics,
            timestamp_period_ns: d.timestamp_period,
            graphics_queue_family: d.queue_family,
            timestamp_valid_bits: d.timestamp_valid_bits,
        },
        extensions: d
            .extensions
            .iter()
            .zip(devices::USED_EXTENSIONS)
            .map(|((name, supported), (_, used_for))| ExtensionRow {
                name: name.clone(),
                supported: *supported,
                used_for: used_for.to_owned(),
            })
            .collect(),
    }
}

pub fn run(args: &DevicesArgs) -> Result<(), AppError> {
    let survey = devices::survey(args.validate)?;
    let report = DevicesReport::new(&survey);
    super::emit(args.json, &report, print_human)?;
    super::check_validation(report.validation.errors)
}

fn print_human(r: &DevicesReport) {
    let count = r.devices.len();
    println!("{count} Vulkan device{} (loader {}):", if count == 1 { "" } else { "s" }, r.instance_version);
    for d in &r.devices {
        let mark = if d.default {
            "  [default]".to_owned()
        } else if let Some(why) = &d.unusable {
            format!("  [unusable: {why}]")
        } else {
            String::new()
        };
        println!();
        println!("{}: {}{mark}", d.index, d.name);
        let field = |label: &str, value: String| println!("  {label:<12} {value}");
        field("type", d.device_type.clone());
        field(
            "driver",
            d.driver.as_ref().map_or("not reported (device older than Vulkan 1.2)".to_owned(), |v| {
                format!("{}, {}", v.name, v.info)
            }),
        );
        field("vulkan", d.api_version.clone());
        for h in &d.heaps {
            let local = if h.device_local { "device-local" } else { "host" };
            let budget = match (h.budget, h.usage) {
                (Some(b), Some(u)) => format!("budget {}, in use {}", mib(b), mib(u)),
                _ => "budget unknown (no VK_EXT_memory_budget)".to_owned(),
            };
            field(&format!("heap {}", h.index), format!("{}, {local}, {budget}", mib(h.size)));
        }
        field("max 2D image", d.limits.max_image_dimension_2d.to_string());
        let family = match (d.limits.graphics_queue_family, d.limits.timestamp_valid_bits) {
            (Some(f), Some(bits)) => format!("{bits} valid bits on queue family {f}"),
            _ => "no graphics+compute queue".to_owned(),
        };
        field(
            "timestamps",
            format!(
                "{}, {} ns per tick, {family}",
                if d.limits.timestamp_compute_and_graphics {
                    "on all graphics+compute queues"
                } else {
                    "not on every queue"
                },
                d.limits.timestamp_period_ns
            ),
        );
        let exts: Vec<String> = d
            .extensions
            .iter()
            .map(|e| format!("{} {}", e.name, if e.supported { "yes" } else { "no" }))
            .collect();
        field("extensions", exts.join(", "));
    }
    if r.default_device.is_none() {
        println!();
        println!("no device is usable by lightwave (it needs Vulkan 1.3 and a graphics+compute queue)");
    }
}

fn mib(bytes: u64) -> String {
    format!("{:.0} MiB", bytes as f64 / (1u64 << 20) as f64)
}
