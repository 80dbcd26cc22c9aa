//! `lightwave memory`: creates a configuration's real resources and prints the ledger
//! (every allocation, its driver requirements, memory type and heap), subtotals by kind,
//! and the thesis's memory analysis beside the driver's figures. With `--plan --budget`,
//! lists the configurations that fit a budget instead (as a Markdown table).
use super::flags::{FrameArgs, GpuArgs};
use super::session::{load_scene_args, parse_budget, SceneArgs};
use super::table::{Align, Cell, Table};
use super::AppError;
use super::ValidationReport;
use crate::gpu::bytes::{grouped, mib, MIB};
use crate::gpu::HeapInfo;
use crate::gpu::{Budget, Gpu, LedgerEntry, LedgerReport, MemoryKind};
use crate::lightwave::budget::{self, Assessment, Candidate, Estimator};
use crate::lightwave::settings::{Mode, RenderSettings};
use crate::lightwave::shadows;
use crate::scene::Scene;
use serde::Serialize;

#[derive(clap::Args, Debug, Clone)]
pub struct MemoryArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[arg(long, value_enum, default_value_t = Mode::Accurate)]
    pub mode: Mode,
    /// The configuration whose resources are created (integrated's --steps changes the
    /// shadow count, and the memory a little), and --budget, the one it must fit.
    #[command(flatten)]
    pub frame: FrameArgs,
    #[command(flatten)]
    pub gpu: GpuArgs,
    /// List the best configurations that fit (Markdown table), best first: within
    /// --budget, or without it within the device's own memory limit.
    #[arg(long)]
    pub plan: bool,
    /// Print the report as JSON on stdout (documented in docs/commands.md).
    #[arg(long)]
    pub json: bool,
}

impl MemoryArgs {
    /// The configuration; flags of the other method are refused, not ignored.
    fn settings(&self) -> Result<RenderSettings, AppError> {
        let settings = self.frame.settings_for_one_mode(self.mode)?;
        settings.validate()?;
        Ok(settings)
    }
}

/// The thesis's figures (MiB), for 3840×2160 maps: per map, accurate's 21, integrated's 6.
pub const THESIS_MAP_SIZE: (u32, u32) = (3840, 2160);
pub const THESIS_FIGURES: [(&str, u32, f64); 3] = [
    ("per shadow map", 1, 31.64),
    ("accurate (1 + 20 maps)", 21, 664.45),
    ("integrated (1 + 5 maps)", 6, 189.84),
];

/// `memory --json` (documented in docs/commands.md).
#[derive(Serialize)]
pub struct MemoryReport {
    pub configuration: Configuration,
    pub device: DeviceReport,
    /// Present with --budget: the check made before anything was allocated.
    pub budget: Option<Assessment>,
    /// The ledger after creating every resource, in allocation order.
    pub allocations: Vec<AllocationRow>,
    pub subtotals: Vec<Subtotal>,
    /// Sum of `allocations` (arena blocks count whole; their buffers are inside them).
    pub total_bytes: u64,
    /// The ledger's highest total while the resources were created.
    pub peak_bytes: u64,
    /// `budget::check`'s estimate of the same configuration, made before allocating:
    /// the total and the peak (what the budget is checked against).
    pub estimate_bytes: u64,
    pub estimate_peak_bytes: u64,
    pub estimate_minus_ledger_bytes: i64,
    /// Whether the estimate names every allocation and every buffer inside an arena
    /// block exactly as the ledger then held them (offsets included).
    pub estimate_exact: bool,
    /// Where it did not (empty when exact).
    pub estimate_differences: Vec<String>,
    pub shadow_maps: ShadowMapFigures,
    /// The thesis's memory analysis beside the analytic and driver figures at 3840×2160.
    pub thesis: Vec<ThesisRow>,
    /// Allocations still in the ledger after the resources were dropped (0 = no leak).
    pub left_in_ledger_at_exit: usize,
    pub validation: ValidationReport,
}

#[derive(Serialize)]
pub struct Configuration {
    pub scene: String,
    pub vertices: usize,
    pub width: u32,
    pub height: u32,
    #[serde(flatten)]
    pub candidate: Candidate,
}

#[derive(Serialize)]
pub struct DeviceReport {
    pub name: String,
    pub device_type: String,
    pub heaps: Vec<HeapInfo>,
    /// Whether `VK_EXT_memory_budget` is enabled (then heaps carry budget and usage).
    pub memory_budget_supported: bool,
}

#[derive(Serialize)]
pub struct AllocationRow {
    #[serde(flatten)]
    pub entry: LedgerEntry,
    /// Buffers inside this arena block (empty for dedicated allocations).
    pub sub_allocations: Vec<SubRow>,
}

#[derive(Serialize)]
pub struct SubRow {
    pub name: String,
    pub kind: MemoryKind,
    pub offset: u64,
    pub bytes: u64,
}

/// What one kind of resource takes: dedicated allocations, and buffers inside arenas.
#[derive(Serialize)]
pub struct Subtotal {
    pub kind: MemoryKind,
    pub allocations: usize,
    pub bytes: u64,
    pub sub_allocations: usize,
    /// Inside arena blocks, so already counted in the arenas' `bytes`.
    pub sub_allocated_bytes: u64,
}

/// This configuration's shadow maps: the driver's figure against w·h·4·n.
#[derive(Serialize)]
pub struct ShadowMapFigures {
    pub width: u32,
    pub height: u32,
    pub format: String,
    pub count: u32,
    /// The driver's `VkMemoryRequirements` of one map.
    pub requirement_bytes: u64,
    pub requirement_alignment: u64,
    /// w·h·4.
    pub analytic_per_map_bytes: u64,
    /// requirement − w·h·4 (the driver's padding; 0 when it pads nothing).
    pub padding_per_map_bytes: i64,
    /// The ledger's shadow-map subtotal.
    pub measured_bytes: u64,
    /// w·h·4·n.
    pub analytic_bytes: u64,
    /// measured − analytic = n × padding.
    pub difference_bytes: i64,
}

#[derive(Serialize)]
pub struct ThesisRow {
    pub label: String,
    pub maps: u32,
    pub thesis_mib: f64,
    /// 3840·2160·4·n.
    pub analytic_bytes: u64,
    pub analytic_mib: f64,
    /// The driver's bytes for n maps of 3840×2160.
    pub driver_bytes: u64,
    pub driver_mib: f64,
    /// "ledger": allocated by this run; "queried": requirement × n, not allocated.
    pub driver_source: String,
    pub difference_bytes: i64,
}

pub fn run(args: &MemoryArgs) -> Result<(), AppError> {
    let settings = args.settings()?;
    let budget = parse_budget(&args.frame.budget)?;
    let loaded = load_scene_args(&args.scene)?;
    let gpu = Gpu::new(&args.gpu.options(budget))?;
    let counts = gpu.validation();
    // The ledger's budget: the device's own limit, or --budget below it.
    let limit = gpu.ledger().budget.unwrap_or(Budget::flag(u64::MAX));
    if args.plan {
        // The plan tries every ratio and leaves out those past the device's limit: the
        // --sm-ratio given (3 by default) is not one it must use, so it refuses nothing.
        return print_plan(&gpu, &loaded.scene, &args.scene.scene, &settings, limit, args.json);
    }
    settings.check_device_limit(gpu.limits().max_image_dimension2_d)?;
    let mut report = measure(&gpu, &args.scene.scene, loaded.scene, &settings, limit, args.json)?;
    drop(gpu);
    report.validation =
        ValidationReport { enabled: args.gpu.validate, errors: counts.errors(), warnings: counts.warnings() };
    super::emit(args.json, &report, print_report)?;
    super::check_validation(report.validation.errors)
}

/// Checks the budget, creates the renderer's resources, reads the ledger, drops them
/// and checks the ledger is empty. The validation counts are filled in by the caller,
/// after the device is gone (leaks are reported at its destruction).
fn measure(
    gpu: &Gpu,
    scene_name: &str,
    scene: Scene,
    settings: &RenderSettings,
    budget: Budget,
    json: bool,
) -> Result<MemoryReport, AppError> {
    let assessment = Some(budget::assess(gpu, &scene, settings, budget)?);
    if let Some(Assessment::Refused(refusal)) = &assessment {
        if json {
            println!(
                "{}",
                serde_json::to_string_pretty(&assessment).map_err(|e| AppError::Runtime(e.to_string()))?
            );
        }
        return Err(AppError::Input(refusal.message()));
    }
    let before = gpu.ledger();
    let estimate = Estimator::beside(gpu, &scene, before.clone()).estimate(settings)?;
    let vertices = scene.mesh.vertex_count();
    let renderer = super::session::checked_renderer(gpu, scene, settings)?;
    let ledger = gpu.ledger();
    let estimate_differences = estimate.differences(&before, &ledger);
    drop(renderer);
    let left = gpu.ledger().allocations.len();
    let total = ledger.total_bytes;
    Ok(MemoryReport {
        configuration: Configuration {
            scene: scene_name.to_owned(),
            vertices,
            width: settings.width,
            height: settings.height,
            candidate: Candidate {
                bytes: total,
                peak_bytes: ledger.peak_bytes,
                ..Candidate::new(settings, &estimate)
            },
        },
        device: DeviceReport {
            name: gpu.name(),
            device_type: gpu.device_type(),
            heaps: gpu.memory_heaps(),
            memory_budget_supported: gpu.memory_budget_supported(),
        },
        budget: assessment,
        allocations: rows(&ledger),
        subtotals: subtotals(&ledger),
        total_bytes: total,
        peak_bytes: ledger.peak_bytes,
        estimate_bytes: estimate.bytes,
        estimate_peak_bytes: estimate.peak_bytes,
        estimate_minus_ledger_bytes: estimate.bytes as i64 - total as i64,
        estimate_exact: estimate_differences.is_empty(),
        estimate_differences,
        shadow_maps: shadow_map_figures(&ledger, settings),
        thesis: thesis_rows(gpu, &ledger, settings)?,
        left_in_ledger_at_exit: left,
        validation: ValidationReport { enabled: false, errors: 0, warnings: 0 },
    })
}

fn rows(ledger: &LedgerReport) -> Vec<AllocationRow> {
    let subs = |id: u64| {
        ledger
            .sub_allocations
            .iter()
            .filter(|s| s.block_id == id)
            .map(|s| SubRow { name: s.name.clone(), kind: s.kind, offset: s.offset, bytes: s.bytes })
            .collect()
    };
    ledger
        .allocations
        .iter()
        .map(|e| AllocationRow { entry: e.clone(), sub_allocations: subs(e.id) })
        .collect()
}

fn subtotals(ledger: &LedgerReport) -> Vec<Subtotal> {
    let mut kinds: Vec<MemoryKind> = ledger.allocations.iter().map(|a| a.kind).collect();
    kinds.extend(ledger.sub_allocations.iter().map(|s| s.kind));
    kinds.sort();
    kinds.dedup();
    kinds
        .into_iter()
        .map(|kind| {
            let dedicated: Vec<_> = ledger.allocations.iter().filter(|a| a.kind == kind).collect();
            let inside: Vec<_> = ledger.sub_allocations.iter().filter(|s| s.kind == kind).collect();
            Subtotal {
                kind,
                allocations: dedicated.len(),
                bytes: dedicated.iter().map(|a| a.bytes).sum(),
                sub_allocations: inside.len(),
                sub_allocated_bytes: inside.iter().map(|s| s.bytes).sum(),
            }
        })
        .collect()
}

fn shadow_entries(ledger: &LedgerReport) -> impl Iterator<Item = &LedgerEntry> {
    ledger.allocations.iter().filter(|a| a.kind == MemoryKind::ShadowMap)
}

fn shadow_map_figures(ledger: &LedgerReport, settings: &RenderSettings) -> ShadowMapFigures {
    let (w, h) = settings.shadow_map_size();
    let n = settings.shadow_map_count();
    let first = shadow_entries(ledger).next();
    let per_map = w as u64 * h as u64 * 4;
    let measured: u64 = shadow_entries(ledger).map(|a| a.bytes).sum();
    let requirement = first.map_or(0, |e| e.bytes);
    ShadowMapFigures {
        width: w,
        height: h,
        format: format!("{:?}", shadows::SHADOW_FORMAT),
        count: n,
        requirement_bytes: requirement,
        requirement_alignment: first.map_or(0, |e| e.alignment),
        analytic_per_map_bytes: per_map,
        padding_per_map_bytes: requirement as i64 - per_map as i64,
        measured_bytes: measured,
        analytic_bytes: per_map * n as u64,
        difference_bytes: measured as i64 - (per_map * n as u64) as i64,
    }
}

/// The thesis's three figures beside w·h·4·n and the driver's bytes, at the thesis's size:
/// from the ledger where this run allocated exactly those maps, else the driver's
/// requirement for one map (queried, not allocated) × n.
fn thesis_rows(
    gpu: &Gpu,
    ledger: &LedgerReport,
    settings: &RenderSettings,
) -> Result<Vec<ThesisRow>, AppError> {
    let (w, h) = THESIS_MAP_SIZE;
    let requirement = crate::gpu::Image::query_requirements(gpu, &shadows::shadow_map_desc("", w, h))?.size;
    let same_size = settings.shadow_map_size() == THESIS_MAP_SIZE;
    let to_mib = |b: u64| (b as f64 / MIB as f64 * 100.0).round() / 100.0;
    let rows = THESIS_FIGURES.iter().map(|&(label, n, thesis_mib)| {
        let from_ledger = same_size && (n == 1 || n == settings.shadow_map_count());
        let (driver, source) = if from_ledger {
            (shadow_entries(ledger).take(n as usize).map(|a| a.bytes).sum(), "ledger")
        } else {
            (requirement * n as u64, "queried")
        };
        let analytic = w as u64 * h as u64 * 4 * n as u64;
        ThesisRow {
            label: label.to_owned(),
            maps: n,
            thesis_mib,
            analytic_bytes: analytic,
            analytic_mib: to_mib(analytic),
            driver_bytes: driver,
            driver_mib: to_mib(driver),
            driver_source: source.to_owned(),
            difference_bytes: driver as i64 - analytic as i64,
        }
    });
    Ok(rows.collect())
}

fn print_report(r: &MemoryReport) {
    print_header(r);
    print_allocations(r);
    print_subtotals(r);
    print_thesis(r);
    println!(
        "at exit: {} allocation(s) left in the ledger; validation {}",
        r.left_in_ledger_at_exit,
        if r.validation.enabled {
            format!("on, {} error(s), {} warning(s)", r.validation.errors, r.validation.warnings)
        } else {
            "off (--validate turns it on)".to_owned()
        }
    );
}

fn print_header(r: &MemoryReport) {
    let c = &r.configuration;
    println!(
        "configuration: {}, {} indirect shadows, screen {}x{}, scene {} ({} vertices)",
        c.candidate.describe(),
        c.candidate.indirect_shadows,
        c.width,
        c.height,
        c.scene,
        c.vertices
    );
    println!("device: {} ({})", r.device.name, r.device.device_type);
    for heap in &r.device.heaps {
        let local = if heap.device_local { "device-local" } else { "host" };
        let driver = match (heap.budget, heap.usage) {
            (Some(b), Some(u)) => format!(", driver budget {} B, usage {} B", grouped(b), grouped(u)),
            _ => String::new(),
        };
        println!("  heap {}: {} B ({}), {local}{driver}", heap.index, grouped(heap.size), mib(heap.size));
    }
    if !r.device.memory_budget_supported {
        println!("  VK_EXT_memory_budget: not supported by this device (lavapipe has none), so the driver's own heap budget and usage are unknown; the figures below are the ledger's");
    }
    match &r.budget {
        // The peak is what the budget is checked against; it passes the total where
        // staging outgrows what is allocated after it (a large atlas, a reference frame).
        Some(Assessment::Fits { need, in_use_bytes, budget_bytes, budget }) => println!(
            "budget: {}, {} ({} B): fits, needs {} ({} B){} with {} B already in use, {} B to spare",
            budget.describe(),
            mib(*budget_bytes),
            grouped(*budget_bytes),
            mib(need.peak_bytes),
            grouped(need.peak_bytes),
            if need.peak_bytes > need.bytes {
                format!(" at its peak, {} B once created,", grouped(need.bytes))
            } else {
                String::new()
            },
            grouped(*in_use_bytes),
            grouped(budget_bytes - in_use_bytes - need.peak_bytes)
        ),
        _ => println!("budget: none"),
    }
    println!();
}

fn print_allocations(r: &MemoryReport) {
    println!("allocations (the ledger, every vkAllocateMemory of this configuration):");
    println!(
        "  {:>3}  {:<33} {:<28} {:>14} {:>6} {:>5} {:>5}",
        "id", "name", "holds", "size (B)", "align", "type", "heap"
    );
    for row in &r.allocations {
        let e = &row.entry;
        println!(
            "  {:>3}  {:<33} {:<28} {:>14} {:>6} {:>5} {:>5}",
            e.id,
            e.name,
            e.detail,
            grouped(e.bytes),
            e.alignment,
            e.memory_type,
            e.heap
        );
        for s in &row.sub_allocations {
            let at = format!("{} @ {}", kind_label(s.kind), grouped(s.offset));
            println!("       - {:<31} {:<28} {:>14}", s.name, at, grouped(s.bytes));
        }
    }
    println!();
}

fn print_subtotals(r: &MemoryReport) {
    println!("subtotals by kind (buffers inside arena blocks are already counted in the arenas):");
    println!(
        "  {:<18} {:>6} {:>14} {:>11}   {:>8} {:>12}",
        "kind", "allocs", "bytes", "MiB", "in arena", "bytes"
    );
    for s in &r.subtotals {
        let kind = kind_label(s.kind);
        println!(
            "  {:<18} {:>6} {:>14} {:>11}   {:>8} {:>12}",
            kind,
            s.allocations,
            grouped(s.bytes),
            mib(s.bytes).trim_end_matches(" MiB"),
            s.sub_allocations,
            grouped(s.sub_allocated_bytes)
        );
    }
    let total_allocs = r.allocations.len();
    println!(
        "  {:<18} {:>6} {:>14} {:>11}",
        "total",
        total_allocs,
        grouped(r.total_bytes),
        mib(r.total_bytes).trim_end_matches(" MiB")
    );
    let m = &r.shadow_maps;
    println!(
        "  shadow maps: {} x {}x{} {}; driver {} B each (alignment {}), analytic w·h·4 = {}·{}·4 = {} B, padding {} B per map",
        m.count, m.width, m.height, m.format, grouped(m.requirement_bytes), m.requirement_alignment,
        m.width, m.height, grouped(m.analytic_per_map_bytes), m.padding_per_map_bytes
    );
    println!(
        "  shadow maps: measured {} B ({}), analytic w·h·4·n = {} B ({}), difference {} B (= {} maps × {} B padding)",
        grouped(m.measured_bytes), mib(m.measured_bytes), grouped(m.analytic_bytes), mib(m.analytic_bytes),
        m.difference_bytes, m.count, m.padding_per_map_bytes
    );
    let agreement = match (r.estimate_minus_ledger_bytes, r.estimate_exact) {
        (0, true) => "equal to the ledger, allocation by allocation and offset by offset".to_owned(),
        (0, false) => format!(
            "equal to the ledger in total, but not in its parts: {}",
            r.estimate_differences.join("; ")
        ),
        (d, _) => format!("{d:+} B against the ledger"),
    };
    println!("  estimate before allocating: {} B, {agreement}", grouped(r.estimate_bytes));
    println!(
        "  peak while creating (what --budget checks): ledger {} B, estimate {} B",
        grouped(r.peak_bytes),
        grouped(r.estimate_peak_bytes)
    );
    println!();
}

/// The subtotal names of the report.
fn kind_label(kind: MemoryKind) -> &'static str {
    match kind {
        MemoryKind::ShadowMap => "shadow maps",
        MemoryKind::SceneBuffer => "scene buffers",
        MemoryKind::VplBuffer => "VPL buffers",
        MemoryKind::PerVertexBuffer => "per-vertex buffers",
        MemoryKind::RenderTarget => "render targets",
        MemoryKind::Uniform => "uniforms",
        MemoryKind::Staging => "readback/staging",
        MemoryKind::Overlay => "viewer overlay",
        MemoryKind::Arena => "arena blocks",
    }
}

fn print_thesis(r: &MemoryReport) {
    let (w, h) = THESIS_MAP_SIZE;
    println!("the thesis's memory analysis, {w}x{h} D32 maps of w·h·4 bytes (MiB = 1024² B; the thesis's \"MB\" is MiB):");
    println!(
        "  {:<24} {:>4} {:>11}   {:>26}   {:>26} {:<9} {:>10}",
        "", "maps", "thesis", "analytic w·h·4·n", "driver VkMemoryRequirements", "", "difference"
    );
    for s in &r.thesis {
        let analytic = format!("{} B = {:.2} MiB", grouped(s.analytic_bytes), s.analytic_mib);
        let driver = format!("{} B = {:.2} MiB", grouped(s.driver_bytes), s.driver_mib);
        println!(
            "  {:<24} {:>4} {:>7.2} MiB   {:>26}   {:>26} {:<9} {:>8} B",
            s.label,
            s.maps,
            s.thesis_mib,
            analytic,
            driver,
            format!("({})", s.driver_source),
            s.difference_bytes
        );
    }
    println!(
        "  (ledger: allocated by this run; queried: the driver's requirement for one map × n, not allocated)"
    );
    println!();
}

/// `memory --plan --json`.
#[derive(Serialize)]
pub struct PlanReport {
    pub budget_bytes: u64,
    /// Where the budget comes from: "the --budget" or the device's limit.
    pub budget: String,
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub device: String,
    /// Best first: most indirect shadows, then largest shadow maps.
    pub configurations: Vec<Candidate>,
}

fn print_plan(
    gpu: &Gpu,
    scene: &Scene,
    scene_name: &str,
    settings: &RenderSettings,
    budget: Budget,
    json: bool,
) -> Result<(), AppError> {
    let mut est = Estimator::new(gpu, scene);
    let configurations = budget::plan(&mut est, settings, budget.bytes)?;
    let report = PlanReport {
        budget_bytes: budget.bytes,
        budget: budget.describe(),
        scene: scene_name.to_owned(),
        width: settings.width,
        height: settings.height,
        device: gpu.name(),
        configurations,
    };
    super::emit(json, &report, print_plan_table)
}

fn print_plan_table(p: &PlanReport) {
    println!(
        "Configurations that fit {}, {} ({} B), at {}x{}, scene {}, best first (most indirect shadows, then largest shadow maps):",
        p.budget,
        mib(p.budget_bytes),
        grouped(p.budget_bytes),
        p.width,
        p.height,
        p.scene
    );
    println!();
    print!("{}", plan_table(&p.configurations).markdown());
    println!();
    println!(
        "Memory is every device allocation of the configuration, from the driver's VkMemoryRequirements (shadow maps, camera depth, colour target, large buffers, {} buffer arena blocks), measured on {}. Integrated's row is for the --steps S given (2 by default): S steps give (S + 2)·10 shadows, at more gather time and a little more memory (its in-between VPLs and, with --gather cut, its cut lists).",
        mib(crate::gpu::memory::ARENA_BLOCK_BYTES),
        p.device
    );
}

/// The configurations, one row each, with the flags that select them; one row that says
/// what to do when nothing fits, so that the table is never empty.
fn plan_table(configurations: &[Candidate]) -> Table {
    use Align::{Left, Right};
    let mut table = Table::new()
        .markdown_column("mode", Left)
        .markdown_column("indirect maps", Right)
        .markdown_column("--sm-ratio", Right)
        .markdown_column("shadow map", Left)
        .markdown_column("maps in all", Right)
        .markdown_column("indirect shadows", Right)
        .markdown_column("memory", Right)
        .markdown_column("flags", Left);
    for c in configurations {
        let mode = match c.steps {
            Some(s) => format!("{} (S = {s})", c.mode.as_str()),
            None => c.mode.as_str().to_owned(),
        };
        table.row([
            Cell::text(mode),
            Cell::text(c.indirect_shadow_maps),
            Cell::text(c.sm_ratio),
            Cell::text(format!("{}×{}", c.shadow_map_width, c.shadow_map_height)),
            Cell::text(c.shadow_maps),
            Cell::text(c.indirect_shadows),
            Cell::text(mib(c.bytes)),
            Cell::text(format!("`{}`", c.flags)),
        ]);
    }
    if configurations.is_empty() {
        let mut cells = vec![Cell::empty(); table.column_count()];
        cells[0] = Cell::text("nothing fits");
        cells[table.column_count() - 1] =
            Cell::text("lower --width/--height, or coarsen the wave (--angle, --vpls-per-ray)");
        table.row(cells);
    }
    table
}
