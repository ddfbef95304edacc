//! Pictures and files out: one PNG, an animated GIF, a numbered PNG sequence
//! (`DIR/frame_0001.png`), and [`AtomicFile`], through which every output of vkskin is written.
//!
//! **Nothing half-written under its final name.** Every output to a file (or to a new name) goes
//! to a temporary file in the same folder (`.NAME.PID.N.nsNS.vkskin-tmp`) and is renamed into place
//! only once it is complete and synced to disk. `rename` within one folder is atomic, so a reader of `walk.gif` sees the old
//! file or the new one, never a truncated one; on an error (a full disk) the temporary file is
//! removed and an older `walk.gif` is untouched. A signal (Ctrl-C, `kill`) removes the temporary
//! files still open too, where the program's signal handler calls [`remove_temporaries_on_signal`]
//! (the library installs no handler of its own; the `vkskin` program does). What
//! no handler can catch (SIGKILL, a power cut) leaves its temporary file behind; a later write
//! into the same folder removes it once it is ten minutes old and no process of its id runs
//! (on Linux, by `/proc`, and only in our own PID namespace, which the name records: a writer
//! in another container on a shared volume is not in our `/proc`; only the user's own files).
//!
//! What is not a file is not replaced: a FIFO, a device (`/dev/null`) or `/dev/stdout` (or
//! `-`, standard output as for most Unix tools) is written straight through, a symlink keeps pointing where it did while its target is
//! replaced, and a replaced file keeps its mode and owner ([`AtomicFile`] has the rules).
//!
//! **A PNG sequence as a whole.** Its frames are written into a hidden staging folder inside
//! `DIR` and moved into place together once the sequence is complete and accepted
//! ([`Staging`]): a render that fails or is stopped (Ctrl-C) leaves the older sequence whole,
//! not new frames mixed with old ones. It needs room for both sequences while it is written.
//!
//! A PNG sequence leaves a manifest, `.vkskin-sequence`, so that the next, shorter sequence
//! into the same folder removes the older one's tail, and only frames vkskin provably wrote,
//! never a user's own `frame_0051.png` ([`OutputPath::remove_older_frames`]).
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

pub mod motion;

/// Writing pictures failed; the message names the file.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct OutputError {
    /// The file, as [`crate::input::shown_path`] shows it.
    pub file: String,
    /// What went wrong.
    pub message: String,
}

/// The name is shown as [`crate::input::shown_path`] shows it: a control character in a file
/// name (an escape sequence, a newline) is printed escaped, never raw to the terminal.
fn error(file: &Path, message: impl ToString) -> OutputError {
    OutputError {
        file: crate::input::shown_path(file),
        message: message.to_string(),
    }
}

/// What `-o` names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OutputPath {
    /// One PNG (`x.png`).
    Png(PathBuf),
    /// An animated GIF (`x.gif`).
    Gif(PathBuf),
    /// A folder for `frame_0001.png`, `frame_0002.png`, ...
    Folder(PathBuf),
}

impl OutputPath {
    /// `x.png` → one PNG, `x.gif` → GIF, a path ending in `/`, an existing folder or a name
    /// without extension → a PNG sequence in that folder. Refused, in one line that says what
    /// to name instead: another extension, `-` (standard output, which gives no format) and
    /// something there without an extension that is no folder (`/dev/full`, a FIFO).
    pub fn from_path(path: &Path) -> Result<OutputPath, OutputError> {
        let text = path.to_string_lossy();
        if text.ends_with('/') || path.is_dir() {
            return Ok(OutputPath::Folder(path.to_path_buf()));
        }
        match path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
        {
            Some(e) if e == "png" => Ok(OutputPath::Png(path.to_path_buf())),
            Some(e) if e == "gif" => Ok(OutputPath::Gif(path.to_path_buf())),
            // `-` is stdout for a text output ([`resolve`]); a picture's format cannot be
            // told from it (vkskin has no `--format`: the extension is the format).
            None if text == "-" => Err(error(
                path,
                "standard output gives no picture format; to write a picture to stdout, name \
                 a symlink with the extension, such as out.png -> /dev/stdout (one picture) \
                 or out.gif -> /dev/stdout (a clip)",
            )),
            // Something that is there and no folder (`-o /dev/full`, a FIFO, `/dev/stdout`, a
            // file `frames`): the format of a picture cannot be guessed from such a name, and
            // a PNG sequence needs a folder. The message is for one picture and for a clip
            // alike, since this does not know which is asked for.
            None if path.exists() => Err(error(
                path,
                "has no .png or .gif extension to choose the picture format, and is no folder \
                 for a PNG sequence; name a .png (one picture), a .gif or a folder ending in / \
                 (a clip); for a device, a FIFO or stdout, use a symlink with the extension, \
                 such as out.png -> /dev/full or out.gif -> /dev/stdout",
            )),
            None => Ok(OutputPath::Folder(path.to_path_buf())),
            Some(e) => Err(error(
                path,
                format!(
                    "cannot write .{}: name a .png, a .gif, or a folder (ending in /)",
                    crate::input::escaped(&e)
                ),
            )),
        }
    }

    /// After a PNG sequence of `written` frames into this folder is complete: removes the
    /// frames an **earlier vkskin sequence** left past it (`frame_0051.png` ... after 50 new
    /// ones), so that the folder holds one sequence, not the new one with the old one's tail;
    /// then records the new sequence in the folder's manifest. Returns how many frames were
    /// removed; nothing to do (0) for a PNG or a GIF.
    ///
    /// **Only frames provably ours.** `frame_%04d.png` is also what `ffmpeg -i x.mp4
    /// frame_%04d.png` writes, so a name proves nothing: `-o ./` in a folder of a user's own
    /// frames must not delete them. Each complete sequence therefore leaves a manifest,
    /// `SEQUENCE_MANIFEST` (`.vkskin-sequence`, written atomically), listing its frames with
    /// what identifies each file (inode, size, modification time). The next complete sequence
    /// into the folder removes only frames above its own count that the manifest lists *and*
    /// that are still exactly the file it recorded (a regular file: not a symlink or a
    /// folder): a frame the user has replaced or edited since is theirs, and stays. No
    /// manifest (a user's folder, a sequence from an older vkskin), or one that cannot be
    /// read, or not exactly our format: nothing is removed.
    ///
    /// Called only once the new sequence is complete, every frame renamed into place: a
    /// render that fails or is interrupted removes nothing and leaves the old manifest as it
    /// was (its tail frames still match it, so the next complete render removes them). A
    /// frame that cannot be removed is an error naming it, before the new manifest is
    /// written, so that the next complete render tries again; so is a manifest that cannot be
    /// written (a full disk: the frames are in place, but the next sequence would keep their
    /// tail). `written` 0 does nothing.
    pub fn remove_older_frames(&self, written: usize) -> Result<usize, OutputError> {
        let OutputPath::Folder(dir) = self else {
            return Ok(0);
        };
        // No frame written is no sequence: the older one, manifest and all, stays as it is.
        if written == 0 {
            return Ok(0);
        }
        remove_older(dir, &FRAMES, written)
    }

    /// [`OutputPath::remove_older_frames`] for the motion pictures beside the frames
    /// (`motion_0001.png`, `--motion-vectors`), with their own manifest: after a complete
    /// sequence with `written` of them (0 for a sequence drawn without motion vectors), the
    /// ones an earlier sequence left past them go, so that no motion picture stays beside a
    /// frame it was not made for. Called after `remove_older_frames`, for the same sequence.
    pub(crate) fn remove_older_motion(&self, written: usize) -> Result<usize, OutputError> {
        let OutputPath::Folder(dir) = self else {
            return Ok(0);
        };
        remove_older(dir, &MOTION, written)
    }
}

/// What names one kind of file of a PNG sequence, and the manifest that lists those vkskin
/// wrote.
struct Numbered {
    manifest: &'static str,
    pattern: &'static str,
    name: fn(usize) -> String,
}

/// The frames: `frame_0001.png`, listed in `.vkskin-sequence`.
const FRAMES: Numbered = Numbered {
    manifest: SEQUENCE_MANIFEST,
    pattern: MANIFEST_PATTERN,
    name: frame_name,
};

/// The motion pictures beside them: `motion_0001.png`, listed in `.vkskin-motion`.
const MOTION: Numbered = Numbered {
    manifest: ".vkskin-motion",
    pattern: "pattern motion_%04d.png",
    name: motion::motion_name,
};

/// The files of kind `kind` an earlier sequence left past `written` that are still exactly
/// what its manifest recorded, removed; then the manifest rewritten for this sequence (see
/// [`OutputPath::remove_older_frames`]).
fn remove_older(dir: &Path, kind: &Numbered, written: usize) -> Result<usize, OutputError> {
    let manifest = dir.join(kind.manifest);
    // None of this kind now, and no manifest of an older sequence's: nothing to record (a
    // folder of plain frames gets no motion manifest).
    if written == 0 && std::fs::symlink_metadata(&manifest).is_err() {
        return Ok(0);
    }
    let mut removed = 0;
    for (n, recorded) in read_manifest(&manifest, kind.pattern) {
        if n <= written as u64 {
            continue;
        }
        let path = dir.join((kind.name)(n as usize));
        // `symlink_metadata`: a symlink put there since is not followed, and not ours.
        let same = std::fs::symlink_metadata(&path)
            .is_ok_and(|meta| meta.is_file() && FrameStamp::of(&meta) == recorded);
        if !same {
            continue;
        }
        std::fs::remove_file(&path).map_err(|e| {
            error(
                &path,
                format!(
                    "cannot remove this frame of an older, longer sequence ({e}); the \
                     {written} new frames are in place"
                ),
            )
        })?;
        removed += 1;
    }
    if written == 0 {
        // None of this kind left: the manifest goes too (a file we wrote, under our name).
        std::fs::remove_file(&manifest)
            .map_err(|e| error(&manifest, format!("cannot remove this manifest ({e})")))?;
        return Ok(removed);
    }
    write_manifest(dir, &manifest, kind, written)?;
    Ok(removed)
}

crate::testing_pub! {
/// The manifest a complete PNG sequence leaves in its folder: which frames vkskin wrote, so
/// that the next sequence removes those and no one else's ([`OutputPath::remove_older_frames`]).
///
/// A text file: a first line `vkskin-sequence 1`, a line `pattern frame_%04d.png`, a line
/// `frames N`, then one line per frame that is a regular file, `NUMBER INODE SIZE SECONDS
/// NANOSECONDS` (the modification time since 1970).
const SEQUENCE_MANIFEST: &str = ".vkskin-sequence";
}

/// The first line of a [`SEQUENCE_MANIFEST`]: the format and its version.
const MANIFEST_HEADER: &str = "vkskin-sequence 1";

/// The names a manifest's frames have, as [`frame_name`] makes them.
const MANIFEST_PATTERN: &str = "pattern frame_%04d.png";

/// A manifest larger than this is not one we wrote (a million frames take about 50 MB): it is
/// not read, so a strange file cannot make us allocate without bound.
const MANIFEST_MAX_BYTES: u64 = 64 << 20;

/// What tells one frame file from another with the same name: its inode (a file renamed over
/// it, as every writer that writes atomically does, has another), its size and its
/// modification time to the nanosecond (an edit in place changes these).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct FrameStamp {
    inode: u64,
    size: u64,
    seconds: i64,
    nanos: u32,
}

impl FrameStamp {
    fn of(meta: &std::fs::Metadata) -> FrameStamp {
        #[cfg(unix)]
        let inode = std::os::unix::fs::MetadataExt::ino(meta);
        #[cfg(not(unix))]
        let inode = 0;
        let (seconds, nanos) = match meta
            .modified()
            .map(|t| t.duration_since(std::time::UNIX_EPOCH))
        {
            Ok(Ok(d)) => (d.as_secs() as i64, d.subsec_nanos()),
            // Before 1970, or no time at all: a stamp no file of ours has.
            _ => (-1, 0),
        };
        FrameStamp {
            inode,
            size: meta.len(),
            seconds,
            nanos,
        }
    }
}

/// The frames a [`SEQUENCE_MANIFEST`] lists, with their stamps; empty when there is none or
/// it is not exactly our format (then nothing is provably ours).
fn read_manifest(path: &Path, pattern: &str) -> Vec<(u64, FrameStamp)> {
    use std::io::Read;
    let Ok(file) = File::open(path) else {
        return Vec::new();
    };
    let mut text = String::new();
    if file
        .take(MANIFEST_MAX_BYTES + 1)
        .read_to_string(&mut text)
        .is_err()
        || text.len() as u64 > MANIFEST_MAX_BYTES
    {
        return Vec::new();
    }
    parse_manifest(&text, pattern).unwrap_or_default()
}

/// The frames of a manifest's text, or `None` when any line is not as [`write_manifest`]
/// writes it: the header, the pattern, the count, then frames numbered 1 to the count in
/// increasing order (frames that were not regular files are left out).
fn parse_manifest(text: &str, pattern: &str) -> Option<Vec<(u64, FrameStamp)>> {
    let mut lines = text.lines();
    if lines.next()? != MANIFEST_HEADER || lines.next()? != pattern {
        return None;
    }
    let count: u64 = lines.next()?.strip_prefix("frames ")?.parse().ok()?;
    let mut frames = Vec::new();
    let mut last = 0;
    for line in lines {
        let mut fields = line.split(' ');
        let mut next = || fields.next().filter(|f| !f.is_empty());
        let n: u64 = next()?.parse().ok()?;
        let stamp = FrameStamp {
            inode: next()?.parse().ok()?,
            size: next()?.parse().ok()?,
            seconds: next()?.parse().ok()?,
            nanos: next()?.parse().ok()?,
        };
        if next().is_some() || n <= last || n > count {
            return None;
        }
        last = n;
        frames.push((n, stamp));
    }
    Some(frames)
}

/// Records the complete sequence of `written` frames in `dir` in its manifest, atomically.
fn write_manifest(
    dir: &Path,
    manifest: &Path,
    kind: &Numbered,
    written: usize,
) -> Result<(), OutputError> {
    use std::fmt::Write as _;
    let pattern = kind.pattern;
    let mut text = format!("{MANIFEST_HEADER}\n{pattern}\nframes {written}\n");
    for n in 1..=written {
        let Ok(meta) = std::fs::symlink_metadata(dir.join((kind.name)(n))) else {
            continue;
        };
        if meta.is_file() {
            let s = FrameStamp::of(&meta);
            let _ = writeln!(text, "{n} {} {} {} {}", s.inode, s.size, s.seconds, s.nanos);
        }
    }
    AtomicFile::write_file(manifest, text.as_bytes())
}

/// The name of frame `n` (from 1) of a PNG sequence: `frame_0001.png`, ..., `frame_9999.png`,
/// `frame_10000.png`.
pub(crate) fn frame_name(n: usize) -> String {
    format!("frame_{n:04}.png")
}

// ---- a PNG sequence as a whole -------------------------------------------------------------

/// The `NAME` in a staging folder's temporary name: `.vkskin-seq.PID.N.nsNS.vkskin-tmp`.
const STAGING_NAME: &str = "vkskin-seq";

/// An output being written, which for a PNG sequence is staged: the frames go into a hidden
/// folder inside `DIR`, `DIR/.vkskin-seq.PID.N.nsNS.vkskin-tmp/`, and move into `DIR` only at
/// [`commit`](Staging::commit), once the whole sequence is complete and accepted. Dropped
/// without `commit` (an error, a panic), the staging folder and everything in it goes; so it
/// does on SIGINT, SIGTERM or SIGHUP where the program's handler calls
/// [`remove_temporaries_on_signal`]. An older
/// sequence in `DIR` is untouched either way, every frame of it.
///
/// **Why stage a whole sequence.** Each frame written straight into `DIR` replaced the older
/// sequence's frame of the same number as it went (atomically, one file at a time): a render
/// stopped half-way left the new frames 1 to 40 and the old 41 to 100, a mixed sequence that
/// is neither. A folder cannot be replaced atomically the way a file can (renaming a folder
/// over a non-empty one fails, and `DIR` may hold the user's other files), so the frames wait
/// together beside their final names, on the same file system, where each `rename` into place
/// is atomic and fast: the one moment the folder is mixed is the few milliseconds of those
/// renames, during which a signal waits until they are done ([`commit`](Staging::commit)).
/// Killed outright (SIGKILL, no handler runs), a render leaves its staging folder; a later
/// write into `DIR` removes it once it is ten minutes old and its process is gone, as it
/// does a left-behind temporary file (`remove_stale_temporaries`).
///
/// **Disk use.** While it is written, a sequence needs room for itself *and* the older one it
/// replaces: the older frames go only once the new ones are complete. A render that does not
/// fit fails with "no space left", the older sequence whole.
///
/// A PNG or a GIF needs no staging ([`AtomicFile`] already replaces it as a whole):
/// [`target`](Staging::target) is then the target itself.
///
/// ```no_run
/// use vkskin::output::{ClipWriter, Staging, OutputPath};
/// let staging = Staging::begin(&OutputPath::Folder("frames/".into()))?;
/// let mut clip = ClipWriter::create(staging.target(), 25.0, false)?;
/// # let picture = image::RgbaImage::new(1, 1);
/// clip.push(picture)?;
/// let written = clip.finish()?;
/// staging.commit(written)?; // only now do the frames appear in frames/
/// # Ok::<(), vkskin::output::OutputError>(())
/// ```
pub struct Staging {
    /// What `-o` named.
    named: OutputPath,
    /// `OutputPath::Folder` of the staging folder, or `named` again when nothing is staged.
    staged: OutputPath,
    /// The staging folder and its slot in the signal handler's registry; `None` for a PNG
    /// or a GIF, and once committed or removed.
    folder: Option<(PathBuf, Option<usize>)>,
    /// `DIR` did not exist and was made for this sequence: a sequence that fails removes it
    /// again (if nothing else went into it meanwhile).
    made_dir: bool,
}

impl Staging {
    /// Starts the output of `target`: for a folder, creates it (if need be) and the staging
    /// folder inside it, and removes what a killed render left there (see [`Staging`]).
    pub fn begin(target: &OutputPath) -> Result<Staging, OutputError> {
        let OutputPath::Folder(dir) = target else {
            return Ok(Staging {
                named: target.clone(),
                staged: target.clone(),
                folder: None,
                made_dir: false,
            });
        };
        let made_dir = !dir.exists();
        // `afile/` names no folder: stat of the name with its slash fails, so the name without
        // it (the last component) is what says that a file is in the way.
        let bare = dir.components().as_path();
        if std::fs::metadata(bare).is_ok_and(|m| !m.is_dir()) {
            return Err(error(
                dir,
                "cannot write frames there: it is a file, not a folder",
            ));
        }
        std::fs::create_dir_all(dir)
            .map_err(|e| error(dir, format!("cannot create the folder: {e}")))?;
        remove_stale_temporaries(dir);
        // A name a killed process of our id left is taken: the next number is tried, as for
        // a temporary file.
        let mut attempt = 0;
        let (folder, slot) = loop {
            let n = TEMP_COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let name = temp_name(
                STAGING_NAME.as_ref(),
                std::process::id(),
                n,
                pid_namespace(),
            );
            let folder = dir.join(name);
            // Registered before it exists, as a temporary file is.
            let slot = signal::register_folder(&folder);
            match std::fs::create_dir(&folder) {
                Ok(()) => break (folder, slot),
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists && attempt < 100 => {
                    signal::unregister_folder(slot);
                    attempt += 1;
                }
                Err(e) => {
                    signal::unregister_folder(slot);
                    if made_dir {
                        let _ = std::fs::remove_dir(dir);
                    }
                    return Err(error(
                        dir,
                        format!("cannot create a folder for the new frames in it: {e}"),
                    ));
                }
            }
        };
        Ok(Staging {
            named: target.clone(),
            staged: OutputPath::Folder(folder.clone()),
            folder: Some((folder, slot)),
            made_dir,
        })
    }

    /// Where to write: the staging folder for a PNG sequence, else `-o`'s own target.
    pub fn target(&self) -> &OutputPath {
        &self.staged
    }

    /// The sequence of `written` frames is complete and accepted: moves its frames from the
    /// staging folder into place, removes the staging folder, then the older sequence's tail
    /// and writes the manifest ([`OutputPath::remove_older_frames`]). Returns how many older
    /// frames were removed; 0, and nothing done, for a PNG or a GIF. `written` 0 is no
    /// sequence: the staging folder goes and the older sequence stays as it is.
    ///
    /// A signal (Ctrl-C) during the moves waits until this is done, then ends the process as
    /// it would have: stopping half-way would leave the very mixed sequence staging avoids.
    pub fn commit(mut self, written: usize) -> Result<usize, OutputError> {
        let Some((folder, slot)) = self.folder.take() else {
            return Ok(0);
        };
        let OutputPath::Folder(dir) = &self.named else {
            return Ok(0);
        };
        // Put back, so that an error below (or `written` 0) removes the staging folder.
        self.folder = Some((folder.clone(), slot));
        if written == 0 {
            return Ok(0);
        }
        // A folder under a frame's name would stop the moves half-way (a file cannot be
        // renamed over a folder): refused before the first one, the older sequence whole.
        for n in 1..=written {
            let to = dir.join(frame_name(n));
            if std::fs::symlink_metadata(&to).is_ok_and(|m| m.is_dir()) {
                return Err(error(
                    &to,
                    "is a folder, so the new frame cannot take its name; nothing was moved, \
                     the older sequence is as it was",
                ));
            }
        }
        let _deferred = signal::defer();
        let mut motion_written = 0;
        for n in 1..=written {
            let name = frame_name(n);
            let to = dir.join(&name);
            std::fs::rename(folder.join(&name), &to).map_err(|e| {
                error(
                    &to,
                    format!(
                        "cannot move this new frame into place ({e}); {} of the {written} new \
                         frames are in place, the older sequence is mixed with them",
                        n - 1
                    ),
                )
            })?;
            // `--motion-vectors`: the frame's motion picture, staged beside it, goes with it.
            let motion = motion::motion_name(n);
            let staged = folder.join(&motion);
            if staged.is_file() {
                let to = dir.join(&motion);
                std::fs::rename(&staged, &to).map_err(|e| {
                    error(
                        &to,
                        format!("cannot move this motion picture into place ({e})"),
                    )
                })?;
                motion_written = n;
            }
        }
        // The renames reach the disk when the folder is synced (not every file system can).
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
        self.folder = None;
        let _ = std::fs::remove_dir(&folder);
        signal::unregister_folder(slot);
        let removed = self.named.remove_older_frames(written)?;
        // The motion pictures an older sequence left: past this one's, or all of them when
        // this one was drawn without motion vectors.
        self.named.remove_older_motion(motion_written)?;
        Ok(removed)
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        let Some((folder, slot)) = self.folder.take() else {
            return;
        };
        // Removed before the handler forgets it, so that a signal meanwhile removes it too.
        let _ = std::fs::remove_dir_all(&folder);
        signal::unregister_folder(slot);
        if let (true, OutputPath::Folder(dir)) = (self.made_dir, &self.named) {
            // Only if empty: nothing of ours is left in it, and nothing of anyone else's goes.
            let _ = std::fs::remove_dir(dir);
        }
    }
}

// ---- atomic files ---------------------------------------------------------------------------

/// A file being written for `-o NAME`, by whichever of two ways the thing at `NAME` allows.
///
/// **Replaced atomically**: nothing, or a regular file, at the name (once symlinks are
/// followed). The data goes to a temporary file beside it, `.NAME.PID.N.nsNS.vkskin-tmp`, renamed
/// over the name by [`commit`](AtomicFile::commit). Dropped without `commit` (an error, a
/// panic), it removes the temporary file and leaves whatever was at the name untouched.
///
/// - A **symlink** stays a symlink: its final target is what is replaced (the temporary file
///   goes in the target's folder, where the rename is atomic). A dangling symlink gets its
///   target created; a symlink loop is one error line.
/// - A replaced file keeps its **permission bits** (`rwx` for owner, group and others; not
///   set-user/group-id, since the content is new) and, where we are allowed to (as root, or a
///   group we are in), its **owner and group**: `chmod 600 secret.obj` stays private, and root
///   writing a user's file leaves it that user's. Where the group cannot be kept (we are not
///   in it), the new file is in our group and loses the group's permission bits (`0640`
///   becomes `0600`): what was granted to the old group is not granted to ours
///   (`kept_mode`). A new file gets `0666 & ~umask`, as from any other program. (ACLs and extended attributes are not copied; a file with several
///   hard links gets a fresh one under this name, the other names keep the old content.)
/// - A temporary name fits in 255 bytes whatever the final name: a long `NAME` is shortened
///   in the temporary name (at a character boundary).
///
/// **Written straight through**: a FIFO, a character or block device (`/dev/null`, a tty), or
/// a file descriptor of this process by name (`/dev/stdout`, `/dev/stderr`, `/dev/fd/N`,
/// `/proc/self/fd/N`, or a symlink that leads to one; `-` is standard output). These are not files that a rename could
/// replace without breaking them (renaming over `/dev/null` as root would replace the
/// system's), and they are the usual Unix idioms: `-o /dev/stdout | gzip`, `-o fifo`. They are
/// opened and written, with no temporary file and no rename; a FIFO's open waits for its reader,
/// as every writer's does. A descriptor of ours is duplicated, not opened again, so that it
/// writes exactly where the shell pointed it (`>> log` appends; re-opening `/proc/self/fd/1`
/// would start at byte 0 of the file). There is no older file to keep here: what was written
/// before an error stays written, and the error is reported as for any file.
///
/// ```no_run
/// use std::io::Write;
/// let mut out = vkskin::output::AtomicFile::create("posed.obj".as_ref())?;
/// writeln!(out, "v 0 0 0").map_err(|e| out.error(e))?;
/// out.commit()?; // only now does posed.obj change
/// # Ok::<(), vkskin::output::OutputError>(())
/// ```
pub struct AtomicFile {
    /// The name as given, for messages.
    path: PathBuf,
    how: How,
    /// `None` once committed or discarded.
    file: Option<BufWriter<File>>,
    /// Renamed into place (or, straight through, flushed): nothing to remove.
    committed: bool,
}

/// How an [`AtomicFile`] reaches its destination.
enum How {
    /// A temporary file `temp` renamed over `target` (the name, symlinks followed) at commit.
    Replace {
        target: PathBuf,
        temp: PathBuf,
        /// Where `temp` sits in the signal handler's registry (`None` when it was full: the
        /// file is still written atomically, only a signal would leave it behind).
        slot: Option<usize>,
    },
    /// Opened and written as it is: nothing to rename, nothing to remove.
    Through,
}

/// Where `-o NAME` leads once symlinks are followed: see [`AtomicFile`].
#[derive(Debug)]
enum Destination {
    /// Nothing, or a regular file (`old`), at `target`: written beside it, renamed over it.
    Replace {
        target: PathBuf,
        old: Option<std::fs::Metadata>,
    },
    /// Something that is not a regular file (a FIFO, a device): opened and written.
    Open(PathBuf),
    /// A file descriptor of this process, named `/dev/stdout`, `/dev/fd/N`, ... or `-`
    /// (standard output): duplicated.
    #[cfg(unix)]
    Descriptor(std::os::fd::RawFd),
}

/// The longest name one folder entry may have on the usual file systems (ext4, XFS, Btrfs,
/// tmpfs: `NAME_MAX`, in bytes).
const NAME_MAX: usize = 255;

/// Symlinks followed before giving up, as the kernel does (`MAXSYMLINKS` is 40 on Linux).
const MAX_SYMLINKS: usize = 40;

/// The end of every temporary name: `.NAME.PID.N` + this.
const TEMP_SUFFIX: &str = ".vkskin-tmp";

/// The `N` of the next temporary name this process makes (files and staging folders alike).
static TEMP_COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// The temporary name for final name `name`, process `pid`, number `n`, in the PID namespace
/// `ns` ([`pid_namespace`]): `.NAME.PID.N.nsNS.vkskin-tmp` (`NS` in lowercase hex), or
/// `.NAME.PID.N.vkskin-tmp` where the namespace is not known. `NAME` is shortened (at a UTF-8
/// character boundary, or at any byte for a name that is not UTF-8) so that the whole fits in
/// [`NAME_MAX`] bytes. A final name of up to 255 bytes is allowed, so without the shortening
/// names of 237 bytes and more could not be written at all ("File name too long"). The
/// shortened part is only there to tell a person whose file it was; nothing maps a temporary
/// name back to its final name.
///
/// **Why the namespace.** A PID means something only in its PID namespace: two containers
/// sharing a volume each have a process 1, and a writer in the other container is in no
/// `/proc` of ours, so it would look dead to [`remove_stale_temporaries`]. With the namespace
/// in the name, a temporary file is judged dead only by a process of the same namespace.
fn temp_name(name: &std::ffi::OsStr, pid: u32, n: u64, ns: Option<u64>) -> std::ffi::OsString {
    let tag = ns.map_or_else(String::new, |ns| format!(".ns{ns:x}"));
    let tail = format!(".{pid}.{n}{tag}{TEMP_SUFFIX}");
    // At most 1 + 10 + 1 + 20 + 19 + 11 = 62 bytes of tail and the leading dot: at least 192
    // bytes are left for NAME.
    let room = NAME_MAX - 1 - tail.len();
    let mut temp = std::ffi::OsString::from(".");
    temp.push(shorten(name, room));
    temp.push(tail);
    temp
}

/// The identity of this process's PID namespace: the inode of `/proc/self/ns/pid` (what
/// `readlink` shows as `pid:[4026531836]`), read once. `None` where there is no such file
/// (not Linux, no `/proc`): then temporary names carry no namespace.
fn pid_namespace() -> Option<u64> {
    static NS: std::sync::OnceLock<Option<u64>> = std::sync::OnceLock::new();
    *NS.get_or_init(|| {
        #[cfg(target_os = "linux")]
        {
            use std::os::unix::fs::MetadataExt;
            std::fs::metadata("/proc/self/ns/pid").ok().map(|m| m.ino())
        }
        #[cfg(not(target_os = "linux"))]
        None
    })
}

/// `name` cut to at most `room` bytes: at a character boundary when it is UTF-8.
#[cfg(unix)]
fn shorten(name: &std::ffi::OsStr, room: usize) -> std::ffi::OsString {
    use std::os::unix::ffi::OsStrExt;
    let bytes = name.as_bytes();
    let mut end = bytes.len().min(room);
    if let Ok(text) = std::str::from_utf8(bytes) {
        while !text.is_char_boundary(end) {
            end -= 1;
        }
    }
    std::ffi::OsStr::from_bytes(&bytes[..end]).to_os_string()
}

/// `name` cut to at most `room` bytes of its UTF-8 form, at a character boundary.
#[cfg(not(unix))]
fn shorten(name: &std::ffi::OsStr, room: usize) -> std::ffi::OsString {
    let text = name.to_string_lossy();
    let mut end = text.len().min(room);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    text[..end].into()
}

/// The process id, number and PID namespace (`None`: a name without one, as vkskin wrote
/// them before it tagged names) of a temporary name that [`temp_name`] makes, else `None`.
/// Exactly that form, and no other: a leading dot, a non-empty `NAME`, then `.PID.N` as plain
/// decimal numbers (digits only, no sign, no leading zero, in range), optionally `.nsNS` with
/// `NS` plain lowercase hex (no leading zero, in range), and `.vkskin-tmp`, 255 bytes at most.
/// A shortened `NAME`, or one that is not UTF-8, is recognised like any other. The forms do
/// not overlap: `N` is digits only, the tag starts with `ns`.
fn parse_temp_name(file: &[u8]) -> Option<(u32, u64, Option<u64>)> {
    let mut rest = file
        .strip_prefix(b".")?
        .strip_suffix(TEMP_SUFFIX.as_bytes())
        .filter(|_| file.len() <= NAME_MAX)?;
    fn plain(digits: &[u8], digit: fn(&u8) -> bool) -> bool {
        !digits.is_empty() && digits.iter().all(digit) && (digits.len() == 1 || digits[0] != b'0')
    }
    let mut ns = None;
    if let Some(dot) = rest.iter().rposition(|&b| b == b'.') {
        if let Some(hex) = rest[dot + 1..].strip_prefix(b"ns") {
            let lower_hex = |b: &u8| b.is_ascii_digit() || (b'a'..=b'f').contains(b);
            if !plain(hex, lower_hex) {
                return None;
            }
            ns = Some(u64::from_str_radix(std::str::from_utf8(hex).ok()?, 16).ok()?);
            rest = &rest[..dot];
        }
    }
    let mut parts = rest.rsplitn(3, |&b| b == b'.');
    let (n, pid, name) = (parts.next()?, parts.next()?, parts.next()?);
    if name.is_empty() {
        return None;
    }
    fn number<T: std::str::FromStr>(digits: &[u8]) -> Option<T> {
        // Digits only, so UTF-8, and `parse` only checks the range.
        plain(digits, u8::is_ascii_digit)
            .then(|| std::str::from_utf8(digits).ok()?.parse().ok())
            .flatten()
    }
    Some((number(pid)?, number(n)?, ns))
}

/// How old a left-behind temporary file must be before it is removed: a write in progress
/// touches its file far more often than this.
const STALE_AFTER: std::time::Duration = std::time::Duration::from_secs(10 * 60);

/// Removes the temporary files earlier writes into `folder` left behind when their process was
/// killed outright (SIGKILL, the OOM killer, a power cut: no handler runs): every
/// `.NAME.PID.N.nsNS.vkskin-tmp` ([`parse_temp_name`]) that is ours (the same user), untouched
/// for [`STALE_AFTER`], of our PID namespace (see [`temp_name`]; a name without one, from an
/// older vkskin, counts as ours), and whose PID no running process has. Only where `/proc` says which
/// processes run (Linux), and once per folder per process (a PNG sequence writes thousands of
/// files into one folder). Failures are ignored: this is tidying, and the new write does not
/// depend on it.
fn remove_stale_temporaries(folder: &Path) {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::ffi::OsStrExt;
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
            let Some((pid, _, ns)) = parse_temp_name(entry.file_name().as_bytes()) else {
                continue;
            };
            // A PID of another namespace (another container on the same volume) says nothing
            // about our /proc; a name without a namespace (an older vkskin's) is judged by
            // ours, as before.
            if ns.is_some() && ns != pid_namespace() {
                continue;
            }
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
                if meta.is_dir() {
                    remove_stale_staging(&entry.path(), entry.file_name().as_bytes());
                } else {
                    let _ = std::fs::remove_file(entry.path());
                }
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = folder;
}

/// Removes a PNG sequence's staging folder ([`Staging`]) that a killed render left behind,
/// once [`remove_stale_temporaries`] has found it ours, old and its process gone: a folder
/// named `.vkskin-seq.PID.N.nsNS.vkskin-tmp` (a folder of another temporary name is not one
/// of ours), and in it only our frames (`frame_0001.png` ...) and temporary files, regular
/// files only. What else someone put there stays, and so does the folder then.
#[cfg(target_os = "linux")]
fn remove_stale_staging(folder: &Path, name: &[u8]) {
    use std::os::unix::ffi::OsStrExt;
    if !name.starts_with(format!(".{STAGING_NAME}.").as_bytes()) {
        return;
    }
    let Ok(entries) = std::fs::read_dir(folder) else {
        return;
    };
    for entry in entries.flatten() {
        let file = entry.file_name();
        let ours = is_frame_name(file.as_bytes()) || parse_temp_name(file.as_bytes()).is_some();
        if ours && entry.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
    let _ = std::fs::remove_dir(folder);
}

/// Whether `name` is one that [`frame_name`] makes: `frame_`, four digits or more, `.png`.
#[cfg(target_os = "linux")]
fn is_frame_name(name: &[u8]) -> bool {
    // A staged motion picture (`motion_0001.png`, `--motion-vectors`) is ours too.
    name.strip_prefix(b"frame_")
        .or_else(|| name.strip_prefix(b"motion_"))
        .and_then(|rest| rest.strip_suffix(b".png"))
        .is_some_and(|digits| digits.len() >= 4 && digits.iter().all(u8::is_ascii_digit))
}

/// The file descriptor of this process that `path` names, if it names one in the usual
/// spellings: `/dev/stdout` (1), `/dev/stderr` (2), `/dev/stdin` (0), `/dev/fd/N`,
/// `/proc/self/fd/N`, `/proc/thread-self/fd/N`, `/proc/PID/fd/N` and
/// `/proc/PID/task/TID/fd/N` with our own PID (what the others become once their folders'
/// symlinks are resolved).
#[cfg(unix)]
fn own_descriptor(path: &Path) -> Option<std::os::fd::RawFd> {
    let text = path.to_str()?;
    match text {
        "/dev/stdin" => return Some(0),
        "/dev/stdout" => return Some(1),
        "/dev/stderr" => return Some(2),
        _ => {}
    }
    let (folder, n) = text.rsplit_once('/')?;
    let pid = std::process::id().to_string();
    let ours = folder == "/dev/fd"
        || folder == "/proc/self/fd"
        || folder == "/proc/thread-self/fd"
        || folder == format!("/proc/{pid}/fd")
        || folder
            .strip_prefix(&format!("/proc/{pid}/task/"))
            .and_then(|t| t.strip_suffix("/fd"))
            .is_some_and(|tid| !tid.is_empty() && tid.bytes().all(|b| b.is_ascii_digit()));
    let plain = !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit());
    if ours && plain {
        n.parse().ok()
    } else {
        None
    }
}

/// Follows `path` to its [`Destination`]: symlink by symlink (at most [`MAX_SYMLINKS`]), each
/// relative target read from its link's folder, until a name that is our own descriptor, lies
/// in `/proc` (the kernel's names, never replaced), or is not a symlink. The folders on the
/// way are resolved by the kernel (`canonicalize`), so `/dev/fd/1` is seen as our
/// `/proc/PID/fd/1`.
fn resolve(path: &Path) -> Result<Destination, OutputError> {
    // `-o -` is standard output, as for most Unix tools (`-o /dev/stdout` is the same);
    // without this it would write a file named `-`.
    #[cfg(unix)]
    if path.as_os_str() == "-" {
        return Ok(Destination::Descriptor(1));
    }
    let mut current = path.to_path_buf();
    for _ in 0..=MAX_SYMLINKS {
        let name = current
            .file_name()
            .ok_or_else(|| error(path, "names no file (it ends in `..` or is empty)"))?
            .to_os_string();
        // The folder with its symlinks resolved; where it cannot be (it does not exist), the
        // name is kept as it is and the error comes from creating the file.
        let folder = match current.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if let Ok(real) = std::fs::canonicalize(&folder) {
            current = real.join(&name);
        }
        #[cfg(unix)]
        if let Some(fd) = own_descriptor(&current) {
            return Ok(Destination::Descriptor(fd));
        }
        if current.starts_with("/proc") {
            return Ok(Destination::Open(current));
        }
        match std::fs::symlink_metadata(&current) {
            Ok(meta) if meta.file_type().is_symlink() => {
                let link = std::fs::read_link(&current)
                    .map_err(|e| error(path, format!("cannot read the symlink: {e}")))?;
                // `join` keeps an absolute target as it is.
                current = current
                    .parent()
                    .map_or_else(|| link.clone(), |folder| folder.join(&link));
            }
            Ok(meta) if meta.is_file() => {
                return Ok(Destination::Replace {
                    target: current,
                    old: Some(meta),
                })
            }
            Ok(meta) if meta.is_dir() => {
                return Err(error(path, "is a folder; name a file to write"));
            }
            Ok(_) => return Ok(Destination::Open(current)),
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                return Ok(Destination::Replace {
                    target: current,
                    old: None,
                })
            }
            Err(e) => return Err(error(path, format!("cannot write there: {e}"))),
        }
    }
    Err(error(
        path,
        format!("more than {MAX_SYMLINKS} symlinks in a row (a symlink loop?)"),
    ))
}

/// Refuses, before any work, a name [`AtomicFile::create`] would refuse: a folder, a symlink
/// loop, a symlink to a folder, a name under a folder that does not exist. Creates nothing.
pub fn check_writable(path: &Path) -> Result<(), OutputError> {
    if let Destination::Replace { target, .. } = resolve(path)? {
        let folder = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if !folder.is_dir() {
            let shown = if target == path {
                String::new()
            } else {
                format!(
                    " (the symlink leads to {})",
                    crate::input::shown_path(&target)
                )
            };
            return Err(error(
                path,
                format!("cannot write there: {}{shown}", folder_words(folder)),
            ));
        }
    }
    Ok(())
}

/// Why `folder`, which an output's parent should be, is not one, in words for a message:
/// "`F` does not exist (make the folder first)" or "`F` is not a folder" (a file stands there).
pub fn folder_words(folder: &Path) -> String {
    let shown = crate::input::shown_path(folder);
    if std::fs::symlink_metadata(folder).is_err() {
        format!("{shown} does not exist (make the folder first)")
    } else {
        format!("{shown} is not a folder")
    }
}

/// Whether standard output is where an output is being written (`-o /dev/stdout`, or a pipe
/// or file that both lead to): then every other line for stdout (the "wrote ..." summary)
/// must go to stderr instead, or it would end up inside the data. Set by
/// [`AtomicFile::create`]; never cleared.
pub fn stdout_taken() -> bool {
    STDOUT_TAKEN.load(std::sync::atomic::Ordering::SeqCst)
}

static STDOUT_TAKEN: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Notes in [`STDOUT_TAKEN`] whether `file`, written straight through, is the same file as
/// standard output: the same pipe, FIFO, socket or regular file. Not a character device: a
/// terminal shows a summary after the data harmlessly, and `-o /dev/null > /dev/null` asks
/// for quiet, not for the summary on stderr.
#[cfg(unix)]
fn note_if_stdout(file: &File) {
    use std::os::fd::AsFd;
    use std::os::unix::fs::{FileTypeExt, MetadataExt};
    let Ok(stdout) = io::stdout().as_fd().try_clone_to_owned() else {
        return;
    };
    let (Ok(ours), Ok(out)) = (file.metadata(), File::from(stdout).metadata()) else {
        return;
    };
    if ours.dev() == out.dev() && ours.ino() == out.ino() && !ours.file_type().is_char_device() {
        STDOUT_TAKEN.store(true, std::sync::atomic::Ordering::SeqCst);
    }
}

/// A duplicate of our descriptor `fd`, for writing to (see [`AtomicFile`] on why not re-open).
#[cfg(unix)]
fn duplicate(path: &Path, fd: std::os::fd::RawFd) -> Result<File, OutputError> {
    use std::os::fd::FromRawFd;
    // SAFETY: F_DUPFD_CLOEXEC reads no memory; it returns a new descriptor (>= 3, closed on
    // exec) or -1. Nothing else owns the new one, so the File may close it.
    let copy = unsafe { libc::fcntl(fd, libc::F_DUPFD_CLOEXEC, 3) };
    if copy < 0 {
        let e = io::Error::last_os_error();
        return Err(error(path, format!("cannot write: descriptor {fd}: {e}")));
    }
    // SAFETY: `copy` is a descriptor this process just made and nothing else owns.
    let file = unsafe { File::from_raw_fd(copy) };
    // SAFETY: F_GETFL reads the descriptor's flags and touches no memory.
    let flags = unsafe { libc::fcntl(copy, libc::F_GETFL) };
    if flags >= 0 && (flags & libc::O_ACCMODE) == libc::O_RDONLY {
        return Err(error(
            path,
            format!("cannot write: descriptor {fd} is open for reading only"),
        ));
    }
    Ok(file)
}

/// Makes the new file `file` look like the one it replaces, `old`: permission bits, then owner
/// and group where allowed (see [`AtomicFile`]). The mode is set after `fchown`, which clears
/// set-id bits and may otherwise leave the mode changed.
#[cfg(unix)]
fn keep_owner_and_mode(file: &File, old: &std::fs::Metadata) -> io::Result<()> {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let new = file.metadata()?;
    if new.uid() != old.uid() || new.gid() != old.gid() {
        // Root may give the file to anyone; its owner may change the group to one they are
        // in. Anything else is not allowed, and not an error: the file is written either way.
        if std::os::unix::fs::fchown(file, Some(old.uid()), Some(old.gid())).is_err() {
            let _ = std::os::unix::fs::fchown(file, None, Some(old.gid()));
        }
    }
    // Which group the file has now, whatever the calls above did (or a set-group-id folder).
    let group_kept = file.metadata()?.gid() == old.gid();
    file.set_permissions(std::fs::Permissions::from_mode(kept_mode(
        old.mode(),
        group_kept,
    )))
}

/// The permission bits a replaced file's successor gets: the old file's `rwx` bits (no
/// set-id or sticky bit: the content is new), less the group's bits when the group could not
/// be kept (`group_kept` false: we are not root and not in the old file's group, so the new
/// file is in our group instead).
///
/// **Why the group's bits go then.** They were granted to the *old* group. Under our group
/// they would grant the same to other people: a `0640` file of group `payroll`, rewritten by
/// a user outside `payroll`, would otherwise become readable by that user's group. The
/// owner's and others' bits mean the same whoever the group is, so they stay: `0640` becomes
/// `0600`, `0664` becomes `0604`.
fn kept_mode(old_mode: u32, group_kept: bool) -> u32 {
    let bits = old_mode & 0o777;
    if group_kept {
        bits
    } else {
        bits & !0o070
    }
}

impl AtomicFile {
    /// Starts writing `path` (see [`AtomicFile`] for which way). To be replaced: creates the
    /// temporary file in the folder of the name's final target (the same file system, so the
    /// rename is atomic), with the old file's mode and owner; the name itself is not touched
    /// yet. Straight through: opens it (a FIFO waits here for its reader).
    pub fn create(path: &Path) -> Result<AtomicFile, OutputError> {
        let (target, old) = match resolve(path)? {
            Destination::Replace { target, old } => (target, old),
            Destination::Open(real) => {
                // No create, and `truncate` only matters for a regular file (one reached
                // through /proc): as `>` would do. FIFOs and devices ignore it.
                let file = std::fs::OpenOptions::new()
                    .write(true)
                    .truncate(true)
                    .open(&real)
                    .map_err(|e| error(path, format!("cannot open for writing: {e}")))?;
                return Ok(AtomicFile::through(path, file));
            }
            #[cfg(unix)]
            Destination::Descriptor(fd) => {
                let file = duplicate(path, fd)?;
                return Ok(AtomicFile::through(path, file));
            }
        };
        let (temp, slot, file) = AtomicFile::create_temporary(path, &target, old.as_ref())?;
        #[cfg(unix)]
        if let Some(old) = &old {
            if let Err(e) = keep_owner_and_mode(&file, old) {
                drop(file);
                let _ = std::fs::remove_file(&temp);
                signal::unregister(slot);
                return Err(error(path, format!("cannot keep the old file's mode: {e}")));
            }
        }
        Ok(AtomicFile {
            path: path.to_path_buf(),
            how: How::Replace { target, temp, slot },
            file: Some(BufWriter::new(file)),
            committed: false,
        })
    }

    fn through(path: &Path, file: File) -> AtomicFile {
        #[cfg(unix)]
        note_if_stdout(&file);
        AtomicFile {
            path: path.to_path_buf(),
            how: How::Through,
            file: Some(BufWriter::new(file)),
            committed: false,
        }
    }

    /// Creates `.NAME.PID.N.nsNS.vkskin-tmp` beside `target`, registered with the signal handler.
    /// An `old` file's permission bits, less the group's, are the new file's from its first
    /// moment (less the umask), so that a private file's data is never readable by others on
    /// the way; the group's come back once the group is known to be kept.
    fn create_temporary(
        path: &Path,
        target: &Path,
        old: Option<&std::fs::Metadata>,
    ) -> Result<(PathBuf, Option<usize>, File), OutputError> {
        let name = target
            .file_name()
            .ok_or_else(|| error(path, "names no file (it ends in `..` or is empty)"))?;
        let folder = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        remove_stale_temporaries(&folder);
        let mut options = std::fs::OpenOptions::new();
        options.write(true).create_new(true);
        // Without the group's bits until `keep_owner_and_mode` knows whether the old group
        // could be kept: the file starts in our group, where they would grant too much.
        #[cfg(unix)]
        if let Some(old) = old {
            use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
            options.mode(kept_mode(old.permissions().mode(), false));
        }
        #[cfg(not(unix))]
        let _ = old;
        // A name left by a killed process whose id this process now has (in a container every
        // run may be PID 1) is taken: the next number is tried instead.
        let mut attempt = 0;
        loop {
            let n = TEMP_COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let temp = folder.join(temp_name(name, std::process::id(), n, pid_namespace()));
            // Registered before it exists, so that there is no moment when the file exists and
            // a signal would not remove it.
            let slot = signal::register(&temp);
            match options.open(&temp) {
                Ok(file) => return Ok((temp, slot, file)),
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists && attempt < 100 => {
                    signal::unregister(slot);
                    attempt += 1;
                }
                Err(e) => {
                    signal::unregister(slot);
                    return Err(error(path, format!("cannot create: {e}")));
                }
            }
        }
    }

    /// The final path, as given to [`create`](Self::create).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether this file is written straight through (a FIFO, a device, `/dev/stdout`) rather
    /// than replaced atomically.
    pub fn is_straight_through(&self) -> bool {
        matches!(self.how, How::Through)
    }

    /// An [`OutputError`] naming the final path, for a failed `write`.
    pub fn error(&self, e: impl ToString) -> OutputError {
        error(&self.path, e)
    }

    /// Flushes, syncs the data to disk, and renames the file into place. Only after `Ok` does
    /// the final path hold the new content; on `Err` the temporary file is gone and the final
    /// path is as it was. Straight through: flushes and syncs (what cannot sync, a pipe or a
    /// terminal, is not an error).
    pub fn commit(mut self) -> Result<(), OutputError> {
        let Some(writer) = self.file.take() else {
            return Err(error(
                &self.path,
                "already written (a bug: please report it)",
            ));
        };
        let file = writer
            .into_inner()
            .map_err(|e| error(&self.path, format!("cannot write: {}", e.into_error())))?;
        let How::Replace { target, temp, slot } = &mut self.how else {
            self.committed = true;
            return match file.sync_all() {
                Err(e) if !cannot_sync(&e) => Err(error(&self.path, format!("cannot write: {e}"))),
                _ => Ok(()),
            };
        };
        // The data must be on disk before the new name points at it: else a crash just after
        // the rename can leave an empty file under the final name.
        let result = file
            .sync_all()
            .and_then(|()| std::fs::rename(&*temp, &*target));
        match result {
            Ok(()) => {
                self.committed = true;
                // After the rename, so that a signal in between unlinks a name that no longer
                // exists (harmless) rather than leaving the temporary file.
                signal::unregister(slot.take());
                // The rename itself reaches the disk when the folder is synced. Not every file
                // system can sync a folder; the file is in place either way, so a failure here
                // is not an error.
                if let Some(folder) = target.parent() {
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

    /// Commits `files` in order as one step as far as signals go: a SIGINT, SIGTERM or SIGHUP
    /// that comes meanwhile waits until all are in place (then cleans up and exits as it would
    /// have). For an output of several files that only make sense together, a `.gltf` and its
    /// `.bin`: stopped between the two renames, the older `.gltf` would name a new `.bin`. (The
    /// wait lasts as long as the files take to reach the disk.) On an error the files not yet
    /// committed are removed, and those already renamed stay.
    pub fn commit_all(files: Vec<AtomicFile>) -> Result<(), OutputError> {
        let _deferred = signal::defer();
        for file in files {
            file.commit()?;
        }
        Ok(())
    }

    /// Writes `bytes` to `path` atomically: [`create`](Self::create), write, [`commit`](Self::commit).
    pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
        let mut out = AtomicFile::create(path)?;
        out.write_all(bytes)
            .map_err(|e| out.error(format!("cannot write: {e}")))?;
        out.commit()
    }
}

/// Whether a failed `fsync` only says that the thing cannot be synced: EINVAL for a pipe, a
/// socket, a terminal or `/dev/null`, whose data is in the reader's hands, not on a disk.
fn cannot_sync(e: &io::Error) -> bool {
    #[cfg(unix)]
    if e.raw_os_error() == Some(libc::EINVAL) {
        return true;
    }
    matches!(
        e.kind(),
        io::ErrorKind::InvalidInput | io::ErrorKind::Unsupported
    )
}

/// The error of a write after `commit` (which takes `self`, so there is none): a bug.
fn committed_already() -> io::Error {
    io::Error::other("the file was already written (a bug: please report it)")
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file.as_mut().ok_or_else(committed_already)?.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file.as_mut().ok_or_else(committed_already)?.flush()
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
        if let How::Replace { temp, slot, .. } = &mut self.how {
            let _ = std::fs::remove_file(&*temp);
            signal::unregister(slot.take());
        }
    }
}

/// What a program's SIGINT, SIGTERM or SIGHUP handler calls to remove every temporary file
/// and staging folder still open: older files under the final names are untouched. The
/// library installs no handler itself (a process's signal handling is its program's choice;
/// the `vkskin` program installs one in `main` and exits with 128 + the signal's number, as a
/// shell reports a process it stopped). Without one, outputs are still atomic: a signal then
/// leaves a temporary file beside the final name, never a half-written final file, and a later
/// write into the folder removes it once it is stale.
///
/// Async-signal-safe (lock-free loads and swaps, `unlink`, `rmdir`; no allocation). Returns
/// `true` when the files are gone and the handler should end the process (with `_exit`, not
/// `exit`). Returns `false`, removing nothing, when the signal came while a PNG sequence's
/// frames move into place ([`Staging::commit`]): the handler should then just return; the
/// signal is raised again on the committing thread once the frames are in place, and reaches
/// the handler a second time.
pub fn remove_temporaries_on_signal(signal: i32) -> bool {
    signal::on_signal(signal)
}

/// The registry of temporary paths a signal handler removes (the program's handler, through
/// [`remove_temporaries_on_signal`]).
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
/// A PNG sequence's staging folder is registered whole, not frame by frame (a sequence has
/// thousands of frames, the table 64 slots): the handler forms each frame's path in a buffer
/// allocated at registration, unlinks `frame_0001.png` onwards, then removes the folder.
///
/// The one window left: a handler on another thread unlinks a slot's path just before a writer
/// creates that file, and exits a few microseconds later. The file would then survive (a
/// staging folder then too, since it is not empty; the stale cleanup takes both later).
#[cfg(unix)]
mod signal {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    use std::path::Path;
    use std::ptr::null_mut;
    use std::sync::atomic::{AtomicBool, AtomicI32, AtomicPtr, Ordering};

    /// Temporary files open at once that a signal removes: vkskin has one or two at a time.
    const SLOTS: usize = 64;

    static TEMP_PATHS: [AtomicPtr<libc::c_char>; SLOTS] =
        [const { AtomicPtr::new(null_mut()) }; SLOTS];

    /// Records `path` for the handler; `None` when the table is full or the path holds a NUL.
    pub(super) fn register(path: &Path) -> Option<usize> {
        let c = CString::new(path.as_os_str().as_bytes()).ok()?.into_raw();
        let slot = claim(&TEMP_PATHS, c);
        if slot.is_none() {
            // SAFETY: `c` came from `CString::into_raw` above and was stored nowhere.
            drop(unsafe { CString::from_raw(c) });
        }
        slot
    }

    /// Stores `p` in the first empty slot of `slots` (the handler reads them): that slot's
    /// index, or `None` when every slot is taken.
    fn claim<T>(slots: &[AtomicPtr<T>], p: *mut T) -> Option<usize> {
        slots.iter().position(|slot| {
            slot.compare_exchange(null_mut(), p, Ordering::SeqCst, Ordering::SeqCst)
                .is_ok()
        })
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

    /// A PNG sequence's staging folder (see [`super::Staging`]) as the handler empties it:
    /// the folder's path, then room for `/frame_NNNN.png` and a NUL, so that the handler can
    /// form each frame's path in place, without allocating.
    struct Folder {
        /// The folder's path, then `/`, then [`NAME_ROOM`] bytes.
        bytes: Box<[u8]>,
        /// The length of the folder's path.
        len: usize,
    }

    /// `frame_` + up to 20 digits + `.png` + NUL.
    const NAME_ROOM: usize = 6 + 20 + 4 + 1;

    /// Staging folders at once that a signal removes: vkskin writes one sequence at a time.
    const FOLDER_SLOTS: usize = 4;

    static FOLDERS: [AtomicPtr<Folder>; FOLDER_SLOTS] =
        [const { AtomicPtr::new(null_mut()) }; FOLDER_SLOTS];

    /// A signal that arrived while [`defer`] held it back: 0 for none.
    static PENDING: AtomicI32 = AtomicI32::new(0);

    /// Whether a signal now waits (see [`defer`]).
    static DEFERRING: AtomicBool = AtomicBool::new(false);

    /// Records the staging folder `path` for the handler, which then removes its frames
    /// (`frame_0001.png` ...) and the folder; `None` when the table is full or the path holds
    /// a NUL (the sequence is still staged; only a signal would leave the folder behind, for
    /// the stale cleanup).
    pub(super) fn register_folder(path: &Path) -> Option<usize> {
        let path = path.as_os_str().as_bytes();
        if path.contains(&0) {
            return None;
        }
        let mut bytes = vec![0u8; path.len() + 1 + NAME_ROOM].into_boxed_slice();
        bytes[..path.len()].copy_from_slice(path);
        bytes[path.len()] = b'/';
        let folder = Box::into_raw(Box::new(Folder {
            bytes,
            len: path.len(),
        }));
        let slot = claim(&FOLDERS, folder);
        if slot.is_none() {
            // SAFETY: `folder` came from `Box::into_raw` above and was stored nowhere.
            drop(unsafe { Box::from_raw(folder) });
        }
        slot
    }

    /// Forgets folder slot `slot` (ownership passes by `swap`, as for the paths).
    pub(super) fn unregister_folder(slot: Option<usize>) {
        let Some(i) = slot else { return };
        let p = FOLDERS[i].swap(null_mut(), Ordering::SeqCst);
        if !p.is_null() {
            // SAFETY: only `register_folder` stores pointers, each from `Box::into_raw`, and
            // the swap made this thread its only owner.
            drop(unsafe { Box::from_raw(p) });
        }
    }

    /// Holds SIGINT, SIGTERM and SIGHUP back until the guard is dropped, which then acts on
    /// one that came meanwhile (the cleanup, and the exit). For the few milliseconds in
    /// which a sequence's frames move into place: stopped half-way, they would leave the
    /// folder mixed. A flag the handler reads rather than a signal mask, since a process
    /// signal goes to any thread that does not block it (the GPU driver has threads too).
    pub(super) fn defer() -> Deferred {
        DEFERRING.store(true, Ordering::SeqCst);
        Deferred
    }

    pub(super) struct Deferred;

    impl Drop for Deferred {
        fn drop(&mut self) {
            DEFERRING.store(false, Ordering::SeqCst);
            let pending = PENDING.swap(0, Ordering::SeqCst);
            if pending != 0 {
                // Raised again, now that the frames are in place: the program's handler (the
                // library installs none) runs on this thread, removes what is left and exits.
                // SAFETY: `raise` has no preconditions beyond a valid signal number, and
                // `pending` is one a handler was called with.
                unsafe { libc::raise(pending) };
            }
        }
    }

    /// Writes `frame_{n:04}.png` and a NUL into `out` (at least [`NAME_ROOM`] bytes), without
    /// allocating: the handler's [`super::frame_name`].
    fn put_frame_name(out: &mut [u8], n: usize) {
        let mut digits = [0u8; 20];
        let (mut len, mut rest) = (0, n);
        while rest > 0 || len < 4 {
            digits[len] = b'0' + (rest % 10) as u8;
            rest /= 10;
            len += 1;
        }
        out[..6].copy_from_slice(b"frame_");
        for i in 0..len {
            out[6 + i] = digits[len - 1 - i];
        }
        out[6 + len..6 + len + 5].copy_from_slice(b".png\0");
    }

    /// Removes the frames of a staging folder, then the folder. The frames are numbered from
    /// 1 without a gap (written in order), so the sweep stops after a run of names that were
    /// not there; a frame another thread moves in meanwhile makes `rmdir` fail, and a second
    /// sweep takes it.
    ///
    /// SAFETY: `folder` is a [`Folder`] this handler owns.
    unsafe fn empty_folder(folder: *mut Folder) {
        // SAFETY: see the function's contract; nothing else holds it.
        let folder = unsafe { &mut *folder };
        let len = folder.len;
        for _ in 0..2 {
            let (mut n, mut missed) = (1, 0);
            while missed < 64 {
                put_frame_name(&mut folder.bytes[len + 1..], n);
                // SAFETY: a NUL-terminated path in memory this handler owns.
                if unsafe { libc::unlink(folder.bytes.as_ptr().cast()) } == 0 {
                    missed = 0;
                } else {
                    missed += 1;
                }
                n += 1;
            }
            folder.bytes[len] = 0;
            // SAFETY: the folder's path, NUL-terminated now.
            let done = unsafe { libc::rmdir(folder.bytes.as_ptr().cast()) } == 0;
            folder.bytes[len] = b'/';
            if done {
                break;
            }
        }
    }

    /// [`super::remove_temporaries_on_signal`]: `false` while a commit defers the signal.
    pub(super) fn on_signal(signal: libc::c_int) -> bool {
        if DEFERRING.load(Ordering::SeqCst) {
            PENDING.store(signal, Ordering::SeqCst);
            return false;
        }
        // The temporary files first: a frame's, inside a staging folder, is one of them.
        for slot in &TEMP_PATHS {
            let p = slot.swap(null_mut(), Ordering::SeqCst);
            if !p.is_null() {
                // SAFETY: a NUL-terminated path that the handler now owns and never frees (the
                // process ends); unlink is async-signal-safe.
                unsafe { libc::unlink(p) };
            }
        }
        for slot in &FOLDERS {
            let p = slot.swap(null_mut(), Ordering::SeqCst);
            if !p.is_null() {
                // SAFETY: the swap made the handler its owner; it is never freed (the process
                // ends). unlink and rmdir are async-signal-safe.
                unsafe { empty_folder(p) };
            }
        }
        true
    }
}

/// Without Unix signals there is nothing to register; files are still written atomically.
#[cfg(not(unix))]
mod signal {
    pub(super) fn register(_: &std::path::Path) -> Option<usize> {
        None
    }
    pub(super) fn unregister(_: Option<usize>) {}
    pub(super) fn register_folder(_: &std::path::Path) -> Option<usize> {
        None
    }
    pub(super) fn unregister_folder(_: Option<usize>) {}
    pub(super) fn defer() {}
    pub(super) fn on_signal(_: i32) -> bool {
        true
    }
}

// ---- pictures -------------------------------------------------------------------------------

/// Delay of GIF frame `i` (0-based) in hundredths of a second at `fps`, so that frame `i` ends
/// at the hundredth nearest to its true end time.
pub(crate) fn gif_delay_cs(i: usize, fps: f64) -> u32 {
    let end = |k: usize| (k as f64 * 100.0 / fps).round() as i64;
    (end(i + 1) - end(i)).max(1) as u32
}

crate::testing_pub! {
/// Encodes `image` as PNG into `out`, and flushes it: a buffered writer dropped unflushed would
/// throw the error of its last write away.
fn write_png<W: Write>(out: &mut W, image: &RgbaImage) -> image::ImageResult<()> {
    PngEncoder::new(&mut *out).write_image(
        image.as_raw(),
        image.width(),
        image.height(),
        ExtendedColorType::Rgba8,
    )?;
    out.flush()?;
    Ok(())
}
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
/// a whole, appears under its final name only when complete. A PNG sequence as a whole is
/// atomic only when written into a [`Staging`] folder (as `render` and `crowd` do): straight
/// into `DIR`, each frame replaces an older one's as it is written.
pub enum ClipWriter {
    /// Frames into one GIF.
    Gif {
        /// The encoder, writing through an [`AtomicFile`].
        gif: Box<GifWriter<AtomicFile>>,
        /// The GIF's final path.
        path: PathBuf,
    },
    /// Frames as `frame_0001.png`, ... into a folder.
    Folder {
        /// The folder (a staging folder when the sequence is staged).
        dir: PathBuf,
        /// Frames written so far.
        written: usize,
    },
}

impl ClipWriter {
    /// Starts a GIF (looping forever when `looping`, else played once) or a PNG sequence.
    /// An older GIF at the path stays as it is until [`finish`](Self::finish) succeeds.
    pub fn create(target: &OutputPath, fps: f64, looping: bool) -> Result<ClipWriter, OutputError> {
        match target {
            OutputPath::Gif(path) => {
                let file = AtomicFile::create(path)?;
                let gif = GifWriter::new(file, fps, looping).map_err(|e| error(path, e))?;
                Ok(ClipWriter::Gif {
                    gif: Box::new(gif),
                    path: path.clone(),
                })
            }
            OutputPath::Folder(dir) => {
                std::fs::create_dir_all(dir)
                    .map_err(|e| error(dir, format!("cannot create the folder: {e}")))?;
                Ok(ClipWriter::Folder {
                    dir: dir.clone(),
                    written: 0,
                })
            }
            OutputPath::Png(path) => Err(error(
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
                let path = dir.join(frame_name(*written + 1));
                save_png(&path, &image)?;
                *written += 1;
                Ok(())
            }
        }
    }

    /// Finishes the file (the GIF's trailer, flush, sync, rename into place); returns how many
    /// pictures were written. Only `Ok` means the output is complete.
    ///
    /// A PNG sequence written into the folder of an older, longer one leaves that one's tail
    /// here (`frame_0051.png` ...): [`Staging::commit`] moves the new frames into place, then
    /// [`OutputPath::remove_older_frames`] removes that tail (only frames
    /// the folder's manifest proves vkskin's) and records this sequence in the manifest, so
    /// that the next one can tell these frames from a user's. It is the
    /// caller's step, taken once the whole output is accepted (vkskin's `render` takes it after
    /// the validation layer's verdict too), because a removed frame cannot come back.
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
            OutputPath::from_path(Path::new("a.png")).unwrap(),
            OutputPath::Png("a.png".into())
        );
        assert_eq!(
            OutputPath::from_path(Path::new("a.GIF")).unwrap(),
            OutputPath::Gif("a.GIF".into())
        );
        assert_eq!(
            OutputPath::from_path(Path::new("frames/")).unwrap(),
            OutputPath::Folder("frames/".into())
        );
        assert_eq!(
            OutputPath::from_path(Path::new("frames")).unwrap(),
            OutputPath::Folder("frames".into())
        );
        assert!(OutputPath::from_path(Path::new("a.jpg")).is_err());
    }

    /// `-` is no picture target (it would have been a folder named `-`), and a name in an
    /// error shows its control characters escaped, never raw (an escape sequence in a file
    /// name would reach the terminal).
    #[test]
    fn dash_is_no_picture_target_and_error_names_are_escaped() {
        let e = OutputPath::from_path(Path::new("-"))
            .expect_err("no format")
            .to_string();
        assert!(e.starts_with("-: ") && e.contains("symlink"), "{e}");
        let e = OutputPath::from_path(Path::new("q\u{1b}x.j\u{7}g"))
            .expect_err("jpg")
            .to_string();
        assert!(!e.chars().any(char::is_control), "{e:?}");
        assert!(
            e.starts_with("q\\x1bx.j\\x07g: ") && e.contains(".j\\x07g:"),
            "{e}"
        );
    }

    #[cfg(unix)]
    fn os(bytes: &[u8]) -> std::ffi::OsString {
        use std::os::unix::ffi::OsStrExt;
        std::ffi::OsStr::from_bytes(bytes).to_os_string()
    }

    #[cfg(unix)]
    fn bytes(name: &std::ffi::OsStr) -> Vec<u8> {
        use std::os::unix::ffi::OsStrExt;
        name.as_bytes().to_vec()
    }

    /// Every final name up to 255 bytes gets a temporary name of at most 255 bytes, which the
    /// stale-file cleanup recognises with its process id, number and PID namespace (or none);
    /// short names are whole.
    #[cfg(unix)]
    #[test]
    fn temporary_names_fit_255_bytes_and_are_recognised() {
        let ascii = "a".repeat(251) + ".obj";
        // 'é' is two bytes: a cut must not split one.
        let accents = "é".repeat(125) + ".obj.";
        let mut not_utf8 = vec![0xff; 250];
        not_utf8.extend_from_slice(b".obj");
        let short = "walk.gif".to_string();
        for name in [
            ascii.as_bytes(),
            accents.as_bytes(),
            not_utf8.as_slice(),
            short.as_bytes(),
        ] {
            assert!(name.len() <= 255);
            for (pid, n) in [(1u32, 0u64), (4_294_967_295, u64::MAX), (12345, 7)] {
                for ns in [None, Some(0), Some(4_026_531_836), Some(u64::MAX)] {
                    let temp = bytes(&temp_name(&os(name), pid, n, ns));
                    assert!(temp.len() <= 255, "{} bytes", temp.len());
                    assert_eq!(parse_temp_name(&temp), Some((pid, n, ns)));
                    if let Ok(name) = std::str::from_utf8(name) {
                        assert!(
                            std::str::from_utf8(&temp).is_ok(),
                            "{name}: cut inside a character"
                        );
                    }
                }
            }
        }
        assert_eq!(
            bytes(&temp_name(&os(b"walk.gif"), 12, 3, None)),
            b".walk.gif.12.3.vkskin-tmp"
        );
        assert_eq!(
            bytes(&temp_name(&os(b"walk.gif"), 12, 3, Some(0xeffffffc))),
            b".walk.gif.12.3.nseffffffc.vkskin-tmp"
        );
    }

    /// Only the exact form: other dot files, signed or zero-padded numbers, no name, a
    /// namespace tag that is not plain lowercase hex.
    #[test]
    fn only_our_own_temporary_names_are_recognised() {
        for name in [
            "walk.gif",
            ".walk.gif",
            ".walk.gif.12.3.vkskin-tmp~",
            ".walk.gif.+12.3.vkskin-tmp",
            ".walk.gif.12.+3.vkskin-tmp",
            ".walk.gif.012.3.vkskin-tmp",
            ".walk.gif.12.03.vkskin-tmp",
            ".walk.gif.12..vkskin-tmp",
            ".walk.gif.12.3a.vkskin-tmp",
            "..12.3.vkskin-tmp",
            ".12.3.vkskin-tmp",
            ".walk.gif.4294967296.3.vkskin-tmp",
            "walk.gif.12.3.vkskin-tmp",
            ".walk.gif.12.3.ns.vkskin-tmp",
            ".walk.gif.12.3.nsEF.vkskin-tmp",
            ".walk.gif.12.3.ns0ef.vkskin-tmp",
            ".walk.gif.12.3.nsefg.vkskin-tmp",
            ".walk.gif.12.3.ns+ef.vkskin-tmp",
            ".walk.gif.12.3.ns10000000000000000.vkskin-tmp",
            ".walk.gif.12.nsef.vkskin-tmp",
            "..12.3.nsef.vkskin-tmp",
            ".nsef.vkskin-tmp",
        ] {
            assert_eq!(parse_temp_name(name.as_bytes()), None, "{name}");
        }
        assert_eq!(
            parse_temp_name(b".walk.gif.12.0.vkskin-tmp"),
            Some((12, 0, None))
        );
        assert_eq!(
            parse_temp_name(b".walk.gif.12.0.ns0.vkskin-tmp"),
            Some((12, 0, Some(0)))
        );
        assert_eq!(
            parse_temp_name(b".walk.gif.12.0.nsffffffffffffffff.vkskin-tmp"),
            Some((12, 0, Some(u64::MAX)))
        );
        // A name whose own part looks like a tag is still a name.
        assert_eq!(
            parse_temp_name(b".x.nsef.12.0.vkskin-tmp"),
            Some((12, 0, None))
        );
        let long = format!(".{}.1.2.vkskin-tmp", "a".repeat(240));
        assert_eq!(parse_temp_name(long.as_bytes()), None, "over 255 bytes");
    }

    /// The group's permission bits go when the group could not be kept, and nothing else
    /// changes; set-id and sticky bits never carry over.
    #[test]
    fn a_mode_loses_the_group_bits_only_when_the_group_is_not_kept() {
        for (old, kept, lost) in [
            (0o640, 0o640, 0o600),
            (0o664, 0o664, 0o604),
            (0o750, 0o750, 0o700),
            (0o777, 0o777, 0o707),
            (0o600, 0o600, 0o600),
            (0o100644, 0o644, 0o604),
            (0o6755, 0o755, 0o705),
            (0o1777, 0o777, 0o707),
        ] {
            assert_eq!(kept_mode(old, true), kept, "{old:o} kept");
            assert_eq!(kept_mode(old, false), lost, "{old:o} lost");
        }
    }

    #[test]
    fn frame_names() {
        assert_eq!(frame_name(1), "frame_0001.png");
        assert_eq!(frame_name(51), "frame_0051.png");
        assert_eq!(frame_name(9999), "frame_9999.png");
        assert_eq!(frame_name(10000), "frame_10000.png");
    }

    /// A manifest is read back exactly as written, and anything else is not a manifest (so
    /// nothing is removed): another header or pattern, frames out of order or above the count,
    /// a missing or extra field.
    #[test]
    fn manifests_parse_only_in_our_exact_form() {
        let head = format!("{MANIFEST_HEADER}\n{MANIFEST_PATTERN}\n");
        let good = format!("{head}frames 3\n1 10 20 30 40\n3 11 21 -1 0\n");
        let stamp = |inode, size, seconds, nanos| FrameStamp {
            inode,
            size,
            seconds,
            nanos,
        };
        assert_eq!(
            parse_manifest(&good, MANIFEST_PATTERN),
            Some(vec![(1, stamp(10, 20, 30, 40)), (3, stamp(11, 21, -1, 0))])
        );
        assert_eq!(
            parse_manifest(&format!("{head}frames 0\n"), MANIFEST_PATTERN),
            Some(vec![])
        );
        for bad in [
            String::new(),
            "vkskin-sequence 2\npattern frame_%04d.png\nframes 1\n1 1 1 1 1\n".to_string(),
            "vkskin-sequence 1\npattern img_%04d.png\nframes 1\n1 1 1 1 1\n".to_string(),
            format!("{head}frames x\n"),
            format!("{head}frames 1\n2 1 1 1 1\n"),
            format!("{head}frames 3\n2 1 1 1 1\n1 1 1 1 1\n"),
            format!("{head}frames 3\n1 1 1 1 1\n1 1 1 1 1\n"),
            format!("{head}frames 1\n1 1 1 1\n"),
            format!("{head}frames 1\n1 1 1 1 1 1\n"),
            format!("{head}frames 1\n1  1 1 1 1\n"),
            format!("{head}frames 1\n1 -1 1 1 1\n"),
        ] {
            assert_eq!(parse_manifest(&bad, MANIFEST_PATTERN), None, "{bad:?}");
        }
    }

    #[cfg(unix)]
    #[test]
    fn our_descriptors_by_their_names() {
        let pid = std::process::id();
        for (name, fd) in [
            ("/dev/stdout".to_string(), Some(1)),
            ("/dev/stderr".to_string(), Some(2)),
            ("/dev/fd/7".to_string(), Some(7)),
            ("/proc/self/fd/1".to_string(), Some(1)),
            ("/proc/thread-self/fd/2".to_string(), Some(2)),
            (format!("/proc/{pid}/fd/1"), Some(1)),
            (format!("/proc/{pid}/task/{pid}/fd/1"), Some(1)),
            (format!("/proc/{}/fd/1", pid + 1), None),
            ("/dev/fd/+1".to_string(), None),
            ("/dev/fd/".to_string(), None),
            ("/dev/fdx/1".to_string(), None),
            ("/tmp/dev/stdout".to_string(), None),
        ] {
            assert_eq!(own_descriptor(Path::new(&name)), fd, "{name}");
        }
    }
}
