//! Indirect shadows: the GPU's per-vertex V_ind against the CPU reference of both
//! estimators on the *same* shadow maps (read back), the test counts, and geometry.
mod common;

use common::lightwave;

use common::{depth_maps, with_renderer};
use glam::Vec3;
use lightwave::lightwave::renderer::Renderer;
use lightwave::lightwave::settings::{Mode, OutsideMap, RenderSettings, Wave};
use lightwave::lightwave::visibility::{accurate_visibility, Integrated, ShadowTests, VisibilityBounds};
use lightwave::scene::{builtin, raycast};

fn small(mode: Mode, maps: u32, steps: u32) -> RenderSettings {
    // 240×135 maps: small enough for lavapipe, large enough to resolve the boxes' shadows.
    RenderSettings {
        width: 240,
        height: 135,
        sm_ratio: 1.0,
        mode,
        indirect_shadow_maps: maps,
        steps,
        ..Default::default()
    }
}

/// [`small`] with the thesis's volume wave.
fn small_volume(mode: Mode, maps: u32, steps: u32) -> RenderSettings {
    RenderSettings { wave: Wave::Volume, ..small(mode, maps, steps) }
}

/// GPU V_ind per vertex and the CPU's bounds for each, from the maps the GPU rendered.
fn gpu_and_cpu(r: &mut Renderer) -> (Vec<(f32, u32)>, Vec<VisibilityBounds>) {
    r.render().unwrap();
    let gpu = r.read_visibility().unwrap();
    let depths = r.read_indirect_shadow_maps().unwrap();
    let maps = depth_maps(r, &depths);
    let (positions, normals) = (r.scene.world_positions(), r.scene.world_normals());
    let (steps, rule) = (r.settings.steps, r.settings.outside_map);
    let cpu = positions
        .iter()
        .zip(&normals)
        .map(|(&x, &n)| match r.settings.mode {
            Mode::Accurate => accurate_visibility(&maps, x, n, rule),
            _ => Integrated { maps: &maps, eyes: r.step_eyes(), steps }.visibility((x, n), r.falloff, rule),
        })
        .collect();
    (gpu, cpu)
}

fn check_against_reference(mode: Mode, maps: u32, steps: u32, expected_tests: u32) {
    for wave in [Wave::Surface, Wave::Volume] {
        check_wave_against_reference(wave, mode, maps, steps, expected_tests);
    }
}

fn check_wave_against_reference(wave: Wave, mode: Mode, maps: u32, steps: u32, expected_tests: u32) {
    let settings = RenderSettings { wave, ..small(mode, maps, steps) };
    let (gpu, cpu) = with_renderer(builtin("cornell").unwrap(), settings, gpu_and_cpu);
    let mut ambiguous_tests = 0.0;
    for (v, ((g, tests), c)) in gpu.iter().zip(&cpu).enumerate() {
        assert_eq!(*tests, expected_tests, "vertex {v}: number of depth tests");
        assert_eq!(c.tests, expected_tests);
        // Exact, except for tests within f32 rounding of a texel edge or of the stored
        // depth, where either answer is right: the CPU gives the range they allow. The
        // integrated mean is weighted, and the GPU sums its weights in f32.
        assert!(
            c.contains_within(*g, 1e-4),
            "{wave:?} {mode:?} maps {maps} steps {steps}: vertex {v} GPU {g}, CPU [{}, {}]",
            c.min,
            c.max
        );
        ambiguous_tests += (c.max - c.min) * c.tests as f32;
    }
    // The check above is only as sharp as the ambiguous tests are few.
    let all_tests = (gpu.len() as u32 * expected_tests) as f32;
    // Tests on the very surface a map sees (a wall edge-on to it, where the normal offset
    // changes no depth) are ambiguous by nature; they stay a small minority.
    assert!(
        ambiguous_tests < 0.05 * all_tests,
        "{wave:?}: {ambiguous_tests} of {all_tests} tests were ambiguous"
    );
    assert!(gpu.iter().any(|g| g.0 < 1.0), "{wave:?}: some vertex is in an indirect shadow");
}

#[test]
fn accurate_matches_the_cpu_reference_for_1_5_and_20_maps() {
    for n in [1, 5, 20] {
        check_against_reference(Mode::Accurate, n, 0, n);
    }
}

#[test]
fn integrated_matches_the_cpu_reference_for_0_2_and_10_steps() {
    for s in [0, 2, 10] {
        check_against_reference(Mode::Integrated, 0, s, (s + 2) * 10);
    }
}

#[test]
fn v_ind_estimates_the_fraction_of_covering_vpls_that_see_a_receiver() {
    // Ground truth by ray casting: for each floor vertex, the fraction f of the casting
    // VPLs whose map covers it (by projection alone) that it really sees. V_ind is the
    // maps' estimate of exactly that, so it must follow f: receivers hidden from every
    // caster (the boxes' bases) get 0, the most open ones about their f, and the error
    // is small on average; shadow-map resolution keeps it from being exact at edges.
    let scene = builtin("cornell").unwrap();
    // Maps of 720×405: a texel (and so the normal offset) stays near a centimetre here.
    // Under the left-out rule V_ind estimates exactly f (the lit rule would add the
    // maps that do not cover the vertex, as lit).
    let settings = RenderSettings {
        sm_ratio: 3.0,
        outside_map: OutsideMap::LeftOut,
        ..small_volume(Mode::Accurate, 20, 0)
    };
    let (gpu, casters, projections, positions) = with_renderer(scene.clone(), settings, |r| {
        r.render().unwrap();
        let ind = r.indirect_maps();
        let casters: Vec<Vec3> = ind.vpl_indices.iter().map(|&i| r.vpls()[i].position()).collect();
        (r.read_visibility().unwrap(), casters, ind.projections.clone(), r.scene.world_positions())
    });
    let covers = |i: usize, p: Vec3| {
        let clip = projections[i].view_proj() * p.extend(1.0);
        let uv = projections[i].project(p);
        clip.w > 0.0 && (0.0..1.0).contains(&uv.x) && (0.0..1.0).contains(&uv.y)
    };
    let seen_by = |p: Vec3| -> Vec<bool> {
        (0..casters.len())
            .map(|i| covers(i, p) && !raycast::occluded(&scene.mesh, p, casters[i], 2e-3))
            .collect()
    };
    // Away from the walls and from shadow edges (the same casters see the points 6 cm
    // around), a map texel's answer is the answer for the vertex itself.
    let stable = |p: Vec3| {
        let here = seen_by(p);
        let around = [Vec3::X, -Vec3::X, Vec3::Z, -Vec3::Z].map(|d| seen_by(p + d * 0.06));
        p.x.abs() < 0.9 && p.z.abs() < 0.9 && around.iter().all(|a| *a == here)
    };
    let mut floor = common::object_vertices(&scene, "floor");
    floor.dedup_by_key(|v| positions[*v as usize].to_array().map(f32::to_bits)); // quads repeat corners
    let pairs: Vec<(f32, f32)> = floor
        .iter()
        .filter_map(|&v| {
            let p = positions[v as usize] + Vec3::Y * 2e-3;
            let covering = (0..casters.len()).filter(|&i| covers(i, p)).count();
            let seen = seen_by(p).iter().filter(|&&s| s).count();
            (covering > 0 && stable(p)).then(|| (seen as f32 / covering as f32, gpu[v as usize].0))
        })
        .collect();
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len().max(1) as f32;
    let hidden: Vec<f32> = pairs.iter().filter(|p| p.0 == 0.0).map(|p| p.1).collect();
    // The most open receivers still miss the casters behind the walls (outside the
    // room, every map of theirs covers the whole room, and the walls block them).
    let f_max = pairs.iter().map(|p| p.0).fold(0.0, f32::max);
    let open: Vec<f32> = pairs.iter().filter(|p| p.0 >= f_max - 1e-6).map(|p| p.1).collect();
    let error = mean(&pairs.iter().map(|p| (p.1 - p.0).abs()).collect::<Vec<_>>());
    assert!(
        f_max > 0.5 && hidden.len() >= 5 && open.len() >= 5,
        "{} hidden, {} open: the scene must discriminate",
        hidden.len(),
        open.len()
    );
    assert!(mean(&hidden) < 0.1, "hidden receivers: mean V_ind {}", mean(&hidden));
    assert!((mean(&open) - f_max).abs() < 0.1, "open receivers: f {f_max}, mean V_ind {}", mean(&open));
    println!(
        "mean |V_ind - f| = {error} over {} floor vertices; hidden {}, open {}",
        pairs.len(),
        mean(&hidden),
        mean(&open)
    );
    assert!(error < 0.1, "mean |V_ind - f| = {error} over {} floor vertices", pairs.len());
}

#[test]
fn without_indirect_shadows_every_vertex_is_fully_visible() {
    let gpu = with_renderer(builtin("cornell").unwrap(), small(Mode::IndirectNoShadows, 0, 0), |r| {
        r.render().unwrap();
        r.read_visibility().unwrap()
    });
    assert!(gpu.iter().all(|&(v, tests)| v == 1.0 && tests == 0));
}

#[test]
fn json_reports_120_shadows_for_10_steps_and_21_maps_for_accurate() {
    let out = std::env::temp_dir().join(format!("lw-shadows-{}.png", std::process::id()));
    let o = out.display().to_string();
    let small = ["--width", "64", "--height", "36", "--validate", "--json", "--out", &o];
    let (code, stdout, stderr) =
        lightwave(&[&["render", "--mode", "integrated", "--steps", "10"], &small[..]].concat());
    assert_eq!(code, 0, "{stderr}");
    let j: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(j["num_indirect_shadows"], 120);
    assert_eq!(j["indirect_shadow_maps"], 5);
    assert_eq!(j["shadow_maps"]["count"], 6);
    assert_eq!(j["validation"]["errors"], 0);
    let (code, stdout, stderr) = lightwave(&[&["render", "--mode", "accurate"], &small[..]].concat());
    assert_eq!(code, 0, "{stderr}");
    let j: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(
        (j["num_indirect_shadows"].as_u64(), j["shadow_maps"]["count"].as_u64()),
        (Some(20), Some(21))
    );
    let passes: Vec<&str> =
        j["gpu_ms"].as_array().unwrap().iter().map(|p| p["pass"].as_str().unwrap()).collect();
    assert_eq!(passes, ["direct_shadow_map", "indirect_shadow_maps", "gather", "final", "readback"]);
    let map_bytes: u64 = j["allocations"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["kind"] == "shadow-map")
        .map(|a| a["bytes"].as_u64().unwrap())
        .sum();
    assert_eq!(j["shadow_maps"]["bytes"].as_u64(), Some(map_bytes));
    let _ = std::fs::remove_file(out);
}

#[test]
fn out_of_range_or_misplaced_shadow_flags_are_refused() {
    for (args, needle) in [
        (vec!["--mode", "accurate", "--indirect-shadow-maps", "65"], "--indirect-shadow-maps 65"),
        (vec!["--mode", "integrated", "--steps", "65"], "--steps 65"),
        (vec!["--mode", "accurate", "--steps", "4"], "--steps applies to --mode integrated"),
        (vec!["--mode", "integrated", "--indirect-shadow-maps", "4"], "--indirect-shadow-maps applies"),
    ] {
        let (code, _, stderr) = lightwave(&[&["render", "--out", "/tmp/never.png"], &args[..]].concat());
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
}

#[test]
fn the_compare_grid_is_darker_under_the_boxes_with_indirect_shadows() {
    let out = std::env::temp_dir().join(format!("lw-grid-{}.png", std::process::id()));
    let o = out.display().to_string();
    let (code, stdout, stderr) = lightwave(&[
        "render",
        "--compare",
        "--json",
        "--validate",
        "--width",
        "160",
        "--height",
        "90",
        "--sm-ratio",
        "1",
        "--out",
        &o,
    ]);
    assert_eq!(code, 0, "{stderr}");
    let reports: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let modes: Vec<&str> = reports.as_array().unwrap().iter().map(|r| r["mode"].as_str().unwrap()).collect();
    assert_eq!(modes, ["direct", "indirect-no-shadows", "accurate", "integrated"]);
    let grid = image::open(&out).unwrap().to_rgb8();
    assert_eq!(grid.width(), 320);
    // Each panel is 160×90 under a label band; compare the same pixel regions across the
    // panels: the floor and the back wall where the tall box hides them from the spot,
    // lit only indirectly.
    let band = (grid.height() - 180) / 2;
    let region_mean = |panel: u32, (xs, ys): (std::ops::Range<u32>, std::ops::Range<u32>)| {
        let (ox, oy) = ((panel % 2) * 160, (panel / 2) * (90 + band) + band);
        let pixels = (xs.len() * ys.len()) as f64;
        let sum: f64 = ys
            .flat_map(|y| xs.clone().map(move |x| (x, y)))
            .map(|(x, y)| grid.get_pixel(ox + x, oy + y)[1] as f64)
            .sum();
        sum / pixels
    };
    let (floor, wall) = ((50..66, 72..84), (54..62, 18..34));
    assert_eq!(region_mean(0, wall.clone()), 0.0, "the wall region is in the spot's shadow");
    let [no_shadows, accurate, integrated] = [1, 2, 3].map(|p| region_mean(p, wall.clone()));
    assert!(accurate < no_shadows && integrated < no_shadows, "wall: {no_shadows} {accurate} {integrated}");
    // On the floor only accurate can darken: the surface wave's five integrated VPLs lie in
    // the floor's own plane and send it no light, so their tests weigh nothing there.
    let [no_shadows, accurate] = [1, 2].map(|p| region_mean(p, floor.clone()));
    assert!(accurate < no_shadows, "floor: {no_shadows} {accurate}");
    let _ = std::fs::remove_file(out);
}

/// The clustered estimator on the GPU against its CPU reference on the same maps:
/// per vertex and channel, inside the reference's bounds (which differ only where a
/// test is ambiguous) up to 1e-3 relative plus a floor of 1e-6 of the maximum (f32 sums).
fn clustered_matches_reference(wave: Wave, mode: Mode, maps: u32, steps: u32) {
    use lightwave::lightwave::settings::Visibility;
    let settings = RenderSettings { visibility: Visibility::Clustered, wave, ..small(mode, maps, steps) };
    let (gpu, bounds) = with_renderer(builtin("cornell").unwrap(), settings, |r| {
        r.render().unwrap();
        let gpu = r.read_irradiance().unwrap();
        let depths = r.read_indirect_shadow_maps().unwrap();
        let maps = depth_maps(r, &depths);
        let clusters = r.clusters().expect("clustered visibility groups the VPLs").clone();
        let tests = match mode {
            Mode::Accurate => ShadowTests::Accurate(&maps),
            _ => ShadowTests::Integrated(Integrated { maps: &maps, eyes: r.step_eyes(), steps }),
        };
        let (p, n) = (r.scene.world_positions(), r.scene.world_normals());
        // The near field (surface wave) adds to every vertex whatever V_ind says.
        let near = common::near_field_bounds(r);
        let bounds: Vec<(Vec3, Vec3)> = p
            .iter()
            .zip(&n)
            .zip(near)
            .map(|((&x, &n), (near_lo, near_hi))| {
                let (lo, hi) = lightwave::lightwave::visibility::clustered_irradiance(
                    &tests,
                    &clusters,
                    r.vpls(),
                    (x, n),
                    r.falloff,
                    r.settings.outside_map,
                );
                (lo + near_lo, hi + near_hi)
            })
            .collect();
        (gpu, bounds)
    });
    let max = bounds.iter().map(|b| b.1.max_element()).fold(0.0, f32::max);
    let (mut loose, mut outside) = (0, 0);
    for (v, (g, (lo, hi))) in gpu.iter().zip(&bounds).enumerate() {
        for c in 0..3 {
            let slack = 1e-3 * hi[c] + 1e-6 * max;
            outside += (g[c] < lo[c] - slack || g[c] > hi[c] + slack) as usize;
            if outside == 1 && (g[c] < lo[c] - slack || g[c] > hi[c] + slack) {
                println!("vertex {v} channel {c}: GPU {} CPU [{}, {}]", g[c], lo[c], hi[c]);
            }
        }
        loose += ((*hi - *lo).max_element() > 1e-3 * max) as usize;
    }
    assert_eq!(outside, 0, "{mode:?}: {outside} channels outside the CPU reference's bounds");
    // A cluster whose one test is ambiguous (a surface edge-on to its map) loosens its
    // vertex's bounds to [0, its part]; such vertices must stay a minority for the check
    // above to mean something.
    // Surface VPLs lie on the floor, which is edge-on to their own maps: more of its
    // vertices are ambiguous (their light from those VPLs is nil anyway: n·d = 0).
    let minority = match wave {
        Wave::Volume => gpu.len() / 10,
        Wave::Surface => gpu.len() / 5,
    };
    assert!(loose < minority, "{wave:?}: {loose} of {} vertices have loose bounds", gpu.len());
}

#[test]
fn clustered_visibility_matches_its_cpu_reference() {
    for wave in [Wave::Surface, Wave::Volume] {
        clustered_matches_reference(wave, Mode::Accurate, 5, 0);
        clustered_matches_reference(wave, Mode::Integrated, 0, 2);
    }
}

#[test]
fn more_maps_than_lit_vpls_leaves_the_spare_maps_valid() {
    // angle 90, K = 1: 5 VPLs, of which only the pole carries light (the four rim rays
    // lie outside the spot's cone). Asking for 5 maps aims 1; the other 4 are cleared,
    // never left in an undefined layout the shaders could bind (validation would say).
    let settings = RenderSettings { angle: 90, vpls_per_ray: 1, ..small(Mode::Accurate, 5, 0) };
    let (aimed, tests) = with_renderer(builtin("cornell").unwrap(), settings, |r| {
        r.render().unwrap();
        (r.indirect_maps().projections.len(), r.read_visibility().unwrap()[0].1)
    });
    assert_eq!(aimed, 1);
    assert_eq!(tests, 1, "only the aimed map is tested");
}

#[test]
fn a_lit_floor_with_no_occluder_is_lit_at_every_step() {
    // The Cornell box's floor alone under its light, seen by the thesis's five VPLs from
    // above: nothing can shadow it, so every answered test, however far along its pair's
    // segment the in-between eye is, must find the floor lit. Before the receiver-plane
    // depth, a lookup shifted across a sloping depth image shadowed the floor itself.
    let mut scene = builtin("cornell").unwrap();
    let floor = scene.object("floor").unwrap().clone();
    scene.mesh.positions.truncate(floor.vertex_count);
    scene.mesh.normals.truncate(floor.vertex_count);
    scene.mesh.albedo.truncate(floor.vertex_count);
    scene.mesh.indices.truncate(3 * floor.triangle_count);
    scene.objects = vec![floor];
    for steps in [0, 2, 6, 10] {
        let settings =
            RenderSettings { outside_map: OutsideMap::LeftOut, ..small_volume(Mode::Integrated, 0, steps) };
        let visibility = with_renderer(scene.clone(), settings, |r| {
            r.render().unwrap();
            r.read_visibility().unwrap()
        });
        let answered: Vec<f32> = visibility.iter().filter(|v| v.1 > 0).map(|v| v.0).collect();
        assert!(answered.len() > visibility.len() * 9 / 10, "S = {steps}: the maps cover the floor");
        let shadowed = answered.iter().filter(|&&v| v < 1.0).count();
        assert_eq!(shadowed, 0, "S = {steps}: {shadowed} floor vertices shadow themselves");
    }
}

/// Per-vertex relative RMSE of `settings`' indirect irradiance against the same wave's
/// exact-visibility reference (every VPL ray-cast): the visibility estimate's own error.
fn visibility_error(settings: &RenderSettings, reference: &[Vec3]) -> f64 {
    let scene = builtin("cornell").unwrap();
    let irradiance = with_renderer(scene, settings.clone(), |r| {
        r.render().unwrap();
        r.read_irradiance().unwrap()
    });
    let err: f64 = irradiance.iter().zip(reference).map(|(a, b)| f64::from((*a - *b).length_squared())).sum();
    let norm: f64 = reference.iter().map(|b| f64::from(b.length_squared())).sum();
    (err / norm).sqrt()
}

#[test]
fn integrated_improves_with_steps_and_beats_accurate_with_ten_maps() {
    // The surface wave (the default) at small sizes, as `compare` measures it at large
    // ones (docs/quality.md): against exact visibility, more steps must help, and 120
    // shadows from 5 maps must do at least as well as 10 maps of their own.
    let base = RenderSettings { width: 320, height: 180, sm_ratio: 2.0, ..Default::default() };
    let scene = builtin("cornell").unwrap();
    let reference = with_renderer(scene, RenderSettings { mode: Mode::Reference, ..base.clone() }, |r| {
        r.render().unwrap();
        r.read_irradiance().unwrap()
    });
    let integrated = [0, 2, 6, 10].map(|steps| {
        visibility_error(&RenderSettings { mode: Mode::Integrated, steps, ..base.clone() }, &reference)
    });
    let accurate = visibility_error(
        &RenderSettings { mode: Mode::Accurate, indirect_shadow_maps: 10, ..base.clone() },
        &reference,
    );
    println!("integrated S = 0, 2, 6, 10: {integrated:?}; accurate N = 10: {accurate}");
    let [s0, s2, s6, s10] = integrated;
    assert!(s2 < s0 && s6 < s0, "steps help: {integrated:?}");
    assert!(s10 <= 0.85 * s0, "S = 10 at least 15% below S = 0: {integrated:?}");
    assert!(s10 <= accurate, "S = 10 {s10} against accurate N = 10 {accurate}");
}

/// Per-vertex relative RMSE of `v_ind` (one V_ind per vertex) against `reference`, given
/// the vertices' unshadowed VPL sum and their near field (which V_ind does not scale).
fn error_of_v_ind(v_ind: &[f32], vpl_sum: &[Vec3], near: &[Vec3], reference: &[Vec3]) -> f64 {
    let estimate: Vec<Vec3> = v_ind.iter().zip(vpl_sum).zip(near).map(|((v, s), f)| *s * *v + *f).collect();
    let err: f64 = estimate.iter().zip(reference).map(|(a, b)| f64::from((*a - *b).length_squared())).sum();
    let norm: f64 = reference.iter().map(|b| f64::from(b.length_squared())).sum();
    (err / norm).sqrt()
}

#[test]
fn exact_visibility_from_the_in_between_eyes_improves_with_steps() {
    // What the stepping could reach with perfect tests: every in-between eye's
    // visibility ray-cast (BVH), weighted as the estimator weighs it, scored against
    // the exact-visibility reference. Steps must help that ideal on both waves; how far
    // the maps' tests fall short of it is reported (docs/quality.md).
    use lightwave::lightwave::reference::{gather_cpu_fast, vpl_irradiance};
    use lightwave::lightwave::renderer::{in_between_eyes, shadow_casting_vpls};
    use lightwave::lightwave::surface_wave::SurfaceScene;
    use lightwave::scene::bvh::Bvh;
    const LUMINANCE: Vec3 = Vec3::new(0.2126, 0.7152, 0.0722);
    for wave in [Wave::Surface, Wave::Volume] {
        let base = RenderSettings { width: 160, height: 90, sm_ratio: 1.0, wave, ..Default::default() };
        let scene = builtin("cornell").unwrap();
        let reference =
            with_renderer(scene.clone(), RenderSettings { mode: Mode::Reference, ..base.clone() }, |r| {
                r.render().unwrap();
                r.read_irradiance().unwrap()
            });
        let unshadowed = RenderSettings { mode: Mode::IndirectNoShadows, ..base.clone() };
        let errors: Vec<f64> = with_renderer(scene, unshadowed, |r| {
            r.render().unwrap();
            let with_near = r.read_irradiance().unwrap();
            let (positions, normals) = (r.scene.world_positions(), r.scene.world_normals());
            let vpl_sum = gather_cpu_fast(&positions, &normals, r.vpls(), r.falloff);
            let near: Vec<Vec3> = with_near.iter().zip(&vpl_sum).map(|(a, b)| *a - *b).collect();
            let (surfaces, bvh) = (SurfaceScene::new(&r.scene), Bvh::new(&r.scene.mesh));
            let surfaces = (wave == Wave::Surface).then_some(&surfaces);
            [0, 2, 6, 10]
                .iter()
                .map(|&steps| {
                    let s = RenderSettings { mode: Mode::Integrated, steps, ..base.clone() };
                    let chosen = shadow_casting_vpls(&s, r.vpls(), &r.scene.light);
                    let eyes = in_between_eyes(&s, r.vpls(), &chosen, &r.scene.light, surfaces);
                    let v_ind: Vec<f32> = positions
                        .iter()
                        .zip(&normals)
                        .map(|(&x, &n)| {
                            let (mut seen, mut total) = (0.0, 0.0);
                            for eye in &eyes {
                                let w = vpl_irradiance(eye, x, n, r.falloff).dot(LUMINANCE);
                                if w > 0.0 {
                                    total += w;
                                    if !bvh.segment_occluded(x + n * 2e-3, eye.position(), 2e-3) {
                                        seen += w;
                                    }
                                }
                            }
                            if total > 0.0 {
                                seen / total
                            } else {
                                1.0
                            }
                        })
                        .collect();
                    error_of_v_ind(&v_ind, &vpl_sum, &near, &reference)
                })
                .collect()
        });
        println!("{wave:?} wave, exact visibility from the eyes, S = 0, 2, 6, 10: {errors:.3?}");
        let (s0, s2, s10) = (errors[0], errors[1], errors[3]);
        assert!(s2 < s0 && s10 < s0, "{wave:?}: steps help the exact eyes: {errors:?}");
        if wave == Wave::Volume {
            assert!(s10 <= 0.7 * s0, "volume: S = 10 at least 30% below S = 0: {errors:?}");
        }
    }
}
