//! What the host's frame tells the pass: [`PassOptions`] (attachments, depth convention, cull
//! mode, multiview, pipeline cache, fragment stage, frames in flight) and its check against the
//! device; [`View`] and [`Lighting`], what a frame is drawn with. Pure data and queries: owns no
//! Vulkan objects.

use ash::vk;
use glam::{Mat4, Vec3};

use super::{PassDevice, Skinning};
use crate::gpu::camera::Camera;
use crate::gpu::pipeline::{ColorMode, NormalMode, Shading};
use crate::gpu::{Error, Result};

/// How to build a [`SkinPass`](super::SkinPass): the render state of the host's frame (attachments, depth
/// convention, culling, multiview, pipeline cache), its frames in flight, and vkskin's drawing
/// options. Start from [`PassOptions::default`] (today's vkskin: one sRGB colour target, a
/// `D32_SFLOAT` depth target tested `LESS` against a 1.0 clear, two frames in flight) and set
/// what your frame differs in:
///
/// ```no_run
/// # use ash::vk;
/// let options = vkskin::gpu::PassOptions {
///     color_formats: vec![vk::Format::B8G8R8A8_SRGB, vk::Format::R32_UINT],
///     depth_format: vk::Format::D24_UNORM_S8_UINT,
///     stencil_format: vk::Format::D24_UNORM_S8_UINT,
///     depth: vkskin::gpu::DepthConvention::ReverseZ,
///     ..Default::default()
/// };
/// ```
///
/// The struct is deliberately *not* `#[non_exhaustive]`: that would forbid the
/// `..Default::default()` form outside vkskin, the way hosts write options. A new field comes
/// with a default that keeps today's behaviour.
#[derive(Clone, Debug)]
pub struct PassOptions {
    /// One format per colour attachment of the host's rendering scope, in order (sRGB
    /// recommended for attachment 0: the shaders write linear light). The pass draws into
    /// attachment 0 only: every other attachment's colour write mask is 0, so it keeps what the
    /// host drew. At least one.
    pub color_formats: Vec<vk::Format>,
    /// The depth attachment's format (`UNDEFINED`: the scope has none, and nothing is
    /// depth-tested). A depth-stencil format (`D24_UNORM_S8_UINT`, `D32_SFLOAT_S8_UINT`) goes
    /// here *and* in `stencil_format` when the scope has the stencil aspect attached too.
    pub depth_format: vk::Format,
    /// The stencil attachment's format, `UNDEFINED` (the default) when the scope has none. The
    /// pass never tests or writes stencil; the pipelines must only name the format, or every
    /// draw in a scope with a stencil attachment is invalid
    /// (`VUID-vkCmdDrawIndexed-pStencilAttachment-06182`).
    pub stencil_format: vk::Format,
    /// How depth is compared and cleared: [`DepthConvention::Standard`] (`LESS`, clear 1.0) or
    /// [`DepthConvention::ReverseZ`] (`GREATER`, clear 0.0). [`Camera`] follows it.
    pub depth: DepthConvention,
    /// `None` (the default): vkskin's rule, back faces culled for a closed, consistently wound
    /// mesh and none for any other. `Some(mode)`: that cull mode for every triangle the pass
    /// draws (counter-clockwise triangles are front faces).
    pub cull: Option<vk::CullModeFlags>,
    /// `VkPipelineRenderingCreateInfo::viewMask` for multiview rendering (the device's
    /// `multiview` feature must be on); 0, the default, for none. Every view sees the same
    /// `clip_from_world`.
    pub view_mask: u32,
    /// The host's `VkPipelineCache`, used for every pipeline the pass makes (null: none). The
    /// host keeps it alive while the pass is built and while [`SkinPass::upload_blend`](super::SkinPass::upload_blend) runs
    /// (the blended pipelines are made then), and does not use it from another thread then.
    pub pipeline_cache: vk::PipelineCache,
    /// The attachments' sample count.
    pub samples: vk::SampleCountFlags,
    /// How many frame slots (palettes) to keep: the caller's frames in flight (1 to 64).
    pub frames_in_flight: usize,
    /// `None`: geometry-shader normals where the device has geometry shaders, else derivatives.
    pub normals: Option<NormalMode>,
    /// Clay or joint colours (a push constant; [`SkinPass::set_color_mode`](super::SkinPass::set_color_mode) changes it later).
    pub color: ColorMode,
    /// Who moves the vertices.
    pub skinning: Skinning,
    /// The fragment stage: vkskin's clay lighting (the default), the host's own fragment
    /// shader, or depth only. The crowd pass always shades clay (it takes only `DepthOnly`'s
    /// "no colour writes").
    pub shading: Shading,
    /// Shadows from the key light (`false` by default): the clay pipelines read a shadow map
    /// at set 2 (`shaders/shadow.glsl`; layout: [`SkinPass::shadow_set_layout`](super::SkinPass::shadow_set_layout)),
    /// which the host binds before the draws, and the pass makes the depth-only pipelines that
    /// draw the map ([`SkinPass::record_depth`](super::SkinPass::record_depth)). Off, every
    /// pipeline is exactly what it was before shadows existed.
    pub shadows: bool,
    /// Motion vectors (`gpu::motion`): colour attachment 1 (`R16G16_SFLOAT`, or
    /// `R32G32_SFLOAT` for exact values) receives each pixel's screen-space velocity in pixels,
    /// now minus the frame before (x right, y down), from the figure and from the world-space
    /// draws (the ground: camera motion only). Each frame slot then also keeps a copy of the
    /// previous frame's palette (set 3), and the host calls
    /// [`SkinPass::write_motion_view`](super::SkinPass::write_motion_view) each frame after
    /// `write_palette`. GPU skinning and vkskin's clay shading only. Default `false`: one
    /// attachment written, as before.
    pub motion_vectors: bool,
}

impl Default for PassOptions {
    /// One `R8G8B8A8_SRGB` colour and one `D32_SFLOAT` depth attachment, one sample, standard
    /// depth, the closed-mesh culling rule, no multiview, no cache, two frames in flight,
    /// automatic normals, clay, GPU skinning.
    fn default() -> Self {
        PassOptions {
            color_formats: vec![vk::Format::R8G8B8A8_SRGB],
            depth_format: vk::Format::D32_SFLOAT,
            stencil_format: vk::Format::UNDEFINED,
            depth: DepthConvention::Standard,
            cull: None,
            view_mask: 0,
            pipeline_cache: vk::PipelineCache::null(),
            samples: vk::SampleCountFlags::TYPE_1,
            frames_in_flight: 2,
            normals: None,
            color: ColorMode::Clay,
            skinning: Skinning::Gpu,
            shading: Shading::Clay,
            shadows: false,
            motion_vectors: false,
        }
    }
}

/// How the host's frame compares and clears depth. The pass's pipelines use the compare op;
/// the host clears its depth attachment to [`DepthConvention::clear_depth`]; a view-projection
/// made by [`Camera`] follows it ([`Camera::clip_from_world_for`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum DepthConvention {
    /// Near is 0, far is 1: `LESS`, cleared to 1.0 (vkskin's own harnesses).
    #[default]
    Standard,
    /// Reverse-Z, near is 1, far is 0: `GREATER`, cleared to 0.0. With a floating-point depth
    /// buffer it spreads precision evenly over distance (floats are densest near 0, where the
    /// far distances land).
    ReverseZ,
}

impl DepthConvention {
    /// The depth test's compare op.
    pub fn compare_op(self) -> vk::CompareOp {
        match self {
            DepthConvention::Standard => vk::CompareOp::LESS,
            DepthConvention::ReverseZ => vk::CompareOp::GREATER,
        }
    }

    /// The value the host clears its depth attachment to.
    pub fn clear_depth(self) -> f32 {
        match self {
            DepthConvention::Standard => 1.0,
            DepthConvention::ReverseZ => 0.0,
        }
    }

    /// `clip_from_world` (made for 0..1 depth, near at 0) turned to this convention: for
    /// reverse-Z, z' = w − z, which puts near at 1 and far at 0 and leaves x, y and w (so the
    /// picture) exactly as they were.
    pub fn convert(self, clip_from_world: Mat4) -> Mat4 {
        match self {
            DepthConvention::Standard => clip_from_world,
            DepthConvention::ReverseZ => {
                let flip = Mat4::from_cols(
                    glam::Vec4::X,
                    glam::Vec4::Y,
                    glam::Vec4::new(0.0, 0.0, -1.0, 0.0),
                    glam::Vec4::new(0.0, 0.0, 1.0, 1.0),
                );
                flip * clip_from_world
            }
        }
    }
}

/// The view the pass draws with: what [`SkinPass::record_view`](super::SkinPass::record_view) takes instead of a
/// [`Camera`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// clip_from_world = clip_from_view × view_from_world, in the host's depth convention
    /// and Vulkan's y-down clip space.
    pub clip_from_world: Mat4,
    /// The world's up axis (unit): the clay shading's sky-to-ground hemisphere light.
    pub up: Vec3,
}

/// The lights of vkskin's clay shading (`shaders/lit.frag`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lighting {
    /// Unit direction towards the key light, world space.
    pub key: Vec3,
    /// The key light's strength (0.9 in vkskin's harnesses).
    pub key_strength: f32,
    /// Unit direction towards the fill light, world space.
    pub fill: Vec3,
    /// The fill light's strength (0.25).
    pub fill_strength: f32,
    /// Light from everywhere (0.12).
    pub ambient: f32,
}

impl Camera {
    /// The camera's view for [`SkinPass::record_view`](super::SkinPass::record_view), its projection turned to `depth`.
    pub fn view_for(&self, depth: DepthConvention) -> View {
        View {
            clip_from_world: self.clip_from_world_for(depth),
            up: self.up,
        }
    }

    /// [`Camera::clip_from_world`] in the depth convention `depth`.
    pub fn clip_from_world_for(&self, depth: DepthConvention) -> Mat4 {
        depth.convert(self.clip_from_world())
    }

    /// The camera's key and fill lights with vkskin's strengths.
    pub fn lighting(&self) -> Lighting {
        Lighting {
            key: self.key_light,
            key_strength: 0.9,
            fill: self.fill_light,
            fill_strength: 0.25,
            ambient: 0.12,
        }
    }
}

/// Refuses a render state the device cannot draw with, before anything is made: a colour
/// format it cannot render to, a depth or stencil format it cannot use as such, depth and
/// stencil formats that differ (dynamic rendering draws both aspects from one image), no
/// colour attachment, or a frame-slot count outside 1..=64.
pub(crate) fn check_render_state(
    host: &PassDevice,
    options: &PassOptions,
    device: &str,
) -> Result<()> {
    let unsupported = |format: vk::Format, usage: &'static str| Error::UnsupportedFormat {
        device: device.to_owned(),
        format: format!("{format:?}"),
        usage,
    };
    let features = |format: vk::Format| {
        // SAFETY: a query on the host's physical device.
        unsafe {
            host.instance
                .get_physical_device_format_properties(host.physical_device, format)
        }
        .optimal_tiling_features
    };
    if options.color_formats.is_empty() {
        return Err(Error::Usage(
            "PassOptions::color_formats is empty: the pass draws into colour attachment 0".into(),
        ));
    }
    if !(1..=64).contains(&options.frames_in_flight) {
        return Err(Error::Usage(format!(
            "{} frames in flight: the pass keeps 1 to 64 frame slots",
            options.frames_in_flight
        )));
    }
    if options.color_formats.len() > 1 && !host.features.independent_blend {
        return Err(Error::MissingFeature {
            device: device.to_owned(),
            feature: "independentBlend",
            advice: "enable it on the device (it leaves the other colour attachments unwritten) \
                     or give the pass one colour format",
        });
    }
    for &f in &options.color_formats {
        if f == vk::Format::UNDEFINED
            || !features(f).contains(vk::FormatFeatureFlags::COLOR_ATTACHMENT)
        {
            return Err(unsupported(f, "a colour attachment"));
        }
    }
    let aspects = |f: vk::Format| match f {
        vk::Format::D16_UNORM | vk::Format::X8_D24_UNORM_PACK32 | vk::Format::D32_SFLOAT => {
            (true, false)
        }
        vk::Format::S8_UINT => (false, true),
        vk::Format::D16_UNORM_S8_UINT
        | vk::Format::D24_UNORM_S8_UINT
        | vk::Format::D32_SFLOAT_S8_UINT => (true, true),
        _ => (false, false),
    };
    let usable =
        |f: vk::Format| features(f).contains(vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT);
    let (depth, stencil) = (options.depth_format, options.stencil_format);
    if depth != vk::Format::UNDEFINED && !(aspects(depth).0 && usable(depth)) {
        return Err(unsupported(depth, "a depth attachment"));
    }
    if stencil != vk::Format::UNDEFINED && !(aspects(stencil).1 && usable(stencil)) {
        return Err(unsupported(stencil, "a stencil attachment"));
    }
    super::motion::check_motion_state(options)?;
    if depth != vk::Format::UNDEFINED && stencil != vk::Format::UNDEFINED && depth != stencil {
        return Err(Error::Usage(format!(
            "depth format {depth:?} and stencil format {stencil:?} differ: with both, they are \
             one depth-stencil image's format"
        )));
    }
    Ok(())
}
