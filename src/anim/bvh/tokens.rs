//! Stage 1: tokens. White space separates tokens, braces are tokens of their own, and a joint's
//! name is the rest of its line (names may hold spaces: "Bip01 L Thigh").

use super::{BvhError, Parser};

/// BVH white space: what C's `isspace` calls space. Any of LF, CRLF and lone CR ends a line.
pub(super) fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r' | b'\x0b' | b'\x0c')
}

/// True for a word that starts or ends a part of the hierarchy (any case).
pub(super) fn is_keyword(t: &[u8]) -> bool {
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

impl<'a> Parser<'a> {
    pub(super) fn skip_space(&mut self) {
        while self.pos < self.src.len() && is_space(self.src[self.pos]) {
            self.pos += 1;
        }
    }

    /// The next token and its offset: `{`, `}`, or a run of anything else up to white space or
    /// a brace. Empty at end of file.
    pub(super) fn token(&mut self) -> (usize, &'a [u8]) {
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

    pub(super) fn peek_token(&mut self) -> (usize, &'a [u8]) {
        let save = self.pos;
        let t = self.token();
        self.pos = save;
        t
    }

    /// The rest of the current line up to a `{` (not included), trimmed: a joint's name.
    pub(super) fn rest_of_line(&mut self) -> (usize, &'a str) {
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

    pub(super) fn expect_brace_open(&mut self, what: &str) -> Result<(), BvhError> {
        let (at, t) = self.token();
        if t != b"{" {
            return Err(self.error_at(
                at,
                format!("expected '{{' after {what}, found {}", Self::describe(t)),
            ));
        }
        Ok(())
    }

    pub(super) fn expect_colon(&mut self, what: &str) -> Result<(), BvhError> {
        let (at, t) = self.token();
        if t != b":" {
            return Err(self.error_at(
                at,
                format!("expected ':' after \"{what}\", found {}", Self::describe(t)),
            ));
        }
        Ok(())
    }
}
