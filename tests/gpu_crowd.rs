//! The crowd on the GPU (`gpu::crowd`, `shaders/crowd.vert`, `shaders/cull.comp`) against the
//! CPU (`vkskin::crowd`): each member's captured vertices against the CPU pose of its clip at
//! its time (between baked frames), placed, skinned on the CPU in the same mode — within 1e-3 of
//! the figure's height, on both paths (baked and palettes) and in every blend mode; the culling
//! counts against a CPU frustum test; and the per-frame bytes of the baked path against the
//! joint count. Runs on lavapipe under validation (synchronization validation too, see
//! `vkskin::gpu::context`); any validation message or logged warning fails.

mod common;

use std::sync::atomic::Ordering;

use glam::{Vec3, Vec4};
use vkskin::anim::{bvh, demo::walk_bvh, Clip, TranslationMode};
use vkskin::crowd::{CrowdOptions, CrowdRig, INSTANCE_BYTES};
use vkskin::gpu::camera::Camera;
use vkskin::gpu::crowd::{upload_crowd, write_crowd, CrowdPath, CrowdScratch};
use vkskin::gpu::testing::CountingLogger;
use vkskin::gpu::{NormalMode, Renderer, RendererOptions};
use vkskin::mesh::blend::BlendMode;
use vkskin::rig::{Rig, RigOptions, UP};

fn renderer(normals: NormalMode, width: u32, height: u32) -> Renderer {
    let r = Renderer::new(&RendererOptions {
        validation: true,
        width,
        height,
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

fn finish(r: Renderer, log: &CountingLogger) {
    let messages = r.validation_messages();
    r.destroy();
    assert_eq!(messages.load(Ordering::SeqCst), 0, "validation messages");
    assert_eq!(log.warnings(), 0, "warnings logged (see stderr)");
}

fn demo_clip() -> Clip {
    let bvh = bvh::parse(walk_bvh(2).as_bytes(), "walk.bvh").expect("the demo walk parses");
    Clip::new(bvh, TranslationMode::Auto)
}

fn options(detail: usize) -> RigOptions {
    RigOptions {
        detail,
        ..RigOptions::default()
    }
}

fn scene(rig: Rig, more: Vec<Clip>, count: usize, mode: BlendMode, lod: bool) -> CrowdRig {
    let more = more
        .into_iter()
        .enumerate()
        .map(|(i, c)| (format!("clip {}", i + 1), c))
        .collect();
    let detail = 2_000;
    CrowdRig::new(
        rig,
        more,
        &options(detail),
        &CrowdOptions {
            count,
            spread: None,
            seed: 11,
        },
        lod,
        mode,
        CrowdPath::Baked,
    )
    .expect("a crowd")
}

/// The GPU's vertices of every member against the CPU pose of its clip at its time, skinned on
/// the CPU in the scene's mode; returns the worst distance over the figure's height.
fn worst_against_cpu(r: &mut Renderer, s: &CrowdRig, path: CrowdPath, seconds: f64) -> f32 {
    let mode = s.baked.mode;
    let mut instances = Vec::new();
    s.crowd.instances_at(seconds, &mut instances);
    let mut palettes = Vec::new();
    let mut one = Vec::new();
    s.palettes_at(seconds, &mut palettes, &mut one);
    let camera = Camera::frame_box(Vec3::splat(-1.0), Vec3::splat(1.0), UP, 1.0);
    let captured = r
        .crowd_capture(
            &instances,
            (path == CrowdPath::Palettes).then_some(&palettes[..]),
            &camera,
        )
        .expect("capture");
    let rig = s.rig();
    let (a, b) = rig.box_at(rig.rest_palette()).expect("a box");
    let height = b.y - a.y;
    let joints = rig.joint_count();
    let mut worst = 0f32;
    for (m, got) in captured.iter().enumerate() {
        let want = rig
            .skin_on_cpu_as(mode, &palettes[m * joints..(m + 1) * joints])
            .expect("CPU skinning");
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(&want) {
            let d = (*g - *w).length();
            assert!(!d.is_nan(), "member {m}: NaN");
            worst = worst.max(d / height);
        }
    }
    worst
}

/// Every mode, both paths, both normal paths: each member's vertices as the CPU poses them, at
/// times between baked frames, across a loop's seam and after several loops.
#[test]
fn every_member_poses_on_the_gpu_as_its_cpu_pose_in_every_mode_and_path() {
    let log = CountingLogger::install();
    let clip = demo_clip();
    for normals in [NormalMode::Geometry, NormalMode::Derivatives] {
        let mut r = renderer(normals, 64, 64);
        for mode in [BlendMode::Rigid, BlendMode::Linear, BlendMode::DualQuat] {
            let rig = Rig::from_clip(clip.clone(), "walk.bvh", &options(2_000)).expect("rig");
            let s = scene(rig, Vec::new(), 5, mode, false);
            for path in [CrowdPath::Baked, CrowdPath::Palettes] {
                upload_crowd(&mut r, &s, path).expect("upload");
                for seconds in [0.0, 0.013, 0.4567, 1.0 + 1.0 / 240.0, 7.77] {
                    let w = worst_against_cpu(&mut r, &s, path, seconds);
                    assert!(
                        w < 1e-3,
                        "{normals:?} {mode:?} {path:?} at {seconds} s: {w} of the height"
                    );
                }
            }
        }
        finish(r, log);
    }
}

/// A crowd of two clips: the member playing the second clip poses as that clip does.
#[test]
fn members_play_their_own_clips() {
    let log = CountingLogger::install();
    let clip = demo_clip();
    // The second clip: the same walk, slowed and shifted, so it differs frame by frame.
    let mut other = clip.clone();
    other.motion.frame_time *= 1.7;
    let rig = Rig::from_clip(clip, "walk.bvh", &options(2_000)).expect("rig");
    let s = scene(rig, vec![other], 12, BlendMode::Linear, false);
    let clips_used: std::collections::BTreeSet<usize> =
        s.crowd.members().iter().map(|m| m.clip).collect();
    assert_eq!(clips_used.len(), 2, "both clips are played");
    let mut r = renderer(NormalMode::Geometry, 64, 64);
    upload_crowd(&mut r, &s, CrowdPath::Baked).expect("upload");
    for seconds in [0.3, 2.345] {
        let w = worst_against_cpu(&mut r, &s, CrowdPath::Baked, seconds);
        assert!(w < 1e-3, "at {seconds}: {w}");
    }
    finish(r, log);
}

/// The culling pass draws exactly the members whose spheres meet the view, and the baked path
/// writes 32 bytes a member per frame; the palettes path writes a palette per member on top.
#[test]
fn culling_counts_match_the_cpu_and_baked_bytes_do_not_grow_with_joints() {
    let log = CountingLogger::install();
    let clip = demo_clip();
    let rig = Rig::from_clip(clip, "walk.bvh", &options(2_000)).expect("rig");
    let joints = rig.joint_count();
    let s = scene(rig, Vec::new(), 200, BlendMode::Rigid, true);
    assert!(s.levels.len() >= 2, "the mannequin has levels of detail");
    let (width, height) = (96, 64);
    let mut r = renderer(NormalMode::Geometry, width, height);
    // A camera framing part of the crowd: a box a quarter of its size, in one corner.
    let (lo, hi) = s.box_over(&[0.0]);
    let part = lo + (hi - lo) * 0.3;
    let camera = Camera::frame_box(lo, Vec3::new(part.x, hi.y, part.z), UP, 1.5);
    for path in [CrowdPath::Baked, CrowdPath::Palettes] {
        upload_crowd(&mut r, &s, path).expect("upload");
        let mut scratch = CrowdScratch::default();
        let seconds = 0.25;
        let frame = r
            .crowd_frame(
                |pass, slot| write_crowd(pass, slot, &s, seconds, &mut scratch),
                &camera,
                false,
                None,
            )
            .expect("a frame");
        assert!(frame.is_none());
        let done = r.finish().expect("finish");
        let stats = done[0].stats;
        let counts = stats.crowd.expect("crowd counts");
        let per_member = match path {
            CrowdPath::Baked => INSTANCE_BYTES,
            CrowdPath::Palettes => INSTANCE_BYTES + joints as u64 * 64,
        };
        assert_eq!(stats.bytes_written, 200 * per_member, "{path:?}");
        // The CPU's frustum test of the same spheres.
        let clip_from_world = camera.clip_from_world();
        let rows = clip_from_world.transpose();
        let planes = [
            rows.w_axis + rows.x_axis,
            rows.w_axis - rows.x_axis,
            rows.w_axis + rows.y_axis,
            rows.w_axis - rows.y_axis,
            rows.z_axis,
            rows.w_axis - rows.z_axis,
        ];
        let mut inside = 0;
        let mut near_a_plane = 0;
        for i in 0..s.crowd.len() {
            let p = s.crowd.placement(i, seconds);
            let sp = s.baked.sphere(p.clip, p.clip_seconds as f32);
            let c = p.rotation * Vec3::new(sp[0], sp[1], sp[2]) + p.offset;
            let dist = |pl: &Vec4| (pl.truncate().dot(c) + pl.w) / pl.truncate().length();
            let out = planes.iter().any(|pl| dist(pl) < -sp[3]);
            if planes
                .iter()
                .any(|pl| (dist(pl) + sp[3]).abs() < 1e-3 * sp[3])
            {
                near_a_plane += 1;
            }
            inside += usize::from(!out);
        }
        assert!(
            inside > 0 && inside < 200,
            "the camera sees part of the crowd: {inside}"
        );
        let drawn = counts.total_drawn() as usize;
        assert!(
            drawn.abs_diff(inside) <= near_a_plane,
            "{path:?}: GPU drew {drawn}, the CPU test says {inside}"
        );
        assert_eq!(drawn + counts.culled as usize, 200);
        // Culling off: everybody drawn.
        r.crowd_mut().expect("crowd").culling = false;
        r.crowd_frame(
            |pass, slot| write_crowd(pass, slot, &s, seconds, &mut scratch),
            &camera,
            false,
            None,
        )
        .expect("a frame");
        let done = r.finish().expect("finish");
        let counts = done[0].stats.crowd.expect("counts");
        assert_eq!((counts.total_drawn(), counts.culled), (200, 0));
    }
    finish(r, log);
}

/// Every asset clip, on the mannequin: each member's GPU pose at times between capture frames
/// against the CPU pose, within 1e-3 of the figure's height, rigid and dual quaternion, baked.
#[test]
fn every_asset_clip_poses_its_crowd_as_the_cpu_does() {
    let Some(assets) = common::assets("the GPU crowd on every asset clip") else {
        return;
    };
    let log = CountingLogger::install();
    let mut r = renderer(NormalMode::Geometry, 64, 64);
    for path in common::asset_bvhs(&assets) {
        let name = path.display().to_string();
        for mode in [BlendMode::Rigid, BlendMode::DualQuat] {
            let rig = Rig::load(&path, &options(2_000)).expect("rig");
            let duration = rig.clip().duration();
            let s = scene(rig, Vec::new(), 3, mode, false);
            upload_crowd(&mut r, &s, CrowdPath::Baked).expect("upload");
            for seconds in [0.0123, duration * 0.37 + 0.001, duration * 1.61] {
                let w = worst_against_cpu(&mut r, &s, CrowdPath::Baked, seconds);
                assert!(
                    w < 1e-3,
                    "{name} {mode:?} at {seconds} s: {w} of the height"
                );
            }
        }
    }
    finish(r, log);
}

/// A chain of `joints` joints, 10 frames of a slow bend: a skeleton of any size.
fn chain_bvh(joints: usize) -> String {
    let mut h = String::from(
        "HIERARCHY\nROOT j0\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition \
        Yposition Zposition Zrotation Xrotation Yrotation\n",
    );
    for j in 1..joints {
        h += &format!("JOINT j{j}\n{{\n OFFSET 0 4 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n");
    }
    h += "End Site\n{\n OFFSET 0 4 0\n}\n";
    for _ in 0..joints {
        h += "}\n";
    }
    h += "MOTION\nFrames: 10\nFrame Time: 0.1\n";
    for f in 0..10 {
        let mut row = vec!["0".to_string(), "0".to_string(), "0".to_string()];
        for _ in 0..joints {
            row.extend([format!("{}", f as f32 * 0.5), "0".into(), "0".into()]);
        }
        h += &row.join(" ");
        h += "\n";
    }
    h
}

/// The baked path's bytes per frame do not grow with the joint count: 32 a member for a
/// 12-joint and a 60-joint skeleton alike, while the palettes path writes 12 and 60 matrices.
#[test]
fn baked_bytes_per_frame_do_not_grow_with_the_joint_count() {
    let log = CountingLogger::install();
    let mut r = renderer(NormalMode::Geometry, 64, 64);
    let camera = Camera::frame_box(Vec3::splat(-50.0), Vec3::splat(50.0), UP, 1.0);
    let mut written = Vec::new();
    for joints in [12, 60] {
        let text = chain_bvh(joints);
        let bvh = bvh::parse(text.as_bytes(), "chain.bvh").expect("the chain parses");
        let clip = Clip::new(bvh, TranslationMode::Auto);
        assert_eq!(clip.skeleton.len(), joints);
        let rig = Rig::from_clip(clip, "chain.bvh", &options(2_000)).expect("rig");
        let s = scene(rig, Vec::new(), 10, BlendMode::Rigid, true);
        for path in [CrowdPath::Baked, CrowdPath::Palettes] {
            upload_crowd(&mut r, &s, path).expect("upload");
            let mut scratch = CrowdScratch::default();
            r.crowd_frame(
                |pass, slot| write_crowd(pass, slot, &s, 0.35, &mut scratch),
                &camera,
                false,
                None,
            )
            .expect("a frame");
            let done = r.finish().expect("finish");
            written.push((joints, path, done[0].stats.bytes_written));
        }
    }
    assert_eq!(
        written,
        vec![
            (12, CrowdPath::Baked, 10 * 32),
            (12, CrowdPath::Palettes, 10 * (32 + 12 * 64)),
            (60, CrowdPath::Baked, 10 * 32),
            (60, CrowdPath::Palettes, 10 * (32 + 60 * 64)),
        ]
    );
    finish(r, log);
}

/// A member just outside the picture whose shadow falls into it casts that shadow: the culling
/// keeps it for the shadow map (its sphere swept along the light meets the view) though the
/// camera's lists leave it out. Before, the shadow pass drew the camera's lists, and the shadow
/// of a member beside the picture was missing from it.
#[test]
fn a_member_outside_the_picture_casts_its_shadow_into_it() {
    let log = CountingLogger::install();
    let rig = Rig::from_clip(demo_clip(), "walk.bvh", &options(2_000)).expect("rig");
    let s = scene(rig, Vec::new(), 1, BlendMode::Rigid, false);
    let seconds = 0.25;
    let (lo, hi) = s.box_over(&[seconds]);
    let ground = vkskin::gpu::Ground::under_box(lo, hi, UP);
    // The member's CPU vertices and where each one's shadow lands on the ground, along the key
    // light (the same for every framing: it turns with the camera, whose angles are fixed).
    let mut palettes = Vec::new();
    let mut one = Vec::new();
    s.palettes_at(seconds, &mut palettes, &mut one);
    let rig = s.rig();
    let vertices = rig.skin_on_cpu(&palettes);
    let key = Camera::frame_box(lo, hi, UP, 1.5).key_light;
    assert!(key.y > 0.3, "the key light is above: {key}");
    let feet = Vec3::new((lo.x + hi.x) * 0.5, ground.height, (lo.z + hi.z) * 0.5);
    let tip = vertices
        .iter()
        .map(|v| *v - key * ((v.y - ground.height) / key.y))
        .max_by(|a, b| (*a - feet).length().total_cmp(&(*b - feet).length()))
        .expect("vertices");
    // A picture of the ground round the shadow's tip (the head's shadow), the member beside it.
    let height = hi.y - lo.y;
    let half = Vec3::new(0.2 * height, 0.0, 0.2 * height);
    let camera = Camera::frame_box(tip - half, tip + half + UP * 0.05 * height, UP, 1.5);
    // The member is outside the view: the CPU's frustum test of its sphere.
    let p = s.crowd.placement(0, seconds);
    let sp = s.baked.sphere(p.clip, p.clip_seconds as f32);
    let c = p.rotation * Vec3::new(sp[0], sp[1], sp[2]) + p.offset;
    let rows = camera.clip_from_world().transpose();
    let planes = [
        rows.w_axis + rows.x_axis,
        rows.w_axis - rows.x_axis,
        rows.w_axis + rows.y_axis,
        rows.w_axis - rows.y_axis,
        rows.z_axis,
        rows.w_axis - rows.z_axis,
    ];
    let out_by = planes
        .iter()
        .map(|pl| -(pl.truncate().dot(c) + pl.w) / pl.truncate().length() - sp[3])
        .fold(f32::NEG_INFINITY, f32::max);
    assert!(
        out_by > 0.0,
        "the member's sphere is in the view ({out_by}): the test frames the wrong place"
    );
    // The same picture with shadows and without.
    let picture = |shadows: bool| {
        let mut r = Renderer::new(&RendererOptions {
            validation: true,
            width: 96,
            height: 64,
            msaa: 1,
            normals: Some(NormalMode::Geometry),
            shadows,
            ..RendererOptions::default()
        })
        .expect("a Vulkan device (run scripts/deps.sh)");
        assert_eq!(r.shadows(), shadows, "{:?}", r.shadows_off_reason());
        r.set_ground(Some(&ground)).expect("ground");
        r.set_shadow_casters(lo, hi);
        upload_crowd(&mut r, &s, CrowdPath::Baked).expect("upload");
        let mut scratch = CrowdScratch::default();
        r.crowd_frame(
            |pass, slot| write_crowd(pass, slot, &s, seconds, &mut scratch),
            &camera,
            true,
            None,
        )
        .expect("a frame");
        let done = r.finish().expect("finish");
        let counts = done[0].stats.crowd.expect("crowd counts");
        let image = done[0].image.clone().expect("the picture");
        finish(r, log);
        (image, counts)
    };
    let (off, counts_off) = picture(false);
    assert_eq!(
        (
            counts_off.total_drawn(),
            counts_off.culled,
            counts_off.shadow_only
        ),
        (0, 1, 0),
        "without shadows the member is culled"
    );
    let (on, counts_on) = picture(true);
    // Its shadow darkens the ground in the picture.
    let darker = on
        .pixels()
        .zip(off.pixels())
        .filter(|(a, b)| (0..3).all(|k| b[k] as i32 - a[k] as i32 > 20))
        .count();
    let n = (on.width() * on.height()) as usize;
    assert!(
        darker * 50 > n,
        "the shadow of the member beside the picture darkens only {darker} of {n} pixels"
    );
    assert_eq!(
        (
            counts_on.total_drawn(),
            counts_on.culled,
            counts_on.shadow_only
        ),
        (0, 1, 1),
        "with shadows it is culled from the picture and kept for the map"
    );
}
