//! The window viewer under Xvfb (a virtual X server), with validation on: `vkskin view` opens a
//! real window, presents frames through its swapchain on lavapipe, saves the last presented
//! picture and exits cleanly, teardown included. A second run resizes the window halfway, so
//! the swapchain (and the renderer's target) is recreated.
//!
//! Skipped, with a notice, where `Xvfb` is not installed (scripts/deps.sh installs it).
//! Screenshots are written under `target/gpu-test-output/` so a person can look.

use std::io::BufRead as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// An Xvfb server on its own display, killed when dropped (a failed assertion included).
struct Xvfb {
    child: Child,
    display: String,
}

impl Drop for Xvfb {
    /// SIGTERM first, so that the server removes its socket and lock file (a SIGKILLed one
    /// leaves them, and stale sockets use up the displays `start_xvfb` tries).
    fn drop(&mut self) {
        #[cfg(unix)]
        if let Ok(pid) = i32::try_from(self.child.id()) {
            // SAFETY: a signal to our own child, which has not been waited for yet.
            unsafe {
                libc::kill(pid, libc::SIGTERM);
            }
            let started = Instant::now();
            while started.elapsed() < Duration::from_secs(2) {
                if let Ok(Some(_)) = self.child.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn on_path(program: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|paths| std::env::split_paths(&paths).any(|dir| dir.join(program).is_file()))
}

/// Starts Xvfb on a free display near one derived from the process id (`salt` keeps the two
/// tests of this file apart) and waits for its socket.
fn start_xvfb(salt: u32) -> Option<Xvfb> {
    if !on_path("Xvfb") {
        eprintln!("skipped: Xvfb is not installed (run scripts/deps.sh)");
        return None;
    }
    let base = 200 + (std::process::id() % 300) * 2 + salt;
    for n in (base..).step_by(600).take(8) {
        let socket = PathBuf::from(format!("/tmp/.X11-unix/X{n}"));
        if socket.exists() || Path::new(&format!("/tmp/.X{n}-lock")).exists() {
            continue;
        }
        let child = Command::new("Xvfb")
            .arg(format!(":{n}"))
            .args(["-screen", "0", "800x600x24", "-nolisten", "tcp"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start Xvfb");
        let mut server = Xvfb {
            child,
            display: format!(":{n}"),
        };
        let started = Instant::now();
        while started.elapsed() < Duration::from_secs(10) {
            if socket.exists() {
                return Some(server);
            }
            if let Ok(Some(_)) = server.child.try_wait() {
                break; // it lost a race for this display: try the next
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    panic!("could not start Xvfb on a free display");
}

/// Runs `vkskin view` on the display under validation and waits (at most a minute) for it.
fn view(xvfb: &Xvfb, args: &[&str]) -> Output {
    view_in(xvfb, Path::new(env!("CARGO_MANIFEST_DIR")), args)
}

/// [`view`] in the folder `dir` (where the S key's screenshots go).
fn view_in(xvfb: &Xvfb, dir: &Path, args: &[&str]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .current_dir(dir)
        .env("DISPLAY", &xvfb.display)
        .env_remove("WAYLAND_DISPLAY") // winit would prefer Wayland
        .env("VKSKIN_VALIDATION", "1")
        .arg("view")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run vkskin");
    let started = Instant::now();
    while child.try_wait().expect("wait for vkskin").is_none() {
        if started.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("vkskin's output");
    eprintln!("{}", String::from_utf8_lossy(&out.stdout));
    eprintln!("{}", String::from_utf8_lossy(&out.stderr));
    out
}

fn screenshot_path(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/gpu-test-output");
    std::fs::create_dir_all(&dir).expect("create target/gpu-test-output");
    let path = dir.join(name);
    let _ = std::fs::remove_file(&path);
    path
}

/// Exit 0, validation really on, not one warning or error on stderr, the screenshot reported.
fn assert_clean(out: &Output, shot: &Path) {
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "vkskin view failed: {}", out.status);
    assert!(
        stdout.contains("validation on"),
        "VK_LAYER_KHRONOS_validation must be installed for tests"
    );
    let problems: Vec<&str> = stderr
        .lines()
        .filter(|l| l.contains("warn") || l.contains("error"))
        .collect();
    assert!(
        problems.is_empty(),
        "validation or other warnings: {problems:#?}"
    );
    assert!(
        stdout.contains(&format!("screenshot: {}", shot.display())),
        "the screenshot's path is said on stdout"
    );
}

/// Pixels of the figure: clay is warm (red well above blue); the ground is grey and the
/// background blue-grey.
fn figure_pixels(img: &image::RgbaImage) -> usize {
    img.pixels()
        .filter(|p| p[0] as i32 > p[2] as i32 + 25)
        .count()
}

#[test]
fn the_window_presents_the_figure_and_saves_its_last_frame() {
    let Some(xvfb) = start_xvfb(0) else { return };
    let shot = screenshot_path("view-walk.png");
    let out = view(
        &xvfb,
        &[
            "examples/walk.bvh",
            "--size",
            "320x240",
            "--exit-after-frames",
            "30",
            "--screenshot",
            shot.to_str().expect("a UTF-8 path"),
        ],
    );
    assert_clean(&out, &shot);
    let img = image::open(&shot)
        .expect("the screenshot is a PNG")
        .to_rgba8();
    assert_eq!(img.dimensions(), (320, 240));
    let figure = figure_pixels(&img);
    // The walking figure covers a few percent of the frame (whole-path framing); 0.5% is far
    // above what antialiased edges alone would give and far below the figure itself.
    assert!(
        figure > 320 * 240 / 200,
        "only {figure} clay pixels in {}",
        shot.display()
    );
    // Something besides the background: the ground.
    let background = img.get_pixel(0, 0);
    let other = img.pixels().filter(|p| *p != background).count();
    assert!(other > 320 * 240 / 4, "the picture is mostly background");
}

#[test]
fn a_resized_window_gets_a_new_swapchain() {
    let Some(xvfb) = start_xvfb(1) else { return };
    let shot = screenshot_path("view-resized.png");
    let out = view(
        &xvfb,
        &[
            "examples/walk.bvh",
            "--size",
            "320x240",
            "--bones",
            "--exit-after-frames",
            "24",
            "--resize-to",
            "400x200",
            "--screenshot",
            shot.to_str().expect("a UTF-8 path"),
        ],
    );
    assert_clean(&out, &shot);
    let img = image::open(&shot)
        .expect("the screenshot is a PNG")
        .to_rgba8();
    // The last frame was drawn at the new size: the swapchain and the target were recreated.
    assert_eq!(img.dimensions(), (400, 200));
    assert!(figure_pixels(&img) > 400 * 200 / 200, "{}", shot.display());
    // The bones overlay is cyan: green and blue well above red.
    let cyan = img
        .pixels()
        .filter(|p| p[1] as i32 > p[0] as i32 + 80 && p[2] as i32 > p[0] as i32 + 80)
        .count();
    assert!(cyan > 50, "only {cyan} bone pixels in {}", shot.display());
}

fn walk_bvh() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/walk.bvh")
        .to_str()
        .expect("a UTF-8 path")
        .to_string()
}

/// The lines of stderr that are not the loader's or the layer's chatter.
fn stderr_lines(out: &Output) -> Vec<String> {
    String::from_utf8_lossy(&out.stderr)
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(str::to_string)
        .collect()
}

/// Issue 10: a screenshot that cannot be written (here the S key's, taken by a test hook, in
/// `/proc`, where nobody can create a file, root included) is one warning, and the viewer goes
/// on: it presents the rest of its frames and saves the last one where `--screenshot` says.
#[test]
fn an_unwritable_screenshot_is_one_warning_and_the_viewer_goes_on() {
    let Some(xvfb) = start_xvfb(2) else { return };
    let shot = screenshot_path("view-after-a-failed-screenshot.png");
    let out = view_in(
        &xvfb,
        Path::new("/proc"),
        &[
            &walk_bvh(),
            "--size",
            "160x120",
            "--exit-after-frames",
            "12",
            "--screenshot-at",
            "3",
            "--screenshot",
            shot.to_str().expect("a UTF-8 path"),
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let lines = stderr_lines(&out);
    assert_eq!(lines.len(), 1, "{lines:#?}");
    assert!(
        lines[0].starts_with("warning: ")
            && lines[0].contains("vkskin-screenshot-0001.png")
            && lines[0].contains("the viewer goes on"),
        "{lines:#?}"
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains(&format!("screenshot: {}", shot.display())),
        "the viewer went on to its last frame: {stdout}"
    );
    assert!(shot.exists());
}

/// The screenshot the command was asked for (`--screenshot`) is its output: failing to write
/// it is an error, one line, exit 2.
#[test]
fn an_unwritable_asked_for_screenshot_is_an_error() {
    let Some(xvfb) = start_xvfb(3) else { return };
    let out = view(
        &xvfb,
        &[
            "examples/walk.bvh",
            "--size",
            "160x120",
            "--exit-after-frames",
            "3",
            "--screenshot",
            "/proc/vkskin-view-test.png",
        ],
    );
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let lines = stderr_lines(&out);
    assert_eq!(lines.len(), 1, "{lines:#?}");
    assert!(
        lines[0].starts_with("vkskin: ") && lines[0].contains("/proc/vkskin-view-test.png"),
        "{lines:#?}"
    );
}

/// Issue 10: the X server going away under a running viewer is one vkskin line and exit 2
/// (it was Xlib's text and exit 1, or a panic in winit).
#[test]
fn a_lost_x_connection_is_one_line_and_exit_2() {
    let Some(xvfb) = start_xvfb(4) else { return };
    let mut child = Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("DISPLAY", &xvfb.display)
        .env_remove("WAYLAND_DISPLAY")
        .env("VKSKIN_VALIDATION", "1")
        .args(["view", "examples/walk.bvh", "--size", "160x120"])
        .args(["--exit-after-frames", "1000000"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run vkskin");
    // "viewing ..." comes once the window is open and the first frames are on their way.
    let mut stdout = std::io::BufReader::new(child.stdout.take().expect("piped"));
    let mut first = String::new();
    stdout.read_line(&mut first).expect("vkskin's first line");
    assert!(first.starts_with("viewing "), "{first}");
    std::thread::sleep(Duration::from_millis(500));
    drop(xvfb); // kills the X server
    let started = Instant::now();
    while child.try_wait().expect("wait for vkskin").is_none() {
        if started.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            panic!("the viewer did not end when its X server did");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("vkskin's output");
    let lines = stderr_lines(&out);
    assert_eq!(out.status.code(), Some(2), "{lines:#?}");
    assert_eq!(lines.len(), 1, "{lines:#?}");
    assert!(
        lines[0].starts_with("vkskin: ") && lines[0].contains("connection to the X server"),
        "{lines:#?}"
    );
}

/// Issue 10: `view` with no display at all says so in one line and names `xvfb-run`, without
/// winit's source path. Needs no X server.
#[test]
fn no_display_is_one_line_naming_xvfb_run() {
    let out = Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .args(["view", "examples/walk.bvh"])
        .output()
        .expect("run vkskin");
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let lines = stderr_lines(&out);
    assert_eq!(lines.len(), 1, "{lines:#?}");
    assert!(
        lines[0].starts_with("vkskin: no display") && lines[0].contains("xvfb-run"),
        "{lines:#?}"
    );
    assert!(!lines[0].contains(".rs:"), "{lines:#?}");

    // A display that names no running server: one line, winit's reason without its source path.
    let out = Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("DISPLAY", ":9873")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .args(["view", "examples/walk.bvh"])
        .output()
        .expect("run vkskin");
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let lines = stderr_lines(&out);
    assert_eq!(lines.len(), 1, "{lines:#?}");
    assert!(
        lines[0].starts_with("vkskin: cannot open a window (")
            && lines[0].contains(":9873")
            && lines[0].contains("xvfb-run"),
        "{lines:#?}"
    );
    assert!(!lines[0].contains(".rs:"), "{lines:#?}");
}

/// The viewer in a blended mode (`--blend dualquat`, the bones overlay on): the blended vertices
/// and their bones overlay go up next to the rigid ones, and the figure is drawn, under
/// validation, as in the rigid mode.
#[test]
fn the_viewer_draws_a_blended_mode_with_its_bones() {
    let Some(xvfb) = start_xvfb(9) else { return };
    let shot = screenshot_path("view-dualquat.png");
    let out = view(
        &xvfb,
        &[
            "examples/walk.bvh",
            "--size",
            "320x240",
            "--blend",
            "dualquat",
            "--bones",
            "--exit-after-frames",
            "10",
            "--screenshot",
            shot.to_str().expect("a UTF-8 path"),
        ],
    );
    assert_clean(&out, &shot);
    let img = image::open(&shot)
        .expect("the screenshot is a PNG")
        .to_rgba8();
    let figure = figure_pixels(&img);
    assert!(
        figure > 320 * 240 / 200,
        "only {figure} clay pixels in {}",
        shot.display()
    );
}

/// `view --crowd 16` (a fixed seed): the crowd drawn onto the window's swapchain image, under
/// validation. Keys go in through the `--press-at` hook, as a person's would: C (culling off and
/// on again), the keys that mean nothing for a crowd (B, J, M, F: a note in the title, no
/// error), Space, →, +, R, then S (a screenshot into the current folder) and Esc, which exits 0.
/// The screenshot has clay-coloured figures in several places, not one.
#[test]
fn the_viewer_draws_a_crowd_and_its_keys_work() {
    let Some(xvfb) = start_xvfb(11) else { return };
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/gpu-test-output/view-crowd");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create target/gpu-test-output/view-crowd");
    let mut args = vec![
        walk_bvh(),
        "--crowd".into(),
        "16".into(),
        "--seed".into(),
        "7".into(),
        "--size".into(),
        "320x240".into(),
    ];
    for press in [
        "3:c", "4:b", "4:j", "5:m", "5:f", "6:c", "7:Space", "8:Right", "9:Space", "10:+", "11:r",
        "14:s", "18:Esc",
    ] {
        args.push("--press-at".into());
        args.push(press.into());
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = view_in(&xvfb, &dir, &args);
    let shot = dir.join("vkskin-screenshot-0001.png");
    assert_clean(&out, &shot);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.starts_with("viewing a crowd of 16 "),
        "the first line says it is a crowd: {stdout}"
    );
    let lines = stderr_lines(&out);
    assert!(lines.is_empty(), "nothing on stderr: {lines:#?}");
    let img = image::open(&shot)
        .expect("the screenshot is a PNG")
        .to_rgba8();
    assert_eq!(img.dimensions(), (320, 240));
    let figure = figure_pixels(&img);
    assert!(
        figure > 320 * 240 / 100,
        "only {figure} clay pixels in {}",
        shot.display()
    );
    // Figures in more than one place: clay in at least 4 of the 8 × 6 cells of 40 × 40 pixels
    // (one figure, framed alone, would fill one or two columns of cells).
    let mut cells = std::collections::HashSet::new();
    for (x, y, p) in img.enumerate_pixels() {
        if p[0] as i32 > p[2] as i32 + 25 {
            cells.insert((x / 40, y / 40));
        }
    }
    let columns: std::collections::HashSet<u32> = cells.iter().map(|c| c.0).collect();
    assert!(
        cells.len() >= 4 && columns.len() >= 3,
        "clay in only {} cells ({} columns) of {}",
        cells.len(),
        columns.len(),
        shot.display()
    );
}

/// `--crowd` and what it needs: MORE and the crowd's flags need --crowd, and the one-figure
/// flags --bones and --follow are refused with it. Needs no X server (clap says so first).
#[test]
fn the_viewers_crowd_flags_are_checked() {
    for args in [
        &["view", "examples/walk.bvh", "examples/walk.bvh"][..],
        &["view", "examples/walk.bvh", "--seed", "3"],
        &["view", "examples/walk.bvh", "--crowd", "4", "--bones"],
        &["view", "examples/walk.bvh", "--crowd", "4", "--follow"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_vkskin"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .env_remove("WAYLAND_SOCKET")
            .args(args)
            .output()
            .expect("run vkskin");
        assert_eq!(out.status.code(), Some(2), "{args:?}: {out:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("--crowd"),
            "{args:?}: the error names --crowd: {stderr}"
        );
    }
    // A bad count is reported before any window is opened.
    let out = Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .args(["view", "examples/walk.bvh", "--crowd", "0"])
        .output()
        .expect("run vkskin");
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let lines = stderr_lines(&out);
    assert_eq!(lines.len(), 1, "{lines:#?}");
    assert!(!lines[0].contains("no display"), "{lines:#?}");
}
