//! Stage 3: `MOTION` → the frame time and the values, one row of `channels` numbers per frame.
//!
//! This is the plain version: one loop over the bytes that reads a number, checks each line
//! as it ends, and can say exactly what is wrong with a bad row. Large regular files are first
//! offered to [`parallel::rows`], which gives up on anything irregular and sends the block back
//! here.

use super::number::{self, parse_f64, NumberError};
use super::tokens::is_space;
use super::{parallel, BvhError, Motion, Parser, Speed};
use crate::anim::skeleton::Skeleton;

/// The frame times a file may give, in seconds: from a microsecond (a million frames a second;
/// real capture runs at 24 to 120, fast systems at a few thousand) to an hour. Outside, the
/// number is a mistake rather than a clip: `1e-320` made `info` print `inf fps`, and times
/// past the end of a clip of such frames are meaningless.
pub const FRAME_TIMES: std::ops::RangeInclusive<f64> = 1e-6..=3600.0;

/// How many values `declared` frames hold (saturating: the count is only ever a bound).
fn values_wanted(declared: u64, channels: usize) -> usize {
    (declared as u128 * channels as u128).min(usize::MAX as u128) as usize
}

impl Parser<'_> {
    pub(super) fn motion(
        &mut self,
        skeleton: &Skeleton,
        speed: Speed,
    ) -> Result<(Motion, u64), BvhError> {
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
            // No real file declares none (every one here has at least one frame), and a clip
            // without frames has no pose to show: every command would have to invent one.
            Some(0) => {
                return Err(self.error_at(
                    n_at,
                    "\"Frames: 0\": a clip needs at least one frame".to_string(),
                ))
            }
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
            Ok(v) if FRAME_TIMES.contains(&v) => v,
            Ok(v) if v <= 0.0 => {
                return Err(self.error_at(
                    ft_at,
                    format!(
                        "frame time must be greater than zero, found {}",
                        crate::input::compact(v)
                    ),
                ))
            }
            Ok(_) => {
                return Err(self.error_at(
                    ft_at,
                    format!(
                        "frame time {} is outside {:e} to {} s (real files use 1/120 to 1/24 s)",
                        Self::describe(ft_tok),
                        FRAME_TIMES.start(),
                        FRAME_TIMES.end()
                    ),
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
        let values = match speed {
            Speed::Plain => self.values(skeleton, channels, declared, number::plain_prefix)?,
            Speed::Fast => {
                // Large regular files first try all cores; anything irregular comes back here
                // to the sequential loop, which explains it.
                let wanted = values_wanted(declared, channels);
                match parallel::rows(&self.src[self.pos..], channels, wanted) {
                    Some(values) => {
                        self.pos = self.src.len();
                        values
                    }
                    None => self.values(skeleton, channels, declared, number::fast_prefix)?,
                }
            }
        };
        let frame_count = values.len() / channels;
        if frame_count == 0 {
            // Cut off before the first frame was complete: nothing to pose (see `Frames: 0`).
            let end = self.src.len();
            return Err(self.error_at(
                end,
                format!("the file ends before frame 0 is complete (\"Frames: {declared}\" declared): a clip needs at least one frame"),
            ));
        }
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

    /// The motion values, read by one sequential loop: a stream of numbers, `channels` per
    /// frame. When the first line of data holds exactly one frame (as every exporter here
    /// writes), each line must; otherwise rows may wrap and share lines freely.
    ///
    /// `number` reads one value at the start of its argument (see [`number::plain_prefix`]); it
    /// is a parameter so that [`parse_plain`](super::parse_plain) and [`parse`](super::parse)
    /// share this loop, each compiled with its own number parser.
    fn values(
        &mut self,
        skeleton: &Skeleton,
        channels: usize,
        declared: u64,
        number: impl Fn(&[u8]) -> Option<(f32, usize)>,
    ) -> Result<Vec<f32>, BvhError> {
        let src = self.src;
        let n = src.len();
        let wanted = values_wanted(declared, channels);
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
            match number(&src[i..]) {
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
