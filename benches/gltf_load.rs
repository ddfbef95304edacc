//! Loading a skinned glTF character: `vkskin::character::gltf::parse` against the `gltf`
//! crate's own reading of the same bytes (`gltf::Gltf::from_slice`, which validates, then its
//! accessor readers for positions, indices, joints, weights and inverse bind matrices), in the
//! same run. vkskin does more per vertex (checks, renormalised weights, the world transform)
//! and the crate less (no skeleton); the ratio says what that costs.
//!
//! `cargo bench --bench gltf_load`: the Godot male base mesh from the shared assets (when they
//! are there) and a generated glb of about 100,000 vertices.

#[path = "../tests/common/gltf.rs"]
#[allow(dead_code)]
mod gltf_gen;

use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// The best of `runs` timings of `a` and of `b`, run alternately, so that a busy machine (the
/// shared build machine is one) slows both alike rather than whichever ran second.
fn best_of_each<A, B>(
    runs: usize,
    mut a: impl FnMut() -> A,
    mut b: impl FnMut() -> B,
) -> (Duration, Duration) {
    let (mut best_a, mut best_b) = (Duration::MAX, Duration::MAX);
    for _ in 0..runs {
        let t = Instant::now();
        black_box(a());
        best_a = best_a.min(t.elapsed());
        let t = Instant::now();
        black_box(b());
        best_b = best_b.min(t.elapsed());
    }
    (best_a, best_b)
}

/// What the `gltf` crate reads of the same file: every accessor vkskin reads, into vectors.
fn with_gltf_crate(bytes: &[u8]) -> usize {
    let g = gltf::Gltf::from_slice(bytes).expect("the gltf crate reads it");
    let blob = g.blob.as_deref();
    let buffers = |b: gltf::Buffer| match b.source() {
        gltf::buffer::Source::Bin => blob,
        gltf::buffer::Source::Uri(_) => None,
    };
    let mut n = 0;
    for node in g.nodes() {
        let (Some(mesh), Some(skin)) = (node.mesh(), node.skin()) else {
            continue;
        };
        let ibm: Vec<[[f32; 4]; 4]> = skin
            .reader(buffers)
            .read_inverse_bind_matrices()
            .map(|r| r.collect())
            .unwrap_or_default();
        n += ibm.len();
        for prim in mesh.primitives() {
            let r = prim.reader(buffers);
            let p: Vec<[f32; 3]> = r.read_positions().expect("positions").collect();
            let i: Vec<u32> = r.read_indices().expect("indices").into_u32().collect();
            let j: Vec<[u16; 4]> = r.read_joints(0).expect("joints").into_u16().collect();
            let w: Vec<[f32; 4]> = r.read_weights(0).expect("weights").into_f32().collect();
            n += p.len() + i.len() + j.len() + w.len();
        }
        break;
    }
    n
}

fn compare(what: &str, bytes: &[u8], runs: usize) {
    let c = vkskin::character::gltf::parse(bytes, what, None, None).expect("vkskin reads it");
    let (ours, theirs) = best_of_each(
        runs,
        || vkskin::character::gltf::parse(bytes, what, None, None),
        || with_gltf_crate(bytes),
    );
    println!(
        "{what}: {} bytes, {} vertices, {} triangles, {} joints: vkskin {:.3} ms, gltf crate \
         (from_slice + accessors) {:.3} ms, ratio {:.2}",
        bytes.len(),
        c.mesh.positions.len(),
        c.mesh.triangles.len(),
        c.skeleton.joints.len(),
        ours.as_secs_f64() * 1e3,
        theirs.as_secs_f64() * 1e3,
        ours.as_secs_f64() / theirs.as_secs_f64()
    );
}

fn main() {
    // `cargo bench` passes `--bench`; nothing else is read.
    let assets = std::env::var_os("VKSKIN_ASSETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/assets"));
    let godot = assets.join("mesh/godot-male-base-mesh/male_base_mesh.glb");
    match std::fs::read(&godot) {
        Ok(bytes) => compare("male_base_mesh.glb", &bytes, 200),
        Err(_) => println!("skipped the Godot mesh: no {}", godot.display()),
    }
    // 400 × 250 = 100,000 vertices, 64 joints.
    let big = gltf_gen::grid(400, 250, 64).glb();
    compare("generated 100k-vertex glb", &big, 40);
}
