//! The GPU half: explicit Vulkan 1.3 (dynamic rendering, synchronization2) through `ash`.
//!
//! Joint-space vertices are uploaded once; each frame writes only the joint matrices (64 bytes
//! each) into that frame's storage buffer, `shaders/skin.vert` skins, `shaders/flat.geom` computes
//! each triangle's flat normal, `shaders/lit.frag` lights it. Read in this order:
//!
//! - [`context`]: instance, debug messenger, physical device choice, device, queue, allocator.
//! - [`buffer`]: a buffer and its allocation; the one-time staged upload.
//! - [`pipeline`]: shaders, layouts and the graphics pipelines.
//! - [`target`]: the offscreen colour/depth images and readback into an [`image::RgbaImage`].
//! - [`pass`]: **the skinning pass** — pipelines, the uploaded mesh, one joint palette per frame
//!   in flight; records its draws into a command buffer and rendering scope the caller owns
//!   (bring your own device: see the module's list of what it needs from the host).
//! - [`frame`]: per frame in flight of the harnesses: command buffer, fence, timestamps,
//!   read-back buffer.
//! - [`renderer`]: the offscreen harness: setup in creation order, **one frame top to bottom**
//!   ([`Renderer::frame`]), teardown.
//! - [`capture`]: reading back what the GPU computed (`vkskin skin --gpu`).
//! - [`window`]: a window's swapchain: acquire, blit the picture onto the image, present,
//!   recreate on resize.
//! - [`camera`]: pure glam, a three-quarter view that frames a box, and the ground under it.
//! - `testing` (feature `testing`): a warning-counting logger and a two-joint arm, for GPU tests.
//!
//! ```no_run
//! use vkskin::gpu::{Camera, Renderer, RendererOptions};
//! # fn demo(vertices: &[vkskin::mesh::SkinVertex], indices: &[u32], joints: &[glam::Mat4])
//! #     -> Result<(), vkskin::gpu::Error> {
//! let mut renderer = Renderer::new(&RendererOptions::default())?;
//! renderer.upload_mesh(vertices, indices, joints.len())?;
//! let camera = Camera::frame_box(glam::Vec3::splat(-1.0), glam::Vec3::ONE, glam::Vec3::Y, 4.0 / 3.0);
//! let image = renderer.render_frame(joints, &camera)?;
//! # let _ = image;
//! renderer.destroy();
//! # Ok(()) }
//! ```

pub mod buffer;
pub mod camera;
pub mod capture;
pub mod clip;
pub mod context;
pub mod crowd;
pub mod frame;
pub mod motion;
pub mod pass;
pub mod pipeline;
pub mod renderer;
pub mod shadow;
pub mod target;
#[cfg(feature = "testing")]
pub mod testing;
pub mod window;

pub use camera::{Camera, Ground};
pub use capture::Capture;
pub use context::{list_devices, DeviceInfo};
pub use frame::{FrameStats, SwapchainImage};
pub use pass::{
    DepthConvention, DeviceFeatures, Lighting, MeshId, PassDevice, PassOptions, SkinPass, View,
};
pub use pass::{SecondInfluences, Skinning};
pub use pipeline::{ColorMode, NormalMode, Shading};
pub use renderer::{FinishedFrame, Renderer, RendererOptions, Stats};
pub use window::Swapchain;

use ash::vk;

/// Everything the GPU half can fail with. Vulkan failures name the entry point.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The Vulkan loader library could not be opened.
    #[error(
        "could not load the Vulkan loader ({0}); run scripts/deps.sh to install it \
         (Debian/Ubuntu: libvulkan1, plus mesa-vulkan-drivers for lavapipe, a CPU Vulkan driver)"
    )]
    NoLoader(String),
    /// The loader works but reports no usable device.
    #[error(
        "no Vulkan 1.3 device with graphics was found{0}; run scripts/deps.sh \
         (Debian/Ubuntu: mesa-vulkan-drivers gives lavapipe, a CPU Vulkan driver)"
    )]
    NoDevice(String),
    /// The device selector (an index or part of a name) named nothing in the list.
    #[error("no Vulkan device matches `{selector}`; the devices are: {available}")]
    DeviceNotFound {
        /// The selector (`--device`), escaped for printing.
        selector: String,
        /// The devices there are, for the message (`none` when there are none).
        available: String,
    },
    /// The chosen device lacks something vkskin cannot do without.
    #[error("device `{device}` cannot be used: {reason}")]
    DeviceUnsuitable {
        /// The device's name.
        device: String,
        /// What it lacks.
        reason: String,
    },
    /// An optional feature was asked for and the device does not have it.
    #[error("device `{device}` lacks {feature}: {advice}")]
    MissingFeature {
        /// The device's name.
        device: String,
        /// The Vulkan feature or extension it lacks.
        feature: &'static str,
        /// Why it is needed, or what to do instead.
        advice: &'static str,
    },
    /// A Vulkan call returned an error code.
    #[error("{call} failed: {result:?}")]
    Vk {
        /// The Vulkan entry point that failed (`vkCreateDevice`).
        call: &'static str,
        /// The error code it returned.
        result: vk::Result,
    },
    /// gpu-allocator could not place an allocation.
    #[error("allocating {what} failed: {source}")]
    Alloc {
        /// What the allocation was for.
        what: String,
        /// gpu-allocator's error.
        source: gpu_allocator::AllocationError,
    },
    /// More joints than one storage buffer may hold on this device. Never truncated.
    #[error(
        "{joints} joints need {bytes} bytes of joint matrices, but `{device}` allows storage \
         buffers of at most {max_bytes} bytes ({max_joints} joints); use a skeleton with fewer \
         joints or a device with a larger maxStorageBufferRange"
    )]
    TooManyJoints {
        /// The skeleton's joint count.
        joints: usize,
        /// Bytes its joint matrices take.
        bytes: u64,
        /// The most joints the device's storage buffers hold.
        max_joints: u64,
        /// The device's `maxStorageBufferRange`, in bytes.
        max_bytes: u64,
        /// The device's name.
        device: String,
    },
    /// A format in [`PassOptions`] that the device cannot use the way the pass would.
    #[error("device `{device}` cannot use {format} as {usage}")]
    UnsupportedFormat {
        /// The device's name.
        device: String,
        /// The format, as `ash` names it (`BC1_RGBA_SRGB_BLOCK`).
        format: String,
        /// What the pass would use it as (`a colour attachment`, `a depth attachment`).
        usage: &'static str,
    },
    /// The mesh handed to `upload_mesh` is inconsistent.
    #[error("invalid mesh: {0}")]
    InvalidMesh(String),
    /// A call was made that needs a mesh before one was uploaded, or with the wrong joint count.
    #[error("{0}")]
    Usage(String),
}

/// `Result` with [`Error`] as the default error type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Turns an `ash` result into [`Error::Vk`], naming the entry point.
pub(crate) trait VkResultExt<T> {
    fn vk(self, call: &'static str) -> Result<T>;
}

impl<T> VkResultExt<T> for ash::prelude::VkResult<T> {
    fn vk(self, call: &'static str) -> Result<T> {
        self.map_err(|result| Error::Vk { call, result })
    }
}

/// Plain data that may be copied into GPU memory byte for byte.
///
/// # Safety
/// Implementors are `#[repr(C)]` (or a primitive) with no padding bytes and no pointers.
pub unsafe trait Plain: Copy {}
// SAFETY: 3 × f32 + u32, repr(C), size asserted to be 16: no padding.
unsafe impl Plain for crate::mesh::SkinVertex {}
// SAFETY: 16 × f32 (glam's Mat4 is repr(C) columns of Vec4), 64 bytes, no padding.
unsafe impl Plain for glam::Mat4 {}
// SAFETY: a primitive.
unsafe impl Plain for u32 {}
// SAFETY: 3 × f32 + 4 × u16 + 4 × u16, repr(C), size asserted to be 28: no padding.
unsafe impl Plain for crate::mesh::blend::BlendVertex {}
// SAFETY: 2 × [f32; 4], repr(C), size asserted to be 32: no padding.
unsafe impl Plain for crate::mesh::dualquat::DualQuat {}

/// The bytes of a slice of plain data.
pub fn as_bytes<T: Plain>(data: &[T]) -> &[u8] {
    // SAFETY: `T: Plain` has no padding, so every byte is initialised; the length is the slice's.
    unsafe { std::slice::from_raw_parts(data.as_ptr().cast::<u8>(), std::mem::size_of_val(data)) }
}

/// Bytes of one joint matrix in the palette: a `glam::Mat4`, which std430 lays out the same
/// way (`mat4 world_from_joint[]` in `shaders/skin.vert`). The whole per-frame upload of GPU
/// skinning is `joints × JOINT_BYTES`.
pub(crate) const JOINT_BYTES: u64 = std::mem::size_of::<glam::Mat4>() as u64;
/// Bytes of one vertex in every vertex buffer: a [`crate::mesh::SkinVertex`] (vec3 position,
/// uint joint).
pub(crate) const VERTEX_BYTES: u64 = std::mem::size_of::<crate::mesh::SkinVertex>() as u64;
const _: () = assert!(JOINT_BYTES == 64);
const _: () = assert!(VERTEX_BYTES == 16);
/// Bytes of one joint in the dual quaternion palette: a [`crate::mesh::dualquat::DualQuat`]
/// (`struct DualQuat { vec4 real; vec4 dual; }` in `shaders/blend.vert`), half a matrix.
pub(crate) const DUALQUAT_BYTES: u64 =
    std::mem::size_of::<crate::mesh::dualquat::DualQuat>() as u64;
/// Bytes of one vertex of the blended modes: a [`crate::mesh::blend::BlendVertex`].
pub(crate) const BLEND_VERTEX_BYTES: u64 =
    std::mem::size_of::<crate::mesh::blend::BlendVertex>() as u64;
const _: () = assert!(DUALQUAT_BYTES == 32);
const _: () = assert!(BLEND_VERTEX_BYTES == 28);

/// Put inside every struct that owns Vulkan objects and is ended by a consuming `destroy`:
/// such a value dropped without its `destroy` leaks them, and this says so — an error in the
/// log (which tests count). It never panics: a value is most often dropped that way on a
/// host's error path (`SkinPass::new(..)?` then a later `?`), and a panic there would hide the
/// host's real error behind exit 101. `destroy` calls [`MustDestroy::defuse`].
#[derive(Debug)]
pub(crate) struct MustDestroy(&'static str);

impl MustDestroy {
    pub(crate) fn new(what: &'static str) -> MustDestroy {
        MustDestroy(what)
    }

    /// The owner was destroyed properly: say nothing.
    pub(crate) fn defuse(self) {
        std::mem::forget(self);
    }
}

impl Drop for MustDestroy {
    fn drop(&mut self) {
        log::error!(
            "a {} was dropped without destroy(): its Vulkan objects leak",
            self.0
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vulkan_errors_name_the_entry_point() {
        let e = Err::<(), _>(vk::Result::ERROR_OUT_OF_DEVICE_MEMORY).vk("vkCreateBuffer");
        let text = e.expect_err("an error").to_string();
        assert_eq!(text, "vkCreateBuffer failed: ERROR_OUT_OF_DEVICE_MEMORY");
    }

    #[test]
    fn no_device_says_what_to_install() {
        let text = Error::NoDevice(String::new()).to_string();
        assert!(text.contains("scripts/deps.sh") && text.contains("mesa-vulkan-drivers"));
    }
}
