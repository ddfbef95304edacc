//! The compute skinning path (`Skinning::Compute`, `--skinning compute`): skin.comp skins every
//! vertex into the skin cache, face_normals.comp writes one flat normal per triangle, and
//! cache.vert draws them with no geometry stage.
//!
//! - Its pictures equal the geometry-shader path's within the golden tolerance, in rigid,
//!   linear and dual quaternion skinning (the demo's mannequin with its smooth weights).
//! - On a device without geometry shaders (forced here as every test does it:
//!   `NormalMode::Derivatives`) it draws the same flat normals: its picture is the geometry
//!   device's compute picture, pixel for pixel.
//! - The skin cache, read back (`Renderer::capture` on this path), equals the CPU reference:
//!   positions ≤ 1e-4 of the mesh's size, normals ≤ 1e-4.
//!
//! Runs on lavapipe under validation (synchronization validation included); any validation
//! message or logged warning fails. Pictures are written under `target/gpu-test-output/`.

mod common;

use std::path::PathBuf;
use std::sync::atomic::Ordering;

use glam::{Mat4, Vec3};
use image::RgbaImage;
use vkskin::anim::Wrap;
use vkskin::gpu::testing::{arm_mesh, arm_pose, cpu_reference, CountingLogger};
use vkskin::gpu::{Camera, Ground, NormalMode, Renderer, RendererOptions, Skinning};
use vkskin::mesh::bind::BindSource;
use vkskin::mesh::blend::BlendMode;
use vkskin::mesh::cpu_skin::face_normal;
use vkskin::rig::{Rig, RigOptions};

const W: u32 = 160;
const H: u32 = 120;

fn renderer(skinning: Skinning, normals: NormalMode, msaa: u32) -> Renderer {
    renderer_with(skinning, normals, msaa, false)
}

/// [`renderer`] with the key light's shadow map or without.
fn renderer_with(skinning: Skinning, normals: NormalMode, msaa: u32, shadows: bool) -> Renderer {
    CountingLogger::install();
    let r = Renderer::new(&RendererOptions {
        validation: true,
        width: W,
        height: H,
        msaa,
        normals: Some(normals),
        skinning,
        shadows,
        ..RendererOptions::default()
    })
    .expect("a Vulkan device (run scripts/deps.sh)");
    assert!(
        r.validation_active(),
        "VK_LAYER_KHRONOS_validation must be installed for tests"
    );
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

fn save(img: &RgbaImage, name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/gpu-test-output");
    std::fs::create_dir_all(&dir).expect("create target/gpu-test-output");
    let path = dir.join(name);
    img.save(&path).expect("write PNG");
    path
}

/// The golden pictures' tolerance (tests/gpu_clips.rs, `compare`): at most 0.25 % of the
/// pixels more than 48 (of 255) apart in some channel, and a mean difference under 1.0.
/// Returns the mean difference.
fn assert_same_picture(a: &RgbaImage, b: &RgbaImage, what: &str) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    let (mut sum, mut far) = (0u64, 0usize);
    for (p, q) in a.pixels().zip(b.pixels()) {
        let d = (0..3)
            .map(|k| (p[k] as i32 - q[k] as i32).unsigned_abs())
            .max()
            .unwrap_or(0);
        sum += d as u64;
        far += (d > 48) as usize;
    }
    let n = (a.width() * a.height()) as usize;
    let mean = sum as f64 / n as f64;
    println!("{what}: mean {mean:.3}, {far} of {n} pixels far off");
    assert!(
        far as f64 <= 0.0025 * n as f64 && mean <= 1.0,
        "{what}: mean {mean:.2}, {far} of {n} pixels far off: {} vs {}",
        save(a, &format!("{what}-a.png")).display(),
        save(b, &format!("{what}-b.png")).display()
    );
    mean
}

/// Clay is warm (red well above blue); the ground is grey and the background blue-grey.
fn figure_pixels(img: &RgbaImage) -> usize {
    img.pixels()
        .filter(|p| p[0] as i32 > p[2] as i32 + 25)
        .count()
}

/// The demo's figure (the mannequin with its own smooth weights, examples/walk.bvh).
fn demo_rig() -> Rig {
    let walk = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/walk.bvh");
    let rig = Rig::load(&walk, &RigOptions::default()).expect("the demo rig");
    assert!(
        rig.has_blend_weights(),
        "the mannequin carries smooth weights"
    );
    rig
}

/// Uploads `rig` (joint-space and blended vertices) and its ground; returns the camera that
/// frames its pose at `t`.
fn upload(r: &mut Renderer, rig: &Rig, t: f64, ground: bool) -> (Camera, Vec<Mat4>) {
    r.upload_mesh(rig.vertices(), rig.indices(), rig.joint_count())
        .expect("upload");
    let blended = rig.blend_vertices(BlendMode::Linear).expect("u16 joints");
    r.upload_blend(&blended, rig.joint_from_bind())
        .expect("upload the blended vertices");
    let mut palette = Vec::new();
    rig.palette_at_time(t, Wrap::Clamp, &mut palette);
    let cpu = rig
        .skin_on_cpu_as(BlendMode::Rigid, &palette)
        .expect("CPU reference");
    let (min, max) = cpu
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    if ground {
        r.set_ground(Some(&Ground::under_box(min, max, Vec3::Y)))
            .expect("ground");
    }
    (
        Camera::frame_box(min, max, Vec3::Y, W as f32 / H as f32),
        palette,
    )
}

#[test]
fn compute_pictures_equal_the_geometry_path_in_every_mode() {
    let rig = demo_rig();
    let t = rig.clip().duration() * 0.4;
    let mut geometry = renderer(Skinning::Gpu, NormalMode::Geometry, 4);
    let mut compute = renderer(Skinning::Compute, NormalMode::Geometry, 4);
    let (camera, palette) = upload(&mut geometry, &rig, t, true);
    upload(&mut compute, &rig, t, true);
    assert_eq!(compute.pass().skinning(), Skinning::Compute);
    for mode in BlendMode::ALL {
        geometry.set_blend(mode).expect("blend mode");
        compute.set_blend(mode).expect("blend mode");
        let a = geometry.render_frame(&palette, &camera).expect("render");
        let b = compute.render_frame(&palette, &camera).expect("render");
        assert!(
            figure_pixels(&b) > 500,
            "the compute picture shows the figure: {}",
            save(&b, "compute-figure.png").display()
        );
        let mean = assert_same_picture(&a, &b, &format!("compute-{}", mode.name()));
        // The golden bound is made for other drivers' edge pixels; on one device the two paths
        // run the same f32 math (lavapipe: the same pixels). Swapping two of skin.comp's linear
        // weights stays within the golden bound at this size (mean 0.45) but not within this.
        assert!(mean <= 0.1, "compute-{}: mean {mean:.3}", mode.name());
        // The palette is all the CPU writes per frame, as on the vertex path.
        let written = compute.stats().last.expect("a frame").bytes_written;
        assert_eq!(
            written,
            compute.pass().palette_bytes(mode),
            "{}",
            mode.name()
        );
    }
    // Frames in flight: several frames of a clip, each slot's cache written and read in turn.
    let mut p = Vec::new();
    for k in 0..5 {
        rig.palette_at_time(t + k as f64 * 0.05, Wrap::Clamp, &mut p);
        compute.submit_frame(&p, &camera, false).expect("frame");
    }
    compute.finish().expect("finish");
    finish(geometry);
    finish(compute);
}

/// With shadows, the compute path draws the shadow map from the same skin cache the picture
/// reads (cache.vert's depth variant, nothing skinned again) and its picture equals the vertex
/// path's with shadows, in every blend mode, within the golden tolerance and a mean of 0.1;
/// the shadow shows (the picture is not the one without shadows), and several frames of a
/// clip with two frames in flight validate.
#[test]
fn compute_with_shadows_equals_the_vertex_path_with_shadows_in_every_mode() {
    let rig = demo_rig();
    let t = rig.clip().duration() * 0.4;
    let mut vertex = renderer_with(Skinning::Gpu, NormalMode::Geometry, 4, true);
    let mut compute = renderer_with(Skinning::Compute, NormalMode::Geometry, 4, true);
    let mut unshadowed = renderer(Skinning::Compute, NormalMode::Geometry, 4);
    assert!(
        vertex.shadows() && compute.shadows(),
        "lavapipe draws shadows"
    );
    let (camera, palette) = upload(&mut vertex, &rig, t, true);
    upload(&mut compute, &rig, t, true);
    upload(&mut unshadowed, &rig, t, true);
    for mode in BlendMode::ALL {
        for r in [&mut vertex, &mut compute, &mut unshadowed] {
            r.set_blend(mode).expect("blend mode");
        }
        let a = vertex.render_frame(&palette, &camera).expect("render");
        let b = compute.render_frame(&palette, &camera).expect("render");
        let off = unshadowed.render_frame(&palette, &camera).expect("render");
        let what = format!("compute-shadows-{}", mode.name());
        let mean = assert_same_picture(&a, &b, &what);
        assert!(mean <= 0.1, "{what}: mean {mean:.3}");
        // The shadow: pixels of the ground (and the figure's far side) darker than without.
        let darker = b
            .pixels()
            .zip(off.pixels())
            .filter(|(p, q)| (q[1] as i32) - (p[1] as i32) > 20)
            .count();
        assert!(
            darker > 300,
            "{what}: only {darker} pixels darker with shadows: {}",
            save(&b, &format!("{what}.png")).display()
        );
        // The figure shadows itself as on the vertex path (the whole picture's mean would
        // hide a figure lit without its map: the ground's pipeline shadows the ground alone).
        let self_shadowed = |img: &RgbaImage| {
            img.pixels()
                .zip(off.pixels())
                .filter(|(p, q)| q[0] as i32 > q[2] as i32 + 25 && q[1] as i32 - p[1] as i32 > 20)
                .count()
        };
        let (on_vertex, on_compute) = (self_shadowed(&a), self_shadowed(&b));
        println!("{what}: figure pixels in shadow: vertex {on_vertex}, compute {on_compute}");
        assert!(
            on_vertex >= 5 && on_compute.abs_diff(on_vertex) * 10 <= on_vertex,
            "{what}: figure pixels in shadow: vertex {on_vertex}, compute {on_compute}"
        );
    }
    let mut p = Vec::new();
    for k in 0..5 {
        rig.palette_at_time(t + k as f64 * 0.05, Wrap::Clamp, &mut p);
        compute.submit_frame(&p, &camera, false).expect("frame");
    }
    compute.finish().expect("finish");
    finish(vertex);
    finish(compute);
    finish(unshadowed);
}

#[test]
fn without_geometry_shaders_compute_draws_the_geometry_paths_flat_normals() {
    let rig = demo_rig();
    let t = rig.clip().duration() * 0.7;
    // A device forced to the derivative path has no geometry stage in any pipeline: what a
    // device without `geometryShader` gets. The compute path never needed one.
    let mut without = renderer(Skinning::Compute, NormalMode::Derivatives, 1);
    let mut with = renderer(Skinning::Compute, NormalMode::Geometry, 1);
    let mut geometry = renderer(Skinning::Gpu, NormalMode::Geometry, 1);
    let mut derivatives = renderer(Skinning::Gpu, NormalMode::Derivatives, 1);
    // No ground: the ground's own pipeline lights it by derivatives on that device.
    let (camera, palette) = upload(&mut without, &rig, t, false);
    upload(&mut with, &rig, t, false);
    upload(&mut geometry, &rig, t, false);
    upload(&mut derivatives, &rig, t, false);
    assert_eq!(without.normal_mode(), NormalMode::Derivatives);
    for mode in [BlendMode::Rigid, BlendMode::DualQuat] {
        for r in [&mut without, &mut with, &mut geometry, &mut derivatives] {
            r.set_blend(mode).expect("blend mode");
        }
        let a = without.render_frame(&palette, &camera).expect("render");
        let b = with.render_frame(&palette, &camera).expect("render");
        let g = geometry.render_frame(&palette, &camera).expect("render");
        let d = derivatives.render_frame(&palette, &camera).expect("render");
        // The same normals from the same buffers: the same pixels, not merely close ones
        // (derivative normals differ along every facet edge, where a 2×2 quad straddles two).
        let differing = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
        let derivative_edges = d.pixels().zip(g.pixels()).filter(|(p, q)| p != q).count();
        println!(
            "{}: {differing} pixels differ (derivative path: {derivative_edges})",
            mode.name()
        );
        assert_eq!(
            differing,
            0,
            "compute without geometry shaders: {}",
            save(&a, "compute-no-geometry.png").display()
        );
        assert_same_picture(&g, &a, &format!("compute-no-geometry-{}", mode.name()));
        // The skin cache is read back the same way on this device.
        let cap = without.capture(&palette).expect("capture");
        assert!(cap.normals_from_gpu, "the normals are face_normals.comp's");
    }
    for r in [without, with, geometry, derivatives] {
        finish(r);
    }
}

/// The worst distance between a captured corner and the CPU's vertex, and between a captured
/// facet normal and `mesh::cpu_skin::face_normal` of the captured corners: the CPU reference's
/// normal math on the GPU's positions. (Against the CPU's own corners a real mesh's tiniest
/// triangles, a fraction of a millimetre across, turn a position difference of 1e-7 into a
/// normal difference of 1e-3: that measures the triangle's conditioning, not the shader. The
/// arm's normals are compared with the CPU's corners' directly.)
fn worst(cap: &vkskin::gpu::Capture, indices: &[u32], cpu: &[Vec3]) -> (f32, f32) {
    assert_eq!(cap.positions.len(), indices.len());
    assert_eq!(cap.normals.len(), indices.len() / 3);
    let nan_max = |a: f32, d: f32| {
        if d.is_nan() || a.is_nan() {
            f32::NAN
        } else {
            a.max(d)
        }
    };
    let p = cap
        .positions
        .iter()
        .zip(indices)
        .map(|(g, &i)| (Vec3::from(*g) - cpu[i as usize]).length())
        .fold(0.0, nan_max);
    let n = cap
        .normals
        .iter()
        .zip(cap.positions.chunks_exact(3))
        .map(|(g, t)| {
            let c = face_normal(Vec3::from(t[0]), Vec3::from(t[1]), Vec3::from(t[2]));
            (Vec3::from(*g) - c).abs().max_element()
        })
        .fold(0.0, nan_max);
    (p, n)
}

#[test]
fn the_skin_cache_equals_the_cpu_reference() {
    // The arm of tests/gpu_capture.rs, rigid: the positions and normals of the CPU reference.
    let mut r = renderer(Skinning::Compute, NormalMode::Geometry, 1);
    let (vertices, indices) = arm_mesh();
    r.upload_mesh(&vertices, &indices, 2).expect("upload");
    // 12 bytes a vertex (its position) and 8 a triangle (its normal, octahedral), per slot.
    let expected = 12 * vertices.len() as u64 + 8 * (indices.len() / 3) as u64;
    assert_eq!(r.pass().skin_cache_bytes(), expected);
    for elbow in [0.0, 75.0] {
        let joints = arm_pose(elbow);
        let cap = r.capture(&joints).expect("capture");
        let (corners, normals) = cpu_reference(&vertices, &indices, &joints);
        assert!(cap.normals_from_gpu);
        for (k, (g, c)) in cap.positions.iter().zip(&corners).enumerate() {
            let d = (Vec3::from(*g) - *c).abs().max_element();
            assert!(d <= 2e-4, "elbow {elbow}: corner {k}: {g:?} vs {c}");
        }
        for (t, (g, c)) in cap.normals.iter().zip(&normals).enumerate() {
            let d = (Vec3::from(*g) - *c).abs().max_element();
            assert!(d <= 1e-4, "elbow {elbow}: triangle {t}: {g:?} vs {c}");
        }
    }
    finish(r);

    // The demo's mannequin, every mode, three times of the clip.
    let rig = demo_rig();
    let mut r = renderer(Skinning::Compute, NormalMode::Geometry, 1);
    rig_matches_cpu(&mut r, &rig, "mannequin");
    let (v, _, _) = r.pass().mesh_size();
    let bytes = r.pass().skin_cache_bytes();
    println!(
        "mannequin: skin cache {bytes} bytes a frame slot, {:.1} a vertex",
        bytes as f64 / v as f64
    );
    assert!(bytes <= 32 * v as u64, "at most 32 bytes a vertex");
    finish(r);
}

/// Captures `rig` at three times of its clip in every mode against the CPU reference.
fn rig_matches_cpu(r: &mut Renderer, rig: &Rig, name: &str) {
    upload(r, rig, 0.0, false);
    let size = rig.mesh().size();
    let d = rig.clip().duration();
    let mut palette = Vec::new();
    for mode in BlendMode::ALL {
        r.set_blend(mode).expect("blend mode");
        for t in [0.0, d * 0.37, d] {
            rig.palette_at_time(t, Wrap::Clamp, &mut palette);
            let cap = r.capture(&palette).expect("capture");
            let cpu = rig.skin_on_cpu_as(mode, &palette).expect("CPU reference");
            let (p, n) = worst(&cap, rig.indices(), &cpu);
            println!(
                "{name} {} t={t:.2}: positions {:.2e} of the size, normals {n:.2e}",
                mode.name(),
                p / size
            );
            assert!(
                p <= 1e-4 * size,
                "{name} {} at {t} s: positions {p} apart (size {size})",
                mode.name()
            );
            assert!(
                n <= 1e-4,
                "{name} {} at {t} s: normals {n} apart",
                mode.name()
            );
        }
    }
}

#[test]
fn makehuman_bodies_skin_in_the_cache_as_on_the_cpu() {
    let Some(assets) = common::assets("the compute path on real meshes") else {
        return;
    };
    let mut r = renderer(Skinning::Compute, NormalMode::Geometry, 1);
    for (bvh, mesh) in [
        ("makehuman-assets__fight02.bvh", "makehuman-hm08"),
        ("mh2bot__idle1.bvh", "makehuman2-mh2bot"),
    ] {
        let dir = assets.join("mesh").join(mesh);
        let rig = Rig::load(
            &assets.join("bvh").join(bvh),
            &RigOptions {
                mesh: Some(dir.join("base.obj")),
                bind: BindSource::Weights(dir.join("default_weights.mhw")),
                ..RigOptions::default()
            },
        )
        .expect("rig");
        rig_matches_cpu(&mut r, &rig, mesh);
        let (v, t, _) = r.pass().mesh_size();
        let bytes = r.pass().skin_cache_bytes();
        println!(
            "{mesh}: {v} vertices, {t} triangles: skin cache {bytes} bytes a frame slot, {:.1} \
             bytes per vertex",
            bytes as f64 / v as f64
        );
        assert_eq!(bytes, 12 * v as u64 + 8 * t as u64);
        assert!(bytes <= 32 * v as u64, "at most 32 bytes a vertex");
    }
    finish(r);
}

#[test]
fn compute_skinning_is_refused_where_it_cannot_draw() {
    let mut r = renderer(Skinning::Compute, NormalMode::Geometry, 1);
    let (vertices, indices) = arm_mesh();
    r.upload_mesh(&vertices, &indices, 2).expect("upload");
    // A wrong joint count changes nothing and says so.
    let e = r
        .render_frame(
            &arm_pose(10.0)[..1],
            &Camera::frame_box(Vec3::NEG_ONE, Vec3::ONE, Vec3::Y, 1.0),
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("1 joint matrices"), "{e}");
    // Eight influences need as many second sets as vertices.
    let blended = vec![
        vkskin::mesh::blend::BlendVertex::new(
            Vec3::ZERO,
            &vkskin::mesh::bind::VertexWeights::rigid(0)
        )
        .expect("vertex");
        vertices.len()
    ];
    let e = r
        .upload_blend8(&blended, &[], &[Mat4::IDENTITY; 2])
        .unwrap_err()
        .to_string();
    assert!(e.contains("second influence sets"), "{e}");
    // The other paths' pass has no skin cache, and record_skinning is a no-op there.
    finish(r);
    let mut g = renderer(Skinning::Gpu, NormalMode::Geometry, 1);
    assert_eq!(g.pass().skin_cache_bytes(), 0);
    g.upload_mesh(&vertices, &indices, 2).expect("upload");
    let e = g
        .upload_blend8(
            &blended,
            &vec![Default::default(); vertices.len()],
            &[Mat4::IDENTITY; 2],
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("compute path only"), "{e}");
    finish(g);
}

/// Every influence of hm08's weight file, per vertex, on `rig`'s joints (what the binding cut
/// to four).
fn all_influences(rig: &Rig, mhw: &std::path::Path) -> Vec<Vec<(u32, f32)>> {
    let file = vkskin::mesh::bind::load_mhw(mhw).expect("weights");
    let mut influences = vec![Vec::new(); rig.vertices().len()];
    for (bone, list) in &file.weights {
        let Some(j) = rig.skeleton().find(bone) else {
            continue;
        };
        for &(v, w) in list {
            if w > 0.0 {
                influences[v as usize].push((j as u32, w));
            }
        }
    }
    influences
}

/// Eight influences on the compute path: the GPU's linear and dual quaternion blends of eight
/// equal the CPU's (`mesh::blend8`) ≤ 1e-4 of the size; and what keeping four (the vertex
/// path) and eight lose against every influence of the file, on the hm08 body.
#[test]
fn eight_influences_skin_as_the_cpu_and_lose_less_than_four() {
    use vkskin::mesh::blend::{linear_palette, skin_linear};
    use vkskin::mesh::blend8::{skin_dualquat8, skin_linear8, skin_linear_all, Influences8};
    use vkskin::mesh::dualquat::dualquat_palette;
    let Some(assets) = common::assets("eight influences on hm08") else {
        return;
    };
    let dir = assets.join("mesh/makehuman-hm08");
    let mhw = dir.join("default_weights.mhw");
    let mut r = renderer(Skinning::Compute, NormalMode::Geometry, 1);
    let mut lost = (0.0f32, 0.0f32);
    for bvh in [
        "makehuman-assets__fight02.bvh",
        "makehuman__face-poseunits.bvh",
    ] {
        let rig = Rig::load(
            &assets.join("bvh").join(bvh),
            &RigOptions {
                mesh: Some(dir.join("base.obj")),
                bind: BindSource::Weights(mhw.clone()),
                // The body as the README renders it: the helper geometry hidden.
                hide: vec!["helper-*".into(), "joint-*".into()],
                ..RigOptions::default()
            },
        )
        .expect("rig");
        let influences = all_influences(&rig, &mhw);
        // The body's vertices: those of its visible triangles.
        let mut shown = vec![false; influences.len()];
        for &i in rig.indices() {
            shown[i as usize] = true;
        }
        let body = || {
            influences
                .iter()
                .zip(&shown)
                .filter(|(_, &s)| s)
                .map(|(l, _)| l)
        };
        let most = body().map(Vec::len).max().unwrap_or(0);
        let over_four = body().filter(|l| l.len() > 4).count();
        let over_eight = body().filter(|l| l.len() > 8).count();
        let four = rig.blend_vertices(BlendMode::Linear).expect("u16 joints");
        let kept = rig.binding().weights.as_ref().expect("weights");
        let (first, second): (Vec<_>, Vec<_>) = influences
            .iter()
            .zip(kept)
            .zip(&four)
            .map(|((list, k), v)| {
                Influences8::from_influences(list)
                    .unwrap_or_else(|| Influences8::from_four(k))
                    .pack(v.position())
                    .expect("u16 joints")
            })
            .unzip();
        println!(
            "{bvh}: {} body vertices, up to {most} influences; {over_four} have more than 4, \
             {over_eight} more than 8",
            body().count()
        );
        assert!(
            most > 8 && over_four > 0,
            "hm08 has more than four influences"
        );
        r.upload_mesh(rig.vertices(), rig.indices(), rig.joint_count())
            .expect("upload");
        r.upload_blend8(&first, &second, rig.joint_from_bind())
            .expect("eight influences");
        let size = rig.mesh().size();
        let positions: Vec<Vec3> = four.iter().map(|v| v.position()).collect();
        let d = rig.clip().duration();
        let mut world = Vec::new();
        for t in [0.0, d * 0.25, d * 0.5, d] {
            rig.palette_at_time(t, Wrap::Clamp, &mut world);
            let linear = linear_palette(&world, rig.joint_from_bind());
            for mode in [BlendMode::Linear, BlendMode::DualQuat] {
                r.set_blend(mode).expect("blend");
                let cap = r.capture(&world).expect("capture");
                let cpu = match mode {
                    BlendMode::DualQuat => {
                        skin_dualquat8(&first, &second, &dualquat_palette(&linear))
                    }
                    _ => skin_linear8(&first, &second, &linear),
                };
                let (p, n) = worst(&cap, rig.indices(), &cpu);
                assert!(
                    p <= 1e-4 * size,
                    "{bvh} {} t={t}: eight influences {p} apart (size {size})",
                    mode.name()
                );
                assert!(n <= 1e-4, "{bvh} {} t={t}: normals {n} apart", mode.name());
            }
            // What four and eight lose against every influence (linear blending).
            let fallback = &rig.binding().vertex_joint;
            let all = skin_linear_all(&positions, &influences, fallback, &linear);
            let with_four = skin_linear(&four, &linear);
            let with_eight = skin_linear8(&first, &second, &linear);
            let far = |a: &[Vec3]| {
                a.iter()
                    .zip(&all)
                    .zip(&shown)
                    .filter(|(_, &s)| s)
                    .map(|((p, q), _)| (*p - *q).length())
                    .fold(0.0f32, f32::max)
            };
            let (e4, e8) = (far(&with_four), far(&with_eight));
            println!(
                "{bvh} t={t:.2}: max distance from all influences: four {e4:.4} ({:.2e} of the \
                 size {size:.2}), eight {e8:.4} ({:.2e})",
                e4 / size,
                e8 / size
            );
            assert!(e8 <= e4, "eight lose no more than four");
            lost = (lost.0.max(e4), lost.1.max(e8));
        }
    }
    println!(
        "hm08 worst: four {:.4}, eight {:.4} (mesh units)",
        lost.0, lost.1
    );
    assert!(
        lost.0 > 0.0 && lost.1 < lost.0,
        "four lose something, eight less"
    );
    finish(r);
}

/// `render --skinning compute` draws the demo's picture as `--skinning gpu` does (under
/// validation, no warning), and an unknown value is one line naming the choices.
#[test]
fn render_takes_skinning_compute() {
    use std::process::Command;
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("gpu_compute-cli");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let walk = format!("{}/examples/walk.bvh", env!("CARGO_MANIFEST_DIR"));
    let run = |skinning: &str| {
        let png = dir.join(format!("walk-{skinning}.png"));
        let out = Command::new(env!("CARGO_BIN_EXE_vkskin"))
            .args(["render", &walk, "--frame", "20", "--size", "320x180"])
            .args(["--skinning", skinning, "-o"])
            .arg(&png)
            .env("VKSKIN_VALIDATION", "1")
            .env("VKSKIN_LOG", "warn")
            .output()
            .expect("run vkskin");
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        (out.status.code(), err, png)
    };
    // The CLI's default is shadows on: both pictures have the figure's shadow.
    let (code, err, gpu) = run("gpu");
    assert_eq!(code, Some(0), "{err}");
    let (code, err, compute) = run("compute");
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("WARN") && !err.contains("rror"), "{err}");
    let a = image::open(&gpu).expect("png").to_rgba8();
    let b = image::open(&compute).expect("png").to_rgba8();
    let mean = assert_same_picture(&a, &b, "cli-compute");
    assert!(mean <= 0.1, "mean {mean}");
    let (code, err, _) = run("compute-shader");
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("expected gpu, compute or cpu") && err.trim().lines().count() <= 2,
        "{err}"
    );
}

/// `set_passes(N)` (`bench --passes N`): with shadows, pass 2 is the shadow map and passes 3
/// to N are depth-only draws into it, so the picture is the one of pass 1 (and the map's own)
/// and the frame has N − 2 more draws; without shadows the extra passes are depth-rejected
/// redraws of the picture. On both skinning paths.
#[test]
fn extra_passes_are_depth_only_draws_into_the_shadow_map() {
    let rig = demo_rig();
    let t = rig.clip().duration() * 0.4;
    for skinning in [Skinning::Gpu, Skinning::Compute] {
        for shadows in [true, false] {
            let mut r = renderer_with(skinning, NormalMode::Geometry, 1, shadows);
            let (camera, palette) = upload(&mut r, &rig, t, true);
            let draws = |r: &mut Renderer, passes: u32| {
                r.set_passes(passes);
                let img = r.render_frame(&palette, &camera).expect("render");
                (img, r.stats().last.expect("a frame").draw_calls)
            };
            let (one, d1) = draws(&mut r, 1);
            let (five, d5) = draws(&mut r, 5);
            let what = format!("{skinning:?} shadows {shadows}");
            assert!(one == five, "{what}: the extra passes changed the picture");
            // With shadows: the map's draw (pass 2) in both, three more in five passes.
            let extra = if shadows { 3 } else { 4 };
            assert_eq!(d5, d1 + extra, "{what}: draws of 1 and 5 passes");
            finish(r);
        }
    }
}
