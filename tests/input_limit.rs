//! The input size limit is the library's setting, given by the program: the library reads no
//! environment variable (`VKSKIN_MAX_INPUT_BYTES` is the `vkskin` program's, which passes it to
//! `input::set_max_input_bytes`). One test in its own binary: the limit is process-wide.

use vkskin::input::{self, InputErrorKind};

#[test]
fn the_limit_is_set_by_the_caller_not_by_the_environment() {
    let dir = std::env::temp_dir().join(format!("vkskin-input-limit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let file = dir.join("ten.bin");
    std::fs::write(&file, [7u8; 10]).expect("write");

    // The program's variable, set in this process: the library does not look at it (it did,
    // and so decided for every program that embeds it).
    // (One test in this binary: no other thread reads the environment meanwhile.)
    std::env::set_var("VKSKIN_MAX_INPUT_BYTES", "4");
    assert_eq!(input::max_input_bytes(), input::DEFAULT_MAX_INPUT_BYTES);
    assert_eq!(
        input::read(&file).expect("within the default limit").len(),
        10
    );

    // The caller's setting is what counts.
    input::set_max_input_bytes(4);
    let e = input::read(&file).expect_err("over the set limit");
    assert!(
        matches!(e.kind, InputErrorKind::TooLarge { limit: 4, .. }),
        "{e}"
    );
    assert!(!e.to_string().contains("VKSKIN_MAX_INPUT_BYTES"), "{e}");
    input::set_max_input_bytes(input::DEFAULT_MAX_INPUT_BYTES);
    let _ = std::fs::remove_dir_all(&dir);
}
