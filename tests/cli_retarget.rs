//! `vkskin map`, `vkskin retarget` and a character given as `--mesh`, as a user meets them,
//! on files made here (no shared assets): the built-in walk (`vkskin demo-bvh`) and an A-pose
//! mannequin with Mixamo names and other proportions, written as a skinned `.glb`
//! (`tests/common/character.rs`).
//!
//! Every refusal is one line on stderr naming the file, exit 2, and nothing written.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::character::{self as ch, APose, Naming};
use vkskin::anim::{bvh, Motion};

fn vkskin(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_vkskin"));
    c.current_dir(dir)
        .env("VKSKIN_VALIDATION", "1")
        .env_remove("VKSKIN_LOG");
    c
}

fn run(dir: &Path, args: &[&str]) -> Output {
    vkskin(dir).args(args).output().expect("run vkskin")
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A success: exit 0, and its stdout.
fn ok(dir: &Path, args: &[&str]) -> String {
    let out = run(dir, args);
    assert_eq!(out.status.code(), Some(0), "{args:?}: {}", stderr(&out));
    stdout(&out)
}

/// A refusal: exit 2, nothing on stdout, one line on stderr that names `names`; `output` (the
/// `-o` file) not written, nor anything else in `dir`. Returns the line.
fn refused(dir: &Path, args: &[&str], names: &str, output: &str) -> String {
    let before = common::names(dir);
    let out = run(dir, args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(out.stdout.is_empty(), "{args:?}: {}", stdout(&out));
    assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    assert!(err.starts_with("vkskin: "), "{args:?}: {err}");
    assert!(err.contains(names), "{args:?}: names {names}: {err}");
    assert!(!dir.join(output).exists(), "{args:?}: wrote {output}");
    assert_eq!(common::names(dir), before, "{args:?}: left files behind");
    err.trim_end().to_string()
}

/// The scratch folder `name`, with `walk.bvh` (written by `vkskin demo-bvh`) and `apose.glb`
/// (the A-pose mannequin, in metres).
fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli_retarget-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    ok(&dir, &["demo-bvh", "-o", "walk.bvh"]);
    let character = ch::apose_character(&APose::default(), 2000);
    std::fs::write(dir.join("apose.glb"), ch::character_glb(&character, 0.01)).expect("write");
    dir
}

/// The A-pose character's vertex count (as `scratch` wrote it).
fn apose_vertices() -> usize {
    ch::apose_character(&APose::default(), 2000)
        .mesh
        .positions
        .len()
}

fn read_bvh(dir: &Path, file: &str) -> vkskin::anim::Bvh {
    bvh::load(&dir.join(file)).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn map_lists_the_humanoid_bones_of_a_glb_and_of_a_bvh() {
    let dir = scratch("map");
    let text = ok(&dir, &["map", "apose.glb"]);
    assert!(text.contains("apose.glb"), "{text}");
    assert!(text.contains("all 15 required"), "{text}");
    for joint in [
        "mixamorig:Hips",
        "mixamorig:LeftArm",
        "mixamorig:RightUpLeg",
    ] {
        assert!(text.contains(joint), "{joint}: {text}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&ok(&dir, &["map", "apose.glb", "--json"])).expect("JSON");
    assert_eq!(json["file"], "apose.glb", "{json}");
    assert_eq!(json["bones"]["hips"], "mixamorig:Hips", "{json}");
    assert_eq!(json["bones"]["leftUpperArm"], "mixamorig:LeftArm", "{json}");
    assert_eq!(
        json["bones"]["rightLowerLeg"], "mixamorig:RightLeg",
        "{json}"
    );
    assert_eq!(json["bones"]["leftToes"], "mixamorig:LeftToeBase", "{json}");
    assert!(json["missing"].is_array(), "{json}");
    assert_eq!(json["missing_required"], serde_json::json!([]), "{json}");
    // Every missing bone is a bone key whose value is null.
    for m in json["missing"].as_array().expect("missing") {
        let m = m.as_str().expect("a bone name");
        assert!(json["bones"][m].is_null(), "{m}: {json}");
    }

    let text = ok(&dir, &["map", "walk.bvh"]);
    assert!(text.contains("all 15 required"), "{text}");
    let json: serde_json::Value =
        serde_json::from_str(&ok(&dir, &["map", "walk.bvh", "--json"])).expect("JSON");
    assert_eq!(json["bones"]["leftUpperArm"], "LeftArm", "{json}");
    assert_eq!(json["bones"]["head"], "Head", "{json}");
}

#[test]
fn retarget_writes_the_clip_on_the_characters_skeleton() {
    let dir = scratch("onto-glb");
    let text = ok(
        &dir,
        &["retarget", "walk.bvh", "--to", "apose.glb", "-o", "out.bvh"],
    );
    assert!(text.starts_with("wrote out.bvh"), "{text}");
    let walk = read_bvh(&dir, "walk.bvh");
    let out = read_bvh(&dir, "out.bvh");
    assert_eq!(out.motion.frame_count, walk.motion.frame_count);
    assert_eq!(out.motion.frame_time, walk.motion.frame_time);
    let names: Vec<&str> = out
        .skeleton
        .joints
        .iter()
        .map(|j| j.name.as_str())
        .collect();
    let want: Vec<&str> = walk
        .skeleton
        .joints
        .iter()
        .map(|j| ch::renamed(&j.name, Naming::Mixamo))
        .collect();
    assert_eq!(names, want, "the target's joints");
    // `vkskin info` reads it back: same frames, same frame time.
    let info = ok(&dir, &["info", "out.bvh"]);
    let walk_info = ok(&dir, &["info", "walk.bvh"]);
    let frames = |s: &str| {
        s.lines()
            .find(|l| l.starts_with("frames:"))
            .map(str::to_string)
            .unwrap_or_else(|| panic!("no frames line: {s}"))
    };
    assert_eq!(frames(&info), frames(&walk_info));
    assert!(info.contains("mixamorig:LeftForeArm"), "{info}");
    // And the directions are the walk's (the issue's measures, on the file the command wrote;
    // the glb is in metres, the walk in centimetres).
    let target = vkskin::character::load(&dir.join("apose.glb"), &Default::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let m = ch::measure(
        &std::fs::read_to_string(dir.join("walk.bvh")).expect("read"),
        &ch::CMU,
        &target.skeleton,
        &std::fs::read_to_string(dir.join("out.bvh")).expect("read"),
        &ch::bones(Naming::Mixamo),
        &["mixamorig:LeftFoot", "mixamorig:RightToeBase"],
        "retarget walk.bvh --to apose.glb",
    );
    m.check();
    assert!((m.legs_ratio - 0.012).abs() < 1e-4, "{m:?}");
}

#[test]
fn retarget_onto_another_bvh() {
    let dir = scratch("onto-bvh");
    // The A-pose skeleton with Rigify names, as a one-frame BVH (its rest pose is the target).
    let skeleton = ch::apose_walk(&APose {
        naming: Naming::Rigify,
        ..APose::default()
    });
    let channels = skeleton.channel_count();
    let mut values = vec![0.0; channels];
    values[..3].copy_from_slice(&skeleton.joints[0].offset.to_array());
    let motion = Motion {
        frame_time: 0.04,
        frame_count: 1,
        channels,
        values,
    };
    std::fs::write(
        dir.join("rigify.bvh"),
        bvh::write::write(&skeleton, &motion),
    )
    .expect("write");
    let text = ok(
        &dir,
        &[
            "retarget",
            "walk.bvh",
            "--to",
            "rigify.bvh",
            "-o",
            "out.bvh",
        ],
    );
    assert!(text.starts_with("wrote out.bvh"), "{text}");
    let walk = read_bvh(&dir, "walk.bvh");
    let out = read_bvh(&dir, "out.bvh");
    assert_eq!(out.motion.frame_count, walk.motion.frame_count);
    assert_eq!(out.motion.frame_time, walk.motion.frame_time);
    assert_eq!(out.skeleton.joints[6].name, "upper_arm.L");
    let target = vkskin::retarget::bvh_form(&read_bvh(&dir, "rigify.bvh").skeleton);
    ch::measure(
        &std::fs::read_to_string(dir.join("walk.bvh")).expect("read"),
        &ch::CMU,
        &target,
        &std::fs::read_to_string(dir.join("out.bvh")).expect("read"),
        &ch::bones(Naming::Rigify),
        &["foot.L", "toe.L", "foot.R", "toe.R"],
        "retarget walk.bvh --to rigify.bvh",
    )
    .check();
}

#[test]
fn a_glb_character_as_mesh_skins_and_binds() {
    let dir = scratch("mesh");
    let text = ok(
        &dir,
        &[
            "skin",
            "walk.bvh",
            "--mesh",
            "apose.glb",
            "--frame",
            "10",
            "-o",
            "posed.obj",
        ],
    );
    assert!(text.contains("posed.obj"), "{text}");
    let obj = std::fs::read_to_string(dir.join("posed.obj")).expect("posed.obj");
    let v = obj.lines().filter(|l| l.starts_with("v ")).count();
    assert_eq!(v, apose_vertices(), "the glb's vertices");
    // Posed in the character's frame: about the character's height (1.72 m), not the walk's.
    let ys: Vec<f32> = obj
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            l.split_whitespace()
                .nth(1)
                .expect("y")
                .parse()
                .expect("a number")
        })
        .collect();
    let h = ys.iter().fold(f32::MIN, |a, &b| a.max(b)) - ys.iter().fold(f32::MAX, |a, &b| a.min(b));
    assert!(h > 1.4 && h < 2.1, "height {h}");

    let json: serde_json::Value = serde_json::from_str(&ok(
        &dir,
        &["bind", "walk.bvh", "--mesh", "apose.glb", "--json"],
    ))
    .expect("JSON");
    let joints: Vec<&str> = json["joints"]
        .as_array()
        .expect("joints")
        .iter()
        .map(|j| j.as_str().expect("name"))
        .collect();
    assert_eq!(joints[0], "mixamorig:Hips", "{joints:?}");
    assert_eq!(joints.len(), 21);
    assert_eq!(
        json["vertex_joint"].as_array().expect("vertex_joint").len(),
        apose_vertices()
    );
    let weights = json["weights"].as_array().expect("weights");
    for w in weights.iter().take(200) {
        let sum: f64 = w
            .as_array()
            .expect("weights")
            .iter()
            .map(|x| x.as_f64().expect("a number"))
            .sum();
        assert!((sum - 1.0).abs() < 1e-3, "{w}");
    }
}

fn write(dir: &Path, name: &str, text: &str) {
    std::fs::write(dir.join(name), text).expect("write");
}

#[test]
fn a_bad_map_is_one_line_naming_it() {
    let dir = scratch("map-errors");
    let retarget = |map: &str| -> Vec<String> {
        [
            "retarget",
            "walk.bvh",
            "--to",
            "apose.glb",
            "-o",
            "out.bvh",
            "--map",
            map,
        ]
        .map(str::to_string)
        .to_vec()
    };
    let cases: [(&str, &str, &[&str]); 4] = [
        (
            "unknown-source.json",
            r#"{"LeftArm": "mixamorig:LeftArm", "NoSuchJoint": "mixamorig:Hips"}"#,
            &["NoSuchJoint", "walk.bvh"],
        ),
        (
            "unknown-target.json",
            r#"{"LeftArm": "upper_arm.L"}"#,
            &["upper_arm.L", "apose.glb"],
        ),
        (
            "two-sources.json",
            r#"{"LeftArm": "mixamorig:LeftArm", "RightArm": "mixamorig:LeftArm"}"#,
            &["LeftArm", "RightArm", "mixamorig:LeftArm"],
        ),
        (
            "not-an-object.json",
            r#"["LeftArm", "mixamorig:LeftArm"]"#,
            &["JSON object"],
        ),
    ];
    for (file, text, says) in cases {
        write(&dir, file, text);
        let args = retarget(file);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let err = refused(&dir, &args, file, "out.bvh");
        for s in says {
            assert!(err.contains(s), "{file}: says {s}: {err}");
        }
        // The same map through a character given as --mesh.
        let err = refused(
            &dir,
            &[
                "skin",
                "walk.bvh",
                "--mesh",
                "apose.glb",
                "--frame",
                "1",
                "-o",
                "posed.obj",
                "--map",
                file,
            ],
            file,
            "posed.obj",
        );
        for s in says {
            assert!(err.contains(s), "skin, {file}: says {s}: {err}");
        }
    }
    write(&dir, "not-json.json", "{\"LeftArm\": ");
    refused(
        &dir,
        &retarget("not-json.json")
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
        "not-json.json",
        "out.bvh",
    );
}

#[test]
fn a_clip_with_no_humanoid_names_the_missing_bones_and_map() {
    let dir = scratch("chain");
    write(
        &dir,
        "chain.bvh",
        "HIERARCHY\nROOT a\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition \
         Zrotation Xrotation Yrotation\n\tJOINT b\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 \
         Zrotation Xrotation Yrotation\n\t\tJOINT c\n\t\t{\n\t\t\tOFFSET 0 10 0\n\t\t\tCHANNELS 3 \
         Zrotation Xrotation Yrotation\n\t\t\tEnd Site\n\t\t\t{\n\t\t\t\tOFFSET 0 10 0\n\t\t\t}\n\
         \t\t}\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0 0 0 0\n0 0 0 10 0 0 \
         0 0 0 0 0 0\n",
    );
    let err = refused(
        &dir,
        &[
            "retarget",
            "chain.bvh",
            "--to",
            "apose.glb",
            "-o",
            "out.bvh",
        ],
        "chain.bvh",
        "out.bvh",
    );
    assert!(err.contains("--map"), "{err}");
    assert!(
        err.contains("hips") || err.contains("Hips"),
        "names the missing bones: {err}"
    );
    let err = refused(
        &dir,
        &[
            "skin",
            "chain.bvh",
            "--mesh",
            "apose.glb",
            "--frame",
            "0",
            "-o",
            "posed.obj",
        ],
        "chain.bvh",
        "posed.obj",
    );
    assert!(err.contains("--map"), "{err}");
    // `map` on it says what is missing, and succeeds (it is a report, not a refusal).
    let text = ok(&dir, &["map", "chain.bvh"]);
    assert!(text.contains("required ones missing"), "{text}");
    assert!(text.contains("--map"), "{text}");
}

#[test]
fn retarget_off_names_the_first_joint_that_differs() {
    let dir = scratch("off");
    let err = refused(
        &dir,
        &[
            "retarget",
            "walk.bvh",
            "--to",
            "apose.glb",
            "-o",
            "out.bvh",
            "--retarget",
            "off",
        ],
        "apose.glb",
        "out.bvh",
    );
    assert!(err.contains("walk.bvh"), "{err}");
    assert!(
        err.contains("its joint \"mixamorig:Hips\" is not in the clip"),
        "{err}"
    );
    // The same skeleton joint for joint passes with --retarget off.
    let text = ok(
        &dir,
        &[
            "retarget",
            "walk.bvh",
            "--to",
            "walk.bvh",
            "-o",
            "same.bvh",
            "--retarget",
            "off",
        ],
    );
    assert!(text.starts_with("wrote same.bvh"), "{text}");
}

#[test]
fn a_missing_target_and_a_glb_without_a_skin_are_named() {
    let dir = scratch("missing");
    refused(
        &dir,
        &[
            "retarget",
            "walk.bvh",
            "--to",
            "nowhere.glb",
            "-o",
            "out.bvh",
        ],
        "nowhere.glb",
        "out.bvh",
    );
    refused(
        &dir,
        &[
            "retarget",
            "walk.bvh",
            "--to",
            "nowhere.bvh",
            "-o",
            "out.bvh",
        ],
        "nowhere.bvh",
        "out.bvh",
    );
    // A glb with a mesh and no skin.
    let mut g = common::gltf::Gltf::new();
    let p = g.positions(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    g.json["meshes"] = serde_json::json!([{"primitives": [{"attributes": {"POSITION": p}}]}]);
    g.node(serde_json::json!({"name": "Plain", "mesh": 0}));
    g.json["scenes"][0]["nodes"] = serde_json::json!([0]);
    std::fs::write(dir.join("noskin.glb"), g.glb()).expect("write");
    refused(
        &dir,
        &[
            "retarget",
            "walk.bvh",
            "--to",
            "noskin.glb",
            "-o",
            "out.bvh",
        ],
        "noskin.glb",
        "out.bvh",
    );
    refused(
        &dir,
        &[
            "skin",
            "walk.bvh",
            "--mesh",
            "noskin.glb",
            "--frame",
            "0",
            "-o",
            "posed.obj",
        ],
        "noskin.glb",
        "posed.obj",
    );
    refused(&dir, &["map", "noskin.glb"], "noskin.glb", "out.bvh");
}

/// One render (slow on lavapipe, under the validation layer): a glb character as `--mesh`.
#[test]
fn renders_a_glb_character() {
    let dir = scratch("render");
    let text = ok(
        &dir,
        &[
            "render",
            "walk.bvh",
            "--mesh",
            "apose.glb",
            "-o",
            "x.png",
            "--frame",
            "10",
        ],
    );
    assert!(text.contains("x.png"), "{text}");
    let png = std::fs::read(dir.join("x.png")).expect("x.png");
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "a PNG");
}

/// `--retarget off` onto the clip's own skeleton should write the clip's own motion (the same
/// joint positions every frame), but the whole clip comes out 2.58 higher: `onto` still runs
/// `Retarget::onto_ground`, which puts the lowest foot over the clip (the walk's toes dip 2.58
/// below their rest height) at the rest feet's height.
#[test]
fn retarget_off_onto_the_same_skeleton_keeps_every_joint() {
    let dir = scratch("off-same");
    ok(
        &dir,
        &[
            "retarget",
            "walk.bvh",
            "--to",
            "walk.bvh",
            "-o",
            "same.bvh",
            "--retarget",
            "off",
        ],
    );
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).expect("read");
    let (_, want) = ch::positions(&read("walk.bvh"), "walk.bvh");
    let (s, got) = ch::positions(&read("same.bvh"), "same.bvh");
    for (f, (a, b)) in want.iter().zip(&got).enumerate() {
        for (j, (p, q)) in a.iter().zip(b).enumerate() {
            assert!(
                p.distance(*q) < 0.01,
                "frame {f}, {}: {q}, the walk's {p}",
                s.joints[j].name
            );
        }
    }
}

/// A flag that would be silently ignored is refused, in one line naming it, before any work:
/// the placing and binding flags with a character (it has its own frame and weights), the
/// retargeting flags without one, and `--skeleton` with a character mesh.
#[test]
fn flags_that_do_not_apply_are_refused() {
    let dir = scratch("flags");
    write(&dir, "map.json", r#"{"LeftArm": "mixamorig:LeftArm"}"#);
    let with_glb = |extra: &[&str]| {
        let mut args = vec!["skin", "walk.bvh", "--mesh", "apose.glb", "--frame", "1"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["-o", "posed.obj"]);
        args.iter().map(|s| s.to_string()).collect::<Vec<String>>()
    };
    for (extra, flag) in [
        (vec!["--scale", "2"], "--scale"),
        (vec!["--up", "z"], "--up"),
        (vec!["--offset", "1,2,3"], "--offset"),
        (vec!["--bind", "nearest"], "--bind"),
        (vec!["--bind-pose", "rest"], "--bind-pose"),
        (vec!["--skeleton", "walk.bvh"], "--skeleton"),
    ] {
        let args = with_glb(&extra);
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let err = refused(&dir, &refs, flag, "posed.obj");
        assert!(
            err.contains("character") || err.contains("apose.glb"),
            "{extra:?}: {err}"
        );
    }
    for (extra, flag) in [
        (vec!["--map", "map.json"], "--map"),
        (vec!["--node", "mesh"], "--node"),
        (vec!["--retarget", "off"], "--retarget off"),
    ] {
        let mut args = vec!["skin", "walk.bvh", "--frame", "1"];
        args.extend_from_slice(&extra);
        args.extend_from_slice(&["-o", "posed.obj"]);
        let err = refused(&dir, &args, flag, "posed.obj");
        assert!(err.contains("applies to a character"), "{extra:?}: {err}");
    }
}

/// The library's refusals name no flag (an engine calling it has none); the program prints its
/// own line with the flag (`src/cli/hint.rs`). Pinned whole, as the program prints them.
#[test]
fn the_refusals_of_options_are_printed_with_their_flags() {
    let dir = scratch("hinted");
    write(&dir, "map.json", r#"{"LeftArm": "mixamorig:LeftArm"}"#);
    write(&dir, "rig.txt", "not a skeleton");
    for (extra, line) in [
        (
            vec!["--mesh", "apose.glb", "--scale", "2"],
            "--scale does not apply to a character with a skeleton of its own: it is drawn in \
             its own frame with its own weights, and the clip is retargeted onto it",
        ),
        (
            vec!["--mesh", "apose.glb", "--skeleton", "walk.bvh"],
            "--skeleton gives an OBJ its rig, but apose.glb is a character with a skeleton of \
             its own: leave --skeleton out",
        ),
        (
            vec!["--map", "map.json"],
            "--map applies to a character of its own skeleton (--mesh C.glb, C.gltf or \
             R.mhskel, or --skeleton): without one the mesh is made for the clip",
        ),
        (
            vec!["--skeleton", "rig.txt"],
            "rig.txt: --skeleton takes a MakeHuman .mhskel or a .bvh",
        ),
        (
            vec!["--skeleton", "walk.bvh"],
            "walk.bvh: a BVH --skeleton needs the OBJ it rigs: give --mesh M.obj",
        ),
        (
            vec!["--scale", "0"],
            "--scale 0: must be 1e-6 to 1e6 (mesh units per BVH unit)",
        ),
    ] {
        let mut args = vec!["skin", "walk.bvh", "--frame", "1"];
        args.extend_from_slice(&extra);
        args.extend_from_slice(&["-o", "posed.obj"]);
        let err = refused(&dir, &args, "--", "posed.obj");
        assert_eq!(err, format!("vkskin: {line}"), "{extra:?}");
    }
}

/// A map's mistakes are the map's: a joint given twice is refused, and a pair that takes a
/// required bone away names the map file, not only the skeleton left without it.
#[test]
fn a_map_that_breaks_the_matching_is_named() {
    let dir = scratch("mapblame");
    write(
        &dir,
        "twice.json",
        r#"{"LeftArm": "mixamorig:LeftArm", "LeftArm": "mixamorig:RightArm"}"#,
    );
    let err = refused(
        &dir,
        &[
            "retarget",
            "walk.bvh",
            "--to",
            "apose.glb",
            "--map",
            "twice.json",
            "-o",
            "out.bvh",
        ],
        "twice.json",
        "out.bvh",
    );
    assert!(err.contains("\"LeftArm\" is given twice"), "{err}");
    write(&dir, "away.json", r#"{"LeftArm": "mixamorig:LeftUpLeg"}"#);
    let err = refused(
        &dir,
        &[
            "retarget",
            "walk.bvh",
            "--to",
            "apose.glb",
            "--map",
            "away.json",
            "-o",
            "out.bvh",
        ],
        "away.json",
        "out.bvh",
    );
    assert!(err.contains("missing"), "{err}");
}
