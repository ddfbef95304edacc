//! The compute shadow rasterizer (`ShadowRaster::Compute`, `--shadow-raster compute`):
//! shadow_raster.comp writes the compute path's shadow map from the skin cache, and its map
//! holds the depths the depth-only draw writes (`ShadowRaster::Hardware`), texel by texel.
//!
//! - The two maps, read back (`Renderer::read_shadow_map`), agree: the same texels covered but
//!   for a few on the figure's outlines (a texel centre that falls on an edge within the
//!   hardware's sub-texel snapping), and the same depth, bias included, to ≤ 1e-5 of the
//!   light's depth range, wherever both are covered but on those outlines (at most three texels
//!   in a thousand disagree at all, 0.05–0.13 % on lavapipe; on a box, which has no
//!   triangle over another, only outline texels, and a handful). In every blend mode, on the demo's
//!   mannequin; on a closed box of twelve triangles each many texels across (the second,
//!   indirect dispatch's big triangles); on an open box (both faces drawn); and with the map
//!   fitted to a box
//!   smaller than the figure, so that triangles cross the map's sides and the light's near and
//!   far planes (where the hardware clips).
//! - The pictures are the hardware map's within the golden tolerance, with a mean under 0.1.
//! - Two frames in flight through the two slots' maps validate; `--shadow-raster compute`
//!   without `--skinning compute` is one line and exit 2, as is an unknown value.
//!
//! Runs on lavapipe under validation (synchronization validation included); any validation
//! message or logged warning fails.

use std::path::PathBuf;
use std::process::Command;
use std::sync::atomic::Ordering;

use glam::{Mat4, Vec3};
use vkskin::anim::Wrap;
use vkskin::gpu::shadow::ShadowRaster;
use vkskin::gpu::testing::{box_mesh, CountingLogger};
use vkskin::gpu::{Camera, Ground, NormalMode, Renderer, RendererOptions, Skinning};
use vkskin::mesh::blend::BlendMode;
use vkskin::mesh::SkinVertex;
use vkskin::rig::{Rig, RigOptions};

const W: u32 = 200;
const H: u32 = 150;

/// A compute-path renderer with shadows, its map drawn by `raster`.
fn renderer(raster: ShadowRaster) -> Renderer {
    CountingLogger::install();
    let mut r = Renderer::new(&RendererOptions {
        validation: true,
        width: W,
        height: H,
        msaa: 4,
        normals: Some(NormalMode::Geometry),
        skinning: Skinning::Compute,
        shadows: true,
        ..RendererOptions::default()
    })
    .expect("a Vulkan device (run scripts/deps.sh)");
    assert!(
        r.validation_active(),
        "VK_LAYER_KHRONOS_validation must be installed for tests"
    );
    assert!(r.shadows(), "lavapipe draws shadows");
    r.set_shadow_raster(raster)
        .expect("the compute path takes both");
    assert_eq!(r.shadow_raster(), raster);
    r
}

/// Destroys the renderer; neither the validation layer nor the log may have said anything.
fn finish(r: Renderer) {
    let messages = r.validation_messages();
    r.destroy();
    assert_eq!(messages.load(Ordering::SeqCst), 0, "validation messages");
    assert_eq!(
        CountingLogger::install().warnings(),
        0,
        "warnings logged (see stderr)"
    );
}

/// The mean of each pixel's largest channel difference.
fn mean_difference(a: &image::RgbaImage, b: &image::RgbaImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    let sum: u64 = a
        .pixels()
        .zip(b.pixels())
        .map(|(p, q)| (0..3).map(|k| p[k].abs_diff(q[k])).max().unwrap_or(0) as u64)
        .sum();
    sum as f64 / (a.width() * a.height()) as f64
}

/// The golden pictures' tolerance (tests/gpu_clips.rs): at most 0.25 % of the pixels more
/// than 48 (of 255) apart in some channel, and a mean difference under 1.0.
fn within_golden_tolerance(a: &image::RgbaImage, b: &image::RgbaImage) -> bool {
    let far = a
        .pixels()
        .zip(b.pixels())
        .filter(|(p, q)| (0..3).any(|k| p[k].abs_diff(q[k]) > 48))
        .count();
    far as f64 <= 0.0025 * (a.width() * a.height()) as f64 && mean_difference(a, b) <= 1.0
}

/// What two maps of the same frame share and where they differ.
#[derive(Debug)]
struct MapDiff {
    /// Texels the hardware map covers (a depth below 1.0).
    covered: usize,
    /// Texels covered in one map and not in the other.
    outline: usize,
    /// Texels both cover whose depths are more than [`DEPTH_TOLERANCE`] apart: where one
    /// triangle's edge passes over another's, the same texel centre may fall to the nearer
    /// triangle in one map and to the farther in the other (an outline inside the figure).
    apart: usize,
    /// The largest depth difference where both are covered.
    depth: f32,
}

/// Two depths of the same surface at the same texel: the same positions through the same
/// matrix, the same bias, interpolated as a plane equation (hardware) or by barycentric weights
/// (here); a few units of the last place of a depth in 0..1.
const DEPTH_TOLERANCE: f32 = 1e-5;

impl MapDiff {
    /// The texels where the maps disagree at all: a texel centre on an edge, within the
    /// hardware's 1/256-texel snapping of it, decided the other way.
    fn disagree(&self) -> usize {
        self.outline + self.apart
    }
}

fn compare_maps(a: &(u32, Vec<f32>), b: &(u32, Vec<f32>)) -> MapDiff {
    assert_eq!(a.0, b.0, "the maps' sides");
    assert_eq!(a.1.len(), (a.0 * a.0) as usize);
    assert_eq!(a.1.len(), b.1.len());
    let mut d = MapDiff {
        covered: 0,
        outline: 0,
        apart: 0,
        depth: 0.0,
    };
    for (&x, &y) in a.1.iter().zip(&b.1) {
        assert!(
            (0.0..=1.0).contains(&x) && (0.0..=1.0).contains(&y),
            "{x} {y}"
        );
        d.covered += (x < 1.0) as usize;
        if (x < 1.0) != (y < 1.0) {
            d.outline += 1;
        } else if x < 1.0 {
            d.depth = d.depth.max((x - y).abs());
            d.apart += ((x - y).abs() > DEPTH_TOLERANCE) as usize;
        }
    }
    d
}

/// Renders the same frame on both renderers and compares their maps and pictures.
fn same_frame(
    hw: &mut Renderer,
    cs: &mut Renderer,
    palette: &[Mat4],
    camera: &Camera,
    what: &str,
) -> MapDiff {
    let a = hw.render_frame(palette, camera).expect("render");
    let b = cs.render_frame(palette, camera).expect("render");
    let ma = hw.read_shadow_map().expect("read back").expect("a map");
    let mb = cs.read_shadow_map().expect("read back").expect("a map");
    let d = compare_maps(&ma, &mb);
    println!("{what}: {d:?} (map {}²)", ma.0);
    // Both maps as pictures (white where the light saw nothing), to look at when this fails.
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/gpu-test-output");
    std::fs::create_dir_all(&dir).expect("create target/gpu-test-output");
    for (map, who) in [(&ma, "hardware"), (&mb, "compute")] {
        let name = format!("shadow-map-{}-{who}.png", what.replace([' ', ','], "-"));
        let img = image::GrayImage::from_fn(map.0, map.0, |x, y| {
            image::Luma([(map.1[(y * map.0 + x) as usize] * 255.0).round() as u8])
        });
        img.save(dir.join(name)).expect("write the map");
    }
    let mean = mean_difference(&a, &b);
    println!("{what}: pictures' mean difference {mean:.4}");
    assert!(
        within_golden_tolerance(&a, &b) && mean <= 0.1,
        "{what}: the pictures differ (mean {mean:.3})"
    );
    d
}

fn demo_rig() -> Rig {
    let walk = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/walk.bvh");
    Rig::load(&walk, &RigOptions::default()).expect("the demo rig")
}

fn upload_rig(r: &mut Renderer, rig: &Rig) {
    r.upload_mesh(rig.vertices(), rig.indices(), rig.joint_count())
        .expect("upload");
    let blended = rig.blend_vertices(BlendMode::Linear).expect("u16 joints");
    r.upload_blend(&blended, rig.joint_from_bind())
        .expect("upload the blended vertices");
}

#[test]
fn the_compute_map_holds_the_hardware_maps_depths_on_the_mannequin_in_every_mode() {
    let rig = demo_rig();
    let mut hw = renderer(ShadowRaster::Hardware);
    let mut cs = renderer(ShadowRaster::Compute);
    let bounds = rig.bounds(&BlendMode::ALL);
    let ground = Ground::under_box(bounds.min, bounds.max, Vec3::Y);
    for r in [&mut hw, &mut cs] {
        upload_rig(r, &rig);
        r.set_ground(Some(&ground)).expect("ground");
        r.set_shadow_casters(bounds.min, bounds.max);
    }
    let camera = Camera::frame_box(bounds.min, bounds.max, Vec3::Y, W as f32 / H as f32);
    let mut palette = Vec::new();
    for (k, mode) in BlendMode::ALL.into_iter().enumerate() {
        for r in [&mut hw, &mut cs] {
            r.set_blend(mode).expect("blend mode");
        }
        let t = rig.clip().duration() * (0.2 + 0.25 * k as f64);
        rig.palette_at_time(t, Wrap::Clamp, &mut palette);
        let d = same_frame(&mut hw, &mut cs, &palette, &camera, mode.name());
        assert!(
            d.covered > 2_000,
            "{}: the figure covers {} texels",
            mode.name(),
            d.covered
        );
        assert!(
            d.disagree() * 1000 <= 3 * d.covered,
            "{}: {d:?}: more than three texels in a thousand disagree",
            mode.name()
        );
    }
    // A map of another side (the dispatch reads it from the push constants). Until a frame
    // draws the new map there is nothing to read.
    for r in [&mut hw, &mut cs] {
        r.set_shadow_map_size(1024).expect("a 1024² map");
        assert!(
            r.read_shadow_map().expect("read back").is_none(),
            "a map no frame drew"
        );
    }
    let d = same_frame(&mut hw, &mut cs, &palette, &camera, "1024");
    assert!(d.disagree() * 1000 <= 3 * d.covered, "1024: {d:?}");
    // Three passes: the figure rasterized into the map twice a frame (a cascade's or a depth
    // pre-pass's work, `Renderer::set_passes`), the list of big triangles reused between the
    // two: validated hazard by hazard, and the same map (a minimum taken twice).
    for r in [&mut hw, &mut cs] {
        r.set_passes(3);
    }
    let d = same_frame(&mut hw, &mut cs, &palette, &camera, "3 passes");
    assert!(d.disagree() * 1000 <= 3 * d.covered, "3 passes: {d:?}");
    // Two frames in flight, each slot its own map and buffer.
    for k in 0..4 {
        rig.palette_at_time(k as f64 * 0.1, Wrap::Clamp, &mut palette);
        cs.submit_frame(&palette, &camera, false).expect("frame");
    }
    cs.finish().expect("finish");
    finish(hw);
    finish(cs);
}

/// The box as one rigid joint at the identity.
fn upload_box(r: &mut Renderer, vertices: &[SkinVertex], indices: &[u32]) {
    r.upload_mesh(vertices, indices, 1).expect("upload");
}

#[test]
fn big_triangles_open_meshes_and_a_map_smaller_than_the_figure_agree_too() {
    let (lo, hi) = (Vec3::new(-0.4, 0.0, -0.3), Vec3::new(0.4, 1.2, 0.3));
    let (vertices, indices) = box_mesh(lo, hi, 0, 0);
    let camera = Camera::frame_box(lo, hi, Vec3::Y, W as f32 / H as f32);
    let ground = Ground::under_box(lo, hi, Vec3::Y);
    // A slightly turned box, so that no face is square to the light.
    let palette = [Mat4::from_rotation_y(0.4) * Mat4::from_rotation_x(0.15)];
    // The closed box: twelve triangles, each hundreds of texels across (the big triangles'
    // dispatch); its faces towards the light only.
    // The open box: its top face left out, so the light sees inside it: both faces drawn.
    let open = indices[..indices.len() - 6].to_vec();
    for (what, indices) in [("closed box", &indices), ("open box", &open)] {
        let mut hw = renderer(ShadowRaster::Hardware);
        let mut cs = renderer(ShadowRaster::Compute);
        for r in [&mut hw, &mut cs] {
            upload_box(r, &vertices, indices);
            r.set_ground(Some(&ground)).expect("ground");
            r.set_shadow_casters(lo - Vec3::splat(0.5), hi + Vec3::splat(0.5));
        }
        let d = same_frame(&mut hw, &mut cs, &palette, &camera, what);
        assert!(d.covered > 10_000, "{what}: {d:?}");
        // Only the silhouette's texels can differ, a few per edge at most; a box has no
        // triangle over another, so every shared texel holds the same depth.
        assert!(d.outline <= 64 && d.apart == 0, "{what}: {d:?}");
        // The map fitted to a box inside the figure: its triangles cross the map's sides and
        // the light's near and far planes, where the hardware clips them.
        for r in [&mut hw, &mut cs] {
            r.set_shadow_casters(Vec3::new(-0.1, 0.4, -0.1), Vec3::new(0.1, 0.8, 0.1));
        }
        let d = same_frame(
            &mut hw,
            &mut cs,
            &palette,
            &camera,
            &format!("{what}, clipped"),
        );
        // Most of the box lies beyond the light's near and far planes now: clipped away by
        // both (the outline would show it if one clipped and the other did not).
        assert!(d.covered > 500, "{what}, clipped: {d:?}");
        assert!(d.outline <= 64 && d.apart == 0, "{what}, clipped: {d:?}");
        finish(hw);
        finish(cs);
    }
}

#[test]
fn the_compute_rasterizer_on_another_path_is_refused() {
    CountingLogger::install();
    let mut r = Renderer::new(&RendererOptions {
        validation: true,
        width: 64,
        height: 64,
        shadows: true,
        ..RendererOptions::default()
    })
    .expect("a Vulkan device");
    assert!(r.set_shadow_raster(ShadowRaster::Compute).is_err());
    assert_eq!(r.shadow_raster(), ShadowRaster::Hardware);
    finish(r);
}

fn vkskin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(args)
        .env("VKSKIN_VALIDATION", "1")
        .output()
        .expect("run vkskin")
}

#[test]
fn the_flag_is_checked_in_one_line() {
    let walk = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/walk.bvh");
    let walk = walk.to_str().expect("a UTF-8 path");
    let out_dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("gpu_shadow_raster");
    std::fs::create_dir_all(&out_dir).expect("scratch");
    let png = out_dir.join("never.png");
    let png = png.to_str().expect("a UTF-8 path");
    // The pairing checked before the clip is read: the error's one line.
    let out = vkskin(&["render", walk, "--shadow-raster", "compute", "-o", png]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    let lines: Vec<&str> = stderr.trim_end().lines().collect();
    assert_eq!(lines.len(), 1, "{stderr}");
    assert!(
        lines[0].contains("--shadow-raster compute") && lines[0].contains("--skinning compute"),
        "names the flag and what it needs: {stderr}"
    );
    // A crowd's map is always the depth-only draw's.
    let out = vkskin(&[
        "render",
        walk,
        "--crowd",
        "4",
        "--shadow-raster",
        "compute",
        "-o",
        png,
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    let lines: Vec<&str> = stderr.trim_end().lines().collect();
    assert_eq!(lines.len(), 1, "{stderr}");
    assert!(lines[0].contains("crowd"), "{stderr}");
    // An unknown value: the error's one line, then the usage line every flag error ends with
    // (tests/cli_usage.rs).
    let args = [
        "render",
        walk,
        "--skinning",
        "compute",
        "--shadow-raster",
        "software",
        "-o",
        png,
    ];
    let out = vkskin(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    let lines: Vec<&str> = stderr.trim_end().lines().collect();
    assert_eq!(lines.len(), 2, "{stderr}");
    assert!(
        lines[0].contains("--shadow-raster")
            && lines[0].contains("software")
            && lines[0].contains("hardware or compute"),
        "names the flag, the value and what it takes: {stderr}"
    );
    assert!(lines[1].starts_with("usage: vkskin render"), "{stderr}");
    assert!(!std::path::Path::new(png).exists(), "a picture was written");
    // Both values on the compute path draw the same picture.
    let mut pictures = Vec::new();
    for raster in ["hardware", "compute"] {
        let path = out_dir.join(format!("{raster}.png"));
        let _ = std::fs::remove_file(&path);
        let p = path.to_str().expect("a UTF-8 path");
        let out = vkskin(&[
            "render",
            walk,
            "--frame",
            "9",
            "--size",
            "320x180",
            "--skinning",
            "compute",
            "--shadow-raster",
            raster,
            "-o",
            p,
        ]);
        assert!(
            out.status.success(),
            "{raster}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        pictures.push(image::open(&path).expect("the picture").to_rgba8());
    }
    let mean = mean_difference(&pictures[0], &pictures[1]);
    assert!(
        within_golden_tolerance(&pictures[0], &pictures[1]) && mean <= 0.1,
        "hardware and compute maps draw different pictures (mean {mean:.3})"
    );
}
