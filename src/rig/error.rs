//! What making or posing a [`super::Rig`] can fail with ([`RigError`], one line each naming
//! the file) and what it accepts but is worth telling ([`RigWarning`]). The library never
//! prints: a program shows these.
//!
//! **No command-line flag in these texts.** An engine calling the library has no `--scale`
//! to give, so each text states the problem in the library's words, naming the
//! [`RigOptions`](super::RigOptions) field where that helps (`RigOptions::scale`). The
//! program (`src/cli/hint.rs`), which knows which flag set which field, prints its own line
//! with the flag; the variants carry the fields it needs to write that line.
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
    /// An option that does not go with the others and would be silently ignored: a
    /// character's option without a character, or a placing option with one.
    #[error("{}", ignored_text(*.option, .reason))]
    Ignored {
        /// The option given.
        option: RigOption,
        /// Why it does not apply.
        reason: Ignored,
    },
    /// A character that could not be read ([`crate::character`]).
    #[error("{0}")]
    Character(#[from] crate::character::CharacterError),
    /// A clip that could not be retargeted onto the character ([`crate::retarget`]).
    #[error("{0}")]
    Retarget(#[from] crate::retarget::RetargetError),
    /// A scale (mesh units per BVH unit) outside 1e-6 to 1e6, where the scaled skeleton and its
    /// inverse bind matrices would not stay finite in `f32`.
    #[error(
        "a scale of {} (RigOptions::scale): must be 1e-6 to 1e6 mesh units per BVH unit",
        crate::input::compact_f32(*.0)
    )]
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
        "a mannequin detail of {0} triangles (RigOptions::detail): the mannequin takes \
         {MIN_DETAIL} to {max} triangles",
        max = mannequin::MAX_TRIANGLES
    )]
    Detail(usize),
    /// The BVH could not be read or parsed.
    #[error(transparent)]
    Bvh(#[from] BvhError),
    /// The bind pose asked for cannot be had (a frame past the clip's end, ...).
    #[error("{file}: {message} (the bind pose asked for, RigOptions::bind_pose)")]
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
        "{file}: {joints} joints; the mannequin is built for at most {max} (give a mesh of its \
         own)",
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
        "{0} hide patterns (RigOptions::hide); at most {max} are taken (a trailing * matches \
         many groups)",
        max = obj::MAX_HIDE_PATTERNS
    )]
    TooManyHides(usize),
    /// `hide` matched every triangle.
    #[error("{file}: hiding the groups the hide patterns match left no triangles")]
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
    #[error("{mesh}: the {mode} blend mode: {message}; use rigid skinning (BlendMode::Rigid)")]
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
    /// The up axis was guessed without confidence (in the bind pose); `RigOptions::up` sets
    /// it, or a bind pose where the figure stands.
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
    /// The bind pose is no plausible figure: asked for, or the rest pose `BindPose::Auto`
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
                f.write_str(&size_fix(*scale))
            }
            RigWarning::HideMatchedNothing {
                file,
                patterns,
                count,
                groups,
            } => write!(
                f,
                "{file}: the hide {} {patterns} {} no group; the groups are: {groups}",
                if *count == 1 { "pattern" } else { "patterns" },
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
        Some(f) => format!(
            "the up axis to Y or Z (RigOptions::up), or the bind pose to frame {f}, where it \
             stands (RigOptions::bind_pose)"
        ),
        None => "the up axis to Y or Z (RigOptions::up)".to_string(),
    }
}

/// A [`RigWarning::SizeMismatch`]'s advice: the scale that makes the sizes agree, or, when
/// that scale is outside what [`RigOptions::scale`](super::RigOptions::scale) takes (a mesh
/// 1e20 units tall), the units to check.
pub fn size_fix(scale: f32) -> String {
    // A suggestion the options would refuse is no help.
    if SCALES.contains(&scale) {
        format!(
            "try a scale of {scale:.4} mesh units per BVH unit (RigOptions::scale) and an offset \
             (RigOptions::offset)"
        )
    } else {
        format!(
            "the scale (RigOptions::scale) would have to be {scale:.1e}, outside its 1e-6 to \
             1e6: check the mesh's units"
        )
    }
}

/// An option of [`RigOptions`](super::RigOptions) that a [`RigError::Ignored`] names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RigOption {
    /// `RigOptions::map`: a humanoid map of the character's bones.
    Map,
    /// `RigOptions::node`: the node of a glTF mesh.
    Node,
    /// `RigOptions::retarget` set to [`Retargeting::Off`](crate::retarget::Retargeting::Off).
    RetargetOff,
    /// `RigOptions::skeleton`: the skeleton an OBJ is rigged with.
    Skeleton,
    /// `RigOptions::up`: the clip's up axis.
    Up,
    /// `RigOptions::scale`, other than 1.
    Scale,
    /// `RigOptions::offset`, other than `Auto`.
    Offset,
    /// `RigOptions::bind`, other than `Auto`.
    Bind,
    /// `RigOptions::bind_pose`, other than `Auto`.
    BindPose,
}

impl fmt::Display for RigOption {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            RigOption::Map => "a humanoid map (RigOptions::map)",
            RigOption::Node => "a node (RigOptions::node)",
            RigOption::RetargetOff => "retargeting off (RigOptions::retarget)",
            RigOption::Skeleton => "a skeleton (RigOptions::skeleton)",
            RigOption::Up => "an up axis (RigOptions::up)",
            RigOption::Scale => "a scale (RigOptions::scale)",
            RigOption::Offset => "an offset (RigOptions::offset)",
            RigOption::Bind => "a binding (RigOptions::bind)",
            RigOption::BindPose => "a bind pose (RigOptions::bind_pose)",
        })
    }
}

/// Why a [`RigError::Ignored`]'s option does not apply.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Ignored {
    /// The option applies to a character of its own skeleton, and there is none.
    NoCharacter,
    /// A skeleton for a mesh that is a character with a skeleton of its own.
    OwnSkeleton {
        /// The character's file, shortened.
        mesh: String,
    },
    /// A node for a mesh that is not glTF.
    NotGltf,
    /// A placing or binding option for a character of its own skeleton, which is drawn in
    /// its own frame with its own weights.
    OwnFrame,
}

fn ignored_text(option: RigOption, reason: &Ignored) -> String {
    match reason {
        Ignored::NoCharacter => format!(
            "{option} applies to a character of its own skeleton (a glTF or MakeHuman mesh, or \
             a skeleton given with the mesh): without one the mesh is made for the clip"
        ),
        Ignored::OwnSkeleton { mesh } => format!(
            "{option} gives an OBJ its rig, but {mesh} is a character with a skeleton of its \
             own: leave the skeleton out"
        ),
        Ignored::NotGltf => format!("{option} names a node of a glTF mesh (.glb or .gltf)"),
        Ignored::OwnFrame => format!(
            "{option} does not apply to a character with a skeleton of its own: it is drawn in \
             its own frame with its own weights, and the clip is retargeted onto it"
        ),
    }
}
