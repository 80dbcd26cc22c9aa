//! The command line: the `lightwave` subcommands ([`Command`]), one module each, and what
//! they share: the flags ([`flags`]), the scene and the budgeted renderer ([`session`]),
//! pictures written whole ([`output`]), the error type with its exit code ([`AppError`]),
//! the tables they write as Markdown and CSV ([`table`]). Charts and the picture grids'
//! labels are drawn by [`crate::chart`].
//!
//! Exit codes: 0 success, 2 bad input (flags, sizes, paths; clap's own usage errors are
//! 2 as well), 1 anything else (no Vulkan device, a driver failure).
pub mod animate;
pub mod bench;
pub mod devices;
pub mod flags;
pub mod grid;
pub mod memory;
pub mod output;
pub mod profile;
pub mod quality;
pub mod render;
pub mod score;
pub mod session;
pub mod sizes;
pub mod table;
pub mod view;

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(
    name = "lightwave",
    version,
    about = "Indirect illumination with indirect shadows from waves of virtual point lights, on raw Vulkan"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render one frame headless and write a PNG.
    Render(render::RenderArgs),
    /// Memory of a configuration: the ledger's allocations beside the thesis's analysis, and
    /// budget planning.
    Memory(memory::MemoryArgs),
    /// Write a built-in scene as glTF 2.0 (`.gltf` + `.bin`) into a folder.
    ExportScene(ExportArgs),
    /// Per-pass GPU timings over many frames (timestamp queries), as median/p5/p95/mean.
    Profile(profile::ProfileArgs),
    /// Benchmarks: the thesis's results tables (`--table`), or the gather's throughput
    /// against the rayon CPU reference (`--gather`).
    Bench(bench::BenchArgs),
    /// Every mode against the exact-visibility reference: images, error maps, a table and
    /// a cost-versus-error plot.
    Compare(quality::CompareArgs),
    /// The native interactive viewer.
    View(view::ViewArgs),
    /// Every Vulkan device: type, driver, memory heaps (with budgets where the driver
    /// reports them), timestamp limits and extensions; the default device is marked.
    Devices(devices::DevicesArgs),
    /// FLIP, RMSE and PSNR of two images of one size: any render against any reference.
    ///
    /// PNG (8-bit sRGB) by default: LDR-FLIP (the paper's observer, 67.02 pixels per
    /// degree; agrees with NVIDIA's flip-evaluator to 1e-5 on the mean), RMSE over the
    /// RGB channels on [0, 1] (byte / 255; alpha ignored) and PSNR = −20·log10(RMSE),
    /// exactly as `compare` computes them. With --hdr: linear PFM or OpenEXR, HDR-FLIP as
    /// NVIDIA defines it (ACES tone mapping at the exposures the reference's luminance
    /// gives, the per-pixel maximum over exposures), RMSE over the linear RGB values, and
    /// PSNR = 20·log10(peak / RMSE) with the peak the reference's largest channel value
    /// (in the crop). Identical images give RMSE 0 and PSNR inf (`null` in --json).
    /// Exit 2 for bad input (missing or unreadable file, different sizes, a crop outside
    /// the images, an HDR file without --hdr).
    Score(score::ScoreArgs),
}

/// An error with the exit code it deserves.
#[derive(Debug)]
pub enum AppError {
    /// The user can fix it by changing the input (exit 2).
    Input(String),
    /// Anything else (exit 1).
    Runtime(String),
}

impl AppError {
    pub fn exit_code(&self) -> i32 {
        match self {
            AppError::Input(_) => 2,
            AppError::Runtime(_) => 1,
        }
    }
    pub fn message(&self) -> &str {
        match self {
            AppError::Input(m) | AppError::Runtime(m) => m,
        }
    }
}

impl From<crate::gpu::GpuError> for AppError {
    fn from(e: crate::gpu::GpuError) -> Self {
        use crate::gpu::GpuError as G;
        match e {
            // Running out of device memory is not the input's fault (exit 1); a budget is.
            G::DeviceNotFound { .. } | G::OverBudget { .. } | G::Input(_) => AppError::Input(e.to_string()),
            e => AppError::Runtime(e.to_string()),
        }
    }
}

impl From<crate::lightwave::budget::BudgetError> for AppError {
    fn from(e: crate::lightwave::budget::BudgetError) -> Self {
        use crate::lightwave::budget::BudgetError as B;
        match e {
            // Not fitting is the input's to change (exit 2); a driver failing is not (1).
            B::Refused(_) => AppError::Input(e.to_string()),
            B::Estimating { .. } => AppError::Runtime(e.to_string()),
        }
    }
}

impl From<crate::lightwave::settings::SettingsError> for AppError {
    fn from(e: crate::lightwave::settings::SettingsError) -> Self {
        AppError::Input(e.to_string())
    }
}

pub fn run(cli: Cli) -> Result<(), AppError> {
    match cli.command {
        Command::Render(args) => render::run(&args),
        Command::Memory(args) => memory::run(&args),
        Command::ExportScene(args) => export_scene(&args),
        Command::Profile(args) => profile::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Compare(args) => quality::run(&args),
        Command::View(args) => view::run(&args),
        Command::Devices(args) => devices::run(&args),
        Command::Score(args) => score::run(&args),
    }
}

#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// Built-in scene to write (cornell, cornell-dense or cornell-textured).
    pub scene: String,
    /// Folder to write into (created if missing).
    pub dir: std::path::PathBuf,
}

fn export_scene(args: &ExportArgs) -> Result<(), AppError> {
    let written = crate::scene::export::export_builtin(&args.scene, &args.dir).map_err(AppError::Input)?;
    for path in written {
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// Prints `value` as pretty JSON on stdout (`--json`), or else the human summary.
pub fn emit<T: serde::Serialize>(json: bool, value: &T, human: impl FnOnce(&T)) -> Result<(), AppError> {
    if json {
        println!("{}", serde_json::to_string_pretty(value).map_err(|e| AppError::Runtime(e.to_string()))?);
    } else {
        human(value);
    }
    Ok(())
}

/// What the validation layer reported over a command's devices, for the JSON reports.
#[derive(serde::Serialize, Clone, Copy)]
pub struct ValidationReport {
    pub enabled: bool,
    pub errors: u32,
    pub warnings: u32,
}

/// A command fails when the validation layer reported errors, after printing its report.
pub fn check_validation(errors: u32) -> Result<(), AppError> {
    if errors > 0 {
        return Err(AppError::Runtime(format!(
            "{errors} validation error(s); rerun with RUST_LOG=warn to see them"
        )));
    }
    Ok(())
}
