//! Command-line mistakes as a user makes them: one error line, then the usage hint, exit 2.

use std::process::Command;

fn vkskin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(args)
        .output()
        .expect("run vkskin")
}

/// The two lines a usage error prints, asserted on shape: `vkskin: ...` then `usage: ...`.
fn usage_error(args: &[&str]) -> (String, String) {
    let out = vkskin(args);
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    assert!(out.stdout.is_empty(), "{args:?}");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 2, "{args:?}: {err}");
    assert!(lines[0].starts_with("vkskin: "), "{err}");
    assert!(lines[1].starts_with("usage: vkskin"), "{err}");
    assert!(lines[1].ends_with("(--help for more)"), "{err}");
    (lines[0].to_string(), lines[1].to_string())
}

#[test]
fn a_negative_frame_is_not_valid_and_no_double_dash_is_suggested() {
    let (msg, usage) = usage_error(&["render", "x.bvh", "--frame", "-1", "-o", "x.png"]);
    assert!(msg.contains("'-1'") && msg.contains("negative"), "{msg}");
    assert!(!msg.contains("-- -1"), "{msg}");
    assert!(usage.starts_with("usage: vkskin render "), "{usage}");
}

#[test]
fn an_unknown_flag_a_bad_value_and_a_missing_argument_are_one_line_each() {
    let (msg, _) = usage_error(&["render", "x.bvh", "--bogus"]);
    assert!(msg.contains("--bogus"), "{msg}");
    let (msg, usage) = usage_error(&["pose", "x.bvh", "--frame", "x"]);
    assert!(msg.contains("'x'") && msg.contains("--frame"), "{msg}");
    assert!(usage.starts_with("usage: vkskin pose "), "{usage}");
    let (msg, _) = usage_error(&["info"]);
    assert!(msg.contains("<FILE>"), "{msg}");
    let (msg, usage) = usage_error(&["no-such-command"]);
    assert!(msg.contains("no-such-command"), "{msg}");
    assert!(usage.starts_with("usage: vkskin "), "{usage}");
}

#[test]
fn help_and_version_still_print_to_stdout_and_succeed() {
    for args in [&["--help"][..], &["render", "--help"], &["--version"]] {
        let out = vkskin(args);
        assert_eq!(out.status.code(), Some(0), "{args:?}");
        assert!(!out.stdout.is_empty(), "{args:?}");
    }
}
