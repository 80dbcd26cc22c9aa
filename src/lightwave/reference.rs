//! The CPU reference of the per-vertex lighting math (docs/rendering.md).
//!
//! This is the oracle the GPU gather shader is tested against, and the rayon baseline
//! the benchmark compares it with, so it favours being obviously right: one function
//! per formula, sums accumulated in f64.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::vpl::Vpl;
use crate::scene::{Aabb, SpotLight};

/// d_min as a fraction of the scene's bounding-box diagonal (see [`default_d_min`]).
pub const D_MIN_FRACTION: f32 = 0.03;

/// How a VPL's light falls off with the distance d to a receiver: 1 / max(d², d_min²).
/// With the surface wave's near field on, a VPL nearer than d_min gives nothing at all:
/// that region is traced instead (near_field.rs), and counting its VPLs too would count
/// its light twice. Beyond d_min the clamp never applies, so only the near field differs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Falloff {
    pub d_min: f32,
    pub near_field: bool,
}

impl Falloff {
    /// The clamp alone (the volume wave, and the surface wave with `--near-field off`).
    pub fn clamped(d_min: f32) -> Self {
        Falloff { d_min, near_field: false }
    }
    /// The clamp, and nothing from VPLs nearer than d_min.
    pub fn with_near_field(d_min: f32) -> Self {
        Falloff { d_min, near_field: true }
    }
    /// The squared distance under which a VPL gives nothing (0: none), as the shaders
    /// read it (`FrameUniforms.near_cut2`).
    pub fn cut2(self) -> f32 {
        if self.near_field {
            self.d_min * self.d_min
        } else {
            0.0
        }
    }
    /// 1/d² as clamped, or 0 inside the cut, for a squared distance `dist2`.
    pub fn inverse_square(self, dist2: f32) -> f32 {
        if dist2 < self.cut2() {
            0.0
        } else {
            1.0 / dist2.max(self.d_min * self.d_min)
        }
    }
}

/// Irradiance (rgb, W/m²) at point `x` with unit normal `n` from one VPL:
///
/// ```text
/// I_v · max(0, n·d̂) · e(χ) / max(|d|², d_min²),   d = p_v − x,  cos χ = ω_v·(−d̂)
/// ```
///
/// where e is the VPL's lobe: the volume wave's obliquity (1 + cos χ)/2, or a surface
/// VPL's max(0, cos χ); with the near field on, 0 for |d| < d_min ([`Falloff`]).
///
/// A receiver at the VPL itself (|d| = 0) gets nothing rather than NaN: its direction
/// is undefined, and the d_min clamp already caps what any nearby receiver gets.
pub fn vpl_irradiance(vpl: &Vpl, x: Vec3, n: Vec3, falloff: Falloff) -> Vec3 {
    let d = vpl.position() - x;
    let Some(to_vpl) = d.try_normalize() else {
        return Vec3::ZERO;
    };
    let cos_receiver = n.dot(to_vpl).max(0.0);
    let cos_chi = vpl.direction().dot(-to_vpl);
    vpl.radiant_intensity()
        * (cos_receiver * vpl.emission(cos_chi) * falloff.inverse_square(d.length_squared()))
}

/// Indirect irradiance at one vertex: the sum over all VPLs. Accumulated in f64 so the
/// oracle's own rounding stays far below the 1e-3 the GPU is held to.
pub fn gather_vertex(vpls: &[Vpl], x: Vec3, n: Vec3, falloff: Falloff) -> Vec3 {
    vpls.iter().map(|v| vpl_irradiance(v, x, n, falloff).as_dvec3()).sum::<DVec3>().as_vec3()
}

/// [`gather_vertex`] for every vertex, in parallel over vertices (the GPU's split too).
///
/// # Panics
/// If `positions` and `normals` differ in length.
pub fn gather_cpu(positions: &[Vec3], normals: &[Vec3], vpls: &[Vpl], falloff: Falloff) -> Vec<Vec3> {
    assert_eq!(positions.len(), normals.len(), "one normal per position");
    positions.par_iter().zip(normals.par_iter()).map(|(&x, &n)| gather_vertex(vpls, x, n, falloff)).collect()
}

/// The same gather written for speed, as the shaders are (the benchmark's fair CPU
/// side): f32 sums, both cosines from dot products with d and one inverse square root,
/// and VPLs behind the receiver's plane skipped. Equal to [`gather_cpu`] up to f32
/// rounding.
pub fn gather_cpu_fast(positions: &[Vec3], normals: &[Vec3], vpls: &[Vpl], falloff: Falloff) -> Vec<Vec3> {
    assert_eq!(positions.len(), normals.len(), "one normal per position");
    let (d_min2, cut2) = (falloff.d_min * falloff.d_min, falloff.cut2());
    // Unpacked once: the hot loop then reads plain vectors, and the lobe as the two
    // coefficients of max(0, a + b·cos χ) that the shaders derive from its code.
    let unpacked: Vec<(Vec3, Vec3, Vec3, f32, f32)> = vpls
        .iter()
        .map(|v| {
            let w = v.intensity[3];
            (v.position(), v.direction(), v.radiant_intensity(), 0.5 * (1.0 - w), 0.5 * (1.0 + w))
        })
        .collect();
    positions
        .par_iter()
        .zip(normals.par_iter())
        .map(|(&x, &n)| {
            let mut sum = Vec3::ZERO;
            for &(p, omega, intensity, a, b) in &unpacked {
                let d = p - x;
                let nd = n.dot(d);
                let dist2 = d.length_squared();
                if nd <= 0.0 || dist2 < cut2 {
                    continue;
                }
                let inv = dist2.sqrt().recip();
                let emission = (a - b * omega.dot(d) * inv).max(0.0);
                sum += intensity * (nd * inv * emission / dist2.max(d_min2));
            }
            sum
        })
        .collect()
}

/// Unshadowed direct irradiance from the spot (KHR_lights_punctual):
/// I·color·S(l̂)·max(0, n·(−l̂)) / |x − p_L|², l̂ = unit(x − p_L). A point at the light
/// itself gets 0, as in [`vpl_irradiance`].
pub fn direct_irradiance(light: &SpotLight, x: Vec3, n: Vec3) -> Vec3 {
    let to_x = x - light.position;
    let Some(l) = to_x.try_normalize() else {
        return Vec3::ZERO;
    };
    let cos_receiver = n.dot(-l).max(0.0);
    light.color * (light.intensity * light.angular_falloff(l) * cos_receiver / to_x.length_squared())
}

/// 0.03 × the bounds' diagonal. The clamp tames the singularities the thesis lists in its
/// Limitations (a VPL near a surface, e.g. where two walls meet, would otherwise flood it
/// with 1/d² light); tying it to the scene size makes it independent of units.
/// `bounds` must be non-empty (an inverted box gives an infinite d_min).
pub fn default_d_min(bounds: &Aabb) -> f32 {
    D_MIN_FRACTION * bounds.diagonal()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lightwave::vpl::{generate_wave, WaveParams};

    fn vpl(position: Vec3, direction: Vec3, intensity: f32) -> Vpl {
        Vpl::new(position, direction, Vec3::splat(intensity), 1, 0)
    }

    fn close(a: Vec3, b: Vec3, rel: f32) -> bool {
        (a - b).abs().max_element() <= rel * a.abs().max(b.abs()).max_element()
    }

    fn spot() -> SpotLight {
        SpotLight {
            position: Vec3::new(0.0, 2.0, 0.0),
            direction: Vec3::NEG_Y,
            inner_cone: 20f32.to_radians(),
            outer_cone: 35f32.to_radians(),
            intensity: 8.0,
            color: Vec3::new(1.0, 0.5, 0.25),
        }
    }

    #[test]
    fn vpl_straight_above_a_floor_point_gives_i_over_h_squared() {
        let (h, i) = (1.5, 3.0);
        let v = vpl(Vec3::new(0.2, h, -0.1), Vec3::NEG_Y, i);
        let e = vpl_irradiance(&v, Vec3::new(0.2, 0.0, -0.1), Vec3::Y, Falloff::clamped(0.01));
        assert!(close(e, Vec3::splat(i / (h * h)), 1e-6), "{e}");
    }

    #[test]
    fn receiver_behind_the_vpl_plane_is_lit_through_the_obliquity() {
        // VPL faces +Y; the receiver is below its plane, 45° off, facing the VPL.
        let v = vpl(Vec3::ZERO, Vec3::Y, 1.0);
        let x = Vec3::new(1.0, -1.0, 0.0);
        let n = (v.position() - x).normalize();
        let e = vpl_irradiance(&v, x, n, Falloff::clamped(0.01));
        let expected = 0.5 * (1.0 - std::f32::consts::FRAC_1_SQRT_2) / 2.0;
        assert!(e.x > 0.0 && (e.x - expected).abs() < 1e-6, "{e}");
    }

    #[test]
    fn receiver_straight_behind_the_vpl_gets_nothing() {
        // χ = 180°: O(χ) = 0 even though the receiver faces the VPL.
        let v = vpl(Vec3::ZERO, Vec3::Y, 1.0);
        let e = vpl_irradiance(&v, Vec3::new(0.0, -2.0, 0.0), Vec3::Y, Falloff::clamped(0.01));
        assert!(e.abs().max_element() < 1e-7, "{e}");
    }

    #[test]
    fn receiver_facing_away_gets_nothing() {
        let v = vpl(Vec3::new(0.0, 1.0, 0.0), Vec3::NEG_Y, 1.0);
        assert_eq!(vpl_irradiance(&v, Vec3::ZERO, Vec3::NEG_Y, Falloff::clamped(0.01)), Vec3::ZERO);
        let e = vpl_irradiance(&v, Vec3::ZERO, Vec3::X, Falloff::clamped(0.01));
        assert_eq!(e, Vec3::ZERO, "grazing: n·d̂ = 0");
    }

    #[test]
    fn d_min_clamps_close_receivers() {
        let (h, d_min) = (0.01, 0.1);
        let v = vpl(Vec3::new(0.0, h, 0.0), Vec3::NEG_Y, 2.0);
        let e = vpl_irradiance(&v, Vec3::ZERO, Vec3::Y, Falloff::clamped(d_min));
        assert!(close(e, Vec3::splat(2.0 / (d_min * d_min)), 1e-6), "{e}");
        // Beyond d_min the clamp does nothing.
        let far = vpl_irradiance(&v, Vec3::ZERO, Vec3::Y, Falloff::clamped(0.001));
        assert!(close(far, Vec3::splat(2.0 / (h * h)), 1e-5), "{far}");
    }

    #[test]
    fn with_the_near_field_a_vpl_nearer_than_d_min_gives_nothing_and_a_farther_one_is_unclamped() {
        let d_min = 0.1;
        let near = vpl(Vec3::new(0.0, 0.099, 0.0), Vec3::NEG_Y, 2.0);
        let far = vpl(Vec3::new(0.0, 0.101, 0.0), Vec3::NEG_Y, 2.0);
        let cut = Falloff::with_near_field(d_min);
        assert_eq!(vpl_irradiance(&near, Vec3::ZERO, Vec3::Y, cut), Vec3::ZERO);
        let e = vpl_irradiance(&far, Vec3::ZERO, Vec3::Y, cut);
        assert!(close(e, Vec3::splat(2.0 / (0.101 * 0.101)), 1e-5), "{e}");
        assert_eq!(e, vpl_irradiance(&far, Vec3::ZERO, Vec3::Y, Falloff::clamped(d_min)));
        assert_eq!((cut.cut2(), Falloff::clamped(d_min).cut2()), (d_min * d_min, 0.0));
        let fast = gather_cpu_fast(&[Vec3::ZERO], &[Vec3::Y], &[near, far], cut);
        assert!(close(fast[0], e, 1e-5), "{} vs {e}", fast[0]);
    }

    #[test]
    fn receiver_at_the_vpl_gets_zero_not_nan() {
        let v = vpl(Vec3::ONE, Vec3::Y, 1.0);
        assert_eq!(vpl_irradiance(&v, Vec3::ONE, Vec3::Y, Falloff::clamped(0.0)), Vec3::ZERO);
        assert_eq!(vpl_irradiance(&v, Vec3::ONE, Vec3::Y, Falloff::clamped(0.1)), Vec3::ZERO);
    }

    #[test]
    fn a_vpl_radiates_its_power_over_the_sphere() {
        // Receivers on a sphere around the VPL, facing it: E = I₀·O(χ)/r², and
        // ∮ E dA = 2π·I₀ = P_v. Equal-area cells (uniform in cos θ) make the midpoint
        // rule exact for O, which is linear in cos χ.
        let v = vpl(Vec3::new(0.3, 0.2, 0.1), Vec3::new(1.0, 2.0, 2.0) / 3.0, 1.7);
        let (r, bands, sectors) = (2.0f32, 64, 64);
        let mut flux = 0.0f64;
        for i in 0..bands {
            let cos_t = 1.0 - 2.0 * (i as f32 + 0.5) / bands as f32;
            let sin_t = (1.0 - cos_t * cos_t).sqrt();
            for j in 0..sectors {
                let phi = std::f32::consts::TAU * (j as f32 + 0.5) / sectors as f32;
                let out = Vec3::new(sin_t * phi.cos(), cos_t, sin_t * phi.sin());
                let e = vpl_irradiance(&v, v.position() + out * r, -out, Falloff::clamped(0.01));
                let area = 4.0 * std::f32::consts::PI * r * r / (bands * sectors) as f32;
                flux += f64::from(e.x * area);
            }
        }
        let power = f64::from(v.power().x);
        assert!((flux - power).abs() < 1e-4 * power, "{flux} vs {power}");
    }

    #[test]
    fn gather_is_the_sum_of_the_vpls() {
        let vpls = [
            vpl(Vec3::new(0.0, 1.0, 0.0), Vec3::NEG_Y, 1.0),
            vpl(Vec3::new(1.0, 0.5, 0.0), Vec3::NEG_X, 0.5),
            vpl(Vec3::new(-1.0, 2.0, 1.0), Vec3::Y, 2.0),
        ];
        let (x, n, d_min) = (Vec3::new(0.1, 0.0, 0.2), Vec3::Y, 0.05);
        let sum: Vec3 = vpls.iter().map(|v| vpl_irradiance(v, x, n, Falloff::clamped(d_min))).sum();
        assert!(close(gather_vertex(&vpls, x, n, Falloff::clamped(d_min)), sum, 1e-6));
        assert_eq!(gather_vertex(&[], x, n, Falloff::clamped(d_min)), Vec3::ZERO);
    }

    #[test]
    fn gather_cpu_matches_gather_vertex_everywhere() {
        let light = spot();
        let vpls = generate_wave(&light, &WaveParams::new(10, 5, 3.0));
        let positions: Vec<Vec3> =
            (0..200).map(|i| Vec3::new((i % 20) as f32 * 0.1 - 1.0, (i / 20) as f32 * 0.2, -0.5)).collect();
        let normals: Vec<Vec3> =
            (0..200).map(|i| Vec3::new((i as f32).sin(), 1.0, (i as f32).cos()).normalize()).collect();
        let got = gather_cpu(&positions, &normals, &vpls, Falloff::clamped(0.05));
        assert_eq!(got.len(), positions.len());
        for ((e, &x), &n) in got.iter().zip(&positions).zip(&normals) {
            assert_eq!(*e, gather_vertex(&vpls, x, n, Falloff::clamped(0.05)));
            assert!(e.is_finite() && e.min_element() >= 0.0);
        }
    }

    #[test]
    fn direct_on_the_axis_is_i_over_h_squared() {
        let light = spot();
        let e = direct_irradiance(&light, Vec3::ZERO, Vec3::Y);
        assert!(close(e, light.color * (light.intensity / 4.0), 1e-6), "{e}");
    }

    #[test]
    fn direct_outside_the_cone_or_facing_away_is_zero() {
        let light = spot();
        // 45° off the axis, outside the 35° outer cone.
        assert_eq!(direct_irradiance(&light, Vec3::new(2.0, 0.0, 0.0), Vec3::Y), Vec3::ZERO);
        assert_eq!(direct_irradiance(&light, Vec3::ZERO, Vec3::NEG_Y), Vec3::ZERO);
        assert_eq!(direct_irradiance(&light, light.position, Vec3::Y), Vec3::ZERO);
    }

    #[test]
    fn default_d_min_is_three_percent_of_the_diagonal() {
        let bounds = Aabb { min: Vec3::ZERO, max: Vec3::new(3.0, 4.0, 0.0) };
        assert!((default_d_min(&bounds) - 0.15).abs() < 1e-6);
    }
}

#[cfg(test)]
mod fast_tests {
    use super::*;

    #[test]
    fn the_fast_gather_equals_the_oracle() {
        let scene = crate::scene::builtin("cornell").unwrap();
        let reach = scene.bounds().farthest_corner_distance(scene.light.position);
        let vpls = crate::lightwave::vpl::generate_wave(
            &scene.light,
            &crate::lightwave::vpl::WaveParams::new(30, 5, reach),
        );
        let d_min = default_d_min(&scene.bounds());
        let (p, n) = (&scene.mesh.positions, &scene.mesh.normals);
        let (fast, oracle) = (
            gather_cpu_fast(p, n, &vpls, Falloff::clamped(d_min)),
            gather_cpu(p, n, &vpls, Falloff::clamped(d_min)),
        );
        let max = oracle.iter().map(|e| e.max_element()).fold(0.0, f32::max);
        for (f, o) in fast.iter().zip(&oracle) {
            assert!((*f - *o).abs().max_element() <= 1e-4 * o.max_element() + 1e-6 * max, "{f} vs {o}");
        }
    }
}
