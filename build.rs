//! GLSL -> SPIR-V with glslang, into OUT_DIR.
//!
//! Every shader stage file in `shaders/` (`*.vert`, `*.geom`, `*.frag`, `*.comp`) becomes
//! `$OUT_DIR/<file name>.spv`, e.g. `skin.vert.spv`; `src/gpu/pipeline.rs` embeds them with
//! `include_bytes!`. Files ending `.glsl` are `#include`d pieces, not compiled alone.
//!
//! A shader may ask for variants with comment lines of the form
//! `// variant: NAME -DMACRO[=VALUE] ...`; each becomes `$OUT_DIR/<file name>.NAME.spv`, compiled
//! with those macros. That keeps a lesson in one file (`flat.geom` with and without the
//! transform-feedback capture) instead of copies that drift apart.
//!
//! The compiler is `glslangValidator` on `PATH`, or `$GLSLANG_VALIDATOR`.
//!
//! The examples' own shaders (`examples/shaders/`: a host's pipeline, `examples/own_shader.rs`)
//! are compiled the same way, with `-I shaders` so that `#include "skinning.glsl"` finds vkskin's
//! include as a host's build would (its glslang pointed at a copy of it). They are compiled only
//! with the `testing` feature, which the examples and tests always have (the dev-dependency on
//! vkskin turns it on) and a crate depending on vkskin does not: a dependent's build compiles
//! only the shaders the library embeds. Every shader in `shaders/` is embedded by the `gpu`
//! feature alone (`src/gpu/pipeline.rs`: the static and capture variants too, for the ground,
//! `Skinning::Cpu` and `Renderer::capture`), so none is skipped there.

use std::path::{Path, PathBuf};
use std::process::Command;

const STAGES: &[&str] = &["vert", "geom", "frag", "comp"];

fn main() {
    // What this script reads, and nothing else: the shaders (below), the compiler's name and
    // this file. Printing any `rerun-if-changed` turns off cargo's default (rerun when any file
    // of the package changes), so a build that changed no shader does not rerun this script
    // and does not recompile vkskin. Never name a folder that holds `target/` (such as the
    // checkout's parent): cargo scans a watched folder recursively, and every build writes
    // into `target/`, so every build would look dirty.
    println!("cargo:rerun-if-changed=build.rs");
    // The CPU half alone (`--no-default-features`) embeds no shader: it needs no compiler.
    if std::env::var_os("CARGO_FEATURE_GPU").is_none() {
        return;
    }
    let shader_dir = Path::new("shaders");
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let compiler = std::env::var("GLSLANG_VALIDATOR").unwrap_or_else(|_| "glslangValidator".into());
    println!("cargo:rerun-if-env-changed=GLSLANG_VALIDATOR");
    println!("cargo:rerun-if-changed={}", shader_dir.display());

    compile_folder(&compiler, shader_dir, &out_dir, &[]);
    if std::env::var_os("CARGO_FEATURE_TESTING").is_some() {
        let host_dir = Path::new("examples/shaders");
        println!("cargo:rerun-if-changed={}", host_dir.display());
        let include = format!("-I{}", shader_dir.display());
        compile_folder(&compiler, host_dir, &out_dir, &[include.as_str()]);
    }
}

/// Every stage file of `dir` (and its variants) into `out_dir`, with `flags` (`-I` folders).
fn compile_folder(compiler: &str, dir: &Path, out_dir: &Path, flags: &[&str]) {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|entry| entry.expect("read an entry of a shader folder").path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();

    for path in &files {
        println!("cargo:rerun-if-changed={}", path.display());
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !STAGES.contains(&ext) {
            continue; // an include file (or a README): compiled as part of the stages that use it
        }
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .expect("shader names are UTF-8");
        let source = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));

        compile(compiler, path, &out_dir.join(format!("{name}.spv")), flags);
        for line in source.lines() {
            let Some(rest) = line.trim().strip_prefix("// variant:") else {
                continue;
            };
            let mut words = rest.split_whitespace();
            let variant = words.next().unwrap_or_else(|| {
                panic!(
                    "{}: `// variant:` needs a name and -D macros",
                    path.display()
                )
            });
            let defines: Vec<&str> = flags.iter().copied().chain(words).collect();
            let out = out_dir.join(format!("{name}.{variant}.spv"));
            compile(compiler, path, &out, &defines);
        }
    }
}

fn compile(compiler: &str, src: &Path, out: &Path, defines: &[&str]) {
    let result = Command::new(compiler)
        .args(["-V", "--target-env", "vulkan1.3"])
        .args(defines)
        .arg("-o")
        .arg(out)
        .arg(src)
        .output();
    let output = match result {
        Ok(o) => o,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => panic!(
            "`{compiler}` was not found, so the shaders cannot be compiled to SPIR-V. Install \
             glslang (Debian/Ubuntu: `sudo apt-get install glslang-tools`, or run scripts/deps.sh), \
             or point GLSLANG_VALIDATOR at the binary."
        ),
        Err(e) => panic!("could not run `{compiler}`: {e}"),
    };
    if !output.status.success() {
        // glslang prints "ERROR: shaders/x.vert:12: ..." on stdout; show it as it is.
        let variant = if defines.is_empty() {
            String::new()
        } else {
            format!(" (with {})", defines.join(" "))
        };
        panic!(
            "glslang failed on {}{variant}:\n{}{}",
            src.display(),
            String::from_utf8_lossy(&output.stdout),
            String::from_utf8_lossy(&output.stderr)
        );
    }
}
