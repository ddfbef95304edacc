//! Malformed meshes never panic: random corruptions of a small OBJ (bytes flipped, deleted,
//! duplicated, truncated) must each load or give an error naming the file, and whatever loads
//! must prepare and skin against a skeleton.

use glam::Mat4;
use vkskin::anim::{bvh, demo, Clip, TranslationMode};
use vkskin::mesh::{bind, cpu_skin, mannequin, obj, BindSource};

mod common;

use common::Rng;

const PIECES: &[&str] = &[
    "f",
    "v",
    "vn",
    "g",
    "o",
    "/",
    "-",
    "-9223372036854775808",
    "99999999999",
    "nan",
    "1e39",
    "\n",
    " ",
    "#",
    "f 1 2",
    "f 1/2/3 2//3 3",
    "v 1 2",
    "\u{0}",
    "é",
];

#[test]
fn random_corruption_of_an_obj_never_panics() {
    let clip = Clip::new(
        bvh::parse(demo::walk_bvh(1).as_bytes(), "demo").expect("demo parses"),
        TranslationMode::Auto,
    );
    let rest: Vec<Mat4> = clip.skeleton.rest_world();
    let figure = mannequin::build(&clip.skeleton, 400);
    let base = obj::to_obj_text(&figure, &figure.positions, None);
    // A small piece of it, so that each case is cheap.
    let base: String = base.lines().take(120).collect::<Vec<_>>().join("\n")
        + "\nf 1 2 3\nf -1 -2 -3\ng Hips\nf 4 5 6 7\n";
    let mut rng = Rng(0x9E3779B97F4A7C15);
    let (mut ok, mut errors) = (0, 0);
    for _ in 0..2000 {
        let mut text: Vec<char> = base.chars().collect();
        for _ in 0..1 + rng.below(4) {
            let at = rng.below(text.len() + 1);
            match rng.below(4) {
                0 if !text.is_empty() => {
                    let end = (at + rng.below(12)).min(text.len());
                    text.drain(at.min(end)..end);
                }
                1 => {
                    let piece = PIECES[rng.below(PIECES.len())];
                    text.splice(at..at, piece.chars());
                }
                2 => text.truncate(at),
                _ => {
                    let end = (at + rng.below(30)).min(text.len());
                    let copy: Vec<char> = text[at.min(end)..end].to_vec();
                    text.splice(at..at, copy);
                }
            }
        }
        let text: String = text.into_iter().collect();
        match obj::parse(&text, "fuzz.obj") {
            Ok(mesh) => {
                ok += 1;
                let binding = bind::bind(&mesh, &clip.skeleton, &rest, &BindSource::Nearest)
                    .expect("nearest binds any mesh");
                let vertices = cpu_skin::prepare(&mesh, &binding.vertex_joint, &rest);
                let posed = cpu_skin::skin(&vertices, &rest);
                let _ = cpu_skin::flat_normals(&posed, &mesh.triangles);
            }
            Err(e) => {
                errors += 1;
                let m = e.to_string();
                assert!(m.starts_with("fuzz.obj"), "{m}");
                assert!(!m.contains('\n'), "one line: {m}");
            }
        }
    }
    assert!(ok > 100 && errors > 100, "ok {ok}, errors {errors}");
}

/// Found by the `obj` fuzzer (fuzz/README.md, "Runs"): a group name with a control character
/// past the first 4 KiB parses (only the first 4 KiB are looked at for binary data), but
/// `to_obj_text` wrote it near the top, where the reader took vkskin's own output for binary
/// data. Such characters are now written as U+FFFD, and the output reads back.
#[test]
fn a_group_name_with_a_control_character_is_written_so_that_it_reads_back() {
    let mut text = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    text += &"# padding past the first 4 KiB\n".repeat(200);
    text += "g a\u{1}b\nf 1 2 3\n";
    let mesh = obj::parse(&text, "control.obj").expect("a control character after 4 KiB parses");
    assert_eq!(mesh.groups, ["a\u{1}b"]);
    let written = obj::to_obj_text(&mesh, &mesh.positions, None);
    let back = obj::parse(&written, "back.obj").expect("vkskin's own OBJ output reads back");
    assert_eq!(back.groups, ["a\u{FFFD}b"]);
    assert_eq!(back.triangles, mesh.triangles);
}
