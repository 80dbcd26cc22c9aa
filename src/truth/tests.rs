//! The oracle's oracle: scenes whose light is known in closed form, and sanity checks on
//! the Cornell box.
use super::vertex::irradiance_of_vertices;
use super::*;
use crate::scene::{Camera, Mesh, Object, Scene, SpotLight};
use glam::{DVec3, Mat4, Vec3};
use std::collections::HashMap;
use std::f64::consts::PI;

/// A scene of one object with the given geometry and light (the camera is unused unless
/// a test renders).
fn scene_of(mesh: Mesh, light: SpotLight, camera: Camera) -> Scene {
    let object = Object {
        name: "object".into(),
        first_triangle: 0,
        triangle_count: mesh.triangle_count(),
        first_vertex: 0,
        vertex_count: mesh.vertex_count(),
        transform: Mat4::IDENTITY,
    };
    Scene { name: "test".into(), mesh, objects: vec![object], light, camera, textures: Vec::new() }
}

fn spot(
    position: Vec3,
    direction: Vec3,
    inner_deg: f32,
    outer_deg: f32,
    intensity: f32,
    color: Vec3,
) -> SpotLight {
    SpotLight {
        position,
        direction,
        inner_cone: inner_deg.to_radians(),
        outer_cone: outer_deg.to_radians(),
        intensity,
        color,
    }
}

/// The glTF falloff computed here in f64 from its definition, independently of
/// `SpotLight::angular_falloff`: ((cos θ − cos outer)/(cos inner − cos outer))² clamped.
fn falloff(light: &SpotLight, cos_theta: f64) -> f64 {
    let (ci, co) = ((light.inner_cone as f64).cos(), (light.outer_cone as f64).cos());
    ((cos_theta - co) / (ci - co)).clamp(0.0, 1.0).powi(2)
}

fn rel_error(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

// ---------------------------------------------------------------- the plane

const PLANE_HALF_SIZE: f32 = 20.0;
const PLANE_SPACING: f32 = 0.5;
const PLANE_LIGHT_HEIGHT: f32 = 2.0;

/// A flat square at y = 0, normals up, as a grid of shared vertices `PLANE_SPACING`
/// apart, so that chosen points (multiples of the spacing) are vertices.
fn plane(albedo: f32) -> Mesh {
    let n = (2.0 * PLANE_HALF_SIZE / PLANE_SPACING).round() as u32;
    let coord = |i: u32| -PLANE_HALF_SIZE + i as f32 * PLANE_SPACING;
    let mut mesh = Mesh::default();
    for j in 0..=n {
        for i in 0..=n {
            mesh.positions.push(Vec3::new(coord(i), 0.0, coord(j)));
        }
    }
    let vertex = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (vertex(i, j), vertex(i + 1, j), vertex(i + 1, j + 1), vertex(i, j + 1));
            mesh.indices.extend([a, c, b, a, d, c]); // counter-clockwise seen from +y
        }
    }
    mesh.normals = vec![Vec3::Y; mesh.positions.len()];
    mesh.albedo = vec![Vec3::splat(albedo); mesh.positions.len()];
    mesh
}

fn plane_light() -> SpotLight {
    let (position, down) = (Vec3::new(0.0, PLANE_LIGHT_HEIGHT, 0.0), Vec3::NEG_Y);
    spot(position, down, 20.0, 40.0, 5.0, Vec3::new(1.0, 0.5, 0.25))
}

fn top_down_camera() -> Camera {
    Camera {
        position: Vec3::new(0.0, 6.0, 0.0),
        target: Vec3::ZERO,
        up: Vec3::NEG_Z,
        fov_y: 30f32.to_radians(),
        near: 0.1,
        far: 100.0,
    }
}

/// I·colour·falloff·cos θ / d² at a point (x, 0, z) of the plane, in f64.
fn plane_irradiance(light: &SpotLight, x: f64, z: f64) -> DVec3 {
    let h = PLANE_LIGHT_HEIGHT as f64;
    let d2 = x * x + z * z + h * h;
    let cos = h / d2.sqrt();
    light.color.as_dvec3() * (light.intensity as f64 * falloff(light, cos) * cos / d2)
}

fn plane_vertex(x: f32, z: f32) -> usize {
    let n = (2.0 * PLANE_HALF_SIZE / PLANE_SPACING).round() as usize;
    let index = |c: f32| ((c + PLANE_HALF_SIZE) / PLANE_SPACING).round() as usize;
    index(z) * (n + 1) + index(x)
}

#[test]
fn plane_vertex_direct_irradiance_is_the_inverse_square_cosine_law() {
    let light = plane_light();
    let ts = TruthScene::new(&scene_of(plane(1.0), light, top_down_camera()));
    // Inside the inner cone (θ < 20°), on the ramp (20° < θ < 40°), and outside.
    let inside = [(0.0, 0.0), (0.5, 0.0), (0.0, -0.5)];
    let ramp = [(1.0, 0.0), (1.5, 0.0), (1.0, 1.0), (-0.5, 1.0), (0.0, -1.5)];
    let outside = [(2.0, 0.0), (1.5, -1.5), (5.0, 5.0), (-19.5, 19.5)];
    let points: Vec<(f32, f32)> = inside.iter().chain(&ramp).chain(&outside).copied().collect();
    let vertices: Vec<usize> = points.iter().map(|&(x, z)| plane_vertex(x, z)).collect();
    let opts = PathOptions { bounces: 0, spp: 1, seed: 1 };
    let got = irradiance_of_vertices(&ts, &vertices, 0, &opts);
    for (&(x, z), result) in points.iter().zip(&got) {
        let want = plane_irradiance(&light, x as f64, z as f64);
        let f = falloff(&light, PLANE_LIGHT_HEIGHT as f64 / (x * x + z * z + 4.0).sqrt() as f64);
        assert_eq!(ramp.contains(&(x, z)), f > 0.0 && f < 1.0, "({x}, {z}) is not where the test meant it");
        assert_eq!(result.indirect, Vec3::ZERO);
        for c in 0..3 {
            let g = result.direct[c] as f64;
            if want[c] == 0.0 {
                assert_eq!(g, 0.0, "({x}, {z}) channel {c}");
            } else {
                assert!(rel_error(g, want[c]) < 1e-4, "({x}, {z}) channel {c}: {g} vs {}", want[c]);
            }
        }
    }
}

#[test]
fn a_lone_plane_receives_no_indirect_light() {
    // Light leaving a plane goes up and never comes back: E_indirect = 0 exactly.
    let ts = TruthScene::new(&scene_of(plane(0.9), plane_light(), top_down_camera()));
    let vertices = [plane_vertex(0.0, 0.0), plane_vertex(1.0, 0.5), plane_vertex(3.0, 0.0)];
    let opts = PathOptions { bounces: 2, spp: 1, seed: 5 };
    for result in irradiance_of_vertices(&ts, &vertices, 64, &opts) {
        assert_eq!(result.indirect, Vec3::ZERO);
    }
}

#[test]
fn plane_pixels_are_albedo_over_pi_times_irradiance() {
    let (albedo, light, camera) = (0.8, plane_light(), top_down_camera());
    let ts = TruthScene::new(&scene_of(plane(albedo), light, camera));
    let size = 129;
    let image = render(&ts, &camera, size, size, &PathOptions { bounces: 0, spp: 64, seed: 3 }, false);
    let rays = super::camera::CameraRays::new(&camera, size, size);
    let (mut checked_ramp, mut checked_inside) = (0, 0);
    for y in (0..size).step_by(4) {
        for x in (0..size).step_by(4) {
            let ray = rays.ray(x as f32 + 0.5, y as f32 + 0.5);
            let hit = ray.origin + ray.dir * (-ray.origin.y / ray.dir.y);
            let r = hit.x.hypot(hit.z) as f64;
            let want = plane_irradiance(&light, hit.x as f64, hit.z as f64).x * albedo as f64 / PI;
            let got = image.pixel(x, y).x as f64;
            let theta = (r / PLANE_LIGHT_HEIGHT as f64).atan().to_degrees();
            // A pixel is the mean of 8 × 8 jittered samples over its 2.5 cm footprint, not
            // the value at its centre. Inside the inner cone E changes by about 1% across
            // a pixel, so the jitter noise and the curvature bias are both ≪ 2e-3. On the
            // ramp ln E changes by up to 22% across a pixel (at 36°, where t² is small):
            // the 8 × 8 strata leave about 0.15% noise and the curvature adds a bias of
            // about 0.1%, well inside 1%. Near the outer edge E → 0 and a relative bound
            // means nothing, so those pixels are skipped; past it they must be black.
            if theta < 19.0 {
                assert!(rel_error(got, want) < 2e-3, "({x}, {y}) θ {theta:.1}°: {got} vs {want}");
                checked_inside += 1;
            } else if theta > 21.0 && theta < 36.0 {
                assert!(rel_error(got, want) < 1e-2, "({x}, {y}) θ {theta:.1}°: {got} vs {want}");
                checked_ramp += 1;
            } else if theta > 41.0 {
                assert_eq!(got, 0.0, "({x}, {y}) θ {theta:.1}°");
            }
        }
    }
    assert!(checked_inside > 20 && checked_ramp > 40, "{checked_inside} inside, {checked_ramp} on the ramp");
}

// ---------------------------------------------------------------- the sphere

const SPHERE_RADIUS: f32 = 1.5;
const SPHERE_ALBEDO: f32 = 0.5;
/// 20·4⁵ = 20,480 triangles, edges about 2° of arc.
const SPHERE_SUBDIVISIONS: u32 = 5;

/// A geodesic sphere (a subdivided icosahedron, vertices shared, so it is watertight)
/// of radius `SPHERE_RADIUS` about the origin, normals pointing inward.
fn inward_sphere() -> Mesh {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut positions: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut faces: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..SPHERE_SUBDIVISIONS {
        let mut midpoints = HashMap::new();
        let mut midpoint = |a: u32, b: u32, positions: &mut Vec<Vec3>| {
            *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                positions.push((positions[a as usize] + positions[b as usize]).normalize());
                positions.len() as u32 - 1
            })
        };
        faces = faces
            .iter()
            .flat_map(|&[a, b, c]| {
                let (ab, bc, ca) = (
                    midpoint(a, b, &mut positions),
                    midpoint(b, c, &mut positions),
                    midpoint(c, a, &mut positions),
                );
                [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
            })
            .collect();
    }
    let normals = positions.iter().map(|&p| -p).collect();
    let count = positions.len();
    Mesh {
        positions: positions.into_iter().map(|p| p * SPHERE_RADIUS).collect(),
        normals,
        albedo: vec![Vec3::splat(SPHERE_ALBEDO); count],
        // Reversed: counter-clockwise seen from inside, where the normals point.
        indices: faces.iter().flat_map(|&[a, b, c]| [a, c, b]).collect(),
        ..Mesh::default()
    }
}

fn centre_light() -> SpotLight {
    spot(Vec3::ZERO, Vec3::NEG_Y, 30.0, 50.0, 10.0, Vec3::ONE)
}

/// The spot's total power: Φ = I ∫ falloff dω = 2π I [(1 − cos θi) + (cos θi − cos θo)/3]
/// (the squared linear ramp in cos θ integrates to a third of its width).
fn spot_power(light: &SpotLight) -> f64 {
    let (ci, co) = ((light.inner_cone as f64).cos(), (light.outer_cone as f64).cos());
    2.0 * PI * light.intensity as f64 * ((1.0 - ci) + (ci - co) / 3.0)
}

/// Vertices whose direction from the centre is within (or beyond) `deg` of the spot's
/// axis, every `stride`-th of them.
fn sphere_vertices(mesh: &Mesh, cap: bool, deg: f32, stride: usize) -> Vec<usize> {
    let cos = deg.to_radians().cos();
    let in_cap = |p: Vec3| p.normalize().dot(Vec3::NEG_Y) > cos;
    (0..mesh.vertex_count()).filter(|&v| in_cap(mesh.positions[v]) == cap).step_by(stride).collect()
}

/// Checks E_indirect = Σ_{k=1..B} ρᵏ Φ/(4πR²) at vertices in the lit cap and far outside
/// it. Every vertex gets the same, because on a sphere the form factor from any patch to
/// any other is dA/(4πR²): the first bounce spreads the cap's light uniformly.
fn check_sphere_bounces(bounces: u32, samples: u32, per_vertex_tolerance: f64, mean_tolerance: f64) {
    let (mesh, light) = (inward_sphere(), centre_light());
    let mut vertices = sphere_vertices(&mesh, true, 25.0, 37);
    let cap = vertices.len();
    vertices.extend(sphere_vertices(&mesh, false, 70.0, 601));
    assert!(cap >= 8 && vertices.len() - cap >= 8, "{cap} in the cap, {} outside", vertices.len() - cap);
    let ts = TruthScene::new(&scene_of(mesh, light, top_down_camera()));
    let opts = PathOptions { bounces, spp: 1, seed: 11 };
    let results = irradiance_of_vertices(&ts, &vertices, samples, &opts);
    let (rho, area) = (SPHERE_ALBEDO as f64, 4.0 * PI * (SPHERE_RADIUS as f64).powi(2));
    let want: f64 = (1..=bounces).map(|k| rho.powi(k as i32) * spot_power(&light) / area).sum();
    let mut mean = 0.0;
    for (i, r) in results.iter().enumerate() {
        let got = r.indirect.x as f64;
        assert_eq!(r.indirect, Vec3::splat(r.indirect.x), "grey in, grey out");
        let direct_want = if i < cap { light.intensity as f64 / (SPHERE_RADIUS as f64).powi(2) } else { 0.0 };
        assert!(
            (r.direct.x as f64 - direct_want).abs() <= 1e-4 * direct_want,
            "{} vs {direct_want}",
            r.direct
        );
        assert!(
            rel_error(got, want) < per_vertex_tolerance,
            "B={bounces} vertex {}: {got} vs {want}",
            vertices[i]
        );
        mean += got / results.len() as f64;
    }
    assert!(rel_error(mean, want) < mean_tolerance, "B={bounces} mean {mean} vs {want}");
}

// The tolerances, measured rather than guessed (30 vertices, several seeds):
// - tessellation: the facets lie up to about 0.02% of R inside the sphere and their normals
//   are interpolated, which changes distances and cosines by O(edge angle²) ≈ 1e-3; with
//   65,536 samples per vertex the mean error was under 0.1%, so the bias is below that;
// - noise: one bounce is a smooth integrand over 64 × 64 jittered strata, the worst
//   vertex was off by 0.8% at 4,096 samples and the mean by 0.12%; for three bounces the
//   second and third are single unstratified paths, so at 16,384 samples the worst
//   vertex was off by 2.1% and the mean by 0.17%.
// Each bound is about twice the worst seen, and a wrong power, albedo or bounce count
// (a factor 1 + ρ or more) is far outside it.

#[test]
fn sphere_one_bounce_is_uniform_and_matches_the_form_factor() {
    check_sphere_bounces(1, 4096, 0.02, 0.005);
}

#[test]
fn sphere_three_bounces_sum_the_geometric_series() {
    check_sphere_bounces(3, 16_384, 0.04, 0.0075);
}

/// A camera inside the sphere, off its centre, looking up, away from the spot's cone:
/// every pixel sees wall that no direct light reaches.
fn camera_inside_the_sphere() -> Camera {
    Camera {
        position: Vec3::new(0.4, 0.2, -0.3),
        target: Vec3::new(0.4, 1.5, -0.3),
        up: Vec3::Z,
        fov_y: 40f32.to_radians(),
        near: 0.01,
        far: 10.0,
    }
}

/// Pixels of the camera inside the sphere, B bounces: each sees a point that the spot
/// does not light, whose indirect irradiance is the uniform Σ_{k=1..B} ρᵏ Φ/(4πR²) of
/// [`check_sphere_bounces`], so its radiance is ρ/π times that, whatever the point and
/// the camera's place: the camera rays, the pixels' strata and the continuation from a
/// pixel's first hit are what this checks, beyond the vertices' tests. The mean of the
/// central half of the pixels and of the outer half must each match, so that a bias that
/// grows with the camera ray's obliquity shows.
fn check_sphere_pixels(bounces: u32, spp: u32, tolerance: f64) {
    let (light, camera, size) = (centre_light(), camera_inside_the_sphere(), 24);
    let ts = TruthScene::new(&scene_of(inward_sphere(), light, camera));
    let image = render(&ts, &camera, size, size, &PathOptions { bounces, spp, seed: 5 }, false);
    let (rho, area) = (SPHERE_ALBEDO as f64, 4.0 * PI * (SPHERE_RADIUS as f64).powi(2));
    let irradiance: f64 = (1..=bounces).map(|k| rho.powi(k as i32) * spot_power(&light) / area).sum();
    let want = rho / PI * irradiance;
    let (mut sums, mut counts) = ([0.0; 2], [0u32; 2]);
    for (x, y) in (0..size).flat_map(|y| (0..size).map(move |x| (x, y))) {
        let got = image.pixel(x, y);
        assert_eq!(got, Vec3::splat(got.x), "({x}, {y}): grey in, grey out");
        let centre = (x as f32 - 11.5).hypot(y as f32 - 11.5) < 9.5;
        sums[usize::from(centre)] += f64::from(got.x);
        counts[usize::from(centre)] += 1;
    }
    for (part, (sum, count)) in ["outer", "central"].iter().zip(sums.iter().zip(counts)) {
        let mean = sum / f64::from(count);
        if bounces == 0 {
            assert_eq!(mean, 0.0, "no direct light reaches what the camera sees");
        } else {
            assert!(rel_error(mean, want) < tolerance, "B={bounces}, {part} pixels: {mean} vs {want}");
        }
    }
}

#[test]
fn pixels_inside_the_sphere_see_the_uniform_bounced_light() {
    // At 1,024 paths a pixel, the mean of each half (276 central pixels, 300 outer) was
    // within 1.1% of the closed form for B = 1, 2, 3 over eight seeds (each pixel alone
    // within about 30%: the spot lights a fifth of the sphere, so a path finds it one
    // time in five). The bound is about twice that; B = 2 against 3 differs by 17%.
    check_sphere_pixels(0, 4, 0.0);
    for bounces in 1..=3 {
        check_sphere_pixels(bounces, 1024, 0.02);
    }
}

// ---------------------------------------------------------------- the Cornell box

fn object_vertices(scene: &Scene, name: &str) -> Vec<usize> {
    let o = scene.object(name).unwrap();
    (o.first_vertex..o.first_vertex + o.vertex_count).collect()
}

#[test]
fn cornell_ceiling_is_lit_only_indirectly() {
    let scene = crate::scene::builtin("cornell").unwrap();
    let ts = TruthScene::new(&scene);
    let ceiling = object_vertices(&scene, "ceiling");
    let opts = PathOptions { bounces: 1, spp: 1, seed: 2 };
    for (v, r) in ceiling.iter().zip(irradiance_of_vertices(&ts, &ceiling, 256, &opts)) {
        // The spot points down from just under the ceiling: nothing reaches it directly.
        assert_eq!(r.direct, Vec3::ZERO, "vertex {v}");
        assert!(r.indirect.min_element() > 0.0, "vertex {v}: {}", r.indirect);
    }
}

#[test]
fn cornell_floor_under_the_light_gets_less_indirect_than_direct() {
    let scene = crate::scene::builtin("cornell").unwrap();
    let ts = TruthScene::new(&scene);
    let floor = object_vertices(&scene, "floor");
    let opts = PathOptions { bounces: 1, spp: 1, seed: 4 };
    let results = irradiance_of_vertices(&ts, &floor, 64, &opts);
    let brightest = results.iter().map(|r| r.direct.x).fold(0.0, f32::max);
    // At the foot of the spot: E = I/h² = 6/1.9².
    assert!(rel_error(brightest as f64, 6.0 / 1.9f64.powi(2)) < 1e-3, "{brightest}");
    let under: Vec<_> = results.iter().filter(|r| r.direct.x > 0.9 * brightest).collect();
    assert!(under.len() > 20, "{} vertices under the light", under.len());
    for r in under {
        assert!(r.indirect.cmplt(r.direct).all() && r.indirect.min_element() > 0.0, "{r:?}");
    }
}

#[test]
fn cornell_vertex_irradiance_covers_every_vertex_deterministically() {
    let scene = crate::scene::builtin("cornell").unwrap();
    let ts = TruthScene::new(&scene);
    let opts = PathOptions { bounces: 1, spp: 1, seed: 8 };
    let all = vertex_irradiance(&ts, 16, &opts);
    assert_eq!(all.len(), scene.mesh.vertex_count());
    assert!(all
        .iter()
        .all(|r| (r.direct + r.indirect).is_finite() && r.direct.min(r.indirect).min_element() >= 0.0));
    // A vertex's value is its own: the same listed alone or with all the others.
    let some = [0, 1234, all.len() - 1];
    assert_eq!(irradiance_of_vertices(&ts, &some, 16, &opts), some.map(|v| all[v]).to_vec());
}

#[test]
fn render_is_deterministic_per_seed_and_black_where_nothing_is_hit() {
    let scene = crate::scene::builtin("cornell").unwrap();
    let ts = TruthScene::new(&scene);
    let opts = PathOptions { bounces: 1, spp: 4, seed: 6 };
    let a = render(&ts, &scene.camera, 48, 27, &opts, false);
    assert_eq!(a, render(&ts, &scene.camera, 48, 27, &opts, false));
    assert_ne!(a, render(&ts, &scene.camera, 48, 27, &PathOptions { seed: 7, ..opts }, false));
    assert!(a.pixels.iter().all(|p| p.is_finite() && p.min_element() >= 0.0));
    // The room fills about half the frame; at 4 spp a few ceiling pixels (lit only by
    // the bounce) still draw no light at all.
    assert!(a.pixels.iter().filter(|p| p.max_element() > 0.0).count() > a.pixels.len() / 3);
    let away = Camera { target: scene.camera.position + Vec3::Z, ..scene.camera };
    assert!(render(&ts, &away, 16, 9, &opts, false).pixels.iter().all(|&p| p == Vec3::ZERO));
}

/// Not a check: `cargo test --lib truth_render_timing -- --ignored --nocapture` reports
/// how long a small render takes in the current profile.
#[test]
#[ignore]
fn truth_render_timing() {
    let scene = crate::scene::builtin("cornell").unwrap();
    let ts = TruthScene::new(&scene);
    for (width, height) in [(160, 90), (640, 360)] {
        let started = std::time::Instant::now();
        render(&ts, &scene.camera, width, height, &PathOptions { bounces: 1, spp: 16, seed: 1 }, false);
        eprintln!("{width}x{height}, 16 spp, B = 1: {:.2} s", started.elapsed().as_secs_f64());
    }
}
