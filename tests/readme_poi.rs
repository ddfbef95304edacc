//! The README's "Points of interest" list and the `// POI N:` markers in the code are one index:
//! idea N of the list is marked exactly once, in a file the list names for it, and every code
//! quote the list makes is the code as it is. A marker that moves with a file split, a second
//! marker for an idea already marked, or a shader line edited under its quote fails here.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The numbered items of the README's "Points of interest" section: number → text (joined lines).
fn items() -> BTreeMap<usize, String> {
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README.md");
    let start = readme
        .find("## Points of interest")
        .expect("README has a Points of interest section");
    let section = &readme[start..];
    let end = section[3..].find("\n## ").map_or(section.len(), |e| e + 3);
    let mut items = BTreeMap::new();
    let mut current: Option<(usize, String)> = None;
    for line in section[..end].lines() {
        let trimmed = line.trim_start();
        let number = trimmed
            .split_once(". ")
            .and_then(|(n, _)| n.parse::<usize>().ok())
            .filter(|_| !line.starts_with(' '));
        if let Some(n) = number {
            if let Some((k, text)) = current.take() {
                items.insert(k, text);
            }
            current = Some((n, trimmed.to_string()));
        } else if trimmed.is_empty() {
            continue;
        } else if !line.starts_with(' ') {
            // An unindented line that is not an item (a group's heading) ends the item.
            if let Some((k, text)) = current.take() {
                items.insert(k, text);
            }
        } else if let Some((_, text)) = current.as_mut() {
            text.push(' ');
            text.push_str(trimmed);
        }
    }
    if let Some((k, text)) = current {
        items.insert(k, text);
    }
    items
}

/// The `` `spans` `` of a text.
fn spans(text: &str) -> Vec<&str> {
    text.split('`').skip(1).step_by(2).collect()
}

fn is_path(span: &str) -> bool {
    ["src/", "shaders/", "examples/", "tests/", "benches/"]
        .iter()
        .any(|p| span.starts_with(p))
}

/// Every file under the folders the markers may be in.
fn marked_files() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                walk(&path, out);
            } else {
                out.push(path);
            }
        }
    }
    let mut files = Vec::new();
    for dir in ["src", "shaders", "examples"] {
        walk(&root().join(dir), &mut files);
    }
    files.sort();
    files
}

/// Every `POI N:` marker in the code: (number, file relative to the root, line number).
fn markers() -> Vec<(usize, String, usize)> {
    let mut found = Vec::new();
    for file in marked_files() {
        let Ok(text) = std::fs::read_to_string(&file) else {
            continue;
        };
        let rel = file
            .strip_prefix(root())
            .expect("under the root")
            .to_string_lossy()
            .into_owned();
        for (i, line) in text.lines().enumerate() {
            let Some(at) = line.find("POI") else { continue };
            let rest = &line[at + 3..];
            if !line[..at].trim_end().ends_with("//") {
                continue; // not a marker comment (this test's own text, say)
            }
            let number = rest
                .trim_start()
                .split_once(':')
                .and_then(|(n, _)| n.trim().parse::<usize>().ok());
            match number {
                Some(n) => found.push((n, rel.clone(), i + 1)),
                None => panic!(
                    "{rel}:{}: a POI marker without its idea's number (`// POI N: ...`, N from \
                     the README's list): {line}",
                    i + 1
                ),
            }
        }
    }
    found
}

fn squash(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[test]
fn every_idea_is_marked_once_in_a_file_its_item_names() {
    let items = items();
    assert!(items.len() >= 10, "the list has its items: {items:?}");
    let numbers: Vec<usize> = items.keys().copied().collect();
    assert_eq!(
        numbers,
        (1..=items.len()).collect::<Vec<_>>(),
        "numbered 1..N"
    );
    let markers = markers();
    for (&n, text) in &items {
        let here: Vec<_> = markers.iter().filter(|(m, _, _)| *m == n).collect();
        assert_eq!(
            here.len(),
            1,
            "idea {n} is marked exactly once (`// POI {n}:`), found {here:?}: {text}"
        );
        let (_, file, line) = here[0];
        let named: Vec<&str> = spans(text).into_iter().filter(|s| is_path(s)).collect();
        assert!(
            named
                .iter()
                .any(|p| file == p || (p.ends_with('/') && file.starts_with(p))),
            "{file}:{line} marks idea {n}, but the README's item {n} names only {named:?}"
        );
    }
    for (n, file, line) in &markers {
        assert!(
            items.contains_key(n),
            "{file}:{line}: POI {n} is not in the README's list"
        );
    }
}

#[test]
fn the_lists_code_quotes_are_the_code_as_it_is() {
    for (n, text) in items() {
        let files: Vec<PathBuf> = spans(&text)
            .into_iter()
            .filter(|s| is_path(s))
            .flat_map(|p| {
                let full = root().join(p);
                if full.is_dir() {
                    marked_files()
                        .into_iter()
                        .filter(|f| f.starts_with(&full))
                        .collect()
                } else {
                    vec![full]
                }
            })
            .collect();
        for path in &files {
            assert!(
                path.exists(),
                "item {n} names {}, which is not there",
                path.display()
            );
        }
        let sources: Vec<String> = files
            .iter()
            .filter_map(|f| std::fs::read_to_string(f).ok())
            .map(|s| squash(&s))
            .collect();
        // A code quote: ASCII, with a call or an index in it, not a command line.
        let quotes = spans(&text).into_iter().filter(|s| {
            !is_path(s)
                && s.is_ascii()
                && (s.contains('(') || s.contains('['))
                && !s.starts_with("vkskin ")
        });
        for quote in quotes {
            let q = squash(quote);
            assert!(
                sources.iter().any(|s| s.contains(&q)),
                "item {n} quotes `{quote}`, which none of its files says as it is"
            );
        }
    }
}
