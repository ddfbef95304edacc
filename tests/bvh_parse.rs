//! The BVH parser on small inline files: layouts real exporters write, hand-worked poses, and one
//! test per error kind that asserts where the error is reported.

use glam::{Mat4, Vec3};
use vkskin::anim::{bvh, Channel, Clip, TranslationMode, TranslationRule, Wrap};

fn parse(text: &str) -> bvh::Bvh {
    bvh::parse(text.as_bytes(), "t.bvh").unwrap_or_else(|e| panic!("{e}"))
}

fn clip(text: &str) -> Clip {
    Clip::new(parse(text), TranslationMode::Auto)
}

fn err(text: &[u8]) -> bvh::BvhError {
    match bvh::parse(text, "walk.bvh") {
        Ok(_) => panic!("expected an error for {:?}", String::from_utf8_lossy(text)),
        Err(e) => e,
    }
}

/// Asserts the error's line and that its message contains `needle`.
fn assert_err(text: &str, line: usize, needle: &str) {
    let e = err(text.as_bytes());
    assert_eq!(e.line, line, "line of: {e}");
    assert!(
        e.to_string().contains(needle),
        "message \"{e}\" lacks \"{needle}\""
    );
    assert!(
        e.to_string().starts_with(&format!("walk.bvh:{line}:")),
        "{e}"
    );
}

fn close(a: Vec3, b: Vec3) {
    assert!((a - b).length() < 1e-5, "{a} != {b}");
}

const ARM: &str = "HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Elbow
  {
    OFFSET 0 1 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 1 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
0 0 0 0 0 0 0 0 0
1 2 3 90 0 0 0 0 90
";

#[test]
fn a_plain_file_parses_into_a_flat_skeleton() {
    let b = parse(ARM);
    let s = &b.skeleton;
    assert_eq!(s.len(), 2);
    assert_eq!(s.joints[0].name, "Hips");
    assert_eq!(s.joints[1].parent, Some(0));
    assert_eq!(s.joints[1].channel_start, 6);
    assert_eq!(s.joints[1].line, 6);
    assert_eq!(s.joints[1].channels[0], Channel::Zrotation);
    assert_eq!(s.end_sites.len(), 1);
    assert_eq!(s.end_sites[0].parent, 1);
    assert_eq!(b.motion.frame_count, 2);
    assert_eq!(b.motion.row(1)[3], 90.0);
    assert!(b.warnings.is_empty(), "{:?}", b.warnings);
}

#[test]
fn rest_pose_is_every_joint_at_its_offset() {
    let c = clip(ARM);
    let rest = c.skeleton.rest_positions();
    close(rest[0], Vec3::ZERO);
    close(rest[1], Vec3::new(0.0, 1.0, 0.0));
    let world = c.skeleton.rest_world();
    close(
        c.skeleton.end_site_positions(&world)[0],
        Vec3::new(0.0, 2.0, 0.0),
    );
}

#[test]
fn hand_worked_pose() {
    // Frame 1: root moved by (1,2,3) (OFFSET is zero, so add and replace agree) and turned
    // 90° about Z, which takes +Y to -X: the elbow, 1 up, lands 1 to the -X side. The elbow's
    // own 90° about Y turns its +Y bone about +Y, leaving it pointing along -X as well.
    let c = clip(ARM);
    let p = c.positions_at_frame(1);
    close(p[0], Vec3::new(1.0, 2.0, 3.0));
    close(p[1], Vec3::new(0.0, 2.0, 3.0));
    let mut world = Vec::new();
    c.world_at_frame(1, &mut world);
    close(
        c.skeleton.end_site_positions(&world)[0],
        Vec3::new(-1.0, 2.0, 3.0),
    );
}

/// One root with the three rotations in `order`, a child one unit along +Y.
fn rig(order: [&str; 3], values: [f32; 3]) -> Clip {
    let text = format!(
        "HIERARCHY\nROOT R\n{{\nOFFSET 0 0 0\nCHANNELS 3 {}rotation {}rotation {}rotation\nJOINT C\n{{\nOFFSET 0 1 0\nEnd Site\n{{\nOFFSET 0 1 0\n}}\n}}\n}}\nMOTION\nFrames: 1\nFrame Time: 1\n{} {} {}\n",
        order[0], order[1], order[2], values[0], values[1], values[2]
    );
    clip(&text)
}

fn axis_matrix(axis: &str, degrees: f32) -> Mat4 {
    let (s, c) = degrees.to_radians().sin_cos();
    // Right-handed rotations written out by hand, column-major.
    match axis {
        "X" => {
            Mat4::from_cols_array(&[1., 0., 0., 0., 0., c, s, 0., 0., -s, c, 0., 0., 0., 0., 1.])
        }
        "Y" => {
            Mat4::from_cols_array(&[c, 0., -s, 0., 0., 1., 0., 0., s, 0., c, 0., 0., 0., 0., 1.])
        }
        _ => Mat4::from_cols_array(&[c, s, 0., 0., -s, c, 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.]),
    }
}

#[test]
fn rotation_orders_compose_in_the_order_listed() {
    // Hand-worked: Z then X, both 90°: Rz·Rx·(0,1,0) = Rz·(0,0,1) = (0,0,1).
    // X then Z: Rx·Rz·(0,1,0) = Rx·(-1,0,0) = (-1,0,0).
    let zx = rig(["Z", "X", "Y"], [90.0, 90.0, 0.0]);
    close(zx.positions_at_frame(0)[1], Vec3::new(0.0, 0.0, 1.0));
    let xz = rig(["X", "Z", "Y"], [90.0, 90.0, 0.0]);
    close(xz.positions_at_frame(0)[1], Vec3::new(-1.0, 0.0, 0.0));

    // Every one of the six orders against rotation matrices written out independently.
    let angles = [30.0, -50.0, 70.0];
    for order in [
        ["X", "Y", "Z"],
        ["X", "Z", "Y"],
        ["Y", "X", "Z"],
        ["Y", "Z", "X"],
        ["Z", "X", "Y"],
        ["Z", "Y", "X"],
    ] {
        let c = rig(order, angles);
        let m = axis_matrix(order[0], angles[0])
            * axis_matrix(order[1], angles[1])
            * axis_matrix(order[2], angles[2]);
        let mut world = Vec::new();
        c.world_at_frame(0, &mut world);
        let tip = c.skeleton.end_site_positions(&world)[0];
        close(tip, m.transform_point3(Vec3::new(0.0, 2.0, 0.0)));
    }
}

fn translation_rig(channel_values: &str) -> String {
    format!(
        "HIERARCHY\nROOT R\n{{\nOFFSET 1 2 3\nCHANNELS 3 Xposition Yposition Zposition\nEnd Site\n{{\nOFFSET 0 1 0\n}}\n}}\nMOTION\nFrames: 1\nFrame Time: 1\n{channel_values}\n"
    )
}

#[test]
fn add_and_replace_read_position_channels_differently() {
    let b = || parse(&translation_rig("10 20 30"));
    let add = Clip::new(b(), TranslationMode::Add);
    close(add.positions_at_frame(0)[0], Vec3::new(11.0, 22.0, 33.0));
    let replace = Clip::new(b(), TranslationMode::Replace);
    close(
        replace.positions_at_frame(0)[0],
        Vec3::new(10.0, 20.0, 30.0),
    );
}

#[test]
fn auto_picks_the_rule_the_values_fit() {
    // Values near the OFFSET are a whole translation; values near zero are a delta.
    let near_offset = clip(&translation_rig("1.1 2.1 2.9"));
    assert_eq!(near_offset.rules[0], Some(TranslationRule::Replace));
    close(
        near_offset.positions_at_frame(0)[0],
        Vec3::new(1.1, 2.1, 2.9),
    );
    let near_zero = clip(&translation_rig("0.1 0 -0.1"));
    assert_eq!(near_zero.rules[0], Some(TranslationRule::Add));
    close(near_zero.positions_at_frame(0)[0], Vec3::new(1.1, 2.0, 2.9));
}

const TURN: &str = "HIERARCHY
ROOT R
{
  OFFSET 0 0 0
  CHANNELS 4 Xposition Yposition Zposition Yrotation
  End Site
  {
    OFFSET 1 0 0
  }
}
MOTION
Frames: 3
Frame Time: 1
0 0 0 0
2 0 0 90
4 0 0 180
";

#[test]
fn sampling_between_frames_slerps_and_lerps() {
    let c = clip(TURN);
    let mut world = Vec::new();
    c.world_at_time(0.5, Wrap::Clamp, &mut world);
    close(world[0].w_axis.truncate(), Vec3::new(1.0, 0.0, 0.0));
    // Halfway from 0° to 90° about Y: +X turns to (cos 45°, 0, -sin 45°).
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let tip = c.skeleton.end_site_positions(&world)[0];
    close(tip, Vec3::new(1.0 + h, 0.0, -h));
}

#[test]
fn frame_exact_times_give_exactly_the_frame() {
    let c = clip(TURN);
    let (mut at_time, mut at_frame) = (Vec::new(), Vec::new());
    c.world_at_time(1.0, Wrap::Clamp, &mut at_time);
    c.world_at_frame(1, &mut at_frame);
    assert_eq!(at_time, at_frame);
}

#[test]
fn loop_and_clamp_at_the_ends() {
    let c = clip(TURN);
    assert_eq!(c.duration(), 2.0);
    assert_eq!(c.frames_around(2.5, Wrap::Loop), (0, 1, 0.5));
    assert_eq!(c.frames_around(2.5, Wrap::Clamp), (2, 2, 0.0));
    assert_eq!(c.frames_around(-0.5, Wrap::Clamp), (0, 0, 0.0));
    assert_eq!(c.frames_around(-0.5, Wrap::Loop), (1, 2, 0.5));
}

#[test]
fn exporter_layouts_all_parse_the_same() {
    let reference = parse(ARM);
    let same_line = "HIERARCHY ROOT Hips { OFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\nJOINT Elbow {\nOFFSET 0 1 0 CHANNELS 3 Zrotation Xrotation Yrotation End Site { OFFSET 0 1 0 } } }\nMOTION Frames: 2 Frame Time: .5\n0 0 0 0 0 0 0 0 0 1 2 3 90 0 0 0 0 90";
    let cased = ARM
        .replace("End Site", "End site")
        .replace("HIERARCHY", "hierarchy")
        .replace("OFFSET", "Offset")
        .replace("Zrotation", "ZROTATION");
    let wrapped = ARM.replace("0 0 0 0 0 0 0 0 0\n", "0 0 0\n0 0 0\n\n0 0 0\n");
    let spelled = ARM
        .replace("Frame Time: 0.5", "Frame Time:\t5E-001")
        .replace("1 2 3 90", "1.0 +2 3e0 9.0e+01");
    let colon_apart = ARM
        .replace("Frames: 2", "Frames : 2")
        .replace("Frame Time: 0.5", "Frame Time : 0.5");
    for (name, text) in [
        ("CRLF", ARM.replace('\n', "\r\n")),
        ("CR", ARM.replace('\n', "\r")),
        (
            "mixed",
            ARM.replacen('\n', "\r\n", 5).replacen('\n', "\r", 3),
        ),
        ("tabs", ARM.replace("  ", "\t\t ")),
        ("blank lines", ARM.replace('\n', "\n\n \t\n")),
        ("same line", same_line.to_string()),
        ("case", cased),
        ("wrapped rows", wrapped),
        ("spellings", spelled),
        ("bom", format!("\u{feff}{ARM}")),
        ("colon apart", colon_apart),
    ] {
        let b = parse(&text);
        assert_eq!(b.skeleton.joints.len(), 2, "{name}");
        assert_eq!(
            b.skeleton.joints[1].offset, reference.skeleton.joints[1].offset,
            "{name}"
        );
        assert_eq!(
            b.skeleton.joints[1].channels, reference.skeleton.joints[1].channels,
            "{name}"
        );
        assert_eq!(b.motion, reference.motion, "{name}");
    }
}

#[test]
fn names_keep_their_spaces_and_duplicates_warn() {
    let text = ARM
        .replace("ROOT Hips", "ROOT Bip01 Pelvis")
        .replace("JOINT Elbow", "JOINT  Bip01 L Thigh  ");
    let b = parse(&text);
    assert_eq!(b.skeleton.joints[0].name, "Bip01 Pelvis");
    assert_eq!(b.skeleton.joints[1].name, "Bip01 L Thigh");
    let dup = parse(&ARM.replace("JOINT Elbow", "JOINT Hips"));
    assert_eq!(dup.skeleton.joints.len(), 2);
    assert_eq!(dup.warnings.len(), 1);
    assert!(
        dup.warnings[0].contains("duplicate joint name \"Hips\""),
        "{:?}",
        dup.warnings
    );
}

#[test]
fn several_roots_are_separate_trees() {
    let text = "HIERARCHY\nROOT A\n{\nOFFSET 1 0 0\nCHANNELS 1 Yrotation\nEnd Site { OFFSET 0 1 0 }\n}\nROOT B\n{\nOFFSET -1 0 0\nCHANNELS 2 Xposition Zrotation\nEnd Site { OFFSET 0 1 0 }\n}\nMOTION\nFrames: 1\nFrame Time: 1\n0 5 0\n";
    let c = clip(text);
    assert_eq!(c.skeleton.roots().collect::<Vec<_>>(), vec![0, 1]);
    assert_eq!(c.skeleton.joints[1].channel_start, 1);
    close(c.positions_at_frame(0)[1], Vec3::new(4.0, 0.0, 0.0));
}

#[test]
fn any_channel_subset_in_any_order() {
    let text = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 0\nJOINT B\n{\nOFFSET 0 1 0\nCHANNELS 2 Yrotation Zposition\nEnd Site { OFFSET 0 1 0 }\n}\n}\nMOTION\nFrames: 1\nFrame Time: 1\n90 2\n";
    let c = clip(text);
    assert_eq!(c.skeleton.channel_count(), 2);
    close(c.positions_at_frame(0)[1], Vec3::new(0.0, 1.0, 2.0));
}

#[test]
fn a_short_file_loads_what_is_there_and_warns_with_both_counts() {
    let b = parse(&ARM.replace("Frames: 2", "Frames: 5"));
    assert_eq!(b.motion.frame_count, 2);
    assert_eq!(b.declared_frames, 5);
    assert!(
        b.warnings[0].contains("Frames: 5") && b.warnings[0].contains("only 2"),
        "{:?}",
        b.warnings
    );
    // A last line cut in the middle is dropped with the same warning.
    let cut = parse(&ARM.replace("1 2 3 90 0 0 0 0 90\n", "1 2 3 90"));
    assert_eq!(cut.motion.frame_count, 1);
    assert_eq!(cut.warnings.len(), 1, "{:?}", cut.warnings);
}

#[test]
fn a_huge_declared_frame_count_does_not_allocate() {
    let b = parse(&ARM.replace("Frames: 2", "Frames: 99999999999999"));
    assert_eq!(b.motion.frame_count, 2);
    assert!(b.motion.values.capacity() < 1000);
}

#[test]
fn a_60000_joint_chain_parses_without_recursion() {
    let n = 60_000;
    let mut text = String::from("HIERARCHY\n");
    for i in 0..n {
        text += if i == 0 {
            "ROOT j0\n{\n"
        } else {
            "JOINT j\n{\n"
        };
        text += "OFFSET 0 1 0\nCHANNELS 1 Zrotation\n";
    }
    text += "End Site\n{\nOFFSET 0 1 0\n}\n";
    text += &"}\n".repeat(n);
    text += &format!("MOTION\nFrames: 1\nFrame Time: 1\n{}\n", "0 ".repeat(n));
    let c = clip(&text);
    assert_eq!(c.skeleton.len(), n);
    close(
        c.positions_at_frame(0)[n - 1],
        Vec3::new(0.0, n as f32, 0.0),
    );
}

// ---- one test per error kind, each asserting the line -----------------------------------------

#[test]
fn error_empty_file() {
    assert_err("", 1, "empty file");
    assert_err(" \n\n\t", 3, "empty file");
}

#[test]
fn error_binary_garbage() {
    let e = err(b"\x00\x01\x02\x03garbage");
    assert_eq!(e.line, 1);
    assert!(e.message.contains("binary data"), "{e}");
    let e = err(b"HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\n\x00\x00\n");
    assert_eq!(e.line, 5);
    assert!(e.message.contains("binary data"), "{e}");
}

#[test]
fn error_invalid_utf8() {
    let e = err(b"HIERARCHY\nROOT \xff\xfe\n{\n");
    assert_eq!(e.line, 2);
    assert_eq!(e.col, 6);
    assert!(e.message.contains("not UTF-8"), "{e}");
}

#[test]
fn error_not_a_bvh() {
    assert_err("ply\nformat ascii 1.0\n", 1, "expected HIERARCHY");
}

#[test]
fn error_offset_needs_three_numbers() {
    // The issue's own example: a missing OFFSET value is reported at the token found instead.
    let text = ARM.replace("OFFSET 0 1 0\n    CHANNELS 3", "OFFSET 0 1\n    CHANNELS 3");
    let e = err(text.as_bytes());
    assert_eq!(
        e.to_string(),
        "walk.bvh:9:5: expected 3 numbers after OFFSET, found \"CHANNELS\""
    );
}

#[test]
fn error_unknown_channel() {
    assert_err(
        &ARM.replace(
            "Zrotation Xrotation Yrotation\n    End",
            "Zrotation Wrotation Yrotation\n    End",
        ),
        9,
        "unknown channel \"Wrotation\"",
    );
}

#[test]
fn error_channel_count_mismatch() {
    assert_err(
        &ARM.replace("CHANNELS 3 Zrotation", "CHANNELS 4 Zrotation"),
        10,
        "channel count mismatch",
    );
    assert_err(
        &ARM.replace("CHANNELS 3 Zrotation", "CHANNELS 2 Zrotation"),
        9,
        "channel count mismatch",
    );
    assert_err(
        &ARM.replace("CHANNELS 3 Zrotation", "CHANNELS 7 Zrotation"),
        9,
        "0 to 6",
    );
}

#[test]
fn error_unbalanced_braces() {
    // One '}' too many: MOTION is fine, the stray brace is reported where it stands.
    assert_err(
        &ARM.replacen("}\nMOTION", "}\n}\nMOTION", 1),
        16,
        "closes nothing",
    );
    // One '}' too few: MOTION arrives while a joint is still open.
    assert_err(
        &ARM.replacen("  }\n}\nMOTION", "  }\nMOTION", 1),
        15,
        "still open",
    );
    // The file ends inside the hierarchy.
    assert_err("HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\n", 5, "still open");
}

#[test]
fn error_non_finite_value() {
    assert_err(
        &ARM.replace("1 2 3 90", "1 2 nan 90"),
        20,
        "not a finite number",
    );
    assert_err(
        &ARM.replace("1 2 3 90", "1 2 1e400 90"),
        20,
        "not a finite number",
    );
    assert_err(
        &ARM.replace("OFFSET 0 1 0\n    CHANNELS", "OFFSET 0 inf 0\n    CHANNELS"),
        8,
        "not a finite number",
    );
}

#[test]
fn error_non_numeric_value() {
    let e = err(ARM.replace("1 2 3 90", "1 2 x3 90").as_bytes());
    assert_eq!((e.line, e.col), (20, 5));
    assert!(
        e.message
            .contains("expected a number (frame 1, joint \"Hips\" Zposition), found \"x3\""),
        "{e}"
    );
}

#[test]
fn error_wrong_value_count_in_a_row() {
    // One frame per line, and a middle line has a value too few.
    let text = ARM.replace("Frames: 2", "Frames: 3").replace(
        "1 2 3 90 0 0 0 0 90\n",
        "1 2 3 90 0 0 0 0\n1 2 3 90 0 0 0 0 90\n",
    );
    assert_err(&text, 20, "frame 1 has 8 values, expected 9");
    // ... or the very first line is short (the layout is still one frame per line, since the
    // next line holds a whole frame).
    let text = ARM.replace("0 0 0 0 0 0 0 0 0\n", "1 2 3\n0 0 0 0 0 0 0 0 0\n");
    assert_err(&text, 19, "frame 0 has 3 values, expected 9");
    // ... or a value too many.
    let text = ARM.replace("1 2 3 90 0 0 0 0 90\n", "1 2 3 90 0 0 0 0 90 7\n");
    assert_err(&text, 20, "frame 1 has 10 values, expected 9");
}

#[test]
fn error_frame_time_must_be_positive() {
    assert_err(
        &ARM.replace("Frame Time: 0.5", "Frame Time: 0"),
        18,
        "greater than zero",
    );
    assert_err(
        &ARM.replace("Frame Time: 0.5", "Frame Time: -0.1"),
        18,
        "greater than zero",
    );
    // A huge number from the file is echoed compactly, not as 31 digits.
    assert_err(
        &ARM.replace("Frame Time: 0.5", "Frame Time: -1e30"),
        18,
        "greater than zero, found -1e30",
    );
    assert_err(
        &ARM.replace("Frame Time: 0.5", "Frame Time: fast"),
        18,
        "expected a number of seconds",
    );
}

/// Issue 19: a frame time must lie in `bvh::FRAME_TIMES` (1e-320 s made `info` print `inf
/// fps`); the ends are accepted, beyond them is one error at the number.
#[test]
fn error_frame_time_out_of_range() {
    for bad in ["1e-320", "1e-7", "3601", "1e30"] {
        assert_err(
            &ARM.replace("Frame Time: 0.5", &format!("Frame Time: {bad}")),
            18,
            "is outside",
        );
    }
    for (text, seconds) in [("0.000001", 1e-6), ("3600", 3600.0), ("1", 1.0)] {
        let b = parse(&ARM.replace("Frame Time: 0.5", &format!("Frame Time: {text}")));
        assert_eq!(b.motion.frame_time, seconds);
        assert!(bvh::FRAME_TIMES.contains(&seconds));
    }
}

/// Issue 19: `Frames: 0` is refused at the count ("a clip needs at least one frame"), with or
/// without channels, and so is a file cut off before its first frame is complete (it gave a
/// clip of no frames that every command then posed as the rest pose).
#[test]
fn error_a_clip_without_frames() {
    let none = ARM
        .replace("Frames: 2", "Frames: 0")
        .replace("0 0 0 0 0 0 0 0 0\n1 2 3 90 0 0 0 0 90\n", "");
    assert_err(&none, 17, "a clip needs at least one frame");
    assert_err(
        &ARM.replace("Frames: 2", "Frames: 0"),
        17,
        "a clip needs at least one frame",
    );
    let no_channels = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 0\nFrame Time: 0.1\n";
    assert_err(no_channels, 11, "a clip needs at least one frame");
    // Cut inside frame 0, or right after the header.
    let cut = &ARM[..ARM.find("0 0 0 0 0 0 0 0 0").unwrap() + 6];
    assert_err(cut, 19, "a clip needs at least one frame");
    let cut = &ARM[..ARM.find("0 0 0 0 0 0 0 0 0").unwrap()];
    assert_err(cut, 19, "a clip needs at least one frame");
    // A file cut inside frame 1 still loads frame 0, with its warning.
    let cut = &ARM[..ARM.find("1 2 3 90").unwrap() + 4];
    let b = parse(cut);
    assert_eq!(b.motion.frame_count, 1);
    assert_eq!(b.warnings.len(), 1, "{:?}", b.warnings);
}

#[test]
fn error_missing_motion_parts() {
    assert_err(
        &ARM.replace("Frames: 2", "Frames: two"),
        17,
        "whole number of frames",
    );
    assert_err(
        &ARM.replace("Frames: 2", "Count: 2"),
        17,
        "expected \"Frames:\"",
    );
    let hierarchy_only = &ARM[..ARM.find("MOTION").unwrap()];
    assert_err(hierarchy_only, 16, "expected MOTION");
}

#[test]
fn error_structure() {
    assert_err(
        &ARM.replace("ROOT Hips", "ROOT"),
        2,
        "expected a joint name",
    );
    assert_err(
        &ARM.replace("JOINT Elbow\n  {", "JOINT Elbow\n  OFFSET"),
        7,
        "expected '{'",
    );
    assert_err(
        &ARM.replace("    OFFSET 0 1 0\n    CHANNELS", "    CHANNELS"),
        6,
        "expected OFFSET in joint \"Elbow\"",
    );
    assert_err(
        &ARM.replace("End Site", "End Zone"),
        10,
        "expected \"Site\"",
    );
    assert_err(
        &ARM.replace("  JOINT Elbow", "  BONE Elbow"),
        6,
        "expected JOINT, End Site",
    );
}

#[test]
fn a_missing_file_is_one_clear_error() {
    let e = bvh::load(std::path::Path::new("/nonexistent/walk.bvh")).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("/nonexistent/walk.bvh: cannot read"),
        "{e}"
    );
}

/// A file big enough (> 8 MB) that the motion block is parsed on several threads.
fn big_file(frames: usize, bad_frame: Option<usize>) -> String {
    let mut text = String::from("HIERARCHY\nROOT R\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n");
    for k in 0..30 {
        text +=
            &format!("JOINT J{k}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n");
    }
    text += "End Site\n{\nOFFSET 0 1 0\n}\n";
    text += &"}\n".repeat(31);
    text += &format!("MOTION\nFrames: {frames}\nFrame Time: 0.01\n");
    for f in 0..frames {
        let count = if Some(f) == bad_frame { 95 } else { 96 };
        let row: Vec<String> = (0..count)
            .map(|c| format!("{:.6}", (f * 96 + c) as f32 * 0.001 - 30.0))
            .collect();
        text += &row.join(" ");
        text += "\r\n";
    }
    text
}

#[test]
fn a_big_file_parses_the_same_on_several_threads() {
    let frames = 9000;
    let text = big_file(frames, None);
    assert!(text.len() > 8 << 20, "{} bytes", text.len());
    let b = parse(&text);
    assert_eq!(b.motion.frame_count, frames);
    for (i, v) in b.motion.values.iter().enumerate() {
        let want: f32 = format!("{:.6}", i as f32 * 0.001 - 30.0).parse().unwrap();
        assert_eq!(*v, want, "value {i}");
    }
    // A short row deep in the file is still reported at its own line.
    let bad = 7000;
    let e = err(big_file(frames, Some(bad)).as_bytes());
    let header_lines = 5 + 30 * 4 + 4 + 31 + 3; // HIERARCHY..CHANNELS, joints, End Site, braces, MOTION
    assert_eq!(e.line, header_lines + bad + 1, "{e}");
    assert!(
        e.message
            .contains(&format!("frame {bad} has 95 values, expected 96")),
        "{e}"
    );
}

#[test]
fn many_joints_times_many_frames_stays_small_and_quick() {
    // 600 kB of text: a 20,000-joint chain with one channel, 50,000 one-value frames. Decoding
    // every joint of every frame would take 32 GB; the clip decodes per pose instead, and its
    // bounds sample the frames.
    let n = 20_000;
    let mut text = String::from("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\n");
    text += &"JOINT j\n{\nOFFSET 0 1 0\n".repeat(n - 1);
    text += "End Site\n{\nOFFSET 0 1 0\n}\n";
    text += &"}\n".repeat(n);
    text += "MOTION\nFrames: 50000\nFrame Time: 0.01\n";
    text += &"90\n".repeat(50_000);
    let c = clip(&text);
    let p = c.positions_at_frame(49_999);
    let tip = Vec3::new(-(n as f32 - 1.0), 0.0, 0.0);
    assert!((p[n - 1] - tip).length() < 1e-5 * n as f32, "{}", p[n - 1]);
    let (min, max) = c.bounds();
    assert!(min.x <= -(n as f32) + 1.1 && max.y >= 0.0, "{min} {max}");
}
