//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

pub mod character;
pub mod gltf;
pub mod gltf_check;

/// The shared real-data folder: `$VKSKIN_ASSETS`, else `$CARGO_MANIFEST_DIR/../shared/assets`.
/// `None` (and a printed skip notice naming `what`) when the default folder is absent, as in a
/// user's clone; `tests/real_data.rs` makes that skip visible in `cargo test`'s output.
///
/// A `VKSKIN_ASSETS` that points nowhere panics: someone asked for the real data, so skipping
/// would hide a typo behind a green run.
pub fn assets(what: &str) -> Option<PathBuf> {
    let dir = match std::env::var_os("VKSKIN_ASSETS") {
        Some(d) => {
            let dir = PathBuf::from(d);
            assert!(
                dir.join("bvh").is_dir(),
                "VKSKIN_ASSETS={} has no bvh/ folder: point it at the shared assets folder, or \
                 unset it to use ../shared/assets (needed by {what})",
                dir.display()
            );
            dir
        }
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/assets"),
    };
    if dir.join("bvh").is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "skipped {what}: no real data at {} (set VKSKIN_ASSETS to the shared assets folder)",
            dir.display()
        );
        None
    }
}

/// The rig options of a shared MakeHuman mesh `assets/mesh/DIR` with its own weights
/// (`base.obj` and `default_weights.mhw`).
pub fn weighted_mesh(assets: &std::path::Path, dir: &str) -> vkskin::rig::RigOptions {
    let dir = assets.join("mesh").join(dir);
    vkskin::rig::RigOptions {
        mesh: Some(dir.join("base.obj")),
        bind: vkskin::mesh::bind::BindSource::Weights(dir.join("default_weights.mhw")),
        ..vkskin::rig::RigOptions::default()
    }
}

/// Per vertex of `rig`, whether a drawn triangle uses it: `--hide` keeps a hidden group's
/// vertices (unused), and the bounds and the framing hold the drawn ones.
pub fn drawn(rig: &vkskin::rig::Rig) -> Vec<bool> {
    let mut drawn = vec![false; rig.vertices().len()];
    for &i in rig.indices() {
        drawn[i as usize] = true;
    }
    drawn
}

/// The file name of `path`, for a test's printed lines.
pub fn file_name(path: &std::path::Path) -> String {
    path.file_name()
        .expect("a file name")
        .to_string_lossy()
        .into_owned()
}

/// Runs the `vkskin` program with `args`, the validation layer on and vkskin's own notes quiet
/// (`VKSKIN_LOG=warn`).
pub fn vkskin(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(args)
        .env("VKSKIN_VALIDATION", "1")
        .env("VKSKIN_LOG", "warn")
        .output()
        .expect("run vkskin")
}

/// Every BVH file in the shared assets, sorted by name.
pub fn asset_bvhs(assets: &std::path::Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(assets.join("bvh"))
        .expect("read assets/bvh")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
        .collect();
    v.sort();
    v
}

/// A joint with no channels, for hand-made skeletons.
pub fn joint(name: &str, parent: Option<usize>, offset: glam::Vec3) -> vkskin::anim::Joint {
    vkskin::anim::Joint {
        name: name.into(),
        parent,
        offset,
        channels: Vec::new(),
        channel_start: 0,
        line: 0,
    }
}

/// A small deterministic xorshift generator for the fuzz tests (no dependency, same cases on
/// every run).
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// A number in `0..n` (0 when `n` is 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// The names in `dir`, sorted.
pub fn names(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("read scratch dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The regular files of `dir` (not its folders) and their bytes, sorted by name.
pub fn files(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    names(dir)
        .into_iter()
        .filter(|n| dir.join(n).is_file())
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).expect("read");
            (n, bytes)
        })
        .collect()
}
