//! The humanoid map (`vkskin::retarget::humanoid`): every shared BVH, and hand-made skeletons
//! with the names of every table (Mixamo, Biped, Rigify, the Godot mesh, MakeHuman, Unity, VRM,
//! Daz), lying names, an unknown rig and a rig without hands.

mod common;

use glam::{vec3, Vec3};
use vkskin::anim::Skeleton;
use vkskin::retarget::humanoid::{self, Bone, HumanoidMap};

/// A skeleton from `(name, parent name, world position)` rows, parents first.
fn build(rows: &[(String, Option<String>, Vec3)]) -> Skeleton {
    let mut sk = Skeleton::default();
    for (name, parent, at) in rows {
        let p = parent.as_ref().map(|p| {
            sk.find(p)
                .unwrap_or_else(|| panic!("parent {p} of {name} not built yet"))
        });
        let offset = *at - p.map_or(Vec3::ZERO, |p| rows[p].2);
        sk.joints.push(common::joint(name, p, offset));
    }
    sk
}

fn row(name: &str, parent: Option<&str>, at: Vec3) -> (String, Option<String>, Vec3) {
    (name.to_owned(), parent.map(str::to_owned), at)
}

/// The map of `sk` in its rest pose.
fn find(sk: &Skeleton) -> HumanoidMap {
    humanoid::find(sk, &sk.rest_positions())
}

/// The joint name of `b` in `map`, or `"-"`.
fn name_of(map: &HumanoidMap, sk: &Skeleton, b: Bone) -> String {
    map.get(b)
        .map_or("-".to_owned(), |j| sk.joints[j].name.clone())
}

/// Asserts every bone of `expected` (VRM name, joint name or `-`), and that the bones not listed
/// are unmapped.
fn check(what: &str, sk: &Skeleton, map: &HumanoidMap, expected: &[(&str, &str)]) {
    for &b in Bone::ALL {
        let want = expected
            .iter()
            .find(|(n, _)| *n == b.name())
            .map_or("-", |(_, j)| *j);
        assert_eq!(name_of(map, sk, b), want, "{what}: {}", b.name());
    }
}

/// The usual body parts of [`standard`], named by a rig's convention.
#[derive(Clone, Copy, PartialEq)]
enum Part {
    Shoulder,
    UpperArm,
    LowerArm,
    Hand,
    Finger,
    UpperLeg,
    LowerLeg,
    Foot,
    Toes,
}

/// A T-pose humanoid, Y up, facing +Z, the character's left at +X (as VRM's rest pose), with
/// `spine` joints between the hips and the branch joint (the last of them), a neck and a head.
/// `side(part, left)` names the sided joints (`None` leaves the joint out; its children hang
/// from its parent). `mirror` puts the `left = true` limbs at -X instead.
fn standard(
    hips: &str,
    spine: &[&str],
    neck: &str,
    head: &str,
    side: &dyn Fn(Part, bool) -> Option<String>,
    mirror: bool,
) -> Vec<(String, Option<String>, Vec3)> {
    let mut rows = vec![row(hips, None, vec3(0.0, 1.0, 0.0))];
    let mut prev = hips.to_owned();
    for (i, s) in spine.iter().enumerate() {
        let y = 1.0 + 0.45 * (i + 1) as f32 / spine.len() as f32;
        rows.push(row(s, Some(&prev), vec3(0.0, y, 0.0)));
        prev = (*s).to_owned();
    }
    let branch = prev;
    rows.push(row(neck, Some(&branch), vec3(0.0, 1.5, 0.0)));
    rows.push(row(head, Some(neck), vec3(0.0, 1.6, 0.02)));
    for left in [true, false] {
        let x = if left != mirror { 1.0 } else { -1.0 };
        let chain = |from: &str, parts: &[(Part, Vec3)], rows: &mut Vec<_>| {
            let mut p = from.to_owned();
            for &(part, at) in parts {
                if let Some(n) = side(part, left) {
                    rows.push(row(&n, Some(&p), at));
                    p = n;
                }
            }
        };
        chain(
            &branch,
            &[
                (Part::Shoulder, vec3(0.05 * x, 1.45, 0.0)),
                (Part::UpperArm, vec3(0.18 * x, 1.45, 0.0)),
                (Part::LowerArm, vec3(0.45 * x, 1.45, 0.0)),
                (Part::Hand, vec3(0.7 * x, 1.45, 0.0)),
                (Part::Finger, vec3(0.8 * x, 1.45, 0.0)),
            ],
            &mut rows,
        );
        chain(
            hips,
            &[
                (Part::UpperLeg, vec3(0.1 * x, 0.95, 0.0)),
                (Part::LowerLeg, vec3(0.1 * x, 0.5, 0.0)),
                (Part::Foot, vec3(0.1 * x, 0.08, 0.0)),
                (Part::Toes, vec3(0.1 * x, 0.02, 0.12)),
            ],
            &mut rows,
        );
    }
    rows
}

/// The expected sided bones of a [`standard`] rig, its names mapped by `side` (the left bones
/// from the `left = true` joints unless `swapped`).
fn sided(side: &dyn Fn(Part, bool) -> Option<String>, swapped: bool) -> Vec<(String, String)> {
    let mut v = Vec::new();
    for (vrm_left, left) in [(true, !swapped), (false, swapped)] {
        let pre = if vrm_left { "left" } else { "right" };
        for (part, bone) in [
            (Part::Shoulder, "Shoulder"),
            (Part::UpperArm, "UpperArm"),
            (Part::LowerArm, "LowerArm"),
            (Part::Hand, "Hand"),
            (Part::UpperLeg, "UpperLeg"),
            (Part::LowerLeg, "LowerLeg"),
            (Part::Foot, "Foot"),
            (Part::Toes, "Toes"),
        ] {
            if let Some(n) = side(part, left) {
                v.push((format!("{pre}{bone}"), n));
            }
        }
    }
    v
}

/// Checks a [`standard`] rig: the central bones as given, the sided ones from `side`.
fn check_standard(
    what: &str,
    rows: &[(String, Option<String>, Vec3)],
    central: &[(&str, &str)],
    side: &dyn Fn(Part, bool) -> Option<String>,
    swapped: bool,
) {
    let sk = build(rows);
    let map = find(&sk);
    let sided = sided(side, swapped);
    let mut expected: Vec<(&str, &str)> = central.to_vec();
    expected.extend(sided.iter().map(|(b, j)| (b.as_str(), j.as_str())));
    check(what, &sk, &map, &expected);
    assert_eq!(humanoid::require(&map, &sk), Ok(()), "{what}");
}

/// cgspeed/Rokoko/Mixamo part names (`LeftArm`, `LeftForeArm`, `LeftUpLeg`).
fn cgspeed_part(p: Part) -> &'static str {
    match p {
        Part::Shoulder => "Shoulder",
        Part::UpperArm => "Arm",
        Part::LowerArm => "ForeArm",
        Part::Hand => "Hand",
        Part::Finger => "HandIndex1",
        Part::UpperLeg => "UpLeg",
        Part::LowerLeg => "Leg",
        Part::Foot => "Foot",
        Part::Toes => "ToeBase",
    }
}

#[test]
fn mixamo_names_with_their_namespace_and_without_its_colon() {
    for ns in ["mixamorig:", "mixamorig"] {
        let side = move |p: Part, left: bool| {
            Some(format!(
                "{ns}{}{}",
                if left { "Left" } else { "Right" },
                cgspeed_part(p)
            ))
        };
        let n = |s: &str| format!("{ns}{s}");
        let (h, s0, s1, s2, ne, he) = (
            n("Hips"),
            n("Spine"),
            n("Spine1"),
            n("Spine2"),
            n("Neck"),
            n("Head"),
        );
        let rows = standard(&h, &[&s0, &s1, &s2], &ne, &he, &side, false);
        check_standard(
            ns,
            &rows,
            &[
                ("hips", &h),
                ("spine", &s0),
                ("chest", &s1),
                ("upperChest", &s2),
                ("neck", &ne),
                ("head", &he),
            ],
            &side,
            false,
        );
    }
}

#[test]
fn unity_and_vrm_names() {
    for vrm in [false, true] {
        let cap = move |s: &str| -> String {
            if vrm {
                let mut c = s.chars();
                c.next()
                    .map(|f| f.to_lowercase().chain(c).collect())
                    .unwrap_or_default()
            } else {
                s.to_owned()
            }
        };
        let side = move |p: Part, left: bool| {
            let part = match p {
                Part::Shoulder => "Shoulder",
                Part::UpperArm => "UpperArm",
                Part::LowerArm => "LowerArm",
                Part::Hand => "Hand",
                Part::Finger => "IndexProximal",
                Part::UpperLeg => "UpperLeg",
                Part::LowerLeg => "LowerLeg",
                Part::Foot => "Foot",
                Part::Toes => "Toes",
            };
            Some(cap(&format!(
                "{}{part}",
                if left { "Left" } else { "Right" }
            )))
        };
        let names: Vec<String> = ["Hips", "Spine", "Chest", "UpperChest", "Neck", "Head"]
            .iter()
            .map(|s| cap(s))
            .collect();
        let rows = standard(
            &names[0],
            &[&names[1], &names[2], &names[3]],
            &names[4],
            &names[5],
            &side,
            false,
        );
        let central: Vec<(&str, &str)> = ["hips", "spine", "chest", "upperChest", "neck", "head"]
            .iter()
            .zip(&names)
            .map(|(b, j)| (*b, j.as_str()))
            .collect();
        check_standard(
            if vrm { "vrm" } else { "unity" },
            &rows,
            &central,
            &side,
            false,
        );
    }
}

#[test]
fn daz_names_shldr_is_the_upper_arm() {
    let side = |p: Part, left: bool| {
        let part = match p {
            Part::Shoulder => "Collar",
            Part::UpperArm => "Shldr",
            Part::LowerArm => "ForeArm",
            Part::Hand => "Hand",
            Part::Finger => "Index1",
            Part::UpperLeg => "Thigh",
            Part::LowerLeg => "Shin",
            Part::Foot => "Foot",
            Part::Toes => "Toe",
        };
        Some(format!("{}{part}", if left { "l" } else { "r" }))
    };
    let rows = standard("hip", &["abdomen", "chest"], "neck", "head", &side, false);
    check_standard(
        "daz",
        &rows,
        &[
            ("hips", "hip"),
            ("spine", "abdomen"),
            ("chest", "chest"),
            ("neck", "neck"),
            ("head", "head"),
        ],
        &side,
        false,
    );
}

/// The anatomical names (`LeftCollar`, `LeftShoulder` = upper arm, `LeftElbow`, `LeftWrist`,
/// `LeftHip`, `LeftKnee`, `LeftAnkle`) against the cgspeed ones (`LeftShoulder` = clavicle):
/// the same word, two bones, told apart by the chain.
#[test]
fn left_shoulder_is_the_clavicle_or_the_upper_arm_by_the_chain() {
    let anatomical = |p: Part, left: bool| {
        let part = match p {
            Part::Shoulder => "Collar",
            Part::UpperArm => "Shoulder",
            Part::LowerArm => "Elbow",
            Part::Hand => "Wrist",
            Part::Finger => "Fingers",
            Part::UpperLeg => "Hip",
            Part::LowerLeg => "Knee",
            Part::Foot => "Ankle",
            Part::Toes => "Toe",
        };
        Some(format!("{}{part}", if left { "Left" } else { "Right" }))
    };
    let rows = standard(
        "Hips",
        &["Chest", "Chest2"],
        "Neck",
        "Head",
        &anatomical,
        false,
    );
    let central = [
        ("hips", "Hips"),
        ("spine", "Chest"),
        ("chest", "Chest2"),
        ("neck", "Neck"),
        ("head", "Head"),
    ];
    check_standard("anatomical", &rows, &central, &anatomical, false);
    let cgspeed = |p: Part, left: bool| {
        Some(format!(
            "{}{}",
            if left { "Left" } else { "Right" },
            cgspeed_part(p)
        ))
    };
    let rows = standard(
        "Hips",
        &["Chest", "Chest2"],
        "Neck",
        "Head",
        &cgspeed,
        false,
    );
    check_standard("cgspeed", &rows, &central, &cgspeed, false);
}

#[test]
fn biped_names_the_pelvis_above_the_spine_that_carries_the_thighs() {
    // 3ds Max Biped: Bip01 (the root) > Pelvis > Spine, and the thighs hang from the Spine;
    // the clavicles and the head from the Neck.
    let y = |v: f32| vec3(0.0, v, 0.0);
    let mut rows = vec![
        row("Bip01", None, y(1.0)),
        row("Bip01 Pelvis", Some("Bip01"), y(1.0)),
        row("Bip01 Spine", Some("Bip01 Pelvis"), y(1.02)),
        row("Bip01 Spine1", Some("Bip01 Spine"), y(1.2)),
        row("Bip01 Spine2", Some("Bip01 Spine1"), y(1.35)),
        row("Bip01 Neck", Some("Bip01 Spine2"), y(1.45)),
        row("Bip01 Head", Some("Bip01 Neck"), y(1.55)),
    ];
    for (s, x) in [("L", 1.0), ("R", -1.0)] {
        let n = |p: &str| format!("Bip01 {s} {p}");
        let arm = [
            ("Clavicle", 0.05),
            ("UpperArm", 0.18),
            ("Forearm", 0.45),
            ("Hand", 0.7),
            ("Finger0", 0.8),
        ];
        let mut p = "Bip01 Neck".to_owned();
        for (part, ax) in arm {
            rows.push(row(&n(part), Some(&p), vec3(ax * x, 1.45, 0.0)));
            p = n(part);
        }
        let leg = [
            ("Thigh", vec3(0.1 * x, 0.95, 0.0)),
            ("Calf", vec3(0.1 * x, 0.5, 0.0)),
            ("Foot", vec3(0.1 * x, 0.08, 0.0)),
            ("Toe0", vec3(0.1 * x, 0.02, 0.12)),
        ];
        let mut p = "Bip01 Spine".to_owned();
        for (part, at) in leg {
            rows.push(row(&n(part), Some(&p), at));
            p = n(part);
        }
    }
    let sk = build(&rows);
    let map = find(&sk);
    let mut expected = vec![
        ("hips", "Bip01 Pelvis".to_owned()),
        ("spine", "Bip01 Spine".to_owned()),
        ("chest", "Bip01 Spine1".to_owned()),
        ("upperChest", "Bip01 Spine2".to_owned()),
        ("neck", "Bip01 Neck".to_owned()),
        ("head", "Bip01 Head".to_owned()),
    ];
    for (pre, s) in [("left", "L"), ("right", "R")] {
        for (b, part) in [
            ("Shoulder", "Clavicle"),
            ("UpperArm", "UpperArm"),
            ("LowerArm", "Forearm"),
            ("Hand", "Hand"),
            ("UpperLeg", "Thigh"),
            ("LowerLeg", "Calf"),
            ("Foot", "Foot"),
            ("Toes", "Toe0"),
        ] {
            let bone: &'static str = Bone::ALL
                .iter()
                .find(|x| x.name() == format!("{pre}{b}"))
                .expect("bone")
                .name();
            expected.push((bone, format!("Bip01 {s} {part}")));
        }
    }
    let expected: Vec<(&str, &str)> = expected.iter().map(|(b, j)| (*b, j.as_str())).collect();
    check("biped", &sk, &map, &expected);
}

/// Rigify's deform bones: `DEF-` prefixes, `.L` suffixes, twist segments `upper_arm.L.001`
/// (unmapped: the first segment is the bone), breasts on the upper chest.
#[test]
fn rigify_deform_names_with_twist_segments() {
    let y = |v: f32| vec3(0.0, v, 0.0);
    let mut rows = vec![row("DEF-spine", None, y(1.0))];
    let spine = [
        ("DEF-spine.001", 1.1),
        ("DEF-spine.002", 1.25),
        ("DEF-spine.003", 1.4),
        ("DEF-spine.004", 1.5),
        ("DEF-spine.005", 1.55),
        ("DEF-spine.006", 1.6),
    ];
    let mut p = "DEF-spine".to_owned();
    for (n, h) in spine {
        rows.push(row(n, Some(&p), y(h)));
        p = n.to_owned();
    }
    for (s, x) in [("L", 1.0), ("R", -1.0)] {
        let n = |p: &str| format!("DEF-{p}.{s}");
        rows.push(row(
            &n("breast"),
            Some("DEF-spine.003"),
            vec3(0.1 * x, 1.3, 0.1),
        ));
        let arm = [
            ("shoulder", 0.05),
            ("upper_arm", 0.18),
            ("upper_arm.L.001", 0.3),
            ("forearm", 0.45),
            ("forearm.L.001", 0.6),
            ("hand", 0.7),
            ("f_index.01", 0.8),
        ];
        let mut p = "DEF-spine.003".to_owned();
        for (part, ax) in arm {
            let name = if part.ends_with(".001") {
                format!("DEF-{}.{s}.001", &part[..part.len() - 6])
            } else {
                n(part)
            };
            rows.push(row(&name, Some(&p), vec3(ax * x, 1.45, 0.0)));
            p = name;
        }
        let leg = [
            ("thigh", vec3(0.1 * x, 0.95, 0.0)),
            ("thigh.001", vec3(0.1 * x, 0.7, 0.0)),
            ("shin", vec3(0.1 * x, 0.5, 0.0)),
            ("shin.001", vec3(0.1 * x, 0.3, 0.0)),
            ("foot", vec3(0.1 * x, 0.08, 0.0)),
            ("toe", vec3(0.1 * x, 0.02, 0.12)),
        ];
        let mut p = "DEF-spine".to_owned();
        for (part, at) in leg {
            let name = match part.strip_suffix(".001") {
                Some(b) => format!("DEF-{b}.{s}.001"),
                None => n(part),
            };
            rows.push(row(&name, Some(&p), at));
            p = name;
        }
    }
    let sk = build(&rows);
    let map = find(&sk);
    check(
        "rigify",
        &sk,
        &map,
        &[
            ("hips", "DEF-spine"),
            ("spine", "DEF-spine.001"),
            ("chest", "DEF-spine.002"),
            ("upperChest", "DEF-spine.003"),
            ("neck", "DEF-spine.004"),
            ("head", "DEF-spine.006"),
            ("leftShoulder", "DEF-shoulder.L"),
            ("leftUpperArm", "DEF-upper_arm.L"),
            ("leftLowerArm", "DEF-forearm.L"),
            ("leftHand", "DEF-hand.L"),
            ("rightShoulder", "DEF-shoulder.R"),
            ("rightUpperArm", "DEF-upper_arm.R"),
            ("rightLowerArm", "DEF-forearm.R"),
            ("rightHand", "DEF-hand.R"),
            ("leftUpperLeg", "DEF-thigh.L"),
            ("leftLowerLeg", "DEF-shin.L"),
            ("leftFoot", "DEF-foot.L"),
            ("leftToes", "DEF-toe.L"),
            ("rightUpperLeg", "DEF-thigh.R"),
            ("rightLowerLeg", "DEF-shin.R"),
            ("rightFoot", "DEF-foot.R"),
            ("rightToes", "DEF-toe.R"),
        ],
    );
}

/// The Godot male base mesh's joints, names, parents and rest positions as its glb gives them
/// (world positions rounded to 0.01): `spine` is the hips, with the tiny `pelvis.L/R` beside the
/// thighs; `spine.005` is the head. It is in an A-pose (the arms hang about 57° down), Y up,
/// facing +X, so its left is at -Z: only the toes say which way it faces.
#[test]
fn godot_base_mesh_names() {
    #[rustfmt::skip]
    const CENTRAL: &[(&str, Option<&str>, [f32; 3])] = &[
        ("spine", None, [0.01, -0.08, 0.0]),
        ("spine.001", Some("spine"), [0.03, 0.07, 0.0]),
        ("spine.002", Some("spine.001"), [0.04, 0.29, 0.0]),
        ("spine.003", Some("spine.002"), [0.03, 0.47, 0.0]),
        ("spine.004", Some("spine.003"), [-0.01, 0.65, 0.0]),
        ("spine.005", Some("spine.004"), [-0.01, 0.71, 0.0]),
    ];
    // The left side; the right one is its mirror in z.
    #[rustfmt::skip]
    const LEFT: &[(&str, &str, [f32; 3])] = &[
        ("shoulder", "spine.003", [0.09, 0.61, -0.02]),
        ("upper_arm", "shoulder", [-0.03, 0.58, -0.2]),
        ("forearm", "upper_arm", [-0.01, 0.31, -0.37]),
        ("hand", "forearm", [0.03, 0.12, -0.51]),
        ("f_index.01", "hand", [0.07, 0.02, -0.57]),
        ("f_index.02", "f_index.01", [0.08, -0.02, -0.57]),
        ("f_index.03", "f_index.02", [0.08, -0.05, -0.57]),
        ("thumb.01", "hand", [0.06, 0.08, -0.51]),
        ("thumb.02", "thumb.01", [0.08, 0.04, -0.51]),
        ("thumb.03", "thumb.02", [0.09, 0.01, -0.51]),
        ("f_middle.01", "hand", [0.05, 0.02, -0.57]),
        ("f_middle.02", "f_middle.01", [0.06, -0.03, -0.58]),
        ("f_middle.03", "f_middle.02", [0.06, -0.06, -0.57]),
        ("f_ring.01", "hand", [0.03, 0.02, -0.57]),
        ("f_ring.02", "f_ring.01", [0.03, -0.03, -0.57]),
        ("f_ring.03", "f_ring.02", [0.03, -0.06, -0.57]),
        ("f_pinky.01", "hand", [0.0, 0.01, -0.57]),
        ("f_pinky.02", "f_pinky.01", [0.0, -0.01, -0.56]),
        ("f_pinky.03", "f_pinky.02", [0.0, -0.03, -0.56]),
        ("pelvis", "spine", [0.01, -0.08, 0.0]),
        ("thigh", "spine", [0.02, -0.02, -0.1]),
        ("shin", "thigh", [0.0, -0.41, -0.09]),
        ("foot", "shin", [-0.02, -0.91, -0.07]),
        ("toe", "foot", [0.09, -0.98, -0.07]),
        ("heel.02", "foot", [-0.05, -1.0, -0.03]),
    ];
    let mut rows: Vec<_> = CENTRAL
        .iter()
        .map(|&(n, p, a)| row(n, p, Vec3::from(a)))
        .collect();
    for (s, zs) in [("L", 1.0f32), ("R", -1.0)] {
        for &(n, p, [x, y, z]) in LEFT {
            let p = if p.starts_with("spine") {
                p.to_owned()
            } else {
                format!("{p}.{s}")
            };
            rows.push(row(&format!("{n}.{s}"), Some(&p), vec3(x, y, z * zs)));
        }
    }
    let sk = build(&rows);
    let map = find(&sk);
    let mut expected = vec![
        ("hips", "spine".to_owned()),
        ("spine", "spine.001".to_owned()),
        ("chest", "spine.002".to_owned()),
        ("upperChest", "spine.003".to_owned()),
        ("neck", "spine.004".to_owned()),
        ("head", "spine.005".to_owned()),
    ];
    for (pre, s) in [("left", "L"), ("right", "R")] {
        for (b, part) in [
            ("Shoulder", "shoulder"),
            ("UpperArm", "upper_arm"),
            ("LowerArm", "forearm"),
            ("Hand", "hand"),
            ("UpperLeg", "thigh"),
            ("LowerLeg", "shin"),
            ("Foot", "foot"),
            ("Toes", "toe"),
        ] {
            let bone = Bone::from_name(&format!("{pre}{b}")).expect("bone").name();
            expected.push((bone, format!("{part}.{s}")));
        }
    }
    let expected: Vec<(&str, &str)> = expected.iter().map(|(b, j)| (*b, j.as_str())).collect();
    check("godot", &sk, &map, &expected);
    // Its names also say left = -Z; named the other way round, the toes still decide.
    let swapped: Vec<_> = rows
        .iter()
        .map(|(n, p, a)| {
            let flip = |n: &str| {
                n.replace(".L", ".tmp")
                    .replace(".R", ".L")
                    .replace(".tmp", ".R")
            };
            (flip(n), p.as_deref().map(flip), *a)
        })
        .collect();
    let sk2 = build(&swapped);
    let map2 = find(&sk2);
    for &(b, _) in &expected {
        let b = Bone::from_name(b).expect("bone");
        assert_eq!(map2.get(b), map.get(b), "swapped godot: {}", b.name());
    }
}

/// MakeHuman's default (hm08) rig, Z up and in an A-pose: `root` is the hips, the legs hang from
/// `pelvis.L/R`, twist joints (`upperarm02.L`, `lowerleg02.L`) and `shoulder01.L` sit in the
/// chains, `breast.L/R` on `spine02`, five toes per foot. Names and parents as in
/// `default.mhskel`; positions rounded from `fight02.bvh`'s rest pose.
#[test]
fn makehuman_default_rig_with_twists_and_an_a_pose() {
    let z = |v: f32| vec3(0.0, 0.0, v);
    let mut rows = vec![
        row("root", None, z(0.63)),
        row("spine05", Some("root"), z(0.67)),
        row("spine04", Some("spine05"), z(1.48)),
        row("spine03", Some("spine04"), z(2.15)),
        row("spine02", Some("spine03"), z(2.91)),
        row("spine01", Some("spine02"), z(4.37)),
        row("neck01", Some("spine01"), z(6.13)),
        row("neck02", Some("neck01"), z(6.47)),
        row("neck03", Some("neck02"), z(6.86)),
        row("head", Some("neck03"), z(7.24)),
        row("jaw", Some("head"), vec3(0.0, -0.8, 6.9)),
        row("eye.L", Some("head"), vec3(0.3, -1.0, 7.6)),
    ];
    for (s, x) in [("L", 1.0f32), ("R", -1.0)] {
        let n = |p: &str| format!("{p}.{s}");
        let chain = |parent: &str, parts: &[(&str, Vec3)], rows: &mut Vec<_>| {
            let mut p = parent.to_owned();
            for &(part, at) in parts {
                rows.push(row(&n(part), Some(&p), at));
                p = n(part);
            }
        };
        // As in the file: the breast joints sit where spine01 does (their End Sites stick out).
        chain("spine02", &[("breast", z(4.37))], &mut rows);
        chain(
            "spine01",
            &[
                ("clavicle", vec3(0.23 * x, -0.24, 5.41)),
                ("shoulder01", vec3(1.0 * x, -0.24, 5.58)),
                ("upperarm01", vec3(1.72 * x, -0.21, 5.19)),
                ("upperarm02", vec3(2.17 * x, -0.19, 4.69)),
                ("lowerarm01", vec3(3.34 * x, -0.22, 3.36)),
                ("lowerarm02", vec3(3.95 * x, -1.03, 2.75)),
                ("wrist", vec3(4.56 * x, -1.84, 2.13)),
                ("finger3-1", vec3(5.0 * x, -2.1, 1.6)),
                ("finger3-2", vec3(5.2 * x, -2.2, 1.3)),
            ],
            &mut rows,
        );
        chain(
            "root",
            &[
                ("pelvis", vec3(0.0, -0.15, 0.67)),
                ("upperleg01", vec3(1.03 * x, -0.07, 0.59)),
                ("upperleg02", vec3(1.04 * x, -0.32, -0.2)),
                ("lowerleg01", vec3(1.44 * x, -0.39, -3.4)),
                ("lowerleg02", vec3(1.63 * x, -0.32, -5.44)),
                ("foot", vec3(1.81 * x, -0.24, -7.48)),
            ],
            &mut rows,
        );
        // Toes listed little toe first, as `default.mhskel`'s order is not the toes' own.
        for t in (1..=5).rev() {
            let at = vec3((1.56 + 0.1 * (t as f32 - 1.0)) * x, -1.58, -8.03);
            rows.push(row(&n(&format!("toe{t}-1")), Some(&n("foot")), at));
        }
    }
    let sk = build(&rows);
    let map = find(&sk);
    let mut expected = vec![
        ("hips", "root".to_owned()),
        ("spine", "spine05".to_owned()),
        ("chest", "spine02".to_owned()),
        ("upperChest", "spine01".to_owned()),
        ("neck", "neck01".to_owned()),
        ("head", "head".to_owned()),
    ];
    for (pre, s) in [("left", "L"), ("right", "R")] {
        for (b, part) in [
            ("Shoulder", "clavicle"),
            ("UpperArm", "upperarm01"),
            ("LowerArm", "lowerarm01"),
            ("Hand", "wrist"),
            ("UpperLeg", "upperleg01"),
            ("LowerLeg", "lowerleg01"),
            ("Foot", "foot"),
            ("Toes", "toe1-1"),
        ] {
            let bone = Bone::from_name(&format!("{pre}{b}")).expect("bone").name();
            expected.push((bone, format!("{part}.{s}")));
        }
    }
    let expected: Vec<(&str, &str)> = expected.iter().map(|(b, j)| (*b, j.as_str())).collect();
    check("hm08", &sk, &map, &expected);
}

/// MakeHuman II's mh2bot rig: a handle `root` above `lowerbody` (the hips), whose children are
/// `upperbody` and the legs; Z up. Names and parents as in its `default.mhskel`.
#[test]
fn mh2bot_rig_with_a_handle_root() {
    let mut rows = vec![
        row("root", None, vec3(0.02, 1.78, -1.78)),
        row("lowerbody", Some("root"), vec3(0.02, 0.15, -1.78)),
        row("upperbody", Some("lowerbody"), vec3(0.02, 0.15, -0.03)),
        row("neck", Some("upperbody"), vec3(0.02, 0.15, 3.23)),
        row("head", Some("neck"), vec3(0.02, 0.15, 4.98)),
    ];
    for (s, x) in [("L", 1.0f32), ("R", -1.0)] {
        let n = |p: &str| format!("{p}.{s}");
        for (part, parent, at) in [
            ("shoulder", "upperbody", vec3(0.02, 0.15, 3.23)),
            ("upperarm", "shoulder", vec3(3.5 * x, 0.15, 3.23)),
            ("forearm", "upperarm", vec3(3.5 * x, 0.15, 1.33)),
            ("hand", "forearm", vec3(3.5 * x, 0.15, -0.84)),
            ("index1", "hand", vec3(3.5 * x, 0.15, -1.5)),
            ("upperleg", "lowerbody", vec3(0.97 * x, 0.15, -2.46)),
            ("lowerleg", "upperleg", vec3(0.97 * x, 0.15, -4.65)),
            ("foot", "lowerleg", vec3(0.97 * x, 0.15, -8.36)),
            ("toe1.1", "foot", vec3(0.97 * x, -1.09, -8.37)),
        ] {
            let p = if parent.ends_with("body") {
                parent.to_owned()
            } else {
                n(parent)
            };
            rows.push(row(&n(part), Some(&p), at));
        }
    }
    let sk = build(&rows);
    let map = find(&sk);
    let mut expected = vec![
        ("hips", "lowerbody".to_owned()),
        ("spine", "upperbody".to_owned()),
        ("neck", "neck".to_owned()),
        ("head", "head".to_owned()),
    ];
    for (pre, s) in [("left", "L"), ("right", "R")] {
        for (b, part) in [
            ("Shoulder", "shoulder"),
            ("UpperArm", "upperarm"),
            ("LowerArm", "forearm"),
            ("Hand", "hand"),
            ("UpperLeg", "upperleg"),
            ("LowerLeg", "lowerleg"),
            ("Foot", "foot"),
            ("Toes", "toe1.1"),
        ] {
            let bone = Bone::from_name(&format!("{pre}{b}")).expect("bone").name();
            expected.push((bone, format!("{part}.{s}")));
        }
    }
    let expected: Vec<(&str, &str)> = expected.iter().map(|(b, j)| (*b, j.as_str())).collect();
    check("mh2bot", &sk, &map, &expected);
}

/// A cgspeed rig with left and right swapped in the names: the joints called `Left*` are on the
/// character's right (the toes say which way it faces). Position decides: the limbs on the
/// character's left are the left bones, so a retargeted motion is not mirrored. Without toes,
/// nothing but the names tells the sides, and they are followed.
#[test]
fn names_that_lie_about_sides_lose_to_positions_when_the_feet_say_forward() {
    let cg = |p: Part, left: bool| {
        Some(format!(
            "{}{}",
            if left { "Left" } else { "Right" },
            cgspeed_part(p)
        ))
    };
    let central = [
        ("hips", "Hips"),
        ("spine", "Spine"),
        ("chest", "Spine1"),
        ("neck", "Neck"),
        ("head", "Head"),
    ];
    let rows = standard("Hips", &["Spine", "Spine1"], "Neck", "Head", &cg, true);
    check_standard("lying, toes", &rows, &central, &cg, true);

    let no_toes = |p: Part, left: bool| (p != Part::Toes).then(|| cg(p, left)).flatten();
    let rows = standard("Hips", &["Spine", "Spine1"], "Neck", "Head", &no_toes, true);
    check_standard("lying, no toes", &rows, &central, &no_toes, false);
}

/// Facing -Z, the character's left is at -X: the sides follow the figure, not the axis.
#[test]
fn a_figure_facing_minus_z_has_its_left_at_minus_x() {
    let cg = |p: Part, left: bool| {
        Some(format!(
            "{}{}",
            if left { "Left" } else { "Right" },
            cgspeed_part(p)
        ))
    };
    let mut rows = standard("Hips", &["Spine", "Spine1"], "Neck", "Head", &cg, false);
    // Turn the figure half round about Y: x and z change sign.
    for r in &mut rows {
        r.2 = vec3(-r.2.x, r.2.y, -r.2.z);
    }
    let central = [
        ("hips", "Hips"),
        ("spine", "Spine"),
        ("chest", "Spine1"),
        ("neck", "Neck"),
        ("head", "Head"),
    ];
    check_standard("facing -z", &rows, &central, &cg, false);
}

/// Names nobody knows: the structure alone (the two longest segments of each limb).
#[test]
fn an_unknown_rig_is_mapped_by_its_shape() {
    let side = |p: Part, left: bool| Some(format!("j{}{}", p as u8, if left { "a" } else { "b" }));
    let rows = standard(
        "j_h",
        &["j_s1", "j_s2", "j_s3"],
        "j_n",
        "j_hd",
        &side,
        false,
    );
    check_standard(
        "unknown",
        &rows,
        &[
            ("hips", "j_h"),
            ("spine", "j_s1"),
            ("chest", "j_s2"),
            ("upperChest", "j_s3"),
            ("neck", "j_n"),
            ("head", "j_hd"),
        ],
        &side,
        false,
    );
}

/// No hands, but fingers on the forearms: a finger is never taken for the hand, and `require`
/// says in one line what is missing and names `--map`.
#[test]
fn missing_hands_are_named_in_one_line() {
    let side = |p: Part, left: bool| {
        (p != Part::Hand)
            .then(|| format!("{}{}", if left { "Left" } else { "Right" }, cgspeed_part(p)))
    };
    let sk = build(&standard(
        "Hips",
        &["Spine", "Spine1"],
        "Neck",
        "Head",
        &side,
        false,
    ));
    let map = find(&sk);
    assert_eq!(map.get(Bone::LeftHand), None);
    assert_eq!(map.get(Bone::RightHand), None);
    assert_eq!(name_of(&map, &sk, Bone::LeftLowerArm), "LeftForeArm");
    assert_eq!(map.missing_required(), [Bone::LeftHand, Bone::RightHand]);
    let err = humanoid::require(&map, &sk).expect_err("no hands");
    assert!(!err.contains('\n'), "{err}");
    assert!(
        err.starts_with("no humanoid skeleton: missing leftHand, rightHand (joints named Hips, "),
        "{err}"
    );
    assert!(
        err.ends_with("more); give a map of its humanoid bones"),
        "{err}"
    );
}

/// Not a figure at all (one chain): the names alone, and `require` lists the rest.
#[test]
fn a_chain_is_read_by_names_alone() {
    let y = |v: f32| vec3(0.0, v, 0.0);
    let sk = build(&[
        row("Hips", None, y(0.0)),
        row("Spine", Some("Hips"), y(1.0)),
        row("Head", Some("Spine"), y(2.0)),
    ]);
    let map = find(&sk);
    check(
        "chain",
        &sk,
        &map,
        &[("hips", "Hips"), ("spine", "Spine"), ("head", "Head")],
    );
    let err = humanoid::require(&map, &sk).expect_err("no limbs");
    assert!(err.contains("missing leftUpperLeg, leftLowerLeg"), "{err}");
    assert!(err.contains("(joints named Hips, Spine, Head)"), "{err}");
    // An empty skeleton and mismatched positions do not panic.
    let empty = Skeleton::default();
    assert_eq!(humanoid::find(&empty, &[]).bones().count(), 0);
    assert!(humanoid::require(&humanoid::find(&empty, &[]), &empty)
        .expect_err("empty")
        .contains("(joints named none)"));
    let nan = humanoid::find(&sk, &[Vec3::NAN; 3]);
    assert_eq!(nan.get(Bone::Head), sk.find("Head"));
}

#[test]
fn names_compare_case_and_separator_insensitively() {
    for (name, want) in [
        ("mixamorig:LeftArm", "leftarm"),
        ("mixamorigLeftArm", "leftarm"),
        ("DEF-upper_arm.L", "upperarml"),
        ("ORG-thigh.R", "thighr"),
        ("Bip01 L Thigh", "lthigh"),
        ("Armature|Hips", "hips"),
        ("J_Bip_L_UpperArm", "lupperarm"),
        ("Left Fore-Arm", "leftforearm"),
    ] {
        assert_eq!(humanoid::normalized(name), want, "{name}");
    }
    // Every spelling of one bone, in a skeleton each: same map.
    for arm in [
        "LEFT_UPPER_ARM",
        "left-upper-arm",
        "upper_arm.L",
        "upper_armL",
        "UpperArm_L",
        "L_UpperArm",
        "lhumerus",
        "LeftArm",
        "Left Arm",
        "upperarm.left",
    ] {
        let side = |p: Part, left: bool| {
            Some(if p == Part::UpperArm && left {
                arm.to_owned()
            } else {
                format!("{}{}", if left { "Left" } else { "Right" }, cgspeed_part(p))
            })
        };
        let sk = build(&standard(
            "Hips",
            &["Spine", "Spine1"],
            "Neck",
            "Head",
            &side,
            false,
        ));
        let map = find(&sk);
        assert_eq!(name_of(&map, &sk, Bone::LeftUpperArm), arm);
    }
}

#[test]
fn bone_names_and_parents() {
    assert_eq!(Bone::ALL.len(), 22);
    for &b in Bone::ALL {
        assert_eq!(Bone::from_name(b.name()), Some(b));
        assert_eq!(Bone::from_name(&b.name().to_uppercase()), Some(b));
        // Parents come first in ALL, and every chain ends at the hips.
        if let Some(p) = b.parent() {
            let (ib, ip) = (
                Bone::ALL.iter().position(|&x| x == b),
                Bone::ALL.iter().position(|&x| x == p),
            );
            assert!(ip < ib, "{} before {}", p.name(), b.name());
        } else {
            assert_eq!(b, Bone::Hips);
        }
    }
    assert_eq!(Bone::from_name("leftupperarm"), Some(Bone::LeftUpperArm));
    assert_eq!(Bone::from_name("tail"), None);
    assert_eq!(Bone::REQUIRED.len(), 15);
    let mut map = HumanoidMap::default();
    map.set(Bone::Hips, Some(0));
    map.set(Bone::Spine, Some(1));
    map.set(Bone::Neck, Some(2));
    assert_eq!(map.present_parent(Bone::Neck), Some(Bone::Spine));
    assert_eq!(map.bone_of(2), Some(Bone::Neck));
    assert_eq!(map.bone_of(3), None);
    map.set(Bone::Chest, Some(3));
    assert_eq!(map.present_parent(Bone::Neck), Some(Bone::Chest));
    assert_eq!(map.present_parent(Bone::LeftUpperArm), Some(Bone::Chest));
    assert_eq!(map.present_parent(Bone::LeftUpperLeg), Some(Bone::Hips));
}

/// The expected map of every shared BVH, read off each file's hierarchy and rest positions
/// (`-` = no such joint). Why some are not the obvious name:
/// - jumping jacks (Animated Drawings' CMU conversion): `LeftCollar` is the clavicle and
///   `LeftShoulder` the upper arm; `LeftWrist` is the hand (`lhand` sits at the same place below
///   it, the CMU ASF finger base); `lowerneck` starts the neck.
/// - the cgspeed walk: `LeftShoulder` is the clavicle; `LowerBack`, `Spine`, `Spine1` are spine,
///   chest, upper chest; `Neck1` between neck and head stays unmapped.
/// - `bvh_test2`: anatomical names like the jumping jacks; four `Chest*` joints.
/// - the Daz file has no toes (its feet end in End Sites) and no upper chest.
/// - the MakeHuman rigs: `root` is the hips in hm08 but a handle in mh2bot (`lowerbody` is the
///   hips there); hm08's twist joints (`upperarm02.L`, `lowerleg02.L`) and `shoulder01.L` stay
///   unmapped; the big toe `toe1-1.L` is the toes.
#[rustfmt::skip]
const REAL: &[(&str, [&str; 22])] = &[
    (
        "animateddrawings__cmu1_jumping_jacks.bvh",
        [
            "Hips", "lowerback", "Chest", "Chest2", "lowerneck", "Head", "LeftCollar",
            "LeftShoulder", "LeftElbow", "LeftWrist", "RightCollar", "RightShoulder", "RightElbow",
            "RightWrist", "LeftHip", "LeftKnee", "LeftAnkle", "LeftToe", "RightHip", "RightKnee",
            "RightAnkle", "RightToe",
        ],
    ),
    (
        "animateddrawings__fair1_dab.bvh",
        [
            "Hips", "Spine", "Spine2", "Spine3", "Neck", "Head", "LeftShoulder", "LeftArm",
            "LeftForeArm", "LeftHand", "RightShoulder", "RightArm", "RightForeArm", "RightHand",
            "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg",
            "RightFoot", "RightToeBase",
        ],
    ),
    (
        "makehuman-assets__fight02.bvh",
        [
            "root", "spine05", "spine02", "spine01", "neck01", "head", "clavicle.L", "upperarm01.L",
            "lowerarm01.L", "wrist.L", "clavicle.R", "upperarm01.R", "lowerarm01.R", "wrist.R",
            "upperleg01.L", "lowerleg01.L", "foot.L", "toe1-1.L", "upperleg01.R", "lowerleg01.R",
            "foot.R", "toe1-1.R",
        ],
    ),
    (
        "makehuman-hist__cmu_03_03_daz.bvh",
        [
            "hip", "abdomen", "chest", "-", "neck", "head", "lCollar", "lShldr", "lForeArm",
            "lHand", "rCollar", "rShldr", "rForeArm", "rHand", "lThigh", "lShin", "lFoot", "-",
            "rThigh", "rShin", "rFoot", "-",
        ],
    ),
    (
        "makehuman__face-poseunits.bvh",
        [
            "root", "spine05", "spine02", "spine01", "neck01", "head", "clavicle.L", "upperarm01.L",
            "lowerarm01.L", "wrist.L", "clavicle.R", "upperarm01.R", "lowerarm01.R", "wrist.R",
            "upperleg01.L", "lowerleg01.L", "foot.L", "toe1-1.L", "upperleg01.R", "lowerleg01.R",
            "foot.R", "toe1-1.R",
        ],
    ),
    (
        "mh2bot__greetings.bvh",
        [
            "lowerbody", "upperbody", "-", "-", "neck", "head", "shoulder.L", "upperarm.L",
            "forearm.L", "hand.L", "shoulder.R", "upperarm.R", "forearm.R", "hand.R", "upperleg.L",
            "lowerleg.L", "foot.L", "toe1.1.L", "upperleg.R", "lowerleg.R", "foot.R", "toe1.1.R",
        ],
    ),
    (
        "mh2bot__idle1.bvh",
        [
            "lowerbody", "upperbody", "-", "-", "neck", "head", "shoulder.L", "upperarm.L",
            "forearm.L", "hand.L", "shoulder.R", "upperarm.R", "forearm.R", "hand.R", "upperleg.L",
            "lowerleg.L", "foot.L", "toe1.1.L", "upperleg.R", "lowerleg.R", "foot.R", "toe1.1.R",
        ],
    ),
    (
        "pybvh__bvh_test2.bvh",
        [
            "Hips", "Chest", "Chest3", "Chest4", "Neck", "Head", "LeftCollar", "LeftShoulder",
            "LeftElbow", "LeftWrist", "RightCollar", "RightShoulder", "RightElbow", "RightWrist",
            "LeftHip", "LeftKnee", "LeftAnkle", "LeftToe", "RightHip", "RightKnee", "RightAnkle",
            "RightToe",
        ],
    ),
    (
        "pybvh__cmu_12_01_walk.bvh",
        [
            "Hips", "LowerBack", "Spine", "Spine1", "Neck", "Head", "LeftShoulder", "LeftArm",
            "LeftForeArm", "LeftHand", "RightShoulder", "RightArm", "RightForeArm", "RightHand",
            "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg",
            "RightFoot", "RightToeBase",
        ],
    ),
];

#[test]
fn every_shared_bvh_has_its_humanoid_bones() {
    let Some(assets) = common::assets("humanoid maps of the shared BVHs") else {
        return;
    };
    let files = common::asset_bvhs(&assets);
    assert!(!files.is_empty());
    for f in files {
        let file = f.file_name().expect("name").to_string_lossy().into_owned();
        let (_, want) = REAL
            .iter()
            .find(|(n, _)| *n == file)
            .unwrap_or_else(|| panic!("{file}: a new shared BVH; add its expected map to REAL"));
        let bvh = vkskin::anim::bvh::load(&f).expect("load");
        let sk = &bvh.skeleton;
        let map = humanoid::find(sk, &sk.rest_positions());
        assert_eq!(humanoid::require(&map, sk), Ok(()), "{file}");
        let expected: Vec<(&str, &str)> = Bone::ALL
            .iter()
            .zip(want)
            .map(|(b, j)| (b.name(), *j))
            .collect();
        check(&file, sk, &map, &expected);
        // describe() says the same, in Bone::ALL order.
        let d = humanoid::describe(&map, sk);
        assert_eq!(d.len(), Bone::ALL.len());
        for ((b, j), w) in d.iter().zip(want) {
            assert_eq!(j.as_deref().unwrap_or("-"), *w, "{file}: {b}");
        }
    }
}

/// CMU ASF names (`lclavicle`, `lhumerus`, `lradius`, `lwrist`, `lhand`, `lfemur`, `ltibia`):
/// the side is one glued letter. `lwrist` is the hand: the joint at the wrist, whose rotation
/// turns the hand; `lhand` below it is the ASF's finger base, not the hand.
#[test]
fn cmu_asf_names_with_a_glued_side_letter() {
    let side = |p: Part, left: bool| {
        let part = match p {
            Part::Shoulder => "clavicle",
            Part::UpperArm => "humerus",
            Part::LowerArm => "radius",
            Part::Hand => "wrist",
            Part::Finger => "hand",
            Part::UpperLeg => "femur",
            Part::LowerLeg => "tibia",
            Part::Foot => "foot",
            Part::Toes => "toes",
        };
        Some(format!("{}{part}", if left { "l" } else { "r" }))
    };
    let rows = standard(
        "root",
        &["lowerback", "upperback", "thorax"],
        "lowerneck",
        "head",
        &side,
        false,
    );
    check_standard(
        "asf",
        &rows,
        &[
            ("hips", "root"),
            ("spine", "lowerback"),
            ("chest", "upperback"),
            ("upperChest", "thorax"),
            ("neck", "lowerneck"),
            ("head", "head"),
        ],
        &side,
        false,
    );
}

/// Random trees with names from every table, zero and non-finite offsets: no panic, every mapped
/// joint exists, and no joint is two bones.
#[test]
fn random_skeletons_never_panic_nor_map_a_joint_twice() {
    const NAMES: &[&str] = &[
        "Hips",
        "hip",
        "root",
        "Spine",
        "Spine1",
        "chest",
        "Neck",
        "Head",
        "LeftShoulder",
        "RightShoulder",
        "LeftArm",
        "RightArm",
        "lShldr",
        "rForeArm",
        "LeftHand",
        "hand.R",
        "upper_arm.L",
        "thigh.R",
        "LeftUpLeg",
        "RightLeg",
        "lfoot",
        "Bip01 L Toe0",
        "LeftToeBase",
        "mixamorig:LeftForeArm",
        "DEF-shin.L",
        "x",
        "",
        "L",
        "left",
        "toe1-1.R",
        "pelvis.L",
    ];
    let mut rng = common::Rng(0x9e37_79b9_7f4a_7c15);
    for case in 0..300 {
        let n = 1 + rng.below(60);
        let mut sk = Skeleton::default();
        for i in 0..n {
            let parent = (i > 0 && rng.below(8) != 0).then(|| rng.below(i));
            let mut c = || match rng.below(12) {
                0 => 0.0,
                1 if case % 17 == 0 => f32::NAN,
                _ => rng.below(200) as f32 / 10.0 - 10.0,
            };
            let offset = vec3(c(), c(), c());
            let name = NAMES[rng.below(NAMES.len())];
            sk.joints.push(common::joint(name, parent, offset));
        }
        let map = find(&sk);
        let mut seen = std::collections::HashSet::new();
        for (b, j) in map.bones() {
            assert!(j < n, "case {case}: {} -> {j}", b.name());
            assert!(
                seen.insert(j),
                "case {case}: joint {j} is two bones: {:?}",
                humanoid::describe(&map, &sk)
            );
            assert_eq!(map.bone_of(j), Some(b));
        }
        let _ = humanoid::require(&map, &sk);
        assert_eq!(humanoid::describe(&map, &sk).len(), Bone::ALL.len());
    }
}

/// A skeleton far beyond any humanoid (a 200,000-joint chain, which the BVH parser accepts) is
/// read by names alone, at once, rather than walked branch by branch for minutes.
#[test]
fn a_huge_skeleton_is_read_by_names_in_linear_time() {
    let mut sk = Skeleton::default();
    for i in 0..200_000usize {
        let name = match i {
            0 => "Hips".to_owned(),
            7 => "Head".to_owned(),
            _ => format!("j{i}"),
        };
        sk.joints
            .push(common::joint(&name, i.checked_sub(1), vec3(0.0, 1.0, 0.0)));
    }
    let t = std::time::Instant::now();
    let map = find(&sk);
    assert_eq!(map.get(Bone::Hips), Some(0));
    assert_eq!(map.get(Bone::Head), Some(7));
    assert!(
        t.elapsed() < std::time::Duration::from_secs(20),
        "{:?}",
        t.elapsed()
    );
    // Just under the limit, the structural walk still finishes quickly.
    sk.joints.truncate(humanoid::STRUCTURE_MAX_JOINTS);
    let t = std::time::Instant::now();
    let _ = find(&sk);
    assert!(
        t.elapsed() < std::time::Duration::from_secs(20),
        "{:?}",
        t.elapsed()
    );
}

/// Anatomical names without a collar joint (`LeftShoulder, LeftElbow, LeftWrist` straight from
/// the chest): `LeftShoulder` is the upper arm, as the arm needs one and the shoulder is
/// optional. Before the required bones counted first, it became the shoulder, and the figure
/// had no upper arms.
#[test]
fn left_shoulder_without_a_collar_is_the_upper_arm() {
    let side = |p: Part, left: bool| {
        let part = match p {
            Part::Shoulder => return None,
            Part::UpperArm => "Shoulder",
            Part::LowerArm => "Elbow",
            Part::Hand => "Wrist",
            Part::Finger => "Fingers",
            Part::UpperLeg => "Hip",
            Part::LowerLeg => "Knee",
            Part::Foot => "Ankle",
            Part::Toes => "Toe",
        };
        Some(format!("{}{part}", if left { "Left" } else { "Right" }))
    };
    let rows = standard("Hips", &["Chest", "Chest2"], "Neck", "Head", &side, false);
    let central = [
        ("hips", "Hips"),
        ("spine", "Chest"),
        ("chest", "Chest2"),
        ("neck", "Neck"),
        ("head", "Head"),
    ];
    check_standard("anatomical, no collar", &rows, &central, &side, false);
}

/// Both legs under one `Pelvis` joint beside the spine: the hips are still where legs and spine
/// meet (`Hips`), the legs are split at the pelvis, and the pelvis itself is no bone.
#[test]
fn legs_under_one_pelvis_joint() {
    let cg = |p: Part, left: bool| {
        Some(format!(
            "{}{}",
            if left { "Left" } else { "Right" },
            cgspeed_part(p)
        ))
    };
    let mut rows = standard("Hips", &["Spine", "Spine1"], "Neck", "Head", &cg, false);
    rows.insert(1, row("Pelvis", Some("Hips"), vec3(0.0, 0.98, 0.0)));
    for r in &mut rows {
        if r.0.ends_with("UpLeg") {
            r.1 = Some("Pelvis".to_owned());
        }
    }
    let central = [
        ("hips", "Hips"),
        ("spine", "Spine"),
        ("chest", "Spine1"),
        ("neck", "Neck"),
        ("head", "Head"),
    ];
    check_standard("pelvis", &rows, &central, &cg, false);
}
