//! Tests of the mannequin's parts: the prisms, the joint tree, the grid spacing.

use super::body::body;
use super::contour::contour;
use super::prisms::build_prisms_in_pose;
use super::tree::Tree;

/// The prism mannequin: every prism closed and wound outwards, every vertex in the group of
/// its cone's joint with weight 1 on it, the triangle budget about kept.
#[test]
fn prisms_are_closed_outward_and_grouped_by_their_joints() {
    use glam::Vec3;
    let bvh = crate::anim::bvh::parse(crate::anim::demo::walk_bvh(1).as_bytes(), "walk.bvh")
        .expect("the demo walk parses");
    let sk = bvh.skeleton;
    let (mesh, weights) = build_prisms_in_pose(&sk, &sk.rest_world(), glam::Mat4::IDENTITY, 1_000);
    assert_eq!(weights.len(), mesh.positions.len());
    assert!(
        (500..=2_000).contains(&mesh.triangles.len()),
        "{}",
        mesh.triangles.len()
    );
    // Closed: every directed edge a→b meets a b→a.
    let mut edges = std::collections::HashMap::new();
    for t in &mesh.triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *edges.entry((a, b)).or_insert(0i32) += 1;
            *edges.entry((b, a)).or_insert(0i32) -= 1;
        }
    }
    assert!(edges.values().all(|&n| n == 0), "an open or flipped prism");
    // Outward: every prism is convex, so each face's normal points away from the centre
    // of the prism it belongs to (its connected piece of the mesh).
    let mut root: Vec<usize> = (0..mesh.positions.len()).collect();
    pub(super) fn find(root: &mut [usize], v: usize) -> usize {
        let mut v = v;
        while root[v] != v {
            root[v] = root[root[v]];
            v = root[v];
        }
        v
    }
    for t in &mesh.triangles {
        for e in [t[1], t[2]] {
            let (x, y) = (find(&mut root, t[0] as usize), find(&mut root, e as usize));
            root[x] = y;
        }
    }
    let mut sum = std::collections::HashMap::<usize, (Vec3, f32)>::new();
    for (v, p) in mesh.positions.iter().enumerate() {
        let e = sum.entry(find(&mut root, v)).or_insert((Vec3::ZERO, 0.0));
        e.0 += *p;
        e.1 += 1.0;
    }
    let mut faces = 0;
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|v| mesh.positions[v as usize]);
        let n = (b - a).cross(c - a);
        if n.length() < 1e-6 * (b - a).length().max(1e-6) {
            continue; // a zero-area face (a zero radius)
        }
        let (s, count) = sum[&find(&mut root, t[0] as usize)];
        let centre = s / count;
        assert!(
            n.dot((a + b + c) / 3.0 - centre) > 0.0,
            "a face turned inwards"
        );
        faces += 1;
    }
    assert!(faces > mesh.triangles.len() / 2);
    for (v, w) in weights.iter().enumerate() {
        assert_eq!(w.weights[0], 1.0);
        let group = mesh
            .triangles
            .iter()
            .position(|t| t.contains(&(v as u32)))
            .map(|t| mesh.triangle_group[t]);
        if let Some(g) = group {
            assert_eq!(
                mesh.groups[g as usize],
                sk.joints[w.joints[0] as usize].name
            );
        }
    }
}

/// The common ancestor by the plain walk: up from `i`, the first joint that `j`'s walk
/// up meets.
fn common_by_walking(parent: &[Option<usize>], i: usize, j: usize) -> Option<usize> {
    let mut up_from_i = vec![false; parent.len()];
    let mut k = Some(i);
    while let Some(a) = k {
        up_from_i[a] = true;
        k = parent[a];
    }
    let mut k = Some(j);
    while let Some(a) = k {
        if up_from_i[a] {
            return Some(a);
        }
        k = parent[a];
    }
    None
}

/// Two trees of branches and chains (parents before children, as in a skeleton): every
/// pair's common ancestor and distance along the bones agree with the plain walk, through
/// both the depth-first shortcut (one joint above the other) and binary lifting.
#[test]
fn the_tree_finds_the_common_ancestor_of_every_pair() {
    let mut parent = vec![None];
    let mut seed = 7u32;
    for c in 1..300 {
        seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12_345);
        parent.push(match c {
            150 => None,
            _ if seed % 4 == 0 => Some((seed as usize >> 8) % c),
            _ => Some(c - 1),
        });
    }
    let tree = Tree::new(&parent, |c| 1.0 + (c % 3) as f32);
    for i in 0..parent.len() {
        for j in 0..parent.len() {
            let want = common_by_walking(&parent, i, j);
            assert_eq!(tree.common(i, j), want, "{i} {j}");
            if let Some(a) = want {
                let (_, hops) = tree.between(i, j).expect("one tree");
                assert_eq!(hops, tree.depth[i] + tree.depth[j] - 2 * tree.depth[a]);
            }
        }
    }
}

/// The grid's backstop: a spacing that is not a positive number makes no grid at all (a
/// spacing of zero once meant a grid of `usize::MAX` samples), at once.
#[test]
fn a_spacing_that_is_not_a_positive_number_makes_no_grid() {
    let bvh = crate::anim::bvh::parse(crate::anim::demo::walk_bvh(1).as_bytes(), "walk.bvh")
        .expect("the demo walk parses");
    let sk = bvh.skeleton;
    let body = body(&sk, &sk.rest_world(), glam::Mat4::IDENTITY);
    let start = std::time::Instant::now();
    for h in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        let mesh = contour(&body, h, true);
        assert!(mesh.triangles.is_empty(), "{h}");
        assert!(mesh.positions.iter().all(|p| p.is_finite()), "{h}");
    }
    assert!(start.elapsed().as_secs() < 30, "{:?}", start.elapsed());
}
