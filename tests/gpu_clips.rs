//! The renderer end to end, as a user runs it (`vkskin render`, `vkskin skin --gpu`), on real
//! clips and on the built-in demo clip, always under the validation layer (`VKSKIN_VALIDATION=1`:
//! the binary exits non-zero on any validation message or logged warning, leaks at teardown
//! included).
//!
//! - `skin --gpu` (what the GPU pipeline itself computed) equals the CPU reference within 1e-4
//!   of the mesh size, at several frames of real clips, for both normal paths.
//! - Pictures of a few frames match goldens in `tests/golden/` (see [`compare`] for the
//!   tolerance). On a mismatch the actual picture is written under `target/golden-actual/`.
//! - A GIF of a clip has the frame count its length and fps call for, and its frames differ.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn vkskin(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(args)
        .env("VKSKIN_VALIDATION", "1")
        .env("VKSKIN_LOG", "warn")
        .output()
        .expect("run vkskin");
    assert!(
        out.status.success(),
        "vkskin {args:?} failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("gpu_clips-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn walk() -> String {
    format!("{}/examples/walk.bvh", env!("CARGO_MANIFEST_DIR"))
}

type Obj = (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<[usize; 3]>);

/// `v` lines, `vn` lines and (triangle) `f` lines of an OBJ vkskin wrote.
fn read_obj(path: &Path) -> Obj {
    let text = std::fs::read_to_string(path).expect("read obj");
    let (mut v, mut vn, mut f) = (Vec::new(), Vec::new(), Vec::new());
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") | Some("vn") => {
                let xyz: Vec<f32> = it.filter_map(|s| s.parse().ok()).collect();
                let target = if line.starts_with("vn") {
                    &mut vn
                } else {
                    &mut v
                };
                target.push([xyz[0], xyz[1], xyz[2]]);
            }
            Some("f") => {
                let idx: Vec<usize> = it
                    .filter_map(|s| s.split('/').next()?.parse::<usize>().ok())
                    .collect();
                f.push([idx[0] - 1, idx[1] - 1, idx[2] - 1]);
            }
            _ => {}
        }
    }
    (v, vn, f)
}

fn assert_gpu_matches_cpu(bvh: &str, extra: &[&str], frame: usize, normals: &str, dir: &Path) {
    let tag = format!(
        "{}-{frame}-{normals}",
        Path::new(bvh).file_stem().unwrap().to_string_lossy()
    );
    let cpu = dir.join(format!("{tag}-cpu.obj"));
    let gpu = dir.join(format!("{tag}-gpu.obj"));
    let f = frame.to_string();
    let mut args = vec!["skin", bvh, "--frame", &f];
    args.extend_from_slice(extra);
    let mut cpu_args = args.clone();
    cpu_args.extend_from_slice(&["-o", cpu.to_str().unwrap()]);
    vkskin(&cpu_args);
    let mut gpu_args = args.clone();
    gpu_args.extend_from_slice(&["--gpu", "--normals", normals, "-o", gpu.to_str().unwrap()]);
    vkskin(&gpu_args);
    let ((cv, cn, faces), (gv, gn, _)) = (read_obj(&cpu), read_obj(&gpu));
    assert_eq!(cv.len(), gv.len(), "{tag}");
    assert_eq!(cn.len(), gn.len(), "{tag}");
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in &cv {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let size = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f32>().sqrt();
    let dist =
        |a: &[f32; 3], b: &[f32; 3]| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f32>().sqrt();
    let worst = cv
        .iter()
        .zip(&gv)
        .map(|(a, b)| dist(a, b))
        .fold(0.0, f32::max);
    assert!(
        gv.iter().chain(&gn).flatten().all(|x| x.is_finite()),
        "{tag}: the GPU output has a NaN or infinity"
    );
    assert!(
        worst <= 1e-4 * size,
        "{tag}: positions differ by {worst} (mesh size {size})"
    );
    // Normals: a unit vector's direction is only as exact as its triangle is large. A position
    // error e turns the normal of a triangle with edges of length l by about e / l, so compare
    // at 1e-4 of the mesh size divided by the triangle's shorter edge scale (sqrt of twice its
    // area), and never tighter than 1e-3.
    let sub = |a: [f32; 3], b: [f32; 3]| glam::Vec3::from_array(a) - glam::Vec3::from_array(b);
    for (t, face) in faces.iter().enumerate() {
        let [a, b, c] = face.map(|i| cv[i]);
        let scale = sub(b, a).cross(sub(c, a)).length().sqrt();
        let allowed = (1e-4 * size / scale.max(1e-12)).max(1e-3);
        let d = dist(&cn[t], &gn[t]);
        assert!(
            d <= allowed,
            "{tag}: triangle {t} normal differs by {d} (allowed {allowed})"
        );
    }
}

#[test]
fn gpu_skinning_equals_the_cpu_reference_on_the_demo_clip() {
    let dir = scratch("demo-capture");
    for frame in [0, 20, 50] {
        for normals in ["geometry", "derivatives"] {
            assert_gpu_matches_cpu(&walk(), &[], frame, normals, &dir);
        }
    }
}

#[test]
fn gpu_skinning_equals_the_cpu_reference_on_real_clips() {
    let Some(assets) = common::assets("GPU capture on real clips") else {
        return;
    };
    let dir = scratch("real-capture");
    let walk = assets.join("bvh/pybvh__cmu_12_01_walk.bvh");
    for frame in [0, 174, 349, 523] {
        for normals in ["geometry", "derivatives"] {
            assert_gpu_matches_cpu(walk.to_str().unwrap(), &[], frame, normals, &dir);
        }
    }
    // The MakeHuman robot with its own mesh and weights: the "Done when" pair.
    let bot = assets.join("bvh/mh2bot__idle1.bvh");
    let mesh = assets.join("mesh/makehuman2-mh2bot/base.obj");
    let weights = format!(
        "weights={}",
        assets
            .join("mesh/makehuman2-mh2bot/default_weights.mhw")
            .display()
    );
    let extra = ["--mesh", mesh.to_str().unwrap(), "--bind", &weights];
    for frame in [0, 13, 39] {
        for normals in ["geometry", "derivatives"] {
            assert_gpu_matches_cpu(bot.to_str().unwrap(), &extra, frame, normals, &dir);
        }
    }
}

/// Compares a picture with its golden. Bounded by lavapipe: the same Mesa build renders the
/// same pixels every time, but another llvmpipe version (or a real GPU) may place MSAA samples
/// and round edge coverage differently along the silhouette, so up to 0.25% of pixels (144 at
/// 320x180) may differ by more than 48 (of 255) in some channel, and the mean difference must
/// stay under 1.0 — a misplaced hand (a few hundred pixels), a wrong pose, light or camera
/// changes far more than that (a frame 10 frames later differs by about 10x these).
fn compare(name: &str, actual: &image::RgbaImage) {
    let golden_path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("{name}.png"));
    let actual_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/golden-actual");
    if std::env::var_os("VKSKIN_BLESS").is_some() {
        actual.save(&golden_path).expect("write golden");
        eprintln!("blessed {}", golden_path.display());
        return;
    }
    let golden = image::open(&golden_path)
        .unwrap_or_else(|e| panic!("{}: {e} (VKSKIN_BLESS=1 writes it)", golden_path.display()))
        .to_rgba8();
    let save_actual = || {
        std::fs::create_dir_all(&actual_dir).expect("target dir");
        let p = actual_dir.join(format!("{name}.png"));
        actual.save(&p).expect("write actual");
        p
    };
    if golden.dimensions() != actual.dimensions() {
        panic!(
            "{name}: size {:?} vs golden {:?}; actual in {}",
            actual.dimensions(),
            golden.dimensions(),
            save_actual().display()
        );
    }
    let (mut sum, mut far) = (0u64, 0usize);
    for (a, g) in actual.pixels().zip(golden.pixels()) {
        let d = (0..3)
            .map(|k| (a[k] as i32 - g[k] as i32).unsigned_abs())
            .max()
            .unwrap_or(0);
        sum += d as u64;
        far += (d > 48) as usize;
    }
    let n = (actual.width() * actual.height()) as usize;
    let mean = sum as f64 / n as f64;
    if far as f64 > 0.0025 * n as f64 || mean > 1.0 {
        panic!(
            "{name}: differs from {} (mean {mean:.2}, {far} of {n} pixels far off); actual in {}",
            golden_path.display(),
            save_actual().display()
        );
    }
}

fn render_png(args: &[&str], dir: &Path, name: &str) -> image::RgbaImage {
    let out = dir.join(format!("{name}.png"));
    let mut all = vec!["render"];
    all.extend_from_slice(args);
    // The goldens here are the pictures without shadows (the same pictures they always were:
    // lit.frag without its `shadows` variant); tests/gpu_shadows.rs has the shadowed ones.
    all.extend_from_slice(&["--shadows", "off"]);
    all.extend_from_slice(&["--size", "320x180", "-o", out.to_str().unwrap()]);
    vkskin(&all);
    image::open(&out).expect("read png").to_rgba8()
}

#[test]
fn pictures_of_the_demo_clip_match_their_goldens() {
    let dir = scratch("demo-golden");
    let w = walk();
    for frame in [0, 9, 27] {
        let name = format!("walk-{frame}");
        let f = frame.to_string();
        compare(&name, &render_png(&[&w, "--frame", &f], &dir, &name));
    }
    compare(
        "walk-9-joints",
        &render_png(
            &[&w, "--frame", "9", "--color", "joints"],
            &dir,
            "walk-9-joints",
        ),
    );
    compare(
        "walk-9-derivatives",
        &render_png(
            &[&w, "--frame", "9", "--normals", "derivatives"],
            &dir,
            "walk-9-derivatives",
        ),
    );
}

#[test]
fn pictures_of_real_clips_match_their_goldens() {
    let Some(assets) = common::assets("golden pictures of real clips") else {
        return;
    };
    let dir = scratch("real-golden");
    let cmu = assets.join("bvh/pybvh__cmu_12_01_walk.bvh");
    for frame in [100, 300] {
        let name = format!("cmu_12_01_walk-{frame}");
        let f = frame.to_string();
        compare(
            &name,
            &render_png(&[cmu.to_str().unwrap(), "--frame", &f], &dir, &name),
        );
    }
    let dab = assets.join("bvh/animateddrawings__fair1_dab.bvh");
    compare(
        "fair1_dab-200",
        &render_png(
            &[dab.to_str().unwrap(), "--frame", "200"],
            &dir,
            "fair1_dab-200",
        ),
    );
    let bot = assets.join("bvh/mh2bot__greetings.bvh");
    let mesh = assets.join("mesh/makehuman2-mh2bot/base.obj");
    let weights = format!(
        "weights={}",
        assets
            .join("mesh/makehuman2-mh2bot/default_weights.mhw")
            .display()
    );
    compare(
        "mh2bot_greetings",
        &render_png(
            &[
                bot.to_str().unwrap(),
                "--mesh",
                mesh.to_str().unwrap(),
                "--bind",
                &weights,
            ],
            &dir,
            "mh2bot_greetings",
        ),
    );
}

/// How long the frames of a GIF play, in milliseconds.
fn play_time_ms(frames: &[image::Frame]) -> u32 {
    frames
        .iter()
        .map(|f| {
            let (n, d) = f.delay().numer_denom_ms();
            n / d.max(1)
        })
        .sum()
}

/// Frames of an animated GIF, decoded.
fn gif_frames(path: &Path) -> Vec<image::Frame> {
    use image::AnimationDecoder;
    let file = std::io::BufReader::new(std::fs::File::open(path).expect("open gif"));
    image::codecs::gif::GifDecoder::new(file)
        .expect("decode gif")
        .into_frames()
        .collect_frames()
        .expect("gif frames")
}

#[test]
fn a_gif_has_the_frames_its_length_and_fps_call_for() {
    let dir = scratch("gif");
    let gif = dir.join("walk.gif");
    // The demo clip is 2.4 s long (73 frames at 30 fps); at 10 fps that is 24 steps, so 25
    // pictures with the end, 24 when looping (the end equals the start).
    vkskin(&[
        "render",
        &walk(),
        "--all",
        "--fps",
        "10",
        "--size",
        "160x90",
        "--quiet",
        "-o",
        gif.to_str().unwrap(),
    ]);
    let frames = gif_frames(&gif);
    assert_eq!(frames.len(), 25);
    let total_ms = play_time_ms(&frames);
    assert_eq!(total_ms, 2500, "25 pictures of 100 ms");
    assert_ne!(frames[0].buffer(), frames[5].buffer(), "the figure moves");

    vkskin(&[
        "render",
        &walk(),
        "--all",
        "--loop",
        "--fps",
        "10",
        "--size",
        "160x90",
        "--quiet",
        "-o",
        gif.to_str().unwrap(),
    ]);
    assert_eq!(gif_frames(&gif).len(), 24);

    // Slow motion: half speed doubles the pictures; --frames and --from/--to pick a part.
    vkskin(&[
        "render",
        &walk(),
        "--frames",
        "0..36",
        "--speed",
        "0.5",
        "--fps",
        "10",
        "--size",
        "160x90",
        "--quiet",
        "-o",
        gif.to_str().unwrap(),
    ]);
    assert_eq!(gif_frames(&gif).len(), 25, "1.2 s at half speed and 10 fps");
    let seq = dir.join("seq/");
    vkskin(&[
        "render",
        &walk(),
        "--from",
        "0.5",
        "--to",
        "1.0",
        "--fps",
        "10",
        "--size",
        "160x90",
        "--quiet",
        "-o",
        seq.to_str().unwrap(),
    ]);
    let mut names: Vec<String> = std::fs::read_dir(&seq)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    names.sort();
    // The frames, and the manifest that lets a later, shorter sequence remove their tail.
    assert_eq!(
        names,
        [
            ".vkskin-sequence",
            "frame_0001.png",
            "frame_0002.png",
            "frame_0003.png",
            "frame_0004.png",
            "frame_0005.png",
            "frame_0006.png"
        ]
    );
}

#[test]
fn a_gif_of_a_real_clip_plays_at_its_real_speed() {
    let Some(assets) = common::assets("a GIF of a real clip") else {
        return;
    };
    let dir = scratch("real-gif");
    let gif = dir.join("jacks.gif");
    // 125 frames at 0.03333 s: 4.133 s; at 12 fps that is 49 steps (49.6), so 50 pictures.
    let jacks = assets.join("bvh/animateddrawings__cmu1_jumping_jacks.bvh");
    vkskin(&[
        "render",
        jacks.to_str().unwrap(),
        "--all",
        "--fps",
        "12",
        "--size",
        "160x90",
        "--quiet",
        "-o",
        gif.to_str().unwrap(),
    ]);
    let frames = gif_frames(&gif);
    assert_eq!(frames.len(), 50);
    let total_ms = play_time_ms(&frames);
    assert!(
        (total_ms as f64 - 50.0 * 1000.0 / 12.0).abs() <= 10.0,
        "{total_ms} ms"
    );
    assert_ne!(frames[0].buffer(), frames[10].buffer());
}

#[test]
fn the_demo_works_from_an_empty_folder() {
    let dir = scratch("demo-empty");
    let out = Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(["demo", "--quiet"])
        .current_dir(&dir)
        .env("VKSKIN_VALIDATION", "1")
        .env("VKSKIN_LOG", "warn")
        .env("VKSKIN_ASSETS", dir.join("nothing-here"))
        .output()
        .expect("run vkskin demo");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let gif = dir.join("vkskin-demo.gif");
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.contains("vkskin-demo.gif"), "says where: {said}");
    let frames = gif_frames(&gif);
    // Two walk cycles of 1.2 s at 30 fps, looping: 72 pictures, the last before the first.
    assert_eq!(frames.len(), 72);
    assert_ne!(frames[0].buffer(), frames[18].buffer());
}

#[test]
fn no_vulkan_driver_is_one_sentence_pointing_to_deps_sh() {
    for args in [
        vec!["devices"],
        vec!["render", "examples/walk.bvh", "-o", "unused.png"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_vkskin"))
            .args(&args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            // The loader then finds no driver at all.
            .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
            .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
            .env("VKSKIN_LOG", "warn")
            .output()
            .expect("run vkskin");
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("scripts/deps.sh") && err.contains("lavapipe"),
            "{args:?}: {err}"
        );
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    }
}

/// The library's `DeviceNotFound` lists the devices in its own words; the program's line names
/// its `devices` command instead (`src/cli/hint.rs`). Refused before anything is drawn.
#[test]
fn a_device_that_is_not_there_points_to_vkskin_devices() {
    let dir = scratch("no-such-device");
    let out = Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args([
            "render",
            "examples/walk.bvh",
            "--device",
            "no-such-gpu",
            "-o",
        ])
        .arg(dir.join("unused.png"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("VKSKIN_LOG", "warn")
        .output()
        .expect("run vkskin");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.starts_with(
            "vkskin: no Vulkan device matches `no-such-gpu`; `vkskin devices` lists them: 0: "
        ),
        "{err}"
    );
    assert!(!dir.join("unused.png").exists());
}

/// A small crowd (16 members, a fixed seed, half a second in): its layout, headings, clip times,
/// levels of detail and the ground match the golden. The pose of each member is checked against
/// the CPU in tests/gpu_crowd.rs; this pins the whole picture.
#[test]
fn a_small_crowd_matches_its_golden() {
    let dir = scratch("crowd-golden");
    let w = walk();
    let name = "crowd-16";
    compare(
        name,
        &render_png(
            &[&w, "--crowd", "16", "--seed", "5", "--time", "0.5"],
            &dir,
            name,
        ),
    );
}
