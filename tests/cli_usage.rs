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

fn walk() -> String {
    format!("{}/examples/walk.bvh", env!("CARGO_MANIFEST_DIR"))
}

/// clap's "did you mean" tips used to be cut with the rest of its text: they stay, on the one
/// line.
#[test]
fn a_near_miss_keeps_clap_s_suggestion_on_the_same_line() {
    let walk = walk();
    let (msg, _) = usage_error(&["render", &walk, "--frmae", "3", "-o", "x.png"]);
    assert!(
        msg.contains("'--frmae'") && msg.contains("a similar argument exists: '--frame'"),
        "{msg}"
    );
    let (msg, _) = usage_error(&["rendr", &walk]);
    assert!(
        msg.contains("'rendr'") && msg.contains("a similar subcommand exists: 'render'"),
        "{msg}"
    );
    // No suggestion, no tip (and never clap's `-- --bogus`).
    let (msg, _) = usage_error(&["render", &walk, "--bogus", "-o", "x.png"]);
    assert!(
        !msg.contains("similar") && !msg.contains("-- --bogus"),
        "{msg}"
    );
}

/// `render walk.bvh out.png`: the second file was taken for a crowd's clip, and the error was
/// that `--crowd` is required. The mistake is the missing `-o`.
#[test]
fn a_forgotten_o_is_named_as_such_not_as_a_missing_crowd() {
    let walk = walk();
    let (msg, usage) = usage_error(&["render", &walk, "out.png"]);
    assert!(
        msg.contains("-o is missing") && msg.contains("-o out.png"),
        "{msg}"
    );
    assert!(!msg.contains("--crowd <N>"), "{msg}");
    assert!(usage.starts_with("usage: vkskin render "), "{usage}");
    // Without a second file it is clap's own message.
    let (msg, _) = usage_error(&["render", &walk]);
    assert!(msg.contains("--output <OUTPUT>"), "{msg}");
}

/// The same mistake on the commands that take one file: `skin walk.bvh out.obj` said only
/// "unexpected argument 'out.obj' found".
#[test]
fn a_forgotten_o_on_a_one_file_command_is_named_too() {
    let walk = walk();
    for (args, file) in [
        (
            vec!["skin", walk.as_str(), "out.obj", "--frame", "0"],
            "out.obj",
        ),
        (vec!["mannequin", walk.as_str(), "M.obj"], "M.obj"),
        (vec!["demo-bvh", "x.bvh"], "x.bvh"),
    ] {
        let (msg, usage) = usage_error(&args);
        assert!(
            msg.contains("-o is missing") && msg.contains(&format!("-o {file}")),
            "{args:?}: {msg}"
        );
        assert!(usage.starts_with("usage: vkskin "), "{usage}");
    }
    // A command without -o keeps clap's message.
    let (msg, _) = usage_error(&["info", &walk, "extra.bvh"]);
    assert!(msg.contains("unexpected argument 'extra.bvh'"), "{msg}");
}

/// `--help > /dev/full` claimed success (exit 0) with nothing written.
#[test]
fn help_to_a_full_disk_is_an_error() {
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        eprintln!("skipped: no /dev/full here");
        return;
    };
    for args in [&["--help"][..], &["render", "--help"], &["--version"]] {
        let out = Command::new(env!("CARGO_BIN_EXE_vkskin"))
            .args(args)
            .stdout(full.try_clone().expect("dup /dev/full"))
            .output()
            .expect("run vkskin");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.contains("cannot write to standard output"),
            "{args:?}: {err}"
        );
    }
}

/// The help texts speak to users: no tracker numbers (`bench --help` said "(issue 11)"), and
/// what they state is what the program does.
#[test]
fn help_texts_name_no_issue_numbers_and_state_the_real_limits() {
    let mut commands: Vec<Vec<&str>> = vec![vec!["--help"]];
    for sub in [
        "info",
        "pose",
        "demo",
        "demo-bvh",
        "bind",
        "skin",
        "mannequin",
        "render",
        "view",
        "devices",
        "bench",
    ] {
        commands.push(vec![sub, "--help"]);
    }
    for args in &commands {
        let out = vkskin(args);
        assert_eq!(out.status.code(), Some(0), "{args:?}");
        let text = String::from_utf8_lossy(&out.stdout).to_lowercase();
        assert!(
            !text.contains("issue"),
            "{args:?} names a tracker issue:\n{text}"
        );
    }
    // `bench --frames`: the help and the check agree (it said 1 and refused under 10).
    let help = String::from_utf8_lossy(&vkskin(&["bench", "--help"]).stdout).into_owned();
    assert!(help.contains("10 to 100,000"), "{help}");
    let out = vkskin(&["bench", "--frames", "9"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--frames 9: must be 10 to 100000"), "{err}");
    // `--up`: every axis the program takes is documented, signed ones included.
    for sub in ["bind", "mannequin", "skin", "render"] {
        let help = String::from_utf8_lossy(&vkskin(&[sub, "--help"]).stdout).into_owned();
        assert!(
            help.contains("x, y or z, optionally signed"),
            "{sub}: {help}"
        );
    }
}

/// `--up x` and `--up -z` do what the help says: x was taken without a word in the help, and
/// `-z` was refused as an unknown flag.
#[test]
fn every_up_axis_is_taken_as_documented() {
    let walk = walk();
    for (up, shown) in [("x", "+X"), ("-z", "-Z"), ("y", "+Y"), ("-Y", "-Y")] {
        let out = vkskin(&["bind", &walk, "--detail", "500", "--up", up]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert_eq!(
            out.status.code(),
            Some(0),
            "--up {up}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            text.contains(&format!("BVH into mesh frame: up {shown} -> +Y")),
            "--up {up}: {text}"
        );
    }
    let (msg, _) = usage_error(&["bind", &walk, "--up", "w"]);
    assert!(msg.contains("expected"), "{msg}");
}

/// `vkskin walk.bvh` said "unrecognized subcommand" with no hint; `help --help` said
/// "unrecognized subcommand '--help'"; `--frame 1e3` said "invalid digit found in string".
#[test]
fn a_file_as_the_command_help_help_and_whole_numbers_are_explained() {
    let walk = walk();
    let (msg, _) = usage_error(&["walk.bvh"]);
    assert!(
        msg.contains(
            "'walk.bvh' is not a command: try vkskin info walk.bvh or vkskin render \
                      walk.bvh -o out.png"
        ),
        "{msg}"
    );
    // An existing file, whatever its name.
    let manifest = format!("{}/Cargo.toml", env!("CARGO_MANIFEST_DIR"));
    let (msg, _) = usage_error(&[&manifest]);
    assert!(msg.contains("is not a command: try vkskin info"), "{msg}");
    // Not a file and not .bvh: clap's own line.
    let (msg, _) = usage_error(&["frobnicate"]);
    assert!(!msg.contains("is not a command"), "{msg}");
    for args in [&["help", "--help"][..], &["help", "render", "--help"]] {
        let out = vkskin(args);
        assert_eq!(out.status.code(), Some(0), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("Usage: vkskin"),
            "{args:?}"
        );
    }
    let (msg, _) = usage_error(&["pose", &walk, "--frame", "1e3"]);
    assert!(
        msg.contains("expected a whole frame number") && !msg.contains("invalid digit"),
        "{msg}"
    );
    let (msg, _) = usage_error(&["demo-bvh", "--cycles", "2.5"]);
    assert!(
        msg.contains("expected a whole number") && !msg.contains("invalid digit"),
        "{msg}"
    );
    let (msg, _) = usage_error(&["render", &walk, "--frames", "1e3", "-o", "x.png"]);
    assert!(msg.contains("A..B, whole frame numbers"), "{msg}");
}
