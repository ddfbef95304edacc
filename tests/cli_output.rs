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

mod common;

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
    assert_eq!(common::names(&dir), ["x.gif"]);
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
    assert_eq!(common::names(&disk.0), ["filler", "x.gif"]);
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
    assert_eq!(common::names(&disk.0), ["filler", "m.obj"]);
}

// ---- what is at the name: stdout, FIFOs, symlinks, long names, older PNG sequences ----------

/// What a finished `vkskin` run gave: its exit status and what it printed.
struct Ran {
    status: std::process::ExitStatus,
    stdout: Vec<u8>,
    stderr: String,
}

/// Runs `command` with stdout and stderr captured; kills it after `secs` seconds (and panics),
/// so that no test can hang on a program that waits for a reader that never comes.
fn run_bounded(mut command: Command, secs: u64) -> Ran {
    let mut child = command
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vkskin");
    let mut out = child.stdout.take().expect("stdout");
    let mut err = child.stderr.take().expect("stderr");
    let out = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = std::io::Read::read_to_end(&mut out, &mut v);
        v
    });
    let err = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = std::io::Read::read_to_end(&mut err, &mut v);
        String::from_utf8_lossy(&v).into_owned()
    });
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("poll") {
            break status;
        }
        if started.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("vkskin ran over {secs} s: killed");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Ran {
        status,
        stdout: out.join().expect("stdout reader"),
        stderr: err.join().expect("stderr reader"),
    }
}

/// `vkskin skin walk.bvh --frame 0 -o OUT` (a CPU-only command that writes a 1-2 MB OBJ).
fn skin_to(out: &Path) -> Command {
    let mut c = vkskin();
    c.args(["skin", &walk(), "--frame", "0", "-o"]).arg(out);
    c
}

/// The OBJ `skin` writes to a regular file, to compare other outputs with.
fn reference_obj(dir: &Path) -> Vec<u8> {
    let path = dir.join("reference.obj");
    let ran = run_bounded(skin_to(&path), 120);
    assert!(ran.status.success(), "{}", ran.stderr);
    let bytes = std::fs::read(&path).expect("reference OBJ");
    std::fs::remove_file(&path).expect("remove reference");
    bytes
}

/// `-o /dev/stdout` and its other spellings write the OBJ into stdout itself, and only the
/// OBJ: the summary line goes to stderr. (Before: the name was replaced by a regular file; as
/// root, the system's `/dev/stdout` itself. The checks run the harmless spellings first: a
/// symlink to /dev/stdout in a scratch folder, /dev/fd/1, /proc/self/fd/1.)
#[cfg(unix)]
#[test]
fn skin_to_dev_stdout_writes_the_obj_and_nothing_else_to_stdout() {
    let dir = scratch("stdout");
    let reference = reference_obj(&dir);
    let link = dir.join("out.obj");
    std::os::unix::fs::symlink("/dev/stdout", &link).expect("symlink");
    for out in [
        link.clone(),
        PathBuf::from("/dev/fd/1"),
        PathBuf::from("/proc/self/fd/1"),
        PathBuf::from("/dev/stdout"),
    ] {
        let ran = run_bounded(skin_to(&out), 120);
        assert!(
            ran.status.success(),
            "-o {}: {}: {}",
            out.display(),
            ran.status,
            ran.stderr
        );
        assert!(
            ran.stdout == reference,
            "-o {}: stdout is not the OBJ ({} bytes, {} expected); stderr: {}",
            out.display(),
            ran.stdout.len(),
            reference.len(),
            ran.stderr
        );
        assert!(
            ran.stderr.contains("vertices"),
            "-o {}: the summary goes to stderr: {}",
            out.display(),
            ran.stderr
        );
    }
    assert!(
        std::fs::symlink_metadata(&link)
            .expect("link")
            .file_type()
            .is_symlink(),
        "the symlink stays"
    );
    assert_eq!(common::names(&dir), ["out.obj"]);
}

/// `skin -o /dev/stdout | head -c 100`: the reader goes away early, and vkskin ends quietly
/// (SIGPIPE, as other Unix tools), with no error line and no panic.
#[cfg(unix)]
#[test]
fn skin_to_dev_stdout_into_a_pipe_closed_early_ends_quietly() {
    use std::io::Read;
    use std::os::unix::process::ExitStatusExt;
    let mut child = skin_to(Path::new("/dev/stdout"))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vkskin");
    let mut head = [0u8; 100];
    child
        .stdout
        .take()
        .expect("stdout")
        .read_exact(&mut head)
        .expect("the first 100 bytes");
    // The pipe's read end is closed here (the ChildStdout was dropped).
    assert!(head.starts_with(b"#") || head.starts_with(b"v") || head.starts_with(b"o"));
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("poll") {
            break s;
        }
        if started.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("vkskin did not end after its reader went away");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let mut stderr = String::new();
    let _ = child
        .stderr
        .take()
        .expect("stderr")
        .read_to_string(&mut stderr);
    assert!(
        status.success() || status.signal() == Some(libc::SIGPIPE),
        "{status}: {stderr}"
    );
    assert!(
        !stderr.contains("panicked") && !stderr.contains("cannot"),
        "{stderr}"
    );
}

/// `skin -o FIFO` writes into the FIFO for its reader, and the FIFO stays. (Before: replaced by
/// a regular file, exit 0, and the reader waited forever.) Every wait is bounded.
#[cfg(unix)]
#[test]
fn skin_to_a_fifo_feeds_its_reader() {
    use std::os::unix::ffi::OsStrExt;
    use std::os::unix::fs::FileTypeExt;
    let dir = scratch("fifo");
    let reference = reference_obj(&dir);
    let fifo = dir.join("pipe.obj");
    let c = std::ffi::CString::new(fifo.as_os_str().as_bytes()).expect("path");
    // SAFETY: a NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo");
    let (send, receive) = std::sync::mpsc::channel();
    let reader = fifo.clone();
    std::thread::spawn(move || {
        let _ = send.send(std::fs::read(&reader));
    });
    let ran = run_bounded(skin_to(&fifo), 120);
    let read = receive.recv_timeout(Duration::from_secs(30));
    if read.is_err() {
        // Release the reader blocked in open (a read-write open counts as a writer).
        let _ = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(&fifo);
    }
    assert!(ran.status.success(), "{}: {}", ran.status, ran.stderr);
    let read = read
        .expect("the reader got its data within 30 s")
        .expect("read the FIFO");
    assert!(read == reference, "{} bytes through the FIFO", read.len());
    assert!(std::fs::symlink_metadata(&fifo)
        .expect("fifo")
        .file_type()
        .is_fifo());
    assert_eq!(common::names(&dir), ["pipe.obj"]);
}

/// Through the program: a symlink's target is replaced, keeping the link and the target's
/// 0640 mode; a symlink loop is one error line, exit 2, before any work. (Before: the link was
/// replaced by a 0644 regular file, and the loop too, exit 0.)
#[cfg(unix)]
#[test]
fn skin_through_a_symlink_keeps_the_link_and_the_mode_and_a_loop_is_one_error() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("symlink");
    let target = dir.join("target.obj");
    std::fs::write(&target, OLD).expect("old target");
    std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o640)).expect("chmod");
    let link = dir.join("link.obj");
    std::os::unix::fs::symlink("target.obj", &link).expect("symlink");
    let ran = run_bounded(skin_to(&link), 120);
    assert!(ran.status.success(), "{}", ran.stderr);
    let meta = std::fs::symlink_metadata(&link).expect("link");
    assert!(meta.file_type().is_symlink(), "the link stays a link");
    let target_meta = std::fs::metadata(&target).expect("target");
    assert_eq!(target_meta.permissions().mode() & 0o7777, 0o640);
    assert!(std::fs::read_to_string(&target)
        .expect("target")
        .contains("\nf "));

    let a = dir.join("a.obj");
    std::os::unix::fs::symlink("b.obj", &a).expect("a -> b");
    std::os::unix::fs::symlink("a.obj", dir.join("b.obj")).expect("b -> a");
    let ran = run_bounded(skin_to(&a), 120);
    assert_eq!(ran.status.code(), Some(2), "{}", ran.stderr);
    assert_eq!(ran.stderr.trim().lines().count(), 1, "{}", ran.stderr);
    assert!(
        ran.stderr.contains("a.obj") && ran.stderr.contains("symlink loop"),
        "{}",
        ran.stderr
    );
    assert!(ran.stdout.is_empty());
    assert!(std::fs::symlink_metadata(&a)
        .expect("a")
        .file_type()
        .is_symlink());
    assert_eq!(
        common::names(&dir),
        ["a.obj", "b.obj", "link.obj", "target.obj"]
    );
}

/// A 255-byte output name, the most a folder entry may have. (Before: "File name too long",
/// for the temporary name, from 237 bytes on.)
#[test]
fn skin_writes_a_name_of_255_bytes() {
    let dir = scratch("long-name");
    let name = "p".repeat(251) + ".obj";
    let ran = run_bounded(skin_to(&dir.join(&name)), 120);
    assert!(ran.status.success(), "{}", ran.stderr);
    assert_eq!(common::names(&dir), [name]);
}

/// `render --frames 0..2 -o frames/` into a folder of the user's own 10 frames (no manifest of
/// ours: `ffmpeg ... frame_%04d.png` writes these names): frames 4 to 10 are theirs and stay,
/// and the "wrote" line removes nothing. (Before: all 7 were deleted.)
///
/// Into the folder of an earlier 10-frame `render`: a render that fails half-way (frame 2's
/// name is taken by a folder) keeps the older sequence, every frame, and prints no "wrote";
/// the next complete one removes the tail, 4 to 10, less the frame the user replaced since
/// (frame 7), and the "wrote" line says so.
#[test]
fn render_into_an_older_longer_png_sequence_removes_only_its_own_tail_when_complete() {
    let dir = scratch("png-tail");
    let frames = dir.join("frames");
    let render = |frames: &Path, range: &str| {
        let mut c = vkskin();
        c.args([
            "render",
            &walk(),
            "--frames",
            range,
            "--fps",
            "30",
            "--quiet",
            "--size",
            "32x24",
            "-o",
        ])
        .arg(format!("{}/", frames.display()));
        run_bounded(c, 300)
    };
    let frame = |n: u32| frames.join(format!("frame_{n:04}.png"));

    // The user's own frames: none removed.
    std::fs::create_dir(&frames).expect("folder");
    for n in 1..=10 {
        std::fs::write(frame(n), OLD).expect("the user's frame");
    }
    let ran = render(&frames, "0..2");
    let stdout = String::from_utf8_lossy(&ran.stdout);
    assert!(ran.status.success(), "{}", ran.stderr);
    assert!(
        stdout.contains("wrote") && !stdout.contains("removed"),
        "{stdout}"
    );
    for n in 4..=10 {
        assert_eq!(std::fs::read(frame(n)).expect("the user's frame kept"), OLD);
    }

    // An earlier vkskin sequence of 10 frames.
    std::fs::remove_dir_all(&frames).expect("clear");
    let ran = render(&frames, "0..9");
    assert!(ran.status.success(), "{}", ran.stderr);
    let earlier: Vec<Vec<u8>> = (1..=10)
        .map(|n| std::fs::read(frame(n)).expect("a frame"))
        .collect();

    // Failing half-way: the older tail stays.
    std::fs::remove_file(frame(2)).expect("remove");
    std::fs::create_dir(frame(2)).expect("a folder in the way");
    let ran = render(&frames, "0..2");
    let stdout = String::from_utf8_lossy(&ran.stdout);
    assert_eq!(ran.status.code(), Some(2), "{stdout}{}", ran.stderr);
    assert!(!stdout.contains("wrote"), "{stdout}");
    // Frame 1 too: the new frames wait in the staging folder, and none moves when one cannot.
    for n in (1..=10).filter(|&n| n != 2) {
        assert_eq!(
            std::fs::read(frame(n)).expect("older frame kept"),
            earlier[n as usize - 1],
            "frame {n}"
        );
    }

    // Complete: the tail goes but for the frame the user replaced, and the line says so.
    std::fs::remove_dir(frame(2)).expect("clear the way");
    std::fs::remove_file(frame(7)).expect("remove");
    std::fs::write(frame(7), OLD).expect("the user's frame 7");
    let ran = render(&frames, "0..2");
    let stdout = String::from_utf8_lossy(&ran.stdout);
    assert!(ran.status.success(), "{}", ran.stderr);
    assert!(
        stdout.contains("wrote") && stdout.contains("removed 6 frames of an older"),
        "{stdout}"
    );
    assert_eq!(
        common::names(&frames),
        [
            ".vkskin-sequence",
            "frame_0001.png",
            "frame_0002.png",
            "frame_0003.png",
            "frame_0007.png"
        ]
    );
    assert_eq!(std::fs::read(frame(7)).expect("the user's frame 7"), OLD);
    for n in 1..=3 {
        let picture = image::open(frame(n)).expect("a PNG");
        assert_eq!((picture.width(), picture.height()), (32, 24));
    }
}

/// A new file gets `0666 & ~umask`, as from any other program; a replaced one keeps its own
/// mode, whatever the umask (here 077, which would make a new file 0600).
#[cfg(unix)]
#[test]
fn skin_gives_a_new_file_the_umask_and_a_replaced_one_its_own_mode() {
    use std::os::unix::fs::PermissionsExt;
    use std::os::unix::process::CommandExt;
    let dir = scratch("umask");
    let fresh = dir.join("new.obj");
    let kept = dir.join("kept.obj");
    std::fs::write(&kept, OLD).expect("old file");
    std::fs::set_permissions(&kept, std::fs::Permissions::from_mode(0o644)).expect("chmod");
    for path in [&fresh, &kept] {
        let mut c = skin_to(path);
        // SAFETY: umask is async-signal-safe, and all that runs between fork and exec here.
        unsafe {
            c.pre_exec(|| {
                libc::umask(0o077);
                Ok(())
            });
        }
        let ran = run_bounded(c, 120);
        assert!(ran.status.success(), "{}", ran.stderr);
    }
    let mode = |p: &Path| std::fs::metadata(p).expect("file").permissions().mode() & 0o7777;
    assert_eq!(mode(&fresh), 0o600);
    assert_eq!(mode(&kept), 0o644);
    assert_ne!(std::fs::read(&kept).expect("kept"), OLD, "replaced");
}

/// `demo-bvh -o /dev/fd/1`: the BVH in stdout, and its "wrote" line on stderr, not inside the
/// BVH. (Before: exit 2, "cannot create" a temporary file in /proc/self/fd.)
#[cfg(unix)]
#[test]
fn demo_bvh_to_stdout_keeps_its_wrote_line_out_of_the_bvh() {
    let mut c = vkskin();
    c.args(["demo-bvh", "--cycles", "1", "-o", "/dev/fd/1"]);
    let ran = run_bounded(c, 60);
    assert!(ran.status.success(), "{}", ran.stderr);
    let text = String::from_utf8(ran.stdout).expect("a BVH is text");
    assert!(
        text.starts_with("HIERARCHY"),
        "{}",
        &text[..text.len().min(80)]
    );
    assert!(!text.contains("wrote"), "the wrote line is in the data");
    assert!(text.trim_end().lines().count() > 30);
    assert!(ran.stderr.contains("wrote /dev/fd/1"), "{}", ran.stderr);
}

/// An older 20-frame PNG sequence, then a longer render into its folder stopped by `signal`
/// once its staging folder holds a frame: exit 128 + the signal, no "wrote", the older
/// sequence and its manifest byte for byte what they were, and nothing of the new one left
/// (no staging folder, no temporary file). (Before: each new frame replaced the older one of
/// its number as it was written, so the stopped render left new frames mixed with the old.)
#[cfg(unix)]
fn killed_mid_sequence(name: &str, signal: libc::c_int, code: i32) {
    let dir = scratch(name);
    let frames = dir.join("seq");
    let slash = format!("{}/", frames.display());
    let older = run_bounded(
        {
            let mut c = vkskin();
            c.args([
                "render",
                &walk(),
                "--frames",
                "0..19",
                "--size",
                "80x60",
                "--quiet",
                "-o",
            ])
            .arg(&slash);
            c
        },
        300,
    );
    assert!(older.status.success(), "{}", older.stderr);
    let before = common::files(&frames);
    assert_eq!(before.len(), 21, "20 frames and the manifest");

    let mut child = vkskin()
        .args([
            "render",
            &walk(),
            "--all",
            "--fps",
            "50",
            "--size",
            "640x480",
            "--quiet",
            "-o",
        ])
        .arg(&slash)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vkskin");
    let started = Instant::now();
    let stage = loop {
        let stage = std::fs::read_dir(&frames)
            .expect("read dir")
            .map(|e| e.expect("entry").path())
            .find(|p| p.is_dir());
        if let Some(s) = stage.filter(|s| {
            std::fs::read_dir(s).is_ok_and(|mut d| {
                d.any(|e| e.is_ok_and(|e| e.file_name().to_string_lossy().starts_with("frame_")))
            })
        }) {
            break s;
        }
        if let Some(status) = child.try_wait().expect("poll") {
            panic!("the render ended ({status}) before it staged a frame; make it longer");
        }
        if started.elapsed() > Duration::from_secs(300) {
            let _ = child.kill();
            panic!("no staged frame after 300 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    assert!(
        stage
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with(".vkskin-seq.")),
        "{}",
        stage.display()
    );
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
    assert!(!stage.exists(), "{} was left behind", stage.display());
    assert!(
        common::files(&frames) == before,
        "the older sequence changed"
    );
    assert_eq!(
        common::names(&frames).len(),
        21,
        "{:?}",
        common::names(&frames)
    );
}

#[cfg(unix)]
#[test]
fn sigint_mid_png_sequence_leaves_the_older_sequence_whole_and_nothing_new() {
    killed_mid_sequence("seq-sigint", libc::SIGINT, 130);
}

#[cfg(unix)]
#[test]
fn sigterm_mid_png_sequence_leaves_the_older_sequence_whole_and_nothing_new() {
    killed_mid_sequence("seq-sigterm", libc::SIGTERM, 143);
}

/// `-o -` is standard output, as for most Unix tools: `skin` writes the OBJ there (the summary
/// to stderr) and no file named `-`. A picture has no format to take from `-`: one line, exit
/// 2, nothing created. (Before: a file `-` for `skin`, and a folder `-` for `render`'s clip.)
#[cfg(unix)]
#[test]
fn dash_is_stdout_for_text_and_refused_for_pictures() {
    let dir = scratch("dash");
    let reference = reference_obj(&dir);
    let mut c = skin_to(Path::new("-"));
    c.current_dir(&dir);
    let ran = run_bounded(c, 120);
    assert!(ran.status.success(), "{}", ran.stderr);
    assert!(
        ran.stdout == reference,
        "stdout is not the OBJ; {}",
        ran.stderr
    );
    assert!(ran.stderr.contains("vertices"), "{}", ran.stderr);
    assert!(common::names(&dir).is_empty(), "{:?}", common::names(&dir));
    for pictures in [["--frame", "0"], ["--frames", "0..3"]] {
        let mut c = vkskin();
        c.args(["render", &walk()])
            .args(pictures)
            .args(["-o", "-"])
            .current_dir(&dir);
        let ran = run_bounded(c, 120);
        assert_eq!(ran.status.code(), Some(2), "{}", ran.stderr);
        assert_eq!(ran.stderr.lines().count(), 1, "{}", ran.stderr);
        assert!(
            ran.stderr.contains("-: ") && ran.stderr.contains("symlink"),
            "{}",
            ran.stderr
        );
        assert!(ran.stdout.is_empty());
        assert!(common::names(&dir).is_empty(), "{:?}", common::names(&dir));
    }
}

/// A file name with a control character (an escape sequence) is shown escaped in an output
/// error, never raw: `q\x1bx.jpg`, and a missing folder `no\x1bpe`. (Before: the ESC byte went
/// to the terminal as it was.)
#[test]
fn output_errors_show_control_characters_escaped() {
    let dir = scratch("escaped");
    let mut c = vkskin();
    c.args(["render", &walk(), "--frame", "0", "-o", "q\u{1b}x.jpg"])
        .current_dir(&dir);
    let ran = run_bounded(c, 120);
    assert_eq!(ran.status.code(), Some(2), "{}", ran.stderr);
    assert!(!ran.stderr.contains('\u{1b}'), "{:?}", ran.stderr);
    assert!(ran.stderr.contains("q\\x1bx.jpg: "), "{}", ran.stderr);
    let mut c = skin_to(Path::new("no\u{1b}pe/x.obj"));
    c.current_dir(&dir);
    let ran = run_bounded(c, 120);
    assert_eq!(ran.status.code(), Some(2), "{}", ran.stderr);
    assert!(!ran.stderr.contains('\u{1b}'), "{:?}", ran.stderr);
    assert!(
        ran.stderr.contains("no\\x1bpe/x.obj: ") && ran.stderr.contains("no\\x1bpe does not exist"),
        "{}",
        ran.stderr
    );
}

/// One picture to a name without an extension that is there and no folder (`/dev/full`, a
/// FIFO) is told what to name, not that the name "cannot hold a PNG sequence", which it never
/// asked for: a .png for one picture, and a symlink with the extension for a device.
#[cfg(unix)]
#[test]
fn one_picture_to_a_device_without_extension_is_told_what_to_name() {
    let dir = scratch("no-extension");
    let fifo = dir.join("fifo");
    mkfifo_at(&fifo);
    for out in [PathBuf::from("/dev/full"), fifo] {
        if !out.exists() {
            continue;
        }
        let mut c = vkskin();
        c.args(["render", &walk(), "--frame", "0", "-o"]).arg(&out);
        let ran = run_bounded(c, 120);
        assert_eq!(ran.status.code(), Some(2), "{}", ran.stderr);
        assert_eq!(ran.stderr.lines().count(), 1, "{}", ran.stderr);
        assert!(!ran.stderr.contains("cannot hold"), "{}", ran.stderr);
        assert!(
            ran.stderr.contains("a .png (one picture)") && ran.stderr.contains("symlink"),
            "{}",
            ran.stderr
        );
    }
}

#[cfg(unix)]
fn mkfifo_at(path: &Path) {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(path.as_os_str().as_bytes()).expect("no NUL");
    // SAFETY: a NUL-terminated path; mkfifo reads nothing else.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo");
}
