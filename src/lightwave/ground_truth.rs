//! The exact-visibility reference: the same VPLs and the same per-vertex gather as the
//! GPU ([`super::reference::vpl_irradiance`]), but each VPL's visibility to
//! each vertex decided by a shadow ray cast on the CPU through a [`Bvh`], in parallel
//! over vertices. It is the ground truth that every visibility approximation (accurate,
//! integrated, clustered) is judged by in `lightwave compare`.
//!
//! The ray-cast rule:
//! - a VPL that contributes nothing anyway (behind the receiver's plane, n·d̂ ≤ 0; no
//!   power; straight behind its own front, O = 0) casts no ray, which skips about half
//!   of them;
//! - the ray starts a small ε (relative to the scene size) off the receiver, along its
//!   normal and, where the vertex is a corner of a triangle, towards that triangle's
//!   centroid. The second nudge matters where two surfaces meet: a vertex on the
//!   floor/wall edge moved along the floor's normal alone stays in the wall's plane,
//!   and a ray to a VPL behind that wall would graze through it;
//! - the receiver is in shadow if any triangle is hit strictly between the origin and
//!   ε short of the VPL.
use super::reference::{vpl_irradiance, Falloff};
use super::vpl::Vpl;
use crate::scene::bvh::Bvh;
use crate::scene::Mesh;
use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// ε as a fraction of the scene's bounding-box diagonal: 0.35 mm in the 2 m Cornell box,
/// far above f32 rounding at that scale and far below any gap in the scene.
pub const RAY_EPSILON_FRACTION: f32 = 1e-4;

/// What a reference computation did, for reporting its speed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayStats {
    /// (vertex, VPL) pairs considered.
    pub pairs: u64,
    /// Shadow rays actually cast (the pairs whose VPL would contribute).
    pub rays: u64,
    /// Of those, the ones that hit something.
    pub occluded: u64,
}

/// Per-vertex indirect irradiance with each VPL's visibility decided by a ray cast
/// against `mesh` (world space). `positions`/`normals` are the receivers; when they are
/// the mesh's own vertices (same count), their triangles give the corner nudge.
///
/// # Panics
/// If `positions` and `normals` differ in length.
pub fn reference_irradiance(
    mesh: &Mesh,
    positions: &[Vec3],
    normals: &[Vec3],
    vpls: &[Vpl],
    falloff: Falloff,
) -> Vec<Vec3> {
    reference_irradiance_with_stats(mesh, positions, normals, vpls, falloff).0
}

/// [`reference_irradiance`], and how many rays it cast.
pub fn reference_irradiance_with_stats(
    mesh: &Mesh,
    positions: &[Vec3],
    normals: &[Vec3],
    vpls: &[Vpl],
    falloff: Falloff,
) -> (Vec<Vec3>, RayStats) {
    assert_eq!(positions.len(), normals.len(), "one normal per position");
    let bvh = Bvh::new(mesh);
    let epsilon = ray_epsilon(mesh);
    let inward = inward_directions(mesh, positions);
    let results: Vec<(Vec3, RayStats)> = (0..positions.len())
        .into_par_iter()
        .map(|i| {
            let origin = positions[i] + (normals[i] + inward[i]) * epsilon;
            let receiver = Receiver { x: positions[i], n: normals[i], origin };
            vertex_irradiance(&bvh, &receiver, vpls, falloff, epsilon)
        })
        .collect();
    let (irradiance, per_vertex): (Vec<Vec3>, Vec<RayStats>) = results.into_iter().unzip();
    (irradiance, per_vertex.iter().fold(RayStats::default(), |a, s| a.plus(s)))
}

/// ε for `mesh` ([`RAY_EPSILON_FRACTION`] of its diagonal); 0 for a mesh without
/// vertices, which blocks nothing anyway.
pub fn ray_epsilon(mesh: &Mesh) -> f32 {
    let diagonal = mesh.bounds().diagonal();
    if diagonal.is_finite() {
        RAY_EPSILON_FRACTION * diagonal
    } else {
        0.0
    }
}

impl RayStats {
    fn plus(self, o: &RayStats) -> RayStats {
        RayStats {
            pairs: self.pairs + o.pairs,
            rays: self.rays + o.rays,
            occluded: self.occluded + o.occluded,
        }
    }
}

/// A receiving vertex and where its shadow rays start.
struct Receiver {
    x: Vec3,
    n: Vec3,
    origin: Vec3,
}

/// The sum over the VPLs the receiver sees, accumulated in f64 as the CPU gather is
/// ([`super::reference::gather_vertex`]), so the two agree to rounding when nothing
/// is in the way.
fn vertex_irradiance(
    bvh: &Bvh,
    r: &Receiver,
    vpls: &[Vpl],
    falloff: Falloff,
    epsilon: f32,
) -> (Vec3, RayStats) {
    let mut sum = DVec3::ZERO;
    let mut stats = RayStats { pairs: vpls.len() as u64, ..Default::default() };
    for v in vpls {
        let e = vpl_irradiance(v, r.x, r.n, falloff);
        if e == Vec3::ZERO {
            continue; // contributes nothing visible or not: no ray
        }
        stats.rays += 1;
        if blocked(bvh, r.origin, v.position(), epsilon) {
            stats.occluded += 1;
        } else {
            sum += e.as_dvec3();
        }
    }
    (sum.as_vec3(), stats)
}

/// Per receiver, the unit direction from the vertex towards the centroid of the first
/// triangle that uses it (zero for a receiver that is no mesh vertex, or when the
/// receivers are not the mesh's vertices).
pub(super) fn inward_directions(mesh: &Mesh, positions: &[Vec3]) -> Vec<Vec3> {
    let mut inward = vec![Vec3::ZERO; positions.len()];
    if positions.len() != mesh.vertex_count() {
        return inward;
    }
    let mut done = vec![false; positions.len()];
    for t in 0..mesh.triangle_count() {
        let corners = mesh.triangle(t).map(|i| i as usize);
        let centroid = corners.iter().map(|&i| positions[i]).sum::<Vec3>() / 3.0;
        for &i in &corners {
            if !done[i] {
                inward[i] = (centroid - positions[i]).normalize_or_zero();
                done[i] = true;
            }
        }
    }
    inward
}

/// Whether anything lies strictly between `origin` and `epsilon` short of `to`. There is
/// no margin at the origin, unlike `raycast::occluded`: the origin is off its surface
/// already, and a margin there would let rays slip through a wall that meets the
/// receiver's surface at a corner.
pub(super) fn blocked(bvh: &Bvh, origin: Vec3, to: Vec3, epsilon: f32) -> bool {
    let d = to - origin;
    let len = d.length();
    len > epsilon && bvh.any_hit(origin, d / len, 0.0, len - epsilon)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lightwave::reference::{gather_cpu, Falloff};

    fn quad(y: f32, normal_up: bool) -> Mesh {
        let positions = vec![
            Vec3::new(-1.0, y, -1.0),
            Vec3::new(1.0, y, -1.0),
            Vec3::new(1.0, y, 1.0),
            Vec3::new(-1.0, y, 1.0),
        ];
        let n = if normal_up { Vec3::Y } else { Vec3::NEG_Y };
        Mesh { positions, normals: vec![n; 4], indices: vec![0, 2, 1, 0, 3, 2], ..Default::default() }
    }

    #[test]
    fn without_triangles_nothing_is_blocked() {
        let vpls = [Vpl::new(Vec3::new(0.0, 1.0, 0.0), Vec3::NEG_Y, Vec3::ONE, 1, 0)];
        let (x, n) = ([Vec3::ZERO, Vec3::X], [Vec3::Y, Vec3::Y]);
        assert_eq!(ray_epsilon(&Mesh::default()), 0.0);
        assert_eq!(
            reference_irradiance(&Mesh::default(), &x, &n, &vpls, Falloff::clamped(0.1)),
            gather_cpu(&x, &n, &vpls, Falloff::clamped(0.1))
        );
    }

    #[test]
    fn a_plate_between_receiver_and_vpl_blocks_it_and_its_own_surface_does_not() {
        let vpl = Vpl::new(Vec3::new(0.0, 2.0, 0.0), Vec3::NEG_Y, Vec3::ONE, 1, 0);
        let plate = quad(1.0, true);
        let below = reference_irradiance(&plate, &[Vec3::ZERO], &[Vec3::Y], &[vpl], Falloff::clamped(0.1));
        assert_eq!(below[0], Vec3::ZERO);
        // The plate's own vertices, on its surface, see the VPL above them.
        let (e, stats) = reference_irradiance_with_stats(
            &plate,
            &plate.positions,
            &plate.normals,
            &[vpl],
            Falloff::clamped(0.1),
        );
        assert!(e.iter().all(|v| v.x > 0.0), "{e:?}");
        assert_eq!((stats.pairs, stats.rays, stats.occluded), (4, 4, 0));
    }

    #[test]
    fn corner_vertices_are_nudged_into_their_triangle() {
        let plate = quad(0.0, true);
        let inward = inward_directions(&plate, &plate.positions);
        for (p, d) in plate.positions.iter().zip(&inward) {
            assert!((d.length() - 1.0).abs() < 1e-6 && (p + *d * 0.01).abs().max_element() < 1.0, "{p} {d}");
        }
        assert!(inward_directions(&plate, &plate.positions[..2]).iter().all(|d| *d == Vec3::ZERO));
    }
}
