//! Pictures and files out: one PNG, an animated GIF, a numbered PNG sequence
//! (`DIR/frame_0001.png`), and [`AtomicFile`], through which every output of vkskin is written.
//!
//! **Nothing half-written under its final name.** Every output goes to a temporary file in the
//! same folder (`.NAME.PID.N.vkskin-tmp`) and is renamed into place only once it is complete and
//! synced to disk. `rename` within one folder is atomic, so a reader of `walk.gif` sees the old
//! file or the new one, never a truncated one; on an error (a full disk) the temporary file is
//! removed and an older `walk.gif` is untouched. A signal (Ctrl-C, `kill`) removes the temporary
//! files still open too, once [`install_signal_cleanup`] has run (see [`signal`] below). What
//! no handler can catch (SIGKILL, a power cut) leaves its temporary file behind; a later write
//! into the same folder removes it once it is ten minutes old and no process of its id runs
//! (on Linux, by `/proc`; only the user's own files).
//!
//! GIF frame delays are whole hundredths of a second, so 30 fps cannot be one constant delay
//! (3.33 cs). Each frame gets the delay that keeps the running total closest to the true time
//! (3, 3, 4, 3, 3, 4, ...), so a clip plays at its real speed.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use image::codecs::gif::{GifEncoder, Repeat};
use image::codecs::png::PngEncoder;
use image::{Delay, ExtendedColorType, Frame, ImageEncoder, RgbaImage};

/// Writing pictures failed; the message names the file.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct OutputError {
    pub file: String,
    pub message: String,
}

fn error(file: &Path, message: impl ToString) -> OutputError {
    OutputError {
        file: file.display().to_string(),
        message: message.to_string(),
    }
}

/// What `-o` names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Target {
    Png(PathBuf),
    Gif(PathBuf),
    /// A folder for `frame_0001.png`, `frame_0002.png`, ...
    Folder(PathBuf),
}

impl Target {
    /// `x.png` → one PNG, `x.gif` → GIF, a path ending in `/`, an existing folder or a name
    /// without extension → a PNG sequence in that folder.
    pub fn from_path(path: &Path) -> Result<Target, OutputError> {
        let text = path.to_string_lossy();
        if text.ends_with('/') || path.is_dir() {
            return Ok(Target::Folder(path.to_path_buf()));
        }
        match path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
        {
            Some(e) if e == "png" => Ok(Target::Png(path.to_path_buf())),
            Some(e) if e == "gif" => Ok(Target::Gif(path.to_path_buf())),
            None => Ok(Target::Folder(path.to_path_buf())),
            Some(e) => Err(error(
                path,
                format!("cannot write .{e}: name a .png, a .gif, or a folder (ending in /)"),
            )),
        }
    }
}

// ---- atomic files ---------------------------------------------------------------------------

/// A file being written under a temporary name beside its final one, renamed into place by
/// [`commit`](AtomicFile::commit). Dropped without `commit` (an error, a panic), it removes the
/// temporary file and leaves whatever was at the final name untouched.
///
/// ```no_run
/// use std::io::Write;
/// let mut out = vkskin::output::AtomicFile::create("posed.obj".as_ref())?;
/// writeln!(out, "v 0 0 0").map_err(|e| out.error(e))?;
/// out.commit()?; // only now does posed.obj change
/// # Ok::<(), vkskin::output::OutputError>(())
/// ```
pub struct AtomicFile {
    path: PathBuf,
    temp: PathBuf,
    /// `None` once committed or discarded.
    file: Option<BufWriter<File>>,
    /// Where the temporary path sits in the signal handler's registry (`None` when it was
    /// full: the file is still written atomically, only a signal would leave it behind).
    slot: Option<usize>,
    /// Renamed into place: nothing to remove.
    committed: bool,
}

/// How old a left-behind temporary file must be before it is removed: a write in progress
/// touches its file far more often than this.
const STALE_AFTER: std::time::Duration = std::time::Duration::from_secs(10 * 60);

/// Removes the temporary files earlier writes into `folder` left behind when their process was
/// killed outright (SIGKILL, the OOM killer, a power cut: no handler runs): every
/// `.NAME.PID.N.vkskin-tmp` that is ours (the same user), untouched for [`STALE_AFTER`], and
/// whose PID no running process has. Only where `/proc` says which processes run (Linux), and
/// once per folder per process (a PNG sequence writes thousands of files into one folder).
/// Failures are ignored: this is tidying, and the new write does not depend on it.
fn remove_stale_temporaries(folder: &Path) {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::MetadataExt;
        static SCANNED: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());
        let Ok(mut scanned) = SCANNED.lock() else {
            return;
        };
        if scanned.iter().any(|f| f == folder) {
            return;
        }
        scanned.push(folder.to_path_buf());
        drop(scanned);
        // Our own user: the owner of our /proc entry.
        let Ok(me) = std::fs::metadata("/proc/self") else {
            return;
        };
        let Ok(entries) = std::fs::read_dir(folder) else {
            return;
        };
        for entry in entries.flatten() {
            let file = entry.file_name();
            // `.NAME.PID.N.vkskin-tmp`: PID and N numbers.
            let Some(rest) = file
                .to_str()
                .filter(|f| f.starts_with('.'))
                .and_then(|f| f.strip_suffix(".vkskin-tmp"))
            else {
                continue;
            };
            let mut parts = rest.rsplitn(3, '.');
            let (Some(n), Some(pid)) = (parts.next(), parts.next()) else {
                continue;
            };
            let (Ok(pid), Ok(_)) = (pid.parse::<u32>(), n.parse::<u64>()) else {
                continue;
            };
            let Ok(meta) = entry.metadata() else { continue };
            let old = meta
                .modified()
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age > STALE_AFTER);
            // Only "no such process" counts as dead (not a permission error).
            let dead = matches!(
                std::fs::metadata(format!("/proc/{pid}")),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound
            );
            if meta.uid() == me.uid() && old && dead {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = folder;
}

impl AtomicFile {
    /// Starts writing `path`: creates `.NAME.PID.N.vkskin-tmp` in the same folder (the same
    /// file system, so the final rename is atomic). `path` itself is not touched yet.
    pub fn create(path: &Path) -> Result<AtomicFile, OutputError> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static COUNTER: AtomicU64 = AtomicU64::new(0);

        if path.is_dir() {
            return Err(error(path, "is a folder; name a file to write"));
        }
        let name = path
            .file_name()
            .ok_or_else(|| error(path, "names no file (it ends in `..` or is empty)"))?;
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        remove_stale_temporaries(&folder);
        // A name left by a killed process whose id this process now has (in a container every
        // run may be PID 1) is taken: the next number is tried instead.
        let mut attempt = 0;
        let (temp, slot, file) = loop {
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let mut temp_name = std::ffi::OsString::from(".");
            temp_name.push(name);
            temp_name.push(format!(".{}.{n}.vkskin-tmp", std::process::id()));
            let temp = folder.join(temp_name);
            // Registered before it exists, so that there is no moment when the file exists and
            // a signal would not remove it.
            let slot = signal::register(&temp);
            let file = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&temp);
            match file {
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && attempt < 100 => {
                    signal::unregister(slot);
                    attempt += 1;
                }
                file => break (temp, slot, file),
            }
        };
        match file {
            Ok(file) => Ok(AtomicFile {
                path: path.to_path_buf(),
                temp,
                file: Some(BufWriter::new(file)),
                slot,
                committed: false,
            }),
            Err(e) => {
                signal::unregister(slot);
                Err(error(path, format!("cannot create: {e}")))
            }
        }
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// An [`OutputError`] naming the final path, for a failed `write`.
    pub fn error(&self, e: impl ToString) -> OutputError {
        error(&self.path, e)
    }

    /// Flushes, syncs the data to disk, and renames the file into place. Only after `Ok` does
    /// the final path hold the new content; on `Err` the temporary file is gone and the final
    /// path is as it was.
    pub fn commit(mut self) -> Result<(), OutputError> {
        let writer = self.file.take().expect("an AtomicFile is committed once");
        let result = writer
            .into_inner()
            .map_err(|e| e.into_error())
            // The data must be on disk before the new name points at it: else a crash just
            // after the rename can leave an empty file under the final name.
            .and_then(|file| file.sync_all())
            .and_then(|()| std::fs::rename(&self.temp, &self.path));
        match result {
            Ok(()) => {
                self.committed = true;
                // After the rename, so that a signal in between unlinks a name that no longer
                // exists (harmless) rather than leaving the temporary file.
                signal::unregister(self.slot.take());
                // The rename itself reaches the disk when the folder is synced. Not every file
                // system can sync a folder; the file is in place either way, so a failure here
                // is not an error.
                if let Some(folder) = self.path.parent() {
                    let folder = if folder.as_os_str().is_empty() {
                        Path::new(".")
                    } else {
                        folder
                    };
                    if let Ok(dir) = File::open(folder) {
                        let _ = dir.sync_all();
                    }
                }
                Ok(())
            }
            // Drop removes the temporary file.
            Err(e) => Err(error(&self.path, format!("cannot write: {e}"))),
        }
    }

    /// Writes `bytes` to `path` atomically: [`create`](Self::create), write, [`commit`](Self::commit).
    pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
        let mut out = AtomicFile::create(path)?;
        out.write_all(bytes)
            .map_err(|e| out.error(format!("cannot write: {e}")))?;
        out.commit()
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file
            .as_mut()
            .expect("not yet committed (commit takes self)")
            .write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file
            .as_mut()
            .expect("not yet committed (commit takes self)")
            .flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.committed {
            return;
        }
        // Not committed: the temporary file goes, the final path stays as it was. What is still
        // buffered is thrown away, not written (the disk may be full).
        if let Some(writer) = self.file.take() {
            drop(writer.into_parts());
        }
        let _ = std::fs::remove_file(&self.temp);
        signal::unregister(self.slot.take());
    }
}

/// Removes every temporary file still open when SIGINT, SIGTERM or SIGHUP arrives, then exits
/// with 128 + the signal's number (130, 143, 129), as a shell reports a process it stopped.
/// Older files under the final names are untouched. Call it once, early in `main`.
pub fn install_signal_cleanup() {
    signal::install();
}

/// The signal handler and the registry of temporary paths it removes.
///
/// **Why a registry the handler unlinks, not a flag the writers check.** A flag only works where
/// a writer is running to see it: a render blocked in the GPU driver, or waiting on the encoder
/// thread, would go on for seconds after Ctrl-C, and a second Ctrl-C would have to kill it hard,
/// leaving the file. The handler removes the files itself at once instead, which needs only what
/// POSIX allows in a handler: a fixed table of `AtomicPtr`s (lock-free loads and swaps, no
/// allocation, no lock), `unlink` and `_exit`.
///
/// Ownership of each C string passes by `swap`: whoever swaps a non-null pointer out of a slot
/// (the writer unregistering, or the handler) owns it. The handler never frees (it exits); a
/// writer frees what it got back. So the handler can run on any thread at any moment without
/// reading freed memory.
///
/// The one window left: a handler on another thread unlinks a slot's path just before a writer
/// creates that file, and exits a few microseconds later. The file would then survive.
#[cfg(unix)]
mod signal {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    use std::path::Path;
    use std::ptr::null_mut;
    use std::sync::atomic::{AtomicPtr, Ordering};

    /// Temporary files open at once that a signal removes: vkskin has one or two at a time.
    const SLOTS: usize = 64;

    static TEMP_PATHS: [AtomicPtr<libc::c_char>; SLOTS] =
        [const { AtomicPtr::new(null_mut()) }; SLOTS];

    /// Records `path` for the handler; `None` when the table is full or the path holds a NUL.
    pub(super) fn register(path: &Path) -> Option<usize> {
        let c = CString::new(path.as_os_str().as_bytes()).ok()?.into_raw();
        for (i, slot) in TEMP_PATHS.iter().enumerate() {
            if slot
                .compare_exchange(null_mut(), c, Ordering::SeqCst, Ordering::SeqCst)
                .is_ok()
            {
                return Some(i);
            }
        }
        // SAFETY: `c` came from `CString::into_raw` above and was stored nowhere.
        drop(unsafe { CString::from_raw(c) });
        None
    }

    /// Forgets slot `slot`. When the handler already took its path, the process is exiting.
    pub(super) fn unregister(slot: Option<usize>) {
        let Some(i) = slot else { return };
        let p = TEMP_PATHS[i].swap(null_mut(), Ordering::SeqCst);
        if !p.is_null() {
            // SAFETY: only `register` stores pointers, each from `CString::into_raw`, and the
            // swap made this thread its only owner.
            drop(unsafe { CString::from_raw(p) });
        }
    }

    extern "C" fn on_signal(signal: libc::c_int) {
        for slot in &TEMP_PATHS {
            let p = slot.swap(null_mut(), Ordering::SeqCst);
            if !p.is_null() {
                // SAFETY: a NUL-terminated path that this handler now owns and never frees;
                // unlink is async-signal-safe.
                unsafe { libc::unlink(p) };
            }
        }
        // SAFETY: `_exit` is async-signal-safe (`exit` is not: it runs atexit handlers and
        // flushes stdio, which may hold locks the interrupted code held).
        unsafe { libc::_exit(128 + signal) };
    }

    pub(super) fn install() {
        for signal in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            // SAFETY: a zeroed sigaction is a valid "no flags, empty mask" value; the handler
            // does only async-signal-safe work (see the module's comment).
            unsafe {
                let mut action: libc::sigaction = std::mem::zeroed();
                action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
                libc::sigemptyset(&mut action.sa_mask);
                libc::sigaction(signal, &action, std::ptr::null_mut());
            }
        }
    }
}

/// Without Unix signals there is nothing to register; files are still written atomically.
#[cfg(not(unix))]
mod signal {
    pub(super) fn register(_: &std::path::Path) -> Option<usize> {
        None
    }
    pub(super) fn unregister(_: Option<usize>) {}
    pub(super) fn install() {}
}

// ---- pictures -------------------------------------------------------------------------------

/// Delay of GIF frame `i` (0-based) in hundredths of a second at `fps`, so that frame `i` ends
/// at the hundredth nearest to its true end time.
pub fn gif_delay_cs(i: usize, fps: f64) -> u32 {
    let end = |k: usize| (k as f64 * 100.0 / fps).round() as i64;
    (end(i + 1) - end(i)).max(1) as u32
}

/// Encodes `image` as PNG into `out`, and flushes it: a buffered writer dropped unflushed would
/// throw the error of its last write away.
pub fn write_png<W: Write>(out: &mut W, image: &RgbaImage) -> image::ImageResult<()> {
    PngEncoder::new(&mut *out).write_image(
        image.as_raw(),
        image.width(),
        image.height(),
        ExtendedColorType::Rgba8,
    )?;
    out.flush()?;
    Ok(())
}

/// Saves one PNG, atomically (see [`AtomicFile`]).
pub fn save_png(path: &Path, image: &RgbaImage) -> Result<(), OutputError> {
    let mut out = AtomicFile::create(path)?;
    write_png(&mut out, image).map_err(|e| error(path, e))?;
    out.commit()
}

/// The writer a [`GifWriter`] hands its encoder: it keeps the first I/O error, because the
/// encoder's last flush and its trailer are written when the encoder is dropped, where `image`
/// throws their errors away. Shared (`Arc<Mutex>`) so that [`GifWriter::finish`] gets the
/// writer and the error back after dropping the encoder.
struct Latch<W> {
    inner: Arc<Mutex<LatchState<W>>>,
}

struct LatchState<W> {
    out: W,
    error: Option<io::Error>,
}

impl<W: Write> Write for Latch<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let mut s = self
            .inner
            .lock()
            .expect("not poisoned: no panic while held");
        match s.out.write(buf) {
            Err(e) => {
                if s.error.is_none() {
                    s.error = Some(io::Error::new(e.kind(), e.to_string()));
                }
                Err(e)
            }
            ok => ok,
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        let mut s = self
            .inner
            .lock()
            .expect("not poisoned: no panic while held");
        match s.out.flush() {
            Err(e) => {
                if s.error.is_none() {
                    s.error = Some(io::Error::new(e.kind(), e.to_string()));
                }
                Err(e)
            }
            ok => ok,
        }
    }
}

/// An animated GIF being encoded into any writer (a file, `/dev/full`, a `Vec`). Every error is
/// reported: by [`push`](Self::push) as soon as it happens, and the last flush's and the
/// trailer's by [`finish`](Self::finish).
pub struct GifWriter<W: Write> {
    encoder: Option<GifEncoder<BufWriter<Latch<W>>>>,
    state: Arc<Mutex<LatchState<W>>>,
    fps: f64,
    written: usize,
}

impl<W: Write> GifWriter<W> {
    /// A GIF at `fps` that loops forever when `looping`, else plays once.
    pub fn new(out: W, fps: f64, looping: bool) -> image::ImageResult<GifWriter<W>> {
        let state = Arc::new(Mutex::new(LatchState { out, error: None }));
        let latch = Latch {
            inner: Arc::clone(&state),
        };
        // Speed 10 of 1..30: NeuQuant colour quantisation good enough for flat-shaded figures,
        // several times faster than the best setting.
        let mut encoder = GifEncoder::new_with_speed(BufWriter::new(latch), 10);
        encoder.set_repeat(if looping {
            Repeat::Infinite
        } else {
            Repeat::Finite(0)
        })?;
        Ok(GifWriter {
            encoder: Some(encoder),
            state,
            fps,
            written: 0,
        })
    }

    /// Pictures pushed so far.
    pub fn written(&self) -> usize {
        self.written
    }

    /// Appends the next picture. After one failure every later call fails at once, so a
    /// caller that renders on cannot lose the first error.
    pub fn push(&mut self, image: RgbaImage) -> io::Result<()> {
        self.take_error()?;
        let encoder = self.encoder.as_mut().expect("finish takes self");
        let delay = Delay::from_numer_denom_ms(gif_delay_cs(self.written, self.fps) * 10, 1);
        if let Err(e) = encoder.encode_frame(Frame::from_parts(image, 0, 0, delay)) {
            self.take_error()?;
            return Err(io::Error::other(e));
        }
        self.written += 1;
        Ok(())
    }

    /// Writes the trailer, flushes, and gives the writer back; the error of the last flush or
    /// of the trailer, if any, is returned instead.
    pub fn finish(mut self) -> io::Result<W> {
        self.take_error()?;
        // Dropping image's encoder writes the GIF trailer (and flushes the BufWriter) through
        // the latch, which keeps any error; an empty GIF (no picture pushed) has no header, so
        // it gets none here either.
        drop(self.encoder.take());
        self.take_error()?;
        let state = Arc::try_unwrap(self.state)
            .ok()
            .expect("the encoder, the latch's only other owner, was dropped")
            .into_inner()
            .expect("not poisoned: no panic while held");
        let mut out = state.out;
        out.flush()?;
        Ok(out)
    }

    /// The first I/O error seen, if any (every later call sees it again).
    fn take_error(&self) -> io::Result<()> {
        let s = self
            .state
            .lock()
            .expect("not poisoned: no panic while held");
        match &s.error {
            None => Ok(()),
            Some(e) => Err(io::Error::new(e.kind(), e.to_string())),
        }
    }
}

/// A sequence of pictures being written: a GIF, or a folder of PNGs. Each PNG, and the GIF as
/// a whole, appears under its final name only when complete.
pub enum ClipWriter {
    Gif {
        gif: Box<GifWriter<AtomicFile>>,
        path: PathBuf,
    },
    Folder {
        dir: PathBuf,
        written: usize,
    },
}

impl ClipWriter {
    /// Starts a GIF (looping forever when `looping`, else played once) or a PNG sequence.
    /// An older GIF at the path stays as it is until [`finish`](Self::finish) succeeds.
    pub fn create(target: &Target, fps: f64, looping: bool) -> Result<ClipWriter, OutputError> {
        match target {
            Target::Gif(path) => {
                let file = AtomicFile::create(path)?;
                let gif = GifWriter::new(file, fps, looping).map_err(|e| error(path, e))?;
                Ok(ClipWriter::Gif {
                    gif: Box::new(gif),
                    path: path.clone(),
                })
            }
            Target::Folder(dir) => {
                std::fs::create_dir_all(dir)
                    .map_err(|e| error(dir, format!("cannot create the folder: {e}")))?;
                Ok(ClipWriter::Folder {
                    dir: dir.clone(),
                    written: 0,
                })
            }
            Target::Png(path) => Err(error(
                path,
                "a clip needs -o out.gif or a folder (ending in /), not one .png",
            )),
        }
    }

    /// Appends the next picture. An error means the output is lost: stop rendering and report
    /// it (the temporary GIF is removed when the writer is dropped).
    pub fn push(&mut self, image: RgbaImage) -> Result<(), OutputError> {
        match self {
            ClipWriter::Gif { gif, path } => gif
                .push(image)
                .map_err(|e| error(path, format!("cannot write: {e}"))),
            ClipWriter::Folder { dir, written } => {
                let path = dir.join(format!("frame_{:04}.png", *written + 1));
                save_png(&path, &image)?;
                *written += 1;
                Ok(())
            }
        }
    }

    /// Finishes the file (the GIF's trailer, flush, sync, rename into place); returns how many
    /// pictures were written. Only `Ok` means the output is complete.
    pub fn finish(self) -> Result<usize, OutputError> {
        match self {
            ClipWriter::Gif { gif, path } => {
                let written = gif.written();
                if written == 0 {
                    // A GIF needs at least one picture (its header carries the size); the
                    // temporary file is removed and an older GIF stays.
                    return Err(error(&path, "no picture to write"));
                }
                let file = gif
                    .finish()
                    .map_err(|e| error(&path, format!("cannot write: {e}")))?;
                file.commit()?;
                Ok(written)
            }
            ClipWriter::Folder { written, .. } => Ok(written),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gif_delays_keep_real_time() {
        for fps in [24.0, 30.0, 25.0, 60.0, 7.0] {
            let total: u32 = (0..300).map(|i| gif_delay_cs(i, fps)).sum();
            let exact = 300.0 * 100.0 / fps;
            assert!(
                (total as f64 - exact).abs() <= 0.5,
                "{fps}: {total} vs {exact}"
            );
        }
        assert_eq!(
            (0..3).map(|i| gif_delay_cs(i, 30.0)).collect::<Vec<_>>(),
            [3, 4, 3]
        );
    }

    #[test]
    fn targets() {
        assert_eq!(
            Target::from_path(Path::new("a.png")).unwrap(),
            Target::Png("a.png".into())
        );
        assert_eq!(
            Target::from_path(Path::new("a.GIF")).unwrap(),
            Target::Gif("a.GIF".into())
        );
        assert_eq!(
            Target::from_path(Path::new("frames/")).unwrap(),
            Target::Folder("frames/".into())
        );
        assert_eq!(
            Target::from_path(Path::new("frames")).unwrap(),
            Target::Folder("frames".into())
        );
        assert!(Target::from_path(Path::new("a.jpg")).is_err());
    }
}
