//! A MakeHuman rig (`.mhskel`) over its base mesh (`base.obj`).
//!
//! A `.mhskel` is JSON: `joints` names groups of base-mesh vertices (0-based indices), and each
//! bone of `bones` has a `head` and a `tail` (names of such groups: the point is the mean of the
//! group's vertices) and a `parent`. So the rig fits any body MakeHuman makes from the same base
//! mesh: the bones follow the vertices. The bone's head is the joint.
//!
//! The weights come from the rig's `weights_file` (a `.mhw` beside it). A rig without one (the
//! CMU-named `cmu_mb.mhskel`) is a *reference* rig: each bone names the bones of MakeHuman's
//! default rig (`default.mhskel` beside it) whose weights it takes (`weights_reference`, else
//! `reference`), and the default rig's `weights_file` holds them. A default bone that no bone
//! names (the face's) gives its weight to the bone that took its nearest named ancestor, so no
//! vertex of the face is left without a joint.
//!
//! The hm08 base mesh carries helper geometry (tights, skirt, hair, and 125 `joint-*` cubes)
//! that is not skin: its `helper-*` and `joint-*` groups are hidden.
#![forbid(unsafe_code)]

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::Vec3;
use serde_json::Value;

use super::{bvh_skeleton, BindJoint, Character, CharacterError};
use crate::input::{shown, shown_path};
use crate::mesh::blend8::Influences8;
use crate::mesh::{obj, VertexWeights};

/// The groups of MakeHuman's base mesh that are not skin, hidden on load.
pub(crate) const HELPER_GROUPS: [&str; 2] = ["helper-*", "joint-*"];

/// The most bones a rig may have (MakeHuman's default has 163).
pub(crate) const MAX_BONES: usize = 10_000;

/// One bone as the file gives it.
struct BoneEntry {
    name: String,
    head: String,
    tail: String,
    parent: Option<String>,
    /// The default-rig bones this bone takes its weights from (a reference rig's).
    weights_from: Vec<String>,
}

/// A parsed `.mhskel`.
struct Rig {
    joints: HashMap<String, Vec<u64>>,
    bones: Vec<BoneEntry>,
    weights_file: Option<String>,
}

fn read_json(path: &Path) -> Result<Value, CharacterError> {
    let file = shown_path(path);
    let text = crate::input::read_text(path, crate::input::TextKind::Json)?;
    let text = text.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&text);
    serde_json::from_slice(text).map_err(|e| {
        CharacterError::invalid(
            &format!("{file}:{}:{}", e.line(), e.column()),
            format!("not JSON: {e}"),
        )
    })
}

fn parse_rig(value: &Value, file: &str) -> Result<Rig, CharacterError> {
    let bad = |message: String| CharacterError::invalid(file, message);
    let object = value
        .as_object()
        .ok_or_else(|| bad("not a MakeHuman rig: expected a JSON object".into()))?;
    let joints_v = object
        .get("joints")
        .and_then(Value::as_object)
        .ok_or_else(|| bad("not a MakeHuman rig: no \"joints\" object".into()))?;
    let bones_v = object
        .get("bones")
        .and_then(Value::as_object)
        .ok_or_else(|| bad("not a MakeHuman rig: no \"bones\" object".into()))?;
    if bones_v.is_empty() {
        return Err(bad("the rig has no bones".into()));
    }
    if bones_v.len() > MAX_BONES {
        return Err(bad(format!(
            "{} bones, more than the {MAX_BONES} vkskin reads",
            bones_v.len()
        )));
    }
    let mut joints = HashMap::new();
    for (name, list) in joints_v {
        let list = list.as_array().ok_or_else(|| {
            bad(format!(
                "joint \"{}\" is not a list of vertex indices",
                shown(name)
            ))
        })?;
        let mut indices = Vec::with_capacity(list.len());
        for v in list {
            indices.push(v.as_u64().ok_or_else(|| {
                bad(format!(
                    "joint \"{}\" lists {}, not a vertex index",
                    shown(name),
                    shown(&v.to_string())
                ))
            })?);
        }
        if indices.is_empty() {
            return Err(bad(format!("joint \"{}\" lists no vertex", shown(name))));
        }
        joints.insert(name.clone(), indices);
    }
    let names = |v: Option<&Value>| -> Vec<String> {
        v.and_then(Value::as_array)
            .map(|a| {
                a.iter()
                    .filter_map(|s| s.as_str().map(str::to_string))
                    .collect()
            })
            .unwrap_or_default()
    };
    let mut bones = Vec::with_capacity(bones_v.len());
    for (name, b) in bones_v {
        let field = |key: &str| -> Result<String, CharacterError> {
            b.get(key)
                .and_then(Value::as_str)
                .map(str::to_string)
                .ok_or_else(|| bad(format!("bone \"{}\" has no \"{key}\" joint", shown(name))))
        };
        let parent = match b.get("parent") {
            None | Some(Value::Null) => None,
            Some(Value::String(p)) => Some(p.clone()),
            Some(other) => {
                return Err(bad(format!(
                    "bone \"{}\": parent {} is not a bone name",
                    shown(name),
                    shown(&other.to_string())
                )))
            }
        };
        let mut weights_from = names(b.get("weights_reference"));
        if weights_from.is_empty() {
            weights_from = names(b.get("reference"));
        }
        bones.push(BoneEntry {
            name: name.clone(),
            head: field("head")?,
            tail: field("tail")?,
            parent,
            weights_from,
        });
    }
    Ok(Rig {
        joints,
        bones,
        weights_file: object
            .get("weights_file")
            .and_then(Value::as_str)
            .map(str::to_string),
    })
}

/// Bone indices parents first (each parent before its children, roots in file order); an
/// unknown parent or a cycle is an error.
fn parents_first(bones: &[BoneEntry], file: &str) -> Result<Vec<usize>, CharacterError> {
    let index: HashMap<&str, usize> = bones
        .iter()
        .enumerate()
        .map(|(i, b)| (b.name.as_str(), i))
        .collect();
    let mut parent = Vec::with_capacity(bones.len());
    for b in bones {
        parent.push(match &b.parent {
            None => None,
            Some(p) => Some(*index.get(p.as_str()).ok_or_else(|| {
                CharacterError::invalid(
                    file,
                    format!(
                        "bone \"{}\" has the parent \"{}\", which is no bone of the rig",
                        shown(&b.name),
                        shown(p)
                    ),
                )
            })?),
        });
    }
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); bones.len()];
    let mut roots = Vec::new();
    for (i, p) in parent.iter().enumerate() {
        match p {
            Some(p) => children[*p].push(i),
            None => roots.push(i),
        }
    }
    let mut order = Vec::with_capacity(bones.len());
    let mut stack: Vec<usize> = roots.into_iter().rev().collect();
    while let Some(i) = stack.pop() {
        order.push(i);
        stack.extend(children[i].iter().rev());
    }
    if order.len() != bones.len() {
        // A bone not reached hangs from a loop, or is in one: walk up its parents until a bone
        // repeats; that bone is in the loop (one hanging below it is not named).
        let mut reached = vec![false; bones.len()];
        for &i in &order {
            reached[i] = true;
        }
        let mut at = (0..bones.len()).find(|&i| !reached[i]).unwrap_or(0);
        let mut seen = vec![false; bones.len()];
        while !seen[at] {
            seen[at] = true;
            match parent[at] {
                Some(p) => at = p,
                None => break,
            }
        }
        let stuck = shown(&bones[at].name);
        return Err(CharacterError::invalid(
            file,
            format!("the bones' parents form a loop (bone \"{stuck}\" is its own ancestor)"),
        ));
    }
    Ok(order)
}

/// The mean of a joint group's vertices.
fn joint_point(
    rig: &Rig,
    name: &str,
    positions: &[Vec3],
    file: &str,
    mesh_file: &str,
) -> Result<Vec3, CharacterError> {
    let list = rig.joints.get(name).ok_or_else(|| {
        CharacterError::invalid(
            file,
            format!(
                "joint \"{}\" is named by a bone but not listed",
                shown(name)
            ),
        )
    })?;
    let mut sum = glam::DVec3::ZERO;
    for &v in list {
        let p = positions.get(v as usize).ok_or_else(|| {
            CharacterError::invalid(
                file,
                format!(
                    "joint \"{}\" lists vertex {v}, but {mesh_file} has {} vertices (is it \
                     the rig of another base mesh?)",
                    shown(name),
                    positions.len()
                ),
            )
        })?;
        sum += p.as_dvec3();
    }
    Ok((sum / list.len() as f64).as_vec3())
}

/// Reads the rig at `path` over `mesh` (`None`: `base.obj` beside it), with its weights.
pub fn load(path: &Path, mesh: Option<&Path>) -> Result<Character, CharacterError> {
    let file = shown_path(path);
    let dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let rig = parse_rig(&read_json(path)?, &file)?;
    let mesh_path: PathBuf = mesh.map_or_else(|| dir.join("base.obj"), Path::to_path_buf);
    if mesh.is_none() && !mesh_path.exists() {
        return Err(CharacterError::NoBaseMesh {
            file,
            mesh: shown_path(&mesh_path),
        });
    }
    let mesh_file = shown_path(&mesh_path);
    let mut body = obj::load(&mesh_path)?;
    let order = parents_first(&rig.bones, &file)?;
    let mut slot = vec![0usize; rig.bones.len()];
    for (k, &i) in order.iter().enumerate() {
        slot[i] = k;
    }
    let mut joints = Vec::with_capacity(order.len());
    let mut tips = Vec::new();
    let mut has_child = vec![false; order.len()];
    for &i in &order {
        let b = &rig.bones[i];
        let parent = b.parent.as_ref().and_then(|p| {
            rig.bones
                .iter()
                .position(|o| &o.name == p)
                .map(|pi| slot[pi])
        });
        if let Some(p) = parent {
            has_child[p] = true;
        }
        joints.push(BindJoint {
            name: b.name.clone(),
            parent,
            position: joint_point(&rig, &b.head, &body.positions, &file, &mesh_file)?,
        });
    }
    for (k, &i) in order.iter().enumerate() {
        if !has_child[k] {
            let tail = joint_point(&rig, &rig.bones[i].tail, &body.positions, &file, &mesh_file)?;
            tips.push((k, tail));
        }
    }
    let skeleton = bvh_skeleton(&joints, &tips);

    let mut warnings = Vec::new();
    let (weights, eight) = weights(&rig, &dir, &file, &skeleton, &body, &mut warnings)?;
    let hidden_before = body.triangles.len();
    let patterns: Vec<String> = HELPER_GROUPS.iter().map(|s| s.to_string()).collect();
    obj::hide(&mut body, &patterns);
    let mut notes = Vec::new();
    if body.triangles.len() < hidden_before {
        notes.push(format!(
            "{mesh_file}: {} of its {hidden_before} triangles are MakeHuman helper geometry \
             (groups {}), hidden",
            hidden_before - body.triangles.len(),
            HELPER_GROUPS.join(", ")
        ));
    }
    if body.triangles.is_empty() {
        return Err(CharacterError::invalid(
            &mesh_file,
            "every triangle is MakeHuman helper geometry: nothing left to draw",
        ));
    }
    Ok(Character {
        name: file,
        skeleton,
        mesh: body,
        weights,
        eight,
        warnings,
        notes,
    })
}

/// A file the rig names (`weights_file`), which must lie beside it: a plain relative name, no
/// `..`, no absolute path (a rig from the internet must not make vkskin read
/// `/home/you/.ssh/...` as a weight file).
fn beside<'a>(name: &'a str, file: &str) -> Result<&'a Path, CharacterError> {
    let path = Path::new(name);
    if name.is_empty()
        || !path
            .components()
            .all(|c| matches!(c, std::path::Component::Normal(_)))
    {
        return Err(CharacterError::invalid(
            file,
            format!(
                "weights_file \"{}\" is not a file beside the rig (a name, with no .. and no \
                 absolute path)",
                shown(name)
            ),
        ));
    }
    Ok(path)
}

/// Every vertex's four strongest weights, from the rig's weight file or, for a reference rig,
/// from the default rig's.
fn weights(
    rig: &Rig,
    dir: &Path,
    file: &str,
    skeleton: &crate::anim::Skeleton,
    body: &crate::mesh::Mesh,
    warnings: &mut Vec<String>,
) -> Result<(Vec<VertexWeights>, Option<Vec<Influences8>>), CharacterError> {
    let n = body.positions.len();
    // bone name in the weight file -> joint of this skeleton.
    let mut take: HashMap<String, u32> = HashMap::new();
    let weights_path;
    match &rig.weights_file {
        Some(w) => {
            weights_path = dir.join(beside(w, file)?);
            for (j, joint) in skeleton.joints.iter().enumerate() {
                take.insert(joint.name.clone(), j as u32);
            }
        }
        None => {
            // A reference rig: the default rig beside it says which weight file, and whose
            // parent each of its bones is (for the bones no bone of this rig names).
            let default_path = dir.join("default.mhskel");
            let default = read_json(&default_path)
                .and_then(|v| parse_rig(&v, &shown_path(&default_path)))
                .map_err(|e| {
                    CharacterError::invalid(
                        file,
                        format!(
                            "has no weights_file, and its reference rig could not be read: {e}"
                        ),
                    )
                })?;
            let Some(w) = &default.weights_file else {
                return Err(CharacterError::invalid(
                    file,
                    format!("has no weights_file, nor has {}", shown_path(&default_path)),
                ));
            };
            weights_path = dir.join(beside(w, &shown_path(&default_path))?);
            for (j, joint) in skeleton.joints.iter().enumerate() {
                if let Some(b) = rig.bones.iter().find(|b| b.name == joint.name) {
                    for r in &b.weights_from {
                        take.entry(r.clone()).or_insert(j as u32);
                    }
                }
            }
            let parent_of: HashMap<&str, Option<&str>> = default
                .bones
                .iter()
                .map(|b| (b.name.as_str(), b.parent.as_deref()))
                .collect();
            for b in &default.bones {
                let mut at = b.parent.as_deref();
                let mut steps = 0;
                while let Some(p) = at {
                    if take.contains_key(b.name.as_str()) || steps > default.bones.len() {
                        break;
                    }
                    if let Some(&j) = take.get(p) {
                        take.insert(b.name.clone(), j);
                        break;
                    }
                    at = parent_of.get(p).copied().flatten();
                    steps += 1;
                }
            }
        }
    }
    if !weights_path.exists() {
        return Err(CharacterError::invalid(
            file,
            format!("its weight file {} is not there", shown_path(&weights_path)),
        ));
    }
    let wf = crate::mesh::bind::load_mhw(&weights_path)?;
    let wfile = shown_path(&weights_path);
    let mut influences: Vec<Vec<(u32, f32)>> = vec![Vec::new(); n];
    let mut names: Vec<&String> = wf.weights.keys().collect();
    names.sort();
    for bone in names {
        let Some(&j) = take.get(bone) else { continue };
        for &(v, w) in &wf.weights[bone] {
            if v as usize >= n {
                return Err(CharacterError::invalid(
                    &wfile,
                    format!(
                        "bone \"{}\" weights vertex {v}, but the mesh has {n} vertices",
                        shown(bone)
                    ),
                ));
            }
            if !w.is_finite() || w < 0.0 {
                return Err(CharacterError::invalid(
                    &wfile,
                    format!(
                        "bone \"{}\" gives vertex {v} the weight {w}; weights must be finite \
                         and not negative",
                        shown(bone)
                    ),
                ));
            }
            influences[v as usize].push((j, w));
        }
    }
    // A vertex the file does not weight is bound rigidly to the nearest bone.
    let rest = skeleton.rest_world();
    let segs = crate::mesh::bind::segments(skeleton, &rest);
    let mut unweighted = 0;
    let out: Vec<VertexWeights> = influences
        .iter()
        .enumerate()
        .map(|(v, list)| {
            VertexWeights::from_influences(list).unwrap_or_else(|| {
                unweighted += 1;
                VertexWeights::rigid(
                    segs[crate::mesh::bind::nearest_segment(&segs, body.positions[v]).0].joint,
                )
            })
        })
        .collect();
    if unweighted > 0 {
        warnings.push(format!(
            "{wfile}: {unweighted} of the mesh's {n} vertices have no weight on any bone of \
             {file}; they follow the nearest bone"
        ));
    }
    // hm08's weights give a vertex up to 12 influences: the eight strongest go beside the four
    // for the compute path (None when no vertex has a fifth).
    let eight = crate::mesh::bind::eight_influences(&influences, &out);
    Ok((out, eight))
}
