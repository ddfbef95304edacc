//! The character's skin: OBJ loading, binding each vertex to a joint, the preparation step (each
//! vertex into its joint's space), the CPU reference skinning, and a mannequin for any skeleton.
//!
//! Read in this order: [`obj`] (the file: positions, triangles, groups), [`bind`] (the BVH brought
//! into the mesh's frame, then every vertex given one joint), [`cpu_skin`] (preparation once,
//! then per frame world vertex = joint matrix × joint-space vertex, and the flat normals: the
//! reference the GPU is tested against), [`mannequin`] (a skin for a BVH that came without one).
//!
//! No Vulkan here: engines can take this module alone.
#![forbid(unsafe_code)]

pub mod bind;
pub mod blend;
pub mod blend8;
pub mod bounds;
pub mod cpu_skin;
pub mod dualquat;
pub mod heat;
pub mod mannequin;
pub mod obj;
pub mod tube;

pub use bind::{Alignment, BindSource, Binding, Offset, Source, VertexWeights};
pub use blend::BlendVertex;
pub use obj::Mesh;

/// A vertex as the GPU stores it: its position in its joint's space (the result of the
/// preparation step) and the index of that joint. Uploaded once; the vertex shader computes
/// `world = joints[joint] * vec4(position, 1)`.
///
/// Mirrors the vertex input of `shaders/skin.vert` (location 0: position, location 1: joint).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SkinVertex {
    /// The position in its joint's space (the preparation step's result).
    pub position: [f32; 3],
    /// The joint's index: which palette matrix moves the vertex.
    pub joint: u32,
}

const _: () = assert!(std::mem::size_of::<SkinVertex>() == 16);

/// Everything that can go wrong reading a mesh or a weight file, or binding one to a skeleton.
/// Every variant names the file; parse errors also carry the 1-based line (and column for JSON).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// The file could not be read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The file could not be read: missing, a folder, a device, over the size limit.
    #[error("{0}")]
    Input(#[from] crate::input::InputError),
    /// A malformed line: bad number, bad face, an index out of range, a non-finite coordinate.
    #[error("{file}:{line}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// The 1-based line.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// The file parsed but holds no triangle to draw.
    #[error("{file}: no triangles ({vertices} vertices, but no face with 3 or more corners)")]
    NoTriangles {
        /// The file.
        file: String,
        /// The vertices it has.
        vertices: usize,
    },
    /// More vertices than a `u32` index (what the GPU index buffer holds) can address.
    #[error(
        "{file}: {count} vertices, more than a 32-bit index can address ({})",
        u32::MAX
    )]
    TooManyVertices {
        /// The file.
        file: String,
        /// Its vertex count.
        count: usize,
    },
    /// A MakeHuman `.mhw` weight file that is not the expected JSON, or that names vertices the
    /// mesh does not have. `line` is 0 where the problem is not tied to one line.
    #[error("{file}:{line}:{column}: {message}")]
    Weights {
        /// The weight file.
        file: String,
        /// The 1-based line (0: not tied to one).
        line: usize,
        /// The 1-based column.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A mesh and a skeleton that cannot be bound (no joints, a group binding with a vertex in
    /// no joint's group, ...).
    #[error("{0}")]
    Bind(String),
    /// Bone heat ([`heat::weights`]) refused the mesh or could not solve it.
    #[error("{0}")]
    Heat(#[from] heat::HeatError),
}

/// Results of this layer.
pub type Result<T, E = MeshError> = std::result::Result<T, E>;
