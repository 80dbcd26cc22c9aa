//! The integrated estimator (the thesis's "Integrated Shadows"): five maps, and for each
//! of their 10 pairs S + 2 tests from eyes stepped between the pair's two VPLs.
//!
//! The CPU reference of `integrated_visibility` in `shaders-glsl/visibility.glsl`, rule
//! for rule. Three things make the steps worth taking (each measured against exact
//! visibility from the in-between eyes, `docs/quality.md`):
//! - **where the eyes are**: each in-between eye is a VPL the wave itself would have
//!   made between the two (`vpl::in_between_vpls`): on the wave's shell, or where the
//!   in-between ray lands, not on the chord between the pair, which runs nearer the
//!   light than any VPL and, between two floor VPLs, through the boxes on the floor;
//! - **what a test asks**: whether the in-between eye's ray to the vertex meets the
//!   occluder that the pair's maps see in front of it ([`Integrated::step_test`]);
//! - **what a test weighs**: the light its eye sends the vertex ([`Integrated::weight`]).
use super::{depth_test, point_test, project_point, DepthMap, Test, VisibilityBounds};
use crate::lightwave::reference::{vpl_irradiance, Falloff};
use crate::lightwave::settings::OutsideMap;
use crate::lightwave::vpl::Vpl;
use glam::Vec3;

/// Rec. 709 luminance: what one number of an rgb irradiance weighs.
const LUMINANCE: Vec3 = Vec3::new(0.2126, 0.7152, 0.0722);

/// Whether step `s` of pair (`i`, `j`) reads map i (else map j): the first half of the
/// segment does, the second does not, and the midpoint (t = ½, when S is odd) goes to
/// i for pairs with an even i + j and to j otherwise. Over the 10 pairs of 5 maps that
/// gives every map exactly two midpoints, where "always i" gave map 0 four and map 4 none.
pub fn reads_first_map(i: u32, j: u32, s: u32, steps: u32) -> bool {
    let (twice_s, segments) = (2 * s, steps + 1);
    twice_s < segments || (twice_s == segments && (i + j).is_multiple_of(2))
}

/// One frame's integrated estimator: the maps, and the in-between VPLs pair-major,
/// S + 2 per pair (`vpl::in_between_vpls`, whose ends are the maps' own VPLs).
pub struct Integrated<'a> {
    pub maps: &'a [DepthMap<'a>],
    pub eyes: &'a [Vpl],
    pub steps: u32,
}

/// A plain test of the offset receiver in one map, and the depth (distance along the
/// map's axis) of the surface the map stores in front of it: the blocker, if shadowed.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Plain {
    map: u32,
    test: Test,
    blocker_depth: f32,
    /// Resolved from an ambiguous test: the GPU may have read another texel's depth, so
    /// the blocker's depth is not known exactly.
    uncertain: bool,
}

impl Integrated<'_> {
    /// The index of pair (i, j), i < j, in the order the pairs are enumerated.
    fn pair_index(&self, i: u32, j: u32) -> usize {
        let count = self.maps.len() as u32;
        ((0..i).map(|a| count - 1 - a).sum::<u32>() + (j - i - 1)) as usize
    }

    /// The in-between VPL of step `s` of pair (`i`, `j`).
    pub fn eye(&self, i: u32, j: u32, s: u32) -> &Vpl {
        &self.eyes[self.pair_index(i, j) * (self.steps + 2) as usize + s as usize]
    }

    /// What step `s` of pair (`i`, `j`) weighs in the vertex's V_ind: the luminance of
    /// the irradiance its in-between VPL sends the vertex, through the gather's falloff.
    ///
    /// *Why, ours:* V_ind multiplies the whole gather, so the visibility it should
    /// estimate is the irradiance-weighted one, Σ V_k E_k / Σ E_k. The thesis's plain
    /// mean lets an eye that sends the vertex no light (behind its plane, or far away)
    /// vote as much as the one that lights it; with exact visibility from every
    /// in-between eye, that mean does not improve with more steps at all.
    pub fn weight(&self, (i, j, s): (u32, u32, u32), x: Vec3, n: Vec3, falloff: Falloff) -> f32 {
        vpl_irradiance(self.eye(i, j, s), x, n, falloff).dot(LUMINANCE)
    }

    /// Step `s` of pair (`i`, `j`): whether the in-between eye e_t sees the vertex.
    ///
    /// The ends (s = 0, S + 1) are the pair's own VPLs: the plain test in that map. In
    /// between, map m is the one the step reads ([`reads_first_map`]) and o the other:
    /// - the plain test of x_o = x + n·offset in m has no answer: neither has the step;
    /// - x_o is lit in m and not shadowed in o (lit, or unanswered there): lit. An
    ///   occluder that hides x_o from e_t but from neither end would have to fit
    ///   between the pair's two rays (a heuristic: the eyes lie on the arc between the
    ///   rays, not on the chord, and the arc can pass behind an occluder neither meets);
    /// - x_o is shadowed in m (else in o): that map saw a blocker in front of x_o, at
    ///   the depth (distance along its axis) its texel stores. Probe the in-between ray
    ///   e_t → x_o where it reaches that depth plus one normal offset (the depth scale the
    ///   maps resolve), just behind the blocker's surface: q. Depth is measured in that
    ///   map's view, so the probe sits exactly behind a blocker surface that faces the
    ///   map's axis (a box's top, for maps that look down on it);
    /// - the step is shadowed when q lies behind the stored depth in *both* maps of the
    ///   pair. A point inside an occluder is hidden from every eye; a point that only
    ///   one map cannot see may just be in that map's shadow. For one convex occluder,
    ///   a point hidden from both ends of a segment is hidden from every eye on it (the
    ///   eyes that cannot see a point through a convex body form a convex set); for
    ///   eyes on the arc between the ends that holds only near the chord.
    ///
    /// Where a test sits within rounding of a texel edge or the stored depth, every
    /// answer it could give is tried: the step is [`Test::Ambiguous`] if they differ.
    pub fn step_test(&self, (i, j, s): (u32, u32, u32), x: Vec3, n: Vec3) -> Test {
        let first = reads_first_map(i, j, s, self.steps);
        let (m, o) = if first { (i, j) } else { (j, i) };
        let (map_m, map_o) = (&self.maps[m as usize], &self.maps[o as usize]);
        // One offset receiver for the whole pair (the larger offset: it clears acne in
        // both; in the shared frame the two are the same).
        let x_o = x + n * map_m.normal_offset.max(map_o.normal_offset);
        let plain_m = plain_test(self.maps, m, x_o);
        if s == 0 || s == self.steps + 1 {
            return plain_m.test;
        }
        let plain_o = plain_test(self.maps, o, x_o);
        let e_t = self.eye(i, j, s).position();
        let outcomes = resolutions(plain_m).flat_map(|pm| {
            resolutions(plain_o).flat_map(move |po| self.in_between(pm, po, (i, j), e_t, x_o))
        });
        agreed(outcomes)
    }

    /// The in-between step's answers, given resolved plain tests in m and o.
    fn in_between(&self, m: Plain, o: Plain, (i, j): (u32, u32), e_t: Vec3, x_o: Vec3) -> Vec<Test> {
        let blocker = match (m.test, o.test) {
            (Test::Unanswered, _) => return vec![Test::Unanswered],
            (Test::Shadowed, _) => m,
            (_, Test::Shadowed) => o,
            _ => return vec![Test::Lit],
        };
        if blocker.uncertain {
            return vec![Test::Lit, Test::Shadowed];
        }
        let points = probe_points(&self.maps[blocker.map as usize], blocker.blocker_depth, e_t, x_o);
        points
            .into_iter()
            .flat_map(|point| match point {
                Some(q) => self.hidden_verdicts(q, (i, j)),
                None => vec![Test::Lit],
            })
            .collect()
    }

    /// Whether `q` is hidden in both maps of the pair, every way their ambiguous tests
    /// could be read. A map that cannot see `q` (outside it) does not hide it.
    fn hidden_verdicts(&self, q: Vec3, (i, j): (u32, u32)) -> Vec<Test> {
        let hidden = |map: &DepthMap| match point_test(map, q) {
            Test::Ambiguous => vec![true, false],
            t => vec![t == Test::Shadowed],
        };
        let (in_i, in_j) = (hidden(&self.maps[i as usize]), hidden(&self.maps[j as usize]));
        in_i.iter()
            .flat_map(|&a| in_j.iter().map(move |&b| if a && b { Test::Shadowed } else { Test::Lit }))
            .collect()
    }

    /// V_ind at one vertex: the weighted mean of all (S + 2)·10 steps, and its bounds over
    /// the ambiguous ones. The shader does not run the test of a step that weighs 0; it
    /// would add nothing here either, so both take the same sums.
    pub fn visibility(&self, (x, n): (Vec3, Vec3), falloff: Falloff, rule: OutsideMap) -> VisibilityBounds {
        let count = self.maps.len() as u32;
        let tests = (0..count)
            .flat_map(|i| (i + 1..count).map(move |j| (i, j)))
            .flat_map(|(i, j)| (0..=self.steps + 1).map(move |s| (i, j, s)))
            .map(|step| (self.step_test(step, x, n).under(rule), self.weight(step, x, n, falloff)));
        VisibilityBounds::from_weighted_tests(tests)
    }
}

/// The plain test of the offset receiver `x_o` in map `m`, with its blocker's depth.
fn plain_test(maps: &[DepthMap], m: u32, x_o: Vec3) -> Plain {
    let map = &maps[m as usize];
    let Some((uv, z)) = project_point(map, x_o) else {
        return Plain { map: m, test: Test::Unanswered, blocker_depth: 0.0, uncertain: false };
    };
    let blocker_depth = map.stored_depth(uv).map_or(0.0, |stored| map.linear_depth(stored));
    Plain { map: m, test: depth_test(map, uv, z), blocker_depth, uncertain: false }
}

/// Where the in-between ray `e_t` → `x_o` reaches depth `blocker_depth` plus one normal
/// offset in `map`'s view (clip w is the view depth), or None if it never does: the ray
/// runs across the map's axis, or the in-between eye is already past that depth. Every
/// point the GPU's rounding could give: where the fraction along the ray is within
/// rounding of 0, or the ray's span in depth within rounding of "across the axis",
/// both the point and None (as the plain tests try every answer near a texel edge).
fn probe_points(map: &DepthMap, blocker_depth: f32, e_t: Vec3, x_o: Vec3) -> Vec<Option<Vec3>> {
    let depth = |p: Vec3| (map.view_proj * p.extend(1.0)).w;
    let (w_t, w_x) = (depth(e_t), depth(x_o));
    let span = w_x - w_t;
    let across = 1e-6 * w_x.abs();
    // The span is a difference of two depths, and carries their rounding.
    let across_cases: &[bool] = if (span.abs() - across).abs() <= PROBE_ROUNDING * (w_t.abs() + w_x.abs()) {
        &[true, false]
    } else {
        &[span.abs() <= across]
    };
    let mut points = Vec::new();
    for &runs_across in across_cases {
        if runs_across || span == 0.0 {
            points.push(None);
            continue;
        }
        let reach = blocker_depth + map.normal_offset - w_t;
        let f = reach / span;
        let margin =
            PROBE_ROUNDING * (blocker_depth.abs() + map.normal_offset.abs() + w_t.abs()) / span.abs();
        if f <= margin {
            points.push(None);
        }
        if f >= -margin {
            let f = f.clamp(0.0, 1.0);
            points.push(Some(e_t * (1.0 - f) + x_o * f)); // GLSL's mix, computed the same way
        }
    }
    points.dedup();
    points
}

/// The relative rounding the probe's depths and its fraction may carry, on the GPU and
/// here: a few ulps of the largest term.
const PROBE_ROUNDING: f32 = 8.0 * f32::EPSILON;

/// The answers an ambiguous plain test could give (any other gives itself).
fn resolutions(plain: Plain) -> impl Iterator<Item = Plain> {
    let options: &[Test] = match plain.test {
        Test::Ambiguous => &[Test::Lit, Test::Shadowed, Test::Unanswered],
        Test::Lit => &[Test::Lit],
        Test::Shadowed => &[Test::Shadowed],
        Test::Unanswered => &[Test::Unanswered],
    };
    let uncertain = plain.test == Test::Ambiguous;
    options.iter().map(move |&test| Plain { test, uncertain, ..plain })
}

/// One answer if every way of reading the ambiguous tests gives it, else ambiguous.
fn agreed(outcomes: impl Iterator<Item = Test>) -> Test {
    let mut agreed = None;
    for t in outcomes {
        match agreed {
            None => agreed = Some(t),
            Some(a) if a != t => return Test::Ambiguous,
            Some(_) => {}
        }
    }
    agreed.unwrap_or(Test::Ambiguous)
}

#[cfg(test)]
mod tests;
