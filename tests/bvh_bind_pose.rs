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

#[test]
fn every_real_file_keeps_the_rest_pose() {
    let Some(assets) = common::assets("the bind pose of the real files") else {
        return;
    };
    let mut files = common::asset_bvhs(&assets);
    files.push(format!("{}/examples/walk.bvh", env!("CARGO_MANIFEST_DIR")).into());
    for path in files {
        let clip = Clip::new(bvh::load(&path).unwrap(), TranslationMode::Auto);
        let chosen = clip.bind_pose(BindPose::Auto).unwrap();
        assert_eq!(chosen.frame, None, "{}: {}", path.display(), chosen.reason);
        assert_eq!(chosen.world, clip.skeleton.rest_world());
        let up = UpAxis::guess_in(&clip.skeleton, &chosen.world);
        assert_eq!(up.up, clip.skeleton.guess_up(), "{}", path.display());
        assert!(up.confident, "{}: {}", path.display(), up.doubt);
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
            .any(|w| w.to_string().contains("--up")),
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
