//! The per-vertex gather as fast as we can make it run on the CPU: the benchmark's honest
//! opponent for the GPU shader (`bench --gather`).
//!
//! Why not [`super::reference::gather_cpu_fast`]: it evaluates one VPL at a time from an
//! array of structs, with a branch per VPL, and reaches about 0.4–0.5 G evaluations/s on
//! the two AVX-512 cores here, a tenth of what the arithmetic allows. A ratio against a
//! slow opponent says little. This one:
//! - stores the VPLs as *blocks of 16 in struct-of-arrays order*, so each of a VPL's ten
//!   numbers for 16 VPLs is one contiguous run of 64 bytes: one AVX-512 register;
//! - evaluates the 16 VPLs of a block in 16 independent lanes with no branch (a VPL that
//!   contributes nothing is a select to 0, not a jump) and keeps 16 partial sums per
//!   channel, so the compiler needs no reassociation to vectorise the loop;
//! - is compiled for AVX-512 and for AVX2 + FMA beside the baseline, and picks the best
//!   the CPU has at run time (`multiversion`), so the binary stays portable;
//! - runs on all cores (rayon, chunks of vertices).
//!
//! It computes what the oracle does, in f32: `bench --gather` checks it against the f64
//! oracle to 1e-3 relative before it times anything, like the GPU.
use super::reference::Falloff;
use super::vpl::Vpl;
use glam::Vec3;
use multiversion::multiversion;
use rayon::prelude::*;

/// VPLs per block: one AVX-512 register of f32.
const LANES: usize = 16;
/// Vertices per rayon task: enough to amortise the dispatch, small enough to balance.
const VERTICES_PER_TASK: usize = 64;

/// 16 VPLs, each quantity contiguous. Emission is max(0, a − b·(ω·d)/|d|), the lobe's
/// two coefficients (as the shaders derive them from its code).
#[derive(Clone, Copy, Default)]
struct Block {
    px: [f32; LANES],
    py: [f32; LANES],
    pz: [f32; LANES],
    ox: [f32; LANES],
    oy: [f32; LANES],
    oz: [f32; LANES],
    r: [f32; LANES],
    g: [f32; LANES],
    b: [f32; LANES],
    lobe_a: [f32; LANES],
    lobe_b: [f32; LANES],
}

/// The VPLs in blocks; the last block is padded with zero-intensity VPLs, which add 0.
fn blocks(vpls: &[Vpl]) -> Vec<Block> {
    vpls.chunks(LANES)
        .map(|chunk| {
            let mut block = Block::default();
            for (l, v) in chunk.iter().enumerate() {
                let (p, o, i, w) = (v.position(), v.direction(), v.radiant_intensity(), v.intensity[3]);
                (block.px[l], block.py[l], block.pz[l]) = (p.x, p.y, p.z);
                (block.ox[l], block.oy[l], block.oz[l]) = (o.x, o.y, o.z);
                (block.r[l], block.g[l], block.b[l]) = (i.x, i.y, i.z);
                (block.lobe_a[l], block.lobe_b[l]) = (0.5 * (1.0 - w), 0.5 * (1.0 + w));
            }
            block
        })
        .collect()
}

/// Indirect irradiance at every vertex from `vpls`: the oracle's value
/// ([`super::reference::gather_cpu`]) up to f32 rounding.
///
/// # Panics
/// If `positions` and `normals` differ in length.
pub fn gather_cpu_simd(positions: &[Vec3], normals: &[Vec3], vpls: &[Vpl], falloff: Falloff) -> Vec<Vec3> {
    assert_eq!(positions.len(), normals.len(), "one normal per position");
    let blocks = blocks(vpls);
    let limits = (falloff.d_min * falloff.d_min, falloff.cut2());
    let mut out = vec![Vec3::ZERO; positions.len()];
    out.par_chunks_mut(VERTICES_PER_TASK).enumerate().for_each(|(task, out)| {
        let first = task * VERTICES_PER_TASK;
        let range = first..first + out.len();
        gather_vertices(&blocks, &positions[range.clone()], &normals[range], out, limits);
    });
    out
}

/// The gather of a run of vertices, compiled once per instruction set.
#[multiversion(targets("x86_64+avx512f+avx512vl+fma", "x86_64+avx2+fma"))]
fn gather_vertices(
    blocks: &[Block],
    positions: &[Vec3],
    normals: &[Vec3],
    out: &mut [Vec3],
    limits: (f32, f32),
) {
    for ((x, n), e) in positions.iter().zip(normals).zip(out.iter_mut()) {
        *e = gather_vertex(blocks, *x, *n, limits);
    }
}

/// One vertex: 16 lanes of partial sums per channel, added up at the end.
#[inline(always)]
fn gather_vertex(blocks: &[Block], x: Vec3, n: Vec3, (d_min2, cut2): (f32, f32)) -> Vec3 {
    let (mut sr, mut sg, mut sb) = ([0f32; LANES], [0f32; LANES], [0f32; LANES]);
    for b in blocks {
        for l in 0..LANES {
            let (dx, dy, dz) = (b.px[l] - x.x, b.py[l] - x.y, b.pz[l] - x.z);
            let nd = n.x * dx + n.y * dy + n.z * dz;
            let dist2 = dx * dx + dy * dy + dz * dz;
            let inv = 1.0 / dist2.sqrt();
            let omega_d = b.ox[l] * dx + b.oy[l] * dy + b.oz[l] * dz;
            let emission = (b.lobe_a[l] - b.lobe_b[l] * omega_d * inv).max(0.0);
            // Behind the receiver (which covers |d| = 0, where inv is infinite) or inside
            // the near field's cut: a select to 0, so no NaN reaches the sums.
            let lit = nd > 0.0 && dist2 >= cut2;
            let weight = if lit { nd * inv * emission / dist2.max(d_min2) } else { 0.0 };
            sr[l] += b.r[l] * weight;
            sg[l] += b.g[l] * weight;
            sb[l] += b.b[l] * weight;
        }
    }
    Vec3::new(sr.iter().sum(), sg.iter().sum(), sb.iter().sum())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lightwave::reference::gather_cpu;
    use crate::lightwave::vpl::{generate_wave, WaveParams};

    fn agree(fast: &[Vec3], oracle: &[Vec3]) {
        let max = oracle.iter().map(|e| e.max_element()).fold(0.0, f32::max);
        for (v, (f, o)) in fast.iter().zip(oracle).enumerate() {
            let err = (*f - *o).abs().max_element();
            assert!(err <= 1e-4 * o.max_element() + 1e-6 * max, "vertex {v}: {f} vs {o}");
        }
    }

    #[test]
    fn the_simd_gather_equals_the_oracle_for_both_lobes_and_the_near_field_cut() {
        let scene = crate::scene::builtin("cornell").unwrap();
        let light = scene.light;
        // 1,625 volume VPLs (not a multiple of 16: the padding is exercised) and a few
        // Lambertian ones on the floor, some nearer to its vertices than d_min.
        let mut vpls = generate_wave(&light, &WaveParams::new(10, 5, 3.0));
        assert_ne!(vpls.len() % LANES, 0);
        vpls.extend((0..20).map(|i| {
            let p = Vec3::new(-0.9 + 0.09 * i as f32, 0.01, 0.3);
            Vpl::with_lobe(
                p,
                Vec3::Y,
                Vec3::new(0.2, 0.1, 0.05),
                1,
                i,
                crate::lightwave::vpl::Lobe::Lambertian,
            )
        }));
        let (p, n) = (&scene.mesh.positions, &scene.mesh.normals);
        for falloff in [Falloff::clamped(0.1), Falloff::with_near_field(0.1)] {
            agree(&gather_cpu_simd(p, n, &vpls, falloff), &gather_cpu(p, n, &vpls, falloff));
        }
        assert!(gather_cpu_simd(p, n, &[], Falloff::clamped(0.1)).iter().all(|e| *e == Vec3::ZERO));
    }

    #[test]
    fn a_receiver_at_a_vpl_gets_nothing_rather_than_nan() {
        let v = Vpl::new(Vec3::ONE, Vec3::Y, Vec3::ONE, 1, 0);
        let e = gather_cpu_simd(&[Vec3::ONE], &[Vec3::Y], &[v], Falloff::clamped(0.0));
        assert_eq!(e, vec![Vec3::ZERO]);
    }
}
