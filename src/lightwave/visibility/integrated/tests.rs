use super::super::tests::flat_map;
use super::*;
use crate::lightwave::shadows::LightProjection;
use crate::lightwave::vpl::in_between_vpls;
use crate::scene::Aabb;
use glam::{Vec2, Vec4Swizzles};

const FALLOFF: Falloff = Falloff { d_min: 0.1, near_field: false };

/// The in-between VPLs of five maps when every eye is the same VPL: all steps weigh alike.
fn same_eyes(steps: u32, eye: Vpl) -> Vec<Vpl> {
    vec![eye; (10 * (steps + 2)) as usize]
}

fn facing_vertex() -> Vpl {
    Vpl::new(Vec3::new(0.1, 0.2, -1.0), Vec3::Z, Vec3::ONE, 1, 0)
}

/// The vertex of the flat-map tests: in front of every eye, facing it.
const VERTEX: (Vec3, Vec3) = (Vec3::new(0.1, 0.2, 0.3), Vec3::NEG_Z);

#[test]
fn integrated_counts_s_plus_2_tests_per_pair() {
    let depths = [1.0f32; 16];
    let maps: Vec<DepthMap> = (0..5).map(|_| flat_map(&depths)).collect();
    for steps in [0, 2, 10] {
        let eyes = same_eyes(steps, facing_vertex());
        let v =
            Integrated { maps: &maps, eyes: &eyes, steps }.visibility(VERTEX, FALLOFF, OutsideMap::LeftOut);
        assert_eq!(v.tests, (steps + 2) * 10);
        assert_eq!((v.min, v.max), (1.0, 1.0));
    }
}

#[test]
fn the_midpoint_of_odd_steps_goes_to_each_map_equally() {
    for steps in [1, 3, 9] {
        let mut reads = [0u32; 5];
        for i in 0..5 {
            for j in i + 1..5 {
                for s in 0..=steps + 1 {
                    reads[if reads_first_map(i, j, s, steps) { i } else { j } as usize] += 1;
                }
            }
        }
        // Each map is in 4 pairs, and reads (S + 2)/2 tests of each: the same for all.
        assert!(reads.iter().all(|&r| r == reads[0]), "S = {steps}: {reads:?}");
    }
    assert!(reads_first_map(0, 1, 0, 2) && !reads_first_map(0, 1, 3, 2), "ends: i first, j last");
}

#[test]
fn a_probe_that_never_reaches_the_blocker_leaves_the_step_lit() {
    // Map 0 sees a blocker in front of everything, the others nothing. The end of each
    // pair (0, j) at map 0 is shadowed. Flat maps have clip w = 1 everywhere, so the
    // in-between ray runs across their axis and never reaches map 0's blocker depth: its
    // steps are lit. 1 shadowed test of 4 in 4 pairs: 36/40.
    let dark = [0.0f32; 16];
    let open = [1.0f32; 16];
    let maps: Vec<DepthMap> = (0..5).map(|i| flat_map(if i == 0 { &dark } else { &open })).collect();
    let eyes = same_eyes(2, facing_vertex());
    let v =
        Integrated { maps: &maps, eyes: &eyes, steps: 2 }.visibility(VERTEX, FALLOFF, OutsideMap::LeftOut);
    assert_eq!((v.min, v.max), (36.0 / 40.0, 36.0 / 40.0));
}

#[test]
fn an_eye_that_sends_the_vertex_no_light_has_no_say() {
    // Every map shadows everything, but the eyes of pairs (0, j) sit behind the vertex's
    // plane, and all the other pairs' in front of it: only the second set votes, and
    // its ends say shadowed (its in-between steps are lit: with flat maps the probe
    // never reaches the blocker). Then flip the plane: the voters are gone and nothing
    // answers with any weight, which is fully visible.
    let dark = [0.0f32; 16];
    let maps: Vec<DepthMap> = (0..5).map(|_| flat_map(&dark)).collect();
    let behind = Vpl::new(Vec3::new(0.1, 0.2, 2.0), -Vec3::Z, Vec3::ONE, 1, 0);
    let eyes: Vec<Vpl> =
        (0..10).flat_map(|pair| vec![if pair < 4 { behind } else { facing_vertex() }; 4]).collect();
    let integrated = Integrated { maps: &maps, eyes: &eyes, steps: 2 };
    assert_eq!(integrated.weight((0, 1, 1), VERTEX.0, VERTEX.1, FALLOFF), 0.0, "behind the plane");
    // The weight is the in-between VPL's irradiance: 1.3 away, facing the vertex,
    // obliquity lobe 1 straight ahead: I·cos·e / d² = 1 / 1.3².
    let w = integrated.weight((1, 2, 1), VERTEX.0, VERTEX.1, FALLOFF);
    assert!((w - 1.0 / (1.3f32 * 1.3)).abs() < 1e-6, "{w}");
    let ends_shadowed = integrated.visibility(VERTEX, FALLOFF, OutsideMap::LeftOut);
    assert!(ends_shadowed.max < 1.0, "the voting pairs see their blockers");
    let eyes_behind = vec![behind; 40];
    let nobody = Integrated { maps: &maps, eyes: &eyes_behind, steps: 2 };
    assert_eq!(nobody.visibility(VERTEX, FALLOFF, OutsideMap::LeftOut).min, 1.0);
}

// --- A real scene: a floor, one box above it, five eyes above both --------------------

/// An axis-aligned box.
#[derive(Clone, Copy)]
struct Block {
    min: Vec3,
    max: Vec3,
}

/// The box the scene tests hold up: 0.5 m square, floating 0.3 to 0.5 m above the floor.
const BLOCK: Block = Block { min: Vec3::new(-0.25, 0.3, -0.25), max: Vec3::new(0.25, 0.5, 0.25) };

/// Where along `origin + t·dir` the ray enters `block` (slab test), if it does for t > 0.
fn enter(block: &Block, origin: Vec3, dir: Vec3) -> Option<f32> {
    let inv = dir.recip();
    let (a, b) = ((block.min - origin) * inv, (block.max - origin) * inv);
    let (near, far) = (a.min(b).max_element(), a.max(b).min_element());
    (near <= far && far > 0.0).then_some(near.max(0.0))
}

/// Whether the segment from `a` to `b` passes through the box (strictly between them).
fn blocked(block: &Block, a: Vec3, b: Vec3) -> bool {
    enter(block, a, b - a).is_some_and(|t| t > 1e-4 && t < 1.0 - 1e-4)
}

/// A depth map of the floor (y = 0) and, if given, the box, rendered by casting each
/// texel's centre ray, as the depth pass would store it.
fn render(projection: &LightProjection, size: u32, block: Option<&Block>) -> Vec<f32> {
    let inverse = projection.view_proj().inverse();
    let eye = projection.eye();
    let mut depths = vec![1.0f32; (size * size) as usize];
    for (k, depth) in depths.iter_mut().enumerate() {
        let uv = (Vec2::new((k as u32 % size) as f32, (k as u32 / size) as f32) + 0.5) / size as f32;
        let far = inverse * (uv * 2.0 - 1.0).extend(1.0).extend(1.0);
        let dir = far.xyz() / far.w - eye;
        let floor = (dir.y < 0.0).then(|| -eye.y / dir.y);
        let hit = block.and_then(|b| enter(b, eye, dir)).or(floor);
        if let Some(t) = hit {
            *depth = projection.project(eye + dir * t).z.min(1.0);
        }
    }
    depths
}

/// Five eyes above the occluder, their maps in one frame looking down, and the in-between
/// VPLs between them.
struct Setup {
    projections: Vec<LightProjection>,
    depths: Vec<Vec<f32>>,
    eyes: Vec<Vpl>,
    size: u32,
}

fn setup(steps: u32, block: Option<&Block>) -> Setup {
    // As the volume wave places them: on a sphere of radius 0.6 about the light, the pole
    // straight down and four at 45° from it, each facing out along its ray.
    let light = Vec3::new(0.0, 2.5, 0.0);
    let (c, r) = (std::f32::consts::FRAC_1_SQRT_2, 0.6);
    let rays = [
        Vec3::NEG_Y,
        Vec3::new(c, -c, 0.0),
        Vec3::new(0.0, -c, c),
        Vec3::new(-c, -c, 0.0),
        Vec3::new(0.0, -c, -c),
    ];
    let positions = rays.map(|d| light + d * r);
    let vpls: Vec<Vpl> = rays.iter().map(|&d| Vpl::new(light + d * r, d, Vec3::ONE, 1, 0)).collect();
    let bounds = Aabb { min: Vec3::new(-4.0, 0.0, -4.0), max: Vec3::new(4.0, 2.0, 4.0) };
    let projections = LightProjection::shared_frame(&positions, -Vec3::Y, &bounds, 150f32.to_radians(), 1.0);
    let size = 512;
    let depths = projections.iter().map(|p| render(p, size, block)).collect();
    // In between on that sphere, facing out.
    let land = |dir: Vec3, radius: f32| Some((light + dir * radius, dir));
    let eyes = in_between_vpls(&vpls, &[0, 1, 2, 3, 4], steps, light, land);
    Setup { projections, depths, eyes, size }
}

fn maps<'a>(s: &'a Setup) -> Vec<DepthMap<'a>> {
    s.projections
        .iter()
        .zip(&s.depths)
        .map(|(p, d)| DepthMap {
            view_proj: p.view_proj(),
            eye: p.eye(),
            depth_range: (p.near, p.far),
            normal_offset: 1.5 * p.texel_footprint(s.size),
            width: s.size,
            height: s.size,
            depths: d,
        })
        .collect()
}

#[test]
fn a_lit_floor_with_no_occluder_is_lit_at_every_step() {
    for steps in [0, 2, 10] {
        let s = setup(steps, None);
        let maps = maps(&s);
        let integrated = Integrated { maps: &maps, eyes: &s.eyes, steps };
        for k in 0..400 {
            let x = Vec3::new((k % 20) as f32 * 0.15 - 1.5, 0.0, (k / 20) as f32 * 0.15 - 1.5);
            for (i, j) in (0..5).flat_map(|i| (i + 1..5).map(move |j| (i, j))) {
                for step in 0..=steps + 1 {
                    let test = integrated.step_test((i, j, step), x, Vec3::Y);
                    assert_ne!(test, Test::Shadowed, "S = {steps}: floor point {x} shadows itself");
                }
            }
        }
    }
}

#[test]
fn a_point_only_one_map_cannot_see_is_not_an_occluder() {
    // Maps 1 and 3 look down from either side of the box (+x and -x). A point just above
    // the floor at x = -0.31 lies in map 1's shadow of the box but in plain view of map
    // 3: it is not inside an occluder, so a probe there leaves the step lit. A point
    // inside the box is hidden from both: shadowed.
    let s = setup(2, Some(&BLOCK));
    let maps = maps(&s);
    let integrated = Integrated { maps: &maps, eyes: &s.eyes, steps: 2 };
    let in_the_shadow_of_1 = Vec3::new(-0.31, 0.05, 0.013);
    assert_eq!(point_test(&maps[1], in_the_shadow_of_1), Test::Shadowed, "the box hides it from map 1");
    assert_eq!(point_test(&maps[3], in_the_shadow_of_1), Test::Lit, "map 3 sees it");
    assert_eq!(integrated.hidden_verdicts(in_the_shadow_of_1, (1, 3)), vec![Test::Lit]);
    let inside = Vec3::new(0.013, 0.4, 0.017);
    assert_eq!(integrated.hidden_verdicts(inside, (1, 3)), vec![Test::Shadowed]);
}

#[test]
fn each_step_answers_what_its_in_between_eye_sees_past_one_convex_occluder() {
    // The oracle: the segment from each in-between eye to the floor point, cast against
    // the box. Over a grid reaching from the umbra through the penumbra to full light,
    // the steps must agree with it far more often than the map they read would alone
    // (its plain test, which is what the thesis's "why not just use 5 shadows?" gives
    // that eye). They miss where the in-between eye sees the box past both ends' rays
    // (the eye's arc dips towards it) and at the box's silhouette.
    let steps = 6;
    let s = setup(steps, Some(&BLOCK));
    let maps = maps(&s);
    let integrated = Integrated { maps: &maps, eyes: &s.eyes, steps };
    let (mut agree, mut plain_agrees, mut total, mut shadowed) = (0, 0, 0, 0);
    for k in 0..625 {
        let x = Vec3::new((k % 25) as f32 * 0.04 - 0.5, 0.0, (k / 25) as f32 * 0.04 - 0.5);
        for (i, j) in (0..5).flat_map(|i| (i + 1..5).map(move |j| (i, j))) {
            let end = |s| integrated.step_test((i, j, s), x, Vec3::Y);
            for step in 1..=steps {
                let test = integrated.step_test((i, j, step), x, Vec3::Y);
                let plain = end(if reads_first_map(i, j, step, steps) { 0 } else { steps + 1 });
                if test == Test::Ambiguous || plain == Test::Ambiguous {
                    continue;
                }
                let truth = blocked(&BLOCK, integrated.eye(i, j, step).position(), x);
                total += 1;
                shadowed += truth as u32;
                agree += ((test == Test::Shadowed) == truth) as u32;
                plain_agrees += ((plain == Test::Shadowed) == truth) as u32;
            }
        }
    }
    assert!(shadowed > total / 10 && shadowed < total * 9 / 10, "the grid spans shadow and light");
    let (share, plain_share) = (agree as f32 / total as f32, plain_agrees as f32 / total as f32);
    assert!(share > 0.97, "{agree} of {total} steps agree with the in-between eye's view");
    assert!(1.0 - share < 0.5 * (1.0 - plain_share), "steps {share}, their maps alone {plain_share}");
}

#[test]
fn a_probe_within_rounding_of_its_eye_or_of_running_across_the_axis_may_go_either_way() {
    // The GPU's rounding may put the fraction along the in-between ray either side of 0,
    // or its span in depth either side of "across the map's axis": the reference must try
    // both answers there, and only there.
    let s = setup(2, Some(&BLOCK));
    let maps = maps(&s);
    let map = &maps[0];
    let depth = |p: Vec3| (map.view_proj * p.extend(1.0)).w;
    let (e_t, x_o) = (s.eyes[1].position(), Vec3::new(0.1, 0.0, 0.05));
    let at_the_eye = depth(e_t) - map.normal_offset;
    let either = probe_points(map, at_the_eye, e_t, x_o);
    assert!(matches!(either[..], [None, Some(q)] if q.distance(e_t) < 1e-5), "f = 0: either {either:?}");
    let ahead = probe_points(map, at_the_eye + 0.3, e_t, x_o);
    assert!(matches!(ahead[..], [Some(q)] if depth(q) > depth(e_t)), "f > 0 clearly: one point {ahead:?}");
    assert_eq!(probe_points(map, at_the_eye - 0.3, e_t, x_o), vec![None], "f < 0 clearly: never reached");
    // A ray whose depth span is exactly the threshold of "across the axis".
    let w_x = depth(x_o);
    let towards = (x_o - e_t).normalize();
    let e_near = x_o - towards * ((1e-6 * w_x.abs()) / towards.dot(map.view_proj.row(3).truncate()));
    let ahead_of_it = depth(e_near) - map.normal_offset + 0.01;
    let points = probe_points(map, ahead_of_it, e_near, x_o);
    assert_eq!(points, vec![None, Some(x_o)], "span at the threshold: across, or reaching x_o");
}
