//! The skinned bounds ([`Rig::skinned_box`]: per-joint boxes posed by the palette alone) on
//! real data: at every frame of every shared clip (the mannequin built for it), and of the
//! shared meshes with their weights (MakeHuman's hm08 and mh2bot, the Godot man), in rigid,
//! linear and dual quaternion skinning, the box holds every CPU-skinned vertex.
//!
//! How much larger than the exact box of those vertices it is gets printed per clip and mode
//! (`cargo test --release --test skinned_bounds -- --nocapture`): "larger" is the volume ratio
//! − 1 (the box's volume over the exact box's, less one), with the per-axis extent ratios (and
//! their mean) beside it. Issue 18 asks for at most 15 % on average, and the limits below are
//! that in every mode. Measured: rigid 0–14 % per clip (the joints' polytopes turned inside a
//! box); linear and dual quaternions 0–4 % (each combination of influences cut by its weights
//! into pieces, each piece bounded through the corners of the simplex of its weights: see
//! `SkinBounds::world_box`). Also: hm08 with its eight influences (the compute path), and
//! poses no clip has (a half turn of every other joint, every joint turned its own random way).
//! Skipped, visibly, without the shared assets.

mod common;

use std::time::{Duration, Instant};

use glam::{Mat4, Vec3};
use vkskin::mesh::blend::{skin_linear_into, BlendMode};
use vkskin::mesh::blend8::{skin_dualquat8, skin_linear8};
use vkskin::mesh::cpu_skin::skin_into;
use vkskin::mesh::dualquat::{skin_dualquat_into, DualQuat};
use vkskin::rig::{Rig, RigOptions};

/// The average over-size a clip's boxes may have (volume ratio − 1), per mode: issue 18's 15 %
/// in every mode (see the module's comment for what they measure).
fn mean_oversize(mode: BlendMode) -> f64 {
    match mode {
        BlendMode::Rigid | BlendMode::Linear | BlendMode::DualQuat => 0.15,
    }
}

/// What one clip and mode measured.
#[derive(Default)]
struct Measured {
    frames: usize,
    /// Sum and largest of the volume ratio − 1.
    sum: f64,
    max: f64,
    /// Sum of the per-axis extent ratios.
    axes: [f64; 3],
    box_time: Duration,
    skin_time: Duration,
    /// Each frame's time for the box and for skinning (their medians are printed: the machine
    /// the tests run on is shared, and a mean takes every interruption in).
    box_times: Vec<Duration>,
    skin_times: Vec<Duration>,
}

/// The median of `times`, in µs.
fn median_us(times: &mut [Duration]) -> f64 {
    times.sort();
    times
        .get(times.len() / 2)
        .map_or(0.0, |t| t.as_secs_f64() * 1e6)
}

/// Every frame of `rig`'s clip in `mode`: the box holds every skinned vertex; the over-size
/// of each frame is added up. Frames are split over two threads.
fn measure(rig: &Rig, name: &str, mode: BlendMode) -> Measured {
    // The vertices a drawn triangle uses (`--hide` keeps the others, unused).
    let drawn = &common::drawn(rig);
    let frames = rig.clip().frame_count().max(1);
    let blend = rig.blend_vertices(mode).expect("blended vertices");
    let threads = 2;
    let parts: Vec<Measured> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let blend = &blend;
                scope.spawn(move || {
                    let mut m = Measured::default();
                    let (mut palette, mut linear) = (Vec::new(), Vec::new());
                    let mut dq: Vec<DualQuat> = Vec::new();
                    let mut points = Vec::new();
                    for f in (t..frames).step_by(threads) {
                        rig.palette_at_frame(f, &mut palette);
                        let start = Instant::now();
                        let (lo, hi) = rig.skinned_box(&palette, mode).expect("a box");
                        let took = start.elapsed();
                        m.box_time += took;
                        m.box_times.push(took);
                        let start = Instant::now();
                        match mode {
                            BlendMode::Rigid => skin_into(rig.vertices(), &palette, &mut points),
                            BlendMode::Linear => {
                                rig.linear_palette(&palette, &mut linear);
                                skin_linear_into(blend, &linear, &mut points);
                            }
                            BlendMode::DualQuat => {
                                rig.dualquat_palette(&palette, &mut dq);
                                skin_dualquat_into(blend, &dq, &mut points);
                            }
                        }
                        let took = start.elapsed();
                        m.skin_time += took;
                        m.skin_times.push(took);
                        let mut exact =
                            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
                        for (v, p) in points.iter().enumerate().filter(|(v, _)| drawn[*v]) {
                            assert!(
                                p.cmpge(lo).all() && p.cmple(hi).all(),
                                "{name} {} frame {f}: vertex {v} at {p} outside the box \
                                 {lo}..{hi}",
                                mode.name()
                            );
                            exact.0 = exact.0.min(*p);
                            exact.1 = exact.1.max(*p);
                        }
                        let (size, exact_size) =
                            ((hi - lo).as_dvec3(), (exact.1 - exact.0).as_dvec3());
                        // A flat figure (no extent on an axis) has no volume: its ratio is that
                        // of the other two axes.
                        let ratio: Vec<f64> = (0..3)
                            .map(|k| size[k] / exact_size[k].max(1e-9 * size.max_element()))
                            .collect();
                        let over = ratio.iter().product::<f64>() - 1.0;
                        m.sum += over;
                        m.max = m.max.max(over);
                        for (axis, r) in m.axes.iter_mut().zip(&ratio) {
                            *axis += r;
                        }
                        m.frames += 1;
                    }
                    m
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("thread"))
            .collect()
    });
    let mut all = Measured::default();
    for p in parts {
        all.frames += p.frames;
        all.sum += p.sum;
        all.max = all.max.max(p.max);
        for (axis, r) in all.axes.iter_mut().zip(&p.axes) {
            *axis += r;
        }
        all.box_time += p.box_time;
        all.skin_time += p.skin_time;
        all.box_times.extend(p.box_times);
        all.skin_times.extend(p.skin_times);
    }
    all
}

/// Measures `rig` in every mode, prints a row each and checks the mean over-size.
fn check(rig: &Rig, name: &str) {
    let bounds = rig.skin_bounds();
    for mode in BlendMode::ALL {
        let mut m = measure(rig, name, mode);
        let n = m.frames as f64;
        let mean = m.sum / n;
        println!(
            "{name:<44} {:<8} {:>5} frames, {:>6} vertices, {:>3} joints, {:>4} sets, {:>4} pieces: \
             volume +{:>5.1} % mean, +{:>5.1} % max; extent x{:.3} mean (x{:.3} y{:.3} z{:.3}); \
             box {:>6.1} µs, skin {:>8.1} µs a frame (medians {:>6.1} and {:>8.1})",
            mode.name(),
            m.frames,
            rig.vertices().len(),
            rig.joint_count(),
            bounds.influence_sets(),
            bounds.pieces(),
            mean * 100.0,
            m.max * 100.0,
            m.axes.iter().sum::<f64>() / (3.0 * n),
            m.axes[0] / n,
            m.axes[1] / n,
            m.axes[2] / n,
            m.box_time.as_secs_f64() * 1e6 / n,
            m.skin_time.as_secs_f64() * 1e6 / n,
            median_us(&mut m.box_times),
            median_us(&mut m.skin_times),
        );
        assert!(
            mean <= mean_oversize(mode),
            "{name} {}: the box is {:.1} % larger than the exact box on average",
            mode.name(),
            mean * 100.0
        );
    }
}

#[test]
fn the_box_holds_the_mannequin_at_every_frame_of_every_shared_clip() {
    let Some(assets) = common::assets("the skinned bounds of the shared clips") else {
        return;
    };
    for path in common::asset_bvhs(&assets) {
        let rig = Rig::load(&path, &RigOptions::default()).expect("rig");
        assert!(
            rig.has_blend_weights(),
            "the mannequin carries smooth weights"
        );
        check(&rig, &format!("mannequin + {}", common::file_name(&path)));
    }
}

#[test]
fn the_box_holds_the_weighted_shared_meshes_at_every_frame() {
    let Some(assets) = common::assets("the skinned bounds of the weighted shared meshes") else {
        return;
    };
    let weighted = |dir: &str| common::weighted_mesh(&assets, dir);
    for (bvh, mesh) in [
        ("makehuman-assets__fight02.bvh", "makehuman-hm08"),
        ("makehuman__face-poseunits.bvh", "makehuman-hm08"),
        ("mh2bot__idle1.bvh", "makehuman2-mh2bot"),
        ("mh2bot__greetings.bvh", "makehuman2-mh2bot"),
    ] {
        let rig = Rig::load(&assets.join("bvh").join(bvh), &weighted(mesh)).expect("rig");
        assert!(rig.has_blend_weights(), "{mesh} has blended weights");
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
    assert!(rig.has_blend_weights(), "the Godot man has blended weights");
    check(&rig, "godot + pybvh__cmu_12_01_walk.bvh");
}

/// The palette of a pose none of the clips has: every joint turned a half turn about its own
/// bone, and the bind pose's matrices, both held by the box in every mode (the margin's case
/// where two influences are a hemisphere apart).
#[test]
fn a_half_turn_of_every_joint_is_held() {
    let Some(assets) = common::assets("the skinned bounds under a half turn") else {
        return;
    };
    let rig = Rig::load(
        &assets.join("bvh/mh2bot__idle1.bvh"),
        &common::weighted_mesh(&assets, "makehuman2-mh2bot"),
    )
    .expect("rig");
    let drawn = common::drawn(&rig);
    let rest = rig.rest_palette().to_vec();
    let twisted = half_turn(&rest);
    for palette in [&rest, &twisted] {
        for mode in BlendMode::ALL {
            let (lo, hi) = rig.skinned_box(palette, mode).expect("a box");
            let points = rig.skin_on_cpu_as(mode, palette).expect("skinned");
            for (v, p) in points.iter().enumerate().filter(|(v, _)| drawn[*v]) {
                assert!(
                    p.cmpge(lo).all() && p.cmple(hi).all(),
                    "{} vertex {v} at {p} outside {lo}..{hi}",
                    mode.name()
                );
            }
        }
    }
}

/// The compute path's eight influences (hm08's weights give a vertex up to 12; the rig keeps
/// eight beside the vertex path's four): the rig's box holds the mesh skinned with eight
/// (`skin_linear8`, `skin_dualquat8`, what `skin.comp` does) and with four, at every frame of
/// two clips and in the half-turn pose, in both blended modes.
#[test]
fn the_box_holds_hm08_skinned_with_eight_influences() {
    let Some(assets) = common::assets("the skinned bounds of eight influences") else {
        return;
    };
    let options = RigOptions {
        hide: vec!["helper-*".into(), "joint-*".into()],
        ..common::weighted_mesh(&assets, "makehuman-hm08")
    };
    for bvh in [
        "makehuman-assets__fight02.bvh",
        "makehuman__face-poseunits.bvh",
    ] {
        let rig = Rig::load(&assets.join("bvh").join(bvh), &options).expect("rig");
        assert!(rig.has_eight_influences(), "hm08 has more than four");
        let drawn = common::drawn(&rig);
        let mut palettes: Vec<Vec<Mat4>> = (0..rig.clip().frame_count().max(1))
            .map(|f| {
                let mut palette = Vec::new();
                rig.palette_at_frame(f, &mut palette);
                palette
            })
            .collect();
        palettes.push(half_turn(rig.rest_palette()));
        for mode in [BlendMode::Linear, BlendMode::DualQuat] {
            let (first, second) = rig
                .blend8_vertices(mode)
                .expect("packs")
                .expect("eight influences");
            let (mut sum, mut most) = (0.0f64, 0.0f64);
            for (f, palette) in palettes.iter().enumerate() {
                let (lo, hi) = rig.skinned_box(palette, mode).expect("a box");
                let mut linear = Vec::new();
                rig.linear_palette(palette, &mut linear);
                let eight = match mode {
                    BlendMode::Linear => skin_linear8(&first, &second, &linear),
                    _ => {
                        let mut dq = Vec::new();
                        rig.dualquat_palette(palette, &mut dq);
                        skin_dualquat8(&first, &second, &dq)
                    }
                };
                let four = rig.skin_on_cpu_as(mode, palette).expect("skinned");
                let mut exact = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
                for (which, points) in [("eight", &eight), ("four", &four)] {
                    for (v, p) in points.iter().enumerate().filter(|(v, _)| drawn[*v]) {
                        assert!(
                            p.cmpge(lo).all() && p.cmple(hi).all(),
                            "{bvh} {} frame {f}: vertex {v} skinned with {which} at {p} \
                             outside {lo}..{hi}",
                            mode.name()
                        );
                        if which == "eight" {
                            exact = (exact.0.min(*p), exact.1.max(*p));
                        }
                    }
                }
                let over = ((hi - lo) / (exact.1 - exact.0)).as_dvec3();
                let over = over.x * over.y * over.z - 1.0;
                sum += over;
                most = most.max(over);
            }
            println!(
                "hm08 eight + {bvh:<36} {:<8} {:>4} poses (the half turn last): volume over the \
                 eight's exact box +{:>5.1} % mean, +{:>5.1} % max",
                mode.name(),
                palettes.len(),
                sum / palettes.len() as f64 * 100.0,
                most * 100.0
            );
        }
    }
}

/// Every other joint of `rest` twisted a half turn about its own local Y (the bone, in
/// MakeHuman's rigs), so that neighbours are a half turn apart.
fn half_turn(rest: &[Mat4]) -> Vec<Mat4> {
    rest.iter()
        .enumerate()
        .map(|(j, m)| {
            if j % 2 == 1 {
                *m * Mat4::from_rotation_y(std::f32::consts::PI)
            } else {
                *m
            }
        })
        .collect()
}

/// Poses no clip has: every joint of the rest pose turned by its own random rotation (up to a
/// full turn, about a random axis), so that neighbours are turned apart anywhere up to a half
/// turn and beyond (the dual quaternions' fallback included), on the mannequin, on mh2bot and on
/// hm08 with its eight influences: every vertex inside in every mode, with four and with eight.
#[test]
fn random_far_poses_are_held() {
    let Some(assets) = common::assets("the skinned bounds in random far poses") else {
        return;
    };
    let weighted = |dir: &str, hide: bool| RigOptions {
        hide: if hide {
            vec!["helper-*".into(), "joint-*".into()]
        } else {
            Vec::new()
        },
        ..common::weighted_mesh(&assets, dir)
    };
    let rigs = [
        Rig::load(
            &assets.join("bvh/pybvh__cmu_12_01_walk.bvh"),
            &RigOptions::default(),
        )
        .expect("the mannequin"),
        Rig::load(
            &assets.join("bvh/mh2bot__idle1.bvh"),
            &weighted("makehuman2-mh2bot", false),
        )
        .expect("mh2bot"),
        Rig::load(
            &assets.join("bvh/makehuman-assets__fight02.bvh"),
            &weighted("makehuman-hm08", true),
        )
        .expect("hm08"),
    ];
    let mut k = 2024u32;
    let mut next = move || {
        k = k.wrapping_mul(1664525).wrapping_add(1013904223);
        (k >> 8) as f32 / (1u32 << 24) as f32
    };
    for rig in &rigs {
        let drawn = common::drawn(rig);
        for pose in 0..12 {
            // The later poses turn less, the first ones anything up to a full turn.
            let most = std::f32::consts::TAU / (1.0 + pose as f32 * 0.5);
            let palette: Vec<Mat4> = rig
                .rest_palette()
                .iter()
                .map(|m| {
                    let axis = (Vec3::new(next(), next(), next()) - 0.5).normalize_or(Vec3::Y);
                    *m * Mat4::from_axis_angle(axis, next() * most)
                })
                .collect();
            let mut linear = Vec::new();
            rig.linear_palette(&palette, &mut linear);
            let mut dq = Vec::new();
            rig.dualquat_palette(&palette, &mut dq);
            for mode in BlendMode::ALL {
                let (lo, hi) = rig.skinned_box(&palette, mode).expect("a box");
                let mut sets = vec![("four", rig.skin_on_cpu_as(mode, &palette).expect("skinned"))];
                if mode != BlendMode::Rigid {
                    if let Some((first, second)) = rig.blend8_vertices(mode).expect("packs") {
                        sets.push((
                            "eight",
                            match mode {
                                BlendMode::Linear => skin_linear8(&first, &second, &linear),
                                _ => skin_dualquat8(&first, &second, &dq),
                            },
                        ));
                    }
                }
                for (which, points) in &sets {
                    for (v, p) in points.iter().enumerate().filter(|(v, _)| drawn[*v]) {
                        assert!(
                            p.cmpge(lo).all() && p.cmple(hi).all(),
                            "{} pose {pose} {}: vertex {v} skinned with {which} at {p} outside \
                             {lo}..{hi}",
                            rig.mesh_name(),
                            mode.name()
                        );
                    }
                }
            }
        }
    }
}

/// Hidden groups do not widen the box: `--hide` drops their triangles and keeps their vertices,
/// and the box (and so the ground under the figure and the camera's framing) holds the drawn
/// ones alone. hm08's clothing helpers reach below its feet (in fight02, 6-9 % of the figure's
/// height): with them in the box the ground lay that far under the soles, and the figure
/// floated.
#[test]
fn hidden_groups_do_not_widen_the_box() {
    let Some(assets) = common::assets("the skinned bounds of a mesh with hidden groups") else {
        return;
    };
    let options = RigOptions {
        hide: vec!["helper-*".into(), "joint-*".into()],
        ..common::weighted_mesh(&assets, "makehuman-hm08")
    };
    let bvh = assets.join("bvh/makehuman-assets__fight02.bvh");
    let rig = Rig::load(&bvh, &options).expect("rig");
    let drawn = common::drawn(&rig);
    assert!(drawn.iter().any(|d| !d), "some vertices are hidden");
    let mut palette = Vec::new();
    let mut lowest_hidden_below = 0.0f32;
    for f in (0..rig.clip().frame_count()).step_by(25) {
        rig.palette_at_frame(f, &mut palette);
        for mode in BlendMode::ALL {
            let (lo, hi) = rig.skinned_box(&palette, mode).expect("a box");
            let points = rig.skin_on_cpu_as(mode, &palette).expect("skinned");
            let low = |keep: bool| {
                points
                    .iter()
                    .zip(&drawn)
                    .filter(|(_, &d)| d || !keep)
                    .map(|(p, _)| p.y)
                    .fold(f32::INFINITY, f32::min)
            };
            let (drawn_low, all_low) = (low(true), low(false));
            let height = hi.y - lo.y;
            // The box's own slack (a posed polytope: up to a few per cent), not the hidden
            // vertices' reach (below).
            assert!(
                lo.y >= drawn_low - 0.03 * height,
                "{} frame {f}: the box's floor {} is {:.1} % of the height under the lowest \
                 drawn vertex {drawn_low}",
                mode.name(),
                lo.y,
                (drawn_low - lo.y) / height * 100.0
            );
            lowest_hidden_below = lowest_hidden_below.max((drawn_low - all_low) / height);
        }
    }
    println!(
        "the hidden vertices reach {:.1} % of the height lower",
        lowest_hidden_below * 100.0
    );
    assert!(
        lowest_hidden_below > 0.04,
        "the hidden helpers reach below the feet (what the test is about)"
    );
}
