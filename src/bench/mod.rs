//! Renderer benchmarks: the one implementation behind `cargo bench --bench render` and
//! `vkskin bench`, so that both print figures from the same code.
//!
//! For each mannequin size, four renderers draw the same clip at the same camera, with no
//! ground plane and **validation off** (`RendererOptions::validation = false`):
//!
//! - `gpu`: [`Skinning::Gpu`](crate::gpu::Skinning::Gpu), joint-space vertices uploaded once, joints × 64 bytes per frame;
//! - `cpu`: [`Skinning::Cpu`](crate::gpu::Skinning::Cpu), CPU skinning as in the original article: the CPU skins every
//!   vertex and writes all of them (16 bytes each) every frame, and the same pipeline draws them;
//! - `static`: [`Skinning::Static`](crate::gpu::Skinning::Static), the mesh skinned once on the CPU at the first pose and
//!   uploaded as world positions; nothing is posed or written per frame (no palette);
//! - `gpu, static's pose`: [`Skinning::Gpu`](crate::gpu::Skinning::Gpu) again, but every frame given the first pose, so
//!   that it draws exactly the triangles and pixels `static` draws. The frame time of the
//!   animated figure varies with the pose (how much of the picture it covers), so this pair,
//!   not `gpu` against `static`, isolates the cost of the palette;
//! - `gpu, linear` and `gpu, dualquat`: GPU skinning of the mannequin's own smooth weights (up
//!   to four joints per vertex, `shaders/blend.vert`), the palette made from the same pose as
//!   `gpu`'s: joints × 64 bytes per frame for linear blending, joints × 32 for dual quaternions.
//!   `gpu` is the rigid mode of the same mesh.
//! - `gpu, derivatives`, and `compute` (with `compute, linear` and `compute, dualquat`):
//!   the flat normals from screen-space derivatives, and the compute path (skin.comp skins
//!   once, a plain vertex shader draws); with shadows, `compute, shadow raster` too: the
//!   compute path with its shadow map rasterized in a compute shader from the skin cache
//!   (`ShadowRaster::Compute`), against `compute`'s depth-only draw.
//!
//! Each frame is posed by the hierarchy walk (60 pictures per second of clip time, blending
//! between mocap frames) and submitted with two frames in flight, as the render loop does.
//! After `warmup` frames, every frame records:
//!
//! - **frame time**: the wall time between two `submit_frame` returns; in steady state each one
//!   waits for the frame two back, so this is the frame period the loop sustains;
//! - **GPU time**: the renderer's timestamp queries around the frame's commands;
//! - **CPU work**: the process's CPU time over the same interval, all threads together
//!   (`CLOCK_PROCESS_CPUTIME_ID`). On lavapipe the "GPU" is threads of this process, so this is
//!   the frame's whole cost in CPU time; unlike the frame time it hardly grows when other
//!   programs share the cores, which makes it the steadier figure on a busy machine;
//! - **pose**: wall time of the hierarchy walk (`Clip::world_at_time` and `mesh_from_bvh`);
//! - **app CPU**: pose + the application thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`) inside
//!   `submit_frame`: writing the joints (or skinning and writing the vertices), recording and
//!   submitting. Waiting on the fence sleeps, so it costs no CPU time and is left out.
//!
//! Recording and submitting cost the same for every path, and their CPU time varies from frame
//! to frame by tens of µs on lavapipe — far more than writing a few dozen joint matrices. So the
//! **animation step** (pose + skinning + write) is also timed on its own, outside the loop:
//! the same hierarchy walk, the same skinning expression as `submit_frame`'s CPU arm, and the
//! renderer's own [`Buffer::write`](crate::gpu::buffer::Buffer::write) into a `CpuToGpu` buffer of the frame's size and usage.
//!
//! Paths take turns (`rounds` rounds of `frames / rounds` frames each), so a slow patch on a
//! shared machine falls on all of them. Time to first frame is measured per path from
//! `Renderer::new` to the first frame collected; the very first renderer of the process is
//! timed on its own ("cold"), because it alone pays for loading the driver.
//!
//! Read in this order:
//!
//! - `options.rs`: what to measure ([`Options`], [`VertexCount`]) and what can fail ([`Error`]).
//! - `scene.rs`: one mannequin ready to upload (`Scene`) at one size.
//! - `paths.rs`: the ways of drawing it (`Path`), each a renderer's [`Skinning`](crate::gpu::Skinning) and blend.
//! - `sizes.rs`: [`run`], every size and every path, taking turns.
//! - `path_run.rs`: one renderer being measured: first frame, then the timed frames.
//! - `clocks.rs`: the thread's and the process's CPU time.
//! - `step.rs`: the animation step (pose, skinning, write) timed on its own.
//! - `results.rs`: what a run measured ([`Report`], `SizeResult`, `PathResult`, `Summary`).
//! - `markdown.rs`: the report as the tables of `BENCHMARKS.md`.
//! - `crowd.rs`: `vkskin bench --crowd`: its options and results.
//! - `crowd_measure.rs`: one crowd row: the crowd made, posed, drawn and timed.
//! - `crowd_run.rs`: [`run_crowd`], every count and camera, the bisection for 30 fps, a second
//!   skeleton.
//! - `crowd_markdown.rs`: the crowd report as tables.
#![warn(missing_docs)]

mod clocks;
mod crowd;
mod crowd_markdown;
mod crowd_measure;
mod crowd_run;
mod markdown;
mod options;
mod path_run;
mod paths;
mod results;
mod scene;
mod sizes;
mod step;

pub use crowd::{CrowdBenchOptions, CrowdReport, CROWD_COUNTS};
pub use crowd_run::run_crowd;
pub use options::{Error, Options, Result, VertexCount};
pub use results::Report;
pub use sizes::run;

/// Vertex counts `cargo bench --bench render` measures.
pub const FULL_SIZES: [usize; 4] = [10_000, 50_000, 100_000, 1_000_000];
/// `--quick`: stop at 100k vertices (the 1M-vertex mannequin takes seconds to build).
pub const QUICK_SIZES: [usize; 3] = [10_000, 50_000, 100_000];
/// Pictures per second of clip time.
pub(crate) const FPS: f64 = 60.0;

#[cfg(test)]
mod tests;
