//! Shadows from the key light: a depth-only picture of the figure seen from the light (the
//! shadow map), drawn before the frame's own rendering, then read by lit.frag's `shadows`
//! variants (`shaders/shadow.glsl`) to dim the key light wherever something nearer to the light
//! stands in the way.
//!
//! Owns, per frame slot: a `D32_SFLOAT` `VkImage` and its `VkImageView` (the map), a small
//! host-visible uniform buffer (the light's matrix, [`ShadowLight`]) and the set-2
//! `VkDescriptorSet` that points at both; with the compute rasterizer
//! ([`ShadowRaster::Compute`], made on first use), also a device-local storage buffer of the
//! map's depth bits (`size² × 4` bytes more per slot) and its set; and once: the comparison
//! `VkSampler` and the `VkDescriptorPool`s. The map is `TRANSFER_DST` (the compute rasterizer's
//! copy) and `TRANSFER_SRC` (`Renderer::read_shadow_map`) on every path, which a GPU may pay
//! for in depth compression; a host that keeps its own maps chooses its own usage. The set-2 *layout* is the skinning pass's (every pass pipeline is made
//! with it: `shadow_set_layout`); the depth-only pipelines are the pass's too
//! ([`super::SkinPass::record_depth`]), so an engine that keeps its own shadow maps draws them
//! with the pass and binds its own set 2.
//!
//! # One frame
//!
//! 1. [`fit_light`]: an orthographic projection along the key light that just holds the
//!    figure's box and its shadow on the ground (pure glam), written into the slot's
//!    [`ShadowLight`] (`ShadowMaps::write_light`).
//! 2. `ShadowMaps::begin`: the barrier into a depth attachment, and a rendering scope of its
//!    own (depth only, cleared to 1.0).
//! 3. The pass's depth-only draws of the figure: on the vertex path they skin again, in the same
//!    skin.vert / blend.vert with no fragment stage.
//! 4. `ShadowMaps::end`: the end of that scope, and the barrier from the depth writes to the
//!    main scope's fragment shader reads.
//!
//! With [`ShadowRaster::Compute`] (the compute path), 2 to 4 are `ShadowMaps::begin_raster`
//! (the storage buffer cleared to 1.0), [`super::SkinPass::record_shadow_raster`] (the
//! dispatches over the skin cache) and `ShadowMaps::end_raster` (the buffer copied into the
//! map, and the same barrier to the fragment shader's reads): no rendering scope.
//!
//! # Why one map per frame slot
//!
//! Frame N+1 draws its map while frame N (the other slot) may still be shading with its own:
//! with one map, frame N+1's depth writes would have to wait for frame N's fragment reads (a
//! write-after-read hazard, and a barrier that serialises the two frames). A map per slot costs
//! `size² × 4` bytes each (16 MiB at 2048) and leaves the frames free to overlap; a slot's map
//! is rewritten only after its fence, like its palette.

use ash::vk;
use glam::{Mat4, Vec3, Vec4};
use gpu_allocator::vulkan::Allocator;
use gpu_allocator::MemoryLocation;

use super::buffer::Buffer;
use super::camera::Ground;
use super::context::Context;
use super::pipeline::{Attachments, Shading};
use super::target::Image;
use super::{MustDestroy, Plain, Result, VkResultExt};

/// The map's format: 32-bit float depth, the one depth format that needs no conversion to
/// compare against the shader's float depth (checked by [`shadow_support`]).
pub const SHADOW_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// The side of the map before it was fitted to the picture, in texels: the largest
/// [`shadow_map_size`] chooses, and what `vkskin bench --shadow-map 2048` measures.
pub const DEFAULT_SHADOW_SIZE: u32 = 2048;
/// The smallest side [`shadow_map_size`] chooses: below it a small picture's shadow edge would
/// show the map's texels (PCF softens about two texels, not more).
pub const MIN_SHADOW_SIZE: u32 = 512;
/// The sides `Renderer::set_shadow_map_size` (and `--shadow-map`) take: 64 to 4096, the
/// largest 2D image every Vulkan device makes (`maxImageDimension2D` ≥ 4096).
pub const SHADOW_SIZES: std::ops::RangeInclusive<u32> = 64..=4096;

/// The map's side for a picture of `width × height` pixels: about one texel per pixel where
/// the figure stands, rounded up to a power of two, from [`MIN_SHADOW_SIZE`] to
/// [`DEFAULT_SHADOW_SIZE`].
///
/// Why from the picture: the map is fitted to the figure and to its shadow on the ground
/// ([`fit_light`]), which is about twice what the picture's shorter side spans when the camera
/// frames the figure (the shadow falls beside it, and the light sees the figure's box from the
/// side). Texels much smaller than the picture's pixels are drawn and never seen: PCF averages
/// them away. And on lavapipe, where the map is CPU work, its size is most of what shadows
/// cost: a 2048² map is 16 MiB to clear and store per frame, half the 32 MiB last-level cache
/// of the machine BENCHMARKS.md measured on, and 2048 against 1024 doubled the frame time of
/// shadows at 640×360 (BENCHMARKS.md, issue 18). 1280×720 keeps 2048; 640×360 gets 1024,
/// 320×180 512.
pub fn shadow_map_size(width: u32, height: u32) -> u32 {
    let shorter = width.min(height).max(1);
    shorter
        .saturating_mul(2)
        .checked_next_power_of_two()
        .unwrap_or(DEFAULT_SHADOW_SIZE)
        .clamp(MIN_SHADOW_SIZE, DEFAULT_SHADOW_SIZE)
}

/// The rasterizer's depth bias in the map's draws: a slope factor (times the triangle's
/// largest depth slope per texel) and a constant (in units of the format's smallest step).
/// With the shader's normal offset and slope bias ([`NORMAL_OFFSET_TEXELS`],
/// [`SLOPE_BIAS_TEXELS`]) the lit ground shows no acne at the key light's angle, and the feet
/// keep their contact shadow (no visible gap: the biases are a texel or two, millimetres).
pub const BIAS_SLOPE: f32 = 1.5;
/// See [`BIAS_SLOPE`].
pub const BIAS_CONSTANT: f32 = 4.0;
/// How far a receiver moves out along its normal before the lookup, in map texels (grows with
/// the angle to the light: `shadow.glsl` multiplies it by sin θ).
pub const NORMAL_OFFSET_TEXELS: f32 = 1.5;
/// The receiver's slope bias, in depth units of one texel (times tan θ, capped).
pub const SLOPE_BIAS_TEXELS: f32 = 1.0;

/// `shaders/shadow.glsl`'s `ShadowLight` (set 2, binding 1, std140), 96 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowLight {
    /// The key light's orthographic view-projection, Vulkan clip space; column-major.
    pub light_from_world: [f32; 16],
    /// xyz: unit direction towards the key light; w: 0.
    pub light_dir: [f32; 4],
    /// x: a texel in uv; y: a texel in world units; z: [`NORMAL_OFFSET_TEXELS`]; w: the slope
    /// bias in depth units ([`SLOPE_BIAS_TEXELS`] texels).
    pub sizes: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<ShadowLight>() == 96);
// SAFETY: repr(C), only f32 fields, 96 bytes with no implicit padding (asserted above).
unsafe impl Plain for ShadowLight {}

/// The set-2 layout: binding 0 the map through its comparison sampler, binding 1 the light's
/// uniform block, both read by the fragment stage.
pub(crate) fn shadow_set_layout(device: &ash::Device) -> Result<vk::DescriptorSetLayout> {
    let bindings = [
        vk::DescriptorSetLayoutBinding::default()
            .binding(0)
            .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::FRAGMENT),
        vk::DescriptorSetLayoutBinding::default()
            .binding(1)
            .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::FRAGMENT),
    ];
    let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings);
    // SAFETY: a valid create-info.
    unsafe { device.create_descriptor_set_layout(&info, None) }.vk("vkCreateDescriptorSetLayout")
}

/// The render state of the map's draws: no colour, [`SHADOW_FORMAT`] depth, one sample,
/// standard depth (`LESS` against a 1.0 clear, whatever the host's main convention), no
/// fragment stage.
pub(crate) fn depth_attachments(cache: vk::PipelineCache) -> Attachments {
    Attachments {
        colors: Vec::new(),
        depth: SHADOW_FORMAT,
        stencil: vk::Format::UNDEFINED,
        samples: vk::SampleCountFlags::TYPE_1,
        depth_compare: vk::CompareOp::LESS,
        cull: Some(vk::CullModeFlags::NONE),
        view_mask: 0,
        cache,
        shading: Shading::DepthOnly,
        shadows: false,
        motion: false,
    }
}

/// Whether the device can draw and sample a [`SHADOW_FORMAT`] map: `Ok(linear)` (whether the
/// comparison sampler may filter linearly, a free 2×2 PCF per tap), or the sentence saying why
/// not.
pub fn shadow_support(
    instance: &ash::Instance,
    physical_device: vk::PhysicalDevice,
) -> std::result::Result<bool, String> {
    // SAFETY: a query on a valid physical device.
    let props =
        unsafe { instance.get_physical_device_format_properties(physical_device, SHADOW_FORMAT) };
    let f = props.optimal_tiling_features;
    let needed =
        vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT | vk::FormatFeatureFlags::SAMPLED_IMAGE;
    if !f.contains(needed) {
        return Err(format!(
            "{SHADOW_FORMAT:?} is not both a depth attachment and a sampled image on this device"
        ));
    }
    Ok(f.contains(vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR))
}

/// The faces to cull in the map's draws of a mesh seen through `light_from_world` (the
/// pipelines of `Raster::ShadowCulled`): for a closed, consistently wound
/// mesh (`closed`), the faces turned away from the light; for any other, none.
///
/// Why culling changes no depth: along any ray from the light, the first surface a closed
/// mesh meets is where the ray enters it, a face turned towards the light; the map keeps the
/// nearest depth, so the faces turned away never win, and drawing them only spends the
/// rasterizer's time (half the triangles). An open mesh may show the light its inside: it
/// draws both.
///
/// Which of Vulkan's faces those are depends on the matrix: Vulkan tells front from back by the
/// winding in the framebuffer, and a projection that mirrors the picture (the sign of its
/// determinant) mirrors the winding. The camera's projection flips y (camera.rs), so a face
/// wound counter-clockwise seen from outside arrives COUNTER_CLOCKWISE, the pipelines' front
/// face (pipeline.rs), and its turned-away faces are `BACK`. [`fit_light`]'s does not flip
/// (its map's rows follow clip space's y, and shadow.glsl reads it the same way), which mirrors
/// the winding: the faces towards the light arrive clockwise, and the ones to cull are `FRONT`.
/// A host's light matrix may be either, hence the test rather than a constant. A matrix that
/// flattens space (determinant 0, or not finite) culls nothing.
pub fn light_cull(light_from_world: Mat4, closed: bool) -> vk::CullModeFlags {
    let det = light_from_world.determinant();
    if !closed || !det.is_finite() || det == 0.0 {
        vk::CullModeFlags::NONE
    } else if det < 0.0 {
        vk::CullModeFlags::FRONT
    } else {
        vk::CullModeFlags::BACK
    }
}

/// The key light's view-projection for a map of `size` texels: an orthographic box along
/// `key` (the unit direction towards the light) that holds the casters' box `casters` and,
/// with a `ground`, where their shadow falls on it (the box's corners carried down the light's
/// rays onto the plane), with a texel to spare at each side. Square texels: the box is as wide
/// as it is tall. Returns the matrix and one texel's size in world units.
///
/// Fitted to the figure rather than to the whole ground: the map's texels go where shadows
/// can fall; the rest of the ground lies outside the map and is lit (`shadow.glsl`).
pub fn fit_light(
    key: Vec3,
    casters: (Vec3, Vec3),
    ground: Option<&Ground>,
    size: u32,
) -> (Mat4, f32) {
    let l = key.try_normalize().unwrap_or(Vec3::Y);
    let (lo, hi) = (casters.0.min(casters.1), casters.0.max(casters.1));
    let corners = (0..8).map(|i| {
        Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    });
    let mut points: Vec<Vec3> = corners.clone().collect();
    if let Some(g) = ground {
        // A point c drops along -l to the plane dot(p, up) = height: p = c - l t with
        // t = (dot(c, up) - height) / dot(l, up). A light at the horizon (or below it) throws
        // shadows to infinity: those are left out rather than stretching the map.
        let towards = l.dot(g.up);
        if towards > 0.05 {
            points.extend(corners.map(|c| c - l * ((c.dot(g.up) - g.height) / towards)));
        }
    }
    let center = points.iter().fold(Vec3::ZERO, |a, p| a + *p) / points.len() as f32;
    let helper = if l.dot(Vec3::Y).abs() < 0.99 {
        Vec3::Y
    } else {
        Vec3::X
    };
    // light view: the eye on the light's side, looking down -l; a point's view z is negative
    // in front of it.
    let view = Mat4::look_at_rh(center + l, center, helper);
    let (mut vmin, mut vmax) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in &points {
        let v = view.transform_point3(*p);
        vmin = vmin.min(v);
        vmax = vmax.max(v);
    }
    let half = ((vmax.x - vmin.x).max(vmax.y - vmin.y) * 0.5).max(1e-4);
    // A texel and a half of margin, so the PCF kernel at the edge still reads the map.
    let half = half * (1.0 + 3.0 / size.max(16) as f32);
    let mid = (vmin + vmax) * 0.5;
    let depth_pad = (vmax.z - vmin.z).max(1e-3) * 0.02;
    let proj = Mat4::orthographic_rh(
        mid.x - half,
        mid.x + half,
        mid.y - half,
        mid.y + half,
        -vmax.z - depth_pad,
        -vmin.z + depth_pad,
    );
    (proj * view, 2.0 * half / size as f32)
}

/// The [`ShadowLight`] block for a map of `size` texels with the light fit
/// `light_from_world` whose texels are `texel` world units wide.
fn light_block(light_from_world: Mat4, key: Vec3, texel: f32, size: u32) -> ShadowLight {
    // The depth of one texel's step in the map's 0..1 depth: the orthographic z row's scale.
    let depth_per_world = light_from_world.row(2).truncate().length();
    ShadowLight {
        light_from_world: light_from_world.to_cols_array(),
        light_dir: key
            .try_normalize()
            .unwrap_or(Vec3::Y)
            .extend(0.0)
            .to_array(),
        sizes: Vec4::new(
            1.0 / size as f32,
            texel,
            NORMAL_OFFSET_TEXELS,
            SLOPE_BIAS_TEXELS * texel * depth_per_world,
        )
        .to_array(),
    }
}

/// Which rasterizer draws the figure's shadow map (`--shadow-raster`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ShadowRaster {
    /// The depth-only draw in a rendering scope of its own ([`super::SkinPass::record_depth`]):
    /// the plain way, on every path.
    #[default]
    Hardware,
    /// The compute path only: `shaders/shadow_raster.comp` writes the same depths from the skin
    /// cache into a storage buffer, copied into the map
    /// ([`super::SkinPass::record_shadow_raster`]); no rendering scope, no triangle setup.
    Compute,
}

impl std::str::FromStr for ShadowRaster {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<ShadowRaster, String> {
        match s {
            "hardware" => Ok(ShadowRaster::Hardware),
            "compute" => Ok(ShadowRaster::Compute),
            _ => Err(format!("expected hardware or compute, found \"{s}\"")),
        }
    }
}

/// The bits of a 1.0 depth: what the compute rasterizer's buffer is cleared to (the depth-only
/// scope's clear value).
const CLEAR_BITS: u32 = 0x3F80_0000;
const _: () = assert!(f32::from_bits(CLEAR_BITS) == 1.0);

/// One frame slot's map, light block and set; with the compute rasterizer, also the map's
/// depth bits as a storage buffer and the set that points at it (made on first use).
struct Slot {
    map: Image,
    light: Buffer,
    set: vk::DescriptorSet,
    raster: Option<(Buffer, vk::DescriptorSet)>,
    /// Whether a frame recorded this map since it was made (`read` has nothing to read before).
    drawn: bool,
}

/// The shadow maps of vkskin's harness, one per frame slot. Build with [`ShadowMaps::new`],
/// end with [`ShadowMaps::destroy`].
pub(crate) struct ShadowMaps {
    size: u32,
    /// Whether the sampler filters its comparisons (for a remake at another size).
    linear: bool,
    sampler: vk::Sampler,
    pool: vk::DescriptorPool,
    /// The compute rasterizer's sets, one per slot (null until first used).
    raster_pool: vk::DescriptorPool,
    slots: Vec<Slot>,
    guard: MustDestroy,
}

impl ShadowMaps {
    /// Sampler → descriptor pool → per slot: map, light buffer, set (through `layout`, the
    /// pass's set-2 layout). `linear`: the sampler filters its comparisons (see
    /// [`shadow_support`]).
    pub(crate) fn new(
        ctx: &mut Context,
        layout: vk::DescriptorSetLayout,
        frames: usize,
        size: u32,
        linear: bool,
    ) -> Result<ShadowMaps> {
        let filter = if linear {
            vk::Filter::LINEAR
        } else {
            vk::Filter::NEAREST
        };
        // A comparison sampler: the texture lookup returns the fraction of the (up to
        // four, with LINEAR) nearest texels whose stored depth passes `ref <= stored`, not the
        // depth itself. Clamped at the edges; the shader treats outside the map as lit.
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(filter)
            .min_filter(filter)
            .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .compare_enable(true)
            .compare_op(vk::CompareOp::LESS_OR_EQUAL)
            .max_lod(0.0);
        let device = ctx.device.clone();
        // SAFETY: a valid create-info.
        let sampler = unsafe { device.create_sampler(&info, None) }.vk("vkCreateSampler")?;
        let mut maps = ShadowMaps {
            size,
            linear,
            sampler,
            pool: vk::DescriptorPool::null(),
            raster_pool: vk::DescriptorPool::null(),
            slots: Vec::new(),
            guard: MustDestroy::new("ShadowMaps"),
        };
        match maps.create_slots(ctx, layout, frames) {
            Ok(()) => Ok(maps),
            Err(e) => {
                maps.destroy(&device, &mut ctx.allocator);
                Err(e)
            }
        }
    }

    fn create_slots(
        &mut self,
        ctx: &mut Context,
        layout: vk::DescriptorSetLayout,
        frames: usize,
    ) -> Result<()> {
        let n = frames as u32;
        let sizes = [
            vk::DescriptorPoolSize::default()
                .ty(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
                .descriptor_count(n),
            vk::DescriptorPoolSize::default()
                .ty(vk::DescriptorType::UNIFORM_BUFFER)
                .descriptor_count(n),
        ];
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(n)
            .pool_sizes(&sizes);
        // SAFETY: a valid create-info.
        self.pool = unsafe { ctx.device.create_descriptor_pool(&info, None) }
            .vk("vkCreateDescriptorPool")?;
        let extent = vk::Extent2D {
            width: self.size,
            height: self.size,
        };
        for i in 0..frames {
            let map = Image::new(
                ctx,
                &format!("shadow map {i}"),
                extent,
                SHADOW_FORMAT,
                vk::SampleCountFlags::TYPE_1,
                // TRANSFER_DST: the compute rasterizer's depths are copied in.
                // TRANSFER_SRC: Renderer::read_shadow_map.
                vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT
                    | vk::ImageUsageFlags::SAMPLED
                    | vk::ImageUsageFlags::TRANSFER_DST
                    | vk::ImageUsageFlags::TRANSFER_SRC,
                vk::ImageAspectFlags::DEPTH,
            )?;
            // The light block changes every frame (the key light moves with the camera):
            // host-visible, written after the slot's fence like the palette.
            let light = Buffer::new(
                &ctx.device,
                &mut ctx.allocator,
                &format!("shadow light {i}"),
                std::mem::size_of::<ShadowLight>() as u64,
                vk::BufferUsageFlags::UNIFORM_BUFFER,
                MemoryLocation::CpuToGpu,
            );
            let light = match light {
                Ok(b) => b,
                Err(e) => {
                    map.destroy(&ctx.device, &mut ctx.allocator);
                    return Err(e);
                }
            };
            let set = super::pass::allocate_set(&ctx.device, self.pool, layout);
            let set = match set {
                Ok(s) => s,
                Err(e) => {
                    light.destroy(&ctx.device, &mut ctx.allocator);
                    map.destroy(&ctx.device, &mut ctx.allocator);
                    return Err(e);
                }
            };
            let image_info = [vk::DescriptorImageInfo::default()
                .sampler(self.sampler)
                .image_view(map.view())
                .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)];
            let buffer_info = [vk::DescriptorBufferInfo::default()
                .buffer(light.buffer())
                .range(vk::WHOLE_SIZE)];
            let writes = [
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(0)
                    .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
                    .image_info(&image_info),
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(1)
                    .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                    .buffer_info(&buffer_info),
            ];
            // SAFETY: the set is new and not in use; the view, sampler and buffer outlive it.
            unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
            self.slots.push(Slot {
                map,
                light,
                set,
                raster: None,
                drawn: false,
            });
        }
        Ok(())
    }

    /// The map's side in texels.
    pub(crate) fn size(&self) -> u32 {
        self.size
    }

    /// Whether the sampler filters its comparisons linearly.
    pub(crate) fn linear(&self) -> bool {
        self.linear
    }

    /// Slot `slot`'s set 2, for the main scope's lit draws.
    pub(crate) fn set(&self, slot: usize) -> vk::DescriptorSet {
        self.slots[slot].set
    }

    /// Fits the light to `casters` (and `ground`) for `key`, writes slot `slot`'s light block,
    /// and returns the light's view-projection for the depth draws. The GPU must be done with
    /// the slot (its fence). Returns the bytes written too.
    pub(crate) fn write_light(
        &mut self,
        slot: usize,
        key: Vec3,
        casters: (Vec3, Vec3),
        ground: Option<&Ground>,
    ) -> Result<(Mat4, u64)> {
        let (light_from_world, texel) = fit_light(key, casters, ground, self.size);
        let block = light_block(light_from_world, key, texel, self.size);
        let written = self.slots[slot].light.write(std::slice::from_ref(&block))?;
        Ok((light_from_world, written))
    }

    /// Before the frame's main rendering: slot `slot`'s map into a depth attachment, and a
    /// rendering scope of its own, cleared to 1.0, with the map's viewport and scissor.
    pub(crate) fn begin(&mut self, device: &ash::Device, cmd: vk::CommandBuffer, slot: usize) {
        self.slots[slot].drawn = true;
        use vk::AccessFlags2 as A;
        use vk::PipelineStageFlags2 as S;
        let map = &self.slots[slot].map;
        // UNDEFINED: the last frame's depths are not needed (cleared below). Hazard by hazard:
        // - write-after-read: the last frame of this slot sampled the map in its fragment
        //   shader; its fence was waited for, and this execution dependency on the fragment
        //   stage keeps the order on the GPU too (no access to make visible for a read).
        // - write-after-write: that frame's own depth writes (early and late fragment tests).
        let barrier = [vk::ImageMemoryBarrier2::default()
            .src_stage_mask(S::FRAGMENT_SHADER | S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS)
            .src_access_mask(A::DEPTH_STENCIL_ATTACHMENT_WRITE)
            .dst_stage_mask(S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS)
            .dst_access_mask(A::DEPTH_STENCIL_ATTACHMENT_READ | A::DEPTH_STENCIL_ATTACHMENT_WRITE)
            .old_layout(vk::ImageLayout::UNDEFINED)
            .new_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
            .image(map.image())
            .subresource_range(depth_range())];
        let depth = vk::RenderingAttachmentInfo::default()
            .image_view(map.view())
            .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            // Kept: the main scope reads it.
            .store_op(vk::AttachmentStoreOp::STORE)
            .clear_value(vk::ClearValue {
                depth_stencil: vk::ClearDepthStencilValue {
                    depth: 1.0,
                    stencil: 0,
                },
            });
        let extent = vk::Extent2D {
            width: self.size,
            height: self.size,
        };
        let area = vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent,
        };
        let rendering = vk::RenderingInfo::default()
            .render_area(area)
            .layer_count(1)
            .depth_attachment(&depth);
        let viewport = vk::Viewport {
            x: 0.0,
            y: 0.0,
            width: self.size as f32,
            height: self.size as f32,
            min_depth: 0.0,
            max_depth: 1.0,
        };
        // SAFETY: cmd is recording outside any rendering scope; the map outlives the
        // submission (destroyed after idle).
        unsafe {
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&barrier),
            );
            device.cmd_begin_rendering(cmd, &rendering);
            device.cmd_set_viewport(cmd, 0, &[viewport]);
            device.cmd_set_scissor(cmd, 0, &[area]);
        }
    }

    /// Ends the map's scope, and makes its depths readable by the main scope's fragment shader.
    pub(crate) fn end(&self, device: &ash::Device, cmd: vk::CommandBuffer, slot: usize) {
        use vk::AccessFlags2 as A;
        use vk::PipelineStageFlags2 as S;
        // Read-after-write: the depth writes (and the store at the end of the scope, which
        // happens in the late fragment tests stage) before the fragment shader samples the map;
        // and the layout a sampled read needs.
        let barrier = [vk::ImageMemoryBarrier2::default()
            .src_stage_mask(S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS)
            .src_access_mask(A::DEPTH_STENCIL_ATTACHMENT_WRITE)
            .dst_stage_mask(S::FRAGMENT_SHADER)
            .dst_access_mask(A::SHADER_SAMPLED_READ)
            .old_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
            .new_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)
            .image(self.slots[slot].map.image())
            .subresource_range(depth_range())];
        // SAFETY: cmd is recording inside the map's scope (begin); the map outlives it.
        unsafe {
            device.cmd_end_rendering(cmd);
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&barrier),
            );
        }
    }

    /// The compute rasterizer's way in, instead of [`ShadowMaps::begin`] (outside any rendering
    /// scope): slot `slot`'s depth bits (a storage buffer of `size²` u32, made on first use
    /// with its set of `layout`, [`super::SkinPass::shadow_raster_set_layout`]) cleared to
    /// 1.0, ready for the dispatch. Returns the set for
    /// [`super::SkinPass::record_shadow_raster`]. The GPU must be done with the slot (its
    /// fence).
    pub(crate) fn begin_raster(
        &mut self,
        device: &ash::Device,
        allocator: &mut Allocator,
        cmd: vk::CommandBuffer,
        slot: usize,
        layout: vk::DescriptorSetLayout,
    ) -> Result<vk::DescriptorSet> {
        use vk::AccessFlags2 as A;
        use vk::PipelineStageFlags2 as S;
        if self.slots[slot].raster.is_none() {
            self.make_raster(device, allocator, slot, layout)?;
        }
        self.slots[slot].drawn = true;
        let Some((bits, set)) = &self.slots[slot].raster else {
            return Err(super::Error::Usage("the shadow raster's buffer".into()));
        };
        // Write-after-read: the last frame of this slot copied these bits into its map; its
        // fence was waited for, and this execution dependency keeps the order on the GPU too.
        // (vkCmdFillBuffer is a transfer command: ALL_TRANSFER covers it on every reading of
        // the spec's CLEAR and COPY stages.)
        let before = [vk::MemoryBarrier2::default()
            .src_stage_mask(S::COPY)
            .dst_stage_mask(S::ALL_TRANSFER)];
        // Read-after-write (and write-after-write): the dispatch's atomics read and write
        // what the fill wrote.
        let after = [vk::MemoryBarrier2::default()
            .src_stage_mask(S::ALL_TRANSFER)
            .src_access_mask(A::TRANSFER_WRITE)
            .dst_stage_mask(S::COMPUTE_SHADER)
            .dst_access_mask(A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE)];
        // SAFETY: cmd is recording outside rendering; the buffer outlives the submission.
        unsafe {
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().memory_barriers(&before),
            );
            device.cmd_fill_buffer(cmd, bits.buffer(), 0, vk::WHOLE_SIZE, CLEAR_BITS);
            device
                .cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().memory_barriers(&after));
        }
        Ok(*set)
    }

    /// The compute rasterizer's way out, instead of [`ShadowMaps::end`]: slot `slot`'s depth
    /// bits copied into its map, and the map made readable by the main scope's fragment
    /// shader.
    pub(crate) fn end_raster(&self, device: &ash::Device, cmd: vk::CommandBuffer, slot: usize) {
        use vk::AccessFlags2 as A;
        use vk::PipelineStageFlags2 as S;
        let s = &self.slots[slot];
        let Some((bits, _)) = &s.raster else {
            // begin_raster made it: never without.
            debug_assert!(false, "end_raster without begin_raster");
            return;
        };
        // Read-after-write: the copy reads what the dispatch's atomics wrote.
        let memory = [vk::MemoryBarrier2::default()
            .src_stage_mask(S::COMPUTE_SHADER)
            .src_access_mask(A::SHADER_STORAGE_WRITE)
            .dst_stage_mask(S::COPY)
            .dst_access_mask(A::TRANSFER_READ)];
        // Write-after-read on the map: the last frame of this slot sampled it in its fragment
        // shader (fence waited; an execution dependency keeps the order). UNDEFINED: the copy
        // replaces every texel.
        let into = layout_change(
            s.map.image(),
            [
                vk::ImageLayout::UNDEFINED,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            ],
            (S::FRAGMENT_SHADER, A::NONE),
            (S::COPY, A::TRANSFER_WRITE),
        );
        // Read-after-write: the fragment shader samples what the copy wrote, in the layout a
        // sampled read needs.
        let out = layout_change(
            s.map.image(),
            [
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            ],
            (S::COPY, A::TRANSFER_WRITE),
            (S::FRAGMENT_SHADER, A::SHADER_SAMPLED_READ),
        );
        // Tightly packed rows of `size` texels: the buffer's layout is the shader's.
        let region = depth_region(self.size);
        // SAFETY: cmd is recording outside rendering; the buffer and the map outlive it.
        unsafe {
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default()
                    .memory_barriers(&memory)
                    .image_memory_barriers(&into),
            );
            device.cmd_copy_buffer_to_image(
                cmd,
                bits.buffer(),
                s.map.image(),
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &region,
            );
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&out),
            );
        }
    }

    /// Slot `slot`'s map read back (row-major, `size²` depths), through a one-time command
    /// buffer from `pool` that waits for its own fence; `None` when no frame drew it since the
    /// maps were made (a new size, a resize). The frame that drew it must be finished; the map
    /// is left as that frame left it (`SHADER_READ_ONLY_OPTIMAL`).
    pub(crate) fn read(
        &self,
        ctx: &mut Context,
        pool: vk::CommandPool,
        slot: usize,
    ) -> Result<Option<Vec<f32>>> {
        if !self.slots[slot].drawn {
            return Ok(None);
        }
        use vk::AccessFlags2 as A;
        use vk::PipelineStageFlags2 as S;
        let map = &self.slots[slot].map;
        let texels = self.size as usize * self.size as usize;
        let out = Buffer::new(
            &ctx.device,
            &mut ctx.allocator,
            "shadow map read-back",
            texels as u64 * 4,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let device = &ctx.device;
        let layouts =
            |from, to, src: (S, A), dst: (S, A)| layout_change(map.image(), [from, to], src, dst);
        // Read-after-write: the map's last writer was the depth-only scope (depth writes) or
        // the compute rasterizer's copy; and write-after-read on the layout change against the
        // picture's lookups.
        let written = (
            S::LATE_FRAGMENT_TESTS | S::COPY | S::FRAGMENT_SHADER,
            A::DEPTH_STENCIL_ATTACHMENT_WRITE | A::TRANSFER_WRITE,
        );
        let copy = (S::COPY, A::TRANSFER_READ);
        let to_copy = layouts(
            vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            written,
            copy,
        );
        let back = layouts(
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            (S::COPY, A::NONE),
            (S::FRAGMENT_SHADER, A::SHADER_SAMPLED_READ),
        );
        let region = depth_region(self.size);
        let submitted = super::buffer::one_time_submit(device, ctx.queue, pool, |cmd| {
            // SAFETY: cmd is recording outside rendering; the map and the buffer outlive the
            // wait inside one_time_submit.
            unsafe {
                device.cmd_pipeline_barrier2(
                    cmd,
                    &vk::DependencyInfo::default().image_memory_barriers(&to_copy),
                );
                device.cmd_copy_image_to_buffer(
                    cmd,
                    map.image(),
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    out.buffer(),
                    &region,
                );
                device.cmd_pipeline_barrier2(
                    cmd,
                    &vk::DependencyInfo::default().image_memory_barriers(&back),
                );
            }
            super::buffer::barrier_to_host(device, cmd, out.buffer(), (S::COPY, A::TRANSFER_WRITE));
        });
        let depths = submitted.and_then(|()| {
            let bytes = out.mapped()?;
            Ok(bytes
                .chunks_exact(4)
                .take(texels)
                .map(|c| f32::from_ne_bytes([c[0], c[1], c[2], c[3]]))
                .collect())
        });
        out.destroy(&ctx.device, &mut ctx.allocator);
        depths.map(Some)
    }

    /// Slot `slot`'s depth bits and their set (the pool made on the first slot's first use).
    fn make_raster(
        &mut self,
        device: &ash::Device,
        allocator: &mut Allocator,
        slot: usize,
        layout: vk::DescriptorSetLayout,
    ) -> Result<()> {
        if self.raster_pool == vk::DescriptorPool::null() {
            let n = self.slots.len() as u32;
            let sizes = [vk::DescriptorPoolSize::default()
                .ty(vk::DescriptorType::STORAGE_BUFFER)
                .descriptor_count(n)];
            let info = vk::DescriptorPoolCreateInfo::default()
                .max_sets(n)
                .pool_sizes(&sizes);
            // SAFETY: a valid create-info.
            self.raster_pool = unsafe { device.create_descriptor_pool(&info, None) }
                .vk("vkCreateDescriptorPool")?;
        }
        let bytes = u64::from(self.size) * u64::from(self.size) * 4;
        let bits = Buffer::new(
            device,
            allocator,
            &format!("shadow raster {slot}"),
            bytes,
            vk::BufferUsageFlags::STORAGE_BUFFER
                | vk::BufferUsageFlags::TRANSFER_SRC
                | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?;
        let set = match super::pass::allocate_set(device, self.raster_pool, layout) {
            Ok(set) => set,
            Err(e) => {
                bits.destroy(device, allocator);
                return Err(e);
            }
        };
        // The set is new and not in use; the buffer outlives it.
        super::pass::point_set_at(device, set, &bits);
        self.slots[slot].raster = Some((bits, set));
        Ok(())
    }

    /// Destroys the slots, the pool (its sets with it) and the sampler. The GPU must be done
    /// with every frame that used them.
    pub(crate) fn destroy(self, device: &ash::Device, allocator: &mut Allocator) {
        let ShadowMaps {
            sampler,
            pool,
            raster_pool,
            slots,
            guard,
            ..
        } = self;
        guard.defuse();
        for s in slots.into_iter().rev() {
            if let Some((bits, _)) = s.raster {
                bits.destroy(device, allocator);
            }
            s.light.destroy(device, allocator);
            s.map.destroy(device, allocator);
        }
        // SAFETY: consumed; the caller waited for the GPU. Null handles are ignored.
        unsafe {
            device.destroy_descriptor_pool(raster_pool, None);
            device.destroy_descriptor_pool(pool, None);
            device.destroy_sampler(sampler, None);
        }
    }
}

/// One barrier that moves the map `image` from layout `[0]` to `[1]`, after `src` (stages,
/// accesses) and before `dst`.
fn layout_change(
    image: vk::Image,
    [from, to]: [vk::ImageLayout; 2],
    src: (vk::PipelineStageFlags2, vk::AccessFlags2),
    dst: (vk::PipelineStageFlags2, vk::AccessFlags2),
) -> [vk::ImageMemoryBarrier2<'static>; 1] {
    [vk::ImageMemoryBarrier2::default()
        .src_stage_mask(src.0)
        .src_access_mask(src.1)
        .dst_stage_mask(dst.0)
        .dst_access_mask(dst.1)
        .old_layout(from)
        .new_layout(to)
        .image(image)
        .subresource_range(depth_range())]
}

/// A whole `size × size` map's depth aspect, to or from a buffer of tightly packed rows.
fn depth_region(size: u32) -> [vk::BufferImageCopy; 1] {
    [vk::BufferImageCopy::default()
        .image_subresource(
            vk::ImageSubresourceLayers::default()
                .aspect_mask(vk::ImageAspectFlags::DEPTH)
                .layer_count(1),
        )
        .image_extent(vk::Extent3D {
            width: size,
            height: size,
            depth: 1,
        })]
}

fn depth_range() -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange::default()
        .aspect_mask(vk::ImageAspectFlags::DEPTH)
        .level_count(1)
        .layer_count(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key() -> Vec3 {
        Vec3::new(-0.6, 0.75, 0.3).normalize()
    }

    #[test]
    fn the_fit_holds_the_box_and_its_shadow_on_the_ground() {
        let (lo, hi) = (Vec3::new(-0.3, 0.0, -0.2), Vec3::new(0.3, 1.8, 0.2));
        let ground = Ground::under_box(lo, hi, Vec3::Y);
        let (m, texel) = fit_light(key(), (lo, hi), Some(&ground), 1024);
        let inside = |p: Vec3| {
            let c = m.project_point3(p);
            c.x.abs() <= 1.0 && c.y.abs() <= 1.0 && (0.0..=1.0).contains(&c.z)
        };
        for i in 0..8 {
            let c = Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            assert!(inside(c), "corner {c}");
            // Where its shadow lands on the ground.
            let t = c.y / key().y;
            assert!(inside(c - key() * t), "the shadow of {c}");
        }
        // The top of the head and its shadow on the ground share one texel column: the
        // projection is along the light.
        let top = Vec3::new(0.0, 1.8, 0.0);
        let shadow = top - key() * (1.8 / key().y);
        let (a, b) = (m.project_point3(top), m.project_point3(shadow));
        assert!((a.truncate() - b.truncate()).length() < 1e-4, "{a} {b}");
        assert!(a.z < b.z, "the head is nearer to the light than its shadow");
        assert!(texel > 0.0 && texel < 0.01, "a texel of {texel} m");
    }

    /// Vulkan's facing rule (the spec's "Basic Polygon Rasterization"): the signed area of
    /// the triangle's framebuffer corners, `a = -1/2 Σ x_i y_(i+1) - x_(i+1) y_i`, with
    /// framebuffer y = clip y (down the image); with `FrontFace::COUNTER_CLOCKWISE` a positive
    /// area is front-facing. Returns the face the rasterizer sees.
    fn facing(m: Mat4, corners: [Vec3; 3]) -> vk::CullModeFlags {
        let f: Vec<glam::Vec2> = corners
            .iter()
            .map(|c| m.project_point3(*c).truncate() * 0.5 + glam::Vec2::splat(0.5))
            .collect();
        let sum: f32 = (0..3)
            .map(|i| {
                let (p, q) = (f[i], f[(i + 1) % 3]);
                p.x * q.y - q.x * p.y
            })
            .sum();
        if -0.5 * sum > 0.0 {
            vk::CullModeFlags::FRONT
        } else {
            vk::CullModeFlags::BACK
        }
    }

    /// A triangle wound counter-clockwise seen from the side its normal `n` points to (an
    /// outside face of a mesh wound as OBJ meshes are).
    fn facing_towards(n: Vec3, at: Vec3) -> [Vec3; 3] {
        let n = n.normalize();
        let a = n.any_orthonormal_vector();
        let b = n.cross(a);
        [at, at + a * 0.1, at + b * 0.1]
    }

    #[test]
    fn the_map_keeps_the_faces_towards_the_light_and_culls_the_others() {
        let (lo, hi) = (Vec3::new(-0.3, 0.0, -0.2), Vec3::new(0.3, 1.8, 0.2));
        let ground = Ground::under_box(lo, hi, Vec3::Y);
        let at = Vec3::new(0.0, 1.0, 0.0);
        for l in [key(), Vec3::Y, Vec3::new(0.3, 0.2, -0.9).normalize()] {
            let (m, _) = fit_light(l, (lo, hi), Some(&ground), 1024);
            let cull = light_cull(m, true);
            let towards = facing(m, facing_towards(l, at));
            let away = facing(m, facing_towards(-l, at));
            assert_ne!(towards, away);
            assert_ne!(
                cull, towards,
                "light {l}: the face towards the light is culled"
            );
            assert_eq!(cull, away, "light {l}: the face turned away is drawn");
            assert_eq!(
                light_cull(m, false),
                vk::CullModeFlags::NONE,
                "open: both faces"
            );
        }
        // The rule agrees with the picture's: through the camera's projection (y flipped), a
        // face towards the eye is FRONT and BACK is culled, as pipeline.rs draws closed meshes.
        let eye = Vec3::new(0.0, 1.0, 4.0);
        let proj = {
            let mut p = Mat4::perspective_rh(0.8, 16.0 / 9.0, 0.1, 100.0);
            p.y_axis.y = -p.y_axis.y;
            p
        };
        let camera = proj * Mat4::look_at_rh(eye, at, Vec3::Y);
        assert_eq!(
            facing(camera, facing_towards(eye - at, at)),
            vk::CullModeFlags::FRONT
        );
        assert_eq!(light_cull(camera, true), vk::CullModeFlags::BACK);
        // A flipped light matrix (a host's) flips the answer with the winding.
        let (m, _) = fit_light(key(), (lo, hi), Some(&ground), 1024);
        let flipped = Mat4::from_scale(Vec3::new(1.0, -1.0, 1.0)) * m;
        assert_eq!(light_cull(flipped, true), vk::CullModeFlags::BACK);
        assert_eq!(
            facing(flipped, facing_towards(key(), at)),
            vk::CullModeFlags::FRONT
        );
        assert_eq!(light_cull(Mat4::ZERO, true), vk::CullModeFlags::NONE);
    }

    #[test]
    fn the_map_is_fitted_to_the_picture() {
        assert_eq!(shadow_map_size(1280, 720), 2048);
        assert_eq!(shadow_map_size(640, 360), 1024);
        assert_eq!(shadow_map_size(360, 640), 1024);
        assert_eq!(shadow_map_size(320, 180), 512);
        assert_eq!(shadow_map_size(16, 16), MIN_SHADOW_SIZE);
        assert_eq!(shadow_map_size(8192, 8192), DEFAULT_SHADOW_SIZE);
        assert_eq!(shadow_map_size(u32::MAX, u32::MAX), DEFAULT_SHADOW_SIZE);
        assert_eq!(shadow_map_size(0, 0), MIN_SHADOW_SIZE);
    }

    #[test]
    fn a_light_at_the_horizon_fits_the_box_alone() {
        let (lo, hi) = (Vec3::splat(-1.0), Vec3::ONE);
        let ground = Ground::under_box(lo, hi, Vec3::Y);
        let (with, _) = fit_light(Vec3::X, (lo, hi), Some(&ground), 512);
        let (without, _) = fit_light(Vec3::X, (lo, hi), None, 512);
        assert_eq!(with, without);
        assert!(with.is_finite());
    }
}
