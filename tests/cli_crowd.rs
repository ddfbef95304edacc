//! `vkskin render ... --crowd N` as a user runs it: a GIF of a thousand characters, a PNG, the
//! `--stats` line, and every mistake refused in one line with exit 2 (a clip on another
//! skeleton, a count or spread out of range, MORE files without --crowd, CPU skinning) — with
//! nothing written. Runs under validation.

mod common;

use std::path::PathBuf;

use common::vkskin;

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli_crowd-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn walk() -> String {
    format!("{}/examples/walk.bvh", env!("CARGO_MANIFEST_DIR"))
}

fn ok(args: &[&str]) -> String {
    let out = vkskin(args);
    assert!(
        out.status.success(),
        "vkskin {args:?} failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty() || !String::from_utf8_lossy(&out.stderr).contains("ERROR"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Exit 2, one line on stderr containing `needle` (a flag the parser refuses also gets the
/// project's one usage line, as tests/cli_usage.rs has it), nothing on stdout.
fn refused(args: &[&str], needle: &str) {
    let out = vkskin(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    let lines: Vec<&str> = err.trim_end().lines().collect();
    assert!(
        lines.len() == 1 || (lines.len() == 2 && lines[1].starts_with("usage: vkskin render ")),
        "{args:?}: {err}"
    );
    assert!(err.contains(needle), "{args:?}: {err}");
    assert!(out.stdout.is_empty(), "{args:?}");
}

#[test]
fn a_thousand_characters_go_to_a_gif() {
    let dir = scratch("gif");
    let out = dir.join("crowd.gif");
    let text = ok(&[
        "render",
        &walk(),
        "--crowd",
        "1000",
        "--from",
        "0",
        "--to",
        "0.5",
        "--fps",
        "10",
        "--size",
        "160x90",
        "--quiet",
        "--stats",
        "-o",
        out.to_str().unwrap(),
    ]);
    // 6 pictures, each 1000 × 32 bytes on the baked path (and, shadows being on by default,
    // the key light's 96-byte block), and every member drawn or culled.
    let pictures: Vec<&str> = text.lines().filter(|l| l.starts_with("picture ")).collect();
    assert_eq!(pictures.len(), 6, "{text}");
    for p in &pictures {
        assert!(
            p.contains(
                ": 32096 bytes written (1000 members × 32, baked path + 96 for the shadow light)"
            ),
            "{p}"
        );
    }
    assert!(text.contains("1000 characters"), "{text}");
    let gif = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&out).expect("the gif"),
    ))
    .expect("a gif");
    use image::AnimationDecoder;
    let frames = gif.into_frames().collect_frames().expect("frames");
    assert_eq!(frames.len(), 6);
    // Independently animated: consecutive pictures differ.
    let (a, b) = (frames[0].buffer(), frames[3].buffer());
    let differing = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    assert!(
        differing > 100,
        "the crowd does not move: {differing} pixels differ"
    );
}

#[test]
fn the_palettes_path_writes_every_palette_and_draws_the_same_crowd() {
    let dir = scratch("paths");
    let mut pictures = Vec::new();
    for path in ["baked", "palettes"] {
        let out = dir.join(format!("{path}.png"));
        let text = ok(&[
            "render",
            &walk(),
            "--crowd",
            "9",
            "--seed",
            "4",
            "--time",
            "0.7",
            "--crowd-path",
            path,
            "--size",
            "320x180",
            "--stats",
            "--quiet",
            "-o",
            out.to_str().unwrap(),
        ]);
        let bytes: u64 = text
            .split("bytes written")
            .next()
            .and_then(|s| s.rsplit(' ').nth(1))
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("{text}"));
        // The demo walk has 21 joints: 9 × 32 baked, 9 × (32 + 21 × 64) palettes; and with
        // shadows (the default) the key light's 96-byte block.
        let want = 96
            + if path == "baked" {
                9 * 32
            } else {
                9 * (32 + 21 * 64)
            };
        assert_eq!(bytes, want, "{path}: {text}");
        pictures.push(image::open(&out).expect("png").to_rgba8());
    }
    // Baked (blended between baked frames) and palettes (the CPU pose) draw the same picture,
    // up to the rasterisation of sub-pixel differences along silhouettes.
    let far = pictures[0]
        .pixels()
        .zip(pictures[1].pixels())
        .filter(|(a, b)| (0..3).any(|k| (a[k] as i32 - b[k] as i32).abs() > 48))
        .count();
    assert!(far < 100, "{far} pixels differ between the paths");
}

#[test]
fn crowd_mistakes_are_one_line_with_exit_2_and_write_nothing() {
    let dir = scratch("mistakes");
    let out = dir.join("x.png");
    let o = out.to_str().unwrap();
    let w = walk();
    refused(&["render", &w, "--crowd", "0", "-o", o], "--crowd 0");
    refused(
        &["render", &w, "--crowd", "100001", "-o", o],
        "--crowd 100001",
    );
    refused(
        &["render", &w, "--crowd", "4", "--spread", "-3", "-o", o],
        "--spread",
    );
    refused(&["render", &w, &w, "-o", o], "--crowd");
    refused(
        &["render", &w, "--crowd", "4", "--skinning", "cpu", "-o", o],
        "--skinning cpu",
    );
    refused(&["render", &w, "--seed", "3", "-o", o], "--crowd");
    refused(
        &["render", &w, "--crowd", "4", "--follow", "-o", o],
        "--follow",
    );
    // A clip on another skeleton: named, with what differs.
    let other = dir.join("other.bvh");
    std::fs::write(
        &other,
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition \
         Zrotation Xrotation Yrotation\n JOINT Spine\n {\n  OFFSET 0 10 0\n  CHANNELS 3 \
         Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 10 0\n  }\n }\n}\nMOTION\n\
         Frames: 1\nFrame Time: 0.033333\n0 0 0 0 0 0 0 0 0\n",
    )
    .expect("write");
    refused(
        &[
            "render",
            &w,
            other.to_str().unwrap(),
            "--crowd",
            "4",
            "-o",
            o,
        ],
        "other.bvh: not the skeleton of",
    );
    // A missing MORE file: named.
    refused(
        &["render", &w, "nowhere.bvh", "--crowd", "4", "-o", o],
        "nowhere.bvh",
    );
    assert!(!out.exists(), "nothing is written");
}

/// Every asset BVH makes a crowd (its own clip, the mannequin): a picture with figures in it.
#[test]
fn every_asset_clip_makes_a_crowd() {
    let Some(assets) = common::assets("crowds of every asset clip") else {
        return;
    };
    let dir = scratch("assets");
    for (k, bvh) in common::asset_bvhs(&assets).iter().enumerate() {
        let out = dir.join(format!("{k}.png"));
        ok(&[
            "render",
            bvh.to_str().unwrap(),
            "--crowd",
            "12",
            "--detail",
            "2000",
            "--time",
            "0",
            "--size",
            "160x90",
            "--quiet",
            "-o",
            out.to_str().unwrap(),
        ]);
        let image = image::open(&out).expect("png").to_rgba8();
        // The clay colour (warm: red well above blue) somewhere in the picture.
        let clay = image
            .pixels()
            .filter(|p| p[0] as i32 - p[2] as i32 > 30)
            .count();
        assert!(clay > 20, "{}: {clay} clay pixels", bvh.display());
    }
}
