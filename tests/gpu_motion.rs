//! Motion vectors (`gpu::motion`): the velocities the shaders compute against the CPU's
//! difference of two poses, projected with the same cameras, in pixels.
//!
//! - Per vertex (the shader's f32, captured from the vertex stage on the derivative path), in
//!   every blend mode, with the pose *and* the camera moving: ≤ 1e-3 pixel, on the twisted
//!   tube and (with the shared assets) on a real character between two frames of its clip.
//! - Per pixel, where the answer is one number: a pure root translation seen by an
//!   orthographic camera moves every pixel of the figure by the same velocity, and a camera
//!   translation moves every pixel of the figure and the ground by the same one; the
//!   background stays 0. RG32F ≤ 1e-3 pixel, RG16F within half-precision rounding, on both
//!   normal paths, in every blend mode.
//! - The first frame has exactly zero motion everywhere; two frames in flight, 4× MSAA, under
//!   (synchronization) validation: any validation message or logged warning fails.

mod common;

use std::sync::atomic::Ordering;

use glam::{Mat4, Vec3};
use vkskin::anim::Wrap;
use vkskin::gpu::camera::Camera;
use vkskin::gpu::motion::{pixel_of, MotionField, MotionFormat};
use vkskin::gpu::target::CLEAR_COLOR;
use vkskin::gpu::testing::CountingLogger;
use vkskin::gpu::{Ground, NormalMode, Renderer, RendererOptions, Skinning};
use vkskin::mesh::blend::{joint_from_bind, prepare_blend, BlendMode};
use vkskin::mesh::cpu_skin::prepare;
use vkskin::mesh::tube::Arm;

const W: u32 = 96;
const H: u32 = 64;

fn options(normals: NormalMode, msaa: u32) -> RendererOptions {
    RendererOptions {
        validation: true,
        width: W,
        height: H,
        msaa,
        normals: Some(normals),
        ..RendererOptions::default()
    }
}

fn renderer(normals: NormalMode, msaa: u32, format: MotionFormat) -> Renderer {
    renderer_with(
        RendererOptions {
            skinning: Skinning::Gpu,
            ..options(normals, msaa)
        },
        Some(format),
    )
}

/// A renderer made with `options`, with motion vectors of `format` (or none), under validation.
fn renderer_with(options: RendererOptions, format: Option<MotionFormat>) -> Renderer {
    let r = match format {
        Some(format) => Renderer::new_with_motion(&options, format),
        None => Renderer::new(&options),
    }
    .expect("a Vulkan device (run scripts/deps.sh)");
    assert!(
        r.validation_active(),
        "VK_LAYER_KHRONOS_validation must be installed for tests"
    );
    r
}

fn finish(r: Renderer, log: &CountingLogger) {
    let messages = r.validation_messages();
    r.destroy();
    assert_eq!(messages.load(Ordering::SeqCst), 0, "validation messages");
    assert_eq!(log.warnings(), 0, "warnings logged (see stderr)");
}

/// The tube of tests/mesh_blend.rs, uploaded rigid and blended.
fn arm_renderer(r: &mut Renderer) -> Arm {
    let arm = Arm::new(1.0, 0.2, 0.3, 17, 12);
    let rest = arm.skeleton.rest_world();
    let strongest: Vec<u32> = arm.weights.iter().map(|w| w.strongest()).collect();
    let rigid = prepare(&arm.mesh, &strongest, &rest);
    let blended = prepare_blend(&arm.mesh.positions, &arm.weights).expect("two joints");
    let indices: Vec<u32> = arm.mesh.triangles.iter().flatten().copied().collect();
    r.upload_mesh(&rigid, &indices, 2).expect("upload");
    r.upload_blend(&blended, &joint_from_bind(&rest))
        .expect("upload the blended vertices");
    arm
}

/// The CPU's velocity of each vertex: its pixel through `camera` at `now` minus its pixel
/// through `before_camera` at `before`, in f64.
fn cpu_velocities(
    before: &[Vec3],
    before_camera: &Camera,
    now: &[Vec3],
    camera: &Camera,
) -> Vec<[f64; 2]> {
    before
        .iter()
        .zip(now)
        .map(|(&a, &b)| {
            let p = pixel_of(camera.clip_from_world(), b, W, H);
            let q = pixel_of(before_camera.clip_from_world(), a, W, H);
            [p[0] - q[0], p[1] - q[1]]
        })
        .collect()
}

/// The largest distance between the GPU's and the CPU's velocities, in pixels (NaN wins).
fn worst(gpu: &[[f32; 2]], cpu: &[[f64; 2]]) -> f64 {
    assert_eq!(gpu.len(), cpu.len(), "one velocity per vertex");
    gpu.iter()
        .zip(cpu)
        .map(|(g, c)| (g[0] as f64 - c[0]).hypot(g[1] as f64 - c[1]))
        .fold(0.0, |a: f64, d| if d.is_nan() { d } else { a.max(d) })
}

/// A camera moved by `d` (eye and target): the world seems to move by −d.
fn moved(camera: &Camera, d: Vec3) -> Camera {
    Camera {
        view: camera.view * Mat4::from_translation(-d),
        eye: camera.eye + d,
        target: camera.target + d,
        ..*camera
    }
}

/// An orthographic camera looking at the box `min..max` from `frame_box`'s direction, `half`
/// metres high from the centre: a world translation is then one pixel shift everywhere.
fn orthographic(min: Vec3, max: Vec3, half: f32) -> Camera {
    let c = Camera::frame_box(min, max, Vec3::Y, W as f32 / H as f32);
    let distance = (c.eye - c.target).length();
    let aspect = W as f32 / H as f32;
    let mut proj = Mat4::orthographic_rh(
        -half * aspect,
        half * aspect,
        -half,
        half,
        0.01,
        distance * 4.0,
    );
    proj.y_axis.y = -proj.y_axis.y; // Vulkan's y points down
    Camera { proj, ..c }
}

/// The pixel shift of a world translation `d` through an orthographic `camera`.
fn shift_of(camera: &Camera, d: Vec3) -> [f64; 2] {
    let o = pixel_of(camera.clip_from_world(), Vec3::ZERO, W, H);
    let p = pixel_of(camera.clip_from_world(), d, W, H);
    [p[0] - o[0], p[1] - o[1]]
}

#[test]
fn per_vertex_velocities_are_the_cpu_difference_of_two_poses_in_every_mode() {
    let log = CountingLogger::install();
    let mut r = renderer(NormalMode::Derivatives, 1, MotionFormat::Rg32Float);
    let arm = arm_renderer(&mut r);
    let camera = Camera::frame_box(
        Vec3::new(-0.4, -1.0, -1.0),
        Vec3::new(2.4, 1.0, 1.0),
        Vec3::Y,
        1.5,
    );
    let cameras = [
        (camera, camera),
        (camera, moved(&camera, Vec3::new(0.05, -0.02, 0.03))),
    ];
    let poses = [
        ((0.0f32, 0.0f32), (30.0f32, 20.0f32)),
        ((90.0, 10.0), (120.0, 40.0)),
        ((10.0, 5.0), (10.0, 5.0)),
    ];
    for mode in BlendMode::ALL {
        r.set_blend(mode).expect("blend mode");
        for (before_camera, now_camera) in &cameras {
            for ((t0, b0), (t1, b1)) in poses {
                let before = arm.pose(t0.to_radians(), b0.to_radians());
                let now = arm.pose(t1.to_radians(), b1.to_radians());
                let gpu = r
                    .capture_motion(&before, before_camera, &now, now_camera)
                    .expect("motion capture");
                let cpu = cpu_velocities(
                    &arm.skin(mode, &before),
                    before_camera,
                    &arm.skin(mode, &now),
                    now_camera,
                );
                let d = worst(&gpu, &cpu);
                let largest = cpu.iter().map(|v| v[0].hypot(v[1])).fold(0.0, f64::max);
                println!(
                    "{} {t0}/{b0} -> {t1}/{b1}: {d:.2e} px of {largest:.1} px",
                    mode.name()
                );
                assert!(
                    d <= 1e-3,
                    "{}: the GPU's velocities are {d} px off",
                    mode.name()
                );
                // Not a test that passes by moving nothing: the poses do move (but the last).
                if (t0, b0) != (t1, b1) {
                    assert!(largest > 1.0, "the pose moved only {largest} px");
                }
            }
        }
    }
    finish(r, log);
}

/// A real character between two frames of its clip, in every mode (skipped without the assets).
#[test]
fn a_real_character_moves_on_the_gpu_as_on_the_cpu() {
    let log = CountingLogger::install();
    let Some(assets) = common::assets("motion vectors of a real character") else {
        return;
    };
    let rig = vkskin::rig::Rig::load(
        &assets.join("bvh").join("mh2bot__idle1.bvh"),
        &vkskin::rig::RigOptions::default(),
    )
    .expect("rig");
    let mut r = renderer(NormalMode::Derivatives, 1, MotionFormat::Rg32Float);
    r.upload_mesh(rig.vertices(), rig.indices(), rig.joint_count())
        .expect("upload");
    let blended = rig.blend_vertices(BlendMode::Linear).expect("u16 joints");
    r.upload_blend(&blended, rig.joint_from_bind())
        .expect("upload the blended vertices");
    let b = rig.bounds(&[BlendMode::Linear]);
    let camera = Camera::frame_box(b.min, b.max, Vec3::Y, W as f32 / H as f32);
    let (mut before, mut now) = (Vec::new(), Vec::new());
    let ft = rig.clip().frame_time();
    let n = rig.clip().frame_count().saturating_sub(4);
    for mode in BlendMode::ALL {
        r.set_blend(mode).expect("blend mode");
        for frame in [0, n / 3, 2 * n / 3] {
            rig.palette_at_time(frame as f64 * ft, Wrap::Clamp, &mut before);
            rig.palette_at_time((frame + 3) as f64 * ft, Wrap::Clamp, &mut now);
            let gpu = r
                .capture_motion(&before, &camera, &now, &camera)
                .expect("motion capture");
            let cpu = cpu_velocities(
                &rig.skin_on_cpu_as(mode, &before).expect("CPU"),
                &camera,
                &rig.skin_on_cpu_as(mode, &now).expect("CPU"),
                &camera,
            );
            let d = worst(&gpu, &cpu);
            let largest = cpu.iter().map(|v| v[0].hypot(v[1])).fold(0.0, f64::max);
            println!(
                "idle1 {} frame {frame}: {d:.2e} px of {largest:.2} px",
                mode.name()
            );
            assert!(d <= 1e-3, "{} frame {frame}: {d} px off", mode.name());
            assert!(
                largest > 0.01,
                "frame {frame}: the figure moved only {largest} px"
            );
        }
    }
    finish(r, log);
}

/// The sRGB bytes of the clear colour, to tell the background from what was drawn.
fn background() -> [u8; 3] {
    let encode = |c: f32| {
        let s = if c <= 0.003_130_8 {
            12.92 * c
        } else {
            1.055 * c.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    };
    [
        encode(CLEAR_COLOR[0]),
        encode(CLEAR_COLOR[1]),
        encode(CLEAR_COLOR[2]),
    ]
}

/// Checks that every drawn pixel of `image` has velocity `expected` within `tolerance(expected)`
/// and every background pixel exactly 0; returns the drawn pixels.
fn uniform(
    image: &image::RgbaImage,
    field: &MotionField,
    expected: [f64; 2],
    tolerance: f64,
    what: &str,
) -> usize {
    let bg = background();
    let mut drawn = 0;
    for (x, y, p) in image.enumerate_pixels() {
        let v = field.at(x, y).expect("one velocity per pixel");
        let is_bg = (0..3).all(|c| p.0[c].abs_diff(bg[c]) <= 1);
        if is_bg {
            assert_eq!(v, [0.0, 0.0], "{what}: background pixel {x},{y} moved");
            continue;
        }
        drawn += 1;
        let d = (v[0] as f64 - expected[0]).hypot(v[1] as f64 - expected[1]);
        assert!(
            d <= tolerance,
            "{what}: pixel {x},{y} has {v:?}, not {expected:?} ({d} px off)"
        );
    }
    drawn
}

/// Renders `frames` (pose, camera) with two frames in flight and returns every picture with
/// its velocities, in order.
fn render(
    r: &mut Renderer,
    frames: &[(Vec<Mat4>, Camera)],
) -> Vec<(image::RgbaImage, MotionField)> {
    let mut out = Vec::new();
    let mut keep = |f: vkskin::gpu::FinishedFrame| {
        out.push((
            f.image.expect("the picture"),
            f.motion.expect("the velocities"),
        ))
    };
    for (pose, camera) in frames {
        if let Some(f) = r.submit_frame(pose, camera, true).expect("a frame") {
            keep(f);
        }
    }
    for f in r.finish().expect("the frames in flight") {
        keep(f);
    }
    out
}

/// The root moves by `d` between frames, the camera is orthographic and still: every pixel of
/// the figure moves by the same velocity; the background stays at 0; the first frame is 0.
#[test]
fn a_root_translation_moves_every_pixel_alike_in_every_mode_on_both_paths() {
    let log = CountingLogger::install();
    let d = Vec3::new(0.06, 0.03, -0.02);
    let camera = orthographic(Vec3::new(-0.5, -0.7, -0.7), Vec3::new(2.5, 0.7, 0.7), 1.1);
    let expected = shift_of(&camera, d);
    assert!(
        expected[0].hypot(expected[1]) > 1.0,
        "{expected:?}: too small to see"
    );
    // The vertex path on both normal paths, and the compute path (its previous positions
    // copied per slot; it always draws flat.geom's normals).
    let paths = [
        (Skinning::Gpu, NormalMode::Geometry),
        (Skinning::Gpu, NormalMode::Derivatives),
        (Skinning::Compute, NormalMode::Geometry),
    ];
    for (skinning, normals) in paths {
        for format in [MotionFormat::Rg32Float, MotionFormat::Rg16Float] {
            let options = RendererOptions {
                skinning,
                ..options(normals, 1)
            };
            let mut r = renderer_with(options, Some(format));
            let arm = arm_renderer(&mut r);
            for mode in BlendMode::ALL {
                r.set_blend(mode).expect("blend mode");
                r.reset_motion();
                let pose = arm.pose(0.4, 0.5);
                let at = |k: f32| -> Vec<Mat4> {
                    pose.iter()
                        .map(|m| Mat4::from_translation(d * k) * *m)
                        .collect()
                };
                let frames: Vec<_> = (0..4).map(|k| (at(k as f32), camera)).collect();
                let pictures = render(&mut r, &frames);
                let what = format!("{skinning:?} {normals:?} {format:?} {}", mode.name());
                // The first frame has no previous one: exactly zero everywhere.
                let first = &pictures[0].1;
                assert!(
                    first.velocity.iter().all(|v| *v == [0.0, 0.0]),
                    "{what}: the first frame moved ({} px)",
                    first.max_speed()
                );
                // f32: the shader's own rounding; f16: half a unit in the last place of
                // 11 significant bits, per component.
                let tolerance = match format {
                    MotionFormat::Rg32Float => 1e-3,
                    MotionFormat::Rg16Float => {
                        let m = expected[0].abs().max(expected[1].abs());
                        1e-3 + 2f64.sqrt() * m * 2f64.powi(-11)
                    }
                };
                for (image, field) in &pictures[1..] {
                    let drawn = uniform(image, field, expected, tolerance, &what);
                    assert!(drawn > 200, "{what}: only {drawn} pixels of the figure");
                }
            }
            finish(r, log);
        }
    }
}

/// The camera moves by `d`, the figure stands still on the ground: the figure and the ground
/// move alike, by −d's pixel shift (the ground is drawn by the world-space pipeline, which has
/// only the camera's motion).
#[test]
fn a_camera_translation_moves_the_figure_and_the_ground_alike() {
    let log = CountingLogger::install();
    let (min, max) = (Vec3::new(-0.5, -0.7, -0.7), Vec3::new(2.5, 0.7, 0.7));
    let camera = orthographic(min, max, 1.1);
    let d = Vec3::new(-0.04, 0.02, 0.05);
    let expected = shift_of(&camera, -d);
    let mut r = renderer(NormalMode::Geometry, 1, MotionFormat::Rg32Float);
    let arm = arm_renderer(&mut r);
    r.set_ground(Some(&Ground::under_box(min, max, Vec3::Y)))
        .expect("the ground");
    let pose = arm.pose(0.2, 0.3);
    let frames: Vec<_> = (0..3)
        .map(|k| (pose.clone(), moved(&camera, d * k as f32)))
        .collect();
    let pictures = render(&mut r, &frames);
    for (image, field) in &pictures[1..] {
        let drawn = uniform(image, field, expected, 1e-3, "camera");
        assert!(
            drawn > W as usize * H as usize / 4,
            "only {drawn} pixels drawn"
        );
    }
    finish(r, log);
}

/// With 4× MSAA the resolve averages a pixel's samples: inside the figure the velocity is the
/// figure's, on its edge a blend of it and the background's 0, never anything else.
#[test]
fn with_msaa_an_edge_pixel_blends_the_figure_and_the_background() {
    let log = CountingLogger::install();
    let d = Vec3::new(0.05, -0.04, 0.0);
    let camera = orthographic(Vec3::new(-0.5, -0.7, -0.7), Vec3::new(2.5, 0.7, 0.7), 1.1);
    let e = shift_of(&camera, d);
    let mut r = renderer(NormalMode::Geometry, 4, MotionFormat::Rg32Float);
    let arm = arm_renderer(&mut r);
    r.set_blend(BlendMode::DualQuat).expect("dualquat");
    let pose = arm.pose(0.1, 0.6);
    let frames: Vec<_> = (0..3)
        .map(|k| {
            let p: Vec<Mat4> = pose
                .iter()
                .map(|m| Mat4::from_translation(d * k as f32) * *m)
                .collect();
            (p, camera)
        })
        .collect();
    let pictures = render(&mut r, &frames);
    let (mut inside, mut edge) = (0, 0);
    let e2 = e[0] * e[0] + e[1] * e[1];
    for (_, field) in &pictures[1..] {
        for v in &field.velocity {
            let (x, y) = (v[0] as f64, v[1] as f64);
            let t = (x * e[0] + y * e[1]) / e2;
            let off = (x - t * e[0]).hypot(y - t * e[1]);
            assert!(
                (-1e-4..=1.0 + 1e-4).contains(&t) && off <= 1e-3,
                "{v:?} is no blend of {e:?} and 0"
            );
            if (t - 1.0).abs() < 1e-4 {
                inside += 1;
            } else if t > 1e-4 {
                edge += 1;
            }
        }
    }
    assert!(
        inside > 200 && edge > 20,
        "{inside} inside, {edge} on edges"
    );
    finish(r, log);
}

/// What cannot have motion vectors says so: CPU skinning, and the per-vertex capture on the
/// geometry path.
#[test]
fn what_has_no_motion_vectors_is_refused_in_one_line() {
    let log = CountingLogger::install();
    let cpu = Renderer::new_with_motion(
        &RendererOptions {
            skinning: Skinning::Cpu,
            ..options(NormalMode::Geometry, 1)
        },
        MotionFormat::Rg16Float,
    );
    let e = cpu
        .err()
        .expect("CPU skinning has no motion vectors")
        .to_string();
    assert!(e.contains("GPU skinning"), "{e}");
    let mut r = renderer(NormalMode::Geometry, 1, MotionFormat::Rg16Float);
    let arm = arm_renderer(&mut r);
    let camera = Camera::frame_box(Vec3::NEG_ONE, Vec3::ONE * 2.0, Vec3::Y, 1.5);
    let pose = arm.pose(0.0, 0.0);
    let e = r
        .capture_motion(&pose, &camera, &pose, &camera)
        .expect_err("the geometry path captures no velocities")
        .to_string();
    assert!(e.contains("Derivatives"), "{e}");
    // The bones overlay writes no velocity (its pipeline leaves attachment 1 alone): drawn over
    // a moving figure, it changes nothing there and validation stays quiet.
    let bone = |x: f32| vkskin::mesh::SkinVertex {
        position: [x, 0.0, 0.0],
        joint: 0,
    };
    r.set_bones(Some(&[bone(0.0), bone(1.0)])).expect("bones");
    r.show_bones(true);
    let frames: Vec<_> = [0.0f32, 0.3]
        .iter()
        .map(|&t| (arm.pose(t, 0.2), camera))
        .collect();
    let pictures = render(&mut r, &frames);
    assert!(pictures[1].1.max_speed() > 0.5, "the twist shows");
    // A resized target has velocities of its new size.
    r.resize(48, 40).expect("resize");
    let pictures = render(&mut r, &frames);
    let field = &pictures[1].1;
    assert_eq!(
        (field.width, field.height, field.velocity.len()),
        (48, 40, 48 * 40)
    );
    assert!(field.max_speed() > 0.2, "the twist shows after the resize");
    // A renderer without motion vectors carries none, and its frames are as before.
    let mut plain = Renderer::new(&options(NormalMode::Geometry, 1)).expect("a renderer");
    let _ = arm_renderer(&mut plain);
    plain.submit_frame(&pose, &camera, true).expect("a frame");
    let f = plain.finish().expect("finish").pop().expect("the frame");
    assert!(f.image.is_some() && f.motion.is_none());
    assert_eq!(f.stats.bytes_written, 2 * 64);
    finish(plain, log);
    finish(r, log);
}

fn vkskin() -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_vkskin"));
    c.env("VKSKIN_VALIDATION", "1").env("VKSKIN_LOG", "warn");
    c
}

fn walk() -> String {
    format!("{}/examples/walk.bvh", env!("CARGO_MANIFEST_DIR"))
}

/// `render --motion-vectors -o DIR/` writes motion_NNNN.png beside every frame_NNNN.png, of the
/// same size; the first is black (no picture before it), a later one is not (the walk moves).
#[test]
fn render_writes_a_motion_picture_beside_every_frame() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("gpu_motion-cli");
    let _ = std::fs::remove_dir_all(&dir);
    let out = vkskin()
        .args([
            "render",
            &walk(),
            "--frames",
            "0..5",
            "--size",
            "64x48",
            "--quiet",
        ])
        .arg("--motion-vectors")
        .arg("-o")
        .arg(format!("{}/", dir.display()))
        .output()
        .expect("runs vkskin");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("the folder")
        .map(|e| {
            e.expect("an entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .filter(|n| !n.starts_with('.'))
        .collect();
    names.sort();
    let frames: Vec<&String> = names.iter().filter(|n| n.starts_with("frame_")).collect();
    let motions: Vec<&String> = names.iter().filter(|n| n.starts_with("motion_")).collect();
    assert!(frames.len() >= 2, "{names:?}");
    assert_eq!(frames.len(), motions.len(), "{names:?}");
    let mut moving = 0;
    for (i, (f, m)) in frames.iter().zip(&motions).enumerate() {
        assert_eq!(&f["frame_".len()..], &m["motion_".len()..], "{names:?}");
        let frame = image::open(dir.join(f)).expect("a PNG").to_rgba8();
        let motion = image::open(dir.join(m)).expect("a PNG").to_rgba8();
        assert_eq!(frame.dimensions(), motion.dimensions());
        let lit = motion.pixels().filter(|p| p.0[..3] != [0, 0, 0]).count();
        if i == 0 {
            assert_eq!(lit, 0, "the first motion picture is black");
        } else if lit > 0 {
            moving += 1;
        }
    }
    assert!(moving > 0, "no later motion picture shows motion");
}

/// `--motion-vectors` where it cannot be: one line naming why, exit 2, nothing written.
#[test]
fn motion_vectors_without_a_folder_or_gpu_skinning_are_refused() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("gpu_motion-refused");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch");
    let cases: [(&[&str], &str, &str); 4] = [
        (&["--all"], "x.gif", "name a folder"),
        (&["--frame", "0"], "x.png", "name a folder"),
        (&["--all", "--skinning", "cpu"], "seq/", "--skinning cpu"),
        (&["--all", "--crowd", "3"], "crowd/", "crowd"),
    ];
    for (flags, output, says) in cases {
        let out = vkskin()
            .args([
                "render",
                &walk(),
                "--size",
                "32x32",
                "--quiet",
                "--motion-vectors",
            ])
            .args(flags)
            .arg("-o")
            .arg(dir.join(output))
            .output()
            .expect("runs vkskin");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flags:?}: {err}");
        assert!(
            err.contains(says) && err.trim().lines().count() == 1,
            "{flags:?}: {err}"
        );
    }
    let left: Vec<_> = std::fs::read_dir(&dir).expect("the folder").collect();
    assert!(left.is_empty(), "something was written: {left:?}");
}

/// The cost of motion vectors (BENCHMARKS.md): the walk at 640×360, 4× MSAA, GPU time per frame
/// from timestamps, median of 60 frames, with and without, no read-back. Not a check: run with
/// `cargo test --release --test gpu_motion -- --ignored --nocapture motion_cost`.
#[test]
#[ignore]
fn motion_cost() {
    let rig = vkskin::rig::Rig::load(
        std::path::Path::new(&walk()),
        &vkskin::rig::RigOptions::default(),
    )
    .expect("the walk");
    let b = rig.bounds(&[BlendMode::Rigid]);
    let options = RendererOptions {
        width: 640,
        height: 360,
        msaa: 4,
        ..RendererOptions::default()
    };
    let camera = Camera::frame_box(b.min, b.max, Vec3::Y, 640.0 / 360.0);
    let ground = Ground::under_box(b.min, b.max, Vec3::Y);
    for round in 0..3 {
        for motion in [false, true] {
            let mut r = if motion {
                Renderer::new_with_motion(&options, MotionFormat::Rg16Float)
            } else {
                Renderer::new(&options)
            }
            .expect("a renderer");
            r.upload_mesh(rig.vertices(), rig.indices(), rig.joint_count())
                .expect("upload");
            r.set_ground(Some(&ground)).expect("ground");
            let mut joints = Vec::new();
            let mut ms = Vec::new();
            let ft = rig.clip().frame_time();
            // On lavapipe the "GPU" is this process's threads: its CPU time is the work done,
            // less disturbed than wall time by other processes on a shared machine.
            let cpu_before = cpu_seconds();
            for i in 0..70 {
                rig.palette_at_time(i as f64 * ft, Wrap::Loop, &mut joints);
                if let Some(f) = r.submit_frame(&joints, &camera, false).expect("a frame") {
                    ms.extend(f.stats.gpu_ms);
                }
            }
            r.finish().expect("the frames in flight");
            let cpu_ms = (cpu_seconds() - cpu_before) * 1000.0 / 70.0;
            let bytes = r.stats().last.map_or(0, |s| s.bytes_written);
            r.destroy();
            ms.drain(..ms.len().min(8));
            ms.sort_by(f64::total_cmp);
            println!(
                "round {round} motion {motion}: median {:.2} ms GPU over {} frames, {cpu_ms:.2} ms \
                 process CPU per frame, {bytes} bytes written per frame",
                ms[ms.len() / 2],
                ms.len()
            );
        }
    }
}

/// User and system CPU time of this process so far, in seconds.
fn cpu_seconds() -> f64 {
    // SAFETY: getrusage fills the struct it is given.
    let usage = unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut u);
        u
    };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(usage.ru_utime) + t(usage.ru_stime)
}

/// Two fields' largest difference, and the largest difference beyond half-precision rounding
/// of both (`2^-11` of the larger magnitude each, per component, plus 1e-3 for f32 rounding).
fn field_difference(a: &MotionField, b: &MotionField) -> (f64, f64) {
    assert_eq!(a.velocity.len(), b.velocity.len());
    let (mut worst, mut beyond) = (0f64, 0f64);
    for (p, q) in a.velocity.iter().zip(&b.velocity) {
        for k in 0..2 {
            let d = (p[k] as f64 - q[k] as f64).abs();
            let m = (p[k].abs().max(q[k].abs())) as f64;
            let allowed = 1e-3 + 2.0 * m * 2f64.powi(-11);
            worst = worst.max(d);
            beyond = beyond.max(d - allowed);
        }
    }
    (worst, beyond)
}

/// The compute path's motion pictures (its previous *positions*, kept per slot) equal the
/// vertex path's (its previous *palette*, skinned again) within half-precision rounding, in
/// every blend mode, the first frame exactly zero; and shadows change neither picture: with
/// both on (two frames in flight, 4× MSAA, under synchronization validation) the motion field
/// is the one without shadows and the colour picture the one without motion vectors.
#[test]
fn compute_motion_equals_the_vertex_paths_with_and_without_shadows() {
    let log = CountingLogger::install();
    let (min, max) = (Vec3::new(-0.5, -0.7, -0.7), Vec3::new(2.5, 0.7, 0.7));
    let camera = Camera::frame_box(min, max, Vec3::Y, W as f32 / H as f32);
    let format = MotionFormat::Rg16Float;
    let make = |skinning: Skinning, shadows: bool, motion: bool| {
        let options = RendererOptions {
            skinning,
            shadows,
            ..options(NormalMode::Geometry, 4)
        };
        let mut r = renderer_with(options, motion.then_some(format));
        let arm = arm_renderer(&mut r);
        r.set_ground(Some(&Ground::under_box(min, max, Vec3::Y)))
            .expect("the ground");
        (r, arm)
    };
    let mut fields: Vec<Vec<MotionField>> = Vec::new();
    for mode in BlendMode::ALL {
        fields.clear();
        for skinning in [Skinning::Gpu, Skinning::Compute] {
            let what = format!("{skinning:?} {}", mode.name());
            let mut runs = Vec::new();
            for (shadows, motion) in [(false, true), (true, true), (true, false)] {
                let (mut r, arm) = make(skinning, shadows, motion);
                r.set_blend(mode).expect("blend mode");
                // The arm bends and twists, the camera moves: every pixel its own velocity.
                let frames: Vec<_> = (0..4)
                    .map(|k| {
                        let t = k as f32;
                        let pose = arm.pose(0.3 * t, 0.2 + 0.15 * t);
                        (pose, moved(&camera, Vec3::new(0.02, 0.01, 0.0) * t))
                    })
                    .collect();
                let pictures: Vec<(image::RgbaImage, Option<MotionField>)> = if motion {
                    render(&mut r, &frames)
                        .into_iter()
                        .map(|(i, f)| (i, Some(f)))
                        .collect()
                } else {
                    let mut out = Vec::new();
                    for (pose, camera) in &frames {
                        if let Some(f) = r.submit_frame(pose, camera, true).expect("a frame") {
                            out.push((f.image.expect("the picture"), None));
                        }
                    }
                    for f in r.finish().expect("the frames in flight") {
                        out.push((f.image.expect("the picture"), None));
                    }
                    out
                };
                assert_eq!(pictures.len(), frames.len(), "{what}");
                finish(r, log);
                runs.push(pictures);
            }
            let [plain, both, shadowed] = [&runs[0], &runs[1], &runs[2]];
            for k in 0..plain.len() {
                let (a, b) = (
                    plain[k].1.as_ref().expect("motion"),
                    both[k].1.as_ref().expect("motion"),
                );
                if k == 0 {
                    assert!(
                        a.velocity
                            .iter()
                            .chain(&b.velocity)
                            .all(|v| *v == [0.0, 0.0]),
                        "{what}: the first frame moved"
                    );
                } else {
                    assert!(a.max_speed() > 0.5, "{what}: frame {k} shows the motion");
                }
                assert_eq!(
                    a.velocity, b.velocity,
                    "{what}: frame {k}: shadows changed the motion field"
                );
                assert!(
                    both[k].0 == shadowed[k].0,
                    "{what}: frame {k}: motion vectors changed the shadowed picture"
                );
                assert!(
                    both[k].0 != plain[k].0,
                    "{what}: frame {k}: the shadow shows in the picture"
                );
            }
            fields.push(runs[0].iter().filter_map(|(_, f)| f.clone()).collect());
        }
        // The compute path's velocities against the vertex path's, frame by frame.
        for (k, (g, c)) in fields[0].iter().zip(&fields[1]).enumerate() {
            let (worst, beyond) = field_difference(g, c);
            println!(
                "{} frame {k}: compute - vertex path: {worst:.2e} px",
                mode.name()
            );
            assert!(
                beyond <= 0.0,
                "{} frame {k}: the compute path's velocity is {worst} px from the vertex \
                 path's, {beyond} px beyond half-precision rounding",
                mode.name()
            );
        }
    }
}
