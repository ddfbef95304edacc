//! Shadows from the key light (issue 18), as a user runs them (`vkskin render --shadows on|off`),
//! always under the validation layer with synchronization validation (`VKSKIN_VALIDATION=1`:
//! the binary exits non-zero on any validation message or logged warning, so every render here
//! is also a hazard check of the shadow pass's barriers).
//!
//! - The ground where the figure's shadow falls is darker with shadows than without, and
//!   nothing gets brighter; the ground far from the figure is unchanged.
//! - The figure shadows itself: some of its own clay is darker with shadows; and a mesh with an
//!   "arm" held in front of a "body" (two boxes of one mesh, through the library) casts the
//!   arm's shadow on the body where the light says, and nowhere else on it.
//! - A clip drawn with two frames in flight (one shadow map per slot) validates.
//! - `--shadows off` draws today's golden; `--shadows on` matches `walk-9-shadows.png`.
//! - `--shadows maybe` is one line naming the flag, exit 2.
//!
//! On a mismatch the actual picture is written under `target/golden-actual/`.

use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::atomic::Ordering;

use glam::{Mat4, Vec3};
use vkskin::gpu::testing::CountingLogger;
use vkskin::gpu::{Camera, Ground, Renderer, RendererOptions};
use vkskin::mesh::SkinVertex;

mod common;
use common::vkskin as run;

fn vkskin(args: &[&str]) -> Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "vkskin {args:?} failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("gpu_shadows-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn walk() -> String {
    format!("{}/examples/walk.bvh", env!("CARGO_MANIFEST_DIR"))
}

/// `render WALK --frame 9 --size 320x180` with `extra` flags, read back.
fn render(extra: &[&str], dir: &Path, name: &str) -> image::RgbaImage {
    let out = dir.join(format!("{name}.png"));
    let w = walk();
    let mut args = vec!["render", w.as_str(), "--frame", "9", "--size", "320x180"];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["-o", out.to_str().expect("utf-8")]);
    vkskin(&args);
    image::open(&out).expect("read png").to_rgba8()
}

/// The golden pictures' tolerance (as tests/gpu_clips.rs): at most 0.25 % of the pixels more
/// than 48 (of 255) apart in any channel, and a mean difference of at most 1 — bounded by
/// lavapipe's rasterization at triangle edges, not by the shading.
fn compare(name: &str, actual: &image::RgbaImage) {
    let golden_path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("{name}.png"));
    if std::env::var_os("VKSKIN_BLESS").is_some() {
        actual.save(&golden_path).expect("write golden");
        eprintln!("blessed {}", golden_path.display());
        return;
    }
    let golden = image::open(&golden_path)
        .unwrap_or_else(|e| panic!("{}: {e} (VKSKIN_BLESS=1 writes it)", golden_path.display()))
        .to_rgba8();
    let save_actual = || {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/golden-actual");
        std::fs::create_dir_all(&dir).expect("target dir");
        let p = dir.join(format!("{name}.png"));
        actual.save(&p).expect("write actual");
        p
    };
    assert_eq!(
        golden.dimensions(),
        actual.dimensions(),
        "{name}: actual in {}",
        save_actual().display()
    );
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
    assert!(
        far as f64 <= 0.0025 * n as f64 && mean <= 1.0,
        "{name}: differs from {} (mean {mean:.2}, {far} of {n} pixels far off); actual in {}",
        golden_path.display(),
        save_actual().display()
    );
}

/// Clay is warm (red well above blue); the ground is grey (the channels within a few levels).
fn is_clay(p: &image::Rgba<u8>) -> bool {
    p[0] as i32 > p[2] as i32 + 25
}
fn is_ground(p: &image::Rgba<u8>) -> bool {
    let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
    (r - g).abs() <= 3 && (g - b).abs() <= 3 && r > 40
}

/// How much darker `on` is than `off` at a pixel (the largest channel drop; negative: brighter).
fn darkening(on: &image::Rgba<u8>, off: &image::Rgba<u8>) -> i32 {
    (0..3)
        .map(|k| off[k] as i32 - on[k] as i32)
        .max()
        .unwrap_or(0)
}

#[test]
fn the_figure_shadows_the_ground_and_itself_and_nothing_gets_brighter() {
    let dir = scratch("on-off");
    let off = render(&["--shadows", "off"], &dir, "off");
    let on = render(&["--shadows", "on"], &dir, "on");
    let (w, h) = on.dimensions();
    let mut ground_darker = Vec::new();
    let mut clay_darker = 0;
    for (x, y, p) in on.enumerate_pixels() {
        let q = off.get_pixel(x, y);
        let d = darkening(p, q);
        // Shadows only take light away: no pixel gets brighter (a level of rounding allowed).
        assert!(
            d >= -1,
            "({x}, {y}) is brighter with shadows: {p:?} vs {q:?}"
        );
        if d >= 10 && is_ground(q) {
            ground_darker.push((x, y));
        }
        if d >= 10 && is_clay(q) {
            clay_darker += 1;
        }
    }
    // The shadow on the ground: a patch of pixels, next to the figure's feet, that the key
    // light no longer reaches (the key light is 0.9 of the light there, the ground keeps the
    // fill and sky). 320x180: the figure covers about 3,000 pixels.
    assert!(
        ground_darker.len() > 300,
        "only {} ground pixels darker with shadows (pictures in {})",
        ground_darker.len(),
        dir.display()
    );
    // The key light comes from the camera's upper left: the shadow falls to the right of
    // where it would if the light were straight above, and below the figure's middle.
    let figure: Vec<(u32, u32)> = off
        .enumerate_pixels()
        .filter(|(_, _, p)| is_clay(p))
        .map(|(x, y, _)| (x, y))
        .collect();
    let mid_y = figure.iter().map(|p| p.1 as f64).sum::<f64>() / figure.len() as f64;
    let shadow_y =
        ground_darker.iter().map(|p| p.1 as f64).sum::<f64>() / ground_darker.len() as f64;
    assert!(
        shadow_y > mid_y,
        "the shadow (mean row {shadow_y:.0}) is above the figure's middle ({mid_y:.0})"
    );
    // The figure shadows itself (at this frame: the head on the shoulders, the arm on the hip;
    // 91 pixels at 640x360, about a quarter of that here).
    assert!(
        clay_darker > 10,
        "only {clay_darker} pixels of the figure are darker with shadows (pictures in {})",
        dir.display()
    );
    // Far from the figure (the picture's left and right tenths, where no shadow can reach at
    // this light), the ground is exactly as it was.
    for (x, y, p) in on.enumerate_pixels() {
        if x < w / 10 || x >= w - w / 10 {
            assert_eq!(
                p,
                off.get_pixel(x, y),
                "({x}, {y}) changed, far from the figure"
            );
        }
    }
    let _ = h;
}

#[test]
fn shadows_off_draws_todays_golden_and_on_draws_the_shadow_golden() {
    let dir = scratch("goldens");
    compare("walk-9", &render(&["--shadows", "off"], &dir, "walk-9"));
    compare("walk-9-shadows", &render(&[], &dir, "walk-9-shadows"));
    compare(
        "walk-9-derivatives-shadows",
        &render(
            &["--normals", "derivatives"],
            &dir,
            "walk-9-derivatives-shadows",
        ),
    );
}

#[test]
fn a_clip_with_two_frames_in_flight_and_shadows_validates() {
    // Six pictures through two frame slots, each with its own shadow map: every slot is
    // reused while the other frame is in flight. VKSKIN_VALIDATION=1 turns on synchronization
    // validation; any hazard fails the run.
    let dir = scratch("in-flight");
    let out = dir.join("frames/");
    let out_s = format!("{}/", out.display());
    let w = walk();
    vkskin(&[
        "render",
        &w,
        "--frames",
        "0..5",
        "--size",
        "160x90",
        "--shadows",
        "on",
        "--quiet",
        "-o",
        &out_s,
    ]);
    let pictures = std::fs::read_dir(&out)
        .expect("frames folder")
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "png"))
        })
        .count();
    assert_eq!(pictures, 6, "six pictures in {}", out.display());
}

#[test]
fn the_cpu_and_blended_paths_cast_the_same_shadow() {
    // The depth-only draws exist for every vertex stage: rigid skin.vert, CPU skinning
    // (world-space vertices), linear and dual quaternion blend.vert. Each path's shadow on the
    // ground (its picture with shadows against its own without) is about the rigid one's.
    let dir = scratch("paths");
    let shadowed = |flags: &[&str], name: &str| {
        let on = render(flags, &dir, &format!("{name}-on"));
        let mut off_flags = flags.to_vec();
        off_flags.extend(["--shadows", "off"]);
        let off = render(&off_flags, &dir, &format!("{name}-off"));
        on.pixels()
            .zip(off.pixels())
            .filter(|(p, q)| darkening(p, q) >= 10 && is_ground(q))
            .count() as i64
    };
    let rigid = shadowed(&[], "rigid");
    assert!(rigid > 300, "rigid: {rigid} ground pixels in shadow");
    for (flags, name) in [
        (&["--skinning", "cpu"][..], "cpu"),
        (&["--blend", "linear"][..], "linear"),
        (&["--blend", "dualquat"][..], "dualquat"),
    ] {
        let n = shadowed(flags, name);
        assert!(
            (n - rigid).abs() < rigid / 10 + 20,
            "{name}: {n} ground pixels in shadow, rigid {rigid} (pictures in {})",
            dir.display()
        );
    }
}

#[test]
fn a_bad_shadows_value_is_one_line_and_exit_2() {
    let w = walk();
    let out = run(&["render", &w, "--shadows", "maybe", "-o", "never.png"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    // The error's one line, then the usage line every flag error ends with (tests/cli_usage.rs).
    let lines: Vec<&str> = stderr.trim_end().lines().collect();
    assert_eq!(lines.len(), 2, "{stderr}");
    assert!(
        lines[0].contains("--shadows")
            && lines[0].contains("maybe")
            && lines[0].contains("on or off"),
        "names the flag, the value and what it takes: {stderr}"
    );
    assert!(lines[1].starts_with("usage: vkskin render"), "{stderr}");
    assert!(!Path::new("never.png").exists());
}

#[test]
fn a_bad_shadow_map_side_is_one_line_and_exit_2() {
    for bad in ["5", "8192"] {
        let out = run(&["bench", "--shadows", "on", "--shadow-map", bad]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        let lines: Vec<&str> = stderr.trim_end().lines().collect();
        assert_eq!(lines.len(), 1, "one line, before any work: {stderr}");
        assert!(
            lines[0].contains("--shadow-map")
                && lines[0].contains(bad)
                && lines[0].contains("64 to 4096"),
            "names the flag, the value and what it takes: {stderr}"
        );
    }
    // A side with nothing to size is refused, not ignored: without shadows, the crowd's too
    // (its benchmark draws the members' map with --shadows on only).
    for args in [
        &["bench", "--shadow-map", "1024"][..],
        &["bench", "--crowd", "10", "--shadow-map", "1024"][..],
        // The crowd draws each member once: no passes to add.
        &["bench", "--crowd", "10", "--passes", "2"][..],
        // Passes 2 and up are the shadow map's: an explicit off contradicts them.
        &["bench", "--shadows", "off", "--passes", "3"][..],
        // --shadow-cost measures 1 pass against 2: more passes are another question.
        &["bench", "--shadow-cost", "--passes", "3"][..],
    ] {
        let out = run(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        let lines: Vec<&str> = stderr.trim_end().lines().collect();
        assert_eq!(
            lines.len(),
            1,
            "{args:?}: one line, before any work: {stderr}"
        );
        assert!(
            lines[0].contains("--shadow-map")
                || lines[0].contains("--passes 3")
                || lines[0].contains("--passes 2"),
            "{args:?}: {stderr}"
        );
    }
}

/// The map is fitted to the picture (about a texel per pixel: 512 for 320×180, 2048 for
/// 1280×720), and `set_shadow_map_size` remakes it at another side, which draws and validates;
/// a side out of range is refused.
#[test]
fn the_map_is_fitted_to_the_picture_and_takes_another_side() {
    CountingLogger::install();
    let make = |w: u32, h: u32| {
        let r = Renderer::new(&RendererOptions {
            validation: true,
            width: w,
            height: h,
            msaa: 1,
            shadows: true,
            ..RendererOptions::default()
        })
        .expect("a Vulkan device (run scripts/deps.sh)");
        assert!(r.shadows(), "{:?}", r.shadows_off_reason());
        r
    };
    let big = make(1280, 720);
    assert_eq!(big.shadow_map_size(), Some(2048));
    big.destroy();
    let mut r = make(320, 180);
    assert_eq!(r.shadow_map_size(), Some(512));
    // A resize fits the map to the new picture (a window made larger)...
    r.resize(1280, 720).expect("resize");
    assert_eq!(r.shadow_map_size(), Some(2048));
    r.resize(320, 180).expect("resize");
    assert_eq!(r.shadow_map_size(), Some(512));
    let (mut v, mut i) = (Vec::new(), Vec::new());
    let (lo, hi) = (Vec3::new(-0.2, 0.0, -0.2), Vec3::new(0.2, 1.8, 0.2));
    push_box(&mut v, &mut i, lo, hi);
    r.upload_mesh(&v, &i, 1).expect("upload");
    r.set_ground(Some(&Ground::under_box(lo, hi, Vec3::Y)))
        .expect("ground");
    r.set_shadow_casters(lo, hi);
    let camera = Camera::frame_box(lo, hi, Vec3::Y, 320.0 / 180.0);
    let fitted = r.render_frame(&[Mat4::IDENTITY], &camera).expect("render");
    // A frame in flight when the map is remade: dropped, as by resize.
    r.submit_frame(&[Mat4::IDENTITY], &camera, false)
        .expect("frame");
    r.set_shadow_map_size(2048).expect("a 2048² map");
    assert_eq!(r.shadow_map_size(), Some(2048));
    let sharp = r.render_frame(&[Mat4::IDENTITY], &camera).expect("render");
    for bad in [0, 63, 4097] {
        assert!(r.set_shadow_map_size(bad).is_err(), "{bad}");
    }
    assert_eq!(
        r.shadow_map_size(),
        Some(2048),
        "a refused side changes nothing"
    );
    // ... until a side is set: then it stays through resizes.
    r.resize(640, 360).expect("resize");
    assert_eq!(r.shadow_map_size(), Some(2048), "a side set stays");
    r.resize(320, 180).expect("resize");
    let messages = r.validation_messages();
    r.destroy();
    assert_eq!(messages.load(Ordering::SeqCst), 0, "validation messages");
    assert_eq!(CountingLogger::install().warnings(), 0, "logged warnings");
    // The same shadow at either side, up to the softer edge of the coarser map.
    let off = fitted
        .pixels()
        .zip(sharp.pixels())
        .filter(|(a, b)| darkening(a, b).abs() > 48)
        .count();
    assert!(off * 400 <= fitted.pixels().len(), "{off} pixels far apart");
}

/// An axis-aligned box as 12 counter-clockwise (seen from outside) triangles, bound to joint 0.
fn push_box(v: &mut Vec<SkinVertex>, i: &mut Vec<u32>, lo: Vec3, hi: Vec3) {
    let base = v.len() as u32;
    for k in 0..8 {
        let p = Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        v.push(SkinVertex {
            position: p.to_array(),
            joint: 0,
        });
    }
    // Corner k has x from bit 0, y from bit 1, z from bit 2; each face as two triangles.
    let faces = [
        [0, 4, 6, 2], // -x
        [1, 3, 7, 5], // +x
        [0, 1, 5, 4], // -y
        [2, 6, 7, 3], // +y
        [0, 2, 3, 1], // -z
        [4, 5, 7, 6], // +z
    ];
    for [a, b, c, d] in faces {
        i.extend([a, b, c, a, c, d].map(|k| base + k));
    }
}

/// The wall-and-arm scene drawn through the library with `shadows`, under validation, and
/// the camera's key light.
fn wall_and_arm(shadows: bool) -> (image::RgbaImage, Camera) {
    CountingLogger::install();
    let (w, h) = (320, 240);
    let mut r = Renderer::new(&RendererOptions {
        validation: true,
        width: w,
        height: h,
        msaa: 1,
        shadows,
        ..RendererOptions::default()
    })
    .expect("a Vulkan device (run scripts/deps.sh)");
    assert!(r.validation_active(), "the validation layer is needed");
    assert_eq!(r.shadows(), shadows, "{:?}", r.shadows_off_reason());
    let (mut v, mut i) = (Vec::new(), Vec::new());
    // The "body": a wall facing +z (the camera's side). The "arm": a bar in front of it.
    push_box(
        &mut v,
        &mut i,
        Vec3::new(-1.0, 0.0, -0.1),
        Vec3::new(1.0, 2.0, 0.0),
    );
    push_box(
        &mut v,
        &mut i,
        Vec3::new(-0.6, 1.2, 0.3),
        Vec3::new(0.2, 1.4, 0.5),
    );
    r.upload_mesh(&v, &i, 1).expect("upload");
    let (lo, hi) = (Vec3::new(-1.0, 0.0, -0.1), Vec3::new(1.0, 2.0, 0.5));
    r.set_ground(Some(&Ground::under_box(lo, hi, Vec3::Y)))
        .expect("ground");
    r.set_shadow_casters(lo, hi);
    let camera = Camera::frame_box(lo, hi, Vec3::Y, w as f32 / h as f32);
    // Two frames in flight, then the picture of a third (each slot's map written and read).
    for _ in 0..2 {
        r.submit_frame(&[Mat4::IDENTITY], &camera, false)
            .expect("frame");
    }
    let img = r.render_frame(&[Mat4::IDENTITY], &camera).expect("render");
    let messages = r.validation_messages();
    r.destroy();
    assert_eq!(messages.load(Ordering::SeqCst), 0, "validation messages");
    assert_eq!(CountingLogger::install().warnings(), 0, "logged warnings");
    (img, camera)
}

#[test]
fn an_arm_in_front_of_the_body_shadows_the_body_where_the_light_says() {
    let (off, camera) = wall_and_arm(false);
    let (on, _) = wall_and_arm(true);
    let dir = scratch("wall");
    off.save(dir.join("off.png")).expect("png");
    on.save(dir.join("on.png")).expect("png");
    let m = camera.clip_from_world();
    let (w, h) = on.dimensions();
    let pixel = |p: Vec3| {
        let c = m.project_point3(p);
        (
            ((c.x * 0.5 + 0.5) * w as f32) as u32,
            ((c.y * 0.5 + 0.5) * h as f32) as u32,
        )
    };
    // Where the light says the bar's shadow falls on the wall's face (z = 0): its middle
    // (-0.2, 1.3, 0.4) carried down the key light's ray.
    let l = camera.key_light;
    let middle = Vec3::new(-0.2, 1.3, 0.4);
    let on_wall = middle - l * (middle.z / l.z);
    let (x, y) = pixel(on_wall);
    let (p, q) = (on.get_pixel(x, y), off.get_pixel(x, y));
    assert!(is_clay(q), "({x}, {y}) is the wall in {}", dir.display());
    assert!(
        darkening(p, q) >= 20,
        "the bar's shadow on the wall at ({x}, {y}): {p:?} with shadows, {q:?} without ({})",
        dir.display()
    );
    // The wall's far corner, away from the bar and its shadow, is lit as before.
    let (x, y) = pixel(Vec3::new(0.85, 1.85, 0.0));
    let (p, q) = (on.get_pixel(x, y), off.get_pixel(x, y));
    assert!(is_clay(q), "({x}, {y}) is the wall in {}", dir.display());
    assert!(
        darkening(p, q).abs() <= 1,
        "the wall's far corner changed: {p:?} vs {q:?} ({})",
        dir.display()
    );
}

#[test]
fn a_crowd_shadows_the_ground_and_has_its_golden() {
    // Sixteen members (tests/gpu_clips.rs's crowd-16), drawn into the shadow map by the crowd's
    // own indirect draws after its culling, under validation.
    let dir = scratch("crowd");
    let w = walk();
    let crowd = |shadows: &str, name: &str| {
        let out = dir.join(format!("{name}.png"));
        vkskin(&[
            "render",
            &w,
            "--crowd",
            "16",
            "--seed",
            "5",
            "--time",
            "0.5",
            "--size",
            "320x180",
            "--shadows",
            shadows,
            "-o",
            out.to_str().expect("utf-8"),
        ]);
        image::open(&out).expect("read png").to_rgba8()
    };
    let off = crowd("off", "off");
    let on = crowd("on", "crowd-16-shadows");
    let mut ground_darker = 0;
    for (p, q) in on.pixels().zip(off.pixels()) {
        assert!(
            darkening(p, q) >= -1,
            "brighter with shadows: {p:?} vs {q:?}"
        );
        ground_darker += (darkening(p, q) >= 10 && is_ground(q)) as usize;
    }
    assert!(
        ground_darker > 300,
        "only {ground_darker} ground pixels in the members' shadows ({})",
        dir.display()
    );
    compare("crowd-16-shadows", &on);
}
