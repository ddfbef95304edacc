//! The blended modes on the GPU: what `blend.vert` computes (captured by transform feedback of
//! the geometry stage, or from the vertex stage on the derivative path) against the CPU
//! references of `mesh::blend` and `mesh::dualquat`, for rigid, linear and dual quaternion
//! skinning: on the twisted tube of tests/mesh_blend.rs, and on every real mesh and weight pair
//! in the shared assets (MakeHuman's hm08 with `fight02.bvh` and `face-poseunits.bvh`, mh2bot
//! with `idle1.bvh`, and the mannequin with its own smooth weights on every asset BVH).
//! Positions agree to 1e-4 of the mesh's size. Runs on lavapipe under validation; any
//! validation message or logged warning fails.

mod common;

use std::path::PathBuf;
use std::sync::atomic::Ordering;

use glam::{Mat4, Vec3};
use vkskin::anim::Wrap;
use vkskin::gpu::testing::CountingLogger;
use vkskin::gpu::{NormalMode, Renderer, RendererOptions};
use vkskin::mesh::bind::BindSource;
use vkskin::mesh::blend::{joint_from_bind, prepare_blend, BlendMode};
use vkskin::mesh::cpu_skin::prepare;
use vkskin::mesh::tube::Arm;
use vkskin::rig::{Rig, RigOptions};

fn renderer(normals: NormalMode) -> Renderer {
    let r = Renderer::new(&RendererOptions {
        validation: true,
        width: 64,
        height: 64,
        msaa: 1,
        normals: Some(normals),
        ..RendererOptions::default()
    })
    .expect("a Vulkan device (run scripts/deps.sh)");
    assert!(
        r.validation_active(),
        "VK_LAYER_KHRONOS_validation must be installed for tests"
    );
    r
}

/// The largest distance between a captured corner and the CPU's position of its vertex.
fn worst(captured: &[[f32; 3]], indices: &[u32], cpu: &[Vec3]) -> f32 {
    assert_eq!(captured.len(), indices.len());
    captured
        .iter()
        .zip(indices)
        .map(|(g, &i)| (Vec3::from(*g) - cpu[i as usize]).length())
        .fold(0.0, |a: f32, d| if d.is_nan() { d } else { a.max(d) })
}

fn finish(r: Renderer, log: &CountingLogger) {
    let messages = r.validation_messages();
    r.destroy();
    assert_eq!(messages.load(Ordering::SeqCst), 0, "validation messages");
    assert_eq!(log.warnings(), 0, "warnings logged (see stderr)");
}

/// The tube of tests/mesh_blend.rs, twisted and bent, in every mode on both normal paths: the
/// GPU poses it as the CPU reference does (so the candy wrapper the CPU measures is what the
/// GPU draws).
#[test]
fn the_twisted_tube_poses_on_the_gpu_as_on_the_cpu_in_every_mode() {
    let log = CountingLogger::install();
    let arm = Arm::new(1.0, 0.2, 0.3, 41, 16);
    let rest = arm.skeleton.rest_world();
    let strongest: Vec<u32> = arm.weights.iter().map(|w| w.strongest()).collect();
    let rigid = prepare(&arm.mesh, &strongest, &rest);
    let blended = prepare_blend(&arm.mesh.positions, &arm.weights).expect("two joints");
    let indices: Vec<u32> = arm.mesh.triangles.iter().flatten().copied().collect();
    let size = arm.mesh.size();
    for normals in [NormalMode::Geometry, NormalMode::Derivatives] {
        let mut r = renderer(normals);
        r.upload_mesh(&rigid, &indices, 2).expect("upload");
        r.upload_blend(&blended, &joint_from_bind(&rest))
            .expect("upload the blended vertices");
        for mode in BlendMode::ALL {
            r.set_blend(mode).expect("blend mode");
            for (twist, bend) in [(0.0f32, 0.0f32), (90.0, 0.0), (180.0, 0.0), (30.0, 90.0)] {
                let world = arm.pose(twist.to_radians(), bend.to_radians());
                let cap = r.capture(&world).expect("capture");
                let cpu = arm.skin(mode, &world);
                let d = worst(&cap.positions, &indices, &cpu);
                assert!(
                    d <= 1e-4 * size,
                    "{normals:?} {} twist {twist}° bend {bend}°: {d} apart",
                    mode.name()
                );
            }
        }
        finish(r, log);
    }
}

/// A pass refuses what would draw nonsense: a blended mode before its vertices, vertices whose
/// joints pass the skeleton or whose weights do not sum to 1, and a palette written for one
/// mode drawn in another (matrices read as dual quaternions).
#[test]
fn the_pass_refuses_blended_drawing_it_cannot_do() {
    let log = CountingLogger::install();
    let arm = Arm::new(1.0, 0.2, 0.3, 9, 8);
    let rest = arm.skeleton.rest_world();
    let strongest: Vec<u32> = arm.weights.iter().map(|w| w.strongest()).collect();
    let rigid = prepare(&arm.mesh, &strongest, &rest);
    let blended = prepare_blend(&arm.mesh.positions, &arm.weights).expect("two joints");
    let indices: Vec<u32> = arm.mesh.triangles.iter().flatten().copied().collect();
    let mut r = renderer(NormalMode::Geometry);
    r.upload_mesh(&rigid, &indices, 2).expect("upload");
    let e = r.set_blend(BlendMode::Linear).unwrap_err().to_string();
    assert!(e.contains("upload_blend"), "{e}");
    let mut bad_joint = blended.clone();
    bad_joint[3].joints[1] = 2;
    let e = r
        .upload_blend(&bad_joint, &joint_from_bind(&rest))
        .unwrap_err()
        .to_string();
    assert!(e.contains("vertex 3") && e.contains("2 joints"), "{e}");
    let mut bad_weight = blended.clone();
    bad_weight[5].weights = [40000, 0, 0, 0];
    let e = r
        .upload_blend(&bad_weight, &joint_from_bind(&rest))
        .unwrap_err()
        .to_string();
    assert!(e.contains("vertex 5"), "{e}");
    let mut weakest_first = blended.clone();
    weakest_first[6].weights = [0, 65535, 0, 0];
    let e = r
        .upload_blend(&weakest_first, &joint_from_bind(&rest))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("vertex 6") && e.contains("strongest first"),
        "{e}"
    );
    let e = r
        .upload_blend(&blended[1..], &joint_from_bind(&rest))
        .unwrap_err()
        .to_string();
    assert!(e.contains("blended vertices"), "{e}");
    r.upload_blend(&blended, &joint_from_bind(&rest))
        .expect("upload");
    // A rigid frame, then a dual quaternion one: each writes its own palette.
    r.set_blend(BlendMode::Rigid).expect("rigid");
    let camera = vkskin::gpu::Camera::frame_box(Vec3::NEG_ONE, Vec3::ONE * 2.0, Vec3::Y, 1.0);
    r.render_frame(&arm.pose(0.5, 0.0), &camera)
        .expect("a rigid frame");
    r.set_blend(BlendMode::DualQuat).expect("dualquat");
    assert_eq!(r.stats().palette_bytes, 2 * 32, "half a matrix per joint");
    r.render_frame(&arm.pose(0.5, 0.0), &camera)
        .expect("a dual quaternion frame");
    assert_eq!(r.stats().last.expect("a frame").bytes_written, 2 * 32);
    finish(r, log);
}

/// A real character bound by `options`, or `None` (with a skip notice) without the assets.
fn real_rig(bvh: &str, options: impl FnOnce(&std::path::Path) -> RigOptions) -> Option<Rig> {
    let assets = common::assets("the blended GPU capture on real meshes")?;
    let rig = Rig::load(&assets.join("bvh").join(bvh), &options(&assets)).expect("rig");
    Some(rig)
}

fn weighted(mesh_dir: &str) -> impl FnOnce(&std::path::Path) -> RigOptions + '_ {
    move |assets| {
        let dir: PathBuf = assets.join("mesh").join(mesh_dir);
        RigOptions {
            mesh: Some(dir.join("base.obj")),
            bind: BindSource::Weights(dir.join("default_weights.mhw")),
            ..RigOptions::default()
        }
    }
}

/// Captures `rig` at `times` (seconds) in every mode and compares with the CPU reference.
fn rig_matches_cpu(r: &mut Renderer, rig: &Rig, name: &str, times: &[f64]) {
    r.upload_mesh(rig.vertices(), rig.indices(), rig.joint_count())
        .expect("upload");
    let blended = rig.blend_vertices(BlendMode::Linear).expect("u16 joints");
    r.upload_blend(&blended, rig.joint_from_bind())
        .expect("upload the blended vertices");
    let size = rig.mesh().size();
    let mut palette: Vec<Mat4> = Vec::new();
    for mode in BlendMode::ALL {
        r.set_blend(mode).expect("blend mode");
        for &t in times {
            rig.palette_at_time(t, Wrap::Clamp, &mut palette);
            let cap = r.capture(&palette).expect("capture");
            let cpu = rig.skin_on_cpu_as(mode, &palette).expect("CPU reference");
            let d = worst(&cap.positions, rig.indices(), &cpu);
            println!(
                "{name} {} t={t:.2}: {:.2e} of the mesh size",
                mode.name(),
                d / size
            );
            assert!(
                d <= 1e-4 * size,
                "{name} {} at {t} s: GPU and CPU {d} apart (mesh size {size})",
                mode.name()
            );
        }
    }
}

#[test]
fn makehuman_bodies_with_their_weights_pose_on_the_gpu_as_on_the_cpu() {
    let log = CountingLogger::install();
    let pairs = [
        ("makehuman-assets__fight02.bvh", "makehuman-hm08"),
        ("makehuman__face-poseunits.bvh", "makehuman-hm08"),
        ("mh2bot__idle1.bvh", "makehuman2-mh2bot"),
        ("mh2bot__greetings.bvh", "makehuman2-mh2bot"),
    ];
    let mut r = None;
    for (bvh, mesh) in pairs {
        let Some(rig) = real_rig(bvh, weighted(mesh)) else {
            return;
        };
        assert!(rig.has_blend_weights(), "{mesh} has blended weights");
        let d = rig.clip().duration();
        let r = r.get_or_insert_with(|| renderer(NormalMode::Geometry));
        rig_matches_cpu(r, &rig, &format!("{mesh} + {bvh}"), &[0.0, d * 0.37, d]);
    }
    if let Some(r) = r {
        finish(r, log);
    }
}

#[test]
fn the_mannequin_with_its_own_weights_poses_on_the_gpu_as_on_the_cpu_on_every_clip() {
    let log = CountingLogger::install();
    let Some(assets) = common::assets("the blended GPU capture of the mannequin") else {
        return;
    };
    let mut geometry = renderer(NormalMode::Geometry);
    let mut derivatives = renderer(NormalMode::Derivatives);
    for (k, path) in common::asset_bvhs(&assets).iter().enumerate() {
        let options = RigOptions {
            detail: 4000,
            ..RigOptions::default()
        };
        let rig = Rig::load(path, &options).expect("rig");
        let name = path
            .file_name()
            .expect("name")
            .to_string_lossy()
            .to_string();
        assert!(
            rig.has_blend_weights(),
            "{name}: the mannequin carries smooth weights"
        );
        assert_eq!(rig.default_blend(), BlendMode::Rigid, "{name}");
        let d = rig.clip().duration();
        // Both normal paths capture differently (transform feedback, vertex-stage stores);
        // each meets every mode, the derivative path on every other clip to keep it short.
        rig_matches_cpu(&mut geometry, &rig, &name, &[d * 0.5]);
        if k % 2 == 0 {
            rig_matches_cpu(
                &mut derivatives,
                &rig,
                &format!("{name} (derivatives)"),
                &[d],
            );
        }
    }
    finish(geometry, log);
    finish(derivatives, log);
}

/// `--bind smooth`: bone-heat weights for a mesh that comes without any (mh2bot's OBJ, its
/// weight file unused), blended linearly by default, and posed on the GPU as on the CPU.
#[test]
fn bone_heat_weights_blend_by_default_and_pose_on_the_gpu_as_on_the_cpu() {
    let log = CountingLogger::install();
    let Some(rig) = real_rig("mh2bot__idle1.bvh", |assets| RigOptions {
        mesh: Some(assets.join("mesh/makehuman2-mh2bot/base.obj")),
        bind: BindSource::Smooth,
        ..RigOptions::default()
    }) else {
        return;
    };
    assert_eq!(rig.binding().source.name(), "smooth");
    assert!(rig.has_blend_weights(), "heat spreads across the joints");
    assert_eq!(rig.default_blend(), BlendMode::Linear);
    let mut r = renderer(NormalMode::Geometry);
    let d = rig.clip().duration();
    rig_matches_cpu(&mut r, &rig, "mh2bot, bone heat", &[d * 0.5]);
    finish(r, log);
}
