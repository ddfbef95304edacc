#[derive(clap::Args)]
pub struct Args {
    /// The BVH file.
    pub file: std::path::PathBuf,
}

pub fn run(args: Args) -> Result<(), super::Error> {
    let bvh = vkskin::anim::bvh::load(&args.file)?;
    println!("{} joints", bvh.skeleton.len());
    Ok(())
}
