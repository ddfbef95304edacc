//! Reading an input file whole, within a stated limit, after a look at its first bytes.
//!
//! Every reader of the CPU half (BVH, OBJ, `.mhw`) reads its file through [`open`] (or [`read`],
//! `read_text`), so that a path that is not a file (a folder, `/dev/urandom`, a terminal) or a
//! file larger than the limit is refused with one line before anything large is allocated,
//! instead of reading until the machine runs out of memory. A pipe or FIFO (`vkskin info
//! <(zcat walk.bvh.gz)`) is read, but never past the limit.
//!
//! The first [`HEAD_BYTES`] are read first and looked at ([`Opened::head`]): a 2 GiB video
//! given as a BVH is refused after 4 KiB, not after 2 GiB read into memory, and a glTF or FBX
//! file (a character in a format vkskin does not read) is named as such with the next step to
//! take ([`Foreign`], [`FOREIGN_NEXT_STEP`]).
//!
//! Names that come from outside (file names, joint and group names) can hold control
//! characters; printed raw, an ESC would drive the user's terminal. [`escaped`] and
//! [`shown_path`] are the one way errors and warnings print them.
//!
//! No Vulkan here.
#![forbid(unsafe_code)]

use std::fmt;
use std::io::Read;
use std::path::Path;

/// The largest input read by default: 2 GiB ([`set_max_input_bytes`] changes it).
pub const DEFAULT_MAX_INPUT_BYTES: u64 = 2 << 30;

/// The limit in force, process-wide: [`DEFAULT_MAX_INPUT_BYTES`] until [`set_max_input_bytes`].
static MAX_INPUT_BYTES: std::sync::atomic::AtomicU64 =
    std::sync::atomic::AtomicU64::new(DEFAULT_MAX_INPUT_BYTES);

/// The limit in force: [`DEFAULT_MAX_INPUT_BYTES`], or what [`set_max_input_bytes`] set.
pub fn max_input_bytes() -> u64 {
    MAX_INPUT_BYTES.load(std::sync::atomic::Ordering::Relaxed)
}

/// Sets the limit of every later read, for the whole process. The library reads no
/// environment variable: the `vkskin` program calls this with `VKSKIN_MAX_INPUT_BYTES`, an
/// engine with whatever its own settings say.
pub fn set_max_input_bytes(limit: u64) {
    MAX_INPUT_BYTES.store(limit, std::sync::atomic::Ordering::Relaxed);
}

/// Bytes of a file looked at before the rest is read ([`Opened::head`]).
pub const HEAD_BYTES: usize = 4096;

/// Why an input could not be read. `Display` is one line starting with the file's name.
#[derive(Debug)]
pub struct InputError {
    /// The path as the user gave it, control characters escaped ([`shown_path`]).
    pub file: String,
    /// What was wrong.
    pub kind: InputErrorKind,
}

/// What was wrong with the path.
#[derive(Debug)]
#[non_exhaustive]
pub enum InputErrorKind {
    /// The operating system's error (missing file, no permission, ...).
    Io(std::io::Error),
    /// A folder.
    Directory,
    /// A character or block device, or a socket: something that is not a file and may never
    /// end.
    NotAFile(&'static str),
    /// More bytes than the limit; `size` is the file's size where it is known in advance.
    TooLarge {
        /// The limit in force ([`max_input_bytes`]).
        limit: u64,
        /// The file's size, where it is known before reading.
        size: Option<u64>,
    },
    /// A character in a format vkskin does not read (glTF, FBX).
    Foreign(Foreign),
    /// An OBJ mesh where a BVH clip was expected (`looks_like_obj`); `file` names it in the
    /// advice (`give it as --mesh m.obj`).
    ObjNotBvh {
        /// The file, as [`shown_path`] shows it.
        file: String,
    },
    /// Not text of the kind expected: `byte` on `line` of the head is a NUL, or not UTF-8.
    NotText {
        /// The kind of text expected.
        kind: TextKind,
        /// The 1-based line of the head the byte is on.
        line: usize,
        /// The byte.
        byte: u8,
        /// Whether the byte breaks UTF-8 (else it is a NUL).
        utf8: bool,
    },
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.file, self.kind)
    }
}

/// The reason alone, without the file's name (for errors that add the name themselves).
impl fmt::Display for InputErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InputErrorKind::Io(e) => write!(f, "cannot read: {e}"),
            InputErrorKind::Directory => write!(f, "is a folder, not a file"),
            InputErrorKind::NotAFile(what) => {
                write!(f, "is {what}, not a regular file; give a file")
            }
            InputErrorKind::TooLarge { limit, size } => {
                let size = match size {
                    Some(s) => format!("{s} bytes"),
                    None => "more than that".to_string(),
                };
                // The way to raise the limit is the program's (an environment variable, an
                // option), so it is the program that says it.
                write!(f, "too large ({size}); inputs are limited to {limit} bytes")
            }
            InputErrorKind::Foreign(what) => write!(f, "is {what}"),
            InputErrorKind::ObjNotBvh { .. } => {
                write!(
                    f,
                    "an OBJ mesh, not a BVH clip: give it as the mesh of a BVH clip"
                )
            }
            InputErrorKind::NotText {
                kind,
                line,
                byte,
                utf8,
            } => {
                let why = if *utf8 { " is not UTF-8" } else { "" };
                write!(
                    f,
                    "not a text {} file: byte 0x{byte:02X} on line {line}{why}",
                    kind.name()
                )
            }
        }
    }
}

impl std::error::Error for InputError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            InputErrorKind::Io(e) => Some(e),
            _ => None,
        }
    }
}

/// The kind of text a reader expects, for `read_text`'s look at the head.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TextKind {
    /// BVH motion capture: UTF-8 text.
    Bvh,
    /// A MakeHuman `.mhw` weight file: JSON, so UTF-8 text.
    Weights,
    /// A MakeHuman `.mhskel` rig, or a `--map` file: JSON.
    Json,
}

impl TextKind {
    /// How a message names the kind of file.
    pub fn name(self) -> &'static str {
        match self {
            TextKind::Bvh => "BVH",
            TextKind::Weights => "weight (.mhw)",
            TextKind::Json => "JSON",
        }
    }
}

/// A character in a format that vkskin does not read, as `foreign` recognises it. Its
/// `Display` is what the file is and the next step to take, in one phrase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Foreign {
    /// glTF JSON (`.gltf`: a JSON object with an `"asset"`).
    Gltf,
    /// Binary glTF (`.glb`: the magic `glTF`).
    Glb,
    /// FBX, binary (`Kaydara FBX Binary`) or ASCII (`; FBX` on its first line).
    Fbx,
}

/// The next step for a character in a format vkskin cannot read (FBX): the one place that says
/// it.
pub const FOREIGN_NEXT_STEP: &str = "export the character as glTF (File > Export > glTF 2.0) \
and the animation as BVH (File > Export > Motion Capture)";

/// What to do with a glTF file given where a clip or an OBJ was expected, in the library's
/// terms (the program says it with its commands and flags).
pub const GLTF_NEXT_STEP: &str = "a character, not a clip or an OBJ mesh: load it as a \
character (`character::load`), named .glb or .gltf, with its own animation or beside a BVH \
clip";

impl fmt::Display for Foreign {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Foreign::Gltf => write!(f, "a glTF file, {GLTF_NEXT_STEP}"),
            Foreign::Glb => write!(f, "a glTF binary (.glb), {GLTF_NEXT_STEP}"),
            Foreign::Fbx => write!(
                f,
                "an FBX file; FBX is not read: import it into Blender (File > Import > FBX), \
                 then {FOREIGN_NEXT_STEP}"
            ),
        }
    }
}

crate::testing_pub! {
/// Recognises glTF and FBX by their first bytes (`head`) or, failing that, by the file's
/// extension (`.gltf`, `.glb`, `.fbx`, any case): either is enough, since neither can be read
/// as BVH, OBJ or `.mhw`, and the user is better told what the file is than that its first
/// word is not `HIERARCHY`.
fn foreign(path: &Path, head: &[u8]) -> Option<Foreign> {
    if head.starts_with(b"glTF") {
        return Some(Foreign::Glb);
    }
    if head.starts_with(b"Kaydara FBX Binary") {
        return Some(Foreign::Fbx);
    }
    let text = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(head);
    let text = &text[text.iter().take_while(|b| b.is_ascii_whitespace()).count()..];
    if text.starts_with(b"; FBX") {
        return Some(Foreign::Fbx);
    }
    // glTF JSON names its `"asset"` object (required by the specification), usually first:
    // `"asset": {`, so that another JSON file with a key of that name (a weight file) is not
    // taken for one.
    if text.starts_with(b"{") && names_an_asset_object(text) {
        return Some(Foreign::Gltf);
    }
    let extension = path.extension()?.to_str()?.to_ascii_lowercase();
    match extension.as_str() {
        "gltf" => Some(Foreign::Gltf),
        "glb" => Some(Foreign::Glb),
        "fbx" => Some(Foreign::Fbx),
        _ => None,
    }
}
}

/// Whether a file given as a BVH clip is an OBJ mesh: its name ends in `.obj` (any case), or
/// the first line of its head that is neither blank nor a `#` comment starts with an OBJ
/// keyword (`v`, `vn`, `vt`, `f`, `o`, `g`, `s`, `mtllib`, `usemtl`). A head that starts with
/// `HIERARCHY` is a BVH whatever its name. `render m.obj -o a.png` said only `expected
/// HIERARCHY ... found "#"`, which does not tell the user that the mesh went where the clip
/// goes.
pub(crate) fn looks_like_obj(path: &Path, head: &[u8]) -> bool {
    const KEYWORDS: &[&str] = &["v", "vn", "vt", "f", "o", "g", "s", "mtllib", "usemtl"];
    let text = String::from_utf8_lossy(head);
    let text = text.trim_start_matches('\u{feff}');
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'));
    let first_word = lines
        .next()
        .and_then(|l| l.split_ascii_whitespace().next())
        .unwrap_or("");
    if first_word.eq_ignore_ascii_case("HIERARCHY") {
        return false;
    }
    let named_obj = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("obj"));
    named_obj || KEYWORDS.contains(&first_word)
}

/// Whether JSON text has a key `"asset"` whose value is an object (`"asset" : {`).
fn names_an_asset_object(text: &[u8]) -> bool {
    const KEY: &[u8] = b"\"asset\"";
    (0..text.len().saturating_sub(KEY.len() - 1))
        .filter(|&at| text[at..].starts_with(KEY))
        .any(|at| {
            let mut rest = text[at + KEY.len()..]
                .iter()
                .copied()
                .filter(|b| !b.is_ascii_whitespace());
            rest.next() == Some(b':') && rest.next() == Some(b'{')
        })
}

/// The first byte of `head` that BVH or JSON text cannot hold, its line, and whether it is
/// there for not being UTF-8: a NUL, or a byte that is not UTF-8 (a character cut at the end of
/// the head is not one: its rest is unread). Other control characters are let through: a joint
/// may be named with one, and the name is then printed escaped ([`escaped`]).
pub(crate) fn not_text(head: &[u8]) -> Option<(usize, u8, bool)> {
    let line_of = |at: usize| head[..at].iter().filter(|&&b| b == b'\n').count() + 1;
    let valid = match std::str::from_utf8(head) {
        Ok(_) => head.len(),
        Err(e) if e.error_len().is_none() => e.valid_up_to(),
        Err(e) => {
            let at = e.valid_up_to();
            // A NUL before the bad byte is the first sign.
            return Some(match head[..at].iter().position(|&b| b == 0) {
                Some(nul) => (line_of(nul), 0, false),
                None => (line_of(at), head[at], true),
            });
        }
    };
    head[..valid]
        .iter()
        .position(|&b| b == 0)
        .map(|nul| (line_of(nul), 0, false))
}

/// A file opened by [`open`], its first [`HEAD_BYTES`] read.
pub struct Opened {
    file: String,
    /// The head so far; [`Opened::read_rest`] reads the rest after it.
    bytes: Vec<u8>,
    /// The rest of the file, at most one byte past the limit.
    reader: std::io::Take<std::fs::File>,
    limit: u64,
    /// The file's size where it is known in advance (a regular file).
    size: Option<u64>,
}

impl Opened {
    /// The first [`HEAD_BYTES`] of the file (all of it when it is shorter).
    pub fn head(&self) -> &[u8] {
        &self.bytes[..self.bytes.len().min(HEAD_BYTES)]
    }

    /// The file's name as messages show it ([`shown_path`]).
    pub fn file(&self) -> &str {
        &self.file
    }

    /// An error about this file.
    pub fn error(&self, kind: InputErrorKind) -> InputError {
        InputError {
            file: self.file.clone(),
            kind,
        }
    }

    /// Refuses a head that is not text of `kind`, or that is a glTF or FBX file.
    pub fn check_text(&self, path: &Path, kind: TextKind) -> Result<(), InputError> {
        if let Some(what) = foreign(path, self.head()) {
            return Err(self.error(InputErrorKind::Foreign(what)));
        }
        if kind == TextKind::Bvh && looks_like_obj(path, self.head()) {
            return Err(self.error(InputErrorKind::ObjNotBvh {
                file: self.file.clone(),
            }));
        }
        if let Some((line, byte, utf8)) = not_text(self.head()) {
            return Err(self.error(InputErrorKind::NotText {
                kind,
                line,
                byte,
                utf8,
            }));
        }
        Ok(())
    }

    /// The whole file (the head included), within the limit.
    pub fn read_rest(mut self) -> Result<Vec<u8>, InputError> {
        if let Some(size) = self.size {
            self.bytes
                .reserve_exact((size as usize).saturating_sub(self.bytes.len()));
        }
        let file = self.file.clone();
        self.reader
            .read_to_end(&mut self.bytes)
            .map_err(|e| InputError {
                file,
                kind: InputErrorKind::Io(e),
            })?;
        if self.bytes.len() as u64 > self.limit {
            return Err(self.error(InputErrorKind::TooLarge {
                limit: self.limit,
                size: None,
            }));
        }
        Ok(self.bytes)
    }
}

/// Bytes read at a time by [`Opened::read_text_rest`].
pub(crate) const CHUNK_BYTES: usize = 1 << 20;

impl Opened {
    /// The rest of a text file, read `CHUNK_BYTES` at a time up to and including its first
    /// NUL byte, within the limit. Text holds no NUL, so the NUL is where the text ends: a real
    /// BVH followed by a 2 GiB tail of zeros (a disk image cut short, a file `truncate`d
    /// larger) costs the memory of its text, not of the file, and takes no longer than the
    /// text to read. The NUL itself is kept, so that the parser sees what it saw when it read
    /// the whole file: after the declared frames, the warning that data follows them (`data
    /// after the 73 declared frames is ignored (starting with binary data (byte 0x00) ...`);
    /// within them, the same error as before.
    pub fn read_text_rest(mut self) -> Result<Vec<u8>, InputError> {
        if let Some(nul) = self.bytes.iter().position(|&b| b == 0) {
            self.bytes.truncate(nul + 1);
            return Ok(self.bytes);
        }
        let mut chunk = vec![0u8; CHUNK_BYTES];
        loop {
            let n = match self.reader.read(&mut chunk) {
                Ok(0) => break,
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(self.error(InputErrorKind::Io(e))),
            };
            let read = &chunk[..n];
            if let Some(nul) = read.iter().position(|&b| b == 0) {
                self.bytes.extend_from_slice(&read[..=nul]);
                break;
            }
            self.bytes.extend_from_slice(read);
        }
        if self.bytes.len() as u64 > self.limit {
            return Err(self.error(InputErrorKind::TooLarge {
                limit: self.limit,
                size: None,
            }));
        }
        Ok(self.bytes)
    }
}

/// Opens `path` and reads its head, within [`max_input_bytes`].
pub fn open(path: &Path) -> Result<Opened, InputError> {
    open_limited(path, max_input_bytes())
}

/// [`open`] with an explicit limit (tests use a small one).
pub(crate) fn open_limited(path: &Path, limit: u64) -> Result<Opened, InputError> {
    let fail = |kind| InputError {
        file: shown_path(path),
        kind,
    };
    let meta = std::fs::metadata(path).map_err(|e| fail(InputErrorKind::Io(e)))?;
    let kind = meta.file_type();
    if kind.is_dir() {
        return Err(fail(InputErrorKind::Directory));
    }
    if let Some(what) = special_file(&kind) {
        return Err(fail(InputErrorKind::NotAFile(what)));
    }
    if kind.is_file() && meta.len() > limit {
        return Err(fail(InputErrorKind::TooLarge {
            limit,
            size: Some(meta.len()),
        }));
    }
    let file = std::fs::File::open(path).map_err(|e| fail(InputErrorKind::Io(e)))?;
    // A regular file's size is known; a pipe's is not, so read at most one byte past the
    // limit to tell "exactly the limit" from "more".
    let mut reader = file.take(limit.saturating_add(1));
    let mut bytes = Vec::with_capacity(HEAD_BYTES);
    (&mut reader)
        .take(HEAD_BYTES as u64)
        .read_to_end(&mut bytes)
        .map_err(|e| fail(InputErrorKind::Io(e)))?;
    Ok(Opened {
        file: shown_path(path),
        bytes,
        reader,
        limit,
        size: kind.is_file().then_some(meta.len()),
    })
}

/// Reads `path` whole, within [`max_input_bytes`].
pub fn read(path: &Path) -> Result<Vec<u8>, InputError> {
    read_limited(path, max_input_bytes())
}

/// [`read`] with an explicit limit (tests use a small one).
pub(crate) fn read_limited(path: &Path, limit: u64) -> Result<Vec<u8>, InputError> {
    open_limited(path, limit)?.read_rest()
}

/// Reads `path` whole, within [`max_input_bytes`], once its head has been found to be text of
/// `kind` ([`Opened::check_text`]): a binary file is refused after [`HEAD_BYTES`], whatever its
/// size, and a text followed by binary data is read up to its first NUL
/// ([`Opened::read_text_rest`]).
pub(crate) fn read_text(path: &Path, kind: TextKind) -> Result<Vec<u8>, InputError> {
    let opened = open(path)?;
    opened.check_text(path, kind)?;
    opened.read_text_rest()
}

/// `name` with its control characters escaped as Rust writes them (`\t`, `\n`, `\r`,
/// `\x1b`, `\u{9b}`), so that a file or joint name printed in a message cannot move the
/// cursor, clear the screen or change the terminal's colours. Everything else is left as it
/// is (a backslash too: Windows paths stay readable).
pub fn escaped(name: &str) -> String {
    if !name.chars().any(char::is_control) {
        return name.to_string();
    }
    let mut out = String::with_capacity(name.len() + 8);
    for c in name.chars() {
        push_escaped(&mut out, c);
    }
    out
}

fn push_escaped(out: &mut String, c: char) {
    use std::fmt::Write as _;
    match c {
        '\t' => out.push_str("\\t"),
        '\n' => out.push_str("\\n"),
        '\r' => out.push_str("\\r"),
        c if (c as u32) < 0x80 && c.is_control() => {
            let _ = write!(out, "\\x{:02x}", c as u32);
        }
        c if c.is_control() => {
            let _ = write!(out, "\\u{{{:x}}}", c as u32);
        }
        c => out.push(c),
    }
}

/// A path as messages show it: [`Path::display`], control characters [`escaped`].
pub fn shown_path(path: &Path) -> String {
    escaped(&path.display().to_string())
}

/// How many characters of a token from an input an error message echoes.
pub(crate) const ECHO_CHARS: usize = 40;

/// `token` as an error message may echo it: its first `ECHO_CHARS` characters, then `...`
/// when it was longer, control characters [`escaped`]. A face with a 100,000-digit index or a
/// megabyte-long bone name would otherwise make an error line of that size (the BVH parser
/// shortens its tokens the same way).
pub fn shown(token: &str) -> String {
    let mut out = String::new();
    for c in token.chars().take(ECHO_CHARS) {
        push_escaped(&mut out, c);
    }
    if token.chars().nth(ECHO_CHARS).is_some() {
        out.push_str("...");
    }
    out
}

/// [`compact`] for an `f32`, with the digits an `f32` has: through `f64`, `1e30` would print
/// as `1.0000000150474662e30`.
pub fn compact_f32(x: f32) -> String {
    compact_as(x, f64::from(x))
}

/// A number from an input (a file's value, a flag's) as a message prints it: as `{}` writes it
/// when that is short (`2.5`, `0.001`), in scientific notation beyond 1e6 or below 1e-4
/// (`-1e300`, `1.7241379e36`, `1e-20`), so that an error line stays one readable line
/// whatever number the user typed or the file held (`{}` writes `-1e300` as 301 digits).
pub fn compact(x: f64) -> String {
    compact_as(x, x)
}

/// `x` written by [`compact`]'s rule, judged by its `value`.
fn compact_as<T: std::fmt::Display + std::fmt::LowerExp>(x: T, value: f64) -> String {
    let a = value.abs();
    if value.is_finite() && a != 0.0 && !(1e-4..=1e6).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// Names a file type that is neither a regular file, a folder nor a pipe.
#[cfg(unix)]
fn special_file(kind: &std::fs::FileType) -> Option<&'static str> {
    use std::os::unix::fs::FileTypeExt;
    if kind.is_char_device() {
        Some("a character device")
    } else if kind.is_block_device() {
        Some("a block device")
    } else if kind.is_socket() {
        Some("a socket")
    } else {
        None
    }
}

#[cfg(not(unix))]
fn special_file(_kind: &std::fs::FileType) -> Option<&'static str> {
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn echoed_tokens_are_short_and_printable() {
        assert_eq!(shown("Hips"), "Hips");
        let long = "7".repeat(100_000);
        assert_eq!(shown(&long), format!("{}...", "7".repeat(ECHO_CHARS)));
        assert_eq!(shown(&"é".repeat(ECHO_CHARS)), "é".repeat(ECHO_CHARS));
        assert_eq!(shown("a\u{1b}[2Jb"), "a\\x1b[2Jb");
    }

    #[test]
    fn control_characters_are_escaped_and_nothing_else() {
        assert_eq!(escaped("Hips"), "Hips");
        assert_eq!(escaped("Bip01 L Thigh é"), "Bip01 L Thigh é");
        assert_eq!(escaped("a\u{1b}[2Jb"), "a\\x1b[2Jb");
        assert_eq!(
            escaped("tab\there\nnew\rcr\u{7f}"),
            "tab\\there\\nnew\\rcr\\x7f"
        );
        assert_eq!(escaped("c1\u{9b}"), "c1\\u{9b}");
        assert_eq!(escaped("C:\\walk.bvh"), "C:\\walk.bvh");
        assert_eq!(
            shown_path(Path::new("x\u{1b}.bvh")),
            "x\\x1b.bvh".to_string()
        );
    }

    #[test]
    fn the_head_says_binary_gltf_or_fbx() {
        assert_eq!(not_text(b"HIERARCHY\nROOT Hips\n"), None);
        assert_eq!(not_text(b"a\nb\n\x00c"), Some((3, 0, false)));
        assert_eq!(not_text(b"a\n\xff\x00"), Some((2, 0xff, true)));
        assert_eq!(not_text(b"a\x00\n\xff"), Some((1, 0, false)));
        // A character cut at the end of the head is not an error: its rest is unread.
        assert_eq!(not_text("né".as_bytes().split_at(2).0), None);
        // A control character other than NUL is text (a joint may be named with one).
        assert_eq!(not_text(b"ROOT a\x1bb\n"), None);
        let none = Path::new("x.bvh");
        assert_eq!(foreign(none, b"glTF\x02\x00"), Some(Foreign::Glb));
        assert_eq!(
            foreign(none, b"Kaydara FBX Binary  \x00"),
            Some(Foreign::Fbx)
        );
        assert_eq!(
            foreign(none, b"\xEF\xBB\xBF  ; FBX 7.4.0 project file"),
            Some(Foreign::Fbx)
        );
        assert_eq!(foreign(none, b"{\n \"asset\": {}}"), Some(Foreign::Gltf));
        assert_eq!(foreign(none, b"{\"weights\": {}}"), None);
        // Another JSON file with an "asset" key that is not glTF's object (a weight file).
        assert_eq!(
            foreign(none, b"{\"asset\": \"robot\", \"weights\": {}}"),
            None
        );
        assert_eq!(
            foreign(none, b"{\"asset\"\n  :\t{\"version\": \"2.0\"}}"),
            Some(Foreign::Gltf)
        );
        assert_eq!(foreign(none, b"HIERARCHY"), None);
        assert_eq!(foreign(Path::new("a.GLB"), b""), Some(Foreign::Glb));
        assert_eq!(foreign(Path::new("a.gltf"), b""), Some(Foreign::Gltf));
        assert_eq!(foreign(Path::new("a.fbx"), b""), Some(Foreign::Fbx));
        assert!(Foreign::Gltf.to_string().contains(GLTF_NEXT_STEP));
        assert!(Foreign::Fbx.to_string().contains(FOREIGN_NEXT_STEP));
        // An OBJ given as the clip: by its name, or by its first lines after comments.
        assert!(looks_like_obj(Path::new("m.OBJ"), b""));
        assert!(looks_like_obj(none, b"# Blender\n\nmtllib m.mtl\no Cube\n"));
        assert!(looks_like_obj(none, b"v 0 0 0\nv 1 0 0\n"));
        assert!(!looks_like_obj(
            Path::new("w.obj"),
            b"HIERARCHY\nROOT Hips\n"
        ));
        assert!(!looks_like_obj(none, b"HIERARCHY\nROOT Hips\n"));
        assert!(!looks_like_obj(none, b"# a comment\nROOT Hips\n"));
    }

    /// The head is looked at before the rest is read: a binary file is refused after 4 KiB,
    /// not after all of it. A pipe shows it: its writer sends 4 KiB of NULs and then holds the
    /// pipe open; reading it whole would wait for the writer to finish.
    #[cfg(unix)]
    #[test]
    fn a_binary_head_is_refused_before_the_rest_is_read() {
        let dir = std::env::temp_dir().join(format!("vkskin-input-fifo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let fifo = dir.join("video.bvh");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if !made.is_ok_and(|s| s.success()) {
            eprintln!("skipped: mkfifo failed");
            return;
        }
        let path = fifo.clone();
        let (done, wait) = std::sync::mpsc::channel::<()>();
        let writer = std::thread::spawn(move || {
            use std::io::Write as _;
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .open(&path)
                .expect("open the pipe");
            f.write_all(&[0u8; HEAD_BYTES]).expect("write the head");
            // Hold the pipe open until the reader is done, or 20 s at most.
            let _ = wait.recv_timeout(std::time::Duration::from_secs(20));
        });
        let started = std::time::Instant::now();
        let e = read_text(&fifo, TextKind::Bvh).expect_err("a binary head");
        let seconds = started.elapsed().as_secs_f64();
        let _ = done.send(());
        writer.join().expect("the writer");
        std::fs::remove_dir_all(&dir).ok();
        assert!(
            e.to_string()
                .contains("not a text BVH file: byte 0x00 on line 1"),
            "{e}"
        );
        assert!(seconds < 10.0, "waited {seconds} s for the rest");
    }

    #[test]
    fn numbers_in_messages_are_compact() {
        assert_eq!(compact(2.5), "2.5");
        assert_eq!(compact(0.001), "0.001");
        assert_eq!(compact(-1e300), "-1e300");
        assert_eq!(compact(1e-20), "1e-20");
        assert_eq!(compact(0.0), "0");
        assert_eq!(compact(f64::INFINITY), "inf");
    }

    /// Text is read up to and including its first NUL after the head, across chunk
    /// boundaries: what follows it is never read (a sparse 1 GiB tail costs nothing).
    #[test]
    fn text_is_read_up_to_its_first_nul() {
        let dir = std::env::temp_dir().join(format!("vkskin-input-nul-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("tail.bvh");
        for text_len in [HEAD_BYTES + 10, CHUNK_BYTES + 7] {
            let mut bytes = vec![b'a'; text_len];
            bytes.extend_from_slice(b"\0rest\0");
            std::fs::write(&path, &bytes).expect("write");
            let file = std::fs::OpenOptions::new()
                .write(true)
                .open(&path)
                .expect("open");
            file.set_len(1 << 30).expect("a sparse tail");
            drop(file);
            let read = read_text(&path, TextKind::Bvh).expect("text");
            assert_eq!(read.len(), text_len + 1);
            assert_eq!(read.last(), Some(&0));
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_device_is_refused_at_once() {
        let e = read(Path::new("/dev/zero")).expect_err("a device");
        assert!(e.to_string().contains("character device"), "{e}");
    }

    #[test]
    fn a_folder_is_named_as_such() {
        let e = read(Path::new(".")).expect_err("a folder");
        assert_eq!(e.to_string(), ".: is a folder, not a file");
    }

    #[test]
    fn the_limit_holds_for_files_and_is_inclusive() {
        let dir = std::env::temp_dir().join(format!("vkskin-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("ten.txt");
        std::fs::write(&path, b"0123456789").expect("write");
        assert_eq!(read_limited(&path, 10).expect("at the limit").len(), 10);
        let e = read_limited(&path, 9).expect_err("over the limit");
        assert!(e.to_string().contains("too large (10 bytes)"), "{e}");
        let missing = read(&dir.join("missing.bvh")).expect_err("missing");
        assert!(missing.to_string().contains("cannot read"), "{missing}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
