//! OBJ reading and writing, the `.mhw` reader, and the errors of both (each names the file,
//! and the line where there is one).

mod common;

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

/// The one-line error `parse` gives for `bytes` read as a file.
fn load_err(name: &str, bytes: &[u8]) -> String {
    let dir = std::env::temp_dir().join(format!("vkskin-mesh-obj-sniff-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    let e = vkskin::mesh::obj::load(&path).unwrap_err().to_string();
    std::fs::remove_file(&path).ok();
    assert_eq!(e.lines().count(), 1, "{e}");
    e
}

#[test]
fn a_file_that_is_not_obj_says_what_it_looks_like() {
    let root = env!("CARGO_MANIFEST_DIR");
    let png = std::fs::read(format!("{root}/tests/golden/walk-0.png")).unwrap();
    let e = load_err("x.png", &png);
    assert!(e.contains("a PNG image, not OBJ text"), "{e}");
    let e = load_err(
        "x.glb",
        b"glTF\x02\x00\x00\x00\xc0\x04\x00\x00\x1c\x02\x00\x00JSON{\"asset\"",
    );
    assert!(e.contains("a glTF binary"), "{e}");
    let bvh = std::fs::read(format!("{root}/examples/walk.bvh")).unwrap();
    let e = load_err("walk.obj", &bvh);
    assert!(e.contains("walk.obj:1: this is a BVH"), "{e}");
    let e = load_err("w.mhw", b"\n\n  {\"weights\": {\"Hips\": [[0, 1.0]]}}");
    assert!(e.contains("w.mhw:3: this is JSON"), "{e}");
    let e = load_err("x.bin", b"v 0 0 0\nv 1 0 0\n\x00\x01\x02\x03");
    assert!(
        e.contains("x.bin:3: this is binary data (byte 0x00)"),
        "{e}"
    );
    let e = load_err("notes.txt", b"# my notes\nhello world\nv is for vertex\n");
    // `v` starts a line, so it is read as OBJ, and that line is then the error.
    assert!(e.contains("notes.txt:3:"), "{e}");
    let e = load_err("notes.txt", b"# my notes\nhello world\nsecond line\n");
    assert!(e.contains("notes.txt:2: not OBJ text"), "{e}");
    assert!(e.contains("`hello`"), "{e}");
    // A material file is text, but not geometry.
    let e = load_err("m.mtl", b"newmtl skin\nKd 0.8 0.6 0.5\n");
    assert!(e.contains("m.mtl:1: not OBJ text"), "{e}");
}

#[test]
fn an_obj_with_a_comment_before_its_json_like_line_is_still_read_as_obj() {
    // Sniffing looks at the first word only, after white space: OBJ text is never refused.
    let m = parse("# {json?}\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "t.obj").unwrap();
    assert_eq!(m.triangles.len(), 1);
}

#[test]
fn huge_tokens_are_shortened_in_errors() {
    let digits = "9".repeat(100_000);
    let e = parse_err(&format!("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 {digits}\n"));
    assert_eq!(line_of(&e), 4);
    let text = e.to_string();
    assert!(text.len() < 200, "{} bytes: {}", text.len(), &text[..200]);
    assert!(
        text.contains("100000 digits") && text.contains("9999..."),
        "{text}"
    );

    let e = parse_err(&format!("v 0 {} 0\n", "x".repeat(1_000_000)));
    assert!(e.to_string().len() < 200, "{}", &e.to_string()[..200]);
    let e = parse_err(&format!(
        "v 0 0 0\nv 1 0 0\nf 1 2 {}\n",
        "q".repeat(1_000_000)
    ));
    assert!(e.to_string().len() < 200, "{}", &e.to_string()[..200]);
}

#[test]
fn a_megabyte_bone_name_in_a_weight_file_gives_a_short_error() {
    let name = "B".repeat(1 << 20);
    // A bone whose list is not a list: serde quotes the value it found.
    let text = format!("{{\"weights\": {{\"{name}\": \"{name}\"}}}}");
    let e = parse_mhw(text.as_bytes(), "w.mhw").unwrap_err().to_string();
    assert!(e.len() < 300, "{} bytes: {}", e.len(), &e[..300]);
    assert!(e.starts_with("w.mhw:1:"), "{e}");

    // Well-formed, but none of its bones is a joint: the message names a few, shortened.
    let text = format!("{{\"weights\": {{\"{name}\": [[0, 1.0]]}}}}");
    let weights = parse_mhw(text.as_bytes(), "w.mhw").unwrap();
    let mesh = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "t.obj").unwrap();
    let skeleton = vkskin::anim::Skeleton {
        joints: vec![common::joint("Hips", None, Vec3::ZERO)],
        ..Default::default()
    };
    let rest = skeleton.rest_world();
    let e = vkskin::mesh::bind::by_weights(&mesh, &skeleton, &rest, &weights, "w.mhw")
        .unwrap_err()
        .to_string();
    assert!(e.len() < 300, "{} bytes", e.len());
    assert!(e.contains("BBBB..."), "{e}");
}

#[test]
fn many_groups_each_keep_their_own_index() {
    // 20,000 one-triangle groups, each used twice: the map must give a repeated name its first
    // index (a linear search made this quadratic).
    let mut text = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    for round in 0..2 {
        for g in 0..20_000 {
            text.push_str(&format!("g part{g}\nf 1 2 3\n"));
        }
        let _ = round;
    }
    let m = parse(&text, "groups.obj").unwrap();
    assert_eq!(m.groups.len(), 20_000);
    assert_eq!(m.triangles.len(), 40_000);
    assert_eq!(m.triangle_group[20_000 + 123], 123);
    assert_eq!(m.group_of(20_000 + 19_999), "part19999");
}

/// `bind --json` gives, next to `vertex_joint`, each vertex's up-to-four `influences` and their
/// `weights` (strongest first, summing to 1): from a weight file with several joints per vertex,
/// and one joint of weight 1 for a rigid binding.
#[test]
fn bind_json_lists_influences_and_weights_per_vertex() {
    let dir = std::env::temp_dir().join(format!("vkskin-bind-json-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let bvh = dir.join("arm.bvh");
    std::fs::write(
        &bvh,
        "HIERARCHY\nROOT upper\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n \
         JOINT lower\n {\n  OFFSET 0 1 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  \
         End Site\n  {\n   OFFSET 0 1 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n\
         0 0 0 0 0 0\n",
    )
    .expect("write bvh");
    let obj = dir.join("strip.obj");
    std::fs::write(
        &obj,
        "v 0 0.2 0\nv 0.1 0.2 0\nv 0 1 0\nv 0.1 1 0\nv 0 1.8 0\nv 0.1 1.8 0\n\
         f 1 2 4\nf 1 4 3\nf 3 4 6\nf 3 6 5\n",
    )
    .expect("write obj");
    let mhw = dir.join("strip.mhw");
    std::fs::write(
        &mhw,
        r#"{"weights": {"upper": [[0, 1.0], [1, 1.0], [2, 0.3], [3, 0.5]], "lower": [[2, 0.9], [3, 0.5], [4, 2.0], [5, 1.0]]}}"#,
    )
    .expect("write mhw");
    let (b, o) = (bvh.to_string_lossy(), obj.to_string_lossy());
    let weights = format!("weights={}", mhw.display());
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(["bind", &b, "--mesh", &o, "--bind", &weights, "--json"])
        .output()
        .expect("run vkskin");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(v["vertex_joint"], serde_json::json!([0, 0, 1, 0, 1, 1]));
    // Vertex 3: equal weights, the tie to the lower joint index (upper, 0) first.
    assert_eq!(
        v["influences"],
        serde_json::json!([[0], [0], [1, 0], [0, 1], [1], [1]])
    );
    let w = &v["weights"];
    assert_eq!(w[0], serde_json::json!([1.0]));
    assert!((w[2][0].as_f64().unwrap() - 0.75).abs() < 1e-6, "{w}");
    assert!((w[2][1].as_f64().unwrap() - 0.25).abs() < 1e-6, "{w}");
    assert_eq!(w[3], serde_json::json!([0.5, 0.5]));
    // A rigid binding: one joint of weight 1 per vertex.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(["bind", &b, "--mesh", &o, "--bind", "nearest", "--json"])
        .output()
        .expect("run vkskin");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let influences = v["influences"].as_array().expect("array");
    assert_eq!(influences.len(), 6);
    for (k, i) in influences.iter().enumerate() {
        assert_eq!(i, &serde_json::json!([v["vertex_joint"][k]]), "vertex {k}");
        assert_eq!(v["weights"][k], serde_json::json!([1.0]));
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// An OBJ that starts with a UTF-8 byte order mark lost its first vertex (`\u{feff}v` is no
/// keyword), so every face and weight index after it was off by one, silently.
#[test]
fn a_byte_order_mark_does_not_lose_the_first_vertex() {
    let plain = "v 5 6 7\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 2 3 4\nf 1 2 3\n";
    let with_bom = format!("\u{feff}{plain}");
    let a = parse(plain, "plain.obj").unwrap();
    let b = parse(&with_bom, "bom.obj").unwrap();
    assert_eq!(b.positions.len(), 4);
    assert_eq!(b.positions[0], Vec3::new(5.0, 6.0, 7.0));
    assert_eq!(a, b);
    // The same through the file reader.
    let dir = std::env::temp_dir().join(format!("vkskin-mesh-obj-bom-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bom.obj");
    std::fs::write(&path, with_bom.as_bytes()).unwrap();
    assert_eq!(vkskin::mesh::obj::load(&path).unwrap(), a);
    std::fs::remove_dir_all(&dir).ok();
}

/// A `.mhw` with a byte order mark was "not a MakeHuman weight file" (JSON has no BOM).
#[test]
fn a_weight_file_with_a_byte_order_mark_reads() {
    let json = b"{\"weights\": {\"Hips\": [[0, 1.0], [2, 0.5]]}}";
    let mut with_bom = b"\xEF\xBB\xBF".to_vec();
    with_bom.extend_from_slice(json);
    let a = parse_mhw(json, "w.mhw").unwrap();
    let b = parse_mhw(&with_bom, "bom.mhw").unwrap();
    assert_eq!(a, b);
    assert_eq!(b.weights["Hips"], vec![(0, 1.0), (2, 0.5)]);
}

/// `--hide`'s matching, by sorted names and binary searches, agrees with the plain rule (a name
/// equal to the pattern, or starting with its prefix before `*`) on names and patterns that
/// overlap every way.
#[test]
fn hidden_groups_match_the_plain_rule() {
    use vkskin::mesh::obj::hidden_groups;
    let mut rng = common::Rng(0x1234_5678);
    let alphabet = ["a", "b", "ab", "", "-", "é"];
    let word = |rng: &mut common::Rng| -> String {
        (0..rng.below(4))
            .map(|_| alphabet[rng.below(alphabet.len())])
            .collect()
    };
    for _ in 0..300 {
        let mut groups: Vec<String> = (0..rng.below(30)).map(|_| word(&mut rng)).collect();
        groups.sort();
        groups.dedup(); // a mesh's group names are distinct
                        // Shuffle back out of order.
        for i in (1..groups.len()).rev() {
            let j = rng.below(i + 1);
            groups.swap(i, j);
        }
        let patterns: Vec<String> = (0..rng.below(8))
            .map(|_| {
                let w = word(&mut rng);
                if rng.below(2) == 0 {
                    w + "*"
                } else {
                    w
                }
            })
            .collect();
        let matches = |p: &str, g: &str| match p.strip_suffix('*') {
            Some(prefix) => g.starts_with(prefix),
            None => g == p,
        };
        let (hidden, unmatched) = hidden_groups(&groups, &patterns);
        let want_hidden: Vec<bool> = groups
            .iter()
            .map(|g| patterns.iter().any(|p| matches(p, g)))
            .collect();
        let want_unmatched: Vec<usize> = (0..patterns.len())
            .filter(|&i| !groups.iter().any(|g| matches(&patterns[i], g)))
            .collect();
        assert_eq!(hidden, want_hidden, "{groups:?} {patterns:?}");
        assert_eq!(unmatched, want_unmatched, "{groups:?} {patterns:?}");
    }
}

/// 20,000 patterns on a million groups took 47 s (patterns × groups); sorted names and binary
/// searches make it a sort and 40,000 searches.
#[test]
fn hidden_groups_is_not_patterns_times_groups() {
    use vkskin::mesh::obj::hidden_groups;
    let groups: Vec<String> = (0..1_000_000).map(|i| format!("group-{i}")).collect();
    let mut patterns: Vec<String> = (0..10_000).map(|i| format!("nothing-{i}")).collect();
    patterns.extend((0..10_000).map(|i| format!("group-{}*", i * 7)));
    let started = std::time::Instant::now();
    let (hidden, unmatched) = hidden_groups(&groups, &patterns);
    let seconds = started.elapsed().as_secs_f64();
    assert_eq!(unmatched, (0..10_000).collect::<Vec<_>>());
    assert!(hidden[0] && hidden[7] && hidden[70] && hidden[700_000] && !hidden[1]);
    // Patterns × groups is 2e10 comparisons: minutes. This is well under a second in a release
    // build; the bound leaves room for a slow, shared machine.
    assert!(seconds < 10.0, "{seconds} s");
}
