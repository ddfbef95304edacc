//! A skinned glTF 2.0 character (`.glb`, or `.gltf` with its buffers beside it).
#![forbid(unsafe_code)]

use std::path::Path;

use super::{Character, CharacterError};

/// Reads the skinned mesh of `node` (by name; `None`: the first node with a mesh and a skin).
pub fn load(path: &Path, node: Option<&str>) -> Result<Character, CharacterError> {
    let _ = node;
    Err(CharacterError::invalid(
        &crate::input::shown_path(path),
        "glTF characters are not read yet",
    ))
}
