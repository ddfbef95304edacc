//! Small glTF 2.0 files written in the tests (JSON + binary buffer, by hand: no third-party
//! file is copied), for `tests/character_gltf.rs` and the glTF benchmark.
//!
//! [`Gltf`] is a document under construction: its JSON as a `serde_json::Value` that a test
//! may edit freely (to break one thing), and its one binary buffer. [`strip`] builds the
//! standard character: a vertical strip of quads skinned to a chain of joints.

use serde_json::{json, Value};

pub const BYTE: u32 = 5120;
pub const UNSIGNED_BYTE: u32 = 5121;
pub const UNSIGNED_SHORT: u32 = 5123;
pub const UNSIGNED_INT: u32 = 5125;
pub const FLOAT: u32 = 5126;

/// A glTF document and its one buffer (`buffers[0]`).
#[derive(Clone, Debug)]
pub struct Gltf {
    pub json: Value,
    pub bin: Vec<u8>,
}

impl Default for Gltf {
    fn default() -> Self {
        Gltf::new()
    }
}

impl Gltf {
    pub fn new() -> Gltf {
        Gltf {
            json: json!({
                "asset": {"version": "2.0", "generator": "vkskin tests"},
                "scene": 0,
                "scenes": [{"nodes": []}],
                "nodes": [], "meshes": [], "skins": [],
                "accessors": [], "bufferViews": [], "buffers": [],
            }),
            bin: Vec::new(),
        }
    }

    fn push(&mut self, array: &str, value: Value) -> usize {
        let a = self.json[array].as_array_mut().expect("array");
        a.push(value);
        a.len() - 1
    }

    /// `bytes` appended to the buffer (4-byte aligned) as a new buffer view; its index.
    pub fn view(&mut self, bytes: &[u8]) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.push(
            "bufferViews",
            json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}),
        )
    }

    /// An accessor over a new view of `bytes`; its index.
    pub fn accessor(&mut self, bytes: &[u8], component: u32, ty: &str, count: usize) -> usize {
        let view = self.view(bytes);
        self.push(
            "accessors",
            json!({"bufferView": view, "componentType": component, "type": ty, "count": count}),
        )
    }

    pub fn f32s(&mut self, data: &[f32], ty: &str) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        let n = data.len() / components(ty);
        self.accessor(&bytes, FLOAT, ty, n)
    }

    /// Positions, with the `min`/`max` glTF requires.
    pub fn positions(&mut self, p: &[[f32; 3]]) -> usize {
        let flat: Vec<f32> = p.iter().flatten().copied().collect();
        let i = self.f32s(&flat, "VEC3");
        let mut min = [f32::MAX; 3];
        let mut max = [f32::MIN; 3];
        for v in p {
            for c in 0..3 {
                min[c] = min[c].min(v[c]);
                max[c] = max[c].max(v[c]);
            }
        }
        self.json["accessors"][i]["min"] = json!(min);
        self.json["accessors"][i]["max"] = json!(max);
        i
    }

    /// Unsigned integers of `component` type (`UNSIGNED_BYTE`, `_SHORT` or `_INT`; values
    /// truncated to the type).
    pub fn uints(&mut self, data: &[u32], component: u32, ty: &str) -> usize {
        let bytes: Vec<u8> = match component {
            UNSIGNED_BYTE => data.iter().map(|&x| x as u8).collect(),
            UNSIGNED_SHORT => data
                .iter()
                .flat_map(|&x| (x as u16).to_le_bytes())
                .collect(),
            _ => data.iter().flat_map(|&x| x.to_le_bytes()).collect(),
        };
        let n = data.len() / components(ty);
        self.accessor(&bytes, component, ty, n)
    }

    /// Weights as `component`: `FLOAT` as they are, `UNSIGNED_BYTE`/`_SHORT` normalized
    /// (`w · 255`, `w · 65535`, rounded).
    pub fn weights(&mut self, w: &[f32], component: u32) -> usize {
        match component {
            FLOAT => self.f32s(w, "VEC4"),
            c => {
                let max = if c == UNSIGNED_BYTE { 255.0 } else { 65535.0 };
                let q: Vec<u32> = w.iter().map(|&x| (x * max).round() as u32).collect();
                let i = self.uints(&q, c, "VEC4");
                self.json["accessors"][i]["normalized"] = json!(true);
                i
            }
        }
    }

    pub fn node(&mut self, node: Value) -> usize {
        self.push("nodes", node)
    }

    /// The JSON with `buffers[0]` as given (`uri` None: the GLB's chunk).
    fn json_with_buffer(&self, uri: Option<String>) -> Vec<u8> {
        let mut j = self.json.clone();
        let mut b = json!({"byteLength": self.bin.len()});
        if let Some(uri) = uri {
            b["uri"] = json!(uri);
        }
        if j["buffers"].as_array().is_some_and(|a| a.is_empty()) {
            j["buffers"] = json!([b]);
        }
        serde_json::to_vec(&j).expect("json")
    }

    /// A binary glTF: header, JSON chunk, BIN chunk.
    pub fn glb(&self) -> Vec<u8> {
        glb(&self.json_with_buffer(None), &self.bin)
    }

    /// A `.gltf`'s JSON whose buffer is the external file `bin_uri`.
    pub fn gltf_json(&self, bin_uri: &str) -> Vec<u8> {
        self.json_with_buffer(Some(bin_uri.to_string()))
    }

    /// A `.gltf`'s JSON with its buffer inline as a base64 `data:` URI.
    pub fn gltf_data_uri(&self) -> Vec<u8> {
        self.json_with_buffer(Some(format!(
            "data:application/octet-stream;base64,{}",
            base64(&self.bin)
        )))
    }
}

/// A GLB of `json` and `bin` (each chunk padded to 4 bytes: JSON with spaces, BIN with zeros).
pub fn glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let mut json = json.to_vec();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut bin = bin.to_vec();
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
    }
    out
}

pub fn components(ty: &str) -> usize {
    match ty {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" | "MAT2" => 4,
        "MAT3" => 9,
        "MAT4" => 16,
        _ => panic!("type {ty}"),
    }
}

/// Standard base64 with padding.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// How [`strip`] writes its character.
#[derive(Clone, Debug)]
pub struct Strip {
    /// Joints in the chain (`j0` at the origin, each next one `bone` higher).
    pub joints: usize,
    /// Length of each bone, in the joints' units.
    pub bone: f32,
    /// `JOINTS_0` component type.
    pub joint_type: u32,
    /// `WEIGHTS_0` component type.
    pub weight_type: u32,
    /// Every float weight multiplied by this (the loader must renormalise).
    pub weight_scale: f32,
    /// Write `inverseBindMatrices` (else absent: identity).
    pub ibms: bool,
    /// List `skin.joints` last joint first (not parents first), so that `JOINTS_0` indices
    /// need remapping.
    pub reversed: bool,
    /// Put the joint chain (and the mesh node) under an `Armature` node with this transform;
    /// `as_matrix`: written as a `matrix`, else as TRS.
    pub armature: Option<(glam::Mat4, bool)>,
    /// Write indices (else a non-indexed triangle list).
    pub indexed: bool,
}

impl Default for Strip {
    fn default() -> Self {
        Strip {
            joints: 2,
            bone: 1.0,
            joint_type: UNSIGNED_BYTE,
            weight_type: FLOAT,
            weight_scale: 1.0,
            ibms: true,
            reversed: false,
            armature: None,
            indexed: true,
        }
    }
}

/// The strip's rows: row `k` at height `k · bone`, vertices at x = -0.25·bone and +0.25·bone.
pub fn strip_positions(s: &Strip) -> Vec<[f32; 3]> {
    (0..=s.joints)
        .flat_map(|k| {
            let y = k as f32 * s.bone;
            [[-0.25 * s.bone, y, 0.0], [0.25 * s.bone, y, 0.0]]
        })
        .collect()
}

/// Each vertex's (chain joint, weight) pairs: row 0 on `j0`; row k (0 < k < n) half on
/// `j(k-1)`, half on `jk`; row n on the last joint.
pub fn strip_influences(s: &Strip) -> Vec<Vec<(usize, f32)>> {
    let n = s.joints;
    (0..=n)
        .flat_map(|k| {
            let w = if k == 0 {
                vec![(0, 1.0)]
            } else if k == n {
                vec![(n - 1, 1.0)]
            } else {
                vec![(k - 1, 0.5), (k, 0.5)]
            };
            [w.clone(), w]
        })
        .collect()
}

/// Two triangles a row, counter-clockwise seen from +Z.
pub fn strip_triangles(s: &Strip) -> Vec<[u32; 3]> {
    (0..s.joints as u32)
        .flat_map(|k| {
            let (a, b, c, d) = (2 * k, 2 * k + 1, 2 * k + 2, 2 * k + 3);
            [[a, b, d], [a, d, c]]
        })
        .collect()
}

/// The standard test character: a strip of `joints` rows of quads, skinned to a chain of
/// joints `j0`, `j1`, ... (nodes 1..=joints; node 0 is the skinned mesh node `Body`). Joint
/// k's skin slot is `k`, or `joints - 1 - k` when `reversed`.
pub fn strip(s: &Strip) -> Gltf {
    let mut g = Gltf::new();
    let n = s.joints;
    let slot = |k: usize| if s.reversed { n - 1 - k } else { k };
    let pos = strip_positions(s);
    let tris = strip_triangles(s);
    let p = g.positions(&pos);
    let mut j = Vec::new();
    let mut w = Vec::new();
    for inf in strip_influences(s) {
        for c in 0..4 {
            match inf.get(c) {
                Some(&(k, x)) => {
                    j.push(slot(k) as u32);
                    w.push(x * s.weight_scale);
                }
                None => {
                    j.push(0);
                    w.push(0.0);
                }
            }
        }
    }
    let ja = g.uints(&j, s.joint_type, "VEC4");
    let wa = g.weights(&w, s.weight_type);
    let mut prim = json!({"attributes": {"POSITION": p, "JOINTS_0": ja, "WEIGHTS_0": wa}});
    if s.indexed {
        let flat: Vec<u32> = tris.iter().flatten().copied().collect();
        prim["indices"] = json!(g.uints(&flat, UNSIGNED_SHORT, "SCALAR"));
    } else {
        let flat: Vec<[f32; 3]> = tris.iter().flatten().map(|&i| pos[i as usize]).collect();
        let mut jj = Vec::new();
        let mut ww = Vec::new();
        for t in tris.iter().flatten() {
            let v = *t as usize;
            jj.extend_from_slice(&j[4 * v..4 * v + 4]);
            ww.extend_from_slice(&w[4 * v..4 * v + 4]);
        }
        let p = g.positions(&flat);
        let ja = g.uints(&jj, s.joint_type, "VEC4");
        let wa = g.weights(&ww, s.weight_type);
        prim = json!({"attributes": {"POSITION": p, "JOINTS_0": ja, "WEIGHTS_0": wa}});
    }
    g.json["meshes"] = json!([{"name": "strip", "primitives": [prim]}]);
    g.node(json!({"name": "Body", "mesh": 0, "skin": 0}));
    for k in 0..n {
        let mut node = json!({"name": format!("j{k}")});
        if k > 0 {
            node["translation"] = json!([0.0, s.bone, 0.0]);
        }
        if k + 1 < n {
            node["children"] = json!([k + 2]);
        }
        g.node(node);
    }
    let mut skin_joints = vec![0usize; n];
    for k in 0..n {
        skin_joints[slot(k)] = k + 1;
    }
    let mut skin = json!({"name": "Rig", "joints": skin_joints});
    if s.ibms {
        let mut m = Vec::new();
        for &node in &skin_joints {
            let k = node - 1;
            let inv = glam::Mat4::from_translation(glam::Vec3::new(0.0, -(k as f32) * s.bone, 0.0));
            m.extend_from_slice(&inv.to_cols_array());
        }
        skin["inverseBindMatrices"] = json!(g.f32s(&m, "MAT4"));
    }
    g.json["skins"] = json!([skin]);
    match s.armature {
        None => g.json["scenes"][0]["nodes"] = json!([0, 1]),
        Some((m, as_matrix)) => {
            let mut arm = json!({"name": "Armature", "children": [0, 1]});
            if as_matrix {
                arm["matrix"] = json!(m.to_cols_array());
            } else {
                let (sc, r, t) = m.to_scale_rotation_translation();
                arm["scale"] = json!(sc.to_array());
                arm["rotation"] = json!(r.to_array());
                arm["translation"] = json!(t.to_array());
            }
            let a = g.node(arm);
            g.json["scenes"][0]["nodes"] = json!([a]);
        }
    }
    g
}

/// A larger character for the benchmark: `rows × cols` vertices in a vertical grid (two
/// triangles per cell), skinned to a chain of `joints` joints, each vertex half on the two
/// joints nearest its height. Node 0 is the mesh node, nodes 1..=joints the chain.
pub fn grid(rows: usize, cols: usize, joints: usize) -> Gltf {
    assert!(rows >= 2 && cols >= 2 && joints >= 2);
    let mut g = Gltf::new();
    let height = joints as f32;
    let mut pos = Vec::with_capacity(rows * cols);
    let (mut j, mut w) = (Vec::new(), Vec::new());
    for r in 0..rows {
        let y = height * r as f32 / (rows - 1) as f32;
        let k = (y as usize).min(joints - 1);
        let k1 = (k + 1).min(joints - 1);
        let f = y - k as f32;
        for c in 0..cols {
            pos.push([c as f32 / cols as f32, y, 0.0]);
            j.extend([k as u32, k1 as u32, 0, 0]);
            w.extend([1.0 - f * 0.5, f * 0.5, 0.0, 0.0]);
        }
    }
    let mut idx = Vec::with_capacity(6 * rows * cols);
    for r in 0..rows as u32 - 1 {
        for c in 0..cols as u32 - 1 {
            let a = r * cols as u32 + c;
            let (b, cc, d) = (a + 1, a + cols as u32, a + cols as u32 + 1);
            idx.extend([a, b, d, a, d, cc]);
        }
    }
    let p = g.positions(&pos);
    let ja = g.uints(&j, UNSIGNED_SHORT, "VEC4");
    let wa = g.weights(&w, UNSIGNED_BYTE);
    let ia = g.uints(&idx, UNSIGNED_INT, "SCALAR");
    g.json["meshes"] = json!([{"name": "grid", "primitives": [
        {"attributes": {"POSITION": p, "JOINTS_0": ja, "WEIGHTS_0": wa}, "indices": ia}]}]);
    g.node(json!({"name": "Grid", "mesh": 0, "skin": 0}));
    let mut m = Vec::new();
    for k in 0..joints {
        let mut node = json!({"name": format!("j{k}")});
        if k > 0 {
            node["translation"] = json!([0.0, 1.0, 0.0]);
        }
        if k + 1 < joints {
            node["children"] = json!([k + 2]);
        }
        g.node(node);
        m.extend(
            glam::Mat4::from_translation(glam::Vec3::new(0.0, -(k as f32), 0.0)).to_cols_array(),
        );
    }
    let ibm = g.f32s(&m, "MAT4");
    g.json["skins"] =
        json!([{"joints": (1..=joints).collect::<Vec<_>>(), "inverseBindMatrices": ibm}]);
    g.json["scenes"][0]["nodes"] = json!([0, 1]);
    g
}

// ---- Animations (tests/gltf_animation.rs) ----

/// One animation channel for [`Gltf::animation`]: the node, the path (`translation`,
/// `rotation`, `scale`, `weights`), the interpolation (`LINEAR`, `STEP`, `CUBICSPLINE`), the key
/// times and the output values, flat (VEC4 for rotations, SCALAR for weights, else VEC3;
/// `CUBICSPLINE`: in-tangent, value, out-tangent per key).
#[derive(Clone, Debug)]
pub struct AnimChannel {
    pub node: usize,
    pub path: &'static str,
    pub interpolation: &'static str,
    pub times: Vec<f32>,
    pub values: Vec<f32>,
}

impl AnimChannel {
    pub fn new(node: usize, path: &'static str, times: &[f32], values: &[f32]) -> AnimChannel {
        AnimChannel {
            node,
            path,
            interpolation: "LINEAR",
            times: times.to_vec(),
            values: values.to_vec(),
        }
    }

    pub fn with(mut self, interpolation: &'static str) -> AnimChannel {
        self.interpolation = interpolation;
        self
    }
}

/// The accessor type of an animation path's output.
pub fn anim_output_type(path: &str) -> &'static str {
    match path {
        "rotation" => "VEC4",
        "weights" => "SCALAR",
        _ => "VEC3",
    }
}

impl Gltf {
    /// Appends an animation named `name` (`None`: unnamed) with one sampler per channel, in
    /// order (channel `i` uses sampler `i`); its index. The input accessors carry the `min`
    /// and `max` glTF requires.
    pub fn animation(&mut self, name: Option<&str>, channels: &[AnimChannel]) -> usize {
        let mut samplers = Vec::new();
        let mut chans = Vec::new();
        for (i, c) in channels.iter().enumerate() {
            let input = self.f32s(&c.times, "SCALAR");
            if !c.times.is_empty() {
                let lo = c.times.iter().copied().fold(f32::INFINITY, f32::min);
                let hi = c.times.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                self.json["accessors"][input]["min"] = json!([lo]);
                self.json["accessors"][input]["max"] = json!([hi]);
            }
            let output = self.f32s(&c.values, anim_output_type(c.path));
            samplers
                .push(json!({"input": input, "output": output, "interpolation": c.interpolation}));
            chans.push(json!({"sampler": i, "target": {"node": c.node, "path": c.path}}));
        }
        let mut anim = json!({"channels": chans, "samplers": samplers});
        if let Some(name) = name {
            anim["name"] = json!(name);
        }
        if self.json.get("animations").is_none() {
            self.json["animations"] = json!([]);
        }
        self.push("animations", anim)
    }
}

/// [`strip`] with six influences a vertex over `JOINTS_0`/`WEIGHTS_0` and `JOINTS_1`/`WEIGHTS_1`:
/// joints 0, 1, 2, 3 weighing 0.3, 0.04, 0.2, 0.15, then 4, 5 weighing 0.25, 0.06 (the second
/// set's joint indices `UNSIGNED_SHORT`, the first's `UNSIGNED_BYTE`).
pub fn strip_with_six_influences(s: &Strip) -> Gltf {
    let mut gl = strip(s);
    let nv = 2 * (s.joints + 1);
    let (mut j0, mut w0, mut j1, mut w1) = (vec![], vec![], vec![], vec![]);
    for _ in 0..nv {
        j0.extend([0u32, 1, 2, 3]);
        w0.extend([0.3f32, 0.04, 0.2, 0.15]);
        j1.extend([4u32, 5, 0, 0]);
        w1.extend([0.25f32, 0.06, 0.0, 0.0]);
    }
    let attrs = [
        ("JOINTS_0", gl.uints(&j0, UNSIGNED_BYTE, "VEC4")),
        ("WEIGHTS_0", gl.f32s(&w0, "VEC4")),
        ("JOINTS_1", gl.uints(&j1, UNSIGNED_SHORT, "VEC4")),
        ("WEIGHTS_1", gl.f32s(&w1, "VEC4")),
    ];
    for (name, a) in attrs {
        gl.json["meshes"][0]["primitives"][0]["attributes"][name] = serde_json::json!(a);
    }
    gl
}
