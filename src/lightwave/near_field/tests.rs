use super::*;
use crate::scene::{Mesh, NO_TEXTURE};
use glam::DVec3;

/// A floor (y = 0, 2×2 m) and a back wall (z = −1) meeting it, both albedo 0.6 (exactly
/// 153/255, so the 8-bit albedo costs nothing), under a spot 1 m above the floor's middle.
fn floor_and_wall() -> Scene {
    let mut scene = crate::scene::builtin("cornell").unwrap();
    let quad = |corners: [Vec3; 4], n: Vec3| (corners.to_vec(), vec![n; 4]);
    let (floor, floor_n) = quad(
        [
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(1.0, 0.0, -1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(-1.0, 0.0, 1.0),
        ],
        Vec3::Y,
    );
    let (wall, wall_n) = quad(
        [
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(1.0, 0.0, -1.0),
            Vec3::new(1.0, 2.0, -1.0),
            Vec3::new(-1.0, 2.0, -1.0),
        ],
        Vec3::Z,
    );
    scene.mesh = Mesh {
        positions: [floor, wall].concat(),
        normals: [floor_n, wall_n].concat(),
        albedo: vec![Vec3::splat(0.6); 8],
        indices: vec![0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7],
        uvs: Vec::new(),
        texture: vec![NO_TEXTURE; 8],
    };
    scene.objects.clear();
    scene.textures.clear();
    scene.light.position = Vec3::new(0.0, 1.0, 0.0);
    scene.light.direction = Vec3::NEG_Y;
    scene
}

/// The near field at receiver x (normal n) by quadrature over the floor: the integral
/// of L·cos θ_x·cos θ_y / d² over the floor points y nearer than `radius`, with L =
/// ρ/π·E_direct(y). Written from the definition, sharing nothing with the rays.
fn floor_quadrature(light: &SpotLight, x: Vec3, n: Vec3, radius: f32, albedo: f64) -> f64 {
    let cells = 1200;
    let step = 2.0 * f64::from(radius) / cells as f64;
    let (x, n) = (x.as_dvec3(), n.as_dvec3());
    let mut sum = 0.0;
    for i in 0..cells {
        for k in 0..cells {
            let y = DVec3::new(
                x.x - f64::from(radius) + (i as f64 + 0.5) * step,
                0.0,
                x.z - f64::from(radius) + (k as f64 + 0.5) * step,
            );
            let d = y - x;
            let dist2 = d.length_squared();
            if y.z < -1.0 || dist2 >= f64::from(radius * radius) {
                continue; // behind the wall, or not near
            }
            let dir = d / dist2.sqrt();
            let (cos_x, cos_y) = (n.dot(dir).max(0.0), dir.y.abs());
            let e_direct =
                f64::from(super::super::reference::direct_irradiance(light, y.as_vec3(), Vec3::Y).x);
            sum += albedo / std::f64::consts::PI * e_direct * cos_x * cos_y / dist2 * step * step;
        }
    }
    sum
}

#[test]
fn the_traced_near_field_of_a_wall_at_the_floor_matches_a_quadrature_of_the_floor() {
    let scene = floor_and_wall();
    let surfaces = SurfaceScene::new(&scene);
    let radius = 0.1;
    // Receivers on the wall 2, 5 and 9 cm above the floor, facing +z.
    for h in [0.02, 0.05, 0.09] {
        let x = Vec3::new(0.1, h, -1.0);
        let origin = x + Vec3::Z * 1e-5;
        let samples = near_samples_of(&surfaces, origin, Vec3::Z, radius, 16_384);
        let field = NearField { ranges: vec![[0, samples.len() as u32]], samples, rays_per_vertex: 16_384 };
        let traced = near_irradiance(&field, &scene.light, |_| 1.0)[0].x as f64;
        let exact = floor_quadrature(&scene.light, x, Vec3::Z, radius, 0.6);
        assert!(exact > 0.0);
        assert!((traced - exact).abs() <= 0.02 * exact, "h = {h}: traced {traced:.5}, quadrature {exact:.5}");
    }
}

#[test]
fn a_receiver_farther_than_the_radius_from_everything_has_no_near_samples() {
    let scene = floor_and_wall();
    let surfaces = SurfaceScene::new(&scene);
    let x = Vec3::new(0.0, 0.5, 0.0);
    assert!(near_samples_of(&surfaces, x, Vec3::Y, 0.1, 64).is_empty());
    assert!(near_samples_of(&surfaces, x, Vec3::NEG_Y, 0.1, 64).is_empty(), "the floor is 0.5 m away");
    // Within 0.6 m of a point 0.5 m above the floor: the rays within cos θ > 5/6 of the
    // normal, which cosine-distributed rays are a share 1 − (5/6)² = 0.306 of (19.6 of
    // 64), give or take the point set's stratification.
    let landed = near_samples_of(&surfaces, x, Vec3::NEG_Y, 0.6, 64).len();
    assert!((17..=23).contains(&landed), "{landed} of 64");
}

#[test]
fn the_field_is_traced_per_vertex_and_halves_its_rays_to_fit() {
    let scene = floor_and_wall();
    let surfaces = SurfaceScene::new(&scene);
    let full = trace_near_field(&surfaces, 0.3, NEAR_FIELD_RAYS);
    assert_eq!(full.ranges.len(), 8);
    let total: u32 = full.ranges.iter().map(|r| r[1]).sum();
    assert_eq!(total as usize, full.samples.len());
    assert!(full.ranges.windows(2).all(|w| w[1][0] == w[0][0] + w[0][1]), "ranges are contiguous");
    // The vertices on the edge where the wall meets the floor see the other surface.
    assert!(full.ranges[0][1] > 0 && full.ranges[4][1] > 0, "{:?}", full.ranges);
    let fitted = trace_to_fit(&surfaces, 0.3, full.samples.len() as u64 / 3);
    assert!(
        fitted.rays_per_vertex < NEAR_FIELD_RAYS
            && fitted.samples.len() as u64 <= full.samples.len() as u64 / 3
    );
    assert_eq!(fitted.weight(), 1.0 / fitted.rays_per_vertex as f32);
    assert_eq!(trace_to_fit(&surfaces, 0.3, u64::MAX), full);
}

#[test]
fn samples_hold_their_albedo_as_glsl_unpacks_it() {
    let s = NearSample::new(Vec3::new(1.0, 2.0, 3.0), Vec3::Y, Vec3::new(0.6, 1.5, -0.2));
    assert_eq!((s.position(), s.normal()), (Vec3::new(1.0, 2.0, 3.0), Vec3::Y));
    // unpackUnorm4x8: each byte / 255, x in the low byte; packing clamps to [0, 1].
    assert_eq!(s.albedo(), Vec3::new(153.0 / 255.0, 1.0, 0.0));
    assert_eq!(s.albedo, 153 | (255 << 8) | (255 << 24));
}

#[test]
fn the_cache_traces_again_only_when_an_object_moves() {
    let mut scene = crate::scene::builtin("cornell").unwrap();
    let mut cache = NearFieldCache::default();
    let surfaces = SurfaceScene::new(&scene);
    assert!(cache.get(&scene, &surfaces, 0.1, u64::MAX).1);
    assert!(!cache.get(&scene, &surfaces, 0.1, u64::MAX).1);
    scene.light.position.x += 0.1;
    assert!(!cache.get(&scene, &surfaces, 0.1, u64::MAX).1, "the light alone moved");
    let before = cache.field().clone();
    scene.objects[5].transform = Mat4::from_translation(Vec3::new(0.2, 0.0, 0.0));
    let moved = SurfaceScene::new(&scene);
    assert!(cache.get(&scene, &moved, 0.1, u64::MAX).1, "an object moved");
    assert_ne!(&before, cache.field());
    assert_eq!(cache.generation, 2);
}
