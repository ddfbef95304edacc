//! MakeHuman rigs (`vkskin::character::mhskel`): small rigs written here (a `.mhskel`, a tiny
//! `base.obj` and a `.mhw`, in a scratch folder) for what the loader promises — joints at the
//! means of their vertex groups, parents first whatever order the JSON lists the bones in,
//! weights cut to the four strongest and renormalised, `helper-*`/`joint-*` geometry hidden, a
//! reference rig (no `weights_file`, like `cmu_mb.mhskel`) weighted through the
//! `default.mhskel` beside it — and every refusal one line naming the file. Then the real rigs
//! of the shared assets, when they are there.

mod common;

use std::path::{Path, PathBuf};

use glam::Vec3;
use serde_json::{json, Value};
use vkskin::character::{mhskel, Character};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("character_mhskel-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// Bones `b0`..`b5`, a chain up +Y: bone k's head is joint group `j{k}`, its tail `j{k+1}`.
const BONES: usize = 6;

/// The joint group `j{k}`'s vertices: `2k` at (-0.1, k, 0) and `2k+1` at (0.3, k, 0.2), so its
/// mean, the joint, is (0.1, k, 0.1) — not either vertex.
fn joint_point(k: usize) -> Vec3 {
    Vec3::new(0.1, k as f32, 0.1)
}

/// Vertices 0..14 are the joint groups' (the cubes MakeHuman hides, `joint-*`); 14..28 the
/// body, a strip: vertex `14 + 2y + s` at (±0.5, y, 0).
const JOINT_VERTICES: usize = 2 * (BONES + 1);
const VERTICES: usize = JOINT_VERTICES + 2 * (BONES + 1);

/// The base mesh: the body's quads (group `body`), a helper triangle (`helper-tights`) and a
/// joint cube's triangle (`joint-j0`).
fn base_obj() -> String {
    let mut s = String::from("# a tiny base mesh\n");
    for k in 0..=BONES {
        s += &format!("v -0.1 {k} 0\nv 0.3 {k} 0.2\n");
    }
    for y in 0..=BONES {
        s += &format!("v -0.5 {y} 0\nv 0.5 {y} 0\n");
    }
    s += "g helper-tights\nf 15 16 17\n";
    s += "g body\n";
    for y in 0..BONES {
        let a = JOINT_VERTICES + 2 * y + 1; // 1-based
        s += &format!("f {} {} {} {}\n", a, a + 1, a + 3, a + 2);
    }
    s += "g joint-j0\nf 1 2 3\n";
    s
}

/// The body's triangles (two a quad) once the helpers are hidden.
const BODY_TRIANGLES: usize = 2 * BONES;

/// The joint groups and the chain's bones, listed children first (b5 first, the root last):
/// the loader must still put parents first.
fn rig_json(weights_file: Option<&str>) -> Value {
    let mut joints = serde_json::Map::new();
    for k in 0..=BONES {
        joints.insert(format!("j{k}"), json!([2 * k, 2 * k + 1]));
    }
    let mut bones = serde_json::Map::new();
    for k in (0..BONES).rev() {
        let parent = if k == 0 {
            Value::Null
        } else {
            json!(format!("b{}", k - 1))
        };
        bones.insert(
            format!("b{k}"),
            json!({"head": format!("j{k}"), "tail": format!("j{}", k + 1), "parent": parent,
                   "roll": 0.0}),
        );
    }
    let mut rig = json!({"name": "tiny", "version": 110, "joints": joints, "bones": bones});
    if let Some(w) = weights_file {
        rig["weights_file"] = json!(w);
    }
    rig
}

/// The body vertex at height `y` on side `s`.
fn body(y: usize, s: usize) -> usize {
    JOINT_VERTICES + 2 * y + s
}

/// The vertex given six influences (summing to 1.45): vertex `body(3, 0)`.
const MANY: [f32; BONES] = [0.05, 0.2, 0.3, 0.4, 0.5, 0.25];

/// Weights: each body vertex on the bone at its height (the top row on the last bone) with
/// weight 0.7 (MakeHuman's sums are not 1), except `body(3, 0)`, on all six bones ([`MANY`]).
/// The joint groups' vertices are weighted by nothing.
fn mhw() -> Value {
    let mut w: Vec<Vec<Value>> = vec![Vec::new(); BONES];
    for y in 0..=BONES {
        for s in 0..2 {
            let v = body(y, s);
            if v == body(3, 0) {
                for (b, &x) in MANY.iter().enumerate() {
                    w[b].push(json!([v, x]));
                }
            } else {
                w[y.min(BONES - 1)].push(json!([v, 0.7]));
            }
        }
    }
    let mut weights = serde_json::Map::new();
    for (b, list) in w.into_iter().enumerate() {
        weights.insert(format!("b{b}"), Value::Array(list));
    }
    json!({"name": "tiny weights", "weights": weights})
}

/// Writes `rig.mhskel` (from `rig`), `base.obj` and `weights.mhw` into a fresh folder.
fn write_rig(name: &str, rig: &Value) -> PathBuf {
    let dir = scratch(name);
    std::fs::write(dir.join("rig.mhskel"), rig.to_string()).expect("write");
    std::fs::write(dir.join("base.obj"), base_obj()).expect("write");
    std::fs::write(dir.join("weights.mhw"), mhw().to_string()).expect("write");
    dir
}

fn load(dir: &Path, file: &str) -> Character {
    mhskel::load(&dir.join(file), None).unwrap_or_else(|e| panic!("{e}"))
}

/// The error for `file` in `dir`, checked to be one line naming `names`.
fn error(dir: &Path, file: &str, mesh: Option<&Path>, names: &str) -> String {
    match mhskel::load(&dir.join(file), mesh) {
        Ok(_) => panic!("{file} read without an error"),
        Err(e) => {
            let e = e.to_string();
            eprintln!("{file}: {e}");
            assert!(!e.contains('\n'), "one line: {e}");
            assert!(e.contains(names), "names {names}: {e}");
            e
        }
    }
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-5
}

#[test]
fn a_rig_loads_joints_at_their_groups_means_parents_first() {
    let dir = write_rig("tiny", &rig_json(Some("weights.mhw")));
    let c = load(&dir, "rig.mhskel");
    let names: Vec<&str> = c.skeleton.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["b0", "b1", "b2", "b3", "b4", "b5"], "parents first");
    for (k, j) in c.skeleton.joints.iter().enumerate() {
        assert_eq!(j.parent, k.checked_sub(1), "{}", j.name);
    }
    let rest = c.joint_positions();
    for (k, p) in rest.iter().enumerate() {
        assert!(
            close(*p, joint_point(k)),
            "b{k} at {p}, its group's mean {}",
            joint_point(k)
        );
    }
    // The last bone's tail is an End Site, at its group's mean.
    assert_eq!(c.skeleton.end_sites.len(), 1);
    let tip = rest[5] + c.skeleton.end_sites[0].offset;
    assert!(close(tip, joint_point(6)), "tip {tip}");
    // BVH form: six channels on the root, three on the rest.
    assert_eq!(c.skeleton.joints[0].channels.len(), 6);
    assert!(c.skeleton.joints[1..].iter().all(|j| j.channels.len() == 3));
}

#[test]
fn weights_are_the_four_strongest_renormalised() {
    let dir = write_rig("weights", &rig_json(Some("weights.mhw")));
    let c = load(&dir, "rig.mhskel");
    assert_eq!(c.weights.len(), VERTICES);
    for (v, w) in c.weights.iter().enumerate() {
        let sum: f32 = w.weights.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5, "vertex {v}: {w:?}");
        assert!(
            w.weights.windows(2).all(|p| p[0] >= p[1]),
            "strongest first: {w:?}"
        );
    }
    // A body vertex on one bone (weight 0.7 in the file): weight 1 on it.
    let one = &c.weights[body(1, 1)];
    assert_eq!((one.joints[0], one.weights[0]), (1, 1.0), "{one:?}");
    // Six influences: b4 .5, b3 .4, b2 .3, b5 .25 kept (b1 .2 and b0 .05 dropped), over 1.45.
    let many = &c.weights[body(3, 0)];
    assert_eq!(many.joints, [4, 3, 2, 5], "{many:?}");
    let total = 0.5 + 0.4 + 0.3 + 0.25;
    for (k, want) in [0.5, 0.4, 0.3, 0.25].iter().enumerate() {
        assert!((many.weights[k] - want / total).abs() < 1e-5, "{many:?}");
    }
    // The joint groups' vertices have no weight: each follows its nearest bone, and they are
    // counted in one warning naming the weight file.
    let unweighted: Vec<&String> = c
        .warnings
        .iter()
        .filter(|w| w.contains("have no weight"))
        .collect();
    assert_eq!(unweighted.len(), 1, "{:?}", c.warnings);
    assert!(
        unweighted[0].contains(&format!(
            "{JOINT_VERTICES} of the mesh's {VERTICES} vertices"
        )),
        "{}",
        unweighted[0]
    );
    assert!(unweighted[0].contains("weights.mhw"), "{}", unweighted[0]);
    // Vertex 2 (group j1, at (-0.1, 1, 0)) follows the bone nearest to it: b0 or b1, the two
    // that meet at j1, rigidly.
    let w = &c.weights[2];
    assert!(w.joints[0] <= 1 && w.weights[0] == 1.0, "{w:?}");
}

#[test]
fn helper_and_joint_geometry_is_hidden() {
    let dir = write_rig("hidden", &rig_json(Some("weights.mhw")));
    let c = load(&dir, "rig.mhskel");
    // Triangles go, vertices stay (the weights index them).
    assert_eq!(c.mesh.positions.len(), VERTICES);
    assert_eq!(c.mesh.triangles.len(), BODY_TRIANGLES);
    for (t, &g) in c.mesh.triangle_group.iter().enumerate() {
        assert_eq!(c.mesh.groups[g as usize], "body", "triangle {t}");
    }
    assert!(
        c.notes.iter().any(|n| n.contains("helper")),
        "says so with -v: {:?}",
        c.notes
    );
}

/// A reference rig (no `weights_file`: its bones name the default rig's bones they take the
/// weights of), and `default.mhskel` with the weights beside it. The default's bone that no
/// bone names (`b5`) gives its weight to the bone that took its nearest named ancestor.
#[test]
fn a_reference_rig_takes_the_default_rigs_weights() {
    let dir = write_rig("reference", &rig_json(Some("weights.mhw")));
    std::fs::rename(dir.join("rig.mhskel"), dir.join("default.mhskel")).expect("rename");
    let reference = json!({
        "name": "reference", "version": 110,
        "joints": {"j0": [0, 1], "j2": [4, 5], "j4": [8, 9], "j6": [12, 13]},
        // Children first again.
        "bones": {
            "Head": {"head": "j4", "tail": "j6", "parent": "Chest", "reference": ["b4"]},
            "Chest": {"head": "j2", "tail": "j4", "parent": "Hips", "reference": ["b2"],
                      "weights_reference": ["b2", "b3"]},
            "Hips": {"head": "j0", "tail": "j2", "parent": null, "reference": ["b0", "b1"]},
        },
    });
    std::fs::write(dir.join("cmu.mhskel"), reference.to_string()).expect("write");
    let c = load(&dir, "cmu.mhskel");
    let names: Vec<&str> = c.skeleton.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["Hips", "Chest", "Head"]);
    let rest = c.joint_positions();
    for (k, p) in rest.iter().enumerate() {
        assert!(close(*p, joint_point(2 * k)), "{} at {p}", names[k]);
    }
    assert_eq!(c.weights.len(), VERTICES);
    // The strip's rows: b0, b1 → Hips; b2, b3 (weights_reference) → Chest; b4 and b5 → Head.
    let want = [0, 0, 1, 1, 2, 2, 2];
    for (y, &j) in want.iter().enumerate() {
        let v = body(y, 1);
        assert_eq!(c.weights[v].joints[0], j, "row {y}: {:?}", c.weights[v]);
        assert_eq!(c.weights[v].weights[0], 1.0, "row {y}: {:?}", c.weights[v]);
    }
    // Six influences merged per bone: Hips .25, Chest .7, Head .75, over 1.7.
    let many = &c.weights[body(3, 0)];
    assert_eq!(&many.joints[..3], [2, 1, 0], "{many:?}");
    for (k, want) in [0.75, 0.7, 0.25].iter().enumerate() {
        assert!((many.weights[k] - want / 1.7).abs() < 1e-5, "{many:?}");
    }
    // Without the default rig beside it: one line naming the reference rig.
    std::fs::remove_file(dir.join("default.mhskel")).expect("remove");
    error(&dir, "cmu.mhskel", None, "default.mhskel");
}

#[test]
fn bad_rigs_are_one_line_naming_the_file() {
    // No base.obj beside the rig: says what to give, in the library's words (the program adds
    // `--mesh BASE.obj`; a library error names no flag).
    let dir = write_rig("no-base", &rig_json(Some("weights.mhw")));
    std::fs::remove_file(dir.join("base.obj")).expect("remove");
    let e = error(&dir, "rig.mhskel", None, "rig.mhskel");
    assert!(
        e.contains("give the mesh's path") && e.contains("base.obj"),
        "{e}"
    );
    assert!(!e.contains("--"), "{e}");

    // A vertex index past the mesh.
    let mut rig = rig_json(Some("weights.mhw"));
    rig["joints"]["j3"] = json!([6, 999]);
    let dir = write_rig("vertex", &rig);
    let e = error(&dir, "rig.mhskel", None, "rig.mhskel");
    assert!(e.contains("999") && e.contains("j3"), "{e}");

    // An unknown parent.
    let mut rig = rig_json(Some("weights.mhw"));
    rig["bones"]["b3"]["parent"] = json!("nobody");
    let dir = write_rig("parent", &rig);
    let e = error(&dir, "rig.mhskel", None, "rig.mhskel");
    assert!(e.contains("nobody") && e.contains("b3"), "{e}");

    // A parent loop (b1 → b3 → b2 → b1), the root b0 still there.
    let mut rig = rig_json(Some("weights.mhw"));
    rig["bones"]["b1"]["parent"] = json!("b3");
    let dir = write_rig("loop", &rig);
    let e = error(&dir, "rig.mhskel", None, "rig.mhskel");
    assert!(e.contains("loop"), "{e}");
    // A bone its own parent.
    let mut rig = rig_json(Some("weights.mhw"));
    rig["bones"]["b0"]["parent"] = json!("b0");
    let dir = write_rig("self", &rig);
    error(&dir, "rig.mhskel", None, "rig.mhskel");

    // Not JSON: names the file, line and column.
    let dir = write_rig("not-json", &rig_json(None));
    std::fs::write(dir.join("rig.mhskel"), "{\"bones\": {\n  \"b0\": ").expect("write");
    let e = error(&dir, "rig.mhskel", None, "rig.mhskel:2:");
    assert!(e.contains("not JSON"), "{e}");

    // No "bones".
    let mut rig = rig_json(Some("weights.mhw"));
    rig.as_object_mut().expect("object").remove("bones");
    let dir = write_rig("no-bones", &rig);
    let e = error(&dir, "rig.mhskel", None, "rig.mhskel");
    assert!(e.contains("\"bones\""), "{e}");

    // A weight file weighting a vertex past the mesh: names the weight file.
    let dir = write_rig("mhw-vertex", &rig_json(Some("weights.mhw")));
    std::fs::write(
        dir.join("weights.mhw"),
        json!({"weights": {"b2": [[5000, 1.0]]}}).to_string(),
    )
    .expect("write");
    let e = error(&dir, "rig.mhskel", None, "weights.mhw");
    assert!(e.contains("5000"), "{e}");

    // A weights_file that is not there.
    let dir = write_rig("no-mhw", &rig_json(Some("missing.mhw")));
    error(&dir, "rig.mhskel", None, "missing.mhw");

    // A weights_file outside the rig's folder, even one that exists, is not read.
    for outside in ["../no-mhw/weights.mhw", "/etc/passwd"] {
        let dir = write_rig("outside-mhw", &rig_json(Some(outside)));
        let e = error(&dir, "rig.mhskel", None, "rig.mhskel");
        assert!(e.contains("is not a file beside the rig"), "{outside}: {e}");
    }
}

/// The base mesh can be given (`--mesh`) instead of the base.obj beside the rig.
#[test]
fn the_base_mesh_can_be_given() {
    let dir = write_rig("given", &rig_json(Some("weights.mhw")));
    std::fs::rename(dir.join("base.obj"), dir.join("other.obj")).expect("rename");
    let c = mhskel::load(&dir.join("rig.mhskel"), Some(&dir.join("other.obj")))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(c.mesh.positions.len(), VERTICES);
    // A given mesh that is not there is named.
    error(&dir, "rig.mhskel", Some(&dir.join("gone.obj")), "gone.obj");
}

// ---- The shared assets' rigs ---------------------------------------------------------------

/// The number of vertices of `base` that no bone of the `.mhw` weights at all.
fn unweighted_in(mhw: &Path, vertices: usize) -> usize {
    let w: Value = serde_json::from_slice(&std::fs::read(mhw).expect("read")).expect("JSON");
    let mut seen = vec![false; vertices];
    for list in w["weights"].as_object().expect("weights").values() {
        for pair in list.as_array().expect("list") {
            seen[pair[0].as_u64().expect("vertex") as usize] = true;
        }
    }
    seen.iter().filter(|s| !**s).count()
}

/// One real rig: its bone count, every vertex weighted (to 1) or counted in the warning, and
/// the triangles left after the helpers are hidden (returned, with the groups they are in).
fn real_rig(assets: &Path, folder: &str, rig: &str, bones: usize) -> (Character, Vec<String>) {
    let dir = assets.join("mesh").join(folder);
    let c = mhskel::load(&dir.join(rig), None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(c.skeleton.len(), bones, "{folder}/{rig}");
    let n = c.mesh.positions.len();
    assert_eq!(c.weights.len(), n);
    for (v, w) in c.weights.iter().enumerate() {
        let sum: f32 = w.weights.iter().sum();
        assert!(
            (sum - 1.0).abs() < 1e-4 && w.joints.iter().all(|&j| (j as usize) < bones),
            "{folder}/{rig}: vertex {v}: {w:?}"
        );
    }
    let missing = unweighted_in(&dir.join("default_weights.mhw"), n);
    let warned: Vec<&String> = c
        .warnings
        .iter()
        .filter(|w| w.contains("have no weight"))
        .collect();
    if missing == 0 {
        assert!(warned.is_empty(), "{folder}/{rig}: {warned:?}");
    } else {
        assert!(
            warned.len() == 1 && warned[0].contains(&format!("{missing} of")),
            "{folder}/{rig}: {missing} unweighted: {warned:?}"
        );
    }
    let mut left: Vec<String> = c
        .mesh
        .triangle_group
        .iter()
        .map(|&g| c.mesh.groups[g as usize].clone())
        .collect();
    left.sort();
    left.dedup();
    eprintln!(
        "{folder}/{rig}: {bones} bones, {n} vertices, {} triangles left, in groups {left:?}; \
         {} warnings, notes {:?}",
        c.mesh.triangles.len(),
        c.warnings.len(),
        c.notes
    );
    (c, left)
}

#[test]
fn the_makehuman_rigs_of_the_shared_assets_load() {
    let Some(assets) = common::assets("MakeHuman rigs (hm08 default, cmu_mb; mh2bot)") else {
        return;
    };
    let (hm08, left) = real_rig(&assets, "makehuman-hm08", "default.mhskel", 163);
    // hm08's helper geometry (tights, skirt, hair, the joint cubes, and the eyes, eyelashes,
    // teeth and tongue, which are helper-* groups too) is hidden: the body alone is left, all
    // of its triangles.
    assert_eq!(left, ["body"], "what hm08 keeps");
    let obj = vkskin::mesh::obj::load(&assets.join("mesh/makehuman-hm08/base.obj"))
        .unwrap_or_else(|e| panic!("{e}"));
    let body = obj
        .groups
        .iter()
        .position(|g| g == "body")
        .expect("a body group") as u32;
    let body_triangles = obj.triangle_group.iter().filter(|&&g| g == body).count();
    assert_eq!(hm08.mesh.triangles.len(), body_triangles);
    assert!(body_triangles < obj.triangles.len());

    let (cmu, left) = real_rig(&assets, "makehuman-hm08", "cmu_mb.mhskel", 31);
    assert_eq!(left, ["body"]);
    assert_eq!(cmu.mesh.triangles.len(), body_triangles);
    // The same body under both rigs: the same vertices.
    assert_eq!(cmu.mesh.positions, hm08.mesh.positions);

    let (mh2bot, _) = real_rig(&assets, "makehuman2-mh2bot", "default.mhskel", 59);
    assert!(!mh2bot.mesh.triangles.is_empty());
}

/// A parent loop names a bone of the loop. `parents_first` names the first bone it did not
/// reach, which may only hang from the loop: here `b5` (the JSON lists it first), whose
/// ancestors b4 → b3 → b2 → b1 → b3 loop, is called "its own ancestor"; and for `b0` its own
/// parent, `b5` again.
#[test]
fn a_parent_loop_names_a_bone_of_the_loop() {
    let mut rig = rig_json(Some("weights.mhw"));
    rig["bones"]["b1"]["parent"] = json!("b3");
    let dir = write_rig("loop-named", &rig);
    let e = error(&dir, "rig.mhskel", None, "loop");
    assert!(
        ["\"b1\"", "\"b2\"", "\"b3\""].iter().any(|b| e.contains(b)),
        "names a bone of the loop b1 → b3 → b2 → b1: {e}"
    );
    let mut rig = rig_json(Some("weights.mhw"));
    rig["bones"]["b0"]["parent"] = json!("b0");
    let dir = write_rig("self-named", &rig);
    let e = error(&dir, "rig.mhskel", None, "loop");
    assert!(e.contains("\"b0\""), "names b0, its own parent: {e}");
}

/// A reference rig whose `default.mhskel` is missing: the error should name the rig that
/// needs it and why (it has no weights_file), as the code's `map_err` means to; the `?` on
/// `read_json(&default_path)` returns the bare read error first ("default.mhskel: cannot read:
/// No such file or directory"), which does not say which rig wanted it.
#[test]
fn a_reference_rig_without_its_default_rig_says_why_it_is_needed() {
    let dir = write_rig("reference-alone", &rig_json(Some("weights.mhw")));
    let reference = json!({
        "joints": {"j0": [0, 1], "j2": [4, 5]},
        "bones": {"Hips": {"head": "j0", "tail": "j2", "parent": null, "reference": ["b0"]}},
    });
    std::fs::write(dir.join("cmu.mhskel"), reference.to_string()).expect("write");
    let e = error(&dir, "cmu.mhskel", None, "default.mhskel");
    assert!(
        e.contains("cmu.mhskel") && e.contains("weights_file"),
        "names the reference rig and why: {e}"
    );
}
