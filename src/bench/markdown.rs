//! The renderer report as Markdown: the tables of `BENCHMARKS.md`, and the sentences that say
//! what they show.
//!
//! Read next: `crowd.rs`, the crowd benchmark.

use std::time::Duration;

use super::paths::Path;
use super::results::{PathResult, Report};
use super::FPS;

fn count_name(n: usize) -> String {
    if n >= 1_000_000 && n % 100_000 == 0 {
        format!("{}M", n as f64 / 1e6)
    } else if n >= 1_000 && n % 1_000 == 0 {
        format!("{}k", n / 1_000)
    } else {
        n.to_string()
    }
}

fn ratio(a: f64, b: f64) -> String {
    if b > 0.0 && a.is_finite() {
        format!("{:.2}×", a / b)
    } else {
        "n/a".into()
    }
}

impl Report {
    /// The first line's word on the validation layer: what the renderers were made with, not
    /// what was asked for (a layer that is not installed is asked for and absent).
    fn validation_words(&self) -> &'static str {
        match (self.validation, self.options.validation) {
            (true, _) => "ON (the figures measure the layer too)",
            (false, true) => "off (asked for, but the layer is not installed)",
            (false, false) => "off",
        }
    }

    /// The first line's word on shadows: on with the map's side, or off (and why, when they
    /// were asked for).
    fn shadow_words(&self) -> String {
        match (&self.shadow_map, &self.shadows_off) {
            (Some(size), _) if self.options.shadow_cost => {
                format!("shadows off, and on ({size}² map) in each path's twin (--shadow-cost)")
            }
            (Some(size), _) => format!("shadows on ({size}² map)"),
            (None, Some(why)) => format!("shadows off ({why})"),
            (None, None) => "shadows off".to_string(),
        }
    }

    /// The report as Markdown tables, ready to paste into BENCHMARKS.md.
    pub fn to_markdown(&self) -> String {
        use std::fmt::Write as _;
        let o = &self.options;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "device: {}; {}×{}, {}× MSAA, validation {}, {}, no ground plane; clip: {} ({} \
             joints), {FPS} pictures per clip second; medians of {} frames per path and size \
             after {} warm-up frames, two frames in flight, paths taking turns in {} rounds; \
             {:.0} s in all{}",
            self.device,
            o.width,
            o.height,
            o.msaa,
            self.validation_words(),
            self.shadow_words(),
            self.figure,
            self.joints,
            o.frames,
            o.warmup,
            o.rounds,
            self.total.as_secs_f64(),
            if cfg!(debug_assertions) {
                " — DEBUG BUILD, figures not representative"
            } else {
                ""
            }
        );
        s += "\nThe render loop, per frame (median [first–third quartile]); app CPU = pose + `submit_frame` \
              (write, record, submit; the fence wait sleeps and is not counted):\n\n";
        s += "| vertices | triangles | path | frame ms | GPU ms (timestamps) | CPU work ms (all threads) | app CPU µs | bytes written |\n";
        s += "|---:|---:|---|---:|---:|---:|---:|---:|\n";
        for z in &self.sizes {
            for p in &z.paths {
                let gpu = p
                    .gpu_ms
                    .map_or("n/a".to_string(), |g| format!("{:.1}", g.median));
                let app = z
                    .app_cpu_us(p.path)
                    .map_or("n/a".into(), |a| format!("{a:.0}"));
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {:.1} [{:.1}–{:.1}] | {gpu} | {:.1} [{:.1}–{:.1}] | {app} [{:.0}–{:.0}] | {} |",
                    z.vertices,
                    z.triangles,
                    p.path.name(),
                    p.frame_ms.median,
                    p.frame_ms.q1,
                    p.frame_ms.q3,
                    p.work_ms.median,
                    p.work_ms.q1,
                    p.work_ms.q3,
                    p.submit_cpu_us.q1,
                    p.submit_cpu_us.q3,
                    p.bytes_per_frame
                );
            }
        }
        s += "\n(the quartiles of app CPU are those of `submit_frame` alone)\n";
        s += "\nThe animation step alone, hot (pose + skinning + write into a `CpuToGpu` buffer \
              with the renderer's `Buffer::write`), µs per frame, median of 100; then, from the \
              render loop, the walk's time there (after the fence wait, caches cold) and the CPU \
              path's share of the loop's app CPU (its app CPU − static's; the GPU path's share is \
              below the spread of `submit_frame`):\n\n";
        s += "| vertices | pose | GPU path: pose + joints write | CPU path: pose + skin + vertices write | CPU ÷ GPU | in the loop: pose | in the loop: CPU path − static |\n";
        s += "|---:|---:|---:|---:|---:|---:|---:|\n";
        for z in &self.sizes {
            let st = &z.step;
            let in_loop = z
                .in_loop_animation_us(Path::Cpu)
                .map_or("n/a".into(), |a| format!("{a:.0}"));
            let loop_pose = z
                .path(Path::Gpu)
                .map_or("n/a".into(), |p| format!("{:.1}", p.pose_us.median));
            let _ = writeln!(
                s,
                "| {} | {:.2} | {:.2} | {:.1} | {} | {loop_pose} | {in_loop} |",
                z.vertices,
                st.pose_us.median,
                st.gpu_us.median,
                st.cpu_us.median,
                ratio(st.cpu_us.median, st.gpu_us.median),
            );
        }
        s += "\nRatios, from the medians above (same run):\n\n";
        s += "| vertices | triangles | skinned ÷ static, same pose: frame | same: CPU work | animated skinned ÷ static frame | CPU ÷ GPU path: animation step | CPU ÷ GPU path: app CPU in the loop | CPU ÷ GPU path: frame | same: CPU work | CPU ÷ GPU path: bytes |\n";
        s += "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
        for z in &self.sizes {
            let (Some(g), Some(gs), Some(c), Some(st)) = (
                z.path(Path::Gpu),
                z.path(Path::GpuStaticPose),
                z.path(Path::Cpu),
                z.path(Path::Static),
            ) else {
                continue;
            };
            let app = match (z.app_cpu_us(Path::Cpu), z.app_cpu_us(Path::Gpu)) {
                (Some(a), Some(b)) => ratio(a, b),
                _ => "n/a".into(),
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {app} | {} | {} | {} |",
                z.vertices,
                z.triangles,
                ratio(gs.frame_ms.median, st.frame_ms.median),
                ratio(gs.work_ms.median, st.work_ms.median),
                ratio(g.frame_ms.median, st.frame_ms.median),
                ratio(z.step.cpu_us.median, z.step.gpu_us.median),
                ratio(c.frame_ms.median, g.frame_ms.median),
                ratio(c.work_ms.median, g.work_ms.median),
                ratio(c.bytes_per_frame as f64, g.bytes_per_frame as f64),
            );
        }
        if self
            .sizes
            .iter()
            .any(|z| z.path(Path::Linear).is_some() || z.path(Path::DualQuat).is_some())
        {
            s += "\nThe three blend modes on the GPU (same mesh, same poses; `gpu` is rigid), CPU work per \
                  frame (all threads: on lavapipe the GPU's work too) and bytes written per frame, \
                  with the ratios the issue bounds (linear ≤ 1.05× rigid, dualquat ≤ 1.10× linear):\n\n";
            s += "| vertices | rigid CPU work ms | linear | dualquat | linear ÷ rigid | dualquat ÷ linear | GPU ms rigid / linear / dualquat | bytes rigid / linear / dualquat |\n";
            s += "|---:|---:|---:|---:|---:|---:|---:|---:|\n";
            for z in &self.sizes {
                let Some(g) = z.path(Path::Gpu) else {
                    continue;
                };
                let (l, d) = (z.path(Path::Linear), z.path(Path::DualQuat));
                let work = |p: Option<&PathResult>| {
                    p.map_or("n/a".to_string(), |p| format!("{:.2}", p.work_ms.median))
                };
                let gpu_ms = |p: Option<&PathResult>| {
                    p.and_then(|p| p.gpu_ms)
                        .map_or("n/a".to_string(), |g| format!("{:.2}", g.median))
                };
                let bytes = |p: Option<&PathResult>| {
                    p.map_or("n/a".to_string(), |p| p.bytes_per_frame.to_string())
                };
                let _ = writeln!(
                    s,
                    "| {} | {:.2} | {} | {} | {} | {} | {} / {} / {} | {} / {} / {} |",
                    z.vertices,
                    g.work_ms.median,
                    work(l),
                    work(d),
                    l.map_or("n/a".into(), |l| ratio(l.work_ms.median, g.work_ms.median)),
                    match (l, d) {
                        (Some(l), Some(d)) => ratio(d.work_ms.median, l.work_ms.median),
                        _ => "n/a".into(),
                    },
                    gpu_ms(Some(g)),
                    gpu_ms(l),
                    gpu_ms(d),
                    g.bytes_per_frame,
                    bytes(l),
                    bytes(d),
                );
            }
        }
        if self.sizes.iter().any(|z| z.path(Path::Compute).is_some()) {
            s += "\nWho makes the flat normals, and where the skinning runs (same mesh, same poses, \
                  rigid unless named): the geometry shader (`gpu`), screen-space derivatives \
                  (`gpu, derivatives`), or a compute pass that skins every vertex once into the skin \
                  cache and writes one normal per triangle, drawn by a plain vertex shader \
                  (`compute`); frame and CPU work per frame (medians), the compute ÷ geometry \
                  ratios, and the skin cache's bytes (per frame slot; per vertex):\n\n";
            let _ = writeln!(
                s,
                "Passes over the skinned figure per frame (`--passes`): {} ({}).\n",
                o.passes,
                match o.passes {
                    1 if o.shadows => "the picture; the shadow map besides".to_string(),
                    1 => "the picture alone".to_string(),
                    2 => "the picture and the key light's shadow map, depth only".to_string(),
                    n => format!(
                        "the picture, the key light's shadow map, and {} more depth-only draws \
                         into the map: a depth pre-pass's or more cascades' vertex work",
                        n - 2
                    ),
                }
            );
            s += "| vertices | path | frame ms | CPU work ms | GPU ms | frame ÷ gpu | CPU work ÷ gpu | skin cache bytes | per vertex |\n";
            s += "|---:|---|---:|---:|---:|---:|---:|---:|---:|\n";
            for z in &self.sizes {
                let Some(g) = z.path(Path::Gpu) else {
                    continue;
                };
                let rows = [
                    Path::Gpu,
                    Path::Derivatives,
                    Path::Compute,
                    Path::ComputeRaster,
                    Path::Linear,
                    Path::ComputeLinear,
                    Path::DualQuat,
                    Path::ComputeDualQuat,
                ];
                for p in rows.into_iter().filter_map(|p| z.path(p)) {
                    let gpu_ms = p
                        .gpu_ms
                        .map_or("n/a".to_string(), |g| format!("{:.2}", g.median));
                    let per_vertex = if p.skin_cache_bytes == 0 {
                        "–".to_string()
                    } else {
                        format!(
                            "{:.1}",
                            p.skin_cache_bytes as f64 / z.vertices.max(1) as f64
                        )
                    };
                    let _ = writeln!(
                        s,
                        "| {} | {} | {:.2} | {:.2} | {gpu_ms} | {} | {} | {} | {per_vertex} |",
                        z.vertices,
                        p.path.name(),
                        p.frame_ms.median,
                        p.work_ms.median,
                        ratio(p.frame_ms.median, g.frame_ms.median),
                        ratio(p.work_ms.median, g.work_ms.median),
                        p.skin_cache_bytes,
                    );
                }
            }
        }
        if self.sizes.iter().any(|z| !z.shadowed.is_empty()) {
            s += &self.shadow_cost_table();
        }
        s += "\nTime to first frame (ms): `Renderer::new`, `upload_mesh`, first frame submitted and collected:\n\n";
        s += "| vertices | path | create | upload | first frame | total |\n";
        s += "|---:|---|---:|---:|---:|---:|\n";
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        if let Some(z) = self.sizes.first() {
            let c = &self.cold;
            let _ = writeln!(
                s,
                "| {} | gpu{}, first renderer of the process (cold) | {:.0} | {:.1} | {:.0} | {:.0} |",
                z.vertices,
                if o.shadow_cost { ", shadows" } else { "" },
                ms(c.create),
                ms(c.upload),
                ms(c.first_frame),
                ms(c.total())
            );
        }
        for z in &self.sizes {
            for p in &z.paths {
                let f = &p.first;
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.0} | {:.1} | {:.0} | {:.0} |",
                    z.vertices,
                    p.path.name(),
                    ms(f.create),
                    ms(f.upload),
                    ms(f.first_frame),
                    ms(f.total())
                );
            }
        }
        s += "\nMannequins (build + bind + prepare, once, not part of any figure above):";
        for z in &self.sizes {
            let _ = write!(
                s,
                " {} asked → {} vertices / {} triangles in {:.2} s;",
                count_name(z.target),
                z.vertices,
                z.triangles,
                z.build.as_secs_f64()
            );
        }
        s.pop();
        s += ".\n";
        s
    }

    /// `--shadow-cost`: each path without shadows and with them (the map's pass and the
    /// picture's lookups), measured in the same rounds, and the ratios with ÷ without.
    fn shadow_cost_table(&self) -> String {
        use std::fmt::Write as _;
        let mut s = format!(
            "\nWhat shadows cost (`--shadow-cost`): every path drawn without shadows and with \
             them ({}: the key light's depth-only pass and the picture's filtered lookups), the \
             two taking turns in the same rounds, so a drift of the machine's speed falls on \
             both; medians, and with ÷ without:\n\n",
            self.shadow_map
                .map_or("no map".to_string(), |n| format!("a {n}² map"))
        );
        s += "| vertices | path | frame ms off | on | on ÷ off | CPU work ms off | on | on ÷ off | GPU ms off | on | on ÷ off |\n";
        s += "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
        let gpu = |p: &PathResult| p.gpu_ms.map(|g| g.median);
        let shown = |ms: Option<f64>| ms.map_or("n/a".to_string(), |m| format!("{m:.2}"));
        for z in &self.sizes {
            for off in &z.paths {
                let Some(on) = z.shadowed(off.path) else {
                    continue;
                };
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.2} | {:.2} | {} | {:.2} | {:.2} | {} | {} | {} | {} |",
                    z.vertices,
                    off.path.name(),
                    off.frame_ms.median,
                    on.frame_ms.median,
                    ratio(on.frame_ms.median, off.frame_ms.median),
                    off.work_ms.median,
                    on.work_ms.median,
                    ratio(on.work_ms.median, off.work_ms.median),
                    shown(gpu(off)),
                    shown(gpu(on)),
                    match (gpu(on), gpu(off)) {
                        (Some(a), Some(b)) => ratio(a, b),
                        _ => "n/a".into(),
                    },
                );
            }
        }
        s
    }
}
