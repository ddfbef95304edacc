//! The character's skin: OBJ loading, binding each vertex to a joint, the preparation step (each
//! vertex into its joint's space), the CPU reference skinning, and a mannequin for any skeleton.
#![forbid(unsafe_code)]

/// A vertex as the GPU stores it: its position in its joint's space (the result of the
/// preparation step) and the index of that joint. Uploaded once; the vertex shader computes
/// `world = joints[joint] * vec4(position, 1)`.
///
/// Mirrors the vertex input of `shaders/skin.vert` (location 0: position, location 1: joint).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SkinVertex {
    pub position: [f32; 3],
    pub joint: u32,
}

const _: () = assert!(std::mem::size_of::<SkinVertex>() == 16);
