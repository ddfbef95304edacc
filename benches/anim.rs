//! The CPU half's speed: parsing a 100 MB BVH file (against the `bvh_anim` crate, in the same
//! run) and the per-frame hierarchy walk.
//!
//! `cargo bench --bench anim` (add `-- --quick` for a 10 MB file). Figures go in BENCHMARKS.md.
//!
//! `anim --write-file` only writes the generated file and prints its path; `anim --bvh-anim FILE`
//! only reads and parses FILE with `bvh_anim`, as a whole process, for comparing with
//! `vkskin info FILE` under `hyperfine` (BENCHMARKS.md, "Loading").

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use vkskin::anim::{bvh, Clip, TranslationMode, Wrap};

/// A CMU-like skeleton (31 joints: a 6-channel root and 30 three-channel joints in ZYX order,
/// as the cgspeed conversions write) with `frames` rows of smoothly varying values.
fn generate(frames: usize) -> String {
    use std::fmt::Write;
    let mut s = String::from("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0.000000 0.000000 0.000000\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n");
    // A chain of 30 joints under the root, three chains of ten so the tree is not a line.
    for chain in 0..3 {
        for k in 0..10 {
            let _ = writeln!(
                s,
                "{}JOINT j{chain}_{k}\n{0}{{\n{0}\tOFFSET {:.6} {:.6} {:.6}\n{0}\tCHANNELS 3 Zrotation Yrotation Xrotation",
                "\t".repeat(k + 1),
                0.5 * chain as f32,
                1.7 + 0.1 * k as f32,
                -0.2
            );
        }
        s += &format!(
            "{}End Site\n{0}{{\n{0}\tOFFSET 0.000000 1.000000 0.000000\n{0}}}\n",
            "\t".repeat(11)
        );
        for k in (0..10).rev() {
            let _ = writeln!(s, "{}}}", "\t".repeat(k + 1));
        }
    }
    s += "}\nMOTION\n";
    let _ = write!(s, "Frames: {frames}\nFrame Time: 0.008333\n");
    let mut x: u32 = 12345;
    for f in 0..frames {
        for c in 0..96 {
            x = x.wrapping_mul(1664525).wrapping_add(1013904223);
            let noise = (x >> 8) as f32 / (1 << 24) as f32;
            let v = ((f as f32 * 0.01 + c as f32).sin() * 90.0) + noise;
            let _ = write!(s, "{v:.6} ");
        }
        s.pop();
        s += "\n";
    }
    s
}

fn best_of<T>(runs: usize, mut f: impl FnMut() -> T) -> (Duration, T) {
    let mut best = Duration::MAX;
    let mut last = None;
    for _ in 0..runs {
        let t = Instant::now();
        let r = f();
        best = best.min(t.elapsed());
        last = Some(r);
    }
    (best, last.expect("at least one run"))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(file) = args
        .iter()
        .position(|a| a == "--bvh-anim")
        .and_then(|i| args.get(i + 1))
    {
        let bytes = std::fs::read(file).expect("read");
        black_box(bvh_anim::from_bytes(&bytes).expect("bvh_anim parses"));
        return;
    }
    let quick = args.iter().any(|a| a == "--quick");
    let frames = if quick { 10_000 } else { 100_000 };
    let dir = std::env::temp_dir().join("vkskin-bench");
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join(format!("cmu31_{frames}.bvh"));
    if !path.exists() {
        std::fs::write(&path, generate(frames)).expect("write the generated file");
    }
    if args.iter().any(|a| a == "--write-file") {
        println!("{}", path.display());
        return;
    }
    let size = std::fs::metadata(&path).expect("stat").len() as f64;
    let mb = size / 1e6;
    println!(
        "file: {} ({mb:.1} MB, 31 joints, {frames} frames)",
        path.display()
    );

    // Whole job as a process would do it: read the file, parse it.
    let (ours, clip) = best_of(3, || {
        let b = bvh::load(&path).expect("vkskin parses");
        black_box(b)
    });
    assert_eq!(clip.motion.frame_count, frames);
    let (theirs, _) = best_of(3, || {
        let bytes = std::fs::read(&path).expect("read");
        black_box(bvh_anim::from_bytes(&bytes).expect("bvh_anim parses"))
    });
    println!(
        "parse  vkskin   {:8.1} ms  {:7.1} MB/s",
        ours.as_secs_f64() * 1e3,
        mb / ours.as_secs_f64()
    );
    println!(
        "parse  bvh_anim {:8.1} ms  {:7.1} MB/s",
        theirs.as_secs_f64() * 1e3,
        mb / theirs.as_secs_f64()
    );
    println!(
        "parse  ratio    {:.2}x (bvh_anim time / vkskin time)",
        theirs.as_secs_f64() / ours.as_secs_f64()
    );

    // Loading: decoding every frame into local transforms (a player's load), the whole clip's
    // bounds, and what `vkskin info` does after the parse: a clip that is never decoded, its
    // bounds and bind pose computed frame by frame (`Clip::new_lazy`). The clone of the parsed
    // file is inside each timing, the same for all three.
    let (decode, _) = best_of(3, || {
        black_box(Clip::new(clip.clone(), TranslationMode::Auto))
    });
    let (summary, _) = best_of(3, || {
        let lazy = Clip::new_lazy(clip.clone(), TranslationMode::Auto);
        let bind = lazy.bind_pose(vkskin::anim::BindPose::Auto).expect("auto");
        black_box((bind, lazy.bounds()))
    });
    let clip = Clip::new(clip, TranslationMode::Auto);
    let (bounds, _) = best_of(3, || black_box(clip.bounds()));
    println!(
        "load   Clip::new {:8.1} ms (decode every frame)",
        decode.as_secs_f64() * 1e3
    );
    println!(
        "load   bounds    {:8.1} ms (every frame posed, decoded clip)",
        bounds.as_secs_f64() * 1e3
    );
    println!(
        "load   info      {:8.1} ms (Clip::new_lazy, bind pose, bounds: nothing kept)",
        summary.as_secs_f64() * 1e3
    );

    // The per-frame walk: every joint's world matrix at a frame, and at a time between frames.
    pose_bench(&clip, frames.min(20_000));
    if let Some(real) = std::env::var_os("VKSKIN_ASSETS")
        .map(std::path::PathBuf::from)
        .or_else(|| Some(Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets")))
        .map(|a| a.join("bvh/makehuman__face-poseunits.bvh"))
        .filter(|p| p.exists())
    {
        let c = Clip::new(bvh::load(&real).expect("parse"), TranslationMode::Auto);
        println!(
            "(real file: {}, {} joints)",
            real.display(),
            c.skeleton.len()
        );
        pose_bench(&c, 20_000);
    }
}

fn pose_bench(clip: &Clip, poses: usize) {
    let joints = clip.skeleton.len();
    let n = clip.frame_count();
    let mut world = Vec::with_capacity(joints);
    let (frame_time, _) = best_of(5, || {
        for i in 0..poses {
            clip.world_at_frame(i % n, &mut world);
            black_box(&world);
        }
    });
    let (time_time, _) = best_of(5, || {
        for i in 0..poses {
            clip.world_at_time(
                (i % n) as f64 * clip.frame_time() * 0.99 + 1e-4,
                Wrap::Loop,
                &mut world,
            );
            black_box(&world);
        }
    });
    let per = |d: Duration| d.as_secs_f64() * 1e9 / (poses * joints) as f64;
    println!(
        "pose   at frame  {:6.1} ns per joint per pose ({joints} joints)",
        per(frame_time)
    );
    println!(
        "pose   at time   {:6.1} ns per joint per pose (slerp between frames)",
        per(time_time)
    );
}
