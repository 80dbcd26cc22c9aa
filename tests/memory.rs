//! Memory (issue 5): the driver's figures against the thesis's analysis, the estimate
//! against the ledger, budget refusals and their suggestions, the `memory` command's
//! JSON and its bad input. On lavapipe, with validation, leaks counted as errors.
mod common;

use common::lightwave;

use lightwave::gpu::bytes::mib;
use lightwave::gpu::{Budget, Gpu, GpuOptions, Image, MemoryKind};
use lightwave::lightwave::budget::{self, Assessment, Estimator};
use lightwave::lightwave::renderer::Renderer;
use lightwave::lightwave::settings::{Mode, RenderSettings};
use lightwave::lightwave::shadows;
use lightwave::scene::{builtin, Scene, Texture};
use serde_json::Value;
use std::path::Path;
use std::sync::Mutex;

/// Serialises the tests that hold hundreds of MiB of (host) memory at once.
static LARGE: Mutex<()> = Mutex::new(());

const THESIS_MAP_BYTES: u64 = 3840 * 2160 * 4; // 33,177,600
const MIB_256: u64 = 256 << 20;

fn large() -> std::sync::MutexGuard<'static, ()> {
    LARGE.lock().unwrap_or_else(|e| e.into_inner())
}

fn cornell() -> Scene {
    builtin("cornell").expect("built-in scene")
}

/// The Cornell box with base-colour textures of these sizes (only the atlas matters here).
fn textured(sizes: &[(u32, u32)]) -> Scene {
    let mut scene = cornell();
    for &(width, height) in sizes {
        let rgba = vec![128; (width * height * 4) as usize];
        scene.textures.push(Texture { name: format!("{width}x{height}"), width, height, rgba });
    }
    scene
}

fn gpu(budget: Option<u64>) -> Gpu {
    Gpu::new(&GpuOptions { validate: true, budget, ..Default::default() })
        .expect("a Vulkan device (lavapipe)")
}

/// Runs `f` on a validated device, then checks the ledger is empty and the layer silent.
fn on_gpu<R>(budget: Option<u64>, f: impl FnOnce(&Gpu) -> R) -> R {
    let gpu = gpu(budget);
    let counts = gpu.validation();
    let result = f(&gpu);
    assert_eq!(gpu.ledger().allocations.len(), 0, "every allocation is freed with its resource");
    drop(gpu);
    assert_eq!(counts.errors(), 0, "validation errors: {:#?}", counts.first_errors());
    result
}

fn json(stdout: &str) -> Value {
    serde_json::from_str(stdout).unwrap_or_else(|e| panic!("JSON does not parse ({e}): {stdout}"))
}

fn thesis_map_requirement(gpu: &Gpu) -> u64 {
    Image::query_requirements(gpu, &shadows::shadow_map_desc("probe", 3840, 2160)).expect("query").size
}

#[test]
fn one_4k_depth_map_is_exactly_the_drivers_requirement() {
    let padding = on_gpu(None, |gpu| {
        let required = thesis_map_requirement(gpu);
        assert!(required >= THESIS_MAP_BYTES, "{required} B < w·h·4");
        let map = shadows::new_shadow_map(gpu, "probe", 3840, 2160).expect("shadow map");
        let ledger = gpu.ledger();
        let entry = ledger.allocations.iter().find(|a| a.name == "probe").expect("ledger entry");
        assert_eq!((entry.bytes, map.requirements.size), (required, required));
        assert!(entry.dedicated && entry.kind == MemoryKind::ShadowMap);
        assert_eq!(entry.detail, "3840x2160 D32_SFLOAT");
        drop(map);
        required - THESIS_MAP_BYTES
    });
    // The report states the padding exactly (0 on lavapipe, whatever it is elsewhere).
    let (code, stdout, stderr) = lightwave(&["memory", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let report = json(&stdout);
    assert_eq!(report["shadow_maps"]["padding_per_map_bytes"].as_u64(), Some(padding));
    assert_eq!(report["shadow_maps"]["requirement_bytes"].as_u64(), Some(THESIS_MAP_BYTES + padding));
}

#[test]
fn the_thesis_21_and_6_maps_match_the_driver() {
    let _large = large();
    assert_eq!(mib(THESIS_MAP_BYTES), "31.64 MiB");
    for (mode, maps, thesis) in [(Mode::Accurate, 21u64, "664.45 MiB"), (Mode::Integrated, 6, "189.84 MiB")] {
        let settings = RenderSettings { mode, ..Default::default() };
        common::with_renderer(cornell(), settings, |r| {
            let per_map = thesis_map_requirement(r.gpu());
            let ledger = r.gpu().ledger();
            let shadow: Vec<_> =
                ledger.allocations.iter().filter(|a| a.kind == MemoryKind::ShadowMap).collect();
            assert_eq!(shadow.len() as u64, maps, "{mode:?}");
            let measured: u64 = shadow.iter().map(|a| a.bytes).sum();
            let analytic = THESIS_MAP_BYTES * maps;
            assert_eq!(mib(analytic), thesis);
            // Equal, or different by exactly the driver's padding of each map.
            assert_eq!(measured - analytic, maps * (per_map - THESIS_MAP_BYTES));
        });
    }
}

#[test]
fn the_estimate_equals_the_ledger() {
    let _large = large();
    let dense = builtin("cornell-dense").expect("dense scene");
    let with = |mode, sm_ratio, width, height| RenderSettings {
        mode,
        sm_ratio,
        width,
        height,
        ..Default::default()
    };
    let cases = [
        (cornell(), with(Mode::Accurate, 3.0, 1280, 720)),
        (cornell(), with(Mode::Integrated, 2.0, 1280, 720)),
        (cornell(), with(Mode::Direct, 0.5, 640, 360)),
        // A 1920×1080 readback is past the dedicated threshold (4 MiB).
        (cornell(), with(Mode::IndirectNoShadows, 1.0, 1920, 1080)),
        (dense, RenderSettings { indirect_shadow_maps: 3, ..with(Mode::Accurate, 1.0, 1280, 720) }),
        // A 2048² atlas is staged through a dedicated 16 MiB buffer, freed again: the
        // peak passes the final total on a small screen.
        (textured(&[(2048, 2048), (300, 200)]), with(Mode::Direct, 0.5, 64, 36)),
    ];
    for (scene, settings) in cases {
        on_gpu(None, |gpu| {
            let estimate = Estimator::new(gpu, &scene).estimate(&settings).expect("estimate");
            assert_eq!(gpu.ledger().total_bytes, 0, "estimating allocates nothing");
            let renderer = Renderer::new(gpu, scene.clone(), settings.clone()).expect("renderer");
            let ledger = gpu.ledger();
            let names = |v: Vec<(String, u64)>| {
                let mut v = v;
                v.sort();
                v
            };
            let planned = names(estimate.allocations.iter().map(|a| (a.name.clone(), a.bytes)).collect());
            let real = names(ledger.allocations.iter().map(|a| (a.name.clone(), a.bytes)).collect());
            assert_eq!(planned, real, "{settings:?}");
            let empty = lightwave::gpu::LedgerReport::default();
            assert_eq!(estimate.differences(&empty, &ledger), Vec::<String>::new(), "{settings:?}");
            assert_eq!(estimate.bytes, ledger.total_bytes);
            assert_eq!(estimate.peak_bytes, ledger.peak_bytes, "{settings:?}");
            if scene.textures.len() == 2 {
                assert!(estimate.peak_bytes > estimate.bytes, "the staged upload is in the peak only");
            }
            drop(renderer);
        });
    }
}

/// Builds a renderer for `settings` beside whatever the ledger holds now, and checks
/// that the estimate made just before named every allocation it added and every buffer
/// it placed in an arena block, at its offset.
fn assert_estimate_exact(gpu: &Gpu, scene: &Scene, settings: &RenderSettings) {
    let before = gpu.ledger();
    let estimate = Estimator::beside(gpu, scene, before.clone()).estimate(settings).expect("estimate");
    assert_eq!(gpu.ledger().total_bytes, before.total_bytes, "estimating allocates nothing");
    let renderer = Renderer::new(gpu, scene.clone(), settings.clone()).expect("renderer");
    let after = gpu.ledger();
    assert_eq!(estimate.differences(&before, &after), Vec::<String>::new(), "{settings:?}");
    assert_eq!(before.total_bytes + estimate.bytes, after.total_bytes, "{settings:?}");
    assert!(!estimate.sub_allocations.is_empty(), "the small buffers are compared too");
    drop(renderer);
}

#[test]
fn the_estimate_is_exact_for_every_mode_both_visibilities_and_both_gathers() {
    use lightwave::lightwave::settings::{GatherMethod, Visibility, Wave, ALL_MODES};
    let small = RenderSettings { width: 160, height: 90, sm_ratio: 1.0, ..Default::default() };
    let mut cases: Vec<RenderSettings> = Vec::new();
    for mode in ALL_MODES.into_iter().chain([Mode::Reference]) {
        for visibility in [Visibility::Global, Visibility::Clustered] {
            if visibility == Visibility::Clustered && !matches!(mode, Mode::Accurate | Mode::Integrated) {
                continue;
            }
            cases.push(RenderSettings { mode, visibility, ..small.clone() });
        }
    }
    cases.push(RenderSettings { mode: Mode::Accurate, gather: GatherMethod::Cut, ..small.clone() });
    cases.push(RenderSettings { mode: Mode::Integrated, wave: Wave::Volume, steps: 10, ..small.clone() });
    let scenes = [cornell(), textured(&[(64, 32)])];
    on_gpu(None, |gpu| {
        for settings in &cases {
            assert_estimate_exact(gpu, &scenes[0], settings);
        }
        assert_estimate_exact(gpu, &scenes[1], &small);
    });
}

#[test]
fn the_estimate_is_exact_for_every_configuration_the_planner_proposes() {
    let _large = large();
    let scene = cornell();
    let base = RenderSettings::default();
    on_gpu(None, |gpu| {
        let mut est = Estimator::new(gpu, &scene);
        let proposed = budget::plan(&mut est, &base, 512 << 20).expect("a plan");
        assert!(proposed.len() >= 5, "{} configurations", proposed.len());
        for candidate in proposed {
            assert_estimate_exact(gpu, &scene, &candidate.settings(&base));
        }
    });
}

#[test]
fn beside_the_viewers_overlay_the_estimate_is_exact_and_the_budget_counts_it() {
    // The viewer rebuilds its renderer with the overlay alive: the overlay's font atlas
    // (`OverlayPainter::new`) and the mesh buffers its first frames grow (128 KiB each,
    // host-visible), which hold an arena block the renderer's buffers then share.
    use lightwave::app::view::painter::OverlayPainter;
    use lightwave::gpu::{vk, Buffer, BufferDesc, MemoryLocation};
    let scene = cornell();
    let settings = RenderSettings {
        width: 320,
        height: 180,
        sm_ratio: 1.0,
        mode: Mode::Integrated,
        ..Default::default()
    };
    on_gpu(None, |gpu| {
        let painter = OverlayPainter::new(gpu, vk::Format::B8G8R8A8_SRGB, 2).expect("overlay");
        let mesh = |name, usage| BufferDesc {
            name,
            kind: MemoryKind::Overlay,
            size: 128 << 10,
            usage,
            location: MemoryLocation::CpuToGpu,
        };
        let buffers: Vec<Buffer> = [
            ("overlay vertices", vk::BufferUsageFlags::STORAGE_BUFFER),
            ("overlay indices", vk::BufferUsageFlags::INDEX_BUFFER),
        ]
        .iter()
        .map(|&(name, usage)| Buffer::new(gpu, &mesh(name, usage)).expect("overlay buffer"))
        .collect();
        let held = gpu.ledger();
        assert!(
            held.sub_allocations.iter().any(|s| s.kind == MemoryKind::Overlay),
            "the overlay is sub-allocated"
        );
        let alone = Estimator::new(gpu, &scene).estimate(&settings).expect("estimate");
        let beside = Estimator::beside(gpu, &scene, held.clone()).estimate(&settings).expect("estimate");
        assert!(
            beside.arena_blocks < alone.arena_blocks,
            "the overlay's block takes the renderer's first buffers"
        );
        assert_estimate_exact(gpu, &scene, &settings);
        // What the budget check asks for beside the overlay is exactly what is then held.
        let budget = Budget::flag(held.total_bytes + beside.peak_bytes);
        assert!(matches!(budget::assess(gpu, &scene, &settings, budget), Ok(Assessment::Fits { .. })));
        let one_byte_less = Budget::flag(budget.bytes - 1);
        assert!(matches!(budget::assess(gpu, &scene, &settings, one_byte_less), Ok(Assessment::Refused(_))));
        drop((buffers, painter));
    });
}

/// Builds each of `refusal`'s suggestions (on `asked`'s screen and scene): its ledger is
/// exactly the estimate, within `budget_bytes`.
fn every_suggestion_builds_within(
    gpu: &Gpu,
    scene: &Scene,
    asked: &RenderSettings,
    refusal: &budget::Refusal,
    budget_bytes: u64,
) {
    for s in &refusal.suggestions {
        let settings = s.candidate.settings(asked);
        let renderer = Renderer::new(gpu, scene.clone(), settings).expect("the suggestion fits the budget");
        assert_eq!(gpu.ledger().total_bytes, s.candidate.bytes, "{}", s.candidate.flags);
        assert!(gpu.ledger().total_bytes <= budget_bytes);
        drop(renderer);
    }
}

#[test]
fn a_256mib_budget_refuses_accurate_and_every_suggestion_fits() {
    let _large = large();
    let scene = cornell();
    let asked = RenderSettings { mode: Mode::Accurate, ..Default::default() };
    on_gpu(Some(MIB_256), |gpu| {
        let message = budget::check(gpu, &scene, &asked, Budget::flag(MIB_256))
            .expect_err("accurate at ratio 3 is 687 MiB")
            .to_string();
        assert_eq!(gpu.ledger().total_bytes, 0, "refused before allocating anything");
        for part in
            ["21 shadow maps of 3840x2160", "687.48 MiB", "over the --budget of 256.00 MiB", "closest"]
        {
            assert!(message.contains(part), "'{part}' missing from: {message}");
        }
        let Assessment::Refused(refusal) =
            budget::assess(gpu, &scene, &asked, Budget::flag(MIB_256)).expect("assess")
        else {
            panic!("not refused")
        };
        assert_eq!(refusal.over_bytes, refusal.asked.bytes - MIB_256);
        let first = &refusal.suggestions[0].candidate;
        assert_eq!((first.mode, first.indirect_shadows, first.sm_ratio), (Mode::Integrated, 40, 3.0));
        every_suggestion_builds_within(gpu, &scene, &asked, &refusal, MIB_256);
    });
}

#[test]
fn a_wave_too_large_for_the_budget_is_refused_with_the_full_gather_and_coarser_waves() {
    // At a = 1°, K = 16 the VPLs, the light tree and the cut lists outweigh a small
    // frame's maps by far: lowering the screen or the ratio cannot help, and the
    // refusal must say what does.
    let _large = large();
    let scene = cornell();
    let asked = RenderSettings {
        width: 64,
        height: 36,
        mode: Mode::IndirectNoShadows,
        angle: 1,
        vpls_per_ray: 16,
        gather: lightwave::lightwave::settings::GatherMethod::Cut,
        ..Default::default()
    };
    let budget_bytes = 120 << 20;
    on_gpu(Some(budget_bytes), |gpu| {
        let Assessment::Refused(refusal) =
            budget::assess(gpu, &scene, &asked, Budget::flag(budget_bytes)).expect("assess")
        else {
            panic!("a = 1°, K = 16 with the cut fits 120 MiB")
        };
        let changes: Vec<&str> = refusal.suggestions.iter().map(|s| s.change.as_str()).collect();
        assert_eq!(changes[0], "the full gather", "{changes:?}");
        assert!(
            changes.contains(&"a coarser --angle") && changes.contains(&"fewer --vpls-per-ray"),
            "{changes:?}"
        );
        every_suggestion_builds_within(gpu, &scene, &asked, &refusal, budget_bytes);
        let message = budget::check(gpu, &scene, &asked, Budget::flag(budget_bytes)).unwrap_err().to_string();
        assert!(message.contains("--angle 1 --vpls-per-ray 16, --gather cut needs"), "{message}");
        assert!(
            message.contains("`--mode indirect-no-shadows --sm-ratio 3 --angle 1 --vpls-per-ray 16`"),
            "{message}"
        );
    });
}

/// The flags between the first pair of backticks.
fn first_suggestion(message: &str) -> Vec<String> {
    let start = message.find('`').expect("a suggestion in backticks") + 1;
    let end = start + message[start..].find('`').expect("closing backtick");
    message[start..end].split_whitespace().map(str::to_owned).collect()
}

#[test]
fn the_cli_refusal_names_a_configuration_that_renders() {
    let (code, stdout, stderr) = lightwave(&["memory", "--budget", "256MiB"]);
    assert_eq!(code, 2, "{stdout}{stderr}");
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(stderr.starts_with("error: accurate, 20 indirect maps") && stderr.contains("over the --budget"));
    let flags = first_suggestion(&stderr);
    let out = std::env::temp_dir().join(format!("lightwave-memory-{}.png", std::process::id()));
    let out_arg = out.display().to_string();
    let mut args = vec!["render", "--validate", "--json", "--budget", "256MiB", "--out", &out_arg];
    args.extend(flags.iter().map(String::as_str));
    let (code, stdout, stderr) = lightwave(&args);
    let _ = std::fs::remove_file(&out);
    assert_eq!(code, 0, "{flags:?}: {stderr}");
    let report = json(&stdout);
    assert!(report["total_bytes"].as_u64().expect("total") <= MIB_256);
    assert_eq!(report["validation"]["errors"].as_u64(), Some(0));
    assert_eq!(report["num_indirect_shadows"].as_u64(), Some(40));
}

#[test]
fn the_refusal_is_machine_readable_too() {
    let (code, stdout, _) = lightwave(&["memory", "--json", "--budget", "256MiB", "--sm-ratio", "2"]);
    assert_eq!(code, 2);
    let refusal = json(&stdout);
    assert_eq!(refusal["verdict"], "refused");
    assert_eq!(refusal["budget_bytes"].as_u64(), Some(MIB_256));
    let suggestions = refusal["suggestions"].as_array().expect("suggestions");
    assert!(!suggestions.is_empty());
    for s in suggestions {
        assert!(s["bytes"].as_u64().expect("bytes") <= MIB_256, "{s}");
        let flags: Vec<&str> = s["flags"].as_str().expect("flags").split_whitespace().collect();
        let mut args = vec!["memory", "--json", "--budget", "256MiB"];
        args.extend(flags);
        let (code, stdout, stderr) = lightwave(&args);
        assert_eq!(code, 0, "{s}: {stderr}");
        assert_eq!(json(&stdout)["budget"]["verdict"], "fits");
    }
}

#[test]
fn the_json_report_carries_the_thesis_beside_the_driver() {
    let (code, stdout, stderr) = lightwave(&["memory", "--json", "--validate"]);
    assert_eq!(code, 0, "{stderr}");
    let r = json(&stdout);
    let thesis = r["thesis"].as_array().expect("the thesis's rows");
    let rows: Vec<(u64, f64, f64)> = thesis
        .iter()
        .map(|s| {
            (
                s["maps"].as_u64().unwrap(),
                s["thesis_mib"].as_f64().unwrap(),
                s["analytic_mib"].as_f64().unwrap(),
            )
        })
        .collect();
    assert_eq!(rows, [(1, 31.64, 31.64), (21, 664.45, 664.45), (6, 189.84, 189.84)]);
    for s in thesis {
        let diff = s["driver_bytes"].as_i64().unwrap() - s["analytic_bytes"].as_i64().unwrap();
        assert_eq!(s["difference_bytes"].as_i64(), Some(diff));
    }
    let total: u64 = r["allocations"].as_array().unwrap().iter().map(|a| a["bytes"].as_u64().unwrap()).sum();
    assert_eq!(r["total_bytes"].as_u64(), Some(total));
    assert_eq!(r["estimate_minus_ledger_bytes"].as_i64(), Some(0));
    assert_eq!(r["estimate_exact"], true, "{}", r["estimate_differences"]);
    assert_eq!(r["shadow_maps"]["count"].as_u64(), Some(21));
    assert_eq!(r["left_in_ledger_at_exit"].as_u64(), Some(0), "every allocation freed at exit");
    assert_eq!(r["validation"]["errors"].as_u64(), Some(0));
    let device = &r["device"];
    assert!(!device["heaps"].as_array().unwrap().is_empty());
    if device["name"].as_str().unwrap().contains("llvmpipe") {
        assert_eq!(device["memory_budget_supported"], false, "lavapipe has no VK_EXT_memory_budget");
        assert!(device["heaps"][0]["budget"].is_null());
    }
    let kinds: Vec<&str> =
        r["subtotals"].as_array().unwrap().iter().map(|s| s["kind"].as_str().unwrap()).collect();
    for kind in ["shadow-map", "scene-buffer", "vpl-buffer", "per-vertex-buffer", "render-target"] {
        assert!(kinds.contains(&kind), "{kind} subtotal missing: {kinds:?}");
    }
}

#[test]
fn the_table_prints_the_thesis_figures_beside_the_drivers() {
    let (code, stdout, stderr) = lightwave(&["memory"]);
    assert_eq!(code, 0, "{stderr}");
    for part in [
        "31.64 MiB",
        "664.45 MiB",
        "189.84 MiB",
        "33,177,600 B",
        "3840x2160 D32_SFLOAT",
        "VK_EXT_memory_budget",
        "heap 0",
        "estimate before allocating",
    ] {
        assert!(stdout.contains(part), "'{part}' missing:\n{stdout}");
    }
}

#[test]
fn the_plan_fits_and_is_ordered_by_shadows_then_resolution() {
    for size in ["256MiB", "512MiB", "1GiB"] {
        let (code, stdout, stderr) = lightwave(&["memory", "--plan", "--json", "--budget", size]);
        assert_eq!(code, 0, "{stderr}");
        let plan = json(&stdout);
        let budget_bytes = plan["budget_bytes"].as_u64().unwrap();
        let rows = plan["configurations"].as_array().expect("configurations");
        assert!(!rows.is_empty());
        let key = |c: &Value| {
            let pixels = c["shadow_map_width"].as_u64().unwrap() * c["shadow_map_height"].as_u64().unwrap();
            (c["indirect_shadows"].as_u64().unwrap(), pixels)
        };
        for pair in rows.windows(2) {
            assert!(key(&pair[0]) >= key(&pair[1]), "{size}: out of order: {pair:?}");
        }
        assert!(rows.iter().all(|c| c["bytes"].as_u64().unwrap() <= budget_bytes));
        assert_eq!(rows[0]["mode"], "integrated", "{size}: the thesis prefers integrated");
    }
    let (code, stdout, _) = lightwave(&["memory", "--plan", "--budget", "256MiB"]);
    assert_eq!(code, 0);
    assert!(stdout.contains("| mode |") && stdout.contains("`--mode integrated --steps 2 --sm-ratio 3`"));
}

#[test]
fn bad_sizes_get_one_clear_line_and_exit_2() {
    for size in ["12XB", "-5", "0", "1.5.3MB", "", "MiB", "1.5B"] {
        let (code, _, stderr) = lightwave(&["memory", "--budget", size]);
        assert_eq!(code, 2, "{size:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{size:?}: {stderr}");
        assert!(stderr.contains("--budget") && stderr.contains("MiB") && stderr.contains("MB"), "{stderr}");
    }
    for size in ["--budget=12XB", "--budget=-5", "--budget=0"] {
        let (code, _, stderr) = lightwave(&["render", "--width", "64", "--height", "36", size]);
        assert_eq!(code, 2, "render {size}: {stderr}");
        assert!(stderr.contains("--budget"), "{stderr}");
    }
    // `--plan` alone plans for the device (memory_plan_without_budget_plans_for_the_device).
}

/// lavapipe's only heap: 2 GiB, and no VK_EXT_memory_budget, so its size is the limit.
const LAVAPIPE_HEAP: u64 = 2 << 30;

#[test]
fn without_budget_the_device_heap_refuses_what_it_cannot_hold() {
    // 21 accurate maps of 16384x8192 are about 11 GiB: more than lavapipe's one heap.
    let (code, stdout, stderr) = lightwave(&[
        "render",
        "--width",
        "8192",
        "--height",
        "4096",
        "--sm-ratio",
        "2",
        "--mode",
        "accurate",
        "--out",
        "/tmp/lightwave-never-written.png",
    ]);
    assert_eq!(code, 2, "{stdout}{stderr}");
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    for part in ["over the device's limit (heap 0's size", "2048.00 MiB", "closest that fits: `"] {
        assert!(stderr.contains(part), "'{part}' missing from: {stderr}");
    }
    assert!(!Path::new("/tmp/lightwave-never-written.png").exists(), "nothing half-written");
    // The closest configuration that fits is one the device can really hold: check it
    // with the planner (rendering 8192x4096 on lavapipe would take minutes).
    let flags = first_suggestion(&stderr);
    let mut args = vec!["memory", "--json", "--width", "8192", "--height", "4096"];
    args.extend(flags.iter().map(String::as_str));
    let (code, stdout, stderr) = lightwave(&args);
    assert_eq!(code, 0, "{flags:?}: {stderr}");
    let report = json(&stdout);
    assert_eq!(report["budget"]["verdict"], "fits");
    assert_eq!(report["budget"]["budget_bytes"].as_u64(), Some(LAVAPIPE_HEAP));
}

#[test]
fn memory_plan_without_budget_plans_for_the_device() {
    let (code, stdout, stderr) = lightwave(&["memory", "--plan", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let plan = json(&stdout);
    assert_eq!(plan["budget_bytes"].as_u64(), Some(LAVAPIPE_HEAP), "{plan}");
    assert!(plan["budget"].as_str().is_some_and(|b| b.contains("heap 0")), "{}", plan["budget"]);
    let rows = plan["configurations"].as_array().expect("configurations");
    assert!(!rows.is_empty() && rows.iter().all(|c| c["bytes"].as_u64().unwrap() <= LAVAPIPE_HEAP));
}

#[test]
fn a_budget_above_the_device_cannot_raise_its_limit() {
    on_gpu(Some(8 << 30), |gpu| {
        let budget = gpu.ledger().budget.expect("the ledger always has a budget");
        assert_eq!(budget.bytes, LAVAPIPE_HEAP, "--budget 8GiB is lowered to the heap");
        assert!(budget.describe().contains("heap 0"));
    });
    on_gpu(Some(MIB_256), |gpu| {
        assert_eq!(gpu.ledger().budget, Some(Budget::flag(MIB_256)), "a lower --budget wins");
    });
}

#[test]
fn a_storage_buffer_past_the_devices_range_is_refused_by_name_before_anything_is_allocated() {
    // Every storage buffer is bound whole, and one binding spans at most
    // maxStorageBufferRange (128 MiB on lavapipe): past it the shader would read what the
    // driver clipped. The buffer and its estimate are refused in one line, by name.
    use lightwave::gpu::{vk, Buffer, BufferDesc, MemoryLocation};
    let _large = large();
    on_gpu(None, |gpu| {
        let range = u64::from(gpu.limits().max_storage_buffer_range);
        let desc = |size| BufferDesc {
            name: "cut lists",
            kind: MemoryKind::PerVertexBuffer,
            size,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER,
            location: MemoryLocation::GpuOnly,
        };
        for refused in [
            match Buffer::new(gpu, &desc(range + 4)) {
                Ok(_) => panic!("one word past the range is refused"),
                Err(e) => e,
            },
            Buffer::query_requirements(gpu, &desc(range + 4)).expect_err("and so is its estimate"),
        ] {
            let message = refused.to_string();
            assert!(
                message.contains("'cut lists'") && message.contains("maxStorageBufferRange"),
                "{message}"
            );
            assert!(!message.contains('\n'), "one line: {message}");
        }
        assert_eq!(gpu.ledger().allocations.len(), 0, "nothing was allocated for the refused buffer");
        let at_range = Buffer::new(gpu, &desc(range)).expect("a buffer of exactly the range is made");
        drop(at_range);
    });
}

#[test]
fn a_cut_whose_lists_pass_the_storage_range_is_refused_and_the_full_gather_is_not() {
    // Cornell refined past 700k vertices: the cut lists take about 200 B a vertex at
    // 6,485 VPLs, past lavapipe's 128 MiB; the full gather's buffers stay under it.
    use lightwave::lightwave::settings::GatherMethod;
    const EDGE: f32 = 0.009;
    let mut scene = cornell();
    let (mesh, objects, _) =
        lightwave::scene::refine::refine(&scene.mesh, &scene.objects, EDGE).expect("refine");
    (scene.mesh, scene.objects) = (mesh, objects);
    let vertices = scene.mesh.vertex_count();
    assert!(vertices > 700_000, "{vertices} vertices");
    let _large = large();
    on_gpu(None, |gpu| {
        let range = gpu.limits().max_storage_buffer_range;
        let settings = |gather| RenderSettings {
            width: 64,
            height: 36,
            sm_ratio: 1.0,
            mode: Mode::IndirectNoShadows,
            gather,
            ..Default::default()
        };
        let mut estimator = Estimator::new(gpu, &scene);
        let cut = estimator.estimate(&settings(GatherMethod::Cut));
        if range >= 1 << 30 {
            return; // a device whose range holds the lists: nothing to refuse
        }
        let message = cut.expect_err("the cut's lists do not fit one binding").to_string();
        assert!(message.contains("'cut lists'") && message.contains("--gather full"), "{message}");
        estimator.estimate(&settings(GatherMethod::Full)).expect("the full gather fits");
    });
}

#[test]
fn a_suggestion_keeps_the_wave_and_near_field_it_was_asked_with() {
    // The surface wave's near field has buffers of its own (136 B a vertex per frame in
    // flight: 16 MiB on cornell-dense), which --near-field off and the volume wave leave
    // out of the estimate. A suggestion's flags must select what was estimated: without
    // the wave or the near field, they would select those buffers too, and not fit.
    let screen = ["--scene", "cornell-dense", "--width", "320", "--height", "180", "--budget", "40MiB"];
    for asked in [["--near-field", "off"], ["--wave", "volume"]] {
        let mut args = vec!["memory", "--json"];
        args.extend(screen.iter().chain(&asked));
        let (code, stdout, stderr) = lightwave(&args);
        assert_eq!(code, 2, "{asked:?} is refused at 40 MiB: {stderr}");
        let refusal = json(&stdout);
        let suggestions = refusal["suggestions"].as_array().expect("suggestions");
        assert!(!suggestions.is_empty(), "{asked:?}");
        for s in suggestions {
            let flags = s["flags"].as_str().expect("flags");
            let mut args = vec!["memory", "--json"];
            args.extend(screen.iter().copied().chain(flags.split_whitespace()));
            let (code, stdout, stderr) = lightwave(&args);
            assert_eq!(code, 0, "{asked:?}: `{flags}` was said to fit: {stderr}");
            // What the flags build, in the driver's own figures, is what was promised.
            assert_eq!(json(&stdout)["total_bytes"], s["bytes"], "{asked:?}: `{flags}`");
        }
    }
}

#[test]
fn the_plans_integrated_row_is_for_the_steps_asked() {
    // With the cut gather, integrated's cut lists hold a count per cluster, (S + 2)·10 of
    // them, in every tile of 128 vertices: S = 64 takes some 2.5 MB more than S = 2 on
    // cornell-dense. The plan's row must be S = 64's own memory, not S = 2's.
    use lightwave::lightwave::settings::GatherMethod;
    let scene = builtin("cornell-dense").expect("dense scene");
    let base = RenderSettings {
        mode: Mode::Integrated,
        steps: 64,
        gather: GatherMethod::Cut,
        width: 320,
        height: 180,
        ..Default::default()
    };
    on_gpu(None, |gpu| {
        let proposed = budget::plan(&mut Estimator::new(gpu, &scene), &base, MIB_256).expect("a plan");
        let row = proposed.iter().find(|c| c.mode == Mode::Integrated).expect("an integrated row");
        assert_eq!((row.steps, row.indirect_shadows), (Some(64), (64 + 2) * 10));
        let asked = RenderSettings { sm_ratio: row.sm_ratio, ..base.clone() };
        let renderer = Renderer::new(gpu, scene.clone(), asked).expect("renderer");
        assert_eq!(gpu.ledger().total_bytes, row.bytes, "the row's memory is the ledger's");
        drop(renderer);
    });
}

#[test]
fn the_plan_of_a_large_screen_is_not_refused_for_a_ratio_it_does_not_use() {
    // At 8192x4096 the default --sm-ratio 3 gives maps past lavapipe's 16384 texels, but
    // the plan tries every ratio: it lists those within the device's limit and the heap.
    let (code, stdout, stderr) =
        lightwave(&["memory", "--plan", "--json", "--width", "8192", "--height", "4096"]);
    assert_eq!(code, 0, "{stderr}");
    let plan = json(&stdout);
    let rows = plan["configurations"].as_array().expect("configurations");
    assert!(!rows.is_empty(), "{plan}");
    let largest = on_gpu(None, |gpu| u64::from(gpu.limits().max_image_dimension2_d));
    for c in rows {
        let ratio = c["sm_ratio"].as_f64().unwrap();
        let side = |key: &str| c[key].as_u64().unwrap();
        // The map is the screen times the ratio, within the device's largest image.
        assert_eq!(side("shadow_map_width"), (8192.0 * ratio).round() as u64, "{c}");
        assert!(side("shadow_map_width") <= largest && side("shadow_map_height") <= largest, "{c}");
        assert!(c["peak_bytes"].as_u64().unwrap() <= LAVAPIPE_HEAP, "{c}");
    }
}

#[test]
fn a_reference_frames_upload_is_in_the_estimates_peak() {
    // The reference mode uploads its CPU irradiance every frame through a staging buffer;
    // past 4 MiB (262,144 vertices) that is a dedicated allocation, which the peak the
    // budget is checked against must hold. Cornell refined to 471k vertices, a wave of
    // a few VPLs so that the CPU's ray casts stay short.
    let mut scene = cornell();
    let (mesh, objects, _) =
        lightwave::scene::refine::refine(&scene.mesh, &scene.objects, 0.014).expect("refine");
    (scene.mesh, scene.objects) = (mesh, objects);
    assert!(scene.mesh.vertex_count() * 16 > 4 << 20, "the upload is dedicated");
    let settings = RenderSettings {
        width: 64,
        height: 36,
        sm_ratio: 1.0,
        mode: Mode::Reference,
        angle: 45,
        vpls_per_ray: 1,
        ..Default::default()
    };
    let _large = large();
    on_gpu(None, |gpu| {
        let estimate = Estimator::new(gpu, &scene).estimate(&settings).expect("estimate");
        let mut renderer = Renderer::new(gpu, scene.clone(), settings.clone()).expect("renderer");
        renderer.render().expect("a reference frame");
        let held = gpu.ledger();
        assert_eq!(held.peak_bytes, estimate.peak_bytes, "the frame's upload is the peak");
        assert_eq!(held.total_bytes, estimate.bytes, "and is freed after it");
        drop(renderer);
    });
}

#[test]
fn the_estimate_refuses_what_the_devices_largest_allocation_cannot_hold_as_the_ledger_does() {
    // A device whose largest allocation is 16 MiB (lavapipe's is its 2 GiB heap, so the
    // test lowers it): a 3840x2160 depth map (33 MB) is refused by the estimate, by name,
    // with the message the ledger gives when the renderer tries; maps of 1280x720 fit.
    use lightwave::gpu::AllocationLimits;
    let scene = cornell();
    let settings = |sm_ratio| RenderSettings { width: 1280, height: 720, sm_ratio, ..Default::default() };
    let _large = large();
    on_gpu(None, |gpu| {
        let limits = gpu.allocation_limits().expect("the device's limits");
        gpu.limit_allocations(AllocationLimits { max_size: 16 << 20, ..limits });
        let estimated =
            Estimator::new(gpu, &scene).estimate(&settings(3.0)).expect_err("the map is too large");
        let built = match Renderer::new(gpu, scene.clone(), settings(3.0)) {
            Ok(_) => panic!("the ledger refuses the map too"),
            Err(e) => e.to_string(),
        };
        let message = estimated.to_string();
        assert!(
            message.contains("'direct shadow map'") && message.contains("maxMemoryAllocationSize"),
            "{message}"
        );
        assert_eq!(message, built, "the estimate refuses as the ledger does");
        Estimator::new(gpu, &scene).estimate(&settings(1.0)).expect("maps of the screen's size fit");
        gpu.limit_allocations(limits);
    });
}
