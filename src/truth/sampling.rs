//! Random numbers and sample placement: a splitmix64 stream per pixel or vertex, jittered
//! strata in the unit square, and cosine-weighted hemisphere directions.
//!
//! Every pixel and every vertex seeds its own stream from (seed, stream, key), so a result
//! does not depend on how rayon schedules the work.
use glam::{Vec2, Vec3};
use std::f32::consts::TAU;

/// A splitmix64 generator: one add and a 64-bit finaliser per number, which passes
/// BigCrush and needs no dependency.
pub(super) struct Rng {
    state: u64,
}

/// splitmix64's increment (the golden ratio in 64 bits).
const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// splitmix64's output function: a bijective avalanche of all 64 bits.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// The stream for one (seed, stream, key): `stream` separates uses (pixels, vertices)
    /// so that the same key in two uses does not give the same numbers.
    pub(super) fn new(seed: u64, stream: u64, key: u64) -> Rng {
        Rng { state: mix(mix(seed ^ mix(stream.wrapping_add(GOLDEN_GAMMA))) ^ key) }
    }

    pub(super) fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN_GAMMA);
        mix(self.state)
    }

    /// Uniform in [0, 1): the top 24 bits, so every value is exact in f32 and 1 is never
    /// reached.
    pub(super) fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    pub(super) fn next_vec2(&mut self) -> Vec2 {
        Vec2::new(self.next_f32(), self.next_f32())
    }
}

/// The largest m with m² ≤ n.
fn isqrt(n: u32) -> u32 {
    let mut m = (n as f64).sqrt() as u32;
    while m * m > n {
        m -= 1;
    }
    while (m + 1) * (m + 1) <= n {
        m += 1;
    }
    m
}

/// Sample `i` of `count` in the unit square: the first m² (m = ⌊√count⌋) are jittered in
/// an m × m grid, the rest uniform. Every sample is uniform over the square on its own,
/// so the mean stays unbiased whatever `count` is; the grid only lowers the variance.
pub(super) fn stratified(i: u32, count: u32, rng: &mut Rng) -> Vec2 {
    let m = isqrt(count);
    let jitter = rng.next_vec2();
    if i < m * m {
        (Vec2::new((i % m) as f32, (i / m) as f32) + jitter) / m as f32
    } else {
        jitter
    }
}

/// A direction about the unit normal `n` with density cos θ / π, from `u` in [0, 1)²
/// (Malley's method: uniform on the disc, lifted to the hemisphere). The disc is mapped
/// by polar coordinates, which keeps neighbouring strata neighbours on the hemisphere.
pub(super) fn cosine_direction(n: Vec3, u: Vec2) -> Vec3 {
    let (t, b) = n.any_orthonormal_pair();
    let r = u.x.sqrt();
    let (sin, cos) = (TAU * u.y).sin_cos();
    let up = (1.0 - u.x).max(0.0).sqrt();
    (t * (r * cos) + b * (r * sin) + n * up).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_deterministic_and_distinct() {
        let draw = |seed, stream, key| {
            let mut rng = Rng::new(seed, stream, key);
            [rng.next_u64(), rng.next_u64()]
        };
        assert_eq!(draw(1, 2, 3), draw(1, 2, 3));
        assert_ne!(draw(1, 2, 3), draw(1, 2, 4));
        assert_ne!(draw(1, 2, 3), draw(1, 3, 3));
        assert_ne!(draw(1, 2, 3), draw(2, 2, 3));
    }

    #[test]
    fn isqrt_is_exact() {
        for n in 0..10_000 {
            let m = isqrt(n);
            assert!(m * m <= n && (m + 1) * (m + 1) > n, "{n}");
        }
    }

    #[test]
    fn strata_cover_the_square_once_each() {
        let mut rng = Rng::new(9, 0, 0);
        let mut seen = [false; 16];
        for i in 0..16 {
            let u = stratified(i, 16, &mut rng);
            assert!(u.cmpge(Vec2::ZERO).all() && u.cmplt(Vec2::ONE).all());
            let cell = (u.y * 4.0) as usize * 4 + (u.x * 4.0) as usize;
            assert!(!seen[cell], "cell {cell} twice");
            seen[cell] = true;
        }
    }

    #[test]
    fn cosine_directions_have_the_right_moments() {
        // For density cos θ / π: E[cos θ] = 2/3 and the directions stay in the hemisphere.
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        let mut rng = Rng::new(3, 0, 0);
        let count = 40_000;
        let mut mean_cos = 0.0;
        for i in 0..count {
            let d = cosine_direction(n, stratified(i, count, &mut rng));
            assert!((d.length() - 1.0).abs() < 1e-5);
            assert!(d.dot(n) >= -1e-6);
            mean_cos += d.dot(n) / count as f32;
        }
        assert!((mean_cos - 2.0 / 3.0).abs() < 1e-3, "{mean_cos}");
    }
}
