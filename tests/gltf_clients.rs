//! The glTF clients harness itself (`tests/common/gltf_check.rs` running
//! `tools/gltf-check/check.mjs`): before the export tests trust what the Khronos glTF-Validator
//! and three.js say about vkskin's files, these tests show, on files written here by hand, that
//! the harness reports what the clients really see:
//! - a clean skinned, animated file: no error, no warning, and three.js's joints and CPU-skinned
//!   vertices equal the spec's formulas computed here by hand, at keys, between keys (LINEAR
//!   rotations slerp), on a STEP key and past the end;
//! - a skinned mesh node with its own transform, under a transformed parent: the validator
//!   warns (and `assert_clean` fails, naming the codes), and the vertices do not move (the spec
//!   ignores that transform);
//! - known errors (weights that do not sum to 1, an inverse bind matrix whose last row is not
//!   0 0 0 1) are reported, so a test can fail on them;
//! - a `.gltf` whose buffer is a `.bin` beside it: both clients find it (and say so when it is
//!   missing).
//!
//! Skipped, with a notice, where node or `tools/gltf-check/node_modules` is missing (run
//! `scripts/deps.sh`); a failure instead where `VKSKIN_REQUIRE_CLIENTS` is set, as in CI.

mod common;

use common::gltf::{self, AnimChannel as Channel, Gltf, Strip};
use common::gltf_check::{Clients, Report};
use glam::{Mat4, Quat, Vec3};
use serde_json::json;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("gltf_clients-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

const JOINTS: usize = 3;
/// j0's rotation about Z at t = 1 (from none at t = 0). Large, so that slerp and a normalised
/// lerp (which turns unevenly) differ by about a degree at t = 0.25.
const TURN: f32 = 2.0 * std::f32::consts::FRAC_PI_3;
const TIMES: [f64; 6] = [0.0, 0.25, 0.5, 0.75, 1.0, 1.5];

/// The armature's transform: every joint hangs under it (rotated, non-uniformly scaled and
/// moved), so world positions are not the joints' local ones.
fn armature() -> (Vec3, Quat, Vec3) {
    (
        Vec3::new(2.0, 1.5, 0.5),
        Quat::from_rotation_x(0.5) * Quat::from_rotation_y(-0.3),
        Vec3::new(1.0, 2.0, 3.0),
    )
}

/// The test character: `gltf::strip` with 3 joints (node 0 the mesh `Body`, nodes 1..=3 the
/// chain j0 j1 j2, skin slots reversed so JOINTS_0 are not node order), the chain under an
/// `Armature` (node 4) while `Body` stays a root (so the file is clean), and one animation:
/// j0 rotates about Z (LINEAR, keys 0 s and 1 s), j1 slides along X (LINEAR, 0 s and 1 s),
/// j2 doubles its scale at 0.5 s (STEP).
fn character() -> Gltf {
    let mut g = gltf::strip(&Strip {
        joints: JOINTS,
        reversed: true,
        ..Strip::default()
    });
    let (s, r, t) = armature();
    let arm = g.node(json!({
        "name": "Armature", "children": [1],
        "scale": s.to_array(), "rotation": r.to_array(), "translation": t.to_array(),
    }));
    g.json["scenes"][0]["nodes"] = json!([0, arm]);
    let q = Quat::from_rotation_z(TURN);
    g.animation(
        Some("wave"),
        &[
            Channel {
                node: 1,
                path: "rotation",
                interpolation: "LINEAR",
                times: vec![0.0, 1.0],
                values: [Quat::IDENTITY.to_array(), q.to_array()].concat(),
            },
            Channel {
                node: 2,
                path: "translation",
                interpolation: "LINEAR",
                times: vec![0.0, 1.0],
                values: vec![0.0, 1.0, 0.0, 0.5, 1.0, 0.0],
            },
            Channel {
                node: 3,
                path: "scale",
                interpolation: "STEP",
                times: vec![0.0, 0.5],
                values: vec![1.0, 1.0, 1.0, 2.0, 2.0, 2.0],
            },
        ],
    );
    g
}

/// The joints' world matrices at `t`, by hand: each joint's local transform from its keys
/// (the rotation's angle grows linearly between the keys because slerp between two rotations
/// about one axis turns at constant speed; times outside the keys hold the nearest key), then
/// parent times child from the armature down.
fn joint_worlds(t: f64) -> [Mat4; JOINTS] {
    let u = t.clamp(0.0, 1.0) as f32;
    let (s, r, tr) = armature();
    let a = Mat4::from_scale_rotation_translation(s, r, tr);
    let l0 = Mat4::from_quat(Quat::from_rotation_z(TURN * u));
    let l1 = Mat4::from_translation(Vec3::new(0.5 * u, 1.0, 0.0));
    let step = if t >= 0.5 { 2.0 } else { 1.0 };
    let l2 = Mat4::from_translation(Vec3::Y) * Mat4::from_scale(Vec3::splat(step));
    let w0 = a * l0;
    let w1 = w0 * l1;
    [w0, w1, w1 * l2]
}

/// The skinned vertices at `t`, by the spec's formula: v' = Σ wᵢ · jointWorldᵢ · IBMᵢ · v, with
/// the strip's IBMs (joint k bound at height k) and its weights. The mesh node's own transform
/// takes no part.
fn skinned(t: f64) -> Vec<Vec3> {
    let s = Strip {
        joints: JOINTS,
        ..Strip::default()
    };
    let worlds = joint_worlds(t);
    gltf::strip_positions(&s)
        .iter()
        .zip(gltf::strip_influences(&s))
        .map(|(&p, inf)| {
            inf.iter().fold(Vec3::ZERO, |acc, &(k, w)| {
                let ibm = Mat4::from_translation(Vec3::new(0.0, -(k as f32), 0.0));
                acc + w * (worlds[k] * ibm).transform_point3(Vec3::from(p))
            })
        })
        .collect()
}

fn close(a: [f32; 3], b: Vec3, what: &str) {
    let d = (Vec3::from(a) - b).length();
    assert!(
        d < 1e-5,
        "{what}: three.js {a:?}, by hand {b:?} ({d} apart)"
    );
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).expect("write");
    p
}

/// three.js's joints and vertices at every time of [`TIMES`] against the hand computation;
/// `body` is where the mesh node `Body` itself is.
fn assert_poses(r: &Report, body: Vec3) {
    let three = &r.three;
    assert_eq!(three.poses.len(), TIMES.len());
    for (i, &t) in TIMES.iter().enumerate() {
        let pose = &three.poses[i];
        assert_eq!(pose.time, t);
        assert!(!pose.non_finite, "t = {t}: a non-finite number");
        let nodes = three.node_positions(i);
        assert_eq!(nodes.len(), 5, "t = {t}: one entry per glTF node");
        close(nodes[0].expect("Body"), body, &format!("Body at t = {t}"));
        let worlds = joint_worlds(t);
        for (k, w) in worlds.iter().enumerate() {
            let p = nodes[k + 1].unwrap_or_else(|| panic!("j{k} in the scene"));
            close(p, w.w_axis.truncate(), &format!("j{k} at t = {t}"));
        }
        close(nodes[4].expect("Armature"), armature().2, "Armature");
        let v = three.vertices(i);
        let want = skinned(t);
        assert_eq!(v.len(), want.len(), "t = {t}: vertex count");
        for (n, (&got, &want)) in v.iter().zip(&want).enumerate() {
            close(got, want, &format!("vertex {n} at t = {t}"));
        }
    }
}

fn clients(what: &str) -> Option<Clients> {
    common::gltf_check::clients(what)
}

#[test]
fn clean_animated_skin_matches_the_hand_computation() {
    let Some(c) = clients("clean_animated_skin_matches_the_hand_computation") else {
        return;
    };
    let dir = scratch("clean");
    let file = write(&dir, "wave.glb", &character().glb());
    let r = c.check(&file, &TIMES, true);
    r.assert_clean(&file);
    assert_eq!(r.validator.errors + r.validator.warnings, 0);
    let three = &r.three;
    assert_eq!(three.animations.len(), 1);
    assert_eq!(three.animations[0].name, "wave");
    assert_eq!(three.animations[0].duration, 1.0);
    assert_eq!(three.animations[0].tracks, 3);
    // The skin lists the chain last joint first (Strip::reversed).
    assert_eq!(three.skin_joints.as_deref(), Some(&[3, 2, 1][..]));
    let sm = three.skinned_mesh.expect("a skinned mesh");
    assert_eq!((sm.node, sm.mesh, sm.primitive), (0, 0, 0));
    assert_poses(&r, Vec3::ZERO);

    // The harness is not blind to motion: between keys the pose differs from both keys, and a
    // normalised lerp of j0's rotation (what a lazy player might do) would put j1 elsewhere.
    let j1 = |i: usize| Vec3::from(three.node_positions(i)[2].expect("j1"));
    assert!((j1(1) - j1(0)).length() > 0.1 && (j1(1) - j1(4)).length() > 0.1);
    let (s, r_arm, t_arm) = armature();
    let nlerp = Quat::IDENTITY.lerp(Quat::from_rotation_z(TURN), 0.25);
    let j1_nlerp = Mat4::from_scale_rotation_translation(s, r_arm, t_arm)
        * Mat4::from_quat(nlerp)
        * Mat4::from_translation(Vec3::new(0.125, 1.0, 0.0));
    assert!((j1(1) - j1_nlerp.w_axis.truncate()).length() > 1e-3);
}

#[test]
fn the_mesh_node_transform_warns_and_moves_nothing() {
    let Some(c) = clients("the_mesh_node_transform_warns_and_moves_nothing") else {
        return;
    };
    // Body (node 0) gets its own transform and moves under the armature too: the spec says
    // neither affects the skinned vertices, and the validator warns about both.
    let mut g = character();
    let own = Mat4::from_rotation_translation(Quat::from_rotation_y(0.7), Vec3::new(5.0, 0.0, 0.0));
    g.json["nodes"][0]["translation"] = json!([5.0, 0.0, 0.0]);
    g.json["nodes"][0]["rotation"] = json!(Quat::from_rotation_y(0.7).to_array());
    g.json["nodes"][4]["children"] = json!([1, 0]);
    g.json["scenes"][0]["nodes"] = json!([4]);
    let dir = scratch("mesh-node");
    let file = write(&dir, "moved.glb", &g.glb());
    let r = c.check(&file, &TIMES, true);
    assert_eq!(r.validator.errors, 0, "{:?}", r.validator.messages);
    assert!(!r
        .validator
        .with_code("NODE_SKINNED_MESH_LOCAL_TRANSFORMS")
        .is_empty());
    assert!(!r
        .validator
        .with_code("NODE_SKINNED_MESH_NON_ROOT")
        .is_empty());
    let err = std::panic::catch_unwind(|| r.validator.assert_clean(&file))
        .expect_err("warnings are not clean");
    let msg = err.downcast_ref::<String>().expect("a formatted panic");
    for needle in [
        "NODE_SKINNED_MESH_LOCAL_TRANSFORMS at /nodes/0",
        "NODE_SKINNED_MESH_NON_ROOT at /nodes/0",
        "moved.glb",
    ] {
        assert!(msg.contains(needle), "{needle:?} not in: {msg}");
    }
    // The vertices are exactly the clean file's; only Body's own position moved.
    let (s, q, t) = armature();
    let body = (Mat4::from_scale_rotation_translation(s, q, t) * own)
        .w_axis
        .truncate();
    r.three.assert_loaded(&file);
    assert_poses(&r, body);
}

#[test]
fn weights_that_do_not_sum_to_one_are_an_error() {
    let Some(c) = clients("weights_that_do_not_sum_to_one_are_an_error") else {
        return;
    };
    let g = gltf::strip(&Strip {
        weight_scale: 0.9,
        ..Strip::default()
    });
    let dir = scratch("weights");
    let file = write(&dir, "light.glb", &g.glb());
    let r = c.check(&file, &[0.0], true);
    let m = r.validator.with_code("ACCESSOR_WEIGHTS_NON_NORMALIZED");
    assert!(!m.is_empty(), "{:?}", r.validator.messages);
    assert!(m.iter().all(|m| m.severity == 0));
    assert!(r.validator.errors >= 1);
    let err = std::panic::catch_unwind(|| r.validator.assert_clean(&file))
        .expect_err("an error is not clean");
    let msg = err.downcast_ref::<String>().expect("a formatted panic");
    assert!(
        msg.contains("error ACCESSOR_WEIGHTS_NON_NORMALIZED"),
        "{msg}"
    );
    // three.js renormalises the weights and plays on: only the validator catches this.
    assert_eq!(r.three.error, None);
}

#[test]
fn an_inverse_bind_matrix_with_a_bad_last_row_is_an_error() {
    let Some(c) = clients("an_inverse_bind_matrix_with_a_bad_last_row_is_an_error") else {
        return;
    };
    let mut g = gltf::strip(&Strip {
        ibms: false,
        ..Strip::default()
    });
    let mut m = Mat4::IDENTITY.to_cols_array().to_vec();
    let mut bad = Mat4::from_translation(Vec3::new(0.0, -1.0, 0.0)).to_cols_array();
    bad[3] = 0.25; // row 3, column 0: the last row is now (0.25, 0, 0, 1)
    m.extend_from_slice(&bad);
    let ibm = g.f32s(&m, "MAT4");
    g.json["skins"][0]["inverseBindMatrices"] = json!(ibm);
    let dir = scratch("ibm");
    let file = write(&dir, "skewed.glb", &g.glb());
    let r = c.check(&file, &[0.0], false);
    let m = r.validator.with_code("ACCESSOR_INVALID_IBM");
    assert!(!m.is_empty(), "{:?}", r.validator.messages);
    assert_eq!(
        m[0].pointer.as_deref(),
        Some("/skins/0/inverseBindMatrices")
    );
    // Element 19 = matrix 1's component 3 (column-major: column 0, row 3).
    assert!(m[0].message.contains("index 19"), "{}", m[0].message);
    assert!(r.validator.errors >= 1);
    assert!(std::panic::catch_unwind(|| r.validator.assert_clean(&file)).is_err());
}

#[test]
fn a_gltf_with_its_bin_beside_it_reads_like_the_glb() {
    let Some(c) = clients("a_gltf_with_its_bin_beside_it_reads_like_the_glb") else {
        return;
    };
    let g = character();
    let dir = scratch("bin");
    // A name with a space: the .gltf's URI is percent-encoded, as URIs must be.
    write(&dir, "wave data.bin", &g.bin);
    let file = write(&dir, "wave.gltf", &g.gltf_json("wave%20data.bin"));
    let r = c.check(&file, &TIMES, true);
    r.assert_clean(&file);
    assert_poses(&r, Vec3::ZERO);

    // Without the .bin, both clients say so (the validator reads external files, it does not
    // skip them; three.js fails to load).
    std::fs::remove_file(dir.join("wave data.bin")).expect("remove");
    let r = c.check(&file, &[0.0], true);
    assert!(r.validator.errors >= 1, "{:?}", r.validator.messages);
    assert!(
        !r.validator.with_code("IO_ERROR").is_empty(),
        "{:?}",
        r.validator.messages
    );
    assert!(r.three.error.is_some());
    assert!(r.three.poses.is_empty());
}

#[test]
fn a_file_without_animations_is_checked_in_its_rest_pose() {
    let Some(c) = clients("a_file_without_animations_is_checked_in_its_rest_pose") else {
        return;
    };
    let mut g = character();
    g.json.as_object_mut().expect("object").remove("animations");
    let dir = scratch("rest");
    let file = write(&dir, "rest.glb", &g.glb());
    let r = c.check(&file, &[0.0, 3.0], true);
    r.assert_clean(&file);
    assert!(r.three.animations.is_empty());
    for i in 0..2 {
        let nodes = r.three.node_positions(i);
        for (k, w) in joint_worlds(0.0).iter().enumerate() {
            close(
                nodes[k + 1].expect("joint"),
                w.w_axis.truncate(),
                "rest joint",
            );
        }
        for (&got, want) in r.three.vertices(i).iter().zip(skinned(0.0)) {
            close(got, want, "rest vertex");
        }
    }
}

#[test]
fn not_a_gltf_is_a_report_not_a_harness_failure() {
    let Some(c) = clients("not_a_gltf_is_a_report_not_a_harness_failure") else {
        return;
    };
    let dir = scratch("garbage");
    let file = write(&dir, "noise.glb", b"this is not a glTF file at all");
    let r = c.check(&file, &[0.0], false);
    assert!(r.validator.errors >= 1, "{:?}", r.validator.messages);
    assert!(r.three.error.is_some());
}

#[test]
fn a_non_indexed_primitive_keeps_its_vertex_order() {
    let Some(c) = clients("a_non_indexed_primitive_keeps_its_vertex_order") else {
        return;
    };
    // A triangle list without indices: its POSITION accessor repeats vertices, three per
    // triangle. In the rest pose (each joint where its IBM says it was bound, no armature)
    // skinning gives back each position as it is, so vertex i must be the accessor's i-th.
    let s = Strip {
        joints: JOINTS,
        indexed: false,
        ..Strip::default()
    };
    let g = gltf::strip(&s);
    let dir = scratch("non-indexed");
    let file = write(&dir, "list.glb", &g.glb());
    let r = c.check(&file, &[0.0], true);
    r.assert_clean(&file);
    let pos = gltf::strip_positions(&s);
    let want: Vec<Vec3> = gltf::strip_triangles(&s)
        .iter()
        .flatten()
        .map(|&i| Vec3::from(pos[i as usize]))
        .collect();
    let got = r.three.vertices(0);
    assert_eq!(got.len(), want.len());
    for (n, (&got, &want)) in got.iter().zip(&want).enumerate() {
        close(got, want, &format!("vertex {n}"));
    }
}
