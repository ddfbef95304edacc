//! `vkskin export` and the library's `export_glb` / `export_gltf`, checked by the real clients:
//! every file these tests export is read by the Khronos glTF-Validator (0 errors, 0 warnings)
//! and by three.js (`GLTFLoader` + `AnimationMixer`), whose joint world positions at frames and
//! between frames must equal vkskin's palette within 1e-4 of the figure's height, and whose
//! CPU-skinned vertices (`SkinnedMesh.getVertexPosition`) must equal vkskin's own CPU skinning
//! within 1e-3 of it. vkskin's own glTF reader must read each export back to the same rest pose
//! and weights.
//!
//! Files: the built-in walk (always), a Z-up version of it with a translation channel on a
//! joint below the root, the walk without root motion, an OBJ given as --mesh, every shared clip
//! and a retargeted export onto the Godot man (when the shared assets are there). The client
//! checks skip, with a notice, where node or `tools/gltf-check/node_modules` is missing
//! (`scripts/deps.sh` installs them); CI sets `VKSKIN_REQUIRE_CLIENTS`, which makes that a
//! failure.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::gltf_check::{clients, Clients};
use glam::{Mat4, Vec3};
use serde_json::Value;
use vkskin::anim::{bvh, Clip, TranslationMode, Wrap};
use vkskin::export::{export_glb, export_gltf, ExportOptions, Keys};
use vkskin::mesh::blend::BlendMode;
use vkskin::rig::{Rig, RigOptions};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("export_gltf-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn clip_of(text: &str, name: &str) -> Clip {
    Clip::new(
        bvh::parse(text.as_bytes(), name).expect("parse"),
        TranslationMode::Auto,
    )
}

/// The built-in walk, as `vkskin demo-bvh` writes it.
fn walk_text() -> String {
    vkskin::anim::demo::walk_bvh(2)
}

/// The walk below a new, still root: the walk's own root becomes a joint below it whose
/// position channels move it, so the export needs a translation channel on a joint that is not
/// a root.
fn staged_walk() -> String {
    let text = walk_text();
    let (hierarchy, motion) = text.split_once("MOTION").expect("MOTION");
    let body = hierarchy
        .trim_start()
        .strip_prefix("HIERARCHY")
        .expect("HIERARCHY")
        .trim_start()
        .strip_prefix("ROOT")
        .expect("ROOT");
    let mut out = String::from(
        "HIERARCHY\nROOT Stage\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n  \
         JOINT",
    );
    out.push_str(body);
    out.push_str("}\nMOTION");
    let mut lines = motion.lines();
    out.push_str(lines.next().unwrap_or(""));
    out.push('\n');
    for line in lines {
        if !line.trim().is_empty()
            && line
                .trim_start()
                .starts_with(|c: char| c == '-' || c.is_ascii_digit())
        {
            out.push_str("0 0 0 ");
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// The walk turned Z-up, as a Z-up file is written: every OFFSET and position turned +90°
/// about X (Y becomes Z), and every rotation conjugated by that turn (a turn about Z becomes one
/// about −Y, a turn about Y one about Z), so the figure is the same, standing along +Z. vkskin
/// guesses the up axis and turns it back: the export's Armature node carries that turn.
fn z_up_walk() -> Clip {
    use vkskin::anim::Channel;
    let walk = bvh::parse(walk_text().as_bytes(), "walk.bvh").expect("parse");
    let mut skeleton = walk.skeleton.clone();
    let mut motion = walk.motion.clone();
    let turn = |v: Vec3| Vec3::new(v.x, -v.z, v.y);
    for joint in &mut skeleton.joints {
        joint.offset = turn(joint.offset);
    }
    for end in &mut skeleton.end_sites {
        end.offset = turn(end.offset);
    }
    let channels = motion.channels;
    for joint in &mut skeleton.joints {
        for (k, c) in joint.channels.iter_mut().enumerate() {
            let column = joint.channel_start + k;
            let (new, sign) = match *c {
                Channel::Xposition => (Channel::Xposition, 1.0),
                Channel::Yposition => (Channel::Zposition, 1.0),
                Channel::Zposition => (Channel::Yposition, -1.0),
                Channel::Xrotation => (Channel::Xrotation, 1.0),
                Channel::Yrotation => (Channel::Zrotation, 1.0),
                Channel::Zrotation => (Channel::Yrotation, -1.0),
            };
            *c = new;
            for row in motion.values.chunks_exact_mut(channels) {
                row[column] *= sign;
            }
        }
    }
    Clip::new(
        bvh::Bvh {
            skeleton,
            motion,
            ..Default::default()
        },
        TranslationMode::Auto,
    )
}

/// The walk with its root held in place (every root position value the first frame's): no
/// joint moves, so the export has no translation channel at all.
fn walk_in_place() -> String {
    let text = walk_text();
    let (hierarchy, motion) = text.split_once("MOTION").expect("MOTION");
    let mut out = format!("{hierarchy}MOTION");
    let mut first: Option<Vec<String>> = None;
    for line in motion.lines() {
        let values: Vec<&str> = line.split_whitespace().collect();
        let is_row = values.len() > 6 && values[0].parse::<f64>().is_ok();
        if !is_row {
            out.push_str(line);
            out.push('\n');
            continue;
        }
        let root: Vec<String> = values[..3].iter().map(|s| s.to_string()).collect();
        let root = first.get_or_insert(root).clone();
        out.push_str(&root.join(" "));
        for v in &values[3..] {
            out.push(' ');
            out.push_str(v);
        }
        out.push('\n');
    }
    out
}

fn rig_of(clip: Clip, name: &str, options: &RigOptions) -> Rig {
    Rig::from_clip(clip, name, options).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn blend_of(rig: &Rig) -> BlendMode {
    if rig.has_blend_weights() {
        BlendMode::Linear
    } else {
        BlendMode::Rigid
    }
}

/// The figure's height: the mesh's extent along +Y in the bind pose.
fn height(rig: &Rig) -> f32 {
    let (lo, hi) = rig.mesh().bounds();
    (hi.y - lo.y).max(f32::MIN_POSITIVE)
}

/// Times to compare at: the first frame, a frame a third in, a time between two frames (0.37
/// of the way), and the last frame. Times of the export (0 at `first`).
fn times(clip: &Clip) -> Vec<f64> {
    let ft = clip.frame_time();
    let n = clip.frame_count();
    let mut t = vec![0.0, (n / 3) as f64 * ft];
    if n > 2 {
        t.push(((n / 2) as f64 + 0.37) * ft);
    }
    t.push(clip.duration());
    t
}

/// Writes `bytes`, checks it with both clients, and compares three.js's joints and vertices with
/// the rig's at `times` (seconds of the clip, `offset` seconds after the export's 0).
fn check_with_clients(
    clients: &Clients,
    file: &Path,
    rig: &Rig,
    blend: BlendMode,
    times: &[f64],
    offset: f64,
    mesh: bool,
) {
    let file_times: Vec<f64> = times.iter().map(|t| t - offset).collect();
    let report = clients.check(file, &file_times, mesh);
    report.assert_clean(file);
    let h = height(rig);
    let joints = rig.joint_count();
    let mut palette = Vec::new();
    let mut worst_joint = 0.0f32;
    let mut worst_vertex = 0.0f32;
    for (p, &t) in times.iter().enumerate() {
        rig.palette_at_time(t, Wrap::Clamp, &mut palette);
        let nodes = report.three.node_positions(p);
        for j in 0..joints {
            let three =
                Vec3::from_array(nodes[j + 1].unwrap_or_else(|| {
                    panic!("{}: node {} has no position", file.display(), j + 1)
                }));
            let d = (three - palette[j].w_axis.truncate()).length() / h;
            worst_joint = worst_joint.max(d);
            assert!(
                d <= 1e-4,
                "{}: t = {t}: joint {} \"{}\" is {d:.2e} of the height from vkskin's ({three} vs {})",
                file.display(),
                j,
                rig.skeleton().joints[j].name,
                palette[j].w_axis.truncate()
            );
        }
        if mesh {
            let ours = rig.skin_on_cpu_as(blend, &palette).expect("skin");
            let theirs = report.three.vertices(p);
            assert_eq!(theirs.len(), ours.len(), "{}: vertex count", file.display());
            for (v, (a, b)) in theirs.iter().zip(&ours).enumerate() {
                let d = (Vec3::from_array(*a) - *b).length() / h;
                worst_vertex = worst_vertex.max(d);
                assert!(
                    d <= 1e-3,
                    "{}: t = {t}: vertex {v} is {d:.2e} of the height from vkskin's skin \
                     ({a:?} vs {b})",
                    file.display()
                );
            }
        }
    }
    eprintln!(
        "{}: validator clean; three.js joints within {worst_joint:.1e}, vertices within \
         {worst_vertex:.1e} of the height",
        file.display()
    );
}

/// The GLB's JSON chunk.
fn glb_json(bytes: &[u8]) -> Value {
    assert_eq!(&bytes[..4], b"glTF");
    let len = u32::from_le_bytes(bytes[12..16].try_into().expect("4 bytes")) as usize;
    assert_eq!(&bytes[16..20], b"JSON");
    serde_json::from_slice(&bytes[20..20 + len]).expect("JSON chunk")
}

/// The GLB's BIN chunk.
fn glb_bin(bytes: &[u8]) -> &[u8] {
    let len = u32::from_le_bytes(bytes[12..16].try_into().expect("4 bytes")) as usize;
    let at = 20 + len;
    let bin_len = u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes")) as usize;
    assert_eq!(&bytes[at + 4..at + 8], b"BIN\0");
    &bytes[at + 8..at + 8 + bin_len]
}

/// Accessor `a`'s f32 components, read from `bin` through its bufferView.
fn floats(json: &Value, bin: &[u8], a: usize) -> Vec<f32> {
    let acc = &json["accessors"][a];
    assert_eq!(acc["componentType"], 5126, "accessor {a} is float");
    let view = &json["bufferViews"][acc["bufferView"].as_u64().expect("view") as usize];
    let offset = view["byteOffset"].as_u64().unwrap_or(0) as usize;
    let len = view["byteLength"].as_u64().expect("length") as usize;
    bin[offset..offset + len]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().expect("4")))
        .collect()
}

/// The built-in walk on the mannequin: clean for both clients, three.js agrees at frames and
/// between frames, in .glb and in .gltf + .bin, linear and rigid.
#[test]
fn the_walk_exports_clean_and_three_js_agrees() {
    let dir = scratch("walk");
    let rig = rig_of(
        clip_of(&walk_text(), "walk.bvh"),
        "walk.bvh",
        &RigOptions::default(),
    );
    assert!(rig.has_blend_weights(), "the mannequin has smooth weights");
    let Some(clients) = clients("the_walk_exports_clean_and_three_js_agrees") else {
        return;
    };
    for blend in [BlendMode::Linear, BlendMode::Rigid] {
        let options = ExportOptions::all_frames(rig.clip(), blend, "walk");
        let (bytes, written) = export_glb(&rig, &options).expect("export");
        assert_eq!(written.keys, rig.clip().frame_count());
        let file = dir.join(format!("walk-{}.glb", blend.name()));
        std::fs::write(&file, &bytes).expect("write");
        check_with_clients(&clients, &file, &rig, blend, &times(rig.clip()), 0.0, true);
        let (json, bin, _) = export_gltf(&rig, &options, "walk.bin").expect("export");
        let file = dir.join("walk.gltf");
        std::fs::write(&file, json).expect("write");
        std::fs::write(dir.join("walk.bin"), bin).expect("write");
        check_with_clients(&clients, &file, &rig, blend, &times(rig.clip()), 0.0, true);
    }
}

/// Z-up (an Armature node that turns the figure up), a translation channel below the root,
/// no translation channel at all, keys resampled at another rate, and a part of the clip.
#[test]
fn z_up_resampled_parts_and_no_root_motion_export_clean() {
    let dir = scratch("variants");
    let zup = rig_of(z_up_walk(), "zup.bvh", &RigOptions::default());
    assert_ne!(
        zup.mesh_from_bvh(),
        Mat4::IDENTITY,
        "the Z-up walk is turned"
    );
    let (bytes, _) = export_glb(
        &zup,
        &ExportOptions::all_frames(zup.clip(), BlendMode::Linear, "zup"),
    )
    .expect("export");
    assert!(
        glb_json(&bytes)["nodes"][0].get("rotation").is_some(),
        "the Armature turns Z up to Y up"
    );
    let staged = rig_of(
        clip_of(&staged_walk(), "staged.bvh"),
        "staged.bvh",
        &RigOptions::default(),
    );
    let (staged_bytes, _) = export_glb(
        &staged,
        &ExportOptions::all_frames(staged.clip(), BlendMode::Linear, "staged"),
    )
    .expect("export");
    let json = glb_json(&staged_bytes);
    let paths: Vec<(u64, String)> = json["animations"][0]["channels"]
        .as_array()
        .expect("channels")
        .iter()
        .filter(|c| c["target"]["path"] == "translation")
        .map(|c| {
            (
                c["target"]["node"].as_u64().expect("node"),
                c["target"]["path"].as_str().expect("path").to_string(),
            )
        })
        .collect();
    // Stage (node 1) holds still; the walk's root (node 2) walks.
    assert_eq!(paths, vec![(2, "translation".to_string())], "{paths:?}");

    let still = rig_of(
        clip_of(&walk_in_place(), "still.bvh"),
        "still.bvh",
        &RigOptions::default(),
    );
    let (still_bytes, _) = export_glb(
        &still,
        &ExportOptions::all_frames(still.clip(), BlendMode::Linear, "still"),
    )
    .expect("export");
    let still_json = glb_json(&still_bytes);
    assert!(
        still_json["animations"][0]["channels"]
            .as_array()
            .expect("channels")
            .iter()
            .all(|c| c["target"]["path"] == "rotation"),
        "a walk in place has no translation channel"
    );

    let walk = rig_of(
        clip_of(&walk_text(), "walk.bvh"),
        "walk.bvh",
        &RigOptions::default(),
    );
    let ft = walk.clip().frame_time();
    let part = ExportOptions {
        keys: Keys::Frames {
            first: 10,
            last: 40,
        },
        ..ExportOptions::all_frames(walk.clip(), BlendMode::Linear, "part")
    };
    let (part_bytes, written) = export_glb(&walk, &part).expect("export");
    assert_eq!(written.keys, 31);
    let resampled = ExportOptions {
        keys: Keys::Times {
            start: 0.25,
            end: 1.0,
            fps: 24.0,
        },
        ..ExportOptions::all_frames(walk.clip(), BlendMode::Linear, "resampled")
    };
    let (resampled_bytes, written) = export_glb(&walk, &resampled).expect("export");
    assert_eq!(
        written.keys, 19,
        "0.25 to 1 s at 24 fps: 18 steps, both ends"
    );

    let Some(clients) = clients("z_up_resampled_parts_and_no_root_motion_export_clean") else {
        return;
    };
    // Each file written, then checked with the linear weights at its clip's times (or these,
    // `offset` seconds into the clip).
    let check = |name: &str, bytes: &[u8], rig: &Rig, at: Option<(&[f64], f64)>| {
        let file = dir.join(name);
        std::fs::write(&file, bytes).expect("write");
        let all = times(rig.clip());
        let (at, offset) = at.unwrap_or((&all, 0.0));
        check_with_clients(&clients, &file, rig, BlendMode::Linear, at, offset, true);
    };
    check("zup.glb", &bytes, &zup, None);
    check("staged.glb", &staged_bytes, &staged, None);
    check("still.glb", &still_bytes, &still, None);
    let part_times = [10.0 * ft, 17.5 * ft, 40.0 * ft];
    check(
        "part.glb",
        &part_bytes,
        &walk,
        Some((&part_times, 10.0 * ft)),
    );
    // Resampled keys: three.js between two of them blends two blends, so it is compared at the
    // keys themselves (0.25 s + k/24).
    let key_times: Vec<f64> = [0, 1, 7, 18]
        .iter()
        .map(|&k| 0.25 + k as f64 / 24.0)
        .collect();
    check(
        "resampled.glb",
        &resampled_bytes,
        &walk,
        Some((&key_times, 0.25)),
    );
}

/// An OBJ given as --mesh: bound by its groups (rigid) and by bone heat (`--bind smooth`,
/// weighted), both clean and both as vkskin skins them.
#[test]
fn an_obj_mesh_exports_clean_rigid_and_weighted() {
    let dir = scratch("obj");
    std::fs::write(dir.join("walk.bvh"), walk_text()).expect("write");
    let out = Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .current_dir(&dir)
        .args([
            "mannequin",
            "walk.bvh",
            "--detail",
            "3000",
            "-o",
            "body.obj",
        ])
        .output()
        .expect("run vkskin");
    assert!(out.status.success(), "{}", stderr(&out));
    let mut rigs = Vec::new();
    for bind in [
        vkskin::mesh::BindSource::Auto,
        vkskin::mesh::BindSource::Smooth,
    ] {
        let options = RigOptions {
            mesh: Some(dir.join("body.obj")),
            bind,
            ..RigOptions::default()
        };
        let rig = rig_of(clip_of(&walk_text(), "walk.bvh"), "walk.bvh", &options);
        rigs.push(rig);
    }
    assert!(!rigs[0].has_blend_weights(), "groups: one joint a vertex");
    assert!(rigs[1].has_blend_weights(), "bone heat: several");
    let Some(clients) = clients("an_obj_mesh_exports_clean_rigid_and_weighted") else {
        return;
    };
    for (rig, name) in rigs.iter().zip(["groups", "smooth"]) {
        let blend = blend_of(rig);
        let (bytes, _) =
            export_glb(rig, &ExportOptions::all_frames(rig.clip(), blend, name)).expect("export");
        let file = dir.join(format!("{name}.glb"));
        std::fs::write(&file, &bytes).expect("write");
        check_with_clients(&clients, &file, rig, blend, &times(rig.clip()), 0.0, true);
    }
}

/// `--skeleton-only`: joints and animation, no mesh, no skin; `--rest`: no animation, and
/// three.js shows the mesh as it was bound.
#[test]
fn skeleton_only_and_rest_exports() {
    let dir = scratch("parts");
    let rig = rig_of(
        clip_of(&walk_text(), "walk.bvh"),
        "walk.bvh",
        &RigOptions::default(),
    );
    let skeleton = ExportOptions {
        skeleton_only: true,
        ..ExportOptions::all_frames(rig.clip(), BlendMode::Linear, "walk")
    };
    let (bytes, written) = export_glb(&rig, &skeleton).expect("export");
    assert_eq!(written.vertices, 0);
    let json = glb_json(&bytes);
    assert!(json.get("meshes").is_none(), "no mesh");
    // A skin all the same (joints and inverse bind matrices), as Blender writes a BVH: Blender
    // makes an armature of a skin, and of bare nodes only empties.
    assert_eq!(
        json["skins"][0]["joints"].as_array().expect("joints").len(),
        rig.joint_count()
    );
    let end_sites = rig.skeleton().end_sites.len();
    assert_eq!(
        json["nodes"].as_array().expect("nodes").len(),
        1 + rig.joint_count() + end_sites,
        "the Armature, the joints and the End Sites"
    );
    let rest = ExportOptions {
        rest: true,
        ..ExportOptions::all_frames(rig.clip(), BlendMode::Linear, "walk")
    };
    let (rest_bytes, written) = export_glb(&rig, &rest).expect("export");
    assert_eq!(written.keys, 0);
    assert!(glb_json(&rest_bytes).get("animations").is_none());

    let Some(clients) = clients("skeleton_only_and_rest_exports") else {
        return;
    };
    let file = dir.join("skeleton.glb");
    std::fs::write(&file, &bytes).expect("write");
    check_with_clients(
        &clients,
        &file,
        &rig,
        BlendMode::Linear,
        &times(rig.clip()),
        0.0,
        false,
    );
    // The End Sites' nodes sit where the rig's bone tips are.
    let report = clients.check(&file, &[0.0], false);
    let nodes = report.three.node_positions(0);
    let mut world = Vec::new();
    rig.palette_at_time(0.0, Wrap::Clamp, &mut world);
    for (e, end) in rig.skeleton().end_sites.iter().enumerate() {
        let ours = world[end.parent].transform_point3(end.offset);
        let theirs = Vec3::from_array(nodes[1 + rig.joint_count() + e].expect("end site"));
        assert!(
            (ours - theirs).length() <= 1e-4 * height(&rig),
            "end site {e}"
        );
    }
    let file = dir.join("rest.glb");
    std::fs::write(&file, &rest_bytes).expect("write");
    let report = clients.check(&file, &[0.0], true);
    report.assert_clean(&file);
    for (a, b) in report.three.vertices(0).iter().zip(&rig.mesh().positions) {
        assert!(
            (Vec3::from_array(*a) - *b).length() <= 1e-4 * height(&rig),
            "{a:?} vs {b}"
        );
    }
}

/// What the file holds, byte for byte, where the specification is strict: inverse bind
/// matrices whose last row is exactly 0 0 0 1, weights that sum to 1 in double precision within
/// 2e-7 per weight, unit quaternions on one hemisphere from key to key, key times k · frame
/// time, JOINTS_0 in bytes up to 256 joints; and vkskin's own reader gets the rest pose and the
/// weights back.
#[test]
fn the_file_holds_what_the_specification_asks_and_reads_back() {
    let dir = scratch("bytes");
    let rig = rig_of(
        clip_of(&walk_text(), "walk.bvh"),
        "walk.bvh",
        &RigOptions::default(),
    );
    let (bytes, _) = export_glb(
        &rig,
        &ExportOptions::all_frames(rig.clip(), BlendMode::Linear, "walk"),
    )
    .expect("export");
    let json = glb_json(&bytes);
    let bin = glb_bin(&bytes);
    let skin = &json["skins"][0];
    let ibms = floats(
        &json,
        bin,
        skin["inverseBindMatrices"].as_u64().expect("ibm") as usize,
    );
    for m in ibms.chunks_exact(16) {
        assert_eq!([m[3], m[7], m[11], m[15]], [0.0, 0.0, 0.0, 1.0]);
    }
    let attributes = &json["meshes"][0]["primitives"][0]["attributes"];
    let weights = floats(
        &json,
        bin,
        attributes["WEIGHTS_0"].as_u64().expect("w") as usize,
    );
    for w in weights.chunks_exact(4) {
        let sum: f64 = w.iter().map(|&x| f64::from(x)).sum();
        let nonzero = w.iter().filter(|&&x| x != 0.0).count() as f64;
        assert!((sum - 1.0).abs() <= 2e-7 * nonzero, "{w:?} sums to {sum}");
        assert!(w.iter().all(|&x| x >= 0.0));
    }
    let joints_acc = &json["accessors"][attributes["JOINTS_0"].as_u64().expect("j") as usize];
    assert_eq!(joints_acc["componentType"], 5121, "u8 joints for 22 joints");
    let anim = &json["animations"][0];
    let ft = rig.clip().frame_time();
    for (c, channel) in anim["channels"]
        .as_array()
        .expect("channels")
        .iter()
        .enumerate()
    {
        let sampler = &anim["samplers"][channel["sampler"].as_u64().expect("s") as usize];
        assert_eq!(sampler["interpolation"], "LINEAR");
        let input = floats(&json, bin, sampler["input"].as_u64().expect("in") as usize);
        for (k, t) in input.iter().enumerate() {
            assert_eq!(*t, (k as f64 * ft) as f32, "key {k}'s time");
        }
        if channel["target"]["path"] == "rotation" {
            let q = floats(
                &json,
                bin,
                sampler["output"].as_u64().expect("out") as usize,
            );
            let keys: Vec<glam::Quat> = q.chunks_exact(4).map(glam::Quat::from_slice).collect();
            for (k, pair) in keys.windows(2).enumerate() {
                assert!(
                    (pair[1].length() - 1.0).abs() < 1e-6,
                    "channel {c} key {k}: unit"
                );
                assert!(
                    pair[0].dot(pair[1]) >= 0.0,
                    "channel {c} keys {k}, {}: hemisphere",
                    k + 1
                );
            }
        }
    }

    // vkskin's own glTF reader: the same joints in the same places, the same weights.
    let file = dir.join("walk.glb");
    std::fs::write(&file, &bytes).expect("write");
    let back = vkskin::character::load(&file, &Default::default()).expect("read back");
    assert_eq!(back.skeleton.len(), rig.joint_count());
    let h = height(&rig);
    for (j, p) in back.joint_positions().iter().enumerate() {
        let name = &rig.skeleton().joints[j].name;
        assert_eq!(&back.skeleton.joints[j].name, name);
        let ours = rig.rest_palette()[j].w_axis.truncate();
        assert!((*p - ours).length() <= 1e-5 * h, "{name}: {p} vs {ours}");
    }
    assert_eq!(back.mesh.positions, rig.mesh().positions);
    assert_eq!(back.mesh.triangles, rig.mesh().triangles);
    for (v, (a, b)) in back.weights.iter().zip(rig.weights()).enumerate() {
        // As sets: the reader orders equal weights by joint index (`strongest_four`).
        let sorted = |w: &vkskin::mesh::VertexWeights| {
            let mut v: Vec<(u32, f32)> = w.influences().collect();
            v.sort_by_key(|x| x.0);
            v
        };
        let (a, b) = (sorted(a), sorted(b));
        assert_eq!(a.len(), b.len(), "vertex {v}: {a:?} vs {b:?}");
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.0, y.0, "vertex {v}: {a:?} vs {b:?}");
            assert!((x.1 - y.1).abs() <= 1e-6, "vertex {v}: {a:?} vs {b:?}");
        }
    }
}

/// More than 256 joints: JOINTS_0 in u16; more than 65,535 vertices: u32 indices; both clean.
#[test]
fn large_rigs_take_wider_indices() {
    let dir = scratch("wide");
    let mut text = String::from("HIERARCHY\nROOT j0\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n");
    let joints = 300;
    for k in 1..joints {
        text.push_str(&format!(
            "JOINT j{k}\n{{\n  OFFSET 0 0.5 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n"
        ));
    }
    text.push_str("End Site\n{\n  OFFSET 0 0.5 0\n}\n");
    for _ in 0..joints {
        text.push_str("}\n");
    }
    text.push_str("MOTION\nFrames: 3\nFrame Time: 0.1\n");
    for f in 0..3 {
        text.push_str("0 0 0 0 0 0");
        for k in 1..joints {
            text.push_str(&format!(
                " {} 0 0",
                (f as f32) * 0.5 * ((k % 7) as f32 - 3.0)
            ));
        }
        text.push('\n');
    }
    let rig = rig_of(
        clip_of(&text, "tall.bvh"),
        "tall.bvh",
        &RigOptions {
            detail: 4000,
            ..RigOptions::default()
        },
    );
    let (bytes, _) = export_glb(
        &rig,
        &ExportOptions::all_frames(rig.clip(), blend_of(&rig), "tall"),
    )
    .expect("export");
    let json = glb_json(&bytes);
    let joints_acc = &json["accessors"][json["meshes"][0]["primitives"][0]["attributes"]["JOINTS_0"]
        .as_u64()
        .expect("j") as usize];
    assert_eq!(
        joints_acc["componentType"], 5123,
        "u16 joints for 300 joints"
    );
    let walk = rig_of(
        clip_of(&walk_text(), "walk.bvh"),
        "walk.bvh",
        &RigOptions {
            detail: 200_000,
            ..RigOptions::default()
        },
    );
    assert!(walk.mesh().positions.len() > 65_535);
    let (big, _) = export_glb(
        &walk,
        &ExportOptions::all_frames(walk.clip(), BlendMode::Linear, "big"),
    )
    .expect("export");
    let big_json = glb_json(&big);
    let indices = &big_json["accessors"][big_json["meshes"][0]["primitives"][0]["indices"]
        .as_u64()
        .expect("i") as usize];
    assert_eq!(
        indices["componentType"], 5125,
        "u32 indices past 65,535 vertices"
    );
    let Some(clients) = clients("large_rigs_take_wider_indices") else {
        return;
    };
    let file = dir.join("tall.glb");
    std::fs::write(&file, &bytes).expect("write");
    check_with_clients(
        &clients,
        &file,
        &rig,
        blend_of(&rig),
        &times(rig.clip()),
        0.0,
        true,
    );
    let file = dir.join("big.glb");
    std::fs::write(&file, &big).expect("write");
    check_with_clients(&clients, &file, &walk, BlendMode::Linear, &[0.5], 0.0, true);
}

/// Every shared clip on the mannequin, an OBJ as --mesh, and the walk retargeted onto the Godot
/// man: clean, and three.js agrees.
#[test]
fn shared_clips_and_characters_export_clean() {
    let Some(assets) = common::assets("shared_clips_and_characters_export_clean") else {
        return;
    };
    let Some(clients) = clients("shared_clips_and_characters_export_clean") else {
        return;
    };
    let dir = scratch("shared");
    for path in common::asset_bvhs(&assets) {
        let name = path
            .file_stem()
            .expect("stem")
            .to_string_lossy()
            .into_owned();
        let rig = Rig::load(&path, &RigOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        let (bytes, _) = export_glb(
            &rig,
            &ExportOptions::all_frames(rig.clip(), BlendMode::Linear, &name),
        )
        .expect("export");
        let file = dir.join(format!("{name}.glb"));
        std::fs::write(&file, &bytes).expect("write");
        check_with_clients(
            &clients,
            &file,
            &rig,
            BlendMode::Linear,
            &times(rig.clip()),
            0.0,
            true,
        );
    }
    let walk = assets.join("bvh/pybvh__cmu_12_01_walk.bvh");
    let godot = assets.join("mesh/godot-male-base-mesh/male_base_mesh.glb");
    let rig = Rig::load(
        &walk,
        &RigOptions {
            mesh: Some(godot),
            ..RigOptions::default()
        },
    )
    .expect("walk on the Godot man");
    let (bytes, _) = export_glb(
        &rig,
        &ExportOptions::all_frames(rig.clip(), BlendMode::Linear, "walk"),
    )
    .expect("export");
    let file = dir.join("walk-on-godot.glb");
    std::fs::write(&file, &bytes).expect("write");
    check_with_clients(
        &clients,
        &file,
        &rig,
        BlendMode::Linear,
        &times(rig.clip()),
        0.0,
        true,
    );
}

fn vkskin(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run vkskin")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A refusal: exit 2, one line naming `names`, nothing new in `dir`, and `keep` (an older
/// output) as it was.
fn refused(dir: &Path, args: &[&str], names: &str) {
    let before = common::files(dir);
    let out = vkskin(dir, args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    // One line of error (a warning about the clip itself may come before it).
    let errors: Vec<&str> = err
        .lines()
        .filter(|l| !l.starts_with("warning: "))
        .collect();
    assert_eq!(errors.len(), 1, "{args:?}: {err}");
    assert!(errors[0].starts_with("vkskin: "), "{args:?}: {err}");
    assert!(errors[0].contains(names), "{args:?}: names {names}: {err}");
    assert!(out.stdout.is_empty(), "{args:?}");
    assert_eq!(common::files(dir), before, "{args:?}: changed the folder");
}

/// The command as a user runs it: a .glb, a .gltf with its .bin, the summary line; and every
/// refusal one line, exit 2, with nothing written and an older file kept.
#[test]
fn the_command_writes_atomically_and_refuses_in_one_line() {
    let dir = scratch("cli");
    std::fs::write(dir.join("walk.bvh"), walk_text()).expect("write");
    let out = vkskin(&dir, &["export", "walk.bvh", "-o", "walk.glb"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let line = String::from_utf8_lossy(&out.stdout).into_owned();
    let joints = clip_of(&walk_text(), "walk.bvh").skeleton.len();
    assert!(
        line.starts_with(&format!("wrote walk.glb ({joints} joints")),
        "{line}"
    );
    assert!(
        line.contains("linear skinning"),
        "the mannequin's weights by default: {line}"
    );
    let out = vkskin(
        &dir,
        &[
            "export",
            "walk.bvh",
            "-o",
            "walk 2.gltf",
            "--blend",
            "rigid",
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let gltf: Value =
        serde_json::from_slice(&std::fs::read(dir.join("walk 2.gltf")).expect("read"))
            .expect("json");
    assert_eq!(gltf["buffers"][0]["uri"], "walk%202.bin");
    assert_eq!(
        std::fs::metadata(dir.join("walk 2.bin"))
            .expect("bin")
            .len(),
        gltf["buffers"][0]["byteLength"].as_u64().expect("length")
    );

    // A character whose skeleton cannot be mapped onto (a chain of three joints, no humanoid
    // bones): one line naming it, nothing written.
    let chain = common::gltf::strip(&common::gltf::Strip::default()).glb();
    std::fs::write(dir.join("chain.glb"), chain).expect("write");
    refused(
        &dir,
        &[
            "export",
            "walk.bvh",
            "--mesh",
            "chain.glb",
            "-o",
            "walk.glb",
        ],
        "chain.glb",
    );

    // --skeleton-only builds no mannequin, but places the skeleton as the full export does.
    let out = vkskin(
        &dir,
        &["export", "walk.bvh", "--skeleton-only", "-o", "bones.glb"],
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let bones = glb_json(&std::fs::read(dir.join("bones.glb")).expect("read"));
    let full = glb_json(&std::fs::read(dir.join("walk.glb")).expect("read"));
    assert!(bones.get("meshes").is_none() && bones.get("skins").is_some());
    assert_eq!(bones["nodes"][0], full["nodes"][0], "the same Armature");
    assert_eq!(
        bones["animations"][0]["channels"], full["animations"][0]["channels"],
        "the same channels"
    );
    std::fs::remove_file(dir.join("bones.glb")).expect("remove");

    // Refusals: the older walk.glb stays as it was.
    refused(
        &dir,
        &["export", "walk.bvh", "-o", "walk.png"],
        "name a .glb file",
    );
    refused(
        &dir,
        &[
            "export", "walk.bvh", "-o", "walk.glb", "--blend", "dualquat",
        ],
        // The program's own check, with its flags (the library's `ExportError::DualQuat` says
        // it without them).
        "--blend dualquat: glTF skins blend linearly (the specification has no dual quaternion \
         skinning); use --blend linear or rigid",
    );
    refused(
        &dir,
        &[
            "export", "walk.bvh", "-o", "walk.glb", "--frames", "0..9999",
        ],
        "out of range",
    );
    refused(
        &dir,
        &["export", "walk.bvh", "-o", "walk.glb", "--from", "99"],
        "--from 99",
    );
    refused(
        &dir,
        &["export", "walk.bvh", "-o", "walk.glb", "--fps", "0"],
        "--fps 0",
    );
    refused(
        &dir,
        &["export", "walk.bvh", "--mesh", "walk.glb", "-o", "walk.glb"],
        "names an input",
    );
    refused(
        &dir,
        &["export", "walk.bvh", "-o", "nowhere/walk.glb"],
        "nowhere does not exist",
    );
    refused(
        &dir,
        &["export", "missing.bvh", "-o", "walk.glb"],
        "missing.bvh",
    );
    // A folder that cannot be written (a file system that takes no new files).
    refused(
        &dir,
        &["export", "walk.bvh", "-o", "/proc/walk.glb"],
        "/proc/walk.glb",
    );

    // A clip too long for glTF: 29 hours (30 frames an hour apart) at 1000 keys a second is
    // more keys than an export takes, and at 100 keys a second more than f32 seconds keep
    // apart; both refused before anything is allocated.
    let mut long = String::from(
        "HIERARCHY\nROOT a\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition \
         Zrotation Yrotation Xrotation\n  JOINT b\n  {\n    OFFSET 0 1 0\n    CHANNELS 3 \
         Zrotation Yrotation Xrotation\n    End Site\n    {\n      OFFSET 0 1 0\n    }\n  }\n}\n\
         MOTION\nFrames: 30\nFrame Time: 3600\n",
    );
    for f in 0..30 {
        long.push_str(&format!("{f} 0 0 0 0 0 {} 0 0\n", f % 3));
    }
    std::fs::write(dir.join("long.bvh"), long).expect("write");
    refused(
        &dir,
        &["export", "long.bvh", "-o", "walk.glb", "--fps", "1000"],
        "at most 67108864",
    );
    refused(
        &dir,
        &["export", "long.bvh", "-o", "walk.glb", "--fps", "100"],
        "32-bit float",
    );
}

/// Every node name is given once (joints first, as written; a later one that is taken gets
/// `.1`, `.2`, …), so that an engine binding the animation by name cannot mix two joints up; and
/// keys from --from/--to whose end falls a hair past a key do not make two keys one f32 apart.
#[test]
fn node_names_are_unique_and_close_ends_merge() {
    let text = "HIERARCHY\nROOT Leg\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition \
                Zposition Zrotation Yrotation Xrotation\n  JOINT Leg\n  {\n    OFFSET 0 1 0\n    \
                CHANNELS 3 Zrotation Yrotation Xrotation\n    JOINT Leg_end\n    {\n      OFFSET 0 1 0\n      \
                CHANNELS 3 Zrotation Yrotation Xrotation\n      End Site\n      {\n        OFFSET 0 1 0\n      \
                }\n    }\n    End Site\n    {\n      OFFSET 1 0 0\n    }\n  }\n}\nMOTION\nFrames: 3\n\
                Frame Time: 0.1\n0 0 0 0 0 0 0 0 0 0 0 0\n0 0 0 0 0 0 10 0 0 0 0 0\n0 0 0 0 0 0 20 0 0 5 0 0\n";
    let rig = rig_of(clip_of(text, "dup.bvh"), "dup.bvh", &RigOptions::default());
    let (bytes, _) = export_glb(
        &rig,
        &ExportOptions::all_frames(rig.clip(), BlendMode::Linear, "dup"),
    )
    .expect("export");
    let json = glb_json(&bytes);
    let names: Vec<&str> = json["nodes"]
        .as_array()
        .expect("nodes")
        .iter()
        .map(|n| n["name"].as_str().expect("name"))
        .collect();
    let mut unique = names.clone();
    unique.sort_unstable();
    unique.dedup();
    assert_eq!(unique.len(), names.len(), "{names:?}");
    assert_eq!(&names[1..4], &["Leg", "Leg.1", "Leg_end"], "{names:?}");

    let walk = rig_of(
        clip_of(&walk_text(), "walk.bvh"),
        "walk.bvh",
        &RigOptions::default(),
    );
    let ft = walk.clip().frame_time();
    let options = ExportOptions {
        keys: Keys::Times {
            start: 0.0,
            end: 4.0 * ft + 1e-7,
            fps: 1.0 / ft,
        },
        ..ExportOptions::all_frames(walk.clip(), BlendMode::Linear, "near")
    };
    let (_, written) = export_glb(&walk, &options).expect("an end a hair past a key is that key");
    assert_eq!(written.keys, 5);
}

/// The command's own cases: the buffer of an input .gltf is an input too; a .gltf written
/// through a symlink gets its .bin beside the file it really is; a figure far from a metre tall
/// gets a warning with the --scale that fixes it.
#[test]
fn the_command_protects_inputs_and_follows_links() {
    let dir = scratch("cli2");
    std::fs::write(dir.join("walk.bvh"), walk_text()).expect("write");
    let ok = |args: &[&str]| {
        let out = vkskin(&dir, args);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", stderr(&out));
        out
    };
    ok(&["export", "walk.bvh", "--rest", "-o", "char.gltf"]);
    std::fs::copy(dir.join("char.gltf"), dir.join("mine.gltf")).expect("copy");
    // mine.gltf reads char.bin: writing char.gltf (and so char.bin) would replace it.
    refused(
        &dir,
        &[
            "export",
            "walk.bvh",
            "--mesh",
            "mine.gltf",
            "-o",
            "char.gltf",
        ],
        "char.bin",
    );
    std::fs::create_dir(dir.join("real")).expect("mkdir");
    std::fs::write(dir.join("real/t.gltf"), "old").expect("write");
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink("real/t.gltf", dir.join("link.gltf")).expect("symlink");
        ok(&["export", "walk.bvh", "--frames", "0..3", "-o", "link.gltf"]);
        assert!(
            dir.join("real/t.bin").is_file(),
            "the .bin beside the link's target"
        );
        assert!(!dir.join("link.bin").exists());
        assert!(std::fs::symlink_metadata(dir.join("link.gltf"))
            .expect("link")
            .file_type()
            .is_symlink());
    }
    let out = ok(&["export", "walk.bvh", "--frames", "0..0", "-o", "one.glb"]);
    let line = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(line.contains("; 1 key in "), "{line}");
    // The built-in walk is in centimetres: a warning that names the scale; at --scale 0.01 it is
    // in metres, and there is none.
    let err = stderr(&out);
    assert!(
        err.contains("glTF's unit is the metre") && err.contains("--scale 0.0096"),
        "{err}"
    );
    let out = ok(&["export", "walk.bvh", "--scale", "0.01", "-o", "metres.glb"]);
    assert!(!stderr(&out).contains("warning"), "{}", stderr(&out));
    // An export exported again (a glTF FILE plays its own animation): the same poses, and no
    // units warning (a character keeps its own units; --scale does not apply to it).
    let out = ok(&["export", "metres.glb", "-o", "again.glb"]);
    assert!(stderr(&out).is_empty(), "{}", stderr(&out));
    let pose = |file: &str| {
        let out = ok(&["pose", file, "--frame", "17", "--json"]);
        let v: Value = serde_json::from_slice(&out.stdout).expect("json");
        v["frames"]["17"].clone()
    };
    let (a, b) = (pose("metres.glb"), pose("again.glb"));
    let points = |v: &Value| -> Vec<f64> {
        v.as_array()
            .expect("joints")
            .iter()
            .flat_map(|p| {
                p.as_array()
                    .expect("xyz")
                    .iter()
                    .map(|x| x.as_f64().expect("n"))
            })
            .collect()
    };
    let (a, b) = (points(&a), points(&b));
    assert_eq!(a.len(), b.len());
    // The same to float rounding (the figure is about 1.8 m tall).
    assert!(
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-5),
        "{a:?} vs {b:?}"
    );

    // `info` on the export: a character in its own frame, not the mannequin's bind-pose search.
    let out = ok(&["info", "metres.glb"]);
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(text.contains("bind pose:   the file's own"), "{text}");
    assert!(text.contains("up axis:     +Y (glTF's)"), "{text}");
    assert!(stderr(&out).is_empty(), "{}", stderr(&out));
}
