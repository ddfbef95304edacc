//! A skinned glTF 2.0 character (`.glb`, or `.gltf` with its buffers beside it).
//!
//! What is read, in the order [`parse`] reads it:
//!
//! 1. **The container.** A `.glb` is a 12-byte header and chunks (JSON, then an optional
//!    binary `BIN` chunk); a `.gltf` is the JSON alone, its buffers in `.bin` files beside it
//!    or inline as `data:` base64 URIs. The container is split here, not by the `gltf` crate:
//!    its GLB reader subtracts the header size from the header's length field without a check
//!    (a panic in a debug build for a 5-byte lie), and splitting it ourselves lets the BIN chunk
//!    stay a slice of the bytes already read instead of a copy.
//! 2. **The JSON**, deserialised into the `gltf` crate's typed document (`gltf::json::Root`).
//!    The crate's own `validate()` is *not* run: it indexes `accessors[POSITION]` before it has
//!    checked that the index exists (a panic on hostile input), and it rejects a whole file for
//!    a fault in a part vkskin never reads (a texture sampler, say). Instead every object this
//!    loader touches is checked where it is used, every index through `get`, and the error names
//!    that object the way the glTF validator does (`meshes[0].primitives[1]: ...`).
//! 3. **The node tree** (children lists): one parent per node and no cycle, checked, since the
//!    crate lets both through.
//! 4. **The skinned node**: the first node with a mesh and a skin, or the one named.
//! 5. **The skin**: its joints, their inverse bind matrices (IBMs) and their hierarchy.
//! 6. **The mesh**: every triangle primitive of the node's mesh, merged into one.
//!
//! ## From a glTF skin to a BVH-form skeleton
//!
//! glTF skins a vertex as `Σ wᵢ · jointWorld[jᵢ] · IBM[jᵢ] · v`, with `v` in the mesh's own
//! space. The inverse of an IBM, `B_j = IBM_j⁻¹`, is joint `j`'s frame in mesh space at the
//! moment the mesh was bound (the bind pose): that is where the skeleton is taken from, not from
//! the nodes, whose transforms in the file are only *a* pose (often the bind pose, sometimes
//! not). The mesh space itself is not the scene's: an exporter may put the armature under an
//! `Armature` node with a rotation and a 0.01 scale (Blender's centimetre rigs). One matrix
//! brings the mesh space into the scene's world frame:
//!
//! ```text
//! A = jointWorld_rest(r) · IBM_r          r: the root-most joint
//! joint position p_j = translation of A · B_j,   vertex = A · v
//! ```
//!
//! When the file's node pose is the bind pose, `jointWorld_rest(j) · IBM_j` is the same `A`
//! for every joint, and the character comes out exactly where a glTF viewer draws it. Joint
//! orientations are then dropped (BVH form, see the module above): the skin does not depend on
//! them.
//!
//! The mesh node's own transform is ignored, as the glTF specification says for a skinned mesh:
//! only the joints place it.
//!
//! ## Choices made here
//!
//! - **Several roots** stay several roots: [`crate::anim::Skeleton`] allows them, and a skin
//!   whose joints hang from two unrelated nodes (a body and a separate prop bone) is read as it
//!   is. No synthetic root is added.
//! - **Joint order**: parents first, depth first (each joint's children in `skin.joints`
//!   order), so that a BVH written from it nests as the glTF hierarchy does; the `JOINTS_n`
//!   indices are remapped to that order.
//! - **End sites**: a leaf joint with a parent gets a tip along the parent → joint direction,
//!   as far as the vertices it carries reach (the head's tip at the top of the head: the Godot
//!   man's head joint sits at the base of the skull, 3 cm above the neck's), and at least half
//!   its parent bone's length (a leaf at its parent's position, and a lone root, get none).
//!   glTF has no end sites; the tip draws the last bone of a chain (a mannequin made from a
//!   retargeted BVH has a head because of it).
//! - **Primitive modes**: `TRIANGLES` is read; any other mode (points, lines, strips, fans) is
//!   skipped with one warning; a mesh left with no triangle primitive is an error.
//! - **Weights**: finite and non-negative or an error; renormalised to sum to 1; up to four
//!   strongest kept from all `JOINTS_n`/`WEIGHTS_n` sets (one warning when some are dropped),
//!   and beside them the eight strongest when some vertex has more than four, for the compute
//!   path (`Character::eight`);
//!   integer weights are read as normalized whatever their `normalized` flag says (they are
//!   renormalised anyway). A joint index past the skin is an error where its weight is above 0,
//!   and ignored where the weight is 0 (exporters pad unused slots).
//! - **Joint names** are the nodes' names; an unnamed joint is `node<index>`, a name used twice
//!   gets `.node<index>` added the second time (clips and retargeting find joints by name), and
//!   control characters become `_` (a name must not break a BVH line or drive a terminal).
//! - **Primitives** are merged in order; primitives that share their vertex accessors (one
//!   vertex array, an index list per material) share their vertices, read once. Each primitive
//!   is a group of the [`Mesh`], named `meshes[m].primitives[p]`.
//! - **Sparse accessors** are read (a base of zeros or of the buffer view, then the listed
//!   elements replaced).
//! - **External buffers**: a relative path below the `.gltf`'s folder (percent-escapes decoded),
//!   or a `data:` URI. An absolute path, a `..` component or another URI scheme is refused: a
//!   file from elsewhere must not be read into a mesh (and, from there, into an output).
//! - **Required extensions**: `KHR_mesh_quantization` is read (integer positions); extensions
//!   of materials, textures and lights change nothing vkskin reads and are accepted; Draco,
//!   meshopt and any other are refused, named.
//!
//! - **Notes** (`Character::notes`): what was ignored (materials, textures, images,
//!   animations, cameras, morph targets) in one line, and the other skinned nodes not read.
//!   The animations are read by [`animation`] when the file is the clip as well as the
//!   character (`vkskin render C.glb`): a clip on this same BVH-form skeleton.
//!
//! No panic on hostile input: every count a file claims is checked against the bytes that are
//! really there before anything is allocated by it, and all the accessors read together may not
//! decode more than `READ_FACTOR` times the input's bytes (many accessors over the same bytes
//! would otherwise multiply a small file into gigabytes).
#![forbid(unsafe_code)]

#[path = "gltf_anim.rs"]
pub mod animation;

use std::borrow::Cow;
use std::cell::{Cell, OnceCell};
use std::path::{Component, Path};

use glam::{Mat4, Quat, Vec3};
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::mesh::{Mode, Semantic};
use gltf::json::validation::Checked;
use gltf::json::Root;

use super::{bvh_skeleton, BindJoint, Character, CharacterError};
use crate::input::shown;
use crate::mesh::blend8::Influences8;
use crate::mesh::{Mesh, VertexWeights};

/// What `read_mesh` gives: the merged mesh, its four influences a vertex, and the eight beside
/// them when some vertex has more than four.
type MeshAndWeights = (Mesh, Vec<VertexWeights>, Option<Vec<Influences8>>);

/// The most joints a skin may have: `JOINTS_n` holds `u16` indices at most, and the blended
/// vertex format stores `u16` joints ([`crate::mesh::BlendVertex`]).
pub const MAX_JOINTS: usize = 65_536;

/// Reads the skinned mesh of `node` (by name; `None`: the first node with a mesh and a skin).
/// The file is read through [`crate::input::read`] (size limit, folders and devices refused),
/// and so is each external buffer, looked for beside it.
pub fn load(path: &Path, node: Option<&str>) -> Result<Character, CharacterError> {
    let file = crate::input::shown_path(path);
    let bytes = crate::input::read(path)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    parse(&bytes, &file, Some(dir), node)
}

/// Reads a skinned glTF character from `bytes` (a GLB or glTF JSON). `file` names it in
/// messages; `dir` is where a `.gltf`'s external buffers are (`None`: an external buffer is an
/// error, only the GLB's own chunk and `data:` URIs are read).
pub fn parse(
    bytes: &[u8],
    file: &str,
    dir: Option<&Path>,
    node: Option<&str>,
) -> Result<Character, CharacterError> {
    let (root, blob) = read_root(bytes, file)?;
    with_doc(bytes, &root, blob, file, dir, |doc| doc.character(node))
}

/// Runs `f` on the document of `root` (deserialised from `bytes`, with the GLB's `blob`), its
/// buffers loaded on first use. [`parse`] and [`animation::parse`] share it.
fn with_doc<'a, R>(
    bytes: &'a [u8],
    root: &'a Root,
    blob: Option<&'a [u8]>,
    file: &'a str,
    dir: Option<&'a Path>,
    f: impl FnOnce(&Doc<'a>) -> Result<R, CharacterError>,
) -> Result<R, CharacterError> {
    let doc = Doc {
        file,
        root,
        blob,
        dir,
        buffers: (0..root.buffers.len()).map(|_| OnceCell::new()).collect(),
        file_bytes: bytes.len() as u64,
        loaded_bytes: Cell::new(0),
        read_bytes: Cell::new(0),
    };
    f(&doc)
}

/// The root `Root` of `bytes` (and its GLB blob), checked as [`parse`] checks it.
fn read_root<'a>(bytes: &'a [u8], file: &str) -> Result<(Root, Option<&'a [u8]>), CharacterError> {
    let fail = |message: String| CharacterError::invalid(file, message);
    let (json, blob) = split_container(bytes).map_err(fail)?;
    check_indices(json).map_err(fail)?;
    let root: Root = gltf::json::deserialize::from_slice(json).map_err(|e| {
        let part = if blob.is_some() {
            " (the GLB's JSON chunk)"
        } else {
            ""
        };
        fail(format!(
            "not glTF 2.0 JSON{part}: {}",
            serde_message(&e.to_string())
        ))
    })?;
    if !root.asset.version.starts_with("2.") {
        return Err(fail(format!(
            "asset.version is \"{}\"; vkskin reads glTF 2.0",
            shown(&root.asset.version)
        )));
    }
    check_extensions(&root).map_err(fail)?;
    Ok((root, blob))
}

/// The keys whose numbers are indices into another array of the document (and the arrays of
/// indices: `joints`, `children`, `nodes`).
const INDEX_KEYS: &[&str] = &[
    "node",
    "sampler",
    "input",
    "output",
    "mesh",
    "skin",
    "skeleton",
    "bufferView",
    "buffer",
    "indices",
    "material",
    "inverseBindMatrices",
    "scene",
    "camera",
    "source",
    "index",
    "POSITION",
    "NORMAL",
    "JOINTS_0",
    "JOINTS_1",
    "WEIGHTS_0",
    "WEIGHTS_1",
    "joints",
    "children",
    "nodes",
];

/// Refuses an index past 32 bits anywhere in the document, naming it by its JSON pointer. The
/// `gltf` crate reads every index as `value as u32`, so `"node": 4294967298` would quietly be
/// node 2 (seen: an animation channel moving the wrong joint with no error).
fn check_indices(json: &[u8]) -> Result<(), String> {
    // A number past u32 is a whole number of ten digits or more; most files have none, and a
    // scan of the bytes for one costs a few microseconds where a second parse of the JSON would
    // cost as much as the first (on the Godot man, 0.2 ms more: BENCHMARKS.md).
    if !has_long_integer(json) {
        return Ok(());
    }
    // A document that is not JSON is reported by the real parse, with its own message.
    let Ok(value) = serde_json::from_slice::<serde_json::Value>(json) else {
        return Ok(());
    };
    fn walk(v: &serde_json::Value, key: Option<&str>, path: &mut String) -> Result<(), String> {
        use serde_json::Value;
        let is_index = key.is_some_and(|k| INDEX_KEYS.contains(&k));
        match v {
            // (A negative or fractional one fails the real parse, with its own message.)
            Value::Number(n) if is_index && n.as_u64().is_some_and(|u| u > u32::MAX as u64) => {
                Err(format!("{path}: {n} is not an index (0 to {})", u32::MAX))
            }
            Value::Array(items) => {
                for (i, item) in items.iter().enumerate() {
                    let len = path.len();
                    path.push_str(&format!("/{i}"));
                    // The elements of an index array are indices; of any other, objects.
                    walk(item, if is_index { key } else { None }, path)?;
                    path.truncate(len);
                }
                Ok(())
            }
            Value::Object(map) => {
                for (k, item) in map {
                    let len = path.len();
                    path.push('/');
                    path.push_str(&crate::input::escaped(k));
                    walk(item, Some(k), path)?;
                    path.truncate(len);
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }
    walk(&value, None, &mut String::new())
}

/// Whether `json` holds a run of ten or more digits that is a whole number: not part of a
/// fraction or an exponent (`0.0000000001`, `1e1234567890`), not followed by one.
fn has_long_integer(json: &[u8]) -> bool {
    let mut i = 0;
    while i < json.len() {
        if !json[i].is_ascii_digit() {
            i += 1;
            continue;
        }
        let start = i;
        while i < json.len() && json[i].is_ascii_digit() {
            i += 1;
        }
        let before = start.checked_sub(1).map(|k| json[k]);
        let after = json.get(i).copied();
        let fraction = matches!(before, Some(b'.' | b'e' | b'E' | b'+'))
            || matches!(before, Some(b'-')) && start >= 2 && matches!(json[start - 2], b'e' | b'E');
        if i - start >= 10 && !fraction && !matches!(after, Some(b'.' | b'e' | b'E')) {
            return true;
        }
    }
    false
}

/// A JSON error as a message may show it: serde echoes the offending string (`invalid type:
/// string "...", expected u32`), which may hold a newline or an ESC, or be a megabyte long, so
/// it is escaped and, past 200 characters, cut in the middle (the end says where: `at line 1
/// column 30`).
fn serde_message(e: &str) -> String {
    let e = crate::input::escaped(e);
    let chars: Vec<char> = e.chars().collect();
    if chars.len() <= 200 {
        return e;
    }
    let head: String = chars[..140].iter().collect();
    let tail: String = chars[chars.len() - 50..].iter().collect();
    format!("{head} ... {tail}")
}

/// Splits a GLB into its JSON chunk and its BIN chunk; glTF JSON is returned whole, with no
/// blob. The error says what the bytes are not.
fn split_container(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), String> {
    if !bytes.starts_with(b"glTF") {
        // JSON may start with a UTF-8 byte order mark and white space.
        let text = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
        return match text.iter().find(|b| !b.is_ascii_whitespace()) {
            Some(b'{') => Ok((text, None)),
            _ => Err(
                "not a glTF file: neither a GLB (which starts with \"glTF\") nor glTF \
                      JSON (which starts with '{')"
                    .to_string(),
            ),
        };
    }
    let word = |at: usize| -> Option<u32> {
        let b = bytes.get(at..at + 4)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(format!(
            "GLB header cut short: {} bytes, a GLB header has 12",
            bytes.len()
        ));
    };
    if version != 2 {
        return Err(format!(
            "GLB version {version}; vkskin reads glTF 2.0 (GLB version 2)"
        ));
    }
    let length = length as usize;
    if length < 12 || length > bytes.len() {
        return Err(format!(
            "the GLB header gives a length of {length} bytes, but the file has {}",
            bytes.len()
        ));
    }
    let (mut json, mut bin) = (None, None);
    let mut at = 12;
    // Each chunk: length, type, data (the length checked against what is really there).
    while at + 8 <= length {
        let (Some(chunk_len), Some(kind)) = (word(at), word(at + 4)) else {
            break;
        };
        let start = at + 8;
        let end = start
            .checked_add(chunk_len as usize)
            .filter(|&e| e <= length)
            .ok_or_else(|| {
                format!(
                    "GLB chunk at byte {at} claims {chunk_len} bytes, past the end of the file \
                     ({length} bytes)"
                )
            })?;
        let data = &bytes[start..end];
        match kind {
            0x4E4F_534A if json.is_none() => json = Some(data), // "JSON"
            0x004E_4942 if json.is_some() && bin.is_none() => bin = Some(data), // "BIN\0"
            _ => {} // unknown chunks are skipped, as the specification says
        }
        // Chunks are padded to 4 bytes.
        at = end.div_ceil(4) * 4;
    }
    match json {
        Some(json) => Ok((json, Some(bin.unwrap_or(&[])))),
        None => Err("GLB without a JSON chunk".to_string()),
    }
}

/// Refuses an `extensionsRequired` entry that changes what vkskin reads and that it cannot
/// read, naming it.
fn check_extensions(root: &Root) -> Result<(), String> {
    for (i, ext) in root.extensions_required.iter().enumerate() {
        let why = match ext.as_str() {
            // Integer positions: read (the accessor reader converts every component type).
            "KHR_mesh_quantization" => continue,
            // Materials, textures, lights, variants: nothing vkskin reads.
            e if e.starts_with("KHR_materials_")
                || e.starts_with("KHR_texture_")
                || e == "KHR_lights_punctual"
                || e == "EXT_texture_webp"
                || e == "EXT_texture_avif" =>
            {
                continue
            }
            "KHR_draco_mesh_compression" => {
                "Draco-compressed meshes; export without Draco compression \
                 (Blender: glTF export > Data > Compression off)"
            }
            "EXT_meshopt_compression" | "KHR_meshopt_compression" => {
                "meshopt-compressed buffers; export without compression (gltfpack: without -c)"
            }
            _ => "an extension vkskin does not read",
        };
        return Err(format!(
            "extensionsRequired[{i}]: \"{}\" ({why}); vkskin cannot read this file",
            shown(ext)
        ));
    }
    Ok(())
}

/// What the animation reader needs of the skin the character was read from, in the
/// character's joint order (`joint_nodes[j]` is the node of `skeleton.joints[j]`).
struct Skin {
    joint_nodes: Vec<usize>,
    /// Each joint's inverse bind matrix.
    ibm: Vec<Mat4>,
    /// The mesh space into the scene's world frame (see the module's notes): the character's
    /// frame is `A` of the mesh space.
    a: Mat4,
    /// Every node's parent node.
    parent: Vec<Option<usize>>,
}

/// The document being read, with its buffers (loaded on first use: a `.gltf` whose texture
/// buffer is missing still loads when the mesh does not need it).
struct Doc<'a> {
    file: &'a str,
    root: &'a Root,
    /// The GLB's BIN chunk.
    blob: Option<&'a [u8]>,
    dir: Option<&'a Path>,
    buffers: Vec<OnceCell<Cow<'a, [u8]>>>,
    /// The size of the glTF file, the bound on what an accessor without a buffer view may
    /// claim (see [`Doc::components`]).
    file_bytes: u64,
    /// Bytes of external buffers and `data:` URIs loaded so far.
    loaded_bytes: Cell<u64>,
    /// Bytes of accessor elements read so far (see [`READ_FACTOR`]).
    read_bytes: Cell<u64>,
}

/// How many times over the input's bytes the accessors may read, in all. Each accessor is
/// checked against the bytes really there, but many accessors (or primitives) may point at the
/// same bytes: a 10 KiB JSON listing 1,000 primitives over one 10 MB vertex buffer would decode
/// 10 GB. A real file reads its bytes about once (primitives that share their vertex accessors
/// are read once, see `read_mesh`), so four times over, plus 1 MiB, refuses only such files.
pub(crate) const READ_FACTOR: u64 = 4;

/// An accessor's name in messages: `what (accessors[i])`.
fn acc_name(what: &str, i: usize) -> String {
    format!("{what} (accessors[{i}])")
}

fn type_name(t: Type) -> &'static str {
    match t {
        Type::Scalar => "SCALAR",
        Type::Vec2 => "VEC2",
        Type::Vec3 => "VEC3",
        Type::Vec4 => "VEC4",
        Type::Mat2 => "MAT2",
        Type::Mat3 => "MAT3",
        Type::Mat4 => "MAT4",
    }
}

fn type_components(t: Type) -> usize {
    match t {
        Type::Scalar => 1,
        Type::Vec2 => 2,
        Type::Vec3 => 3,
        Type::Vec4 | Type::Mat2 => 4,
        Type::Mat3 => 9,
        Type::Mat4 => 16,
    }
}

fn component_name(c: ComponentType) -> &'static str {
    match c {
        ComponentType::I8 => "BYTE",
        ComponentType::U8 => "UNSIGNED_BYTE",
        ComponentType::I16 => "SHORT",
        ComponentType::U16 => "UNSIGNED_SHORT",
        ComponentType::U32 => "UNSIGNED_INT",
        ComponentType::F32 => "FLOAT",
    }
}

fn component_size(c: ComponentType) -> usize {
    match c {
        ComponentType::I8 | ComponentType::U8 => 1,
        ComponentType::I16 | ComponentType::U16 => 2,
        ComponentType::U32 | ComponentType::F32 => 4,
    }
}

/// `A`, `A or B`, `A, B or C`.
fn alternatives(list: &[ComponentType]) -> String {
    let names: Vec<&str> = list.iter().map(|&c| component_name(c)).collect();
    match names.split_last() {
        Some((last, [])) => last.to_string(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    }
}

/// One component as `f32`: a float as it is, an integer normalized (`normalized`: to 0..=1 or
/// -1..=1, as glTF and Vulkan define it) or as its value.
#[inline(always)]
fn to_f32(c: ComponentType, normalized: bool, b: &[u8]) -> f32 {
    match (c, normalized) {
        (ComponentType::F32, _) => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        (ComponentType::U8, true) => b[0] as f32 / 255.0,
        (ComponentType::U8, false) => b[0] as f32,
        (ComponentType::I8, true) => (b[0] as i8 as f32 / 127.0).max(-1.0),
        (ComponentType::I8, false) => b[0] as i8 as f32,
        (ComponentType::U16, true) => u16::from_le_bytes([b[0], b[1]]) as f32 / 65535.0,
        (ComponentType::U16, false) => u16::from_le_bytes([b[0], b[1]]) as f32,
        (ComponentType::I16, true) => (i16::from_le_bytes([b[0], b[1]]) as f32 / 32767.0).max(-1.0),
        (ComponentType::I16, false) => i16::from_le_bytes([b[0], b[1]]) as f32,
        (ComponentType::U32, true) => {
            (u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64 / u32::MAX as f64) as f32
        }
        (ComponentType::U32, false) => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
    }
}

/// One unsigned integer component (the callers allow only unsigned types; any other is read
/// by its size, never out of its bytes).
#[inline(always)]
fn to_u32(c: ComponentType, _normalized: bool, b: &[u8]) -> u32 {
    match c {
        ComponentType::U8 | ComponentType::I8 => b[0] as u32,
        ComponentType::U16 | ComponentType::I16 => u16::from_le_bytes([b[0], b[1]]) as u32,
        ComponentType::U32 | ComponentType::F32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
    }
}

/// `Checked::map`, which the crate lacks.
trait MapValid<T> {
    fn map_valid<U>(self, f: impl FnOnce(T) -> U) -> Checked<U>;
}

impl<T> MapValid<T> for Checked<T> {
    fn map_valid<U>(self, f: impl FnOnce(T) -> U) -> Checked<U> {
        match self {
            Checked::Valid(t) => Checked::Valid(f(t)),
            Checked::Invalid => Checked::Invalid,
        }
    }
}

/// [`VertexWeights::from_influences`] for at most four influences, with its rules (a joint
/// listed twice added up; strongest first, ties to the lower joint; renormalised in `f64`;
/// unused slots weight 0 on the strongest joint), without its per-vertex allocation: this is
/// the common case, once per vertex, and the allocation was a third of the loading time of a
/// 100,000-vertex mesh. The caller has dropped weights that are not above 0.
fn four_or_fewer(influences: &[(u32, f32)]) -> Option<VertexWeights> {
    let mut list = [(0u32, 0.0f64); 4];
    let mut n = 0;
    for &(j, w) in influences.iter().take(4) {
        match list[..n].iter_mut().find(|(jj, _)| *jj == j) {
            Some(entry) => entry.1 += w as f64,
            None => {
                list[n] = (j, w as f64);
                n += 1;
            }
        }
    }
    VertexWeights::strongest_four(&mut list[..n])
}

/// The End Sites of the leaf joints (see the module's notes): along the parent → joint
/// direction, as far as the vertices whose strongest joint it is reach, at least half the
/// parent bone.
fn leaf_tips(
    joints: &[BindJoint],
    positions: &[Vec3],
    weights: &[VertexWeights],
) -> Vec<(usize, Vec3)> {
    let mut has_child = vec![false; joints.len()];
    for j in joints {
        if let Some(p) = j.parent {
            has_child[p] = true;
        }
    }
    let mut reach = vec![0.0f32; joints.len()];
    let dir: Vec<Option<Vec3>> = joints
        .iter()
        .map(|j| {
            let p = j.parent?;
            (j.position - joints[p].position).try_normalize()
        })
        .collect();
    for (v, w) in positions.iter().zip(weights) {
        let j = w.strongest() as usize;
        let leaf = has_child.get(j) == Some(&false);
        if let (true, Some(d)) = (leaf, dir.get(j).copied().flatten()) {
            let along = (*v - joints[j].position).dot(d);
            if along.is_finite() {
                reach[j] = reach[j].max(along);
            }
        }
    }
    joints
        .iter()
        .enumerate()
        .filter(|(i, _)| !has_child[*i])
        .filter_map(|(i, j)| {
            let p = j.parent?;
            let bone = j.position.distance(joints[p].position);
            let d = dir[i]?;
            Some((i, j.position + d * reach[i].max(0.5 * bone)))
        })
        .collect()
}

/// A local node transform, checked finite.
fn local_transform(node: &gltf::json::Node, i: usize) -> Result<Mat4, String> {
    if let Some(m) = node.matrix {
        let m = Mat4::from_cols_array(&m);
        if !m.is_finite() {
            return Err(format!("nodes[{i}].matrix is not finite"));
        }
        return Ok(m);
    }
    let t = Vec3::from_array(node.translation.unwrap_or([0.0; 3]));
    let s = Vec3::from_array(node.scale.unwrap_or([1.0; 3]));
    let r = node.rotation.as_ref().map_or([0.0, 0.0, 0.0, 1.0], |q| q.0);
    let q = Quat::from_array(r);
    if !(t.is_finite() && s.is_finite() && q.is_finite()) {
        return Err(format!(
            "nodes[{i}]: translation, rotation or scale is not finite"
        ));
    }
    // glTF wants a unit quaternion; exporters round, so a near-unit one is normalised, and only
    // one that is no rotation at all (zero length) is refused.
    if q.length() < 1e-6 {
        return Err(format!("nodes[{i}].rotation has length 0: not a rotation"));
    }
    Ok(Mat4::from_scale_rotation_translation(s, q.normalize(), t))
}

/// Decodes standard base64 (the payload of a `data:` URI), `None` for a character outside it.
fn base64_decode(text: &str) -> Option<Vec<u8>> {
    let text = text.trim_end_matches('=');
    let mut out = Vec::with_capacity(text.len() / 4 * 3 + 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in text.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return None,
        };
        acc = (acc << 6) | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

/// `%XX` escapes of a URI decoded (`my%20model.bin`); `None` for a bad escape or non-UTF-8.
fn percent_decode(uri: &str) -> Option<String> {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// The joint name of node `n` (see the module's notes): its name, control characters made
/// `_`; `node<n>` when it has none; `.node<n>` added to a name already in `seen`.
fn joint_name(root: &Root, n: usize, seen: &mut std::collections::HashSet<String>) -> String {
    let mut name: String = match root.nodes[n].name.as_deref() {
        Some(s) if !s.trim().is_empty() => s
            .chars()
            .map(|c| if c.is_control() { '_' } else { c })
            .collect(),
        _ => format!("node{n}"),
    };
    // Joint names must tell joints apart (clips and retargeting find joints by name).
    if !seen.insert(name.clone()) {
        name = format!("{name}.node{n}");
        seen.insert(name.clone());
    }
    name
}

/// A node's name in messages: `nodes[3] "Body"`.
fn node_label(root: &Root, i: usize) -> String {
    match root.nodes.get(i).and_then(|n| n.name.as_deref()) {
        Some(name) => format!("nodes[{i}] \"{}\"", shown(name)),
        None => format!("nodes[{i}]"),
    }
}

impl<'a> Doc<'a> {
    fn fail(&self, message: impl Into<String>) -> CharacterError {
        CharacterError::invalid(self.file, message)
    }

    /// Buffer `i`'s bytes (exactly its `byteLength`), loaded on first use.
    fn buffer(&self, i: usize) -> Result<&[u8], CharacterError> {
        let cell = self.buffers.get(i).ok_or_else(|| {
            self.fail(format!(
                "buffers[{i}] does not exist (the file has {} buffers)",
                self.buffers.len()
            ))
        })?;
        if let Some(b) = cell.get() {
            return Ok(b);
        }
        let loaded = self.load_buffer(i)?;
        Ok(cell.get_or_init(|| loaded))
    }

    fn load_buffer(&self, i: usize) -> Result<Cow<'a, [u8]>, CharacterError> {
        let buffer = &self.root.buffers[i];
        let want = buffer.byte_length.0;
        let (data, source): (Cow<'a, [u8]>, String) = match buffer.uri.as_deref() {
            None => match self.blob {
                Some(blob) if i == 0 => (Cow::Borrowed(blob), "the GLB's BIN chunk".into()),
                Some(_) => {
                    return Err(self.fail(format!(
                        "buffers[{i}] has no uri; only buffers[0] may be the GLB's BIN chunk"
                    )))
                }
                None => {
                    return Err(self.fail(format!(
                        "buffers[{i}] has no uri (only a GLB has a buffer without one)"
                    )))
                }
            },
            Some(uri) if uri.starts_with("data:") => {
                let payload = uri
                    .find(',')
                    .filter(|&comma| uri[..comma].ends_with(";base64"))
                    .map(|comma| &uri[comma + 1..])
                    .ok_or_else(|| {
                        self.fail(format!(
                            "buffers[{i}].uri is a data: URI that is not base64"
                        ))
                    })?;
                let data = base64_decode(payload).ok_or_else(|| {
                    self.fail(format!(
                        "buffers[{i}].uri: the data: URI's base64 holds a character outside \
                         base64"
                    ))
                })?;
                (Cow::Owned(data), "its data: URI".into())
            }
            Some(uri) => {
                let rel = self.buffer_path(i, uri)?;
                let Some(dir) = self.dir else {
                    return Err(self.fail(format!(
                        "buffers[{i}] is the external file \"{}\", and no folder was given to \
                         find it in",
                        shown(uri)
                    )));
                };
                let path = dir.join(&rel);
                let data = crate::input::read(&path)
                    .map_err(|e| self.fail(format!("buffers[{i}]: {e}")))?;
                (Cow::Owned(data), crate::input::shown_path(&path))
            }
        };
        if (data.len() as u64) < want {
            return Err(self.fail(format!(
                "buffers[{i}]: byteLength is {want} but {source} holds {} bytes: buffer too short",
                data.len()
            )));
        }
        if let Cow::Owned(v) = &data {
            self.loaded_bytes
                .set(self.loaded_bytes.get() + v.len() as u64);
        }
        // `want` <= data.len(), so it fits a usize.
        let want = want as usize;
        Ok(match data {
            Cow::Borrowed(b) => Cow::Borrowed(&b[..want]),
            Cow::Owned(mut v) => {
                v.truncate(want);
                Cow::Owned(v)
            }
        })
    }

    /// Counts `bytes` more of accessor elements read, refused past the budget
    /// ([`READ_FACTOR`]).
    fn charge(&self, name: &str, bytes: u64) -> Result<(), CharacterError> {
        let read = self.read_bytes.get().saturating_add(bytes);
        let budget = READ_FACTOR
            .saturating_mul(self.file_bytes.saturating_add(self.loaded_bytes.get()))
            .saturating_add(1 << 20);
        if read > budget {
            return Err(self.fail(format!(
                "{name}: the accessors read add up to {read} bytes, more than {READ_FACTOR} \
                 times the file's and its buffers' bytes: the same data is reused too many \
                 times over"
            )));
        }
        self.read_bytes.set(read);
        Ok(())
    }

    /// An external buffer's relative path, refused when it is absolute, climbs out with `..`
    /// or has a URI scheme.
    fn buffer_path(&self, i: usize, uri: &str) -> Result<std::path::PathBuf, CharacterError> {
        let refuse = |why: &str| {
            self.fail(format!(
                "buffers[{i}].uri \"{}\": {why}; vkskin reads buffers in the .gltf's folder or \
                 below it, or data: URIs",
                shown(uri)
            ))
        };
        // A scheme is letters, digits, `+-.` before a ':' that comes before any '/'.
        if let Some(colon) = uri.find(':') {
            if !uri[..colon].contains('/') {
                return Err(refuse("a URI with a scheme"));
            }
        }
        let decoded = percent_decode(uri).ok_or_else(|| refuse("a bad %-escape"))?;
        let path = std::path::PathBuf::from(&decoded);
        for c in path.components() {
            match c {
                Component::Normal(_) | Component::CurDir => {}
                Component::ParentDir => return Err(refuse("a path that climbs out with ..")),
                _ => return Err(refuse("an absolute path")),
            }
        }
        Ok(path)
    }

    /// Buffer view `i`: its bytes and its stride.
    fn view(&self, i: usize, what: &str) -> Result<(&[u8], Option<usize>), CharacterError> {
        let view = self.root.buffer_views.get(i).ok_or_else(|| {
            self.fail(format!(
                "{what}: bufferViews[{i}] does not exist (the file has {} bufferViews)",
                self.root.buffer_views.len()
            ))
        })?;
        let bytes = self.buffer(view.buffer.value())?;
        let offset = view.byte_offset.map_or(0, |o| o.0);
        let len = view.byte_length.0;
        let end = offset.checked_add(len).filter(|&e| e <= bytes.len() as u64);
        let Some(end) = end else {
            return Err(self.fail(format!(
                "bufferViews[{i}]: {len} bytes at offset {offset} run past the end of \
                 buffers[{}] ({} bytes): buffer too short",
                view.buffer.value(),
                bytes.len()
            )));
        };
        let stride = view.byte_stride.map(|s| s.0);
        if stride == Some(0) {
            return Err(self.fail(format!("bufferViews[{i}].byteStride is 0")));
        }
        Ok((&bytes[offset as usize..end as usize], stride))
    }

    /// Accessor `i`'s elements, `ty` of `allowed` component types, each component through
    /// `conv`: `count × components(ty)` values. The count is checked against the bytes the
    /// buffer view really has before anything is allocated by it; an accessor with no buffer
    /// view (all zeros, or a sparse accessor's base) may claim no more elements than the glTF
    /// file has bytes, so that a 1 KiB file cannot ask for a terabyte of zeros.
    fn components<T: Copy + Default>(
        &self,
        i: usize,
        what: &str,
        ty: Type,
        allowed: &[ComponentType],
        conv: impl Fn(ComponentType, bool, &[u8]) -> T + Copy,
    ) -> Result<Vec<T>, CharacterError> {
        let name = acc_name(what, i);
        let acc = self.root.accessors.get(i).ok_or_else(|| {
            self.fail(format!(
                "{what}: accessors[{i}] does not exist (the file has {} accessors)",
                self.root.accessors.len()
            ))
        })?;
        let Checked::Valid(ct) = acc.component_type.as_ref().map_valid(|g| g.0) else {
            return Err(self.fail(format!("{name}: componentType is not one glTF defines")));
        };
        let Checked::Valid(t) = acc.type_.as_ref().map_valid(|t| *t) else {
            return Err(self.fail(format!("{name}: type is not one glTF defines")));
        };
        if t != ty {
            return Err(self.fail(format!(
                "{what} has type {}; glTF wants {}",
                type_name(t),
                type_name(ty)
            )));
        }
        if !allowed.contains(&ct) {
            return Err(self.fail(format!(
                "{what} has component type {}; glTF allows {}",
                component_name(ct),
                alternatives(allowed)
            )));
        }
        let n = type_components(ty);
        let csize = component_size(ct);
        let elem = n * csize;
        let count = acc.count.0;
        let normalized = acc.normalized;
        let mut out: Vec<T>;
        match acc.buffer_view {
            Some(bv) => {
                let (bytes, stride) = self.view(bv.value(), &name)?;
                let stride = stride.unwrap_or(elem);
                if stride < elem {
                    return Err(self.fail(format!(
                        "{name}: bufferViews[{}].byteStride {stride} is less than an element \
                         ({elem} bytes)",
                        bv.value()
                    )));
                }
                let offset = acc.byte_offset.map_or(0, |o| o.0);
                let need = if count == 0 {
                    Some(offset)
                } else {
                    (count - 1)
                        .checked_mul(stride as u64)
                        .and_then(|x| x.checked_add(offset))
                        .and_then(|x| x.checked_add(elem as u64))
                };
                if need.is_none_or(|need| need > bytes.len() as u64) {
                    return Err(self.fail(format!(
                        "{name}: {count} elements of {elem} bytes (stride {stride}) from offset \
                         {offset} need more than the {} bytes of bufferViews[{}]: buffer too short",
                        bytes.len(),
                        bv.value()
                    )));
                }
                self.charge(&name, count * elem as u64)?;
                // Checked above: every element lies within `bytes`.
                let (count, offset) = (count as usize, offset as usize);
                out = Vec::with_capacity(count * n);
                if stride == elem {
                    // Tightly packed (the common case): one run of components. The component
                    // type is matched once here, not once per component: each arm calls `conv`
                    // with a constant type, which the compiler folds (a third of the time of a
                    // 100,000-vertex mesh went to that match).
                    let run = &bytes[offset..offset + count * elem];
                    let mut each = |c: ComponentType| {
                        out.extend(run.chunks_exact(csize).map(|b| conv(c, normalized, b)))
                    };
                    match ct {
                        ComponentType::F32 => each(ComponentType::F32),
                        ComponentType::U8 => each(ComponentType::U8),
                        ComponentType::U16 => each(ComponentType::U16),
                        ComponentType::U32 => each(ComponentType::U32),
                        ComponentType::I8 => each(ComponentType::I8),
                        ComponentType::I16 => each(ComponentType::I16),
                    }
                } else {
                    for e in 0..count {
                        let base = offset + e * stride;
                        let element = &bytes[base..base + elem];
                        out.extend(element.chunks_exact(csize).map(|b| conv(ct, normalized, b)));
                    }
                }
            }
            None => {
                let total = count.checked_mul(elem as u64);
                if total.is_none_or(|t| t > self.file_bytes) {
                    return Err(self.fail(format!(
                        "{name}: {count} elements with no bufferView: more than a {}-byte file \
                         can describe",
                        self.file_bytes
                    )));
                }
                self.charge(&name, count * elem as u64)?;
                out = vec![T::default(); count as usize * n];
            }
        }
        if let Some(sparse) = &acc.sparse {
            self.apply_sparse(sparse, &name, count, ct, normalized, n, &mut out, conv)?;
        }
        Ok(out)
    }

    /// A sparse accessor's substitutions: `count` indices, then as many elements, each tightly
    /// packed in its buffer view.
    #[allow(clippy::too_many_arguments)]
    fn apply_sparse<T: Copy>(
        &self,
        sparse: &gltf::json::accessor::sparse::Sparse,
        name: &str,
        count: u64,
        ct: ComponentType,
        normalized: bool,
        n: usize,
        out: &mut [T],
        conv: impl Fn(ComponentType, bool, &[u8]) -> T,
    ) -> Result<(), CharacterError> {
        let k = sparse.count.0;
        if k > count {
            return Err(self.fail(format!(
                "{name}: sparse.count {k} is more than the accessor's {count} elements"
            )));
        }
        let Checked::Valid(ict) = sparse.indices.component_type.as_ref().map_valid(|c| c.0) else {
            return Err(self.fail(format!(
                "{name}: sparse.indices.componentType is not one glTF defines"
            )));
        };
        let isize = component_size(ict);
        let elem = n * component_size(ct);
        let slice = |view: usize, offset: u64, size: usize, part: &str| {
            let (bytes, _) = self.view(view, name)?;
            let end = k
                .checked_mul(size as u64)
                .and_then(|x| x.checked_add(offset))
                .filter(|&e| e <= bytes.len() as u64);
            match end {
                Some(end) => Ok(&bytes[offset as usize..end as usize]),
                None => Err(self.fail(format!(
                    "{name}: sparse.{part}: {k} entries of {size} bytes from offset {offset} \
                     need more than the {} bytes of bufferViews[{view}]: buffer too short",
                    bytes.len()
                ))),
            }
        };
        let idx = slice(
            sparse.indices.buffer_view.value(),
            sparse.indices.byte_offset.0,
            isize,
            "indices",
        )?;
        let vals = slice(
            sparse.values.buffer_view.value(),
            sparse.values.byte_offset.0,
            elem,
            "values",
        )?;
        for (s, (ib, vb)) in idx
            .chunks_exact(isize)
            .zip(vals.chunks_exact(elem))
            .enumerate()
        {
            let e = to_u32(ict, false, ib) as u64;
            if e >= count {
                return Err(self.fail(format!(
                    "{name}: sparse.indices[{s}] is {e}, but the accessor has {count} elements"
                )));
            }
            let e = e as usize;
            for (c, b) in vb.chunks_exact(component_size(ct)).enumerate() {
                out[e * n + c] = conv(ct, normalized, b);
            }
        }
        Ok(())
    }

    /// Every node's parent, checking that the children lists make a forest: each node listed
    /// by at most one parent, no cycle.
    fn parents(&self) -> Result<Vec<Option<usize>>, CharacterError> {
        let nodes = &self.root.nodes;
        let mut parent: Vec<Option<usize>> = vec![None; nodes.len()];
        for (p, node) in nodes.iter().enumerate() {
            for (k, c) in node.children.iter().flatten().enumerate() {
                let c = c.value();
                if c >= nodes.len() {
                    return Err(self.fail(format!(
                        "nodes[{p}].children[{k}] is {c}, but the file has {} nodes",
                        nodes.len()
                    )));
                }
                if let Some(q) = parent[c] {
                    return Err(self.fail(format!(
                        "nodes[{c}] is a child of both nodes[{q}] and nodes[{p}]; glTF nodes \
                         form a tree"
                    )));
                }
                parent[c] = Some(p);
            }
        }
        // With one parent each, a cycle is a walk up that never reaches a root. Each node is
        // walked from once: `state` 1 = on the current walk, 2 = known to reach a root.
        let mut state = vec![0u8; nodes.len()];
        let mut walk = Vec::new();
        for start in 0..nodes.len() {
            let mut at = Some(start);
            walk.clear();
            while let Some(i) = at {
                match state[i] {
                    2 => break,
                    1 => {
                        return Err(self.fail(format!(
                            "{} is its own ancestor: the nodes' children form a cycle",
                            node_label(self.root, i)
                        )))
                    }
                    _ => {}
                }
                state[i] = 1;
                walk.push(i);
                at = parent[i];
            }
            for &i in &walk {
                state[i] = 2;
            }
        }
        Ok(parent)
    }

    /// The global (world) transform of node `i` in the file's node pose, through every
    /// ancestor (joint or not).
    fn world(&self, i: usize, parent: &[Option<usize>]) -> Result<Mat4, CharacterError> {
        let mut m = Mat4::IDENTITY;
        let mut at = Some(i);
        // `parents` checked for cycles, so this ends within nodes.len() steps.
        while let Some(k) = at {
            m = local_transform(&self.root.nodes[k], k).map_err(|e| self.fail(e))? * m;
            at = parent[k];
        }
        if !m.is_finite() {
            return Err(self.fail(format!(
                "{}: its world transform is not finite",
                node_label(self.root, i)
            )));
        }
        Ok(m)
    }

    /// The skinned node to read.
    fn choose_node(&self, name: Option<&str>) -> Result<usize, CharacterError> {
        let nodes = &self.root.nodes;
        let skinned: Vec<usize> = (0..nodes.len())
            .filter(|&i| nodes[i].mesh.is_some() && nodes[i].skin.is_some())
            .collect();
        match name {
            Some(name) => {
                let Some(i) = nodes.iter().position(|n| n.name.as_deref() == Some(name)) else {
                    let list: Vec<String> = skinned
                        .iter()
                        .take(5)
                        .map(|&i| node_label(self.root, i))
                        .collect();
                    let more = if skinned.len() > 5 { ", ..." } else { "" };
                    let there = if list.is_empty() {
                        "and none has a skinned mesh".to_string()
                    } else {
                        format!("the skinned ones: {}{more}", list.join(", "))
                    };
                    return Err(self.fail(format!("no node is named \"{}\"; {there}", shown(name))));
                };
                let n = &nodes[i];
                if n.mesh.is_none() || n.skin.is_none() {
                    let lacks = match (n.mesh.is_some(), n.skin.is_some()) {
                        (false, false) => "neither a mesh nor a skin",
                        (false, true) => "a skin but no mesh",
                        _ => "a mesh but no skin",
                    };
                    return Err(self.fail(format!(
                        "{} has {lacks}; give a node with a skinned mesh",
                        node_label(self.root, i)
                    )));
                }
                Ok(i)
            }
            None => skinned.first().copied().ok_or_else(|| {
                let with_mesh = nodes.iter().filter(|n| n.mesh.is_some()).count();
                let count = |n: usize, one: &str, many: &str| {
                    format!("{n} {}", if n == 1 { one } else { many })
                };
                self.fail(format!(
                    "no skinned mesh: no node has both a mesh and a skin (the file has {}, {} \
                     with a mesh but no skin, and {}); export the mesh with its armature",
                    count(self.root.meshes.len(), "mesh", "meshes"),
                    count(with_mesh, "node", "nodes"),
                    count(self.root.skins.len(), "skin", "skins")
                ))
            }),
        }
    }

    fn character(&self, node_name: Option<&str>) -> Result<Character, CharacterError> {
        self.character_and_skin(node_name, false).map(|(c, _)| c)
    }

    /// The character and its skin as [`animation`] needs it; `animations_read`: the file's
    /// animations are read (so the notes do not list them as ignored).
    fn character_and_skin(
        &self,
        node_name: Option<&str>,
        animations_read: bool,
    ) -> Result<(Character, Skin), CharacterError> {
        let root = self.root;
        let parent = self.parents()?;
        let node_i = self.choose_node(node_name)?;
        let node = &root.nodes[node_i];
        let (Some(mesh_index), Some(skin_index)) = (node.mesh, node.skin) else {
            return Err(self.fail("internal: chosen node without mesh or skin"));
        };
        let (mi, si) = (mesh_index.value(), skin_index.value());
        let mesh = root.meshes.get(mi).ok_or_else(|| {
            self.fail(format!(
                "{}.mesh is {mi}, but the file has {} meshes",
                node_label(root, node_i),
                root.meshes.len()
            ))
        })?;
        let skin = root.skins.get(si).ok_or_else(|| {
            self.fail(format!(
                "{}.skin is {si}, but the file has {} skins",
                node_label(root, node_i),
                root.skins.len()
            ))
        })?;

        // The skin's joints: nodes, each once.
        let nj = skin.joints.len();
        if nj == 0 {
            return Err(self.fail(format!("skins[{si}] has no joints")));
        }
        if nj > MAX_JOINTS {
            return Err(self.fail(format!(
                "skins[{si}] has {nj} joints; vkskin skins at most {MAX_JOINTS} (16-bit joint \
                 indices)"
            )));
        }
        // slot_of[node] = the joint's index in skin.joints.
        let mut slot_of: Vec<Option<usize>> = vec![None; root.nodes.len()];
        for (k, j) in skin.joints.iter().enumerate() {
            let n = j.value();
            let Some(slot) = slot_of.get_mut(n) else {
                return Err(self.fail(format!(
                    "skins[{si}].joints[{k}] is {n}, but the file has {} nodes",
                    root.nodes.len()
                )));
            };
            if let Some(first) = *slot {
                return Err(self.fail(format!(
                    "skins[{si}].joints lists nodes[{n}] twice (joints[{first}] and joints[{k}])"
                )));
            }
            *slot = Some(k);
        }

        // Inverse bind matrices (absent: identity, the joints bound where they stand at the
        // mesh's origin, as the specification says).
        let ibm: Vec<Mat4> = match skin.inverse_bind_matrices {
            None => vec![Mat4::IDENTITY; nj],
            Some(a) => {
                let what = format!("skins[{si}].inverseBindMatrices");
                let flat =
                    self.components(a.value(), &what, Type::Mat4, &[ComponentType::F32], to_f32)?;
                if flat.len() / 16 < nj {
                    return Err(self.fail(format!(
                        "{} has {} matrices for {nj} joints",
                        acc_name(&what, a.value()),
                        flat.len() / 16
                    )));
                }
                flat.chunks_exact(16)
                    .take(nj)
                    .map(|c| {
                        let mut a = [0.0f32; 16];
                        a.copy_from_slice(c);
                        Mat4::from_cols_array(&a)
                    })
                    .collect()
            }
        };
        // B_j = IBM_j⁻¹, each checked finite and invertible.
        let mut bind = Vec::with_capacity(nj);
        for (k, m) in ibm.iter().enumerate() {
            let label = || {
                format!(
                    "skins[{si}].inverseBindMatrices[{k}] (joint {})",
                    node_label(root, skin.joints[k].value())
                )
            };
            if !m.is_finite() {
                return Err(self.fail(format!("{} is not finite", label())));
            }
            let det = m.determinant();
            let inv = m.inverse();
            if det == 0.0 || !det.is_finite() || !inv.is_finite() {
                return Err(self.fail(format!("{} is singular (not invertible)", label())));
            }
            bind.push(inv);
        }

        // Each joint's parent: its nearest ancestor node that is also a joint.
        let joint_parent: Vec<Option<usize>> = skin
            .joints
            .iter()
            .map(|j| {
                let mut at = parent[j.value()];
                while let Some(p) = at {
                    if let Some(slot) = slot_of[p] {
                        return Some(slot);
                    }
                    at = parent[p];
                }
                None
            })
            .collect();
        // Parents first, depth first: `order[new] = slot`, `new_of[slot] = new`.
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); nj];
        let mut roots = Vec::new();
        for (k, p) in joint_parent.iter().enumerate() {
            match p {
                Some(p) => children[*p].push(k),
                None => roots.push(k),
            }
        }
        let mut order = Vec::with_capacity(nj);
        let mut stack: Vec<usize> = roots.iter().rev().copied().collect();
        while let Some(k) = stack.pop() {
            order.push(k);
            stack.extend(children[k].iter().rev().copied());
        }
        let mut new_of = vec![0u32; nj];
        for (new, &k) in order.iter().enumerate() {
            new_of[k] = new as u32;
        }

        // A: the mesh space into the scene's world frame, by the root-most joint.
        let r = order[0];
        let a = self.world(skin.joints[r].value(), &parent)? * ibm[r];
        if !a.is_finite() {
            return Err(self.fail(format!(
                "skins[{si}]: the bind pose's world transform is not finite"
            )));
        }

        // The BVH-form joints.
        let mut names_seen = std::collections::HashSet::new();
        let mut joints = Vec::with_capacity(nj);
        for &k in &order {
            let n = skin.joints[k].value();
            let name = joint_name(root, n, &mut names_seen);
            let position = a.transform_point3(bind[k].w_axis.truncate());
            if !position.is_finite() {
                return Err(self.fail(format!(
                    "skins[{si}]: joint {}'s bind position is not finite",
                    node_label(root, n)
                )));
            }
            joints.push(BindJoint {
                name,
                parent: joint_parent[k].map(|p| new_of[p] as usize),
                position,
            });
        }
        let mut warnings = Vec::new();
        let (mesh_out, weights, eight) =
            self.read_mesh(mi, mesh, &a, nj, &new_of, skin_index.value(), &mut warnings)?;
        let tips = leaf_tips(&joints, &mesh_out.positions, &weights);
        let skeleton = bvh_skeleton(&joints, &tips);

        let mut notes = Vec::new();
        let mut ignored = Vec::new();
        let count = |n: usize, what: &str| -> Option<String> {
            (n > 0).then(|| format!("{n} {what}{}", if n == 1 { "" } else { "s" }))
        };
        ignored.extend(count(root.materials.len(), "material"));
        ignored.extend(count(root.textures.len(), "texture"));
        ignored.extend(count(root.images.len(), "image"));
        if !animations_read {
            ignored.extend(count(root.animations.len(), "animation"));
        }
        ignored.extend(count(root.cameras.len(), "camera"));
        if mesh.primitives.iter().any(|p| p.targets.is_some()) {
            ignored.push(format!("morph targets of meshes[{mi}]"));
        }
        if !ignored.is_empty() {
            notes.push(format!("{}: ignored: {}", self.file, ignored.join(", ")));
        }
        let others: Vec<String> = (0..root.nodes.len())
            .filter(|&i| {
                i != node_i && root.nodes[i].mesh.is_some() && root.nodes[i].skin.is_some()
            })
            .take(5)
            .map(|i| node_label(root, i))
            .collect();
        if !others.is_empty() {
            notes.push(format!(
                "{}: read {}; other skinned nodes, not read: {}",
                self.file,
                node_label(root, node_i),
                others.join(", ")
            ));
        }

        let skin_out = Skin {
            joint_nodes: order.iter().map(|&k| skin.joints[k].value()).collect(),
            ibm: order.iter().map(|&k| ibm[k]).collect(),
            a,
            parent,
        };
        Ok((
            Character {
                name: self.file.to_string(),
                skeleton,
                mesh: mesh_out,
                weights,
                eight,
                warnings,
                notes,
            },
            skin_out,
        ))
    }

    /// The mesh's triangle primitives merged, in world space (`a`), with their weights remapped
    /// to the joints' new order.
    #[allow(clippy::too_many_arguments)]
    fn read_mesh(
        &self,
        mi: usize,
        mesh: &gltf::json::Mesh,
        a: &Mat4,
        nj: usize,
        new_of: &[u32],
        si: usize,
        warnings: &mut Vec<String>,
    ) -> Result<MeshAndWeights, CharacterError> {
        use ComponentType::*;
        let mut out = Mesh {
            positions: Vec::new(),
            triangles: Vec::new(),
            groups: Vec::new(),
            triangle_group: Vec::new(),
        };
        let mut weights: Vec<VertexWeights> = Vec::new();
        // Beside the four: every vertex's eight strongest (JOINTS_1/WEIGHTS_1), for the
        // compute path; kept only when some vertex has more than four.
        let mut eights: Vec<Influences8> = Vec::new();
        // A mirroring transform (negative determinant) turns counter-clockwise triangles
        // clockwise: swap two corners to keep them facing out.
        let flip = a.determinant() < 0.0;
        let mut dropped = 0usize;
        let mut skipped = Vec::new();
        let mut shared: std::collections::HashMap<Vec<usize>, (usize, usize)> =
            std::collections::HashMap::new();
        for (pi, prim) in mesh.primitives.iter().enumerate() {
            let at = format!("meshes[{mi}].primitives[{pi}]");
            match prim.mode {
                Checked::Valid(Mode::Triangles) => {}
                Checked::Valid(m) => {
                    let mode = match m {
                        Mode::Points => "POINTS",
                        Mode::Lines => "LINES",
                        Mode::LineLoop => "LINE_LOOP",
                        Mode::LineStrip => "LINE_STRIP",
                        Mode::TriangleStrip => "TRIANGLE_STRIP",
                        _ => "TRIANGLE_FAN",
                    };
                    skipped.push(format!("{at} ({mode})"));
                    continue;
                }
                Checked::Invalid => {
                    return Err(self.fail(format!("{at}.mode is not one glTF defines")));
                }
            }
            let attr = |s: Semantic| prim.attributes.get(&Checked::Valid(s)).map(|i| i.value());
            let Some(pos_i) = attr(Semantic::Positions) else {
                return Err(self.fail(format!("{at}: no POSITION attribute")));
            };
            // Influences from every JOINTS_n/WEIGHTS_n set.
            let mut pairs = Vec::new();
            for set in 0u32.. {
                let (j, w) = (attr(Semantic::Joints(set)), attr(Semantic::Weights(set)));
                let (j, w) = match (j, w) {
                    (None, None) if set == 0 => {
                        return Err(self.fail(format!(
                            "{at}: no JOINTS_0 and WEIGHTS_0 attributes: the mesh is not \
                             skinned"
                        )))
                    }
                    (None, None) => break,
                    (Some(j), Some(w)) => (j, w),
                    (None, Some(_)) => {
                        return Err(self.fail(format!("{at}: WEIGHTS_{set} without JOINTS_{set}")))
                    }
                    (Some(_), None) => {
                        return Err(self.fail(format!("{at}: JOINTS_{set} without WEIGHTS_{set}")))
                    }
                };
                pairs.push((set, j, w));
            }
            // Primitives that share their vertex accessors (one vertex array, several index
            // lists: one per material) share their vertices here too, read once.
            let key: Vec<usize> = std::iter::once(pos_i)
                .chain(pairs.iter().flat_map(|&(_, j, w)| [j, w]))
                .collect();
            let (base, nv) = match shared.get(&key) {
                Some(&range) => range,
                None => {
                    let pos = self.components(
                        pos_i,
                        &format!("{at}: POSITION"),
                        Type::Vec3,
                        // F32 in core glTF; the integer types with KHR_mesh_quantization.
                        &[F32, I8, U8, I16, U16],
                        to_f32,
                    )?;
                    let nv = pos.len() / 3;
                    let base = out.positions.len();
                    if base + nv > u32::MAX as usize {
                        return Err(self.fail(format!("{at}: more than 2^32 vertices in all")));
                    }
                    out.positions.reserve(nv);
                    weights.reserve(nv);
                    eights.reserve(nv);
                    for (v, p) in pos.chunks_exact(3).enumerate() {
                        let p = Vec3::new(p[0], p[1], p[2]);
                        if !p.is_finite() {
                            return Err(self.fail(format!(
                                "{at}: POSITION of vertex {v} is not finite ({p})"
                            )));
                        }
                        out.positions.push(a.transform_point3(p));
                    }

                    let mut sets = Vec::new();
                    for &(set, j, w) in &pairs {
                        let jn = format!("{at}: JOINTS_{set}");
                        let wn = format!("{at}: WEIGHTS_{set}");
                        let jv = self.components(j, &jn, Type::Vec4, &[U8, U16], to_u32)?;
                        let wv =
                            self.components(w, &wn, Type::Vec4, &[F32, U8, U16], |c, _, b| {
                                to_f32(c, true, b)
                            })?;
                        for (name, len) in [(&jn, jv.len()), (&wn, wv.len())] {
                            if len / 4 != nv {
                                return Err(self.fail(format!(
                                    "{name} has {} elements, POSITION has {nv}",
                                    len / 4
                                )));
                            }
                        }
                        sets.push((set, jv, wv));
                    }
                    let mut influences: Vec<(u32, f32)> = Vec::with_capacity(4 * sets.len());
                    for v in 0..nv {
                        influences.clear();
                        for (set, jv, wv) in &sets {
                            for c in 0..4 {
                                let (j, w) = (jv[v * 4 + c], wv[v * 4 + c]);
                                if !(w.is_finite() && w >= 0.0) {
                                    return Err(self.fail(format!(
                                        "{at}: WEIGHTS_{set} of vertex {v} is {w}; weights must be \
                                         finite and at least 0"
                                    )));
                                }
                                if w == 0.0 {
                                    continue;
                                }
                                let Some(&new) = new_of.get(j as usize) else {
                                    return Err(self.fail(format!(
                                        "{at}: JOINTS_{set} of vertex {v} is {j}, but skins[{si}] has \
                                         {nj} joints"
                                    )));
                                };
                                influences.push((new, w));
                            }
                        }
                        if influences.len() > 4 {
                            // More than four *different* joints (a joint listed twice is added up).
                            let mut js: Vec<u32> = influences.iter().map(|x| x.0).collect();
                            js.sort_unstable();
                            js.dedup();
                            if js.len() > 4 {
                                dropped += 1;
                            }
                        }
                        let vw = if influences.len() <= 4 {
                            four_or_fewer(&influences)
                        } else {
                            VertexWeights::from_influences(&influences)
                        };
                        let Some(vw) = vw else {
                            return Err(self.fail(format!(
                                "{at}: vertex {v} has all its weights 0 (WEIGHTS_0): it follows no joint"
                            )));
                        };
                        // Four or fewer: the eight are the four exactly as the vertex path
                        // has them.
                        eights.push(if influences.len() <= 4 {
                            Influences8::from_four(&vw)
                        } else {
                            Influences8::from_influences(&influences)
                                .unwrap_or_else(|| Influences8::from_four(&vw))
                        });
                        weights.push(vw);
                    }
                    shared.insert(key, (base, nv));
                    (base, nv)
                }
            };

            // Triangles (absent indices: every three vertices in order).
            let idx: Vec<u32> = match prim.indices {
                Some(ii) => {
                    let what = format!("{at}: indices");
                    let idx =
                        self.components(ii.value(), &what, Type::Scalar, &[U8, U16, U32], to_u32)?;
                    if let Some((k, &i)) = idx.iter().enumerate().find(|(_, &i)| i as usize >= nv) {
                        return Err(self.fail(format!(
                            "{what}[{k}] is {i}, but POSITION has {nv} vertices"
                        )));
                    }
                    idx
                }
                None => (0..nv as u32).collect(),
            };
            if idx.len() % 3 != 0 {
                return Err(self.fail(format!(
                    "{at}: {} {} is not a multiple of 3 (TRIANGLES)",
                    idx.len(),
                    if prim.indices.is_some() {
                        "indices"
                    } else {
                        "vertices with no indices"
                    }
                )));
            }
            let group = out.groups.len() as u32;
            out.groups.push(at.clone());
            out.triangles.reserve(idx.len() / 3);
            out.triangle_group.reserve(idx.len() / 3);
            for t in idx.chunks_exact(3) {
                let b = base as u32;
                let tri = if flip {
                    [t[0] + b, t[2] + b, t[1] + b]
                } else {
                    [t[0] + b, t[1] + b, t[2] + b]
                };
                out.triangles.push(tri);
                out.triangle_group.push(group);
            }
        }
        if !skipped.is_empty() {
            warnings.push(format!(
                "{}: skipped {} primitive(s) that are not TRIANGLES: {}",
                self.file,
                skipped.len(),
                skipped.join(", ")
            ));
        }
        if out.triangles.is_empty() && out.positions.is_empty() {
            return Err(self.fail(format!("meshes[{mi}] has no TRIANGLES primitive")));
        }
        if dropped > 0 {
            warnings.push(format!(
                "{}: {dropped} vertices have more than 4 joint influences (JOINTS_1/WEIGHTS_1); \
                 the 4 strongest are kept, renormalised to sum 1 (--skinning compute: the 8 \
                 strongest)",
                self.file
            ));
        }
        let eight = eights.iter().any(|e| e.weights[4] > 0.0).then_some(eights);
        Ok((out, weights, eight))
    }
}
