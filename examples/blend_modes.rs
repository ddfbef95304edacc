//! Rigid, linear blend and dual quaternion skinning side by side: the README's two pictures.
//!
//! ```text
//! cargo run --release --example blend_modes -- twist OUT.png
//! cargo run --release --example blend_modes -- body FILE.bvh MESH.obj WEIGHTS.mhw OUT.png [FRAME]
//! ```
//!
//! `twist`: the two-bone tube of `vkskin::mesh::tube` (weights fading from the upper to the
//! lower bone across the elbow), the lower bone twisted 0°, 90° and 180° about its own axis
//! (columns), one row per mode: rigid, linear, dualquat. The same tube and poses the tests in
//! `tests/mesh_blend.rs` measure.
//!
//! `body`: a character bound by its weight file (MakeHuman's helper and joint-cube groups
//! hidden), in one pose, rigid | linear | dualquat from left to right.
//!
//! Each picture is drawn by the same [`Renderer`] with the mode switched between frames
//! ([`Renderer::set_blend`]): the vertices were uploaded once, in both forms.

use std::path::PathBuf;
use std::process::ExitCode;

use glam::{Mat4, Vec3};
use image::RgbaImage;
use vkskin::anim::Wrap;
use vkskin::gpu::{Camera, Ground, Renderer, RendererOptions};
use vkskin::mesh::bind::BindSource;
use vkskin::mesh::blend::{joint_from_bind, prepare_blend, BlendMode};
use vkskin::mesh::cpu_skin::prepare;
use vkskin::mesh::tube::Arm;
use vkskin::rig::{Rig, RigOptions, UP};

type Error = Box<dyn std::error::Error>;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("twist") if args.len() == 2 => twist(&PathBuf::from(&args[1])),
        Some("body") if args.len() == 5 || args.len() == 6 => body(&args[1..]),
        _ => Err(
            "usage: blend_modes twist OUT.png | body FILE.bvh MESH.obj WEIGHTS.mhw OUT.png \
                  [FRAME]"
                .into(),
        ),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("blend_modes: {e}");
            ExitCode::from(2)
        }
    }
}

/// Renders `tiles` (one per (mode, pose) cell, row by row) of `w`×`h` into one picture of
/// `columns` columns.
fn grid(
    renderer: &mut Renderer,
    cells: &[(BlendMode, Vec<Mat4>)],
    camera: &Camera,
    columns: u32,
    (w, h): (u32, u32),
) -> Result<RgbaImage, Error> {
    let rows = (cells.len() as u32).div_ceil(columns);
    let mut out = RgbaImage::new(w * columns, h * rows);
    for (k, (mode, palette)) in cells.iter().enumerate() {
        renderer.set_blend(*mode)?;
        let tile = renderer.render_frame(palette, camera)?;
        let (x, y) = (k as u32 % columns * w, k as u32 / columns * h);
        image::imageops::replace(&mut out, &tile, x as i64, y as i64);
    }
    Ok(out)
}

/// Ends the renderer and fails on any validation message.
fn finish(renderer: Renderer, drawn: Result<RgbaImage, Error>, out: &PathBuf) -> Result<(), Error> {
    let messages = renderer.validation_messages();
    renderer.destroy();
    let image = drawn?;
    let seen = messages.load(std::sync::atomic::Ordering::SeqCst);
    if seen > 0 {
        return Err(format!("the validation layer reported {seen} problem(s)").into());
    }
    image.save(out)?;
    println!("{}: {}x{}", out.display(), image.width(), image.height());
    Ok(())
}

fn twist(out: &PathBuf) -> Result<(), Error> {
    let arm = Arm::new(1.0, 0.2, 0.3, 81, 24);
    let rest = arm.skeleton.rest_world();
    let strongest: Vec<u32> = arm.weights.iter().map(|w| w.strongest()).collect();
    let indices: Vec<u32> = arm.mesh.triangles.iter().flatten().copied().collect();
    let (w, h) = (360, 160);
    // Seen from the front and a little above, so the tube's facets show the twist.
    let camera = Camera::frame_box(
        Vec3::new(0.0, -0.25, -0.25),
        Vec3::new(2.0, 0.25, 0.25),
        UP,
        w as f32 / h as f32,
    );
    let mut renderer = Renderer::new(&RendererOptions {
        width: w,
        height: h,
        // VKSKIN_VALIDATION=1 turns the validation layer on: the program reads it, not the library.
        validation: vkskin::gpu::testing::validation_from_env(),
        ..RendererOptions::default()
    })?;
    let mut cells = Vec::new();
    for mode in BlendMode::ALL {
        for degrees in [0.0f32, 90.0, 180.0] {
            cells.push((mode, arm.pose(degrees.to_radians(), 0.0)));
        }
    }
    let drawn = (|| -> Result<RgbaImage, Error> {
        renderer.upload_mesh(&prepare(&arm.mesh, &strongest, &rest), &indices, 2)?;
        renderer.upload_blend(
            &prepare_blend(&arm.mesh.positions, &arm.weights)?,
            &joint_from_bind(&rest),
        )?;
        grid(&mut renderer, &cells, &camera, 3, (w, h))
    })();
    finish(renderer, drawn, out)
}

fn body(args: &[String]) -> Result<(), Error> {
    let (bvh, mesh, weights, out) = (
        PathBuf::from(&args[0]),
        PathBuf::from(&args[1]),
        PathBuf::from(&args[2]),
        PathBuf::from(&args[3]),
    );
    let frame: usize = args.get(4).map_or(Ok(0), |f| f.parse())?;
    let rig = Rig::load(
        &bvh,
        &RigOptions {
            mesh: Some(mesh),
            bind: BindSource::Weights(weights),
            hide: vec!["helper-*".into(), "joint-*".into()],
            ..RigOptions::default()
        },
    )?;
    for warning in rig.warnings() {
        eprintln!("warning: {warning}");
    }
    let mut palette = Vec::new();
    rig.palette_at_time(
        frame as f64 * rig.clip().frame_time(),
        Wrap::Clamp,
        &mut palette,
    );
    let (w, h) = (360, 540);
    // The box that holds every vertex in each of the three modes drawn.
    let (min, max) = rig
        .figure_box(&palette, &BlendMode::ALL)
        .ok_or("the mesh has no vertices")?;
    let camera = Camera::frame_box(min, max, UP, w as f32 / h as f32);
    let ground = Ground::under_box(min, max, UP);
    let mut renderer = Renderer::new(&RendererOptions {
        width: w,
        height: h,
        // VKSKIN_VALIDATION=1 turns the validation layer on: the program reads it, not the library.
        validation: vkskin::gpu::testing::validation_from_env(),
        ..RendererOptions::default()
    })?;
    let cells: Vec<_> = BlendMode::ALL
        .into_iter()
        .map(|m| (m, palette.clone()))
        .collect();
    let drawn = (|| -> Result<RgbaImage, Error> {
        renderer.upload_mesh(rig.vertices(), rig.indices(), rig.joint_count())?;
        renderer.upload_blend(
            &rig.blend_vertices(BlendMode::Linear)?,
            rig.joint_from_bind(),
        )?;
        renderer.set_ground(Some(&ground))?;
        grid(&mut renderer, &cells, &camera, 3, (w, h))
    })();
    finish(renderer, drawn, &out)
}
