//! The shaders, the layouts they are bound through, and the graphics pipelines.
//!
//! Owns: three `VkDescriptorSetLayout`s (set 0: the joint palette; set 1: the derivative-path
//! capture buffer; set 2: the key light's shadow map, `gpu::shadow`), one `VkPipelineLayout`
//! (the three sets + 128 bytes of push constants), and the
//! `VkPipeline`s: *skinned* (skin.vert → flat.geom → lit.frag), *static* (world positions in,
//! for the static benchmark, CPU skinning and the ground plane) and *capture* (the skinned
//! pipeline with its capture variants and the rasterizer off) and *bones* (skin.vert → bone.frag
//! as a line list drawn over everything: the skeleton overlay, skinned by the same joint
//! palette as the mesh). For the blended modes (linear and dual quaternion, made the first time
//! a mesh is uploaded for them: `Pipelines::ensure_blend`) the same four, with blend.vert and
//! the 28-byte [`crate::mesh::blend::BlendVertex`] as the vertex stage and its input.
//! With shadows ([`Attachments::shadows`]) the drawn pipelines take lit.frag's `shadows`
//! variant, and each vertex stage also gets a *depth* pipeline (the vertex stage alone, into the
//! shadow map's format, both faces, a slope-scaled depth bias). `VkShaderModule`s live only
//! while the pipelines are created.
//!
//! Pipelines use dynamic rendering (`VkPipelineRenderingCreateInfo` names the attachment
//! formats; there is no render pass object).

use std::io::Cursor;

use ash::vk;

use super::{Error, MustDestroy, Plain, Result, VkResultExt};
use crate::mesh::blend::BlendMode;

/// How facet normals are made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormalMode {
    /// `shaders/flat.geom`: normalize(cross(w1 - w0, w2 - w0)) per triangle. Needs
    /// `geometryShader`.
    Geometry,
    /// `lit.frag`'s `derivatives` variant: the normal from dFdx/dFdy of the world position,
    /// per pixel; for devices without geometry shaders (MoltenVK, some mobile GPUs).
    Derivatives,
}

/// How the figure is coloured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ColorMode {
    /// One clay colour: the shape, lit.
    #[default]
    Clay,
    /// Each vertex tinted by its joint's hue (`--color joints`): shows the binding.
    Joints,
}

/// The push constants of `shaders/common.glsl` (`Push`), 128 bytes: the minimum
/// `maxPushConstantsSize` every device offers.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct PushConstants {
    /// The camera, projection × view (Vulkan clip space: y down, z 0..1); column-major.
    pub clip_from_world: [f32; 16],
    /// xyz: unit direction towards the key light (world); w: its strength.
    pub key_light: [f32; 4],
    /// xyz: unit direction towards the fill light (world); w: its strength.
    pub fill_light: [f32; 4],
    /// xyz: the world's up axis; w: the ground checker's cell size.
    pub up_cell: [f32; 4],
    /// Light that reaches every facet, so shadowed sides still read.
    pub ambient: f32,
    /// `COLOR_CLAY` or `COLOR_JOINTS` of `shaders/common.glsl` ([`ColorMode`]).
    pub color_mode: u32,
    /// `shaders/crowd.vert` only: where this draw's list of visible members starts, and (the
    /// capture variants) the vertices per member; 0 for every other draw.
    pub crowd: [u32; 2],
}
const _: () = assert!(std::mem::size_of::<PushConstants>() == 128);
// SAFETY: repr(C), only f32/u32 fields, 128 bytes with no implicit padding (asserted above).
unsafe impl Plain for PushConstants {}

/// `shaders/common.glsl`'s `GROUND_JOINT`: vertices with this joint are the ground plane.
pub const GROUND_JOINT: u32 = u32::MAX;

/// Bytes of one transform-feedback record of `flat.geom`'s capture variant: vec3 world + vec3
/// normal.
pub const XFB_STRIDE: u64 = 24;

macro_rules! spirv {
    ($name:literal) => {
        include_bytes!(concat!(env!("OUT_DIR"), "/", $name, ".spv")).as_slice()
    };
}
const SKIN_VERT: &[u8] = spirv!("skin.vert");
const SKIN_VERT_STATIC: &[u8] = spirv!("skin.vert.static");
const SKIN_VERT_CAPTURE: &[u8] = spirv!("skin.vert.capture");
pub(crate) const FLAT_GEOM: &[u8] = spirv!("flat.geom");
const FLAT_GEOM_CAPTURE: &[u8] = spirv!("flat.geom.capture");
pub(crate) const LIT_FRAG: &[u8] = spirv!("lit.frag");
pub(crate) const LIT_FRAG_DERIVATIVES: &[u8] = spirv!("lit.frag.derivatives");
/// lit.frag with the key light's shadow map (set 2, `shaders/shadow.glsl`), per normal path.
pub(crate) const LIT_FRAG_SHADOWS: &[u8] = spirv!("lit.frag.shadows");
pub(crate) const LIT_FRAG_DERIVATIVES_SHADOWS: &[u8] = spirv!("lit.frag.derivatives_shadows");
const BONE_FRAG: &[u8] = spirv!("bone.frag");
const BLEND_VERT: &[u8] = spirv!("blend.vert");
const BLEND_VERT_DUALQUAT: &[u8] = spirv!("blend.vert.dualquat");
const BLEND_VERT_CAPTURE: &[u8] = spirv!("blend.vert.capture");
const BLEND_VERT_DUALQUAT_CAPTURE: &[u8] = spirv!("blend.vert.dualquat_capture");
/// The motion-vector variants (`PassOptions::motion_vectors`, `gpu::motion`): the same
/// stages, which also carry the previous frame's pixel position to lit.frag's location 1.
const SKIN_VERT_MOTION: &[u8] = spirv!("skin.vert.motion");
const SKIN_VERT_STATIC_MOTION: &[u8] = spirv!("skin.vert.static_motion");
const SKIN_VERT_CAPTURE_MOTION: &[u8] = spirv!("skin.vert.capture_motion");
const BLEND_VERT_MOTION: &[u8] = spirv!("blend.vert.motion");
const BLEND_VERT_DUALQUAT_MOTION: &[u8] = spirv!("blend.vert.dualquat_motion");
const BLEND_VERT_CAPTURE_MOTION: &[u8] = spirv!("blend.vert.capture_motion");
const BLEND_VERT_DUALQUAT_CAPTURE_MOTION: &[u8] = spirv!("blend.vert.dualquat_capture_motion");
const FLAT_GEOM_MOTION: &[u8] = spirv!("flat.geom.motion");
const LIT_FRAG_MOTION: &[u8] = spirv!("lit.frag.motion");
const LIT_FRAG_DERIVATIVES_MOTION: &[u8] = spirv!("lit.frag.derivatives_motion");
const LIT_FRAG_SHADOWS_MOTION: &[u8] = spirv!("lit.frag.shadows_motion");
const LIT_FRAG_DERIVATIVES_SHADOWS_MOTION: &[u8] = spirv!("lit.frag.derivatives_shadows_motion");

/// The lit.frag variant a drawn pipeline takes: by normal path, with the key light's shadow
/// map or not, with motion vectors or not (eight, each compiled by build.rs).
pub(crate) fn lit_frag(normals: NormalMode, shadows: bool, motion: bool) -> &'static [u8] {
    let derivatives = normals == NormalMode::Derivatives;
    match (derivatives, shadows, motion) {
        (false, false, false) => LIT_FRAG,
        (false, true, false) => LIT_FRAG_SHADOWS,
        (false, false, true) => LIT_FRAG_MOTION,
        (false, true, true) => LIT_FRAG_SHADOWS_MOTION,
        (true, false, false) => LIT_FRAG_DERIVATIVES,
        (true, true, false) => LIT_FRAG_DERIVATIVES_SHADOWS,
        (true, false, true) => LIT_FRAG_DERIVATIVES_MOTION,
        (true, true, true) => LIT_FRAG_DERIVATIVES_SHADOWS_MOTION,
    }
}
/// The crowd's vertex stages (`gpu::crowd`): by path, mode and capture.
pub(crate) const CROWD_VERT: [[[&[u8]; 2]; 3]; 2] = [
    [
        [spirv!("crowd.vert"), spirv!("crowd.vert.capture")],
        [
            spirv!("crowd.vert.linear"),
            spirv!("crowd.vert.linear_capture"),
        ],
        [
            spirv!("crowd.vert.dualquat"),
            spirv!("crowd.vert.dualquat_capture"),
        ],
    ],
    [
        [
            spirv!("crowd.vert.palettes"),
            spirv!("crowd.vert.palettes_capture"),
        ],
        [
            spirv!("crowd.vert.palettes_linear"),
            spirv!("crowd.vert.palettes_linear_capture"),
        ],
        [
            spirv!("crowd.vert.palettes_dualquat"),
            spirv!("crowd.vert.palettes_dualquat_capture"),
        ],
    ],
];
pub(crate) const CULL_COMP: &[u8] = spirv!("cull.comp");

/// The pipelines of one skinning mode: rigid (skin.vert, [`crate::mesh::SkinVertex`] input) or
/// a blended one (blend.vert, [`crate::mesh::blend::BlendVertex`] input).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct SkinnedPipelines {
    pub(crate) skinned: vk::Pipeline,
    pub(crate) skinned_two_sided: vk::Pipeline,
    pub(crate) bones: vk::Pipeline,
    pub(crate) capture: Option<vk::Pipeline>,
    /// The shadow map's depth-only draw of this vertex stage (null without shadows):
    /// `gpu::shadow`.
    pub(crate) depth: vk::Pipeline,
    /// The same for world-space vertices (static and CPU skinning; the rigid set only).
    pub(crate) depth_world: vk::Pipeline,
    /// With motion vectors on the derivative path: the capture of per-vertex velocities.
    pub(crate) capture_motion: Option<vk::Pipeline>,
}

impl SkinnedPipelines {
    fn all(&self) -> impl Iterator<Item = vk::Pipeline> {
        [
            self.skinned,
            self.skinned_two_sided,
            self.bones,
            self.depth,
            self.depth_world,
        ]
        .into_iter()
        .chain(self.capture)
        .chain(self.capture_motion)
    }
}

/// What the vertex stage reads (binding 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum VertexInput {
    /// [`crate::mesh::SkinVertex`], 16 bytes: position and one joint.
    Skin,
    /// [`crate::mesh::blend::BlendVertex`], 28 bytes: position, four joints, four weights.
    Blend,
    /// Nothing: the vertex shader pulls its inputs from storage buffers (the compute path's
    /// `cache.vert`).
    Pulled,
}

/// What the pipelines draw into, and the render state the host's frame decides: made from
/// [`super::PassOptions`] by [`Attachments::from_options`].
#[derive(Clone, Debug)]
pub struct Attachments {
    /// One format per colour attachment of the host's rendering scope. The pass's fragment
    /// stage writes attachment 0; every other attachment gets a colour write mask of 0 (the
    /// pass leaves it as the host's other draws wrote it).
    pub colors: Vec<vk::Format>,
    /// `UNDEFINED` when the scope has no depth attachment.
    pub depth: vk::Format,
    /// `UNDEFINED` when the scope has no stencil attachment (the pass never tests or writes
    /// stencil; the format only has to match the host's attachment).
    pub stencil: vk::Format,
    /// The attachments' sample count: the pipelines' rasterization samples.
    pub samples: vk::SampleCountFlags,
    /// `LESS` (depth cleared to 1.0) or, reverse-Z, `GREATER` (cleared to 0.0).
    pub depth_compare: vk::CompareOp,
    /// `None`: the closed-mesh rule (back faces culled for a closed mesh, none otherwise).
    pub cull: Option<vk::CullModeFlags>,
    /// `VkPipelineRenderingCreateInfo::viewMask` (multiview; 0: none).
    pub view_mask: u32,
    /// The host's pipeline cache, or null.
    pub cache: vk::PipelineCache,
    /// The fragment stage of the skinned and world-space pipelines.
    pub shading: Shading,
    /// Clay shading reads the key light's shadow map (set 2, [`super::shadow`]), and the
    /// depth-only pipelines that draw the map are made.
    pub shadows: bool,
    /// Motion vectors ([`super::PassOptions::motion_vectors`]): the skinned and world-space
    /// pipelines also write colour attachment 1 (the velocity, `gpu::motion`).
    pub motion: bool,
}

/// What the pass's fragment stage does ([`super::PassOptions::shading`]).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum Shading {
    /// vkskin's clay (or joint-colour) lighting, `shaders/lit.frag`, and its checker ground.
    #[default]
    Clay,
    /// The host's own fragment shader, SPIR-V (entry point `main`), in lit.frag's place: it
    /// receives what lit.frag receives — location 0 `vec3` world position, location 1 `flat
    /// uint` joint, and on the geometry-normal path location 2 `flat vec3` facet normal (from
    /// flat.geom) — and may read the 128-byte push block (`shaders/common.glsl`'s `Push`). It
    /// writes colour attachment 0. A shader that leaves an input unread makes validation warn
    /// (`OutputNotConsumed`): declare every input of the path.
    Host(Vec<u8>),
    /// No fragment shader and no colour writes: only depth (a depth pre-pass, a shadow map).
    DepthOnly,
}

impl Attachments {
    /// The render state `options` name.
    pub fn from_options(options: &super::PassOptions) -> Attachments {
        Attachments {
            colors: options.color_formats.clone(),
            depth: options.depth_format,
            stencil: options.stencil_format,
            samples: options.samples,
            depth_compare: options.depth.compare_op(),
            cull: options.cull,
            view_mask: options.view_mask,
            cache: options.pipeline_cache,
            shading: options.shading.clone(),
            shadows: options.shadows,
            motion: options.motion_vectors,
        }
    }
}

/// The layouts and pipelines. Destroy with [`Pipelines::destroy`]; pipelines dropped without
/// it are reported (an error in the log, never a panic).
pub struct Pipelines {
    /// Set 0: binding 0, the joint palette (storage buffer, vertex stage).
    pub(crate) joints_layout: vk::DescriptorSetLayout,
    /// Set 1: binding 0, world positions written by `skin.vert`'s capture variant.
    pub(crate) capture_layout: vk::DescriptorSetLayout,
    /// Set 2: the key light's shadow map and its matrix (`gpu::shadow`), read by lit.frag's
    /// `shadows` variants.
    pub(crate) shadow_layout: vk::DescriptorSetLayout,
    pub(crate) layout: vk::PipelineLayout,
    /// Skinned triangles, back faces culled: for a closed, consistently wound mesh.
    pub(crate) skinned: vk::Pipeline,
    /// World-space triangles (static, CPU-skinned, the ground), back faces culled.
    pub(crate) static_world: vk::Pipeline,
    /// The same two drawing both faces: for any other mesh (see `graphics`).
    pub(crate) skinned_two_sided: vk::Pipeline,
    pub(crate) static_world_two_sided: vk::Pipeline,
    /// The bones overlay: line list, no depth test, drawn last.
    pub(crate) bones: vk::Pipeline,
    /// `None` when the device cannot capture on this normal path (see `Renderer::capture`).
    pub(crate) capture: Option<vk::Pipeline>,
    /// The shadow map's depth-only draws, skinned and world-space (null without shadows).
    pub(crate) depth: vk::Pipeline,
    pub(crate) depth_world: vk::Pipeline,
    /// The per-vertex velocity capture (motion vectors, derivative path only).
    pub(crate) capture_motion: Option<vk::Pipeline>,
    /// Linear blend and dual quaternion pipelines, made on first use.
    pub(crate) linear: Option<SkinnedPipelines>,
    pub(crate) dualquat: Option<SkinnedPipelines>,
    /// What the pipelines were made for, to make the blended ones later.
    made_for: MadeFor,
    guard: MustDestroy,
}

#[derive(Clone, Debug)]
struct MadeFor {
    attachments: Attachments,
    normals: NormalMode,
    capture: Option<CaptureKind>,
    line_width: f32,
}

/// What a pipeline rasterizes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Raster {
    /// Depth-tested triangles, culling these faces (`BACK` or `NONE`, see `graphics`).
    Triangles(vk::CullModeFlags),
    /// No rasterization at all: the capture stops after the vertex or geometry stage.
    Discard,
    /// Lines of this width over everything: no depth test, no depth write.
    Overlay(f32),
    /// The shadow map's triangles: both faces, with a slope-scaled depth bias (`gpu::shadow`).
    Shadow,
    /// The skinning pass's shadow-map triangles: [`Raster::Shadow`], with the cull mode
    /// dynamic (`vkCmdSetCullMode`, core in Vulkan 1.3), set before each draw: a closed mesh
    /// draws only the faces towards the light, an open one both (`shadow::light_cull`).
    ShadowCulled,
}

/// Which capture the capture pipeline does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CaptureKind {
    /// Transform feedback of flat.geom's output.
    TransformFeedback,
    /// Storage-buffer writes of skin.vert's world positions.
    VertexStores,
}

pub(crate) fn shader_module(device: &ash::Device, spv: &[u8]) -> Result<vk::ShaderModule> {
    // read_spv copies into u32s, so the embedded bytes need no particular alignment.
    let code = ash::util::read_spv(&mut Cursor::new(spv))
        .map_err(|e| Error::Usage(format!("SPIR-V is malformed: {e}")))?;
    let info = vk::ShaderModuleCreateInfo::default().code(&code);
    // SAFETY: code is SPIR-V produced by glslang in build.rs.
    unsafe { device.create_shader_module(&info, None) }.vk("vkCreateShaderModule")
}

/// A compute pipeline of `module`'s `main` through `layout` (the module may go after the call).
pub(crate) fn compute_pipeline(
    device: &ash::Device,
    cache: vk::PipelineCache,
    layout: vk::PipelineLayout,
    module: vk::ShaderModule,
) -> Result<vk::Pipeline> {
    let stage = vk::PipelineShaderStageCreateInfo::default()
        .stage(vk::ShaderStageFlags::COMPUTE)
        .module(module)
        .name(c"main");
    let info = vk::ComputePipelineCreateInfo::default()
        .stage(stage)
        .layout(layout);
    // SAFETY: a valid create-info; the caller keeps the module alive until this returns.
    unsafe { device.create_compute_pipelines(cache, &[info], None) }
        .map(|p| p[0])
        .map_err(|(_, result)| Error::Vk {
            call: "vkCreateComputePipelines",
            result,
        })
}

pub(crate) fn storage_set_layout(device: &ash::Device) -> Result<vk::DescriptorSetLayout> {
    // POI 8: the joint palette is a storage buffer, not a uniform buffer: its size is the
    // skeleton's (maxStorageBufferRange allows millions of joints, maxUniformBufferRange 16 KiB).
    let bindings = [vk::DescriptorSetLayoutBinding::default()
        .binding(0)
        .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
        .descriptor_count(1)
        .stage_flags(vk::ShaderStageFlags::VERTEX)];
    let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings);
    // SAFETY: a valid create-info.
    unsafe { device.create_descriptor_set_layout(&info, None) }.vk("vkCreateDescriptorSetLayout")
}

impl Pipelines {
    /// Creates the layouts and the pipelines for `normals`; the capture pipeline when
    /// `capture` says the device can. `line_width` is the bones overlay's (1 unless the device
    /// has `wideLines`).
    pub fn new(
        device: &ash::Device,
        attachments: Attachments,
        normals: NormalMode,
        capture: Option<CaptureKind>,
        line_width: f32,
    ) -> Result<Pipelines> {
        let joints_layout = storage_set_layout(device)?;
        let capture_layout = storage_set_layout(device);
        let capture_layout = match capture_layout {
            Ok(l) => l,
            Err(e) => {
                // SAFETY: unused.
                unsafe { device.destroy_descriptor_set_layout(joints_layout, None) };
                return Err(e);
            }
        };
        let shadow_layout = match super::shadow::shadow_set_layout(device) {
            Ok(l) => l,
            Err(e) => {
                // SAFETY: unused.
                unsafe {
                    device.destroy_descriptor_set_layout(capture_layout, None);
                    device.destroy_descriptor_set_layout(joints_layout, None);
                }
                return Err(e);
            }
        };
        // Set 2 is in every layout, shadows or not: a pipeline that does not read it does not
        // need it bound, and one layout keeps every pipeline of the pass compatible.
        // With motion vectors, set 3 is the previous frame's camera and palette
        // (shaders/motion.glsl): a storage buffer at binding 0 for the vertex stage, the joint
        // palette's very shape, so its layout serves.
        let set_layouts: &[vk::DescriptorSetLayout] = if attachments.motion {
            &[joints_layout, capture_layout, shadow_layout, joints_layout]
        } else {
            &[joints_layout, capture_layout, shadow_layout]
        };
        let push = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT)
            .size(std::mem::size_of::<PushConstants>() as u32)];
        let info = vk::PipelineLayoutCreateInfo::default()
            .set_layouts(set_layouts)
            .push_constant_ranges(&push);
        // SAFETY: a valid create-info.
        let layout = unsafe { device.create_pipeline_layout(&info, None) };
        let mut p = Pipelines {
            joints_layout,
            capture_layout,
            shadow_layout,
            layout: vk::PipelineLayout::null(),
            skinned: vk::Pipeline::null(),
            static_world: vk::Pipeline::null(),
            skinned_two_sided: vk::Pipeline::null(),
            static_world_two_sided: vk::Pipeline::null(),
            bones: vk::Pipeline::null(),
            capture: None,
            depth: vk::Pipeline::null(),
            depth_world: vk::Pipeline::null(),
            capture_motion: None,
            linear: None,
            dualquat: None,
            made_for: MadeFor {
                attachments,
                normals,
                capture,
                line_width,
            },
            guard: MustDestroy::new("Pipelines"),
        };
        match layout {
            Ok(l) => p.layout = l,
            Err(result) => {
                p.destroy(device);
                return Err(Error::Vk {
                    call: "vkCreatePipelineLayout",
                    result,
                });
            }
        }
        if let Err(e) = p.create_pipelines(device) {
            p.destroy(device);
            return Err(e);
        }
        Ok(p)
    }

    /// The rigid mode's pipelines and the world-space pair, for what `made_for` says.
    fn create_pipelines(&mut self, device: &ash::Device) -> Result<()> {
        let (rigid, world, result) = match self.create_set(
            device,
            [SKIN_VERT, SKIN_VERT_CAPTURE],
            [SKIN_VERT_MOTION, SKIN_VERT_CAPTURE_MOTION],
            VertexInput::Skin,
            Some([SKIN_VERT_STATIC, SKIN_VERT_STATIC_MOTION]),
        ) {
            Ok((rigid, world)) => (rigid, world, Ok(())),
            Err((rigid, world, e)) => (rigid, world, Err(e)),
        };
        // Kept even when part-way, so that `destroy` frees what was made.
        self.skinned = rigid.skinned;
        self.skinned_two_sided = rigid.skinned_two_sided;
        self.bones = rigid.bones;
        self.capture = rigid.capture;
        self.depth = rigid.depth;
        self.depth_world = rigid.depth_world;
        self.capture_motion = rigid.capture_motion;
        [self.static_world, self.static_world_two_sided] = world;
        result
    }

    /// The pipelines of one vertex stage: skinned (culled and two-sided), the bones overlay and
    /// the capture, and with `static_spv` the world-space pair (static, CPU-skinned, ground).
    /// Each SPIR-V pair is (drawing, capture) or (plain, motion): with motion vectors the
    /// skinned and world-space pipelines take the motion variants, and the bones overlay and
    /// the position capture keep the plain ones (they write no velocity).
    /// Only the modules this device can take are made: a geometry or transform-feedback module
    /// is invalid on a device that lacks (or did not enable) those features. On an error, what
    /// was made so far comes back with it, to be destroyed.
    // The error carries what was made (seven handles with the depth pipelines) so that it is
    // freed: a one-time path, where the size of the Result costs nothing.
    #[allow(clippy::type_complexity, clippy::result_large_err)]
    fn create_set(
        &self,
        device: &ash::Device,
        [vert_spv, capture_vert_spv]: [&[u8]; 2],
        [motion_vert_spv, capture_motion_spv]: [&[u8]; 2],
        input: VertexInput,
        static_spv: Option<[&[u8]; 2]>,
    ) -> std::result::Result<
        (SkinnedPipelines, [vk::Pipeline; 2]),
        (SkinnedPipelines, [vk::Pipeline; 2], Error),
    > {
        let MadeFor {
            attachments,
            normals,
            capture,
            line_width,
        } = self.made_for.clone();
        let attachments = &attachments;
        let mut out = SkinnedPipelines::default();
        let mut world = [vk::Pipeline::null(); 2];
        let mut modules = Vec::new();
        let result = (|| {
            let mut module = |spv: &[u8]| -> Result<vk::ShaderModule> {
                let m = shader_module(device, spv)?;
                modules.push(m);
                Ok(m)
            };
            use vk::ShaderStageFlags as S;
            let motion = attachments.motion;
            let plain_vert = module(vert_spv)?;
            // With motion vectors the drawing stages are the motion variants; `plain_vert`
            // stays for the bones overlay and the capture of positions.
            let vert = if motion {
                module(motion_vert_spv)?
            } else {
                plain_vert
            };
            let mut capture_motion_stages = None;
            // The stages after the vertex stage, and the capture's.
            let (rest, capture_stages) = match normals {
                NormalMode::Geometry => {
                    let frag = module(LIT_FRAG)?;
                    // With shadows, the drawn pipelines read the map (set 2), with motion
                    // vectors they write attachment 1; the capture keeps the plain lit.frag
                    // (its rasterizer is off, and it binds neither).
                    let (geom, draw_frag) = (
                        module(if motion { FLAT_GEOM_MOTION } else { FLAT_GEOM })?,
                        module(lit_frag(normals, attachments.shadows, motion))?,
                    );
                    let capture_stages = match capture {
                        Some(CaptureKind::TransformFeedback) => Some(vec![
                            (S::VERTEX, plain_vert),
                            (S::GEOMETRY, module(FLAT_GEOM_CAPTURE)?),
                            (S::FRAGMENT, frag),
                        ]),
                        _ => None,
                    };
                    (
                        vec![(S::GEOMETRY, geom), (S::FRAGMENT, draw_frag)],
                        capture_stages,
                    )
                }
                NormalMode::Derivatives => {
                    let frag = module(LIT_FRAG_DERIVATIVES)?;
                    let draw_frag = if attachments.shadows || motion {
                        module(lit_frag(normals, attachments.shadows, motion))?
                    } else {
                        frag
                    };
                    let capture_stages = match capture {
                        Some(CaptureKind::VertexStores) => {
                            if motion {
                                capture_motion_stages = Some(vec![
                                    (S::VERTEX, module(capture_motion_spv)?),
                                    (S::FRAGMENT, draw_frag),
                                ]);
                            }
                            Some(vec![
                                (S::VERTEX, module(capture_vert_spv)?),
                                (S::FRAGMENT, frag),
                            ])
                        }
                        _ => None,
                    };
                    (vec![(S::FRAGMENT, draw_frag)], capture_stages)
                }
            };
            // The host's choice of fragment stage (the capture keeps lit.frag: with the
            // rasterizer off it never runs).
            let rest: Vec<_> = match &attachments.shading {
                Shading::Clay => rest,
                Shading::Host(spv) => {
                    let host = module(spv)?;
                    rest.into_iter()
                        .map(|(s, m)| if s == S::FRAGMENT { (s, host) } else { (s, m) })
                        .collect()
                }
                Shading::DepthOnly => rest
                    .into_iter()
                    .filter(|(s, _)| *s != S::FRAGMENT)
                    .collect(),
            };
            let with = |v: vk::ShaderModule| {
                let mut stages = vec![(S::VERTEX, v)];
                stages.extend(&rest);
                stages
            };
            let skinned = with(vert);
            let (culled, two_sided) = (
                Raster::Triangles(vk::CullModeFlags::BACK),
                Raster::Triangles(vk::CullModeFlags::NONE),
            );
            out.skinned = self.graphics(device, attachments, &skinned, culled, input)?;
            out.skinned_two_sided =
                self.graphics(device, attachments, &skinned, two_sided, input)?;
            // The world-space vertex stage (static, CPU-skinned, ground): its motion variant
            // for the picture, the plain one for the shadow map's depth draw.
            let static_verts = match static_spv {
                Some([plain, moving]) => {
                    let plain = module(plain)?;
                    let moving = if motion { module(moving)? } else { plain };
                    Some((plain, moving))
                }
                None => None,
            };
            if let Some((_, moving)) = static_verts {
                let stages = with(moving);
                let skin = VertexInput::Skin;
                world[0] = self.graphics(device, attachments, &stages, culled, skin)?;
                world[1] = self.graphics(device, attachments, &stages, two_sided, skin)?;
            }
            if attachments.shadows {
                // The shadow map's draws: the same vertex stage and nothing after it (the
                // depth is all the map keeps), into the map's own format, one sample.
                let map = super::shadow::depth_attachments(attachments.cache);
                // Culled to the faces towards the light for a closed mesh (depth.rs).
                let (shadow, vertex_only) = (Raster::ShadowCulled, [(S::VERTEX, plain_vert)]);
                out.depth = self.graphics(device, &map, &vertex_only, shadow, input)?;
                if let Some((v, _)) = static_verts {
                    let world_only = [(S::VERTEX, v)];
                    let skin = VertexInput::Skin;
                    out.depth_world = self.graphics(device, &map, &world_only, shadow, skin)?;
                }
            }
            // POI 18: the bones are skinned like the mesh: each line end is a point bound to a
            // joint, carried to world space by the same joint palette.
            let bones = [(S::VERTEX, plain_vert), (S::FRAGMENT, module(BONE_FRAG)?)];
            let overlay = Raster::Overlay(line_width);
            out.bones = self.graphics(device, attachments, &bones, overlay, input)?;
            if let Some(stages) = capture_stages {
                // The capture needs no pixels: rasterizer discard stops after the geometry stage.
                out.capture =
                    Some(self.graphics(device, attachments, &stages, Raster::Discard, input)?);
            }
            if let Some(stages) = capture_motion_stages {
                out.capture_motion =
                    Some(self.graphics(device, attachments, &stages, Raster::Discard, input)?);
            }
            Ok(())
        })();
        for m in modules {
            // SAFETY: pipelines keep what they need; modules may go after creation.
            unsafe { device.destroy_shader_module(m, None) };
        }
        match result {
            Ok(()) => Ok((out, world)),
            Err(e) => Err((out, world, e)),
        }
    }

    /// The pipelines of a blended mode (`dual_quat`: dual quaternion, else linear), made the
    /// first time they are asked for (a mesh that is only ever drawn rigidly never pays for
    /// them); `None` for [`BlendMode::Rigid`], whose pipelines always exist.
    pub(crate) fn ensure_blend(
        &mut self,
        device: &ash::Device,
        mode: BlendMode,
    ) -> Result<Option<SkinnedPipelines>> {
        let (existing, dual_quat) = match mode {
            BlendMode::Rigid => return Ok(None),
            BlendMode::Linear => (self.linear, false),
            BlendMode::DualQuat => (self.dualquat, true),
        };
        if let Some(p) = existing {
            return Ok(Some(p));
        }
        let (plain, motion) = if dual_quat {
            (
                [BLEND_VERT_DUALQUAT, BLEND_VERT_DUALQUAT_CAPTURE],
                [
                    BLEND_VERT_DUALQUAT_MOTION,
                    BLEND_VERT_DUALQUAT_CAPTURE_MOTION,
                ],
            )
        } else {
            (
                [BLEND_VERT, BLEND_VERT_CAPTURE],
                [BLEND_VERT_MOTION, BLEND_VERT_CAPTURE_MOTION],
            )
        };
        let made = self
            .create_set(device, plain, motion, VertexInput::Blend, None)
            .map(|(p, _)| p)
            .map_err(|(p, _, e)| (p, e));
        let slot = if dual_quat {
            &mut self.dualquat
        } else {
            &mut self.linear
        };
        match made {
            Ok(p) => {
                *slot = Some(p);
                Ok(Some(p))
            }
            Err((partial, e)) => {
                for p in partial.all() {
                    // SAFETY: never used; null handles are ignored.
                    unsafe { device.destroy_pipeline(p, None) };
                }
                Err(e)
            }
        }
    }

    fn graphics(
        &self,
        device: &ash::Device,
        attachments: &Attachments,
        stages: &[(vk::ShaderStageFlags, vk::ShaderModule)],
        raster: Raster,
        input: VertexInput,
    ) -> Result<vk::Pipeline> {
        graphics_pipeline(device, self.layout, attachments, stages, raster, input)
    }
    /// Destroys pipelines, then layouts. The GPU must be done with them.
    pub fn destroy(self, device: &ash::Device) {
        let Pipelines {
            joints_layout,
            capture_layout,
            layout,
            skinned,
            static_world,
            skinned_two_sided,
            static_world_two_sided,
            bones,
            capture,
            depth,
            depth_world,
            capture_motion,
            linear,
            dualquat,
            shadow_layout,
            guard,
            ..
        } = self;
        guard.defuse();
        // SAFETY: consumed; the caller waited for the device. Null handles are ignored.
        unsafe {
            let all = [
                skinned,
                static_world,
                skinned_two_sided,
                static_world_two_sided,
                bones,
                depth,
                depth_world,
            ];
            let blended = linear.into_iter().chain(dualquat).flat_map(|b| b.all());
            for p in all
                .into_iter()
                .chain(capture)
                .chain(capture_motion)
                .chain(blended)
            {
                device.destroy_pipeline(p, None);
            }
            device.destroy_pipeline_layout(layout, None);
            device.destroy_descriptor_set_layout(shadow_layout, None);
            device.destroy_descriptor_set_layout(capture_layout, None);
            device.destroy_descriptor_set_layout(joints_layout, None);
        }
    }
}

/// A graphics pipeline of `stages` through `layout`, for dynamic rendering into `attachments`:
/// what every pipeline of vkskin is (the skinning pass's and the crowd's).
pub(crate) fn graphics_pipeline(
    device: &ash::Device,
    layout: vk::PipelineLayout,
    attachments: &Attachments,
    stages: &[(vk::ShaderStageFlags, vk::ShaderModule)],
    raster: Raster,
    input: VertexInput,
) -> Result<vk::Pipeline> {
    let stage_infos: Vec<_> = stages
        .iter()
        .map(|&(stage, module)| {
            vk::PipelineShaderStageCreateInfo::default()
                .stage(stage)
                .module(module)
                .name(c"main")
        })
        .collect();
    let attribute = |location: u32, format: vk::Format, offset: usize| {
        vk::VertexInputAttributeDescription::default()
            .location(location)
            .binding(0)
            .format(format)
            .offset(offset as u32)
    };
    let (stride, attributes) = match input {
        // vkskin::mesh::SkinVertex (16 bytes): skin.vert's `position` and `joint`.
        VertexInput::Skin => {
            use crate::mesh::SkinVertex as V;
            (
                std::mem::size_of::<V>(),
                vec![
                    attribute(
                        0,
                        vk::Format::R32G32B32_SFLOAT,
                        std::mem::offset_of!(V, position),
                    ),
                    attribute(1, vk::Format::R32_UINT, std::mem::offset_of!(V, joint)),
                ],
            )
        }
        // POI 24: the blended vertex (28 bytes): u16 joint indices arrive as a uvec4, unorm16
        // weights as a vec4 in 0..1 (the format does the division by 65535).
        VertexInput::Blend => {
            use crate::mesh::blend::BlendVertex as V;
            (
                std::mem::size_of::<V>(),
                vec![
                    attribute(
                        0,
                        vk::Format::R32G32B32_SFLOAT,
                        std::mem::offset_of!(V, position),
                    ),
                    attribute(
                        1,
                        vk::Format::R16G16B16A16_UINT,
                        std::mem::offset_of!(V, joints),
                    ),
                    attribute(
                        2,
                        vk::Format::R16G16B16A16_UNORM,
                        std::mem::offset_of!(V, weights),
                    ),
                ],
            )
        }
        VertexInput::Pulled => (0, Vec::new()),
    };
    let bindings: &[_] = if input == VertexInput::Pulled {
        &[]
    } else {
        &[vk::VertexInputBindingDescription::default()
            .binding(0)
            .stride(stride as u32)
            .input_rate(vk::VertexInputRate::VERTEX)]
    };
    let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
        .vertex_binding_descriptions(bindings)
        .vertex_attribute_descriptions(&attributes);
    let (topology, cull, line_width) = match raster {
        Raster::Overlay(width) => (
            vk::PrimitiveTopology::LINE_LIST,
            vk::CullModeFlags::NONE,
            width,
        ),
        // Back faces are culled for a closed, consistently wound mesh, whose back faces are
        // always hidden, and drawn for any other (a lone triangle, an open or inconsistently
        // wound OBJ), which would otherwise lose the faces it shows from behind; the
        // fragment shader lights those with the flipped normal. Two pipelines rather than
        // dynamic cull state, so a closed mesh draws with exactly the state it always had
        // and a host needs no extra dynamic state.
        // A host that names its own cull mode gets it for every triangle pipeline.
        Raster::Triangles(cull) => (
            vk::PrimitiveTopology::TRIANGLE_LIST,
            attachments.cull.unwrap_or(cull),
            1.0,
        ),
        Raster::Discard => (
            vk::PrimitiveTopology::TRIANGLE_LIST,
            vk::CullModeFlags::NONE,
            1.0,
        ),
        // Both faces: an open mesh (and a closed one seen edge-on) still blocks the light.
        // ShadowCulled's cull mode is dynamic: NONE here is replaced before every draw.
        Raster::Shadow | Raster::ShadowCulled => (
            vk::PrimitiveTopology::TRIANGLE_LIST,
            vk::CullModeFlags::NONE,
            1.0,
        ),
    };
    let shadow = matches!(raster, Raster::Shadow | Raster::ShadowCulled);
    let input_assembly = vk::PipelineInputAssemblyStateCreateInfo::default().topology(topology);
    let viewport = vk::PipelineViewportStateCreateInfo::default()
        .viewport_count(1)
        .scissor_count(1);
    // OBJ meshes are counter-clockwise seen from outside. The projection flips y so the
    // picture is upright, and Vulkan's facing rule works in the y-down framebuffer, so
    // counter-clockwise-from-outside still arrives as COUNTER_CLOCKWISE: the front face.
    let rasterization = vk::PipelineRasterizationStateCreateInfo::default()
        .rasterizer_discard_enable(raster == Raster::Discard)
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(cull)
        .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
        .line_width(line_width);
    // The shadow map's slope-scaled bias: a triangle steep to the light is pushed further away,
    // by a fixed multiple of its depth slope, so that it does not shadow itself (gpu::shadow).
    let rasterization = if shadow {
        rasterization
            .depth_bias_enable(true)
            .depth_bias_constant_factor(super::shadow::BIAS_CONSTANT)
            .depth_bias_slope_factor(super::shadow::BIAS_SLOPE)
    } else {
        rasterization
    };
    let multisample = vk::PipelineMultisampleStateCreateInfo::default()
        .rasterization_samples(attachments.samples);
    // The overlay is seen through the mesh: no depth test.
    let depth_tested = !matches!(raster, Raster::Overlay(_));
    let depth = vk::PipelineDepthStencilStateCreateInfo::default()
        .depth_test_enable(depth_tested)
        .depth_write_enable(depth_tested)
        .depth_compare_op(attachments.depth_compare);
    // Attachment 0 is the pass's; the host's other colour attachments are left alone (a write
    // mask of 0), so a G-buffer or an ID target beside the picture keeps what the host drew.
    // Depth only: no colour at all.
    let depth_only = attachments.shading == Shading::DepthOnly;
    // With motion vectors, attachment 1 is the velocity (R and G), written by the triangles'
    // fragment stage (lit.frag's `motion` variants); the bones overlay writes none.
    let velocity = attachments.motion && matches!(raster, Raster::Triangles(_));
    let blend_attachments: Vec<_> = (0..attachments.colors.len())
        .map(|i| {
            vk::PipelineColorBlendAttachmentState::default().color_write_mask(
                if i == 0 && !depth_only {
                    vk::ColorComponentFlags::RGBA
                } else if i == 1 && velocity {
                    vk::ColorComponentFlags::R | vk::ColorComponentFlags::G
                } else {
                    vk::ColorComponentFlags::empty()
                },
            )
        })
        .collect();
    let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
    let dynamic_states: &[vk::DynamicState] = if raster == Raster::ShadowCulled {
        &[
            vk::DynamicState::VIEWPORT,
            vk::DynamicState::SCISSOR,
            vk::DynamicState::CULL_MODE,
        ]
    } else {
        &[vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR]
    };
    let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(dynamic_states);
    // POI 26: the pipeline names the host's attachments exactly (every colour format, depth and
    // stencil), as dynamic rendering requires of every draw inside the host's scope.
    let mut rendering = vk::PipelineRenderingCreateInfo::default()
        .view_mask(attachments.view_mask)
        .color_attachment_formats(&attachments.colors)
        .depth_attachment_format(attachments.depth)
        .stencil_attachment_format(attachments.stencil);
    let info = vk::GraphicsPipelineCreateInfo::default()
        .stages(&stage_infos)
        .vertex_input_state(&vertex_input)
        .input_assembly_state(&input_assembly)
        .viewport_state(&viewport)
        .rasterization_state(&rasterization)
        .multisample_state(&multisample)
        .depth_stencil_state(&depth)
        .color_blend_state(&blend)
        .dynamic_state(&dynamic)
        .layout(layout)
        .push_next(&mut rendering);
    // SAFETY: every pointer in info borrows locals alive for the call; the cache is null or
    // the host's, which it keeps alive and does not use from another thread meanwhile.
    let pipelines = unsafe { device.create_graphics_pipelines(attachments.cache, &[info], None) };
    match pipelines {
        Ok(p) => Ok(p[0]),
        Err((_, result)) => Err(Error::Vk {
            call: "vkCreateGraphicsPipelines",
            result,
        }),
    }
}
