//! Tests of the benchmark's pure parts, and a small crowd run.

use super::crowd::{CrowdBenchOptions, CROWD_MIN_FRAMES};
use super::crowd_run::run_crowd;
use super::options::VertexCount;
use super::results::Summary;
use crate::anim::Clip;
use crate::crowd::INSTANCE_BYTES;
use crate::gpu::crowd::CrowdPath;

#[test]
fn counts_take_k_and_m() {
    let count = |s: &str| s.parse::<VertexCount>().map(|c| c.0);
    assert_eq!(count("10k"), Ok(10_000));
    assert_eq!(count("1M"), Ok(1_000_000));
    assert_eq!(count("2500"), Ok(2_500));
    assert_eq!(count("1.5k"), Ok(1_500));
    assert!(count("ten").is_err());
    assert!(count("5m").is_err());
}

/// `bench --crowd 1,2 --frames 3` on a small picture: every row measured, the baked path's
/// 32 bytes a member, the goals stated.
#[test]
fn crowd_bench_runs_small() {
    let text = crate::anim::demo::walk_bvh(1);
    let parsed = crate::anim::bvh::parse(text.as_bytes(), "demo walk").expect("parses");
    let clip = Clip::new(parsed, crate::anim::TranslationMode::Auto);
    let options = CrowdBenchOptions {
        width: 64,
        height: 48,
        msaa: 1,
        counts: vec![2, 1],
        frames: 3,
        part: true,
        bisect: true,
        ..CrowdBenchOptions::default()
    };
    let report = run_crowd(clip, "demo walk", None, &options, |_| {}).expect("runs");
    assert_eq!(report.rows.len(), 4);
    assert_eq!(report.part_rows.len(), 2);
    for r in &report.rows {
        let per_member = match r.path {
            CrowdPath::Baked => INSTANCE_BYTES,
            CrowdPath::Palettes => INSTANCE_BYTES + report.joints as u64 * 64,
        };
        assert_eq!(r.bytes_per_frame, per_member * r.members as u64, "{r:?}");
        assert!(r.frames >= CROWD_MIN_FRAMES);
    }
    let md = report.to_markdown();
    assert!(
        md.contains("baked bytes per frame ≤ 64 × N: **met**"),
        "{md}"
    );
    assert!(md.contains("largest N at 30 fps, baked path"), "{md}");
}

#[test]
fn summary_takes_quartiles() {
    let s = Summary::of(&[4.0, 1.0, 3.0, 2.0, 5.0]).expect("non-empty");
    assert_eq!((s.median, s.q1, s.q3, s.samples), (3.0, 2.0, 4.0, 5));
    assert!(Summary::of(&[]).is_none());
}

/// The report's first line tells what the renderers were made with: shadows on with the map's
/// side (the one asked for, read back from the renderer) or off, and the validation layer on
/// when it was asked for and loaded — it used to say "validation off" whatever was asked, and
/// nothing of shadows.
#[test]
fn the_first_line_says_shadows_and_validation_as_they_were() {
    use super::options::Options;
    let text = crate::anim::demo::walk_bvh(1);
    let parsed = crate::anim::bvh::parse(text.as_bytes(), "demo walk").expect("parses");
    let clip = || Clip::new(parsed.clone(), crate::anim::TranslationMode::Auto);
    let small = Options {
        width: 64,
        height: 48,
        msaa: 1,
        frames: 10,
        sizes: vec![500],
        blends: vec![crate::mesh::blend::BlendMode::Rigid],
        ..Options::default()
    };
    // What the layer really does on this machine, asked of a renderer of its own.
    let layer = {
        let r = crate::gpu::Renderer::new(&crate::gpu::RendererOptions {
            validation: true,
            width: 16,
            height: 16,
            msaa: 1,
            ..crate::gpu::RendererOptions::default()
        })
        .expect("a Vulkan device (run scripts/deps.sh)");
        let active = r.validation_active();
        r.destroy();
        active
    };
    let on = Options {
        shadows: true,
        shadow_map: Some(256),
        validation: true,
        ..small.clone()
    };
    let report = super::run(clip(), "demo walk", &on, |_| {}).expect("runs");
    let md = report.to_markdown();
    let first = md.lines().next().expect("a first line");
    assert!(first.contains("shadows on (256² map)"), "{first}");
    if layer {
        assert!(first.contains("validation ON"), "{first}");
    } else {
        assert!(first.contains("validation off (asked for"), "{first}");
    }
    let report = super::run(clip(), "demo walk", &small, |_| {}).expect("runs");
    let md = report.to_markdown();
    let first = md.lines().next().expect("a first line");
    assert!(first.contains("validation off, shadows off,"), "{first}");
}
