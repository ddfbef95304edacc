//! Names as a one-line message quotes them: shortened, control characters escaped, a long
//! list cut to its first few and how many more.
//!
//! The last file of the module.

/// Names for a one-line message: the first few, each shortened, and how many more there are
/// (`Hips, Spine, ... and 40 more`); `(none)` for none.
pub(crate) fn name_list(names: &[String]) -> String {
    if names.is_empty() {
        return "(none)".to_string();
    }
    let shown: Vec<String> = names.iter().take(12).map(|n| shorten(n)).collect();
    short_list(&shown, 12) + &more(names.len(), 12)
}

/// The first `shown` of `items` joined by commas (the caller adds [`more`] when it cut the
/// list itself).
pub(super) fn short_list(items: &[String], shown: usize) -> String {
    items
        .iter()
        .take(shown)
        .cloned()
        .collect::<Vec<_>>()
        .join(", ")
        + &more(items.len(), shown)
}

/// `, and N more` when `count` is above `shown`.
pub(super) fn more(count: usize, shown: usize) -> String {
    if count > shown {
        format!(", and {} more", count - shown)
    } else {
        String::new()
    }
}

/// A name as a message echoes it: the first 40 characters, then `...`, control characters
/// escaped ([`crate::input::shown`]).
pub(super) fn shorten(name: &str) -> String {
    crate::input::shown(name)
}
