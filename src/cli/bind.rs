//! `vkskin bind FILE.bvh --mesh M.obj`: which joint every vertex belongs to, and why.
//!
//! Also home of [`RigArgs`], the flags of [`vkskin::rig::RigOptions`] that every command that
//! binds shares, and [`load_rig`], which makes the [`Rig`] and prints its warnings.

use std::path::PathBuf;

use glam::Vec3;
use serde_json::json;
use vkskin::anim::{Clip, TranslationMode, UpAxis};
use vkskin::mesh::bind::{BindSource, Offset};
use vkskin::mesh::mannequin;
use vkskin::rig::{Rig, RigOptions};

/// The options that say which mesh goes with the BVH and how they meet.
#[derive(clap::Args, Clone, Debug)]
pub struct RigArgs {
    /// The clip: a BVH file, or a glTF character (.glb/.gltf) playing its own animation (see
    /// --animation). A glTF FILE without --mesh is both the character and the clip, played
    /// exactly as the file moves it; with --mesh (or --skeleton) its animation is a clip like a
    /// BVH's, retargeted onto that character.
    pub file: PathBuf,
    /// glTF FILE: the animation to play, by name or index (default: the first; a file with
    /// none shows its node pose as one frame).
    #[arg(long, value_name = "NAME|INDEX", allow_hyphen_values = true)]
    pub animation: Option<String>,
    /// The mesh: an OBJ (Y-up), or a character with a skeleton of its own — a skinned glTF
    /// (.glb, or .gltf with its .bin) or a MakeHuman rig (.mhskel, over the base.obj beside
    /// it), which the clip is retargeted onto. Without it, the mannequin made for the BVH (see
    /// `vkskin mannequin`; it is made for at most 10,000 joints).
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    /// The OBJ's rig: a MakeHuman .mhskel (its weights_file gives the weights), or a BVH whose
    /// rest pose the mesh was modelled in (--bind says how vertices find joints). The clip is
    /// retargeted onto it.
    #[arg(long, value_name = "FILE")]
    pub skeleton: Option<PathBuf>,
    /// When the clip's skeleton is not the character's: auto (match the humanoid bones by name
    /// and structure, align the rest poses, scale the hips' path by the legs' ratio) or off
    /// (refuse, naming the first joint that differs).
    #[arg(long, default_value = "auto", value_name = "MODE")]
    pub retarget: vkskin::retarget::Retargeting,
    /// A JSON object of clip joint → character joint names ({"LeftArm": "upper_arm.L"}; null
    /// leaves a joint out) that overrides what retargeting matched.
    #[arg(long, value_name = "FILE.json")]
    pub map: Option<PathBuf>,
    /// glTF: the node whose skinned mesh to draw (default: the first node with a skin).
    #[arg(long, value_name = "NAME")]
    pub node: Option<String>,
    /// Where each vertex's joints come from: auto, groups, nearest, weights=FILE (a MakeHuman
    /// .mhw: four weighted joints per vertex, eight on --skinning compute) or smooth (automatic weights by bone heat,
    /// for any mesh). auto: groups when every vertex lies in a group named after a joint, else
    /// nearest. weights= and smooth make --blend auto blend linearly.
    #[arg(long, default_value = "auto")]
    pub bind: BindSource,
    /// The BVH's up axis: x, y or z, optionally signed (-z: up is the BVH's -Z); default:
    /// guessed from the rest pose, as `info` says (it can guess any of the six). The BVH is
    /// turned so that this axis becomes the mesh's +Y.
    #[arg(long, allow_hyphen_values = true)]
    pub up: Option<UpAxis>,
    /// Mesh units per BVH unit, 1e-6 to 1e6.
    #[arg(long, default_value_t = 1.0)]
    pub scale: f32,
    /// Where the turned and scaled skeleton goes: auto (centred on the mesh along its left-right
    /// axis only), none, or X,Y,Z in mesh units.
    #[arg(long, default_value = "auto", allow_hyphen_values = true)]
    pub offset: Offset,
    /// Triangles of the mannequin used when --mesh is not given (64 to 4,000,000).
    #[arg(long, default_value_t = mannequin::DEFAULT_TRIANGLES)]
    pub detail: usize,
    /// How position channels combine with OFFSET: auto, add or replace.
    #[arg(long, default_value = "auto")]
    pub translation: TranslationMode,
    /// Leave out the triangles of OBJ groups with this name (a trailing * matches any ending;
    /// repeatable), e.g. `--hide 'helper-*' --hide 'joint-*'` for MakeHuman's base.obj. The
    /// mannequin's groups are the joints' names. At most 1,000 patterns; those that match no
    /// group are one warning that lists the groups.
    #[arg(long, value_name = "GROUP")]
    pub hide: Vec<String>,
    /// The pose the mesh is bound in: rest, frame:N or auto. auto: for the mannequin the rest
    /// pose when it is a plausible standing figure with its limbs apart, else the first frame
    /// that is (`info` says which and why); an OBJ keeps the rest pose unless a frame is given.
    #[arg(long, default_value = "auto", value_name = "POSE")]
    pub bind_pose: vkskin::anim::BindPose,
}

impl RigArgs {
    /// The flags as the library's options.
    pub fn options(&self) -> RigOptions {
        RigOptions {
            mesh: self.mesh.clone(),
            bind: self.bind.clone(),
            up: self.up,
            scale: self.scale,
            offset: self.offset,
            detail: self.detail,
            prisms: false,
            translation: self.translation,
            hide: self.hide.clone(),
            bind_pose: self.bind_pose,
            skeleton: self.skeleton.clone(),
            retarget: self.retarget,
            map: self.map.clone(),
            node: self.node.clone(),
            skeleton_only: false,
        }
    }
}

/// Reads everything [`RigArgs`] names and binds it, printing the warnings.
pub fn load_rig(args: &RigArgs) -> Result<Rig, super::Error> {
    load_rig_with(args, args.options(), false)
}

/// [`load_rig`] with `options` in place of the flags' own (a command's additions to them), and a
/// BVH clip made lazily when `lazy` ([`vkskin::anim::Clip::new_lazy`]: for a command that visits
/// each frame once, as `export` does, and needs no decoded frames kept).
pub fn load_rig_with(
    args: &RigArgs,
    mut options: RigOptions,
    lazy: bool,
) -> Result<Rig, super::Error> {
    let name = vkskin::input::shown_path(&args.file);
    if !super::is_gltf(&args.file) {
        if args.animation.is_some() {
            return Err(format!(
                "--animation picks an animation of a glTF FILE (.glb or .gltf); {name} is not one"
            )
            .into());
        }
        // The options first: a bad --scale is reported before a slow load.
        options.check()?;
        let bvh = super::load_bvh(&args.file)?;
        let clip = if lazy {
            Clip::new_lazy(bvh, args.translation)
        } else {
            Clip::new(bvh, args.translation)
        };
        return rig_from_clip(&name, &options, clip);
    }
    // A glTF clip carries its own translation rule (positions replace OFFSETs where the
    // animation moves a joint).
    if args.translation != TranslationMode::Auto {
        return Err(format!(
            "--translation applies to a BVH FILE; {name}'s animation says where its joints are"
        )
        .into());
    }
    let choice = super::animation_choice(&args.animation);
    if options.mesh.is_some() || options.skeleton.is_some() {
        // Another character: the glTF's animation is a clip like any other, retargeted onto it
        // (`--node` names the node of the --mesh glTF).
        options.check()?;
        let animated = vkskin::character::gltf::animation::load(&args.file, None, &choice)?;
        for w in &animated.character.warnings {
            eprintln!("warning: {w}");
        }
        let mut rig = rig_from_clip(&name, &options, animated.clip)?;
        rig.add_notes(animated.character.notes);
        return Ok(rig);
    }
    // The file is the character: its own animation on its own skeleton, copied exactly.
    for (flag, given) in [
        ("--map", options.map.is_some()),
        (
            "--retarget off",
            options.retarget == vkskin::retarget::Retargeting::Off,
        ),
    ] {
        if given {
            return Err(format!(
                "{flag} applies when a clip is retargeted onto another character (--mesh); \
                 {name} plays its own animation on its own skeleton"
            )
            .into());
        }
    }
    let animated =
        vkskin::character::gltf::animation::load(&args.file, options.node.as_deref(), &choice)?;
    if animated.skeleton_only {
        // No skinned mesh (a skeleton-only export): the clip on its node tree, dressed in the
        // mannequin like a BVH's, with the mannequin's flags.
        options.check()?;
        for w in &animated.character.warnings {
            eprintln!("warning: {w}");
        }
        let mut rig = rig_from_clip(&name, &options, animated.clip)?;
        rig.add_notes(animated.character.notes);
        return Ok(rig);
    }
    // As a character mesh: the placing and binding flags (--up, --scale, --bind, ...) are
    // refused as they are for `--mesh C.glb`, and --node is allowed.
    options.mesh = Some(args.file.clone());
    options.check()?;
    let rig = Rig::from_character_clip(animated.clip, &name, animated.character, &options)?;
    for w in rig.warnings() {
        eprintln!("warning: {}", super::hint::warning(w));
    }
    Ok(rig)
}

/// [`load_rig`] for a clip already in memory (`name` only names it in messages).
pub fn rig_from_clip(name: &str, options: &RigOptions, clip: Clip) -> Result<Rig, super::Error> {
    let rig = Rig::from_clip(clip, name, options)?;
    for w in rig.warnings() {
        eprintln!("warning: {}", super::hint::warning(w));
    }
    Ok(rig)
}

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub rig: RigArgs,
    /// Print JSON: {"joints": [...], "vertex_joint": [...], "influences": [[...], ...],
    /// "weights": [[...], ...], "source": ..., "mesh_from_bvh": [16]}. vertex_joint is each
    /// vertex's (strongest) joint; influences and weights its up to four joints, strongest
    /// first, and their weights (summing to 1); linear and dualquat blend these, rounded to
    /// 16 bits (the GPU's `unorm16`).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<(), super::Error> {
    let rig = load_rig(&args.rig)?;
    if args.json {
        let joints: Vec<&str> = rig
            .skeleton()
            .joints
            .iter()
            .map(|j| j.name.as_str())
            .collect();
        let influences: Vec<Vec<u32>> = rig
            .weights()
            .iter()
            .map(|w| w.influences().map(|(j, _)| j).collect())
            .collect();
        let weights: Vec<Vec<f32>> = rig
            .weights()
            .iter()
            .map(|w| w.influences().map(|(_, w)| w).collect())
            .collect();
        let out = json!({
            "joints": joints,
            "vertex_joint": rig.binding().vertex_joint,
            "influences": influences,
            "weights": weights,
            "source": rig.binding().source.name(),
            "mesh_from_bvh": rig.mesh_from_bvh().to_cols_array(),
        });
        // writeln, not println: a closed pipe (`| head`) is an error, not a panic.
        // A closed pipe (`| head`) or a full disk is an error, not a panic.
        return outln!("{out}");
    }
    print_summary(&rig)
}

/// Vertices per joint, joints with none, and vertices far from their joint's bones.
fn print_summary(rig: &Rig) -> Result<(), super::Error> {
    let skeleton = rig.skeleton();
    let b = rig.binding();
    outln!(
        "{}: {} vertices, {} triangles; {}: {} joints; bound by {}",
        rig.mesh_name(),
        rig.mesh().positions.len(),
        rig.mesh().triangles.len(),
        skeleton.joints.first().map_or("", |_| "skeleton"),
        skeleton.len(),
        b.source.name()
    )?;
    let mesh_from_bvh = rig.mesh_from_bvh();
    let t = mesh_from_bvh.w_axis.truncate();
    let scale = mesh_from_bvh.x_axis.truncate().length();
    let up = mesh_from_bvh
        .inverse()
        .transform_vector3(Vec3::Y)
        .normalize_or_zero();
    outln!(
        "BVH into mesh frame: up {} -> +Y, scale {scale}, offset ({}, {}, {})",
        axis_name(up),
        t.x,
        t.y,
        t.z
    )?;
    let count = rig.vertices_per_joint();
    outln!("vertices per joint:")?;
    // Names escaped (`--json` leaves that to JSON's own escapes): a joint named with an ESC
    // would drive the terminal.
    let names: Vec<String> = skeleton
        .joints
        .iter()
        .map(|j| vkskin::input::escaped(&j.name))
        .collect();
    let width = names.iter().map(|n| n.chars().count()).max().unwrap_or(0);
    for (j, name) in names.iter().enumerate() {
        if count[j] > 0 {
            outln!("  {:width$}  {}", name, count[j])?;
        }
    }
    let empty: Vec<&str> = names
        .iter()
        .zip(&count)
        .filter(|(_, &c)| c == 0)
        .map(|(n, _)| n.as_str())
        .collect();
    if !empty.is_empty() {
        outln!(
            "joints without vertices ({}): {}",
            empty.len(),
            empty.join(", ")
        )?;
    }
    let (far, limit) = rig.far_vertices();
    outln!("far vertices (more than {limit} from their joint's bones): {far}")?;
    if b.weights.is_some() {
        outln!(
            "vertices without weights (bound to the nearest bone): {}",
            b.unweighted
        )?;
        if !b.unknown_bones.is_empty() {
            outln!(
                "weight-file bones not in the skeleton (ignored): {}",
                b.unknown_bones
                    .iter()
                    .map(|b| vkskin::input::escaped(b))
                    .collect::<Vec<_>>()
                    .join(", ")
            )?;
        }
    }
    Ok(())
}

/// `+X`, `-Z`, ... for an axis-aligned unit vector; the vector itself otherwise.
fn axis_name(v: Vec3) -> String {
    for axis in 0..3 {
        for negative in [false, true] {
            let u = UpAxis { axis, negative };
            if v.abs_diff_eq(u.vector(), 1e-4) {
                return u.name();
            }
        }
    }
    format!("({}, {}, {})", v.x, v.y, v.z)
}
