//! Eight influences a vertex from the command line (issue 18): MakeHuman's hm08 weights give a
//! vertex up to 12 influences; the rig keeps the eight strongest beside the four
//! (`Rig::influences8`, `Rig::blend8_vertices`), and `render --skinning compute` uploads them,
//! while `--skinning gpu` (the vertex path) and `--skinning cpu` keep four.
//!
//! Needs the shared assets (`VKSKIN_ASSETS`, else `../shared/assets`); skipped, with a line
//! saying so, without them. The renders run under the validation layer
//! (`VKSKIN_VALIDATION=1`: a logged warning fails the run).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use vkskin::mesh::BindSource;
use vkskin::rig::{Rig, RigOptions};

const BVH: &str = "bvh/makehuman-assets__fight02.bvh";
const MESH: &str = "mesh/makehuman-hm08/base.obj";
const WEIGHTS: &str = "mesh/makehuman-hm08/default_weights.mhw";

fn hm08_rig(a: &Path) -> Rig {
    let options = RigOptions {
        mesh: Some(a.join(MESH)),
        bind: BindSource::Weights(a.join(WEIGHTS)),
        hide: vec!["helper-*".into(), "joint-*".into()],
        ..RigOptions::default()
    };
    Rig::load(&a.join(BVH), &options).expect("hm08 in fight02")
}

/// The file's influences of every vertex on the rig's joints, read here on their own (the
/// `.mhw` JSON: `{"weights": {bone: [[vertex, weight], ...]}}`), strongest first, in f64.
fn file_influences(a: &Path, rig: &Rig) -> Vec<Vec<(u32, f64)>> {
    let text = std::fs::read(a.join(WEIGHTS)).expect("read the weights");
    let json: serde_json::Value = serde_json::from_slice(&text).expect("mhw json");
    let n = rig.mesh().positions.len();
    let mut out: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
    for (bone, list) in json["weights"].as_object().expect("weights") {
        let Some(j) = rig.skeleton().find(bone) else {
            continue;
        };
        for pair in list.as_array().expect("pairs") {
            let v = pair[0].as_u64().expect("vertex") as usize;
            let w = pair[1].as_f64().expect("weight");
            if w > 0.0 {
                out[v].push((j as u32, w));
            }
        }
    }
    for list in &mut out {
        list.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    }
    out
}

/// The rig's second four are the file's 5th to 8th strongest, renormalised over the eight
/// strongest (not over four, and not over all twelve); the packed `SecondInfluences` decode to
/// them within one `unorm16` step; the four for the vertex path are unchanged.
#[test]
fn second_influences_are_the_files_fifth_to_eighth() {
    let Some(a) = common::assets("eight_influences (hm08 weights)") else {
        return;
    };
    let rig = hm08_rig(&a);
    let eight = rig
        .influences8()
        .expect("hm08 has vertices with more than four influences");
    let (first, second) = rig
        .blend8_vertices(vkskin::mesh::blend::BlendMode::Linear)
        .expect("packs")
        .expect("eight");
    let n = rig.mesh().positions.len();
    assert_eq!((eight.len(), first.len(), second.len()), (n, n, n));
    let file = file_influences(&a, &rig);
    let (mut checked, mut more_than_eight) = (0, 0);
    for (v, list) in file.iter().enumerate() {
        if list.len() <= 4 {
            continue;
        }
        // Weights that tie at the 8th/9th cut may go either way in f32: skip such vertices.
        if list.len() > 8 && (list[7].1 - list[8].1).abs() < 1e-6 {
            continue;
        }
        more_than_eight += usize::from(list.len() > 8);
        let kept = &list[..list.len().min(8)];
        let total: f64 = kept.iter().map(|(_, w)| w).sum();
        let e = &eight[v];
        for (k, &(j, w)) in kept.iter().enumerate() {
            let want = w / total;
            assert!(
                (e.weights[k] as f64 - want).abs() < 1e-5,
                "vertex {v} influence {k}: {} against the file's {want} ({list:?})",
                e.weights[k]
            );
            // The joint, unless its weight ties with a neighbour's.
            let tie = kept
                .iter()
                .any(|&(jj, ww)| jj != j && (ww - w).abs() < 1e-6);
            if !tie {
                assert_eq!(e.joints[k], j, "vertex {v} influence {k} ({list:?})");
            }
            if k >= 4 {
                let code = second[v].weights[k - 4] as f64 / 65535.0;
                assert!(
                    (code - want).abs() <= 1.5 / 65535.0,
                    "vertex {v}: packed {code} against {want}"
                );
                if !tie {
                    assert_eq!(second[v].joints[k - 4] as u32, j, "vertex {v}");
                }
            }
        }
        for k in kept.len()..8 {
            assert_eq!(e.weights[k], 0.0, "vertex {v}: slot {k} unused");
        }
        // The vertex path's four: the four strongest, renormalised over four.
        let four = &rig.weights()[v];
        let total4: f64 = list[..4].iter().map(|(_, w)| w).sum();
        assert!(
            (four.weights[3] as f64 - list[3].1 / total4).abs() < 1e-5,
            "vertex {v}: the four stay renormalised over four"
        );
        checked += 1;
    }
    assert!(
        checked > 1000 && more_than_eight > 0,
        "{checked} vertices with more than four influences, {more_than_eight} with more than eight"
    );
}

fn render(a: &Path, dir: &Path, skinning: &str, blend: &str) -> (PathBuf, String) {
    let png = dir.join(format!("hm08-{skinning}-{blend}.png"));
    let out = Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .arg("render")
        .arg(a.join(BVH))
        .arg("--mesh")
        .arg(a.join(MESH))
        .arg(format!("--bind=weights={}", a.join(WEIGHTS).display()))
        .args(["--hide", "helper-*", "--hide", "joint-*"])
        .args(["--skinning", skinning, "--blend", blend, "--shadows", "off"])
        .args(["--size", "640x360", "--stats", "-o"])
        .arg(&png)
        .env("VKSKIN_VALIDATION", "1")
        .env("VKSKIN_LOG", "warn")
        .output()
        .expect("run vkskin");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert_eq!(out.status.code(), Some(0), "{skinning} {blend}: {err}");
    assert!(
        !err.contains("WARN") && !err.contains("rror"),
        "{skinning} {blend}: {err}"
    );
    (png, stdout)
}

/// On hm08 in fight02, `--skinning compute` blends eight influences and `--skinning gpu` four:
/// some pixels differ (in both blended modes), each run is validation clean, and `--stats`
/// says "8 influences" on compute only.
#[test]
fn compute_draws_eight_influences_the_vertex_path_four() {
    let Some(a) = common::assets("eight_influences (render hm08)") else {
        return;
    };
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("eight_influences");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    for blend in ["linear", "dualquat"] {
        let (gpu, gpu_stats) = render(&a, &dir, "gpu", blend);
        let (compute, compute_stats) = render(&a, &dir, "compute", blend);
        assert!(!gpu_stats.contains("8 influences"), "{gpu_stats}");
        assert!(compute_stats.contains("8 influences"), "{compute_stats}");
        let x = image::open(&gpu).expect("png").to_rgba8();
        let y = image::open(&compute).expect("png").to_rgba8();
        assert_eq!(x.dimensions(), y.dimensions());
        let differ = x
            .pixels()
            .zip(y.pixels())
            .filter(|(p, q)| p.0.iter().zip(q.0).any(|(&a, b)| a.abs_diff(b) > 8))
            .count();
        assert!(
            differ > 100,
            "{blend}: only {differ} pixels differ between four and eight influences"
        );
    }
}

/// glTF: six influences over JOINTS_0/WEIGHTS_0 and JOINTS_1/WEIGHTS_1 give the character the
/// four strongest renormalised over four (the vertex path) and, beside them, all six
/// renormalised over six (`Character::eight`, the compute path); a file with four influences
/// a vertex has no `eight`.
#[test]
fn gltf_joints_1_gives_the_eight() {
    use common::gltf::{self as g, strip, Strip};
    let s = Strip {
        joints: 6,
        ..Strip::default()
    };
    let plain = vkskin::character::gltf::parse(&strip(&s).glb(), "t.glb", None, None)
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(plain.eight.is_none(), "four influences: no eight");
    let gl = g::strip_with_six_influences(&s);
    let c = vkskin::character::gltf::parse(&gl.glb(), "t.glb", None, None)
        .unwrap_or_else(|e| panic!("{e}"));
    let eight = c.eight.as_ref().expect("six influences: eight kept");
    assert_eq!(eight.len(), c.weights.len());
    let total = 0.3 + 0.25 + 0.2 + 0.15 + 0.06 + 0.04;
    let want = [
        (0, 0.3),
        (4, 0.25),
        (2, 0.2),
        (3, 0.15),
        (5, 0.06),
        (1, 0.04),
    ];
    for (e, four) in eight.iter().zip(&c.weights) {
        assert_eq!(four.joints, [0, 4, 2, 3], "the vertex path keeps four");
        for (k, &(j, w)) in want.iter().enumerate() {
            assert_eq!(e.joints[k], j, "{e:?}");
            assert!((e.weights[k] - w / total).abs() < 1e-6, "{e:?}");
        }
        assert_eq!(&e.weights[6..], &[0.0, 0.0], "{e:?}");
    }
}
