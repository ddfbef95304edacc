//! `vkskin bind FILE.bvh --mesh M.obj`: which joint every vertex belongs to, and why.
//!
//! Also home of [`RigArgs`] and [`load_rig`], the steps `bind` and `skin` share: read the BVH
//! and the mesh (or make the mannequin), bring the BVH into the mesh's frame, bind.

use std::path::PathBuf;

use glam::{Mat4, Vec3};
use serde_json::json;
use vkskin::anim::{Clip, TranslationMode, UpAxis};
use vkskin::mesh::bind::{self, Alignment, BindSource, Binding, Offset};
use vkskin::mesh::{mannequin, obj, Mesh};

/// The options that say which mesh goes with the BVH and how they meet.
#[derive(clap::Args, Clone, Debug)]
pub struct RigArgs {
    /// The BVH file.
    pub file: PathBuf,
    /// The OBJ mesh (Y-up). Without it, the mannequin made for the BVH (see `vkskin mannequin`).
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    /// Where each vertex's joint comes from: auto, groups, nearest or weights=FILE (a MakeHuman
    /// .mhw). auto: groups when every vertex lies in a group named after a joint, else nearest.
    #[arg(long, default_value = "auto")]
    pub bind: BindSource,
    /// The BVH's up axis, y or z (default: guessed from the rest pose, as `info` says). The BVH
    /// is turned so that this axis becomes the mesh's +Y.
    #[arg(long, value_parser = bind::parse_up)]
    pub up: Option<UpAxis>,
    /// Mesh units per BVH unit.
    #[arg(long, default_value_t = 1.0)]
    pub scale: f32,
    /// Where the turned and scaled skeleton goes: auto (centred on the mesh along its left-right
    /// axis only), none, or X,Y,Z in mesh units.
    #[arg(long, default_value = "auto", allow_hyphen_values = true)]
    pub offset: Offset,
    /// Triangles of the mannequin used when --mesh is not given.
    #[arg(long, default_value_t = mannequin::DEFAULT_TRIANGLES)]
    pub detail: usize,
    /// How position channels combine with OFFSET: auto, add or replace.
    #[arg(long, default_value = "auto")]
    pub translation: TranslationMode,
    /// Leave out the triangles of OBJ groups with this name (a trailing * matches any ending;
    /// repeatable), e.g. `--hide 'helper-*' --hide 'joint-*'` for MakeHuman's base.obj.
    #[arg(long, value_name = "GROUP")]
    pub hide: Vec<String>,
}

/// Drops the triangles whose group matches one of `patterns` (`name` or `prefix*`). Vertices
/// stay, so the vertex order (and every index into it) is unchanged.
fn hide_groups(mesh: &mut Mesh, patterns: &[String], file: &str) -> Result<(), super::Error> {
    if patterns.is_empty() {
        return Ok(());
    }
    let matches = |name: &str| {
        patterns.iter().any(|p| match p.strip_suffix('*') {
            Some(prefix) => name.starts_with(prefix),
            None => name == p,
        })
    };
    let hidden: Vec<bool> = mesh.groups.iter().map(|g| matches(g)).collect();
    let keep: Vec<bool> = mesh
        .triangle_group
        .iter()
        .map(|&g| !hidden.get(g as usize).copied().unwrap_or(false))
        .collect();
    let mut k = keep.iter();
    mesh.triangles.retain(|_| *k.next().unwrap_or(&true));
    let mut k = keep.iter();
    mesh.triangle_group.retain(|_| *k.next().unwrap_or(&true));
    if mesh.triangles.is_empty() {
        return Err(format!("{file}: --hide left no triangles").into());
    }
    Ok(())
}

/// A BVH clip, its mesh and the binding between them.
pub struct Rig {
    pub clip: Clip,
    pub mesh: Mesh,
    /// The mesh's file, or `"mannequin"`.
    pub mesh_name: String,
    /// Premultiplies every joint world matrix of the BVH (rest pose and frames).
    pub mesh_from_bvh: Mat4,
    /// The rest pose in the mesh's frame.
    pub rest_world: Vec<Mat4>,
    pub binding: Binding,
}

/// Reads everything [`RigArgs`] names and binds it.
pub fn load_rig(args: &RigArgs) -> Result<Rig, super::Error> {
    if !(args.scale.is_finite() && args.scale > 0.0) {
        return Err(format!("--scale {} must be a positive number", args.scale).into());
    }
    let clip = super::load_clip(&args.file, args.translation)?;
    rig_from_clip(args, clip)
}

/// [`load_rig`] for a clip already in memory (`args.file` then only names it in messages).
pub fn rig_from_clip(args: &RigArgs, clip: Clip) -> Result<Rig, super::Error> {
    let skeleton = &clip.skeleton;
    if skeleton.is_empty() {
        return Err(format!("{}: the BVH has no joints", args.file.display()).into());
    }
    let align = Alignment {
        up: args.up,
        scale: args.scale,
        offset: args.offset,
    };
    let (mesh, mesh_name, mesh_from_bvh) = match &args.mesh {
        Some(path) => {
            let mut mesh = obj::load(path)?;
            hide_groups(&mut mesh, &args.hide, &path.display().to_string())?;
            let m = align.mesh_from_bvh(skeleton, Some(&mesh));
            (mesh, path.display().to_string(), m)
        }
        None => {
            check_detail(args.detail)?;
            // The mannequin is made around the skeleton itself: there is nothing to centre on.
            let m = align.mesh_from_bvh(skeleton, None);
            (
                mannequin::build_in(skeleton, m, args.detail),
                "mannequin".to_string(),
                m,
            )
        }
    };
    let rest_world: Vec<Mat4> = skeleton
        .rest_world()
        .iter()
        .map(|w| mesh_from_bvh * *w)
        .collect();
    let binding = bind::bind(&mesh, skeleton, &rest_world, &args.bind).map_err(|e| {
        if args.mesh.is_some() {
            format!("{mesh_name}: {e}")
        } else {
            e.to_string()
        }
    })?;
    if let BindSource::Weights(file) = &args.bind {
        let file = file.display();
        if binding.unweighted > 0 {
            eprintln!(
                "warning: {file}: {} of {} vertices have no weight on this skeleton's joints; \
                 they are bound to the nearest bone",
                binding.unweighted,
                mesh.positions.len()
            );
        }
        if !binding.unknown_bones.is_empty() {
            eprintln!(
                "warning: {file}: {} bones are not joints of the skeleton and were ignored",
                binding.unknown_bones.len()
            );
        }
    }
    Ok(Rig {
        clip,
        mesh,
        mesh_name,
        mesh_from_bvh,
        rest_world,
        binding,
    })
}

/// `--detail` within what the mannequin makes.
pub fn check_detail(detail: usize) -> Result<(), super::Error> {
    if !(64..=mannequin::MAX_TRIANGLES).contains(&detail) {
        return Err(format!(
            "--detail {detail}: the mannequin takes 64 to {} triangles",
            mannequin::MAX_TRIANGLES
        )
        .into());
    }
    Ok(())
}

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub rig: RigArgs,
    /// Print JSON: {"joints": [...], "vertex_joint": [...], "source": ..., "mesh_from_bvh": [16]}.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<(), super::Error> {
    let rig = load_rig(&args.rig)?;
    let skeleton = &rig.clip.skeleton;
    if args.json {
        let joints: Vec<&str> = skeleton.joints.iter().map(|j| j.name.as_str()).collect();
        let out = json!({
            "joints": joints,
            "vertex_joint": rig.binding.vertex_joint,
            "source": rig.binding.source.name(),
            "mesh_from_bvh": rig.mesh_from_bvh.to_cols_array(),
        });
        // writeln, not println: a closed pipe (`| head`) is an error, not a panic.
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), "{out}")?;
        return Ok(());
    }
    print_summary(&rig);
    Ok(())
}

/// Vertices per joint, joints with none, and vertices far from their joint's bones.
fn print_summary(rig: &Rig) {
    let skeleton = &rig.clip.skeleton;
    let b = &rig.binding;
    println!(
        "{}: {} vertices, {} triangles; {}: {} joints; bound by {}",
        rig.mesh_name,
        rig.mesh.positions.len(),
        rig.mesh.triangles.len(),
        rig.clip.skeleton.joints.first().map_or("", |_| "skeleton"),
        skeleton.len(),
        b.source.name()
    );
    let t = rig.mesh_from_bvh.w_axis.truncate();
    let scale = rig.mesh_from_bvh.x_axis.truncate().length();
    let up = rig
        .mesh_from_bvh
        .inverse()
        .transform_vector3(Vec3::Y)
        .normalize_or_zero();
    println!(
        "BVH into mesh frame: up {} -> +Y, scale {scale}, offset ({}, {}, {})",
        axis_name(up),
        t.x,
        t.y,
        t.z
    );
    let mut count = vec![0usize; skeleton.len()];
    for &j in &b.vertex_joint {
        count[j as usize] += 1;
    }
    println!("vertices per joint:");
    let width = skeleton
        .joints
        .iter()
        .map(|j| j.name.len())
        .max()
        .unwrap_or(0);
    for (j, joint) in skeleton.joints.iter().enumerate() {
        if count[j] > 0 {
            println!("  {:width$}  {}", joint.name, count[j]);
        }
    }
    let empty: Vec<&str> = skeleton
        .joints
        .iter()
        .zip(&count)
        .filter(|(_, &c)| c == 0)
        .map(|(j, _)| j.name.as_str())
        .collect();
    if !empty.is_empty() {
        println!(
            "joints without vertices ({}): {}",
            empty.len(),
            empty.join(", ")
        );
    }
    // Far: more than a quarter of the skeleton's size from every bone of the vertex's joint.
    let (lo, hi) = obj::bounds(&bind::rest_points(skeleton, rig.mesh_from_bvh));
    let size = (hi - lo).max_element();
    let segments = bind::segments(skeleton, &rig.rest_world);
    let far = rig
        .mesh
        .positions
        .iter()
        .zip(&b.vertex_joint)
        .filter(|(&p, &j)| {
            let d2 = segments
                .iter()
                .filter(|s| s.joint == j)
                .map(|s| s.distance_squared(p))
                .fold(f32::INFINITY, f32::min);
            d2 > (0.25 * size) * (0.25 * size)
        })
        .count();
    println!(
        "far vertices (more than {} from their joint's bones): {far}",
        0.25 * size
    );
    if b.weights.is_some() {
        println!(
            "vertices without weights (bound to the nearest bone): {}",
            b.unweighted
        );
        if !b.unknown_bones.is_empty() {
            println!(
                "weight-file bones not in the skeleton (ignored): {}",
                b.unknown_bones.join(", ")
            );
        }
    }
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
