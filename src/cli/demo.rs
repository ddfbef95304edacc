//! `vkskin demo`: the README's first command. Renders the built-in demo clip (a humanoid and a
//! walk cycle written by vkskin's own code, see `src/anim/demo.rs`) on the mannequin, through
//! the Vulkan renderer, to `vkskin-demo.gif` in the current folder. Needs no file at all.

use std::path::PathBuf;
use std::time::Instant;

use clap::Parser;
use vkskin::anim::{bvh, demo, Clip, TranslationMode};

#[derive(clap::Args)]
pub struct Args {
    /// Where to write the GIF.
    #[arg(short, long, default_value = "vkskin-demo.gif")]
    pub output: PathBuf,
    /// Picture size.
    #[arg(long, default_value = "480x270")]
    pub size: String,
    /// The Vulkan device: an index or part of a name, as `vkskin devices` lists them.
    #[arg(long)]
    pub device: Option<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// `render`'s arguments, parsed as if typed, so the demo is exactly a `vkskin render` run.
#[derive(Parser)]
struct RenderLine {
    #[command(flatten)]
    render: super::render::Args,
}

pub fn run(args: Args) -> Result<(), super::Error> {
    let started = Instant::now();
    let output = args.output.to_string_lossy().to_string();
    let mut line = vec![
        "vkskin",
        "built-in demo clip",
        "--all",
        "--loop",
        "--fps",
        "30",
        "--size",
        &args.size,
        "-o",
        &output,
    ];
    if let Some(d) = &args.device {
        line.extend_from_slice(&["--device", d]);
    }
    if args.quiet {
        line.push("--quiet");
    }
    let render = RenderLine::try_parse_from(&line)?.render;
    let text = demo::walk_bvh(2);
    let clip = Clip::new(bvh::parse(text.as_bytes(), "demo")?, TranslationMode::Auto);
    let rig = super::bind::rig_from_clip(&render.rig, clip)?;
    super::render::render_rig(&render, rig, started)?;
    let shown = std::fs::canonicalize(&args.output).unwrap_or(args.output.clone());
    println!(
        "the demo is in {} (open it in a browser or image viewer)",
        shown.display()
    );
    Ok(())
}
