//! Wavefront OBJ → positions + triangles (+ the group of every triangle), and back.
//!
//! Vertices stay **in the file's `v` order**: a binding or a weight file refers to those indices.
//! `tobj` renumbers vertices per object in first-use order and drops unused ones, and its errors
//! carry no line, so this small reader does the parsing itself: `v`, `f` (any of `i`, `i/t`,
//! `i//n`, `i/t/n`, negative indices counted back from the last `v`), `g` and `o`. Polygons are
//! triangulated as a fan from their first corner (`a b c d` → `a b c`, `a c d`), as tobj does.
//! Everything else (`vt`, `vn`, `usemtl`, `s`, `l`, `p`, ...) is skipped.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use glam::Vec3;

use super::{MeshError, Result};
use crate::input::InputErrorKind;

/// A triangle mesh as the file gave it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions, in the file's `v` order.
    pub positions: Vec<Vec3>,
    /// Triangles, counter-clockwise as the file lists them, indexing `positions`.
    pub triangles: Vec<[u32; 3]>,
    /// Group names, each once, in order of first use. A face's name is that of the last `g`
    /// (the rest of the line, inner spaces kept, so `g Bip01 L Thigh` is one name) or `o` before
    /// it; `""` before any.
    pub groups: Vec<String>,
    /// Index into `groups` of every triangle.
    pub triangle_group: Vec<u32>,
}

impl Mesh {
    /// Axis-aligned bounds (min, max) of the positions; `(0, 0)` for no vertices.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        bounds(&self.positions)
    }

    /// The length of the bounding box's diagonal: the "size" tolerances are measured against.
    pub fn size(&self) -> f32 {
        let (min, max) = self.bounds();
        (max - min).length()
    }

    /// The group name of triangle `t`.
    pub fn group_of(&self, t: usize) -> &str {
        &self.groups[self.triangle_group[t] as usize]
    }
}

/// The most `--hide` patterns one command takes ([`hidden_groups`]): far more than any real
/// use (MakeHuman's base mesh needs two), few enough that the warning naming those that match
/// nothing stays one short line.
pub const MAX_HIDE_PATTERNS: usize = 1000;

/// Which groups `patterns` hide, and which patterns hide none. A pattern is a group's name, or
/// a prefix and `*` (`helper-*`) for every name that starts so. Returns one flag per group of
/// `groups`, and the indices into `patterns` of those that match no group, in order.
///
/// Patterns × groups compared one by one would be quadratic: 20,000 patterns on an OBJ with a
/// million groups took 47 s. Instead the names are sorted once, and each pattern is two binary
/// searches: the names that start with a prefix are one run of the sorted list (a name that
/// does not start with it sorts before them all or after them all), so a pattern matches the
/// run `[lo, hi)`, found without visiting it. The runs are marked in a difference array (+1 at
/// `lo`, −1 at `hi`), whose running sum is then positive exactly on the hidden names:
/// O((patterns + groups) · log groups) in all, however much the runs overlap.
pub fn hidden_groups(groups: &[String], patterns: &[String]) -> (Vec<bool>, Vec<usize>) {
    let mut sorted: Vec<usize> = (0..groups.len()).collect();
    sorted.sort_unstable_by(|&a, &b| groups[a].cmp(&groups[b]));
    let name = |k: usize| groups[sorted[k]].as_str();
    let mut marks = vec![0i64; groups.len() + 1];
    let mut unmatched = Vec::new();
    for (i, p) in patterns.iter().enumerate() {
        let (lo, hi) = match p.strip_suffix('*') {
            Some(prefix) => {
                let lo = partition_point(groups.len(), |k| name(k) < prefix);
                let hi = partition_point(groups.len(), |k| {
                    name(k) < prefix || name(k).starts_with(prefix)
                });
                (lo, hi)
            }
            None => {
                let lo = partition_point(groups.len(), |k| name(k) < p.as_str());
                let hi = partition_point(groups.len(), |k| name(k) <= p.as_str());
                (lo, hi)
            }
        };
        if lo < hi {
            marks[lo] += 1;
            marks[hi] -= 1;
        } else {
            unmatched.push(i);
        }
    }
    let mut hidden = vec![false; groups.len()];
    let mut depth = 0i64;
    for (k, &g) in sorted.iter().enumerate() {
        depth += marks[k];
        hidden[g] = depth > 0;
    }
    (hidden, unmatched)
}

/// The first `k` in `0..n` for which `before(k)` is false (`n` if none), for a `before` that
/// is true up to some point and false after it.
fn partition_point(n: usize, before: impl Fn(usize) -> bool) -> usize {
    let (mut lo, mut hi) = (0, n);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if before(mid) {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Leaves out the triangles of the groups that `patterns` hide ([`hidden_groups`]); returns
/// the indices of the patterns that hide nothing.
pub fn hide(mesh: &mut Mesh, patterns: &[String]) -> Vec<usize> {
    if patterns.is_empty() {
        return Vec::new();
    }
    let (hidden, unmatched) = hidden_groups(&mesh.groups, patterns);
    let keep: Vec<bool> = mesh
        .triangle_group
        .iter()
        .map(|&g| !hidden.get(g as usize).copied().unwrap_or(false))
        .collect();
    let mut k = keep.iter();
    mesh.triangles.retain(|_| *k.next().unwrap_or(&true));
    let mut k = keep.iter();
    mesh.triangle_group.retain(|_| *k.next().unwrap_or(&true));
    unmatched
}

/// Axis-aligned bounds of points; `(0, 0)` for none.
pub fn bounds(points: &[Vec3]) -> (Vec3, Vec3) {
    if points.is_empty() {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    points.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    )
}

/// Reads an OBJ file. Its first 4 KiB are looked at before the rest is read: a binary file, a
/// glTF or FBX character or a BVH given as the mesh is refused then, whatever its size.
pub fn load(path: &Path) -> Result<Mesh> {
    let opened = crate::input::open(path).map_err(MeshError::Input)?;
    let file = opened.file().to_string();
    if let Some(what) = crate::input::foreign(path, opened.head()) {
        return Err(opened.error(InputErrorKind::Foreign(what)).into());
    }
    if let Some((line, message)) = not_obj(&String::from_utf8_lossy(opened.head())) {
        return Err(MeshError::Parse {
            file,
            line,
            message,
        });
    }
    // Read up to the first NUL (a text file followed by a huge binary tail costs its text).
    let text = opened.read_text_rest().map_err(MeshError::Input)?;
    parse(&String::from_utf8_lossy(&text), &file)
}

/// Parses OBJ text; `file` names it in errors.
pub fn parse(text: &str, file: &str) -> Result<Mesh> {
    parse_with_limit(text, file, u32::MAX as usize)
}

/// [`parse`] with a vertex limit, so that the "too many vertices" error can be tested without
/// a 4-billion-line file.
fn parse_with_limit(text: &str, file: &str, max_vertices: usize) -> Result<Mesh> {
    let err = |line: usize, message: String| MeshError::Parse {
        file: file.to_string(),
        line,
        message,
    };
    if let Some((line, message)) = not_obj(text) {
        return Err(err(line, message));
    }
    // A UTF-8 byte order mark (Windows editors write one) is not part of the first line: left
    // there, it glues onto the first keyword (`\u{feff}v`), which then matches nothing, and the
    // first vertex is lost: every face and weight index after it would be off by one.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut mesh = Mesh::default();
    // Group name → index in `mesh.groups`: a file with 200,000 `g` lines would make a linear
    // search quadratic (59 s against 0.36 s for one group).
    let mut group_index: HashMap<String, u32> = HashMap::new();
    // Whether any line starts with an OBJ keyword, to tell a text file that is not OBJ at all
    // from an OBJ with no faces.
    let mut any_obj_line = false;
    let mut first_word: Option<(usize, String)> = None;
    let mut current_group: Option<u32> = None;
    // The largest positive index and the line it is on: OBJ lets a face name a vertex that a
    // later `v` defines, so positive indices are checked once the whole file is read.
    let mut max_index: (usize, usize) = (0, 0);
    let mut corners: Vec<u32> = Vec::new();

    for (n, raw) in text.lines().enumerate() {
        let line = n + 1;
        let content = raw.split('#').next().unwrap_or("").trim();
        let mut words = content.split_ascii_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        if !any_obj_line {
            if OBJ_KEYWORDS.contains(&keyword) {
                any_obj_line = true;
            } else if first_word.is_none() {
                first_word = Some((line, shown(keyword)));
            }
        }
        match keyword {
            "v" => {
                let mut p = [0.0f32; 3];
                for (axis, value) in p.iter_mut().enumerate() {
                    let word = words.next().ok_or_else(|| {
                        err(line, format!("`v` needs 3 coordinates, found {axis}"))
                    })?;
                    *value = word.parse::<f32>().map_err(|_| {
                        err(
                            line,
                            format!(
                                "`{}` is not a number (coordinate {})",
                                shown(word),
                                axis + 1
                            ),
                        )
                    })?;
                    if !value.is_finite() {
                        return Err(err(
                            line,
                            format!(
                                "coordinate {} is `{}`, not a finite number",
                                axis + 1,
                                shown(word)
                            ),
                        ));
                    }
                }
                if mesh.positions.len() >= max_vertices {
                    return Err(MeshError::TooManyVertices {
                        file: file.to_string(),
                        count: mesh.positions.len() + 1,
                    });
                }
                mesh.positions.push(Vec3::from(p));
            }
            "f" => {
                corners.clear();
                for word in words {
                    let index_text = word.split('/').next().unwrap_or("");
                    let i: i64 = index_text.parse().map_err(|_| {
                        let digits = index_text.trim_start_matches(['-', '+']);
                        if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()) {
                            err(
                                line,
                                format!(
                                    "vertex index `{}` ({} digits) is far out of range",
                                    shown(index_text),
                                    digits.len()
                                ),
                            )
                        } else {
                            err(line, format!("`{}` is not a vertex index", shown(word)))
                        }
                    })?;
                    let defined = mesh.positions.len();
                    let index = if i > 0 {
                        let i = (i - 1) as usize;
                        if i >= max_index.0 {
                            max_index = (i + 1, line);
                        }
                        i
                    } else if i < 0 && i.unsigned_abs() as usize <= defined {
                        defined - i.unsigned_abs() as usize
                    } else {
                        return Err(err(
                            line,
                            format!(
                                "vertex index {i} is out of range: {defined} vertices are \
                                 defined by this line (indices start at 1; negative ones count \
                                 back from the last)"
                            ),
                        ));
                    };
                    corners.push(u32::try_from(index).map_err(|_| {
                        err(line, format!("vertex index {i} does not fit 32 bits"))
                    })?);
                }
                if corners.len() < 3 {
                    return Err(err(
                        line,
                        format!("a face needs at least 3 corners, found {}", corners.len()),
                    ));
                }
                let group = match current_group {
                    Some(g) => g,
                    None => {
                        let g = intern(&mut mesh.groups, &mut group_index, "");
                        current_group = Some(g);
                        g
                    }
                };
                for k in 1..corners.len() - 1 {
                    mesh.triangles
                        .push([corners[0], corners[k], corners[k + 1]]);
                    mesh.triangle_group.push(group);
                }
            }
            "g" | "o" => {
                let name = content[keyword.len()..].trim();
                current_group = Some(intern(&mut mesh.groups, &mut group_index, name));
            }
            _ => {}
        }
    }

    if max_index.0 > mesh.positions.len() {
        return Err(err(
            max_index.1,
            format!(
                "vertex index {} is out of range: the file has {} vertices",
                max_index.0,
                mesh.positions.len()
            ),
        ));
    }
    if !any_obj_line {
        if let Some((line, word)) = first_word {
            return Err(err(
                line,
                format!(
                    "not OBJ text: no line starts with an OBJ keyword (v, f, g, o, vt, vn, \
                     ...); this one starts with `{word}`"
                ),
            ));
        }
    }
    if mesh.triangles.is_empty() {
        return Err(MeshError::NoTriangles {
            file: file.to_string(),
            vertices: mesh.positions.len(),
        });
    }
    Ok(mesh)
}

/// The index of `name` in `names`, appending it when new; `index` maps every name in `names`
/// to its position.
fn intern(names: &mut Vec<String>, index: &mut HashMap<String, u32>, name: &str) -> u32 {
    if let Some(&i) = index.get(name) {
        return i;
    }
    let i = names.len() as u32;
    names.push(name.to_string());
    index.insert(name.to_string(), i);
    i
}

/// The keywords of OBJ geometry and material files: a text file none of whose lines starts with
/// one is not an OBJ file.
const OBJ_KEYWORDS: &[&str] = &[
    "v", "vt", "vn", "vp", "f", "l", "p", "g", "o", "s", "mtllib", "usemtl", "cstype", "deg",
    "curv", "surf",
];

/// What a file that is certainly not OBJ text looks like, and the line where that shows: a
/// glTF or FBX character ([`crate::input::foreign`]), another known binary format by its first
/// bytes, other binary data by a NUL or control byte, a BVH by its first word, JSON by its
/// first character. The message says so, in one phrase; `None` for anything that may be OBJ.
///
/// A byte that is not UTF-8 alone is not taken for binary data: a Latin-1 comment (`# Créé
/// par ...`) is still text, and the reader reads it with U+FFFD in its place.
fn not_obj(text: &str) -> Option<(usize, String)> {
    if let Some(what) = crate::input::foreign(Path::new(""), text.as_bytes()) {
        return Some((1, format!("this is {what}")));
    }
    let not_obj =
        |what: &str| format!("this is {what}, not OBJ text; a mesh must be a Wavefront .obj file");
    // The text went through `from_utf8_lossy`, so a byte that is not UTF-8 (PNG's 0x89) reads
    // as U+FFFD.
    let magic: &[(&str, &str)] = &[
        ("\u{FFFD}PNG\r\n", "a PNG image"),
        ("GIF8", "a GIF image"),
        ("\u{FFFD}\u{FFFD}\u{FFFD}", "binary data"),
        ("PK\u{3}\u{4}", "a zip archive"),
        ("\u{1f}\u{FFFD}", "gzip-compressed data (unpack it first)"),
    ];
    for (start, what) in magic {
        if text.starts_with(start) {
            return Some((1, not_obj(what)));
        }
    }
    // Binary data: a NUL or a control character other than white space in the first 4 KiB.
    let head: String = text.chars().take(4096).collect();
    if let Some((at, c)) = head.char_indices().find(|&(_, c)| binary_char(c)) {
        let line = head[..at].matches('\n').count() + 1;
        return Some((
            line,
            not_obj(&format!("binary data (byte 0x{:02X})", c as u32)),
        ));
    }
    let trimmed = text.trim_start_matches(|c: char| c.is_whitespace() || c == '\u{feff}');
    let line = text[..text.len() - trimmed.len()].matches('\n').count() + 1;
    let first_word = trimmed.split_ascii_whitespace().next().unwrap_or("");
    if first_word.eq_ignore_ascii_case("HIERARCHY") {
        return Some((
            line,
            not_obj("a BVH motion capture file (give it as the clip)"),
        ));
    }
    if trimmed.starts_with('{') || trimmed.starts_with('[') {
        return Some((line, not_obj("JSON")));
    }
    None
}

/// A NUL or a control character other than white space: what [`not_obj`] takes for a sign of
/// binary data.
fn binary_char(c: char) -> bool {
    c.is_control() && !matches!(c, '\t' | '\n' | '\r' | '\u{c}' | '\u{1a}')
}

/// A group name as [`to_obj_text`] writes it. A name can hold a control character (from an
/// OBJ that had one after its first 4 KiB, or a BVH joint's name), but written early in a file
/// it would make the file read as binary data: such characters are written as U+FFFD, the
/// character that stands for one that could not be kept. Found by the `obj` fuzzer.
fn written_name(name: &str) -> std::borrow::Cow<'_, str> {
    if name.chars().any(binary_char) {
        name.chars()
            .map(|c| if binary_char(c) { '\u{FFFD}' } else { c })
            .collect::<String>()
            .into()
    } else {
        name.into()
    }
}

/// A token shortened for an error message.
fn shown(token: &str) -> String {
    crate::input::shown(token)
}

crate::testing_pub! {
/// OBJ text for `mesh` with `positions` in place of its own (same count and order), and, when
/// given, one normal per triangle written as `vn` and referenced as `f a//n b//n c//n`. Groups
/// are written as `g` lines wherever the group changes. Numbers are written in Rust's shortest
/// round-trip form, so reading the file back gives the same `f32`s.
fn to_obj_text(mesh: &Mesh, positions: &[Vec3], face_normals: Option<&[Vec3]>) -> String {
    let mut out = String::with_capacity(positions.len() * 40 + mesh.triangles.len() * 60);
    out.push_str("# written by vkskin\n");
    for p in positions {
        let _ = writeln!(out, "v {} {} {}", p.x, p.y, p.z);
    }
    if let Some(normals) = face_normals {
        for n in normals {
            let _ = writeln!(out, "vn {} {} {}", n.x, n.y, n.z);
        }
    }
    let mut group: Option<u32> = None;
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let g = mesh.triangle_group.get(t).copied();
        if g != group {
            if let Some(name) = g.and_then(|g| mesh.groups.get(g as usize)) {
                if !name.is_empty() {
                    let _ = writeln!(out, "g {}", written_name(name));
                }
            }
            group = g;
        }
        let [a, b, c] = tri.map(|i| i + 1);
        match face_normals {
            Some(_) => {
                let n = t + 1;
                let _ = writeln!(out, "f {a}//{n} {b}//{n} {c}//{n}");
            }
            None => {
                let _ = writeln!(out, "f {a} {b} {c}");
            }
        }
    }
    out
}
}

/// Writes `to_obj_text` to `path`, atomically: to a temporary file beside it, renamed into
/// place once complete ([`crate::output::AtomicFile`]), so that a full disk or Ctrl-C leaves an
/// older file whole.
pub fn save(
    path: &Path,
    mesh: &Mesh,
    positions: &[Vec3],
    face_normals: Option<&[Vec3]>,
) -> Result<()> {
    let text = to_obj_text(mesh, positions, face_normals);
    crate::output::AtomicFile::write_file(path, text.as_bytes()).map_err(|e| MeshError::Io {
        file: e.file,
        source: std::io::Error::other(e.message),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn too_many_vertices_is_an_error() {
        let e = parse_with_limit("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "t.obj", 2).unwrap_err();
        assert!(
            matches!(e, MeshError::TooManyVertices { count: 3, .. }),
            "{e}"
        );
    }
}
