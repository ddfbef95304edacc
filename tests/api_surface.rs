//! The shape of the crate as a dependency sees it (issue 17's "API diet").
//!
//! The public API's size itself is counted by `scripts/api_count.sh` (rustdoc's index of it);
//! what a test can pin cheaply is here.

use std::process::Command;

/// The CPU half alone (`--no-default-features`) pulls no faer: bone heat, the only user of its
/// sparse Cholesky, is the `heat` feature. faer and its dependencies were 42 of the 73 crates
/// of that build, for one binding mode.
#[test]
fn the_cpu_half_alone_pulls_no_faer() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["tree", "--offline", "--no-default-features", "-e", "normal"])
        .args(["--prefix", "none", "--format", "{p}"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("runs cargo tree");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "cargo tree failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.lines().any(|l| l.starts_with("vkskin ")), "{text}");
    let faer: Vec<&str> = text.lines().filter(|l| l.starts_with("faer")).collect();
    assert!(faer.is_empty(), "the no-feature build pulls {faer:?}");
}
