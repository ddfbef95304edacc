//! A glTF character's own animation (`vkskin::character::gltf::animation`): every
//! interpolation against values computed here by hand, translated joints, an animated parent
//! above the skin, scale, uneven keys; every refusal through the CLI (one line naming the
//! object, exit 2); `pose FILE.glb`, `render FILE.glb` and the Godot base mesh from the shared
//! assets.
//!
//! The expected joint positions are computed here from the node TRS at a key time (what a
//! glTF viewer computes: world = parent world · T · R · S), not from vkskin's code.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::gltf::{strip, AnimChannel, Gltf, Strip};
use glam::{Mat4, Quat, Vec3};
use serde_json::{json, Value};
use vkskin::anim::Clip;
use vkskin::character::gltf::animation::{parse, Animated, AnimationChoice};

const FILE: &str = "t.glb";

/// The standard strip: three joints j0 (node 1, at the origin), j1 (node 2, 1 up), j2
/// (node 3, 2 up); node 0 the mesh.
fn three() -> Gltf {
    strip(&Strip {
        joints: 3,
        ..Strip::default()
    })
}

fn read(g: &Gltf) -> Animated {
    read_choice(g, &AnimationChoice::First)
}

fn read_choice(g: &Gltf, choice: &AnimationChoice) -> Animated {
    parse(&g.glb(), FILE, None, None, choice).unwrap_or_else(|e| panic!("{e}"))
}

/// A quaternion as glTF writes it (`x y z w`).
fn q(axis: Vec3, degrees: f32) -> [f32; 4] {
    Quat::from_axis_angle(axis, degrees.to_radians()).to_array()
}

/// Times 0, `step`, ... `end` (a channel that sets the frame grid and changes nothing).
fn grid(step: f32, end: f32) -> Vec<f32> {
    let n = (end / step).round() as usize;
    (0..=n).map(|k| k as f32 * step).collect()
}

/// A channel holding j0 (node 1) where it stands, keyed on `times`: it makes the clip's frame
/// grid without moving anything.
fn still(times: &[f32]) -> AnimChannel {
    let values: Vec<f32> = times.iter().flat_map(|_| [0.0, 0.0, 0.0]).collect();
    AnimChannel::new(1, "translation", times, &values)
}

/// One node property's value at a key time: (node, path, value).
type Set = (usize, &'static str, Vec<f32>);

/// Every node's world matrix with `set` replacing the JSON's own TRS.
fn node_worlds(g: &Gltf, set: &[Set]) -> Vec<Mat4> {
    let nodes = g.json["nodes"].as_array().expect("nodes").clone();
    let n = nodes.len();
    let mut parent = vec![None; n];
    for (p, node) in nodes.iter().enumerate() {
        for c in node["children"].as_array().into_iter().flatten() {
            parent[c.as_u64().expect("child") as usize] = Some(p);
        }
    }
    let floats = |v: &Value| -> Vec<f32> {
        v.as_array()
            .map(|a| {
                a.iter()
                    .map(|x| x.as_f64().expect("number") as f32)
                    .collect()
            })
            .unwrap_or_default()
    };
    let local = |i: usize| -> Mat4 {
        let node = &nodes[i];
        if node.get("matrix").is_some() {
            let m = floats(&node["matrix"]);
            return Mat4::from_cols_slice(&m);
        }
        let get = |path: &str, default: Vec<f32>| -> Vec<f32> {
            if let Some((_, _, v)) = set.iter().rev().find(|(k, p, _)| *k == i && *p == path) {
                return v.clone();
            }
            let v = floats(&node[path]);
            if v.is_empty() {
                default
            } else {
                v
            }
        };
        let t = get("translation", vec![0.0; 3]);
        let r = get("rotation", vec![0.0, 0.0, 0.0, 1.0]);
        let s = get("scale", vec![1.0; 3]);
        Mat4::from_scale_rotation_translation(
            Vec3::from_slice(&s),
            Quat::from_slice(&r).normalize(),
            Vec3::from_slice(&t),
        )
    };
    (0..n)
        .map(|i| {
            let mut m = local(i);
            let mut at = parent[i];
            while let Some(p) = at {
                m = local(p) * m;
                at = parent[p];
            }
            m
        })
        .collect()
}

/// The clip's joint positions at `frame`, by joint name.
fn clip_positions(clip: &Clip, frame: usize) -> Vec<(String, Vec3)> {
    let mut world = Vec::new();
    clip.world_at_frame(frame, &mut world);
    clip.skeleton
        .joints
        .iter()
        .zip(&world)
        .map(|(j, w)| (j.name.clone(), w.w_axis.truncate()))
        .collect()
}

/// The clip's joints at `frame` equal the nodes' world positions (`worlds`, from
/// [`node_worlds`]), within 1e-5 of the figure's size (`size`). Joint `jk` is node `k + 1`.
fn assert_frame(clip: &Clip, frame: usize, worlds: &[Mat4], size: f32) {
    for (name, p) in clip_positions(clip, frame) {
        let k: usize = name[1..].parse().expect("joint jk");
        let want = worlds[k + 1].w_axis.truncate();
        assert!(
            p.distance(want) <= 1e-5 * size,
            "frame {frame}, {name}: {p}, the file's {want}"
        );
    }
}

/// The posed mesh two ways: vkskin's (the clip's palette over the character's bind pose,
/// linear blend) and glTF's own skinning (`Σ w · jointWorld · IBM · v` in the scene, the mesh
/// node's transform ignored), from the strip as written and `worlds`.
fn assert_mesh(a: &Animated, frame: usize, worlds: &[Mat4], s: &Strip) {
    use vkskin::mesh::blend::{joint_from_bind, linear_palette, prepare_blend, skin_linear};
    let c = &a.character;
    let rest = c.skeleton.rest_world();
    let mut world = Vec::new();
    a.clip.world_at_frame(frame, &mut world);
    let verts = prepare_blend(&c.mesh.positions, &c.weights).expect("blend vertices");
    let got = skin_linear(&verts, &linear_palette(&world, &joint_from_bind(&rest)));
    let pos = common::gltf::strip_positions(s);
    let inf = common::gltf::strip_influences(s);
    for (v, (p, w)) in pos.iter().zip(&inf).enumerate() {
        // The strip's IBM of joint k: T(0, -k·bone, 0) in the mesh space.
        let mut want = Vec3::ZERO;
        for &(k, wt) in w {
            let ibm = Mat4::from_translation(Vec3::new(0.0, -(k as f32) * s.bone, 0.0));
            want += (worlds[k + 1] * ibm).transform_point3(Vec3::from_array(*p)) * wt;
        }
        assert!(
            got[v].distance(want) < 1e-4,
            "frame {frame}, vertex {v}: {}, glTF's {want}",
            got[v]
        );
    }
}

#[test]
fn linear_rotations_slerp_between_keys() {
    let mut g = three();
    // j1 turns 0 → 90° about Z over one second; j0's still channel puts frames every 0.25 s.
    g.animation(
        Some("Turn"),
        &[
            still(&grid(0.25, 1.0)),
            AnimChannel::new(
                2,
                "rotation",
                &[0.0, 1.0],
                &[q(Vec3::Z, 0.0), q(Vec3::Z, 90.0)].concat(),
            ),
        ],
    );
    let a = read(&g);
    assert_eq!(a.animation.as_deref(), Some("animations[0] \"Turn\""));
    assert_eq!(a.clip.frame_count(), 5);
    assert!((a.clip.frame_time() - 0.25).abs() < 1e-9);
    for (frame, degrees) in [(0, 0.0), (1, 22.5), (2, 45.0), (4, 90.0)] {
        let worlds = node_worlds(&g, &[(2, "rotation", q(Vec3::Z, degrees).to_vec())]);
        assert_frame(&a.clip, frame, &worlds, 2.0);
        assert_mesh(
            &a,
            frame,
            &worlds,
            &Strip {
                joints: 3,
                ..Strip::default()
            },
        );
    }
    // Halfway, j2 is 45° round from straight up: (-sin 45°, 1 + cos 45°).
    let p = clip_positions(&a.clip, 2);
    let h = std::f32::consts::FRAC_1_SQRT_2;
    assert!(
        p[2].1.distance(Vec3::new(-h, 1.0 + h, 0.0)) < 1e-5,
        "{:?}",
        p[2]
    );
}

#[test]
fn step_keys_hold_until_the_next() {
    let mut g = three();
    g.animation(
        None,
        &[
            still(&grid(0.25, 1.0)),
            AnimChannel::new(
                2,
                "rotation",
                &[0.0, 0.5],
                &[q(Vec3::Z, 0.0), q(Vec3::Z, 90.0)].concat(),
            )
            .with("STEP"),
        ],
    );
    let a = read(&g);
    assert_eq!(a.animation.as_deref(), Some("animations[0]"));
    // Frame 1 (0.25 s) still holds key 0; frame 2 (0.5 s) is key 1, and so is every frame
    // after the last key.
    for (frame, degrees) in [(1, 0.0), (2, 90.0), (4, 90.0)] {
        let worlds = node_worlds(&g, &[(2, "rotation", q(Vec3::Z, degrees).to_vec())]);
        assert_frame(&a.clip, frame, &worlds, 2.0);
    }
}

/// A cubic spline with non-zero tangents, keys 2 s apart (the tangents are scaled by the gap):
/// halfway, `p = ½·v0 + ⅛·2·b0 + ½·v1 − ⅛·2·a1`.
#[test]
fn cubic_splines_are_hermite_with_tangents_times_the_gap() {
    let mut g = three();
    // Key 0: in-tangent, value v0, out-tangent b0; key 1: in-tangent a1, value v1, out-tangent.
    let (v0, b0) = (Vec3::ZERO, Vec3::new(0.0, 2.0, 0.0));
    let (a1, v1) = (Vec3::new(0.0, -1.0, 0.0), Vec3::X);
    let unused = [9.0, 9.0, 9.0];
    let values: Vec<f32> = [
        unused,
        v0.to_array(),
        b0.to_array(),
        a1.to_array(),
        v1.to_array(),
        unused,
    ]
    .concat();
    g.animation(
        None,
        &[
            // The root's translation: j0 is node 1; frames every half second.
            AnimChannel::new(1, "translation", &[0.0, 2.0], &values).with("CUBICSPLINE"),
            AnimChannel::new(3, "scale", &grid(0.5, 2.0), &[1.0; 15]),
        ],
    );
    let a = read(&g);
    assert_eq!(a.clip.frame_count(), 5);
    // u = 1/2: h00 = h01 = 1/2, h10 = 1/8, h11 = -1/8; the tangents × the gap, 2.
    let hermite = |h: [f32; 4]| h[0] * v0 + h[1] * 2.0 * b0 + h[2] * v1 + h[3] * 2.0 * a1;
    let want = hermite([0.5, 0.125, 0.5, -0.125]);
    assert!(want.abs_diff_eq(Vec3::new(0.5, 0.75, 0.0), 1e-6));
    let p = clip_positions(&a.clip, 2);
    assert!(p[0].1.distance(want) < 1e-5, "{:?} vs {want}", p[0]);
    // u = 1/4: h00 = 27/32, h10 = 9/64, h01 = 5/32, h11 = -3/64.
    let want = hermite([27.0 / 32.0, 9.0 / 64.0, 5.0 / 32.0, -3.0 / 64.0]);
    assert!(want.abs_diff_eq(Vec3::new(5.0 / 32.0, 42.0 / 64.0, 0.0), 1e-6));
    let p = clip_positions(&a.clip, 1);
    assert!(p[0].1.distance(want) < 1e-5, "{:?} vs {want}", p[0]);
    // The keys themselves are the values.
    assert!(clip_positions(&a.clip, 4)[0].1.distance(Vec3::X) < 1e-6);
    assert!(clip_positions(&a.clip, 0)[0].1.distance(Vec3::ZERO) < 1e-6);
}

/// A cubic-spline rotation is normalised after the Hermite sum.
#[test]
fn cubic_spline_rotations_are_normalised() {
    let mut g = three();
    let z = [0.0; 4];
    let values: Vec<f32> = [z, q(Vec3::Z, 0.0), z, z, q(Vec3::Z, 90.0), z].concat();
    g.animation(
        None,
        &[
            still(&grid(0.5, 1.0)),
            AnimChannel::new(2, "rotation", &[0.0, 1.0], &values).with("CUBICSPLINE"),
        ],
    );
    let a = read(&g);
    // With zero tangents, halfway is the normalised mean of the two quaternions: 45°.
    let worlds = node_worlds(&g, &[(2, "rotation", q(Vec3::Z, 45.0).to_vec())]);
    assert_frame(&a.clip, 1, &worlds, 2.0);
}

#[test]
fn a_translated_joint_gets_position_channels() {
    let mut g = three();
    // j1 slides from 1 to 2 above j0 and turns; j2 follows it.
    g.animation(
        None,
        &[
            AnimChannel::new(
                2,
                "translation",
                &[0.0, 1.0],
                &[0.0, 1.0, 0.0, 0.5, 2.0, 0.0],
            ),
            AnimChannel::new(
                2,
                "rotation",
                &[0.0, 1.0],
                &[q(Vec3::Z, 0.0), q(Vec3::X, 60.0)].concat(),
            ),
        ],
    );
    let a = read(&g);
    let j1 = &a.clip.skeleton.joints[1];
    assert_eq!(j1.name, "j1");
    assert_eq!(j1.channels.len(), 6, "j1 has position channels");
    assert_eq!(
        a.clip.skeleton.joints[2].channels.len(),
        3,
        "j2 only rotates"
    );
    let worlds = node_worlds(
        &g,
        &[
            (2, "translation", vec![0.5, 2.0, 0.0]),
            (2, "rotation", q(Vec3::X, 60.0).to_vec()),
        ],
    );
    assert_frame(&a.clip, 1, &worlds, 3.0);
    assert_mesh(
        &a,
        1,
        &worlds,
        &Strip {
            joints: 3,
            ..Strip::default()
        },
    );
}

/// An `Armature` above the skin (rest: a turn and a 0.01 scale, Blender's centimetre rig)
/// animated: every joint moves with it, though it is no joint.
#[test]
fn an_animated_parent_above_the_root_moves_every_joint() {
    let arm = Mat4::from_scale_rotation_translation(
        Vec3::splat(0.01),
        Quat::from_rotation_x(-90f32.to_radians()),
        Vec3::new(0.0, 0.5, 0.0),
    );
    let s = Strip {
        joints: 3,
        bone: 100.0,
        armature: Some((arm, false)),
        ..Strip::default()
    };
    let mut g = strip(&s);
    let armature = 4;
    assert_eq!(g.json["nodes"][armature]["name"], "Armature");
    let turn = (Quat::from_rotation_y(50f32.to_radians())
        * Quat::from_rotation_x(-90f32.to_radians()))
    .to_array();
    g.animation(
        None,
        &[
            AnimChannel::new(
                armature,
                "rotation",
                &[0.0, 1.0],
                &[Quat::from_rotation_x(-90f32.to_radians()).to_array(), turn].concat(),
            ),
            AnimChannel::new(
                armature,
                "translation",
                &[0.0, 1.0],
                &[0.0, 0.5, 0.0, 1.0, 0.5, 2.0],
            ),
            AnimChannel::new(
                3,
                "rotation",
                &[0.0, 1.0],
                &[q(Vec3::Z, 0.0), q(Vec3::Z, 30.0)].concat(),
            ),
        ],
    );
    let a = read(&g);
    assert!(
        a.character.warnings.is_empty(),
        "{:?}",
        a.character.warnings
    );
    let worlds = node_worlds(
        &g,
        &[
            (armature, "rotation", turn.to_vec()),
            (armature, "translation", vec![1.0, 0.5, 2.0]),
            (3, "rotation", q(Vec3::Z, 30.0).to_vec()),
        ],
    );
    assert_frame(&a.clip, 1, &worlds, 2.0);
    // The rest: the file's node pose.
    assert_frame(&a.clip, 0, &node_worlds(&g, &[]), 2.0);
    assert_mesh(&a, 1, &worlds, &s);
}

#[test]
fn scale_is_one_warning_naming_the_animation_joint_and_factor() {
    let mut g = three();
    g.animation(
        Some("Grow"),
        &[AnimChannel::new(
            2,
            "scale",
            &[0.0, 1.0],
            &[1.0, 1.0, 1.0, 2.5, 2.5, 2.5],
        )],
    );
    let a = read(&g);
    assert_eq!(a.character.warnings.len(), 1, "{:?}", a.character.warnings);
    let w = &a.character.warnings[0];
    assert!(w.starts_with("t.glb: "), "{w}");
    assert!(w.contains("animations[0] \"Grow\""), "{w}");
    assert!(w.contains("\"j1\""), "{w}");
    assert!(w.contains("by a factor of up to 2.5)"), "{w}");
    // The joints keep the file's places: j2 is 2.5 above j1.
    let worlds = node_worlds(&g, &[(2, "scale", vec![2.5; 3])]);
    assert_frame(&a.clip, 1, &worlds, 3.5);
    // Without scale, no warning.
    let mut g = three();
    g.animation(
        None,
        &[AnimChannel::new(2, "scale", &[0.0, 1.0], &[1.0; 6])],
    );
    assert!(read(&g).character.warnings.is_empty());
}

/// Keys off one grid are resampled at 60 fps, the last frame on the last key.
#[test]
fn uneven_keys_are_resampled() {
    let mut g = three();
    // 0.3 and 0.71 s share no grid of a few steps: resampled, at RESAMPLE_FPS_FINE (a clip this
    // short is far within the budget), the last frame stretched onto the last key.
    let times = [0.0, 0.3, 0.71];
    let values = [q(Vec3::Z, 0.0), q(Vec3::Z, 30.0), q(Vec3::Z, 71.0)].concat();
    g.animation(None, &[AnimChannel::new(2, "rotation", &times, &values)]);
    let a = read(&g);
    let fps = vkskin::character::gltf::animation::RESAMPLE_FPS_FINE;
    let steps = (0.71 * fps).ceil();
    assert_eq!(a.clip.frame_count(), steps as usize + 1);
    assert!(
        (a.clip.duration() - 0.71).abs() < 1e-6,
        "{}",
        a.clip.duration()
    );
    assert!((a.clip.frame_time() - 0.71 / steps).abs() < 1e-9);
    // 100° a second throughout, so every frame is exact: frame f at f · dt s is at 100 f dt °.
    let dt = a.clip.frame_time();
    for frame in [0, 1, 144, 200, steps as usize] {
        let degrees = 100.0 * frame as f64 * dt;
        let worlds = node_worlds(&g, &[(2, "rotation", q(Vec3::Z, degrees as f32).to_vec())]);
        assert_frame(&a.clip, frame, &worlds, 2.0);
    }
    assert!(
        a.character.notes.iter().any(|n| n.contains("resampled")),
        "{:?}",
        a.character.notes
    );
}

/// Keys on a grid of 24 fps and, later in the clip, on the same grid shifted by four fifths of
/// a frame (Khronos' Fox runs so) lie on one grid five times finer: those are the frames, so
/// every key is a frame. (At the smallest gap alone, 1/24 s, they were resampled, and the fox's
/// keys were 2 % of its height off.)
#[test]
fn keys_on_offset_grids_find_the_finer_grid() {
    let mut g = three();
    let a_times: Vec<f32> = (0..=6).map(|k| k as f32 / 24.0).collect();
    let b_times: Vec<f32> = (8..=12).map(|k| (k as f32 + 0.8) / 24.0).collect();
    let a_values: Vec<f32> = a_times.iter().flat_map(|t| q(Vec3::Z, t * 90.0)).collect();
    let b_values: Vec<f32> = b_times.iter().flat_map(|t| q(Vec3::X, t * 45.0)).collect();
    g.animation(
        None,
        &[
            AnimChannel::new(2, "rotation", &a_times, &a_values),
            AnimChannel::new(3, "rotation", &b_times, &b_values),
        ],
    );
    let a = read(&g);
    assert!(
        (a.clip.frame_time() - 1.0 / 120.0).abs() < 1e-7,
        "{}",
        a.clip.frame_time()
    );
    assert_eq!(a.clip.frame_count(), 65);
    assert!(
        a.character
            .notes
            .iter()
            .any(|n| n.contains("keys' own frames")),
        "{:?}",
        a.character.notes
    );
}

/// Keys on a grid are the clip's frames, whatever the rate, and a key at 0 is not needed.
#[test]
fn keys_on_a_grid_are_the_frames() {
    let mut g = three();
    let times: Vec<f32> = (1..=24).map(|k| k as f32 / 24.0).collect();
    let values: Vec<f32> = times.iter().flat_map(|t| q(Vec3::Z, t * 90.0)).collect();
    g.animation(None, &[AnimChannel::new(2, "rotation", &times, &values)]);
    let a = read(&g);
    assert_eq!(a.clip.frame_count(), 25);
    assert!((a.clip.frame_time() - 1.0 / 24.0).abs() < 1e-7);
    for frame in [0, 1, 13, 24] {
        // Before the first key (frame 0, t = 0): the first key's value.
        let degrees = (frame.max(1) as f32) / 24.0 * 90.0;
        let worlds = node_worlds(&g, &[(2, "rotation", q(Vec3::Z, degrees).to_vec())]);
        assert_frame(&a.clip, frame, &worlds, 2.0);
    }
}

#[test]
fn animations_are_chosen_by_name_or_index() {
    let mut g = three();
    g.animation(
        Some("Idle"),
        &[AnimChannel::new(2, "rotation", &[0.0], &q(Vec3::Z, 10.0))],
    );
    g.animation(
        Some("Wave"),
        &[AnimChannel::new(2, "rotation", &[0.0], &q(Vec3::Z, 20.0))],
    );
    let angle = |a: &Animated| {
        let p = clip_positions(&a.clip, 0);
        let d = p[2].1 - p[1].1;
        (-d.x).atan2(d.y).to_degrees()
    };
    assert!((angle(&read(&g)) - 10.0).abs() < 1e-3);
    let wave = read_choice(&g, &AnimationChoice::Named("Wave".into()));
    assert_eq!(wave.animation.as_deref(), Some("animations[1] \"Wave\""));
    assert!((angle(&wave) - 20.0).abs() < 1e-3);
    assert!((angle(&read_choice(&g, &AnimationChoice::Named("1".into()))) - 20.0).abs() < 1e-3);
    let err = |c: &str| {
        parse(
            &g.glb(),
            FILE,
            None,
            None,
            &AnimationChoice::Named(c.into()),
        )
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default()
    };
    let e = err("Run");
    assert!(
        e.contains("animations[0] \"Idle\", animations[1] \"Wave\""),
        "{e}"
    );
    let e = err("7");
    assert!(e.contains("2 animations (0 to 1)"), "{e}");
}

/// A file with no animation: its node pose as one frame, and a note saying so.
#[test]
fn no_animation_is_the_node_pose_as_one_frame() {
    let mut g = three();
    g.json["nodes"][2]["rotation"] = json!(q(Vec3::Z, 40.0));
    let a = read(&g);
    assert_eq!(a.animation, None);
    assert_eq!(a.clip.frame_count(), 1);
    assert_frame(&a.clip, 0, &node_worlds(&g, &[]), 2.0);
    assert!(
        a.character.notes.iter().any(|n| n.contains("no animation")),
        "{:?}",
        a.character.notes
    );
}

/// Channels on a node outside the skin (a camera) and morph weights are ignored with notes.
#[test]
fn channels_outside_the_skin_and_morph_weights_are_notes() {
    let mut g = three();
    let cam = g.node(json!({"name": "Camera"}));
    g.animation(
        None,
        &[
            AnimChannel::new(
                cam,
                "translation",
                &[0.0, 1.0],
                &[0.0, 0.0, 0.0, 5.0, 5.0, 5.0],
            ),
            AnimChannel::new(0, "weights", &[0.0, 1.0], &[0.0, 1.0]),
            AnimChannel::new(
                2,
                "rotation",
                &[0.0, 1.0],
                &[q(Vec3::Z, 0.0), q(Vec3::Z, 10.0)].concat(),
            ),
        ],
    );
    let a = read(&g);
    let notes = a.character.notes.join("\n");
    assert!(notes.contains("nodes[4] \"Camera\""), "{notes}");
    assert!(notes.contains("morph-target weights"), "{notes}");
    assert!(!notes.contains("ignored: 1 animation"), "{notes}");
    assert_eq!(a.clip.frame_count(), 2);
}

// ---- The CLI ----

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("gltf_animation-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn run(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .current_dir(dir)
        .env("VKSKIN_VALIDATION", "1")
        .env_remove("VKSKIN_LOG")
        .args(args)
        .output()
        .expect("run vkskin")
}

fn ok(dir: &Path, args: &[&str]) -> (String, String) {
    let out = run(dir, args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
    (String::from_utf8_lossy(&out.stdout).into_owned(), err)
}

/// A refusal of `g` (written as `bad.glb`) by `pose`: exit 2, one line, naming the file and
/// `object`.
fn refused(g: &Gltf, extra: &[&str], object: &str) -> String {
    let dir = scratch("refused");
    std::fs::write(dir.join("bad.glb"), g.glb()).expect("write");
    let mut args = vec!["pose", "bad.glb"];
    args.extend_from_slice(extra);
    let out = run(&dir, &args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{object}: {err} {}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(out.stdout.is_empty(), "{object}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("vkskin: bad.glb: "), "{err}");
    assert!(err.contains(object), "names {object}: {err}");
    err
}

/// The animation `animations[0]`: j1's rotation over `times`, with `values` as given.
fn one_channel(times: &[f32], values: &[f32], interpolation: &'static str) -> Gltf {
    let mut g = three();
    g.animation(
        None,
        &[AnimChannel::new(2, "rotation", times, values).with(interpolation)],
    );
    g
}

#[test]
fn bad_animations_are_one_line_naming_the_object() {
    let r = |d: f32| q(Vec3::Z, d);
    // No keys.
    refused(
        &one_channel(&[], &[], "LINEAR"),
        &[],
        "animations[0].samplers[0].input",
    );
    // Decreasing times.
    let e = refused(
        &one_channel(
            &[0.0, 1.0, 0.5],
            &[r(0.0), r(1.0), r(2.0)].concat(),
            "LINEAR",
        ),
        &[],
        "animations[0].samplers[0].input: key 2",
    );
    assert!(e.contains("increase"), "{e}");
    // A NaN time.
    refused(
        &one_channel(&[0.0, f32::NAN], &[r(0.0), r(1.0)].concat(), "LINEAR"),
        &[],
        "animations[0].samplers[0].input: key 1",
    );
    // Output count ≠ input count.
    let e = refused(
        &one_channel(&[0.0, 1.0], &[r(0.0), r(1.0), r(2.0)].concat(), "LINEAR"),
        &[],
        "animations[0].samplers[0].output",
    );
    assert!(e.contains("3 elements for 2 keys"), "{e}");
    // CUBICSPLINE wants three per key.
    let e = refused(
        &one_channel(&[0.0, 1.0], &[r(0.0), r(1.0)].concat(), "CUBICSPLINE"),
        &[],
        "animations[0].samplers[0].output",
    );
    assert!(e.contains("CUBICSPLINE"), "{e}");
    // A hostile last key, 1e9 s: on a grid of half seconds, and off any grid (60 fps).
    for times in [[0.0, 0.5, 1e9], [0.0, 0.3, 1e9]] {
        let e = refused(
            &one_channel(&times, &[r(0.0), r(1.0), r(2.0)].concat(), "LINEAR"),
            &[],
            "animations[0].samplers[0].input",
        );
        assert!(e.contains("joint poses"), "{e}");
    }
    // Two keys 1e9 s apart are two frames: nothing to refuse.
    let g = one_channel(&[0.0, 1e9], &[r(0.0), r(1.0)].concat(), "LINEAR");
    assert_eq!(read(&g).clip.frame_count(), 2);
    // Wrong accessor types: a VEC3 rotation, a VEC2 input.
    let mut g = three();
    g.animation(
        None,
        &[AnimChannel::new(2, "translation", &[0.0], &[0.0, 1.0, 0.0])],
    );
    g.json["animations"][0]["channels"][0]["target"]["path"] = json!("rotation");
    let e = refused(&g, &[], "animations[0].samplers[0].output (rotation)");
    assert!(e.contains("VEC4"), "{e}");
    let mut g = one_channel(&[0.0, 1.0], &[r(0.0), r(1.0)].concat(), "LINEAR");
    let input = g.json["animations"][0]["samplers"][0]["input"]
        .as_u64()
        .expect("input") as usize;
    g.json["accessors"][input]["type"] = json!("VEC2");
    g.json["accessors"][input]["count"] = json!(1);
    refused(&g, &[], "animations[0].samplers[0].input");
    // A channel on a node or a sampler that does not exist.
    let mut g = one_channel(&[0.0], &r(0.0), "LINEAR");
    g.json["animations"][0]["channels"][0]["target"]["node"] = json!(99);
    refused(&g, &[], "animations[0].channels[0].target.node");
    let mut g = one_channel(&[0.0], &r(0.0), "LINEAR");
    g.json["animations"][0]["channels"][0]["sampler"] = json!(3);
    refused(&g, &[], "animations[0].channels[0].sampler");
    // An interpolation glTF does not define.
    let mut g = one_channel(&[0.0], &r(0.0), "LINEAR");
    g.json["animations"][0]["samplers"][0]["interpolation"] = json!("BEZIER");
    refused(&g, &[], "animations[0].samplers[0].interpolation");
    // A zero quaternion.
    refused(
        &one_channel(&[0.0], &[0.0; 4], "LINEAR"),
        &[],
        "animations[0].samplers[0].output (rotation)",
    );
    // --animation: a name not there lists the names; an index past the end says how many.
    let mut g = three();
    g.animation(
        Some("Idle"),
        &[AnimChannel::new(2, "rotation", &[0.0], &r(0.0))],
    );
    let e = refused(&g, &["--animation", "Run"], "--animation Run");
    assert!(e.contains("animations[0] \"Idle\""), "{e}");
    let e = refused(&g, &["--animation", "4"], "--animation 4");
    assert!(e.contains("1 animation (0 to 0)"), "{e}");
}

/// Flags that do not apply to a glTF FILE playing its own animation are refused.
#[test]
fn flags_that_do_not_apply_to_a_gltf_file_are_refused() {
    let dir = scratch("flags");
    std::fs::write(dir.join("c.glb"), three().glb()).expect("write");
    std::fs::write(dir.join("m.json"), "{}").expect("write");
    for (extra, names) in [
        (&["--scale", "2"][..], "--scale"),
        (&["--map", "m.json"][..], "--map"),
        (&["--translation", "add"][..], "--translation"),
    ] {
        let mut args = vec!["skin", "c.glb", "--rest", "-o", "x.obj"];
        args.extend_from_slice(extra);
        let out = run(&dir, &args);
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(names), "{err}");
        assert!(!dir.join("x.obj").exists());
    }
    // --animation on a BVH.
    let (bvh, _) = ok(&dir, &["demo-bvh", "-o", "walk.bvh"]);
    let _ = bvh;
    let out = run(
        &dir,
        &[
            "skin",
            "walk.bvh",
            "--rest",
            "--animation",
            "0",
            "-o",
            "x.obj",
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--animation"), "{err}");
}

/// The animated test file of the CLI tests: j0 moves and turns, j1 slides and turns, j2 turns;
/// keys every 0.25 s over a second.
fn animated() -> (Gltf, Vec<Vec<Set>>) {
    let mut g = three();
    let times = grid(0.25, 1.0);
    let mut keys = Vec::new();
    let (mut t0, mut r0, mut t1, mut r2) = (vec![], vec![], vec![], vec![]);
    for (k, &t) in times.iter().enumerate() {
        let tr0 = [0.3 * t, 0.1 * (k % 2) as f32, -0.2 * t];
        let ro0 = Quat::from_euler(glam::EulerRot::YXZ, t * 1.5, 0.2 * t, -0.3 * t).to_array();
        let tr1 = [0.0, 1.0 + 0.4 * t, 0.1 * t];
        let ro2 = q(Vec3::new(1.0, 0.0, 1.0).normalize(), 80.0 * t);
        t0.extend(tr0);
        r0.extend(ro0);
        t1.extend(tr1);
        r2.extend(ro2);
        keys.push(vec![
            (1, "translation", tr0.to_vec()),
            (1, "rotation", ro0.to_vec()),
            (2, "translation", tr1.to_vec()),
            (3, "rotation", ro2.to_vec()),
        ]);
    }
    g.animation(
        Some("Dance"),
        &[
            AnimChannel::new(1, "translation", &times, &t0),
            AnimChannel::new(1, "rotation", &times, &r0),
            AnimChannel::new(2, "translation", &times, &t1),
            AnimChannel::new(3, "rotation", &times, &r2),
        ],
    );
    (g, keys)
}

/// `pose FILE.glb --json` at key times gives the joints where the file's node matrices put
/// them.
#[test]
fn pose_of_a_glb_at_key_times_is_the_files() {
    let dir = scratch("pose");
    let (g, keys) = animated();
    std::fs::write(dir.join("dance.glb"), g.glb()).expect("write");
    let (out, _) = ok(
        &dir,
        &[
            "pose",
            "dance.glb",
            "--json",
            "--frame",
            "1",
            "--frame",
            "3",
            "--time",
            "0.5",
        ],
    );
    let v: Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["joints"], json!(["j0", "j1", "j2"]));
    assert_eq!(v["frame_count"], json!(5));
    let check = |positions: &Value, k: usize| {
        let worlds = node_worlds(&g, &keys[k]);
        for j in 0..3 {
            let p: Vec<f32> = positions[j]
                .as_array()
                .expect("xyz")
                .iter()
                .map(|x| x.as_f64().expect("number") as f32)
                .collect();
            let want = worlds[j + 1].w_axis.truncate();
            assert!(
                Vec3::from_slice(&p).distance(want) < 1e-5 * 3.0,
                "key {k}, j{j}: {p:?}, the file's {want}"
            );
        }
    };
    check(&v["frames"]["1"], 1);
    check(&v["frames"]["3"], 3);
    check(&v["times"]["0.5"], 2);
}

/// `render FILE.glb --frame N` (under the validation layer): a picture of the file's own pose.
#[test]
fn render_a_glb_plays_its_own_animation() {
    let dir = scratch("render");
    let (g, _) = animated();
    std::fs::write(dir.join("dance.glb"), g.glb()).expect("write");
    let (out, err) = ok(
        &dir,
        &[
            "render",
            "dance.glb",
            "--frame",
            "3",
            "-o",
            "dance.png",
            "-v",
            "--size",
            "256x256",
        ],
    );
    assert!(out.contains("dance.png"), "{out}");
    assert!(err.contains("animations[0] \"Dance\": 5 frames"), "{err}");
    let png = std::fs::read(dir.join("dance.png")).expect("png");
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"));
    if let Ok(keep) = std::env::var("VKSKIN_KEEP_PNG") {
        std::fs::copy(dir.join("dance.png"), keep).expect("keep png");
    }
}

/// The Godot male base mesh (shared assets): no animation, so its node pose as one frame.
#[test]
fn the_godot_base_mesh_is_its_node_pose() {
    let Some(assets) = common::assets("the Godot base mesh") else {
        return;
    };
    let path = assets.join("mesh/godot-male-base-mesh/male_base_mesh.glb");
    let a = vkskin::character::gltf::animation::load(&path, None, &AnimationChoice::First)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(a.animation, None);
    assert_eq!(a.clip.frame_count(), 1);
    // Its node pose is its bind pose: the clip's frame is the skeleton's rest.
    let rest = a.character.skeleton.rest_positions();
    let mut world = Vec::new();
    a.clip.world_at_frame(0, &mut world);
    for (j, (w, r)) in world.iter().zip(&rest).enumerate() {
        assert!(
            w.w_axis.truncate().distance(*r) < 1e-4,
            "{}: {} vs rest {r}",
            a.character.skeleton.joints[j].name,
            w.w_axis.truncate()
        );
    }
}

/// A skeleton-only file (no mesh, no skin: Blender's export of a BVH): the clip is the
/// animated nodes' common root and its descendants, unanimated leaves End Sites, and the
/// parent above it (an `Armature` with a turn and a scale) still moves it.
#[test]
fn a_skeleton_only_file_is_a_clip_on_its_node_tree() {
    let mut g = Gltf::new();
    let arm = g.node(json!({"name": "Armature", "children": [1],
        "rotation": q(Vec3::X, -90.0), "scale": [0.01, 0.01, 0.01]}));
    let hips = g.node(json!({"name": "Hips", "children": [2, 4], "translation": [0.0, 0.0, 90.0]}));
    let spine = g.node(json!({"name": "Spine", "children": [3], "translation": [0.0, 0.0, 40.0]}));
    let head = g.node(json!({"name": "HeadTip", "translation": [0.0, 0.0, 30.0]}));
    let leg = g.node(json!({"name": "Leg", "translation": [10.0, 0.0, -40.0]}));
    g.json["scenes"][0]["nodes"] = json!([arm]);
    let times = [0.0, 0.5, 1.0];
    let hips_t = [0.0, 0.0, 90.0, 5.0, 0.0, 88.0, 10.0, 3.0, 90.0];
    let spine_r = [q(Vec3::Y, 0.0), q(Vec3::Y, 20.0), q(Vec3::X, 35.0)].concat();
    let leg_r = [q(Vec3::Z, 0.0), q(Vec3::X, -30.0), q(Vec3::X, 30.0)].concat();
    g.animation(
        Some("Walk"),
        &[
            AnimChannel::new(hips, "translation", &times, &hips_t),
            AnimChannel::new(spine, "rotation", &times, &spine_r),
            AnimChannel::new(leg, "rotation", &times, &leg_r),
        ],
    );
    let a = read(&g);
    assert!(a.skeleton_only);
    assert!(a.character.mesh.positions.is_empty());
    let names: Vec<&str> = a
        .clip
        .skeleton
        .joints
        .iter()
        .map(|j| j.name.as_str())
        .collect();
    assert_eq!(names, ["Hips", "Spine", "Leg"]);
    assert_eq!(a.clip.skeleton.end_sites.len(), 1, "the head's tip");
    assert_eq!(a.clip.frame_count(), 3);
    for k in 0..3 {
        let worlds = node_worlds(
            &g,
            &[
                (hips, "translation", hips_t[3 * k..3 * k + 3].to_vec()),
                (spine, "rotation", spine_r[4 * k..4 * k + 4].to_vec()),
                (leg, "rotation", leg_r[4 * k..4 * k + 4].to_vec()),
            ],
        );
        for (name, p) in clip_positions(&a.clip, k) {
            let node = [hips, spine, leg][names.iter().position(|n| *n == name).expect("joint")];
            let want = worlds[node].w_axis.truncate();
            assert!(
                p.distance(want) < 1e-5 * 1.6,
                "key {k}, {name}: {p}, the file's {want}"
            );
        }
        // The End Site rides on the spine.
        let mut world = Vec::new();
        a.clip.world_at_frame(k, &mut world);
        let tip = a.clip.skeleton.end_site_positions(&world)[0];
        assert!(
            tip.distance(worlds[head].w_axis.truncate()) < 2e-5,
            "key {k}: tip {tip}"
        );
    }
    // Through the CLI: pose plays it; render dresses it in the mannequin.
    let dir = scratch("skeleton-only");
    std::fs::write(dir.join("walk.glb"), g.glb()).expect("write");
    let (out, _) = ok(&dir, &["pose", "walk.glb", "--json", "--frame", "2"]);
    let v: Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["joints"], json!(["Hips", "Spine", "Leg"]));
}

/// A chain of 50,000 nodes (a skeleton-only file, the two ends animated) reads in linear time:
/// no walk up the chain from every node.
#[test]
fn a_deep_chain_reads_quickly() {
    let mut g = Gltf::new();
    let n = 50_000;
    for k in 0..n {
        let mut node = json!({"translation": [0.0, 0.001, 0.0]});
        if k + 1 < n {
            node["children"] = json!([k + 1]);
        }
        g.node(node);
    }
    g.json["scenes"][0]["nodes"] = json!([0]);
    g.animation(
        None,
        &[
            AnimChannel::new(
                0,
                "rotation",
                &[0.0, 1.0],
                &[q(Vec3::Z, 0.0), q(Vec3::Z, 90.0)].concat(),
            ),
            AnimChannel::new(
                n - 1,
                "rotation",
                &[0.0, 1.0],
                &[q(Vec3::Z, 0.0), q(Vec3::Z, 9.0)].concat(),
            ),
        ],
    );
    let started = std::time::Instant::now();
    let a = read(&g);
    assert_eq!(a.clip.skeleton.len(), n);
    assert_eq!(a.clip.frame_count(), 2);
    // The last joint: the chain turned 90° about Z at its root (which stands 0.001 up), 50
    // units long; within what 50,000 `f32` sums of a thousandth keep (about 0.02).
    let p = clip_positions(&a.clip, 1)[n - 1].1;
    let want = Vec3::new(-((n - 1) as f32) * 0.001, 0.001, 0.0);
    assert!(p.distance(want) < 0.05, "{p} vs {want}");
    let took = started.elapsed();
    assert!(took.as_secs_f64() < 20.0, "{took:?}");
}

/// `Rig::from_character_clip` plays the clip as it is: its palette is the clip's own joint
/// matrices (no retargeting, no turn, no lift), and the mesh it skins (linear blend) is where
/// glTF's own skinning puts it. A clip on another skeleton is refused.
#[test]
fn the_rig_plays_the_clip_exactly() {
    use vkskin::mesh::blend::BlendMode;
    use vkskin::rig::{Rig, RigOptions};
    let (g, keys) = animated();
    let a = read(&g);
    let rig = Rig::from_character_clip(
        a.clip.clone(),
        FILE,
        a.character.clone(),
        &RigOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let s = Strip {
        joints: 3,
        ..Strip::default()
    };
    for k in [1, 3] {
        let (mut palette, mut world) = (Vec::new(), Vec::new());
        rig.palette_at_frame(k, &mut palette);
        a.clip.world_at_frame(k, &mut world);
        assert_eq!(palette, world, "frame {k}: the clip's own matrices");
        let got = rig
            .skin_on_cpu_as(BlendMode::Linear, &palette)
            .expect("linear skinning");
        let worlds = node_worlds(&g, &keys[k]);
        for (v, (p, w)) in common::gltf::strip_positions(&s)
            .iter()
            .zip(common::gltf::strip_influences(&s))
            .enumerate()
        {
            let mut want = Vec3::ZERO;
            for (j, wt) in w {
                let ibm = Mat4::from_translation(Vec3::new(0.0, -(j as f32), 0.0));
                want += (worlds[j + 1] * ibm).transform_point3(Vec3::from_array(*p)) * wt;
            }
            assert!(
                got[v].distance(want) < 1e-4,
                "frame {k}, vertex {v}: {} vs {want}",
                got[v]
            );
        }
    }
    // A clip on another skeleton: refused, naming it.
    let mut other = a.clip.clone();
    other.skeleton.joints[2].name = "x".into();
    let e = Rig::from_character_clip(other, FILE, a.character.clone(), &RigOptions::default())
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("not on the skeleton"), "{e}");
}

/// FILE.glb with --mesh: its animation is a clip like a BVH's, on that character (here the
/// same file: a copy onto its own rig).
#[test]
fn a_glb_clip_onto_another_mesh() {
    let dir = scratch("onto");
    let (g, _) = animated();
    std::fs::write(dir.join("dance.glb"), g.glb()).expect("write");
    ok(
        &dir,
        &[
            "skin",
            "dance.glb",
            "--mesh",
            "dance.glb",
            "--frame",
            "2",
            "-o",
            "b.obj",
        ],
    );
    assert!(dir.join("b.obj").exists());
}

/// Finite keys whose products overflow (a translation of 3e38 under a parent scaled by 10)
/// are one line naming the animation, the joint and the frame, not NaN channels.
#[test]
fn an_overflowing_pose_is_one_line() {
    let mut g = three();
    g.animation(
        None,
        &[
            AnimChannel::new(1, "scale", &[0.0, 1.0], &[1.0, 1.0, 1.0, 10.0, 10.0, 10.0]),
            AnimChannel::new(
                2,
                "translation",
                &[0.0, 1.0],
                &[0.0, 1.0, 0.0, 0.0, 3e38, 0.0],
            ),
        ],
    );
    let e = parse(&g.glb(), FILE, None, None, &AnimationChoice::First)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(
        e.starts_with("t.glb: animations[0]: joint \"j1\" is not finite at frame 1"),
        "{e}"
    );
}

/// An index past 32 bits is refused, naming it: the `gltf` crate reads indices as `value as
/// u32`, so `"node": 4294967298` was quietly node 2 (a channel moving the wrong joint). And
/// `--animation -1` is one line too (it was clap's two, taking -1 for a flag).
#[test]
fn indices_past_32_bits_are_refused_not_wrapped() {
    let mut g = one_channel(
        &[0.0, 1.0],
        &[q(Vec3::Z, 0.0), q(Vec3::Z, 30.0)].concat(),
        "LINEAR",
    );
    g.json["animations"][0]["channels"][0]["target"]["node"] = json!(4_294_967_298u64);
    refused(
        &g,
        &[],
        "/animations/0/channels/0/target/node: 4294967298 is not an index",
    );
    let mut g = three();
    g.json["skins"][0]["joints"][1] = json!(4_294_967_297u64);
    refused(&g, &[], "/skins/0/joints/1");
    let g = one_channel(
        &[0.0, 1.0],
        &[q(Vec3::Z, 0.0), q(Vec3::Z, 30.0)].concat(),
        "LINEAR",
    );
    refused(&g, &["--animation", "-1"], "--animation -1");
}
