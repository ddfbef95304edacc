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

/// Reads an OBJ file.
pub fn load(path: &Path) -> Result<Mesh> {
    let file = path.display().to_string();
    let text = crate::input::read(path).map_err(MeshError::Input)?;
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
    if let Some((line, what)) = not_obj(text) {
        return Err(err(
            line,
            format!("this is {what}, not OBJ text; a mesh must be a Wavefront .obj file"),
        ));
    }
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
/// known binary format by its first bytes, other binary data by a NUL or control byte, a BVH
/// by its first word, JSON by its first character. `None` for anything that may be OBJ.
fn not_obj(text: &str) -> Option<(usize, String)> {
    // The text went through `from_utf8_lossy`, so a byte that is not UTF-8 (PNG's 0x89) reads
    // as U+FFFD.
    let magic: &[(&str, &str)] = &[
        ("\u{FFFD}PNG\r\n", "a PNG image"),
        ("glTF", "a glTF binary (.glb)"),
        ("Kaydara FBX Binary", "an FBX binary"),
        ("GIF8", "a GIF image"),
        ("\u{FFFD}\u{FFFD}\u{FFFD}", "binary data"),
        ("PK\u{3}\u{4}", "a zip archive"),
        ("\u{1f}\u{FFFD}", "gzip-compressed data (unpack it first)"),
    ];
    for (start, what) in magic {
        if text.starts_with(start) {
            return Some((1, what.to_string()));
        }
    }
    // Binary data: a NUL or a control character other than white space in the first 4 KiB.
    let head: String = text.chars().take(4096).collect();
    if let Some((at, c)) = head.char_indices().find(|&(_, c)| binary_char(c)) {
        let line = head[..at].matches('\n').count() + 1;
        return Some((line, format!("binary data (byte 0x{:02X})", c as u32)));
    }
    let trimmed = text.trim_start_matches(|c: char| c.is_whitespace() || c == '\u{feff}');
    let line = text[..text.len() - trimmed.len()].matches('\n').count() + 1;
    let first_word = trimmed.split_ascii_whitespace().next().unwrap_or("");
    if first_word.eq_ignore_ascii_case("HIERARCHY") {
        return Some((
            line,
            "a BVH motion capture file (give it as the clip)".into(),
        ));
    }
    if trimmed.starts_with('{') || trimmed.starts_with('[') {
        return Some((line, "JSON".into()));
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

/// OBJ text for `mesh` with `positions` in place of its own (same count and order), and, when
/// given, one normal per triangle written as `vn` and referenced as `f a//n b//n c//n`. Groups
/// are written as `g` lines wherever the group changes. Numbers are written in Rust's shortest
/// round-trip form, so reading the file back gives the same `f32`s.
pub fn to_obj_text(mesh: &Mesh, positions: &[Vec3], face_normals: Option<&[Vec3]>) -> String {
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

/// Writes [`to_obj_text`] to `path`, atomically: to a temporary file beside it, renamed into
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
