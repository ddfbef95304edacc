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
//! deep chain cannot overflow the call stack. The motion block is most of every file, so it has
//! its own tight loop with a fast decimal-to-float path.

use std::fmt;
use std::path::Path;

use glam::Vec3;

use super::skeleton::{Channel, EndSite, Joint, Skeleton};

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
    pub skeleton: Skeleton,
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
    pub file: String,
    /// 1-based; 0 when the error is not about a place in the text.
    pub line: usize,
    /// 1-based, in characters.
    pub col: usize,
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

/// Reads and parses a BVH file. Errors name the file as given.
pub fn load(path: &Path) -> Result<Bvh, BvhError> {
    let name = path.display().to_string();
    let bytes = crate::input::read(path).map_err(|e| BvhError {
        file: name.clone(),
        line: 0,
        col: 0,
        message: e.kind.to_string(),
    })?;
    parse(&bytes, &name)
}

/// Parses BVH text. `file` is only used in messages.
pub fn parse(bytes: &[u8], file: &str) -> Result<Bvh, BvhError> {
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
    let (motion, declared_frames) = p.motion(&skeleton)?;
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

/// A joint still open on the hierarchy stack.
struct Open {
    /// Index into the joint list, or `None` for an End Site.
    joint: Option<usize>,
    /// Where its keyword stood, for "not closed" messages.
    at: usize,
    offset_seen: bool,
}

fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r' | b'\x0b' | b'\x0c')
}

impl<'a> Parser<'a> {
    // ---- positions and messages -------------------------------------------------------------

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
        let text = String::from_utf8_lossy(token);
        let short: String = text.chars().take(40).collect();
        if short.len() < text.len() {
            format!("\"{short}...\"")
        } else {
            format!("\"{short}\"")
        }
    }

    // ---- tokens -----------------------------------------------------------------------------

    fn skip_space(&mut self) {
        while self.pos < self.src.len() && is_space(self.src[self.pos]) {
            self.pos += 1;
        }
    }

    /// The next token and its offset: `{`, `}`, or a run of anything else up to white space or
    /// a brace. Empty at end of file.
    fn token(&mut self) -> (usize, &'a [u8]) {
        self.skip_space();
        let start = self.pos;
        let src = self.src;
        if start < src.len() && matches!(src[start], b'{' | b'}') {
            self.pos += 1;
            return (start, &src[start..start + 1]);
        }
        while self.pos < src.len()
            && !is_space(src[self.pos])
            && !matches!(src[self.pos], b'{' | b'}')
        {
            self.pos += 1;
        }
        (start, &src[start..self.pos])
    }

    fn peek_token(&mut self) -> (usize, &'a [u8]) {
        let save = self.pos;
        let t = self.token();
        self.pos = save;
        t
    }

    /// The rest of the current line up to a `{` (not included), trimmed: a joint's name.
    fn rest_of_line(&mut self) -> (usize, &'a str) {
        let src = self.src;
        while self.pos < src.len() && matches!(src[self.pos], b' ' | b'\t') {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < src.len() && !matches!(src[self.pos], b'{' | b'\n' | b'\r') {
            self.pos += 1;
        }
        // The whole file was checked to be UTF-8 and we cut only at ASCII bytes.
        let text = std::str::from_utf8(&src[start..self.pos]).unwrap_or("");
        (start, text.trim_end())
    }

    fn expect_brace_open(&mut self, what: &str) -> Result<(), BvhError> {
        let (at, t) = self.token();
        if t != b"{" {
            return Err(self.error_at(
                at,
                format!("expected '{{' after {what}, found {}", Self::describe(t)),
            ));
        }
        Ok(())
    }

    // ---- HIERARCHY --------------------------------------------------------------------------

    fn hierarchy(&mut self) -> Result<Skeleton, BvhError> {
        let (at, t) = self.token();
        if t.is_empty() {
            return Err(self.error_at(at, "empty file: expected HIERARCHY".to_string()));
        }
        if !t.eq_ignore_ascii_case(b"HIERARCHY") {
            return Err(self.error_at(
                at,
                format!(
                    "expected HIERARCHY at the start of a BVH file, found {}",
                    Self::describe(t)
                ),
            ));
        }

        let mut skeleton = Skeleton::default();
        let mut stack: Vec<Open> = Vec::new();
        let mut channel_start = 0usize;
        let mut names = std::collections::HashMap::<String, usize>::new();

        loop {
            let (at, t) = self.token();
            let keyword = t.to_ascii_lowercase();
            match keyword.as_slice() {
                b"root" | b"joint" => {
                    let is_root = keyword == b"root";
                    let parent = match (is_root, stack.last()) {
                        (true, None) => None,
                        (true, Some(_)) => {
                            return Err(self.error_at(
                                at,
                                "ROOT inside another joint: a '}' is missing before it".to_string(),
                            ))
                        }
                        (false, None) => return Err(self.error_at(
                            at,
                            "JOINT outside any ROOT: expected ROOT (or a '}' too many before it)"
                                .to_string(),
                        )),
                        (false, Some(Open { joint: None, .. })) => {
                            return Err(self.error_at(
                                at,
                                "JOINT inside an End Site: an End Site has only an OFFSET"
                                    .to_string(),
                            ))
                        }
                        (false, Some(Open { joint: Some(p), .. })) => Some(*p),
                    };
                    let (name_at, name) = self.rest_of_line();
                    if name.is_empty() {
                        let kw = if is_root { "ROOT" } else { "JOINT" };
                        return Err(self.error_at(
                            name_at,
                            format!("expected a joint name after {kw}, found the end of the line"),
                        ));
                    }
                    if skeleton.joints.len() >= MAX_JOINTS {
                        return Err(self.error_at(
                            at,
                            format!("more than {MAX_JOINTS} joints: refusing this skeleton"),
                        ));
                    }
                    let index = skeleton.joints.len();
                    if let Some(&first) = names.get(name) {
                        let first_line = skeleton.joints[first].line;
                        self.warn_at(
                            at,
                            format!(
                                "duplicate joint name \"{name}\" (first at line {first_line}); both are kept"
                            ),
                        );
                    } else {
                        names.insert(name.to_string(), index);
                    }
                    let (line, _) = self.line_col(at);
                    skeleton.joints.push(Joint {
                        name: name.to_string(),
                        parent,
                        offset: Vec3::ZERO,
                        channels: Vec::new(),
                        channel_start,
                        line,
                    });
                    self.expect_brace_open(&format!("the joint name \"{name}\""))?;
                    stack.push(Open {
                        joint: Some(index),
                        at,
                        offset_seen: false,
                    });
                }
                b"end" => {
                    let (site_at, site) = self.token();
                    if !site.eq_ignore_ascii_case(b"site") {
                        return Err(self.error_at(
                            site_at,
                            format!(
                                "expected \"Site\" after End, found {}",
                                Self::describe(site)
                            ),
                        ));
                    }
                    let parent = match stack.last() {
                        Some(Open { joint: Some(p), .. }) => *p,
                        _ => return Err(self.error_at(at, "End Site outside a joint".to_string())),
                    };
                    // Anything between "Site" and '{' (some exporters name it) is ignored.
                    self.rest_of_line();
                    self.expect_brace_open("End Site")?;
                    skeleton.end_sites.push(EndSite {
                        parent,
                        offset: Vec3::ZERO,
                    });
                    stack.push(Open {
                        joint: None,
                        at,
                        offset_seen: false,
                    });
                }
                b"offset" => {
                    let Some(open) = stack.last() else {
                        return Err(self.error_at(at, "OFFSET outside any joint".to_string()));
                    };
                    let (target, seen) = (open.joint, open.offset_seen);
                    if seen {
                        return Err(
                            self.error_at(at, "a second OFFSET in the same joint".to_string())
                        );
                    }
                    let mut v = [0.0f32; 3];
                    for slot in v.iter_mut() {
                        let (num_at, num) = self.peek_token();
                        *slot = match parse_f32(num) {
                            Ok(x) => {
                                self.token();
                                x
                            }
                            Err(NumberError::NonFinite) => {
                                return Err(self.error_at(
                                    num_at,
                                    format!(
                                        "OFFSET value {} is not a finite number",
                                        Self::describe(num)
                                    ),
                                ))
                            }
                            Err(NumberError::NotANumber) => {
                                return Err(self.error_at(
                                    num_at,
                                    format!(
                                        "expected 3 numbers after OFFSET, found {}",
                                        Self::describe(num)
                                    ),
                                ))
                            }
                        };
                    }
                    let offset = Vec3::from_array(v);
                    match target {
                        Some(j) => skeleton.joints[j].offset = offset,
                        None => {
                            if let Some(e) = skeleton.end_sites.last_mut() {
                                e.offset = offset;
                            }
                        }
                    }
                    if let Some(open) = stack.last_mut() {
                        open.offset_seen = true;
                    }
                }
                b"channels" => {
                    let j = match stack.last() {
                        Some(Open { joint: Some(j), .. }) => *j,
                        Some(Open { joint: None, .. }) => {
                            return Err(self.error_at(
                                at,
                                "CHANNELS in an End Site: an End Site has no channels".to_string(),
                            ))
                        }
                        None => {
                            return Err(self.error_at(at, "CHANNELS outside any joint".to_string()))
                        }
                    };
                    if !skeleton.joints[j].channels.is_empty() {
                        return Err(
                            self.error_at(at, "a second CHANNELS in the same joint".to_string())
                        );
                    }
                    let (n_at, n_tok) = self.token();
                    let n = match std::str::from_utf8(n_tok)
                        .ok()
                        .and_then(|s| s.parse::<usize>().ok())
                    {
                        Some(n) if n <= 6 => n,
                        Some(n) => {
                            return Err(self.error_at(
                                n_at,
                                format!("CHANNELS count must be 0 to 6, found {n}"),
                            ))
                        }
                        None => {
                            return Err(self.error_at(
                                n_at,
                                format!(
                                    "expected the number of channels after CHANNELS, found {}",
                                    Self::describe(n_tok)
                                ),
                            ))
                        }
                    };
                    let mut channels = Vec::with_capacity(n);
                    for k in 0..n {
                        let (c_at, c_tok) = self.peek_token();
                        let name = String::from_utf8_lossy(c_tok);
                        match Channel::parse(&name) {
                            Some(c) => {
                                self.token();
                                if channels.contains(&c) {
                                    self.warn_at(
                                        c_at,
                                        format!("channel {} listed twice in one joint", c.name()),
                                    );
                                }
                                channels.push(c);
                            }
                            None if is_keyword(c_tok) || c_tok.is_empty() => {
                                return Err(self.error_at(
                                    c_at,
                                    format!(
                                        "channel count mismatch: CHANNELS {n} lists only {k} channels, found {}",
                                        Self::describe(c_tok)
                                    ),
                                ))
                            }
                            None => {
                                return Err(self.error_at(
                                    c_at,
                                    format!(
                                        "unknown channel {}: expected one of Xposition Yposition Zposition Xrotation Yrotation Zrotation",
                                        Self::describe(c_tok)
                                    ),
                                ))
                            }
                        }
                    }
                    // A channel name right after the list means the count was too small.
                    let (extra_at, extra) = self.peek_token();
                    if Channel::parse(&String::from_utf8_lossy(extra)).is_some() {
                        return Err(self.error_at(
                            extra_at,
                            format!(
                                "channel count mismatch: CHANNELS {n} is followed by more channel names, found {}",
                                Self::describe(extra)
                            ),
                        ));
                    }
                    channel_start += channels.len();
                    skeleton.joints[j].channels = channels;
                    // Joints after this one start later in the row; fix up this joint's start
                    // (it was set when the joint opened, before any child).
                    skeleton.joints[j].channel_start = channel_start - n;
                }
                b"}" => {
                    let Some(open) = stack.pop() else {
                        return Err(self.error_at(
                            at,
                            "unbalanced braces: this '}' closes nothing".to_string(),
                        ));
                    };
                    if !open.offset_seen {
                        let what = match open.joint {
                            Some(j) => format!("joint \"{}\"", skeleton.joints[j].name),
                            None => "End Site".to_string(),
                        };
                        return Err(self.error_at(
                            open.at,
                            format!("expected OFFSET in {what}, found none before its '}}'"),
                        ));
                    }
                }
                b"motion" => {
                    if let Some(open) = stack.last() {
                        let at_open = open.at;
                        let n = stack.len();
                        let (line, _) = self.line_col(at_open);
                        return Err(self.error_at(
                            at,
                            format!(
                                "unbalanced braces: MOTION found with {n} joint(s) still open (the innermost opened at line {line})"
                            ),
                        ));
                    }
                    if skeleton.joints.is_empty() {
                        return Err(self.error_at(at, "expected ROOT before MOTION".to_string()));
                    }
                    break;
                }
                b"" => {
                    return Err(match stack.last() {
                        Some(open) => {
                            let at_open = open.at;
                            let (line, _) = self.line_col(at_open);
                            self.error_at(
                                at,
                                format!(
                                    "unbalanced braces: end of file with {} joint(s) still open (the innermost opened at line {line})",
                                    stack.len()
                                ),
                            )
                        }
                        None if skeleton.joints.is_empty() => {
                            self.error_at(at, "expected ROOT, found end of file".to_string())
                        }
                        None => self.error_at(at, "expected MOTION, found end of file".to_string()),
                    });
                }
                _ => {
                    let expected = if stack.is_empty() {
                        "expected ROOT or MOTION"
                    } else {
                        "expected JOINT, End Site, OFFSET, CHANNELS or '}'"
                    };
                    return Err(
                        self.error_at(at, format!("{expected}, found {}", Self::describe(t)))
                    );
                }
            }
        }
        Ok(skeleton)
    }

    // ---- MOTION -----------------------------------------------------------------------------

    fn motion(&mut self, skeleton: &Skeleton) -> Result<(Motion, u64), BvhError> {
        // "Frames:" — the colon may be attached or stand alone.
        let (at, t) = self.token();
        let frames_word = t.strip_suffix(b":").unwrap_or(t);
        if !frames_word.eq_ignore_ascii_case(b"frames") {
            return Err(self.error_at(
                at,
                format!(
                    "expected \"Frames:\" after MOTION, found {}",
                    Self::describe(t)
                ),
            ));
        }
        if !t.ends_with(b":") {
            self.expect_colon("Frames")?;
        }
        let (n_at, n_tok) = self.token();
        let declared: u64 = match std::str::from_utf8(n_tok).ok().and_then(|s| s.parse().ok()) {
            Some(n) => n,
            None => {
                return Err(self.error_at(
                    n_at,
                    format!(
                        "expected a whole number of frames after \"Frames:\", found {}",
                        Self::describe(n_tok)
                    ),
                ))
            }
        };

        // "Frame Time:"
        let (at, t) = self.token();
        if !t.eq_ignore_ascii_case(b"frame") {
            return Err(self.error_at(
                at,
                format!(
                    "expected \"Frame Time:\" after the frame count, found {}",
                    Self::describe(t)
                ),
            ));
        }
        let (at, t) = self.token();
        let time_word = t.strip_suffix(b":").unwrap_or(t);
        if !time_word.eq_ignore_ascii_case(b"time") {
            return Err(self.error_at(
                at,
                format!(
                    "expected \"Frame Time:\", found \"Frame\" then {}",
                    Self::describe(t)
                ),
            ));
        }
        if !t.ends_with(b":") {
            self.expect_colon("Frame Time")?;
        }
        let (ft_at, ft_tok) = self.token();
        let frame_time = match parse_f64(ft_tok) {
            Ok(v) if v > 0.0 => v,
            Ok(v) => {
                return Err(self.error_at(
                    ft_at,
                    format!("frame time must be greater than zero, found {v}"),
                ))
            }
            Err(NumberError::NonFinite) => {
                return Err(self.error_at(
                    ft_at,
                    format!(
                        "frame time {} is not a finite number",
                        Self::describe(ft_tok)
                    ),
                ))
            }
            Err(NumberError::NotANumber) => {
                return Err(self.error_at(
                    ft_at,
                    format!(
                        "expected a number of seconds after \"Frame Time:\", found {}",
                        Self::describe(ft_tok)
                    ),
                ))
            }
        };

        let channels = skeleton.channel_count();
        if channels == 0 {
            // Nothing to read per frame: every frame is the rest pose. Keep one, not millions.
            let (rest_at, rest) = self.token();
            if !rest.is_empty() {
                return Err(self.error_at(
                    rest_at,
                    format!(
                        "the skeleton has no channels, but motion values follow: found {}",
                        Self::describe(rest)
                    ),
                ));
            }
            let frame_count = declared.min(1) as usize;
            return Ok((
                Motion {
                    frame_time,
                    frame_count,
                    channels,
                    values: Vec::new(),
                },
                declared,
            ));
        }
        let values = self.values(skeleton, channels, declared)?;
        let frame_count = values.len() / channels;
        Ok((
            Motion {
                frame_time,
                frame_count,
                channels,
                values,
            },
            declared,
        ))
    }

    fn expect_colon(&mut self, what: &str) -> Result<(), BvhError> {
        let (at, t) = self.token();
        if t != b":" {
            return Err(self.error_at(
                at,
                format!("expected ':' after \"{what}\", found {}", Self::describe(t)),
            ));
        }
        Ok(())
    }

    /// The motion values: a stream of numbers, `channels` per frame. When the first line of data
    /// holds exactly one frame (as every exporter here writes), each line must; otherwise rows
    /// may wrap and share lines freely.
    fn values(
        &mut self,
        skeleton: &Skeleton,
        channels: usize,
        declared: u64,
    ) -> Result<Vec<f32>, BvhError> {
        let src = self.src;
        let n = src.len();
        let wanted = (declared as u128 * channels as u128).min(usize::MAX as u128) as usize;
        if let Some(values) = parallel_rows(&src[self.pos..], channels, wanted) {
            self.pos = n;
            return Ok(values);
        }
        // Never trust the declared count for the allocation: a value takes at least two bytes
        // (a digit and a separator), which bounds what the rest of the file can hold.
        let mut values = Vec::with_capacity(wanted.min((n - self.pos) / 2 + 1));
        let mut i = self.pos;
        let mut in_line = 0usize; // values on the current line
        let mut line_start = i; // offset where the current line began
        let mut one_row_per_line: Option<bool> = None;

        while values.len() < wanted {
            // White space; a line end checks the row just finished.
            while i < n {
                match src[i] {
                    b' ' | b'\t' | b'\x0b' | b'\x0c' => i += 1,
                    b'\n' | b'\r' => {
                        if in_line > 0 {
                            // The layout is decided at the first line of data: one frame per
                            // line when it holds exactly one frame's values — or when it does
                            // not but the next line does (then this first line is the bad one).
                            let per_line = *one_row_per_line.get_or_insert_with(|| {
                                values.len() == in_line
                                    && (in_line == channels
                                        || values_on_next_line(&src[i..]) == channels)
                            });
                            if per_line && in_line != channels {
                                let frame = (values.len() - in_line) / channels;
                                return self
                                    .row_error(frame, in_line, channels, line_start, i, values);
                            }
                            in_line = 0;
                        }
                        i += 1;
                        line_start = i;
                    }
                    _ => break,
                }
            }
            if i >= n {
                break;
            }
            match parse_number_prefix(&src[i..]) {
                Some((v, len)) => {
                    values.push(v);
                    in_line += 1;
                    i += len;
                }
                None => {
                    let end = src[i..]
                        .iter()
                        .position(|&b| is_space(b))
                        .map_or(n, |p| i + p);
                    let token = &src[i..end];
                    let frame = values.len() / channels;
                    let (joint, channel) = channel_at(skeleton, values.len() % channels);
                    let place = format!("frame {frame}, joint \"{joint}\" {channel}");
                    return Err(match parse_f64(token) {
                        Err(NumberError::NonFinite) | Ok(_) => self.error_at(
                            i,
                            format!(
                                "{place}: value {} is not a finite number",
                                Self::describe(token)
                            ),
                        ),
                        Err(NumberError::NotANumber) => self.error_at(
                            i,
                            format!(
                                "expected a number ({place}), found {}",
                                Self::describe(token)
                            ),
                        ),
                    });
                }
            }
        }
        self.pos = i;

        let complete = values.len() / channels;
        if values.len() < wanted {
            // The file ended early. In one-row-per-line files a short last line is a cut file,
            // not a bad row: keep the complete frames, say both counts.
            let partial = values.len() % channels;
            values.truncate(complete * channels);
            let detail = if partial > 0 {
                format!(" (the last frame has only {partial} of {channels} values and was dropped)")
            } else {
                String::new()
            };
            self.warn_at(
                i,
                format!("\"Frames: {declared}\" declared, but only {complete} complete frames are present{detail}; loaded {complete}"),
            );
        } else {
            // Finish the current line; anything after the declared frames is reported, not read.
            let line_end = src[i..]
                .iter()
                .position(|&b| matches!(b, b'\n' | b'\r'))
                .map_or(n, |p| i + p);
            let extra_on_line = src[i..line_end].iter().any(|&b| !is_space(b));
            if extra_on_line && one_row_per_line == Some(true) {
                // This line holds more than one frame's worth.
                let mut count = in_line;
                let mut j = i;
                while j < line_end {
                    while j < line_end && is_space(src[j]) {
                        j += 1;
                    }
                    if j < line_end {
                        count += 1;
                    }
                    while j < line_end && !is_space(src[j]) {
                        j += 1;
                    }
                }
                let frame = (values.len() - in_line) / channels;
                return self.row_error(frame, count, channels, line_start, line_end, values);
            }
            self.pos = line_end;
            let (rest_at, rest) = self.token();
            if !rest.is_empty() {
                self.warn_at(
                    rest_at,
                    format!(
                        "data after the {declared} declared frames is ignored (starting with {})",
                        Self::describe(rest)
                    ),
                );
            }
        }
        Ok(values)
    }

    /// A line of a one-row-per-line motion block that holds the wrong number of values. At the
    /// very end of the file it is a cut-off last frame (a warning); elsewhere an error.
    fn row_error(
        &mut self,
        frame: usize,
        in_line: usize,
        channels: usize,
        line_start: usize,
        line_end: usize,
        mut kept: Vec<f32>,
    ) -> Result<Vec<f32>, BvhError> {
        let rest_is_blank = self.src[line_end..].iter().all(|&b| is_space(b));
        if rest_is_blank && in_line < channels {
            kept.truncate(frame * channels);
            self.warn_at(
                line_start,
                format!("the file ends inside frame {frame} ({in_line} of {channels} values); loaded {frame} complete frames"),
            );
            self.pos = self.src.len();
            return Ok(kept);
        }
        let first_value = self.src[line_start..line_end]
            .iter()
            .position(|&b| !is_space(b))
            .map_or(line_start, |p| line_start + p);
        Err(self.error_at(
            first_value,
            format!("frame {frame} has {in_line} values, expected {channels} (one per channel, one frame per line)"),
        ))
    }
}

/// The fast path for large, regular files: when the motion block is one frame per line, split it
/// at line ends and parse the pieces on all cores. Any irregularity at all (a short or long line,
/// a bad value, a frame count that differs from the declared one) returns `None`, and the
/// sequential loop, which knows how to explain each of them, parses the block again.
fn parallel_rows(block: &[u8], channels: usize, wanted: usize) -> Option<Vec<f32>> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    const MIN_PIECE: usize = 1 << 20;
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(8);
    if threads < 2 || block.len() < 8 * MIN_PIECE {
        return None;
    }
    // Several pieces per thread, taken from a shared counter: when another program holds one
    // core, the other thread simply parses more pieces, instead of waiting for a fixed half.
    let pieces = (threads * 4).min(block.len() / MIN_PIECE);
    let mut bounds = vec![0usize];
    for k in 1..pieces {
        let guess = block.len() * k / pieces;
        let cut = block[guess..].iter().position(|&b| b == b'\n')? + guess + 1;
        if cut > *bounds.last()? {
            bounds.push(cut);
        }
    }
    bounds.push(block.len());
    let next = AtomicUsize::new(0);
    let mut parsed: Vec<(usize, Option<Vec<f32>>)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        let (Some(&from), Some(&to)) = (bounds.get(k), bounds.get(k + 1)) else {
                            return mine;
                        };
                        mine.push((k, whole_rows(&block[from..to], channels)));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap_or_default())
            .collect()
    });
    if parsed.len() != bounds.len() - 1 {
        return None;
    }
    parsed.sort_unstable_by_key(|(k, _)| *k);
    let mut total = 0usize;
    for (_, piece) in &parsed {
        total += piece.as_ref()?.len();
    }
    if total != wanted {
        return None;
    }
    let mut values = Vec::with_capacity(total);
    for (_, piece) in parsed {
        values.extend_from_slice(&piece?);
    }
    Some(values)
}

/// Every line of `piece` holds exactly `channels` numbers (blank lines aside), or `None`.
fn whole_rows(piece: &[u8], channels: usize) -> Option<Vec<f32>> {
    let n = piece.len();
    let mut values = Vec::with_capacity(n / 8);
    let mut i = 0;
    let mut in_line = 0usize;
    loop {
        while i < n {
            match piece[i] {
                b' ' | b'\t' => i += 1,
                b'\n' | b'\r' => {
                    if in_line != 0 && in_line != channels {
                        return None;
                    }
                    in_line = 0;
                    i += 1;
                }
                _ => break,
            }
        }
        if i >= n {
            break;
        }
        let (v, len) = parse_number_prefix(&piece[i..])?;
        values.push(v);
        in_line += 1;
        i += len;
    }
    (in_line == 0 || in_line == channels).then_some(values)
}

/// How many white-space separated values the next non-blank line of `rest` holds.
fn values_on_next_line(rest: &[u8]) -> usize {
    let start = rest
        .iter()
        .position(|&b| !is_space(b))
        .unwrap_or(rest.len());
    let end = rest[start..]
        .iter()
        .position(|&b| matches!(b, b'\n' | b'\r'))
        .map_or(rest.len(), |p| start + p);
    rest[start..end]
        .split(|&b| b == b' ' || b == b'\t')
        .filter(|t| !t.is_empty())
        .count()
}

/// The joint name and channel name of a position within a motion row.
fn channel_at(skeleton: &Skeleton, k: usize) -> (&str, &'static str) {
    for j in &skeleton.joints {
        if k >= j.channel_start && k < j.channel_start + j.channels.len() {
            return (&j.name, j.channels[k - j.channel_start].name());
        }
    }
    ("?", "?")
}

fn is_keyword(t: &[u8]) -> bool {
    const KEYWORDS: [&[u8]; 8] = [
        b"root",
        b"joint",
        b"end",
        b"offset",
        b"channels",
        b"motion",
        b"}",
        b"{",
    ];
    let lower = t.to_ascii_lowercase();
    KEYWORDS.contains(&lower.as_slice())
}

// ---- numbers --------------------------------------------------------------------------------

#[derive(Debug, PartialEq)]
enum NumberError {
    NotANumber,
    NonFinite,
}

/// Exact powers of ten representable in an f64 (10^22 is the largest).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Parses a number at the start of `b` that ends at white space or the end of `b`, returning
/// the value and the bytes it took. `None` when it is not a plain decimal number (the caller then
/// explains), or when it is out of f32 range.
///
/// The fast path is Clinger's: a decimal mantissa below 2^53 times a power of ten of at most 22
/// is exact in f64, so one multiply or divide gives the correctly rounded value. Longer
/// spellings fall back to the standard library, which is always correct.
#[inline]
fn parse_number_prefix(b: &[u8]) -> Option<(f32, usize)> {
    let n = b.len();
    let mut i = 0;
    let negative = n > 0 && b[0] == b'-';
    if n > 0 && (b[0] == b'-' || b[0] == b'+') {
        i = 1;
    }
    // Up to 19 digits cannot overflow a u64; count them all, leading zeros included.
    let mut mantissa: u64 = 0;
    let int_start = i;
    i = digits(b, i, &mut mantissa);
    let mut ndigits = i - int_start;
    let mut exp10: i64 = 0;
    if i < n && b[i] == b'.' {
        i += 1;
        let frac_start = i;
        i = digits(b, i, &mut mantissa);
        exp10 = -((i - frac_start) as i64);
        ndigits += i - frac_start;
    }
    if ndigits == 0 {
        return None;
    }
    if i < n && (b[i] | 0x20) == b'e' {
        i += 1;
        let mut exp_negative = false;
        if i < n && (b[i] == b'-' || b[i] == b'+') {
            exp_negative = b[i] == b'-';
            i += 1;
        }
        let exp_start = i;
        let mut e: i64 = 0;
        while i < n && b[i].is_ascii_digit() {
            e = (e * 10 + (b[i] - b'0') as i64).min(1_000_000);
            i += 1;
        }
        if i == exp_start {
            return None;
        }
        exp10 += if exp_negative { -e } else { e };
    }
    if i < n && !is_space(b[i]) {
        return None;
    }
    let value = if ndigits <= 19 && mantissa < (1 << 53) && (-22..=22).contains(&exp10) {
        let m = mantissa as f64;
        if exp10 < 0 {
            m / POW10[(-exp10) as usize]
        } else {
            m * POW10[exp10 as usize]
        }
    } else {
        // Rare: long mantissas or large exponents.
        let text = std::str::from_utf8(&b[..i]).ok()?;
        text.parse::<f64>().ok()?.abs()
    };
    let value = if negative { -value } else { value };
    let v = value as f32;
    if !v.is_finite() {
        return None;
    }
    Some((v, i))
}

/// Appends the run of decimal digits starting at `b[i]` to `mantissa` (wrapping: the caller
/// counts digits and takes the slow path past 19) and returns where the run ends.
///
/// Eight bytes at a time where the buffer allows ("SWAR": SIMD within a register): find the
/// first non-digit with one mask and `trailing_zeros`, and turn up to eight digits into a
/// number with three multiplies. A byte-by-byte loop mispredicts its exit once per number,
/// because motion values vary in length; this has no loop for the common case.
#[inline]
fn digits(b: &[u8], mut i: usize, mantissa: &mut u64) -> usize {
    while let Some(chunk) = b.get(i..i + 8) {
        let mut bytes = [0u8; 8];
        bytes.copy_from_slice(chunk);
        // Digits become 0..9; anything else has its high bit set after adding 0x76, or had it
        // set already. A carry only runs towards later bytes, past the first non-digit.
        let x = u64::from_le_bytes(bytes) ^ 0x3030_3030_3030_3030;
        let non_digit = (x.wrapping_add(0x7676_7676_7676_7676) | x) & 0x8080_8080_8080_8080;
        let count = (non_digit.trailing_zeros() / 8) as usize;
        if count == 0 {
            return i;
        }
        // Keep the first `count` bytes, moved to the top so the rest read as leading zeros,
        // then combine pairs, quads and octets (the first byte is the most significant digit).
        let mut v = x << (8 * (8 - count));
        v = (v.wrapping_mul(10) + (v >> 8)) & 0x00FF_00FF_00FF_00FF;
        v = (v.wrapping_mul(100) + (v >> 16)) & 0x0000_FFFF_0000_FFFF;
        v = (v.wrapping_mul(10000) + (v >> 32)) & 0xFFFF_FFFF;
        *mantissa = mantissa.wrapping_mul(POW10_U64[count]).wrapping_add(v);
        i += count;
        if count < 8 {
            return i;
        }
    }
    while i < b.len() {
        let d = b[i].wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        *mantissa = mantissa.wrapping_mul(10).wrapping_add(d as u64);
        i += 1;
    }
    i
}

const POW10_U64: [u64; 9] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
];

/// A whole token as an f64 (hierarchy numbers, the frame time, and explaining a bad value).
fn parse_f64(t: &[u8]) -> Result<f64, NumberError> {
    let text = std::str::from_utf8(t).map_err(|_| NumberError::NotANumber)?;
    // Rust's parser accepts "inf", "nan" and "infinity": catch those as non-finite, not as words.
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && (v as f32).is_finite() => Ok(v),
        Ok(_) => Err(NumberError::NonFinite),
        Err(_) => Err(NumberError::NotANumber),
    }
}

/// A whole token as a finite f32.
fn parse_f32(t: &[u8]) -> Result<f32, NumberError> {
    if let Some((v, len)) = parse_number_prefix(t) {
        if len == t.len() {
            return Ok(v);
        }
    }
    parse_f64(t).map(|v| v as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_spellings() {
        for (s, v) in [
            (".0083333", 0.0083333f32),
            ("2.03E-016", 2.03e-16),
            ("-0", -0.0),
            ("1e+02", 100.0),
            ("+5.", 5.0),
            ("-12.345678", -12.345678),
            ("0.000000000000000000000000001", 1e-27),
            ("123456789012345678901234", 1.2345679e23),
        ] {
            assert_eq!(parse_f32(s.as_bytes()), Ok(v), "{s}");
        }
        assert!(parse_f32(b"-0").unwrap().is_sign_negative());
        assert_eq!(parse_f32(b"nan"), Err(NumberError::NonFinite));
        assert_eq!(parse_f32(b"inf"), Err(NumberError::NonFinite));
        assert_eq!(parse_f32(b"1e999"), Err(NumberError::NonFinite));
        assert_eq!(parse_f32(b"1e39"), Err(NumberError::NonFinite));
        assert_eq!(parse_f32(b"abc"), Err(NumberError::NotANumber));
        assert_eq!(parse_f32(b"1.2.3"), Err(NumberError::NotANumber));
        assert_eq!(parse_f32(b"e5"), Err(NumberError::NotANumber));
        assert_eq!(parse_f32(b"."), Err(NumberError::NotANumber));
    }

    #[test]
    fn digit_runs_of_every_length_and_position() {
        for int_len in 0..21 {
            for frac_len in 0..21 {
                if int_len + frac_len == 0 {
                    continue;
                }
                let int: String = (0..int_len)
                    .map(|k| char::from(b'1' + (k % 9) as u8))
                    .collect();
                let frac: String = (0..frac_len)
                    .map(|k| char::from(b'9' - (k % 9) as u8))
                    .collect();
                let text = if frac_len > 0 {
                    format!("{int}.{frac}")
                } else {
                    int
                };
                let want = text.parse::<f64>().unwrap() as f32;
                // Alone (the buffer ends with the number) and followed by more text.
                assert_eq!(parse_f32(text.as_bytes()), Ok(want), "{text}");
                let padded = format!("{text} 1.5 2.5 3.5");
                let (v, len) = parse_number_prefix(padded.as_bytes()).unwrap();
                assert_eq!((v, len), (want, text.len()), "{padded}");
            }
        }
    }

    #[test]
    fn fast_path_matches_std() {
        // Every value the fast path takes must round exactly like the standard library.
        let mut x: u64 = 0x9E3779B97F4A7C15;
        for _ in 0..20000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = (x % 2_000_000_000) as f64 / 10f64.powi((x >> 40) as i32 % 9) - 1000.0;
            let s = format!("{v}");
            let ours = parse_f32(s.as_bytes()).unwrap();
            let std: f32 = s.parse::<f64>().unwrap() as f32;
            assert_eq!(ours.to_bits(), std.to_bits(), "{s}");
        }
    }
}
