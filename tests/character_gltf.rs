//! Skinned glTF 2.0 characters (`vkskin::character::gltf`): small files written here
//! (`tests/common/gltf.rs`), in GLB, `.gltf` + `.bin` and `data:` URI form; every refusal is
//! one line naming the file and the glTF object; and the Godot male base mesh from the shared
//! assets, when they are there.

mod common;

use std::path::{Path, PathBuf};

use common::gltf::{self as g, strip, Gltf, Strip};
use glam::{Mat4, Quat, Vec3};
use serde_json::json;
use vkskin::character::gltf::{load, parse};
use vkskin::character::Character;
use vkskin::mesh::blend::{joint_from_bind, linear_palette, prepare_blend, skin_linear};

const FILE: &str = "t.glb";

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("character_gltf-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn read(gltf: &Gltf) -> Character {
    parse(&gltf.glb(), FILE, None, None).unwrap_or_else(|e| panic!("{e}"))
}

/// The error for `bytes`, checked to be one line starting with the file's name.
fn error_of(bytes: &[u8], node: Option<&str>) -> String {
    match parse(bytes, FILE, None, node) {
        Ok(_) => panic!("read without an error"),
        Err(e) => {
            let e = e.to_string();
            assert!(!e.contains('\n'), "one line: {e}");
            assert!(e.starts_with("t.glb: "), "names the file: {e}");
            e
        }
    }
}

fn error(gltf: &Gltf) -> String {
    error_of(&gltf.glb(), None)
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-5
}

fn assert_positions(got: &[Vec3], want: &[Vec3]) {
    assert_eq!(got.len(), want.len());
    for (i, (a, b)) in got.iter().zip(want).enumerate() {
        assert!(close(*a, *b), "vertex {i}: {a} != {b}");
    }
}

/// The strip as read, checked against what `strip` wrote: joint names, bind positions, the
/// mesh (in `world` of the mesh space), weights.
fn check_strip(c: &Character, s: &Strip, world: Mat4) {
    let n = s.joints;
    let names: Vec<&str> = c.skeleton.joints.iter().map(|j| j.name.as_str()).collect();
    let want: Vec<String> = (0..n).map(|k| format!("j{k}")).collect();
    assert_eq!(names, want, "parents first, whatever the skin's order");
    for (k, p) in c.joint_positions().iter().enumerate() {
        let want = if s.ibms {
            world.transform_point3(Vec3::new(0.0, k as f32 * s.bone, 0.0))
        } else {
            // No IBMs: every joint was bound at the mesh's origin.
            world.transform_point3(Vec3::ZERO)
        };
        assert!(close(*p, want), "joint {k}: {p} != {want}");
    }
    for (k, j) in c.skeleton.joints.iter().enumerate() {
        assert_eq!(j.parent, k.checked_sub(1), "a chain");
    }
    let pos: Vec<Vec3> = g::strip_positions(s)
        .iter()
        .map(|&p| world.transform_point3(Vec3::from_array(p)))
        .collect();
    let tris = g::strip_triangles(s);
    let inf = g::strip_influences(s);
    if s.indexed {
        assert_positions(&c.mesh.positions, &pos);
        assert_eq!(c.mesh.triangles, tris);
        for (v, w) in c.weights.iter().enumerate() {
            let got: Vec<(u32, f32)> = w.influences().collect();
            assert_eq!(got.len(), inf[v].len(), "vertex {v}: {got:?}");
            for (&(j, x), &(wj, wx)) in got.iter().zip(&inf[v]) {
                assert_eq!(j as usize, wj, "vertex {v}");
                assert!((x - wx).abs() < 2e-3, "vertex {v}: weight {x} != {wx}");
            }
            let sum: f32 = w.weights.iter().sum();
            assert!((sum - 1.0).abs() < 1e-6, "vertex {v}: sum {sum}");
        }
    } else {
        let flat: Vec<Vec3> = tris.iter().flatten().map(|&i| pos[i as usize]).collect();
        assert_positions(&c.mesh.positions, &flat);
        assert_eq!(c.mesh.triangles.len(), tris.len());
    }
}

#[test]
fn a_two_joint_strip_in_glb() {
    let s = Strip::default();
    let c = read(&strip(&s));
    check_strip(&c, &s, Mat4::IDENTITY);
    assert_eq!(c.name, FILE);
    assert!(c.warnings.is_empty(), "{:?}", c.warnings);
    // The root has six channels, the other joint three (BVH form).
    assert_eq!(c.skeleton.joints[0].channels.len(), 6);
    assert_eq!(c.skeleton.joints[1].channels.len(), 3);
    // One end site past the leaf, along its bone, as far as the vertices it carries reach
    // (the top of the strip), and at least half the parent bone.
    assert_eq!(c.skeleton.end_sites.len(), 1);
    assert_eq!(c.skeleton.end_sites[0].parent, 1);
    let joint = c.joint_positions()[1];
    let reach = c
        .mesh
        .positions
        .iter()
        .zip(&c.weights)
        .filter(|(_, w)| w.strongest() == 1)
        .map(|(p, _)| p.y - joint.y)
        .fold(0.0f32, f32::max);
    assert!(reach >= 0.5, "the strip reaches {reach} past its top joint");
    assert!(close(
        c.skeleton.end_sites[0].offset,
        Vec3::new(0.0, reach, 0.0)
    ));
}

#[test]
fn the_same_strip_as_gltf_with_bin_and_as_a_data_uri() {
    let s = Strip::default();
    let gl = strip(&s);
    let dir = scratch("bin");
    std::fs::write(dir.join("strip.gltf"), gl.gltf_json("strip%20data.bin")).expect("write");
    std::fs::write(dir.join("strip data.bin"), &gl.bin).expect("write");
    let c = load(&dir.join("strip.gltf"), None).unwrap_or_else(|e| panic!("{e}"));
    check_strip(&c, &s, Mat4::IDENTITY);
    let from_glb = read(&gl);
    assert_eq!(c.mesh, from_glb.mesh);
    assert_eq!(c.weights, from_glb.weights);
    assert_eq!(c.skeleton, from_glb.skeleton);

    let c = parse(&gl.gltf_data_uri(), "t.gltf", None, None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(c.mesh, from_glb.mesh);
    assert_eq!(c.weights, from_glb.weights);

    // The same .gltf without a folder to look in: the external buffer is an error.
    let e = parse(&gl.gltf_json("strip.bin"), "t.gltf", None, None).unwrap_err();
    assert!(e.to_string().starts_with("t.gltf: buffers[0]"), "{e}");
}

#[test]
fn a_missing_bin_is_named() {
    let gl = strip(&Strip::default());
    let dir = scratch("missing-bin");
    let path = dir.join("strip.gltf");
    std::fs::write(&path, gl.gltf_json("strip.bin")).expect("write");
    let e = load(&path, None).unwrap_err().to_string();
    assert!(!e.contains('\n'), "{e}");
    assert!(
        e.starts_with(&format!("{}: buffers[0]: ", path.display())),
        "{e}"
    );
    assert!(e.contains("strip.bin"), "names the .bin: {e}");
    // A buffer outside the .gltf's folder is refused before anything is opened.
    std::fs::write(&path, gl.gltf_json("../secret.bin")).expect("write");
    let e = load(&path, None).unwrap_err().to_string();
    assert!(
        e.contains("buffers[0].uri \"../secret.bin\": a path that climbs out"),
        "{e}"
    );
    std::fs::write(&path, gl.gltf_json("/etc/hostname")).expect("write");
    let e = load(&path, None).unwrap_err().to_string();
    assert!(e.contains("an absolute path"), "{e}");
    std::fs::write(&path, gl.gltf_json("https://example.com/x.bin")).expect("write");
    let e = load(&path, None).unwrap_err().to_string();
    assert!(e.contains("a URI with a scheme"), "{e}");
}

#[test]
fn a_bin_shorter_than_its_byte_length() {
    let gl = strip(&Strip::default());
    let dir = scratch("short-bin");
    let path = dir.join("strip.gltf");
    std::fs::write(&path, gl.gltf_json("strip.bin")).expect("write");
    std::fs::write(dir.join("strip.bin"), &gl.bin[..gl.bin.len() - 4]).expect("write");
    let e = load(&path, None).unwrap_err().to_string();
    assert!(e.contains("buffers[0]: byteLength is"), "{e}");
    assert!(e.contains("buffer too short"), "{e}");
}

#[test]
fn u8_and_u16_joints_read_the_same() {
    let a = read(&strip(&Strip::default()));
    let s = Strip {
        joint_type: g::UNSIGNED_SHORT,
        ..Strip::default()
    };
    let b = read(&strip(&s));
    check_strip(&b, &s, Mat4::IDENTITY);
    assert_eq!(a.weights, b.weights);
}

#[test]
fn float_unorm8_and_unorm16_weights_are_renormalised() {
    for (weight_type, weight_scale) in [
        (g::FLOAT, 1.0),
        (g::FLOAT, 3.0),         // sums of 3: renormalised to 1
        (g::FLOAT, 0.2),         // sums of 0.2
        (g::UNSIGNED_BYTE, 1.0), // 128 + 128 = 256/255 for the half-half rows
        (g::UNSIGNED_SHORT, 1.0),
        (g::UNSIGNED_BYTE, 0.5),
    ] {
        let s = Strip {
            joints: 3,
            weight_type,
            weight_scale,
            ..Strip::default()
        };
        let c = read(&strip(&s));
        check_strip(&c, &s, Mat4::IDENTITY);
    }
}

#[test]
fn joints_listed_children_first_are_remapped() {
    let s = Strip {
        joints: 4,
        reversed: true,
        ..Strip::default()
    };
    let c = read(&strip(&s));
    check_strip(&c, &s, Mat4::IDENTITY);
}

#[test]
fn absent_inverse_bind_matrices_are_identity() {
    let s = Strip {
        ibms: false,
        ..Strip::default()
    };
    let c = read(&strip(&s));
    check_strip(&c, &s, Mat4::IDENTITY);
    // Both joints at the origin: a bone of length 0, so no end site.
    assert!(c.skeleton.end_sites.is_empty());
}

#[test]
fn a_non_indexed_strip() {
    let s = Strip {
        indexed: false,
        ..Strip::default()
    };
    let c = read(&strip(&s));
    check_strip(&c, &s, Mat4::IDENTITY);
}

/// Blender's centimetre rig: the armature node rotated and scaled by 0.01. Positions and
/// joints come out in the scene's world (metres), whether the armature's transform is TRS or a
/// matrix.
#[test]
fn an_armature_with_rotation_and_centimetres_comes_out_in_world() {
    let arm = Mat4::from_scale_rotation_translation(
        Vec3::splat(0.01),
        Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
        Vec3::new(1.0, 2.0, 3.0),
    );
    for as_matrix in [false, true] {
        let s = Strip {
            bone: 100.0,
            armature: Some((arm, as_matrix)),
            ..Strip::default()
        };
        let c = read(&strip(&s));
        check_strip(&c, &s, arm);
        // The strip rose along the armature's +Y, 2 m (200 cm): now along world +Z.
        let (lo, hi) = c.mesh.bounds();
        assert!((hi.z - lo.z - 2.0).abs() < 1e-5, "{lo} {hi}");
        assert!((c.joint_positions()[1] - Vec3::new(1.0, 2.0, 4.0)).length() < 1e-5);
    }
}

/// A mirroring armature (scale -1 on X) keeps the triangles facing out: their winding is
/// swapped with the mirror.
#[test]
fn a_mirroring_armature_swaps_the_winding() {
    let arm = Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0));
    let s = Strip {
        armature: Some((arm, true)),
        ..Strip::default()
    };
    let c = read(&strip(&s));
    let t = c.mesh.triangles[0];
    let p = |i: u32| c.mesh.positions[i as usize];
    let n = (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0]));
    assert!(n.z > 0.0, "still facing +Z: {n}");
}

/// Posing the read skeleton the BVH way moves the strip as the glTF skin would: the top row
/// (weight 1 on the last joint) turns about that joint, the rest stays.
#[test]
fn the_rest_palette_gives_back_the_input_and_a_pose_moves_the_top() {
    let s = Strip::default();
    let c = read(&strip(&s));
    let rest = c.skeleton.rest_world();
    let verts = prepare_blend(&c.mesh.positions, &c.weights).expect("blend vertices");
    let back = skin_linear(&verts, &linear_palette(&rest, &joint_from_bind(&rest)));
    assert_positions(&back, &c.mesh.positions);

    let r = Mat4::from_rotation_z(std::f32::consts::FRAC_PI_2);
    let tip = c.joint_positions()[1];
    let world = vec![rest[0], Mat4::from_translation(tip) * r];
    let posed = skin_linear(&verts, &linear_palette(&world, &joint_from_bind(&rest)));
    // What the glTF skin does with these weights: Σ w · (joint's motion) · v, with j0 still
    // and j1 turned about its own position.
    let motion = [Mat4::IDENTITY, world[1] * Mat4::from_translation(-tip)];
    for (v, (p, inf)) in c
        .mesh
        .positions
        .iter()
        .zip(g::strip_influences(&s))
        .enumerate()
    {
        let want: Vec3 = inf
            .iter()
            .map(|&(j, w)| w * motion[j].transform_point3(*p))
            .sum();
        assert!(close(posed[v], want), "vertex {v}: {} != {want}", posed[v]);
    }
}

/// Five influences over JOINTS_0/WEIGHTS_0 and JOINTS_1/WEIGHTS_1: the four strongest are
/// kept, renormalised, with one warning.
#[test]
fn joints_1_keeps_the_four_strongest() {
    let s = Strip {
        joints: 6,
        ..Strip::default()
    };
    let mut gl = common::gltf::strip_with_six_influences(&s);
    let c = read(&gl);
    assert_eq!(c.warnings.len(), 1, "{:?}", c.warnings);
    assert!(
        c.warnings[0].starts_with("t.glb: 14 vertices have more than 4"),
        "{:?}",
        c.warnings
    );
    let total = 0.3 + 0.25 + 0.2 + 0.15;
    for w in &c.weights {
        assert_eq!(w.joints, [0, 4, 2, 3]);
        for (got, want) in w.weights.iter().zip([0.3, 0.25, 0.2, 0.15]) {
            assert!((got - want / total).abs() < 1e-6, "{:?}", w.weights);
        }
    }
    // JOINTS_1 without WEIGHTS_1 is an error.
    gl.json["meshes"][0]["primitives"][0]["attributes"]
        .as_object_mut()
        .expect("attributes")
        .remove("WEIGHTS_1");
    assert_eq!(
        error(&gl),
        "t.glb: meshes[0].primitives[0]: JOINTS_1 without WEIGHTS_1"
    );
}

fn two_skinned_nodes() -> Gltf {
    let mut gl = strip(&Strip::default());
    // A second skinned node, on a second mesh with the first one's accessors minus the last
    // triangle row.
    let mut mesh = gl.json["meshes"][0].clone();
    let idx: Vec<u32> = g::strip_triangles(&Strip::default())[..2]
        .iter()
        .flatten()
        .copied()
        .collect();
    mesh["primitives"][0]["indices"] = json!(gl.uints(&idx, g::UNSIGNED_BYTE, "SCALAR"));
    gl.json["meshes"].as_array_mut().expect("meshes").push(mesh);
    gl.node(json!({"name": "Hair", "mesh": 1, "skin": 0}));
    gl.node(json!({"name": "Lamp", "mesh": 1}));
    gl
}

#[test]
fn the_node_choice() {
    let gl = two_skinned_nodes();
    let first = read(&gl);
    assert_eq!(first.mesh.triangles.len(), 4);
    assert!(
        first
            .notes
            .iter()
            .any(|n| n.contains("other skinned nodes, not read: nodes[3] \"Hair\"")),
        "{:?}",
        first.notes
    );
    let hair = parse(&gl.glb(), FILE, None, Some("Hair")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(hair.mesh.triangles.len(), 2);
    let body = parse(&gl.glb(), FILE, None, Some("Body")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(body.mesh, first.mesh);
    assert_eq!(
        error_of(&gl.glb(), Some("Head")),
        "t.glb: no node is named \"Head\"; the skinned ones: nodes[0] \"Body\", nodes[3] \"Hair\""
    );
    assert_eq!(
        error_of(&gl.glb(), Some("Lamp")),
        "t.glb: nodes[4] \"Lamp\" has a mesh but no skin; give a node with a skinned mesh"
    );
    assert_eq!(
        error_of(&gl.glb(), Some("j0")),
        "t.glb: nodes[1] \"j0\" has neither a mesh nor a skin; give a node with a skinned mesh"
    );
}

#[test]
fn ignored_things_are_one_note() {
    let mut gl = strip(&Strip::default());
    gl.json["materials"] = json!([{"name": "skin"}, {"name": "eyes"}]);
    gl.json["animations"] = json!([{"channels": [], "samplers": []}]);
    let c = read(&gl);
    assert_eq!(c.notes, ["t.glb: ignored: 2 materials, 1 animation"]);
}

#[test]
fn a_sparse_accessor_is_read() {
    let s = Strip::default();
    let mut gl = strip(&s);
    // POSITION as all zeros, then every vertex substituted by the sparse part.
    let pos = g::strip_positions(&s);
    let idx: Vec<u32> = (0..pos.len() as u32).collect();
    let iv = gl.view(
        &idx.iter()
            .flat_map(|i| (*i as u16).to_le_bytes())
            .collect::<Vec<u8>>(),
    );
    let vv = gl.view(
        &pos.iter()
            .flatten()
            .flat_map(|x| x.to_le_bytes())
            .collect::<Vec<u8>>(),
    );
    let a = gl.json["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .expect("index") as usize;
    let acc = &mut gl.json["accessors"][a];
    acc.as_object_mut().expect("accessor").remove("bufferView");
    acc["sparse"] = json!({"count": pos.len(),
        "indices": {"bufferView": iv, "componentType": g::UNSIGNED_SHORT},
        "values": {"bufferView": vv}});
    let c = read(&gl);
    check_strip(&c, &s, Mat4::IDENTITY);
    // A sparse index past the count.
    let mut bad = gl.clone();
    let iv = bad.view(&[0, 0, 1, 0, 9, 0]);
    bad.json["accessors"][a]["sparse"]["count"] = json!(3);
    bad.json["accessors"][a]["sparse"]["indices"]["bufferView"] = json!(iv);
    assert_eq!(
        error(&bad),
        "t.glb: meshes[0].primitives[0]: POSITION (accessors[0]): sparse.indices[2] is 9, but \
         the accessor has 6 elements"
    );
}

#[test]
fn a_lines_primitive_is_skipped_with_a_warning() {
    let mut gl = strip(&Strip::default());
    let mut lines = gl.json["meshes"][0]["primitives"][0].clone();
    lines["mode"] = json!(1);
    gl.json["meshes"][0]["primitives"]
        .as_array_mut()
        .expect("primitives")
        .push(lines);
    let c = read(&gl);
    assert_eq!(c.mesh.triangles.len(), 4);
    assert_eq!(
        c.warnings,
        ["t.glb: skipped 1 primitive(s) that are not TRIANGLES: meshes[0].primitives[1] (LINES)"]
    );
    // Only lines: nothing left.
    gl.json["meshes"][0]["primitives"][0]["mode"] = json!(3);
    assert_eq!(error(&gl), "t.glb: meshes[0] has no TRIANGLES primitive");
}

#[test]
fn two_primitives_are_merged() {
    let mut gl = strip(&Strip::default());
    // A second primitive with accessors of its own (copies, over the same views).
    let mut p = gl.json["meshes"][0]["primitives"][0].clone();
    for attr in ["POSITION", "JOINTS_0", "WEIGHTS_0"] {
        let a = p["attributes"][attr].as_u64().expect("index") as usize;
        let copy = gl.json["accessors"][a].clone();
        let accessors = gl.json["accessors"].as_array_mut().expect("accessors");
        accessors.push(copy);
        p["attributes"][attr] = json!(accessors.len() - 1);
    }
    gl.json["meshes"][0]["primitives"]
        .as_array_mut()
        .expect("primitives")
        .push(p);
    let c = read(&gl);
    assert_eq!(c.mesh.positions.len(), 12);
    assert_eq!(c.mesh.triangles.len(), 8);
    assert_eq!(c.mesh.triangles[4], [6, 7, 9]);
    assert_eq!(c.mesh.groups.len(), 2);
    assert_eq!(c.weights.len(), 12);
}

// ---- Errors: one line, naming the file and the object ----

/// The strip with one accessor replaced by `data` (an accessor index of attribute `attr`).
fn with_attribute(gl: &mut Gltf, attr: &str, a: usize) {
    gl.json["meshes"][0]["primitives"][0]["attributes"][attr] = json!(a);
}

fn without_attribute(attr: &str) -> Gltf {
    let mut gl = strip(&Strip::default());
    gl.json["meshes"][0]["primitives"][0]["attributes"]
        .as_object_mut()
        .expect("attributes")
        .remove(attr);
    gl
}

fn weights_with(v: usize, w: [f32; 4]) -> Gltf {
    let s = Strip::default();
    let mut gl = strip(&s);
    let mut all = Vec::new();
    for inf in g::strip_influences(&s) {
        let mut x = [0.0f32; 4];
        for (c, (_, wt)) in inf.iter().enumerate() {
            x[c] = *wt;
        }
        all.extend(x);
    }
    all[4 * v..4 * v + 4].copy_from_slice(&w);
    let a = gl.f32s(&all, "VEC4");
    with_attribute(&mut gl, "WEIGHTS_0", a);
    gl
}

#[test]
fn not_gltf_at_all() {
    assert_eq!(
        error_of(b"v 0 0 0\nf 1 2 3\n", None),
        "t.glb: not a glTF file: neither a GLB (which starts with \"glTF\") nor glTF JSON \
         (which starts with '{')"
    );
    assert_eq!(
        error_of(b"", None),
        "t.glb: not a glTF file: neither a GLB (which starts with \"glTF\") nor glTF JSON \
         (which starts with '{')"
    );
    let e = error_of(b"{\"hello\": 1}", None);
    assert!(
        e.starts_with("t.glb: not glTF 2.0 JSON: missing field `asset`"),
        "{e}"
    );
    let e = error_of(br#"{"asset": {"version": "1.0"}}"#, None);
    assert_eq!(e, "t.glb: asset.version is \"1.0\"; vkskin reads glTF 2.0");
    let e = error_of(b"glTF\x02\0\0", None);
    assert_eq!(
        e,
        "t.glb: GLB header cut short: 7 bytes, a GLB header has 12"
    );
    // A header claiming more bytes than there are, and a chunk claiming more.
    let mut glb = strip(&Strip::default()).glb();
    let real = glb.len();
    glb[8..12].copy_from_slice(&(real as u32 + 100).to_le_bytes());
    let e = error_of(&glb, None);
    assert_eq!(
        e,
        format!(
            "t.glb: the GLB header gives a length of {} bytes, but the file has {real}",
            real + 100
        )
    );
    let mut glb = strip(&Strip::default()).glb();
    glb[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    let e = error_of(&glb, None);
    assert!(
        e.starts_with("t.glb: GLB chunk at byte 12 claims 4294967295 bytes"),
        "{e}"
    );
    let mut glb = strip(&Strip::default()).glb();
    glb[4] = 1;
    assert_eq!(
        error_of(&glb, None),
        "t.glb: GLB version 1; vkskin reads glTF 2.0 (GLB version 2)"
    );
}

#[test]
fn no_skinned_mesh() {
    let mut gl = strip(&Strip::default());
    gl.json["nodes"][0]
        .as_object_mut()
        .expect("node")
        .remove("skin");
    assert_eq!(
        error(&gl),
        "t.glb: no skinned mesh: no node has both a mesh and a skin (the file has 1 mesh, 1 \
         node with a mesh but no skin, and 1 skin); export the mesh with its armature"
    );
}

#[test]
fn missing_attributes() {
    assert_eq!(
        error(&without_attribute("POSITION")),
        "t.glb: meshes[0].primitives[0]: no POSITION attribute"
    );
    assert_eq!(
        error(&without_attribute("JOINTS_0")),
        "t.glb: meshes[0].primitives[0]: WEIGHTS_0 without JOINTS_0"
    );
    assert_eq!(
        error(&without_attribute("WEIGHTS_0")),
        "t.glb: meshes[0].primitives[0]: JOINTS_0 without WEIGHTS_0"
    );
    let mut gl = without_attribute("WEIGHTS_0");
    gl.json["meshes"][0]["primitives"][0]["attributes"]
        .as_object_mut()
        .expect("attributes")
        .remove("JOINTS_0");
    assert_eq!(
        error(&gl),
        "t.glb: meshes[0].primitives[0]: no JOINTS_0 and WEIGHTS_0 attributes: the mesh is not \
         skinned"
    );
}

#[test]
fn u32_joints_and_other_wrong_types() {
    let s = Strip {
        joint_type: g::UNSIGNED_INT,
        ..Strip::default()
    };
    assert_eq!(
        error(&strip(&s)),
        "t.glb: meshes[0].primitives[0]: JOINTS_0 has component type UNSIGNED_INT; glTF \
         allows UNSIGNED_BYTE or UNSIGNED_SHORT"
    );
    let mut gl = strip(&Strip::default());
    let a = gl.uints(&[0; 12], g::UNSIGNED_INT, "VEC4");
    with_attribute(&mut gl, "WEIGHTS_0", a);
    assert_eq!(
        error(&gl),
        "t.glb: meshes[0].primitives[0]: WEIGHTS_0 has component type UNSIGNED_INT; glTF \
         allows FLOAT, UNSIGNED_BYTE or UNSIGNED_SHORT"
    );
    let mut gl = strip(&Strip::default());
    let a = gl.f32s(&[0.0; 18], "VEC3");
    with_attribute(&mut gl, "WEIGHTS_0", a);
    assert_eq!(
        error(&gl),
        "t.glb: meshes[0].primitives[0]: WEIGHTS_0 has type VEC3; glTF wants VEC4"
    );
    let mut gl = strip(&Strip::default());
    gl.json["skins"][0]["inverseBindMatrices"] = json!(0);
    assert_eq!(
        error(&gl),
        "t.glb: skins[0].inverseBindMatrices has type VEC3; glTF wants MAT4"
    );
}

#[test]
fn a_joint_index_out_of_range() {
    let mut gl = strip(&Strip::default());
    let mut j = vec![0u32; 24];
    j[8] = 2; // vertex 2, first slot, weight 0.5: skins[0] has 2 joints
    let a = gl.uints(&j, g::UNSIGNED_BYTE, "VEC4");
    with_attribute(&mut gl, "JOINTS_0", a);
    assert_eq!(
        error(&gl),
        "t.glb: meshes[0].primitives[0]: JOINTS_0 of vertex 2 is 2, but skins[0] has 2 joints"
    );
    // Out of range where the weight is 0: ignored (exporters pad unused slots).
    let mut gl = strip(&Strip::default());
    let mut j = vec![0u32; 24];
    j[3] = 200;
    let a = gl.uints(&j, g::UNSIGNED_BYTE, "VEC4");
    with_attribute(&mut gl, "JOINTS_0", a);
    read(&gl);
}

#[test]
fn bad_weights() {
    for (w, shown) in [
        ([-0.5, 1.5, 0.0, 0.0], "-0.5"),
        ([f32::NAN, 1.0, 0.0, 0.0], "NaN"),
        ([f32::INFINITY, 1.0, 0.0, 0.0], "inf"),
    ] {
        assert_eq!(
            error(&weights_with(3, w)),
            format!(
                "t.glb: meshes[0].primitives[0]: WEIGHTS_0 of vertex 3 is {shown}; weights \
                 must be finite and at least 0"
            )
        );
    }
    assert_eq!(
        error(&weights_with(5, [0.0; 4])),
        "t.glb: meshes[0].primitives[0]: vertex 5 has all its weights 0 (WEIGHTS_0): it \
         follows no joint"
    );
}

#[test]
fn non_finite_positions_and_matrices() {
    let s = Strip::default();
    let mut gl = strip(&s);
    let mut p = g::strip_positions(&s);
    p[4][1] = f32::NAN;
    let a = gl.positions(&p);
    with_attribute(&mut gl, "POSITION", a);
    assert_eq!(
        error(&gl),
        "t.glb: meshes[0].primitives[0]: POSITION of vertex 4 is not finite ([-0.25, NaN, 0])"
    );
    let mut gl = strip(&s);
    let mut m = Mat4::IDENTITY.to_cols_array().to_vec();
    m.extend(Mat4::IDENTITY.to_cols_array());
    m[17] = f32::INFINITY;
    let a = gl.f32s(&m, "MAT4");
    gl.json["skins"][0]["inverseBindMatrices"] = json!(a);
    assert_eq!(
        error(&gl),
        "t.glb: skins[0].inverseBindMatrices[1] (joint nodes[2] \"j1\") is not finite"
    );
    // serde_json writes no NaN, so a node's non-finite matrix is written as a huge number
    // that is infinite as an f32.
    let mut gl = strip(&s);
    gl.json["nodes"][1]["matrix"] = json!([1e39, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
    assert_eq!(error(&gl), "t.glb: nodes[1].matrix is not finite");
    let mut gl = strip(&s);
    gl.json["nodes"][1]["rotation"] = json!([0, 0, 0, 0]);
    assert_eq!(
        error(&gl),
        "t.glb: nodes[1].rotation has length 0: not a rotation"
    );
}

#[test]
fn a_singular_inverse_bind_matrix() {
    let mut gl = strip(&Strip::default());
    let mut m = Mat4::IDENTITY.to_cols_array().to_vec();
    m.extend([0.0; 16]);
    let a = gl.f32s(&m, "MAT4");
    gl.json["skins"][0]["inverseBindMatrices"] = json!(a);
    assert_eq!(
        error(&gl),
        "t.glb: skins[0].inverseBindMatrices[1] (joint nodes[2] \"j1\") is singular (not \
         invertible)"
    );
    // Fewer matrices than joints.
    let mut gl = strip(&Strip::default());
    let a = gl.f32s(&Mat4::IDENTITY.to_cols_array(), "MAT4");
    gl.json["skins"][0]["inverseBindMatrices"] = json!(a);
    assert_eq!(
        error(&gl),
        format!("t.glb: skins[0].inverseBindMatrices (accessors[{a}]) has 1 matrices for 2 joints")
    );
}

#[test]
fn buffers_too_short() {
    // An accessor claiming a huge count over a short buffer: refused before allocating.
    let mut gl = strip(&Strip::default());
    gl.json["accessors"][0]["count"] = json!(1u64 << 60);
    let e = error(&gl);
    assert!(
        e.starts_with(
            "t.glb: meshes[0].primitives[0]: POSITION (accessors[0]): 1152921504606846976 \
             elements of 12 bytes"
        ),
        "{e}"
    );
    assert!(e.ends_with("buffer too short"), "{e}");
    // The same with no bufferView (zeros): bounded by the file's size.
    let mut gl = strip(&Strip::default());
    gl.json["accessors"][0]
        .as_object_mut()
        .expect("a")
        .remove("bufferView");
    gl.json["accessors"][0]["count"] = json!(1u64 << 40);
    let e = error(&gl);
    assert!(
        e.contains("elements with no bufferView: more than a"),
        "{e}"
    );
    // A buffer view past its buffer.
    let mut gl = strip(&Strip::default());
    gl.json["bufferViews"][0]["byteOffset"] = json!(1u64 << 62);
    let e = error(&gl);
    assert!(e.starts_with("t.glb: bufferViews[0]: "), "{e}");
    assert!(e.ends_with("buffer too short"), "{e}");
    // byteLength past the GLB's BIN chunk.
    let mut gl = strip(&Strip::default());
    gl.json["buffers"] = json!([{"byteLength": gl.bin.len() + 100}]);
    let e = error(&gl);
    assert!(e.starts_with("t.glb: buffers[0]: byteLength is"), "{e}");
    assert!(e.contains("the GLB's BIN chunk"), "{e}");
}

#[test]
fn required_extensions() {
    for (ext, why) in [
        ("KHR_draco_mesh_compression", "Draco"),
        ("EXT_meshopt_compression", "meshopt"),
        ("EXT_future_thing", "an extension vkskin does not read"),
    ] {
        let mut gl = strip(&Strip::default());
        gl.json["extensionsRequired"] = json!(["KHR_materials_unlit", ext]);
        let e = error(&gl);
        assert!(
            e.starts_with(&format!("t.glb: extensionsRequired[1]: \"{ext}\" (")),
            "{e}"
        );
        assert!(e.contains(why), "{e}");
        assert!(e.ends_with("; vkskin cannot read this file"), "{e}");
    }
    // Quantized positions are read.
    let mut gl = strip(&Strip::default());
    gl.json["extensionsRequired"] = json!(["KHR_mesh_quantization"]);
    let p: Vec<u32> = g::strip_positions(&Strip::default())
        .iter()
        .flatten()
        .map(|&x| (x * 4.0 + 10.0) as u32)
        .collect();
    let a = gl.uints(&p, g::UNSIGNED_SHORT, "VEC3");
    with_attribute(&mut gl, "POSITION", a);
    let c = read(&gl);
    assert_eq!(c.mesh.positions[3], Vec3::new(11.0, 14.0, 10.0));
}

#[test]
fn skins_without_joints_and_with_too_many() {
    let mut gl = strip(&Strip::default());
    gl.json["skins"][0]["joints"] = json!([]);
    assert_eq!(error(&gl), "t.glb: skins[0] has no joints");
    gl.json["skins"][0]["joints"] = json!(vec![1; 65_537]);
    assert_eq!(
        error(&gl),
        "t.glb: skins[0] has 65537 joints; vkskin skins at most 65536 (16-bit joint indices)"
    );
    gl.json["skins"][0]["joints"] = json!([1, 2, 1]);
    assert_eq!(
        error(&gl),
        "t.glb: skins[0].joints lists nodes[1] twice (joints[0] and joints[2])"
    );
    gl.json["skins"][0]["joints"] = json!([1, 4_000_000_000u64]);
    assert_eq!(
        error(&gl),
        "t.glb: skins[0].joints[1] is 4000000000, but the file has 3 nodes"
    );
}

#[test]
fn hostile_indices_and_node_graphs() {
    // An accessor index far out of range.
    let mut gl = strip(&Strip::default());
    with_attribute(&mut gl, "POSITION", 4_000_000_000);
    assert_eq!(
        error(&gl),
        "t.glb: meshes[0].primitives[0]: POSITION: accessors[4000000000] does not exist (the \
         file has 5 accessors)"
    );
    // A triangle index past the vertices.
    let mut gl = strip(&Strip::default());
    let a = gl.uints(&[0, 1, 600], g::UNSIGNED_SHORT, "SCALAR");
    gl.json["meshes"][0]["primitives"][0]["indices"] = json!(a);
    assert_eq!(
        error(&gl),
        "t.glb: meshes[0].primitives[0]: indices[2] is 600, but POSITION has 6 vertices"
    );
    let a = gl.uints(&[0, 1, 2, 3], g::UNSIGNED_SHORT, "SCALAR");
    gl.json["meshes"][0]["primitives"][0]["indices"] = json!(a);
    assert_eq!(
        error(&gl),
        "t.glb: meshes[0].primitives[0]: 4 indices is not a multiple of 3 (TRIANGLES)"
    );
    // A cycle j0 -> j1 -> j0.
    let mut gl = strip(&Strip::default());
    gl.json["nodes"][2]["children"] = json!([1]);
    let e = error(&gl);
    assert!(
        e.ends_with("is its own ancestor: the nodes' children form a cycle"),
        "{e}"
    );
    // A node that is its own child.
    let mut gl = strip(&Strip::default());
    gl.json["nodes"][0]["children"] = json!([0]);
    assert_eq!(
        error(&gl),
        "t.glb: nodes[0] \"Body\" is its own ancestor: the nodes' children form a cycle"
    );
    // Two parents.
    let mut gl = strip(&Strip::default());
    gl.json["nodes"][0]["children"] = json!([2]);
    assert_eq!(
        error(&gl),
        "t.glb: nodes[2] is a child of both nodes[0] and nodes[1]; glTF nodes form a tree"
    );
    // A child past the nodes.
    let mut gl = strip(&Strip::default());
    gl.json["nodes"][0]["children"] = json!([99]);
    assert_eq!(
        error(&gl),
        "t.glb: nodes[0].children[0] is 99, but the file has 3 nodes"
    );
    // A bad data: URI.
    let gl = strip(&Strip::default());
    let mut j: serde_json::Value = serde_json::from_slice(&gl.gltf_data_uri()).expect("json");
    j["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,@@@@");
    let e = parse(&serde_json::to_vec(&j).expect("json"), "t.gltf", None, None)
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "t.gltf: buffers[0].uri: the data: URI's base64 holds a character outside base64"
    );
}

/// Cut and corrupted GLBs never panic: every prefix of the strip, and every single byte of
/// its JSON and binary chunk flipped.
#[test]
fn truncated_and_corrupted_files_never_panic() {
    let glb = strip(&Strip {
        joints: 3,
        ..Strip::default()
    })
    .glb();
    for n in 0..glb.len() {
        let _ = parse(&glb[..n], FILE, None, None);
    }
    let mut rng = common::Rng(0x9E37_79B9_7F4A_7C15);
    for _ in 0..3000 {
        let mut b = glb.clone();
        let at = rng.below(b.len());
        b[at] = rng.next() as u8;
        if let Err(e) = parse(&b, FILE, None, None) {
            assert!(!e.to_string().contains('\n'), "{e}");
        }
    }
}

// ---- The Godot male base mesh (shared assets) ----

fn godot() -> Option<PathBuf> {
    let assets = common::assets("the Godot glTF character")?;
    Some(assets.join("mesh/godot-male-base-mesh/male_base_mesh.glb"))
}

fn angle_below_horizontal(c: &Character, from: &str, to: &str) -> f32 {
    let p = c.joint_positions();
    let find = |n: &str| c.skeleton.find(n).unwrap_or_else(|| panic!("no joint {n}"));
    let d = p[find(to)] - p[find(from)];
    (-d.y).atan2(Vec3::new(d.x, 0.0, d.z).length()).to_degrees()
}

#[test]
fn the_godot_man() {
    let Some(path) = godot() else { return };
    let c = load(&path, None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(c.mesh.positions.len(), 1226);
    assert_eq!(c.mesh.triangles.len(), 1804);
    assert_eq!(c.skeleton.joints.len(), 56);
    let roots: Vec<&str> = c
        .skeleton
        .roots()
        .map(|r| c.skeleton.joints[r].name.as_str())
        .collect();
    assert_eq!(roots, ["spine"]);
    let (lo, hi) = c.mesh.bounds();
    let height = hi.y - lo.y;
    assert!(
        (1.8..2.0).contains(&height),
        "height {height} ({lo} .. {hi})"
    );
    // Y up: the height is the largest extent; the feet near the bottom, the head at the top.
    assert!(height > hi.z - lo.z);
    let p = c.joint_positions();
    let j = |n: &str| p[c.skeleton.find(n).unwrap_or_else(|| panic!("no joint {n}"))];
    assert!(
        j("foot.L").y - lo.y < 0.15 * height,
        "foot {} floor {}",
        j("foot.L"),
        lo.y
    );
    assert!(j("spine").y > lo.y + 0.3 * height);
    // The file's `metarig` node turns the rig 90° about Y (and lowers it by 1 m): in the
    // mesh's own space the arms spread along ±X, in the scene's world frame (which the loader
    // uses, as a glTF viewer does) along ±Z. Hands far apart, mirrored.
    let (hl, hr) = (j("hand.L"), j("hand.R"));
    assert!((hl.z - hr.z).abs() > 0.8, "hands {hl} {hr}");
    assert!(
        (hl.x - hr.x).abs() < 0.01 && (hl.y - hr.y).abs() < 0.01,
        "mirrored: {hl} {hr}"
    );
    assert!(
        (hl.z + hr.z).abs() < 0.01,
        "mirrored about the middle: {hl} {hr}"
    );
    let left = angle_below_horizontal(&c, "upper_arm.L", "forearm.L");
    let right = angle_below_horizontal(&c, "upper_arm.R", "forearm.R");
    println!("Godot man: upper arm below horizontal: left {left:.1}°, right {right:.1}°");
    assert!((left - right).abs() < 1.0, "{left} {right}");
    // Not a T-pose (as SOURCES.md says) but an A-pose: the bind pose (and the file's node pose,
    // which is the same here) has the upper arms about 57° below horizontal.
    assert!(
        (50.0..65.0).contains(&left),
        "upper arm {left}° below horizontal"
    );
    // Every weight valid and normalised; the rest palette gives back the input.
    let rest = c.skeleton.rest_world();
    let verts = prepare_blend(&c.mesh.positions, &c.weights).expect("blend vertices");
    let back = skin_linear(&verts, &linear_palette(&rest, &joint_from_bind(&rest)));
    for (v, (a, b)) in back.iter().zip(&c.mesh.positions).enumerate() {
        assert!((*a - *b).length() < 1e-4, "vertex {v}: {a} != {b}");
    }
    for w in &c.weights {
        let sum: f32 = w.weights.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5);
        assert!(w
            .joints
            .iter()
            .all(|&j| (j as usize) < c.skeleton.joints.len()));
    }
}

#[test]
fn the_godot_man_reads_the_same_from_its_bytes() {
    let Some(path) = godot() else { return };
    let bytes = std::fs::read(&path).expect("read");
    let a = load(&path, None).unwrap_or_else(|e| panic!("{e}"));
    let b = parse(
        &bytes,
        &path.display().to_string(),
        Some(Path::new("/nowhere")),
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(a, b);
}

/// A joint whose parent node is not a joint hangs from its nearest joint ancestor; a joint
/// with no joint ancestor is a second root (kept as such: the skeleton allows several).
#[test]
fn non_joint_nodes_between_joints_and_a_second_root() {
    let mut gl = strip(&Strip::default());
    // j0 -> helper (not a joint) -> j1, the same rest positions.
    let helper = gl.node(json!({"name": "helper", "translation": [0.0, 0.5, 0.0],
                                "children": [2]}));
    gl.json["nodes"][1]["children"] = json!([helper]);
    gl.json["nodes"][2]["translation"] = json!([0.0, 0.5, 0.0]);
    // A prop bone at x = 2 under a group node of the scene, in the same skin.
    let prop = gl.node(json!({"name": "prop", "translation": [2.0, 0.0, 0.0]}));
    let group = gl.node(json!({"name": "Props", "children": [prop]}));
    gl.json["scenes"][0]["nodes"] = json!([0, 1, group]);
    gl.json["skins"][0]["joints"] = json!([1, 2, prop]);
    let mut m = Vec::new();
    for y in [0.0, -1.0] {
        m.extend(Mat4::from_translation(Vec3::new(0.0, y, 0.0)).to_cols_array());
    }
    m.extend(Mat4::from_translation(Vec3::new(-2.0, 0.0, 0.0)).to_cols_array());
    let a = gl.f32s(&m, "MAT4");
    gl.json["skins"][0]["inverseBindMatrices"] = json!(a);
    let c = read(&gl);
    let sk = &c.skeleton;
    let names: Vec<&str> = sk.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["j0", "j1", "prop"]);
    assert_eq!(
        sk.joints[1].parent,
        Some(0),
        "j1 under j0 through the helper"
    );
    let roots: Vec<usize> = sk.roots().collect();
    assert_eq!(roots, [0, 2]);
    let p = c.joint_positions();
    assert!(close(p[1], Vec3::new(0.0, 1.0, 0.0)), "{}", p[1]);
    assert!(close(p[2], Vec3::new(2.0, 0.0, 0.0)), "{}", p[2]);
    check_strip(
        &read(&strip(&Strip::default())),
        &Strip::default(),
        Mat4::IDENTITY,
    );
    assert_positions(
        &c.mesh.positions,
        &read(&strip(&Strip::default())).mesh.positions,
    );
}

/// Unnamed, duplicate and control-character joint names become distinct, printable names.
#[test]
fn joint_names_are_distinct_and_printable() {
    let mut gl = strip(&Strip {
        joints: 3,
        ..Strip::default()
    });
    gl.json["nodes"][1]
        .as_object_mut()
        .expect("node")
        .remove("name");
    gl.json["nodes"][2]["name"] = json!("arm\u{1b}[2J");
    gl.json["nodes"][3]["name"] = json!("arm\u{1b}[2J");
    let c = read(&gl);
    let names: Vec<&str> = c.skeleton.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["node1", "arm_[2J", "arm_[2J.node3"]);
}

/// Primitives sharing one vertex array share it when merged; many accessors over the same
/// bytes cannot make the loader decode far more than the file holds.
#[test]
fn shared_vertex_accessors_and_amplification() {
    let mut gl = strip(&Strip::default());
    let p = gl.json["meshes"][0]["primitives"][0].clone();
    let prims = gl.json["meshes"][0]["primitives"]
        .as_array_mut()
        .expect("primitives");
    prims.push(p.clone());
    let c = read(&gl);
    assert_eq!(c.mesh.positions.len(), 6, "the shared vertices once");
    assert_eq!(c.mesh.triangles.len(), 8);
    assert_eq!(c.mesh.triangles[4], c.mesh.triangles[0]);

    // One 1.2 MB POSITION view, then 2,000 accessors over it, each its own primitive.
    let mut gl = strip(&Strip::default());
    let n = 99_999;
    let big = gl.f32s(&vec![0.0; 3 * n], "VEC3");
    let j = gl.uints(&vec![0; 4 * n], g::UNSIGNED_BYTE, "VEC4");
    let w = gl.f32s(&[1.0, 0.0, 0.0, 0.0].repeat(n), "VEC4");
    let mut prims = Vec::new();
    for _ in 0..2000 {
        let mut a = gl.json["accessors"][big].clone();
        a["count"] = json!(n);
        let k = gl.json["accessors"].as_array().expect("accessors").len();
        gl.json["accessors"]
            .as_array_mut()
            .expect("accessors")
            .push(a);
        prims.push(json!({"attributes": {"POSITION": k, "JOINTS_0": j, "WEIGHTS_0": w}}));
    }
    gl.json["meshes"][0]["primitives"] = json!(prims);
    let e = error(&gl);
    assert!(
        e.contains("the same data is reused too many times over"),
        "{e}"
    );
}

#[test]
fn a_json_error_echoing_a_hostile_string_is_one_short_line() {
    let mut gl = strip(&Strip::default());
    gl.json["accessors"][0]["count"] = json!(format!("x\n\u{1b}[2J{}", "y".repeat(100_000)));
    let e = error(&gl);
    assert!(
        e.starts_with("t.glb: not glTF 2.0 JSON (the GLB's JSON chunk): invalid type"),
        "{e}"
    );
    assert!(e.len() < 400, "{e}");
    assert!(!e.contains('\u{1b}'), "{e}");
}

/// Every number of the strip's JSON, one at a time, set to hostile values (0, -1, past the
/// arrays, u32 and u64 extremes, NaN-free huge floats): never a panic, always one line.
#[test]
fn hostile_numbers_in_every_json_field_never_panic() {
    fn leaves(v: &serde_json::Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, x) in m {
                    path.push(k.clone());
                    leaves(x, path, out);
                    path.pop();
                }
            }
            serde_json::Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    path.push(i.to_string());
                    leaves(x, path, out);
                    path.pop();
                }
            }
            serde_json::Value::Number(_) => out.push(path.clone()),
            _ => {}
        }
    }
    let gl = strip(&Strip {
        joints: 3,
        ..Strip::default()
    });
    let mut full = gl.json.clone();
    full["buffers"] = json!([{"byteLength": gl.bin.len()}]);
    let mut paths = Vec::new();
    leaves(&full, &mut Vec::new(), &mut paths);
    assert!(paths.len() > 50, "{}", paths.len());
    let values = [
        json!(0),
        json!(1),
        json!(-1),
        json!(7),
        json!(255),
        json!(65_536),
        json!(u32::MAX),
        json!(u64::MAX),
        json!(1e38),
        json!(-1e38),
        json!(0.5),
    ];
    for path in &paths {
        for v in &values {
            let mut j = full.clone();
            let mut at = &mut j;
            for k in path {
                at = match k.parse::<usize>() {
                    Ok(i) if at.is_array() => &mut at[i],
                    _ => &mut at[k.as_str()],
                };
            }
            *at = v.clone();
            let bytes = g::glb(&serde_json::to_vec(&j).expect("json"), &gl.bin);
            if let Err(e) = parse(&bytes, FILE, None, None) {
                let e = e.to_string();
                assert!(
                    !e.contains('\n') && e.starts_with("t.glb: "),
                    "{path:?} = {v}: {e}"
                );
            }
        }
    }
}

#[test]
fn a_folder_or_a_missing_file_is_one_line() {
    let dir = scratch("folder.glb");
    let e = load(&dir, None).unwrap_err().to_string();
    assert_eq!(e, format!("{}: is a folder, not a file", dir.display()));
    let e = load(&dir.join("none.glb"), None).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!(
            "{}: cannot read: ",
            dir.join("none.glb").display()
        )),
        "{e}"
    );
    // A .bin that is a folder.
    let gl = strip(&Strip::default());
    std::fs::write(dir.join("s.gltf"), gl.gltf_json("sub")).expect("write");
    std::fs::create_dir_all(dir.join("sub")).expect("mkdir");
    let e = load(&dir.join("s.gltf"), None).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "{}: buffers[0]: {}: is a folder, not a file",
            dir.join("s.gltf").display(),
            dir.join("sub").display()
        )
    );
}
