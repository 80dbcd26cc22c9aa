//! World-space limits: what f32 positions and depths can still resolve.

use glam::Vec3;

use super::{GltfErrorKind, Refused};
use super::{MAX_DEPTH_RATIO, MAX_WORLD_EXTENT};
use crate::scene::{Aabb, Mesh};

/// Whether every coordinate of `p` is finite and within [`MAX_WORLD_EXTENT`] of the origin.
pub(super) fn within_limit(p: Vec3) -> bool {
    p.is_finite() && p.abs().max_element() <= MAX_WORLD_EXTENT
}

/// Refuses a vertex, light or camera placed past [`MAX_WORLD_EXTENT`]; `who` names the
/// node and `what` the thing it places.
pub(super) fn check_position(who: &str, what: &str, p: Vec3) -> Result<(), Refused> {
    if within_limit(p) {
        return Ok(());
    }
    let why = if p.is_finite() { "farther from the origin than" } else { "not finite, so outside" };
    let message = format!(
        "{who} puts {what} at {} m, {why} the {MAX_WORLD_EXTENT:e} m the loader accepts (MAX_WORLD_EXTENT: \
         f32 positions and depths cannot resolve a scene out there)",
        point(p)
    );
    Err(Refused::new(GltfErrorKind::Limit, message))
}

/// Refuses bounds wider than [`MAX_WORLD_EXTENT`] corner to corner, and warns (the
/// returned line) when the scene's size or offset is more than [`MAX_DEPTH_RATIO`] times
/// its smallest triangle edge.
pub(super) fn check_scene(mesh: &Mesh, bounds: &Aabb) -> Result<Option<String>, Refused> {
    let diagonal = bounds.diagonal();
    if diagonal.is_nan() || diagonal > MAX_WORLD_EXTENT {
        let message = format!(
            "the scene's bounds are {diagonal:e} m corner to corner, more than the {MAX_WORLD_EXTENT:e} m the \
             loader accepts (MAX_WORLD_EXTENT: f32 depth cannot resolve such a scene)"
        );
        return Err(Refused::new(GltfErrorKind::Limit, message));
    }
    let Some(feature) = smallest_edge(mesh) else { return Ok(None) };
    // Far from the origin, the positions themselves are what is coarse.
    let offset = bounds.min.abs().max(bounds.max.abs()).max_element();
    let span = diagonal.max(offset);
    let ratio = span / feature;
    Ok((ratio > MAX_DEPTH_RATIO).then(|| {
        format!(
            "the scene spans {span:.3e} m but its smallest triangle edge is {feature:.3e} m, a ratio of \
             {ratio:.1e} past the {MAX_DEPTH_RATIO:e} that f32 depth resolves (MAX_DEPTH_RATIO): small \
             features may flicker or leak light"
        )
    }))
}

/// The shortest triangle edge that is longer than zero (`None`: every edge is zero).
fn smallest_edge(mesh: &Mesh) -> Option<f32> {
    let mut smallest = f32::INFINITY;
    for t in mesh.indices.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| mesh.positions[i as usize]);
        for e in [a.distance(b), b.distance(c), c.distance(a)] {
            if e > 0.0 && e < smallest {
                smallest = e;
            }
        }
    }
    smallest.is_finite().then_some(smallest)
}

/// A point for messages: `(1e30, 0, 2.5)`, exponents only where plain digits get long.
pub(super) fn point(p: Vec3) -> String {
    let num =
        |v: f32| if v != 0.0 && !(1e-3..1e6).contains(&v.abs()) { format!("{v:e}") } else { format!("{v}") };
    format!("({}, {}, {})", num(p.x), num(p.y), num(p.z))
}
