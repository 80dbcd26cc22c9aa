//! The cut gather (`--gather cut`) on the GPU against its CPU oracle
//! (`light_tree::gather_cut_tiles`: the same coarse estimates, sub-blocks and cut per
//! tile of consecutive vertices, over the same light forest), for both schedules of the
//! shader, both waves, and clustered visibility; then against the full gather, which it
//! approximates: within 2% per vertex, and no visible seam (FLIP).
//!
//! The oracle follows the shader step for step, but a bound within rounding of its
//! threshold can be split on one side and accepted on the other. Such a vertex's two
//! cuts are both valid and differ by at most the clusters' error bounds, so the test
//! holds 99% of the vertices to 1e-3 and every vertex to a few times the cut's error.
mod common;

use common::with_renderer;
use glam::Vec3;
use lightwave::lightwave::light_tree::{gather_cut_tiles, relative_rmse, Receiver, CUT_TILE};
use lightwave::lightwave::renderer::Renderer;
use lightwave::lightwave::settings::{
    GatherMethod, GatherSchedule, Mode, NearField, RenderSettings, Visibility, Wave,
};
use lightwave::lightwave::visibility::{cluster_answers, ShadowTests};
use lightwave::scene::builtin;
use lightwave::truth::flip;

/// Vertices held to 1e-3 of the oracle (the rest, where a decision tipped, to 8% of
/// their light).
const EXACT_SHARE: f64 = 0.99;
const TIPPED_TOLERANCE: f32 = 0.08;

fn settings(wave: Wave, gather_schedule: GatherSchedule) -> RenderSettings {
    RenderSettings {
        width: 160,
        height: 90,
        sm_ratio: 1.0,
        mode: Mode::IndirectNoShadows,
        wave,
        near_field: NearField::Off,
        gather: GatherMethod::Cut,
        gather_schedule,
        ..Default::default()
    }
}

/// The GPU's irradiance and evaluation counts, and the oracle's, for `settings`, with
/// `visibility` giving each vertex's per-cluster factors (all 1 for global visibility).
fn gpu_and_oracle(
    settings: RenderSettings,
    visibility: impl Fn(&Renderer, usize) -> Vec<f32>,
) -> (Vec<Vec3>, Vec<f32>, Vec<Vec3>, Vec<f32>) {
    with_renderer(builtin("cornell").unwrap(), settings, |r| {
        r.render().expect("frame");
        let irradiance = r.read_irradiance().expect("irradiance");
        let evaluations = r.read_gather_evaluations().expect("evaluations");
        let tiles = r.read_gather_tiles().expect("tiles");
        assert!(
            tiles.iter().enumerate().all(|(v, &t)| t as usize == v / CUT_TILE),
            "each vertex's cut comes from its tile of {CUT_TILE}"
        );
        let (p, n) = (r.scene.world_positions(), r.scene.world_normals());
        let factors: Vec<Vec<f32>> = (0..p.len()).map(|v| visibility(r, v)).collect();
        let receivers: Vec<Receiver> =
            (0..p.len()).map(|v| Receiver { x: p[v], n: n[v], visibility: &factors[v] }).collect();
        let tree = r.light_tree();
        assert!(
            tree.roots >= 1 && tree.nodes.len() < 2 * r.vpls().len(),
            "a forest of {} nodes",
            tree.nodes.len()
        );
        let oracle = gather_cut_tiles(&receivers, tree, r.falloff, r.settings.cut_error);
        let global = r.read_visibility().expect("visibility");
        // With global visibility V_ind multiplies after the cut, as in the shader.
        let scale = |v: usize| if r.settings.visibility == Visibility::Global { global[v].0 } else { 1.0 };
        let cpu: Vec<Vec3> = oracle.iter().enumerate().map(|(v, c)| c.irradiance * scale(v)).collect();
        (irradiance, evaluations, cpu, oracle.iter().map(|c| c.evaluations).collect())
    })
}

/// Asserts the GPU's cut is the oracle's: irradiance, and evaluations unless `counts`
/// is `None` (where the oracle had to guess ambiguous tests, a neighbour's other
/// reading can change the group's cut without changing the light).
fn assert_matches(gpu: &[Vec3], cpu: &[Vec3], counts: Option<(&[f32], &[f32])>, what: &str) {
    let max = cpu.iter().map(|c| c.max_element()).fold(0.0, f32::max);
    let floor = 1e-6 * max;
    let (mut exact, mut worst) = (0usize, 0.0f32);
    for (v, (g, c)) in gpu.iter().zip(cpu).enumerate() {
        let err = (*g - *c).abs().max_element();
        // A tile's share of its bounds is a division, which may round differently.
        let same_cut = counts.is_none_or(|(g, c)| (g[v] - c[v]).abs() <= 1e-4 * c[v].max(1.0));
        if err <= 1e-3 * c.max_element() + floor && same_cut {
            exact += 1;
        }
        let relative = (err - floor).max(0.0) / c.max_element().max(floor);
        worst = worst.max(relative);
        assert!(relative <= TIPPED_TOLERANCE, "{what}: vertex {v}: GPU {g} vs oracle {c}");
    }
    let share = exact as f64 / gpu.len() as f64;
    println!(
        "{what}: {:.2}% of vertices match the oracle exactly, the worst {worst:.3} relative",
        100.0 * share
    );
    assert!(share >= EXACT_SHARE, "{what}: only {:.2}% of the vertices match", 100.0 * share);
}

#[test]
fn both_schedules_take_the_oracles_cut_on_both_waves() {
    for schedule in [GatherSchedule::Blocked, GatherSchedule::Tiled] {
        for wave in [Wave::Volume, Wave::Surface] {
            let (gpu, ge, cpu, ce) = gpu_and_oracle(settings(wave, schedule), |_, _| vec![1.0]);
            assert_matches(&gpu, &cpu, Some((&ge, &ce)), &format!("{schedule:?}, {wave:?}"));
        }
    }
}

/// Each cluster's visibility factors at vertex v as the CPU reads the GPU's maps: the
/// lower (`upper` false) or upper ends of their bounds, which differ only where a test
/// is ambiguous.
fn cluster_factors(r: &Renderer, v: usize, upper: bool) -> Vec<f32> {
    let depths = r.read_indirect_shadow_maps().unwrap();
    let maps = common::depth_maps(r, &depths);
    let (p, n) = (r.scene.world_positions()[v], r.scene.world_normals()[v]);
    let clusters = r.clusters().expect("clustered");
    let bounds =
        cluster_answers(&ShadowTests::Accurate(&maps), clusters, (p, n), r.falloff, r.settings.outside_map);
    bounds.iter().map(|&(lo, hi)| if upper { hi } else { lo }).collect()
}

#[test]
fn clustered_visibility_weighs_each_clusters_tree_by_its_test() {
    let s = RenderSettings {
        mode: Mode::Accurate,
        indirect_shadow_maps: 4,
        visibility: Visibility::Clustered,
        ..settings(Wave::Volume, GatherSchedule::Auto)
    };
    // The oracle with every ambiguous test read both ways: the GPU answers one of them.
    let (gpu, _, lo, _) = gpu_and_oracle(s.clone(), |r, v| cluster_factors(r, v, false));
    let (_, _, hi, _) = gpu_and_oracle(s, |r, v| cluster_factors(r, v, true));
    let distance = |a: Vec3, b: Vec3| (a - b).abs().max_element();
    let nearer: Vec<Vec3> = gpu
        .iter()
        .enumerate()
        .map(|(v, &g)| if distance(g, lo[v]) <= distance(g, hi[v]) { lo[v] } else { hi[v] })
        .collect();
    assert_matches(&gpu, &nearer, None, "clustered accurate N = 4");
}

#[test]
fn the_cut_is_within_two_percent_of_the_full_gather_and_shows_no_seam() {
    let render = |gather| {
        let s = RenderSettings {
            width: 320,
            height: 180,
            gather,
            ..settings(Wave::Volume, GatherSchedule::Auto)
        };
        with_renderer(builtin("cornell").unwrap(), s, |r| {
            r.render().expect("frame");
            (r.read_irradiance().expect("irradiance"), r.read_color())
        })
    };
    let (full, full_picture) = render(GatherMethod::Full);
    let (cut, cut_picture) = render(GatherMethod::Cut);
    let rel_rmse = relative_rmse(&cut, &full);
    println!("cut against full: per-vertex relative RMSE {rel_rmse:.4}");
    assert!(rel_rmse <= 0.02, "relative RMSE {rel_rmse:.4}");
    let score = flip::mean(&flip::flip_map(&full_picture, &cut_picture, flip::default_pixels_per_degree()));
    println!("cut against full: FLIP {score:.4}");
    assert!(score <= 0.02, "FLIP {score:.4}: a visible difference");
}

#[test]
fn a_cut_allowed_no_error_is_the_full_gather_even_where_it_does_not_fit_its_list() {
    // 162,005 VPLs (a = 1°) and a cut error of 1e-6: every node in front of a tile is
    // split down to its leaves, more than a tile's 65,536 words hold in most tiles (or
    // than what the tiles before it left of the packed lists), which then read the list
    // of every leaf, in three ranges (lavapipe's loop limit). Either way the sum is every
    // VPL's, and the frame's report counts those tiles.
    let s = RenderSettings { angle: 1, cut_error: 1e-6, ..settings(Wave::Volume, GatherSchedule::Auto) };
    let render = |gather| {
        with_renderer(builtin("cornell").unwrap(), RenderSettings { gather, ..s.clone() }, |r| {
            let report = r.render().expect("frame");
            let irradiance = r.read_irradiance().expect("irradiance");
            (irradiance, r.read_gather_evaluations().expect("evaluations"), report.cut_fallback_tiles)
        })
    };
    let (full, _, none) = render(GatherMethod::Full);
    assert_eq!(none, 0, "the full gather has no cut lists");
    let (cut, evaluations, fallbacks) = render(GatherMethod::Cut);
    let vpls = lightwave::lightwave::vpl::vpl_count(1, s.vpls_per_ray) as f32;
    let every = evaluations.chunks(CUT_TILE).filter(|tile| tile.iter().all(|&e| e >= vpls)).count();
    assert!(every >= 1, "no tile read every leaf: none overflowed");
    assert_eq!(fallbacks, every, "the tiles the report counts are the tiles that read every leaf");
    let max = full.iter().map(|f| f.max_element()).fold(0.0, f32::max);
    for (v, (c, f)) in cut.iter().zip(&full).enumerate() {
        let err = (*c - *f).abs().max_element();
        assert!(err <= 1e-3 * f.max_element() + 1e-6 * max, "vertex {v}: cut {c} vs full {f}");
    }
}
