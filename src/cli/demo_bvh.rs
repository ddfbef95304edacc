//! `vkskin demo-bvh -o walk.bvh`: writes the built-in demo clip (a walk cycle made by
//! vkskin's own code) as a BVH file, to try the other commands on without downloading anything.

use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Where to write the BVH file.
    #[arg(short, long, default_value = "vkskin-walk.bvh")]
    pub output: PathBuf,
    /// Number of walk cycles, 1.2 s each: 1 to 1000 (1000 cycles are 20 minutes, about 19 MB).
    #[arg(long, default_value_t = 2)]
    pub cycles: u64,
}

/// Most `--cycles`: 20 minutes of walking, a 19 MB file.
pub const MAX_CYCLES: u64 = 1000;

pub fn run(args: Args) -> Result<(), super::Error> {
    let cycles = match u32::try_from(args.cycles) {
        Ok(c) if (1..=MAX_CYCLES).contains(&args.cycles) => c,
        _ => {
            return Err(format!(
                "--cycles {} is out of range: give 1 to {MAX_CYCLES} walk cycles",
                args.cycles
            )
            .into())
        }
    };
    let text = vkskin::anim::demo::walk_bvh(cycles);
    // Complete under its final name or not there: written beside it, then renamed.
    vkskin::output::AtomicFile::write_file(&args.output, text.as_bytes())?;
    // outln!, not stdout directly: with `-o /dev/stdout` the line goes to stderr.
    outln!("wrote {}", vkskin::input::shown_path(&args.output))
}
