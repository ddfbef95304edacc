//! Whether the tests on real motion capture ran. They skip when the shared assets are absent
//! (a user's clone), and `cargo test` hides what a passing test prints, so their skip notes are
//! never seen. This file is a test without the test harness (`harness = false` in Cargo.toml):
//! its `main` prints straight into `cargo test`'s output, so every run says in one line whether
//! the real data was there. The switch lives here, at run time, not in a `cfg` that the build
//! script sets: the library's build never depends on where the test data is.

mod common;

fn main() {
    match common::assets("the real-data tests") {
        Some(assets) => {
            let bvhs = common::asset_bvhs(&assets);
            assert!(!bvhs.is_empty(), "no BVH in {}", assets.display());
            println!(
                "real data: {} BVH files at {}: the real-data tests ran on them",
                bvhs.len(),
                assets.display()
            );
        }
        None => println!(
            "real data: SKIPPED: no shared assets at {} (set VKSKIN_ASSETS to the shared \
             assets folder); the tests that need real motion capture passed without running",
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../shared/assets")
                .display()
        ),
    }
}
