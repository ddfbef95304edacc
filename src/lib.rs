//! vkskin: GPU skinning of BVH motion capture in explicit Vulkan.
//!
//! The crate has two halves. The CPU half — [`anim`] (BVH parsing, the skeleton, the per-frame
//! hierarchy walk) and [`mesh`] (OBJ loading, binding vertices to joints, the preparation step, the
//! CPU reference skinning, the mannequin) — never touches Vulkan and denies `unsafe`, so an engine
//! can take it alone. The GPU half, `vkskin::gpu` (the `gpu` feature), uploads the joint-space
//! vertices once and then writes only the joint matrices each frame; the vertex shader does the
//! skinning.
//!
//! Between the two, [`rig`] is the character as one type: a clip, its mesh (or the mannequin)
//! bound and prepared, and the palette at any time in the mesh's frame. `examples/offscreen.rs`
//! uses it and the renderer to draw a BVH in about a hundred lines.
//!
//! Features: with none, the crate is the CPU half alone (`anim`, `mesh`, `rig`, `options`,
//! `input`, `output`): no `ash`, `gpu-allocator`, `winit`, `clap` or `indicatif`. `gpu` adds
//! `vkskin::gpu`; `window` the viewer's window system; `bench` the renderer benchmarks; `testing` the
//! GPU tests' helpers; `heat` bone heat (`mesh::heat`, through faer: most of the CPU half's
//! dependencies, so it is optional; without it bone heat is refused at run time); `cli` the
//! `vkskin` program (with `heat`). The default is `cli` and `bench`.

/// Declares an item `pub` when the `testing` feature is on (the tests and benchmarks turn it
/// on, see `[dev-dependencies]`) and `pub(crate)` otherwise: a helper that the tests reach but
/// an engine has no use for (a second parser kept as the fast one's oracle, a weight-file
/// reader the binding calls for you), kept out of the API an engine sees. Written around the
/// item, whose own visibility is left out: `testing_pub! { /// Doc. fn helper() {} }`.
macro_rules! testing_pub {
    ($(#[$attr:meta])* $kw:ident $($rest:tt)*) => {
        $(#[$attr])*
        #[cfg(feature = "testing")]
        pub $kw $($rest)*

        $(#[$attr])*
        #[cfg(not(feature = "testing"))]
        #[allow(dead_code)]
        pub(crate) $kw $($rest)*
    };
}
pub(crate) use testing_pub;

pub mod anim;
#[cfg(feature = "bench")]
pub mod bench;
pub mod character;
pub mod crowd;
pub mod export;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod input;
pub mod mesh;
pub mod options;
pub mod output;
pub mod retarget;
pub mod rig;
pub mod skin;

/// The `ash` vkskin is built against. The GPU half takes and returns its types (`ash::Device`,
/// `vk::CommandBuffer`, ...): use this one, `vkskin::ash`, not your own pin of the crate, and
/// the versions cannot drift apart.
#[cfg(feature = "gpu")]
pub use ash;
/// The `gpu-allocator` vkskin is built against (its `Allocator` is what the GPU half allocates
/// from): use this one, `vkskin::gpu_allocator`, not your own pin of the crate.
#[cfg(feature = "gpu")]
pub use gpu_allocator;
