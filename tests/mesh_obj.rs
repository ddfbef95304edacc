//! OBJ reading and writing, the `.mhw` reader, and the errors of both (each names the file,
//! and the line where there is one).

use glam::Vec3;
use vkskin::mesh::bind::parse_mhw;
use vkskin::mesh::obj::{parse, to_obj_text};
use vkskin::mesh::MeshError;

#[test]
fn keeps_v_order_groups_and_triangulates_polygons() {
    let text = "# a quad and a triangle in two groups, faces listed out of v order\n\
                v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 9 9 9\n\
                g Left Arm\nf 4/1/1 3/2/2 2//3 1\n\
                o other\nf -2 -4 -5\n";
    let m = parse(text, "t.obj").unwrap();
    assert_eq!(m.positions.len(), 6, "unused vertex 6 kept");
    assert_eq!(m.positions[3], Vec3::new(0.0, 1.0, 0.0));
    assert_eq!(m.triangles, vec![[3, 2, 1], [3, 1, 0], [4, 2, 1]]);
    assert_eq!(m.groups, vec!["Left Arm".to_string(), "other".to_string()]);
    assert_eq!(m.triangle_group, vec![0, 0, 1]);
    assert_eq!(m.group_of(2), "other");
}

#[test]
fn written_obj_reads_back_exactly() {
    let text = "v 0.1 0.2 0.3\nv 1e-7 -4 5\nv 3 2 1\ng a\nf 1 2 3\ng b\nf 3 2 1\n";
    let m = parse(text, "t.obj").unwrap();
    let normals = vec![Vec3::Z, -Vec3::Z];
    let out = to_obj_text(&m, &m.positions, Some(&normals));
    assert!(out.contains("f 1//1 2//1 3//1"), "{out}");
    let back = parse(&out, "back.obj").unwrap();
    assert_eq!(back, m);
}

fn parse_err(text: &str) -> MeshError {
    parse(text, "bad.obj").unwrap_err()
}

fn line_of(e: &MeshError) -> usize {
    match e {
        MeshError::Parse { line, .. } => *line,
        other => panic!("expected a parse error, got {other}"),
    }
}

#[test]
fn out_of_range_indices_name_the_line() {
    let e = parse_err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n");
    assert_eq!(line_of(&e), 5, "{e}");
    assert!(e.to_string().starts_with("bad.obj:5:"), "{e}");
    assert_eq!(line_of(&parse_err("v 0 0 0\nf 1 -2 1\n")), 2);
    assert_eq!(line_of(&parse_err("v 0 0 0\nf 0 1 1\n")), 2);
}

#[test]
fn malformed_lines_name_the_line() {
    assert_eq!(line_of(&parse_err("v 0 0\n")), 1);
    assert_eq!(line_of(&parse_err("v 0 0 0\nv 0 x 0\n")), 2);
    assert_eq!(line_of(&parse_err("v 0 0 0\nv 1 0 0\nf 1 2\n")), 3);
    assert_eq!(line_of(&parse_err("v 0 0 0\nf 1 a 1\n")), 2);
}

#[test]
fn non_finite_coordinates_are_errors() {
    for bad in ["nan", "inf", "-infinity", "1e39"] {
        let e = parse_err(&format!("v 0 0 0\nv 0 {bad} 0\nv 1 1 1\nf 1 2 3\n"));
        assert_eq!(line_of(&e), 2, "{bad}: {e}");
        assert!(e.to_string().contains("finite"), "{e}");
    }
}

#[test]
fn no_triangles_is_an_error() {
    let e = parse_err("v 0 0 0\nv 1 0 0\nl 1 2\n");
    assert!(
        matches!(e, MeshError::NoTriangles { vertices: 2, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("bad.obj"));
}

#[test]
fn missing_file_names_it() {
    let e = vkskin::mesh::obj::load(std::path::Path::new("/no/such/mesh.obj")).unwrap_err();
    assert!(e.to_string().contains("/no/such/mesh.obj"), "{e}");
}

#[test]
fn malformed_mhw_names_line_and_column() {
    let e = parse_mhw(b"{\n\"weights\": {\n\"a\": [[0, 1.0], [1,]]\n}}", "w.mhw").unwrap_err();
    match &e {
        MeshError::Weights { line, file, .. } => {
            assert_eq!(*line, 3, "{e}");
            assert_eq!(file, "w.mhw");
        }
        other => panic!("{other}"),
    }
    assert!(parse_mhw(b"{\"weights\": {\"a\": [[0, 1.0]]}}", "w.mhw").is_ok());
    assert!(parse_mhw(b"{\"nothing\": 1}", "w.mhw").is_err());
}

/// Runs the binary; returns (exit code, stderr).
fn vkskin(args: &[&str]) -> (i32, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(args)
        .output()
        .expect("run vkskin");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn cli_errors_exit_2_naming_the_file() {
    let dir = std::env::temp_dir().join(format!("vkskin-mesh-obj-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bvh = dir.join("arm.bvh");
    std::fs::write(
        &bvh,
        "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n \
         JOINT b\n {\n  OFFSET 0 1 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  \
         End Site\n  {\n   OFFSET 0 1 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n\
         0 0 0 0 0 0\n",
    )
    .unwrap();
    let bad_obj = dir.join("bad.obj");
    std::fs::write(&bad_obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n").unwrap();
    let bad_mhw = dir.join("bad.mhw");
    std::fs::write(&bad_mhw, "{\"weights\": [").unwrap();
    let good_obj = dir.join("good.obj");
    std::fs::write(&good_obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let (bvh, bad_obj, bad_mhw, good_obj) = (
        bvh.to_str().unwrap(),
        bad_obj.to_str().unwrap(),
        bad_mhw.to_str().unwrap(),
        good_obj.to_str().unwrap(),
    );
    let out = dir.join("out.obj");
    let out = out.to_str().unwrap();

    let (code, err) = vkskin(&["bind", bvh, "--mesh", bad_obj]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("bad.obj:4:"), "{err}");
    let (code, err) = vkskin(&["bind", bvh, "--mesh", "/no/such.obj"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("/no/such.obj"), "{err}");
    let weights = format!("weights={bad_mhw}");
    let (code, err) = vkskin(&["bind", bvh, "--mesh", good_obj, "--bind", &weights]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("bad.mhw:1:"), "{err}");
    let (code, err) = vkskin(&["skin", bvh, "--mesh", good_obj, "--frame", "5", "-o", out]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("out of range"), "{err}");
    let (code, err) = vkskin(&["mannequin", bvh, "-o", out, "--detail", "10"]);
    assert_eq!(code, 2, "{err}");
    let (code, err) = vkskin(&["skin", bvh, "--rest", "-o", out]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("panicked"));
    std::fs::remove_dir_all(&dir).ok();
}
