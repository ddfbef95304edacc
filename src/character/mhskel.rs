//! A MakeHuman rig (`.mhskel`) over its base mesh.
#![forbid(unsafe_code)]

use std::path::Path;

use super::{Character, CharacterError};

/// Reads the rig at `path`, over `mesh` (`None`: `base.obj` beside it).
pub fn load(path: &Path, mesh: Option<&Path>) -> Result<Character, CharacterError> {
    let _ = mesh;
    Err(CharacterError::invalid(
        &crate::input::shown_path(path),
        "MakeHuman rigs are not read yet",
    ))
}
