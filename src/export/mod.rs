//! Out to other programs: the rig as a glTF 2.0 file ([`gltf`]).
//!
//! A [`Rig`](crate::rig::Rig) is a character (a mesh, its skeleton in the bind pose, its
//! weights) bound to a clip, retargeted first when the clip was made for another skeleton: all
//! an export needs. The functions here return bytes and write nothing; `vkskin export` writes
//! them atomically, as every output.

pub mod gltf;

pub use gltf::{
    export_character_glb, export_glb, export_gltf, ExportError, ExportOptions, Keys, Written,
};
