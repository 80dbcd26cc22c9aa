//! The exact-visibility reference (`--mode reference`): where theory says the
//! approximations must agree with it, they do, and where they must not, they do not.
//! Scenes are built here from planes so each test controls what occludes what.
mod common;

use common::lightwave;

use common::with_renderer;
use glam::{Mat4, Vec3};
use lightwave::lightwave::ground_truth::{reference_irradiance, reference_irradiance_with_stats};
use lightwave::lightwave::reference::{gather_cpu, Falloff};
use lightwave::lightwave::renderer::Renderer;
use lightwave::lightwave::settings::{Mode, RenderSettings, Visibility, Wave};
use lightwave::lightwave::vpl::{generate_wave, Vpl, WaveParams};
use lightwave::scene::{builtin, raycast, Camera, Mesh, Object, Scene, SpotLight};

/// Adds a named rectangle (`center`, full edges `u`, `v`; normal along u × v) as a grid
/// of `cells`² quads that each own their four corners, as the Cornell box is built.
fn add_plane(scene: &mut Scene, name: &str, center: Vec3, u: Vec3, v: Vec3, cells: u32) {
    let mesh = &mut scene.mesh;
    let (first_vertex, first_triangle) = (mesh.vertex_count(), mesh.triangle_count());
    let normal = u.cross(v).normalize();
    let corner =
        |i: u32, j: u32| center + u * (i as f32 / cells as f32 - 0.5) + v * (j as f32 / cells as f32 - 0.5);
    for i in 0..cells {
        for j in 0..cells {
            let base = mesh.positions.len() as u32;
            mesh.positions.extend([corner(i, j), corner(i + 1, j), corner(i + 1, j + 1), corner(i, j + 1)]);
            mesh.normals.extend([normal; 4]);
            mesh.albedo.extend([Vec3::splat(0.7); 4]);
            mesh.indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
        }
    }
    scene.objects.push(Object {
        name: name.into(),
        first_triangle,
        triangle_count: mesh.triangle_count() - first_triangle,
        first_vertex,
        vertex_count: mesh.vertex_count() - first_vertex,
        transform: Mat4::IDENTITY,
    });
}

fn empty_scene(light: SpotLight, camera: Camera) -> Scene {
    Scene {
        name: "test".into(),
        mesh: Mesh::default(),
        objects: Vec::new(),
        light,
        camera,
        textures: Vec::new(),
    }
}

fn spot(position: Vec3, direction: Vec3) -> SpotLight {
    SpotLight {
        position,
        direction,
        inner_cone: 40f32.to_radians(),
        outer_cone: 60f32.to_radians(),
        intensity: 6.0,
        color: Vec3::ONE,
    }
}

fn camera(position: Vec3, target: Vec3) -> Camera {
    Camera { position, target, up: Vec3::Y, fov_y: 50f32.to_radians(), near: 0.05, far: 20.0 }
}

/// A 2 m floor under a spot pointing down: nothing can occlude anything.
fn open_floor() -> Scene {
    let mut s = empty_scene(
        spot(Vec3::new(0.0, 1.5, 0.0), Vec3::NEG_Y),
        camera(Vec3::new(0.0, 2.0, 3.0), Vec3::ZERO),
    );
    add_plane(&mut s, "floor", Vec3::ZERO, Vec3::X * 2.0, Vec3::NEG_Z * 2.0, 16);
    s
}

/// The floor with a plate 0.6 m above its x > 0 half: most VPLs are hidden from the
/// floor under the plate, none from the rest, so one V_ind per vertex cannot be right
/// everywhere, and ignoring visibility is badly wrong under the plate.
fn floor_with_plate() -> Scene {
    let mut s = open_floor();
    add_plane(&mut s, "plate", Vec3::new(0.5, 0.6, 0.0), Vec3::X * 1.0, Vec3::NEG_Z * 1.6, 8);
    s
}

/// A wall lit from the side by the pole VPL of a one-shell wave, with a plate between
/// them that hides the wall's upper part. With angle 90 and K = 1 the wave has 5 VPLs,
/// and only the pole lies inside the spot's 60° cone: the one VPL with power.
fn wall_behind_a_plate() -> Scene {
    let cam = camera(Vec3::new(-1.5, 1.2, 0.0), Vec3::new(1.0, 1.2, 0.0));
    let mut s = empty_scene(spot(Vec3::ZERO, Vec3::Y), cam);
    add_plane(&mut s, "wall", Vec3::new(1.0, 1.25, 0.0), Vec3::Z * 1.0, Vec3::Y * 1.5, 16);
    add_plane(&mut s, "plate", Vec3::new(0.5, 1.95, 0.0), Vec3::Y * 0.5, Vec3::NEG_Z * 1.0, 4);
    s
}

fn settings(mode: Mode, angle: u32, vpls_per_ray: u32) -> RenderSettings {
    RenderSettings {
        width: 160,
        height: 90,
        sm_ratio: 3.0,
        mode,
        angle,
        vpls_per_ray,
        indirect_shadow_maps: 20,
        // These scenes are built around the volume wave's VPLs (the pole's shells, which
        // `wave` rebuilds); the surface wave is judged against the truth in tests/truth.rs.
        wave: Wave::Volume,
        ..Default::default()
    }
}

/// One frame in `mode`; the per-vertex indirect irradiance and the VPLs used.
fn gpu_irradiance(scene: &Scene, s: RenderSettings) -> (Vec<Vec3>, Vec<Vpl>, Falloff) {
    with_renderer(scene.clone(), s, |r: &mut Renderer| {
        r.render().expect("frame");
        (r.read_irradiance().expect("readback"), r.vpls().to_vec(), r.falloff)
    })
}

/// The wave a renderer would use for `scene`, and its falloff (d_min).
fn wave(scene: &Scene, angle: u32, vpls_per_ray: u32) -> (Vec<Vpl>, Falloff) {
    let reach = scene.bounds().farthest_corner_distance(scene.light.position);
    let vpls = generate_wave(&scene.light, &WaveParams::new(angle, vpls_per_ray, reach));
    (vpls, Falloff::clamped(lightwave::lightwave::reference::default_d_min(&scene.bounds())))
}

fn reference_of(scene: &Scene, vpls: &[Vpl], falloff: Falloff) -> Vec<Vec3> {
    reference_irradiance(&scene.mesh, &scene.mesh.positions, &scene.mesh.normals, vpls, falloff)
}

/// sqrt(Σ|a − b|² / Σ|b|²) over vertices: the error of `a` relative to `b`.
fn relative_rmse(a: &[Vec3], b: &[Vec3]) -> f64 {
    let err: f64 = a.iter().zip(b).map(|(x, y)| f64::from((*x - *y).length_squared())).sum();
    let norm: f64 = b.iter().map(|y| f64::from(y.length_squared())).sum();
    (err / norm).sqrt()
}

fn close(a: Vec3, b: Vec3, rel: f32, floor: f32) -> bool {
    (a - b).abs().max_element() <= rel * a.abs().max(b.abs()).max_element() + floor
}

#[test]
fn without_occluders_the_reference_is_the_unshadowed_gather() {
    let scene = open_floor();
    let (vpls, falloff) = wave(&scene, 10, 3);
    let (reference, stats) = reference_irradiance_with_stats(
        &scene.mesh,
        &scene.mesh.positions,
        &scene.mesh.normals,
        &vpls,
        falloff,
    );
    let unshadowed = gather_cpu(&scene.mesh.positions, &scene.mesh.normals, &vpls, falloff);
    assert_eq!(stats.occluded, 0, "nothing to hit");
    assert!(stats.rays > 0 && stats.rays < stats.pairs, "VPLs below the floor cast no ray: {stats:?}");
    assert_eq!(reference, unshadowed, "the same sums in the same order");
    // And on the GPU: the reference mode's irradiance is the no-shadow gather's.
    let (gpu_none, gpu_vpls, _) = gpu_irradiance(&scene, settings(Mode::IndirectNoShadows, 10, 3));
    let (gpu_reference, _, _) = gpu_irradiance(&scene, settings(Mode::Reference, 10, 3));
    assert_eq!(gpu_vpls, vpls, "the renderer's wave is the one the test built");
    let max = reference.iter().map(|e| e.max_element()).fold(0.0, f32::max);
    for (v, (g, r)) in gpu_none.iter().zip(&gpu_reference).enumerate() {
        assert!(close(*g, *r, 1e-3, 1e-6 * max), "vertex {v}: no shadows {g}, reference {r}");
    }
}

#[test]
fn the_bvh_reference_matches_brute_force_ray_casting_in_the_cornell_box() {
    // Receivers that are not the mesh's own vertices get no corner nudge, so the rule is
    // exactly: offset ε along the normal, blocked by any hit in (0, |d| − ε).
    let scene = builtin("cornell").unwrap();
    let (vpls, falloff) = wave(&scene, 30, 5);
    let picks: Vec<usize> = (0..scene.mesh.vertex_count()).step_by(97).collect();
    let positions: Vec<Vec3> = picks.iter().map(|&i| scene.mesh.positions[i]).collect();
    let normals: Vec<Vec3> = picks.iter().map(|&i| scene.mesh.normals[i]).collect();
    let fast = reference_irradiance(&scene.mesh, &positions, &normals, &vpls, falloff);
    let eps = lightwave::lightwave::ground_truth::ray_epsilon(&scene.mesh);
    let brute: Vec<Vec3> = positions
        .iter()
        .zip(&normals)
        .map(|(&x, &n)| {
            let origin = x + n * eps;
            vpls.iter()
                .filter(|v| !brute_blocked(&scene.mesh, origin, v.position(), eps))
                .map(|v| lightwave::lightwave::reference::vpl_irradiance(v, x, n, falloff).as_dvec3())
                .sum::<glam::DVec3>()
                .as_vec3()
        })
        .collect();
    for (i, (f, b)) in fast.iter().zip(&brute).enumerate() {
        assert!(close(*f, *b, 1e-5, 0.0), "receiver {i}: BVH {f}, brute force {b}");
    }
}

fn brute_blocked(mesh: &Mesh, origin: Vec3, to: Vec3, eps: f32) -> bool {
    let d = to - origin;
    let len = d.length();
    (0..mesh.triangle_count()).any(|t| {
        raycast::ray_triangle(origin, d / len, raycast::triangle_positions(mesh, t), 0.0, len - eps).is_some()
    })
}

#[test]
fn visibility_only_removes_light_and_corners_do_not_leak() {
    let scene = builtin("cornell").unwrap();
    let (vpls, falloff) = wave(&scene, 30, 5);
    let started = std::time::Instant::now();
    let (reference, stats) = reference_irradiance_with_stats(
        &scene.mesh,
        &scene.mesh.positions,
        &scene.mesh.normals,
        &vpls,
        falloff,
    );
    let seconds = started.elapsed().as_secs_f64();
    println!(
        "cornell, {} VPLs: {} of {} pairs cast rays, {} blocked, {:.3} s ({:.2} M rays/s)",
        vpls.len(),
        stats.rays,
        stats.pairs,
        stats.occluded,
        seconds,
        stats.rays as f64 / seconds / 1e6
    );
    let unshadowed = gather_cpu(&scene.mesh.positions, &scene.mesh.normals, &vpls, falloff);
    for (v, (r, u)) in reference.iter().zip(&unshadowed).enumerate() {
        assert!(r.cmple(*u * (1.0 + 1e-6)).all(), "vertex {v}: reference {r} above unshadowed {u}");
    }
    assert!(stats.occluded > stats.rays / 4, "the room's walls hide the VPLs outside it: {stats:?}");
    // A VPL just outside the left wall lights nothing inside the room, not even the
    // floor and ceiling vertices on the wall's very edge.
    let outside = Vpl::new(Vec3::new(-1.3, 1.0, 0.0), Vec3::X, Vec3::ONE, 1, 0);
    let leak = reference_of(&scene, &[outside], falloff);
    let lit: Vec<usize> = (0..leak.len()).filter(|&v| leak[v] != Vec3::ZERO).collect();
    let inside = |v: usize| scene.mesh.positions[v].x > -1.0 + 1e-4;
    assert!(lit.iter().all(|&v| !inside(v)), "lit inside the room: {:?}", &lit[..lit.len().min(8)]);
}

/// Renders `wall_behind_a_plate` with accurate shadows from every VPL that has power
/// (accurate never maps a powerless one) and checks the wall against the reference up
/// to shadow-map resolution. Returns (vertices judged, vertices that differ).
fn every_powered_vpl_mapped(vpls_per_ray: u32, visibility: Visibility) -> (usize, Vec<usize>) {
    let scene = wall_behind_a_plate();
    let (vpls, falloff) = wave(&scene, 90, vpls_per_ray);
    let powered: Vec<_> =
        vpls.iter().copied().filter(|v| v.radiant_intensity().max_element() > 0.0).collect();
    assert_eq!(
        (vpls.len(), powered.len()),
        (5 * vpls_per_ray as usize, vpls_per_ray as usize),
        "the pole's shells"
    );
    let reference = reference_of(&scene, &vpls, falloff);
    let s = RenderSettings {
        indirect_shadow_maps: powered.len() as u32,
        visibility,
        ..settings(Mode::Accurate, 90, vpls_per_ray)
    };
    let (accurate, _, _) = gpu_irradiance(&scene, s);
    let wall = scene.object("wall").unwrap();
    let wall_vertices = wall.first_vertex..wall.first_vertex + wall.vertex_count;
    let max = reference.iter().map(|e| e.max_element()).fold(0.0, f32::max);
    // Some VPL hidden from a good part of the wall, not all of it: the test discriminates.
    let unshadowed = gather_cpu(&scene.mesh.positions, &scene.mesh.normals, &vpls, falloff);
    let shadowed = wall_vertices.clone().filter(|&v| reference[v].x < 0.999 * unshadowed[v].x).count();
    let n = wall.vertex_count;
    assert!(shadowed > n / 5 && shadowed < n * 4 / 5, "{shadowed} of {n} wall vertices in a shadow");
    // Shadow-map resolution (and the maps' normal offset, about a texel) decides the
    // vertices right at a shadow's edge: judge those whose visibility from every
    // powered VPL holds 4 cm around them, which is several texels here.
    let wall_list: Vec<usize> = wall_vertices.collect();
    let normals: Vec<Vec3> = wall_list.iter().map(|&v| scene.mesh.normals[v]).collect();
    // Per offset (none, then ±y, ±z) and per powered VPL: which wall vertices it reaches.
    let sees = |offset: Vec3| -> Vec<Vec<bool>> {
        let moved: Vec<Vec3> = wall_list.iter().map(|&v| scene.mesh.positions[v] + offset).collect();
        let one = |v: &Vpl| reference_irradiance(&scene.mesh, &moved, &normals, &[*v], falloff);
        powered.iter().map(|v| one(v).iter().map(|e| *e != Vec3::ZERO).collect()).collect()
    };
    let offsets = [Vec3::ZERO, Vec3::Y, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z].map(|d| sees(d * 0.04));
    let stable = |i: usize| offsets.iter().all(|o| (0..powered.len()).all(|k| o[k][i] == offsets[0][k][i]));
    let judged: Vec<usize> = (0..wall_list.len()).filter(|&i| stable(i)).map(|i| wall_list[i]).collect();
    assert!(judged.len() > wall.vertex_count * 3 / 4, "{} of {} judged", judged.len(), wall.vertex_count);
    let wrong =
        judged.iter().copied().filter(|&v| !close(accurate[v], reference[v], 2e-3, 1e-4 * max)).collect();
    (judged.len(), wrong)
}

#[test]
fn accurate_with_every_powered_vpl_mapped_is_the_reference() {
    // One shell: the pole is the one VPL with power, so one V_ind per vertex is exact.
    let (judged, wrong) = every_powered_vpl_mapped(1, Visibility::Global);
    assert!(wrong.is_empty(), "{} of {judged} judged wall vertices differ: {wrong:?}", wrong.len());
}

#[test]
fn clustered_accurate_with_every_powered_vpl_mapped_is_the_reference() {
    // Two shells: two powered VPLs on the pole that the plate hides from different parts
    // of the wall. Each VPL then takes its own map's test, which is exact; the thesis's
    // one V_ind per vertex (the mean of both tests times the whole gather) is not.
    let (judged, wrong) = every_powered_vpl_mapped(2, Visibility::Clustered);
    assert!(wrong.is_empty(), "{} of {judged} judged wall vertices differ: {wrong:?}", wrong.len());
    let (_, global_wrong) = every_powered_vpl_mapped(2, Visibility::Global);
    assert!(global_wrong.len() > judged / 20, "global V_ind is wrong where the two VPLs disagree");
}

#[test]
fn where_visibility_matters_accurate_20_beats_no_shadows() {
    let scene = floor_with_plate();
    let (vpls, falloff) = wave(&scene, 30, 5);
    let reference = reference_of(&scene, &vpls, falloff);
    let error = |mode, maps, steps| {
        let s = RenderSettings { indirect_shadow_maps: maps, steps, ..settings(mode, 30, 5) };
        let (gpu, gpu_vpls, _) = gpu_irradiance(&scene, s);
        assert_eq!(gpu_vpls, vpls);
        relative_rmse(&gpu, &reference)
    };
    let none = error(Mode::IndirectNoShadows, 0, 0);
    let accurate = error(Mode::Accurate, 20, 0);
    let integrated = error(Mode::Integrated, 0, 2);
    println!("relative RMSE against the reference: no shadows {none:.4}, accurate 20 {accurate:.4}, integrated 2 {integrated:.4}");
    assert!(none > 0.1, "the scene needs indirect shadows: {none}");
    assert!(none > accurate, "no shadows {none} vs accurate 20 {accurate}");
}

// --- `lightwave compare` --------------------------------------------------------------

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("lw-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn compare_writes_a_table_that_parses_and_valid_images() {
    let dir = temp_dir("compare");
    let d = dir.display().to_string();
    let args =
        ["compare", "--quick", "--angle", "30", "--width", "96", "--height", "54", "--validate", "--out", &d];
    let (code, stdout, stderr) = lightwave(&args);
    assert_eq!(code, 0, "stdout:\n{stdout}\nstderr:\n{stderr}");
    let csv = std::fs::read_to_string(dir.join("table.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    let header = &rows[0];
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("column {name}"));
    assert!(rows.len() >= 6, "a row per mode: {csv}");
    assert!(rows.iter().all(|r| r.len() == header.len()), "{csv}");
    let reference = rows.iter().find(|r| r[col("mode")] == "reference").expect("a reference row");
    assert_eq!(reference[col("rmse")].parse::<f64>().unwrap(), 0.0);
    assert_eq!(reference[col("flip")].parse::<f64>().unwrap(), 0.0);
    for r in &rows[1..] {
        for name in ["cost_ms", "memory_mib", "rmse", "flip", "vertex_rel_rmse"] {
            let v: f64 = r[col(name)].parse().unwrap_or_else(|_| panic!("{name} = {}", r[col(name)]));
            assert!(v.is_finite() && v >= 0.0, "{name} = {v}");
        }
        assert!((0.0..=1.0).contains(&r[col("flip")].parse::<f64>().unwrap()));
    }
    let none = rows.iter().find(|r| r[col("mode")] == "indirect-no-shadows").unwrap();
    assert!(none[col("vertex_rel_rmse")].parse::<f64>().unwrap() > 0.0, "no shadows is not exact");
    let md = std::fs::read_to_string(dir.join("table.md")).unwrap();
    let table: Vec<&str> = md.lines().filter(|l| l.starts_with('|')).collect();
    assert_eq!(table.len(), rows.len() + 1, "header, rule and one line per row:\n{md}");
    let cells = table[0].matches('|').count();
    assert!(table.iter().all(|l| l.matches('|').count() == cells), "{md}");
    for name in ["grid.png", "plot.png", "heatmaps.png"] {
        let img = image::open(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(img.width() > 96 && img.height() > 54, "{name}");
    }
    let heat: Vec<_> = std::fs::read_dir(dir.join("heat")).unwrap().collect();
    assert_eq!(heat.len(), rows.len() - 2, "one heat map per mode but the reference");
    for entry in heat {
        let img = image::open(entry.unwrap().path()).unwrap();
        assert_eq!((img.width(), img.height()), (96, 54));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn compare_refuses_bad_input_in_one_line() {
    let file = std::env::temp_dir().join(format!("lw-not-a-dir-{}", std::process::id()));
    std::fs::write(&file, b"x").unwrap();
    let f = file.display().to_string();
    for args in [
        vec!["compare", "--angle", "7"],
        vec!["compare", "--width", "0"],
        vec!["compare", "--sm-ratio", "1.5"],
        vec!["compare", "--scene", "nowhere"],
        vec!["compare", "--quick", "--out", &f],
        vec!["compare", "--spp", "4"],
        vec!["compare", "--truth", "path", "--wave", "volume"],
        vec!["compare", "--truth", "path", "--bounces", "0"],
        vec!["compare", "--truth", "path", "--spp", "0"],
        vec!["compare", "--wave", "tidal"],
    ] {
        let (code, _, stderr) = lightwave(&args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: {stderr}");
    }
    let _ = std::fs::remove_file(&file);
}
