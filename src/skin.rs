//! Skinning in **your own shader**: exactly the buffers `shaders/skinning.glsl` reads, from a
//! [`Rig`], with no Vulkan in it. This is the port most engines do: keep your pipeline, your
//! descriptor layout and your shading, `#include "skinning.glsl"` in your vertex shader, and feed
//! it these bytes (`examples/own_shader.rs` does it and matches vkskin's own pass pixel for pixel).
//!
//! Two words are kept apart by type, because mixing them up gives a figure that is plausible and
//! wrong (a mannequin shrunk to its joints, or exploded by a second inverse bind matrix):
//!
//! - a [`Pose`] is where the joints are: `world_from_joint` per joint, in the mesh's frame
//!   ([`Rig::pose_at_time`]). It is what an animation system produces, and it does not depend on
//!   how the mesh is skinned;
//! - a [`SkinPalette`] is what the shader multiplies by, per mode ([`Rig::skin_palette`]):
//!   rigid: the pose itself (the vertices were moved into their joint's space once, at bind
//!   time); linear: `world_from_joint × joint_from_bind` (the vertices stay in bind space, the
//!   inverse bind matrix moves into the palette); dual quaternion: that matrix as a unit dual
//!   quaternion, 32 bytes instead of 64.
//!
//! The vertices go with the mode too: [`SkinInputs`] ([`Rig::skin_inputs`]) holds joint-space
//! [`SkinVertex`]es for rigid skinning and bind-space [`BlendVertex`]es for the blended modes,
//! with their layout ([`SkinInputs::attributes`]) and the triangle indices.
//!
//! ```no_run
//! use vkskin::anim::Wrap;
//! use vkskin::mesh::blend::BlendMode;
//! use vkskin::rig::{Rig, RigOptions};
//! # fn demo() -> Result<(), vkskin::rig::RigError> {
//! let rig = Rig::load("examples/walk.bvh".as_ref(), &RigOptions::default())?;
//! let inputs = rig.skin_inputs(BlendMode::Linear)?; // upload once: vertex and index buffers
//! let mut palette = rig.skin_palette(BlendMode::Linear, &rig.rest_pose());
//! // Per frame: the pose, its palette, and one buffer write of `palette.bytes()`.
//! rig.skin_palette_into(&rig.pose_at_time(0.5, Wrap::Loop), &mut palette);
//! # let _ = (inputs, palette); Ok(()) }
//! ```
//!
//! **The include in a host's build.** [`SKINNING_GLSL`] is the file's text. The simplest way is
//! to keep a copy next to your shaders (glslang finds `#include "skinning.glsl"` beside the
//! including file, or in any `-I` folder) and let a test of yours catch a vkskin update that
//! changed it: `assert_eq!(include_str!("../shaders/skinning.glsl"), vkskin::skin::SKINNING_GLSL)`.
//! A build script that compiles at build time can also write it into `OUT_DIR` and pass
//! `-I$OUT_DIR`; one that compiles at run time (shaderc, naga) hands the text to its include
//! callback. Set and binding are yours: `#define VKSKIN_PALETTE_SET 1` and
//! `#define VKSKIN_PALETTE_BINDING 2` before the include (the file's header says what it reads).
#![forbid(unsafe_code)]

use glam::{Mat3, Mat4, Quat, Vec3, Vec4};

use crate::anim::Wrap;
use crate::mesh::blend::{
    BlendMode, BlendVertex, BLEND_VERTEX_JOINTS_OFFSET, BLEND_VERTEX_WEIGHTS_OFFSET,
};
use crate::mesh::dualquat::DualQuat;
use crate::mesh::SkinVertex;
use crate::rig::{Rig, RigError};

/// The text of `shaders/skinning.glsl`, the include a host's vertex shader uses.
pub const SKINNING_GLSL: &str = include_str!("../shaders/skinning.glsl");

/// The name the shaders include it by: `#include "skinning.glsl"`.
pub const SKINNING_GLSL_NAME: &str = "skinning.glsl";

// POI 25: a pose is not a skin palette. A pose says where the joints are; the palette is what
// the shader multiplies by, and it differs per blend mode (the pose itself for joint-space
// vertices, pose × joint_from_bind for bind-space ones, its dual quaternions): two types, so
// a host cannot bind one where the other belongs.
/// Where the joints are: `world_from_joint` for every joint, in the mesh's frame (the space
/// vkskin draws in). Not what the shader reads: make a [`SkinPalette`] from it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pose(Vec<Mat4>);

impl Pose {
    /// A pose from `world_from_joint` matrices (one per joint, in the rig's joint order and
    /// the mesh's frame, as [`Rig::palette_at_time`] gives them).
    pub fn from_world_from_joint(matrices: Vec<Mat4>) -> Pose {
        Pose(matrices)
    }

    /// `world_from_joint` of every joint.
    pub fn world_from_joint(&self) -> &[Mat4] {
        &self.0
    }

    /// The joints it places.
    pub fn joint_count(&self) -> usize {
        self.0.len()
    }
}

/// What skinning.glsl multiplies by, for one [`BlendMode`], as the bytes of its storage
/// buffer: per joint a `mat4` (64 bytes, std430 = [`glam::Mat4`]) for rigid and linear, a
/// `DualQuat` (32 bytes) for dual quaternions. Write [`SkinPalette::bytes`] into the buffer bound
/// at `(VKSKIN_PALETTE_SET, VKSKIN_PALETTE_BINDING)` each frame.
#[derive(Clone, Debug, PartialEq)]
pub struct SkinPalette {
    mode: BlendMode,
    joints: usize,
    bytes: Vec<u8>,
}

impl SkinPalette {
    /// Bytes per joint in `mode`: 64 (a `mat4`) or 32 (a dual quaternion).
    pub const fn joint_bytes(mode: BlendMode) -> usize {
        match mode {
            BlendMode::Rigid | BlendMode::Linear => std::mem::size_of::<Mat4>(),
            BlendMode::DualQuat => std::mem::size_of::<DualQuat>(),
        }
    }

    /// The mode it was made for (the shader function it goes with).
    pub fn mode(&self) -> BlendMode {
        self.mode
    }

    /// Joints in it.
    pub fn joint_count(&self) -> usize {
        self.joints
    }

    /// The storage buffer's contents: `joint_count() × joint_bytes(mode())` bytes, in the
    /// machine's byte order (the GPU's, on every Vulkan host).
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }
}

/// The format of one vertex attribute, named after its `VkFormat` (this module has no Vulkan).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AttributeFormat {
    /// `VK_FORMAT_R32G32B32_SFLOAT`: GLSL `vec3`.
    Vec3F32,
    /// `VK_FORMAT_R32_UINT`: GLSL `uint`.
    U32,
    /// `VK_FORMAT_R16G16B16A16_UINT`: GLSL `uvec4`.
    U16x4,
    /// `VK_FORMAT_R16G16B16A16_UNORM`: GLSL `vec4`, each code / 65535.
    Unorm16x4,
}

/// One vertex attribute of [`SkinInputs`]: `layout(location = location) in ...`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Attribute {
    /// The shader's `location`.
    pub location: u32,
    /// Its format.
    pub format: AttributeFormat,
    /// Its byte offset in the vertex.
    pub offset: u32,
}

/// Rigid: position (joint space) and joint, as `skin_rigid(position, joint)` takes them.
const RIGID_ATTRIBUTES: &[Attribute] = &[
    Attribute {
        location: 0,
        format: AttributeFormat::Vec3F32,
        offset: 0,
    },
    Attribute {
        location: 1,
        format: AttributeFormat::U32,
        offset: 12,
    },
];

/// Blended: position (bind space), four joints, four weights, as `skin_linear` and
/// `skin_dualquat` take them.
const BLEND_ATTRIBUTES: &[Attribute] = &[
    Attribute {
        location: 0,
        format: AttributeFormat::Vec3F32,
        offset: 0,
    },
    Attribute {
        location: 1,
        format: AttributeFormat::U16x4,
        offset: BLEND_VERTEX_JOINTS_OFFSET,
    },
    Attribute {
        location: 2,
        format: AttributeFormat::Unorm16x4,
        offset: BLEND_VERTEX_WEIGHTS_OFFSET,
    },
];

/// The vertex and index data skinning.glsl's functions take for one mode, to upload once:
/// joint-space [`SkinVertex`]es (16 bytes) for [`BlendMode::Rigid`], bind-space
/// [`BlendVertex`]es (28 bytes) for the blended modes, and three `u32` indices per triangle,
/// counter-clockwise.
#[derive(Clone, Debug, PartialEq)]
pub struct SkinInputs {
    mode: BlendMode,
    vertex_count: usize,
    vertex_bytes: Vec<u8>,
    indices: Vec<u32>,
}

impl SkinInputs {
    /// The mode they are for.
    pub fn mode(&self) -> BlendMode {
        self.mode
    }

    /// Vertices.
    pub fn vertex_count(&self) -> usize {
        self.vertex_count
    }

    /// The vertex buffer's contents: `vertex_count() × stride()` bytes.
    pub fn vertex_bytes(&self) -> &[u8] {
        &self.vertex_bytes
    }

    /// Bytes per vertex: 16 (rigid) or 28 (blended).
    pub fn stride(&self) -> u32 {
        match self.mode {
            BlendMode::Rigid => std::mem::size_of::<SkinVertex>() as u32,
            BlendMode::Linear | BlendMode::DualQuat => std::mem::size_of::<BlendVertex>() as u32,
        }
    }

    /// The vertex attributes, by shader location.
    pub fn attributes(&self) -> &'static [Attribute] {
        match self.mode {
            BlendMode::Rigid => RIGID_ATTRIBUTES,
            BlendMode::Linear | BlendMode::DualQuat => BLEND_ATTRIBUTES,
        }
    }

    /// Three indices per triangle, counter-clockwise seen from outside.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }
}

impl Rig {
    /// The vertices and indices skinning.glsl's function for `mode` takes (see [`SkinInputs`]).
    /// Fails only where [`Rig::blend_vertices`] does (a joint index past `u16`).
    pub fn skin_inputs(&self, mode: BlendMode) -> Result<SkinInputs, RigError> {
        let mut bytes = Vec::new();
        let vertex_count = match mode {
            BlendMode::Rigid => {
                bytes.reserve(std::mem::size_of_val(self.vertices()));
                for v in self.vertices() {
                    push_f32s(&mut bytes, &v.position);
                    bytes.extend_from_slice(&v.joint.to_ne_bytes());
                }
                self.vertices().len()
            }
            BlendMode::Linear | BlendMode::DualQuat => {
                let vertices = self.blend_vertices(mode)?;
                bytes.reserve(std::mem::size_of_val(vertices.as_slice()));
                for v in &vertices {
                    push_f32s(&mut bytes, &v.position);
                    for c in v.joints.iter().chain(&v.weights) {
                        bytes.extend_from_slice(&c.to_ne_bytes());
                    }
                }
                vertices.len()
            }
        };
        Ok(SkinInputs {
            mode,
            vertex_count,
            vertex_bytes: bytes,
            indices: self.indices().to_vec(),
        })
    }

    /// The pose at `seconds` ([`Rig::palette_at_time`]: blending frames, `wrap` past the end).
    pub fn pose_at_time(&self, seconds: f64, wrap: Wrap) -> Pose {
        let mut world = Vec::with_capacity(self.joint_count());
        self.palette_at_time(seconds, wrap, &mut world);
        Pose(world)
    }

    /// The pose at frame `frame` (clamped to the clip).
    pub fn pose_at_frame(&self, frame: usize) -> Pose {
        let mut world = Vec::with_capacity(self.joint_count());
        self.palette_at_frame(frame, &mut world);
        Pose(world)
    }

    /// The bind pose (the one the mesh was bound in): every skin transform is the identity.
    pub fn rest_pose(&self) -> Pose {
        Pose(self.rest_palette().to_vec())
    }

    /// What the shader multiplies by in `mode`, for `pose` (see [`SkinPalette`]).
    ///
    /// # Panics
    /// When `pose` does not have one matrix per joint of this rig.
    pub fn skin_palette(&self, mode: BlendMode, pose: &Pose) -> SkinPalette {
        let mut palette = SkinPalette {
            mode,
            joints: 0,
            bytes: Vec::new(),
        };
        self.skin_palette_into(pose, &mut palette);
        palette
    }

    /// [`Rig::skin_palette`] into a palette made before (in its mode), reusing its bytes: a
    /// frame's update allocates nothing.
    ///
    /// # Panics
    /// When `pose` does not have one matrix per joint of this rig.
    pub fn skin_palette_into(&self, pose: &Pose, palette: &mut SkinPalette) {
        assert_eq!(
            pose.joint_count(),
            self.joint_count(),
            "a pose of this rig: one matrix per joint"
        );
        let bytes = &mut palette.bytes;
        bytes.clear();
        bytes.reserve(pose.joint_count() * SkinPalette::joint_bytes(palette.mode));
        match palette.mode {
            BlendMode::Rigid => {
                for m in pose.world_from_joint() {
                    push_f32s(bytes, &m.to_cols_array());
                }
            }
            // Joint by joint, the products of `mesh::blend::linear_palette_into` (and their
            // `DualQuat::from_rigid`), straight into the bytes: no scratch palette per frame.
            BlendMode::Linear => {
                for (w, b) in pose.world_from_joint().iter().zip(self.joint_from_bind()) {
                    push_f32s(bytes, &(*w * *b).to_cols_array());
                }
            }
            BlendMode::DualQuat => {
                for (w, b) in pose.world_from_joint().iter().zip(self.joint_from_bind()) {
                    let d = DualQuat::from_rigid(&(*w * *b));
                    push_f32s(bytes, &d.real);
                    push_f32s(bytes, &d.dual);
                }
            }
        }
        palette.joints = pose.joint_count();
    }
}

fn push_f32s(bytes: &mut Vec<u8>, values: &[f32]) {
    for v in values {
        bytes.extend_from_slice(&v.to_ne_bytes());
    }
}

/// The CPU twin of skinning.glsl's `skin_linear` normal: the unit normal of a bind-space
/// `normal` under the blended matrix `Σ wᵢ palette[jᵢ]`, by its cofactor matrix (the
/// inverse-transpose up to the factor det, which the normalisation removes; see the shader's
/// comment for why not the matrix itself). The zero vector where the blend collapses the
/// surface (a zero cofactor).
pub fn skin_linear_normal(v: &BlendVertex, normal: Vec3, palette: &[Mat4]) -> Vec3 {
    let w = v.weights();
    let j = v.joints;
    let skin = palette[j[0] as usize] * w[0]
        + palette[j[1] as usize] * w[1]
        + palette[j[2] as usize] * w[2]
        + palette[j[3] as usize] * w[3];
    let m = Mat3::from_mat4(skin);
    let cofactor = Mat3::from_cols(
        m.y_axis.cross(m.z_axis),
        m.z_axis.cross(m.x_axis),
        m.x_axis.cross(m.y_axis),
    );
    (cofactor * normal).normalize_or_zero()
}

/// The CPU twin of skinning.glsl's `skin_dualquat` normal: `normal` turned by the rotation of
/// the vertex's blended, normalised dual quaternion (the blend is rigid: no inverse-transpose).
pub fn skin_dualquat_normal(v: &BlendVertex, normal: Vec3, palette: &[DualQuat]) -> Vec3 {
    let w = v.weights();
    let j = v.joints;
    let r0 = Vec4::from_array(palette[j[0] as usize].real);
    let mut real = r0 * w[0];
    for k in 1..4 {
        let r = Vec4::from_array(palette[j[k] as usize].real);
        real += if r0.dot(r) < 0.0 { -r * w[k] } else { r * w[k] };
    }
    let q = Quat::from_vec4(real / real.length());
    (q * normal).normalize_or_zero()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::{bvh, demo, Clip, TranslationMode};
    use crate::mesh::{blend, dualquat};
    use crate::rig::RigOptions;

    fn demo_rig() -> Rig {
        let bvh = bvh::parse(demo::walk_bvh(1).as_bytes(), "demo").expect("the demo parses");
        let clip = Clip::new(bvh, TranslationMode::Auto);
        let options = RigOptions {
            detail: 2_000,
            ..RigOptions::default()
        };
        Rig::from_clip(clip, "demo", &options).expect("the demo binds")
    }

    fn f32s(bytes: &[u8]) -> Vec<f32> {
        bytes
            .chunks_exact(4)
            .map(|c| f32::from_ne_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    }

    fn mat4s(bytes: &[u8]) -> Vec<Mat4> {
        f32s(bytes)
            .chunks_exact(16)
            .map(Mat4::from_cols_slice)
            .collect()
    }

    #[test]
    fn the_buffers_have_the_sizes_the_shader_reads() {
        let rig = demo_rig();
        let (v, j) = (rig.vertices().len(), rig.joint_count());
        assert!(v > 100 && j > 10);
        let pose = rig.pose_at_frame(3);
        for (mode, stride, joint_bytes) in [
            (BlendMode::Rigid, 16, 64),
            (BlendMode::Linear, 28, 64),
            (BlendMode::DualQuat, 28, 32),
        ] {
            let inputs = rig.skin_inputs(mode).expect("inputs");
            assert_eq!(inputs.stride(), stride, "{mode:?}");
            assert_eq!(inputs.vertex_count(), v);
            assert_eq!(inputs.vertex_bytes().len(), v * stride as usize, "{mode:?}");
            assert_eq!(inputs.indices(), rig.indices());
            let last = inputs.attributes().last().expect("attributes");
            let last_bytes = match last.format {
                AttributeFormat::Vec3F32 => 12,
                AttributeFormat::U32 => 4,
                AttributeFormat::U16x4 | AttributeFormat::Unorm16x4 => 8,
            };
            assert_eq!(
                last.offset + last_bytes,
                stride,
                "{mode:?}: no padding at the end"
            );
            let palette = rig.skin_palette(mode, &pose);
            assert_eq!(SkinPalette::joint_bytes(mode), joint_bytes);
            assert_eq!(palette.joint_count(), j);
            assert_eq!(palette.bytes().len(), j * joint_bytes, "{mode:?}");
        }
    }

    #[test]
    fn the_rigid_palette_of_the_bind_pose_puts_the_joint_space_vertices_back_on_the_mesh() {
        let rig = demo_rig();
        let inputs = rig.skin_inputs(BlendMode::Rigid).expect("inputs");
        let palette = mat4s(rig.skin_palette(BlendMode::Rigid, &rig.rest_pose()).bytes());
        let floats = f32s(inputs.vertex_bytes());
        let size = rig
            .mesh()
            .positions
            .iter()
            .fold(0f32, |a, p| a.max(p.abs().max_element()));
        for (k, bind) in rig.mesh().positions.iter().enumerate() {
            // What skin_rigid computes, from the bytes alone.
            let word = &inputs.vertex_bytes()[k * 16 + 12..k * 16 + 16];
            let joint = u32::from_ne_bytes([word[0], word[1], word[2], word[3]]);
            let p = Vec3::from_slice(&floats[k * 4..k * 4 + 3]);
            let world = palette[joint as usize].transform_point3(p);
            assert!(
                world.abs_diff_eq(*bind, size * 1e-5),
                "vertex {k}: {world} instead of {bind}"
            );
        }
    }

    #[test]
    fn the_blended_palettes_are_the_pose_times_joint_from_bind() {
        let rig = demo_rig();
        let pose = rig.pose_at_time(0.4, Wrap::Loop);
        let linear = mat4s(rig.skin_palette(BlendMode::Linear, &pose).bytes());
        assert_eq!(linear.len(), rig.joint_count());
        for (j, m) in linear.iter().enumerate() {
            let expected = pose.world_from_joint()[j] * rig.joint_from_bind()[j];
            assert_eq!(*m, expected, "joint {j}");
        }
        // Not the pose itself: that is the rigid palette, for joint-space vertices.
        assert_ne!(linear, pose.world_from_joint());
        let dq = f32s(rig.skin_palette(BlendMode::DualQuat, &pose).bytes());
        for (j, m) in linear.iter().enumerate() {
            let d = DualQuat::from_rigid(m);
            assert_eq!(dq[j * 8..j * 8 + 4], d.real, "joint {j}");
            assert_eq!(dq[j * 8 + 4..j * 8 + 8], d.dual, "joint {j}");
        }
        // The palette skins the bind-space vertices as the CPU reference does.
        let blended = rig.blend_vertices(BlendMode::Linear).expect("vertices");
        let ours = blend::skin_linear(&blended, &linear);
        let reference = rig
            .skin_on_cpu_as(BlendMode::Linear, pose.world_from_joint())
            .expect("cpu");
        assert_eq!(ours, reference);
    }

    #[test]
    fn a_palette_made_again_for_another_pose_is_that_pose_s_palette() {
        let rig = demo_rig();
        let mut palette = rig.skin_palette(BlendMode::DualQuat, &rig.rest_pose());
        let pose = rig.pose_at_frame(7);
        rig.skin_palette_into(&pose, &mut palette);
        assert_eq!(palette, rig.skin_palette(BlendMode::DualQuat, &pose));
    }

    /// The skinned normals are the normals of the skinned surface: for a small triangle
    /// around each vertex, the blended transform's cofactor (linear) or rotation (dual
    /// quaternion) turns the bind-space normal into the normal of the moved triangle.
    #[test]
    fn the_skinned_normals_are_the_moved_surface_s_normals() {
        let rig = demo_rig();
        let pose = rig.pose_at_time(0.7, Wrap::Loop);
        let blended = rig.blend_vertices(BlendMode::Linear).expect("vertices");
        let mut linear = Vec::new();
        rig.linear_palette(pose.world_from_joint(), &mut linear);
        let dq = dualquat::dualquat_palette(&linear);
        let mut worst = (0f32, 0f32);
        for v in blended.iter().step_by(7) {
            // A tiny bind-space triangle at the vertex, moved with the vertex's own weights.
            let p = v.position();
            let size = p.length().max(1.0) * 1e-3;
            let (a, b) = (
                Vec3::new(size, 0.3 * size, 0.0),
                Vec3::new(-0.2 * size, 0.1 * size, size),
            );
            let normal = a.cross(b).normalize();
            let moved = |q: Vec3| {
                let mut u = *v;
                u.position = q.to_array();
                (
                    blend::skin_linear_vertex(&u, &linear),
                    dualquat::skin_dualquat_vertex(&u, &dq),
                )
            };
            let (l0, d0) = moved(p);
            let (la, da) = moved(p + a);
            let (lb, db) = moved(p + b);
            let linear_surface = (la - l0).cross(lb - l0).normalize();
            let dq_surface = (da - d0).cross(db - d0).normalize();
            let l = skin_linear_normal(v, normal, &linear);
            let d = skin_dualquat_normal(v, normal, &dq);
            worst.0 = worst.0.max((l - linear_surface).length());
            worst.1 = worst.1.max((d - dq_surface).length());
        }
        assert!(worst.0 < 2e-2 && worst.1 < 2e-2, "normals off by {worst:?}");
        // And the rigid case, where they are the joint's rotation.
        let one = BlendVertex::new(Vec3::ZERO, &crate::mesh::bind::VertexWeights::rigid(3))
            .expect("vertex");
        let turned = skin_linear_normal(&one, Vec3::Y, &linear);
        let expected = Mat3::from_mat4(linear[3]) * Vec3::Y;
        assert!(turned.abs_diff_eq(expected.normalize(), 1e-5));
    }
}
