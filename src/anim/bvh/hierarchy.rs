//! Stage 2: `HIERARCHY` → [`Skeleton`]. Joints go into a flat array in the order they open, so a
//! parent always comes before its children; an explicit stack of open joints replaces recursion,
//! so a chain of any depth cannot overflow the call stack.

use glam::Vec3;

use super::number::{parse_f32, NumberError};
use super::tokens::is_keyword;
use super::{BvhError, Parser, MAX_JOINTS};
use crate::anim::skeleton::{Channel, EndSite, Joint, Skeleton};

/// A joint still open on the hierarchy stack.
struct Open {
    /// Index into the joint list, or `None` for an End Site.
    joint: Option<usize>,
    /// Where its keyword stood, for "not closed" messages.
    at: usize,
    offset_seen: bool,
}

impl Parser<'_> {
    pub(super) fn hierarchy(&mut self) -> Result<Skeleton, BvhError> {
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
                    // Names are echoed through `shown`: shortened, and with control
                    // characters escaped, so that a name holding an ESC cannot drive the
                    // terminal the message is printed on.
                    let echoed = crate::input::shown(name);
                    if let Some(&first) = names.get(name) {
                        let first_line = skeleton.joints[first].line;
                        self.warn_at(
                            at,
                            format!(
                                "duplicate joint name \"{echoed}\" (first at line {first_line}); both are kept"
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
                    self.expect_brace_open(&format!("the joint name \"{echoed}\""))?;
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
                            Some(j) => format!(
                                "joint \"{}\"",
                                crate::input::shown(&skeleton.joints[j].name)
                            ),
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
}
