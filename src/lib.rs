//! vkskin: GPU skinning of BVH motion capture in explicit Vulkan.
//!
//! The crate has two halves. The CPU half — [`anim`] (BVH parsing, the skeleton, the per-frame
//! hierarchy walk) and [`mesh`] (OBJ loading, binding vertices to joints, the preparation step, the
//! CPU reference skinning, the mannequin) — never touches Vulkan and denies `unsafe`, so an engine
//! can take it alone. The GPU half, [`gpu`], uploads the joint-space vertices once and then writes
//! only the joint matrices each frame; the vertex shader does the skinning.

pub mod anim;
#[cfg(feature = "bench")]
pub mod bench;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod input;
pub mod mesh;
pub mod options;
pub mod output;
pub mod rig;
