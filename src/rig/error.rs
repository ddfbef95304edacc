//! What making or posing a [`super::Rig`] can fail with ([`RigError`], one line each naming
//! the file) and what it accepts but is worth telling ([`RigWarning`]). The library never
//! prints: a program shows these.
//!
//! Read next: [`super::names`], how the messages shorten the names they quote.

use std::fmt;

use super::load::ratio_text;
use super::mannequin_skin::MIN_DETAIL;
use super::options::SCALES;
use crate::anim::{BvhError, NonFinite};
use crate::mesh::{mannequin, obj, MeshError};

/// What making a [`Rig`](super::Rig) can fail with. One line each, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// Flags that do not go together (one that would be silently ignored).
    #[error("{0}")]
    Flags(String),
    /// A character that could not be read ([`crate::character`]).
    #[error("{0}")]
    Character(#[from] crate::character::CharacterError),
    /// A clip that could not be retargeted onto the character ([`crate::retarget`]).
    #[error("{0}")]
    Retarget(#[from] crate::retarget::RetargetError),
    /// A scale (mesh units per BVH unit) outside 1e-6 to 1e6, where the scaled skeleton and its
    /// inverse bind matrices would not stay finite in `f32`.
    #[error("--scale {}: must be 1e-6 to 1e6 (mesh units per BVH unit)", crate::input::compact_f32(*.0))]
    Scale(f32),
    /// The skeleton cannot get a mannequin at this size, or is not finite in the mesh's frame.
    #[error("{file}: {message}")]
    Size {
        /// The clip's file.
        file: String,
        /// What is wrong with its size.
        message: String,
    },
    /// A pose (the bind pose, or one a command asks for) whose joint matrices are not finite:
    /// values that parse but overflow `f32` in the walk ([`crate::anim::NonFinite`]).
    #[error("{file}: {source}")]
    Pose {
        /// The clip's file.
        file: String,
        /// The frame or time, and the first joint that is not finite.
        #[source]
        source: NonFinite,
    },
    /// A mannequin detail (triangles) outside what the mannequin makes.
    #[error(
        "--detail {0}: the mannequin takes {MIN_DETAIL} to {max} triangles",
        max = mannequin::MAX_TRIANGLES
    )]
    Detail(usize),
    /// The BVH could not be read or parsed.
    #[error(transparent)]
    Bvh(#[from] BvhError),
    /// The bind pose asked for cannot be had (a frame past the clip's end, ...).
    #[error("{file}: {message} (--bind-pose)")]
    BindPose {
        /// The clip's file.
        file: String,
        /// Why the pose cannot be had.
        message: String,
    },
    /// The BVH has no joint to bind to.
    #[error("{file}: the BVH has no joints")]
    NoJoints {
        /// The clip's (or the skeleton's) file.
        file: String,
    },
    /// Too many joints for the mannequin ([`mannequin::MAX_JOINTS`]).
    #[error(
        "{file}: {joints} joints; the mannequin is built for at most {max} (give a mesh with --mesh)",
        max = mannequin::MAX_JOINTS
    )]
    TooManyJoints {
        /// The clip's file.
        file: String,
        /// Its joint count.
        joints: usize,
    },
    /// The mesh could not be read.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// More `hide` patterns than [`obj::MAX_HIDE_PATTERNS`].
    #[error(
        "--hide given {0} times; it takes at most {max} patterns (a trailing * matches many groups)",
        max = obj::MAX_HIDE_PATTERNS
    )]
    TooManyHides(usize),
    /// `hide` matched every triangle.
    #[error("{file}: --hide left no triangles")]
    HideLeftNothing {
        /// The mesh's file, or `mannequin`.
        file: String,
    },
    /// The mesh and the skeleton could not be bound.
    #[error("{}{source}", mesh.as_ref().map(|m| format!("{m}: ")).unwrap_or_default())]
    Bind {
        /// The mesh's file (`None` for the mannequin).
        mesh: Option<String>,
        /// Why they could not be bound.
        #[source]
        source: MeshError,
    },
    /// The blended modes' vertex format cannot hold this rig (a joint index past `u16`).
    #[error("{mesh}: --blend {mode}: {message}; use --blend rigid")]
    Blend {
        /// The mesh's file, or `mannequin`.
        mesh: String,
        /// The blend mode's name (`linear`, `dualquat`).
        mode: &'static str,
        /// What the vertex format cannot hold.
        message: String,
    },
}

/// Something accepted but worth telling the user. The library never prints; a program shows
/// these (the CLI prints `warning: ` and the text).
#[derive(Clone, Debug, PartialEq)]
pub enum RigWarning {
    /// A character loader's warning, one line naming the file.
    Character(String),
    /// A BVH parser warning, `FILE:LINE: text` (only from [`Rig::load`](super::Rig::load)).
    Bvh(String),
    /// A weight file gave some of the mesh's vertices no weight on this skeleton's joints.
    Unweighted {
        /// The weight file.
        file: String,
        /// Vertices without a weight (bound to the nearest bone instead).
        count: usize,
        /// The mesh's vertices.
        vertices: usize,
    },
    /// A weight file names bones that are not joints of the skeleton.
    UnknownBones {
        /// The weight file.
        file: String,
        /// Bones that are not joints (ignored).
        count: usize,
    },
    /// The up axis was guessed without confidence (in the bind pose); `--up` sets it, or a
    /// bind pose where the figure stands.
    UpUnsure {
        /// The clip's file.
        file: String,
        /// The axis guessed (`+Y`, `+Z`, ...).
        up: String,
        /// Why the guess is unsure.
        doubt: String,
        /// A frame where the figure stands, to suggest as the bind pose
        /// ([`Clip::suggested_bind_frame`](crate::anim::Clip::suggested_bind_frame)).
        frame: Option<usize>,
    },
    /// The bind pose is no plausible figure: asked for, or the rest pose `--bind-pose auto`
    /// kept because no frame it tried was one either.
    NotAFigure {
        /// The clip's file.
        file: String,
        /// The pose: `rest`, `frame N`.
        pose: String,
        /// Why it is no plausible figure.
        why: String,
        /// A frame to suggest as the bind pose instead.
        frame: Option<usize>,
    },
    /// The mesh does not fit the skeleton: their heights differ by more than 0.8 to 1.5 times
    /// (a mesh in metres on a clip in centimetres), or they share less than half of the
    /// taller one's height (MakeHuman's proxy, centred on its origin, on a CMU clip standing on
    /// the ground). Bones fall outside the body, joints get no vertex, and the figure tears.
    SizeMismatch {
        /// The mesh's file.
        mesh: String,
        /// The mesh's height over the skeleton's (in the mesh's frame).
        ratio: f32,
        /// The fraction of the taller one's height the two share.
        shared: f32,
        /// The scale (mesh units per BVH unit) that makes the sizes agree.
        scale: f32,
        /// Joints that got no vertex.
        empty_joints: usize,
        /// The skeleton's joints.
        joints: usize,
    },
    /// `hide` patterns that matched no group of the mesh (a typo, most often).
    HideMatchedNothing {
        /// The mesh's file, or `mannequin`.
        file: String,
        /// The first few of them, quoted.
        patterns: String,
        /// How many there are.
        count: usize,
        /// The groups the mesh has, the first few, shortened.
        groups: String,
    },
}

impl fmt::Display for RigWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RigWarning::Character(w) => write!(f, "{w}"),
            RigWarning::Bvh(text) => f.write_str(text),
            RigWarning::Unweighted {
                file,
                count,
                vertices,
            } => write!(
                f,
                "{file}: {count} of {vertices} vertices have no weight on this skeleton's \
                 joints; they are bound to the nearest bone"
            ),
            RigWarning::UnknownBones { file, count } => write!(
                f,
                "{file}: {count} bones are not joints of the skeleton and were ignored"
            ),
            RigWarning::UpUnsure {
                file,
                up,
                doubt,
                frame,
            } => write!(
                f,
                "{file}: the up axis was guessed as {up}, but not with confidence ({doubt}); \
                 if the figure lies down, set {}",
                figure_fixes(*frame)
            ),
            RigWarning::NotAFigure {
                file,
                pose,
                why,
                frame,
            } => write!(
                f,
                "{file}: the bind pose ({pose}) is not a plausible figure ({why}); if the figure \
                 lies down or looks wrong, set {}",
                figure_fixes(*frame)
            ),
            RigWarning::SizeMismatch {
                mesh,
                ratio,
                shared,
                scale,
                empty_joints,
                joints,
            } => {
                write!(
                    f,
                    "{mesh}: the mesh does not fit the skeleton (it is {} times the \
                     skeleton's height, and they share {:.0}% of their height); {empty_joints} \
                     of {joints} joints got no vertex, so the figure may tear: ",
                    ratio_text(*ratio),
                    shared * 100.0
                )?;
                // A suggestion --scale would refuse is no help (a mesh 1e20 units tall).
                if SCALES.contains(scale) {
                    write!(
                        f,
                        "try --scale {scale:.4} (mesh units per BVH unit) and --offset X,Y,Z"
                    )
                } else {
                    write!(
                        f,
                        "--scale would have to be {scale:.1e}, outside its 1e-6 to 1e6: check \
                         the mesh's units"
                    )
                }
            }
            RigWarning::HideMatchedNothing {
                file,
                patterns,
                count,
                groups,
            } => write!(
                f,
                "{file}: --hide {patterns} {} no group; the groups are: {groups}",
                if *count == 1 { "matches" } else { "match" }
            ),
        }
    }
}

/// The two fixes for a figure that lies down or looks wrong, as the warnings name them: the up
/// axis, and a bind pose where the figure stands (`frame`, from
/// [`Clip::suggested_bind_frame`](crate::anim::Clip::suggested_bind_frame); a clip without frames has only the first).
pub fn figure_fixes(frame: Option<usize>) -> String {
    match frame {
        Some(f) => format!("--up y|z, or --bind-pose frame:{f} (bind in a frame where it stands)"),
        None => "--up y|z".to_string(),
    }
}
