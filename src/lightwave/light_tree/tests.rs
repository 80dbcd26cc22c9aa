use super::*;
use crate::lightwave::reference::{default_d_min, gather_vertex};
use crate::lightwave::vpl::{generate_wave, Lobe, WaveParams};
use crate::scene::builtin;

/// The volume wave of a built-in scene with its vertices, as the renderer makes them.
fn scene_wave(name: &str, angle: u32, k: u32) -> (Vec<Vec3>, Vec<Vec3>, Vec<Vpl>, Falloff) {
    let scene = builtin(name).expect("a built-in scene");
    let reach = scene.bounds().farthest_corner_distance(scene.light.position);
    let vpls = generate_wave(&scene.light, &WaveParams::new(angle, k, reach));
    let falloff = Falloff::clamped(default_d_min(&scene.bounds()));
    (scene.mesh.positions.clone(), scene.mesh.normals.clone(), vpls, falloff)
}

fn pseudo_random_vpls(count: usize, lobe: Lobe) -> Vec<Vpl> {
    let mut state = 0x2545_f491_u32;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state as f32 / u32::MAX as f32
    };
    (0..count)
        .map(|i| {
            let p = Vec3::new(next() * 2.0 - 1.0, next() * 2.0 + 0.5, next() * 2.0 - 1.0);
            let d = Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5).normalize_or(Vec3::Y);
            let power = Vec3::new(next(), next(), next()) * 0.1;
            Vpl::with_lobe(p, d, power, 1, i, lobe)
        })
        .collect()
}

#[test]
fn every_inner_node_sums_and_bounds_its_children_and_every_leaf_is_its_vpl() {
    let vpls = pseudo_random_vpls(77, Lobe::Lambertian);
    let tree = LightTree::build(&vpls, &[(0, 30), (30, 0), (30, 47)]);
    assert_eq!(
        (tree.roots, tree.nodes.len()),
        (2, 2 * 30 - 1 + 2 * 47 - 1),
        "two trees, the empty range none"
    );
    assert_eq!(
        (tree.nodes[0].skip(), tree.nodes[59].cluster()),
        (59, 2),
        "the second root follows the first tree"
    );
    let mut leaves = Vec::new();
    for (i, node) in tree.nodes.iter().enumerate() {
        if tree.is_leaf(i) {
            leaves.push(node.representative());
            continue;
        }
        // Depth-first: the left child follows, the right one starts where the left's
        // subtree ends, and the node's subtree ends where the right one's does.
        let (left, right) = (i + 1, tree.nodes[i + 1].skip());
        assert_eq!(tree.nodes[right].skip(), node.skip(), "node {i}");
        let (a, b) = (&tree.nodes[left], &tree.nodes[right]);
        let sum = Vec3::from_slice(&a.intensity[..3]) + Vec3::from_slice(&b.intensity[..3]);
        assert!((Vec3::from_slice(&node.intensity[..3]) - sum).abs().max_element() < 1e-5, "node {i}");
        let axis = Vec3::from_slice(&node.normal[..3]).normalize();
        let bound = &tree.bounds[i];
        for (child, j) in [(a, left), (b, right)] {
            // The corners are kept as centre ± half, which rounds.
            let (lower, upper) = (tree.bounds[j].lower(), tree.bounds[j].upper());
            assert!(lower.cmpge(bound.lower() - 1e-6).all() && upper.cmple(bound.upper() + 1e-6).all());
            assert_eq!(child.cluster(), node.cluster());
        }
        for v in leaves_under(&tree, i) {
            assert!(
                bound.lower().cmple(v.position() + 1e-6).all()
                    && bound.upper().cmpge(v.position() - 1e-6).all()
            );
            assert!(
                axis.dot(v.direction()) >= bound.cone_cosine() - 1e-5,
                "node {i}'s cone holds its VPLs' normals"
            );
        }
    }
    assert_eq!(leaves.len(), 77);
    let same = |a: &Vpl, b: &Vpl| {
        a.position() == b.position() && a.direction() == b.direction() && a.intensity == b.intensity
    };
    for vpl in &vpls {
        assert!(leaves.iter().any(|l| same(l, vpl)), "every VPL is a leaf, exactly");
    }
}

fn leaves_under(tree: &LightTree, i: usize) -> Vec<Vpl> {
    (i..tree.nodes[i].skip()).filter(|&j| tree.is_leaf(j)).map(|j| tree.nodes[j].representative()).collect()
}

/// The sub-block of `points` (position, normal), its estimates 0.
fn sub_block_of(points: &[(Vec3, Vec3)]) -> SubBlock {
    let with_estimates: Vec<(Vec3, Vec3, f32)> = points.iter().map(|&(x, n)| (x, n, 0.0)).collect();
    SubBlock::new(&with_estimates, 0.02).expect("a point at least")
}

#[test]
fn a_bound_holds_for_every_vpl_of_its_node() {
    // The bound of every node at many receivers is at least what each of its VPLs gives
    // (luminance), so accepting a node under the threshold errs by at most its bound.
    for lobe in [Lobe::Lambertian, Lobe::Obliquity] {
        let vpls = pseudo_random_vpls(120, lobe);
        let tree = LightTree::build(&vpls, &[(0, vpls.len())]);
        let falloff = Falloff::clamped(0.05);
        let d_min2 = falloff.d_min * falloff.d_min;
        let receivers = pseudo_random_vpls(40, Lobe::Lambertian);
        for r in &receivers {
            let (x, n) = (r.position() * 1.5, r.direction());
            let alone = sub_block_of(&[(x, n)]);
            for i in 0..tree.nodes.len() {
                let most = leaves_under(&tree, i)
                    .iter()
                    .map(|v| luminance(crate::lightwave::reference::vpl_irradiance(v, x, n, falloff)))
                    .fold(0.0, f32::max);
                let b = sub_bound(&tree.bounds[i], &alone, d_min2);
                assert!(b >= most * (1.0 - 1e-3), "{lobe:?} node {i}: bound {b} < a VPL's {most}");
            }
        }
    }
}

#[test]
fn a_sub_blocks_bound_holds_for_every_receiver_of_it_and_every_vpl_of_its_node() {
    // Sub-blocks of neighbours, as a tile's: on one plane with one normal, and spread
    // over a corner with three.
    for lobe in [Lobe::Lambertian, Lobe::Obliquity] {
        let vpls = pseudo_random_vpls(120, lobe);
        let tree = LightTree::build(&vpls, &[(0, vpls.len())]);
        let falloff = Falloff::clamped(0.05);
        let d_min2 = falloff.d_min * falloff.d_min;
        let flat: Vec<(Vec3, Vec3)> = (0..32)
            .map(|i| (Vec3::new(0.02 * (i % 8) as f32, 0.0, 0.3 + 0.02 * (i / 8) as f32), Vec3::Y))
            .collect();
        let corner: Vec<(Vec3, Vec3)> = (0..32)
            .map(|i| {
                let n = [Vec3::Y, Vec3::X, Vec3::Z][i % 3];
                (Vec3::new(-1.0, 0.0, -1.0) + 0.01 * i as f32 * Vec3::ONE, n)
            })
            .collect();
        for points in [flat, corner] {
            let sub = sub_block_of(&points);
            for i in 0..tree.nodes.len() {
                let b = sub_bound(&tree.bounds[i], &sub, d_min2);
                for &(x, n) in &points {
                    let most = leaves_under(&tree, i)
                        .iter()
                        .map(|v| luminance(crate::lightwave::reference::vpl_irradiance(v, x, n, falloff)))
                        .fold(0.0, f32::max);
                    assert!(b >= most * (1.0 - 1e-3), "{lobe:?} node {i}: bound {b} < a VPL's {most}");
                }
            }
        }
    }
}

#[test]
fn a_cut_with_no_error_allowed_is_the_full_gather() {
    let vpls = pseudo_random_vpls(64, Lobe::Obliquity);
    let tree = LightTree::build(&vpls, &[(0, vpls.len())]);
    let falloff = Falloff::clamped(0.05);
    for (x, n) in
        [(Vec3::ZERO, Vec3::Y), (Vec3::new(0.5, 1.0, 0.2), Vec3::X), (Vec3::new(0.0, 3.0, 0.0), -Vec3::Y)]
    {
        let full = gather_vertex(&vpls, x, n, falloff);
        let cut = cut_vertex(&tree, x, n, falloff, &[1.0], 0.0);
        assert!(
            (cut.irradiance - full).abs().max_element() <= 1e-5 * full.max_element().max(1e-9),
            "{cut:?} {full}"
        );
    }
}

#[test]
fn the_mean_normal_is_the_obliquity_lobe_of_a_cluster_exactly() {
    // Four VPLs at one point facing four ways, the same colour: the one representative
    // gives what the four give (the lobe is linear in the normal).
    let p = Vec3::new(0.0, 1.0, 0.0);
    let normals = [Vec3::X, -Vec3::Y, Vec3::new(0.0, -0.6, 0.8), Vec3::Z];
    let vpls: Vec<Vpl> = normals
        .iter()
        .enumerate()
        .map(|(i, &d)| Vpl::new(p, d, Vec3::splat(0.3 + i as f32 * 0.1), 1, i))
        .collect();
    let tree = LightTree::build(&vpls, &[(0, 4)]);
    let (x, n, falloff) = (Vec3::new(0.3, 0.0, 0.2), Vec3::Y, Falloff::clamped(0.01));
    let root = cut_vertex(&tree, x, n, falloff, &[1.0], f32::INFINITY);
    let alone = crate::lightwave::reference::vpl_irradiance(&tree.nodes[0].representative(), x, n, falloff);
    assert_eq!(root.irradiance, alone, "an infinite error allowed: the root alone");
    let full = gather_vertex(&vpls, x, n, falloff);
    assert!((root.irradiance - full).length() < 1e-5 * full.length(), "{} vs {full}", root.irradiance);
}

#[test]
fn clusters_behind_the_receiver_are_never_split_and_give_nothing() {
    let vpls = pseudo_random_vpls(200, Lobe::Lambertian);
    let tree = LightTree::build(&vpls, &[(0, vpls.len())]);
    // A receiver above all the VPLs, facing up: every one is behind its plane.
    let cut = cut_vertex(&tree, Vec3::new(0.0, 10.0, 0.0), Vec3::Y, Falloff::clamped(0.05), &[1.0], 0.0);
    let coarse = CoarseCut::new(&tree).len();
    assert_eq!(
        (cut.irradiance, cut.representatives, cut.evaluations),
        (Vec3::ZERO, 0, coarse as f32 + 1.0),
        "the root's one bound (one receiver, one sub-block), 0: the root dropped, nothing to evaluate"
    );
}

#[test]
fn a_tile_whose_cut_does_not_fit_gathers_every_vpl() {
    // Over a field of VPLs with no error allowed every leaf is in the cut: more than
    // the list holds, so the tile sums every VPL, exactly the full gather.
    let vpls = pseudo_random_vpls(CUT_LIST + 10, Lobe::Obliquity);
    let tree = LightTree::build(&vpls, &[(0, vpls.len())]);
    let falloff = Falloff::clamped(0.05);
    let (x, n) = (Vec3::new(0.1, -0.5, 0.0), Vec3::Y);
    let cut = cut_vertex(&tree, x, n, falloff, &[1.0], 0.0);
    let full = gather_vertex(&vpls, x, n, falloff);
    assert_eq!(cut.representatives as usize, vpls.len(), "every VPL");
    assert!((cut.irradiance - full).abs().max_element() <= 1e-4 * full.max_element(), "{cut:?} {full}");
}

#[test]
fn each_visibility_cluster_weighs_its_own_tree() {
    let vpls = pseudo_random_vpls(90, Lobe::Lambertian);
    let tree = LightTree::build(&vpls, &[(0, 40), (40, 50)]);
    let (x, n, falloff) = (Vec3::new(0.0, -0.5, 0.0), Vec3::Y, Falloff::clamped(0.05));
    let cut = cut_vertex(&tree, x, n, falloff, &[0.25, 1.0], 0.0);
    let expected =
        gather_vertex(&vpls[..40], x, n, falloff) * 0.25 + gather_vertex(&vpls[40..], x, n, falloff);
    assert!((cut.irradiance - expected).abs().max_element() < 1e-5 * expected.max_element());
}

#[test]
fn on_cornell_dense_the_default_cut_is_within_two_percent_for_an_eighth_of_the_work() {
    // In the GPU's tiles of 128 consecutive vertices (both schedules take the same).
    let (positions, normals, vpls, falloff) = scene_wave("cornell-dense", 5, 5);
    let tree = LightTree::build(&vpls, &[(0, vpls.len())]);
    let full = crate::lightwave::reference::gather_cpu(&positions, &normals, &vpls, falloff);
    let cut = gather_cut(&positions, &normals, &tree, falloff, crate::lightwave::settings::DEFAULT_CUT_ERROR);
    let irradiance: Vec<Vec3> = cut.iter().map(|c| c.irradiance).collect();
    let evaluations: f64 = cut.iter().map(|c| c.evaluations as f64).sum();
    let ratio = (positions.len() * vpls.len()) as f64 / evaluations;
    let error = relative_rmse(&irradiance, &full);
    println!("cornell-dense: {ratio:.1}x fewer evaluations, relative RMSE {error:.4}");
    assert!(error <= 0.02, "relative RMSE {error:.4}");
    assert!(ratio >= 8.0, "{ratio:.1}× fewer evaluations");
}

/// `cargo test --lib light_tree -- --ignored --nocapture`: the cut's figures on the
/// built-in scenes (an experiment, not a check).
#[test]
#[ignore]
fn print_cut_figures() {
    for (name, angle, k) in [("cornell", 5, 5), ("cornell-dense", 5, 5), ("cornell", 2, 5), ("cornell", 1, 5)]
    {
        let (positions, normals, vpls, falloff) = scene_wave(name, angle, k);
        let tree = LightTree::build(&vpls, &[(0, vpls.len())]);
        let full = crate::lightwave::reference::gather_cpu_fast(&positions, &normals, &vpls, falloff);
        for error in [0.004, 0.006, 0.01, 0.02] {
            let cut = gather_cut(&positions, &normals, &tree, falloff, error);
            let irradiance: Vec<Vec3> = cut.iter().map(|c| c.irradiance).collect();
            let evaluations: f64 = cut.iter().map(|c| c.evaluations as f64).sum();
            let overflowed = cut.iter().filter(|c| c.representatives as usize == vpls.len()).count();
            println!(
                "{name} a={angle}: {} vertices, {} VPLs, error {error}: {:.1}x fewer evaluations, rel RMSE {:.4}, {overflowed} vertices in overflowed tiles",
                positions.len(),
                vpls.len(),
                (positions.len() * vpls.len()) as f64 / evaluations,
                relative_rmse(&irradiance, &full)
            );
        }
    }
}

/// A receiver as a tile's blocks take it: position, normal, estimated light.
type TilePoint = (Vec3, Vec3, f32);

/// The lanes' tests' case: a tree of 300 pseudo-random VPLs of `lobe`, a tile of
/// cornell's vertices from (first, count) with their coarse estimates × 30 (so that the
/// bounds fall on both sides of the thresholds), and d_min².
fn lanes_case(lobe: Lobe) -> (LightTree, impl Fn(usize, usize) -> Vec<TilePoint>, f32) {
    let (positions, normals, _, falloff) = scene_wave("cornell", 30, 2);
    let tree = LightTree::build(&pseudo_random_vpls(300, lobe), &[(0, 300)]);
    let coarse = CoarseCut::new(&tree);
    let tile_of = move |first: usize, count: usize| {
        (first..first + count)
            .map(|v| (positions[v], normals[v], coarse.estimate(positions[v], normals[v], falloff) * 30.0))
            .collect()
    };
    (tree, tile_of, falloff.d_min * falloff.d_min)
}

#[test]
fn the_lanes_bound_and_decide_as_one_block_at_a_time_does() {
    // Both waves' lobes, on four tiles of cornell's vertices, against every node of the
    // tree, at every level (sub-blocks, quarters, receivers): the lanes must give sub_bound's
    // bound exactly, say "over" exactly where over_threshold says so for that block
    // alone, and count the bounds the one-at-a-time search would have taken.
    for lobe in [Lobe::Lambertian, Lobe::Obliquity] {
        let (tree, tile_of, d_min2) = lanes_case(lobe);
        for tile in (0..4).map(|t| t * 1000) {
            let points = tile_of(tile, 125);
            let blocks = TileBlocks::new(&points, 0.006);
            let quarters = blocks.quarters.iter().zip(points.chunks(SUB_SIZE));
            let receivers = blocks.receivers.iter().zip(points.chunks(QUARTER_SIZE));
            let levels: Vec<(&BlockLanes, Vec<SubBlock>)> =
                std::iter::once((&blocks.subs, blocks_of(SUB_SIZE, &points)))
                    .chain(quarters.map(|(l, s)| (l, blocks_of(QUARTER_SIZE, s))))
                    .chain(receivers.map(|(l, q)| (l, blocks_of(1, q))))
                    .collect();
            assert_eq!(levels.len(), 1 + 4 + 16);
            let (mut overs, mut unders) = (0, 0);
            for node in &tree.bounds {
                for (level, (lanes, one_by_one)) in levels.iter().enumerate() {
                    let (bound, over) = lanes.bounds_and_over(node, d_min2);
                    let said: Vec<bool> =
                        one_by_one.iter().map(|b| over_threshold(node, b, d_min2)).collect();
                    for (l, b) in one_by_one.iter().enumerate() {
                        assert_eq!(bound[l], sub_bound(node, b, d_min2), "level {level}, lane {l}");
                    }
                    assert_eq!(&over[..said.len()], &said[..], "level {level}");
                    let first = said.iter().position(|&o| o);
                    let taken = first.map_or(said.len(), |f| f + 1) as u32;
                    assert_eq!(lanes.first_over(node, d_min2), (first, taken), "level {level}");
                    (overs, unders) = (overs + said.iter().filter(|&&o| o).count(), unders + said.len());
                }
            }
            assert!(overs > 0 && overs < unders, "{lobe:?}: both answers occur ({overs} of {unders})");
        }
    }
}

#[test]
fn the_packed_lists_place_each_tile_where_the_tiles_before_it_stopped_while_they_fit() {
    // Under CUT_SHARE words a tile, each list fits whatever the others take, as with a
    // stride of the most one takes.
    let small = CutListLayout::new(1000, 1);
    assert_eq!((small.stride, small.tile_words), (CUT_HEADER, 1001));
    assert_eq!(
        small.places(&[Some(1001), Some(1001), None, Some(5)]),
        [Some(0), Some(1001), None, Some(2002)]
    );
    assert_eq!(small.words(3 * CUT_TILE), 3 * CUT_HEADER + 3 * 1001 + 1001);
    // Over it, the tiles share CUT_SHARE words each: what long lists take, a later long
    // one finds gone, and a later short one may still fit.
    let long = 20_000;
    let large = CutListLayout::new(long - 1, 1);
    assert_eq!(large.tile_words, long);
    let tiles = 9;
    assert!(tiles * CUT_SHARE > CUT_LIST - CUT_HEADER && tiles * CUT_SHARE < 4 * long);
    let lists =
        [Some(long), Some(long), Some(long), Some(100), Some(long), Some(100), None, Some(5), Some(5)];
    let three = 3 * long;
    let expected = [Some(0), Some(long), Some(2 * long), Some(three), None, Some(three + 100), None];
    assert_eq!(large.places(&lists), [&expected[..], &[Some(three + 200), Some(three + 205)]].concat());
    assert_eq!(large.words(tiles * CUT_TILE), tiles * CUT_HEADER + tiles * CUT_SHARE + long);
    // A mesh of fewer tiles than the longest list needs shares still holds one.
    let one = CutListLayout::new(5 * CUT_SHARE, 1);
    assert_eq!(one.places(&[Some(one.tile_words)]), [Some(0)]);
    assert_eq!(one.words(CUT_TILE), CUT_HEADER + (CUT_LIST - CUT_HEADER) + one.leaves_words);
}

#[test]
fn a_tile_whose_list_finds_the_packed_words_gone_reads_the_list_of_every_leaf() {
    // 20,000 VPLs and no error allowed: every tile's list is every leaf, 20,001 words, so
    // the packed words of 4 tiles (at least a longest list's, 65,533) hold three of them
    // and the fourth tile's header points at the list of every leaf after them.
    let vpls = pseudo_random_vpls(20_000, Lobe::Obliquity);
    let tree = LightTree::build(&vpls, &[(0, vpls.len())]);
    let points = 4 * CUT_TILE;
    let positions: Vec<Vec3> =
        (0..points).map(|v| Vec3::new(v as f32 / points as f32 - 0.5, -0.5, 0.0)).collect();
    let normals = vec![Vec3::Y; points];
    let layout = CutListLayout::new(vpls.len(), 1);
    let mut words = vec![u32::MAX; layout.words(points)];
    let falloff = Falloff::clamped(0.05);
    let (longest, every_vpl) = tile_cuts(&tree, (&positions, &normals), falloff, 0.0, (layout, &mut words));
    assert_eq!((longest as usize, every_vpl), (vpls.len(), 1));
    let list = vpls.len() + 1;
    let packed = CUT_LIST - CUT_HEADER;
    assert!(3 * list <= packed && 4 * list > packed && 4 * CUT_SHARE < packed);
    let lists_at = 4 * CUT_HEADER;
    let starts: Vec<u32> = (0..4).map(|t| words[t * CUT_HEADER]).collect();
    let expected = [lists_at, lists_at + list, lists_at + 2 * list, lists_at + packed].map(|w| w as u32);
    assert_eq!(starts, expected);
    let every: Vec<u32> =
        std::iter::once(vpls.len() as u32).chain(every_leaf(&tree)[0].iter().map(|&i| i as u32)).collect();
    for start in starts {
        assert_eq!(words[start as usize..start as usize + list], every[..], "a list at {start}");
    }
    // The oracle (gather_cut_tiles) chooses its cuts with the same places.
    let points: Vec<(Vec3, Vec3)> = positions.iter().copied().zip(normals.iter().copied()).collect();
    let cuts = choose_cuts(&tree, &CoarseCut::new(&tree), &points, falloff, 0.0, layout);
    let places: Vec<Option<usize>> = cuts.iter().map(|c| c.1).collect();
    assert_eq!(places, [Some(0), Some(list), Some(2 * list), None]);
    assert!(cuts[..3].iter().all(|c| c.0.trees.is_some()) && cuts[3].0.trees.is_none());
}

#[test]
fn the_builds_sort_keys_order_coordinates_as_total_cmp_does() {
    let values = [
        f32::NEG_INFINITY,
        -3.0e38,
        -1.0,
        -1e-40,
        -0.0,
        0.0,
        1e-40,
        1.0,
        2.0,
        3.0e38,
        f32::INFINITY,
        f32::NAN,
        -f32::NAN,
    ];
    for a in values {
        for b in values {
            assert_eq!(sort_key(a).cmp(&sort_key(b)), a.total_cmp(&b), "{a} against {b}");
        }
    }
    // The index below the key breaks ties, and is what the entry stands for.
    let entry = sort_key(0.5) << 32 | 7;
    assert_eq!(vpl_of(entry), 7);
}

/// `points` in blocks of `size` consecutive ones, as the walk's levels have them.
fn blocks_of(size: usize, points: &[(Vec3, Vec3, f32)]) -> Vec<SubBlock> {
    points.chunks(size).filter_map(|c| SubBlock::new(c, 0.006)).collect()
}

/// must_split's verdict by the search it replaced, one block at a time: the hint, then
/// each sub-block (its bound whole until one is above 0), an over one's quarters, an
/// over quarter's receivers; (split, lit, bounds, splitter).
fn verdict_one_at_a_time(
    node: &NodeBound,
    points: &[(Vec3, Vec3, f32)],
    d_min2: f32,
    hint: Option<usize>,
) -> (bool, bool, u32, Option<usize>) {
    let receivers = blocks_of(1, points);
    let mut bounds = 0;
    if let Some(r) = hint {
        bounds += 1;
        if over_threshold(node, &receivers[r], d_min2) {
            return (true, true, bounds, hint);
        }
    }
    let mut lit = false;
    for (b, sub) in blocks_of(SUB_SIZE, points).iter().enumerate() {
        bounds += 1;
        let over = if lit {
            over_threshold(node, sub, d_min2)
        } else {
            let bound = sub_bound(node, sub, d_min2);
            lit = bound > 0.0;
            bound > sub.threshold
        };
        if !over {
            continue;
        }
        let sub_points = &points[b * SUB_SIZE..((b + 1) * SUB_SIZE).min(points.len())];
        for (q, quarter) in blocks_of(QUARTER_SIZE, sub_points).iter().enumerate() {
            bounds += 1;
            if !over_threshold(node, quarter, d_min2) {
                continue;
            }
            let first = b * SUB_SIZE + q * QUARTER_SIZE;
            for (r, receiver) in receivers.iter().enumerate().skip(first).take(QUARTER_SIZE) {
                bounds += 1;
                if over_threshold(node, receiver, d_min2) {
                    return (true, true, bounds, Some(r));
                }
            }
        }
    }
    (false, lit, bounds, None)
}

#[test]
fn the_walks_verdict_is_the_one_at_a_time_searchs() {
    // Every node of a tree against a whole tile and a partial one (40 receivers: a
    // sub-block of 8), with no hint, the first receiver and the last as hints.
    for lobe in [Lobe::Lambertian, Lobe::Obliquity] {
        let (tree, tile_of, d_min2) = lanes_case(lobe);
        for (first, count) in [(0, CUT_TILE), (2000, 40)] {
            let points = tile_of(first, count);
            let blocks = TileBlocks::new(&points, 0.006);
            let mut splits = 0;
            for node in &tree.bounds {
                for hint in [None, Some(0), Some(count - 1)] {
                    let v = must_split(node, &blocks, d_min2, hint);
                    let expected = verdict_one_at_a_time(node, &points, d_min2, hint);
                    assert_eq!(
                        (v.split, v.lit, v.bounds, v.splitter),
                        expected,
                        "{count} receivers, hint {hint:?}"
                    );
                    splits += usize::from(v.split);
                }
            }
            assert!(splits > 0 && splits < 3 * tree.bounds.len(), "{lobe:?}: both verdicts occur");
        }
    }
}

#[test]
fn the_coarse_estimate_in_lanes_is_the_one_at_a_time_estimate_exactly() {
    // Both lobes, with and without the near field's cut, at cornell's vertices eight at
    // a time: every lane must be the scalar estimate bit for bit (the walk's thresholds
    // come from it). The near field's cut must leave nodes out somewhere, so that both
    // sides of the lanes' skip are taken.
    for lobe in [Lobe::Lambertian, Lobe::Obliquity] {
        let (positions, normals, _, clamped) = scene_wave("cornell", 30, 2);
        let tree = LightTree::build(&pseudo_random_vpls(3000, lobe), &[(0, 3000)]);
        let coarse = CoarseCut::new(&tree);
        let mut estimates = Vec::new();
        for falloff in [clamped, Falloff::with_near_field(clamped.d_min)] {
            let mut these = Vec::new();
            for first in (0..positions.len() - LANES).step_by(37) {
                let x: [Vec3; LANES] = std::array::from_fn(|l| positions[first + l]);
                let n: [Vec3; LANES] = std::array::from_fn(|l| normals[first + l]);
                let lanes = coarse.estimate_lanes(&x, &n, falloff);
                for l in 0..LANES {
                    let one = coarse.estimate(x[l], n[l], falloff);
                    assert_eq!(
                        lanes[l].to_bits(),
                        one.to_bits(),
                        "vertex {}: {} vs {one}",
                        first + l,
                        lanes[l]
                    );
                    these.push(one);
                }
            }
            estimates.push(these);
        }
        let cut = estimates[0].iter().zip(&estimates[1]).filter(|(a, b)| a != b).count();
        assert!(cut > 0, "{lobe:?}: the near field's cut left no node out");
    }
}

#[test]
fn the_relative_rmse_of_an_unlit_scene_is_no_figure_at_all() {
    let dark = [Vec3::ZERO; 3];
    assert!(relative_rmse(&dark, &dark).is_nan(), "nothing lit: NaN, not a perfect 0");
    let lit = [Vec3::ONE, Vec3::ZERO, Vec3::splat(2.0)];
    let off = [Vec3::splat(1.1), Vec3::ONE, Vec3::splat(2.0)];
    // Only the lit vertices count: √((0.1² + 0) / 2).
    assert!((relative_rmse(&off, &lit) - (0.01f64 / 2.0).sqrt()).abs() < 1e-6);
}
