//! The renderer benchmarks, through the same code as `vkskin bench`
//! ([`vkskin::bench`]): the demo walk on mannequins of 10k, 50k (≈ 100k triangles), 100k and
//! 1M vertices, GPU skinning against the same mesh drawn static and against CPU skinning, at
//! 1280×720 with 4× MSAA, validation off. Prints Markdown tables for BENCHMARKS.md.
//!
//! `cargo bench --bench render` (add `-- --quick` to stop at 100k vertices, `-- --frames N`,
//! `-- --sizes 10k,1m`, `-- --size 640x360`, `-- --msaa 1`, `-- --device NAME`).

use vkskin::anim::{bvh, demo, Clip, TranslationMode};
use vkskin::bench::{self, Options, VertexCount};
use vkskin::options::{Msaa, Size};

fn main() {
    let mut options = Options::default();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = |name: &str| {
            args.next()
                .unwrap_or_else(|| panic!("{name} needs a value"))
        };
        match a.as_str() {
            "--quick" => options.sizes = bench::QUICK_SIZES.to_vec(),
            "--frames" => options.frames = value("--frames").parse().expect("--frames N"),
            "--warmup" => options.warmup = value("--warmup").parse().expect("--warmup N"),
            "--sizes" => {
                options.sizes = value("--sizes")
                    .split(',')
                    .map(|s| s.parse::<VertexCount>().expect("--sizes 10k,100k,1m").0)
                    .collect()
            }
            "--size" => {
                let size: Size = value("--size").parse().expect("--size WxH");
                (options.width, options.height) = (size.width, size.height)
            }
            "--msaa" => options.msaa = value("--msaa").parse::<Msaa>().expect("--msaa 1|4").0,
            "--device" => options.device = Some(value("--device")),
            // cargo bench passes --bench to harness = false targets.
            _ => {}
        }
    }
    let text = demo::walk_bvh(2);
    let clip = Clip::new(
        bvh::parse(text.as_bytes(), "demo walk").expect("the demo clip parses"),
        TranslationMode::Auto,
    );
    let name = "the demo walk (vkskin::anim::demo::walk_bvh(2))";
    let report = bench::run(clip, name, &options, |line| eprintln!("bench: {line}"))
        .unwrap_or_else(|e| panic!("render bench: {e}"));
    print!("{}", report.to_markdown());
}
