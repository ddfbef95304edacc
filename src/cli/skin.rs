//! `vkskin skin FILE.bvh [--mesh M.obj] (--frame N | --time T | --rest) -o posed.obj`: the posed
//! mesh from the CPU reference skinning, same vertex order and faces as the input, with one
//! `vn` per face.

use std::path::PathBuf;

use glam::{Mat4, Vec3};
use vkskin::anim::Wrap;
use vkskin::mesh::{cpu_skin, obj};

use super::bind::{load_rig, Rig, RigArgs};

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("when").required(true).args(["frame", "time", "rest"])))]
pub struct Args {
    #[command(flatten)]
    pub rig: RigArgs,
    /// The frame to pose (0-based).
    #[arg(long)]
    pub frame: Option<usize>,
    /// The time in seconds, between frames (clamped to the clip).
    #[arg(long)]
    pub time: Option<f64>,
    /// The rest pose: gives back the input positions (to float rounding).
    #[arg(long)]
    pub rest: bool,
    /// The OBJ to write.
    #[arg(short, long)]
    pub output: PathBuf,
}

pub fn run(args: Args) -> Result<(), super::Error> {
    let rig = load_rig(&args.rig)?;
    let world = pose(&rig, &args)?;
    let vertices = cpu_skin::prepare(&rig.mesh, &rig.binding.vertex_joint, &rig.rest_world);
    let positions = skin_positions(&vertices, &world);
    let normals = cpu_skin::flat_normals(&positions, &rig.mesh.triangles);
    obj::save(&args.output, &rig.mesh, &positions, Some(&normals))?;
    println!(
        "{}: {} vertices, {} triangles ({}, bound by {})",
        args.output.display(),
        positions.len(),
        normals.len(),
        rig.mesh_name,
        rig.binding.source.name()
    );
    Ok(())
}

/// The joint world matrices, in the mesh's frame, of the pose the arguments ask for.
fn pose(rig: &Rig, args: &Args) -> Result<Vec<Mat4>, super::Error> {
    if args.rest {
        return Ok(rig.rest_world.clone());
    }
    let clip = &rig.clip;
    let mut world = Vec::new();
    if let Some(frame) = args.frame {
        let n = clip.frame_count();
        if frame >= n.max(1) {
            return Err(format!(
                "{}: frame {frame} is out of range: the clip has {n} frames (0 to {})",
                args.rig.file.display(),
                n.saturating_sub(1)
            )
            .into());
        }
        clip.world_at_frame(frame, &mut world);
    } else if let Some(t) = args.time {
        if !t.is_finite() {
            return Err(format!("--time {t} is not a finite number of seconds").into());
        }
        clip.world_at_time(t, Wrap::Clamp, &mut world);
    }
    // mesh_from_joint = mesh_from_bvh * bvh_from_joint
    Ok(world.iter().map(|w| rig.mesh_from_bvh * *w).collect())
}

/// Skinning on the CPU reference path. (The renderer issue adds `--gpu`, which takes the same
/// vertices and matrices to the GPU here.)
fn skin_positions(vertices: &[vkskin::mesh::SkinVertex], world: &[Mat4]) -> Vec<Vec3> {
    cpu_skin::skin(vertices, world)
}
