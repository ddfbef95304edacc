//! `vkskin bench [FILE.bvh]`: the renderer benchmarks (GPU skinning against the same
//! mesh drawn static and against CPU skinning; bytes per frame; time to first frame; growth
//! from 10k to 1M vertices), printed as Markdown tables. The same code as
//! `cargo bench --bench render`: see [`vkskin::bench`].

use std::path::PathBuf;

use vkskin::anim::{bvh, Clip, TranslationMode};
use vkskin::bench::{self, Options, VertexCount};
use vkskin::options::{Msaa, Size};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The BVH to animate (default: the built-in demo walk, two cycles, so no file is needed).
    pub file: Option<PathBuf>,
    /// Picture size, each side 16 to 8192.
    #[arg(long, value_name = "WxH", default_value = "1280x720")]
    pub size: Size,
    /// Multisampling: 1 or 4.
    #[arg(long, default_value = "4")]
    pub msaa: Msaa,
    /// Measured frames per path and size (after the warm-up), 10 to 100,000: the paths take
    /// turns in 5 rounds of at least 2 frames. With --crowd, the most frames per row.
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    /// Frames dropped before each round of measurement, 3 to 1000.
    #[arg(long, default_value_t = 3)]
    pub warmup: usize,
    /// Vertex counts of the mannequins, e.g. 10k,100k,1m (about twice as many triangles).
    #[arg(long, value_delimiter = ',')]
    pub sizes: Vec<VertexCount>,
    /// Stop at 100k vertices (10k, 50k, 100k): the 1M-vertex mannequin takes seconds to build
    /// and lavapipe takes half a second or more per frame at that size.
    #[arg(long, conflicts_with = "sizes")]
    pub quick: bool,
    /// The Vulkan device: an index or part of a name, as `vkskin devices` lists them.
    #[arg(long)]
    pub device: Option<String>,
    /// The blend modes the GPU path is measured in, e.g. rigid,linear (default: rigid, linear and
    /// dualquat, on the mannequin's own smooth weights). The gpu, cpu and static paths are rigid
    /// and always measured.
    #[arg(long, value_delimiter = ',', value_name = "MODES")]
    pub blend: Vec<vkskin::mesh::blend::BlendMode>,
    /// Passes over the skinned figure per frame, 1 to 16: 1 the picture, 2 the key light's
    /// shadow map (2 or more turns --shadows on), 3 to N further depth-only draws into the map
    /// (a depth pre-pass's or more cascades' vertex work). The vertex path skins again in
    /// each, the compute path reads its skin cache. --shadows on counts as at least 2. Not with
    /// --crowd or --shadow-cost.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=16))]
    pub passes: u32,
    /// The crowd benchmark instead: N members (default 1,10,100,1000,10000) on the
    /// mannequin, both crowd paths (baked and palettes), levels of detail and culling on, a
    /// camera over the whole crowd; then a corner of the largest crowd, and a bisection for
    /// the largest N that keeps 30 fps. --frames is the most frames per row (a row stops after
    /// 8 s of measuring once it has 3). Give FILE before --crowd (`bench walk.bvh --crowd`).
    /// Takes --shadows on (the members' shadow map) and --shadow-map.
    #[arg(long, value_delimiter = ',', num_args = 0..=1, value_name = "N,...",
          default_missing_values = ["1", "10", "100", "1000", "10000"])]
    pub crowd: Option<Vec<usize>>,
    /// With --crowd: also a crowd of 1,000 on this BVH's skeleton (e.g. one with more joints),
    /// to show the baked path's bytes per member do not depend on the joint count.
    #[arg(long, requires = "crowd", value_name = "FILE.bvh")]
    pub crowd_skeleton: Option<PathBuf>,
    /// With --crowd: leave out the corner camera's rows and the 30 fps bisection.
    #[arg(long, requires = "crowd")]
    pub crowd_table_only: bool,
    /// Every frame with the key light's shadow map (on), or without (off, the default: the
    /// tables of BENCHMARKS.md before shadows). With --crowd too: the members' shadows.
    /// (`off` with --passes 2 or more is refused: those passes are the shadow map's.)
    #[arg(long, value_name = "on|off")]
    pub shadows: Option<vkskin::options::Shadows>,
    /// With shadows: the shadow map's side in texels, 64 to 4096 (default: fitted to --size,
    /// about one texel per pixel: 1024 at 640x360, 2048 at 1280x720 and above). 2048 measures
    /// the map every size had before. Needs shadows (--shadows on, --passes 2 or more, or
    /// --shadow-cost; with --crowd, --shadows on).
    #[arg(long, value_name = "N")]
    pub shadow_map: Option<u32>,
    /// Every path twice, without shadows and with them, taking turns in the same rounds, and a
    /// table of what shadows cost each path (with ÷ without, frame, CPU work and GPU time):
    /// the way to measure shadows on a machine whose speed drifts between runs. Takes
    /// --shadow-map; not with --shadows, --passes or --crowd.
    #[arg(long, conflicts_with_all = ["shadows", "crowd"])]
    pub shadow_cost: bool,
}

pub fn run(args: Args) -> Result<(), super::Error> {
    // Off by default (the tables before shadows); 2 or more passes draw the map, so they turn
    // shadows on, and an explicit `--shadows off` with them is a contradiction, said at once.
    if args.shadows == Some(vkskin::options::Shadows(false)) && args.passes >= 2 {
        return Err(format!(
            "--passes {}: passes 2 and up draw into the shadow map, which --shadows off \
             turns off (leave out --shadows off)",
            args.passes
        )
        .into());
    }
    if args.shadow_cost && args.passes != 1 {
        return Err(format!(
            "--passes {}: --shadow-cost measures 1 pass against 2 (the picture, then the picture \
             and the shadow map; leave out --passes)",
            args.passes
        )
        .into());
    }
    // Each crowd member is drawn once (and once into the map with --shadows on): there are no
    // further passes to count.
    if args.crowd.is_some() && args.passes != 1 {
        return Err(format!(
            "--passes {}: the crowd benchmark draws each member once (leave out --passes; \
             --shadows on adds the shadow map)",
            args.passes
        )
        .into());
    }
    let shadows_on = args.shadows.is_some_and(|s| s.0);
    // The lower limit is the library's (two frames in each of the rounds the paths take
    // turns in), checked here before any work so that --help, this check and the benchmark
    // agree.
    let fewest = 2 * Options::default().rounds;
    super::check_range("--frames", args.frames, fewest..=100_000)?;
    super::check_range("--warmup", args.warmup, 3..=1000)?;
    if let Some(n) = args.shadow_map {
        super::check_range("--shadow-map", n, vkskin::gpu::shadow::SHADOW_SIZES)?;
        // A map's side without a map would be measured as nothing: refused, not ignored.
        if args.crowd.is_some() && !shadows_on {
            return Err(format!(
                "--shadow-map {n}: the crowd benchmark needs --shadows on to draw a shadow map"
            )
            .into());
        }
        if !shadows_on && args.passes < 2 && !args.shadow_cost {
            return Err(format!(
                "--shadow-map {n}: needs shadows (--shadows on, --passes 2 or more, or \
                 --shadow-cost)"
            )
            .into());
        }
    }
    let (clip, name) = match &args.file {
        Some(path) => (
            super::load_clip(path, TranslationMode::Auto)?,
            vkskin::input::shown_path(path),
        ),
        None => {
            let text = vkskin::anim::demo::walk_bvh(2);
            let parsed = bvh::parse(text.as_bytes(), "demo walk")?;
            (
                Clip::new(parsed, TranslationMode::Auto),
                "the demo walk (vkskin::anim::demo::walk_bvh(2))".to_string(),
            )
        }
    };
    if let Some(counts) = &args.crowd {
        return crowd(&args, clip, &name, counts);
    }
    let sizes = if args.quick {
        bench::QUICK_SIZES.to_vec()
    } else if args.sizes.is_empty() {
        bench::FULL_SIZES.to_vec()
    } else {
        args.sizes.iter().map(|c| c.0).collect()
    };
    let options = Options {
        device: args.device.clone(),
        width: args.size.width,
        height: args.size.height,
        msaa: args.msaa.0,
        frames: args.frames,
        warmup: args.warmup,
        sizes,
        blends: if args.blend.is_empty() {
            vkskin::mesh::blend::BlendMode::ALL.to_vec()
        } else {
            args.blend.clone()
        },
        // Pass 2 *is* the shadow map: one without the other would not be the count it says.
        passes: if shadows_on {
            args.passes.max(2)
        } else {
            args.passes
        },
        shadows: shadows_on || args.passes >= 2,
        shadow_map: args.shadow_map,
        shadow_cost: args.shadow_cost,
        // VKSKIN_VALIDATION=1 measures under the layer (its figures are the layer's too: the
        // report's first line says so); by default the bench measures without it.
        validation: std::env::var("VKSKIN_VALIDATION").as_deref() == Ok("1"),
        ..Options::default()
    };
    if cfg!(debug_assertions) {
        eprintln!("vkskin bench: a debug build: build with --release for figures worth keeping");
    }
    let report = bench::run(clip, &name, &options, |line| eprintln!("bench: {line}"))?;
    use std::io::Write as _;
    let mut stdout = std::io::stdout().lock();
    write!(stdout, "{}", report.to_markdown())
        .and_then(|()| stdout.flush())
        .map_err(super::stdout_failed)
}

/// `vkskin bench --crowd`.
fn crowd(args: &Args, clip: Clip, name: &str, counts: &[usize]) -> Result<(), super::Error> {
    for &n in counts {
        super::check_range("--crowd", n, 1..=vkskin::crowd::MAX_MEMBERS)?;
    }
    let second = match &args.crowd_skeleton {
        Some(path) => Some((
            super::load_clip(path, TranslationMode::Auto)?,
            vkskin::input::shown_path(path),
        )),
        None => None,
    };
    let options = bench::CrowdBenchOptions {
        device: args.device.clone(),
        width: args.size.width,
        height: args.size.height,
        msaa: args.msaa.0,
        counts: if counts.is_empty() {
            bench::CROWD_COUNTS.to_vec()
        } else {
            counts.to_vec()
        },
        frames: args.frames.max(2),
        warmup: args.warmup,
        part: !args.crowd_table_only,
        bisect: !args.crowd_table_only,
        shadows: args.shadows.is_some_and(|s| s.0),
        shadow_map: args.shadow_map,
        ..bench::CrowdBenchOptions::default()
    };
    if cfg!(debug_assertions) {
        eprintln!("vkskin bench: a debug build: build with --release for figures worth keeping");
    }
    let report = bench::run_crowd(clip, name, second, &options, |line| {
        eprintln!("bench: {line}")
    })?;
    use std::io::Write as _;
    let mut stdout = std::io::stdout().lock();
    write!(stdout, "{}", report.to_markdown())
        .and_then(|()| stdout.flush())
        .map_err(super::stdout_failed)
}
