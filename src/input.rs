//! Reading an input file whole, within a stated limit.
//!
//! Every reader of the CPU half (BVH, OBJ, `.mhw`) reads its file through [`read`], so that a
//! path that is not a file (a folder, `/dev/urandom`, a terminal) or a file larger than the
//! limit is refused with one line before anything large is allocated, instead of reading until
//! the machine runs out of memory. A pipe or FIFO (`vkskin info <(zcat walk.bvh.gz)`) is read,
//! but never past the limit.
//!
//! No Vulkan here.
#![forbid(unsafe_code)]

use std::fmt;
use std::io::Read;
use std::path::Path;

/// The largest input read by default: 2 GiB. `VKSKIN_MAX_INPUT_BYTES` overrides it.
pub const DEFAULT_MAX_INPUT_BYTES: u64 = 2 << 30;

/// The limit in force: `VKSKIN_MAX_INPUT_BYTES` when it is set to a whole number of bytes,
/// else [`DEFAULT_MAX_INPUT_BYTES`].
pub fn max_input_bytes() -> u64 {
    std::env::var("VKSKIN_MAX_INPUT_BYTES")
        .ok()
        .and_then(|s| s.trim().parse::<u64>().ok())
        .unwrap_or(DEFAULT_MAX_INPUT_BYTES)
}

/// Why an input could not be read. `Display` is one line starting with the file's name.
#[derive(Debug)]
pub struct InputError {
    /// The path as the user gave it.
    pub file: String,
    pub kind: InputErrorKind,
}

/// What was wrong with the path.
#[derive(Debug)]
pub enum InputErrorKind {
    /// The operating system's error (missing file, no permission, ...).
    Io(std::io::Error),
    /// A folder.
    Directory,
    /// A character or block device, or a socket: something that is not a file and may never
    /// end.
    NotAFile(&'static str),
    /// More bytes than the limit; `size` is the file's size where it is known in advance.
    TooLarge { limit: u64, size: Option<u64> },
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
                write!(
                    f,
                    "too large ({size}); inputs are limited to {limit} bytes \
                     (set VKSKIN_MAX_INPUT_BYTES to raise the limit)"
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

/// Reads `path` whole, within [`max_input_bytes`].
pub fn read(path: &Path) -> Result<Vec<u8>, InputError> {
    read_limited(path, max_input_bytes())
}

/// [`read`] with an explicit limit (tests use a small one).
pub fn read_limited(path: &Path, limit: u64) -> Result<Vec<u8>, InputError> {
    let fail = |kind| InputError {
        file: path.display().to_string(),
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
    let capacity = if kind.is_file() { meta.len() } else { 0 };
    let mut bytes = Vec::with_capacity(capacity as usize);
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| fail(InputErrorKind::Io(e)))?;
    if bytes.len() as u64 > limit {
        return Err(fail(InputErrorKind::TooLarge { limit, size: None }));
    }
    Ok(bytes)
}

/// How many characters of a token from an input an error message echoes.
pub const ECHO_CHARS: usize = 40;

/// `token` as an error message may echo it: its first [`ECHO_CHARS`] characters, then `...`
/// when it was longer, control characters shown as U+FFFD. A face with a 100,000-digit
/// index or a megabyte-long bone name would otherwise make an error line of that size (the BVH
/// parser shortens its tokens the same way).
pub fn shown(token: &str) -> String {
    let mut out: String = token
        .chars()
        .take(ECHO_CHARS)
        .map(|c| if c.is_control() { '\u{FFFD}' } else { c })
        .collect();
    if token.chars().nth(ECHO_CHARS).is_some() {
        out.push_str("...");
    }
    out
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
        assert_eq!(shown("a\u{1b}[2Jb"), "a\u{FFFD}[2Jb");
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
