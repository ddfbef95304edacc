//! [`RigOptions`]: how a BVH and its mesh meet (the mesh, the binding, the up axis, the scale
//! and offset, the mannequin's detail, the character flags), and the checks that need no file.
//!
//! Read next: [`super::parts`], the rig these options make.

use std::path::{Path, PathBuf};

use super::error::{Ignored, RigError, RigOption};
use super::mannequin_skin::check_detail;
use crate::anim::{BindPose, TranslationMode, UpAxis};
use crate::mesh::bind::{Alignment, BindSource, Offset};
use crate::mesh::{mannequin, obj};

/// `--scale` (mesh units per BVH unit): a millionth to a million. Wide enough for any change of
/// units (millimetres to kilometres is 1e6), narrow enough that the scaled skeleton and its
/// inverse bind matrices stay finite in `f32`: `--scale 1e13` made a determinant of 1e39 (an
/// infinite inverse, NaN in every vertex of `skin --rest`), `--scale 1e-30` one of 1e-90.
pub(crate) const SCALES: std::ops::RangeInclusive<f32> = 1e-6..=1e6;

/// How a BVH and its mesh meet. Each field is the command-line flag of the same name
/// (`vkskin bind --help` says more), and its errors name that flag.
#[derive(Clone, Debug, PartialEq)]
pub struct RigOptions {
    /// The OBJ mesh (Y-up); `None`: the mannequin made for the skeleton.
    pub mesh: Option<PathBuf>,
    /// Where each vertex's joint comes from.
    pub bind: BindSource,
    /// The BVH's up axis; `None` guesses it from the rest pose.
    pub up: Option<UpAxis>,
    /// Mesh units per BVH unit.
    pub scale: f32,
    /// Where the turned and scaled skeleton goes.
    pub offset: Offset,
    /// Triangles of the mannequin (used when `mesh` is `None`).
    pub detail: usize,
    /// The mannequin as one low-poly prism per bone instead of a smooth surface
    /// ([`mannequin::build_prisms_in_pose`]): the far levels of detail of a crowd.
    pub prisms: bool,
    /// How position channels combine with OFFSET (used by [`Rig::load`](super::Rig::load)).
    pub translation: TranslationMode,
    /// OBJ groups whose triangles are left out: `name`, or `prefix*`.
    pub hide: Vec<String>,
    /// The pose the mesh is bound in. `Auto`: for the mannequin, the rest pose when it is a
    /// plausible figure, else the first frame that is ([`Clip::bind_pose`](crate::anim::Clip::bind_pose)); an OBJ (made
    /// for the rest pose, as MakeHuman's are) keeps the rest pose unless a frame is asked for.
    pub bind_pose: BindPose,
    /// The character's rig for an OBJ `mesh` (`--skeleton`): a MakeHuman `.mhskel`, or a BVH
    /// whose rest pose is the mesh's. With it, or with a `.glb`/`.gltf`/`.mhskel` as `mesh`, the
    /// mesh is a [`crate::character::Character`] and the clip is retargeted onto it.
    pub skeleton: Option<PathBuf>,
    /// Whether a clip is retargeted onto the character (`--retarget auto|off`).
    pub retarget: crate::retarget::Retargeting,
    /// A JSON file mapping the clip's joints onto the character's (`--map FILE.json`).
    pub map: Option<PathBuf>,
    /// glTF: the node whose skinned mesh to take (`--node`).
    pub node: Option<String>,
    /// No mannequin (when `mesh` is `None`): the rig is the skeleton alone, with an empty mesh,
    /// placed as the mannequin would be. For what needs only the joints (`vkskin export
    /// --skeleton-only`), without the tens of milliseconds the mannequin takes to build.
    pub skeleton_only: bool,
}

impl Default for RigOptions {
    /// The mannequin, bound automatically, up axis guessed, no scale, automatic offset.
    fn default() -> Self {
        RigOptions {
            mesh: None,
            bind: BindSource::Auto,
            up: None,
            scale: 1.0,
            offset: Offset::Auto,
            detail: mannequin::DEFAULT_TRIANGLES,
            prisms: false,
            translation: TranslationMode::Auto,
            hide: Vec::new(),
            bind_pose: BindPose::Auto,
            skeleton: None,
            retarget: crate::retarget::Retargeting::Auto,
            map: None,
            node: None,
            skeleton_only: false,
        }
    }
}

impl RigOptions {
    /// Checks what needs no file: a positive scale, a detail the mannequin can make.
    pub fn check(&self) -> Result<(), RigError> {
        // A NaN is outside every range.
        if !SCALES.contains(&self.scale) {
            return Err(RigError::Scale(self.scale));
        }
        if self.mesh.is_none() {
            check_detail(self.detail)?;
        }
        if self.hide.len() > obj::MAX_HIDE_PATTERNS {
            return Err(RigError::TooManyHides(self.hide.len()));
        }
        self.check_character_flags()
    }

    /// Refuses a flag that would be silently ignored: the retargeting flags without a
    /// character, the placing and binding flags with one (a character carries its own frame
    /// and weights; the clip is retargeted onto it, not placed in it).
    fn check_character_flags(&self) -> Result<(), RigError> {
        let refuse = |option: RigOption, reason: Ignored| Err(RigError::Ignored { option, reason });
        let mesh = self.mesh.as_deref();
        let mesh_is_character = mesh.is_some_and(crate::character::is_character_file);
        if !self.is_character() {
            for (option, given) in [
                (RigOption::Map, self.map.is_some()),
                (RigOption::Node, self.node.is_some()),
                (
                    RigOption::RetargetOff,
                    self.retarget == crate::retarget::Retargeting::Off,
                ),
            ] {
                if given {
                    return refuse(option, Ignored::NoCharacter);
                }
            }
            return Ok(());
        }
        if let (true, Some(_)) = (mesh_is_character, &self.skeleton) {
            return refuse(
                RigOption::Skeleton,
                Ignored::OwnSkeleton {
                    mesh: crate::input::shown_path(mesh.unwrap_or(Path::new(""))),
                },
            );
        }
        let gltf = mesh.and_then(crate::character::extension);
        if self.node.is_some() && !matches!(gltf.as_deref(), Some("glb" | "gltf")) {
            return refuse(RigOption::Node, Ignored::NotGltf);
        }
        // An OBJ with a BVH skeleton is placed as an OBJ is (`up`, `scale`, `offset`, `bind`);
        // every other character is its own frame and weights.
        let bvh_skeleton = self
            .skeleton
            .as_deref()
            .and_then(crate::character::extension)
            .is_some_and(|e| e == "bvh");
        if !bvh_skeleton {
            for (option, given) in [
                (RigOption::Up, self.up.is_some()),
                (RigOption::Scale, self.scale != 1.0),
                (RigOption::Offset, self.offset != Offset::Auto),
                (RigOption::Bind, self.bind != BindSource::Auto),
                (RigOption::BindPose, self.bind_pose != BindPose::Auto),
            ] {
                if given {
                    return refuse(option, Ignored::OwnFrame);
                }
            }
        }
        Ok(())
    }

    /// Whether the mesh is a character of its own skeleton (a `.glb`, `.gltf` or `.mhskel`
    /// mesh, or `--skeleton`), which the clip is retargeted onto.
    pub fn is_character(&self) -> bool {
        self.skeleton.is_some()
            || self
                .mesh
                .as_deref()
                .is_some_and(crate::character::is_character_file)
    }

    /// The alignment part of the options.
    pub fn alignment(&self) -> Alignment {
        Alignment {
            up: self.up,
            scale: self.scale,
            offset: self.offset,
        }
    }
}
