//! What `build.rs` tells cargo to watch. A watched folder is scanned recursively for changes,
//! so watching one that holds `target/` (the checkout's parent did) made every build dirty:
//! `cargo run --release` recompiled vkskin each time, and so did every crate depending on it.
//! This reads the build script's own report for this build (`OUT_DIR/../output`).

use std::path::{Path, PathBuf};

/// The lines the build script printed for the build these tests belong to.
fn build_script_output() -> (PathBuf, String) {
    let out_dir = PathBuf::from(env!("OUT_DIR"));
    let report = out_dir
        .parent()
        .expect("OUT_DIR has a parent")
        .join("output");
    let text = std::fs::read_to_string(&report)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", report.display()));
    (out_dir, text)
}

#[test]
fn build_script_watches_nothing_that_holds_the_build_output() {
    let (out_dir, text) = build_script_output();
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"))
        .canonicalize()
        .expect("manifest dir");
    let out_dir = out_dir.canonicalize().expect("OUT_DIR exists");
    let watched: Vec<&str> = text
        .lines()
        .filter_map(|l| {
            l.strip_prefix("cargo:rerun-if-changed=")
                .or_else(|| l.strip_prefix("cargo::rerun-if-changed="))
        })
        .collect();
    assert!(
        !watched.is_empty(),
        "build.rs names what it reads (else cargo reruns it when any file of the package changes)"
    );
    for path in watched {
        let full = manifest.join(path);
        let full = full
            .canonicalize()
            .unwrap_or_else(|e| panic!("build.rs watches {path}, which does not exist: {e}"));
        assert!(
            !out_dir.starts_with(&full),
            "build.rs watches {}, which holds the build's own output {}: every build looks dirty",
            full.display(),
            out_dir.display()
        );
        assert!(
            full.starts_with(&manifest),
            "build.rs watches {} outside the package: only what the build reads belongs there",
            full.display()
        );
    }
}

#[test]
fn build_script_prints_no_warning() {
    // A build warning shows in every build of every crate that depends on vkskin (the demo's
    // included); whether the tests' real data is there is the tests' business, not the build's.
    let (_, text) = build_script_output();
    let warnings: Vec<&str> = text.lines().filter(|l| l.contains("warning=")).collect();
    assert!(warnings.is_empty(), "build.rs warned: {warnings:?}");
}

/// Every `.rs` file under `dir`, as text.
fn sources_under(dir: &Path, out: &mut String) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            sources_under(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push_str(&std::fs::read_to_string(&path).unwrap_or_default());
        }
    }
}

#[test]
fn every_compiled_shader_is_embedded_somewhere() {
    // A shader compiled for nothing costs every build (a dependent's too) its glslang run: each
    // `.spv` in OUT_DIR is named by the library (`spirv!("skin.vert.static")`) or an example
    // (`include_bytes!(concat!(env!("OUT_DIR"), "/own_shader.vert.spv"))`).
    let (out_dir, _) = build_script_output();
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut sources = String::new();
    sources_under(&manifest.join("src"), &mut sources);
    sources_under(&manifest.join("examples"), &mut sources);
    let mut compiled = 0;
    for entry in std::fs::read_dir(&out_dir)
        .expect("OUT_DIR lists")
        .flatten()
    {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(stem) = name.strip_suffix(".spv") else {
            continue;
        };
        compiled += 1;
        assert!(
            sources.contains(&format!("\"{stem}\"")) || sources.contains(&format!("/{name}\"")),
            "{name} is compiled but nothing embeds it"
        );
    }
    assert!(
        compiled > 20,
        "only {compiled} shaders in {}",
        out_dir.display()
    );
}
