//! `vkskin mannequin FILE.bvh -o mannequin.obj [--detail N]`: a smooth closed skin around the
//! skeleton in its bind pose (`--bind-pose`), turned Y-up like any OBJ, with groups named after joints.

use std::path::PathBuf;

use vkskin::anim::UpAxis;
use vkskin::mesh::{mannequin, obj};
use vkskin::rig::{mannequin_for, RigOptions};

#[derive(clap::Args)]
pub struct Args {
    /// The BVH file: a skeleton of at most 10,000 joints (a bigger one needs a mesh of its own,
    /// given to the other commands with --mesh).
    pub file: PathBuf,
    /// The OBJ to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// About how many triangles (64 to 4,000,000).
    #[arg(long, default_value_t = mannequin::DEFAULT_TRIANGLES)]
    pub detail: usize,
    /// The BVH's up axis: x, y or z, optionally signed (-z: up is the BVH's -Z); default:
    /// guessed from the rest pose. The mannequin is written with it turned to +Y, so
    /// `skin`/`bind --mesh` find it aligned by default.
    #[arg(long, allow_hyphen_values = true)]
    pub up: Option<UpAxis>,
    /// Mesh units per BVH unit, 1e-6 to 1e6.
    #[arg(long, default_value_t = 1.0)]
    pub scale: f32,
    /// The pose the mannequin is built around: rest, frame:N or auto (the rest pose when it is
    /// a plausible standing figure with its limbs apart, else the first frame that is; `info`
    /// says which).
    #[arg(long, default_value = "auto", value_name = "POSE")]
    pub bind_pose: vkskin::anim::BindPose,
}

pub fn run(args: Args) -> Result<(), super::Error> {
    super::check_not_an_input(&args.output, &[&args.file])?;
    let options = RigOptions {
        up: args.up,
        scale: args.scale,
        detail: args.detail,
        ..RigOptions::default()
    };
    // --detail first, then --scale, as before the library had these checks.
    vkskin::rig::check_detail(args.detail)?;
    options.check()?;
    super::check_output_file(&args.output, "an .obj file")?;
    super::check_obj_name("mannequin", &args.output)?;
    let clip = super::load_any_clip(&args.file, vkskin::anim::TranslationMode::Auto, &None, None)?;
    let skeleton = &clip.skeleton;
    if skeleton.is_empty() {
        return Err(format!(
            "{}: the BVH has no joints",
            vkskin::input::shown_path(&args.file)
        )
        .into());
    }
    let shown = vkskin::input::shown_path(&args.file);
    vkskin::rig::check_mannequin_joints(skeleton, &shown)?;
    let pose = clip
        .bind_pose(args.bind_pose)
        .map_err(|e| format!("{shown}: {e} (--bind-pose)"))?;
    // A frame whose values overflow is named as `pose` names it.
    let at = pose
        .frame
        .map_or(vkskin::anim::PoseAt::Other, vkskin::anim::PoseAt::Frame);
    clip.check_finite(at, &pose.world)
        .map_err(|e| format!("{shown}: {e}"))?;
    let start = std::time::Instant::now();
    let (mesh, _) = mannequin_for(skeleton, &pose.world, &options, &shown)?;
    let took = start.elapsed();
    obj::save(&args.output, &mesh, &mesh.positions, None)?;
    outln!(
        "{}: {} vertices, {} triangles, {} groups, made in {:.0} ms",
        vkskin::input::shown_path(&args.output),
        mesh.positions.len(),
        mesh.triangles.len(),
        mesh.groups.len(),
        took.as_secs_f64() * 1e3
    )?;
    Ok(())
}
