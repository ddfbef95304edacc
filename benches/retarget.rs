//! The cost of retargeting, next to the walk it rides on (issue 15: "retargeting per joint per
//! frame in ns, next to the walk's; goal ≤ 2× the walk").
//!
//! `cargo bench --bench retarget` (add `-- --quick` for fewer runs). Figures go in
//! BENCHMARKS.md, "Retargeting".
//!
//! Per pair (a source clip onto a target skeleton) it times, each as the median of several runs
//! over many frames:
//! - (a) the walk: `Clip::world_at_frame`, every source joint's world matrix at a frame, in ns
//!   per *source* joint per frame (the figure `benches/anim.rs` prints);
//! - (b) the retarget step: `Retarget::pose`, the target's local transforms from the source's
//!   world matrices (computed beforehand, outside the timing), in ns per *target* joint per
//!   frame;
//! - (c) both, one after the other, as a player does each frame before it builds its palette;
//! - (d) for scale, the target's own walk (`pose::walk` of (b)'s locals): what turns them into
//!   the world matrices a palette is made of, the same for any clip on that target.
//!
//! and prints (b)/(a) per joint (the goal's ratio) and per frame, and (c)/(a) per frame (what
//! retargeting adds to a player's CPU frame).
//!
//! `-- --breakdown` times, instead, the steps of `Retarget::pose` one at a time (a Mat4 → Quat
//! conversion, a normalized product, the swing correction, the per-frame allocation), for
//! finding where its time goes.
//!
//! The pairs: the built-in demo walk onto an A-pose, renamed (Mixamo-style), re-proportioned
//! copy of its own skeleton built in memory (always), and, when the shared assets are there,
//! the CMU walk onto the Godot male base mesh (`character::load` of its .glb).

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use glam::{Mat4, Quat, Vec3};
use vkskin::anim::pose::{walk, LocalTransform};
use vkskin::anim::{bvh, demo, Clip, Skeleton, TranslationMode};
use vkskin::character::{bvh_skeleton, BindJoint};
use vkskin::retarget::{self, Retarget, RetargetOptions};

/// The shared real-data folder (tests/common's `assets`, which a bench cannot use): `$VKSKIN_ASSETS`,
/// else `$CARGO_MANIFEST_DIR/../shared/assets`; `None` when it has no `bvh/` folder.
fn assets() -> Option<PathBuf> {
    let dir = std::env::var_os("VKSKIN_ASSETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/assets"));
    if dir.join("bvh").is_dir() {
        Some(dir)
    } else {
        println!(
            "skipped the real pair: no shared assets at {} (set VKSKIN_ASSETS)",
            dir.display()
        );
        None
    }
}

/// The demo walk's skeleton, changed the ways real characters differ from a CMU clip: an
/// A-pose (each arm, from the upper arm down, turned 57° down about the shoulder, each on its
/// own side), other proportions (legs 20 % longer, arms 10 % shorter) and Mixamo's names
/// (`mixamorig:LeftArm`). In the BVH form a character's loaders give (`bvh_skeleton`).
fn apose_of(source: &Skeleton) -> Skeleton {
    let rest_world = source.rest_world();
    // Which chain each joint is in: the arm below `LeftArm`/`RightArm` (its offset turned and
    // shortened), the leg below `LeftUpLeg`/`RightUpLeg` (lengthened), or neither.
    #[derive(Clone, Copy, PartialEq)]
    enum Chain {
        None,
        Arm(f32),
        Leg,
    }
    let n = source.len();
    let mut chain = vec![Chain::None; n];
    for (i, j) in source.joints.iter().enumerate() {
        chain[i] = match j.parent.map(|p| (chain[p], source.joints[p].name.as_str())) {
            // The upper arm's own offset (shoulder → upper arm) stays: the arm turns about it.
            _ if j.name == "LeftArm" || j.name == "RightArm" => Chain::Arm(0.0),
            Some((Chain::Arm(_), _)) => {
                let side = if j.name.starts_with("Left") {
                    -1.0
                } else {
                    1.0
                };
                Chain::Arm(side)
            }
            Some((Chain::Leg, _) | (_, "LeftUpLeg" | "RightUpLeg")) => Chain::Leg,
            _ => Chain::None,
        };
    }
    let leg_gain = 0.2
        * source
            .find("LeftUpLeg")
            .and_then(|u| source.find("LeftFoot").map(|f| (u, f)))
            .map_or(0.0, |(u, f)| {
                rest_world[u].w_axis.y - rest_world[f].w_axis.y
            });
    let turned = |c: Chain, offset: Vec3| match c {
        // About the forward axis (Z): the character's left arm (+X) goes down on its left.
        Chain::Arm(side) if side != 0.0 => {
            Quat::from_rotation_z(side * 57f32.to_radians()) * offset * 0.9
        }
        Chain::Leg => offset * 1.2,
        _ => offset,
    };
    let mut joints: Vec<BindJoint> = Vec::with_capacity(n);
    for (i, j) in source.joints.iter().enumerate() {
        let position = match j.parent {
            Some(p) => joints[p].position + turned(chain[i], j.offset),
            // The hips rise with the longer legs, so the feet stay on the ground.
            None => j.offset + Vec3::Y * leg_gain,
        };
        joints.push(BindJoint {
            name: format!("mixamorig:{}", j.name),
            parent: j.parent,
            position,
        });
    }
    let tips: Vec<(usize, Vec3)> = source
        .end_sites
        .iter()
        .map(|e| {
            (
                e.parent,
                joints[e.parent].position + turned(chain[e.parent], e.offset),
            )
        })
        .collect();
    bvh_skeleton(&joints, &tips)
}

/// The median, the smallest and the largest of `runs` runs of `f`, each in seconds.
fn runs(n: usize, mut f: impl FnMut()) -> (f64, f64, f64) {
    let mut t: Vec<f64> = (0..n)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    (t[n / 2], t[0], t[n - 1])
}

fn pair(what: &str, clip: &Clip, target: &Skeleton, quick: bool) {
    let source_rest = clip.skeleton.rest_positions();
    let target_rest = target.rest_positions();
    let (rt, matching) = retarget::between(
        &clip.skeleton,
        &source_rest,
        "source",
        target,
        &target_rest,
        "target",
        &RetargetOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{what}: {e}"));
    let rt: Retarget = rt;
    let (js, jt, frames) = (clip.skeleton.len(), target.len(), clip.frame_count());
    // Enough frames per run that a run takes tens of milliseconds: the clip is played over and
    // over (the walk costs the same at every frame).
    let per_run = 40_000usize;
    let repeats = if quick { 5 } else { 11 };
    println!(
        "{what}: {js} source joints, {jt} target joints ({} mapped), {frames} frames; \
         {per_run} frames a run, median of {repeats} runs [fastest–slowest]",
        matching.pairs.len()
    );

    // The source's world matrices at every frame, for (b) alone.
    let source_world: Vec<Vec<Mat4>> = (0..frames)
        .map(|f| {
            let mut w = Vec::new();
            clip.world_at_frame(f, &mut w);
            w
        })
        .collect();

    let mut world = Vec::with_capacity(js);
    let mut locals: Vec<LocalTransform> = Vec::with_capacity(jt);
    let mut target_world = Vec::with_capacity(jt);
    let a = runs(repeats, || {
        for i in 0..per_run {
            clip.world_at_frame(i % frames, &mut world);
            black_box(&world);
        }
    });
    let b = runs(repeats, || {
        for i in 0..per_run {
            rt.pose(black_box(&source_world[i % frames]), &mut locals);
            black_box(&locals);
        }
    });
    let c = runs(repeats, || {
        for i in 0..per_run {
            clip.world_at_frame(i % frames, &mut world);
            rt.pose(&world, &mut locals);
            black_box(&locals);
        }
    });
    // (d): the locals of one frame walked over and over (the walk's cost hardly depends on
    // the pose).
    rt.pose(&source_world[frames / 2], &mut locals);
    let d = runs(repeats, || {
        for _ in 0..per_run {
            walk(
                target,
                black_box(&locals).iter().map(LocalTransform::matrix),
                &mut target_world,
            );
            black_box(&target_world);
        }
    });
    // `VKSKIN_RETARGET_DUMP=FILE`: every frame's target joint positions, one line per frame,
    // appended to FILE; for checking that a faster `pose` still gives the same poses (compare
    // the files of two builds).
    if let Some(file) = std::env::var_os("VKSKIN_RETARGET_DUMP") {
        use std::io::Write;
        let mut text = String::new();
        for w in &source_world {
            rt.pose(w, &mut locals);
            walk(
                target,
                locals.iter().map(LocalTransform::matrix),
                &mut target_world,
            );
            for m in &target_world {
                let p = m.w_axis;
                text += &format!("{} {} {} ", p.x, p.y, p.z);
            }
            text += "\n";
        }
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&file)
            .and_then(|mut f| f.write_all(text.as_bytes()))
            .expect("write the dump");
    }
    let ns = |t: f64| t * 1e9 / per_run as f64; // per frame
    let show = |name: &str, (m, lo, hi): (f64, f64, f64), joints: usize, whose: &str| {
        println!(
            "  {name:<34} {:7.1} ns per {whose} joint per frame [{:.1}–{:.1}]  {:8.0} ns per frame",
            ns(m) / joints as f64,
            ns(lo) / joints as f64,
            ns(hi) / joints as f64,
            ns(m)
        );
    };
    show("(a) walk (world_at_frame)", a, js, "source");
    show("(b) retarget step (Retarget::pose)", b, jt, "target");
    show("(c) (a) then (b), one frame", c, jt, "target");
    show("(d) the target's walk of (b)", d, jt, "target");
    let per_joint = |t: (f64, f64, f64), j: usize| t.0 / j as f64;
    println!(
        "  (b)/(a) per joint {:.2}x (goal <= 2x); per frame {:.2}x; (a+b)/(a) per frame {:.2}x \
         (summed), {:.2}x (measured together as (c))",
        per_joint(b, jt) / per_joint(a, js),
        b.0 / a.0,
        (a.0 + b.0) / a.0,
        c.0 / a.0
    );
}

/// What `Retarget::pose`'s steps cost one at a time, on the demo walk's own world matrices and
/// local rotations (every joint of every frame), in ns per call: the evidence for
/// BENCHMARKS.md's "why". The calls are independent (each result goes to its own slot), so a
/// figure is the step's throughput cost; inside `pose` each joint runs its steps one after the
/// other, so the latencies of their square roots and divisions add up on top.
fn breakdown(clip: &Clip, quick: bool) {
    let frames = clip.frame_count();
    let n = clip.skeleton.len();
    let mut mats: Vec<Mat4> = Vec::with_capacity(frames * n);
    let mut w = Vec::new();
    for f in 0..frames {
        clip.world_at_frame(f, &mut w);
        mats.extend_from_slice(&w);
    }
    // The same frames' local rotations, for world rotations as products of quaternions.
    let locals: Vec<Quat> = (0..frames)
        .flat_map(|f| (0..n).map(move |j| (f, j)))
        .map(|(f, j)| clip.local(j, f).rotation)
        .collect();
    let parents: Vec<Option<usize>> = clip.skeleton.joints.iter().map(|j| j.parent).collect();
    let repeats = if quick { 5 } else { 11 };
    let passes = 200;
    let calls = passes * mats.len();
    let g = Quat::from_rotation_y(0.3);
    let s = Quat::from_rotation_z(0.2);
    let rot = |m: &Mat4| Quat::from_mat3(&glam::Mat3::from_mat4(*m));
    let mut out = vec![Quat::IDENTITY; mats.len()];
    println!(
        "pose's steps one at a time ({} matrices of the demo walk, {calls} calls a run, median of {repeats}):",
        mats.len()
    );
    let mut step = |name: &str, f: &dyn Fn(usize) -> Quat| {
        let t = runs(repeats, || {
            for _ in 0..passes {
                for (k, o) in out.iter_mut().enumerate() {
                    *o = f(k);
                }
                black_box(&out);
            }
        });
        println!("  {name:<72} {:6.1} ns", t.0 * 1e9 / calls as f64);
    };
    step("Mat4 -> Quat: Quat::from_mat3(&Mat3::from_mat4(m))", &|k| {
        rot(&mats[k])
    });
    step("  the same + normalize (pose's `rot`)", &|k| {
        rot(&mats[k]).normalize()
    });
    step("Quat::normalize", &|k| locals[k].normalize());
    step("quaternion product", &|k| locals[k] * g);
    step(
        "G * W * G^-1 * S_b + normalize (pose's mapped joint)",
        &|k| (g * locals[k] * g.conjugate() * s).normalize(),
    );
    step(
        "  the same with G^-1 * S_b precomputed, no normalize",
        &|k| g * locals[k] * s,
    );
    let have_want = |k: usize| {
        let m = &mats[k];
        (
            locals[k] * m.x_axis.truncate(),
            m.w_axis.truncate() - mats[k / n * n].w_axis.truncate() + Vec3::Y,
        )
    };
    step(
        "correction: 2 Vec3 normalize + from_rotation_arc + product + normalize",
        &|k| {
            let (have, want) = have_want(k);
            (Quat::from_rotation_arc(have.normalize(), want.normalize()) * locals[k]).normalize()
        },
    );
    step(
        "  the same as (a x b, |a||b| + a.b) normalized once, then the product",
        &|k| {
            let (have, want) = have_want(k);
            let c = have.cross(want);
            let w = (have.length_squared() * want.length_squared()).sqrt() + have.dot(want);
            Quat::from_xyzw(c.x, c.y, c.z, w).normalize() * locals[k]
        },
    );
    step("  only the vectors of the correction (have, want)", &|k| {
        let (have, want) = have_want(k);
        Quat::from_xyzw(have.x, have.y, want.x, want.y)
    });
    // The world rotations of a whole frame, as pose gets them (converted from the walk's
    // matrices) and as the walk could hand them over (products of the local quaternions, the
    // parent's first: a dependent chain down each limb).
    let mut wq = vec![Quat::IDENTITY; n];
    let t_prod = runs(repeats, || {
        for _ in 0..passes {
            for f in 0..frames {
                for j in 0..n {
                    let p = parents[j].map_or(Quat::IDENTITY, |p| wq[p]);
                    wq[j] = p * locals[f * n + j];
                }
                black_box(&wq);
            }
        }
    });
    let t_conv = runs(repeats, || {
        for _ in 0..passes {
            for f in 0..frames {
                for j in 0..n {
                    wq[j] = rot(&mats[f * n + j]).normalize();
                }
                black_box(&wq);
            }
        }
    });
    println!(
        "  {:<72} {:6.1} ns",
        "a frame's world rotations, per joint: from the matrices (pose's way)",
        t_conv.0 * 1e9 / calls as f64
    );
    println!(
        "  {:<72} {:6.1} ns",
        "  as products of the local quaternions down the tree (the walk's way)",
        t_prod.0 * 1e9 / calls as f64
    );
    let t_alloc = runs(repeats, || {
        for _ in 0..passes * frames {
            let v: Vec<Quat> = Vec::with_capacity(black_box(n));
            black_box(&v);
        }
    });
    println!(
        "  {:<72} {:6.1} ns per frame",
        format!("Vec::<Quat>::with_capacity({n}) and its drop (pose's world_rot)"),
        t_alloc.0 * 1e9 / (passes * frames) as f64
    );
}

fn main() {
    // `cargo bench` passes `--bench`; only `--quick` and `--breakdown` are read.
    let quick = std::env::args().any(|a| a == "--quick");
    let walk_clip = Clip::new(
        bvh::parse(demo::walk_bvh(2).as_bytes(), "demo walk").expect("the demo walk parses"),
        TranslationMode::Auto,
    );
    let apose = apose_of(&walk_clip.skeleton);
    pair(
        "demo walk -> its A-pose, Mixamo-named, re-proportioned copy",
        &walk_clip,
        &apose,
        quick,
    );
    if std::env::args().any(|a| a == "--breakdown") {
        breakdown(&walk_clip, quick);
        return;
    }
    if let Some(a) = assets() {
        let cmu = a.join("bvh/pybvh__cmu_12_01_walk.bvh");
        let godot = a.join("mesh/godot-male-base-mesh/male_base_mesh.glb");
        match (
            bvh::load(&cmu),
            vkskin::character::load(&godot, &Default::default()),
        ) {
            (Ok(b), Ok(c)) => pair(
                "CMU 12_01 walk -> Godot male base mesh",
                &Clip::new(b, TranslationMode::Auto),
                &c.skeleton,
                quick,
            ),
            (b, c) => println!(
                "skipped the real pair: {}",
                b.err()
                    .map(|e| e.to_string())
                    .or(c.err().map(|e| e.to_string()))
                    .unwrap_or_default()
            ),
        }
    }
}
