//! A crowd: one rig's mesh drawn N times, each copy (a *member*) playing one of a few clips on
//! the same skeleton from its own start time, facing its own way, standing at its own place.
//! The CPU half, with no Vulkan in it: where everybody stands ([`Crowd`]), what the GPU is told
//! per member per frame ([`Instance`], 32 bytes), the clips baked once into per-frame joint
//! transforms ([`Baked`]), and the CPU reference every GPU path is tested against
//! ([`Crowd::palette_at`]). The GPU half is `gpu::crowd`.
//!
//! # Two ways to animate N characters
//!
//! - **Palettes** (the plain way, what `vkskin render` does for one figure, N times): per frame
//!   the CPU walks every member's hierarchy and writes its joint palette: N × joints × 64
//!   bytes (× 32 as dual quaternions), on top of the 32-byte instances. Any pose works: gameplay, blending between clips, ragdolls.
//! - **Baked** (GPU Gems 3, ch. 2): every clip's skin transforms at every capture frame are
//!   computed once and uploaded once ([`Baked`]: frames × joints × 32 bytes); per frame the CPU
//!   writes only each member's clip, clip time and placement ([`Instance`]), and the
//!   vertex shader samples the two baked frames around the member's time and blends them.
//!   Bytes per frame no longer grow with the joint count; what is lost is every pose that is
//!   not one of the baked clips.
//!
//! # The blend between baked frames
//!
//! A baked key is a rotation quaternion and a translation (with the palette's uniform scale),
//! or, for dual quaternion skinning, the unit dual quaternion of the same transform. Between
//! frames `f` and `f + 1` at fraction `a`, the shader takes `normalize(lerp(q_f, ±q_{f+1}, a))`
//! (nlerp, the sign chosen so both lie in one hemisphere) and `lerp(t_f, t_{f+1}, a)` per joint
//! — for dual quaternions the same lerp of both parts, normalised once with the blend of the
//! four influences. Rotations are never blended as matrices component-wise (that shrinks the
//! skin half-way through a turn). The CPU pose ([`Crowd::palette_at`], from
//! [`crate::anim::Clip::world_at_time`]) slerps each joint's *local* rotation and walks the
//! hierarchy; blending each joint's *world* transform instead differs by the second-order
//! change of the pose within one frame (a joint moves along the chord of its arc): clips are
//! baked at [`MIN_BAKE_RATE`] frames per second or more, which keeps it under 1e-4 of the
//! figure's height for the demo walk (a unit test) and the GPU under 1e-3 on every asset clip
//! (`tests/gpu_crowd.rs`).

use glam::{Mat4, Quat, Vec3};

use crate::anim::{Clip, Wrap};
use crate::mesh::blend::BlendMode;
use crate::rig::{Rig, UP};

mod bake;
pub use bake::{Baked, ClipInfo, Key, MIN_BAKE_RATE};

/// The most members a crowd has (`--crowd`): 100,000 × a few hundred bytes of GPU memory per
/// frame in flight is still small; beyond, a typo (`--crowd 1000000000`) would allocate gigabytes.
pub const MAX_MEMBERS: usize = 100_000;

/// The most bytes of baked keys a crowd makes: 128 MiB, the smallest `maxStorageBufferRange`
/// Vulkan allows (2²⁷), so the keys fit one storage buffer on every device. A longer clip (a
/// 100 MB capture at 30 fps, baked at 120) is refused before anything is allocated; the
/// palettes path, which bakes no keys, draws it.
pub const MAX_BAKED_BYTES: u64 = 128 << 20;

/// How members get their poses (`--crowd-path`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CrowdPath {
    /// Clips baked once on the GPU; per frame 32 bytes a member ([`Instance`]).
    #[default]
    Baked,
    /// The plain way: per frame every member's palette, joints × 64 bytes a member (× 32 for
    /// dual quaternions) on top of its instance, computed by the CPU.
    Palettes,
}

impl CrowdPath {
    /// `"baked"` or `"palettes"`.
    pub fn name(self) -> &'static str {
        match self {
            CrowdPath::Baked => "baked",
            CrowdPath::Palettes => "palettes",
        }
    }
}

impl std::str::FromStr for CrowdPath {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "baked" => Ok(CrowdPath::Baked),
            "palettes" => Ok(CrowdPath::Palettes),
            _ => Err(format!("expected baked or palettes, found \"{s}\"")),
        }
    }
}

/// How tall a figure is taken to be, in metres, to turn `--spread METRES` into mesh units: the
/// crowd's unit is the first rig's own height in its bind pose divided by this.
pub const FIGURE_METRES: f32 = 1.75;

/// The room each member gets by default: a square of this side, in metres.
pub const DEFAULT_SPACING_METRES: f32 = 1.6;

/// Where a crowd stands and how it is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrowdOptions {
    /// Members, 1 to [`MAX_MEMBERS`].
    pub count: usize,
    /// The side of the square they stand in, in metres (see [`FIGURE_METRES`]); `None`:
    /// [`DEFAULT_SPACING_METRES`] per member.
    pub spread: Option<f32>,
    /// Same seed, same crowd.
    pub seed: u64,
}

/// What making a crowd can fail with: one line each, naming the file. The texts name no
/// command-line flag (the program adds `--crowd`, `--spread`, `--blend` and `--crowd-path` to
/// them).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CrowdError {
    /// A member count outside 1 to [`MAX_MEMBERS`].
    #[error("{0} members: a crowd has 1 to {MAX_MEMBERS}")]
    Count(usize),
    /// A spread ([`CrowdOptions::spread`]) that is not a positive number of metres, at most
    /// 100,000.
    #[error("a spread of {0}: the side of the crowd's square is a positive number of metres, at most 100,000")]
    Spread(f32),
    /// A clip whose skeleton is not the first clip's.
    #[error("{file}: not the skeleton of {first} ({message}); a crowd's clips share one skeleton")]
    Skeleton {
        /// The clip refused.
        file: String,
        /// The first clip, whose skeleton the crowd has.
        first: String,
        /// What differs.
        message: String,
    },
    /// The baked path's keys would pass [`MAX_BAKED_BYTES`].
    #[error(
        "{file}: {frames} baked frames × {joints} joints bring the baked clips to {mib} MiB, \
         more than {max} MiB; draw a shorter clip, or draw the crowd by its palettes",
        mib = bytes.div_ceil(1 << 20),
        max = MAX_BAKED_BYTES >> 20
    )]
    TooLongToBake {
        /// The clip that passed the budget.
        file: String,
        /// This clip's baked frames.
        frames: u64,
        /// The skeleton's joints.
        joints: usize,
        /// Every clip's keys so far, this one's included.
        bytes: u64,
    },
    /// No clip at all.
    #[error("a crowd needs at least one clip")]
    NoClips,
    /// A blended mode on the baked path, for a mesh whose skin is not rigid.
    #[error("{mesh}: {mode} blending needs rigid skin transforms, but {message}")]
    NotRigid {
        /// The mesh's file.
        mesh: String,
        /// The blend mode's name (`linear`, `dualquat`).
        mode: &'static str,
        /// Why the skin is not rigid.
        message: String,
    },
}

/// One member: which clip, from when, facing where, standing where.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Member {
    /// Index into the crowd's clips.
    pub clip: usize,
    /// Seconds into its clip at time 0.
    pub start: f64,
    /// Turn about the up axis (+Y), radians.
    pub heading: f32,
    /// Where the clip's first root position is put on the ground, mesh units (y = 0).
    pub home: Vec3,
}

/// What the crowd needs of each clip: its timing and how its root travels.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Path {
    frames: usize,
    frame_time: f64,
    /// Time of the last frame (the loop's length, as [`Wrap::Loop`] has it).
    duration: f64,
    /// The root's position over the ground at frame 0 (y = 0), mesh units.
    start: Vec3,
    /// The root's travel over the ground from the first frame to the last: a looping walk
    /// goes on from where the last loop ended instead of jumping back.
    cycle: Vec3,
}

/// A member at one moment: what [`Instance`] carries to the GPU, unpacked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// The member's clip, an index into the crowd's clips.
    pub clip: usize,
    /// Seconds into the clip, `0 ≤ s < duration` (0 for a one-frame clip).
    pub clip_seconds: f64,
    /// The member's turn about +Y.
    pub rotation: Quat,
    /// world = rotation × clip_space + offset.
    pub offset: Vec3,
}

impl Placement {
    /// world_from_clip: where the clip's mesh space goes.
    pub fn matrix(&self) -> Mat4 {
        Mat4::from_rotation_translation(self.rotation, self.offset)
    }
}

/// One member for one frame, as the GPU reads it (`shaders/crowd.vert`'s `Instance`, std430):
/// 32 bytes, the only per-member data written per frame on the baked path.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Instance {
    /// xyz: the placement's offset (mesh units); w: seconds into the clip.
    pub offset_time: [f32; 4],
    /// The clip, an index into the baked clips.
    pub clip: u32,
    /// cos and sin of half the heading: the placement's rotation is the quaternion
    /// (0, sin, 0, cos) about +Y.
    pub half_cos: f32,
    /// Sine of half the heading.
    pub half_sin: f32,
    /// To 32 bytes.
    pub _pad: u32,
}
const _: () = assert!(std::mem::size_of::<Instance>() == 32);

/// Bytes of one [`Instance`].
pub const INSTANCE_BYTES: u64 = std::mem::size_of::<Instance>() as u64;

/// A small, fast, well-mixed generator (splitmix64): the crowd must be the same for a seed on
/// every machine, and needs nothing better.
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Checks that `clip` can play on `first`'s skeleton: the same joints, by name, with the same
/// parents, in the same order. Offsets are not compared: a clip of another performer with the
/// same joint names (CMU's subjects share them) plays with its own joint offsets on the first
/// rig's mesh, which stretches a little where the two skeletons differ.
pub(crate) fn same_skeleton(first: &Clip, clip: &Clip) -> Result<(), String> {
    let (a, b) = (&first.skeleton.joints, &clip.skeleton.joints);
    if a.len() != b.len() {
        return Err(format!("{} joints, not {}", b.len(), a.len()));
    }
    // The same joints and parents by name, in another order in the file: say so, rather than
    // naming a first difference that looks like another skeleton.
    let by_name = |j: &[crate::anim::Joint]| {
        let mut v: Vec<(String, Option<String>)> = j
            .iter()
            .map(|x| (x.name.clone(), x.parent.map(|p| j[p].name.clone())))
            .collect();
        v.sort();
        v
    };
    if a.iter().zip(b).any(|(x, y)| x.name != y.name) && by_name(a) == by_name(b) {
        return Err(
            "the same joints and parents, listed in another order in the file; a crowd's \
             clips must list them in the same order"
                .to_string(),
        );
    }
    for (i, (ja, jb)) in a.iter().zip(b).enumerate() {
        if ja.name != jb.name {
            return Err(format!("joint {i} is \"{}\", not \"{}\"", jb.name, ja.name));
        }
        if ja.parent != jb.parent {
            return Err(format!("joint \"{}\" has another parent", jb.name));
        }
    }
    Ok(())
}

/// Where everybody stands and what they play. Pure data: no GPU.
#[derive(Clone, Debug)]
pub struct Crowd {
    members: Vec<Member>,
    /// Each member's turn about +Y as a quaternion, made once: (0, sin, 0, cos) of half the
    /// heading, what [`Instance`] carries.
    turns: Vec<Quat>,
    paths: Vec<Path>,
    /// Mesh units per metre.
    metre: f32,
}

impl Crowd {
    /// Lays out `options.count` members for `rig`'s mesh, playing `clips` (the rig's own clip
    /// is not implied: pass it). Each member gets a clip, a start time and a heading at random
    /// (from `options.seed`), and a place on a jittered grid covering a square of side
    /// `options.spread` metres, centred on the origin. Clips must share the rig's skeleton.
    /// `names` name the clips in errors.
    pub fn new(
        rig: &Rig,
        clips: &[&Clip],
        names: &[String],
        options: &CrowdOptions,
    ) -> Result<Crowd, CrowdError> {
        if options.count == 0 || options.count > MAX_MEMBERS {
            return Err(CrowdError::Count(options.count));
        }
        if clips.is_empty() {
            return Err(CrowdError::NoClips);
        }
        if let Some(s) = options.spread {
            if !(s.is_finite() && s > 0.0 && s <= 100_000.0) {
                return Err(CrowdError::Spread(s));
            }
        }
        for (i, clip) in clips.iter().enumerate() {
            same_skeleton(rig.clip(), clip).map_err(|message| CrowdError::Skeleton {
                file: names.get(i).cloned().unwrap_or_else(|| format!("clip {i}")),
                first: rig.name().to_string(),
                message,
            })?;
        }
        let metre = figure_height(rig) / FIGURE_METRES;
        let mut palette = Vec::new();
        let paths = clips
            .iter()
            .map(|clip| {
                let mut root_at = |frame: usize| {
                    rig.clip_palette_at_frame(clip, frame, &mut palette);
                    let p = palette.first().map_or(Vec3::ZERO, |m| m.w_axis.truncate());
                    Vec3::new(p.x, 0.0, p.z)
                };
                let frames = clip.frame_count().max(1);
                let start = root_at(0);
                let cycle = root_at(frames - 1) - start;
                Path {
                    frames,
                    frame_time: clip.frame_time(),
                    duration: clip.duration(),
                    start,
                    cycle,
                }
            })
            .collect::<Vec<_>>();

        let n = options.count;
        let side = options
            .spread
            .unwrap_or(DEFAULT_SPACING_METRES * (n as f32).sqrt())
            * metre;
        let columns = (n as f64).sqrt().ceil() as usize;
        let rows = n.div_ceil(columns);
        let cell = side / columns as f32;
        let mut rng = SplitMix(options.seed ^ 0x5EED_C0DE_F00D_u64);
        let members: Vec<Member> = (0..n)
            .map(|k| {
                let (c, r) = (k % columns, k / columns);
                // The centre of its cell, moved up to 0.3 cells either way: a grid, but not a
                // parade.
                let jitter_x = (rng.unit() as f32 - 0.5) * 0.6;
                let jitter_z = (rng.unit() as f32 - 0.5) * 0.6;
                let x = (c as f32 + 0.5 + jitter_x - columns as f32 * 0.5) * cell;
                let z = (r as f32 + 0.5 + jitter_z - rows as f32 * 0.5) * cell;
                let clip = ((rng.unit() * paths.len() as f64) as usize).min(paths.len() - 1);
                let start = rng.unit() * paths[clip].duration;
                let heading = (rng.unit() * std::f64::consts::TAU) as f32;
                Member {
                    clip,
                    start,
                    heading,
                    home: Vec3::new(x, 0.0, z),
                }
            })
            .collect();
        let turns = members
            .iter()
            .map(|m| Quat::from_axis_angle(UP, m.heading))
            .collect();
        Ok(Crowd {
            members,
            turns,
            paths,
            metre,
        })
    }

    /// Members.
    pub fn len(&self) -> usize {
        self.members.len()
    }

    /// No members (a crowd always has one; for clippy's `len` rule).
    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }

    /// Every member, in the order of the instances.
    pub fn members(&self) -> &[Member] {
        &self.members
    }

    /// Mesh units per metre (see [`FIGURE_METRES`]).
    pub fn metre(&self) -> f32 {
        self.metre
    }

    /// Member `i` at `seconds`: its clip time (looping) and where its clip space goes. A
    /// looping clip whose root travels carries on from where its last loop ended.
    pub fn placement(&self, i: usize, seconds: f64) -> Placement {
        let m = &self.members[i];
        let path = &self.paths[m.clip];
        let rotation = self.turns[i];
        let u = m.start + seconds;
        let (clip_seconds, loops) = if path.duration > 0.0 && u.is_finite() {
            let loops = (u / path.duration).floor();
            ((u - loops * path.duration).clamp(0.0, path.duration), loops)
        } else {
            (0.0, 0.0)
        };
        // Rounding can leave clip_seconds at the duration itself: that is the next loop's 0.
        let (clip_seconds, loops) = if path.duration > 0.0 && clip_seconds >= path.duration {
            (0.0, loops + 1.0)
        } else {
            (clip_seconds, loops)
        };
        let travelled = path.cycle * loops as f32 - path.start;
        Placement {
            clip: m.clip,
            clip_seconds,
            rotation,
            offset: m.home + rotation * travelled,
        }
    }

    /// Every member's [`Instance`] at `seconds`, into `out`.
    pub fn instances_at(&self, seconds: f64, out: &mut Vec<Instance>) {
        out.clear();
        // POI 28: a crowd's whole per-frame CPU work on the baked path: per member its clip, its
        // time in the clip and where it stands, 32 bytes; no hierarchy is walked.
        out.extend((0..self.members.len()).map(|i| {
            let p = self.placement(i, seconds);
            Instance {
                offset_time: [p.offset.x, p.offset.y, p.offset.z, p.clip_seconds as f32],
                clip: p.clip as u32,
                half_cos: p.rotation.w,
                half_sin: p.rotation.y,
                _pad: 0,
            }
        }));
    }

    /// The CPU pose of member `i` at `seconds`: world_from_joint of every joint, the rig's
    /// palette for its clip at its clip time, placed. The reference the baked path is tested
    /// against, and what the palettes path writes.
    pub fn palette_at(
        &self,
        rig: &Rig,
        clips: &[&Clip],
        i: usize,
        seconds: f64,
        out: &mut Vec<Mat4>,
    ) {
        let p = self.placement(i, seconds);
        rig.clip_palette_at_time(clips[p.clip], p.clip_seconds, Wrap::Clamp, out);
        let place = p.matrix();
        for m in out.iter_mut() {
            *m = place * *m;
        }
    }

    /// The box around every member at `seconds`, from each clip's per-frame spheres (`baked`).
    pub fn box_at(&self, baked: &Baked, seconds: f64) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for i in 0..self.members.len() {
            let p = self.placement(i, seconds);
            let s = baked.sphere(p.clip, p.clip_seconds as f32);
            let c = p.rotation * Vec3::new(s[0], s[1], s[2]) + p.offset;
            lo = lo.min(c - Vec3::splat(s[3]));
            hi = hi.max(c + Vec3::splat(s[3]));
        }
        (lo, hi)
    }
}

/// The rig's height in its bind pose (mesh units), at least a tiny positive number.
fn figure_height(rig: &Rig) -> f32 {
    rig.box_at(rig.rest_palette())
        .map(|(a, b)| b.y - a.y)
        .filter(|h| h.is_finite() && *h > 0.0)
        .unwrap_or(1.0)
        .max(1e-6)
}

/// A crowd ready to draw: its rig at every level of detail, its clips, where everybody stands,
/// and the clips baked for one blend mode. What `vkskin render --crowd`, `view --crowd` and
/// `bench --crowd` make once, before the first frame.
pub struct CrowdRig {
    /// Finest first: the rig given, then (for the mannequin) coarser mannequins on the same
    /// skeleton and bind pose: one low-poly prism per bone.
    pub levels: Vec<Rig>,
    /// The clips after the rig's own, and every clip's name.
    more: Vec<Clip>,
    /// Every clip's name, the rig's own first.
    pub names: Vec<String>,
    /// The members and where they stand.
    pub crowd: Crowd,
    /// The clips baked for the GPU (bounds only on the palettes path).
    pub baked: Baked,
}

/// The triangles of the mannequin's coarser levels of detail: one prism per bone
/// ([`crate::mesh::mannequin::build_prisms_in_pose`]), with 12 sides (level 1) and 4 (level 2)
/// for a 20-bone figure; a level-0 `--detail` below one of these leaves that level out.
pub(crate) const LOD_PRISM_TRIANGLES: [usize; 2] = [1_000, 320];

/// The mannequin's triangles at each level of detail for `detail` triangles at level 0 (the
/// smooth surface), then the prism levels ([`LOD_PRISM_TRIANGLES`]) smaller than it.
pub(crate) fn lod_details(detail: usize) -> Vec<usize> {
    let mut out = vec![detail];
    for d in LOD_PRISM_TRIANGLES {
        if out.last().is_some_and(|&last| d < last) {
            out.push(d);
        }
    }
    out
}

impl CrowdRig {
    /// `rig` plays its own clip and `more` (each with its name for messages) on `rig`'s skeleton. With `lod`
    /// and the mannequin (no `--mesh`), coarser mannequins are made (`lod_details`). For
    /// [`CrowdPath::Baked`] the clips are baked in `mode` (and the scene can be drawn on either
    /// path); for [`CrowdPath::Palettes`] only their bounds are (and it draws only on that path).
    pub fn new(
        rig: Rig,
        more: Vec<(String, Clip)>,
        rig_options: &crate::rig::RigOptions,
        options: &CrowdOptions,
        lod: bool,
        mode: BlendMode,
        path: CrowdPath,
    ) -> Result<CrowdRig, Box<dyn std::error::Error + Send + Sync>> {
        let mut names = vec![rig.name().to_string()];
        let (more_names, more): (Vec<String>, Vec<Clip>) = more.into_iter().unzip();
        names.extend(more_names);
        let crowd;
        {
            let clips: Vec<&Clip> = std::iter::once(rig.clip()).chain(more.iter()).collect();
            crowd = Crowd::new(&rig, &clips, &names, options)?;
        }
        let mut levels = vec![];
        if lod && rig_options.mesh.is_none() {
            for d in lod_details(rig_options.detail).into_iter().skip(1) {
                let o = crate::rig::RigOptions {
                    detail: d,
                    prisms: true,
                    ..rig_options.clone()
                };
                let level = Rig::from_clip(rig.clip().clone(), rig.name(), &o)?;
                // A skeleton of many bones gets 3-sided prisms at both levels: keep one.
                let finer = levels.last().unwrap_or(&rig).indices().len();
                if level.indices().len() < finer {
                    levels.push(level);
                }
            }
        }
        // Baked once the levels are made: each frame's culling sphere holds all of them.
        let baked;
        {
            let clips: Vec<&Clip> = std::iter::once(rig.clip()).chain(more.iter()).collect();
            let coarser: Vec<&Rig> = levels.iter().collect();
            baked = Baked::with_levels(
                &rig,
                &coarser,
                &clips,
                &names,
                mode,
                path == CrowdPath::Baked,
            )?;
        }
        levels.insert(0, rig);
        Ok(CrowdRig {
            levels,
            more,
            names,
            crowd,
            baked,
        })
    }

    /// The rig at level 0.
    pub fn rig(&self) -> &Rig {
        &self.levels[0]
    }

    /// Every clip, the rig's own first.
    pub fn clips(&self) -> Vec<&Clip> {
        std::iter::once(self.levels[0].clip())
            .chain(self.more.iter())
            .collect()
    }

    /// The index of the longest clip (the first of equally long ones): the span of
    /// `render --crowd --all` and of the viewer's loop.
    pub fn longest_clip(&self) -> usize {
        let clips = self.clips();
        (0..clips.len())
            .rev()
            .max_by(|&a, &b| clips[a].duration().total_cmp(&clips[b].duration()))
            .unwrap_or(0)
    }

    /// The longest clip's duration.
    pub fn duration(&self) -> f64 {
        self.clips()[self.longest_clip()].duration()
    }

    /// The box around every member over `times` (the camera's and the ground's).
    pub fn box_over(&self, times: &[f64]) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for &t in times.iter().chain(std::iter::once(&0.0)) {
            let (a, b) = self.crowd.box_at(&self.baked, t);
            lo = lo.min(a);
            hi = hi.max(b);
        }
        (lo, hi)
    }

    /// Every member's placed palette at `seconds`, member after member, into `out` (the
    /// palettes path's per-frame CPU work).
    pub fn palettes_at(&self, seconds: f64, out: &mut Vec<Mat4>, scratch: &mut Vec<Mat4>) {
        out.clear();
        let clips = self.clips();
        for i in 0..self.crowd.len() {
            self.crowd
                .palette_at(self.rig(), &clips, i, seconds, scratch);
            out.extend_from_slice(scratch);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::demo::walk_bvh;
    use crate::anim::{bvh, TranslationMode};
    use crate::mesh::dualquat::DualQuat;
    use crate::rig::RigOptions;

    fn walk() -> (Rig, Clip) {
        let bvh = bvh::parse(walk_bvh(2).as_bytes(), "walk.bvh").expect("the demo walk parses");
        let clip = Clip::new(bvh, TranslationMode::Auto);
        let options = RigOptions {
            detail: 2_000,
            ..RigOptions::default()
        };
        let rig = Rig::from_clip(clip.clone(), "walk.bvh", &options).expect("binds");
        (rig, clip)
    }

    #[test]
    fn same_seed_same_crowd_and_another_seed_another() {
        let (rig, clip) = walk();
        let opts = CrowdOptions {
            count: 50,
            spread: None,
            seed: 7,
        };
        let names = vec!["walk.bvh".to_string()];
        let a = Crowd::new(&rig, &[&clip], &names, &opts).expect("a crowd");
        let b = Crowd::new(&rig, &[&clip], &names, &opts).expect("a crowd");
        assert_eq!(a.members(), b.members());
        let c =
            Crowd::new(&rig, &[&clip], &names, &CrowdOptions { seed: 8, ..opts }).expect("a crowd");
        assert_ne!(a.members(), c.members());
        // Everybody inside the square, at different places.
        let side = DEFAULT_SPACING_METRES * 50f32.sqrt() * a.metre();
        for m in a.members() {
            assert!(m.home.x.abs() <= side && m.home.z.abs() <= side, "{m:?}");
        }
        for (i, m) in a.members().iter().enumerate() {
            for n in &a.members()[i + 1..] {
                assert!((m.home - n.home).length() > 0.1 * a.metre());
            }
        }
    }

    #[test]
    fn counts_and_spreads_out_of_range_are_refused() {
        let (rig, clip) = walk();
        let names = vec!["walk.bvh".to_string()];
        for (count, spread) in [
            (0, None),
            (MAX_MEMBERS + 1, None),
            (4, Some(0.0)),
            (4, Some(f32::NAN)),
        ] {
            let o = CrowdOptions {
                count,
                spread,
                seed: 1,
            };
            assert!(Crowd::new(&rig, &[&clip], &names, &o).is_err(), "{o:?}");
        }
    }

    #[test]
    fn a_looping_walk_carries_on_from_where_it_ended() {
        let (rig, clip) = walk();
        let names = vec!["walk.bvh".to_string()];
        let crowd = Crowd::new(
            &rig,
            &[&clip],
            &names,
            &CrowdOptions {
                count: 1,
                spread: None,
                seed: 3,
            },
        )
        .expect("a crowd");
        let d = clip.duration();
        let start = crowd.members()[0].start;
        let mut a = Vec::new();
        let mut b = Vec::new();
        // Just before and just after the loop's seam: the root moves a little, it does not jump.
        let seam = d - start;
        crowd.palette_at(&rig, &[&clip], 0, seam - 1e-4, &mut a);
        crowd.palette_at(&rig, &[&clip], 0, seam + 1e-4, &mut b);
        let jump = (a[0].w_axis - b[0].w_axis).truncate().length();
        assert!(
            jump < 0.01 * crowd.metre(),
            "the root jumps {jump} at the seam"
        );
    }

    #[test]
    fn the_baked_blend_is_close_to_the_cpu_pose_between_frames() {
        let (rig, clip) = walk();
        for mode in [BlendMode::Rigid, BlendMode::Linear, BlendMode::DualQuat] {
            let baked =
                Baked::new(&rig, &[&clip], &["walk.bvh".into()], mode, true).expect("bakes");
            // The demo walk is 30 fps: baked at 120.
            assert!((baked.clips[0].rate - 120.0).abs() < 0.01);
            let frames = (clip.frame_count() - 1) * 4 + 1;
            assert_eq!(baked.keys.len(), frames * rig.joint_count());
            let mut palette = Vec::new();
            let mut linear = Vec::new();
            for frame in [0.0f32, 3.5, 10.25, 11.125, (clip.frame_count() - 1) as f32] {
                let seconds = frame * clip.frame_time() as f32;
                rig.clip_palette_at_time(&clip, seconds as f64, Wrap::Clamp, &mut palette);
                rig.linear_palette(&palette, &mut linear);
                let want = if mode == BlendMode::Rigid {
                    &palette
                } else {
                    &linear
                };
                for (j, m) in want.iter().enumerate() {
                    let k = baked.sample(0, seconds, j);
                    let got = match mode {
                        BlendMode::DualQuat => {
                            let d = k.dualquat();
                            let n = Quat::from_array(d.real).length();
                            let d = DualQuat {
                                real: d.real.map(|x| x / n),
                                dual: d.dual.map(|x| x / n),
                            };
                            let p = Vec3::new(0.1, 0.2, 0.3);
                            (d.transform_point3(p) - m.transform_point3(p)).length()
                        }
                        _ => {
                            let p = Vec3::new(0.1, 0.2, 0.3);
                            (k.matrix().transform_point3(p) - m.transform_point3(p)).length()
                        }
                    };
                    // Baked at 120 fps: under 1e-4 of the figure's height.
                    let limit = 1e-4 * figure_height(&rig);
                    assert!(
                        got < limit,
                        "{mode:?} frame {frame} joint {j}: {got} > {limit}"
                    );
                }
            }
        }
    }

    /// The culling's spheres hold every vertex of every level of detail as the crowd draws it,
    /// in every mode, at every time between baked frames (within 1e-3 of the figure's height:
    /// the CPU pose between two baked frames is not quite their blend, see the module docs).
    #[test]
    fn the_culling_spheres_hold_every_level_in_every_mode() {
        let (rig, _) = walk();
        let options = RigOptions {
            detail: 2_000,
            ..RigOptions::default()
        };
        for mode in BlendMode::ALL {
            let s = CrowdRig::new(
                Rig::from_clip(rig.clip().clone(), "walk.bvh", &options).expect("binds"),
                Vec::new(),
                &options,
                &CrowdOptions {
                    count: 1,
                    spread: None,
                    seed: 1,
                },
                true,
                mode,
                CrowdPath::Baked,
            )
            .expect("a crowd");
            assert!(s.levels.len() >= 2, "levels of detail");
            let height = figure_height(s.rig());
            let info = s.baked.clips[0];
            let mut palette = Vec::new();
            let mut worst = f32::NEG_INFINITY;
            for f in 0..info.frames - 1 {
                for part in [0.0f32, 0.5, 0.999] {
                    let seconds = (f as f32 + part) / info.rate;
                    let sphere = s.baked.sphere(0, seconds);
                    let centre = Vec3::new(sphere[0], sphere[1], sphere[2]);
                    s.rig().clip_palette_at_time(
                        s.rig().clip(),
                        seconds as f64,
                        Wrap::Clamp,
                        &mut palette,
                    );
                    for (l, level) in s.levels.iter().enumerate() {
                        for v in level.skin_on_cpu_as(mode, &palette).expect("skins") {
                            let out = (v - centre).length() - sphere[3];
                            worst = worst.max(out / height);
                            assert!(
                                out <= 1e-3 * height,
                                "{mode:?} level {l} at {seconds} s: a vertex {out} outside"
                            );
                        }
                    }
                }
            }
            println!("{mode:?}: worst {worst}");
            assert!(worst < 0.0, "{mode:?}: a vertex on the sphere ({worst})");
        }
    }

    /// A clip whose keys would pass [`MAX_BAKED_BYTES`] is refused before anything is
    /// allocated, and still makes its bounds for the palettes path.
    #[test]
    fn a_clip_too_long_to_bake_is_refused_but_the_palettes_path_takes_it() {
        // The demo walk is 30 fps with 21 joints: baked at 120, 688 bytes a baked frame; 1,700
        // cycles of 36 frames are 61,200 frames, 244,797 baked, 168 MB.
        let bvh = bvh::parse(walk_bvh(1_700).as_bytes(), "long.bvh").expect("parses");
        let clip = Clip::new(bvh, TranslationMode::Auto);
        let options = RigOptions {
            detail: 500,
            ..RigOptions::default()
        };
        let rig = Rig::from_clip(clip.clone(), "long.bvh", &options).expect("binds");
        let names = vec!["long.bvh".to_string()];
        let e = Baked::new(&rig, &[&clip], &names, BlendMode::Rigid, true)
            .expect_err("too long to bake");
        let text = e.to_string();
        assert!(text.starts_with("long.bvh: "), "{text}");
        assert!(text.contains("or draw the crowd by its palettes"), "{text}");
        assert!(!text.contains("--"), "names no flag: {text}");
        let bounds = Baked::new(&rig, &[&clip], &names, BlendMode::Rigid, false)
            .expect("the palettes path bakes only bounds");
        assert!(bounds.keys.is_empty());
        assert_eq!(bounds.spheres.len() as u32, bounds.clips[0].frames);
    }

    #[test]
    fn a_clip_on_another_skeleton_is_refused() {
        let (rig, clip) = walk();
        let mut other = clip.clone();
        other.skeleton.joints[1].name = "Elsewhere".into();
        let names = vec!["a.bvh".to_string(), "b.bvh".to_string()];
        let e = Crowd::new(
            &rig,
            &[&clip, &other],
            &names,
            &CrowdOptions {
                count: 2,
                spread: None,
                seed: 1,
            },
        )
        .expect_err("another skeleton");
        let text = e.to_string();
        assert!(text.starts_with("b.bvh: "), "{text}");
        assert!(text.contains("Elsewhere"), "{text}");
    }
}
