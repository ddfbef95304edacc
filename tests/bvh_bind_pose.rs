//! The bind pose per clip: `auto` keeps the rest pose of every real file, and picks a frame for a
//! skeleton written in the Rokoko / Maya-joint-orient style (every OFFSET along the joint's local
//! +X, so the rest pose is a flat star, and constant rotations in the frames stand it up).

mod common;

use glam::{EulerRot, Quat, Vec3};
use vkskin::anim::{bvh, BindPose, Clip, TranslationMode, UpAxis};

/// A standing humanoid, Y up, centimetres: (name, parent, position in the world).
const FIGURE: &[(&str, Option<usize>, [f32; 3])] = &[
    ("Hips", None, [0.0, 95.0, 0.0]),
    ("Spine", Some(0), [0.0, 110.0, 0.0]),
    ("Neck", Some(1), [0.0, 150.0, 0.0]),
    ("Head", Some(2), [0.0, 165.0, 2.0]),
    ("LeftArm", Some(1), [18.0, 145.0, 0.0]),
    ("LeftHand", Some(4), [70.0, 145.0, 0.0]),
    ("RightArm", Some(1), [-18.0, 145.0, 0.0]),
    ("RightHand", Some(6), [-70.0, 145.0, 0.0]),
    ("LeftUpLeg", Some(0), [9.0, 90.0, 0.0]),
    ("LeftLeg", Some(8), [9.0, 48.0, 0.0]),
    ("LeftFoot", Some(9), [9.0, 6.0, 0.0]),
    ("RightUpLeg", Some(0), [-9.0, 90.0, 0.0]),
    ("RightLeg", Some(11), [-9.0, 48.0, 0.0]),
    ("RightFoot", Some(12), [-9.0, 6.0, 0.0]),
];

/// The figure as a star-rest-pose BVH. Every bone gets its own joint whose local +X points along
/// it: a joint with several children reaches each through a zero-OFFSET "branch" joint. Every
/// OFFSET is (length, 0, 0); the frames' rotations (constant, in ZXY order) turn each +X onto
/// its bone, so each frame is the standing figure.
fn star_bvh(frames: usize) -> String {
    use std::fmt::Write;
    // (name, parent in the new list, OFFSET length, world direction of its +X)
    struct J {
        name: String,
        parent: Option<usize>,
        length: f32,
        dir: Vec3,
        end: Option<f32>,
    }
    let pos = |i: usize| Vec3::from_array(FIGURE[i].2);
    let children = |i: usize| -> Vec<usize> {
        (0..FIGURE.len())
            .filter(|&c| FIGURE[c].1 == Some(i))
            .collect()
    };
    let mut joints: Vec<J> = Vec::new();
    // Depth-first so that the text nests; `slot` is where figure joint i's children hang.
    fn add(
        i: usize,
        parent: Option<usize>,
        length: f32,
        joints: &mut Vec<J>,
        pos: &dyn Fn(usize) -> Vec3,
        children: &dyn Fn(usize) -> Vec<usize>,
    ) {
        let kids = children(i);
        // A leaf's End Site continues its bone (the feet point down, the hands outwards).
        let dir = match (kids.as_slice(), FIGURE[i].1) {
            ([c], _) => (pos(*c) - pos(i)).normalize(),
            ([], Some(p)) => (pos(i) - pos(p)).normalize(),
            _ => Vec3::Y,
        };
        let me = joints.len();
        let end = kids.is_empty().then_some(10.0);
        joints.push(J {
            name: FIGURE[i].0.to_string(),
            parent,
            length,
            dir,
            end,
        });
        if kids.len() == 1 {
            add(
                kids[0],
                Some(me),
                (pos(kids[0]) - pos(i)).length(),
                joints,
                pos,
                children,
            );
        } else {
            for c in kids {
                let branch = joints.len();
                joints.push(J {
                    name: format!("{}_to_{}", FIGURE[i].0, FIGURE[c].0),
                    parent: Some(me),
                    length: 0.0,
                    dir: (pos(c) - pos(i)).normalize(),
                    end: None,
                });
                add(
                    c,
                    Some(branch),
                    (pos(c) - pos(i)).length(),
                    joints,
                    pos,
                    children,
                );
            }
        }
    }
    add(0, None, 0.0, &mut joints, &pos, &children);

    // World rotation of each joint: +X onto its direction; local = parent⁻¹ · world.
    let world: Vec<Quat> = joints
        .iter()
        .map(|j| Quat::from_rotation_arc(Vec3::X, j.dir))
        .collect();
    let local: Vec<Quat> = joints
        .iter()
        .enumerate()
        .map(|(k, j)| match j.parent {
            Some(p) => world[p].inverse() * world[k],
            None => world[k],
        })
        .collect();

    let mut s = String::from("HIERARCHY\n");
    let mut stack: Vec<usize> = Vec::new();
    for (k, j) in joints.iter().enumerate() {
        while let Some(&top) = stack.last() {
            if Some(top) == j.parent {
                break;
            }
            s += "}\n";
            stack.pop();
        }
        let kw = if j.parent.is_none() { "ROOT" } else { "JOINT" };
        let channels = if j.parent.is_none() {
            "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
        } else {
            "CHANNELS 3 Zrotation Xrotation Yrotation"
        };
        let _ = writeln!(
            s,
            "{kw} {}\n{{\nOFFSET {} 0 0\n{channels}",
            j.name, j.length
        );
        if let Some(e) = j.end {
            let _ = writeln!(s, "End Site\n{{\nOFFSET {e} 0 0\n}}");
        }
        stack.push(k);
    }
    s += &"}\n".repeat(stack.len());
    let _ = write!(s, "MOTION\nFrames: {frames}\nFrame Time: 0.0333333\n");
    for _ in 0..frames {
        let mut row = vec!["0".to_string(), "95".to_string(), "0".to_string()];
        for q in &local {
            let (z, x, y) = q.to_euler(EulerRot::ZXY);
            row.extend([z, x, y].map(|a| format!("{:.6}", a.to_degrees())));
        }
        s += &row.join(" ");
        s += "\n";
    }
    s
}

fn star_clip() -> Clip {
    let text = star_bvh(3);
    Clip::new(
        bvh::parse(text.as_bytes(), "star").expect("the fixture parses"),
        TranslationMode::Auto,
    )
}

#[test]
fn the_fixture_stands_up_in_its_frames_and_is_a_line_at_rest() {
    let clip = star_clip();
    // Every figure joint lands where the figure has it, in every frame.
    for f in 0..clip.frame_count() {
        let p = clip.positions_at_frame(f);
        for (name, _, want) in FIGURE {
            let j = clip.skeleton.find(name).expect("joint");
            assert!(
                p[j].distance(Vec3::from_array(*want)) < 1e-2,
                "frame {f}: {name} at {} not {want:?}",
                p[j]
            );
        }
    }
    // At rest every joint is on the X axis.
    for p in clip.skeleton.rest_positions() {
        assert!(p.y.abs() < 1e-4 && p.z.abs() < 1e-4, "{p}");
    }
}

#[test]
fn auto_picks_a_frame_for_a_star_rest_pose() {
    let clip = star_clip();
    let chosen = clip.bind_pose(BindPose::Auto).unwrap();
    assert_eq!(chosen.frame, Some(0), "{}", chosen.reason);
    assert!(
        chosen.reason.contains("not a plausible figure"),
        "{}",
        chosen.reason
    );
    // The up axis, guessed in the chosen pose, is +Y and sure; in the star it is not sure.
    let up = UpAxis::guess_in(&clip.skeleton, &chosen.world);
    assert_eq!(up.up, UpAxis::Y);
    assert!(up.confident, "{}", up.doubt);
    let rest = UpAxis::guess_in(&clip.skeleton, &clip.skeleton.rest_world());
    assert!(!rest.confident);
    // Asked for explicitly, the rest pose and a frame are given as asked.
    assert_eq!(clip.bind_pose(BindPose::Rest).unwrap().frame, None);
    assert_eq!(clip.bind_pose(BindPose::Frame(2)).unwrap().frame, Some(2));
    assert!(clip.bind_pose(BindPose::Frame(3)).is_err());
}

/// The shared clips whose rest pose has the hands hanging against the thighs (arms straight
/// down, CMU style): the mannequin's wall between unrelated parts cut those hands off.
const HANDS_ON_THIGHS: &[&str] = &[
    "animateddrawings__cmu1_jumping_jacks.bvh",
    "pybvh__bvh_test2.bvh",
];

#[test]
fn every_real_file_keeps_the_rest_pose_unless_its_hands_lie_on_its_thighs() {
    use vkskin::anim::bind_pose::touching;
    let Some(assets) = common::assets("the bind pose of the real files") else {
        return;
    };
    let mut files = common::asset_bvhs(&assets);
    files.push(format!("{}/examples/walk.bvh", env!("CARGO_MANIFEST_DIR")).into());
    for path in files {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let clip = Clip::new(bvh::load(&path).unwrap(), TranslationMode::Auto);
        let chosen = clip.bind_pose(BindPose::Auto).unwrap();
        let rest = clip.skeleton.rest_world();
        if HANDS_ON_THIGHS.contains(&name.as_str()) {
            // Bound in the first frame tried whose limbs are apart, said why.
            assert!(touching(&clip.skeleton, &rest).is_some(), "{name}");
            let Some(f) = chosen.frame else {
                panic!("{name}: {}", chosen.reason);
            };
            assert!(
                chosen.reason.contains("limbs against the body"),
                "{name}: {}",
                chosen.reason
            );
            assert_eq!(touching(&clip.skeleton, &chosen.world), None, "{name}");
            for earlier in 0..f {
                let mut w = Vec::new();
                clip.world_at_frame(earlier, &mut w);
                assert!(touching(&clip.skeleton, &w).is_some(), "{name}: {earlier}");
            }
        } else {
            assert_eq!(chosen.frame, None, "{name}: {}", chosen.reason);
            assert_eq!(chosen.world, rest);
            assert_eq!(
                chosen.reason, "the rest pose is a plausible figure",
                "{name}"
            );
        }
        let up = UpAxis::guess_in(&clip.skeleton, &chosen.world);
        assert_eq!(up.up, clip.skeleton.guess_up(), "{name}");
        assert!(up.confident, "{name}: {}", up.doubt);
    }
}

#[test]
fn bind_pose_spellings() {
    assert_eq!("rest".parse::<BindPose>(), Ok(BindPose::Rest));
    assert_eq!("auto".parse::<BindPose>(), Ok(BindPose::Auto));
    assert_eq!("frame:12".parse::<BindPose>(), Ok(BindPose::Frame(12)));
    for bad in ["", "frame:", "frame:-1", "frame:x", "Rest", "frame 3"] {
        assert!(bad.parse::<BindPose>().is_err(), "{bad}");
    }
    for p in [BindPose::Rest, BindPose::Auto, BindPose::Frame(7)] {
        assert_eq!(p.to_string().parse::<BindPose>(), Ok(p));
    }
}

#[test]
fn info_says_which_bind_pose_and_warns_when_up_is_unsure() {
    let dir = std::env::temp_dir().join(format!("vkskin-star-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("star.bvh");
    std::fs::write(&file, star_bvh(3)).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(["info", file.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("bind pose:   frame 0 (the rest pose is not a plausible figure"),
        "{text}"
    );
    assert!(
        text.contains("up axis:     +Y (guessed from frame 0, the bind pose)"),
        "{text}"
    );
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A lone chain: the up guess is not sure, and says so in one line naming --up.
    std::fs::write(
        &file,
        "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nJOINT b\n{\nOFFSET 0 10 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 10 0\n}\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0\n",
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(["info", file.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("not sure") && err.contains("--up"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The mannequin's vertices near `p` (within `r`), in the mesh's frame.
fn vertices_near(rig: &vkskin::rig::Rig, p: Vec3, r: f32) -> usize {
    rig.mesh()
        .positions
        .iter()
        .filter(|v| v.distance(p) < r)
        .count()
}

#[test]
fn a_star_rest_pose_clip_gets_a_standing_mannequin_with_head_and_legs() {
    use vkskin::rig::{Rig, RigOptions};
    let clip = star_clip();
    let rig = Rig::from_clip(clip, "star", &RigOptions::default()).expect("rig");
    assert_eq!(rig.bind_pose().0, Some(0), "{}", rig.bind_pose().1);
    // Bound in frame 0, the bind palette is frame 0's: skinning at frame 0 gives the mesh back.
    let mut palette = Vec::new();
    rig.palette_at_frame(0, &mut palette);
    let posed = rig.skin_on_cpu(&palette);
    let size = {
        let (lo, hi) = rig.mesh().bounds();
        (hi - lo).max_element()
    };
    for (p, v) in posed.iter().zip(&rig.mesh().positions) {
        assert!(p.distance(*v) < 1e-4 * size, "{p} {v}");
    }
    // A standing figure about as tall as the skeleton (165 cm to the head joint, Y up), with
    // skin at the head and at both feet; the rest pose's star would be a flat line.
    let (lo, hi) = rig.mesh().bounds();
    assert!(hi.y - lo.y > 150.0, "{lo} {hi}");
    let world = rig.clip().positions_at_frame(0);
    let joint = |name: &str| {
        let j = rig.clip().skeleton.find(name).expect("joint");
        // The rig turns the BVH into the mesh's frame: Y-up already, so only the offset moves.
        rig.mesh_from_bvh().transform_point3(world[j])
    };
    for name in ["Head", "LeftFoot", "RightFoot", "LeftHand", "RightHand"] {
        assert!(
            vertices_near(&rig, joint(name), 15.0) > 0,
            "no skin near {name} at {}",
            joint(name)
        );
    }
    // Asked for the rest pose, the same clip gives the flat star (no height at all).
    let star = Rig::from_clip(
        star_clip(),
        "star",
        &RigOptions {
            bind_pose: BindPose::Rest,
            up: Some(UpAxis::Y),
            ..RigOptions::default()
        },
    )
    .expect("rig at rest");
    let (lo, hi) = star.mesh().bounds();
    assert!(
        hi.y - lo.y < 60.0,
        "the star is no standing figure: {lo} {hi}"
    );
    // And the warning a star rest pose gives when the up axis must be guessed there.
    let star_guessed = Rig::from_clip(
        star_clip(),
        "star",
        &RigOptions {
            bind_pose: BindPose::Rest,
            ..RigOptions::default()
        },
    )
    .expect("rig at rest");
    assert!(
        star_guessed
            .warnings()
            .iter()
            // The library names the option's field; the program prints `--up` (cli_warnings).
            .any(|w| w.to_string().contains("RigOptions::up")),
        "{:?}",
        star_guessed.warnings()
    );
}

/// The star clip's mannequin has its head ball on the neck, not on a hand: the mannequin took
/// its up axis for the head from the rest pose (the star, where the guess runs along an arm)
/// instead of the pose it is built in, and the crown it looked for was a hand's End Site. Built
/// in frame 0 the figure is left–right symmetric and round at the top.
#[test]
fn the_star_clip_mannequin_has_its_head_on_top_and_two_like_hands() {
    use vkskin::mesh::mannequin;
    let clip = star_clip();
    let pose = clip.bind_pose(BindPose::Auto).expect("a bind pose");
    let mesh = mannequin::build_in_pose(&clip.skeleton, &pose.world, glam::Mat4::IDENTITY, 20_000);
    let group_size = |name: &str| {
        let g = mesh.groups.iter().position(|n| n == name);
        let g = g.unwrap_or_else(|| panic!("no group {name}: {:?}", mesh.groups)) as u32;
        mesh.triangle_group.iter().filter(|&&t| t == g).count()
    };
    let (left, right) = (group_size("LeftHand"), group_size("RightHand"));
    assert!(
        left.abs_diff(right) * 10 <= left.max(right),
        "hands of {left} and {right} triangles"
    );
    // The head: a ball about 20 cm across above the 160 cm mark, centred over the spine.
    let top: Vec<Vec3> = mesh
        .positions
        .iter()
        .copied()
        .filter(|p| p.y > 160.0)
        .collect();
    assert!(!top.is_empty());
    let lo = top
        .iter()
        .fold(Vec3::splat(f32::INFINITY), |a, p| a.min(*p));
    let hi = top
        .iter()
        .fold(Vec3::splat(f32::NEG_INFINITY), |a, p| a.max(*p));
    assert!(hi.x - lo.x > 15.0, "the top is {lo} to {hi}: no head ball");
    assert!(
        (hi.x + lo.x).abs() < 3.0,
        "the head is off-centre: {lo} to {hi}"
    );
}

// ---------------------------------------------------------------------------------------------
// Star clips made from real ones.
//
// A Rokoko or Maya-style exporter writes each joint's OFFSET in a frame turned so that the
// joint's local +X runs along its bone (a "joint orient"), and the frames' rotations carry the
// turn. The figure moves exactly as before; only the zero-rotation pose changes: every chain
// runs straight along +X, a broom or a line lying on its side. `star_of` re-writes any clip that
// way, so that `auto` is tested on real skeletons, not only on a hand-made one.
// ---------------------------------------------------------------------------------------------

/// How [`star_of`] turns the joints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum StarStyle {
    /// Maya's joint orient: each joint's +X turned onto its first child (else its first End
    /// Site), whose OFFSET becomes (length, 0, 0); its other children's OFFSETs are whatever
    /// they come to in the turned frame. The rest pose is a broom: every chain along +X.
    Orient,
    /// Every OFFSET along +X: a joint with several children (or End Sites) reaches each
    /// through a zero-OFFSET branch joint turned towards it. The rest pose is one line.
    Branches,
}

/// What a joint's bone points at: a child joint, or an End Site (by index).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Item {
    Child(usize),
    End(usize),
}

/// What a joint of the star file stands for.
#[derive(Clone, Copy, Debug)]
enum StarJoint {
    /// Joint `j` of the original.
    Orig(usize),
    /// A zero-OFFSET joint under original joint `j`, turned towards one of its items.
    Branch,
}

/// `clip` re-written with every OFFSET in its joint's turned frame (see [`StarStyle`]), as
/// BVH text for vkskin's own parser, each original joint keeping its rotation order, with the
/// frames' rotations compensating so that every joint is where the original has it in every
/// frame. Returns the text and, per joint of the new file, the original joint it stands for
/// (`None` for a branch joint). `None` when a non-root joint's translation moves over the clip
/// (that would need position channels, and the add/replace guess could read them either way).
fn star_of(clip: &Clip, style: StarStyle) -> Option<(String, Vec<Option<usize>>)> {
    use glam::{DQuat, DVec3};
    use std::fmt::Write;
    let s = &clip.skeleton;
    let n = s.len();
    let frames = clip.frame_count();
    let size = {
        let (lo, hi) = clip.bounds();
        (hi - lo).max_element().max(1e-6)
    };
    for (j, joint) in s.joints.iter().enumerate() {
        if joint.parent.is_some() && joint.has_position_channels() {
            for f in 0..frames {
                if clip.local(j, f).translation.distance(joint.offset) > 1e-5 * size {
                    return None;
                }
            }
        }
    }
    // Each joint's children with a non-zero OFFSET, then its End Sites with one: the things its
    // bones point at ("items"), as (offset, Child(c) or End(e)).
    let mut items: Vec<Vec<(DVec3, Item)>> = vec![Vec::new(); n];
    for (c, joint) in s.joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            if joint.offset.length() > 1e-6 * size {
                items[p].push((joint.offset.as_dvec3(), Item::Child(c)));
            }
        }
    }
    for (i, e) in s.end_sites.iter().enumerate() {
        if e.offset.length() > 1e-6 * size {
            items[e.parent].push((e.offset.as_dvec3(), Item::End(i)));
        }
    }
    // C_j: the turn of joint j's frame (new world rotation = old world rotation · C_j).
    let branched = |j: usize| style == StarStyle::Branches && items[j].len() >= 2;
    let turn: Vec<DQuat> = (0..n)
        .map(|j| match items[j].first() {
            Some((o, _)) if !branched(j) => DQuat::from_rotation_arc(DVec3::X, o.normalize()),
            _ => DQuat::IDENTITY,
        })
        .collect();
    let order_of = |j: usize| -> (glam::EulerRot, [&'static str; 3]) {
        use glam::EulerRot::*;
        let rot: String = s.joints[j]
            .channels
            .iter()
            .filter(|c| c.is_rotation())
            .map(|c| &c.name()[..1])
            .collect();
        let r = match rot.as_str() {
            "XYZ" => XYZ,
            "XZY" => XZY,
            "YXZ" => YXZ,
            "YZX" => YZX,
            "ZYX" => ZYX,
            _ => ZXY,
        };
        let names = match r {
            XYZ => ["Xrotation", "Yrotation", "Zrotation"],
            XZY => ["Xrotation", "Zrotation", "Yrotation"],
            YXZ => ["Yrotation", "Xrotation", "Zrotation"],
            YZX => ["Yrotation", "Zrotation", "Xrotation"],
            ZYX => ["Zrotation", "Yrotation", "Xrotation"],
            _ => ["Zrotation", "Xrotation", "Yrotation"],
        };
        (r, names)
    };

    // The new joints in file order: what each stands for, its parent, its constant turn K (new
    // world = old world of the original joint it hangs on · K) and its rotation order.
    struct New {
        what: StarJoint,
        parent: Option<usize>,
        k: DQuat,
        order: (glam::EulerRot, [&'static str; 3]),
        position: bool,
    }
    let mut out: Vec<New> = Vec::new();
    let mut text = String::from("HIERARCHY\n");
    #[allow(clippy::too_many_arguments)]
    fn visit(
        j: usize,
        parent: Option<usize>,
        k_parent: DQuat,
        s: &vkskin::anim::Skeleton,
        items: &[Vec<(DVec3, Item)>],
        turn: &[DQuat],
        branched: &dyn Fn(usize) -> bool,
        order_of: &dyn Fn(usize) -> (glam::EulerRot, [&'static str; 3]),
        out: &mut Vec<New>,
        text: &mut String,
    ) {
        let joint = &s.joints[j];
        let root = joint.parent.is_none();
        // A root with position channels gets OFFSET 0 and its whole translation in them, so
        // that `add` and `replace` read it alike.
        let position = root && joint.has_position_channels();
        let offset = if position {
            DVec3::ZERO
        } else if root {
            joint.offset.as_dvec3()
        } else {
            k_parent.inverse() * joint.offset.as_dvec3()
        };
        let me = out.len();
        let order = order_of(j);
        out.push(New {
            what: StarJoint::Orig(j),
            parent,
            k: turn[j],
            order,
            position,
        });
        let kw = if root { "ROOT" } else { "JOINT" };
        let ch = if position {
            format!(
                "CHANNELS 6 Xposition Yposition Zposition {}",
                order.1.join(" ")
            )
        } else {
            format!("CHANNELS 3 {}", order.1.join(" "))
        };
        let _ = writeln!(
            text,
            "{kw} {}\n{{\nOFFSET {:.6} {:.6} {:.6}\n{ch}",
            joint.name, offset.x, offset.y, offset.z
        );
        let k = turn[j];
        let end_site = |text: &mut String, o: DVec3| {
            let _ = writeln!(
                text,
                "End Site\n{{\nOFFSET {:.6} {:.6} {:.6}\n}}",
                o.x, o.y, o.z
            );
        };
        // Zero-OFFSET children and End Sites hang on the joint itself.
        for (c, cj) in s.joints.iter().enumerate().skip(j + 1) {
            if cj.parent == Some(j) && !items[j].iter().any(|(_, i)| *i == Item::Child(c)) {
                visit(
                    c,
                    Some(me),
                    k,
                    s,
                    items,
                    turn,
                    branched,
                    order_of,
                    out,
                    text,
                );
            }
        }
        for (i, e) in s
            .end_sites
            .iter()
            .enumerate()
            .filter(|(_, e)| e.parent == j)
        {
            if !items[j].iter().any(|(_, it)| *it == Item::End(i)) {
                end_site(text, k.inverse() * e.offset.as_dvec3());
            }
        }
        for (o, item) in &items[j] {
            if branched(j) {
                let a = DQuat::from_rotation_arc(DVec3::X, o.normalize());
                let b = out.len();
                out.push(New {
                    what: StarJoint::Branch,
                    parent: Some(me),
                    k: k * a,
                    order: order_of(j),
                    position: false,
                });
                let _ = writeln!(
                    text,
                    "JOINT {}_branch{b}\n{{\nOFFSET 0 0 0\nCHANNELS 3 {}",
                    joint.name,
                    order_of(j).1.join(" ")
                );
                match item {
                    Item::Child(c) => visit(
                        *c,
                        Some(b),
                        k * a,
                        s,
                        items,
                        turn,
                        branched,
                        order_of,
                        out,
                        text,
                    ),
                    Item::End(_) => end_site(text, (k * a).inverse() * *o),
                }
                text.push_str("}\n");
            } else {
                match item {
                    Item::Child(c) => visit(
                        *c,
                        Some(me),
                        k,
                        s,
                        items,
                        turn,
                        branched,
                        order_of,
                        out,
                        text,
                    ),
                    Item::End(_) => end_site(text, k.inverse() * *o),
                }
            }
        }
        text.push_str("}\n");
    }
    for r in s.roots().collect::<Vec<_>>() {
        visit(
            r,
            None,
            DQuat::IDENTITY,
            s,
            &items,
            &turn,
            &branched,
            &order_of,
            &mut out,
            &mut text,
        );
    }
    let _ = write!(
        text,
        "MOTION\nFrames: {frames}\nFrame Time: {}\n",
        clip.frame_time()
    );
    for f in 0..frames {
        let mut row: Vec<String> = Vec::new();
        for nj in &out {
            // The local rotation: K_parent⁻¹ · (old local) · K, where the old local is the
            // original joint's (identity for a branch: it turns, it does not move).
            let (old, translation) = match nj.what {
                StarJoint::Orig(j) => {
                    let l = clip.local(j, f);
                    (l.rotation.as_dquat(), l.translation.as_dvec3())
                }
                StarJoint::Branch => (DQuat::IDENTITY, DVec3::ZERO),
            };
            let k_parent = nj.parent.map_or(DQuat::IDENTITY, |p| out[p].k);
            let local = (k_parent.inverse() * old * nj.k).normalize();
            if nj.position {
                row.extend(translation.to_array().map(|v| format!("{v:.6}")));
            }
            let (a, b, c) = local.to_euler(nj.order.0);
            row.extend([a, b, c].map(|v| format!("{:.6}", v.to_degrees())));
        }
        text += &row.join(" ");
        text.push('\n');
    }
    let map = out
        .iter()
        .map(|nj| match nj.what {
            StarJoint::Orig(j) => Some(j),
            StarJoint::Branch => None,
        })
        .collect();
    Some((text, map))
}

// ---------------------------------------------------------------------------------------------
// Enclosure: the mannequin is built around the bones of the bind pose, so every joint of that
// pose must lie inside it. A joint outside is a bone with no body at its end: a hand cut off by
// the wall between a hand and the thigh it was sunk in, a handle root with no cone, a fingertip
// thinner than the grid.
// ---------------------------------------------------------------------------------------------

/// Whether `p` is inside the closed triangle mesh, by ray parity: a ray from `p` crosses a
/// closed surface an odd number of times when `p` is inside. Three rays in skew directions vote,
/// so that a ray grazing an edge or a vertex (counted twice or not at all) cannot decide alone.
fn inside_mesh(mesh: &vkskin::mesh::Mesh, p: Vec3) -> bool {
    let dirs = [
        Vec3::new(0.5377, 0.7013, 0.4594),
        Vec3::new(-0.3123, 0.1971, 0.9293),
        Vec3::new(0.8012, -0.5532, 0.2279),
    ];
    let votes = dirs
        .iter()
        .filter(|d| {
            let d = d.normalize();
            let crossings = mesh
                .triangles
                .iter()
                .filter(|t| {
                    let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
                    // Möller–Trumbore: the ray p + s·d meets the triangle at s > 0.
                    let (e1, e2) = (b - a, c - a);
                    let q = d.cross(e2);
                    let det = e1.dot(q);
                    if det.abs() < 1e-12 {
                        return false;
                    }
                    let inv = 1.0 / det;
                    let tv = p - a;
                    let u = tv.dot(q) * inv;
                    if !(0.0..=1.0).contains(&u) {
                        return false;
                    }
                    let r = tv.cross(e1);
                    let v = d.dot(r) * inv;
                    if v < 0.0 || u + v > 1.0 {
                        return false;
                    }
                    e2.dot(r) * inv > 0.0
                })
                .count();
            crossings % 2 == 1
        })
        .count();
    votes >= 2
}

/// The joints of `clip`'s automatic bind pose that lie outside the mannequin built in that
/// pose, by name.
fn joints_outside(clip: &Clip) -> Vec<String> {
    joints_outside_at(clip, vkskin::mesh::mannequin::DEFAULT_TRIANGLES)
}

/// [`joints_outside`] for a mannequin of `triangles` triangles.
fn joints_outside_at(clip: &Clip, triangles: usize) -> Vec<String> {
    use vkskin::mesh::mannequin;
    let pose = clip.bind_pose(BindPose::Auto).expect("auto");
    let mesh =
        mannequin::build_in_pose(&clip.skeleton, &pose.world, glam::Mat4::IDENTITY, triangles);
    let size = {
        let (lo, hi) = mesh.bounds();
        (hi - lo).max_element()
    };
    // Each joint outside, with how far it is from the nearest vertex (a percent of the size),
    // so that a failure says whether a joint is just out or far from any body.
    // A handle root is no body (see `mannequin`, "What is left out": a root whose children all
    // sit at one point away from it, MakeHuman's and mh2bot's behind the pelvis): it has no
    // skin to be inside, and moves the body through its children.
    let s = &clip.skeleton;
    let at = |j: usize| pose.world[j].w_axis.truncate();
    let handle = |j: usize| {
        let kids: Vec<usize> = s.children(j).collect();
        s.joints[j].parent.is_none()
            && !kids.is_empty()
            && at(kids[0]).distance(at(j)) > 1e-4 * size
            && kids
                .iter()
                .all(|&c| at(c).distance(at(kids[0])) < 1e-4 * size)
    };
    pose.world
        .iter()
        .enumerate()
        .filter(|&(j, _)| !handle(j))
        .filter(|(_, m)| !inside_mesh(&mesh, m.w_axis.truncate()))
        .map(|(j, m)| {
            let p = m.w_axis.truncate();
            let d = mesh
                .positions
                .iter()
                .map(|v| v.distance(p))
                .fold(f32::INFINITY, f32::min);
            format!(
                "{} ({:.1}%)",
                clip.skeleton.joints[j].name,
                100.0 * d / size
            )
        })
        .collect()
}

/// The repository's walk and every shared clip.
fn real_clips() -> Vec<(String, Clip)> {
    let mut files = vec![std::path::PathBuf::from(format!(
        "{}/examples/walk.bvh",
        env!("CARGO_MANIFEST_DIR")
    ))];
    if let Some(assets) = common::assets("the real clips' bind poses") {
        files.extend(common::asset_bvhs(&assets));
    }
    files
        .into_iter()
        .map(|p| {
            let clip = Clip::new(
                bvh::load(&p).expect("a real clip parses"),
                TranslationMode::Auto,
            );
            (p.file_name().unwrap().to_string_lossy().into_owned(), clip)
        })
        .collect()
}

#[test]
fn every_real_mannequin_encloses_every_joint_of_its_bind_pose() {
    let mut failures = Vec::new();
    for (name, clip) in real_clips() {
        let outside = joints_outside(&clip);
        let chosen = clip.bind_pose(BindPose::Auto).expect("auto");
        eprintln!("{name}: {}: {}", chosen.name(), chosen.reason);
        if !outside.is_empty() {
            failures.push(format!("{name}: {} outside: {outside:?}", outside.len()));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The star version of `clip`, parsed back by vkskin, with the map from its joints to the
/// original's.
fn star_clip_of(clip: &Clip, style: StarStyle) -> Option<(String, Clip, Vec<Option<usize>>)> {
    let (text, map) = star_of(clip, style)?;
    let star = Clip::new(
        bvh::parse(text.as_bytes(), "star").expect("the star text parses"),
        TranslationMode::Auto,
    );
    Some((text, star, map))
}

/// The figure's size: the largest extent of the clip's box.
fn clip_size(clip: &Clip) -> f32 {
    let (lo, hi) = clip.bounds();
    (hi - lo).max_element()
}

#[test]
fn star_versions_of_real_clips_move_exactly_as_the_originals() {
    for (name, clip) in real_clips() {
        for style in [StarStyle::Orient, StarStyle::Branches] {
            let Some((_, star, map)) = star_clip_of(&clip, style) else {
                eprintln!("{name}: a non-root translation moves; no star version");
                continue;
            };
            let size = clip_size(&clip);
            // In every frame, every original joint is where it was.
            for f in 0..clip.frame_count() {
                let (want, got) = (clip.positions_at_frame(f), star.positions_at_frame(f));
                for (k, j) in map.iter().enumerate() {
                    if let Some(j) = *j {
                        assert!(
                            got[k].distance(want[j]) < 1e-4 * size,
                            "{name} {style:?} frame {f}: {} at {} not {}",
                            clip.skeleton.joints[j].name,
                            got[k],
                            want[j]
                        );
                    }
                }
            }
            // At rest: every OFFSET along +X (Branches), or at least each joint's first bone
            // (Orient), so that each chain runs along +X.
            if style == StarStyle::Branches {
                for j in star.skeleton.joints.iter().filter(|j| j.parent.is_some()) {
                    let o = j.offset;
                    assert!(
                        o.y.abs() + o.z.abs() < 1e-4 * size && o.x >= 0.0,
                        "{name}: {o}"
                    );
                }
            }
        }
    }
}

#[test]
fn auto_picks_a_frame_for_the_star_version_of_every_real_clip() {
    for (name, clip) in real_clips() {
        for style in [StarStyle::Orient, StarStyle::Branches] {
            let Some((_, star, map)) = star_clip_of(&clip, style) else {
                continue;
            };
            let chosen = star.bind_pose(BindPose::Auto).unwrap();
            let Some(f) = chosen.frame else {
                panic!(
                    "{name} {style:?}: kept the star rest pose: {}",
                    chosen.reason
                );
            };
            assert!(
                chosen.reason.contains("not a plausible figure"),
                "{}",
                chosen.reason
            );
            // The frame chosen is the original's frame: the same figure, standing the same way.
            let want = clip.positions_at_frame(f);
            let size = clip_size(&clip);
            for (k, j) in map.iter().enumerate() {
                if let Some(j) = *j {
                    assert!(chosen.world[k].w_axis.truncate().distance(want[j]) < 1e-4 * size);
                }
            }
            // And the up axis guessed there is the one guessed in the original's frame (the
            // branch joints add only bones of no length).
            let up = UpAxis::guess_in(&star.skeleton, &chosen.world);
            let mut original = Vec::new();
            clip.world_at_frame(f, &mut original);
            let want = UpAxis::guess_in(&clip.skeleton, &original);
            assert_eq!(up.up, want.up, "{name} {style:?}: {}", up.doubt);
        }
    }
}

/// The repository's walk as a star clip, written to a file of its own.
fn star_walk_file(style: StarStyle, tag: &str) -> (std::path::PathBuf, Clip) {
    let walk = Clip::new(
        bvh::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/examples/walk.bvh"
        )))
        .unwrap(),
        TranslationMode::Auto,
    );
    let (text, star, _) = star_clip_of(&walk, style).expect("the walk has no moving joint");
    let dir = std::env::temp_dir().join(format!("vkskin-star-walk-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("star_walk.bvh");
    std::fs::write(&file, text).unwrap();
    (file, star)
}

fn vkskin(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(args)
        .output()
        .unwrap()
}

/// The Rokoko clip, as the walk re-written Maya-style: `info` used to call its rest
/// pose "a plausible figure" and warn that `--up y` might help (it made it worse); now it
/// binds in frame 0, says why, and has nothing to warn about.
#[test]
fn info_on_a_star_walk_binds_in_a_frame_and_says_why() {
    let (file, _) = star_walk_file(StarStyle::Orient, "info");
    let out = vkskin(&["info", file.to_str().unwrap()]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("bind pose:   frame 0 (the rest pose is not a plausible figure (")
            && text.contains("runs exactly along X"),
        "{text}"
    );
    assert!(
        text.contains("up axis:     +Y (guessed from frame 0, the bind pose)"),
        "{text}"
    );
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(file.parent().unwrap());
}

/// Every warning about a figure that may lie down names a concrete `--bind-pose frame:N`
/// besides `--up`: here the star rest pose, asked for, where the up axis cannot be told.
#[test]
fn warnings_about_a_doubtful_figure_name_a_bind_frame() {
    let (file, star) = star_walk_file(StarStyle::Orient, "warn");
    let out = vkskin(&["bind", file.to_str().unwrap(), "--bind-pose", "rest"]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("--up y|z") && err.contains("--bind-pose frame:0"),
        "{err}"
    );
    assert_eq!(star.suggested_bind_frame(), Some(0));
    // The library's warning says the same, in its own words (the option's field, no flag).
    use vkskin::rig::{Rig, RigOptions};
    let rig = Rig::from_clip(
        star,
        "star",
        &RigOptions {
            bind_pose: BindPose::Rest,
            ..RigOptions::default()
        },
    )
    .unwrap();
    let texts: Vec<String> = rig.warnings().iter().map(|w| w.to_string()).collect();
    assert!(
        texts
            .iter()
            .any(|w| w.contains("the bind pose to frame 0") && !w.contains("--")),
        "{texts:?}"
    );
    // A lone chain (no figure at rest nor in its one frame): `info` names frame 0 too.
    std::fs::write(
        &file,
        "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nJOINT b\n{\nOFFSET 0 10 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 10 0\n}\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0\n",
    )
    .unwrap();
    let out = vkskin(&["info", file.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("not a plausible figure") && err.contains("--bind-pose frame:0"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(file.parent().unwrap());
}

/// The star walk's mannequin stands: bound in frame 0, about as tall as the walk's own, Y up,
/// and skinning frame 0 gives the mesh back.
#[test]
fn a_star_walk_gets_a_standing_mannequin() {
    use vkskin::rig::{Rig, RigOptions};
    let (file, star) = star_walk_file(StarStyle::Orient, "rig");
    let rig = Rig::from_clip(star, "star", &RigOptions::default()).unwrap();
    assert_eq!(rig.bind_pose().0, Some(0), "{}", rig.bind_pose().1);
    assert!(rig.warnings().is_empty(), "{:?}", rig.warnings());
    let (lo, hi) = rig.mesh().bounds();
    // The walk stands about 1.75 m tall, Y up; the star would be a thin broom.
    assert!(hi.y - lo.y > 150.0, "{lo} {hi}");
    assert!(hi.x - lo.x < 120.0 && hi.z - lo.z < 120.0, "{lo} {hi}");
    let mut palette = Vec::new();
    rig.palette_at_frame(0, &mut palette);
    for (p, v) in rig.skin_on_cpu(&palette).iter().zip(&rig.mesh().positions) {
        assert!(p.distance(*v) < 1e-2, "{p} {v}");
    }
    let _ = std::fs::remove_dir_all(file.parent().unwrap());
}

/// Not a check: writes the star walk (Maya-style) to `$VKSKIN_STAR_WALK`, to look at it with
/// `vkskin render` (`cargo test --release --test bvh_bind_pose -- --ignored write_star_walk`).
#[test]
#[ignore]
fn write_star_walk() {
    let Some(to) = std::env::var_os("VKSKIN_STAR_WALK") else {
        eprintln!("set VKSKIN_STAR_WALK to the file to write");
        return;
    };
    let (file, _) = star_walk_file(StarStyle::Orient, "write");
    std::fs::copy(&file, to).unwrap();
    let _ = std::fs::remove_dir_all(file.parent().unwrap());
}

/// A hand-made figure, 170 units tall, with the arms hanging straight down (`down`) or held
/// out (a T-pose): positions in the world, turned into OFFSETs.
fn figure_with_arms(down: bool) -> vkskin::anim::Skeleton {
    let hand = |x: f32| {
        if down {
            [x, 78.0, 0.0]
        } else {
            [x * 5.0, 145.0, 0.0]
        }
    };
    let elbow = |x: f32| {
        if down {
            [x, 115.0, 0.0]
        } else {
            [x * 3.0, 145.0, 0.0]
        }
    };
    let at: &[(&str, Option<usize>, [f32; 3])] = &[
        ("Hips", None, [0.0, 95.0, 0.0]),
        ("Spine", Some(0), [0.0, 110.0, 0.0]),
        ("Neck", Some(1), [0.0, 150.0, 0.0]),
        ("Head", Some(2), [0.0, 170.0, 0.0]),
        ("LeftArm", Some(1), [16.0, 145.0, 0.0]),
        ("LeftElbow", Some(4), elbow(16.0)),
        ("LeftHand", Some(5), hand(14.0)),
        ("RightArm", Some(1), [-16.0, 145.0, 0.0]),
        ("RightElbow", Some(7), elbow(-16.0)),
        ("RightHand", Some(8), hand(-14.0)),
        ("LeftUpLeg", Some(0), [9.0, 90.0, 0.0]),
        ("LeftLeg", Some(10), [9.0, 48.0, 0.0]),
        ("LeftFoot", Some(11), [9.0, 6.0, 0.0]),
        ("RightUpLeg", Some(0), [-9.0, 90.0, 0.0]),
        ("RightLeg", Some(13), [-9.0, 48.0, 0.0]),
        ("RightFoot", Some(14), [-9.0, 6.0, 0.0]),
    ];
    let joints = at
        .iter()
        .map(|&(name, parent, p)| {
            let from = parent.map_or(Vec3::ZERO, |q| Vec3::from_array(at[q].2));
            common::joint(name, parent, Vec3::from_array(p) - from)
        })
        .collect();
    vkskin::anim::Skeleton {
        joints,
        end_sites: Vec::new(),
    }
}

/// `touching` finds hands hanging against the thighs (5 units off a thigh's axis, 3% of the
/// height), and nothing in a T-pose: no clip's rest pose is needed to see it.
#[test]
fn hands_against_the_thighs_are_touching_and_a_t_pose_is_not() {
    use vkskin::anim::bind_pose::{plausible, touching};
    let down = figure_with_arms(true);
    let contact = touching(&down, &down.rest_world());
    assert!(
        contact
            .as_deref()
            .is_some_and(|c| c.contains("Hand") && c.contains("UpLeg")),
        "{contact:?}"
    );
    // Still a figure: the limbs touching only make it a poorer pose to build the mannequin in.
    assert_eq!(plausible(&down, &down.rest_world()), Ok(()));
    let t = figure_with_arms(false);
    assert_eq!(touching(&t, &t.rest_world()), None);
    assert_eq!(plausible(&t, &t.rest_world()), Ok(()));
}

/// The walk's own mannequin, given as `--mesh` to the star walk bound in frame 0: it fits, as
/// it fits the walk.
/// The fit check measured the skeleton in its rest pose, the flat star, and warned that the mesh
/// was 1.3 (or, bound in frame 0, 9.9) times its height, with a `--scale` that broke the figure.
#[test]
fn a_mesh_made_for_the_walk_fits_the_star_walk_bound_in_a_frame() {
    let (file, _) = star_walk_file(StarStyle::Orient, "fit");
    let dir = file.parent().unwrap().to_path_buf();
    let mesh = dir.join("walk_mannequin.obj");
    let walk = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/walk.bvh");
    let out = vkskin(&["mannequin", walk, "-o", mesh.to_str().unwrap()]);
    assert!(out.status.success());
    // (Without --bind-pose an OBJ is bound in the rest pose, the star, which it does not fit:
    // that case warns, and the first warning names --bind-pose frame:0.)
    let args = [
        "bind",
        file.to_str().unwrap(),
        "--mesh",
        mesh.to_str().unwrap(),
        "--bind-pose",
        "frame:0",
    ];
    let out = vkskin(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{args:?}: {err}");
    assert!(!err.contains("--scale"), "{args:?}: {err}");
    let _ = std::fs::remove_dir_all(dir);
}
