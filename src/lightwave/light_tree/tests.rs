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
        for child in [a, b] {
            assert!(child.lower().cmpge(node.lower()).all() && child.upper().cmple(node.upper()).all());
            assert_eq!(child.cluster(), node.cluster());
        }
        for v in leaves_under(&tree, i) {
            assert!(
                axis.dot(v.direction()) >= node.upper[3] - 1e-5,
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
            let frame = ReceiverBlock::point(x, n);
            for (i, node) in tree.nodes.iter().enumerate() {
                let most = leaves_under(&tree, i)
                    .iter()
                    .map(|v| luminance(crate::lightwave::reference::vpl_irradiance(v, x, n, falloff)))
                    .fold(0.0, f32::max);
                let b = bound(node, direction_bound(node, &frame), x, d_min2);
                assert!(b >= most * (1.0 - 1e-3), "{lobe:?} node {i}: bound {b} < a VPL's {most}");
            }
        }
    }
}

#[test]
fn a_blocks_bound_holds_for_every_receiver_of_the_block_and_every_vpl_of_its_node() {
    // Blocks of eight neighbours, as an invocation of the blocked schedule takes them:
    // on one plane with one normal, and spread over a corner with three.
    for lobe in [Lobe::Lambertian, Lobe::Obliquity] {
        let vpls = pseudo_random_vpls(120, lobe);
        let tree = LightTree::build(&vpls, &[(0, vpls.len())]);
        let falloff = Falloff::clamped(0.05);
        let d_min2 = falloff.d_min * falloff.d_min;
        let flat: Vec<(Vec3, Vec3)> =
            (0..8).map(|i| (Vec3::new(0.02 * i as f32, 0.0, 0.3), Vec3::Y)).collect();
        let corner: Vec<(Vec3, Vec3)> = (0..8)
            .map(|i| {
                let n = [Vec3::Y, Vec3::X, Vec3::Z][i % 3];
                (Vec3::new(-1.0, 0.0, -1.0) + 0.03 * i as f32 * Vec3::ONE, n)
            })
            .collect();
        for points in [flat, corner] {
            let block = ReceiverBlock::new(points.iter().copied());
            for (i, node) in tree.nodes.iter().enumerate() {
                let direction = direction_bound(node, &block);
                for &(x, n) in &points {
                    let most = leaves_under(&tree, i)
                        .iter()
                        .map(|v| luminance(crate::lightwave::reference::vpl_irradiance(v, x, n, falloff)))
                        .fold(0.0, f32::max);
                    let b = bound(node, direction, x, d_min2);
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
    assert_eq!(
        (cut.irradiance, cut.evaluations),
        (Vec3::ZERO, 2.0),
        "the root's bound, 0, twice: nothing to evaluate"
    );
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
fn on_cornell_dense_a_two_percent_cut_is_within_two_percent_for_an_eighth_of_the_work() {
    // Each vertex alone (a GPU's tiled schedule walks subgroups of such), and as lavapipe
    // walks them: subgroups of 64 consecutive vertices in blocks of 8 sharing bounds.
    let (positions, normals, vpls, falloff) = scene_wave("cornell-dense", 5, 5);
    let tree = LightTree::build(&vpls, &[(0, vpls.len())]);
    let full = crate::lightwave::reference::gather_cpu(&positions, &normals, &vpls, falloff);
    let lavapipe_groups: Vec<u32> = (0..positions.len() as u32).map(|v| v / 64).collect();
    let alone = gather_cut(&positions, &normals, &tree, falloff, 0.02);
    let blocked = gather_cut_grouped(&positions, &normals, &lavapipe_groups, 8, &tree, falloff, 0.02);
    for (cut, how) in [(alone, "alone"), (blocked, "in blocks of 8")] {
        let irradiance: Vec<Vec3> = cut.iter().map(|c| c.irradiance).collect();
        let evaluations: f64 = cut.iter().map(|c| c.evaluations as f64).sum();
        let ratio = (positions.len() * vpls.len()) as f64 / evaluations;
        let error = relative_rmse(&irradiance, &full);
        assert!(error <= 0.02, "{how}: relative RMSE {error:.4}");
        assert!(ratio >= 8.0, "{how}: {ratio:.1}× fewer evaluations");
    }
}

/// `cargo test --lib light_tree -- --ignored --nocapture`: the cut's figures on the
/// built-in scenes (an experiment, not a check).
#[test]
#[ignore]
fn print_cut_figures() {
    for (name, angle, k) in [("cornell", 5, 5), ("cornell-dense", 5, 5), ("cornell", 2, 5)] {
        let (positions, normals, vpls, falloff) = scene_wave(name, angle, k);
        let tree = LightTree::build(&vpls, &[(0, vpls.len())]);
        let full = crate::lightwave::reference::gather_cpu(&positions, &normals, &vpls, falloff);
        for error in [0.005, 0.01, 0.02, 0.05] {
            let cut = gather_cut(&positions, &normals, &tree, falloff, error);
            // As lavapipe's subgroups walk the tree: 64 consecutive vertices, in blocks of 8.
            let groups: Vec<u32> = (0..positions.len() as u32).map(|v| v / 64).collect();
            let grouped = gather_cut_grouped(&positions, &normals, &groups, 8, &tree, falloff, error);
            let g_irr: Vec<Vec3> = grouped.iter().map(|c| c.irradiance).collect();
            let g_evals: f64 = grouped.iter().map(|c| c.evaluations as f64).sum();
            let fewer = (positions.len() * vpls.len()) as f64 / g_evals;
            println!(
                "  in groups of 64 (blocks of 8): {fewer:.1}x fewer, rel RMSE {:.4}",
                relative_rmse(&g_irr, &full)
            );
            let irradiance: Vec<Vec3> = cut.iter().map(|c| c.irradiance).collect();
            let evaluations: f64 = cut.iter().map(|c| c.evaluations as f64).sum();
            let mut sizes: Vec<f32> = cut.iter().map(|c| c.evaluations).collect();
            sizes.sort_by(f32::total_cmp);
            let capped = format!(
                "evaluations median {} p90 {} max {}",
                sizes[sizes.len() / 2],
                sizes[sizes.len() * 9 / 10],
                sizes[sizes.len() - 1]
            );
            println!(
                "{name} a={angle}: {} vertices, {} VPLs, error {error}: {:.1}x fewer evaluations, rel RMSE {:.4}, {capped} capped",
                positions.len(),
                vpls.len(),
                (positions.len() * vpls.len()) as f64 / evaluations,
                relative_rmse(&irradiance, &full)
            );
        }
    }
}
