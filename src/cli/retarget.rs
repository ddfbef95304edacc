//! `vkskin map FILE`: the humanoid bones found in a clip or a character, and which are missing.
//! `vkskin retarget SOURCE.bvh --to TARGET -o OUT.bvh`: the clip on another skeleton, as BVH.

use std::path::{Path, PathBuf};

use serde_json::json;
use vkskin::anim::{Clip, Skeleton, TranslationMode};
use vkskin::retarget::{self, humanoid, RetargetOptions, Retargeting, UserMap};

#[derive(clap::Args)]
pub struct MapArgs {
    /// A BVH clip, or a character: .glb/.gltf (skinned glTF) or .mhskel (MakeHuman rig).
    pub file: PathBuf,
    /// Print JSON: {"file": ..., "bones": {"hips": "Hips", ..., "leftToes": null},
    /// "missing": [...], "missing_required": [...]}.
    #[arg(long)]
    pub json: bool,
    /// glTF: the node whose skin to read (default: the first node with a skin).
    #[arg(long, value_name = "NAME")]
    pub node: Option<String>,
}

/// A skeleton and its rest positions from any file `map` and `retarget --to` take.
fn skeleton_of(path: &Path, node: Option<&str>) -> Result<(Skeleton, String), super::Error> {
    let name = vkskin::input::shown_path(path);
    if vkskin::character::is_character_file(path) {
        let c = vkskin::character::load(
            path,
            &vkskin::character::CharacterOptions {
                node: node.map(str::to_string),
                mesh: None,
            },
        )?;
        for w in &c.warnings {
            eprintln!("warning: {w}");
        }
        Ok((c.skeleton, name))
    } else {
        let bvh = vkskin::anim::bvh::load(path)?;
        Ok((retarget::bvh_form(&bvh.skeleton), name))
    }
}

pub fn run_map(args: MapArgs) -> Result<(), super::Error> {
    let (skeleton, name) = skeleton_of(&args.file, args.node.as_deref())?;
    let map = humanoid::find(&skeleton, &skeleton.rest_positions());
    let rows = humanoid::describe(&map, &skeleton);
    let missing: Vec<&str> = rows
        .iter()
        .filter(|(_, j)| j.is_none())
        .map(|(b, _)| b.as_str())
        .collect();
    let missing_required: Vec<&str> = map.missing_required().iter().map(|b| b.name()).collect();
    let text = if args.json {
        let bones: serde_json::Map<String, serde_json::Value> = rows
            .iter()
            .map(|(b, j)| {
                (
                    b.clone(),
                    j.clone().map_or(serde_json::Value::Null, Into::into),
                )
            })
            .collect();
        let mut s = serde_json::to_string_pretty(&json!({
            "file": name,
            "bones": bones,
            "missing": missing,
            "missing_required": missing_required,
        }))?;
        s.push('\n');
        s
    } else {
        use std::fmt::Write;
        let mut s = String::new();
        let found = rows.len() - missing.len();
        let _ = writeln!(s, "file:     {name}");
        let _ = writeln!(
            s,
            "humanoid: {found} of {} bones found; {}",
            rows.len(),
            if missing_required.is_empty() {
                "all 15 required ones are there, so clips retarget onto it and from it".to_string()
            } else {
                format!(
                    "required ones missing: {} (give --map FILE.json)",
                    missing_required.join(", ")
                )
            }
        );
        for (b, j) in &rows {
            let _ = writeln!(
                s,
                "  {b:<14} {}",
                j.as_deref()
                    .map_or("(missing)".to_string(), vkskin::input::escaped)
            );
        }
        s
    };
    super::info::write_stdout(text.as_bytes())
}

#[derive(clap::Args)]
pub struct RetargetArgs {
    /// The clip (BVH).
    pub file: PathBuf,
    /// The skeleton to put it on: a character (.glb/.gltf, .mhskel) or another BVH's rest pose.
    #[arg(long, value_name = "TARGET")]
    pub to: PathBuf,
    /// Where to write the retargeted clip (BVH: the target's joints, the same frames and frame
    /// time); `-` is standard output.
    #[arg(short, long)]
    pub output: PathBuf,
    /// A JSON object of clip joint → target joint names ({"LeftArm": "upper_arm.L"}; null
    /// leaves a joint out) that overrides what was matched.
    #[arg(long, value_name = "FILE.json")]
    pub map: Option<PathBuf>,
    /// auto, or off: refuse unless the two skeletons are the same joint for joint.
    #[arg(long, default_value = "auto", value_name = "MODE")]
    pub retarget: Retargeting,
    /// How the clip's position channels combine with OFFSET: auto, add or replace.
    #[arg(long, default_value = "auto")]
    pub translation: TranslationMode,
    /// glTF: the node whose skin to read.
    #[arg(long, value_name = "NAME")]
    pub node: Option<String>,
}

pub fn run_retarget(args: RetargetArgs) -> Result<(), super::Error> {
    let mut inputs = vec![args.file.as_path(), args.to.as_path()];
    inputs.extend(args.map.as_deref());
    super::check_not_an_input(&args.output, &inputs)?;
    let kind = args
        .output
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    if matches!(
        kind.as_deref(),
        Some("png" | "gif" | "obj" | "glb" | "gltf" | "mhw" | "mhskel" | "json")
    ) {
        return Err(format!(
            "{}: retarget writes BVH: name a .bvh file",
            vkskin::input::shown_path(&args.output)
        )
        .into());
    }
    let options = RetargetOptions {
        mode: args.retarget,
        map: args.map.as_deref().map(UserMap::load).transpose()?,
    };
    let clip: Clip = super::load_clip(&args.file, args.translation)?;
    let source = vkskin::input::shown_path(&args.file);
    clip.check_every_frame()
        .map_err(|e| format!("{source}: {e}"))?;
    let (target, target_name) = skeleton_of(&args.to, args.node.as_deref())?;
    let (out, matching) = retarget::onto(&clip, &source, &target, &target_name, &options)?;
    out.check_every_frame()
        .map_err(|e| format!("{source} onto {target_name}: {e}"))?;
    let text = vkskin::anim::bvh::write::write(&out.skeleton, &out.motion);
    vkskin::output::AtomicFile::write_file(&args.output, text.as_bytes())?;
    let frames = out.frame_count();
    outln!(
        "wrote {} ({frames} frame{} of {} joints; {} of them matched to the clip's)",
        vkskin::input::shown_path(&args.output),
        if frames == 1 { "" } else { "s" },
        out.skeleton.len(),
        matching.pairs.len()
    )
}
