//! `examples/own_shader.rs`: a host's own pipeline, with a vertex shader that includes
//! `shaders/skinning.glsl` (palette at set 1 binding 2) and only `vkskin::skin`'s buffers, draws
//! the same picture as vkskin's pass, pixel for pixel, in linear and dual quaternion skinning,
//! under validation (synchronization validation included). Its `--bench` mode runs too.
//!
//! The example's `run` is compiled into this test, so `cargo test --test own_shader` alone
//! checks it (the example's shaders come from vkskin's build.rs, which the tests' `testing`
//! feature turns on for them).

#[allow(dead_code)]
#[path = "../examples/own_shader.rs"]
mod own_shader;

#[test]
fn a_host_pipeline_on_skinning_glsl_draws_the_pass_s_picture_under_validation() {
    std::env::set_var("VKSKIN_VALIDATION", "1");
    let args = ["--bench", "4"].map(String::from);
    let matched = own_shader::run(args.into_iter()).expect("the example runs");
    assert!(
        matched,
        "the host's pictures differ from the pass's, or validation spoke (see stdout/stderr)"
    );
}

#[test]
fn a_bad_flag_is_an_error_not_a_panic() {
    let args = ["--blend", "cubic"].map(String::from);
    let err = own_shader::run(args.into_iter()).expect_err("an unknown mode is refused");
    assert!(err.to_string().contains("--blend"), "{err}");
}
