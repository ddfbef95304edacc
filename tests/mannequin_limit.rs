//! Issue 10: "a 10,000-joint chain is bound in seconds or refused". The mannequin is made for
//! at most `mannequin::MAX_JOINTS` joints (a 10,000-joint chain, the worst case, is built by
//! `tests/mesh_mannequin.rs`); above that every command that would build it refuses in one line
//! naming `--mesh`, exit 2, before any work, and says the limit in `--help`. With a mesh of its
//! own such a skeleton is bound as any other.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use vkskin::mesh::mannequin;

fn vkskin(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(args)
        .output()
        .expect("run vkskin")
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("mannequin_limit");
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    dir.join(name)
}

/// A BVH chain of `n` joints, one unit bone each, with one frame of zero rotations.
fn chain_bvh(n: usize, path: &Path) {
    let mut s = String::from(
        "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n",
    );
    for i in 1..n {
        s += &format!("JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n");
    }
    s += "End Site\n{\nOFFSET 0 1 0\n}\n";
    for _ in 0..n {
        s += "}\n";
    }
    s += "MOTION\nFrames: 1\nFrame Time: 0.033333\n";
    s += &vec!["0"; 3 * n].join(" ");
    s += "\n";
    std::fs::write(path, s).expect("write the chain");
}

/// The one error line, asserted on shape.
fn one_error_line(out: &Output, what: &str) -> String {
    assert_eq!(out.status.code(), Some(2), "{what}: {out:?}");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(err.lines().count(), 1, "{what}: {err}");
    err
}

#[test]
fn a_skeleton_over_the_limit_gets_no_mannequin_but_one_line_naming_mesh() {
    let n = mannequin::MAX_JOINTS + 1;
    let bvh = scratch("over.bvh");
    chain_bvh(n, &bvh);
    let bvh_name = bvh.to_str().expect("a UTF-8 path");
    let obj = scratch("over.obj");
    let _ = std::fs::remove_file(&obj);
    let obj_name = obj.to_str().expect("a UTF-8 path");

    let err = one_error_line(
        &vkskin(&["mannequin", bvh_name, "-o", obj_name]),
        "mannequin",
    );
    assert!(err.contains(bvh_name), "{err}");
    assert!(err.contains(&format!("{n} joints")), "{err}");
    assert!(err.contains("10000") && err.contains("--mesh"), "{err}");
    assert!(
        err.trim_end().ends_with("(give a mesh with --mesh)"),
        "{err}"
    );
    assert!(!obj.exists(), "nothing is written");

    // bind, skin and render build the mannequin through the rig: the same line.
    let png = scratch("never.png");
    let png_name = png.to_str().expect("a UTF-8 path");
    for args in [
        vec!["bind", bvh_name],
        vec!["skin", bvh_name, "--rest", "-o", obj_name],
        vec!["render", bvh_name, "-o", png_name],
    ] {
        let err = one_error_line(&vkskin(&args), args[0]);
        assert!(
            err.contains(bvh_name) && err.contains("--mesh"),
            "{args:?}: {err}"
        );
        assert!(!err.contains("using device"), "{args:?}: {err}");
    }
    assert!(!obj.exists() && !png.exists());
}

#[test]
fn a_skeleton_over_the_limit_binds_to_a_mesh_of_its_own() {
    let bvh = scratch("over_mesh.bvh");
    chain_bvh(mannequin::MAX_JOINTS + 1, &bvh);
    let mesh = scratch("tiny.obj");
    std::fs::write(&mesh, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").expect("write the mesh");
    let out = vkskin(&[
        "bind",
        bvh.to_str().expect("a UTF-8 path"),
        "--mesh",
        mesh.to_str().expect("a UTF-8 path"),
        "--bind",
        "nearest",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("bind --json");
    assert_eq!(json["vertex_joint"].as_array().map(Vec::len), Some(3));
}

/// The library's check: at the limit a skeleton passes, one joint more does not.
#[test]
fn the_limit_is_at_max_joints_exactly() {
    let at = vkskin::anim::Skeleton {
        joints: (0..mannequin::MAX_JOINTS)
            .map(|i| vkskin::anim::Joint {
                name: format!("j{i}"),
                parent: i.checked_sub(1),
                offset: glam::Vec3::Y,
                channels: Vec::new(),
                channel_start: 0,
                line: 0,
            })
            .collect(),
        ..Default::default()
    };
    assert!(vkskin::rig::check_mannequin_joints(&at, "at.bvh").is_ok());
    let mut over = at.clone();
    over.joints.push(vkskin::anim::Joint {
        name: "one more".into(),
        parent: Some(mannequin::MAX_JOINTS - 1),
        ..at.joints[1].clone()
    });
    let err = vkskin::rig::check_mannequin_joints(&over, "over.bvh")
        .expect_err("one joint over the limit")
        .to_string();
    assert_eq!(
        err,
        // The library's words; the program says `--mesh` (the test above).
        "over.bvh: 10001 joints; the mannequin is built for at most 10000 (give a mesh of its own)"
    );
}

#[test]
fn help_states_the_limit() {
    for command in ["mannequin", "bind", "skin", "render", "view"] {
        let out = vkskin(&[command, "--help"]);
        assert_eq!(out.status.code(), Some(0), "{command}");
        let help = String::from_utf8_lossy(&out.stdout);
        assert!(help.contains("10,000 joints"), "{command} --help: {help}");
    }
}
