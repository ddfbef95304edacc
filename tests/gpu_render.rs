//! Offscreen rendering on lavapipe under validation: the picture shows a lit figure on its
//! ground, frames in flight write only the joints, the CPU-skinning and derivative-normal paths
//! agree with the GPU/geometry-shader picture, and limits are refused, not truncated.
//! Pictures are written under `target/gpu-test-output/` so a person can look.

use std::path::PathBuf;
use std::sync::atomic::Ordering;

use glam::Vec3;
use image::RgbaImage;
use vkskin::gpu::testing::{arm_mesh, arm_pose, cpu_reference, CountingLogger};
use vkskin::gpu::{Camera, Error, Ground, NormalMode, Renderer, RendererOptions, Skinning};

const W: u32 = 160;
const H: u32 = 120;

fn options() -> RendererOptions {
    RendererOptions {
        validation: true,
        width: W,
        height: H,
        msaa: 4,
        ..RendererOptions::default()
    }
}

/// A renderer with the arm uploaded, a camera framing the bent arm, and its ground.
fn arm_renderer(options: &RendererOptions) -> (Renderer, Camera) {
    CountingLogger::install();
    let mut r = Renderer::new(options).expect("a Vulkan device (run scripts/deps.sh)");
    assert!(
        r.validation_active(),
        "VK_LAYER_KHRONOS_validation must be installed for tests"
    );
    let (vertices, indices) = arm_mesh();
    r.upload_mesh(&vertices, &indices, 2).expect("upload");
    let (corners, _) = cpu_reference(&vertices, &indices, &arm_pose(60.0));
    let (min, max) = corners
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    // Stand the arm on a ground a little below it.
    let min = min - Vec3::Y * 0.3;
    r.set_ground(Some(&Ground::under_box(min, max, Vec3::Y)))
        .expect("ground");
    (r, Camera::frame_box(min, max, Vec3::Y, W as f32 / H as f32))
}

/// Destroys the renderer and asserts that neither the validation layer nor gpu-allocator
/// (leaks, through `log`) said anything, teardown included.
fn destroy_clean(r: Renderer) {
    let messages = r.validation_messages();
    r.destroy();
    assert_eq!(
        messages.load(Ordering::SeqCst),
        0,
        "validation messages (see stderr)"
    );
    assert_eq!(
        CountingLogger::install().warnings(),
        0,
        "logged warnings (see stderr)"
    );
}

fn save(img: &RgbaImage, name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/gpu-test-output");
    std::fs::create_dir_all(&dir).expect("create target/gpu-test-output");
    let path = dir.join(name);
    img.save(&path).expect("write PNG");
    path
}

/// Clay is warm (red well above blue); the ground is grey and the background blue-grey.
fn is_figure(p: &image::Rgba<u8>) -> bool {
    p[0] as i32 > p[2] as i32 + 25
}

fn mean_abs_diff(a: &RgbaImage, b: &RgbaImage) -> f64 {
    let sum: u64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(x, y)| x.abs_diff(*y) as u64)
        .sum();
    sum as f64 / a.as_raw().len() as f64
}

#[test]
fn renders_a_lit_framed_figure_on_its_ground() {
    let (mut r, camera) = arm_renderer(&options());
    let img = r.render_frame(&arm_pose(60.0), &camera).expect("render");
    let path = save(&img, "arm.png");

    let figure: Vec<(u32, u32)> = img
        .enumerate_pixels()
        .filter(|(_, _, p)| is_figure(p))
        .map(|(x, y, _)| (x, y))
        .collect();
    assert!(
        figure.len() > (W * H / 50) as usize,
        "figure too small: {}",
        path.display()
    );
    // Framed: the figure touches no edge of the picture.
    let (x0, x1) = (
        figure.iter().map(|p| p.0).min(),
        figure.iter().map(|p| p.0).max(),
    );
    let (y0, y1) = (
        figure.iter().map(|p| p.1).min(),
        figure.iter().map(|p| p.1).max(),
    );
    assert!(
        x0 > Some(0) && x1 < Some(W - 1),
        "x {x0:?}..{x1:?}: {}",
        path.display()
    );
    assert!(
        y0 > Some(0) && y1 < Some(H - 1),
        "y {y0:?}..{y1:?}: {}",
        path.display()
    );
    // Lit facets: a box shows faces of clearly different shades (a shade counts when at least
    // 3% of the figure's pixels have it).
    let mut bins = [0usize; 32];
    for &(x, y) in &figure {
        bins[img.get_pixel(x, y)[0] as usize / 8] += 1;
    }
    let shades: Vec<usize> = (0..32).filter(|&b| bins[b] * 33 >= figure.len()).collect();
    let spread = (shades.last().unwrap_or(&0) - shades.first().unwrap_or(&0)) * 8;
    assert!(
        spread > 30,
        "flat lighting, shades {shades:?}: {}",
        path.display()
    );
    // The ground: grey checker pixels below the figure.
    let bottom_row_grey = (0..W)
        .map(|x| img.get_pixel(x, H - 2))
        .filter(|p| p[0].abs_diff(p[2]) < 8 && p[0] > 40)
        .count();
    assert!(
        bottom_row_grey > (W / 2) as usize,
        "no ground: {}",
        path.display()
    );
    destroy_clean(r);
}

#[test]
fn two_frames_in_flight_write_only_the_joints() {
    let (mut r, camera) = arm_renderer(&options());
    let poses: Vec<Vec<glam::Mat4>> = [0.0, 30.0, 60.0, 90.0].map(arm_pose).into();
    let mut images = Vec::new();
    r.render_frames(poses.iter().map(Vec::as_slice), &camera, |i, img| {
        images.push((i, img));
        Ok(())
    })
    .expect("render frames");
    assert_eq!(
        images.iter().map(|f| f.0).collect::<Vec<_>>(),
        [0, 1, 2, 3],
        "in order"
    );
    assert!(
        mean_abs_diff(&images[0].1, &images[3].1) > 0.5,
        "the elbow moved"
    );
    let stats = r.stats();
    let last = stats.last.expect("a collected frame");
    // POI: GPU skinning uploads joints × 64 bytes per frame, whatever the vertex count.
    assert_eq!(last.bytes_written, 2 * 64);
    assert_eq!(last.draw_calls, 2, "the arm and the ground");
    assert_eq!(stats.frames_submitted, 4);
    assert!(
        last.gpu_ms.is_some_and(|ms| ms > 0.0),
        "timestamps on lavapipe"
    );
    {
        // Without timestamps the frames are the same pictures, with no GPU time.
        let (mut untimed, _) = arm_renderer(&RendererOptions {
            timestamps: false,
            ..options()
        });
        let image = untimed.render_frame(&poses[3], &camera).expect("render");
        assert_eq!(image, images[3].1, "the same picture without timestamps");
        let stats = untimed.stats().last.expect("a collected frame");
        assert_eq!(stats.gpu_ms, None, "no timestamps, no GPU time");
        untimed.destroy();
    }

    // Without read-back: submit_frame streams, returning the frame two back.
    assert!(r
        .submit_frame(&poses[0], &camera, false)
        .expect("submit")
        .is_none());
    assert!(r
        .submit_frame(&poses[1], &camera, false)
        .expect("submit")
        .is_none());
    let done = r
        .submit_frame(&poses[2], &camera, false)
        .expect("submit")
        .expect("frame 4");
    assert_eq!((done.stats.frame, done.image.is_none()), (4, true));
    assert_eq!(r.finish().expect("finish").len(), 2);
    destroy_clean(r);
}

#[test]
fn cpu_skinning_uploads_every_vertex_and_draws_the_same_picture() {
    let (mut gpu, camera) = arm_renderer(&options());
    let reference = gpu.render_frame(&arm_pose(60.0), &camera).expect("render");
    destroy_clean(gpu);

    let (mut cpu, camera) = arm_renderer(&RendererOptions {
        skinning: Skinning::Cpu,
        ..options()
    });
    let img = cpu.render_frame(&arm_pose(60.0), &camera).expect("render");
    let last = cpu.stats().last.expect("a collected frame");
    assert_eq!(last.bytes_written, 16 * 16, "16 vertices × 16 bytes");
    // The same f32 products in a different order of operations: at most a few edge pixels.
    let d = mean_abs_diff(&reference, &img);
    assert!(
        d < 0.5,
        "CPU-skinned picture differs by {d}: {}",
        save(&img, "arm-cpu.png").display()
    );
    destroy_clean(cpu);
}

#[test]
fn derivative_normals_light_the_figure_like_the_geometry_shader() {
    // If the winding or culling were wrong, the geometry shader's normals would point into the
    // figure and its picture would be dark where the derivative one (which always faces the
    // viewer) is lit.
    let (mut geom, camera) = arm_renderer(&RendererOptions {
        normals: Some(NormalMode::Geometry),
        ..options()
    });
    let a = geom.render_frame(&arm_pose(60.0), &camera).expect("render");
    destroy_clean(geom);
    let (mut deriv, camera) = arm_renderer(&RendererOptions {
        normals: Some(NormalMode::Derivatives),
        ..options()
    });
    let b = deriv
        .render_frame(&arm_pose(60.0), &camera)
        .expect("render");
    assert_eq!(deriv.normal_mode(), NormalMode::Derivatives);
    // Bounded by edge pixels, where derivatives straddle two facets in a 2×2 quad.
    let d = mean_abs_diff(&a, &b);
    assert!(
        d < 1.5,
        "pictures differ by {d}: {}",
        save(&b, "arm-derivatives.png").display()
    );
    destroy_clean(deriv);
}

#[test]
fn refuses_too_many_joints_and_bad_meshes() {
    CountingLogger::install();
    let mut r = Renderer::new(&RendererOptions {
        msaa: 1,
        width: 32,
        height: 32,
        ..options()
    })
    .expect("a Vulkan device");
    assert!(
        r.validation_active(),
        "VK_LAYER_KHRONOS_validation must be installed for tests"
    );
    let (vertices, indices) = arm_mesh();
    let too_many = r.max_joints() as usize + 1;
    match r.upload_mesh(&vertices, &indices, too_many) {
        Err(e @ Error::TooManyJoints { .. }) => {
            assert!(e.to_string().contains("joints"), "{e}")
        }
        other => panic!("expected TooManyJoints, got {other:?}"),
    }
    assert!(matches!(
        r.upload_mesh(&vertices, &indices, 1),
        Err(Error::InvalidMesh(_))
    ));
    assert!(matches!(
        r.upload_mesh(&vertices, &indices[..5], 2),
        Err(Error::InvalidMesh(_))
    ));
    assert!(matches!(
        r.upload_mesh(&vertices[..8], &indices, 2),
        Err(Error::InvalidMesh(_))
    ));
    r.upload_mesh(&vertices, &indices, 2)
        .expect("a good mesh still uploads");
    let camera = Camera::frame_box(Vec3::NEG_ONE, Vec3::ONE, Vec3::Y, 1.0);
    assert!(matches!(
        r.render_frame(&arm_pose(0.0)[..1], &camera),
        Err(Error::Usage(_))
    ));
    destroy_clean(r);
}

#[test]
fn devices_are_listed_and_chosen_by_index_or_name() {
    CountingLogger::install();
    let devices = vkskin::gpu::list_devices().expect("a Vulkan loader");
    assert!(!devices.is_empty());
    let first = &devices[0];
    for selector in [first.index.to_string(), first.name[..4].to_lowercase()] {
        let mut r = Renderer::new(&RendererOptions {
            device: Some(selector.clone()),
            skinning: Skinning::Static,
            msaa: 1,
            width: 32,
            height: 32,
            ..options()
        })
        .unwrap_or_else(|e| panic!("--device {selector}: {e}"));
        assert_eq!(r.device_info().name, first.name);
        // Static: world positions uploaded once, nothing written per frame.
        let (vertices, indices) = arm_mesh();
        r.upload_mesh(&vertices, &indices, 2).expect("upload");
        let camera = Camera::frame_box(Vec3::NEG_ONE, Vec3::ONE, Vec3::Y, 1.0);
        r.render_frame(&[], &camera).expect("render");
        let last = r.stats().last.expect("a collected frame");
        assert_eq!((last.bytes_written, last.draw_calls), (0, 1));
        destroy_clean(r);
    }
    let missing = Renderer::new(&RendererOptions {
        device: Some("no-such-gpu".into()),
        ..options()
    });
    match missing {
        Err(e @ Error::DeviceNotFound { .. }) => {
            // The library states the problem and the choices; the program adds its flag hint.
            let text = e.to_string();
            assert!(
                text.contains("no-such-gpu") && text.contains("devices are"),
                "{e}"
            )
        }
        Err(e) => panic!("expected DeviceNotFound, got {e}"),
        Ok(_) => panic!("expected DeviceNotFound, got a renderer"),
    }
}

/// Clay pixels (lit: ambient light alone is too dark to pass [`is_figure`]).
fn figure_pixels(img: &RgbaImage) -> usize {
    img.pixels().filter(|p| is_figure(p)).count()
}

#[test]
fn a_lone_triangle_is_drawn_and_lit_from_behind_too() {
    // One triangle, counter-clockwise seen from +z: an open mesh, so the pass draws it
    // two-sided. Turned half round about y, the camera sees its back.
    let tri = vkskin::mesh::obj::parse("v -1 0 0\nv 1 0 0\nv 0 1.5 0\nf 1 2 3\n", "tri.obj")
        .expect("a one-triangle OBJ");
    let vertices: Vec<vkskin::mesh::SkinVertex> = tri
        .positions
        .iter()
        .map(|p| vkskin::mesh::SkinVertex {
            position: p.to_array(),
            joint: 0,
        })
        .collect();
    let indices: Vec<u32> = tri.triangles.iter().flatten().copied().collect();
    for normals in [NormalMode::Geometry, NormalMode::Derivatives] {
        CountingLogger::install();
        let mut r = Renderer::new(&RendererOptions {
            normals: Some(normals),
            ..options()
        })
        .expect("a Vulkan device (run scripts/deps.sh)");
        r.upload_mesh(&vertices, &indices, 1).expect("upload");
        let camera = Camera::frame_box(
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(1.0, 1.5, 1.0),
            Vec3::Y,
            W as f32 / H as f32,
        );
        let turned = glam::Mat4::from_rotation_y(std::f32::consts::PI);
        let front = r
            .render_frame(&[glam::Mat4::IDENTITY], &camera)
            .expect("render");
        let back = r.render_frame(&[turned], &camera).expect("render");
        save(&front, &format!("triangle-{normals:?}-a.png"));
        let path = save(&back, &format!("triangle-{normals:?}-b.png"));
        // Whichever side faces the camera, the triangle covers a good part of the picture and
        // is lit by the key or fill light, not by ambient light alone.
        let (a, b) = (figure_pixels(&front), figure_pixels(&back));
        let enough = (W * H / 20) as usize;
        assert!(
            a > enough && b > enough,
            "{normals:?}: {a} and {b} lit pixels: {}",
            path.display()
        );
        destroy_clean(r);
    }
}

#[test]
fn closed_meshes_cull_back_faces_and_look_the_same() {
    // The arm's two boxes are closed, but its zero-area triangle makes the mesh "open" for the
    // closedness test: the same boxes without it are culled. Both draw the same picture.
    let (mut r, camera) = arm_renderer(&options());
    let two_sided = r.render_frame(&arm_pose(60.0), &camera).expect("render");
    let (vertices, mut indices) = arm_mesh();
    indices.truncate(indices.len() - 3);
    r.upload_mesh(&vertices, &indices, 2).expect("upload");
    let culled = r.render_frame(&arm_pose(60.0), &camera).expect("render");
    let path = save(&culled, "arm-culled.png");
    // The degenerate triangle covers no pixel, and the boxes' back faces lie behind their front
    // faces: at most a few silhouette samples may resolve differently under 4× MSAA.
    assert!(
        mean_abs_diff(&two_sided, &culled) < 0.05,
        "{}",
        path.display()
    );
    destroy_clean(r);
}
