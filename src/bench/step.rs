//! The animation step timed on its own, outside the render loop: the same pose, skinning and
//! write into a `CpuToGpu` buffer as `submit_frame`, without the recording and submission
//! whose CPU time varies far more than a joint write costs.
//!
//! Read next: `results.rs`, where the figures go.

use std::time::Instant;

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::options::{Error, Options, Result};
use super::results::{AnimationStep, Summary};
use super::scene::{time_of, Scene};
use crate::gpu::buffer::Buffer;
use crate::gpu::context::Context;
use crate::gpu::JOINT_BYTES;
use crate::mesh::SkinVertex;
use crate::rig::SKIN_VERTEX_BYTES;

/// Iterations of each skinned path's animation step, in [`STEP_ROUNDS`] blocks that take turns.
const STEP_ITERATIONS: usize = 100;
const STEP_ROUNDS: usize = 4;

/// Times [`AnimationStep`]: the same pose, skinning and write the renderer's `submit_frame`
/// does, without the recording, submission and fence wait around it (whose CPU time varies by
/// tens of µs on lavapipe, far more than a joint write costs).
pub(super) fn animation_step(scene: &Scene, options: &Options) -> Result<AnimationStep> {
    let mut ctx = Context::new(options.device.as_deref(), false)?;
    let joint_count = scene.rig.joint_count();
    let joints_buf = Buffer::new(
        &ctx.device,
        &mut ctx.allocator,
        "bench joints",
        joint_count.max(1) as u64 * JOINT_BYTES,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        MemoryLocation::CpuToGpu,
    );
    let vertices_buf = Buffer::new(
        &ctx.device,
        &mut ctx.allocator,
        "bench CPU-skinned vertices",
        (scene.vertices().len().max(1) * SKIN_VERTEX_BYTES) as u64,
        vk::BufferUsageFlags::VERTEX_BUFFER,
        MemoryLocation::CpuToGpu,
    );
    let result = match (joints_buf, vertices_buf) {
        (Ok(mut j), Ok(mut v)) => {
            let r = time_steps(scene, &mut j, &mut v);
            j.destroy(&ctx.device, &mut ctx.allocator);
            v.destroy(&ctx.device, &mut ctx.allocator);
            r
        }
        (Ok(b), Err(e)) | (Err(e), Ok(b)) => {
            b.destroy(&ctx.device, &mut ctx.allocator);
            Err(e.into())
        }
        (Err(e), Err(_)) => Err(e.into()),
    };
    ctx.destroy();
    result
}

fn time_steps(
    scene: &Scene,
    joints_buf: &mut Buffer,
    vertices_buf: &mut Buffer,
) -> Result<AnimationStep> {
    let (mut pose, mut gpu, mut cpu) = (Vec::new(), Vec::new(), Vec::new());
    let mut joints = Vec::new();
    let mut world: Vec<SkinVertex> = Vec::with_capacity(scene.vertices().len());
    // Blocks of one kind at a time, so each runs with its own data in cache (the CPU path's
    // megabytes would otherwise evict the walk's few kilobytes); the blocks take turns.
    let block = STEP_ITERATIONS / STEP_ROUNDS;
    for round in 0..STEP_ROUNDS {
        let times = (round * block..(round + 1) * block).map(|i| time_of(i as u64));
        for t in times.clone() {
            let start = Instant::now();
            scene.joints_at(t, &mut joints);
            pose.push(start.elapsed().as_secs_f64() * 1e6);
        }
        // GPU skinning: pose, then joints × 64 bytes (SkinPass::write_palette in Renderer::frame).
        for t in times.clone() {
            let start = Instant::now();
            scene.joints_at(t, &mut joints);
            joints_buf.write(&joints)?;
            gpu.push(start.elapsed().as_secs_f64() * 1e6);
        }
        // CPU skinning: pose, every vertex moved, all written (submit_frame's Skinning::Cpu
        // arm, the same expression).
        for t in times {
            let start = Instant::now();
            scene.joints_at(t, &mut joints);
            world.clear();
            world.extend(scene.vertices().iter().map(|v| SkinVertex {
                position: crate::mesh::cpu_skin::skin_vertex(v, &joints).to_array(),
                joint: v.joint,
            }));
            vertices_buf.write(&world)?;
            cpu.push(start.elapsed().as_secs_f64() * 1e6);
        }
        std::hint::black_box((joints_buf.mapped()?, vertices_buf.mapped()?));
    }
    let none = || Error::NothingMeasured {
        what: "animation step",
    };
    Ok(AnimationStep {
        pose_us: Summary::of(&pose).ok_or_else(none)?,
        gpu_us: Summary::of(&gpu).ok_or_else(none)?,
        cpu_us: Summary::of(&cpu).ok_or_else(none)?,
    })
}
