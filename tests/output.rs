//! Outputs at the library level: every file appears whole under its final name or not at all,
//! and every write error reaches the caller (a full device, the GIF trailer's last flush).
//!
//! `/dev/full` accepts `open` and fails every `write` with ENOSPC, like a disk that has just
//! filled: the one place a test can make the trailer's write fail.

use std::io::Write;
use std::path::{Path, PathBuf};

use image::{Rgba, RgbaImage};
use vkskin::output::{self, AtomicFile, ClipWriter, GifWriter, Target};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("output-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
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
        names(&dir).len(),
        2,
        "the temporary file sits beside: {:?}",
        names(&dir)
    );
    out.write_all(b"whole").expect("write");
    out.commit().expect("commit");
    assert_eq!(std::fs::read_to_string(&path).expect("read"), "new, whole");
    assert_eq!(names(&dir), ["a.obj"]);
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
    assert_eq!(names(&dir), ["a.gif"]);

    // No older file: none afterwards either.
    let fresh = dir.join("b.png");
    drop(AtomicFile::create(&fresh).expect("create"));
    assert_eq!(names(&dir), ["a.gif"]);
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
    let mut clip = ClipWriter::create(&Target::Gif(path.clone()), 25.0, true).expect("create");
    for i in 0..3 {
        clip.push(picture(i * 80)).expect("push");
    }
    assert_eq!(std::fs::read(&path).expect("read"), b"old");
    assert_eq!(clip.finish().expect("finish"), 3);
    assert_eq!(names(&dir), ["x.gif"]);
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
    let clip = ClipWriter::create(&Target::Gif(path.clone()), 25.0, true).expect("create");
    let e = clip.finish().expect_err("no picture");
    assert!(e.to_string().contains("no picture"), "{e}");
    assert_eq!(std::fs::read(&path).expect("read"), b"old");
    assert_eq!(names(&dir), ["x.gif"]);
}

#[test]
fn a_png_folder_holds_only_complete_frames() {
    let dir = scratch("folder");
    let frames = dir.join("frames");
    let mut clip =
        ClipWriter::create(&Target::Folder(frames.clone()), 25.0, false).expect("create");
    clip.push(picture(1)).expect("push");
    clip.push(picture(2)).expect("push");
    assert_eq!(names(&frames), ["frame_0001.png", "frame_0002.png"]);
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
    assert_eq!(names(&dir), ["one.png"]);
}

/// A write left behind by a process killed outright (SIGKILL: no handler runs) is tidied up by
/// a later write into the same folder once it is old and its process no longer runs; a fresh
/// one, or a running process's, is left alone. A taken temporary name does not block a write.
#[test]
fn a_temporary_file_of_a_killed_process_is_removed_by_a_later_write() {
    if !Path::new("/proc/self").exists() {
        eprintln!("skipped: no /proc to tell which processes run");
        return;
    }
    let dir = scratch("stale");
    let path = dir.join("a.gif");
    let me = std::process::id();
    // A process id that runs nowhere (above Linux's pid_max), twice: old and fresh; ours, old.
    let dead_old = ".b.gif.4294967295.0.vkskin-tmp".to_string();
    let dead_fresh = ".c.gif.4294967295.0.vkskin-tmp".to_string();
    let alive_old = format!(".d.gif.{me}.99.vkskin-tmp");
    let hour_ago = std::time::SystemTime::now() - std::time::Duration::from_secs(3600);
    for name in [&dead_old, &dead_fresh, &alive_old] {
        let f = std::fs::File::create(dir.join(name)).expect("a leftover");
        if name != &dead_fresh {
            f.set_modified(hour_ago).expect("set its time");
        }
    }
    // The temporary names this process takes next are taken already (its other tests have
    // taken fewer than 60 numbers so far).
    for n in 0..60 {
        let _ = std::fs::write(dir.join(format!(".a.gif.{me}.{n}.vkskin-tmp")), "taken");
    }
    let mut out = AtomicFile::create(&path).expect("create despite the taken names");
    out.write_all(b"new").expect("write");
    out.commit().expect("commit");
    assert_eq!(std::fs::read_to_string(&path).expect("read"), "new");
    let left = names(&dir);
    assert!(!left.contains(&dead_old), "{left:?}");
    assert!(left.contains(&dead_fresh), "{left:?}");
    assert!(left.contains(&alive_old), "{left:?}");
}
