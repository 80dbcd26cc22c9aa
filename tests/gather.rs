//! The per-vertex VPL gather (mode indirect-no-shadows): the GPU's irradiance buffer
//! against the CPU reference, then what the gathered light does to the picture.
//!
//! Every pixel and vertex here is picked by geometry (ray casts from the camera and the
//! light, object ranges), never by hand, so the tests follow the scene if it changes.
mod common;

use common::{
    camera_sees, light_sees, mean_rgb, object_vertices, pixel_ray, project_to_pixel, small_settings,
};
use glam::Vec3;
use lightwave::lightwave::reference;
use lightwave::lightwave::settings::{GatherSchedule, Mode, RenderSettings, Wave};
use lightwave::scene::{self, raycast, Scene};

/// GPU and CPU must agree per channel to 1e-3 relative: |gpu − cpu| ≤ 1e-3·|cpu| + floor.
const REL_TOLERANCE: f64 = 1e-3;
/// The floor is 1e-6 × the scene's largest irradiance. The GPU sums up to 7782 positive
/// f32 terms per vertex; each addition rounds by up to 2⁻²⁴ of the running sum, and a term
/// that is grazing (n·d̂ ≈ 0, obliquity ≈ 0) can round to zero on one side and not on the
/// other. Both are absolute errors of the order of ε_f32 × (typical term), which for a
/// vertex that gets (almost) nothing is large *relative* to its tiny sum. 1e-6 × max is
/// ~10 ε_f32 of the brightest sum: room for that rounding, far below anything visible.
const FLOOR_FRACTION: f64 = 1e-6;

fn cornell() -> Scene {
    scene::builtin("cornell").expect("the built-in cornell scene")
}

/// Rec. 709 luminance of linear RGB.
fn luminance(e: Vec3) -> f32 {
    e.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

/// The object that triangle `t` belongs to.
fn object_of_triangle(scene: &Scene, t: usize) -> &str {
    let o =
        scene.objects.iter().find(|o| (o.first_triangle..o.first_triangle + o.triangle_count).contains(&t));
    o.map_or("", |o| o.name.as_str())
}

/// What the camera ray through pixel (x, y) hits first: the object and the point.
fn pixel_hit<'a>(scene: &'a Scene, settings: &RenderSettings, (x, y): (u32, u32)) -> Option<(&'a str, Vec3)> {
    let (origin, dir) = pixel_ray(scene, settings, x, y);
    let hit = raycast::cast(&scene.mesh, origin, dir, 100.0)?;
    Some((object_of_triangle(scene, hit.triangle), origin + dir * hit.t))
}

/// The 3×3 block `mean_rgb` averages around (x, y), clipped to the screen.
fn block(settings: &RenderSettings, (x, y): (u32, u32)) -> Vec<(u32, u32)> {
    let (w, h) = (settings.width as i64, settings.height as i64);
    let mut pixels = Vec::new();
    for dy in -1i64..=1 {
        for dx in -1i64..=1 {
            let (px, py) = (x as i64 + dx, y as i64 + dy);
            if (0..w).contains(&px) && (0..h).contains(&py) {
                pixels.push((px as u32, py as u32));
            }
        }
    }
    pixels
}

/// The object's vertex positions, without the copies that neighbouring quads share.
fn distinct_positions(scene: &Scene, name: &str) -> Vec<Vec3> {
    let mut seen = std::collections::HashSet::new();
    object_vertices(scene, name)
        .into_iter()
        .map(|v| scene.mesh.positions[v as usize])
        .filter(|p| seen.insert(p.to_array().map(f32::to_bits)))
        .collect()
}

/// Renders one frame of `scene` in `mode` at 320×180 and returns the picture.
fn render_image(scene: Scene, mode: Mode) -> image::RgbaImage {
    let settings = RenderSettings { mode, ..small_settings() };
    common::with_renderer(scene, settings, |r| {
        r.render().expect("frame");
        r.read_color()
    })
}

// ---------------------------------------------------------------------------------------
// GPU gather against the CPU reference, vertex by vertex.
// ---------------------------------------------------------------------------------------

/// Renders cornell with the given wave in indirect-no-shadows, compares the GPU's
/// per-vertex irradiance with `reference::gather_cpu` on the same inputs, asserts the
/// tolerance, and returns the worst relative error (over channels above the floor).
fn gpu_matches_cpu(angle: u32, vpls_per_ray: u32, expected_vpls: usize) -> f64 {
    gpu_schedule_matches_cpu(Wave::Volume, angle, vpls_per_ray, Some(expected_vpls), GatherSchedule::Auto)
}

/// [`gpu_matches_cpu`] with a chosen wave and schedule of the gather shader. The volume
/// wave has exactly the thesis's VPL count; the surface wave at most that many (rays
/// outside the cone, or that leave the scene, make none).
fn gpu_schedule_matches_cpu(
    wave: Wave,
    angle: u32,
    vpls_per_ray: u32,
    expected_vpls: Option<usize>,
    gather_schedule: GatherSchedule,
) -> f64 {
    // The per-vertex buffer does not depend on the screen, so the frame is tiny.
    let settings = RenderSettings {
        width: 160,
        height: 90,
        sm_ratio: 1.0,
        mode: Mode::IndirectNoShadows,
        wave,
        angle,
        vpls_per_ray,
        gather_schedule,
        ..Default::default()
    };
    let thesis_count = lightwave::lightwave::vpl::vpl_count(angle, vpls_per_ray);
    let (gpu, cpu) = common::with_renderer(cornell(), settings, |r| {
        r.render().expect("frame");
        let gpu = r.read_irradiance().expect("irradiance readback");
        let vpls = r.vpls().to_vec();
        match expected_vpls {
            Some(n) => assert_eq!(vpls.len(), n, "a = {angle}, K = {vpls_per_ray}: the thesis's VPL count"),
            None => assert!(!vpls.is_empty() && vpls.len() <= thesis_count, "{} VPLs", vpls.len()),
        }
        let mesh = &r.scene.mesh;
        // The VPLs' sum, and the surface wave's near field: exact but for the shadow
        // tests that rounding could tip, which bound it.
        let vpl_sum = reference::gather_cpu(&mesh.positions, &mesh.normals, &vpls, r.falloff);
        let near = common::near_field_bounds(r);
        let cpu: Vec<(Vec3, Vec3)> =
            vpl_sum.iter().zip(near).map(|(e, (lo, hi))| (*e + lo, *e + hi)).collect();
        (gpu, cpu)
    });
    assert_eq!(gpu.len(), cpu.len(), "one irradiance per vertex");

    let max = cpu.iter().map(|e| f64::from(e.1.max_element())).fold(0.0, f64::max);
    assert!(max > 0.0, "the reference lights something");
    let floor = FLOOR_FRACTION * max;
    let (mut worst, mut worst_at, mut failures, mut first_failure) = (0.0f64, 0, 0, None);
    for (v, (g, (lo, hi))) in gpu.iter().zip(&cpu).enumerate() {
        for ch in 0..3 {
            let (g, lo, c) = (f64::from(g[ch]), f64::from(lo[ch]), f64::from(hi[ch]));
            let err = if g < lo { lo - g } else { (g - c).max(0.0) };
            // A NaN from the GPU fails too (an infinity fails the comparison itself).
            if err.is_nan() || err > REL_TOLERANCE * c.abs() + floor {
                failures += 1;
                first_failure.get_or_insert((v, ch, g, c));
            }
            if c.abs() > floor && err / c.abs() > worst {
                (worst, worst_at) = (err / c.abs(), v);
            }
        }
    }
    println!(
        "{wave:?} a = {angle}, K = {vpls_per_ray}: worst relative error {worst:.3e} at vertex \
         {worst_at}, floor {floor:.3e}"
    );
    assert_eq!(
        failures, 0,
        "a = {angle}, K = {vpls_per_ray}: {failures} channel(s) miss |gpu − cpu| ≤ 1e-3·|cpu| + {floor:.3e} \
         (1e-6 × max); first (vertex, channel, gpu, cpu) = {first_failure:?}; worst relative error \
         {worst:.3e} at vertex {worst_at}"
    );
    worst
}

#[test]
fn gather_matches_reference_angle_5_k_5() {
    gpu_matches_cpu(5, 5, 6485);
}

#[test]
fn gather_matches_reference_angle_30_k_5() {
    gpu_matches_cpu(30, 5, 185);
}

#[test]
fn gather_matches_reference_angle_90_k_1() {
    // The coarsest wave: the pole and four rays on the rim, one shell. The rim rays (90°
    // off the axis) lie outside the spot's 60° cone and carry no power, so this checks one
    // VPL's term exactly, and that four zero-power VPLs add nothing.
    gpu_matches_cpu(90, 1, 5);
}

#[test]
fn both_schedules_match_the_reference() {
    // Auto picks the blocked schedule on CPU devices and the tiled one on GPUs: each is
    // checked here on lavapipe, whatever auto would pick.
    for schedule in [GatherSchedule::Tiled, GatherSchedule::Blocked] {
        gpu_schedule_matches_cpu(Wave::Volume, 5, 5, Some(6485), schedule);
        gpu_schedule_matches_cpu(Wave::Volume, 30, 5, Some(185), schedule);
    }
}

#[test]
fn both_schedules_match_the_reference_with_the_surface_waves_lambertian_vpls() {
    // The same shaders with the other lobe (max(0, cos θ) about the surface's normal):
    // one bounce and three.
    for schedule in [GatherSchedule::Tiled, GatherSchedule::Blocked] {
        gpu_schedule_matches_cpu(Wave::Surface, 5, 1, None, schedule);
        gpu_schedule_matches_cpu(Wave::Surface, 10, 3, None, schedule);
    }
}

#[test]
fn gather_matches_reference_angle_5_k_6() {
    // 7782 VPLs: the longest sum, so the most f32 rounding on the GPU.
    gpu_matches_cpu(5, 6, 7782);
}

#[test]
fn more_vpls_than_one_dispatch_takes_are_gathered_in_ranges_that_add_up() {
    // 72,909 VPLs (a = 2°, K = 9): past GATHER_CHUNK, so the full gather runs in two
    // dispatches, the second adding to the first. In one loop lavapipe stopped short of
    // them (its loops end after 65,535 iterations) and this missed light.
    let chunk = lightwave::lightwave::interface::GATHER_CHUNK as usize;
    let vpls = lightwave::lightwave::vpl::vpl_count(2, 9);
    assert!(vpls > chunk && vpls > 65_535, "{vpls} VPLs");
    gpu_matches_cpu(2, 9, vpls);
}

// ---------------------------------------------------------------------------------------
// What the gathered light does to the picture (320×180).
// ---------------------------------------------------------------------------------------

/// A pixel is "black" below this mean 8-bit value (the sRGB encoding rounds any linear
/// radiance above ~0.00015 up to at least 1, so black really means no light).
const BLACK: f32 = 1.0;

/// Pixels whose whole 3×3 block shows `object` at points that satisfy `keep`, one per
/// distinct vertex of the object that the camera sees and that `keep` accepts.
fn object_pixels(
    scene: &Scene,
    settings: &RenderSettings,
    object: &str,
    keep: impl Fn(Vec3) -> bool,
) -> Vec<(u32, u32)> {
    let mut pixels: Vec<(u32, u32)> = distinct_positions(scene, object)
        .into_iter()
        .filter(|&p| keep(p) && camera_sees(scene, p))
        .filter_map(|p| project_to_pixel(scene, settings, p))
        .filter(|&px| {
            block(settings, px)
                .into_iter()
                .all(|q| matches!(pixel_hit(scene, settings, q), Some((o, x)) if o == object && keep(x)))
        })
        .collect();
    pixels.sort_unstable();
    pixels.dedup();
    pixels
}

#[test]
fn ceiling_is_lit_only_by_the_vpls() {
    // The spot hangs just under the ceiling and points straight down with a 60° outer
    // cone, so the ceiling is behind it: no direct light reaches it at all. The VPLs
    // below it radiate up through the obliquity factor (1 + cos χ)/2, so in
    // indirect-no-shadows the ceiling must not be black, and in direct mode it must be.
    //
    // Except straight above the light: every VPL sits on a ray from the light and faces
    // along it, so from there the receiver is almost exactly behind each VPL (cos χ ≈ −1,
    // O ≈ 0.002 at the centre; irradiance ~1e-3 of the ceiling's mean), which rounds to
    // black in 8 bits. The wave's own geometry excludes that patch: points closer than
    // BEHIND_RADIUS to the light's vertical are left out.
    const BEHIND_RADIUS: f32 = 0.3;
    let scene = cornell();
    let settings = RenderSettings { mode: Mode::IndirectNoShadows, ..small_settings() };
    let light = scene.light.position;
    let off_axis = |p: Vec3| Vec3::new(p.x - light.x, 0.0, p.z - light.z).length() >= BEHIND_RADIUS;
    let pixels = object_pixels(&scene, &settings, "ceiling", off_axis);
    assert!(pixels.len() >= 20, "the camera sees the ceiling: {} pixels", pixels.len());
    let indirect = render_image(scene.clone(), Mode::IndirectNoShadows);
    let direct = render_image(scene, Mode::Direct);
    for &px in &pixels {
        let (lit, unlit) = (mean_rgb(&indirect, px), mean_rgb(&direct, px));
        assert!(lit.min_element() >= BLACK, "ceiling pixel {px:?} is black with indirect light: {lit}");
        assert!(unlit.max_element() < BLACK, "ceiling pixel {px:?} has direct light: {unlit}");
    }
    let lit: Vec<f32> = pixels.iter().map(|&px| mean_rgb(&indirect, px).min_element()).collect();
    let (min, mean) =
        (lit.iter().copied().fold(f32::INFINITY, f32::min), lit.iter().sum::<f32>() / lit.len() as f32);
    println!("{} ceiling pixels: indirect 8-bit value min {min:.2}, mean {mean:.2}", pixels.len());
}

#[test]
fn floor_in_the_boxes_shadows_gets_indirect_light() {
    // Floor points the spot cannot see (a box stands between them and the light) get no
    // direct light; the shadow map must keep them black in direct mode. The VPLs above
    // the floor still reach them (indirect-no-shadows has no indirect visibility), so
    // the same pixels must be lit there. "In shadow" is tested at the point and at
    // MARGIN around it, so the shadow map's 3×3 filter and bias cannot blur it in.
    const MARGIN: f32 = 0.06;
    let scene = cornell();
    let settings = RenderSettings { mode: Mode::IndirectNoShadows, ..small_settings() };
    let deep_shadow = |p: Vec3| {
        [Vec3::ZERO, Vec3::X, Vec3::NEG_X, Vec3::Z, Vec3::NEG_Z]
            .iter()
            .all(|&d| !light_sees(&scene, p + d * MARGIN))
    };
    let pixels = object_pixels(&scene, &settings, "floor", deep_shadow);
    assert!(pixels.len() >= 5, "the camera sees the boxes' shadows: {} pixels", pixels.len());
    let indirect = render_image(scene.clone(), Mode::IndirectNoShadows);
    let direct = render_image(scene, Mode::Direct);
    for &px in &pixels {
        let (lit, unlit) = (mean_rgb(&indirect, px), mean_rgb(&direct, px));
        assert!(
            lit.min_element() >= BLACK,
            "shadowed floor pixel {px:?} is black with indirect light: {lit}"
        );
        assert!(unlit.max_element() < BLACK, "shadowed floor pixel {px:?} has direct light: {unlit}");
    }
    let lit: Vec<f32> = pixels.iter().map(|&px| mean_rgb(&indirect, px).min_element()).collect();
    let (min, mean) =
        (lit.iter().copied().fold(f32::INFINITY, f32::min), lit.iter().sum::<f32>() / lit.len() as f32);
    println!("{} shadowed floor pixels: indirect 8-bit value min {min:.2}, mean {mean:.2}", pixels.len());
}

#[test]
fn wall_near_the_light_gets_more_indirect_light() {
    // Move the spot 0.4 m from the left wall (1.6 m from the right one). The VPLs sit on
    // shells around the light, so the left wall is much nearer to most of them, and
    // irradiance falls as 1/d²: the left wall's mean per-vertex irradiance must exceed
    // the right wall's by a clear factor, on the GPU and in the CPU reference alike.
    //
    // The factor is modest (about 1.57 here): the innermost shell is already ~1 m from
    // the light, so most VPLs on rays toward the left wall lie beyond it (x < −1), where
    // they face away from it (n·d̂ < 0) yet still reach the right wall, since there is
    // no indirect visibility in this mode. 1.4 leaves room for that, and is still far
    // from the 1.0 of the centred light.
    const FACTOR: f32 = 1.4;
    let mut scene = cornell();
    scene.light.position = Vec3::new(-0.6, 1.9, 0.0);
    let (left, right) = (object_vertices(&scene, "left-wall"), object_vertices(&scene, "right-wall"));
    let settings = RenderSettings { mode: Mode::IndirectNoShadows, ..small_settings() };
    let (gpu, cpu) = common::with_renderer(scene, settings, |r| {
        r.render().expect("frame");
        let gpu = r.read_irradiance().expect("irradiance readback");
        let vpls = r.vpls().to_vec();
        let mesh = &r.scene.mesh;
        let near = common::near_field_bounds(r);
        let vpl_sum = reference::gather_cpu(&mesh.positions, &mesh.normals, &vpls, r.falloff);
        (gpu, vpl_sum.iter().zip(near).map(|(e, (_, hi))| *e + hi).collect::<Vec<_>>())
    });
    let mean = |e: &[Vec3], vertices: &[u32]| {
        vertices.iter().map(|&v| luminance(e[v as usize])).sum::<f32>() / vertices.len() as f32
    };
    let (gpu_left, gpu_right) = (mean(&gpu, &left), mean(&gpu, &right));
    let (cpu_left, cpu_right) = (mean(&cpu, &left), mean(&cpu, &right));
    println!(
        "mean indirect luminance, left/right wall: GPU {gpu_left}/{gpu_right}, CPU {cpu_left}/{cpu_right}"
    );
    assert!(gpu_right > 0.0, "the far wall still gets some indirect light: {gpu_right}");
    assert!(
        gpu_left > FACTOR * gpu_right,
        "GPU: near (left) wall {gpu_left} should exceed {FACTOR} × far (right) wall {gpu_right}"
    );
    assert!(
        cpu_left > FACTOR * cpu_right,
        "CPU reference: near (left) wall {cpu_left} should exceed {FACTOR} × far (right) wall {cpu_right}"
    );
}
