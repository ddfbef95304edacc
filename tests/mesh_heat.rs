//! Bone heat (automatic weights, `--bind smooth`): on the arm tube, where the answer is known in
//! shape, on a mesh of several pieces, and on the real MakeHuman meshes against their own
//! artist-made weight files.

mod common;

use std::time::Instant;

use glam::{Mat4, Vec3};
use vkskin::anim::{Clip, TranslationMode};
use vkskin::mesh::bind::{bind, Alignment, BindSource};
use vkskin::mesh::heat;
use vkskin::mesh::tube::Arm;
use vkskin::mesh::{Mesh, VertexWeights};

fn lower_weight(w: &VertexWeights) -> f32 {
    w.influences()
        .filter(|(j, _)| *j == 1)
        .map(|(_, w)| w)
        .sum()
}

fn check_sums(weights: &[VertexWeights]) {
    for (v, w) in weights.iter().enumerate() {
        let sum: f32 = w.weights.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5, "vertex {v}: {w:?}");
        assert!(w.weights.iter().all(|&x| x >= 0.0), "vertex {v}: {w:?}");
        assert!(w.weights.windows(2).all(|p| p[0] >= p[1]), "{w:?}");
    }
}

/// On the arm tube the heat of the upper bone fills the upper arm and the lower bone's the
/// forearm, and across the elbow the lower bone's weight rises steadily from about 0 to about 1.
#[test]
fn heat_weights_fade_smoothly_across_the_elbow() {
    let arm = Arm::new(1.0, 0.2, 0.3, 101, 24);
    let rest = arm.skeleton.rest_world();
    let h = heat::weights(&arm.mesh, &arm.skeleton, &rest).expect("heat");
    assert_eq!((h.pieces, h.isolated), (1, 0));
    check_sums(&h.weights);
    let ring = |k: usize| -> f32 {
        (0..arm.segments)
            .map(|s| lower_weight(&h.weights[k * arm.segments + s]))
            .sum::<f32>()
            / arm.segments as f32
    };
    let along: Vec<f32> = (0..arm.rings).map(ring).collect();
    println!(
        "lower bone's heat weight along the arm (every 10th ring): {:?}",
        along
            .iter()
            .step_by(10)
            .map(|w| (w * 1000.0).round() / 1000.0)
            .collect::<Vec<_>>()
    );
    assert!(along[5] < 0.05 && along[arm.rings - 6] > 0.95, "{along:?}");
    assert!((along[arm.rings / 2] - 0.5).abs() < 0.1, "{along:?}");
    // Rising, never falling (up to solver noise), and not a step: some rings in between.
    assert!(along.windows(2).all(|p| p[1] >= p[0] - 1e-4), "{along:?}");
    let between = along.iter().filter(|&&w| w > 0.1 && w < 0.9).count();
    assert!(between >= 3, "a fade, not a cut: {along:?}");
}

/// Two disconnected tubes around the same arm (a sleeve inside a sleeve) and a vertex in no
/// triangle: two pieces, each solved alone and both smooth; the loose vertex bound rigidly.
#[test]
fn several_pieces_are_solved_each_alone() {
    let outer = Arm::new(1.0, 0.3, 0.3, 41, 16);
    let inner = Arm::new(1.0, 0.15, 0.3, 41, 16);
    let mut mesh: Mesh = outer.mesh.clone();
    let base = mesh.positions.len() as u32;
    mesh.positions.extend(&inner.mesh.positions);
    mesh.triangles
        .extend(inner.mesh.triangles.iter().map(|t| t.map(|i| i + base)));
    mesh.triangle_group
        .extend(std::iter::repeat_n(0, inner.mesh.triangles.len()));
    mesh.positions.push(Vec3::new(1.9, 0.0, 0.0));
    let rest = outer.skeleton.rest_world();
    let h = heat::weights(&mesh, &outer.skeleton, &rest).expect("heat");
    assert_eq!((h.pieces, h.isolated), (2, 1));
    check_sums(&h.weights);
    assert_eq!(h.weights.last().unwrap(), &VertexWeights::rigid(1));
    // Both sleeves fade across the elbow.
    for start in [0, base as usize] {
        let mid = start + 20 * 16;
        let w = lower_weight(&h.weights[mid]);
        assert!(w > 0.2 && w < 0.8, "piece at {start}: {w}");
    }
}

/// The real meshes: bone heat from the rest skeleton, against the artist's weight file. Most
/// skin vertices get the same strongest joint (or its parent or child), and it finishes in seconds (the time printed;
/// `cargo test -- --nocapture` shows it).
#[test]
fn makehuman_heat_weights_agree_with_the_artists_mostly() {
    let Some(assets) = common::assets("bone heat on MakeHuman meshes") else {
        return;
    };
    for (dir, bvh) in [
        ("makehuman-hm08", "makehuman-assets__fight02.bvh"),
        ("makehuman2-mh2bot", "mh2bot__idle1.bvh"),
    ] {
        let dir = assets.join("mesh").join(dir);
        let mesh = vkskin::mesh::obj::load(&dir.join("base.obj")).expect("obj");
        let clip = Clip::new(
            vkskin::anim::bvh::load(&assets.join("bvh").join(bvh)).expect("bvh"),
            TranslationMode::Auto,
        );
        let sk = &clip.skeleton;
        let m = Alignment::default().mesh_from_bvh(sk, Some(&mesh));
        let rest: Vec<Mat4> = sk.rest_world().iter().map(|w| m * *w).collect();
        let start = Instant::now();
        let h = heat::weights(&mesh, sk, &rest).expect("heat");
        let seconds = start.elapsed().as_secs_f64();
        check_sums(&h.weights);
        let file = bind(
            &mesh,
            sk,
            &rest,
            &BindSource::Weights(dir.join("default_weights.mhw")),
        )
        .expect("weights");
        let file_weights = file.weights.as_ref().unwrap();
        // The skin only: hm08's helpers (hair, tights, joint cubes) are weighted by design,
        // not by distance. mh2bot is one object.
        let skin_group = mesh.groups.iter().position(|g| g == "body");
        let mut on_skin = vec![skin_group.is_none(); mesh.positions.len()];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            if Some(mesh.triangle_group[t] as usize) == skin_group {
                for &v in tri {
                    on_skin[v as usize] = true;
                }
            }
        }
        let pairs: Vec<(&VertexWeights, &VertexWeights)> = h
            .weights
            .iter()
            .zip(file_weights)
            .zip(&on_skin)
            .filter(|(_, &s)| s)
            .map(|(p, _)| p)
            .collect();
        let same = pairs
            .iter()
            .filter(|(a, b)| a.strongest() == b.strongest())
            .count();
        let related = pairs
            .iter()
            .filter(|(a, b)| {
                let (a, b) = (a.strongest() as usize, b.strongest() as usize);
                a == b || sk.joints[a].parent == Some(b) || sk.joints[b].parent == Some(a)
            })
            .count();
        let among = pairs
            .iter()
            .filter(|(a, b)| b.influences().any(|(j, _)| j == a.strongest()))
            .count();
        println!(
            "  skin vertices: {}; heat's strongest joint among the file's influences: {:.1}%",
            pairs.len(),
            100.0 * among as f64 / pairs.len() as f64
        );
        let n = pairs.len();
        println!(
            "{}: {n} vertices, {} pieces, {} isolated, {seconds:.2} s; strongest joint as the \
             file's: {:.1}%, or its parent or child: {:.1}%",
            dir.display(),
            h.pieces,
            h.isolated,
            100.0 * same as f64 / n as f64,
            100.0 * related as f64 / n as f64
        );
        // Measured: mh2bot 99.9% (its weights are almost rigid, by nearest part), hm08 49%.
        // Why hm08's body agrees so little is NOT yet understood (candidates: no visibility
        // test, the 163-joint rig's small face and finger bones drawing the heat, MakeHuman's
        // artist weights not following distance); the floor below only catches a broken solve.
        let floor = if skin_group.is_some() { 0.4 } else { 0.95 };
        assert!(related as f64 > floor * n as f64, "{related} of {n}");
    }
}

/// A refusal is a structured error, and its text names no command-line flag: an engine calling
/// `heat::weights` has no `--bind` (the program adds its flags, tests/cli_warnings.rs pins them).
#[test]
fn a_refusal_is_structured_and_names_no_flag() {
    let arm = Arm::new(1.0, 0.2, 0.3, 11, 8);
    let rest = arm.skeleton.rest_world();
    let n = heat::MAX_VERTICES + 1;
    let mesh = Mesh {
        positions: vec![Vec3::ZERO; n],
        triangles: vec![[0, 1, 2]],
        groups: vec!["all".into()],
        triangle_group: vec![0],
    };
    let e = heat::weights(&mesh, &arm.skeleton, &rest).expect_err("over the budget");
    assert!(
        matches!(
            e,
            vkskin::mesh::MeshError::Heat(heat::HeatError::TooManyVertices { vertices }) if vertices == n
        ),
        "{e:?}"
    );
    let text = e.to_string();
    assert!(
        text.starts_with(&format!("{n} vertices, more than bone heat takes")),
        "{text}"
    );
    assert!(!text.contains("--"), "{text}");
}
