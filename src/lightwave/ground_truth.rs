//! The exact-visibility reference (being written; a brute-force version for now).
use super::vpl::Vpl;
use crate::scene::{raycast, Mesh};
use glam::Vec3;

/// Per-vertex indirect irradiance with each VPL's visibility decided by a ray cast
/// against `mesh` (world space).
pub fn reference_irradiance(
    mesh: &Mesh,
    positions: &[Vec3],
    normals: &[Vec3],
    vpls: &[Vpl],
    d_min: f32,
) -> Vec<Vec3> {
    positions
        .iter()
        .zip(normals)
        .map(|(&x, &n)| {
            let origin = x + n * 1e-3;
            vpls.iter()
                .filter(|v| !raycast::occluded(mesh, origin, v.position(), 1e-3))
                .map(|v| super::reference::vpl_irradiance(v, x, n, d_min))
                .sum()
        })
        .collect()
}
