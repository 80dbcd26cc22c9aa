//! Per-vertex irradiance: the truth for the per-vertex lighting the renderer computes.
use super::sampling::{cosine_direction, stratified, Rng};
use super::world::TruthScene;
use super::PathOptions;
use glam::Vec3;
use rayon::prelude::*;
use std::f32::consts::PI;

/// Separates the vertices' random streams from the pixels' (see [`Rng::new`]).
const VERTEX_STREAM: u64 = 2;

/// Irradiance at one vertex (rgb, W/m²), so that the radiance leaving it is
/// L = ρ/π·(direct + indirect).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VertexIrradiance {
    /// Straight from the spot, shadowed by a ray.
    pub direct: Vec3,
    /// Arriving after 1..=B bounces (zero for B = 0).
    pub indirect: Vec3,
}

/// Direct and indirect irradiance at every vertex of the scene (world space), in
/// parallel. The indirect part is `samples` stratified cosine-weighted directions about
/// the vertex normal, each followed by a path of the remaining B − 1 bounces.
pub fn vertex_irradiance(ts: &TruthScene, samples: u32, opts: &PathOptions) -> Vec<VertexIrradiance> {
    let all: Vec<usize> = (0..ts.vertex_count()).collect();
    irradiance_of_vertices(ts, &all, samples, opts)
}

/// [`vertex_irradiance`] of the listed vertices only, in their order. A vertex's result
/// does not depend on which others are listed (its random stream is its own).
pub(super) fn irradiance_of_vertices(
    ts: &TruthScene,
    vertices: &[usize],
    samples: u32,
    opts: &PathOptions,
) -> Vec<VertexIrradiance> {
    let inward = inward_directions(ts);
    vertices.par_iter().map(|&v| irradiance_at(ts, v, inward[v], samples, opts)).collect()
}

fn irradiance_at(
    ts: &TruthScene,
    v: usize,
    inward: Vec3,
    samples: u32,
    opts: &PathOptions,
) -> VertexIrradiance {
    let (p, n) = (ts.positions[v], ts.normals[v]);
    // Off the surface along the normal, and into one of the vertex's own triangles: a
    // vertex where a floor meets a wall, pushed along the floor's normal alone, would
    // stay in the wall's plane, and rays from it would graze through the wall.
    let origin = p + (n + inward) * ts.epsilon;
    let direct = ts.direct_irradiance(p, n, origin);
    if opts.bounces == 0 || samples == 0 {
        return VertexIrradiance { direct, indirect: Vec3::ZERO };
    }
    let mut rng = Rng::new(opts.seed, VERTEX_STREAM, v as u64);
    let mut sum = Vec3::ZERO;
    for i in 0..samples {
        let dir = cosine_direction(n, stratified(i, samples, &mut rng));
        sum += ts.incoming_radiance(origin, dir, f32::INFINITY, opts.bounces - 1, &mut rng);
    }
    // E = ∫ L cos dω, and with pdf cos/π each sample estimates π·L.
    VertexIrradiance { direct, indirect: sum * (PI / samples as f32) }
}

/// Per vertex, the unit direction from it towards the centroid of the first triangle
/// that uses it (zero for a vertex no triangle uses).
fn inward_directions(ts: &TruthScene) -> Vec<Vec3> {
    let mut inward = vec![None; ts.vertex_count()];
    for t in 0..ts.indices.len() / 3 {
        let corners = ts.triangle(t).map(|v| v as usize);
        let centroid = corners.iter().map(|&v| ts.positions[v]).sum::<Vec3>() / 3.0;
        for v in corners {
            inward[v].get_or_insert_with(|| (centroid - ts.positions[v]).normalize_or_zero());
        }
    }
    inward.into_iter().map(Option::unwrap_or_default).collect()
}
