//! `vkskin skin FILE.bvh [--mesh M.obj] (--frame N | --time T | --rest) -o posed.obj`: the posed
//! mesh from the CPU reference skinning, same vertex order and faces as the input, with one
//! `vn` per face.

use std::path::PathBuf;

use glam::{Mat4, Vec3};
use vkskin::mesh::blend::BlendMode;
use vkskin::mesh::{cpu_skin, obj};

use vkskin::rig::Rig;

use super::bind::{load_rig, RigArgs};

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("when").required(true).args(["frame", "time", "rest"])))]
pub struct Args {
    #[command(flatten)]
    pub rig: RigArgs,
    /// The frame to pose (0-based).
    #[arg(long)]
    pub frame: Option<usize>,
    /// The time in seconds, between frames: 0 to the clip's duration (outside is an error, as
    /// for --frame).
    #[arg(long, allow_negative_numbers = true)]
    pub time: Option<f64>,
    /// The rest pose: gives back the input positions (to float rounding).
    #[arg(long)]
    pub rest: bool,
    /// The OBJ to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Write what the GPU pipeline itself computed (read back by transform feedback of the
    /// geometry stage, or from the vertex stage with `--normals derivatives`), not the CPU
    /// reference. The summary says how far the two are apart.
    #[arg(long)]
    pub gpu: bool,
    /// With --gpu: the Vulkan device, an index or part of a name (`vkskin devices`).
    #[arg(long, requires = "gpu")]
    pub device: Option<String>,
    /// With --gpu: geometry (the geometry shader's normals) or derivatives (the fragment-shader
    /// path for devices without geometry shaders; its positions come from the vertex stage).
    #[arg(long, requires = "gpu")]
    pub normals: Option<vkskin::gpu::NormalMode>,
    #[arg(long, default_value = "auto", value_name = "MODE", help = super::BLEND_HELP)]
    pub blend: vkskin::options::BlendChoice,
}

pub fn run(args: Args) -> Result<(), super::Error> {
    super::check_not_an_input(&args.output, &super::rig_inputs(&args.rig))?;
    super::check_output_file(&args.output, "an .obj file")?;
    super::check_obj_name("skin", &args.output)?;
    let rig = load_rig(&args.rig)?;
    let palette = pose(&rig, &args)?;
    let mode = super::blend_mode(args.blend, &rig);
    let positions = rig.skin_on_cpu_as(mode, &palette)?;
    let normals = cpu_skin::flat_normals(&positions, &rig.mesh().triangles);
    let (positions, normals, note) = if args.gpu {
        let (gpu_positions, gpu_normals, mut note) =
            gpu_skin(&args, &rig, mode, &palette, &positions)?;
        let size = rig.mesh().size().max(f32::MIN_POSITIVE);
        let worst = gpu_positions
            .iter()
            .zip(&positions)
            .map(|(g, c)| (*g - *c).length())
            // NaN wins: a NaN from the GPU must show, not vanish into max().
            .fold(0.0f32, |a, d| if d.is_nan() { d } else { a.max(d) });
        note += &format!(
            "; GPU vs CPU reference: largest difference {worst:.3e} ({:.1e} of the mesh size)",
            worst / size
        );
        (gpu_positions, gpu_normals, note)
    } else {
        (positions, normals, "CPU reference".to_string())
    };
    let note = format!("{} skinning; {note}", mode.name());
    check_finite_output(rig.mesh_name(), &positions, &normals)?;
    obj::save(&args.output, rig.mesh(), &positions, Some(&normals))?;
    outln!(
        "{}: {} vertices, {} triangles ({}, bound by {}; {note})",
        vkskin::input::shown_path(&args.output),
        positions.len(),
        normals.len(),
        rig.mesh_name(),
        rig.binding().source.name()
    )?;
    Ok(())
}

/// Refuses posed positions or face normals that are not finite (a mesh vertex times a finite
/// but large joint matrix can still overflow; a GPU may compute a normal another way), naming
/// the mesh and the first such vertex or triangle (1-based, as OBJ counts): no NaN reaches the
/// OBJ.
fn check_finite_output(
    mesh: &str,
    positions: &[Vec3],
    normals: &[Vec3],
) -> Result<(), super::Error> {
    if let Some(v) = positions.iter().position(|p| !p.is_finite()) {
        return Err(format!(
            "{mesh}: vertex {} posed is not finite ({}): the pose or the mesh is too large for \
             32-bit floats",
            v + 1,
            positions[v]
        )
        .into());
    }
    if let Some(t) = normals.iter().position(|n| !n.is_finite()) {
        return Err(format!(
            "{mesh}: the normal of triangle {} is not finite ({})",
            t + 1,
            normals[t]
        )
        .into());
    }
    Ok(())
}

/// Runs the skinning pipeline once on the GPU and reads back what it produced: a position per
/// vertex (from the triangle corners that use it) and a normal per triangle. Vertices no
/// triangle uses never reach the GPU; they keep the CPU reference position.
fn gpu_skin(
    args: &Args,
    rig: &Rig,
    mode: BlendMode,
    world: &[Mat4],
    cpu_positions: &[Vec3],
) -> Result<(Vec<Vec3>, Vec<Vec3>, String), super::Error> {
    use vkskin::gpu::{Renderer, RendererOptions};
    let (vertices, indices) = (rig.vertices(), rig.indices());
    let mut renderer = Renderer::new(&RendererOptions {
        device: args.device.clone(),
        width: 64,
        height: 64,
        msaa: 1,
        normals: args.normals,
        validation: super::render::validation_from_env(),
        ..RendererOptions::default()
    })?;
    let blend_vertices = match mode {
        BlendMode::Rigid => Vec::new(),
        _ => rig.blend_vertices(mode)?,
    };
    let captured = renderer
        .upload_mesh(vertices, indices, world.len())
        .and_then(|()| match mode {
            BlendMode::Rigid => Ok(()),
            _ => renderer.upload_blend(&blend_vertices, rig.joint_from_bind()),
        })
        .and_then(|()| renderer.set_blend(mode))
        .and_then(|()| renderer.capture(world));
    let path = renderer.normal_mode();
    let messages = renderer.validation_messages();
    renderer.destroy();
    let capture = captured?;
    let seen = messages.load(std::sync::atomic::Ordering::SeqCst);
    if seen > 0 {
        return Err(format!("the validation layer reported {seen} problem(s)").into());
    }
    let mut positions: Vec<Option<Vec3>> = vec![None; vertices.len()];
    for (corner, &index) in capture.positions.iter().zip(indices) {
        positions[index as usize].get_or_insert(Vec3::from_array(*corner));
    }
    let unused = positions.iter().filter(|p| p.is_none()).count();
    let positions: Vec<Vec3> = positions
        .into_iter()
        .zip(cpu_positions)
        .map(|(g, c)| g.unwrap_or(*c))
        .collect();
    let normals = capture
        .normals
        .iter()
        .map(|n| Vec3::from_array(*n))
        .collect();
    let mut note = match (path, capture.normals_from_gpu) {
        (_, true) => "GPU: transform feedback of the geometry stage".to_string(),
        (_, false) => "GPU: positions from the vertex stage, normals from them on the CPU \
             (the derivative path has no per-triangle normal)"
            .to_string(),
    };
    if unused > 0 {
        note += &format!(", {unused} vertices in no triangle kept from the CPU");
    }
    Ok((positions, normals, note))
}

/// The palette (joint matrices in the mesh's frame) of the pose the arguments ask for.
fn pose(rig: &Rig, args: &Args) -> Result<Vec<Mat4>, super::Error> {
    if args.rest {
        return Ok(rig.rest_palette().to_vec());
    }
    let mut palette = Vec::new();
    // Checked as `pose` checks: a frame whose values overflow is one line, not NaN in the OBJ.
    if let Some(frame) = args.frame {
        super::check_frame(&args.rig.file, rig.clip(), frame)?;
        rig.checked_palette_at_frame(frame, &mut palette)?;
    } else if let Some(t) = args.time {
        super::check_clip_time(&args.rig.file, rig.clip(), "--time", t)?;
        rig.checked_palette_at_time(t, &mut palette)?;
    }
    Ok(palette)
}
