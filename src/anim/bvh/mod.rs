//! BVH text → hierarchy + channels + frames, with errors that name the file, line and column.
//!
//! A BVH file has two parts:
//!
//! ```text
//! HIERARCHY
//! ROOT Hips                      <- a joint: its name is the rest of the line
//! {
//!     OFFSET 0 0 0               <- rest-pose translation from the parent
//!     CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
//!     JOINT LeftUpLeg { ... }    <- children nest
//!     End Site { OFFSET 0 -1 0 } <- a bone tip, no channels
//! }
//! MOTION
//! Frames: 2
//! Frame Time: 0.0333333
//! 0 1 0 0 0 0 ...                <- one value per channel, in hierarchy order
//! ```
//!
//! The parser is token-based, not line-based: exporters differ in line endings (LF, CRLF, lone
//! CR, mixed), indentation, case (`End Site` / `End site`), number spelling (`.0083333`,
//! `2.03E-016`) and where braces go. It walks the hierarchy with an explicit stack, so a very
//! deep chain cannot overflow the call stack.
//!
//! Read the stages in order; each is one file:
//!
//! 1. `tokens`: white space, tokens, joint names (this file holds the types, the entry points
//!    and the positions for messages);
//! 2. `hierarchy`: `HIERARCHY` → [`Skeleton`] (joints, channels, End Sites);
//! 3. `motion`: `MOTION` → the values, one row per frame, read by one plain sequential loop
//!    that explains every irregularity;
//! 4. `number`: one number token → `f32`, first the plain version (the standard library),
//!    then the fast one the motion loop uses.
//!
//! The motion block is most of every file, so it has two optimisations, each behind the plain
//! version it must agree with: the fast number parser (`number`, SWAR digit runs) and, for
//! large regular files, the rows split across threads (`parallel`). `parse_plain` is the
//! parser with both turned off — a single thread and the standard library's float parser — and
//! the tests check that [`parse`] gives bit-identical results on every file they have.

use std::fmt;
use std::path::Path;

mod hierarchy;
mod motion;
mod number;
mod parallel;
mod tokens;
pub mod write;

pub use motion::FRAME_TIMES;

use super::skeleton::Skeleton;

/// The motion block: `frame_count` rows of `channels` values each, frame-major.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Motion {
    /// Seconds between frames (always > 0).
    pub frame_time: f64,
    /// Number of complete frames loaded (may be fewer than declared; see [`Bvh::warnings`]).
    pub frame_count: usize,
    /// Values per frame (the skeleton's total channel count).
    pub channels: usize,
    /// `frame_count × channels` values.
    pub values: Vec<f32>,
}

impl Motion {
    /// The channel values of one frame (`frame < frame_count`).
    pub fn row(&self, frame: usize) -> &[f32] {
        &self.values[frame * self.channels..(frame + 1) * self.channels]
    }
}

/// A parsed BVH file.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    /// The joints, parents first, and the End Sites.
    pub skeleton: Skeleton,
    /// The `MOTION` section: frame time and every frame's channel values.
    pub motion: Motion,
    /// The `Frames:` count the file declared.
    pub declared_frames: u64,
    /// Things that were accepted but are worth telling the user, each `FILE:LINE: text`.
    pub warnings: Vec<String>,
}

/// A file that could not be read as BVH. Displays as `FILE:LINE:COL: message` (or `FILE:
/// message` when no position applies, such as a missing file).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BvhError {
    /// The file, as [`crate::input::shown_path`] shows it.
    pub file: String,
    /// 1-based; 0 when the error is not about a place in the text.
    pub line: usize,
    /// 1-based, in characters.
    pub col: usize,
    /// What is wrong there, one phrase.
    pub message: String,
}

impl fmt::Display for BvhError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file, self.message)
        } else {
            write!(
                f,
                "{}:{}:{}: {}",
                self.file, self.line, self.col, self.message
            )
        }
    }
}

impl std::error::Error for BvhError {}

/// Reads and parses a BVH file. Errors name the file as given (control characters escaped).
///
/// The file's first 4 KiB are looked at before the rest is read (`crate::input::read_text`):
/// a binary file (a NUL, a byte that is not UTF-8) or a glTF or FBX character is refused then,
/// whatever its size.
pub fn load(path: &Path) -> Result<Bvh, BvhError> {
    let name = crate::input::shown_path(path);
    let bytes =
        crate::input::read_text(path, crate::input::TextKind::Bvh).map_err(|e| BvhError {
            file: name.clone(),
            line: 0,
            col: 0,
            message: e.kind.to_string(),
        })?;
    parse(&bytes, &name)
}

/// Parses BVH text. `file` is only used in messages.
pub fn parse(bytes: &[u8], file: &str) -> Result<Bvh, BvhError> {
    parse_with(bytes, file, Speed::Fast)
}

crate::testing_pub! {
/// The same parse as [`parse`] with both optimisations off: one thread, and the standard
/// library's float parser for every value. It exists to be read first and to check [`parse`]
/// against (the results are identical, bit for bit, warnings and errors included); it is several
/// times slower on large files.
fn parse_plain(bytes: &[u8], file: &str) -> Result<Bvh, BvhError> {
    parse_with(bytes, file, Speed::Plain)
}
}

/// Which implementation of the motion block to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Speed {
    /// The reference: sequential rows, [`number::plain_prefix`].
    Plain,
    /// [`parallel::rows`] for large regular files, else sequential rows with
    /// [`number::fast_prefix`].
    Fast,
}

fn parse_with(bytes: &[u8], file: &str, speed: Speed) -> Result<Bvh, BvhError> {
    let mut p = Parser {
        src: bytes,
        pos: 0,
        file,
        warnings: Vec::new(),
        line_cache: (0, 1),
    };
    if let Err(e) = std::str::from_utf8(bytes) {
        let at = e.valid_up_to();
        return Err(p.error_at(
            at,
            format!(
                "not UTF-8 text (byte 0x{:02X}): a BVH file is plain text",
                bytes[at]
            ),
        ));
    }
    // A UTF-8 byte order mark is harmless; skip it.
    if bytes.starts_with(b"\xEF\xBB\xBF") {
        p.pos = 3;
    }
    let skeleton = p.hierarchy()?;
    let (motion, declared_frames) = p.motion(&skeleton, speed)?;
    Ok(Bvh {
        skeleton,
        motion,
        declared_frames,
        warnings: p.warnings,
    })
}

/// Most joints a skeleton may have: far beyond any real rig (the largest here has 163), small
/// enough that a hostile file cannot make the per-frame walk absurd.
pub const MAX_JOINTS: usize = 1 << 20;

struct Parser<'a> {
    src: &'a [u8],
    pos: usize,
    file: &'a str,
    warnings: Vec<String>,
    /// (offset, line) of the last line lookup, so that lookups moving forward are cheap.
    line_cache: (usize, usize),
}

/// Positions and messages, shared by every stage.
impl Parser<'_> {
    /// 1-based line and column (in characters) of a byte offset. LF, CRLF and lone CR each end
    /// one line.
    fn line_col(&mut self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.src.len());
        let (mut from, mut line) = self.line_cache;
        if offset < from {
            (from, line) = (0, 1);
        }
        let mut line_start = from;
        let mut i = from;
        while i < offset {
            match self.src[i] {
                b'\n' => {
                    line += 1;
                    line_start = i + 1;
                }
                b'\r' if self.src.get(i + 1) != Some(&b'\n') => {
                    line += 1;
                    line_start = i + 1;
                }
                _ => {}
            }
            i += 1;
        }
        // Find the true start of the line (the cache may have started mid-line).
        while line_start > 0 && !matches!(self.src[line_start - 1], b'\n' | b'\r') {
            line_start -= 1;
        }
        self.line_cache = (line_start, line);
        let col = String::from_utf8_lossy(&self.src[line_start..offset])
            .chars()
            .count()
            + 1;
        (line, col)
    }

    fn error_at(&mut self, offset: usize, message: String) -> BvhError {
        let (line, col) = self.line_col(offset);
        BvhError {
            file: self.file.to_string(),
            line,
            col,
            message,
        }
    }

    fn warn_at(&mut self, offset: usize, message: String) {
        let (line, _) = self.line_col(offset);
        self.warnings
            .push(format!("{}:{}: {}", self.file, line, message));
    }

    /// How to show a token in a message: quoted, shortened, and binary data called by name.
    fn describe(token: &[u8]) -> String {
        if token.is_empty() {
            return "end of file".to_string();
        }
        if let Some(&b) = token
            .iter()
            .find(|&&b| b < 0x20 && !matches!(b, b'\t' | b'\n' | b'\r'))
        {
            return format!("binary data (byte 0x{b:02X}): this does not look like a BVH file");
        }
        // `shown`: the first 40 characters, `...` when there were more, any other control
        // character (U+0085, U+009B, ...) escaped.
        format!(
            "\"{}\"",
            crate::input::shown(&String::from_utf8_lossy(token))
        )
    }
}
