//! `vkskin demo`: the README's first command. Renders the built-in demo clip (a humanoid and a
//! walk cycle written by vkskin's own code, see `src/anim/demo.rs`) on the mannequin, through
//! the Vulkan renderer, to `vkskin-demo.gif` in the current folder. Needs no file at all.

use std::path::PathBuf;
use std::time::Instant;

use vkskin::anim::{bvh, demo, Clip, TranslationMode};
use vkskin::gpu::Skinning;
use vkskin::rig::RigOptions;

use super::render::{GpuArgs, Job, Pictures};

#[derive(clap::Args)]
pub struct Args {
    /// Where to write the GIF.
    #[arg(short, long, default_value = "vkskin-demo.gif")]
    pub output: PathBuf,
    /// Picture size, each side 16 to 8192.
    #[arg(long, default_value = "480x270")]
    pub size: vkskin::options::Size,
    /// The Vulkan device: an index or part of a name, as `vkskin devices` lists them.
    #[arg(long)]
    pub device: Option<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: Args) -> Result<(), super::Error> {
    let started = Instant::now();
    // Exactly `vkskin render <demo> --all --loop --fps 30 --size WxH -o OUT` on the mannequin.
    let job = Job {
        file: "built-in demo clip".to_string(),
        output: args.output.clone(),
        pictures: Pictures::All,
        fps: 30.0,
        speed: 1.0,
        looping: true,
        follow: false,
        fixed_camera: false,
        size: Some(args.size),
        gpu: GpuArgs {
            device: args.device.clone(),
            ..GpuArgs::default()
        },
        skinning: Skinning::Gpu,
        blend: Default::default(),
        ground: true,
        stats: false,
        motion_vectors: false,
        quiet: args.quiet,
        serial: false,
    };
    // The output is checked before the mannequin is built.
    super::render::output_kind(&job)?;
    let text = demo::walk_bvh(2);
    let clip = Clip::new(bvh::parse(text.as_bytes(), "demo")?, TranslationMode::Auto);
    let rig = super::bind::rig_from_clip(&job.file, &RigOptions::default(), clip)?;
    super::render::render_rig(&job, &rig, started)?;
    let shown = std::fs::canonicalize(&args.output).unwrap_or(args.output.clone());
    outln!(
        "the demo is in {} (open it in a browser or image viewer)",
        vkskin::input::shown_path(&shown)
    )?;
    Ok(())
}
