//! A character: a BVH clip, a mesh (or the mannequin) bound to its skeleton, and the one matrix
//! that brings the BVH into the mesh's frame. Everything a program needs between "two files"
//! and "a palette to upload", with no Vulkan in it.
//!
//! ```no_run
//! use vkskin::rig::{Rig, RigOptions};
//! # fn demo() -> Result<(), vkskin::rig::RigError> {
//! // The mannequin around examples/walk.bvh, up axis guessed, bound, prepared.
//! let rig = Rig::load("examples/walk.bvh".as_ref(), &RigOptions::default())?;
//! // Upload once: rig.vertices() (joint-space) and rig.indices().
//! let mut palette = Vec::new();
//! rig.palette_at_time(0.5, vkskin::anim::Wrap::Loop, &mut palette);
//! // Per frame: write `palette` (one mesh_from_joint matrix per joint) and draw.
//! # Ok(()) }
//! ```
//!
//! The steps, in the order [`Rig::from_clip`] takes them:
//!
//! 1. the mesh: an OBJ (with `--hide` groups dropped), or the mannequin built around the
//!    skeleton;
//! 2. the alignment: `mesh_from_bvh` ([`Alignment`]: up axis onto +Y, scale, offset);
//! 3. the binding: one joint per vertex ([`bind::bind`]), against the rest pose in the mesh's
//!    frame;
//! 4. the preparation: every vertex into its joint's space ([`cpu_skin::prepare`]), once.
//!
//! Per frame only the palette changes: [`Rig::palette_at_time`] walks the hierarchy and
//! premultiplies `mesh_from_bvh`. That premultiply is applied here and nowhere else, so a
//! program that takes its palette from a `Rig` cannot misplace the figure by forgetting it.
#![forbid(unsafe_code)]

use std::fmt;
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};

use crate::anim::{
    bvh, BindPose, BvhError, Clip, NonFinite, PoseAt, Skeleton, TranslationMode, UpAxis, Wrap,
};
use crate::mesh::bind::{self, Alignment, BindSource, Binding, Offset, VertexWeights};
use crate::mesh::blend::{self, BlendMode, BlendVertex};
use crate::mesh::bounds::SupportPoints;
use crate::mesh::dualquat::{self, DualQuat};
use crate::mesh::{cpu_skin, mannequin, obj, Mesh, MeshError, SkinVertex};

/// The mesh's frame is Y-up (the BVH is turned into it).
pub const UP: Vec3 = Vec3::Y;

/// Bytes of one palette entry as the GPU reads it: a column-major 4×4 matrix of `f32`. A frame
/// of GPU skinning writes `joints × JOINT_MATRIX_BYTES` and nothing else.
pub const JOINT_MATRIX_BYTES: usize = std::mem::size_of::<Mat4>();
const _: () = assert!(JOINT_MATRIX_BYTES == 64);

/// Bytes of one [`SkinVertex`] (three `f32` and a `u32` joint index): what a frame of CPU
/// skinning writes per vertex.
pub const SKIN_VERTEX_BYTES: usize = std::mem::size_of::<SkinVertex>();
const _: () = assert!(SKIN_VERTEX_BYTES == 16);

/// The mesh's height over its skeleton's (rest pose, joints and End Sites, in the mesh's frame)
/// that [`Rig`] accepts without a [`RigWarning::SizeMismatch`]. A body that fits its skeleton
/// is about as tall as it (MakeHuman's bodies and their own skeletons: 1.00 to 1.06; the soles
/// below the ankles and the scalp above the head's End Site add a little); MakeHuman's proxy
/// on a CMU clip is 0.66 of it, and 17 of 31 joints get no vertex.
pub const FIT_HEIGHT: std::ops::RangeInclusive<f32> = 0.8..=1.5;

/// The fewest triangles the mannequin is made with.
pub const MIN_DETAIL: usize = 64;

/// `--scale` (mesh units per BVH unit): a millionth to a million. Wide enough for any change of
/// units (millimetres to kilometres is 1e6), narrow enough that the scaled skeleton and its
/// inverse bind matrices stay finite in `f32`: `--scale 1e13` made a determinant of 1e39 (an
/// infinite inverse, NaN in every vertex of `skin --rest`), `--scale 1e-30` one of 1e-90.
pub const SCALES: std::ops::RangeInclusive<f32> = 1e-6..=1e6;

/// The sizes (the largest extent of the skeleton in the mesh's frame, after `--scale`) the
/// mannequin is built for: 1e-12 to 1e12 mesh units. The mannequin itself is made at the same
/// relative detail at any size (`mesh::mannequin` works in units of the skeleton's own size),
/// but below and above this the mesh's own numbers leave `f32`'s comfortable range: a triangle's
/// squared edge (1e-24 to 1e24 here) must stay a normal number for the normals and the binding.
pub const MANNEQUIN_SIZES: std::ops::RangeInclusive<f32> = 1e-12..=1e12;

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
    /// How position channels combine with OFFSET (used by [`Rig::load`]).
    pub translation: TranslationMode,
    /// OBJ groups whose triangles are left out: `name`, or `prefix*`.
    pub hide: Vec<String>,
    /// The pose the mesh is bound in. `Auto`: for the mannequin, the rest pose when it is a
    /// plausible figure, else the first frame that is ([`Clip::bind_pose`]); an OBJ (made
    /// for the rest pose, as MakeHuman's are) keeps the rest pose unless a frame is asked for.
    pub bind_pose: BindPose,
    /// The character's rig for an OBJ `mesh` (`--skeleton`): a MakeHuman `.mhskel`, or a BVH
    /// whose rest pose is the mesh's. With it, or with a `.glb`/`.gltf`/`.mhskel` as `mesh`, the
    /// mesh is a [`crate::character::Character`] and the clip is retargeted onto it.
    pub skeleton: Option<PathBuf>,
    /// `--retarget auto|off` and `--map FILE.json`.
    pub retarget: crate::retarget::Retargeting,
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
        let refuse = |message: String| Err(RigError::Flags(message));
        let mesh = self.mesh.as_deref();
        let mesh_is_character = mesh.is_some_and(crate::character::is_character_file);
        if !self.is_character() {
            for (flag, given) in [
                ("--map", self.map.is_some()),
                ("--node", self.node.is_some()),
                (
                    "--retarget off",
                    self.retarget == crate::retarget::Retargeting::Off,
                ),
            ] {
                if given {
                    return refuse(format!(
                        "{flag} applies to a character of its own skeleton (--mesh C.glb, \
                         C.gltf or R.mhskel, or --skeleton): without one the mesh is made for \
                         the clip"
                    ));
                }
            }
            return Ok(());
        }
        if let (true, Some(_)) = (mesh_is_character, &self.skeleton) {
            return refuse(format!(
                "--skeleton gives an OBJ its rig, but {} is a character with a skeleton of its \
                 own: leave --skeleton out",
                crate::input::shown_path(mesh.unwrap_or(Path::new("")))
            ));
        }
        let gltf = mesh.and_then(crate::character::extension);
        if self.node.is_some() && !matches!(gltf.as_deref(), Some("glb" | "gltf")) {
            return refuse("--node names a node of a glTF mesh (--mesh C.glb or C.gltf)".into());
        }
        // An OBJ with a BVH skeleton is placed as an OBJ is (`--up`, `--scale`, `--offset`,
        // `--bind`); every other character is its own frame and weights.
        let bvh_skeleton = self
            .skeleton
            .as_deref()
            .and_then(crate::character::extension)
            .is_some_and(|e| e == "bvh");
        if !bvh_skeleton {
            for (flag, given) in [
                ("--up", self.up.is_some()),
                ("--scale", self.scale != 1.0),
                ("--offset", self.offset != Offset::Auto),
                ("--bind", self.bind != BindSource::Auto),
                ("--bind-pose", self.bind_pose != BindPose::Auto),
            ] {
                if given {
                    return refuse(format!(
                        "{flag} does not apply to a character with a skeleton of its own: it is \
                         drawn in its own frame with its own weights, and the clip is \
                         retargeted onto it"
                    ));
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

/// The mannequin for `skeleton`, with `options.detail` triangles, turned and scaled as
/// `options` say, and the `mesh_from_bvh` it was built with. It is made around the skeleton
/// itself, so there is nothing to centre on: `options.offset` moves it only when fixed.
///
/// `bvh_world` is the pose it is built around (every joint's world matrix in the BVH's frame:
/// `skeleton.rest_world()`, or the bind pose [`Clip::bind_pose`] chose); the up axis is
/// guessed in that pose.
///
/// `file` names the skeleton's file in the errors: a skeleton too small or too large for the
/// mannequin ([`MANNEQUIN_SIZES`]) or a pose that is not finite.
pub fn mannequin_for(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    options: &RigOptions,
    file: &str,
) -> Result<(Mesh, Mat4), RigError> {
    let m = mannequin_frame(skeleton, bvh_world, options, file)?;
    Ok((
        mannequin::build_in_pose(skeleton, bvh_world, m, options.detail),
        m,
    ))
}

/// The checks the mannequin needs, and the `mesh_from_bvh` it is built in.
fn mannequin_frame(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    options: &RigOptions,
    file: &str,
) -> Result<Mat4, RigError> {
    check_detail(options.detail)?;
    if skeleton.is_empty() {
        return Err(RigError::NoJoints {
            file: file.to_string(),
        });
    }
    check_mannequin_joints(skeleton, file)?;
    let m = options
        .alignment()
        .mesh_from_bvh_in(skeleton, bvh_world, None);
    check_mannequin_size(skeleton, bvh_world, m, options.scale, file)?;
    Ok(m)
}

/// Refuses a skeleton whose joints (and End Sites), in the pose `bvh_world` brought into the
/// mesh's frame by `mesh_from_bvh`, are not all finite, or whose size is outside
/// [`MANNEQUIN_SIZES`]: the mannequin's grid is sized relative to that size, and a size that
/// is not a comfortable `f32` gives no figure. `scale` is only named in the message.
pub fn check_mannequin_size(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    mesh_from_bvh: Mat4,
    scale: f32,
    file: &str,
) -> Result<(), RigError> {
    let world: Vec<Mat4> = bvh_world.iter().map(|w| mesh_from_bvh * *w).collect();
    // The whole matrix: a rotation that overflowed leaves the joint's own position finite but
    // not its bones (nor `min`/`max`, which pass over a NaN).
    if let Some(j) = world.iter().position(|m| !m.is_finite()) {
        return Err(RigError::Size {
            file: file.to_string(),
            message: format!(
                "joint \"{}\" is not a finite point at --scale {scale} (its OFFSETs or channel \
                 values are too large for 32-bit floats)",
                shorten(&skeleton.joints[j].name)
            ),
        });
    }
    let mut points: Vec<Vec3> = world.iter().map(|w| w.w_axis.truncate()).collect();
    points.extend(skeleton.end_site_positions(&world));
    let (lo, hi) = obj::bounds(&points);
    let size = (hi - lo).max_element();
    if size == 0.0 {
        // No --scale helps here: every OFFSET is zero.
        return Err(RigError::Size {
            file: file.to_string(),
            message: "every joint and End Site lies at one point (all OFFSETs are zero): there \
                      is no figure to build a mannequin around (give a mesh with --mesh)"
                .to_string(),
        });
    }
    // An End Site that overflowed (the only points not checked above) makes the size infinite.
    if !(MANNEQUIN_SIZES.contains(&size) && points.iter().all(|p| p.is_finite())) {
        return Err(RigError::Size {
            file: file.to_string(),
            message: format!(
                "the skeleton is {size:e} mesh units across at --scale {scale}; the mannequin is \
                 built for {:e} to {:e} (change --scale, or give a mesh with --mesh)",
                MANNEQUIN_SIZES.start(),
                MANNEQUIN_SIZES.end()
            ),
        });
    }
    Ok(())
}

/// [`mannequin_for`] with the mannequin's own smooth weights (see
/// [`mannequin::build_weighted_in_pose`]), for the blended modes.
fn weighted_mannequin_for(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    options: &RigOptions,
    file: &str,
) -> Result<(Mesh, Mat4, Vec<VertexWeights>), RigError> {
    let m = mannequin_frame(skeleton, bvh_world, options, file)?;
    let (mesh, weights) = if options.prisms {
        mannequin::build_prisms_in_pose(skeleton, bvh_world, m, options.detail)
    } else {
        mannequin::build_weighted_in_pose(skeleton, bvh_world, m, options.detail)
    };
    Ok((mesh, m, weights))
}

/// The character's warnings (as the rig's), its notes (what the file held that vkskin ignores:
/// `render -v` and `view -v` print them), and `--hide` applied to its mesh: what both ways of
/// putting a clip on a character start with.
fn take_character_messages(
    character: &mut crate::character::Character,
    options: &RigOptions,
) -> Result<(Vec<RigWarning>, Vec<String>), RigError> {
    let mut warnings: Vec<RigWarning> = character
        .warnings
        .drain(..)
        .map(RigWarning::Character)
        .collect();
    let notes = std::mem::take(&mut character.notes);
    hide_groups(
        &mut character.mesh,
        &options.hide,
        &character.name,
        &mut warnings,
    )?;
    Ok((warnings, notes))
}

/// Refuses a mannequin detail outside what [`mannequin`] makes.
pub fn check_detail(detail: usize) -> Result<(), RigError> {
    if (MIN_DETAIL..=mannequin::MAX_TRIANGLES).contains(&detail) {
        Ok(())
    } else {
        Err(RigError::Detail(detail))
    }
}

/// Refuses a skeleton with more joints than the mannequin is built for
/// ([`mannequin::MAX_JOINTS`]); `file` names it in the error.
pub fn check_mannequin_joints(skeleton: &Skeleton, file: &str) -> Result<(), RigError> {
    if skeleton.len() <= mannequin::MAX_JOINTS {
        return Ok(());
    }
    Err(RigError::TooManyJoints {
        file: file.to_string(),
        joints: skeleton.len(),
    })
}

/// What making a [`Rig`] can fail with. One line each, naming the file.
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
    #[error("--scale {}: must be 1e-6 to 1e6 (mesh units per BVH unit)", crate::input::compact_f32(*.0))]
    Scale(f32),
    /// The skeleton cannot get a mannequin at this size ([`check_mannequin_size`]), or is not
    /// finite in the mesh's frame.
    #[error("{file}: {message}")]
    Size { file: String, message: String },
    /// A pose (the bind pose, or one a command asks for) whose joint matrices are not finite:
    /// values that parse but overflow `f32` in the walk ([`crate::anim::NonFinite`]).
    #[error("{file}: {source}")]
    Pose {
        file: String,
        #[source]
        source: NonFinite,
    },
    #[error(
        "--detail {0}: the mannequin takes {MIN_DETAIL} to {max} triangles",
        max = mannequin::MAX_TRIANGLES
    )]
    Detail(usize),
    /// The BVH could not be read or parsed.
    #[error(transparent)]
    Bvh(#[from] BvhError),
    /// The BVH has no joint to bind to.
    #[error("{file}: {message} (--bind-pose)")]
    BindPose { file: String, message: String },
    #[error("{file}: the BVH has no joints")]
    NoJoints { file: String },
    /// Too many joints for the mannequin ([`mannequin::MAX_JOINTS`]).
    #[error(
        "{file}: {joints} joints; the mannequin is built for at most {max} (give a mesh with --mesh)",
        max = mannequin::MAX_JOINTS
    )]
    TooManyJoints { file: String, joints: usize },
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
    HideLeftNothing { file: String },
    /// The mesh and the skeleton could not be bound. `mesh` is the mesh's file (`None` for the
    /// mannequin).
    #[error("{}{source}", mesh.as_ref().map(|m| format!("{m}: ")).unwrap_or_default())]
    Bind {
        mesh: Option<String>,
        #[source]
        source: MeshError,
    },
    /// The blended modes' vertex format cannot hold this rig (a joint index past `u16`).
    #[error("{mesh}: --blend {mode}: {message}; use --blend rigid")]
    Blend {
        mesh: String,
        mode: &'static str,
        message: String,
    },
}

/// Something accepted but worth telling the user. The library never prints; a program shows
/// these (the CLI prints `warning: ` and the text).
#[derive(Clone, Debug, PartialEq)]
pub enum RigWarning {
    /// A character loader's warning, one line naming the file.
    Character(String),
    /// A BVH parser warning, `FILE:LINE: text` (only from [`Rig::load`]).
    Bvh(String),
    /// A weight file gave `count` of the mesh's `vertices` no weight on this skeleton's joints.
    Unweighted {
        file: String,
        count: usize,
        vertices: usize,
    },
    /// A weight file has `count` bones that are not joints of the skeleton.
    UnknownBones { file: String, count: usize },
    /// The up axis was guessed without confidence (in the bind pose); `--up` sets it, or a
    /// bind pose where the figure stands: `frame` is the one to suggest
    /// ([`Clip::suggested_bind_frame`]).
    UpUnsure {
        file: String,
        up: String,
        doubt: String,
        frame: Option<usize>,
    },
    /// The bind pose (`pose`: `rest`, `frame N`) is no plausible figure (`why`): asked for, or
    /// the rest pose `--bind-pose auto` kept because no frame it tried was one either; `frame`
    /// is the one to suggest.
    NotAFigure {
        file: String,
        pose: String,
        why: String,
        frame: Option<usize>,
    },
    /// The mesh does not fit the skeleton: their heights differ by more than [`FIT_HEIGHT`]
    /// allows (a mesh in metres on a clip in centimetres), or they share less than half of the
    /// taller one's height (MakeHuman's proxy, centred on its origin, on a CMU clip standing on
    /// the ground). Bones fall outside the body, joints get no vertex, and the figure tears.
    /// `ratio` is the mesh's height over the skeleton's (in the mesh's frame),
    /// `shared` the fraction of height they share, `scale` the `--scale` that makes the sizes
    /// agree.
    SizeMismatch {
        mesh: String,
        ratio: f32,
        shared: f32,
        scale: f32,
        empty_joints: usize,
        joints: usize,
    },
    /// `count` `hide` patterns matched no group of the mesh: `patterns` lists the first few,
    /// quoted; `groups` lists the groups there are (shortened by [`name_list`]).
    HideMatchedNothing {
        file: String,
        patterns: String,
        count: usize,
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
/// [`Clip::suggested_bind_frame`]; a clip without frames has only the first).
pub fn figure_fixes(frame: Option<usize>) -> String {
    match frame {
        Some(f) => format!("--up y|z, or --bind-pose frame:{f} (bind in a frame where it stands)"),
        None => "--up y|z".to_string(),
    }
}

/// The clip's framing: the skinned figure's box over every frame, and the largest box the
/// figure fills in any one frame (what a camera that follows it frames).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipBounds {
    pub min: Vec3,
    pub max: Vec3,
    /// The largest extent of the figure's box, per axis, over the frames.
    pub figure_size: Vec3,
}

/// A clip, its mesh bound and prepared, and how the BVH sits in the mesh's frame.
pub struct Rig {
    name: String,
    clip: Clip,
    mesh: Mesh,
    mesh_name: String,
    mesh_from_bvh: Mat4,
    /// The bind pose in the mesh's frame: the rest pose, or the frame `bind_frame`.
    rest_world: Vec<Mat4>,
    bind_frame: Option<usize>,
    bind_reason: String,
    binding: Binding,
    /// Up to four joints per vertex for the blended modes: the weight file's or bone heat's,
    /// the mannequin's own smooth weights, or else one joint of weight 1 (`binding`'s).
    weights: Vec<VertexWeights>,
    /// Whether the user asked for weights (`weights=FILE`, `smooth`): `--blend auto` is then
    /// linear.
    weighted: bool,
    /// The inverse of every joint's bind-pose matrix in the mesh's frame (the blended palettes
    /// multiply it in: [`blend::linear_palette`]).
    joint_from_bind: Vec<Mat4>,
    vertices: Vec<SkinVertex>,
    indices: Vec<u32>,
    support: SupportPoints,
    warnings: Vec<RigWarning>,
    /// What a character file held that vkskin ignores (textures, materials, MakeHuman's
    /// helper geometry hidden), one line each; `render -v` prints them.
    notes: Vec<String>,
}

impl Rig {
    /// Reads the BVH at `path` and everything `options` names, and binds them. The BVH
    /// parser's warnings are among [`Rig::warnings`].
    pub fn load(path: &Path, options: &RigOptions) -> Result<Rig, RigError> {
        options.check()?;
        let bvh = bvh::load(path)?;
        let parser_warnings = bvh.warnings.clone();
        let clip = Clip::new(bvh, options.translation);
        let mut rig = Rig::from_clip(clip, &crate::input::shown_path(path), options)?;
        let mut warnings: Vec<RigWarning> =
            parser_warnings.into_iter().map(RigWarning::Bvh).collect();
        warnings.append(&mut rig.warnings);
        rig.warnings = warnings;
        Ok(rig)
    }

    /// [`Rig::load`] for a clip already in memory; `name` names it in messages.
    /// (`options.translation` is not used: the clip was made with its own.)
    pub fn from_clip(clip: Clip, name: &str, options: &RigOptions) -> Result<Rig, RigError> {
        options.check()?;
        if options.is_character() {
            let character = load_character(options)?;
            return Rig::from_character(clip, name, character, options);
        }
        let skeleton = &clip.skeleton;
        if skeleton.is_empty() {
            return Err(RigError::NoJoints {
                file: name.to_string(),
            });
        }
        let align = options.alignment();
        // The bind pose: an OBJ was modelled in the skeleton's rest pose, so it keeps that
        // unless a frame is asked for; the mannequin is built around whatever pose `auto`
        // finds to be a standing figure (a flat-star rest pose is not one).
        let choice = match (&options.mesh, options.bind_pose) {
            (Some(_), BindPose::Auto) => BindPose::Rest,
            (_, choice) => choice,
        };
        let pose = clip
            .bind_pose(choice)
            .map_err(|message| RigError::BindPose {
                file: name.to_string(),
                message,
            })?;
        // The bind pose is every vertex's reference: one that overflowed would put NaN in
        // every binding (`--bind-pose frame:N` on a frame of 3e38 degrees).
        let at = pose.frame.map_or(PoseAt::Other, PoseAt::Frame);
        clip.check_finite(at, &pose.world)
            .map_err(|source| RigError::Pose {
                file: name.to_string(),
                source,
            })?;
        let mut warnings = Vec::new();
        // One warning for a doubtful figure: that it is none, else that its up axis is unsure.
        if let Some(why) = &pose.doubt {
            warnings.push(RigWarning::NotAFigure {
                file: name.to_string(),
                pose: pose.name(),
                why: why.clone(),
                frame: clip.suggested_bind_frame(),
            });
        } else if options.up.is_none() {
            let guess = UpAxis::guess_in(skeleton, &pose.world);
            if !guess.confident {
                warnings.push(RigWarning::UpUnsure {
                    file: name.to_string(),
                    up: guess.up.name(),
                    doubt: guess.doubt,
                    frame: clip.suggested_bind_frame(),
                });
            }
        }
        // The mannequin's own smooth weights (an OBJ has none of its own).
        let mut own_weights: Option<Vec<VertexWeights>> = None;
        let (mesh, mesh_name, mesh_from_bvh) = match &options.mesh {
            Some(path) => {
                let file = crate::input::shown_path(path);
                let mut mesh = obj::load(path)?;
                hide_groups(&mut mesh, &options.hide, &file, &mut warnings)?;
                let m = align.mesh_from_bvh_in(skeleton, &pose.world, Some(&mesh));
                (mesh, file, m)
            }
            None if options.skeleton_only => {
                let m = mannequin_frame(skeleton, &pose.world, options, name)?;
                own_weights = Some(Vec::new());
                (Mesh::default(), "no mesh".to_string(), m)
            }
            None => {
                // The mannequin's groups are the joints' names, so `--hide` works on it too
                // (`--hide 'LeftUpLeg*'`: a figure without its left leg).
                check_mannequin_joints(skeleton, name)?;
                let (mut mesh, m, weights) =
                    weighted_mannequin_for(skeleton, &pose.world, options, name)?;
                hide_groups(&mut mesh, &options.hide, "mannequin", &mut warnings)?;
                own_weights = Some(weights);
                (mesh, "mannequin".to_string(), m)
            }
        };
        // The bind pose's palette (the rest pose's unless the clip's rest pose was no figure).
        let mut rest_world = pose.world.clone();
        premultiply(mesh_from_bvh, &mut rest_world);
        // Scaled, it must still be finite (and so must its inverse, which `SCALES` keeps).
        if let Some(j) = rest_world.iter().position(|m| !m.is_finite()) {
            return Err(RigError::Size {
                file: name.to_string(),
                message: format!(
                    "joint \"{}\" is not finite in the mesh's frame at --scale {} (its \
                     {} too large for 32-bit floats at this scale)",
                    shorten(&skeleton.joints[j].name),
                    options.scale,
                    match pose.frame {
                        Some(f) => format!("OFFSETs or frame {f}'s channel values are"),
                        None => "OFFSETs are".to_string(),
                    }
                ),
            });
        }
        let binding =
            bind::bind(&mesh, skeleton, &rest_world, &options.bind).map_err(|source| {
                RigError::Bind {
                    mesh: options.mesh.as_ref().map(|_| mesh_name.clone()),
                    source,
                }
            })?;
        if let BindSource::Weights(file) = &options.bind {
            let file = crate::input::shown_path(file);
            if binding.unweighted > 0 {
                warnings.push(RigWarning::Unweighted {
                    file: file.clone(),
                    count: binding.unweighted,
                    vertices: mesh.positions.len(),
                });
            }
            if !binding.unknown_bones.is_empty() {
                warnings.push(RigWarning::UnknownBones {
                    file,
                    count: binding.unknown_bones.len(),
                });
            }
        }
        if options.mesh.is_some() {
            warnings.extend(size_mismatch(
                &mesh,
                &mesh_name,
                skeleton,
                &pose.world,
                mesh_from_bvh,
                &binding,
                options.scale,
            ));
        }
        // POI: preparation — joint-space vertices, computed once and uploaded once.
        let vertices = cpu_skin::prepare(&mesh, &binding.vertex_joint, &rest_world);
        // The blended modes' weights: what the user asked for, else the mannequin's own, else
        // the rigid binding as one joint of weight 1 (then every mode poses the same).
        let weights = match (&binding.weights, own_weights) {
            (Some(w), _) if options.bind.is_weighted() => w.clone(),
            // The mannequin's own weights go with its groups (their strongest joint is the
            // vertex's group); `--bind nearest` keeps one joint per vertex, as asked.
            (_, Some(w))
                if matches!(options.bind, BindSource::Auto | BindSource::Groups)
                    && w.len() == mesh.positions.len() =>
            {
                w
            }
            _ => binding
                .vertex_joint
                .iter()
                .map(|&j| VertexWeights::rigid(j))
                .collect(),
        };
        let joint_from_bind = blend::joint_from_bind(&rest_world);
        let indices = mesh.triangles.iter().flatten().copied().collect();
        let support = SupportPoints::new(&vertices, skeleton.len());
        Ok(Rig {
            name: name.to_string(),
            clip,
            mesh,
            mesh_name,
            mesh_from_bvh,
            rest_world,
            binding,
            weights,
            weighted: options.bind.is_weighted(),
            joint_from_bind,
            vertices,
            indices,
            support,
            warnings,
            bind_frame: pose.frame,
            bind_reason: pose.reason,
            notes: Vec::new(),
        })
    }

    /// `clip` on `character`: retargeted onto its skeleton (unless the clip is made for it,
    /// joint for joint), and the character's own weights bound in its bind pose. The rig's clip
    /// is then the retargeted one, on the character's skeleton, in the character's frame.
    pub fn from_character(
        clip: Clip,
        name: &str,
        mut character: crate::character::Character,
        options: &RigOptions,
    ) -> Result<Rig, RigError> {
        if clip.skeleton.is_empty() {
            return Err(RigError::NoJoints {
                file: name.to_string(),
            });
        }
        clip.check_every_frame().map_err(|source| RigError::Pose {
            file: name.to_string(),
            source,
        })?;
        let (warnings, notes) = take_character_messages(&mut character, options)?;
        let retarget = crate::retarget::RetargetOptions {
            mode: options.retarget,
            map: options
                .map
                .as_deref()
                .map(crate::retarget::UserMap::load)
                .transpose()?,
        };
        let (clip, _) =
            crate::retarget::onto(&clip, name, &character.skeleton, &character.name, &retarget)?;
        // A pose that overflows now comes from the pair (a character of 1e38 metres), not from
        // the clip alone, which was checked above: name both.
        clip.check_every_frame().map_err(|source| RigError::Pose {
            file: format!("{name} on {}", character.name),
            source,
        })?;
        Ok(Rig::on_character(clip, name, character, warnings, notes))
    }

    /// `clip` on `character` when the clip *is* on the character's own skeleton (a glTF's own
    /// animation, [`crate::character::gltf::animation`]): played exactly as it is, with no
    /// retargeting, no fitted rotation and no lift, so the pose drawn is the clip's. The clip's
    /// joints must be the character's (names, parents, OFFSETs), in the same order; they may
    /// have more channels (position channels on a translated joint). Of `options`, only `hide`
    /// applies.
    pub fn from_character_clip(
        clip: Clip,
        name: &str,
        mut character: crate::character::Character,
        options: &RigOptions,
    ) -> Result<Rig, RigError> {
        let (a, b) = (&clip.skeleton.joints, &character.skeleton.joints);
        let differs = a.len() != b.len()
            || a.iter()
                .zip(b)
                .any(|(x, y)| x.name != y.name || x.parent != y.parent || x.offset != y.offset);
        if clip.skeleton.is_empty() || differs {
            return Err(RigError::Retarget(crate::retarget::RetargetError(format!(
                "{name}: the clip is not on the skeleton of {} (joints, parents or OFFSETs \
                 differ): it must be retargeted",
                character.name
            ))));
        }
        clip.check_every_frame().map_err(|source| RigError::Pose {
            file: name.to_string(),
            source,
        })?;
        let (warnings, notes) = take_character_messages(&mut character, options)?;
        Ok(Rig::on_character(clip, name, character, warnings, notes))
    }

    /// The rig of a clip already on `character`'s skeleton: the character's own weights, bound
    /// in its bind pose (the skeleton's rest pose), in its own frame.
    fn on_character(
        clip: Clip,
        name: &str,
        character: crate::character::Character,
        warnings: Vec<RigWarning>,
        notes: Vec<String>,
    ) -> Rig {
        let crate::character::Character {
            name: mesh_name,
            skeleton,
            mesh,
            weights,
            ..
        } = character;
        let rest_world = skeleton.rest_world();
        let vertex_joint: Vec<u32> = weights.iter().map(VertexWeights::strongest).collect();
        let vertices = cpu_skin::prepare(&mesh, &vertex_joint, &rest_world);
        let joint_from_bind = blend::joint_from_bind(&rest_world);
        let indices = mesh.triangles.iter().flatten().copied().collect();
        let support = SupportPoints::new(&vertices, skeleton.len());
        Rig {
            name: name.to_string(),
            clip,
            mesh,
            mesh_name,
            mesh_from_bvh: Mat4::IDENTITY,
            rest_world,
            binding: Binding {
                vertex_joint,
                source: crate::mesh::Source::Weights,
                weights: Some(weights.clone()),
                unweighted: 0,
                unknown_bones: Vec::new(),
            },
            // Linear by default when some vertex has several joints (a rigid binding of an OBJ
            // on a BVH skeleton stays rigid, with no warning that weights change nothing).
            weighted: weights.iter().any(|w| w.weights[1] > 0.0),
            weights,
            joint_from_bind,
            vertices,
            indices,
            support,
            warnings,
            bind_frame: None,
            bind_reason: "the character's own bind pose".to_string(),
            notes,
        }
    }

    /// The frame the mesh was bound in (`None`: the rest pose) and why that pose was chosen.
    pub fn bind_pose(&self) -> (Option<usize>, &str) {
        (self.bind_frame, &self.bind_reason)
    }

    /// What the character file held that vkskin ignores, one line each (empty for an OBJ or
    /// the mannequin).
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// Puts `notes` before the rig's own: what the clip's file said (a glTF animation's frames
    /// and what it ignored) when the clip came from elsewhere than the character.
    pub fn add_notes(&mut self, mut notes: Vec<String>) {
        notes.append(&mut self.notes);
        self.notes = notes;
    }

    /// The BVH's name in messages (its path, or what [`Rig::from_clip`] was told).
    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn clip(&self) -> &Clip {
        &self.clip
    }

    pub fn skeleton(&self) -> &Skeleton {
        &self.clip.skeleton
    }

    /// Joints of the skeleton: the palette's length.
    pub fn joint_count(&self) -> usize {
        self.clip.skeleton.len()
    }

    /// The mesh as read (or made), in its own frame; hidden groups' triangles left out.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// The mesh's file, or `"mannequin"`.
    pub fn mesh_name(&self) -> &str {
        &self.mesh_name
    }

    /// `mesh_from_bvh`: what every BVH joint matrix is premultiplied by.
    pub fn mesh_from_bvh(&self) -> Mat4 {
        self.mesh_from_bvh
    }

    pub fn binding(&self) -> &Binding {
        &self.binding
    }

    /// Joint-space vertices (the preparation's result), in the mesh's vertex order: upload once.
    pub fn vertices(&self) -> &[SkinVertex] {
        &self.vertices
    }

    /// Three indices per triangle, counter-clockwise.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    /// What was accepted but worth telling (see [`RigWarning`]).
    pub fn warnings(&self) -> &[RigWarning] {
        &self.warnings
    }

    /// Gives the clip back (to make another rig from it without parsing again).
    pub fn into_clip(self) -> Clip {
        self.clip
    }

    /// The bind pose's palette (the rest pose's, unless [`RigOptions::bind_pose`] chose a
    /// frame): mesh_from_joint of every joint, in the mesh's frame.
    pub fn rest_palette(&self) -> &[Mat4] {
        &self.rest_world
    }

    /// The palette at `seconds` (blending frames; `wrap` says what happens past the end):
    /// mesh_from_joint of every joint, what the vertex shader multiplies the joint-space
    /// vertices by.
    pub fn palette_at_time(&self, seconds: f64, wrap: Wrap, out: &mut Vec<Mat4>) {
        self.clip.world_at_time(seconds, wrap, out);
        premultiply(self.mesh_from_bvh, out);
    }

    /// The palette at frame `frame` (clamped to the clip).
    pub fn palette_at_frame(&self, frame: usize, out: &mut Vec<Mat4>) {
        self.clip.world_at_frame(frame, out);
        premultiply(self.mesh_from_bvh, out);
    }

    /// [`Rig::palette_at_time`] for another clip on the same skeleton (a crowd's other clips):
    /// the clip's pose in this rig's mesh frame.
    pub fn clip_palette_at_time(&self, clip: &Clip, seconds: f64, wrap: Wrap, out: &mut Vec<Mat4>) {
        clip.world_at_time(seconds, wrap, out);
        premultiply(self.mesh_from_bvh, out);
    }

    /// [`Rig::palette_at_frame`] for another clip on the same skeleton.
    pub fn clip_palette_at_frame(&self, clip: &Clip, frame: usize, out: &mut Vec<Mat4>) {
        clip.world_at_frame(frame, out);
        premultiply(self.mesh_from_bvh, out);
    }

    /// Refuses a palette (of this rig's clip, at `at`) whose matrices are not finite, naming
    /// the file, the frame or time and the first such joint: a channel value that parses but
    /// overflows (a rotation of 3e38 degrees) must stop a command in one line, not reach an
    /// OBJ or a picture as NaN.
    pub fn check_palette(&self, at: PoseAt, palette: &[Mat4]) -> Result<(), RigError> {
        self.clip
            .check_finite(at, palette)
            .map_err(|source| RigError::Pose {
                file: self.name.clone(),
                source,
            })
    }

    /// [`Rig::palette_at_frame`], checked by [`Rig::check_palette`].
    pub fn checked_palette_at_frame(
        &self,
        frame: usize,
        out: &mut Vec<Mat4>,
    ) -> Result<(), RigError> {
        self.palette_at_frame(frame, out);
        self.check_palette(PoseAt::Frame(frame), out)
    }

    /// [`Rig::palette_at_time`] (clamped to the clip, as the commands pose), checked by
    /// [`Rig::check_palette`].
    pub fn checked_palette_at_time(
        &self,
        seconds: f64,
        out: &mut Vec<Mat4>,
    ) -> Result<(), RigError> {
        self.palette_at_time(seconds, Wrap::Clamp, out);
        self.check_palette(PoseAt::Time(seconds), out)
    }

    /// Checks every frame's palette ([`Rig::check_palette`]): for a player, which may show any
    /// of them (and the times between, whose matrices blend two checked frames' transforms).
    pub fn check_every_frame(&self) -> Result<(), RigError> {
        let mut palette = Vec::new();
        for f in 0..self.clip.frame_count() {
            self.checked_palette_at_frame(f, &mut palette)?;
        }
        Ok(())
    }

    /// The mesh posed by `palette` on the CPU (the reference the GPU is tested against).
    pub fn skin_on_cpu(&self, palette: &[Mat4]) -> Vec<Vec3> {
        cpu_skin::skin(&self.vertices, palette)
    }

    /// Up to four weighted joints per vertex, in the mesh's `v` order (see [`Rig::blend_vertices`]).
    pub fn weights(&self) -> &[VertexWeights] {
        &self.weights
    }

    /// What `--blend auto` means for this rig: [`BlendMode::Linear`] when weights were asked for
    /// (`--bind weights=FILE` or `--bind smooth`), else [`BlendMode::Rigid`], the original
    /// article's one joint per vertex (the mannequin too: it carries smooth weights for an
    /// explicit `--blend linear|dualquat`).
    pub fn default_blend(&self) -> BlendMode {
        if self.weighted {
            BlendMode::Linear
        } else {
            BlendMode::Rigid
        }
    }

    /// Whether some vertex has more than one joint: without, linear and dual quaternion
    /// skinning pose the mesh exactly as rigid skinning does.
    pub fn has_blend_weights(&self) -> bool {
        self.weights.iter().any(|w| w.weights[1] > 0.0)
    }

    /// The blended modes' vertices, to upload once: bind-space positions (the mesh as read,
    /// not moved into any joint's space), four joints and four weights each.
    pub fn blend_vertices(&self, mode: BlendMode) -> Result<Vec<BlendVertex>, RigError> {
        blend::prepare_blend(&self.mesh.positions, &self.weights).map_err(|e| RigError::Blend {
            mesh: self.mesh_name.clone(),
            mode: mode.name(),
            message: e.to_string(),
        })
    }

    /// `joint_from_bind`: the inverse of every joint's bind-pose matrix (in the mesh's frame),
    /// which the blended palettes fold in.
    pub fn joint_from_bind(&self) -> &[Mat4] {
        &self.joint_from_bind
    }

    /// The linear blend palette for the pose `palette` (a [`Rig::palette_at_time`]):
    /// `palette[j] × joint_from_bind[j]` ([`blend::linear_palette`]).
    pub fn linear_palette(&self, palette: &[Mat4], out: &mut Vec<Mat4>) {
        blend::linear_palette_into(palette, &self.joint_from_bind, out);
    }

    /// The dual quaternion palette for the pose `palette` ([`dualquat::dualquat_palette`]).
    pub fn dualquat_palette(&self, palette: &[Mat4], out: &mut Vec<DualQuat>) {
        let mut linear = Vec::with_capacity(palette.len());
        self.linear_palette(palette, &mut linear);
        dualquat::dualquat_palette_into(&linear, out);
    }

    /// The mesh posed by `palette` on the CPU in `mode`: the reference each GPU mode is tested
    /// against. Fails only where [`Rig::blend_vertices`] does.
    pub fn skin_on_cpu_as(&self, mode: BlendMode, palette: &[Mat4]) -> Result<Vec<Vec3>, RigError> {
        Ok(match mode {
            BlendMode::Rigid => self.skin_on_cpu(palette),
            BlendMode::Linear => {
                let mut linear = Vec::new();
                self.linear_palette(palette, &mut linear);
                blend::skin_linear(&self.blend_vertices(mode)?, &linear)
            }
            BlendMode::DualQuat => {
                let mut dq = Vec::new();
                self.dualquat_palette(palette, &mut dq);
                dualquat::skin_dualquat(&self.blend_vertices(mode)?, &dq)
            }
        })
    }

    /// The skinned mesh's box at the pose `palette`, without skinning every vertex; `None` for
    /// a mesh without vertices.
    pub fn box_at(&self, palette: &[Mat4]) -> Option<(Vec3, Vec3)> {
        self.support.world_box(palette)
    }

    /// The skinned mesh's box at every frame of the clip (the rest pose for a clip without
    /// frames).
    pub fn frame_boxes(&self) -> Vec<(Vec3, Vec3)> {
        let mut palette = Vec::new();
        let n = self.clip.frame_count().max(1);
        (0..n)
            .filter_map(|f| {
                self.palette_at_frame(f, &mut palette);
                self.box_at(&palette)
            })
            .collect()
    }

    /// The figure's box over the whole clip, and the largest it is in one frame.
    pub fn bounds(&self) -> ClipBounds {
        let boxes = self.frame_boxes();
        let (min, max) = union(&boxes);
        let figure_size = boxes
            .iter()
            .map(|(a, b)| *b - *a)
            .fold(Vec3::ZERO, Vec3::max);
        ClipBounds {
            min,
            max,
            figure_size,
        }
    }

    /// The box a camera that follows the figure frames at the pose `palette`: the largest
    /// figure box of the clip, centred on the figure over the ground, at the clip's height.
    pub fn follow_box(&self, palette: &[Mat4], bounds: &ClipBounds) -> (Vec3, Vec3) {
        let (a, b) = self.box_at(palette).unwrap_or((bounds.min, bounds.max));
        let mut center = (a + b) * 0.5;
        center.y = (bounds.min.y + bounds.max.y) * 0.5;
        (
            center - bounds.figure_size * 0.5,
            center + bounds.figure_size * 0.5,
        )
    }

    /// The bones overlay, skinned by the same palette as the mesh: see [`bone_lines`].
    pub fn bone_lines(&self) -> Vec<SkinVertex> {
        bone_lines(&self.clip.skeleton)
    }

    /// Vertices bound to each joint.
    pub fn vertices_per_joint(&self) -> Vec<usize> {
        let mut count = vec![0usize; self.joint_count()];
        for &j in &self.binding.vertex_joint {
            count[j as usize] += 1;
        }
        count
    }

    /// Vertices further than a quarter of the skeleton's size from every bone of their joint
    /// (a sign of a wrong binding or alignment), and that distance.
    pub fn far_vertices(&self) -> (usize, f32) {
        let skeleton = &self.clip.skeleton;
        // The skeleton's size in the pose the mesh is bound in (already in the mesh's frame).
        let (lo, hi) = obj::bounds(&bind::pose_points(
            skeleton,
            &self.rest_world,
            Mat4::IDENTITY,
        ));
        let limit = 0.25 * (hi - lo).max_element();
        let segments = bind::segments(skeleton, &self.rest_world);
        let far = self
            .mesh
            .positions
            .iter()
            .zip(&self.binding.vertex_joint)
            .filter(|(&p, &j)| {
                let d2 = segments
                    .iter()
                    .filter(|s| s.joint == j)
                    .map(|s| s.distance_squared(p))
                    .fold(f32::INFINITY, f32::min);
                d2 > limit * limit
            })
            .count();
        (far, limit)
    }
}

/// `m * w` for every matrix: BVH world → mesh frame. The one place `mesh_from_bvh` meets the
/// joint matrices: `mesh_from_joint = mesh_from_bvh * bvh_from_joint`.
fn premultiply(mesh_from_bvh: Mat4, world: &mut [Mat4]) {
    for w in world.iter_mut() {
        // POI: the palette in the mesh's frame — every joint matrix, rest pose and frames alike.
        *w = mesh_from_bvh * *w;
    }
}

/// The union of boxes (an empty box, +∞ to −∞, for none).
pub fn union(boxes: &[(Vec3, Vec3)]) -> (Vec3, Vec3) {
    boxes.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(a, b), (c, d)| (a.min(*c), b.max(*d)),
    )
}

/// The character `options` name: a `.glb`/`.gltf`/`.mhskel` mesh, or an OBJ mesh with its
/// `--skeleton` (a `.mhskel`, or a BVH whose rest pose the mesh was modelled in).
pub fn load_character(options: &RigOptions) -> Result<crate::character::Character, RigError> {
    use crate::character::{self, CharacterError, CharacterOptions};
    let mesh = options.mesh.as_deref();
    match (options.skeleton.as_deref(), mesh) {
        (None, Some(m)) => Ok(character::load(
            m,
            &CharacterOptions {
                node: options.node.clone(),
                mesh: None,
            },
        )?),
        (Some(s), m) => match character::extension(s).as_deref() {
            Some("mhskel") => Ok(character::mhskel::load(s, m)?),
            Some("bvh") => {
                let Some(m) = m else {
                    return Err(RigError::Character(CharacterError::invalid(
                        &crate::input::shown_path(s),
                        "a BVH --skeleton needs the OBJ it rigs: give --mesh M.obj",
                    )));
                };
                obj_on_bvh_skeleton(m, s, options)
            }
            _ => Err(RigError::Character(CharacterError::invalid(
                &crate::input::shown_path(s),
                "--skeleton takes a MakeHuman .mhskel or a .bvh",
            ))),
        },
        (None, None) => Err(RigError::Character(CharacterError::invalid(
            "--mesh",
            "no character given",
        ))),
    }
}

/// An OBJ and the BVH skeleton it was modelled around: the skeleton's rest pose brought into
/// the mesh's frame as `options` align it (`--up`, `--scale`, `--offset`), and every vertex bound
/// as `--bind` says. The BVH's motion is not used: only its rest pose.
fn obj_on_bvh_skeleton(
    mesh_path: &Path,
    skeleton_path: &Path,
    options: &RigOptions,
) -> Result<crate::character::Character, RigError> {
    let bvh = crate::anim::bvh::load(skeleton_path)?;
    let skeleton = crate::retarget::bvh_form(&bvh.skeleton);
    if skeleton.is_empty() {
        return Err(RigError::NoJoints {
            file: crate::input::shown_path(skeleton_path),
        });
    }
    let mesh = obj::load(mesh_path)?;
    let rest = skeleton.rest_world();
    let m = options
        .alignment()
        .mesh_from_bvh_in(&skeleton, &rest, Some(&mesh));
    let joints: Vec<crate::character::BindJoint> = skeleton
        .joints
        .iter()
        .zip(&rest)
        .map(|(j, w)| crate::character::BindJoint {
            name: j.name.clone(),
            parent: j.parent,
            position: m.transform_point3(w.w_axis.truncate()),
        })
        .collect();
    let tips: Vec<(usize, Vec3)> = skeleton
        .end_sites
        .iter()
        .map(|e| {
            (
                e.parent,
                m.transform_point3(rest[e.parent].transform_point3(e.offset)),
            )
        })
        .collect();
    let skeleton = crate::character::bvh_skeleton(&joints, &tips);
    let rest = skeleton.rest_world();
    let binding =
        bind::bind(&mesh, &skeleton, &rest, &options.bind).map_err(|source| RigError::Bind {
            mesh: Some(crate::input::shown_path(mesh_path)),
            source,
        })?;
    let weights = match binding.weights {
        Some(w) => w,
        None => binding
            .vertex_joint
            .iter()
            .map(|&j| VertexWeights::rigid(j))
            .collect(),
    };
    Ok(crate::character::Character {
        name: crate::input::shown_path(mesh_path),
        skeleton,
        mesh,
        weights,
        warnings: Vec::new(),
        notes: Vec::new(),
    })
}

/// Drops the triangles whose group matches one of `patterns` (`name` or `prefix*`). Vertices
/// stay, so the vertex order (and every index into it) is unchanged. A pattern that matches no
/// group (a typo, most often) is a [`RigWarning::HideMatchedNothing`] naming the groups there are.
fn hide_groups(
    mesh: &mut Mesh,
    patterns: &[String],
    file: &str,
    warnings: &mut Vec<RigWarning>,
) -> Result<(), RigError> {
    if patterns.is_empty() {
        return Ok(());
    }
    // Sorted names and binary searches, not patterns × groups ([`obj::hidden_groups`]).
    let unmatched = obj::hide(mesh, patterns);
    if !unmatched.is_empty() {
        // One warning for all of them: 20,000 patterns that match nothing are one line.
        let names: Vec<String> = unmatched
            .iter()
            .map(|&i| format!("\"{}\"", shorten(&patterns[i])))
            .collect();
        warnings.push(RigWarning::HideMatchedNothing {
            file: file.to_string(),
            patterns: short_list(&names, 5),
            count: unmatched.len(),
            groups: name_list(&mesh.groups),
        });
    }
    if mesh.triangles.is_empty() {
        return Err(RigError::HideLeftNothing {
            file: file.to_string(),
        });
    }
    Ok(())
}

/// A [`RigWarning::SizeMismatch`] when the mesh (its triangles' vertices) and the skeleton in
/// its bind pose `bvh_world` (joints and End Sites, in the mesh's frame) differ in height more than
/// [`FIT_HEIGHT`] allows, or share less than half the taller one's height. `scale` is the `--scale` the rig was made with.
fn size_mismatch(
    mesh: &Mesh,
    mesh_name: &str,
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    mesh_from_bvh: Mat4,
    binding: &Binding,
    scale: f32,
) -> Option<RigWarning> {
    let mut used = vec![false; mesh.positions.len()];
    for &i in mesh.triangles.iter().flatten() {
        if let Some(u) = used.get_mut(i as usize) {
            *u = true;
        }
    }
    let drawn: Vec<Vec3> = mesh
        .positions
        .iter()
        .zip(&used)
        .filter(|(_, &u)| u)
        .map(|(p, _)| *p)
        .collect();
    let (lo, hi) = obj::bounds(&drawn);
    // In the pose the mesh is bound in: a star rest pose (Rokoko) bound in a frame is as tall
    // as that frame's figure, not as its flat star.
    let (a, b) = obj::bounds(&bind::pose_points(skeleton, bvh_world, mesh_from_bvh));
    // The mesh's frame is Y-up.
    let (mesh_height, skeleton_height) = (hi.y - lo.y, b.y - a.y);
    if !(mesh_height > 0.0 && skeleton_height > 0.0 && mesh_height.is_finite()) {
        return None; // a flat mesh or skeleton: no height to compare
    }
    let ratio = mesh_height / skeleton_height;
    // How much of the taller one's height the two share.
    let shared_height = (hi.y.min(b.y) - lo.y.max(a.y)).max(0.0);
    let shared = shared_height / (hi.y - lo.y).max(b.y - a.y).max(f32::MIN_POSITIVE);
    if FIT_HEIGHT.contains(&ratio) && shared >= 0.5 {
        return None;
    }
    let mut bound = vec![false; skeleton.len()];
    for &j in &binding.vertex_joint {
        if let Some(b) = bound.get_mut(j as usize) {
            *b = true;
        }
    }
    Some(RigWarning::SizeMismatch {
        mesh: mesh_name.to_string(),
        ratio,
        shared,
        scale: scale * ratio,
        empty_joints: bound.iter().filter(|b| !**b).count(),
        joints: skeleton.len(),
    })
}

/// A height ratio for a message: two decimals, or the compact form when it is huge or tiny
/// (a mesh 1e37 times the skeleton's height printed 38 digits).
fn ratio_text(ratio: f32) -> String {
    if (1e-2..1e6).contains(&ratio) {
        format!("{ratio:.2}")
    } else {
        crate::input::compact_f32(ratio)
    }
}

/// Names for a one-line message: the first few, each shortened, and how many more there are
/// (`Hips, Spine, ... and 40 more`); `(none)` for none.
pub fn name_list(names: &[String]) -> String {
    if names.is_empty() {
        return "(none)".to_string();
    }
    let shown: Vec<String> = names.iter().take(12).map(|n| shorten(n)).collect();
    short_list(&shown, 12) + &more(names.len(), 12)
}

/// The first `shown` of `items` joined by commas (the caller adds [`more`] when it cut the
/// list itself).
fn short_list(items: &[String], shown: usize) -> String {
    items
        .iter()
        .take(shown)
        .cloned()
        .collect::<Vec<_>>()
        .join(", ")
        + &more(items.len(), shown)
}

/// `, and N more` when `count` is above `shown`.
fn more(count: usize, shown: usize) -> String {
    if count > shown {
        format!(", and {} more", count - shown)
    } else {
        String::new()
    }
}

/// A name as a message echoes it: the first 40 characters, then `...`, control characters
/// escaped ([`crate::input::shown`]).
fn shorten(name: &str) -> String {
    crate::input::shown(name)
}

/// The bones overlay as a line list: for each bone, its two ends as points in the space of a
/// joint, so the joint palette skins them like the mesh. A joint → child bone runs from the
/// joint's origin to the child's origin; an End Site's from the joint's origin to its offset.
pub fn bone_lines(skeleton: &Skeleton) -> Vec<SkinVertex> {
    let at = |joint: usize, position: Vec3| SkinVertex {
        position: position.to_array(),
        joint: joint as u32,
    };
    let mut lines = Vec::new();
    for (c, j) in skeleton.joints.iter().enumerate() {
        if let Some(p) = j.parent {
            lines.extend([at(p, Vec3::ZERO), at(c, Vec3::ZERO)]);
        }
    }
    for e in &skeleton.end_sites {
        lines.extend([at(e.parent, Vec3::ZERO), at(e.parent, e.offset)]);
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demo_clip() -> Clip {
        let bvh = bvh::parse(crate::anim::demo::walk_bvh(1).as_bytes(), "walk.bvh")
            .expect("the demo walk parses");
        Clip::new(bvh, TranslationMode::default())
    }

    /// The overlay's joint-space ends, skinned by a pose's joint matrices, are that pose's
    /// `Skeleton::bones` (which the mesh-frame palette premultiplies).
    #[test]
    fn bone_lines_skin_to_the_skeletons_bones() {
        let clip = demo_clip();
        let mesh_from_bvh = Mat4::from_scale_rotation_translation(
            Vec3::splat(0.5),
            glam::Quat::from_rotation_x(-90f32.to_radians()),
            Vec3::new(1.0, 2.0, 3.0),
        );
        let mut world = Vec::new();
        clip.world_at_frame(7, &mut world);
        let mut joints = world.clone();
        premultiply(mesh_from_bvh, &mut joints);
        let lines = bone_lines(&clip.skeleton);
        let bones = clip.skeleton.bones(&world);
        assert_eq!(lines.len(), bones.len() * 2);
        for (pair, bone) in lines.chunks_exact(2).zip(&bones) {
            let skin =
                |v: &SkinVertex| joints[v.joint as usize].transform_point3(Vec3::from(v.position));
            let head = mesh_from_bvh.transform_point3(bone.head);
            let tail = mesh_from_bvh.transform_point3(bone.tail);
            assert!(skin(&pair[0]).abs_diff_eq(head, 1e-4), "{bone:?}");
            assert!(skin(&pair[1]).abs_diff_eq(tail, 1e-4), "{bone:?}");
        }
    }

    /// The palette is the clip's walk premultiplied by `mesh_from_bvh`, and skinning the
    /// prepared vertices by the rest palette gives the mesh back.
    #[test]
    fn the_palette_is_in_the_mesh_frame() {
        let options = RigOptions {
            up: Some(UpAxis {
                axis: 2,
                negative: false,
            }),
            scale: 2.0,
            detail: 500,
            ..RigOptions::default()
        };
        let rig = Rig::from_clip(demo_clip(), "walk.bvh", &options).expect("the demo rigs");
        assert_ne!(rig.mesh_from_bvh(), Mat4::IDENTITY);
        let mut palette = Vec::new();
        rig.palette_at_frame(3, &mut palette);
        let mut walk = Vec::new();
        rig.clip().world_at_frame(3, &mut walk);
        for (p, w) in palette.iter().zip(&walk) {
            assert!(p.abs_diff_eq(rig.mesh_from_bvh() * *w, 1e-5));
        }
        let rest = rig.skin_on_cpu(rig.rest_palette());
        for (a, b) in rest.iter().zip(&rig.mesh().positions) {
            assert!(a.abs_diff_eq(*b, 1e-3), "{a} vs {b}");
        }
        assert_eq!(rig.indices().len(), rig.mesh().triangles.len() * 3);
        assert!(rig.warnings().is_empty());
    }

    #[test]
    fn options_are_checked_before_any_work() {
        let bad = RigOptions {
            scale: 0.0,
            ..RigOptions::default()
        };
        let e = Rig::from_clip(demo_clip(), "walk.bvh", &bad).err();
        assert_eq!(
            e.map(|e| e.to_string()).as_deref(),
            Some("--scale 0: must be 1e-6 to 1e6 (mesh units per BVH unit)")
        );
        let bad = RigOptions {
            detail: 10,
            ..RigOptions::default()
        };
        assert!(matches!(
            Rig::from_clip(demo_clip(), "walk.bvh", &bad),
            Err(RigError::Detail(10))
        ));
    }

    #[test]
    fn name_lists_are_short() {
        let names: Vec<String> = (0..20).map(|i| format!("g{i}")).collect();
        assert_eq!(name_list(&names[..2]), "g0, g1");
        assert!(name_list(&names).ends_with("g11, and 8 more"));
        assert_eq!(name_list(&[]), "(none)");
        assert_eq!(
            name_list(&["x".repeat(1000)]),
            format!("{}...", "x".repeat(40))
        );
    }

    #[test]
    fn an_empty_skeleton_is_an_error_naming_the_file() {
        let clip = Clip::new(crate::anim::Bvh::default(), TranslationMode::default());
        let e = Rig::from_clip(clip, "empty.bvh", &RigOptions::default()).err();
        assert_eq!(
            e.map(|e| e.to_string()).as_deref(),
            Some("empty.bvh: the BVH has no joints")
        );
    }

    #[test]
    fn the_follow_box_has_the_largest_figure_size() {
        let rig = Rig::from_clip(
            demo_clip(),
            "walk.bvh",
            &RigOptions {
                detail: 500,
                ..RigOptions::default()
            },
        )
        .expect("the demo rigs");
        let bounds = rig.bounds();
        assert!(bounds.min.cmplt(bounds.max).all());
        let mut palette = Vec::new();
        rig.palette_at_time(0.3, Wrap::Clamp, &mut palette);
        let (a, b) = rig.follow_box(&palette, &bounds);
        assert!((b - a).abs_diff_eq(bounds.figure_size, 1e-4));
        assert!(((a.y + b.y) * 0.5 - (bounds.min.y + bounds.max.y) * 0.5).abs() < 1e-4);
    }
}
