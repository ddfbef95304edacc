//! The camera framing holds the figure (issue 18): on every shared clip (the mannequin built
//! for it) and on the weighted shared meshes, in rigid, linear and dual quaternion skinning,
//! every CPU-skinned vertex
//!
//! - lies inside the box the camera frames for its pose ([`Rig::figure_box`]) and inside the
//!   whole clip's box ([`Rig::bounds`], the fixed camera's and the ground's), and
//! - projects inside the picture of every camera `vkskin render` makes (`gpu::clip::cameras`):
//!   one picture of a frame, the whole path fixed, and a clip's camera, which follows a
//!   travelling figure (the CMU walk) and is smoothed over half a second.
//!
//! The framing used to be the support points' box ([`Rig::box_at`]), an estimate from
//! *inside*: its misses are printed beside (`cargo test --release --test framing --
//! --nocapture`): blended vertices fall outside it by a few per cent of the figure's height,
//! where the box that holds them is what the camera frames now. Skipped, visibly, without the
//! shared assets.

mod common;

use glam::{Mat4, Vec3};
use vkskin::anim::Wrap;
use vkskin::gpu::camera::{Camera, MARGIN};
use vkskin::gpu::clip::{cameras, CameraRule};
use vkskin::mesh::blend::{skin_linear_into, BlendMode, BlendVertex};
use vkskin::mesh::cpu_skin::skin_into;
use vkskin::mesh::dualquat::{skin_dualquat_into, DualQuat};
use vkskin::rig::{Rig, RigOptions};

/// The goldens' and `render`'s clip size: 16:9.
const ASPECT: f32 = 16.0 / 9.0;
/// Pictures per second of the clip cameras (`render`'s default), and the smoothing `render`
/// gives them: half a second either side.
const FPS: f64 = 30.0;
const SMOOTHING: usize = 15;

/// Skins `rig` at `palette` in `mode` on the CPU, into `out`: the vertices a drawn triangle
/// uses (`--hide` keeps the others, unused, and nothing frames them).
struct Skinner<'a> {
    rig: &'a Rig,
    drawn: Vec<bool>,
    blend: Vec<BlendVertex>,
    linear: Vec<Mat4>,
    dq: Vec<DualQuat>,
}

impl Skinner<'_> {
    fn skin(&mut self, mode: BlendMode, palette: &[Mat4], out: &mut Vec<Vec3>) {
        match mode {
            BlendMode::Rigid => skin_into(self.rig.vertices(), palette, out),
            BlendMode::Linear => {
                self.rig.linear_palette(palette, &mut self.linear);
                skin_linear_into(&self.blend, &self.linear, out);
            }
            BlendMode::DualQuat => {
                self.rig.linear_palette(palette, &mut self.linear);
                self.rig.dualquat_palette(palette, &mut self.dq);
                skin_dualquat_into(&self.blend, &self.dq, out);
            }
        }
        let mut drawn = self.drawn.iter();
        out.retain(|_| *drawn.next().unwrap_or(&true));
    }
}

/// How far (the largest, in units of the figure's height) the points lie outside `lo..hi`.
fn outside(points: &[Vec3], lo: Vec3, hi: Vec3) -> f32 {
    points
        .iter()
        .map(|p| (lo - *p).max(*p - hi).max_element().max(0.0))
        .fold(0.0, f32::max)
}

/// The first point of `points` that projects outside `camera`'s picture (or behind it), the
/// picture shrunk to `keep` of its half-width and half-height about its centre.
fn off_picture(camera: &Camera, points: &[Vec3], keep: f32) -> Option<(usize, Vec3)> {
    let m = camera.clip_from_world();
    points.iter().enumerate().find_map(|(i, p)| {
        let c = m * p.extend(1.0);
        let edge = c.w * keep;
        let inside =
            c.w > 0.0 && c.x.abs() <= edge && c.y.abs() <= edge && c.z >= 0.0 && c.z <= c.w;
        (!inside).then_some((i, *p))
    })
}

/// What `Camera::frame_box` keeps free: the box's corners project inside the picture less its
/// margin ([`MARGIN`] of the half-extent at the tightest edge), and so does everything inside
/// the box (a convex hull projects into the hull of its corners' projections). A hair more for
/// the rounding.
const FRAMED: f32 = (1.0 - MARGIN) * (1.0 + 1e-4);

/// Every check of the module's comment on `rig`, in every mode; returns the support points'
/// largest miss (figure heights) per mode, for the printout.
fn check(rig: &Rig, name: &str) -> [f32; 3] {
    let mut skinner = Skinner {
        rig,
        drawn: common::drawn(rig),
        blend: rig
            .blend_vertices(BlendMode::Linear)
            .expect("blended vertices"),
        linear: Vec::new(),
        dq: Vec::new(),
    };
    let frames = rig.clip().frame_count().max(1);
    // At most about 150 frames a clip, spread over it (every frame of the short ones).
    let stride = frames.div_ceil(150).max(1);
    let (mut palette, mut points) = (Vec::new(), Vec::new());
    let mut misses = [0f32; 3];
    let mut old_in_margin = 0usize;
    let mut pictures_framed = 0usize;
    for (k, mode) in BlendMode::ALL.into_iter().enumerate() {
        let bounds = rig.bounds(&[mode]);
        let height = (bounds.figure_size.y).max(1e-6);
        let fixed = cameras(
            rig,
            mode,
            &[0.0],
            None,
            true,
            CameraRule {
                fixed: true,
                follow: false,
            },
            SMOOTHING,
            ASPECT,
        );
        for f in (0..frames).step_by(stride) {
            rig.palette_at_frame(f, &mut palette);
            skinner.skin(mode, &palette, &mut points);
            let (lo, hi) = rig.figure_box(&palette, &[mode]).expect("a box");
            let out = outside(&points, lo, hi);
            assert!(
                out == 0.0,
                "{name} {} frame {f}: a vertex {out} figure heights outside the framed box",
                mode.name()
            );
            let out = outside(&points, bounds.min, bounds.max);
            assert!(
                out == 0.0,
                "{name} {} frame {f}: a vertex {out} figure heights outside the clip's box",
                mode.name()
            );
            if let Some((a, b)) = rig.box_at(&palette) {
                misses[k] = misses[k].max(outside(&points, a, b) / height);
                // The old framing of this picture: a vertex in the margin it meant to keep.
                let old = Camera::frame_box(a, b, vkskin::rig::UP, ASPECT);
                old_in_margin += off_picture(&old, &points, FRAMED).is_some() as usize;
            }
            pictures_framed += 1;
            let one = cameras(
                rig,
                mode,
                &[0.0],
                Some(f),
                false,
                CameraRule::default(),
                SMOOTHING,
                ASPECT,
            );
            // The box framed holds the figure: nothing reaches into the margin left free.
            for (what, camera) in [("one picture", &one[0]), ("the fixed camera", &fixed[0])] {
                if let Some((v, p)) = off_picture(camera, &points, FRAMED) {
                    panic!(
                        "{name} {} frame {f}: vertex {v} at {p} reaches into {what}'s margin",
                        mode.name()
                    );
                }
            }
        }
        // A clip's pictures, by the rule `render --all` follows, and always following.
        let duration = rig.clip().duration();
        let pictures = ((duration * FPS).floor() as usize + 1).min(300);
        let times: Vec<f64> = (0..pictures).map(|i| i as f64 / FPS).collect();
        for follow in [false, true] {
            let rule = CameraRule {
                fixed: false,
                follow,
            };
            let clip_cameras = cameras(rig, mode, &times, None, true, rule, SMOOTHING, ASPECT);
            for (i, &t) in times.iter().enumerate() {
                rig.palette_at_time(t, Wrap::Clamp, &mut palette);
                skinner.skin(mode, &palette, &mut points);
                let camera = &clip_cameras[i.min(clip_cameras.len() - 1)];
                // Smoothed, the camera lags the figure's box a little: the picture holds it.
                if let Some((v, p)) = off_picture(camera, &points, 1.0) {
                    panic!(
                        "{name} {} picture {i} ({t:.3} s, follow {follow}): vertex {v} at {p} \
                         leaves the clip camera's picture",
                        mode.name()
                    );
                }
            }
        }
    }
    println!(
        "{name:<48} the support points' box (the old framing) misses by: rigid {:.4}, linear \
         {:.4}, dualquat {:.4} figure heights; its one-picture camera lets a vertex into the \
         margin in {old_in_margin} of {pictures_framed} pictures",
        misses[0], misses[1], misses[2]
    );
    misses
}

#[test]
fn the_camera_holds_the_mannequin_on_every_shared_clip() {
    let Some(assets) = common::assets("the framing of the shared clips") else {
        return;
    };
    let mut worst: f32 = 0.0;
    for path in common::asset_bvhs(&assets) {
        let rig = Rig::load(&path, &RigOptions::default()).expect("rig");
        let misses = check(&rig, &format!("mannequin + {}", common::file_name(&path)));
        worst = misses.into_iter().fold(worst, f32::max);
    }
    println!("the old framing's worst miss: {worst:.4} figure heights");
}

#[test]
fn the_camera_holds_the_weighted_shared_meshes() {
    let Some(assets) = common::assets("the framing of the weighted shared meshes") else {
        return;
    };
    let weighted = |dir: &str| common::weighted_mesh(&assets, dir);
    for (bvh, mesh) in [
        ("makehuman-assets__fight02.bvh", "makehuman-hm08"),
        ("mh2bot__greetings.bvh", "makehuman2-mh2bot"),
    ] {
        let rig = Rig::load(&assets.join("bvh").join(bvh), &weighted(mesh)).expect("rig");
        check(&rig, &format!("{mesh} + {bvh}"));
    }
    let godot = assets.join("mesh/godot-male-base-mesh/male_base_mesh.glb");
    let rig = Rig::load(
        &assets.join("bvh/pybvh__cmu_12_01_walk.bvh"),
        &RigOptions {
            mesh: Some(godot),
            ..RigOptions::default()
        },
    )
    .expect("the walk on the Godot man");
    check(&rig, "godot + pybvh__cmu_12_01_walk.bvh");
}
