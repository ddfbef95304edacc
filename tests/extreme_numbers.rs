//! Issue 19, "Numbers": extreme but parseable numbers, as a user meets them on the command line.
//! Each case either works or is refused in one line naming the file (and line), the joint or
//! the flag, exit 2; never a hang, a panic, or NaN written with exit 0.
//!
//! Every run has a time limit ([`vkskin_within`]): the mannequin used to grow memory without
//! bound on some of these, and a test that hangs is a failure, not a wait.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What a run gave: exit code (`None`: killed at the time limit), stdout, stderr.
struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

/// Runs vkskin with `args`, killing it after `seconds` (the test then fails, naming the args).
/// Output goes to files, so that a chatty child never blocks on a full pipe.
fn vkskin_within(seconds: u64, args: &[&str]) -> Run {
    let dir = scratch_dir();
    let tag = format!("{}-{:?}", std::process::id(), std::thread::current().id());
    let tag: String = tag.chars().filter(|c| c.is_alphanumeric()).collect();
    let (out_path, err_path) = (
        dir.join(format!("{tag}.out")),
        dir.join(format!("{tag}.err")),
    );
    let mut child = Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(args)
        // `view` must fail on our check, not find a display.
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        // A GPU command runs under the validation layer; any message fails it (exit 3).
        .env("VKSKIN_VALIDATION", "1")
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out_path).expect("stdout file"))
        .stderr(std::fs::File::create(&err_path).expect("stderr file"))
        .spawn()
        .expect("run vkskin");
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for vkskin") {
            break Some(status);
        }
        if start.elapsed() > Duration::from_secs(seconds) {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let read = |p: &Path| std::fs::read_to_string(p).unwrap_or_default();
    let run = Run {
        code: status.and_then(|s| s.code()),
        stdout: read(&out_path),
        stderr: read(&err_path),
    };
    let _ = std::fs::remove_file(&out_path);
    let _ = std::fs::remove_file(&err_path);
    assert!(
        status.is_some(),
        "{args:?}: still running after {seconds} s (killed); stderr: {}",
        run.stderr
    );
    run
}

fn scratch_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("extreme_numbers");
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    dir
}

fn scratch(name: &str) -> String {
    scratch_dir()
        .join(name)
        .to_str()
        .expect("a UTF-8 path")
        .to_string()
}

/// Exit 2 and exactly one line on stderr, which is returned.
fn one_error_line(run: &Run, what: &str) -> String {
    assert_eq!(
        run.code,
        Some(2),
        "{what}: exit {:?}, stderr: {}",
        run.code,
        run.stderr
    );
    assert_eq!(run.stderr.lines().count(), 1, "{what}: {}", run.stderr);
    run.stderr.trim_end().to_string()
}

/// Limits for one run: generous for a slow shared machine, far below "without bound".
const LIMIT: u64 = 120;

/// A small T-posed figure, metres times `unit`, with three frames of zero rotations; `last`
/// replaces the last frame's value of the left forearm's Zrotation (`"0"`: none) and
/// `forearm` the forearm's OFFSET.
fn figure(unit: f64, forearm: &str, last: &str) -> String {
    let u = |v: f64| format!("{}", v * unit);
    let mut s = String::from("HIERARCHY\n");
    let mut joint = |kind: &str, name: &str, offset: String, close: usize, end: Option<String>| {
        s += &format!("{kind} {name}\n{{\nOFFSET {offset}\n");
        s += if kind == "ROOT" {
            "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        } else {
            "CHANNELS 3 Zrotation Xrotation Yrotation\n"
        };
        if let Some(e) = end {
            s += &format!("End Site\n{{\nOFFSET {e}\n}}\n");
        }
        s += &"}\n".repeat(close);
    };
    let o = |x: f64, y: f64| format!("{} {} 0", u(x), u(y));
    joint("ROOT", "Hips", o(0.0, 1.0), 0, None);
    joint("JOINT", "Spine", o(0.0, 0.2), 0, None);
    joint("JOINT", "Neck", o(0.0, 0.3), 0, None);
    joint("JOINT", "Head", o(0.0, 0.1), 2, Some(o(0.0, 0.2)));
    joint("JOINT", "LeftArm", o(0.2, 0.25), 0, None);
    let forearm = if forearm.is_empty() {
        o(0.3, 0.0)
    } else {
        forearm.to_string()
    };
    joint("JOINT", "LeftForeArm", forearm, 2, Some(o(0.25, 0.0)));
    joint("JOINT", "RightArm", o(-0.2, 0.25), 0, None);
    joint(
        "JOINT",
        "RightForeArm",
        o(-0.3, 0.0),
        3,
        Some(o(-0.25, 0.0)),
    );
    joint("JOINT", "LeftUpLeg", o(0.1, -0.05), 0, None);
    joint("JOINT", "LeftLeg", o(0.0, -0.45), 2, Some(o(0.0, -0.45)));
    joint("JOINT", "RightUpLeg", o(-0.1, -0.05), 0, None);
    joint("JOINT", "RightLeg", o(0.0, -0.45), 3, Some(o(0.0, -0.45)));
    // 6 root channels and 11 joints of 3; the left forearm (joint 5) starts at 6 + 4 * 3.
    s += "MOTION\nFrames: 3\nFrame Time: 0.0333333\n";
    for frame in 0..3 {
        let mut row = vec!["0".to_string(); 6 + 11 * 3];
        row[1] = u(1.0);
        if frame == 2 {
            row[6 + 4 * 3] = last.to_string();
        }
        s += &row.join(" ");
        s += "\n";
    }
    s
}

fn write(name: &str, text: &str) -> String {
    let path = scratch(name);
    std::fs::write(&path, text).expect("write a test file");
    path
}

/// The triangle count `mannequin` printed (`X: V vertices, T triangles, ...`).
fn triangles_printed(run: &Run) -> usize {
    let words: Vec<&str> = run.stdout.split_whitespace().collect();
    let at = words
        .iter()
        .position(|w| w.starts_with("triangles"))
        .unwrap_or_else(|| panic!("no triangle count in {}", run.stdout));
    words[at - 1].parse().expect("a count")
}

/// A figure a billionth (or a billion times) the size gets the mannequin it gets at its own
/// size, scaled, in about the same time; before, every size ×1e-9 (and `--scale 1e-9`) grew
/// memory without bound.
#[test]
fn a_figure_of_any_size_gets_the_same_mannequin() {
    let mut counts = Vec::new();
    for (name, unit) in [("metres", 1.0), ("nano", 1e-9), ("giga", 1e9)] {
        let bvh = write(&format!("{name}.bvh"), &figure(unit, "", "0"));
        let obj = scratch(&format!("{name}.obj"));
        let run = vkskin_within(LIMIT, &["mannequin", &bvh, "-o", &obj, "--detail", "5000"]);
        assert_eq!(run.code, Some(0), "{name}: {}", run.stderr);
        let text = std::fs::read_to_string(&obj).expect("the OBJ");
        assert!(!text.contains("NaN") && !text.contains("inf"), "{name}");
        counts.push(triangles_printed(&run));
    }
    for c in &counts[1..] {
        let ratio = *c as f64 / counts[0] as f64;
        assert!((ratio - 1.0).abs() < 0.1, "{counts:?}");
    }
}

/// One OFFSET of 3e19, or a figure of 1e-20, is too large or too small for the mannequin: one
/// line naming the file and the range, in every command that builds it. Before: a hang (3e19)
/// or a panic, `capacity overflow`, exit 101 (1e-20).
#[test]
fn a_skeleton_too_large_or_too_small_for_the_mannequin_is_one_line() {
    let png = scratch("never.png");
    let obj = scratch("never.obj");
    for (name, text) in [
        ("offset3e19.bvh", figure(1.0, "3e19 0 0", "0")),
        ("tiny1e-20.bvh", figure(1e-20, "", "0")),
    ] {
        let bvh = write(name, &text);
        let _ = std::fs::remove_file(&obj);
        for args in [
            vec!["mannequin", &bvh, "-o", &obj],
            vec!["bind", &bvh],
            vec!["skin", &bvh, "--rest", "-o", &obj],
            vec!["render", &bvh, "-o", &png],
            vec!["view", &bvh],
        ] {
            let err = one_error_line(&vkskin_within(LIMIT, &args), &format!("{name} {args:?}"));
            assert!(err.contains(&bvh), "{err}");
            assert!(err.contains("mannequin is built for"), "{err}");
            assert!(!Path::new(&obj).exists(), "{args:?} wrote an OBJ");
        }
    }
}

/// `--scale` has a range, checked in one line naming the flag before any work: above it the
/// inverse bind matrices overflowed (NaN in `skin --rest`, exit 0) or the mannequin grew
/// memory without bound; below it the OBJ came out empty, exit 0.
#[test]
fn scale_out_of_range_is_one_line_naming_the_flag() {
    let bvh = write("scale.bvh", &figure(1.0, "", "0"));
    let obj = scratch("scale.obj");
    let mesh = write("scale-mesh.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    for scale in [
        "1e18", "1e13", "1e17", "1e-10", "1e-8", "1e-31", "1e30", "1e-30", "0", "nan",
    ] {
        for args in [
            vec!["skin", &bvh, "--rest", "--scale", scale, "-o", &obj],
            vec!["mannequin", &bvh, "--scale", scale, "-o", &obj],
            vec![
                "skin", &bvh, "--rest", "--mesh", &mesh, "--bind", "nearest", "--scale", scale,
                "-o", &obj,
            ],
        ] {
            let _ = std::fs::remove_file(&obj);
            let err = one_error_line(&vkskin_within(LIMIT, &args), &format!("{args:?}"));
            assert!(err.contains("--scale"), "{err}");
            assert!(err.contains("1e-6 to 1e6"), "{err}");
            // The value as typed, compact: not `--scale 0.0000000001` or 19 digits.
            if scale.contains('e') {
                assert!(err.contains(&format!("--scale {scale}")), "{err}");
            }
            assert!(!Path::new(&obj).exists(), "{args:?} wrote an OBJ");
        }
    }
    // The ends of the range work.
    for scale in ["1e-6", "1e6"] {
        let run = vkskin_within(
            LIMIT,
            &[
                "skin", &bvh, "--rest", "--scale", scale, "-o", &obj, "--detail", "500",
            ],
        );
        assert_eq!(run.code, Some(0), "{scale}: {}", run.stderr);
        let text = std::fs::read_to_string(&obj).expect("the OBJ");
        assert!(!text.contains("NaN") && !text.contains("inf"), "{scale}");
    }
}

/// A rotation of 3e38 degrees parses but overflows the pose: `pose` refused it, and now so do
/// `skin` (CPU, every blend, `--gpu`), `render`, `view` and `bind` with that frame as the bind
/// pose, in one line naming the file, the frame and the joint. Before: NaN in the OBJ, exit 0,
/// and a figure drawn with parts missing.
#[test]
fn a_pose_that_overflows_is_refused_by_every_command() {
    let bvh = write("rot3e38.bvh", &figure(1.0, "", "3e38"));
    let good = write("rot3e38-good.bvh", &figure(1.0, "", "0"));
    let obj = scratch("rot3e38.obj");
    let png = scratch("rot3e38.png");
    let gif = scratch("rot3e38.gif");
    let pose = one_error_line(
        &vkskin_within(LIMIT, &["pose", &bvh, "--frame", "2"]),
        "pose",
    );
    assert!(pose.contains("frame 2, joint \"LeftForeArm\""), "{pose}");
    for args in [
        vec!["skin", &bvh, "--frame", "2", "-o", &obj],
        vec![
            "skin", &bvh, "--frame", "2", "--blend", "linear", "-o", &obj,
        ],
        vec![
            "skin", &bvh, "--frame", "2", "--blend", "dualquat", "-o", &obj,
        ],
        vec!["skin", &bvh, "--frame", "2", "--gpu", "-o", &obj],
        vec!["skin", &bvh, "--time", "0.0666666", "-o", &obj],
        vec!["render", &bvh, "--frame", "2", "-o", &png],
        // A looping GIF leaves out the last frame: from 0.05 s its one picture blends into it.
        vec!["render", &bvh, "--from", "0.05", "-o", &gif],
        vec!["view", &bvh],
        vec!["bind", &bvh, "--bind-pose", "frame:2"],
        vec!["mannequin", &bvh, "--bind-pose", "frame:2", "-o", &obj],
        // A crowd plays every frame of every clip, on both paths, in a window too.
        vec!["render", &bvh, "--crowd", "4", "--all", "-o", &gif],
        vec![
            "render",
            &bvh,
            "--crowd",
            "4",
            "--all",
            "--crowd-path",
            "palettes",
            "-o",
            &gif,
        ],
        vec![
            "render", &good, &bvh, "--crowd", "4", "--frame", "0", "-o", &png,
        ],
        vec!["view", &good, &bvh, "--crowd", "4"],
    ] {
        for p in [&obj, &png, &gif] {
            let _ = std::fs::remove_file(p);
        }
        let err = one_error_line(&vkskin_within(LIMIT, &args), &format!("{args:?}"));
        assert!(err.contains(&bvh), "{args:?}: {err}");
        assert!(err.contains("LeftForeArm"), "{args:?}: {err}");
        for p in [&obj, &png, &gif] {
            assert!(!Path::new(p).exists(), "{args:?} wrote {p}");
        }
    }
    // The frames before are fine.
    let run = vkskin_within(LIMIT, &["skin", &bvh, "--frame", "1", "-o", &obj]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
}

/// The `vn` lines of a posed OBJ.
fn normals_of(obj: &str) -> Vec<[f32; 3]> {
    let text = std::fs::read_to_string(obj).expect("the OBJ");
    text.lines()
        .filter_map(|l| l.strip_prefix("vn "))
        .map(|n| {
            let v: Vec<f32> = n
                .split_whitespace()
                .map(|x| x.parse().expect("a number"))
                .collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

/// A triangle with legs of 1e20 gets a unit normal in the posed OBJ, not `vn 0 0 NaN`: on the
/// CPU, and on the GPU (`skin --gpu` captures what flat.geom computed), the same one.
#[test]
fn a_huge_triangle_gets_a_finite_normal() {
    let bvh = write("huge-tri.bvh", &figure(1.0, "", "0"));
    let mesh = write(
        "huge-tri-mesh.obj",
        "v 0 1 0\nv 1e20 1 0\nv 0 1e20 0\nv 0 1 1\nv 1 1 1\nv 0 2 1\nf 1 2 3\nf 4 5 6\n",
    );
    let obj = scratch("huge-tri.obj");
    let gpu_obj = scratch("huge-tri-gpu.obj");
    let common = [
        "skin", &bvh, "--rest", "--mesh", &mesh, "--bind", "nearest", "--offset", "none",
    ];
    let run = vkskin_within(LIMIT, &[&common[..], &["-o", &obj]].concat());
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    // The size warning does not suggest a --scale that --scale refuses.
    assert!(
        run.stderr.contains("outside its 1e-6 to 1e6") && !run.stderr.contains("try --scale"),
        "{}",
        run.stderr
    );
    let cpu = normals_of(&obj);
    assert_eq!(cpu.len(), 2, "{cpu:?}");
    for n in &cpu {
        assert!(n.iter().all(|x| x.is_finite()), "{n:?}");
        let len = n.iter().map(|x| x * x).sum::<f32>().sqrt();
        assert!((len - 1.0).abs() < 1e-4, "{n:?}");
    }
    let run = vkskin_within(LIMIT, &[&common[..], &["--gpu", "-o", &gpu_obj]].concat());
    assert_eq!(run.code, Some(0), "skin --gpu: {}", run.stderr);
    let gpu = normals_of(&gpu_obj);
    assert_eq!(gpu.len(), cpu.len(), "{gpu:?}");
    for (g, c) in gpu.iter().zip(&cpu) {
        let d = (0..3).map(|i| (g[i] - c[i]).abs()).fold(0.0, f32::max);
        assert!(d < 1e-4, "GPU normal {g:?} against the CPU's {c:?}");
    }
}

/// A frame time outside `bvh::FRAME_TIMES` and `Frames: 0` are one line naming file:line, in
/// `info` (which printed `inf fps` for 1e-320) as in every other command.
#[test]
fn frame_time_and_frame_count_have_ranges() {
    let good = figure(1.0, "", "0");
    let tiny = write(
        "ft-tiny.bvh",
        &good.replace("Frame Time: 0.0333333", "Frame Time: 1e-320"),
    );
    let line = good
        .lines()
        .position(|l| l.starts_with("Frame Time"))
        .expect("a frame time")
        + 1;
    for args in [vec!["info", &tiny], vec!["pose", &tiny]] {
        let err = one_error_line(&vkskin_within(LIMIT, &args), &format!("{args:?}"));
        assert!(err.contains(&format!("{tiny}:{line}:")), "{err}");
        assert!(err.contains("frame time") && !err.contains("inf"), "{err}");
    }
    let zero = write(
        "frames0.bvh",
        &(good[..good.find("Frames: 3").expect("a count")].to_string()
            + "Frames: 0\nFrame Time: 0.0333333\n"),
    );
    for args in [
        vec!["info", &zero],
        vec!["mannequin", &zero, "-o", &scratch("frames0.obj")],
    ] {
        let err = one_error_line(&vkskin_within(LIMIT, &args), &format!("{args:?}"));
        assert!(err.contains("at least one frame"), "{err}");
    }
    let err = one_error_line(&vkskin_within(LIMIT, &["info", &zero]), "info");
    assert!(err.contains(&format!("{zero}:{}:", line - 1)), "{err}");
    // The frame times real files use are fine.
    let run = vkskin_within(LIMIT, &["info", &write("ft-good.bvh", &good)]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    assert!(!run.stdout.contains("inf fps"), "{}", run.stdout);
}

/// A skeleton whose every OFFSET is zero has no size: no `--scale` helps, so the message must
/// not suggest one (it said "0e0 mesh units across ... change --scale").
#[test]
fn a_skeleton_of_zero_size_is_named_as_such() {
    let bvh = write(
        "zero-size.bvh",
        "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n \
         JOINT b\n {\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  \
         {\n   OFFSET 0 0 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0\n",
    );
    let obj = scratch("zero-size.obj");
    let err = one_error_line(
        &vkskin_within(LIMIT, &["mannequin", &bvh, "-o", &obj]),
        "mannequin",
    );
    assert!(
        err.contains(&bvh) && err.contains("all OFFSETs are zero") && !err.contains("--scale"),
        "{err}"
    );
    assert!(!Path::new(&obj).exists());
}

/// A joint's name is the file's text: in the one line about an overflowing pose, an escape
/// character in it is shown as `\x1b`, never sent to the terminal raw.
#[test]
fn the_overflowing_joint_is_named_with_control_characters_escaped() {
    let bvh = write(
        "rot3e38-esc.bvh",
        &figure(1.0, "", "3e38").replace("JOINT LeftForeArm", "JOINT Left\u{1b}[2JForeArm"),
    );
    let obj = scratch("rot3e38-esc.obj");
    let err = one_error_line(
        &vkskin_within(LIMIT, &["skin", &bvh, "--frame", "2", "-o", &obj]),
        "skin",
    );
    assert!(err.contains("Left\\x1b[2JForeArm"), "{err}");
    assert!(!err.contains('\u{1b}'), "{err:?}");
}
