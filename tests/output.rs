//! Outputs at the library level: every file appears whole under its final name or not at all,
//! and every write error reaches the caller (a full device, the GIF trailer's last flush).
//!
//! `/dev/full` accepts `open` and fails every `write` with ENOSPC, like a disk that has just
//! filled: the one place a test can make the trailer's write fail.

mod common;

use std::io::Write;
use std::path::{Path, PathBuf};

use image::{Rgba, RgbaImage};
use vkskin::output::{self, AtomicFile, ClipWriter, GifWriter, OutputPath};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("output-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// The inode of our PID namespace, which the temporary names carry; `None` without `/proc`.
#[cfg(unix)]
fn our_pid_namespace() -> Option<u64> {
    use std::os::unix::fs::MetadataExt;
    if !Path::new("/proc/self").exists() {
        return None;
    }
    Some(
        std::fs::metadata("/proc/self/ns/pid")
            .expect("our PID namespace")
            .ino(),
    )
}

fn picture(shade: u8) -> RgbaImage {
    RgbaImage::from_fn(32, 24, |x, y| {
        Rgba([shade, (x * 8) as u8, (y * 10) as u8, 255])
    })
}

fn dev_full() -> Option<std::fs::File> {
    match std::fs::OpenOptions::new().write(true).open("/dev/full") {
        Ok(f) => Some(f),
        Err(e) => {
            eprintln!("skipped: /dev/full cannot be opened ({e})");
            None
        }
    }
}

#[test]
fn a_committed_file_replaces_the_old_one_and_leaves_no_temporary_file() {
    let dir = scratch("commit");
    let path = dir.join("a.obj");
    std::fs::write(&path, "old").expect("old file");
    let mut out = AtomicFile::create(&path).expect("create");
    out.write_all(b"new, ").expect("write");
    assert_eq!(std::fs::read_to_string(&path).expect("read"), "old");
    assert_eq!(
        common::names(&dir).len(),
        2,
        "the temporary file sits beside: {:?}",
        common::names(&dir)
    );
    out.write_all(b"whole").expect("write");
    out.commit().expect("commit");
    assert_eq!(std::fs::read_to_string(&path).expect("read"), "new, whole");
    assert_eq!(common::names(&dir), ["a.obj"]);
}

#[test]
fn a_file_dropped_unfinished_leaves_the_old_one_untouched() {
    let dir = scratch("drop");
    let path = dir.join("a.gif");
    std::fs::write(&path, "old").expect("old file");
    let mut out = AtomicFile::create(&path).expect("create");
    out.write_all(&[7u8; 100_000]).expect("write");
    drop(out);
    assert_eq!(std::fs::read_to_string(&path).expect("read"), "old");
    assert_eq!(common::names(&dir), ["a.gif"]);

    // No older file: none afterwards either.
    let fresh = dir.join("b.png");
    drop(AtomicFile::create(&fresh).expect("create"));
    assert_eq!(common::names(&dir), ["a.gif"]);
}

#[test]
fn a_folder_or_a_missing_folder_is_refused_with_its_name() {
    let dir = scratch("refuse");
    let e = AtomicFile::create(&dir).err().expect("a folder");
    assert!(e.to_string().contains("is a folder"), "{e}");
    let e = AtomicFile::create(&dir.join("no/such/x.png"))
        .err()
        .expect("a missing folder");
    assert!(
        e.to_string().contains("x.png") && e.to_string().contains("cannot create"),
        "{e}"
    );
}

#[test]
fn a_gif_on_a_full_device_fails_at_finish_even_when_every_push_fitted_in_the_buffer() {
    let Some(full) = dev_full() else { return };
    // One small picture fits the encoder's buffer: nothing reaches the device until the last
    // flush and the trailer, whose errors `image` drops. `finish` must report them.
    let mut gif = GifWriter::new(full, 30.0, false).expect("header is buffered");
    gif.push(picture(10)).expect("buffered");
    let e = gif.finish().expect_err("a full device");
    assert_eq!(e.kind(), std::io::ErrorKind::StorageFull, "{e}");
}

#[test]
fn a_gif_on_a_full_device_fails_at_the_first_push_that_reaches_it_and_stays_failed() {
    let Some(full) = dev_full() else { return };
    let mut gif = GifWriter::new(full, 30.0, true).expect("header is buffered");
    let big = RgbaImage::from_fn(400, 300, |x, y| {
        Rgba([(x ^ y) as u8, (x * 3) as u8, (y * 7) as u8, 255])
    });
    let mut failed_at = None;
    for i in 0..20 {
        if gif.push(big.clone()).is_err() {
            failed_at = Some(i);
            break;
        }
    }
    assert!(
        failed_at.is_some(),
        "20 pictures of 400x300 fill an 8 KiB buffer"
    );
    assert!(gif.push(picture(1)).is_err(), "a later push fails too");
    assert!(gif.finish().is_err());
}

#[test]
fn a_png_on_a_full_device_is_an_error() {
    let Some(full) = dev_full() else { return };
    let e = output::write_png(&mut std::io::BufWriter::new(full), &picture(3))
        .expect_err("a full device");
    assert!(e.to_string().to_lowercase().contains("space"), "{e}");
}

#[test]
fn a_gif_clip_appears_only_at_finish_and_reads_back() {
    let dir = scratch("gif");
    let path = dir.join("x.gif");
    std::fs::write(&path, "old").expect("old file");
    let mut clip = ClipWriter::create(&OutputPath::Gif(path.clone()), 25.0, true).expect("create");
    for i in 0..3 {
        clip.push(picture(i * 80)).expect("push");
    }
    assert_eq!(std::fs::read(&path).expect("read"), b"old");
    assert_eq!(clip.finish().expect("finish"), 3);
    assert_eq!(common::names(&dir), ["x.gif"]);
    let decoder = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&path).expect("open"),
    ))
    .expect("a GIF");
    use image::AnimationDecoder;
    assert_eq!(decoder.into_frames().count(), 3);
}

#[test]
fn a_gif_clip_with_no_picture_is_an_error_and_keeps_the_old_file() {
    let dir = scratch("gif-empty");
    let path = dir.join("x.gif");
    std::fs::write(&path, "old").expect("old file");
    let clip = ClipWriter::create(&OutputPath::Gif(path.clone()), 25.0, true).expect("create");
    let e = clip.finish().expect_err("no picture");
    assert!(e.to_string().contains("no picture"), "{e}");
    assert_eq!(std::fs::read(&path).expect("read"), b"old");
    assert_eq!(common::names(&dir), ["x.gif"]);
}

#[test]
fn a_png_folder_holds_only_complete_frames() {
    let dir = scratch("folder");
    let frames = dir.join("frames");
    let mut clip =
        ClipWriter::create(&OutputPath::Folder(frames.clone()), 25.0, false).expect("create");
    clip.push(picture(1)).expect("push");
    clip.push(picture(2)).expect("push");
    assert_eq!(common::names(&frames), ["frame_0001.png", "frame_0002.png"]);
    assert_eq!(clip.finish().expect("finish"), 2);
    let first = image::open(frames.join("frame_0001.png")).expect("a PNG");
    assert_eq!(first.to_rgba8(), picture(1));
}

#[test]
fn save_png_is_atomic_and_reads_back() {
    let dir = scratch("png");
    let path = dir.join("one.png");
    output::save_png(&path, &picture(9)).expect("save");
    assert_eq!(image::open(&path).expect("read").to_rgba8(), picture(9));
    assert_eq!(common::names(&dir), ["one.png"]);
}

/// A write left behind by a process killed outright (SIGKILL: no handler runs) is tidied up by
/// a later write into the same folder once it is old and its process no longer runs in our PID
/// namespace; a fresh one, a running process's, or one of another PID namespace (a container
/// sharing the folder, whose processes our /proc does not show) is left alone. A name without
/// a namespace (an older vkskin's) is judged as before. A taken temporary name does not block
/// a write. (Before the namespace tag: another namespace's writer looked dead.)
#[cfg(unix)]
#[test]
fn a_temporary_file_of_a_killed_process_is_removed_by_a_later_write() {
    let Some(ns) = our_pid_namespace() else {
        eprintln!("skipped: no /proc to tell which processes run");
        return;
    };
    let dir = scratch("stale");
    let path = dir.join("a.gif");
    let me = std::process::id();
    // A process id that runs nowhere (above Linux's pid_max), twice: old and fresh; ours, old.
    let dead_old = ".b.gif.4294967295.0.vkskin-tmp".to_string();
    let dead_fresh = ".c.gif.4294967295.0.vkskin-tmp".to_string();
    let alive_old = format!(".d.gif.{me}.99.vkskin-tmp");
    // The same, tagged with our namespace and with another one.
    let dead_old_ours = format!(".e.gif.4294967295.0.ns{ns:x}.vkskin-tmp");
    let alive_old_ours = format!(".f.gif.{me}.99.ns{ns:x}.vkskin-tmp");
    let dead_old_elsewhere = format!(".g.gif.4294967295.0.ns{:x}.vkskin-tmp", ns ^ 1);
    let hour_ago = std::time::SystemTime::now() - std::time::Duration::from_secs(3600);
    for name in [
        &dead_old,
        &dead_fresh,
        &alive_old,
        &dead_old_ours,
        &alive_old_ours,
        &dead_old_elsewhere,
    ] {
        let f = std::fs::File::create(dir.join(name)).expect("a leftover");
        if name != &dead_fresh {
            f.set_modified(hour_ago).expect("set its time");
        }
    }
    // The temporary names this process takes next are taken already (its other tests have
    // taken fewer than 60 numbers so far).
    for n in 0..60 {
        let taken = format!(".a.gif.{me}.{n}.ns{ns:x}.vkskin-tmp");
        let _ = std::fs::write(dir.join(taken), "taken");
    }
    let mut out = AtomicFile::create(&path).expect("create despite the taken names");
    out.write_all(b"new").expect("write");
    out.commit().expect("commit");
    assert_eq!(std::fs::read_to_string(&path).expect("read"), "new");
    let left = common::names(&dir);
    assert!(!left.contains(&dead_old), "{left:?}");
    assert!(!left.contains(&dead_old_ours), "{left:?}");
    assert!(left.contains(&dead_fresh), "{left:?}");
    assert!(left.contains(&alive_old), "{left:?}");
    assert!(left.contains(&alive_old_ours), "{left:?}");
    assert!(left.contains(&dead_old_elsewhere), "{left:?}");
}

// ---- what is at the name: FIFOs, devices, symlinks, modes, long names ----------------------

#[cfg(unix)]
fn c_path(path: &Path) -> std::ffi::CString {
    use std::os::unix::ffi::OsStrExt;
    std::ffi::CString::new(path.as_os_str().as_bytes()).expect("no NUL in a scratch path")
}

#[cfg(unix)]
fn mkfifo(path: &Path) {
    // SAFETY: a NUL-terminated path; mkfifo reads nothing else.
    let rc = unsafe { libc::mkfifo(c_path(path).as_ptr(), 0o600) };
    assert_eq!(rc, 0, "mkfifo: {}", std::io::Error::last_os_error());
}

/// Releases anyone blocked opening the FIFO at `path` (a writer waiting for a reader, or the
/// reverse): opening a FIFO for reading and writing at once never blocks on Linux, and counts
/// as both ends. So that a failing test ends instead of hanging.
#[cfg(unix)]
fn unblock_fifo(path: &Path) {
    let _ = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(path);
}

#[cfg(unix)]
fn file_type(path: &Path) -> std::fs::FileType {
    std::fs::symlink_metadata(path)
        .expect("something at the name")
        .file_type()
}

/// A FIFO at the name is written straight through to its reader, and stays a FIFO: no
/// temporary file, no rename over it. (Before: the FIFO was replaced by a regular file and
/// its reader waited forever.) Every wait is bounded.
#[cfg(unix)]
#[test]
fn a_fifo_is_written_straight_through_to_its_reader_and_stays_a_fifo() {
    use std::os::unix::fs::FileTypeExt;
    use std::time::Duration;
    let dir = scratch("fifo");
    let fifo = dir.join("pipe.obj");
    mkfifo(&fifo);
    let (send, receive) = std::sync::mpsc::channel();
    let reader_path = fifo.clone();
    std::thread::spawn(move || {
        let read = std::fs::read(&reader_path);
        let _ = send.send(read);
    });
    let writer_path = fifo.clone();
    let (wsend, wreceive) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let result = AtomicFile::create(&writer_path).and_then(|mut out| {
            let through = out.is_straight_through();
            out.write_all(b"v 0 0 0\n").map_err(|e| out.error(e))?;
            out.commit().map(|()| through)
        });
        let _ = wsend.send(result.map_err(|e| e.to_string()));
    });
    let wrote = wreceive.recv_timeout(Duration::from_secs(20));
    let read = receive.recv_timeout(Duration::from_secs(20));
    if wrote.is_err() || read.is_err() {
        unblock_fifo(&fifo);
    }
    assert_eq!(
        wrote.expect("the writer finished in 20 s"),
        Ok(true),
        "written straight through"
    );
    let read = read
        .expect("the reader got the data in 20 s")
        .expect("read");
    assert_eq!(read, b"v 0 0 0\n");
    assert!(file_type(&fifo).is_fifo(), "still a FIFO");
    assert_eq!(common::names(&dir), ["pipe.obj"], "no temporary file");
}

/// A character device at the name (a copy of /dev/null, made with mknod: root only) is written
/// through and stays a device. (Before: replaced by a regular file.)
#[cfg(unix)]
#[test]
fn a_character_device_is_written_straight_through_and_stays_a_device() {
    use std::os::unix::fs::{FileTypeExt, MetadataExt};
    let dir = scratch("chardev");
    let dev = dir.join("null.obj");
    let null = std::fs::metadata("/dev/null").expect("/dev/null");
    #[allow(clippy::unnecessary_cast)] // dev_t is u64 on Linux, not everywhere
    // SAFETY: a NUL-terminated path and plain numbers.
    let rc = unsafe {
        libc::mknod(
            c_path(&dev).as_ptr(),
            libc::S_IFCHR | 0o666,
            null.rdev() as libc::dev_t,
        )
    };
    if rc != 0 {
        eprintln!(
            "skipped: cannot make a device with mknod (needs root): {}",
            std::io::Error::last_os_error()
        );
        return;
    }
    AtomicFile::write_file(&dev, &[1u8; 100_000]).expect("written to the device");
    let meta = std::fs::symlink_metadata(&dev).expect("still there");
    assert!(
        meta.file_type().is_char_device(),
        "still a character device"
    );
    assert_eq!(meta.rdev(), null.rdev());
    assert_eq!(common::names(&dir), ["null.obj"]);
}

/// A symlink stays a symlink, pointing where it did; its target is replaced (atomically, in
/// the target's folder). A dangling one gets its target created. (Before: the link itself
/// was replaced by a regular file.)
#[cfg(unix)]
#[test]
fn a_symlink_keeps_pointing_at_its_target_which_is_replaced() {
    let dir = scratch("symlink");
    std::fs::create_dir(dir.join("real")).expect("target folder");
    let target = dir.join("real/a.obj");
    std::fs::write(&target, "old").expect("old target");
    let link = dir.join("a.obj");
    // A relative target, read from the link's folder; and a link to the link.
    std::os::unix::fs::symlink("real/a.obj", &link).expect("symlink");
    let link2 = dir.join("b.obj");
    std::os::unix::fs::symlink(&link, &link2).expect("symlink to symlink");

    AtomicFile::write_file(&link2, b"new").expect("write through two links");
    assert!(file_type(&link).is_symlink() && file_type(&link2).is_symlink());
    assert_eq!(
        std::fs::read_link(&link).expect("link"),
        Path::new("real/a.obj")
    );
    assert!(file_type(&target).is_file());
    assert_eq!(std::fs::read(&target).expect("target"), b"new");
    assert_eq!(
        common::names(&dir.join("real")),
        ["a.obj"],
        "no temporary file"
    );

    // Dangling: the target is created.
    let dangling = dir.join("d.obj");
    std::os::unix::fs::symlink("real/new.obj", &dangling).expect("dangling symlink");
    AtomicFile::write_file(&dangling, b"made").expect("write through a dangling link");
    assert!(file_type(&dangling).is_symlink());
    assert_eq!(
        std::fs::read(dir.join("real/new.obj")).expect("made"),
        b"made"
    );
    assert_eq!(common::names(&dir), ["a.obj", "b.obj", "d.obj", "real"]);
}

/// A symlink loop is one error naming the file and saying so; nothing is created and the
/// links stay. (Before: the link was replaced by a regular file, exit 0.)
#[cfg(unix)]
#[test]
fn a_symlink_loop_is_an_error_and_leaves_the_links() {
    let dir = scratch("symlink-loop");
    let a = dir.join("a.obj");
    let b = dir.join("b.obj");
    std::os::unix::fs::symlink("b.obj", &a).expect("a -> b");
    std::os::unix::fs::symlink("a.obj", &b).expect("b -> a");
    for e in [
        AtomicFile::create(&a).err().expect("a loop"),
        output::check_writable(&a).expect_err("a loop, checked before work"),
    ] {
        let text = e.to_string();
        assert!(
            text.contains("a.obj") && text.contains("symlink loop"),
            "{text}"
        );
        assert_eq!(text.lines().count(), 1, "{text}");
    }
    assert!(file_type(&a).is_symlink() && file_type(&b).is_symlink());
    assert_eq!(common::names(&dir), ["a.obj", "b.obj"]);
}

/// A replaced file keeps its permission bits: a private 0600 file stays private, 0640 stays
/// 0640. (Before: every replaced file got 0666 & ~umask, 0644 here.)
#[cfg(unix)]
#[test]
fn a_replaced_file_keeps_its_mode() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("mode");
    for mode in [0o600, 0o640, 0o604, 0o755] {
        let path = dir.join(format!("m{mode:o}.obj"));
        std::fs::write(&path, "old").expect("old file");
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode)).expect("chmod");
        AtomicFile::write_file(&path, b"new").expect("replace");
        let got = std::fs::metadata(&path)
            .expect("new file")
            .permissions()
            .mode()
            & 0o7777;
        assert_eq!(got, mode, "{:o} became {got:o}", mode);
        assert_eq!(std::fs::read(&path).expect("read"), b"new");
    }
}

/// As root, a replaced file keeps its owner and group (root writing a user's file leaves it
/// the user's). Skipped (with a note) when not root.
#[cfg(unix)]
#[test]
fn a_replaced_file_keeps_its_owner_and_group_as_root() {
    use std::os::unix::fs::MetadataExt;
    // SAFETY: geteuid only reads the process's credentials.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!("skipped: keeping another user's ownership needs root");
        return;
    }
    let dir = scratch("owner");
    let path = dir.join("theirs.obj");
    std::fs::write(&path, "old").expect("old file");
    std::os::unix::fs::chown(&path, Some(4321), Some(8765)).expect("chown");
    AtomicFile::write_file(&path, b"new").expect("replace");
    let meta = std::fs::metadata(&path).expect("new file");
    assert_eq!((meta.uid(), meta.gid()), (4321, 8765));
    assert_eq!(std::fs::read(&path).expect("read"), b"new");
}

/// The environment variable that makes this test binary, run again as `nobody`, replace one
/// file and exit (see the test below).
const CHILD_REPLACES: &str = "VKSKIN_TEST_CHILD_REPLACES";

/// A user who is not in a file's group replaces it (the folder lets them): the group cannot
/// be kept, so the new file, in the user's own group, loses the group's bits: `0640` becomes
/// `0600`, not `0640` readable by the user's group. Run as root, which makes the file of group
/// 8765 and runs this test binary again as `nobody` (uid and gid 65534, no other groups).
/// Skipped (with a note) when not root. (Before: 0640 under the other group.)
#[cfg(unix)]
#[test]
fn a_file_whose_group_cannot_be_kept_loses_the_group_bits() {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    use std::os::unix::process::CommandExt;
    if let Some(path) = std::env::var_os(CHILD_REPLACES) {
        // The child, as nobody: replace the file, and say by the exit status how it went.
        let code = match AtomicFile::write_file(Path::new(&path), b"new") {
            Ok(()) => 0,
            Err(e) => {
                eprintln!("{e}");
                3
            }
        };
        std::process::exit(code);
    }
    // SAFETY: geteuid only reads the process's credentials.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!("skipped: making a file of a group another user is not in needs root");
        return;
    }
    let dir = scratch("lost-group");
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o777)).expect("chmod");
    for (mode, expected) in [(0o640, 0o600), (0o664, 0o604), (0o606, 0o606)] {
        let path = dir.join(format!("g{mode:o}.obj"));
        std::fs::write(&path, "old").expect("old file");
        std::os::unix::fs::chown(&path, Some(0), Some(8765)).expect("chown");
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode)).expect("chmod");
        let status = std::process::Command::new(std::env::current_exe().expect("this test"))
            .args([
                "--exact",
                "a_file_whose_group_cannot_be_kept_loses_the_group_bits",
                "--test-threads=1",
            ])
            .env(CHILD_REPLACES, &path)
            // The harness's lines only; the child's own error, if any, comes on stderr.
            .stdout(std::process::Stdio::null())
            .uid(65534)
            .gid(65534)
            .status()
            .expect("run the child as nobody");
        assert!(status.success(), "the child: {status}");
        let meta = std::fs::metadata(&path).expect("new file");
        assert_eq!(std::fs::read(&path).expect("read"), b"new");
        assert_eq!((meta.uid(), meta.gid()), (65534, 65534), "the child's own");
        let got = meta.permissions().mode() & 0o7777;
        assert_eq!(got, expected, "{mode:o} became {got:o}");
    }
}

/// A final name of 255 bytes (the most a folder entry may have) is written: the temporary name
/// shortens it. (Before: "File name too long" from 237 bytes on.)
#[test]
fn a_name_of_255_bytes_is_written() {
    let dir = scratch("long-name");
    for name in [
        "a".repeat(251) + ".obj",
        // Two-byte characters: the temporary name is cut at a character boundary.
        "é".repeat(125) + ".obj.",
        "b".repeat(236) + ".obj",
    ] {
        assert!(name.len() >= 240 && name.len() <= 255, "{}", name.len());
        let path = dir.join(&name);
        AtomicFile::write_file(&path, b"v 0 0 0\n").expect("a 255-byte name");
        assert_eq!(std::fs::read(&path).expect("read"), b"v 0 0 0\n");
        // Replacing it again works too (and leaves no temporary file).
        AtomicFile::write_file(&path, b"v 1 1 1\n").expect("replace");
        assert_eq!(std::fs::read(&path).expect("read"), b"v 1 1 1\n");
        std::fs::remove_file(&path).expect("remove");
    }
    assert!(common::names(&dir).is_empty(), "{:?}", common::names(&dir));
}

/// Writes a complete PNG sequence of `count` pictures (shades from `shade`) into `frames`
/// and takes the step after it, as `render` does; returns how many older frames went.
///
/// Staged, as `render` writes it ([`output::Staging`]): the callers' exact listings of the
/// folder afterwards also show that no staging folder is left.
fn complete_sequence(frames: &Path, count: u8, shade: u8) -> usize {
    let target = OutputPath::Folder(frames.to_path_buf());
    let staging = output::Staging::begin(&target).expect("stage");
    let mut clip = ClipWriter::create(staging.target(), 25.0, false).expect("create");
    for i in 0..count {
        clip.push(picture(shade + i)).expect("push");
    }
    let written = clip.finish().expect("finish");
    assert_eq!(written, count as usize);
    staging.commit(written).expect("commit")
}

/// The files of `dir` and their bytes, sorted by name.
fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    common::names(dir)
        .into_iter()
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).expect("read");
            (n, bytes)
        })
        .collect()
}

/// A staged sequence, longer than the older one, is invisible in the folder until `commit`
/// but for its one hidden staging folder; dropped (the render failed, or panicked), it leaves
/// the folder exactly as it was, every older frame byte for byte. A staged sequence of 0
/// frames is none. (Before staging, each new frame replaced the older one of its number as it
/// was written: a render stopped after 5 left 5 new frames and the old 6 to 8.)
#[test]
fn a_staged_sequence_appears_only_at_commit_and_a_dropped_one_leaves_the_older_whole() {
    let frames = scratch("staged");
    assert_eq!(complete_sequence(&frames, 8, 0), 0);
    let before = contents(&frames);
    {
        let staging = output::Staging::begin(&OutputPath::Folder(frames.clone())).expect("stage");
        let OutputPath::Folder(stage) = staging.target().clone() else {
            panic!("a folder is staged in a folder");
        };
        assert_eq!(stage.parent(), Some(frames.as_path()));
        let mut clip = ClipWriter::create(staging.target(), 25.0, false).expect("create");
        for i in 0..12 {
            clip.push(picture(100 + i)).expect("push");
        }
        assert_eq!(clip.finish().expect("finish"), 12);
        assert_eq!(
            common::names(&stage).len(),
            12,
            "the new frames wait in the staging folder"
        );
        assert_eq!(
            common::files(&frames),
            before,
            "nothing in place before commit"
        );
        assert_eq!(common::names(&frames).len(), before.len() + 1);
        // Dropped without commit.
    }
    assert_eq!(contents(&frames), before);
    let staging = output::Staging::begin(&OutputPath::Folder(frames.clone())).expect("stage");
    assert_eq!(staging.commit(0).expect("no sequence"), 0);
    assert_eq!(contents(&frames), before);

    // A folder that did not exist, made for a sequence that fails, goes again.
    let new = frames.join("new");
    drop(output::Staging::begin(&OutputPath::Folder(new.clone())).expect("stage"));
    assert!(!new.exists());
}

/// A folder in the way of one new frame stops the commit before any frame moves: the older
/// sequence is whole (not new frames 1 and 2 with the old 3 to 5), and the error names it.
#[test]
fn a_folder_under_a_frames_name_stops_the_commit_before_anything_moves() {
    let frames = scratch("staged-blocked");
    assert_eq!(complete_sequence(&frames, 5, 0), 0);
    std::fs::remove_file(frames.join("frame_0003.png")).expect("remove");
    std::fs::create_dir(frames.join("frame_0003.png")).expect("a folder in the way");
    let before = common::files(&frames);
    let staging = output::Staging::begin(&OutputPath::Folder(frames.clone())).expect("stage");
    let mut clip = ClipWriter::create(staging.target(), 25.0, false).expect("create");
    for i in 0..5 {
        clip.push(picture(50 + i)).expect("push");
    }
    let written = clip.finish().expect("finish");
    let e = staging
        .commit(written)
        .expect_err("a folder in the way")
        .to_string();
    assert!(e.contains("frame_0003.png") && e.contains("folder"), "{e}");
    assert_eq!(common::files(&frames), before);
    assert_eq!(
        common::names(&frames).len(),
        6,
        "{:?}",
        common::names(&frames)
    );
}

/// A staging folder left by a render killed outright (SIGKILL: no handler runs) goes with
/// the next sequence into the folder, by the rules of a left-behind temporary file: ours,
/// untouched for ten minutes, its process gone, of our PID namespace. In it, only our frames
/// and temporary files go: a file someone put there stays, and so then does the folder. A
/// fresh one, or a folder of another temporary name, is left alone. (Before: a left-behind
/// staging folder was never removed: `remove_file` does not remove a folder.)
#[cfg(unix)]
#[test]
fn a_staging_folder_of_a_killed_render_is_removed_by_a_later_sequence() {
    let Some(ns) = our_pid_namespace() else {
        eprintln!("skipped: no /proc to tell which processes run");
        return;
    };
    let frames = scratch("stale-staging");
    let hour_ago = std::time::SystemTime::now() - std::time::Duration::from_secs(3600);
    let dead = |n: u32| format!(".vkskin-seq.4294967295.{n}.ns{ns:x}.vkskin-tmp");
    let make = |name: &str, files: &[&str], old: bool| {
        let folder = frames.join(name);
        std::fs::create_dir(&folder).expect("a left-behind folder");
        for f in files {
            std::fs::write(folder.join(f), "left behind").expect("a file in it");
        }
        if old {
            std::fs::File::open(&folder)
                .expect("open the folder")
                .set_modified(hour_ago)
                .expect("set its time");
        }
    };
    let ours = [
        "frame_0001.png",
        "frame_0002.png",
        ".frame_0003.png.4294967295.7.vkskin-tmp",
    ];
    make(&dead(0), &ours, true);
    make(&dead(1), &["frame_0001.png", "notes.txt"], true);
    make(&dead(2), &ours, false);
    let other = ".x.gif.4294967295.3.vkskin-tmp".to_string();
    make(&other, &["frame_0001.png"], true);

    assert_eq!(complete_sequence(&frames, 1, 0), 0);
    let left = common::names(&frames);
    assert!(!left.contains(&dead(0)), "{left:?}");
    assert!(left.contains(&dead(1)), "{left:?}");
    assert_eq!(common::names(&frames.join(dead(1))), ["notes.txt"]);
    assert!(left.contains(&dead(2)), "{left:?}");
    assert_eq!(common::names(&frames.join(dead(2))).len(), 3);
    assert!(left.contains(&other), "{left:?}");
}

/// A folder of the user's own `frame_NNNN.png` (what `ffmpeg ... frame_%04d.png` writes), with
/// no manifest of ours: a shorter sequence into it removes none of them. (Before: every
/// `frame_NNNN.png` above the new count was deleted, 4 of the user's files here.)
#[test]
fn a_users_own_frames_are_never_removed() {
    let frames = scratch("users-frames");
    for n in 1..=6 {
        std::fs::write(frames.join(format!("frame_{n:04}.png")), "the user's").expect("frame");
    }
    assert_eq!(complete_sequence(&frames, 2, 0), 0);
    for n in 3..=6 {
        let name = format!("frame_{n:04}.png");
        assert_eq!(
            std::fs::read_to_string(frames.join(&name)).expect("kept"),
            "the user's",
            "{name}"
        );
    }
    assert_eq!(
        image::open(frames.join("frame_0002.png"))
            .expect("a new frame")
            .to_rgba8(),
        picture(1)
    );
    assert!(common::names(&frames).contains(&output::SEQUENCE_MANIFEST.to_string()));
}

/// An earlier vkskin sequence of 6 frames, then one of 3: frames 4 to 6 go, except the one the
/// user replaced since (frame 5, a new file under the name) or edited in place (frame 6); a
/// name not of our form, or a file that merely looks like a frame, is never touched. Then a
/// sequence of 1 removes frames 2 and 3 of the 3-frame one: each sequence's manifest is the
/// next one's proof.
#[test]
fn an_earlier_sequences_tail_goes_but_not_a_frame_the_user_replaced() {
    let frames = scratch("tail");
    assert_eq!(complete_sequence(&frames, 6, 0), 0);
    let others = ["frame_00007.png", "frame_0008.PNG", "notes.txt"];
    for name in others {
        std::fs::write(frames.join(name), "other").expect("other file");
    }
    std::fs::write(frames.join("frame_0009.png"), "not in the manifest").expect("frame 9");
    // Replaced by a new file (a rename over it, as most programs save) ...
    let theirs = frames.join("theirs.png");
    std::fs::write(&theirs, "the user's frame 5").expect("write");
    std::fs::rename(&theirs, frames.join("frame_0005.png")).expect("replace");
    // ... and overwritten in place (same inode: its size and time tell).
    std::fs::write(frames.join("frame_0006.png"), "the user's frame 6").expect("edit");

    assert_eq!(complete_sequence(&frames, 3, 100), 1, "only frame 4");
    let mut left = vec![
        "frame_0001.png",
        "frame_0002.png",
        "frame_0003.png",
        "frame_0005.png",
        "frame_0006.png",
        "frame_0009.png",
        output::SEQUENCE_MANIFEST,
    ];
    left.extend(others);
    left.sort();
    assert_eq!(common::names(&frames), left);
    assert_eq!(
        std::fs::read_to_string(frames.join("frame_0005.png")).expect("kept"),
        "the user's frame 5"
    );
    assert_eq!(
        std::fs::read_to_string(frames.join("frame_0006.png")).expect("kept"),
        "the user's frame 6"
    );
    assert_eq!(
        image::open(frames.join("frame_0003.png"))
            .expect("a new frame")
            .to_rgba8(),
        picture(102)
    );

    assert_eq!(complete_sequence(&frames, 1, 50), 2, "frames 2 and 3");
    assert!(!frames.join("frame_0002.png").exists());
    assert!(!frames.join("frame_0003.png").exists());
    assert!(frames.join("frame_0005.png").exists());
    // Nothing more to remove, and nothing for a GIF or one PNG.
    assert_eq!(complete_sequence(&frames, 1, 50), 0);
    let gif = OutputPath::Gif(frames.join("x.gif"));
    assert_eq!(gif.remove_older_frames(1).expect("a gif"), 0);
}

/// A new sequence that fails or is interrupted (dropped before `finish`, or finished but not
/// accepted) removes nothing, and the older manifest stays valid: its tail goes with the next
/// complete sequence.
#[test]
fn an_interrupted_sequence_removes_nothing_and_keeps_the_older_manifest() {
    let frames = scratch("interrupted");
    assert_eq!(complete_sequence(&frames, 5, 0), 0);
    let manifest = frames.join(output::SEQUENCE_MANIFEST);
    let before = std::fs::read(&manifest).expect("a manifest");
    {
        let target = OutputPath::Folder(frames.clone());
        let mut clip = ClipWriter::create(&target, 25.0, false).expect("create");
        clip.push(picture(200)).expect("push");
        clip.push(picture(201)).expect("push");
        // Dropped: the render failed here.
    }
    assert_eq!(
        std::fs::read(&manifest).expect("the older manifest"),
        before
    );
    for n in 1..=5 {
        assert!(frames.join(format!("frame_{n:04}.png")).exists(), "{n}");
    }
    assert_eq!(
        image::open(frames.join("frame_0004.png"))
            .expect("an older frame")
            .to_rgba8(),
        picture(3)
    );
    // A sequence of no frame is none: nothing goes, the manifest stays.
    let target = OutputPath::Folder(frames.clone());
    assert_eq!(target.remove_older_frames(0).expect("nothing"), 0);
    assert_eq!(
        std::fs::read(&manifest).expect("the older manifest"),
        before
    );
    // The next complete sequence removes the older tail, frames 3 to 5.
    assert_eq!(complete_sequence(&frames, 2, 10), 3);
    let mut left = vec![
        "frame_0001.png",
        "frame_0002.png",
        output::SEQUENCE_MANIFEST,
    ];
    left.sort();
    assert_eq!(common::names(&frames), left);
}
