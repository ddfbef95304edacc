//! `vkskin export` against Blender's BVH import + glTF export, and what a long clip costs.
//!
//! `cargo bench --bench export`, in one run:
//! 1. Where the time of an export goes, in the library: reading the BVH and binding the
//!    mannequin (`Rig::from_clip`), then `export_glb` itself.
//! 2. Whole processes, run alternately, best of each: `vkskin export` (with the mannequin, and
//!    `--skeleton-only`, which is what Blender writes) and, where `blender` is on the PATH,
//!    Blender's own conversion (`scripts/blender/bvh_to_gltf.py`): the ratio is the issue's
//!    measure (goal ≥ 100×).
//! 3. A long clip (the walk's frames repeated to 10 MB and to 100 MB of BVH): time and peak
//!    memory of the whole process. The peak should grow by the channel values (4 bytes a value,
//!    less than the text) and the output, not by the decoded frames.
//!
//! The CMU walk comes from the shared assets; without them, the built-in walk stands in (and
//! the Blender row is left out, being about another clip).

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use vkskin::anim::{bvh, Clip, TranslationMode};
use vkskin::export::{export_glb, ExportOptions};
use vkskin::mesh::blend::BlendMode;
use vkskin::rig::{Rig, RigOptions};

fn best<T>(runs: usize, mut f: impl FnMut() -> T) -> Duration {
    let mut best = Duration::MAX;
    for _ in 0..runs {
        let t = Instant::now();
        black_box(f());
        best = best.min(t.elapsed());
    }
    best
}

/// Runs `command` and gives its wall time and its peak resident memory (bytes), from the
/// kernel's accounting of the child (`wait4`).
fn run(command: &mut Command) -> (Duration, u64) {
    let t = Instant::now();
    let child = command
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn");
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value of the plain C struct.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `pid` is our own child, not yet waited for (the `Child` is forgotten below, so
    // nothing else reaps it), and both pointers are to live locals.
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    let elapsed = t.elapsed();
    std::mem::forget(child);
    assert_eq!(r, pid, "wait4");
    assert!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "{command:?} failed"
    );
    (elapsed, usage.ru_maxrss as u64 * 1024)
}

fn ms(d: Duration) -> String {
    format!("{:.1} ms", d.as_secs_f64() * 1e3)
}

fn main() {
    let assets = std::env::var_os("VKSKIN_ASSETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/assets"));
    let scratch = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bench-export");
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).expect("scratch");
    let cmu = assets.join("bvh/pybvh__cmu_12_01_walk.bvh");
    let (walk, name): (PathBuf, &str) = if cmu.is_file() {
        (cmu, "the CMU walk (524 frames, 31 joints)")
    } else {
        let p = scratch.join("walk.bvh");
        std::fs::write(&p, vkskin::anim::demo::walk_bvh(8)).expect("write");
        (p, "the built-in walk (shared assets absent)")
    };
    let text = std::fs::read(&walk).expect("read");
    println!("## vkskin export: {name}\n");

    // 1. In the library.
    let clip = || {
        Clip::new_lazy(
            bvh::parse(&text, "walk.bvh").expect("parse"),
            TranslationMode::Auto,
        )
    };
    let rig_time = best(5, || {
        Rig::from_clip(clip(), "walk.bvh", &RigOptions::default()).expect("rig")
    });
    let rig = Rig::from_clip(clip(), "walk.bvh", &RigOptions::default()).expect("rig");
    let options = ExportOptions::all_frames(rig.clip(), BlendMode::Linear, "walk");
    let export_time = best(10, || export_glb(&rig, &options).expect("export"));
    let (bytes, _) = export_glb(&rig, &options).expect("export");
    println!("| step (library, best of 5–10) | time |");
    println!("| --- | --- |");
    println!(
        "| read the BVH, bind the mannequin (`Rig::from_clip`) | {} |",
        ms(rig_time)
    );
    println!(
        "| `export_glb` ({} bytes) | {} |\n",
        bytes.len(),
        ms(export_time)
    );

    // 2. Whole processes.
    let vkskin = env!("CARGO_BIN_EXE_vkskin");
    let out = scratch.join("out.glb");
    let blender = Command::new("blender")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
        && assets.join("bvh").is_dir();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/blender/bvh_to_gltf.py");
    let runs = 5;
    let (mut full, mut skel, mut blend) = (Duration::MAX, Duration::MAX, Duration::MAX);
    for _ in 0..runs {
        full = full.min(
            run(Command::new(vkskin)
                .arg("export")
                .arg(&walk)
                .arg("-o")
                .arg(&out))
            .0,
        );
        skel = skel.min(
            run(Command::new(vkskin)
                .arg("export")
                .arg(&walk)
                .arg("--skeleton-only")
                .arg("-o")
                .arg(&out))
            .0,
        );
        if blender {
            blend = blend.min(
                run(Command::new("blender")
                    .args(["-b", "--factory-startup", "--python"])
                    .arg(&script)
                    .arg("--")
                    .arg(&walk)
                    .arg(scratch.join("blender.glb")))
                .0,
            );
        }
    }
    println!("| whole process, best of {runs}, run alternately | time | vs Blender |");
    println!("| --- | --- | --- |");
    let ratio = |d: Duration| {
        if blender {
            format!("{:.0}×", blend.as_secs_f64() / d.as_secs_f64())
        } else {
            "(no blender here)".to_string()
        }
    };
    println!(
        "| `vkskin export` (the mannequin, linear weights) | {} | {} |",
        ms(full),
        ratio(full)
    );
    println!(
        "| `vkskin export --skeleton-only` | {} | {} |",
        ms(skel),
        ratio(skel)
    );
    if blender {
        println!("| Blender 3.4: BVH import + glTF export (`scripts/blender/bvh_to_gltf.py`) | {} | 1× |", ms(blend));
    }
    println!();

    // 3. Long clips.
    let source = String::from_utf8_lossy(&text).into_owned();
    let (hierarchy, motion) = source.split_once("MOTION").expect("MOTION");
    let mut lines = motion.lines().filter(|l| !l.trim().is_empty());
    let _frames = lines.next();
    let frame_time = lines.next().expect("Frame Time");
    let rows: Vec<&str> = lines.collect();
    println!("| clip | frames | output | time | peak memory |");
    println!("| --- | --- | --- | --- | --- |");
    for mb in [10usize, 100] {
        let row_bytes = rows.iter().map(|r| r.len() + 1).sum::<usize>() / rows.len();
        let frames = mb * 1_000_000 / row_bytes;
        let mut long = format!("{hierarchy}MOTION\nFrames: {frames}\n{frame_time}\n");
        for f in 0..frames {
            long.push_str(rows[f % rows.len()]);
            long.push('\n');
        }
        let path = scratch.join(format!("long{mb}.bvh"));
        std::fs::write(&path, long).expect("write");
        let (t, peak) = run(Command::new(vkskin)
            .arg("export")
            .arg(&path)
            .arg("-o")
            .arg(&out));
        let size = std::fs::metadata(&out).expect("output").len();
        println!(
            "| {mb} MB of BVH | {frames} | {:.1} MB | {:.2} s | {:.0} MB |",
            size as f64 / 1e6,
            t.as_secs_f64(),
            peak as f64 / 1e6
        );
    }
}
