//! Wavefront OBJ → positions + triangles (+ the group of every triangle), and back.
//!
//! Vertices stay **in the file's `v` order**: a binding or a weight file refers to those indices.
//! `tobj` renumbers vertices per object in first-use order and drops unused ones, and its errors
//! carry no line, so this small reader does the parsing itself: `v`, `f` (any of `i`, `i/t`,
//! `i//n`, `i/t/n`, negative indices counted back from the last `v`), `g` and `o`. Polygons are
//! triangulated as a fan from their first corner (`a b c d` → `a b c`, `a c d`), as tobj does.
//! Everything else (`vt`, `vn`, `usemtl`, `s`, `l`, `p`, ...) is skipped.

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
    let mut mesh = Mesh::default();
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
                            format!("`{word}` is not a number (coordinate {})", axis + 1),
                        )
                    })?;
                    if !value.is_finite() {
                        return Err(err(
                            line,
                            format!("coordinate {} is `{word}`, not a finite number", axis + 1),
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
                    let i: i64 = index_text
                        .parse()
                        .map_err(|_| err(line, format!("`{word}` is not a vertex index")))?;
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
                        let g = intern(&mut mesh.groups, "");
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
                current_group = Some(intern(&mut mesh.groups, name));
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
    if mesh.triangles.is_empty() {
        return Err(MeshError::NoTriangles {
            file: file.to_string(),
            vertices: mesh.positions.len(),
        });
    }
    Ok(mesh)
}

/// The index of `name` in `names`, appending it when new.
fn intern(names: &mut Vec<String>, name: &str) -> u32 {
    let i = match names.iter().position(|n| n == name) {
        Some(i) => i,
        None => {
            names.push(name.to_string());
            names.len() - 1
        }
    };
    i as u32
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
                    let _ = writeln!(out, "g {name}");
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
