//! Outputs as a user meets them: a render killed mid-way or a disk that fills never leaves a
//! truncated file under the final name, never destroys an older one, and never prints "wrote".
//!
//! - SIGTERM and SIGINT during `render --all -o x.gif`: exit 143 / 130, the older `x.gif` is
//!   byte for byte what it was, and no temporary file is left in the folder.
//! - A full disk (a 64 KiB tmpfs, mounted by the test; it needs root, as CI runs, and is skipped
//!   with a note otherwise): `render` and `mannequin` exit 2 with one line naming the file, and
//!   the older file stays.
//!
//! Every render runs under the validation layer (`VKSKIN_VALIDATION=1`).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn walk() -> String {
    format!("{}/examples/walk.bvh", env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli_output-{name}"));
    let _ = Command::new("umount")
        .arg(&dir)
        .stderr(Stdio::null())
        .status();
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn vkskin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_vkskin"));
    c.env("VKSKIN_VALIDATION", "1").env("VKSKIN_LOG", "warn");
    c
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("read scratch dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// An older output that must survive: not a GIF at all, so any change shows.
const OLD: &[u8] = b"an older x.gif that must survive\n";

/// Starts a long render into `dir/x.gif`, waits until its temporary file has data in it (the
/// render is under way and has written pictures), sends `signal`, and checks the aftermath.
#[cfg(unix)]
fn killed_mid_render(name: &str, signal: libc::c_int, code: i32) {
    let dir = scratch(name);
    let gif = dir.join("x.gif");
    std::fs::write(&gif, OLD).expect("older file");
    let mut child = vkskin()
        .args([
            "render",
            &walk(),
            "--all",
            "--quiet",
            "--size",
            "200x150",
            "-o",
        ])
        .arg(&gif)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vkskin");

    let started = Instant::now();
    let temp = loop {
        let temp = std::fs::read_dir(&dir)
            .expect("read dir")
            .map(|e| e.expect("entry").path())
            .find(|p| p != &gif);
        if let Some(t) = temp.filter(|t| std::fs::metadata(t).is_ok_and(|m| m.len() > 0)) {
            break t;
        }
        if let Some(status) = child.try_wait().expect("poll") {
            panic!("the render ended ({status}) before it wrote a picture; make it longer");
        }
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "no temporary file after 300 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    // SAFETY: sending a signal to our own child, whose pid is valid until we wait for it.
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, signal) }, 0);
    let out = child.wait_with_output().expect("wait");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(code),
        "status {}; stderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!stdout.contains("wrote"), "{stdout}");
    assert_eq!(
        std::fs::read(&gif).expect("older file"),
        OLD,
        "x.gif changed"
    );
    assert!(!temp.exists(), "{} was left behind", temp.display());
    assert_eq!(names(&dir), ["x.gif"]);
}

#[cfg(unix)]
#[test]
fn sigterm_mid_render_leaves_the_older_gif_and_no_temporary_file() {
    killed_mid_render("sigterm", libc::SIGTERM, 143);
}

#[cfg(unix)]
#[test]
fn sigint_mid_render_leaves_the_older_gif_and_no_temporary_file() {
    killed_mid_render("sigint", libc::SIGINT, 130);
}

/// A tmpfs of 64 KiB mounted at a scratch folder, unmounted on drop. `None` (with a note)
/// where mounting is not allowed.
struct SmallDisk(PathBuf);

impl SmallDisk {
    fn mount(name: &str) -> Option<SmallDisk> {
        let dir = scratch(name);
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs"])
            .arg(&dir)
            .output();
        match out {
            Ok(o) if o.status.success() => Some(SmallDisk(dir)),
            Ok(o) => {
                eprintln!(
                    "skipped the full-disk test: cannot mount a tmpfs (needs root): {}",
                    String::from_utf8_lossy(&o.stderr).trim()
                );
                None
            }
            Err(e) => {
                eprintln!("skipped the full-disk test: cannot run mount: {e}");
                None
            }
        }
    }

    /// Fills the disk but for about `free` bytes.
    fn fill_leaving(&self, free: u64) {
        let path = self.0.join("filler");
        let mut f = std::fs::File::create(&path).expect("filler");
        let block = [0u8; 4096];
        while f.write_all(&block).is_ok() {}
        let len = f.metadata().expect("filler size").len();
        f.set_len(len.saturating_sub(free)).expect("shrink filler");
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_makes_render_exit_2_without_wrote_and_keeps_the_older_gif() {
    let Some(disk) = SmallDisk::mount("full-render") else {
        return;
    };
    let gif = disk.0.join("x.gif");
    std::fs::write(&gif, OLD).expect("older file");
    disk.fill_leaving(4096);
    let out = vkskin()
        .args([
            "render",
            &walk(),
            "--frames",
            "0..10",
            "--size",
            "64x48",
            "-o",
        ])
        .arg(&gif)
        .output()
        .expect("run vkskin");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stdout}{stderr}");
    assert!(
        !stdout.contains("wrote") && !stderr.contains("wrote"),
        "{stdout}{stderr}"
    );
    assert!(
        stderr.contains("x.gif"),
        "the error names the file: {stderr}"
    );
    assert_eq!(std::fs::read(&gif).expect("older file"), OLD);
    assert_eq!(names(&disk.0), ["filler", "x.gif"]);
}

#[test]
fn a_full_disk_makes_mannequin_exit_2_and_keeps_the_older_obj() {
    let Some(disk) = SmallDisk::mount("full-mannequin") else {
        return;
    };
    let obj = disk.0.join("m.obj");
    std::fs::write(&obj, OLD).expect("older file");
    disk.fill_leaving(4096);
    let out = vkskin()
        .args(["mannequin", &walk(), "-o"])
        .arg(&obj)
        .output()
        .expect("run vkskin");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("m.obj"), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "one line: {stderr}");
    assert_eq!(std::fs::read(&obj).expect("older file"), OLD);
    assert_eq!(names(&disk.0), ["filler", "m.obj"]);
}
