//! Several joints per vertex: MakeHuman weight files read into four influences, linear blend and
//! dual quaternion skinning against the rigid path, and the twist and bend the original article
//! warns about, measured on a tube around a two-bone arm.

mod common;

use std::collections::HashMap;

use glam::{Mat4, Vec3};
use vkskin::anim::{Clip, Skeleton, TranslationMode};
use vkskin::mesh::bind::{bind, nearest_segment, segments, Alignment, BindSource, Binding};
use vkskin::mesh::blend::{joint_from_bind, linear_palette, prepare_blend, skin_linear, BlendMode};
use vkskin::mesh::cpu_skin::{prepare, skin};
use vkskin::mesh::dualquat::{dualquat_palette, skin_dualquat, skin_transform_is_rigid, DualQuat};
use vkskin::mesh::tube::{slice_area, Arm};
use vkskin::mesh::{Mesh, VertexWeights};

fn rest(skeleton: &Skeleton, m: Mat4) -> Vec<Mat4> {
    skeleton.rest_world().iter().map(|w| m * *w).collect()
}

/// A real mesh, its BVH and its weight file, bound. `None` when the assets are absent.
struct Rig {
    mesh: Mesh,
    clip: Clip,
    mesh_from_bvh: Mat4,
    rest_world: Vec<Mat4>,
    binding: Binding,
    raw: vkskin::mesh::bind::WeightFile,
}

fn rig(mesh_dir: &str, bvh: &str) -> Option<Rig> {
    let assets = common::assets(&format!("{mesh_dir} with {bvh}"))?;
    let dir = assets.join("mesh").join(mesh_dir);
    let mesh = vkskin::mesh::obj::load(&dir.join("base.obj")).expect("base.obj");
    let clip = Clip::new(
        vkskin::anim::bvh::load(&assets.join("bvh").join(bvh)).expect("bvh"),
        TranslationMode::Auto,
    );
    let mesh_from_bvh = Alignment::default().mesh_from_bvh(&clip.skeleton, Some(&mesh));
    let rest_world = rest(&clip.skeleton, mesh_from_bvh);
    let weights = dir.join("default_weights.mhw");
    let binding = bind(
        &mesh,
        &clip.skeleton,
        &rest_world,
        &BindSource::Weights(weights.clone()),
    )
    .expect("bind");
    let raw = vkskin::mesh::bind::load_mhw(&weights).expect("mhw");
    Some(Rig {
        mesh,
        clip,
        mesh_from_bvh,
        rest_world,
        binding,
        raw,
    })
}

/// The binding's four influences checked against the weight file itself, by a second, plainer
/// computation: every influence of a vertex, sorted by (weight descending, joint index
/// ascending), the first four renormalised in f64.
fn check_weights_against_the_file(r: &Rig, name: &str) -> (usize, usize, usize) {
    let sk = &r.clip.skeleton;
    let n = r.mesh.positions.len();
    let mut all: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
    for (bone, list) in &r.raw.weights {
        if let Some(j) = sk.find(bone) {
            for &(v, w) in list {
                if w > 0.0 {
                    all[v as usize].push((j as u32, w as f64));
                }
            }
        }
    }
    let weights = r.binding.weights.as_ref().expect("weights kept");
    let (mut many, mut ties_at_cut, mut unweighted) = (0, 0, 0);
    for (v, list) in all.iter_mut().enumerate() {
        let got = &weights[v];
        let sum: f32 = got.weights.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5, "{name} vertex {v}: sum {sum}");
        assert!(got.weights.windows(2).all(|p| p[0] >= p[1]), "{got:?}");
        assert_eq!(r.binding.vertex_joint[v], got.joints[0]);
        if list.is_empty() {
            unweighted += 1;
            assert_eq!(got.weights, [1.0, 0.0, 0.0, 0.0]);
            continue;
        }
        list.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        if list.len() > 4 {
            many += 1;
            if list[3].1 == list[4].1 {
                ties_at_cut += 1;
            }
        }
        let kept = &list[..list.len().min(4)];
        let total: f64 = kept.iter().map(|p| p.1).sum();
        for (k, &(j, w)) in kept.iter().enumerate() {
            assert_eq!(got.joints[k], j, "{name} vertex {v}: {got:?} vs {list:?}");
            assert!(
                (got.weights[k] as f64 - w / total).abs() < 1e-6,
                "{name} vertex {v}: {got:?} vs {list:?}"
            );
        }
        for k in kept.len()..4 {
            assert_eq!((got.joints[k], got.weights[k]), (got.joints[0], 0.0));
        }
    }
    assert_eq!(unweighted, r.binding.unweighted);
    (many, ties_at_cut, unweighted)
}

#[test]
fn makehuman_weights_keep_the_four_largest_renormalised_ties_to_the_lower_joint() {
    let Some(hm08) = rig("makehuman-hm08", "makehuman-assets__fight02.bvh") else {
        return;
    };
    let max_influences = {
        let mut count: HashMap<u64, usize> = HashMap::new();
        for list in hm08.raw.weights.values() {
            for &(v, _) in list {
                *count.entry(v).or_default() += 1;
            }
        }
        count.values().copied().max().unwrap_or(0)
    };
    assert_eq!(max_influences, 12, "SOURCES.md: up to 12 influences");
    let (many, ties, unweighted) = check_weights_against_the_file(&hm08, "hm08");
    println!(
        "hm08 + fight02: {} vertices, {many} with more than 4 influences ({ties} of them tied \
         at the cut), {unweighted} without weight (bound to the nearest bone), {} file bones \
         unknown to the skeleton",
        hm08.mesh.positions.len(),
        hm08.binding.unknown_bones.len()
    );
    assert!(many > 1000, "hm08 has many vertices past 4 influences");
    assert!(ties > 0, "the tie rule is exercised");
    // The packed vertex keeps every joint index of the 163-joint rig (u16; the unit tests try
    // indices past 255).
    let weights = hm08.binding.weights.as_ref().unwrap();
    let verts = prepare_blend(&hm08.mesh.positions, weights).expect("u16 joints");
    for (v, w) in verts.iter().zip(weights) {
        assert_eq!(v.joints.map(u32::from), w.joints);
    }

    let Some(bot) = rig("makehuman2-mh2bot", "mh2bot__idle1.bvh") else {
        return;
    };
    let (many, _, unweighted) = check_weights_against_the_file(&bot, "mh2bot");
    assert_eq!((many, unweighted), (0, 0));
    let two = bot
        .binding
        .weights
        .as_ref()
        .unwrap()
        .iter()
        .filter(|w| w.weights[1] > 0.0)
        .count();
    assert_eq!(two, 80, "SOURCES.md: 80 vertices with 2 influences");
}

/// The pose of `frame` in the mesh's frame.
fn posed(r: &Rig, m: Mat4, frame: usize) -> Vec<Mat4> {
    let mut world = Vec::new();
    r.clip.world_at_frame(frame, &mut world);
    world.iter().map(|w| m * *w).collect()
}

fn max_distance(a: &[Vec3], b: &[Vec3]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(p, q)| (*p - *q).length())
        .fold(0.0, f32::max)
}

/// With one weight of 1, the engine formulation (bind-space vertex, palette
/// `world_from_joint · joint_from_bind`) is the article's (joint-space vertex, palette
/// `world_from_joint`) grouped differently, and the dual quaternion of a rigid transform moves a
/// point as its matrix does: all three modes agree, on the real hm08 body in a real pose, with a
/// scaled, Z-up alignment.
#[test]
fn rigid_linear_and_dualquat_agree_with_one_hot_weights() {
    let Some(r) = rig("makehuman-hm08", "makehuman-assets__fight02.bvh") else {
        return;
    };
    let sk = &r.clip.skeleton;
    for scale in [1.0, 3.7] {
        let m = Alignment {
            scale,
            ..Alignment::default()
        }
        .mesh_from_bvh(sk, Some(&r.mesh));
        let rest_world = rest(sk, m);
        let positions: Vec<Vec3> = r.mesh.positions.iter().map(|p| *p * scale).collect();
        let one_hot: Vec<VertexWeights> = r
            .binding
            .vertex_joint
            .iter()
            .map(|&j| VertexWeights::rigid(j))
            .collect();
        let scaled_mesh = Mesh {
            positions: positions.clone(),
            ..r.mesh.clone()
        };
        let rigid = skin(
            &prepare(&scaled_mesh, &r.binding.vertex_joint, &rest_world),
            &posed(&r, m, 0),
        );
        let verts = prepare_blend(&positions, &one_hot).expect("pack");
        let palette = linear_palette(&posed(&r, m, 0), &joint_from_bind(&rest_world));
        let linear = skin_linear(&verts, &palette);
        let dq = skin_dualquat(&verts, &dualquat_palette(&palette));
        let tol = 1e-5 * scaled_mesh.size();
        let (dl, dd) = (max_distance(&rigid, &linear), max_distance(&rigid, &dq));
        println!(
            "scale {scale}: rigid vs linear {dl:.2e}, rigid vs dualquat {dd:.2e} (mesh size {:.1})",
            scaled_mesh.size()
        );
        assert!(dl <= tol && dd <= tol, "{dl} {dd} > {tol}");
    }
}

/// Every palette matrix of a real clip, under an alignment that turns, scales by 10 and moves
/// the skeleton, is a rotation plus a translation, so its dual quaternion is exact; and the
/// skeleton bound by weights comes back to the mesh at rest in every mode.
#[test]
fn the_skin_transform_stays_rigid_under_a_scaled_alignment() {
    let Some(r) = rig("makehuman2-mh2bot", "mh2bot__idle1.bvh") else {
        return;
    };
    let sk = &r.clip.skeleton;
    let m = Mat4::from_translation(Vec3::new(5.0, -3.0, 2.0))
        * Mat4::from_scale(Vec3::splat(10.0))
        * r.mesh_from_bvh;
    let rest_world = rest(sk, m);
    let bind_inv = joint_from_bind(&rest_world);
    let mut worst = 0.0f32;
    for f in 0..r.clip.frame_count() {
        let palette = linear_palette(&posed(&r, m, f), &bind_inv);
        for (j, p) in palette.iter().enumerate() {
            worst = worst.max(skin_transform_is_rigid(p));
            let dq = DualQuat::from_rigid(p);
            for x in [Vec3::ZERO, Vec3::splat(10.0), Vec3::new(-30.0, 170.0, 5.0)] {
                let d = (dq.transform_point3(x) - p.transform_point3(x)).length();
                assert!(d < 1e-3, "frame {f} joint {j}: {d}");
            }
        }
    }
    println!("mh2bot idle1, alignment scaled by 10: palette 3×3 off orthonormal by ≤ {worst:.1e}");
    assert!(worst < 1e-4, "{worst}");
    // And not rigid at all if one forgets the inverse alignment: the scale stays in.
    assert!(skin_transform_is_rigid(&(m * r.clip.skeleton.rest_world()[0])) > 1.0);

    // At rest every mode gives back the (scaled) mesh, with the blended weights of the file.
    let positions: Vec<Vec3> = r
        .mesh
        .positions
        .iter()
        .map(|p| (m * r.mesh_from_bvh.inverse()).transform_point3(*p))
        .collect();
    let verts = prepare_blend(&positions, r.binding.weights.as_ref().unwrap()).unwrap();
    let palette = linear_palette(&rest_world, &bind_inv);
    let size = r.mesh.size() * 10.0;
    assert!(max_distance(&skin_linear(&verts, &palette), &positions) < 1e-5 * size);
    assert!(
        max_distance(
            &skin_dualquat(&verts, &dualquat_palette(&palette)),
            &positions
        ) < 1e-5 * size
    );
}

/// The real body posed by its own weights in both blended modes: no vertex leaves the posed
/// skeleton's reach, and linear and dual quaternion blending differ only a little (they are
/// the same where a vertex has one influence).
#[test]
fn hm08_poses_plausibly_in_both_blended_modes() {
    let Some(r) = rig("makehuman-hm08", "makehuman-assets__fight02.bvh") else {
        return;
    };
    let sk = &r.clip.skeleton;
    let verts = prepare_blend(&r.mesh.positions, r.binding.weights.as_ref().unwrap()).unwrap();
    let world = posed(&r, r.mesh_from_bvh, 0);
    let palette = linear_palette(&world, &joint_from_bind(&r.rest_world));
    let linear = skin_linear(&verts, &palette);
    let dq = skin_dualquat(&verts, &dualquat_palette(&palette));
    let mut pts: Vec<Vec3> = world.iter().map(|w| w.w_axis.truncate()).collect();
    pts.extend(sk.end_site_positions(&world));
    let (lo, hi) = vkskin::mesh::obj::bounds(&pts);
    let grow = (hi - lo) * 0.2;
    for (v, (a, b)) in linear.iter().zip(&dq).enumerate() {
        for p in [a, b] {
            assert!(
                p.cmpge(lo - grow).all() && p.cmple(hi + grow).all(),
                "vertex {v} at {p}"
            );
        }
    }
    // On the skin (group `body`; the helpers, such as a skirt weighted to both legs, differ
    // more, as they should).
    let body = r
        .mesh
        .groups
        .iter()
        .position(|g| g == "body")
        .expect("group body") as u32;
    let mut on_body = vec![false; verts.len()];
    for (t, tri) in r.mesh.triangles.iter().enumerate() {
        if r.mesh.triangle_group[t] == body {
            for &v in tri {
                on_body[v as usize] = true;
            }
        }
    }
    let worst = linear
        .iter()
        .zip(&dq)
        .zip(&on_body)
        .filter(|(_, &b)| b)
        .map(|((a, b), _)| (*a - *b).length())
        .fold(0.0, f32::max);
    println!(
        "hm08 fight02 body: linear vs dualquat differ by at most {worst:.3} ({:.1}% of the mesh \
         size)",
        100.0 * worst / r.mesh.size()
    );
    assert!(worst > 0.0 && worst < 0.05 * r.mesh.size());
}

/// Cross-sections of the posed arm perpendicular to the (twist) axis: just past every ring
/// (the ring's own polygon) and halfway between rings; (x, area / rest area), caps left out.
/// A twist keeps every vertex's x (checked), so a plane between two rings cuts only the band
/// of triangles between them.
fn twist_sections(arm: &Arm, posed: &[Vec3]) -> Vec<(f32, f32)> {
    let rest = &arm.mesh.positions;
    for (p, q) in posed.iter().zip(rest) {
        assert!((p.x - q.x).abs() < 1e-5, "a twist moved {q} to {p}");
    }
    let h = arm.ring_x(1) - arm.ring_x(0);
    let mut out = Vec::new();
    for k in 1..arm.rings - 2 {
        for dx in [1e-3 * h, 0.5 * h] {
            let o = Vec3::new(arm.ring_x(k) + dx, 0.0, 0.0);
            let band = arm.band_triangles(k);
            let a0 = slice_area(rest, band, o, Vec3::X);
            let a = slice_area(posed, band, o, Vec3::X);
            out.push((o.x, a / a0));
        }
    }
    out
}

/// The twist the article warns about: the lower bone turned 0→180° about its own axis. The
/// smallest cross-section against its rest area: linear blending follows cos²(θ/2) (half at
/// 90°, nothing at 180°: the candy wrapper), dual quaternions keep it all, and rigid binding
/// keeps every ring whole but pinches the one band of triangles between the last upper and
/// the first lower ring.
#[test]
fn twisting_the_elbow_pinches_linear_as_cos_squared_and_not_dual_quaternions() {
    let arm = Arm::standard();
    println!("twist | smallest cross-section / rest: rigid, linear, dualquat | cos²(θ/2)");
    for deg in (0..=180).step_by(15) {
        let theta = (deg as f32).to_radians();
        let world = arm.pose(theta, 0.0);
        let mut row = Vec::new();
        for mode in BlendMode::ALL {
            let sections = twist_sections(&arm, &arm.skin(mode, &world));
            let min = sections.iter().map(|s| s.1).fold(f32::INFINITY, f32::min);
            row.push(min);
            let pinched: Vec<f32> = sections
                .iter()
                .filter(|s| s.1 < 0.99)
                .map(|s| s.0)
                .collect();
            match mode {
                BlendMode::Rigid => {
                    // Every pinched section lies in one band between two rings.
                    let h = arm.ring_x(1) - arm.ring_x(0);
                    if let (Some(first), Some(last)) = (pinched.first(), pinched.last()) {
                        assert!(last - first < h, "{deg}°: rigid pinches {pinched:?}");
                    }
                }
                BlendMode::Linear => {
                    let expected = (theta / 2.0).cos().powi(2);
                    assert!(
                        (min - expected).abs() < 0.01,
                        "{deg}°: linear {min} vs cos²(θ/2) = {expected}"
                    );
                }
                BlendMode::DualQuat => assert!(min >= 0.99, "{deg}°: dualquat {min}"),
            }
        }
        println!(
            "{deg:>4}° | {:.3} {:.3} {:.3} | {:.3}",
            row[0],
            row[1],
            row[2],
            (theta / 2.0).cos().powi(2)
        );
        if deg == 90 {
            assert!((row[1] - 0.5).abs() < 0.01, "linear: half the area at 90°");
        }
        if deg == 180 {
            assert!(row[1] < 0.01, "linear: the candy wrapper");
            assert!(row[0] < 0.05, "rigid: one band pinched shut");
        }
    }
}

/// A 90° bend: the volume kept by each mode, over the whole tube and over the elbow (the rings
/// where the weights fade). Linear blending collapses the inside of the elbow; dual
/// quaternions keep it, bulging slightly.
#[test]
fn bending_the_elbow_loses_volume_in_linear_and_bulges_slightly_in_dual_quaternions() {
    let arm = Arm::standard();
    let last = arm.rings - 1;
    let h = arm.ring_x(1) - arm.ring_x(0);
    let a = ((arm.bone - arm.blend) / h).round() as usize;
    let b = ((arm.bone + arm.blend) / h).round() as usize;
    let rest = &arm.mesh.positions;
    let (whole0, elbow0) = (
        arm.volume_between(rest, 0, last),
        arm.volume_between(rest, a, b),
    );
    let world = arm.pose(0.0, std::f32::consts::FRAC_PI_2);
    let bones = segments(&arm.skeleton, &world);
    println!(
        "bend 90° | volume / rest: whole tube, elbow (rings {a}..{b}) | elbow skin's distance \
         from the bones / radius: min, max"
    );
    let mut kept = Vec::new();
    for mode in BlendMode::ALL {
        let posed = arm.skin(mode, &world);
        let whole = arm.volume_between(&posed, 0, last) / whole0;
        let elbow = arm.volume_between(&posed, a, b) / elbow0;
        let (mut near, mut far) = (f32::INFINITY, 0.0f32);
        for p in &posed[a * arm.segments..(b + 1) * arm.segments] {
            let d = nearest_segment(&bones, *p).1.sqrt() / arm.radius;
            (near, far) = (near.min(d), far.max(d));
        }
        println!(
            "{:>8} | {whole:.4} {elbow:.4} | {near:.3} {far:.3}",
            mode.name()
        );
        kept.push((whole, elbow, near, far));
    }
    let [rigid, linear, dq] = kept[..] else {
        unreachable!("three modes")
    };
    // Rigid: the volume stays (the two halves just overlap), but the inside of the elbow cuts
    // through the bone: the lower tube's inner side passes into the upper one.
    assert!(rigid.2 < 0.1, "{rigid:?}");
    // Linear: the elbow collapses toward the bone, losing over a tenth of its volume.
    assert!(
        linear.1 < 0.9 && linear.0 < 0.97 && linear.2 < 0.6,
        "{linear:?}"
    );
    // Dual quaternions: the volume kept within 1%, the skin never closer than 2/3 of the
    // radius to the bone, and the outside of the elbow bulging a little past the radius.
    assert!(
        (dq.0 - 1.0).abs() < 0.01 && (dq.1 - 1.0).abs() < 0.01,
        "{dq:?}"
    );
    assert!(dq.2 > 0.65 && dq.3 > 1.05 && dq.3 < 1.3, "{dq:?}");
}
