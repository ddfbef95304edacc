//! `vkskin demo-bvh -o walk.bvh`: writes the built-in demo clip (a walk cycle made by
//! vkskin's own code) as a BVH file, to try the other commands on without downloading anything.

use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Where to write the BVH file.
    #[arg(short, long, default_value = "vkskin-walk.bvh")]
    pub output: PathBuf,
    /// Number of walk cycles (1.2 s each).
    #[arg(long, default_value_t = 2)]
    pub cycles: u32,
}

pub fn run(args: Args) -> Result<(), super::Error> {
    let text = vkskin::anim::demo::walk_bvh(args.cycles);
    std::fs::write(&args.output, text)
        .map_err(|e| format!("{}: cannot write: {e}", args.output.display()))?;
    println!("wrote {}", args.output.display());
    Ok(())
}
