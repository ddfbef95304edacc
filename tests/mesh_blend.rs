//! Several joints per vertex: MakeHuman weight files read into four influences, linear blend and
//! dual quaternion skinning against the rigid path, and the twist and bend the original article
//! warns about, measured on a tube around a two-bone arm.

mod common;

use std::collections::HashMap;

use glam::{Mat4, Quat, Vec3};
use vkskin::anim::{Clip, Skeleton, TranslationMode};
use vkskin::mesh::bind::{bind, Alignment, BindSource, Binding};
use vkskin::mesh::blend::{
    joint_from_bind, linear_palette, prepare_blend, skin_linear, BlendVertex,
};
use vkskin::mesh::cpu_skin::{prepare, skin};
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
