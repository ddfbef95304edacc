//! Binding, preparation and the CPU reference skinning, on hand-made rigs with answers worked
//! out by hand, then on the real mh2bot mesh with its BVH and weights.

mod common;

use glam::{Mat4, Quat, Vec3};
use vkskin::anim::{Clip, EndSite, Skeleton, TranslationMode, UpAxis};
use vkskin::mesh::bind::{bind, by_weights, parse_mhw, Alignment, BindSource, Offset, Source};
use vkskin::mesh::cpu_skin::{flat_normals, prepare, skin};
use vkskin::mesh::obj::parse;
use vkskin::mesh::Mesh;

use common::joint;

/// A two-bone arm along +X: shoulder at the origin, elbow at x = 2, hand tip at x = 4.
fn arm() -> Skeleton {
    Skeleton {
        joints: vec![
            joint("shoulder", None, Vec3::ZERO),
            joint("elbow", Some(0), Vec3::new(2.0, 0.0, 0.0)),
        ],
        end_sites: vec![EndSite {
            parent: 1,
            offset: Vec3::new(2.0, 0.0, 0.0),
        }],
    }
}

/// A box tube around the arm: rings of 4 vertices at x = 0.5, 1.5 (upper arm) and 2.5, 3.5
/// (forearm), in groups named after the joints.
fn arm_mesh() -> Mesh {
    let mut text = String::new();
    for x in [0.5, 1.5, 2.5, 3.5] {
        for (y, z) in [(-0.3, -0.3), (0.3, -0.3), (0.3, 0.3), (-0.3, 0.3)] {
            text += &format!("v {x} {y} {z}\n");
        }
    }
    for (ring, group) in [(0, "shoulder"), (1, "shoulder"), (2, "elbow")] {
        text += &format!("g {group}\n");
        for k in 0..4 {
            let (a, b) = (ring * 4 + k + 1, ring * 4 + (k + 1) % 4 + 1);
            text += &format!("f {a} {b} {} {}\n", b + 4, a + 4);
        }
    }
    parse(&text, "arm.obj").unwrap()
}

fn rest(skeleton: &Skeleton, m: Mat4) -> Vec<Mat4> {
    skeleton.rest_world().iter().map(|w| m * *w).collect()
}

#[test]
fn rest_pose_gives_back_the_mesh() {
    let (sk, mesh) = (arm(), arm_mesh());
    // A Z-up, scaled, shifted alignment, so that the preparation inverts something real.
    let align = Alignment {
        up: Some(UpAxis::Z),
        scale: 3.7,
        offset: Offset::Fixed(Vec3::new(1.0, -2.0, 0.5)),
    };
    let m = align.mesh_from_bvh(&sk, Some(&mesh));
    let rw = rest(&sk, m);
    let binding = bind(&mesh, &sk, &rw, &BindSource::Nearest).unwrap();
    let posed = skin(&prepare(&mesh, &binding.vertex_joint, &rw), &rw);
    let tol = 1e-5 * mesh.size();
    for (p, q) in posed.iter().zip(&mesh.positions) {
        assert!((*p - *q).length() <= tol, "{p} vs {q}");
    }
}

#[test]
fn bending_the_elbow_moves_exactly_the_forearm() {
    let (sk, mesh) = (arm(), arm_mesh());
    let rw = rest(&sk, Mat4::IDENTITY);
    let binding = bind(&mesh, &sk, &rw, &BindSource::Groups).unwrap();
    assert_eq!(binding.source, Source::Groups);
    // Vertices of rings 0 and 1 only touch shoulder faces; ring 2 (x = 2.5) touches the
    // shoulder's second band and the elbow's band, 2 votes each: the first (shoulder) wins.
    // Ring 3 touches only elbow faces.
    let expected: Vec<u32> = (0..16).map(|v| u32::from(v >= 12)).collect();
    assert_eq!(binding.vertex_joint, expected);

    let verts = prepare(&mesh, &binding.vertex_joint, &rw);
    // Elbow bent 90° about +Z: local = T(2, 0, 0) · Rz(90°).
    let bent = vec![
        rw[0],
        Mat4::from_rotation_translation(
            Quat::from_rotation_z(90f32.to_radians()),
            Vec3::new(2.0, 0.0, 0.0),
        ),
    ];
    let posed = skin(&verts, &bent);
    for (v, (p, q)) in posed.iter().zip(&mesh.positions).enumerate() {
        if v < 12 {
            assert_eq!(
                p, q,
                "vertex {v} is bound to the shoulder and must not move"
            );
        } else {
            // (x, y, z) → (2 − y, x − 2, z): rotated about the elbow by 90°.
            let want = Vec3::new(2.0 - q.y, q.x - 2.0, q.z);
            assert!((*p - want).length() < 1e-5, "vertex {v}: {p} vs {want}");
        }
    }
    let normals = flat_normals(&posed, &mesh.triangles);
    assert!(normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-5));
}

#[test]
fn nearest_takes_the_nearest_bone_segment() {
    let sk = arm();
    let rw = rest(&sk, Mat4::IDENTITY);
    let mesh = parse(
        "v 0.2 1 0\nv 1.9 -0.5 0\nv 2.1 0.5 0\nv 5 0 0\nv -3 0 0\nf 1 2 3\nf 3 4 5\n",
        "n.obj",
    )
    .unwrap();
    let b = bind(&mesh, &sk, &rw, &BindSource::Auto).unwrap();
    assert_eq!(b.source, Source::Nearest, "no group is named after a joint");
    assert_eq!(b.vertex_joint, vec![0, 0, 1, 1, 0]);
}

#[test]
fn groups_fails_where_a_vertex_is_in_no_joint_group() {
    let sk = arm();
    let rw = rest(&sk, Mat4::IDENTITY);
    let mesh = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\ng hat\nf 1 2 3\n", "g.obj").unwrap();
    let e = bind(&mesh, &sk, &rw, &BindSource::Groups).unwrap_err();
    assert!(e.to_string().contains("vertex 0"), "{e}");
}

#[test]
fn weights_take_the_strongest_and_keep_four_normalized() {
    let sk = Skeleton {
        joints: vec![
            joint("a", None, Vec3::ZERO),
            joint("b", Some(0), Vec3::X),
            joint("c", Some(1), Vec3::X),
            joint("d", Some(2), Vec3::X),
            joint("e", Some(3), Vec3::X),
        ],
        end_sites: Vec::new(),
    };
    let rw = rest(&sk, Mat4::IDENTITY);
    let mesh = parse("v 0 0 0\nv 1 0 0\nv 3.9 0 0\nf 1 2 3\n", "w.obj").unwrap();
    let file = parse_mhw(
        br#"{"weights": {
            "a": [[0, 0.2], [1, 0.1]],
            "b": [[0, 0.6], [1, 0.1]],
            "c": [[0, 0.4]], "d": [[0, 0.2]], "e": [[0, 0.1]],
            "nose": [[2, 1.0]]
        }}"#,
        "w.mhw",
    )
    .unwrap();
    let b = by_weights(&mesh, &sk, &rw, &file, "w.mhw").unwrap();
    assert_eq!(b.source, Source::Weights);
    // Vertex 0: b 0.6, c 0.4, then a 0.2 and d 0.2 tie (joint order keeps a); e dropped.
    // Vertex 1: a and b tie at 0.1: joint order, a first. Vertex 2: only "nose", which the
    // skeleton lacks: the nearest bone (d → e).
    assert_eq!(b.vertex_joint, vec![1, 0, 3]);
    let w = b.weights.as_ref().unwrap();
    assert_eq!(w[0].joints, [1, 2, 0, 3]);
    let sum: f32 = w[0].weights.iter().sum();
    assert!((sum - 1.0).abs() < 1e-6);
    assert!((w[0].weights[0] - 0.6 / 1.4).abs() < 1e-6);
    assert_eq!(w[1].weights, [0.5, 0.5, 0.0, 0.0]);
    assert_eq!(w[2].joints, [3; 4]);
    assert_eq!(b.unweighted, 1);
    assert_eq!(b.unknown_bones, vec!["nose".to_string()]);

    let out_of_range = parse_mhw(br#"{"weights": {"a": [[3, 1.0]]}}"#, "w.mhw").unwrap();
    let e = by_weights(&mesh, &sk, &rw, &out_of_range, "w.mhw").unwrap_err();
    assert!(
        e.to_string().contains("w.mhw") && e.to_string().contains("vertex 3"),
        "{e}"
    );
}

#[test]
fn z_up_turns_onto_y_up() {
    let sk = arm();
    let mesh = arm_mesh();
    let m = Alignment {
        up: Some(UpAxis::Z),
        scale: 2.0,
        offset: Offset::Fixed(Vec3::ZERO),
    }
    .mesh_from_bvh(&sk, Some(&mesh));
    assert!(m
        .transform_point3(Vec3::new(1.0, 2.0, 3.0))
        .abs_diff_eq(Vec3::new(2.0, 6.0, -4.0), 1e-5));
}

/// The mh2bot mesh, posed by its BVHs through its weight file: no vertex flies off.
#[test]
fn mh2bot_poses_plausibly() {
    let Some(assets) = common::assets("mh2bot pose") else {
        return;
    };
    let dir = assets.join("mesh/makehuman2-mh2bot");
    let mesh = vkskin::mesh::obj::load(&dir.join("base.obj")).unwrap();
    assert_eq!(mesh.positions.len(), 7259);
    for name in ["mh2bot__idle1.bvh", "mh2bot__greetings.bvh"] {
        let bvh = vkskin::anim::bvh::load(&assets.join("bvh").join(name)).unwrap();
        let clip = Clip::new(bvh, TranslationMode::Auto);
        let sk = &clip.skeleton;
        let m = Alignment::default().mesh_from_bvh(sk, Some(&mesh));
        // The offset the files need (SOURCES.md): about −0.155 along x, nothing else.
        let t = m.w_axis.truncate();
        assert!(
            (t.x + 0.155).abs() < 0.01 && t.y == 0.0 && t.z == 0.0,
            "{t}"
        );
        let rw = rest(sk, m);
        let source = BindSource::Weights(dir.join("default_weights.mhw"));
        let b = bind(&mesh, sk, &rw, &source).unwrap();
        assert_eq!(b.unweighted, 0);
        let verts = prepare(&mesh, &b.vertex_joint, &rw);
        let mut world = Vec::new();
        for f in [0, clip.frame_count() / 2, clip.frame_count() - 1] {
            clip.world_at_frame(f, &mut world);
            let posed_world: Vec<Mat4> = world.iter().map(|w| m * *w).collect();
            let posed = skin(&verts, &posed_world);
            let mut pts: Vec<Vec3> = posed_world.iter().map(|w| w.w_axis.truncate()).collect();
            pts.extend(sk.end_site_positions(&posed_world));
            let (lo, hi) = vkskin::mesh::obj::bounds(&pts);
            let grow = (hi - lo) * 0.2;
            for (v, p) in posed.iter().enumerate() {
                assert!(
                    p.cmpge(lo - grow).all() && p.cmple(hi + grow).all(),
                    "{name} frame {f}: vertex {v} at {p} outside {lo}..{hi} grown 20%"
                );
            }
        }
    }
}

/// Issue 19: the flat normal of a huge or a tiny triangle is its direction, not NaN (legs of
/// 1e20 overflowed the cross product: `vn 0 0 NaN`) nor the zero normal (legs of 1e-15
/// underflowed it), and the same triangle at any size gets the same normal. Degenerate ones
/// still get the zero normal, and infinite corners give zero rather than NaN.
#[test]
fn flat_normals_of_huge_and_tiny_triangles_are_unit_and_size_independent() {
    use vkskin::mesh::cpu_skin::face_normal;
    let (a, b, c) = (
        Vec3::new(0.3, -0.2, 0.1),
        Vec3::new(1.7, 0.4, -0.6),
        Vec3::new(-0.2, 1.1, 0.9),
    );
    let unit = face_normal(a, b, c);
    assert!((unit.length() - 1.0).abs() < 1e-6, "{unit}");
    for size in [1e-30f32, 1e-20, 1e-15, 1e-10, 1e10, 1e20, 1e30, 1e37] {
        let n = face_normal(a * size, b * size, c * size);
        assert!(n.is_finite(), "{size}: {n}");
        assert!(
            (n - unit).length() < 1e-5,
            "{size}: {n} against {unit} at size 1"
        );
        // Through flat_normals too (what `skin` writes as `vn`).
        let flat = flat_normals(&[a * size, b * size, c * size], &[[0, 1, 2]]);
        assert_eq!(flat, vec![n]);
    }
    // The triangle the issue wrote: legs of 1e20 along X and Y face +Z.
    let big = face_normal(Vec3::ZERO, Vec3::X * 1e20, Vec3::Y * 1e20);
    assert_eq!(big, Vec3::Z);
    // A power-of-two size gives the very same bits (scaling by one is exact).
    assert_eq!(face_normal(a * 1024.0, b * 1024.0, c * 1024.0), unit);
    // Degenerate: a point, a line, a line of huge length.
    let p = Vec3::new(1e20, 2e20, -3e20);
    assert_eq!(face_normal(p, p, p), Vec3::ZERO);
    assert_eq!(face_normal(Vec3::ZERO, p, p * 2.0), Vec3::ZERO);
    assert_eq!(face_normal(Vec3::ZERO, Vec3::X, Vec3::X * 2.0), Vec3::ZERO);
    // Edges that overflow (corners at ±3e38) or infinite corners: zero, never NaN.
    let huge = Vec3::new(3e38, 0.0, 0.0);
    assert_eq!(face_normal(-huge, huge, Vec3::Y), Vec3::ZERO);
    assert_eq!(face_normal(Vec3::ZERO, Vec3::INFINITY, Vec3::Y), Vec3::ZERO);
}
