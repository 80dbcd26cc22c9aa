//! The wave against the thesis's tables (VPL counts) and against its own promises: rays
//! at their angles, cells that tile the hemisphere, shells that share power exactly.
use super::*;
use crate::scene::SpotLight;
use glam::DVec3;
use std::f64::consts::PI;

fn light_along(direction: Vec3) -> SpotLight {
    SpotLight {
        position: Vec3::new(0.1, 1.9, -0.2),
        direction: direction.normalize(),
        inner_cone: 30f32.to_radians(),
        outer_cone: 60f32.to_radians(),
        intensity: 12.0,
        color: Vec3::new(1.0, 0.9, 0.7),
    }
}

fn light() -> SpotLight {
    light_along(Vec3::new(0.3, -1.0, 0.2))
}

/// Angle between unit vectors, well conditioned near 0 (unlike acos).
fn angle(u: Vec3, v: Vec3) -> f32 {
    u.cross(v).length().atan2(u.dot(v))
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs())
}

const THESIS_TABLE: [(u32, u32, usize); 10] = [
    (5, 5, 6485),
    (10, 5, 1625),
    (30, 5, 185),
    (45, 5, 85),
    (90, 5, 25),
    (5, 1, 1297),
    (5, 2, 2594),
    (5, 3, 3891),
    (5, 4, 5188),
    (5, 6, 7782),
];

#[test]
fn vpl_count_matches_thesis_tables() {
    for (a, k, total) in THESIS_TABLE {
        assert_eq!(vpl_count(a, k), total, "a = {a}, K = {k}");
    }
}

#[test]
fn generate_wave_len_matches_thesis_tables() {
    for (a, k, total) in THESIS_TABLE {
        let wave = generate_wave(&light(), &WaveParams::new(a, k, 3.0));
        assert_eq!(wave.len(), total, "a = {a}, K = {k}");
    }
}

#[test]
fn vpl_is_three_vec4() {
    assert_eq!(std::mem::size_of::<Vpl>(), 48);
    assert_eq!(std::mem::align_of::<Vpl>(), 4);
}

#[test]
fn rays_come_pole_first_then_rings_in_order() {
    let a = 10;
    let rays = rays(&light(), a);
    assert_eq!(rays.len(), rays_per_shell(a));
    assert_eq!((rays[0].elevation_deg, rays[0].azimuth_deg), (0, 0));
    for ring in 1..=90 / a {
        for step in 0..360 / a {
            let r = rays[ray_index(a, ring, step)];
            assert_eq!((r.elevation_deg, r.azimuth_deg), (ring * a, step * a));
        }
    }
}

#[test]
fn every_ray_is_at_its_rings_angle_from_the_axis() {
    // Includes axes near ±Z, where the frame switches helper.
    for dir in [Vec3::new(0.3, -1.0, 0.2), Vec3::NEG_Y, Vec3::Z, Vec3::new(0.1, 0.0, -1.0)] {
        let l = light_along(dir);
        for a in VALID_ANGLES {
            for r in rays(&l, a) {
                assert!((r.direction.length() - 1.0).abs() < 1e-6);
                let theta = (r.elevation_deg as f32).to_radians();
                let err = (angle(r.direction, l.direction) - theta).abs();
                assert!(err < 1e-4, "a = {a}, θ = {}, err = {err}", r.elevation_deg);
            }
        }
    }
}

#[test]
fn azimuths_are_spaced_by_the_angle_step_from_t() {
    let l = light();
    let (t, b) = ray_frame(l.direction);
    for a in [5, 30, 45] {
        for r in rays(&l, a).iter().skip(1) {
            let side = r.direction - l.direction * r.direction.dot(l.direction);
            let phi = side.dot(b).atan2(side.dot(t)).to_degrees().rem_euclid(360.0);
            let mut err = (phi - r.azimuth_deg as f32).abs();
            err = err.min(360.0 - err);
            assert!(err < 1e-3, "a = {a}, φ = {} got {phi}", r.azimuth_deg);
        }
    }
}

#[test]
fn frame_is_orthonormal_and_right_handed() {
    for axis in [Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z, Vec3::new(1.0, 2.0, -3.0).normalize()] {
        let (t, b) = ray_frame(axis);
        assert!(t.dot(axis).abs() < 1e-6 && b.dot(axis).abs() < 1e-6 && t.dot(b).abs() < 1e-6);
        assert!((t.length() - 1.0).abs() < 1e-6 && (b.length() - 1.0).abs() < 1e-6);
        assert!(t.cross(b).distance(axis) < 1e-6);
    }
}

#[test]
fn ring_90_is_perpendicular_to_the_axis() {
    let l = light();
    let rim: Vec<Ray> = rays(&l, 5).into_iter().filter(|r| r.elevation_deg == 90).collect();
    assert_eq!(rim.len(), 72);
    for r in rim {
        assert!(r.direction.dot(l.direction).abs() < 1e-6);
    }
}

#[test]
fn solid_angles_sum_to_the_hemisphere() {
    for a in VALID_ANGLES {
        let total: f64 = rays(&light(), a).iter().map(|r| f64::from(r.solid_angle)).sum();
        assert!(close(total, 2.0 * PI, 1e-4), "a = {a}: {total}");
    }
}

#[test]
fn shell_radii_are_log_spaced_and_end_at_reach() {
    let (k_count, reach) = (5, 4.0);
    assert_eq!(shell_radius(k_count, k_count, reach), reach);
    for k in 1..=k_count {
        let expected = reach * (1.0 + k as f32).ln() / 6f32.ln();
        assert!((shell_radius(k, k_count, reach) - expected).abs() < 1e-6);
    }
    // Log spacing: the gaps shrink outward.
    let r: Vec<f32> = (1..=k_count).map(|k| shell_radius(k, k_count, reach)).collect();
    assert!(r.windows(3).all(|w| w[2] - w[1] < w[1] - w[0]));
}

#[test]
fn vpls_sit_on_their_shells_along_their_rays() {
    let (l, p) = (light(), WaveParams::new(30, 4, 2.5));
    let rays = rays(&l, p.angle_deg);
    for (i, v) in generate_wave(&l, &p).iter().enumerate() {
        assert_eq!((v.ray(), v.shell() as usize), (i / 4, i % 4 + 1));
        let ray = rays[v.ray()];
        assert_eq!(v.direction(), ray.direction);
        let expected = l.position + ray.direction * shell_radius(v.shell(), 4, 2.5);
        assert!(v.position().distance(expected) < 1e-5);
        assert_eq!(v.intensity[3], 0.0);
    }
}

#[test]
fn shell_weights_drop_exponentially() {
    assert_eq!(shell_weight(1, 1.0), 1.0);
    assert!((shell_weight(3, 1.0) - (-2f32).exp()).abs() < 1e-7);
    assert!((shell_weight(4, 0.5) - (-1.5f32).exp()).abs() < 1e-7);
    assert_eq!(shell_weight(5, 0.0), 1.0);
    // Within a ray, shell k+1 carries e^-λ of shell k.
    let l = light();
    let p = WaveParams { lambda: 0.7, ..WaveParams::new(10, 5, 3.0) };
    let wave = generate_wave(&l, &p);
    for pair in wave[..5].windows(2) {
        let ratio = pair[1].radiant_intensity().x / pair[0].radiant_intensity().x;
        assert!((ratio - (-0.7f32).exp()).abs() < 1e-5);
    }
}

#[test]
fn wave_carries_the_stated_fraction_of_the_light_power() {
    let l = light();
    for (a, k, lambda, f) in [(5, 5, 1.0, 0.5), (30, 1, 0.0, 1.0), (9, 7, 2.5, 0.25)] {
        let p = WaveParams { lambda, power_fraction: f, ..WaveParams::new(a, k, 3.0) };
        let total = generate_wave(&l, &p).iter().map(|v| v.power().as_dvec3()).sum::<DVec3>();
        let expected = light_power(&l, a).as_dvec3() * f64::from(f);
        for c in 0..3 {
            assert!(close(total[c], expected[c], 1e-5), "a = {a}: {total} vs {expected}");
        }
    }
}

#[test]
fn light_power_matches_the_spot_integral_and_not_the_ray_density() {
    // A hard cone (inner = outer) of half angle α radiates I·2π(1 − cos α). With
    // α = 42.5° the cone's edge is a cell edge for both a = 1 and a = 5, so the
    // discretised power is exact for both, though they differ 25× in ray count.
    let mut l = light();
    (l.inner_cone, l.outer_cone) = (42.5f32.to_radians(), 42.5f32.to_radians());
    let exact = f64::from(l.intensity) * 2.0 * PI * (1.0 - 42.5f64.to_radians().cos());
    for a in [1, 5] {
        let power = light_power(&l, a);
        assert!(close(f64::from(power.x), exact, 1e-3), "a = {a}: {power} vs {exact}");
        assert!(close(f64::from(power.z), exact * 0.7, 1e-3), "colour scales power");
    }
}

#[test]
fn validation_reports_each_bad_field() {
    let ok = WaveParams::new(5, 5, 3.0);
    assert_eq!(ok.validate(), Ok(()));
    assert_eq!((ok.lambda, ok.power_fraction), (1.0, 0.5));
    let with = |f: fn(&mut WaveParams)| {
        let mut p = ok;
        f(&mut p);
        p.validate()
    };
    assert_eq!(with(|p| p.angle_deg = 0), Err(WaveError::AngleZero));
    for a in [7, 91, 360] {
        let mut p = ok;
        p.angle_deg = a;
        assert_eq!(p.validate(), Err(WaveError::AngleDoesNotDivide90(a)));
    }
    assert_eq!(with(|p| p.vpls_per_ray = 0), Err(WaveError::VplsPerRayOutOfRange(0)));
    assert_eq!(with(|p| p.vpls_per_ray = 17), Err(WaveError::VplsPerRayOutOfRange(17)));
    assert_eq!(with(|p| p.vpls_per_ray = 16), Ok(()));
    assert_eq!(with(|p| p.reach = 0.0), Err(WaveError::ReachNotPositive(0.0)));
    assert!(with(|p| p.reach = f32::NAN).is_err());
    assert_eq!(with(|p| p.lambda = -1.0), Err(WaveError::LambdaNegative(-1.0)));
    assert_eq!(with(|p| p.power_fraction = 0.0), Err(WaveError::PowerFractionOutOfRange(0.0)));
    assert_eq!(with(|p| p.power_fraction = 1.5), Err(WaveError::PowerFractionOutOfRange(1.5)));
}

#[test]
fn valid_angles_are_exactly_the_divisors_of_90() {
    let divisors: Vec<u32> = (1..=360).filter(|a| validate_angle(*a).is_ok()).collect();
    assert_eq!(divisors, VALID_ANGLES);
    let message = WaveError::AngleDoesNotDivide90(7).to_string();
    assert!(message.starts_with("--angle 7 must divide 90"));
    assert!(message.contains("1, 2, 3, 5, 6, 9, 10, 15, 18, 30, 45 or 90"));
}

#[test]
fn integrated_shadow_vpls_pick_the_pole_and_four_rays_near_45() {
    let l = light();
    // (a, K, expected ring θ, expected shell)
    for (a, k, theta, shell) in
        [(5, 5, 45, 1), (10, 5, 40, 1), (30, 2, 30, 1), (45, 1, 45, 1), (90, 6, 90, 1), (2, 4, 44, 1)]
    {
        let p = WaveParams::new(a, k, 3.0);
        let (wave, rays) = (generate_wave(&l, &p), rays(&l, a));
        let picked = integrated_shadow_vpls(&p).map(|i| wave[i]);
        assert!(picked.iter().all(|v| v.shell() == shell), "a = {a}, K = {k}");
        assert_eq!(picked[0].ray(), 0);
        for (v, phi) in picked[1..].iter().zip([0, 90, 180, 270]) {
            let r = rays[v.ray()];
            assert_eq!((r.elevation_deg, r.azimuth_deg), (theta, phi), "a = {a}");
        }
    }
}

#[test]
fn picking_among_a_full_wave_gives_the_fixed_choice_and_a_gap_takes_the_nearest_ray() {
    let l = light();
    for (a, k) in [(5, 5), (10, 2), (45, 1), (90, 3)] {
        let p = WaveParams::new(a, k, 3.0);
        let wave = generate_wave(&l, &p);
        assert_eq!(integrated_shadow_vpls_among(&wave, &l, a), integrated_shadow_vpls(&p).to_vec());
    }
    // Without the pole's VPLs, the first pick is the innermost VPL of a ray on ring 1.
    let p = WaveParams::new(10, 2, 3.0);
    let wave: Vec<Vpl> = generate_wave(&l, &p).into_iter().filter(|v| v.ray() != 0).collect();
    let picked = integrated_shadow_vpls_among(&wave, &l, 10);
    assert_eq!(picked.len(), 5);
    assert_eq!(rays(&l, 10)[wave[picked[0]].ray()].elevation_deg, 10);
    assert!(picked.iter().all(|&i| wave[i].shell() == INTEGRATED_SHELL));
    assert!(integrated_shadow_vpls_among(&[], &l, 10).is_empty());
}

#[test]
fn lobes_emit_by_their_formula_and_conserve_their_power() {
    let v = Vpl::new(Vec3::ZERO, Vec3::Y, Vec3::ONE, 1, 0);
    let s = Vpl::with_lobe(Vec3::ZERO, Vec3::Y, Vec3::ONE, 1, 0, Lobe::Lambertian);
    assert_eq!((v.lobe(), s.lobe()), (Lobe::Obliquity, Lobe::Lambertian));
    for c in [-1.0, -0.5, 0.0, 0.3, 1.0] {
        assert!((v.emission(c) - obliquity(c)).abs() < 1e-7);
        assert!((s.emission(c) - f32::max(c, 0.0)).abs() < 1e-7);
    }
    // Numerically: ∫ e(χ) dΩ = 2π ∫ e(c) dc over c in [-1, 1] is the lobe's integral.
    for vpl in [v, s] {
        let n = 20_000;
        let sum: f64 =
            (0..n).map(|i| f64::from(vpl.emission(-1.0 + 2.0 * (i as f32 + 0.5) / n as f32))).sum();
        let integral = 2.0 * PI * sum * 2.0 / n as f64;
        assert!(close(integral, f64::from(vpl.lobe().integral()), 1e-4), "{integral}");
        assert!(close(f64::from(vpl.power().x), f64::from(vpl.lobe().integral()), 1e-7));
    }
}

#[test]
#[should_panic(expected = "--angle 7 must divide 90")]
fn generate_wave_refuses_invalid_parameters() {
    generate_wave(&light(), &WaveParams::new(7, 5, 3.0));
}
