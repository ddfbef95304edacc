//! Whether the tests on real motion capture ran. They skip when the shared assets are absent
//! (a user's clone), and `cargo test` hides what a passing test prints, so the skip is shown
//! here as a test's name: `real_data_tests_were_skipped_no_shared_assets ... ok`. `build.rs`
//! decides which of the two tests exists (and warns at build time too).

mod common;

/// Shown in `cargo test`'s output when the real-data tests skipped.
#[cfg(vkskin_real_data_absent)]
#[test]
fn real_data_tests_were_skipped_no_shared_assets() {
    // Built without the assets; if they are here now, the build is stale (cargo reruns build.rs
    // when the folder appears, so this means VKSKIN_ASSETS differs between build and run).
    assert!(
        common::assets("this check").is_none(),
        "the shared assets appeared after the build: rebuild so that the real-data tests count"
    );
}

/// The real data is found and holds the clips the tests read.
#[cfg(not(vkskin_real_data_absent))]
#[test]
fn real_data_is_present() {
    let assets = common::assets("real_data_is_present")
        .expect("build.rs found the shared assets; they must be there at run time too");
    assert!(
        !common::asset_bvhs(&assets).is_empty(),
        "no BVH in {}",
        assets.display()
    );
}
