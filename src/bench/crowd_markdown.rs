//! The crowd report as Markdown tables.
//!
//! The last file of the module.

use super::crowd::{
    CrowdReport, CrowdRow, BAKED_BYTES_BOUND_PER_MEMBER, BAKED_CPU_BOUND_US, CROWD_MIN_FRAMES,
};
use super::FPS;
use crate::crowd::INSTANCE_BYTES;
use crate::gpu::crowd::CrowdPath;

fn drawn_cell(r: &CrowdRow) -> String {
    r.drawn
        .iter()
        .map(|d| format!("{d:.0}"))
        .collect::<Vec<_>>()
        .join(" / ")
}

fn crowd_row_md(r: &CrowdRow) -> String {
    let gpu = r
        .gpu_ms
        .map_or("n/a".to_string(), |g| format!("{:.1}", g.median));
    format!(
        "| {} | {} | {} | {} | {:.1} [{:.1}–{:.1}] | {:.1} | {gpu} | {:.1} [{:.1}–{:.1}] | {:.0} [{:.0}–{:.0}] | {:.0} | {} | {:.0} | {} | {:.0} |",
        r.members,
        r.path.name(),
        r.camera.name(),
        r.frames,
        r.frame_ms.median,
        r.frame_ms.q1,
        r.frame_ms.q3,
        if r.frame_ms.median > 0.0 { 1e3 / r.frame_ms.median } else { f64::NAN },
        r.work_ms.median,
        r.work_ms.q1,
        r.work_ms.q3,
        r.write_us.median,
        r.write_us.q1,
        r.write_us.q3,
        r.frame_cpu_us.median,
        r.bytes_per_frame,
        r.bytes_per_member(),
        drawn_cell(r),
        r.culled
    )
}

const CROWD_TABLE_HEAD: &str = "| members | path | camera | frames | frame ms [q1–q3] | fps | GPU ms (timestamps) | CPU work ms (all threads) [q1–q3] | app CPU µs: write_crowd [q1–q3] | app CPU µs: crowd_frame | bytes written | bytes / member | drawn by LOD 0 / 1 / 2 | culled |\n\
|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";

pub(super) fn met(ok: bool) -> &'static str {
    if ok {
        "**met**"
    } else {
        "**not met**"
    }
}

impl CrowdReport {
    /// The report as Markdown, ready to paste into BENCHMARKS.md.
    pub fn to_markdown(&self) -> String {
        use std::fmt::Write as _;
        let o = &self.options;
        let mut s = String::new();
        let levels: Vec<String> = self
            .lods
            .iter()
            .map(|(v, t)| format!("{v} vertices / {t} triangles"))
            .collect();
        let _ = writeln!(
            s,
            "device: {}; {}×{}, {}× MSAA, validation off, {}, no ground plane; clip: {} ({} joints) \
             on the mannequin, rigid skinning, {FPS} pictures per clip second; levels of detail \
             on ({}; level 0 from a {:.0}-pixel bounding sphere, level 1 from {:.0}), culling on; up to {} \
             measured frames per row after {} warm-up frames, a row stopping after {:.0} s of \
             measuring once it has {CROWD_MIN_FRAMES} (the frames column says how many), two \
             frames in flight; one renderer, the crowd pass remade per row; {:.0} s in all \
             (crowd rig built in {:.1} s){}",
            self.device,
            o.width,
            o.height,
            o.msaa,
            match (self.shadow_map, &self.shadows_off) {
                (Some(n), _) => format!(
                    "shadows on ({n}² map; the light's {}-byte block a frame is not in the bytes \
                     columns)",
                    std::mem::size_of::<crate::gpu::shadow::ShadowLight>()
                ),
                (None, Some(why)) => format!("shadows off ({why})"),
                (None, None) => "shadows off".to_string(),
            },
            self.figure,
            self.joints,
            levels.join(", "),
            self.lod_pixels[0],
            self.lod_pixels[1],
            o.frames,
            o.warmup,
            o.row_seconds,
            self.total.as_secs_f64(),
            self.build.as_secs_f64(),
            if cfg!(debug_assertions) {
                " — DEBUG BUILD, figures not representative"
            } else {
                ""
            }
        );
        s += "\nPer frame, medians [first–third quartile]. Camera: `Camera::frame_box` over the \
              box of every member over the row's pictures (`CrowdRig::box_over`), so the whole \
              crowd is in view and culling culls little. CPU work = the process's CPU time, all \
              threads (on lavapipe the GPU's work is this process's threads). App CPU: \
              `write_crowd` = the per-frame CPU path (baked: every member's 32-byte instance; \
              palettes: that plus every member's hierarchy walk and palette write), thread CPU \
              time; `crowd_frame` = the whole call (write, record, submit; the fence wait sleeps \
              and is not counted). Drawn and culled: the GPU culling pass's counts, medians.\n\n";
        s += CROWD_TABLE_HEAD;
        for r in &self.rows {
            let _ = writeln!(s, "{}", crowd_row_md(r));
        }
        if !self.part_rows.is_empty() {
            s +=
                "\nThe same with a camera on part of the crowd (`Camera::frame_box` over a corner \
                  of the box, 30 % of its width and depth), to show the culling:\n\n";
            s += CROWD_TABLE_HEAD;
            for r in &self.part_rows {
                let _ = writeln!(s, "{}", crowd_row_md(r));
            }
        }
        if let Some(sec) = &self.second {
            let _ = writeln!(
                s,
                "\nA second skeleton: {} ({} joints on its mannequin) against {} joints above:\n",
                sec.name, sec.joints, self.joints
            );
            match &sec.rows {
                Ok(rows) => {
                    s += CROWD_TABLE_HEAD;
                    for r in rows {
                        let _ = writeln!(s, "{}", crowd_row_md(r));
                    }
                }
                Err(e) => {
                    let _ = writeln!(s, "not measured: {e}");
                }
            }
        }
        s += "\nThe issue's goals:\n\n";
        // 1. Baked bytes.
        let baked: Vec<&CrowdRow> = self
            .rows
            .iter()
            .filter(|r| r.path == CrowdPath::Baked)
            .collect();
        let bytes_ok = baked
            .iter()
            .all(|r| r.bytes_per_frame <= BAKED_BYTES_BOUND_PER_MEMBER * r.members as u64);
        let per_member: Vec<String> = baked
            .iter()
            .map(|r| {
                format!(
                    "{}: {} B ({:.0} B/member)",
                    r.members,
                    r.bytes_per_frame,
                    r.bytes_per_member()
                )
            })
            .collect();
        let _ = writeln!(
            s,
            "- baked bytes per frame ≤ 64 × N: {} — {} (bound 64 B/member)",
            met(bytes_ok),
            per_member.join(", ")
        );
        let pal_per_member = self
            .rows
            .iter()
            .find(|r| r.path == CrowdPath::Palettes)
            .map(|r| r.bytes_per_member());
        let second_baked = self.second.as_ref().and_then(|sec| {
            let rows = sec.rows.as_ref().ok()?;
            let b = rows.iter().find(|r| r.path == CrowdPath::Baked)?;
            let p = rows.iter().find(|r| r.path == CrowdPath::Palettes);
            Some((
                sec.joints,
                b.bytes_per_member(),
                p.map(|p| p.bytes_per_member()),
            ))
        });
        let first_baked = baked.first().map(|r| r.bytes_per_member());
        match (first_baked, second_baked) {
            (Some(a), Some((j2, b, p2))) => {
                let _ = writeln!(
                    s,
                    "- baked bytes independent of the joint count: {} — {a:.0} B/member with {} \
                     joints, {b:.0} B/member with {j2} (palettes: {} and {} B/member)",
                    met((a - b).abs() < 0.5),
                    self.joints,
                    pal_per_member.map_or("n/a".into(), |p| format!("{p:.0}")),
                    p2.map_or("n/a".into(), |p| format!("{p:.0}")),
                );
            }
            (Some(a), None) => {
                let _ = writeln!(
                    s,
                    "- baked bytes independent of the joint count: {a:.0} B/member with {} joints \
                     (the instance is {} bytes whatever the skeleton; palettes: 32 + joints × 64 = \
                     {} B/member); no second skeleton measured",
                    self.joints,
                    INSTANCE_BYTES,
                    pal_per_member.map_or("n/a".into(), |p| format!("{p:.0}")),
                );
            }
            _ => {}
        }
        // 2. CPU time at the largest N.
        if let Some(r) = baked.iter().max_by_key(|r| r.members) {
            let note = if r.members == 10_000 {
                String::new()
            } else {
                format!(" (measured at N = {}, not 10,000)", r.members)
            };
            let _ = writeln!(
                s,
                "- baked CPU time per frame at N = 10,000 ≤ 1 ms{note}: the app's per-frame CPU \
                 path (`write_crowd`) {} — {:.0} µs ({:.2}× the bound); the whole `crowd_frame` \
                 call {:.0} µs ({}); CPU work of the whole process, lavapipe's rasterizing \
                 included, {:.1} ms ({})",
                met(r.write_us.median <= BAKED_CPU_BOUND_US),
                r.write_us.median,
                r.write_us.median / BAKED_CPU_BOUND_US,
                r.frame_cpu_us.median,
                met(r.frame_cpu_us.median <= BAKED_CPU_BOUND_US),
                r.work_ms.median,
                met(r.work_ms.median * 1e3 <= BAKED_CPU_BOUND_US),
            );
        }
        // 3. 30 fps.
        for b in &self.bisections {
            let probes: Vec<String> = b
                .probes
                .iter()
                .map(|p| format!("{} → {:.1} ms ({} frames)", p.members, p.frame_ms, p.frames))
                .collect();
            let answer = match (b.largest_ok, b.smallest_slow) {
                (Some(ok), Some(slow)) => {
                    format!("largest N measured at ≤ 33.3 ms per frame: **{ok}** (N = {slow} was slower)")
                }
                (Some(ok), None) => {
                    format!("every N measured kept 30 fps: **≥ {ok}** (not searched beyond)")
                }
                (None, Some(slow)) => format!("**none**: even N = {slow} took over 33.3 ms"),
                (None, None) => "nothing measured".to_string(),
            };
            let _ = writeln!(
                s,
                "- largest N at 30 fps, {} path, whole crowd in view: {answer}; bisection probes \
                 (medians): {}",
                b.path.name(),
                if probes.is_empty() {
                    "none".to_string()
                } else {
                    probes.join(", ")
                }
            );
        }
        s
    }
}
