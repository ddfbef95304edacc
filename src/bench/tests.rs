//! Tests of the benchmark's pure parts, and a small crowd run.

use super::crowd::{CrowdBenchOptions, CROWD_MIN_FRAMES};
use super::crowd_run::run_crowd;
use super::options::VertexCount;
use super::results::Summary;
use crate::anim::Clip;
use crate::crowd::INSTANCE_BYTES;
use crate::gpu::crowd::CrowdPath;

/// The tests here that make renderers take turns: several Vulkan instances made and torn
/// down at once in one process (two of them with the validation layer) crashed the test
/// process about one run in eight on lavapipe (SIGSEGV, 2026-12-21; not traced further).
static GPU: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The GPU's turn for one test (a test that failed holding it does not block the others).
fn gpu_turn() -> std::sync::MutexGuard<'static, ()> {
    GPU.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The smallest renderer benchmark worth running: a 500-vertex mannequin, 64×48, one sample,
/// 10 frames, rigid only.
fn small_options() -> super::options::Options {
    super::options::Options {
        width: 64,
        height: 48,
        msaa: 1,
        frames: 10,
        sizes: vec![500],
        blends: vec![crate::mesh::blend::BlendMode::Rigid],
        ..super::options::Options::default()
    }
}

/// The demo walk, one cycle: the clip every benchmark test measures.
fn demo_clip() -> Clip {
    let text = crate::anim::demo::walk_bvh(1);
    let parsed = crate::anim::bvh::parse(text.as_bytes(), "demo walk").expect("parses");
    Clip::new(parsed, crate::anim::TranslationMode::Auto)
}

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
    let _turn = gpu_turn();
    let clip = demo_clip();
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
    let _turn = gpu_turn();
    use super::options::Options;
    let clip = demo_clip;
    let small = small_options();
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

/// `--shadow-cost` measures every path twice in the same rounds, without shadows and with
/// them: the ordinary tables are the runs without, the shadow-cost table has one row per path
/// with both medians and their ratio, and the first line says the twins' map. The twins draw
/// under the validation layer when it is there (any message fails the renderer's frames).
#[test]
fn shadow_cost_measures_every_path_with_and_without_shadows_in_one_run() {
    let _turn = gpu_turn();
    use super::options::Options;
    use super::paths::Path;
    let clip = demo_clip();
    let options = Options {
        shadow_cost: true,
        shadow_map: Some(128),
        validation: true,
        ..small_options()
    };
    let report = super::run(clip, "demo walk", &options, |_| {}).expect("runs");
    let z = &report.sizes[0];
    let rigid: Vec<Path> = Path::ALL
        .into_iter()
        .filter(|p| p.blend() == crate::mesh::blend::BlendMode::Rigid)
        .collect();
    assert_eq!(
        z.paths.iter().map(|p| p.path).collect::<Vec<_>>(),
        rigid,
        "the ordinary rows: every rigid path once"
    );
    assert_eq!(z.shadowed.len(), rigid.len(), "a twin per path");
    // What each twin drew, not what it was asked: its frames wrote the light's block besides
    // what its path without shadows writes.
    let light = std::mem::size_of::<crate::gpu::shadow::ShadowLight>() as u64;
    for off in &z.paths {
        let on = z.shadowed(off.path).expect("a twin");
        assert_eq!(
            on.bytes_per_frame,
            off.bytes_per_frame + light,
            "{}: the twin drew with the light's block",
            off.path.name()
        );
    }
    let md = report.to_markdown();
    let first = md.lines().next().expect("a first line");
    assert!(
        first.contains("shadows off, and on (128² map) in each path's twin"),
        "{first}"
    );
    let table: Vec<&str> = md
        .lines()
        .skip_while(|l| !l.starts_with("| vertices | path | frame ms off"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .collect();
    assert_eq!(table.len(), rigid.len(), "{md}");
    for (row, path) in table.iter().zip(&rigid) {
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        assert_eq!(cells[2], path.name(), "{row}");
        let (off, on) = (z.path(*path).expect("off"), z.shadowed(*path).expect("on"));
        let number = |c: &str| c.parse::<f64>().expect("a number");
        assert_eq!(
            number(cells[3]),
            (off.frame_ms.median * 100.0).round() / 100.0
        );
        assert_eq!(
            number(cells[4]),
            (on.frame_ms.median * 100.0).round() / 100.0
        );
        assert_eq!(
            cells[5],
            format!("{:.2}×", on.frame_ms.median / off.frame_ms.median),
            "{row}"
        );
        assert_eq!(
            cells[8],
            format!("{:.2}×", on.work_ms.median / off.work_ms.median),
            "{row}"
        );
    }
}

/// `bench --crowd --shadows on` draws the members' shadow map (it used to ignore --shadows):
/// the first line says so with the map's side. The bytes columns and the goals stay the
/// members' own (the light's block is not counted: at one member it would read as four times
/// the instance). Without it, the first line says shadows off.
#[test]
fn the_crowd_bench_draws_shadows_when_asked_and_says_so() {
    let _turn = gpu_turn();
    let clip = demo_clip;
    let plain = CrowdBenchOptions {
        width: 64,
        height: 48,
        msaa: 1,
        counts: vec![1, 3],
        frames: 3,
        part: false,
        bisect: false,
        ..CrowdBenchOptions::default()
    };
    let shadowed = CrowdBenchOptions {
        shadows: true,
        shadow_map: Some(128),
        ..plain.clone()
    };
    let off = run_crowd(clip(), "demo walk", None, &plain, |_| {}).expect("runs");
    let on = run_crowd(clip(), "demo walk", None, &shadowed, |_| {}).expect("runs");
    let first = |r: &super::CrowdReport| r.to_markdown().lines().next().map(str::to_string);
    let (first_off, first_on) = (first(&off).expect("a line"), first(&on).expect("a line"));
    assert!(
        first_off.contains("validation off, shadows off,"),
        "{first_off}"
    );
    assert!(first_on.contains("shadows on (128² map;"), "{first_on}");
    assert_eq!(off.rows.len(), 4);
    for (a, b) in off.rows.iter().zip(&on.rows) {
        assert_eq!(b.bytes_per_frame, a.bytes_per_frame, "{a:?} {b:?}");
    }
    let md = on.to_markdown();
    assert!(
        md.contains("baked bytes per frame ≤ 64 × N: **met**"),
        "{md}"
    );
}
