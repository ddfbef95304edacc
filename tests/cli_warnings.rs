//! Where the command line used to guess quietly or fail badly, as a user meets it: a full
//! stdout, a time outside the clip, a `--hide` that matches nothing, a mesh the skeleton does
//! not fit, an output that is a folder, a count out of its limits. Each is one line (an error
//! with exit 2, or a `warning:` that lets the command go on).
//!
//! GPU commands run under the validation layer (`VKSKIN_VALIDATION=1`).

mod common;

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

fn walk() -> String {
    format!("{}/examples/walk.bvh", env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli_warnings-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn vkskin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_vkskin"));
    c.env("VKSKIN_VALIDATION", "1").env_remove("VKSKIN_LOG");
    c
}

fn run(args: &[&str]) -> Output {
    vkskin().args(args).output().expect("run vkskin")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// An error as every error is: exit 2, nothing on stdout, one line on stderr. Returns it.
fn one_line_error(args: &[&str]) -> String {
    let out = run(args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(out.stdout.is_empty(), "{args:?}: {:?}", out.stdout);
    assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    assert!(err.starts_with("vkskin: "), "{err}");
    err.trim_end().to_string()
}

/// The `warning:` lines of a successful run.
fn warnings_of(args: &[&str]) -> Vec<String> {
    let out = run(args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
    err.lines()
        .filter(|l| l.starts_with("warning: "))
        .map(str::to_string)
        .collect()
}

/// `> /dev/full`: one error line and exit 2, never a panic (exit 101).
fn full_stdout(args: &[&str]) {
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full");
    let Ok(full) = full else {
        eprintln!("skipped the full-stdout test of {args:?}: no /dev/full here");
        return;
    };
    let out = vkskin()
        .args(args)
        .stdout(Stdio::from(full))
        .output()
        .expect("run vkskin");
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    assert!(
        err.contains("cannot write to standard output"),
        "{args:?}: {err}"
    );
}

#[test]
fn a_full_stdout_is_one_error_line_for_the_cpu_commands() {
    let dir = scratch("full-cpu");
    let obj = dir.join("m.obj");
    let obj = obj.to_str().expect("utf-8 path");
    full_stdout(&["bind", &walk(), "--detail", "500"]);
    full_stdout(&["bind", &walk(), "--detail", "500", "--json"]);
    full_stdout(&["mannequin", &walk(), "--detail", "500", "-o", obj]);
    full_stdout(&["skin", &walk(), "--detail", "500", "--rest", "-o", obj]);
}

#[test]
fn a_full_stdout_is_one_error_line_for_the_gpu_commands() {
    let dir = scratch("full-gpu");
    let png = dir.join("x.png");
    let gif = dir.join("x.gif");
    let (png, gif) = (
        png.to_str().expect("utf-8 path"),
        gif.to_str().expect("utf-8 path"),
    );
    full_stdout(&["devices"]);
    let small = ["--detail", "500", "--size", "32x24"];
    let walk = walk();
    let mut args = vec!["render", walk.as_str(), "-o", png];
    args.extend(small);
    full_stdout(&args);
    let mut args = vec![
        "render",
        walk.as_str(),
        "--frames",
        "0..2",
        "--stats",
        "-o",
        gif,
    ];
    args.extend(small);
    args.push("--quiet");
    full_stdout(&args);
    full_stdout(&["demo", "--size", "32x24", "--quiet", "-o", gif]);
}

/// `--time`, `--from` and `--to` follow `--frame`'s rule: a time outside the clip is an error
/// naming the file and the valid range, never quietly clamped.
#[test]
fn times_outside_the_clip_are_errors_naming_the_range() {
    let dir = scratch("times");
    let (png, gif, obj) = (dir.join("x.png"), dir.join("x.gif"), dir.join("x.obj"));
    let (png, gif, obj) = (
        png.to_str().expect("utf-8"),
        gif.to_str().expect("utf-8"),
        obj.to_str().expect("utf-8"),
    );
    let walk = walk();
    let d = ["--detail", "500"];
    for (flags, out) in [
        (vec!["--from", "1000"], gif),
        (vec!["--from", "0", "--to", "1000"], gif),
        (vec!["--from", "-0.5"], gif),
        (vec!["--time", "1000"], png),
        (vec!["--time", "-1"], png),
    ] {
        let mut args = vec!["render", walk.as_str(), "-o", out];
        args.extend(&d);
        args.extend(&flags);
        let err = one_line_error(&args);
        assert!(err.contains(&walk), "{err}");
        assert!(err.contains(flags[flags.len() - 2]), "{err}");
        assert!(
            err.contains("out of range") && err.contains("times are 0 to 2.4 s"),
            "{err}"
        );
    }
    let err = one_line_error(&["render", &walk, "--from", "1", "--to", "0.5", "-o", gif]);
    assert!(err.contains("--to comes before --from"), "{err}");
    let err = one_line_error(&["skin", &walk, "--detail", "500", "--time", "99", "-o", obj]);
    assert!(err.contains("--time 99 is out of range"), "{err}");
    // The ends themselves are in the clip.
    let out = run(&["skin", &walk, "--detail", "500", "--time", "0", "-o", obj]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
}

/// A `--hide` that matches no group is a warning listing the groups there are; on the
/// mannequin, whose groups are the joints, it hides a joint's part of the body.
#[test]
fn hide_warns_when_it_matches_nothing_and_works_on_the_mannequin() {
    let dir = scratch("hide");
    let obj = dir.join("x.obj");
    let obj = obj.to_str().expect("utf-8");
    let walk = walk();
    let w = warnings_of(&[
        "skin", &walk, "--detail", "500", "--rest", "--hide", "Hipz", "-o", obj,
    ]);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("mannequin: --hide \"Hipz\" matches no group") && w[0].contains("Hips, "),
        "{w:?}"
    );
    // A matching pattern: no warning, and the mannequin loses those triangles.
    let triangles = |args: &[&str]| -> usize {
        let out = run(args);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        assert!(!stderr(&out).contains("warning:"), "{}", stderr(&out));
        let text = std::fs::read_to_string(obj).expect("the OBJ");
        text.lines().filter(|l| l.starts_with("f ")).count()
    };
    let all = triangles(&["skin", &walk, "--detail", "500", "--rest", "-o", obj]);
    let some = triangles(&[
        "skin", &walk, "--detail", "500", "--rest", "--hide", "Left*", "-o", obj,
    ]);
    assert!(some < all && some > all / 3, "{some} of {all}");
    // render's summary counts what it drew: hidden groups drop their vertices from it as well
    // as their triangles (it used to count every vertex of the mesh).
    let png = dir.join("x.png");
    let png = png.to_str().expect("utf-8");
    let summary = |hide: &[&str]| -> (usize, usize) {
        let mut args = vec!["render", &walk, "--detail", "500", "--frame", "0"];
        args.extend(["--size", "64x36", "-o", png]);
        args.extend(hide);
        let out = run(&args);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        let text = String::from_utf8_lossy(&out.stdout).to_string();
        let number = |word: &str| -> usize {
            let at = text
                .find(word)
                .unwrap_or_else(|| panic!("{word} in {text}"));
            let before = text[..at].trim_end();
            let digits = before.rsplit(' ').next().unwrap_or("");
            digits
                .parse()
                .unwrap_or_else(|_| panic!("a number before {word}: {text}"))
        };
        (number(" vertices"), number(" triangles"))
    };
    let (v_all, t_all) = summary(&[]);
    let (v_some, t_some) = summary(&["--hide", "Left*"]);
    assert!(
        v_some < v_all && t_some < t_all,
        "{v_some}/{v_all} vertices, {t_some}/{t_all}"
    );
    // On an OBJ, the groups listed are the file's.
    let mesh = dir.join("tri.obj");
    std::fs::write(&mesh, "v 0 0 0\nv 1 0 0\nv 0 1 0\ng Hips\nf 1 2 3\n").expect("write");
    let w = warnings_of(&[
        "bind",
        &walk,
        "--mesh",
        mesh.to_str().expect("utf-8"),
        "--hide",
        "helper-*",
    ]);
    assert!(
        w.iter()
            .any(|l| l
                .contains("tri.obj: --hide \"helper-*\" matches no group; the groups are: Hips")),
        "{w:?}"
    );
}

/// A mesh whose size does not fit the skeleton is a warning naming `--scale` in every command
/// that binds (it renders torn otherwise); a mesh that fits gets none.
#[test]
fn a_mesh_that_does_not_fit_the_skeleton_warns_naming_scale() {
    let dir = scratch("fit");
    let walk = walk();
    // A quad a tenth of the walk's height (its skeleton is about 174 units tall).
    let small = dir.join("small.obj");
    std::fs::write(
        &small,
        "v -5 0 0\nv 5 0 0\nv 5 17.4 0\nv -5 17.4 0\nf 1 2 3 4\n",
    )
    .expect("write");
    let small = small.to_str().expect("utf-8");
    let (obj, png) = (dir.join("x.obj"), dir.join("x.png"));
    let (obj, png) = (obj.to_str().expect("utf-8"), png.to_str().expect("utf-8"));
    for args in [
        vec!["bind", &walk, "--mesh", small],
        vec!["skin", &walk, "--mesh", small, "--rest", "-o", obj],
        vec![
            "render", &walk, "--mesh", small, "--size", "32x24", "-o", png,
        ],
    ] {
        let w = warnings_of(&args);
        assert_eq!(w.len(), 1, "{args:?}: {w:?}");
        assert!(
            w[0].contains("small.obj: the mesh does not fit the skeleton (it is 0.10 times")
                && w[0].contains("--scale 0.1000"),
            "{w:?}"
        );
    }
    // The mannequin written as an OBJ fits its own skeleton.
    let mannequin = dir.join("m.obj");
    let mannequin = mannequin.to_str().expect("utf-8");
    assert!(warnings_of(&["mannequin", &walk, "--detail", "2000", "-o", mannequin]).is_empty());
    assert!(warnings_of(&["bind", &walk, "--mesh", mannequin]).is_empty());
    // Real data: MakeHuman's proxy on a CMU walk (16 of 31 joints get no vertex).
    let Some(assets) = common::assets("the proxy-on-CMU fit warning") else {
        return;
    };
    let clip = assets.join("bvh/pybvh__cmu_12_01_walk.bvh");
    let proxy = assets.join("mesh/makehuman-hm08/proxy741.obj");
    let w = warnings_of(&[
        "bind",
        clip.to_str().expect("utf-8"),
        "--mesh",
        proxy.to_str().expect("utf-8"),
    ]);
    assert!(
        w.len() == 1 && w[0].contains("joints got no vertex") && w[0].contains("--scale"),
        "{w:?}"
    );
}

/// Output names are checked before any work: a folder named like a file is called a folder,
/// a screenshot must be a PNG, a missing folder is named.
#[test]
fn output_names_are_checked_first_and_a_folder_is_called_a_folder() {
    let dir = scratch("outputs");
    let walk = walk();
    let isdir = dir.join("isdir.png");
    std::fs::create_dir_all(&isdir).expect("mkdir");
    let isdir = isdir.to_str().expect("utf-8");
    let err = one_line_error(&["render", &walk, "-o", isdir]);
    assert!(
        err.contains("isdir.png: is a folder, not a .png file"),
        "{err}"
    );
    let err = one_line_error(&["render", &walk, "--all", "-o", isdir]);
    assert!(err.contains("is a folder, not a .png file"), "{err}");
    let err = one_line_error(&["skin", &walk, "--rest", "-o", isdir]);
    assert!(
        err.contains("isdir.png: is a folder; name an .obj file"),
        "{err}"
    );
    let err = one_line_error(&["mannequin", &walk, "-o", isdir]);
    assert!(err.contains("is a folder"), "{err}");
    // A folder that is not there is said to be missing; a file where a folder should be, not a
    // folder.
    let missing = dir.join("no/such/x.png");
    let err = one_line_error(&["render", &walk, "-o", missing.to_str().expect("utf-8")]);
    assert!(
        err.contains("such does not exist (make the folder first)"),
        "{err}"
    );
    let file = dir.join("a-file");
    std::fs::write(&file, b"not a folder").expect("write a file");
    let under_file = file.join("x.png");
    let err = one_line_error(&["render", &walk, "-o", under_file.to_str().expect("utf-8")]);
    assert!(err.contains("a-file is not a folder"), "{err}");
    let err = one_line_error(&["skin", &walk, "--rest", "-o", "no/such/x.obj"]);
    assert!(
        err.contains("does not exist (make the folder first)"),
        "{err}"
    );
    // Checked before the viewer opens (there need be no display for this).
    let err = one_line_error(&[
        "view",
        &walk,
        "--exit-after-frames",
        "1",
        "--screenshot",
        "x.jpg",
    ]);
    assert!(err.contains("x.jpg: --screenshot writes PNG"), "{err}");
}

/// The device line is not part of an error (the full-stdout tests above see exactly one line
/// from `render` and `demo`): it comes with `-v` or `--stats`, and never with `--quiet`.
#[test]
fn the_device_line_comes_with_verbose_and_never_with_quiet() {
    let dir = scratch("device");
    let png = dir.join("x.png");
    let png = png.to_str().expect("utf-8");
    let walk = walk();
    let base = [
        "render",
        walk.as_str(),
        "--detail",
        "500",
        "--size",
        "32x24",
        "-o",
        png,
    ];
    let device_lines = |extra: &[&str]| {
        let mut args = base.to_vec();
        args.extend(extra);
        let out = run(&args);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        stderr(&out)
            .lines()
            .filter(|l| l.contains("using device"))
            .count()
    };
    assert_eq!(device_lines(&[]), 0);
    assert_eq!(device_lines(&["-v"]), 1);
    assert_eq!(device_lines(&["--stats"]), 1);
    assert_eq!(device_lines(&["--verbose", "--quiet"]), 0);
}

/// Every count a user types has stated limits, enforced in one line before any work.
#[test]
fn counts_outside_their_limits_are_one_line_errors() {
    let walk = walk();
    let w = walk.as_str();
    for (args, expected) in [
        (
            vec!["render", w, "--all", "--speed", "0", "-o", "x.gif"],
            "--speed 0: must be 0.01 to 100",
        ),
        (
            vec!["render", w, "--all", "--speed", "1000", "-o", "x.gif"],
            "--speed 1000: must be 0.01 to 100",
        ),
        (
            vec!["render", w, "--all", "--fps", "0", "-o", "x.gif"],
            "--fps 0: must be above 0",
        ),
        (
            vec!["render", w, "--all", "--fps", "101", "-o", "x/"],
            "at most 100",
        ),
        (
            vec!["render", w, "--detail", "10", "-o", "x.png"],
            "--detail 10: the mannequin takes 64 to",
        ),
        (
            vec!["view", w, "--speed", "0"],
            "--speed 0: must be 0.01 to 100",
        ),
        (
            vec!["view", w, "--exit-after-frames", "0"],
            "--exit-after-frames 0: must be 1 to 1000000",
        ),
        (
            vec!["bench", "--frames", "0"],
            "--frames 0: must be 10 to 100000",
        ),
        (
            vec!["bench", "--warmup", "1"],
            "--warmup 1: must be 3 to 1000",
        ),
    ] {
        let err = one_line_error(&args);
        assert!(err.contains(expected), "{args:?}: {err}");
    }
}

/// One picture frames the figure in its pose; `--fixed-camera` keeps the whole clip's framing,
/// what every one-picture golden showed before (`tests/golden/cmu_12_01_walk-100-fixed.png` is
/// the old `cmu_12_01_walk-100.png`, kept: a CMU walk travels, so its figure was about 1% of
/// the picture).
#[test]
fn one_picture_frames_the_pose_and_fixed_camera_keeps_the_whole_path() {
    let Some(assets) = common::assets("the one-picture camera test") else {
        return;
    };
    let dir = scratch("camera");
    let cmu = assets.join("bvh/pybvh__cmu_12_01_walk.bvh");
    let render = |extra: &[&str], name: &str| {
        let out = dir.join(name);
        let mut args = vec!["render", cmu.to_str().expect("utf-8"), "--frame", "100"];
        args.extend(["--size", "320x180", "--shadows", "off"]);
        args.extend(extra);
        args.extend(["-o", out.to_str().expect("utf-8")]);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        image::open(&out).expect("png").to_rgba8()
    };
    let old = image::open(format!(
        "{}/tests/golden/cmu_12_01_walk-100-fixed.png",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("golden")
    .to_rgba8();
    // Pixels that differ clearly.
    let differing = |a: &image::RgbaImage, b: &image::RgbaImage| {
        a.pixels()
            .zip(b.pixels())
            .filter(|(p, q)| (0..3).any(|k| (p[k] as i32 - q[k] as i32).abs() > 48))
            .count()
    };
    let n = (old.width() * old.height()) as usize;
    let fixed = render(&["--fixed-camera"], "fixed.png");
    let d = differing(&fixed, &old);
    assert!(
        d * 400 < n,
        "--fixed-camera changed: {d} of {n} pixels differ"
    );
    let posed = render(&[], "posed.png");
    let d = differing(&posed, &old);
    assert!(
        d * 100 > n,
        "one picture still frames the whole path: {d} of {n} pixels differ"
    );
    // A clip of the walk (which travels far further than the figure is tall) follows it by
    // default; with --fixed-camera its first picture is the old whole-path framing.
    let first_of_clip = |extra: &[&str], name: &str| {
        let out = dir.join(name);
        let folder = format!("{}/", out.display());
        let mut args = vec![
            "render",
            cmu.to_str().expect("utf-8"),
            "--frames",
            "100..103",
        ];
        // The golden picture was drawn before shadows: compared without them.
        args.extend(["--size", "320x180", "--quiet", "--shadows", "off"]);
        args.extend(extra);
        args.extend(["-o", folder.as_str()]);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        image::open(out.join("frame_0001.png"))
            .expect("png")
            .to_rgba8()
    };
    let d = differing(&first_of_clip(&["--fixed-camera"], "fixed-clip"), &old);
    assert!(
        d * 400 < n,
        "a --fixed-camera clip changed: {d} of {n} pixels differ"
    );
    let d = differing(&first_of_clip(&[], "followed-clip"), &old);
    assert!(
        d * 100 > n,
        "the clip does not follow: {d} of {n} pixels differ"
    );
}

/// `--blend linear|dualquat` on a mesh bound one joint per vertex looks exactly like rigid: a
/// warning says so and names the flags that give weights; the mannequin (smooth weights of its
/// own) and `--blend rigid` get none. A mode that does not exist is a one-line usage error.
#[test]
fn a_blended_mode_without_weights_is_a_warning_naming_the_weight_flags() {
    let dir = scratch("blend");
    let obj = dir.join("box.obj");
    std::fs::write(
        &obj,
        "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nv 0 15 0\n\
         f 1 2 5\nf 2 3 5\nf 3 4 5\nf 4 1 5\nf 1 4 3\nf 1 3 2\n",
    )
    .expect("write obj");
    let (o, out) = (obj.to_string_lossy(), dir.join("x.obj"));
    let out = out.to_string_lossy();
    let walk = walk();
    let skin = |blend: &str, mesh: bool| {
        let mut args = vec!["skin", &walk, "--frame", "3", "--blend", blend, "-o", &out];
        if mesh {
            args.extend(["--mesh", &o, "--scale", "0.1"]);
        }
        warnings_of(&args)
    };
    let w = skin("linear", true);
    assert!(
        w.iter().any(|l| l.contains("--blend linear")
            && l.contains("one joint")
            && l.contains("--bind smooth")),
        "{w:?}"
    );
    assert!(!skin("rigid", true).iter().any(|l| l.contains("--blend")));
    assert!(!skin("dualquat", false)
        .iter()
        .any(|l| l.contains("--blend")));
    // A usage error: one line and the usage hint, exit 2.
    let bad = run(&["skin", &walk, "--frame", "3", "--blend", "lbs", "-o", &out]);
    let e = stderr(&bad);
    assert_eq!(bad.status.code(), Some(2), "{e}");
    assert!(
        e.lines()
            .next()
            .is_some_and(|l| l.contains("rigid, linear, dualquat or auto")),
        "{e}"
    );
    assert_eq!(e.lines().count(), 2, "{e}");
}

/// `--hide` is bounded: at most 1,000 patterns (a one-line error beyond), and the patterns that
/// match nothing are one warning line, not one line each (20,000 patterns gave 20,000 lines).
#[test]
fn hide_patterns_are_bounded_and_the_unmatched_are_one_warning() {
    let dir = scratch("hide-many");
    let obj = dir.join("x.obj");
    let obj = obj.to_str().expect("utf-8");
    let walk = walk();
    let mut args: Vec<String> = ["skin", &walk, "--detail", "500", "--rest", "-o", obj]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for i in 0..1000 {
        args.push("--hide".into());
        args.push(format!("nothing-{i}"));
    }
    // One of them matches: its triangles go, and it is not among the unmatched.
    args.push("--hide".into());
    args.push("Left*".into());
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let err = one_line_error(&refs);
    assert!(
        err.contains("--hide given 1001 times; it takes at most 1000 patterns"),
        "{err}"
    );
    let refs: Vec<&str> = refs
        .iter()
        .enumerate()
        .filter(|&(k, _)| !(7..=8).contains(&k)) // drop one pattern: 1000 in all
        .map(|(_, a)| *a)
        .collect();
    let w = warnings_of(&refs);
    assert_eq!(w.len(), 1, "{}", w.join("\n"));
    assert!(
        w[0].contains("mannequin: --hide \"nothing-1\", \"nothing-2\"")
            && w[0].contains(", and 994 more match no group; the groups are: Hips, "),
        "{}",
        w[0]
    );
    assert!(!w[0].contains("Left*"), "{}", w[0]);
}

/// A one-joint BVH standing in a small tent of triangles.
fn one_joint_rig(dir: &std::path::Path) -> (String, String) {
    let bvh = dir.join("one.bvh");
    std::fs::write(
        &bvh,
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n \
         End Site\n {\n  OFFSET 0 10 0\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0\n0 0 10\n",
    )
    .expect("write bvh");
    let obj = dir.join("tent.obj");
    std::fs::write(
        &obj,
        "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nv 0 10 0\n\
         f 1 2 5\nf 2 3 5\nf 3 4 5\nf 4 1 5\nf 1 4 3\nf 1 3 2\n",
    )
    .expect("write obj");
    (
        bvh.to_string_lossy().into_owned(),
        obj.to_string_lossy().into_owned(),
    )
}

/// `--bind smooth` whose weights came out one joint per vertex (a skeleton of one joint) used
/// to be told "give weights with ... --bind smooth": the warning now says why they are rigid,
/// and does not recommend the flag that was given.
#[test]
fn smooth_weights_that_came_out_rigid_are_explained_not_recommended() {
    let dir = scratch("smooth-rigid");
    let (bvh, obj) = one_joint_rig(&dir);
    let out = dir.join("x.obj");
    let w = warnings_of(&[
        "skin",
        &bvh,
        "--mesh",
        &obj,
        "--bind",
        "smooth",
        "--frame",
        "1",
        "-o",
        out.to_str().expect("utf-8"),
    ]);
    let line = w
        .iter()
        .find(|l| l.contains("--blend linear"))
        .unwrap_or_else(|| panic!("no blend warning: {w:?}"));
    assert!(
        line.contains("every vertex has one joint") && line.contains("skeleton of one joint"),
        "{line}"
    );
    assert!(!line.contains("--bind smooth"), "{line}");
}

/// Bone heat has a vertex budget: a mesh over it is refused in one line naming the file, the
/// count and the alternatives, before the solve allocates anything (1.96M vertices took 4 GB).
#[test]
fn smooth_binding_refuses_a_mesh_over_its_vertex_budget() {
    let dir = scratch("smooth-budget");
    let obj = dir.join("scan.obj");
    let vertices = 1_000_001;
    let mut text = String::with_capacity(vertices * 8 + 16);
    for i in 0..vertices {
        text += if i % 2 == 0 { "v 0 0 0\n" } else { "v 1 9 0\n" };
    }
    text += "v 0 1 0\nf 1 2 3\n";
    std::fs::write(&obj, text).expect("write obj");
    let (bvh, _) = one_joint_rig(&dir);
    let obj = obj.to_str().expect("utf-8");
    let err = one_line_error(&["bind", &bvh, "--mesh", obj, "--bind", "smooth"]);
    assert!(
        err.contains(
            "scan.obj: --bind smooth: 1000002 vertices, more than bone heat takes (1000000"
        ) && err.contains("--bind nearest")
            && err.contains("weights=FILE"),
        "{err}"
    );
}

/// glTF and FBX files, as the mesh or as the clip, are named as such with the next step, by
/// their content or their extension.
#[test]
fn gltf_and_fbx_files_are_named_with_the_next_step() {
    let dir = scratch("foreign");
    let walk = walk();
    let gltf = dir.join("character.gltf");
    std::fs::write(
        &gltf,
        "{\n  \"asset\": {\"version\": \"2.0\"},\n  \"nodes\": []\n}\n",
    )
    .expect("write");
    let glb = dir.join("character.bin");
    std::fs::write(&glb, b"glTF\x02\x00\x00\x00\xc0\x04\x00\x00JSON{\"asset\"").expect("write");
    let fbx = dir.join("walk.txt");
    std::fs::write(
        &fbx,
        "; FBX 7.4.0 project file\nFBXHeaderExtension:  {\n}\n",
    )
    .expect("write");
    let fbx_binary = dir.join("walk.fbx");
    std::fs::write(&fbx_binary, b"Kaydara FBX Binary  \x00\x1a\x00").expect("write");
    let named = dir.join("empty.FBX");
    std::fs::write(&named, "").expect("write");
    let s = |p: &std::path::Path| p.to_str().expect("utf-8").to_string();
    for (args, name, what) in [
        (
            vec!["bind".to_string(), walk.clone(), "--mesh".into(), s(&glb)],
            "character.bin",
            "a glTF binary",
        ),
        // (`info` reads a `.gltf` as a character playing its own animation; `retarget`
        // takes a BVH clip.)
        (
            vec![
                "retarget".to_string(),
                s(&gltf),
                "--to".into(),
                walk.clone(),
                "-o".into(),
                s(&dir.join("out.bvh")),
            ],
            "character.gltf",
            "a glTF file",
        ),
        (
            vec!["info".to_string(), s(&glb)],
            "character.bin",
            "a glTF binary",
        ),
        (vec!["info".to_string(), s(&fbx)], "walk.txt", "an FBX file"),
        (
            vec!["info".to_string(), s(&fbx_binary)],
            "walk.fbx",
            "an FBX file",
        ),
        (
            vec!["bind".to_string(), walk.clone(), "--mesh".into(), s(&named)],
            "empty.FBX",
            "an FBX file",
        ),
    ] {
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let err = one_line_error(&refs);
        assert!(
            err.contains(&format!("{name}: is {what}")),
            "{args:?}: {err}"
        );
        let next = if what.starts_with("an FBX") {
            "export the character as glTF (File > Export > glTF 2.0) and the animation as BVH"
        } else {
            "a character, not a clip or an OBJ mesh: give it as --mesh beside a BVH clip"
        };
        assert!(err.contains(next), "{args:?}: {err}");
    }
}

/// A binary file given as the clip is refused on its first 4 KiB, as "not a text BVH file".
#[test]
fn a_binary_clip_is_not_a_text_bvh_file() {
    let dir = scratch("binary");
    let bin = dir.join("video.bvh");
    let mut bytes = b"HIERARCHY\nROOT Hips\n".to_vec();
    bytes.extend(std::iter::repeat_n(0u8, 1 << 20));
    std::fs::write(&bin, &bytes).expect("write");
    let err = one_line_error(&["info", bin.to_str().expect("utf-8")]);
    assert!(
        err.contains("video.bvh: not a text BVH file: byte 0x00 on line 3"),
        "{err}"
    );
}

/// Control characters in file and joint names are printed escaped, never raw: an ESC in a
/// message would drive the terminal.
#[test]
fn control_characters_in_names_are_printed_escaped() {
    let dir = scratch("escapes");
    // A missing file whose name holds an ESC and a tab.
    let missing = dir.join("evil\u{1b}[2J\tname.bvh");
    let err = one_line_error(&["info", missing.to_str().expect("utf-8")]);
    assert!(
        err.contains("evil\\x1b[2J\\tname.bvh: cannot read"),
        "{err}"
    );
    assert!(!err.contains('\u{1b}'), "{err:?}");
    // A joint whose name holds an ESC, in `info`'s tree and in a warning.
    let bvh = dir.join("joint.bvh");
    std::fs::write(
        &bvh,
        "HIERARCHY\nROOT Hi\u{1b}[31mps\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n \
         JOINT Hi\u{1b}[31mps\n {\n  OFFSET 0 5 0\n  End Site\n  {\n   OFFSET 0 5 0\n  }\n }\n}\n\
         MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n",
    )
    .expect("write");
    let out = run(&["info", bvh.to_str().expect("utf-8")]);
    let (stdout, err) = (String::from_utf8_lossy(&out.stdout), stderr(&out));
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        !stdout.contains('\u{1b}') && !err.contains('\u{1b}'),
        "{stdout:?} {err:?}"
    );
    assert!(stdout.contains("Hi\\x1b[31mps  [Zrotation"), "{stdout}");
    assert!(
        err.contains("duplicate joint name \"Hi\\x1b[31mps\""),
        "{err}"
    );
}

/// `-o` naming one of the command's inputs is refused before any work, however the input is
/// named (the same path, a symlink to it); the input is left as it was. An OBJ command given
/// an image, clip, glTF or weight file name is refused too; other names are the user's.
#[test]
fn an_output_that_is_an_input_is_refused_and_the_input_kept() {
    let dir = scratch("output-is-input");
    let clip = dir.join("c.bvh");
    std::fs::copy(walk(), &clip).expect("copy the clip");
    let before = std::fs::read(&clip).expect("read");
    let clip_s = clip.to_str().expect("utf-8");
    let mesh = dir.join("m.obj");
    let mesh_s = mesh.to_str().expect("utf-8");
    let made = run(&["mannequin", clip_s, "--detail", "200", "-o", mesh_s]);
    assert_eq!(made.status.code(), Some(0), "{}", stderr(&made));
    let mesh_before = std::fs::read(&mesh).expect("read");
    let link = dir.join("link");
    #[cfg(unix)]
    std::os::unix::fs::symlink(&clip, &link).expect("symlink");
    let link_s = link.to_str().expect("utf-8");
    let weights = dir.join("w.mhw");
    std::fs::write(&weights, b"{\"weights\": {}}").expect("write");
    let weights_s = weights.to_str().expect("utf-8");
    let bind_weights = format!("weights={weights_s}");
    for args in [
        vec!["skin", clip_s, "--frame", "0", "-o", link_s],
        vec!["mannequin", clip_s, "-o", link_s],
        vec!["skin", clip_s, "--mesh", mesh_s, "--rest", "-o", mesh_s],
        vec![
            "skin",
            clip_s,
            "--bind",
            &bind_weights,
            "--rest",
            "-o",
            weights_s,
        ],
        vec!["render", clip_s, "--mesh", mesh_s, "-o", mesh_s],
        vec!["render", clip_s, clip_s, "--crowd", "2", "-o", link_s],
    ] {
        let err = one_line_error(&args);
        assert!(err.contains("-o names an input"), "{args:?}: {err}");
    }
    assert_eq!(std::fs::read(&clip).expect("read"), before);
    assert_eq!(std::fs::read(&mesh).expect("read"), mesh_before);
    for name in ["x.png", "x.GIF", "x.bvh", "x.glb", "x.gltf", "x.mhw"] {
        let out = dir.join(name);
        let out = out.to_str().expect("utf-8");
        for command in ["skin", "mannequin"] {
            let mut args = vec![command, clip_s, "-o", out];
            if command == "skin" {
                args.push("--rest");
            }
            let err = one_line_error(&args);
            assert!(
                err.contains(&format!("{command} writes OBJ: name a .obj file")),
                "{err}"
            );
        }
    }
    let txt = dir.join("x.txt");
    let out = run(&[
        "mannequin",
        clip_s,
        "--detail",
        "200",
        "-o",
        txt.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
}

/// A real clip followed by a 1 GiB tail of zeros (sparse: it takes no disk) is read up to its
/// first NUL, not whole: `info` warns about the data after the frames, as it did, but in
/// moments and in the memory of the text (the child runs under a 512 MB address-space limit;
/// reading the whole file needed 1 GiB).
#[cfg(unix)]
#[test]
fn a_clip_with_a_huge_tail_of_zeros_is_read_up_to_its_first_nul() {
    let dir = scratch("huge-tail");
    let clip = dir.join("t.bvh");
    std::fs::copy(walk(), &clip).expect("copy the clip");
    let file = std::fs::OpenOptions::new()
        .write(true)
        .open(&clip)
        .expect("open");
    file.set_len(1 << 30).expect("a sparse tail");
    drop(file);
    let started = std::time::Instant::now();
    let out = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 512000 && exec \"$0\" info \"$1\"")
        .arg(env!("CARGO_BIN_EXE_vkskin"))
        .arg(&clip)
        .output()
        .expect("run vkskin");
    let seconds = started.elapsed().as_secs_f64();
    let err = stderr(&out);
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        err.contains("data after the 73 declared frames is ignored") && err.contains("byte 0x00"),
        "{err}"
    );
    assert!(seconds < 20.0, "took {seconds} s");
}

/// An OBJ given where the clip goes is named as one, with the fix, whether its name says so or
/// only its first lines (after `#` comments); clap-level parsing said `expected HIERARCHY ...
/// found "#"`.
#[test]
fn an_obj_given_as_the_clip_is_named_with_the_fix() {
    let dir = scratch("obj-as-clip");
    let mesh = dir.join("m.obj");
    std::fs::write(
        &mesh,
        "# made by hand\n\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .expect("write");
    let text = dir.join("m.txt");
    std::fs::copy(&mesh, &text).expect("copy");
    for (file, png) in [(&mesh, "a.png"), (&text, "b.png")] {
        let file = file.to_str().expect("utf-8");
        let png = dir.join(png);
        let err = one_line_error(&["render", file, "-o", png.to_str().expect("utf-8")]);
        assert!(
            err.contains(&format!(
                "{file}: an OBJ mesh, not a BVH clip: give it as --mesh {file} with a BVH clip"
            )),
            "{err}"
        );
        let err = one_line_error(&["info", file]);
        assert!(err.contains("an OBJ mesh, not a BVH clip"), "{err}");
    }
}

/// Bone heat on a piece of nearly collinear triangles fails its factorisation: the message was
/// faer's debug text (`Numeric(NonPositivePivot { index: 4 })`); it is a sentence naming the
/// mesh and the way round.
#[test]
fn bone_heat_on_degenerate_triangles_says_what_to_do() {
    let dir = scratch("heat-degenerate");
    let mesh = dir.join("thin.obj");
    std::fs::write(
        &mesh,
        "v 0 0 0\nv 0 1.7 0\nv 0.3 1 0\n\
         v 0.0 0.9999999864464444 0.0999999999985573\n\
         v 0.1 1.0000000050232594 0.10000000000401332\n\
         v 0.2 1.000000000001643 0.09999999996351978\n\
         v 0.30000000000000004 1.00000000223719 0.0999999916338287\n\
         f 1 2 3\nf 4 5 6\nf 5 6 7\nf 4 5 6\nf 5 6 7\nf 4 5 7\nf 4 6 7\n",
    )
    .expect("write");
    let mesh = mesh.to_str().expect("utf-8");
    let out = dir.join("o.obj");
    let out = run(&[
        "skin",
        &walk(),
        "--mesh",
        mesh,
        "--bind",
        "smooth",
        "--rest",
        "-o",
        out.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    let line = err
        .lines()
        .find(|l| l.starts_with("vkskin: "))
        .expect("an error line");
    assert!(
        line.contains(mesh) && line.contains("degenerate") && line.contains("--bind nearest"),
        "{line}"
    );
    assert!(!line.contains("Pivot") && !line.contains('{'), "{line}");
}

/// A clip with a skeleton and a frame time far from ordinary: `info` printed `duration 0.000
/// s`, `(0.000 fps)` and bounds of all `0.000`. They carry significant digits now, and an
/// ordinary clip's lines are as they were.
#[test]
fn info_prints_tiny_and_huge_numbers_with_significant_digits() {
    let dir = scratch("info-digits");
    let tiny = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
                JOINT Leg\n{\nOFFSET 0 -1e-9 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
                End Site\n{\nOFFSET 0 -1e-9 0\n}\n}\n}\nMOTION\nFrames: 2\n\
                Frame Time: FT\n0 0 0 0 0 0\n0 0 0 10 0 0\n";
    let info = |name: &str, frame_time: &str| {
        let path = dir.join(name);
        std::fs::write(&path, tiny.replace("FT", frame_time)).expect("write");
        let out = run(&["info", path.to_str().expect("utf-8")]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let fast = info("fast.bvh", "0.000001");
    assert!(fast.contains("duration 1.000e-6 s"), "{fast}");
    assert!(
        fast.contains("min [0.000, -2.000e-9, 0.000]  max [1.736e-10, 0.000, 0.000]"),
        "{fast}"
    );
    let slow = info("slow.bvh", "3600");
    assert!(slow.contains("(2.778e-4 fps)"), "{slow}");
    let out = run(&["info", &walk()]);
    let walk = String::from_utf8_lossy(&out.stdout);
    assert!(
        walk.contains("(30.000 fps), duration 2.400 s")
            && walk.contains("bounds:      min [-39.538, -5.167, -46.085]"),
        "{walk}"
    );
}

/// A frame whose rotation overflows (3e38) left the bounds quietly, exit 0 and no word: `info`
/// now warns, naming the frame and joint as `pose` does, and that the bounds leave it out.
#[test]
fn info_warns_of_a_frame_that_is_not_finite() {
    let dir = scratch("info-overflow");
    let path = dir.join("big.bvh");
    std::fs::write(
        &path,
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
         JOINT Leg\n{\nOFFSET 0 -1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
         End Site\n{\nOFFSET 0 -1 0\n}\n}\n}\nMOTION\nFrames: 2\nFrame Time: 0.04\n\
         0 0 0 3e38 3e38 0\n0 0 0 10 0 0\n",
    )
    .expect("write");
    let warnings = warnings_of(&["info", path.to_str().expect("utf-8")]);
    let warning = warnings
        .iter()
        .find(|w| w.contains("not finite"))
        .unwrap_or_else(|| panic!("no warning: {warnings:?}"));
    assert!(
        warning.contains("frame 0, joint \"Leg\"")
            && warning.contains("the bounds leave out the frames that are not finite"),
        "{warning}"
    );
    // An ordinary clip has no such warning.
    let walk = warnings_of(&["info", &walk()]);
    assert!(walk.iter().all(|w| !w.contains("not finite")), "{walk:?}");
}
