//! The mannequin: closed surfaces facing outward (one piece where the limbs are apart in the rest
//! pose), no welding of a hand to a thigh, about the asked-for triangle count, groups that
//! `groups` binding reads back; on every shared BVH; and, posed by the CMU walk through the CPU
//! reference, consistent with joint positions from an independent implementation (three.js).

mod common;

use std::collections::HashMap;

use glam::{Mat4, Vec3};
use vkskin::anim::{Clip, EndSite, Skeleton, TranslationMode};
use vkskin::mesh::bind::{bind, segments, Alignment, BindSource, Source};
use vkskin::mesh::cpu_skin::{prepare, skin};
use vkskin::mesh::{mannequin, Mesh, VertexWeights};

/// A true 2-manifold, closed and consistently wound (trimesh's `is_watertight` and
/// `is_winding_consistent`): every edge in exactly two triangles, which run along it in
/// opposite directions; no triangle repeats a vertex. Every connected piece encloses a positive
/// volume (its triangles face outward). Returns the number of pieces.
fn check_closed(mesh: &Mesh) -> usize {
    let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
    for t in &mesh.triangles {
        assert!(
            t[0] != t[1] && t[1] != t[2] && t[2] != t[0],
            "degenerate triangle {t:?}"
        );
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &n) in &edges {
        let back = edges.get(&(b, a)).copied().unwrap_or(0);
        assert!(
            n == 1 && back == 1,
            "edge {a}-{b} is in {} triangles ({n} one way, {back} the other)",
            n + back
        );
    }
    let mut parent: Vec<u32> = (0..mesh.positions.len() as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for t in &mesh.triangles {
        let a = find(&mut parent, t[0]);
        for &v in &t[1..] {
            let b = find(&mut parent, v);
            parent[b as usize] = a;
        }
    }
    // Signed volume of each piece: the sum of the tetrahedra from the origin to its triangles.
    let mut volume: HashMap<u32, f64> = HashMap::new();
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|v| mesh.positions[v as usize].as_dvec3());
        *volume.entry(find(&mut parent, t[0])).or_default() += a.dot(b.cross(c)) / 6.0;
    }
    for (piece, v) in &volume {
        assert!(*v > 0.0, "piece of vertex {piece} faces inward: volume {v}");
    }
    let mut roots: Vec<u32> = (0..mesh.positions.len() as u32)
        .map(|v| find(&mut parent, v))
        .collect();
    roots.sort();
    roots.dedup();
    roots.len()
}

use common::joint;

/// A stick figure: hips, two legs, a spine, a head, two arms, with a zero-length joint.
fn stick_figure() -> Skeleton {
    let j = |n: &str, p: usize, x: f32, y: f32| joint(n, Some(p), Vec3::new(x, y, 0.0));
    let joints = vec![
        joint("hips", None, Vec3::new(0.0, 9.0, 0.0)),
        j("l_thigh", 0, 1.0, 0.0),
        j("l_shin", 1, 0.0, -4.0),
        j("r_thigh", 0, -1.0, 0.0),
        j("r_shin", 3, 0.0, -4.0),
        j("spine", 0, 0.0, 3.0),
        j("neck", 5, 0.0, 3.0),
        j("neck_twist", 6, 0.0, 0.0),
        j("l_arm", 5, 2.0, 2.5),
        j("r_arm", 5, -2.0, 2.5),
    ];
    let end = |parent: usize, x: f32, y: f32| EndSite {
        parent,
        offset: Vec3::new(x, y, 0.0),
    };
    Skeleton {
        joints,
        end_sites: vec![
            end(2, 0.0, -4.5),
            end(4, 0.0, -4.5),
            end(7, 0.0, 2.0),
            end(8, 5.0, 0.0),
            end(9, -5.0, 0.0),
        ],
    }
}

#[test]
fn a_stick_figure_gets_one_closed_grouped_surface() {
    let sk = stick_figure();
    let mesh = mannequin::build(&sk, mannequin::DEFAULT_TRIANGLES);
    assert_eq!(check_closed(&mesh), 1);
    let n = mesh.triangles.len() as f32;
    let want = mannequin::DEFAULT_TRIANGLES as f32;
    assert!((n / want - 1.0).abs() < 0.3, "{n} triangles for {want}");
    assert!(mesh.groups.iter().all(|g| sk.find(g).is_some()));
    // The mannequin reads back through `groups`, and encloses every bone.
    let rw = sk.rest_world();
    let b = bind(&mesh, &sk, &rw, &BindSource::Auto).unwrap();
    assert_eq!(b.source, Source::Groups);
    let (lo, hi) = mesh.bounds();
    // Feet at y = 0.5, fingertips at x = ±7: End Sites are where the surface ends.
    assert!(
        (lo.y - 0.5).abs() < 0.1 && hi.y > 16.5 && (hi.x - 7.0).abs() < 0.1,
        "{lo} {hi}"
    );
    // Left-right symmetric skeleton, symmetric grid: symmetric bounds.
    assert!((lo.x + hi.x).abs() < 1e-3, "{lo} {hi}");
    // Thicker at the torso than at the arm (which keeps its thickness to a rounded end at the
    // fingertips): the distance from each bone's axis to the nearest vertex.
    let near = |p: Vec3| {
        mesh.positions
            .iter()
            .map(|q| (*q - p).length())
            .fold(f32::INFINITY, f32::min)
    };
    let torso = near(Vec3::new(0.0, 10.5, 0.0));
    let wrist = near(Vec3::new(6.5, 14.5, 0.0));
    assert!(torso > 1.5 * wrist, "torso {torso}, wrist {wrist}");
}

/// Arms hanging down, each hand resting against (and a little into) its thigh: the hand and the
/// thigh are far apart along the bones, so they must not be welded (a web of stretched
/// triangles as soon as the leg or the arm moves). No triangle joins a hand or forearm vertex
/// to a thigh or shin vertex, and every piece is closed and faces outward.
#[test]
fn a_hand_against_a_thigh_is_not_welded_to_it() {
    let j = |n: &str, p: usize, x: f32, y: f32| joint(n, Some(p), Vec3::new(x, y, 0.0));
    let joints = vec![
        joint("hips", None, Vec3::new(0.0, 9.0, 0.0)),
        j("l_thigh", 0, 1.0, 0.0),
        j("l_shin", 1, 0.0, -4.0),
        j("r_thigh", 0, -1.0, 0.0),
        j("r_shin", 3, 0.0, -4.0),
        j("spine", 0, 0.0, 3.0),
        j("chest", 5, 0.0, 2.5),
        j("neck", 6, 0.0, 0.5),
        j("l_arm", 6, 2.0, 0.0),
        j("l_forearm", 8, 0.0, -3.0),
        j("l_hand", 9, -0.1, -3.0),
        j("r_arm", 6, -2.0, 0.0),
        j("r_forearm", 11, 0.0, -3.0),
        j("r_hand", 12, 0.1, -3.0),
    ];
    let end = |parent: usize, x: f32, y: f32| EndSite {
        parent,
        offset: Vec3::new(x, y, 0.0),
    };
    let sk = Skeleton {
        joints,
        end_sites: vec![
            end(2, 0.0, -4.5),
            end(4, 0.0, -4.5),
            end(7, 0.0, 2.5),
            end(10, -0.2, -1.5),
            end(13, 0.2, -1.5),
        ],
    };
    let mesh = mannequin::build(&sk, mannequin::DEFAULT_TRIANGLES);
    let pieces = check_closed(&mesh);
    assert!(pieces >= 1);
    let rw = sk.rest_world();
    let b = bind(&mesh, &sk, &rw, &BindSource::Auto).unwrap();
    assert_eq!(b.source, Source::Groups);
    let names =
        |list: &[&str]| -> Vec<u32> { list.iter().map(|n| sk.find(n).unwrap() as u32).collect() };
    let arm = names(&["l_forearm", "l_hand", "r_forearm", "r_hand"]);
    let leg = names(&["l_thigh", "l_shin", "r_thigh", "r_shin"]);
    let mut hand_vertices = 0;
    for t in &mesh.triangles {
        let joints = t.map(|v| b.vertex_joint[v as usize]);
        hand_vertices += joints.iter().filter(|j| arm.contains(j)).count();
        assert!(
            !(joints.iter().any(|j| arm.contains(j)) && joints.iter().any(|j| leg.contains(j))),
            "a triangle joins arm and leg: {:?}",
            joints.map(|j| &sk.joints[j as usize].name)
        );
    }
    // The hands are still there (the wall between them and the thighs is thin).
    assert!(hand_vertices > 100, "{hand_vertices}");
    let (lo, hi) = mesh.bounds();
    assert!((lo.x + hi.x).abs() < 1e-3, "{lo} {hi}");
}

#[test]
fn detail_raises_the_triangle_count() {
    let sk = stick_figure();
    let mesh = mannequin::build(&sk, 200_000);
    let n = mesh.triangles.len() as f32;
    assert!((n / 200_000.0 - 1.0).abs() < 0.3, "{n}");
    assert_eq!(check_closed(&mesh), 1);
}

/// The demo walk (`vkskin demo`, no file needed): one piece, a true 2-manifold, facing outward.
#[test]
fn the_demo_walk_gets_one_manifold_piece() {
    let bvh = vkskin::anim::bvh::parse(vkskin::anim::demo::walk_bvh(1).as_bytes(), "demo").unwrap();
    let sk = &bvh.skeleton;
    let m = Alignment::default().mesh_from_bvh(sk, None);
    let mesh = mannequin::build_in(sk, m, mannequin::DEFAULT_TRIANGLES);
    assert_eq!(check_closed(&mesh), 1);
}

#[test]
fn every_shared_bvh_gets_a_mannequin() {
    let Some(assets) = common::assets("mannequins of every BVH") else {
        return;
    };
    for path in common::asset_bvhs(&assets) {
        let bvh = vkskin::anim::bvh::load(&path).unwrap();
        let sk = &bvh.skeleton;
        let m = Alignment::default().mesh_from_bvh(sk, None);
        let start = std::time::Instant::now();
        let (mesh, weights) = mannequin::build_weighted(sk, m, mannequin::DEFAULT_TRIANGLES);
        let took = start.elapsed();
        for w in &weights {
            check_weights(w, sk.len());
        }
        let name = path.file_name().unwrap().to_string_lossy();
        let components = check_closed(&mesh);
        let n = mesh.triangles.len();
        eprintln!("{name}: {n} triangles, {components} components, {took:?}");
        // Limbs apart in the rest pose (T- and A-poses): one piece. Arms hanging against the
        // body are kept apart from it by walls, which may cut a piece off.
        let limbs_apart = [
            "cmu_12_01_walk",
            "cmu_03_03_daz",
            "fair1_dab",
            "makehuman__face",
        ]
        .iter()
        .any(|n| name.contains(n));
        if limbs_apart {
            assert_eq!(components, 1, "{name}: {components} pieces");
        }
        assert!(components <= 5, "{name}: {components} pieces");
        assert!((14_000..=26_000).contains(&n), "{name}: {n} triangles");
        // Y-up: taller than deep, and the skin stays near the skeleton (no blob far off).
        let (lo, hi) = mesh.bounds();
        let mut pts: Vec<Vec3> = sk
            .rest_world()
            .iter()
            .map(|w| (m * *w).w_axis.truncate())
            .collect();
        pts.extend(
            sk.end_site_positions(&sk.rest_world().iter().map(|w| m * *w).collect::<Vec<_>>()),
        );
        let (slo, shi) = vkskin::mesh::obj::bounds(&pts);
        let grow = (shi - slo).max_element() * 0.1;
        assert!(
            lo.cmpge(slo - grow).all() && hi.cmple(shi + grow).all(),
            "{name}: mesh {lo}..{hi}, skeleton {slo}..{shi}"
        );
        let rw: Vec<Mat4> = sk.rest_world().iter().map(|w| m * *w).collect();
        let b = bind(&mesh, sk, &rw, &BindSource::Auto).unwrap();
        assert_eq!(b.source, Source::Groups, "{name}");
    }
}

/// The CMU walk: our joint matrices reproduce three.js's joint positions, and the skinned
/// mannequin moves rigidly with them: each vertex keeps its rest distance to its joint's bones
/// when those bones are drawn between the reference positions.
#[test]
fn walk_mannequin_agrees_with_the_reference_joints() {
    let Some(assets) = common::assets("walk against reference") else {
        return;
    };
    let bvh = vkskin::anim::bvh::load(&assets.join("bvh/pybvh__cmu_12_01_walk.bvh")).unwrap();
    let clip = Clip::new(bvh, TranslationMode::Auto);
    let reference: serde_json::Value = serde_json::from_slice(
        &std::fs::read(assets.join("reference/pybvh__cmu_12_01_walk.json")).unwrap(),
    )
    .unwrap();
    let sk = &clip.skeleton;
    // The reference is in the file's own axes (Y-up already): no alignment.
    let m = Mat4::IDENTITY;
    let mesh = mannequin::build_in(sk, m, mannequin::DEFAULT_TRIANGLES);
    let rw = sk.rest_world();
    let b = bind(&mesh, sk, &rw, &BindSource::Auto).unwrap();
    let verts = prepare(&mesh, &b.vertex_joint, &rw);
    let size = mesh.size();

    // Child bones only (End Sites are not in the reference).
    let children: Vec<Vec<usize>> = (0..sk.len()).map(|j| sk.children(j).collect()).collect();
    let dist = |p: Vec3, a: Vec3, c: Vec3| {
        vkskin::mesh::bind::Segment {
            joint: 0,
            head: a,
            tail: c,
        }
        .distance_squared(p)
        .sqrt()
    };
    let rest_pos: Vec<Vec3> = rw.iter().map(|w| w.w_axis.truncate()).collect();
    let _ = segments(sk, &rw);

    let frames = reference["frames"].as_object().unwrap();
    assert!(frames.len() >= 4);
    let mut world = Vec::new();
    for (key, rows) in frames {
        let f: usize = key.parse().unwrap();
        let refpos: Vec<Vec3> = rows
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                let v: Vec<f32> = r
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap() as f32)
                    .collect();
                Vec3::new(v[0], v[1], v[2])
            })
            .collect();
        clip.world_at_frame(f, &mut world);
        for (j, w) in world.iter().enumerate() {
            let d = (w.w_axis.truncate() - refpos[j]).length();
            assert!(
                d < 1e-4 * size,
                "frame {f} joint {}: off by {d}",
                sk.joints[j].name
            );
        }
        let posed = skin(&verts, &world);
        let mut checked = 0;
        for (v, (&p, &j)) in posed.iter().zip(&b.vertex_joint).enumerate() {
            let j = j as usize;
            for &c in &children[j] {
                let before = dist(mesh.positions[v], rest_pos[j], rest_pos[c]);
                let after = dist(p, refpos[j], refpos[c]);
                assert!(
                    (before - after).abs() < 1e-4 * size,
                    "frame {f} vertex {v}: {before} from its bone at rest, {after} posed"
                );
                checked += 1;
            }
        }
        assert!(checked > mesh.positions.len() / 2, "{checked}");
    }
}

/// A chain of `n` unit bones, each turned a little from the last (a tight helix: bones that are
/// far apart along the chain lie side by side, as in a coiled tail).
fn chain(n: usize) -> Skeleton {
    let mut joints = vec![joint("j0", None, Vec3::ZERO)];
    for i in 1..n {
        let a = i as f32 * 0.05;
        joints.push(joint(
            &format!("j{i}"),
            Some(i - 1),
            Vec3::new(0.9 * a.cos(), 0.3, 0.9 * a.sin()),
        ));
    }
    Skeleton {
        joints,
        end_sites: vec![EndSite {
            parent: n - 1,
            offset: Vec3::new(0.0, 1.0, 0.0),
        }],
    }
}

/// Issue 10: the mannequin was cubic in chain depth (a table of every joint pair, each filled
/// by walking up the chain); a 10,001-joint chain did not finish in 300 s. Now the way along
/// the bones is a common-ancestor question of O(log n), so a 10,000-joint chain is built like
/// any figure: one closed piece, about the asked-for triangle count, groups named after joints.
#[test]
fn a_ten_thousand_joint_chain_is_built() {
    let sk = chain(10_000);
    let mesh = mannequin::build(&sk, mannequin::DEFAULT_TRIANGLES);
    assert_eq!(check_closed(&mesh), 1);
    let n = mesh.triangles.len() as f32;
    let want = mannequin::DEFAULT_TRIANGLES as f32;
    assert!((n / want - 1.0).abs() < 0.3, "{n} triangles for {want}");
    assert!(mesh.groups.iter().all(|g| sk.find(g).is_some()));
    // The surface follows the whole chain: from its root to its End Site.
    let rest = sk.rest_positions();
    let (lo, hi) = mesh.bounds();
    let (slo, shi) = vkskin::mesh::obj::bounds(&rest);
    assert!(
        lo.y <= slo.y + 1.0 && hi.y >= shi.y,
        "{lo} {hi} for {slo} {shi}"
    );
}

/// The weights of one vertex: up to four joints of the skeleton, weights strongest first, each
/// in [0, 1], summing to 1; unused slots weigh 0. Returns the number of influences.
fn check_weights(w: &VertexWeights, joints: usize) -> usize {
    let sum: f32 = w.weights.iter().sum();
    assert!((sum - 1.0).abs() < 1e-5, "weights sum to {sum}: {w:?}");
    assert!(
        w.weights.windows(2).all(|p| p[0] >= p[1]),
        "not sorted: {w:?}"
    );
    assert!(w.weights.iter().all(|&x| (0.0..=1.0).contains(&x)), "{w:?}");
    assert!(w.joints.iter().all(|&j| (j as usize) < joints), "{w:?}");
    w.weights.iter().filter(|&&x| x > 0.0).count()
}

/// The weight of `joint` in `w` (0 when it is not among the four).
fn weight_of(w: &VertexWeights, joint: u32) -> f32 {
    (0..4)
        .filter(|&k| w.joints[k] == joint)
        .map(|k| w.weights[k])
        .sum()
}

/// Issue 9: the mannequin's own smooth weights. Valid everywhere; the strongest joint is the
/// rigid binding's group wherever the vertex has one influence; a vertex in the middle of the
/// shin follows the shin alone; at the knee, thigh and shin share the vertices; and along every
/// edge of the mesh the weights change smoothly (no vertex jumps from one bone to another).
#[test]
fn the_mannequin_has_smooth_weights_of_its_own() {
    let sk = stick_figure();
    let (mesh, weights) =
        mannequin::build_weighted(&sk, Mat4::IDENTITY, mannequin::DEFAULT_TRIANGLES);
    assert_eq!(weights.len(), mesh.positions.len());
    assert_eq!(check_closed(&mesh), 1);
    let rw = sk.rest_world();
    let b = bind(&mesh, &sk, &rw, &BindSource::Auto).unwrap();
    assert_eq!(b.source, Source::Groups);
    let mut single = 0;
    for (v, w) in weights.iter().enumerate() {
        if check_weights(w, sk.len()) == 1 {
            single += 1;
            assert_eq!(b.vertex_joint[v], w.joints[0], "vertex {v}: {w:?}");
        }
    }
    assert!(
        single > mesh.positions.len() / 3,
        "{single} single-joint vertices"
    );
    let shin = sk.find("l_shin").unwrap() as u32;
    let thigh = sk.find("l_thigh").unwrap() as u32;
    // The left shin runs from (1, 5) down to its End Site at (1, 0.5).
    let mut middle = 0;
    let mut shared = 0;
    for (p, w) in mesh.positions.iter().zip(&weights) {
        if p.x > 0.5 && (p.y - 2.75).abs() < 0.2 {
            assert_eq!((w.joints[0], w.weights[0]), (shin, 1.0), "{p}: {w:?}");
            middle += 1;
        }
        let (a, b) = (weight_of(w, thigh), weight_of(w, shin));
        if p.x > 0.5 && (p.y - 5.0).abs() < 0.5 && a > 0.3 && b > 0.3 {
            shared += 1;
        }
    }
    assert!(
        middle > 10 && shared > 10,
        "{middle} mid-shin, {shared} shared at the knee"
    );
    let mut worst = 0.0f32;
    for t in &mesh.triangles {
        for k in 0..3 {
            let (wa, wb) = (&weights[t[k] as usize], &weights[t[(k + 1) % 3] as usize]);
            for j in wa.joints.iter().chain(&wb.joints) {
                worst = worst.max((weight_of(wa, *j) - weight_of(wb, *j)).abs());
            }
        }
    }
    assert!(worst < 0.35, "a weight jumps by {worst} along an edge");
}

/// `build` on another thread, failing the test (not hanging it) after `seconds`.
fn build_within(sk: Skeleton, triangles: usize, seconds: u64) -> Mesh {
    let (send, receive) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = send.send(mannequin::build(&sk, triangles));
    });
    receive
        .recv_timeout(std::time::Duration::from_secs(seconds))
        .unwrap_or_else(|e| panic!("the mannequin was not made within {seconds} s ({e})"))
}

/// `skeleton` with every OFFSET (and End Site) times `s`.
fn scaled(skeleton: &Skeleton, s: f32) -> Skeleton {
    let mut sk = skeleton.clone();
    for j in &mut sk.joints {
        j.offset *= s;
    }
    for e in &mut sk.end_sites {
        e.offset *= s;
    }
    sk
}

/// Issue 19: the grid is sized from the detail relative to the skeleton's own size, so a
/// skeleton of any size gets the same mannequin, scaled. Before, a skeleton 1e-9 times the size
/// (every sample floor then spanning the figure) grew memory without bound, one of 1e-20
/// panicked with `capacity overflow` (a spacing of zero), and one of 1e19 overflowed the area.
#[test]
fn the_mannequin_is_the_same_at_any_size() {
    let sk = stick_figure();
    let detail = 4_000;
    let base = build_within(sk.clone(), detail, 60);
    let (lo, hi) = vkskin::mesh::obj::bounds(&base.positions);
    for s in [1e-20f32, 1e-9, 1e-3, 1e9, 1e19] {
        let mesh = build_within(scaled(&sk, s), detail, 60);
        let (n, n0) = (mesh.triangles.len() as f32, base.triangles.len() as f32);
        assert!(
            (n / n0 - 1.0).abs() < 0.1,
            "{s}: {n} triangles against {n0}"
        );
        assert!(mesh.positions.iter().all(|p| p.is_finite()), "{s}");
        assert_eq!(check_closed(&mesh), 1, "{s}");
        let (a, b) = vkskin::mesh::obj::bounds(&mesh.positions);
        assert!(
            (a / s - lo).length() < 0.02 * (hi - lo).length()
                && (b / s - hi).length() < 0.02 * (hi - lo).length(),
            "{s}: box {a}..{b}, at size 1 {lo}..{hi}"
        );
    }
    // A power of two scales exactly: the very same mesh, every position times it.
    let s = 2f32.powi(-40);
    let mesh = build_within(scaled(&sk, s), detail, 60);
    assert_eq!(mesh.triangles, base.triangles);
    assert_eq!(mesh.groups, base.groups);
    for (p, q) in mesh.positions.iter().zip(&base.positions) {
        assert_eq!(*p, *q * s);
    }
}

/// A skeleton with a joint that is not finite (a pose that overflowed) gets no mesh rather
/// than a grid sized from infinities; the rig refuses such a pose before (tests/extreme_numbers.rs).
#[test]
fn a_skeleton_that_is_not_finite_gets_an_empty_mannequin_at_once() {
    for bad in [f32::INFINITY, f32::NAN, 3e38] {
        let mut sk = stick_figure();
        sk.joints[2].offset.x = bad;
        sk.joints[4].offset.x = -bad;
        let mesh = build_within(sk, 4_000, 60);
        assert!(mesh.positions.iter().all(|p| p.is_finite()), "{bad}");
    }
}
