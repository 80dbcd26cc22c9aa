//! Indirect visibility V_ind (the thesis's "Accurate Shadows" and "Integrated Shadows").
//!
//! Which VPLs cast indirect shadows, and the CPU reference of both estimators. The
//! reference reads the *same* shadow-map contents the GPU rendered (read back) and
//! follows the rules of `shaders-glsl/visibility.glsl` to the letter, so the GPU's
//! per-vertex V_ind can be checked against it exactly, up to the tests that sit within
//! f32 rounding of a texel edge or of the stored depth ([`Test::Ambiguous`]).
mod integrated;

pub use integrated::{reads_first_map, Integrated};

use super::reference::{vpl_irradiance, Falloff};
use super::settings::OutsideMap;
use super::vpl::Vpl;
use glam::{Mat4, Vec2, Vec3, Vec4Swizzles};

/// SplitMix64: a fixed, tiny generator, so `--seed` picks the same VPLs on every platform
/// and with every version of every crate.
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1), from the top 53 bits.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The accurate method's VPLs: `n` distinct ones drawn at random (seeded), each draw with
/// probability proportional to the VPL's power among those not yet drawn.
///
/// *Interpretation* of the thesis's "randomly chosen VPLs": V_ind multiplies the whole
/// power-weighted gather, so the VPLs that carry the light should be the ones whose
/// visibility is sampled; a zero-power VPL (outside the spot's cone) is never chosen.
/// Fewer candidates than `n` gives all of them.
pub fn accurate_shadow_vpls(vpls: &[Vpl], n: u32, seed: u64) -> Vec<usize> {
    let power = |v: &Vpl| v.radiant_intensity().dot(Vec3::new(0.2126, 0.7152, 0.0722)) as f64;
    let mut candidates: Vec<(usize, f64)> =
        vpls.iter().enumerate().map(|(i, v)| (i, power(v))).filter(|(_, p)| *p > 0.0).collect();
    let mut rng = SplitMix64(seed);
    let mut chosen = Vec::new();
    while chosen.len() < n as usize && !candidates.is_empty() {
        let total: f64 = candidates.iter().map(|c| c.1).sum();
        let mut target = rng.unit() * total;
        let pick = candidates.iter().position(|c| {
            target -= c.1;
            target < 0.0
        });
        let (index, _) = candidates.swap_remove(pick.unwrap_or(candidates.len() - 1));
        chosen.push(index);
    }
    chosen
}

/// One shadow map as the CPU sees it: its projection, its eye, its depth range (near,
/// far: the distances along its axis that depth 0 and 1 stand for), normal offset and
/// depths (row-major from the top-left texel).
pub struct DepthMap<'a> {
    pub view_proj: Mat4,
    pub eye: Vec3,
    pub depth_range: (f32, f32),
    pub normal_offset: f32,
    pub width: u32,
    pub height: u32,
    pub depths: &'a [f32],
}

impl DepthMap<'_> {
    /// The distance along the map's axis that a stored depth stands for.
    pub fn linear_depth(&self, z: f32) -> f32 {
        super::shadows::linear_depth(self.depth_range, z)
    }

    /// The depth stored in the texel the nearest-texel rule reads at `uv` (None outside).
    pub fn stored_depth(&self, uv: Vec2) -> Option<f32> {
        let texel = uv * Vec2::new(self.width as f32, self.height as f32);
        let inside =
            texel.x >= 0.0 && texel.y >= 0.0 && texel.x < self.width as f32 && texel.y < self.height as f32;
        inside.then(|| self.depths[(texel.y as u32 * self.width + texel.x as u32) as usize])
    }
}

/// The outcome of one depth test.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Test {
    Lit,
    Shadowed,
    /// Outside the map or behind its eye: the map has no answer. [`OutsideMap`] decides:
    /// counted as lit (the default), or left out of the mean.
    Unanswered,
    /// Within rounding of a texel edge or of the stored depth: any answer is right.
    Ambiguous,
}

impl Test {
    /// The test as `rule` counts it: an unanswered test is lit under [`OutsideMap::Lit`].
    pub fn under(self, rule: OutsideMap) -> Test {
        match (self, rule) {
            (Test::Unanswered, OutsideMap::Lit) => Test::Lit,
            (t, _) => t,
        }
    }
}

/// Margins of ambiguity: a texel edge within 1e-3 texel, a stored depth within 1e-6.
const TEXEL_MARGIN: f32 = 1e-3;
const DEPTH_MARGIN: f32 = 1e-6;

/// A vertex's projection into a map: (uv, depth), or `None` behind the map's eye.
pub fn project(map: &DepthMap, x: Vec3, n: Vec3) -> Option<(Vec2, f32)> {
    project_point(map, x + n * map.normal_offset)
}

/// A point's projection into a map: (uv, depth), or `None` behind the map's eye.
fn project_point(map: &DepthMap, p: Vec3) -> Option<(Vec2, f32)> {
    let clip = map.view_proj * p.extend(1.0);
    if clip.w <= 0.0 {
        return None;
    }
    let ndc = clip.xyz() / clip.w;
    Some((Vec2::new(ndc.x, ndc.y) * 0.5 + 0.5, ndc.z))
}

/// The depth test of point `p` itself in `map` (behind the map's eye or outside it: no
/// answer). A vertex is tested from its normal-offset position: `point_test(map, x + n·offset)`.
pub fn point_test(map: &DepthMap, p: Vec3) -> Test {
    project_point(map, p).map_or(Test::Unanswered, |(uv, z)| depth_test(map, uv, z))
}

/// The depth test of vertex `x` with normal `n` in `map`, from its normal-offset position.
pub fn vertex_test(map: &DepthMap, x: Vec3, n: Vec3) -> Test {
    point_test(map, x + n * map.normal_offset)
}

/// The nearest-texel depth test of `z` at `uv` (outside the map: no answer).
pub fn depth_test(map: &DepthMap, uv: Vec2, z: f32) -> Test {
    let size = Vec2::new(map.width as f32, map.height as f32);
    let texel = uv * size;
    let outside = |t: Vec2| t.x < 0.0 || t.y < 0.0 || t.x >= size.x || t.y >= size.y;
    let lo = texel - TEXEL_MARGIN;
    let hi = texel + TEXEL_MARGIN;
    // The texel the GPU may pick, allowing for rounding: it must be the same on both sides.
    if lo.floor() != hi.floor() || outside(lo) != outside(hi) {
        return Test::Ambiguous;
    }
    let Some(stored) = map.stored_depth(uv) else {
        return Test::Unanswered;
    };
    if (z - stored).abs() <= DEPTH_MARGIN {
        Test::Ambiguous
    } else if z <= stored {
        Test::Lit
    } else {
        Test::Shadowed
    }
}

/// The range [min, max] V_ind may take given the ambiguous tests, and the test count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VisibilityBounds {
    pub min: f32,
    pub max: f32,
    pub tests: u32,
}

impl VisibilityBounds {
    /// V_ind = lit / answered (1 with no answer). An ambiguous test may be lit, shadowed
    /// or unanswered, so V_ind lies between its extremes over those choices.
    fn from_tests(tests: impl IntoIterator<Item = Test>) -> Self {
        Self::from_weighted_tests(tests.into_iter().map(|t| (t, 1.0)))
    }

    /// The weighted mean Σ w·lit / Σ w·answered (1 with no weight answered), and its
    /// extremes over the ambiguous tests: each one shadowed only lowers the mean and lit
    /// only raises it, so every ambiguous test shadowed, lit, or left out bounds it.
    fn from_weighted_tests(tests: impl IntoIterator<Item = (Test, f32)>) -> Self {
        let (mut lit, mut answered, mut ambiguous, mut count) = (0f64, 0f64, 0f64, 0u32);
        for (t, w) in tests {
            count += 1;
            let w = f64::from(w);
            match t {
                Test::Lit => (lit, answered) = (lit + w, answered + w),
                Test::Shadowed => answered += w,
                Test::Ambiguous => ambiguous += w,
                Test::Unanswered => {}
            }
        }
        let mean = |lit: f64, answered: f64| if answered <= 0.0 { 1.0 } else { (lit / answered) as f32 };
        let candidates = [
            mean(lit, answered + ambiguous),
            mean(lit + ambiguous, answered + ambiguous),
            mean(lit, answered),
        ];
        let (min, max) = candidates.iter().fold((f32::MAX, f32::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        VisibilityBounds { min, max, tests: count }
    }

    /// Whether `v` lies within the bounds, up to `slack` (the f32 rounding of the GPU's sums).
    pub fn contains_within(&self, v: f32, slack: f32) -> bool {
        v >= self.min - slack && v <= self.max + slack
    }

    pub fn contains(&self, v: f32) -> bool {
        self.contains_within(v, 1e-6)
    }
}

/// Accurate: one test per map, V_ind their mean.
pub fn accurate_visibility(maps: &[DepthMap], x: Vec3, n: Vec3, rule: OutsideMap) -> VisibilityBounds {
    VisibilityBounds::from_tests(maps.iter().map(|m| vertex_test(m, x, n).under(rule)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vpl(intensity: f32) -> Vpl {
        Vpl::new(Vec3::ZERO, Vec3::Y, Vec3::splat(intensity), 1, 0)
    }

    #[test]
    fn the_seeded_choice_is_reproducible_distinct_and_skips_dark_vpls() {
        let vpls: Vec<Vpl> = (0..100).map(|i| vpl(if i % 2 == 0 { 1.0 } else { 0.0 })).collect();
        let a = accurate_shadow_vpls(&vpls, 20, 7);
        assert_eq!(a, accurate_shadow_vpls(&vpls, 20, 7));
        assert_ne!(a, accurate_shadow_vpls(&vpls, 20, 8));
        let mut sorted = a.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), 20);
        assert!(a.iter().all(|i| i % 2 == 0), "only lit VPLs");
        assert_eq!(accurate_shadow_vpls(&vpls, 64, 1).len(), 50, "all 50 candidates");
    }

    #[test]
    fn brighter_vpls_are_chosen_more_often() {
        // VPL 0 carries 9× the power of each of the other 9: over many seeds it is the
        // first pick about half the time (9 / 18), the others about 1/18 each.
        let vpls: Vec<Vpl> = (0..10).map(|i| vpl(if i == 0 { 9.0 } else { 1.0 })).collect();
        let trials = 4000;
        let firsts = (0..trials).filter(|&s| accurate_shadow_vpls(&vpls, 1, s)[0] == 0).count();
        let share = firsts as f64 / trials as f64;
        assert!((share - 0.5).abs() < 0.04, "VPL 0 first in {share} of draws");
    }

    /// A 4×4 map with the identity projection (depth = z), eye far down -Z.
    pub(super) fn flat_map(depths: &[f32]) -> DepthMap<'_> {
        DepthMap {
            view_proj: Mat4::IDENTITY,
            eye: Vec3::new(0.0, 0.0, -1.0),
            depth_range: (0.5, 2.0),
            normal_offset: 0.0,
            width: 4,
            height: 4,
            depths,
        }
    }

    #[test]
    fn a_depth_test_is_lit_in_front_of_the_stored_depth_and_unanswered_outside_the_map() {
        let depths = [0.5f32; 16];
        let map = flat_map(&depths);
        assert_eq!(depth_test(&map, Vec2::new(0.3, 0.3), 0.4), Test::Lit);
        assert_eq!(depth_test(&map, Vec2::new(0.3, 0.3), 0.6), Test::Shadowed);
        assert_eq!(depth_test(&map, Vec2::new(1.3, 0.3), 0.9), Test::Unanswered);
        assert_eq!(depth_test(&map, Vec2::new(0.5, 0.3), 0.6), Test::Ambiguous, "on a texel edge");
        assert_eq!(depth_test(&map, Vec2::new(0.3, 0.3), 0.5), Test::Ambiguous, "on the stored depth");
    }
}

#[cfg(test)]
mod mean_tests {
    use super::*;

    #[test]
    fn unanswered_tests_are_left_out_of_the_mean() {
        let v = VisibilityBounds::from_tests([Test::Shadowed, Test::Unanswered, Test::Unanswered, Test::Lit]);
        assert_eq!((v.min, v.max, v.tests), (0.5, 0.5, 4));
        let none = VisibilityBounds::from_tests([Test::Unanswered, Test::Unanswered]);
        assert_eq!((none.min, none.max), (1.0, 1.0), "no answer: fully visible");
        let amb = VisibilityBounds::from_tests([Test::Lit, Test::Ambiguous]);
        assert_eq!((amb.min, amb.max), (0.5, 1.0));
    }
}

/// The clustered estimator's grouping (`--visibility clustered`): every VPL belongs to
/// the test that stands for it, and the VPLs are reordered so each cluster is a range.
#[derive(Clone, Debug, PartialEq)]
pub struct Clusters {
    /// VPL indices (into the wave) in cluster order: upload the VPLs in this order.
    pub order: Vec<usize>,
    /// Per non-empty cluster: (first, count) into `order`, and its test.
    pub ranges: Vec<(u32, u32, ClusterTest)>,
}

/// The test a cluster's VPLs take their visibility from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClusterTest {
    /// Accurate: the vertex against map `m`.
    Map(u32),
    /// Integrated: step `s` of pair (`i`, `j`).
    Step { i: u32, j: u32, s: u32 },
}

impl ClusterTest {
    /// The shader's encoding (z, w) of `Clusters` in visibility.glsl.
    pub fn encode(self) -> [u32; 2] {
        match self {
            ClusterTest::Map(m) => [m, 0],
            ClusterTest::Step { i, j, s } => [i, j | (s << 8)],
        }
    }
}

impl Clusters {
    /// Groups VPLs by their nearest representative position (ties: the first).
    fn nearest(vpls: &[Vpl], representatives: &[(glam::Vec3, ClusterTest)]) -> Clusters {
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); representatives.len()];
        for (index, v) in vpls.iter().enumerate() {
            let p = v.position();
            let nearest = (0..representatives.len()).min_by(|&a, &b| {
                p.distance_squared(representatives[a].0).total_cmp(&p.distance_squared(representatives[b].0))
            });
            if let Some(c) = nearest {
                members[c].push(index);
            }
        }
        let (mut order, mut ranges) = (Vec::with_capacity(vpls.len()), Vec::new());
        for (c, list) in members.into_iter().enumerate().filter(|(_, l)| !l.is_empty()) {
            ranges.push((order.len() as u32, list.len() as u32, representatives[c].1));
            order.extend(list);
        }
        Clusters { order, ranges }
    }

    /// Accurate: each VPL takes the test of its nearest shadow-mapped VPL.
    pub fn accurate(vpls: &[Vpl], mapped: &[usize]) -> Clusters {
        let reps: Vec<_> = mapped
            .iter()
            .enumerate()
            .map(|(m, &v)| (vpls[v].position(), ClusterTest::Map(m as u32)))
            .collect();
        Self::nearest(vpls, &reps)
    }

    /// Integrated: each VPL takes the test of its nearest in-between eye: `eyes` are the
    /// in-between VPLs pair-major (`vpl::in_between_vpls` of `map_count` maps), S + 2 a pair.
    /// An eye that carries no light (its in-between ray left the scene, and it stands at
    /// the light's own position) stands for no VPL: the VPLs near the light would
    /// otherwise take a test from the light itself. Where no eye carries light (a light
    /// of no intensity), every eye stands for its nearest VPLs, which carry none either.
    pub fn integrated(vpls: &[Vpl], eyes: &[Vpl], map_count: u32, steps: u32) -> Clusters {
        let steps_of = |(i, j)| (0..=steps + 1).map(move |s| ClusterTest::Step { i, j, s });
        let tests = (0..map_count).flat_map(|i| (i + 1..map_count).map(move |j| (i, j))).flat_map(steps_of);
        let carries_light = |e: &Vpl| e.radiant_intensity() != Vec3::ZERO;
        let any_lit = eyes.iter().any(carries_light);
        let reps: Vec<_> = eyes
            .iter()
            .zip(tests)
            .filter(|(e, _)| !any_lit || carries_light(e))
            .map(|(e, test)| (e.position(), test))
            .collect();
        Self::nearest(vpls, &reps)
    }
}

/// The bounds of one test's answer for the clustered estimator: lit 1, shadowed 0,
/// unanswered the vertex's global V_ind, ambiguous anything in [0, 1].
fn cluster_answer(test: Test, global: &VisibilityBounds) -> (f32, f32) {
    match test {
        Test::Lit => (1.0, 1.0),
        Test::Shadowed => (0.0, 0.0),
        Test::Unanswered => (global.min, global.max),
        Test::Ambiguous => (0.0, 1.0),
    }
}

/// The tests a frame's indirect maps answer: one per map (accurate), or the integrated
/// method's steps between them.
pub enum ShadowTests<'a> {
    Accurate(&'a [DepthMap<'a>]),
    Integrated(Integrated<'a>),
}

impl ShadowTests<'_> {
    /// The vertex's global V_ind by the frame's estimator.
    pub fn visibility(&self, (x, n): (Vec3, Vec3), falloff: Falloff, rule: OutsideMap) -> VisibilityBounds {
        match self {
            ShadowTests::Accurate(maps) => accurate_visibility(maps, x, n, rule),
            ShadowTests::Integrated(integrated) => integrated.visibility((x, n), falloff, rule),
        }
    }

    /// The single test a cluster stands for, by the rules of the global estimators.
    fn one_test(&self, test: ClusterTest, x: Vec3, n: Vec3) -> Test {
        match (self, test) {
            (ShadowTests::Accurate(maps), ClusterTest::Map(m)) => vertex_test(&maps[m as usize], x, n),
            (ShadowTests::Integrated(integrated), ClusterTest::Step { i, j, s }) => {
                integrated.step_test((i, j, s), x, n)
            }
            _ => panic!("a cluster's test from the other estimator"),
        }
    }
}

/// Each cluster's visibility factor at one vertex, in the order of `clusters.ranges`, as
/// bounds (they differ only where a test is ambiguous): what the cut gather multiplies a
/// cluster's tree by.
pub fn cluster_answers(
    tests: &ShadowTests,
    clusters: &Clusters,
    (x, n): (Vec3, Vec3),
    falloff: Falloff,
    rule: OutsideMap,
) -> Vec<(f32, f32)> {
    let global = tests.visibility((x, n), falloff, rule);
    clusters
        .ranges
        .iter()
        .map(|&(_, _, test)| cluster_answer(tests.one_test(test, x, n).under(rule), &global))
        .collect()
}

/// The CPU reference of the clustered estimator at one vertex: the bounds (per channel)
/// of Σ_clusters answer_c · Σ_{VPLs of c} contribution, over the ambiguous tests.
pub fn clustered_irradiance(
    tests: &ShadowTests,
    clusters: &Clusters,
    vpls: &[Vpl],
    (x, n): (Vec3, Vec3),
    falloff: Falloff,
    rule: OutsideMap,
) -> (Vec3, Vec3) {
    let global = tests.visibility((x, n), falloff, rule);
    let (mut lo, mut hi) = (Vec3::ZERO, Vec3::ZERO);
    for &(first, count, test) in &clusters.ranges {
        let members = &clusters.order[first as usize..(first + count) as usize];
        let part: Vec3 = members.iter().map(|&v| vpl_irradiance(&vpls[v], x, n, falloff)).sum();
        let (a, b) = cluster_answer(tests.one_test(test, x, n).under(rule), &global);
        lo += part * a;
        hi += part * b;
    }
    (lo, hi)
}

#[cfg(test)]
mod cluster_tests {
    use super::*;

    #[test]
    fn every_vpl_joins_its_nearest_representative_once() {
        let at = |x: f32| Vpl::new(Vec3::new(x, 0.0, 0.0), Vec3::Y, Vec3::ONE, 1, 0);
        let vpls: Vec<Vpl> = [0.0, 0.1, 0.9, 1.0, 0.45].iter().map(|&x| at(x)).collect();
        let c = Clusters::accurate(&vpls, &[0, 3]);
        let mut seen = c.order.clone();
        seen.sort_unstable();
        assert_eq!(seen, vec![0, 1, 2, 3, 4]);
        assert_eq!(c.ranges.len(), 2);
        let cluster_of = |v: usize| {
            c.ranges.iter().find(|r| c.order[r.0 as usize..(r.0 + r.1) as usize].contains(&v)).unwrap().2
        };
        assert_eq!(cluster_of(1), ClusterTest::Map(0));
        assert_eq!(cluster_of(2), ClusterTest::Map(1));
        assert_eq!(cluster_of(4), ClusterTest::Map(0), "0.45 is nearer 0 than 1");
    }

    #[test]
    fn integrated_representatives_are_the_nearest_eyes() {
        let at = |x: f32, y: f32| Vpl::new(Vec3::new(x, y, 0.0), Vec3::Y, Vec3::ONE, 1, 0);
        let mut vpls: Vec<Vpl> = (0..5).map(|i| at(i as f32, 0.0)).collect();
        vpls.push(at(0.5, 0.01)); // halfway between maps 0 and 1
        let eyes: Vec<Vpl> =
            (0..5).flat_map(|i| (i + 1..5).flat_map(move |j| [i, j])).map(|v| vpls[v]).collect();
        let c = Clusters::integrated(&vpls, &eyes, 5, 0);
        let of_5 =
            c.ranges.iter().find(|r| c.order[r.0 as usize..(r.0 + r.1) as usize].contains(&5)).unwrap().2;
        // With S = 0 the tests sit at t = 0 and t = 1: 0.5 is equally near both ends of
        // pair (0, 1); the first representative in order wins.
        assert_eq!(of_5, ClusterTest::Step { i: 0, j: 1, s: 0 });
    }

    #[test]
    fn an_eye_that_carries_no_light_stands_for_no_vpl() {
        let at = |x: f32, y: f32, light: Vec3| Vpl::new(Vec3::new(x, y, 0.0), Vec3::Y, light, 1, 0);
        let mut vpls: Vec<Vpl> = (0..5).map(|i| at(i as f32, 0.0, Vec3::ONE)).collect();
        vpls.push(at(0.5, 3.0, Vec3::ONE));
        // S = 1: each pair's middle eye 3 m up, between its ends; the one of pair (0, 1),
        // right on VPL 5, carries no light (its ray left the scene).
        let eyes: Vec<Vpl> = (0..5usize)
            .flat_map(|i| (i + 1..5).map(move |j| (i, j)))
            .flat_map(|(i, j)| {
                let light = if (i, j) == (0, 1) { Vec3::ZERO } else { Vec3::ONE };
                [vpls[i], at((i + j) as f32 / 2.0, 3.0, light), vpls[j]]
            })
            .collect();
        let c = Clusters::integrated(&vpls, &eyes, 5, 1);
        let of_5 =
            c.ranges.iter().find(|r| c.order[r.0 as usize..(r.0 + r.1) as usize].contains(&5)).unwrap().2;
        assert_eq!(of_5, ClusterTest::Step { i: 0, j: 2, s: 1 }, "the nearest eye with light, 0.5 m away");
        // A light of no intensity: no eye carries light, and every VPL still has a test.
        let dark: Vec<Vpl> = eyes.iter().map(|e| at(e.position().x, e.position().y, Vec3::ZERO)).collect();
        let c = Clusters::integrated(&vpls, &dark, 5, 1);
        assert_eq!(c.ranges.iter().map(|r| r.1 as usize).sum::<usize>(), vpls.len());
    }
}
