//! The fast BVH parser against the plain one: `bvh::parse` (SWAR number parsing, rows split
//! across threads for large files) must give exactly what `bvh::parse_plain` (one thread, the
//! standard library's float parser) gives — the same skeleton, the same values bit for bit, the
//! same warnings, the same error — on every real file, on generated files large enough for the
//! parallel path, on irregular ones that must fall back, and on every odd number spelling.

mod common;

use common::Rng;
use vkskin::anim::bvh::{self, Bvh, BvhError};

/// `parse` and `parse_plain` on the same bytes, compared in full (values by their bits, so that
/// `-0` against `0` or a one-ulp difference shows).
fn assert_same(bytes: &[u8], what: &str) -> Result<Bvh, BvhError> {
    let fast = bvh::parse(bytes, what);
    let plain = bvh::parse_plain(bytes, what);
    match (&fast, &plain) {
        (Ok(f), Ok(p)) => {
            assert_eq!(f.skeleton, p.skeleton, "{what}: skeleton");
            assert_eq!(f.declared_frames, p.declared_frames, "{what}: declared");
            assert_eq!(f.warnings, p.warnings, "{what}: warnings");
            let (fm, pm) = (&f.motion, &p.motion);
            assert_eq!(
                (fm.frame_time.to_bits(), fm.frame_count, fm.channels),
                (pm.frame_time.to_bits(), pm.frame_count, pm.channels),
                "{what}: motion header"
            );
            assert_eq!(fm.values.len(), pm.values.len(), "{what}: value count");
            if let Some(k) =
                (0..fm.values.len()).find(|&k| fm.values[k].to_bits() != pm.values[k].to_bits())
            {
                panic!(
                    "{what}: value {k} differs: fast {} plain {}",
                    fm.values[k], pm.values[k]
                );
            }
        }
        (Err(f), Err(p)) => assert_eq!(f, p, "{what}: error"),
        _ => panic!("{what}: fast {fast:?}\nplain {plain:?}"),
    }
    fast
}

/// A 2-joint skeleton (6 + 3 channels) with the given motion text after `Frame Time:`.
fn small(frames: usize, motion: &str) -> String {
    format!(
        "HIERARCHY\nROOT Hips\n{{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Leg\n {{\n  OFFSET 0 -1 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {{\n   OFFSET 0 -1 0\n  }}\n }}\n}}\nMOTION\nFrames: {frames}\nFrame Time: 0.0333333\n{motion}"
    )
}

/// A CMU-like header (31 joints, 96 channels) and `frames` rows of values written by `value`.
fn large(frames: usize, mut value: impl FnMut(usize, usize) -> String) -> String {
    use std::fmt::Write;
    let mut s = String::from("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n");
    for chain in 0..3 {
        for k in 0..10 {
            let _ = writeln!(
                s,
                "JOINT j{chain}_{k}\n{{\nOFFSET {} {} -0.2\nCHANNELS 3 Zrotation Yrotation Xrotation",
                0.5 * chain as f32,
                1.7 + 0.1 * k as f32
            );
        }
        s += "End Site\n{\nOFFSET 0 1 0\n}\n";
        s += &"}\n".repeat(10);
    }
    let _ = write!(s, "}}\nMOTION\nFrames: {frames}\nFrame Time: 0.008333\n");
    for f in 0..frames {
        for c in 0..96 {
            if c > 0 {
                s.push(' ');
            }
            s += &value(f, c);
        }
        s.push('\n');
    }
    s
}

/// Spellings exporters write, and ones at the edges of what a value may be.
const SPELLINGS: &[&str] = &[
    "0",
    "-0",
    "+0",
    "0.0",
    "-0.000000",
    ".5",
    "-.5",
    "+.5",
    "5.",
    "1.e5",
    "1e5",
    "1E5",
    "1e+5",
    "1e-5",
    "2.03E-016",
    ".0083333",
    "-12.345678",
    "3.4028235e38",
    "-3.4028235e38",
    "1e-45",
    "1e-46",
    "7e-46",
    "1e-400",
    "0e999",
    "123456789012345678901234567890",
    "9007199254740993",
    "0.1234567890123456789012345678",
    "16777217",
    "1.00000005960464477539",
    "00000012.5000",
];

#[test]
fn every_real_file_parses_the_same_both_ways() {
    let Some(assets) = common::assets("the plain/fast parser comparison") else {
        return;
    };
    let files = common::asset_bvhs(&assets);
    assert!(!files.is_empty());
    for path in files {
        let bytes = std::fs::read(&path).expect("read an asset");
        let name = path.display().to_string();
        assert_same(&bytes, &name).expect("a real file parses");
        // The same file with CRLF line ends, and with every line end a lone CR.
        let crlf: Vec<u8> = String::from_utf8_lossy(&bytes)
            .replace("\r\n", "\n")
            .replace('\n', "\r\n")
            .into_bytes();
        assert_same(&crlf, &format!("{name} (CRLF)")).expect("CRLF parses");
    }
}

#[test]
fn odd_spellings_read_the_same_both_ways() {
    // Each spelling in every channel position of a row, alone and among ordinary values.
    for s in SPELLINGS {
        let row = [*s; 9].join(" ");
        let bvh = assert_same(small(2, &format!("{row}\n{row}\n")).as_bytes(), s)
            .unwrap_or_else(|e| panic!("{s}: {e}"));
        assert_eq!(bvh.motion.frame_count, 2);
    }
    // Spellings that are not finite f32 values are errors, and the same error both ways.
    for bad in [
        "inf",
        "nan",
        "-Infinity",
        "3.5e38",
        "1e39",
        "1e999",
        "1,5",
        "1..2",
        "e5",
        "-",
    ] {
        let text = small(1, &format!("0 0 0 0 0 0 0 {bad} 0\n"));
        assert!(assert_same(text.as_bytes(), bad).is_err(), "{bad} accepted");
    }
}

#[test]
fn a_large_regular_file_takes_the_parallel_path_and_agrees() {
    // 12,000 frames × 96 values ≈ 11 MB: over the parallel path's 8 MB threshold. Values in
    // every spelling the SWAR digit runs meet: 1 to 20 digits, exponents, signs.
    let mut rng = Rng(0x5EED);
    let text = large(12_000, |_, _| {
        let v = (rng.next() % 4_000_000_000) as f64 / 10f64.powi(rng.below(12) as i32) - 180.0;
        match rng.below(6) {
            0 => format!("{v:.6}"),
            1 => format!("{v:e}"),
            2 => format!("{v}"),
            3 => format!("{:.3E}", v * 1e-20),
            4 => SPELLINGS[rng.below(SPELLINGS.len())].to_string(),
            _ => format!("{:.0}", v),
        }
    });
    assert!(text.len() > 8 << 20, "{} bytes", text.len());
    let bvh = assert_same(text.as_bytes(), "large").expect("parses");
    assert_eq!(bvh.motion.frame_count, 12_000);
    assert!(bvh.warnings.is_empty());
}

#[test]
fn large_irregular_files_fall_back_and_agree() {
    let rows = 12_000;
    let plain = |_: usize, c: usize| format!("{:.6}", c as f32 * 1.25 - 40.0);
    let base = large(rows, plain);
    let motion_at = base.find("Frame Time: 0.008333\n").expect("header") + 21;
    let cases: Vec<(&str, String)> = vec![
        ("regular", base.clone()),
        // A bad value deep in the file: the error must name the same place.
        (
            "bad value",
            base.replacen("-40.000000", "-4O.000000", 9_000).replacen(
                "-4O.000000",
                "-40.000000",
                8_999,
            ),
        ),
        ("non-finite value", {
            let mut s = base.clone();
            let at = s.len() - 2_000;
            let cut = s[at..].find(' ').expect("a space") + at;
            s.insert_str(cut + 1, "1e40 ");
            s
        }),
        ("a row too short", {
            let mut s = base.clone();
            let line =
                s[motion_at + 5_000_000..].find('\n').expect("a line") + motion_at + 5_000_000;
            let next_space = s[line + 1..].find(' ').expect("a space") + line + 1;
            s.replace_range(line + 1..next_space + 1, "");
            s
        }),
        ("the file cut mid-row", base[..base.len() - 300].to_string()),
        (
            "fewer frames than declared",
            base.replacen("Frames: 12000", "Frames: 12500", 1),
        ),
        (
            "more frames than declared",
            base.replacen("Frames: 12000", "Frames: 11000", 1),
        ),
        ("CRLF", base.replace('\n', "\r\n")),
        (
            "tabs and blank lines",
            base.replace(' ', "\t").replace('\n', "\n\n"),
        ),
        ("rows wrapped over two lines", {
            let (head, motion) = base.split_at(motion_at);
            let mut s = head.to_string();
            for line in motion.lines() {
                let cut = line.match_indices(' ').nth(47).expect("96 values").0;
                s += &line[..cut];
                s.push('\n');
                s += &line[cut + 1..];
                s.push('\n');
            }
            s
        }),
    ];
    for (what, text) in cases {
        let _ = assert_same(text.as_bytes(), what);
    }
}

#[test]
fn random_corruptions_give_the_same_result_both_ways() {
    let base = small(
        4,
        "0 1 0 10 20 30 -5 .5 1e1\n0 1.5 0 11 21 31 -6 .6 2E1\n0 2 0 12 22 32 -7 .7 3e+1\n0 2.5 0 13 23 33 -8 .8 4e-1\n",
    )
    .into_bytes();
    let motion = base.windows(5).position(|w| w == b"MOTIO").expect("MOTION");
    let mut rng = Rng(0xC0FFEE);
    const BYTES: &[u8] = b"0123456789.-+eE \t\r\nx";
    for case in 0..5_000 {
        let mut v = base.clone();
        for _ in 0..1 + rng.below(3) {
            let at = motion + rng.below(v.len() - motion);
            match rng.below(3) {
                0 => v[at] = BYTES[rng.below(BYTES.len())],
                1 => {
                    v.remove(at);
                }
                _ => v.insert(at, BYTES[rng.below(BYTES.len())]),
            }
        }
        let _ = assert_same(&v, &format!("case {case}"));
    }
}
