//! One frame of a clip on several characters side by side: the README's retargeting picture.
//!
//! ```text
//! cargo run --release --example characters -- CLIP.bvh FRAME OUT.png CHARACTER...
//! ```
//!
//! Each CHARACTER is `mannequin` (the clip's own skeleton in the mannequin), a `.glb`/`.gltf`,
//! or a MakeHuman `.mhskel`: the clip is retargeted onto it as `render --mesh` does
//! ([`Rig::load`] with [`RigOptions::mesh`]), and each is drawn with linear blending, framed
//! from its own front (a character may face +X, the clip +Z).

use std::path::PathBuf;
use std::process::ExitCode;

use glam::Vec3;
use image::RgbaImage;
use vkskin::gpu::{Camera, Ground, Renderer, RendererOptions};
use vkskin::mesh::blend::BlendMode;
use vkskin::retarget::humanoid::{self, Bone};
use vkskin::rig::{Rig, RigOptions, UP};

type Error = Box<dyn std::error::Error>;

const TILE: (u32, u32) = (360, 520);

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = if args.len() >= 4 {
        run(&args)
    } else {
        Err(
            "usage: characters CLIP.bvh FRAME OUT.png CHARACTER... (mannequin, .glb, .mhskel)"
                .into(),
        )
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("characters: {e}");
            ExitCode::from(2)
        }
    }
}

/// Where a figure faces at a pose: its left (left hip minus right hip) crossed with up.
fn facing(rig: &Rig) -> Vec3 {
    let skeleton = rig.skeleton();
    let rest: Vec<Vec3> = rig
        .rest_palette()
        .iter()
        .map(|m| m.w_axis.truncate())
        .collect();
    let map = humanoid::find(skeleton, &rest);
    match (map.get(Bone::LeftUpperLeg), map.get(Bone::RightUpperLeg)) {
        (Some(l), Some(r)) => (rest[l] - rest[r]).cross(UP),
        _ => Vec3::Z,
    }
}

fn run(args: &[String]) -> Result<(), Error> {
    let clip = PathBuf::from(&args[0]);
    let frame: usize = args[1].parse()?;
    let out = PathBuf::from(&args[2]);
    let (w, h) = TILE;
    let mut renderer = Renderer::new(&RendererOptions {
        width: w,
        height: h,
        // VKSKIN_VALIDATION=1 turns the validation layer on: the program reads it, not the library.
        validation: vkskin::gpu::testing::validation_from_env(),
        ..RendererOptions::default()
    })?;
    let characters = &args[3..];
    let drawn = (|| -> Result<RgbaImage, Error> {
        let mut picture = RgbaImage::new(w * characters.len() as u32, h);
        for (k, c) in characters.iter().enumerate() {
            let options = RigOptions {
                mesh: (c != "mannequin").then(|| PathBuf::from(c)),
                ..RigOptions::default()
            };
            let rig = Rig::load(&clip, &options)?;
            let mut world = Vec::new();
            rig.palette_at_frame(frame, &mut world);
            // The box that holds every vertex skinned as drawn (linear), from the palette alone.
            let (min, max) = rig
                .skinned_box(&world, BlendMode::Linear)
                .ok_or("no vertices")?;
            let camera = Camera::frame_box_facing(min, max, UP, facing(&rig), w as f32 / h as f32);
            renderer.upload_mesh(rig.vertices(), rig.indices(), rig.joint_count())?;
            renderer.upload_blend(
                &rig.blend_vertices(BlendMode::Linear)?,
                rig.joint_from_bind(),
            )?;
            renderer.set_blend(BlendMode::Linear)?;
            renderer.set_ground(Some(&Ground::under_box(min, max, UP)))?;
            let tile = renderer.render_frame(&world, &camera)?;
            image::imageops::replace(&mut picture, &tile, (k as u32 * w) as i64, 0);
        }
        Ok(picture)
    })();
    let messages = renderer.validation_messages();
    renderer.destroy();
    let picture = drawn?;
    let seen = messages.load(std::sync::atomic::Ordering::SeqCst);
    if seen > 0 {
        return Err(format!("the validation layer reported {seen} problem(s)").into());
    }
    picture.save(&out)?;
    println!(
        "{}: {}x{}",
        out.display(),
        picture.width(),
        picture.height()
    );
    Ok(())
}
