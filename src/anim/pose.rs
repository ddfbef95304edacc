//! A time → every joint's world matrix: the per-frame hierarchy walk.
//!
//! For each joint, in the flat parent-before-child order of [`Skeleton::joints`]:
//!
//! ```text
//! local = T(translation) · R(first listed rotation) · R(second) · R(third)
//! world = parent world · local
//! ```
//!
//! [`walk`] is that loop, the one place it is written: the rest pose, a frame and a time
//! between frames differ only in where the local matrices come from.
//!
//! This is the only CPU work a frame needs once the mesh is bound: the renderer writes these
//! matrices (64 bytes per joint) and the vertex shader does the rest.

use glam::{Mat4, Quat, Vec3};

use super::bvh::{Bvh, Motion};
use super::skeleton::{Channel, Skeleton, TranslationRule};

/// How position channels are read (`--translation`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TranslationMode {
    /// Per joint: *replace* when the channel translation lies nearer the OFFSET than zero on
    /// average over the clip, else *add*.
    #[default]
    Auto,
    /// Every joint adds its channels to its OFFSET.
    Add,
    /// Every joint's channels replace its OFFSET.
    Replace,
}

impl std::str::FromStr for TranslationMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(TranslationMode::Auto),
            "add" => Ok(TranslationMode::Add),
            "replace" => Ok(TranslationMode::Replace),
            _ => Err(format!("expected auto, add or replace, found \"{s}\"")),
        }
    }
}

/// What happens to a time outside the clip.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Wrap {
    /// Times wrap into `[0, duration)`; `duration` is the time of the last frame, so the last
    /// frame and the first stand at the same point of the loop.
    #[default]
    Loop,
    /// Times below 0 give the first frame, above the duration the last.
    Clamp,
}

/// A joint's local transform, split so that two of them can be blended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalTransform {
    /// The offset from the parent joint (the rest offset, or the position channels).
    pub translation: Vec3,
    /// The rotation channels, composed in the file's channel order.
    pub rotation: Quat,
}

impl LocalTransform {
    /// `T · R` as a matrix.
    pub fn matrix(&self) -> Mat4 {
        Mat4::from_rotation_translation(self.rotation, self.translation)
    }
}

/// A skeleton with its motion and the translation rule each joint's position channels follow.
///
/// Treat the fields as read-only: the first pose decodes every frame's channels into local
/// transforms, once (the trigonometry of the Euler angles is the costly part of a pose), so
/// that the per-frame walk after it is only quaternion-to-matrix and one matrix product per
/// joint. [`Clip::new`] decodes at once; [`Clip::new_lazy`] leaves it to the first pose, and
/// a program that only summarises the clip ([`Clip::bounds`], [`Clip::bind_pose`]) never
/// stores the decoded frames at all.
#[derive(Clone, Debug)]
pub struct Clip {
    /// The joints, parents first, and the End Sites.
    pub skeleton: Skeleton,
    /// Frame time and every frame's channel values, as the file has them.
    pub motion: Motion,
    /// One entry per joint: `Some(rule)` for joints with position channels, `None` otherwise.
    pub rules: Vec<Option<TranslationRule>>,
    /// Every frame's local transforms, decoded on first use (see [`Decoded`]).
    decoded: std::sync::OnceLock<Decoded>,
}

/// The decoded local transforms, in pieces of `piece_frames` frames each (the last may be
/// shorter), frame-major within a piece: joint `j` at frame `f` is
/// `pieces[f / piece_frames][(f % piece_frames) * joints + j]`. Pieces, because each was
/// decoded by its own thread into its own allocation: joining them would copy the whole clip
/// once more. No pieces when the whole would take more than [`MAX_DECODED_BYTES`]; poses then
/// decode the channels as they go.
#[derive(Clone, Debug)]
struct Decoded {
    pieces: Vec<Vec<LocalTransform>>,
    piece_frames: usize,
}

impl Decoded {
    /// The local transforms of `frame`, one per joint, when they were kept.
    fn frame(&self, frame: usize, joints: usize) -> Option<&[LocalTransform]> {
        let (piece, at) = (frame / self.piece_frames, frame % self.piece_frames);
        self.pieces
            .get(piece)
            .and_then(|p| p.get(at * joints..(at + 1) * joints))
    }
}

/// The most memory a clip spends on decoded local transforms (32 bytes per joint per frame).
/// Real clips need a few megabytes; a 100 MB file of 31 joints about 100 MB. A file with many
/// joints and frames but few channels (a hostile one) is decoded per pose instead.
pub(crate) const MAX_DECODED_BYTES: usize = 1 << 30;

/// Joint poses [`Clip::bounds`] computes at most (a few tenths of a second).
pub const BOUNDS_BUDGET: usize = 20_000_000;

/// Joint poses per piece of work that the decode and [`Clip::bounds`] hand to a thread: about
/// a millisecond of work, so that a clip of a few thousand joint poses (every real file here)
/// stays on the calling thread, and a long one is cut into enough pieces that a core taken by
/// another program does not hold up the rest.
const DECODE_PIECE: usize = 64 * 1024;

/// `work(range)` for consecutive ranges of `piece` items covering `0..count`, in order. With more
/// than one piece and more than one core, the pieces are taken in turn from a shared counter by
/// one thread per core (as the parser's [`parallel`](super::bvh) rows are); otherwise they run
/// here, one after the other. The results are the same either way.
fn in_pieces<T: Send>(
    count: usize,
    piece: usize,
    work: impl Fn(std::ops::Range<usize>) -> T + Sync,
) -> Vec<T> {
    let piece = piece.max(1);
    let pieces = count.div_ceil(piece);
    super::pieces::each(pieces, |k| work(k * piece..((k + 1) * piece).min(count)))
}

impl Clip {
    /// Resolves the translation rule of every joint with position channels, and decodes every
    /// frame into local transforms (see [`Clip::decode`]).
    pub fn new(bvh: Bvh, mode: TranslationMode) -> Clip {
        let clip = Clip::new_lazy(bvh, mode);
        clip.decode();
        clip
    }

    /// [`Clip::new`] without the decoding: the first pose ([`Clip::world_at_frame`],
    /// [`Clip::world_at_time`], [`Clip::local`]) decodes every frame, as `new` would have.
    ///
    /// For a program that summarises a clip rather than plays it (`vkskin info`): the bounds
    /// and the bind-pose search visit each frame once, and on a clip that was never posed they
    /// decode each frame as they reach it and keep nothing — on a 100 MB file, 100 MB of
    /// decoded transforms never written and never read back. The poses are the same, bit for
    /// bit (tested).
    pub fn new_lazy(bvh: Bvh, mode: TranslationMode) -> Clip {
        let Bvh {
            skeleton, motion, ..
        } = bvh;
        let rules = resolve_rules(&skeleton, &motion, mode);
        Clip {
            skeleton,
            motion,
            rules,
            decoded: std::sync::OnceLock::new(),
        }
    }

    /// Decodes every frame into local transforms now, unless that is done already (or the
    /// clip is too large to keep them, see `MAX_DECODED_BYTES`). A player calls this before
    /// its first frame (as [`Clip::new`] does), so that the first frame is not the slow one.
    ///
    /// The decoding is the costly part of loading a long clip (three half-angle sines and
    /// cosines per joint per frame), so large clips are decoded on all cores: the frames are cut
    /// into pieces that threads take in turn, each piece decoded exactly as
    /// `local_from_channels` decodes one joint (the result does not depend on the thread
    /// count; tested).
    pub fn decode(&self) {
        self.decoded();
    }

    /// Whether the frames are decoded and kept (after [`Clip::new`], [`Clip::decode`] or the
    /// first pose of a [`Clip::new_lazy`] clip; never for a clip too large to keep).
    pub fn is_decoded(&self) -> bool {
        self.decoded.get().is_some_and(|d| !d.pieces.is_empty())
    }

    /// The decoded frames, decoding them on first use.
    fn decoded(&self) -> &Decoded {
        self.decoded.get_or_init(|| {
            let joints = self.skeleton.len();
            let entries = self.motion.frame_count.saturating_mul(joints);
            let keep =
                entries.saturating_mul(std::mem::size_of::<LocalTransform>()) <= MAX_DECODED_BYTES;
            let frames = if keep { self.motion.frame_count } else { 0 };
            let piece_frames = (DECODE_PIECE / joints.max(1)).max(1);
            let pieces = in_pieces(frames, piece_frames, |range| {
                let mut piece = Vec::with_capacity(range.len() * joints);
                for f in range {
                    self.decode_frame(f, &mut piece);
                }
                piece
            });
            Decoded {
                pieces,
                piece_frames,
            }
        })
    }

    /// Appends the local transforms of frame `frame` (`< frame_count`), one per joint, to `out`:
    /// the one place a frame is decoded, whether it is kept or used once.
    ///
    /// The same as [`local_from_channels`] joint by joint (tested), in two loops: first the
    /// half-angle sine and cosine of every value of the row, then the products. The sine and
    /// cosine are two polynomials whose every step waits on the one before; in a loop of their
    /// own, the values do not depend on each other, so the processor works on several at once
    /// instead of waiting out each chain in turn. (Position values get them too, unused:
    /// cheaper than a branch per value.)
    fn decode_frame(&self, frame: usize, out: &mut Vec<LocalTransform>) {
        let row = self.motion.row(frame);
        let half: Vec<(f32, f32)> = row.iter().map(|&v| sin_cos_half_degrees(v)).collect();
        for (joint, &rule) in self.skeleton.joints.iter().zip(&self.rules) {
            out.push(local_from_half_angles(joint, rule, row, |k| half[k]));
        }
    }

    /// The local transforms of one frame, one per joint: decoded with the whole clip on first
    /// use, or now when the clip was too large to keep them all.
    fn frame_locals(&self, frame: usize) -> std::borrow::Cow<'_, [LocalTransform]> {
        match self.decoded().frame(frame, self.skeleton.len()) {
            Some(decoded) => std::borrow::Cow::Borrowed(decoded),
            None => {
                let mut locals = Vec::with_capacity(self.skeleton.len());
                self.decode_frame(frame, &mut locals);
                std::borrow::Cow::Owned(locals)
            }
        }
    }

    /// Number of frames (at least the one the parser guarantees, unless the file had none).
    pub fn frame_count(&self) -> usize {
        self.motion.frame_count
    }

    /// Seconds between frames.
    pub fn frame_time(&self) -> f64 {
        self.motion.frame_time
    }

    /// Time of the last frame, in seconds: `(frames − 1) · frame time`.
    pub fn duration(&self) -> f64 {
        self.frame_count().saturating_sub(1) as f64 * self.motion.frame_time
    }

    /// The local transform of joint `j` at frame `frame` (which must be `< frame_count`).
    pub fn local(&self, j: usize, frame: usize) -> LocalTransform {
        self.frame_locals(frame)[j]
    }

    /// The local transforms of frame `frame` (which must be `< frame_count`), one per joint: the
    /// kept ones when the clip is decoded (no copy), else this frame decoded now — a clip made
    /// with [`Clip::new_lazy`] stays undecoded, so a pass over every frame (an export) keeps one
    /// frame at a time, not the whole clip.
    pub fn locals_at_frame(&self, frame: usize) -> std::borrow::Cow<'_, [LocalTransform]> {
        let joints = self.skeleton.len();
        match self.decoded.get().and_then(|d| d.frame(frame, joints)) {
            Some(kept) => std::borrow::Cow::Borrowed(kept),
            None => {
                let mut locals = Vec::with_capacity(joints);
                self.decode_frame(frame, &mut locals);
                std::borrow::Cow::Owned(locals)
            }
        }
    }

    /// The local transforms of every joint at `seconds`, into `out` (decoding only the two frames
    /// it needs when the clip is not decoded): the two nearest frames blended exactly as
    /// [`Clip::world_at_time`] blends them (slerp of the rotations, lerp of
    /// the translations), so that walking these gives that function's matrices. A clip without
    /// frames gives the rest pose (OFFSETs, no rotation).
    pub fn locals_at_time(&self, seconds: f64, wrap: Wrap, out: &mut Vec<LocalTransform>) {
        out.clear();
        if self.frame_count() == 0 {
            out.extend(self.skeleton.joints.iter().map(|j| LocalTransform {
                translation: j.offset,
                rotation: Quat::IDENTITY,
            }));
            return;
        }
        let (a, b, t) = self.frames_around(seconds, wrap);
        let fa = self.locals_at_frame(a);
        if t == 0.0 {
            out.extend_from_slice(&fa);
            return;
        }
        let fb = self.locals_at_frame(b);
        out.extend(fa.iter().zip(fb.iter()).map(|(la, lb)| blend(la, lb, t)));
    }

    /// World matrix of every joint at frame `frame` (clamped to the last frame), into `out`.
    /// A clip without frames gives the rest pose.
    pub fn world_at_frame(&self, frame: usize, out: &mut Vec<Mat4>) {
        out.clear();
        if self.frame_count() == 0 {
            out.extend(self.skeleton.rest_world());
            return;
        }
        let frame = frame.min(self.frame_count() - 1);
        let locals = self.frame_locals(frame);
        walk(
            &self.skeleton,
            locals.iter().map(LocalTransform::matrix),
            out,
        );
    }

    /// [`Clip::world_at_frame`] for a pass that visits frames once (the bounds, the bind-pose
    /// search): it never decodes the whole clip. It takes the kept transforms when the clip
    /// has them, else decodes this one frame into `scratch`; the matrices are the same either
    /// way, because both come from [`local_from_channels`] and the one [`walk`].
    pub(super) fn world_at_frame_once(
        &self,
        frame: usize,
        scratch: &mut Vec<LocalTransform>,
        out: &mut Vec<Mat4>,
    ) {
        out.clear();
        if self.frame_count() == 0 {
            out.extend(self.skeleton.rest_world());
            return;
        }
        let frame = frame.min(self.frame_count() - 1);
        let kept = self.decoded.get();
        let locals = match kept.and_then(|d| d.frame(frame, self.skeleton.len())) {
            Some(decoded) => decoded,
            None => {
                scratch.clear();
                self.decode_frame(frame, scratch);
                scratch
            }
        };
        walk(
            &self.skeleton,
            locals.iter().map(LocalTransform::matrix),
            out,
        );
    }

    /// World matrix of every joint at `seconds`, blending the two nearest frames: slerp of the
    /// rotations, lerp of the translations. A time that falls exactly on a frame gives exactly
    /// that frame's matrices.
    pub fn world_at_time(&self, seconds: f64, wrap: Wrap, out: &mut Vec<Mat4>) {
        let (a, b, t) = self.frames_around(seconds, wrap);
        if t == 0.0 {
            return self.world_at_frame(a, out);
        }
        let (fa, fb) = (self.frame_locals(a), self.frame_locals(b));
        let blended = fa
            .iter()
            .zip(fb.iter())
            .map(|(la, lb)| blend(la, lb, t).matrix());
        walk(&self.skeleton, blended, out);
    }

    /// The frames on either side of `seconds` and the blend factor between them.
    pub fn frames_around(&self, seconds: f64, wrap: Wrap) -> (usize, usize, f32) {
        let n = self.frame_count();
        if n <= 1 || !seconds.is_finite() {
            return (0, 0, 0.0);
        }
        let duration = self.duration();
        let s = match wrap {
            Wrap::Clamp => seconds.clamp(0.0, duration),
            Wrap::Loop => seconds.rem_euclid(duration),
        };
        let f = s / self.motion.frame_time;
        let a = (f.floor() as usize).min(n - 1);
        let t = (f - a as f64) as f32;
        if a == n - 1 || t <= 0.0 {
            (a, a, 0.0)
        } else {
            (a, a + 1, t.min(1.0))
        }
    }

    /// Checks the world matrices of a pose at frame `frame` (as [`Clip::world_at_frame`] gives
    /// them): `Err` names the first joint, in parent-before-child order, whose matrix is not
    /// finite, and its channel values at that frame. Huge but finite channel values (`1e30`,
    /// `3e38`) parse, but overflow in the walk; its parent is still finite, so the joint named
    /// is the one whose own channels (or OFFSET) did it.
    pub fn check_finite_at_frame(&self, frame: usize, world: &[Mat4]) -> Result<(), NonFinite> {
        self.check_finite(PoseAt::Frame(frame), world)
    }

    /// [`Clip::check_finite_at_frame`] for a pose at a time, as [`Clip::world_at_time`] gives it.
    pub fn check_finite_at_time(&self, seconds: f64, world: &[Mat4]) -> Result<(), NonFinite> {
        self.check_finite(PoseAt::Time(seconds), world)
    }

    /// [`Clip::check_finite_at_frame`] for every frame: for a command that may show any of them
    /// (a crowd plays every frame of every clip; the times between blend two checked frames).
    pub fn check_every_frame(&self) -> Result<(), NonFinite> {
        let mut world = Vec::new();
        for frame in 0..self.frame_count() {
            self.world_at_frame(frame, &mut world);
            self.check_finite_at_frame(frame, &world)?;
        }
        Ok(())
    }

    /// [`Clip::check_finite_at_frame`] for any pose.
    pub fn check_finite(&self, at: PoseAt, world: &[Mat4]) -> Result<(), NonFinite> {
        let Some(joint) = world.iter().position(|m| !m.is_finite()) else {
            return Ok(());
        };
        let j = &self.skeleton.joints[joint];
        let frame = match at {
            PoseAt::Frame(f) => Some(f),
            PoseAt::Time(t) => Some(self.frames_around(t, Wrap::Clamp).0),
            PoseAt::Other => None,
        };
        let channels = match frame {
            Some(f) if f < self.frame_count() => {
                let row = self.motion.row(f);
                j.channels
                    .iter()
                    .zip(&row[j.channel_start..j.channel_start + j.channels.len()])
                    .map(|(c, v)| format!("{} {}", c.name(), crate::input::compact_f32(*v)))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
            _ => String::new(),
        };
        Err(NonFinite {
            at,
            joint,
            joint_name: j.name.clone(),
            channels,
        })
    }

    /// World positions of every joint at frame `frame`.
    pub fn positions_at_frame(&self, frame: usize) -> Vec<Vec3> {
        let mut world = Vec::new();
        self.world_at_frame(frame, &mut world);
        world.iter().map(|m| m.w_axis.truncate()).collect()
    }

    /// Bounding box (min, max) of every joint and End Site over the whole clip (the rest pose
    /// when there are no frames). A clip whose frames × joints exceed [`BOUNDS_BUDGET`] is
    /// sampled at evenly spaced frames (the first and last always), so that no file can make
    /// this take minutes.
    ///
    /// Long clips are posed on all cores (a minimum and a maximum do not depend on the order).
    /// A clip not decoded yet ([`Clip::new_lazy`]) stays so: each frame is decoded as it is
    /// reached and dropped after its pose.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let n = self.frame_count().max(1);
        let stride = (n.saturating_mul(self.skeleton.len().max(1)) / BOUNDS_BUDGET).max(1);
        let frames: Vec<usize> = (0..n)
            .step_by(stride)
            .chain(std::iter::once(n - 1))
            .collect();
        let piece = (DECODE_PIECE / self.skeleton.len().max(1)).max(1);
        let pieces = in_pieces(frames.len(), piece, |range| {
            let mut min = Vec3::splat(f32::INFINITY);
            let mut max = Vec3::splat(f32::NEG_INFINITY);
            let (mut scratch, mut world) = (Vec::new(), Vec::new());
            for &f in &frames[range] {
                self.world_at_frame_once(f, &mut scratch, &mut world);
                for m in &world {
                    min = min.min(m.w_axis.truncate());
                    max = max.max(m.w_axis.truncate());
                }
                for e in &self.skeleton.end_sites {
                    let p = world[e.parent].transform_point3(e.offset);
                    min = min.min(p);
                    max = max.max(p);
                }
            }
            (min, max)
        });
        pieces.into_iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(min, max), (a, b)| (min.min(a), max.max(b)),
        )
    }
}

/// The hierarchy walk: every joint's world matrix from its local matrix, into `out` (cleared
/// first). `locals` gives one local matrix per joint, in the skeleton's order.
///
/// ```text
/// world[j] = world[parent of j] · local[j]      (a root: world[j] = local[j])
/// ```
///
/// The rest pose ([`Skeleton::rest_world`]), a frame ([`Clip::world_at_frame`]) and a time
/// between frames ([`Clip::world_at_time`]) all call this one loop; they differ only in where
/// the local matrices come from.
pub fn walk(skeleton: &Skeleton, locals: impl IntoIterator<Item = Mat4>, out: &mut Vec<Mat4>) {
    out.clear();
    out.reserve(skeleton.len());
    // POI 1: the hierarchy walk. Parents come first in the flat array, so one loop suffices: by
    // the time joint j is reached, its parent's world matrix is already in `out`.
    for (joint, local) in skeleton.joints.iter().zip(locals) {
        let world = match joint.parent {
            Some(p) => out[p] * local,
            None => local,
        };
        out.push(world);
    }
    debug_assert_eq!(out.len(), skeleton.len(), "one local matrix per joint");
}

/// `a` and `b` blended at `t` (0: `a`, 1: `b`): slerp of the rotations (glam's, which takes the
/// shorter way round), lerp of the translations. What a glTF LINEAR sampler does between two
/// keys, so an exported clip plays the same between its frames.
fn blend(a: &LocalTransform, b: &LocalTransform, t: f32) -> LocalTransform {
    LocalTransform {
        translation: a.translation.lerp(b.translation, t),
        rotation: a.rotation.slerp(b.rotation, t),
    }
}

/// Which pose a [`NonFinite`] is about.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PoseAt {
    /// A frame of the clip, 0-based.
    Frame(usize),
    /// Seconds into the clip.
    Time(f64),
    /// A pose not taken from the clip's frames (the rest pose, a bind pose given by hand).
    Other,
}

/// A pose whose world matrix stops being finite at `joint`: see [`Clip::check_finite_at_frame`].
/// Displays as one line: `frame 3, joint "Hips": its world matrix is not finite (...)`.
#[derive(Clone, Debug, PartialEq)]
pub struct NonFinite {
    /// The frame (or time) of the pose.
    pub at: PoseAt,
    /// The first joint (in the skeleton's order) whose world matrix is not finite.
    pub joint: usize,
    /// That joint's name, control characters escaped.
    pub joint_name: String,
    /// The joint's channel values at that frame, `Xrotation 1e30, ...` (empty without a frame).
    pub channels: String,
}

impl std::fmt::Display for NonFinite {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.at {
            PoseAt::Frame(n) => write!(f, "frame {n}, ")?,
            PoseAt::Time(t) => write!(f, "time {t} s, ")?,
            PoseAt::Other => {}
        }
        // A joint name is the file's text: shortened, control characters escaped.
        let name = crate::input::shown(&self.joint_name);
        // Without a frame only the OFFSETs made the pose (the rest pose): they are the cause.
        let cause = match self.at {
            PoseAt::Other => "OFFSETs",
            _ => "channel values",
        };
        write!(
            f,
            "joint \"{name}\": its world matrix is not finite ({cause} too large for 32-bit floats"
        )?;
        if self.channels.is_empty() {
            write!(f, ")")
        } else {
            let channels: String = self.channels.chars().take(200).collect();
            write!(f, "; its channels there: {channels})")
        }
    }
}

impl std::error::Error for NonFinite {}

/// The times at which to sample a clip played from `start` to `end` seconds (clip time) at
/// `fps` pictures per second of output, `speed` times as fast as captured (0.5: slow motion).
/// With `include_end` the last time is `end` itself when the step lands on it; a looping GIF
/// leaves it out, since it wraps back to `start`. Empty when the arguments make no sense.
pub fn sample_times(start: f64, end: f64, fps: f64, speed: f64, include_end: bool) -> Vec<f64> {
    if !(start.is_finite() && end.is_finite() && fps > 0.0 && speed > 0.0) || end < start {
        return Vec::new();
    }
    let step = speed / fps;
    // An end within a thousandth of a step of the grid counts as on it: frame times are
    // written rounded (`0.0333333`), so frame 36 of a 30 fps clip is at 1.1999988 s, and
    // sampling it every 0.05 s should still end on it.
    let steps = (end - start) / step;
    let whole = (steps + 1e-3).floor();
    let on_grid = (steps - whole).abs() < 1e-3;
    let mut count = whole as usize + 1;
    if !include_end && on_grid && count > 1 {
        count -= 1;
    }
    (0..count)
        .map(|i| (start + i as f64 * step).min(end))
        .collect()
}

crate::testing_pub! {
/// Builds a joint's local transform from its channel values in one motion row.
fn local_from_channels(
    joint: &crate::anim::Joint,
    rule: Option<TranslationRule>,
    row: &[f32],
) -> LocalTransform {
    local_from_half_angles(joint, rule, row, |k| sin_cos_half_degrees(row[k]))
}
}

/// [`local_from_channels`], with the sine and cosine of half of value `k` of the row given by
/// `half(k)`: the clip's decode computes a whole row of them first (see `Clip::decode_frame`).
#[inline(always)]
fn local_from_half_angles(
    joint: &crate::anim::Joint,
    rule: Option<TranslationRule>,
    row: &[f32],
    half: impl Fn(usize) -> (f32, f32),
) -> LocalTransform {
    let mut translation = joint.offset;
    let mut rotation = Quat::IDENTITY;
    let values = &row[joint.channel_start..joint.channel_start + joint.channels.len()];
    for (k, (&channel, &v)) in joint.channels.iter().zip(values).enumerate() {
        match channel {
            // Rotations compose in the order listed: `Zrotation Xrotation Yrotation` is Rz·Rx·Ry,
            // that is `rotation *= Quat::from_xyzw(s, 0.0, 0.0, c)` for an X rotation, and so
            // on. `times_axis` is that product with the zeros left out.
            Channel::Xrotation | Channel::Yrotation | Channel::Zrotation => {
                let (s, c) = half(joint.channel_start + k);
                rotation = times_axis(rotation, channel, s, c);
            }
            _ => match rule {
                Some(TranslationRule::Replace) => translation[channel.axis()] = v,
                _ => translation[channel.axis()] += v,
            },
        }
    }
    LocalTransform {
        translation,
        rotation,
    }
}

/// `q · (s·axis + c)`: a quaternion times the rotation about one axis whose half-angle has sine
/// `s` and cosine `c` — the product `q * Quat::from_xyzw(s, 0, 0, c)` (for X) with its zero
/// terms left out. Each component of the full product sums four terms, two of which are a
/// component of `q` times zero; leaving them out changes no value (adding zero is exact; only
/// the sign of a component that comes out zero can differ, tested), and halves the work of the
/// decode's products. Per axis:
///
/// ```text
/// X:  (x c + w s,  y c + z s,  z c − y s,  w c − x s)
/// Y:  (x c − z s,  y c + w s,  z c + x s,  w c − y s)
/// Z:  (x c + y s,  y c − x s,  z c + w s,  w c − z s)
/// ```
#[inline]
fn times_axis(q: Quat, axis: Channel, s: f32, c: f32) -> Quat {
    use glam::Vec4Swizzles;
    let v = glam::Vec4::from(q);
    let turned = match axis {
        Channel::Xrotation => v.wzyx() * glam::Vec4::new(s, s, -s, -s),
        Channel::Yrotation => v.zwxy() * glam::Vec4::new(-s, s, s, -s),
        _ => v.yxwz() * glam::Vec4::new(s, -s, s, -s),
    };
    Quat::from_vec4(v * c + turned)
}

/// `sin` and `cos` of half an angle given in degrees: what a rotation quaternion about one axis
/// needs. This is the hot spot of the hierarchy walk (three per joint per frame), so it is the
/// classic polynomial kernel (musl's `__sindf`/`__cosdf`, evaluated in f64 after reducing the
/// angle to ±45°) rather than two calls into libm; it is accurate to well under an f32 ulp.
#[inline]
pub(crate) fn sin_cos_half_degrees(degrees: f32) -> (f32, f32) {
    use std::f64::consts::{FRAC_PI_2, PI};
    let x = degrees as f64 * (PI / 360.0);
    // Nearest quadrant. A cast rounds toward zero in one instruction, where `f64::round` is a
    // software routine on baseline x86-64.
    let q = x * (2.0 / PI);
    let k = (q + if q >= 0.0 { 0.5 } else { -0.5 }) as i64;
    let r = x - k as f64 * FRAC_PI_2;
    let z = r * r;
    let sin = r + r
        * z
        * (-0.166_666_666_416_265_24
            + z * (0.008_333_329_385_889_463
                + z * (-0.000_198_393_348_360_966_32 + z * 0.000_002_718_311_493_989_822)));
    let cos = 1.0
        + z * (-0.499_999_997_251_031
            + z * (0.041_666_623_323_739_06
                + z * (-0.001_388_676_377_460_993 + z * 0.000_024_390_448_796_277_41)));
    // The quadrant, without branches (real angles fall in every quadrant, so a branch per
    // value would often be mispredicted): k = 1 and 3 swap sine and cosine, and the signs go
    // (+,+) (+,−) (−,−) (−,+) for k = 0, 1, 2, 3. The same as
    // `match k & 3 { 0 => (sin, cos), 1 => (cos, -sin), 2 => (-sin, -cos), _ => (-cos, sin) }`.
    let (s, c) = if k & 1 == 0 { (sin, cos) } else { (cos, sin) };
    let s = if k & 2 == 0 { s } else { -s };
    let c = if (k + 1) & 2 == 0 { c } else { -c };
    (s as f32, c as f32)
}

/// The translation rule of each joint; see [`TranslationMode::Auto`].
fn resolve_rules(
    skeleton: &Skeleton,
    motion: &Motion,
    mode: TranslationMode,
) -> Vec<Option<TranslationRule>> {
    skeleton
        .joints
        .iter()
        .map(|joint| {
            if !joint.has_position_channels() {
                return None;
            }
            Some(match mode {
                TranslationMode::Add => TranslationRule::Add,
                TranslationMode::Replace => TranslationRule::Replace,
                TranslationMode::Auto => {
                    // Mean distance of the channel translation to the OFFSET and to zero, over
                    // the present channels only (an absent channel reads the same either way).
                    let (mut to_offset, mut to_zero) = (0.0f64, 0.0f64);
                    for f in 0..motion.frame_count {
                        let row = motion.row(f);
                        let (mut d_off, mut d_zero) = (0.0f64, 0.0f64);
                        for (k, &c) in joint.channels.iter().enumerate() {
                            if c.is_rotation() {
                                continue;
                            }
                            let v = row[joint.channel_start + k] as f64;
                            let o = joint.offset[c.axis()] as f64;
                            d_off += (v - o) * (v - o);
                            d_zero += v * v;
                        }
                        to_offset += d_off.sqrt();
                        to_zero += d_zero.sqrt();
                    }
                    if to_offset < to_zero {
                        TranslationRule::Replace
                    } else {
                        TranslationRule::Add
                    }
                }
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::{sin_cos_half_degrees, times_axis};
    use crate::anim::Channel;
    use glam::Quat;

    #[test]
    fn one_axis_products_are_the_full_products() {
        let mut x: u32 = 7;
        let mut next = || {
            x = x.wrapping_mul(1664525).wrapping_add(1013904223);
            (x >> 8) as f32 / (1 << 23) as f32 - 1.0
        };
        for _ in 0..20_000 {
            let q = Quat::from_xyzw(next(), next(), next(), next());
            let (s, c) = sin_cos_half_degrees(next() * 720.0);
            for (axis, r) in [
                (Channel::Xrotation, Quat::from_xyzw(s, 0.0, 0.0, c)),
                (Channel::Yrotation, Quat::from_xyzw(0.0, s, 0.0, c)),
                (Channel::Zrotation, Quat::from_xyzw(0.0, 0.0, s, c)),
            ] {
                let (ours, full) = (times_axis(q, axis, s, c), q * r);
                // Equal as numbers; bit for bit except where a component is zero (its sign).
                assert_eq!(ours, full, "{q:?} {axis:?} {s} {c}");
                for (a, b) in ours.to_array().iter().zip(full.to_array()) {
                    assert!(*a == 0.0 || a.to_bits() == b.to_bits(), "{q:?} {axis:?}");
                }
            }
        }
    }

    /// A clip of `frames` frames: a 6-channel root and a chain of three-channel joints, every
    /// value different, angles in every quadrant.
    fn clip(frames: usize, lazy: bool) -> super::Clip {
        use std::fmt::Write;
        let mut s = String::from("HIERARCHY\nROOT Hips\n{\nOFFSET 0 90 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n");
        for k in 0..12 {
            let _ = writeln!(
                s,
                "JOINT j{k}\n{{\nOFFSET 0.{k} 3 -0.2\nCHANNELS 3 Zrotation Yrotation Xrotation"
            );
        }
        s += "End Site\n{\nOFFSET 0 1 0\n}\n";
        s += &"}\n".repeat(13);
        let _ = write!(s, "MOTION\nFrames: {frames}\nFrame Time: 0.01\n");
        for f in 0..frames {
            for c in 0..42 {
                let _ = write!(s, "{:.4} ", ((f * 7 + c * 13) % 360) as f32 - 180.0);
            }
            s += "\n";
        }
        let bvh = crate::anim::bvh::parse(s.as_bytes(), "t").expect("parses");
        let mode = super::TranslationMode::Auto;
        if lazy {
            super::Clip::new_lazy(bvh, mode)
        } else {
            super::Clip::new(bvh, mode)
        }
    }

    #[test]
    fn a_lazy_clip_summarises_without_decoding_and_poses_as_an_eager_one() {
        use crate::anim::BindPose;
        // Long enough for several pieces, so the bounds run on several threads.
        let (lazy, eager) = (clip(20_000, true), clip(20_000, false));
        assert!(eager.is_decoded() && !lazy.is_decoded());
        assert_eq!(lazy.bounds(), eager.bounds());
        for choice in [BindPose::Auto, BindPose::Rest, BindPose::Frame(7)] {
            assert_eq!(lazy.bind_pose(choice), eager.bind_pose(choice), "{choice}");
        }
        assert!(
            !lazy.is_decoded(),
            "the bounds and the bind pose keep nothing"
        );
        let (mut a, mut b) = (Vec::new(), Vec::new());
        lazy.world_at_time(12.345, super::Wrap::Loop, &mut a);
        eager.world_at_time(12.345, super::Wrap::Loop, &mut b);
        assert_eq!(a, b);
        assert!(lazy.is_decoded(), "the first pose decodes the clip");
        for f in [0, 1, 4_095, 4_096, 19_999] {
            lazy.world_at_frame(f, &mut a);
            eager.world_at_frame(f, &mut b);
            assert_eq!(a, b, "frame {f}");
        }
        // And the bounds of a clip decoded after all are the same again.
        assert_eq!(lazy.bounds(), eager.bounds());
    }

    /// The quadrant step as it was written before it lost its branches.
    fn with_a_match(degrees: f32) -> (f32, f32) {
        use std::f64::consts::{FRAC_PI_2, PI};
        let x = degrees as f64 * (PI / 360.0);
        let q = x * (2.0 / PI);
        let k = (q + if q >= 0.0 { 0.5 } else { -0.5 }) as i64;
        let r = x - k as f64 * FRAC_PI_2;
        let z = r * r;
        let sin = r + r
            * z
            * (-0.166_666_666_416_265_24
                + z * (0.008_333_329_385_889_463
                    + z * (-0.000_198_393_348_360_966_32 + z * 0.000_002_718_311_493_989_822)));
        let cos = 1.0
            + z * (-0.499_999_997_251_031
                + z * (0.041_666_623_323_739_06
                    + z * (-0.001_388_676_377_460_993 + z * 0.000_024_390_448_796_277_41)));
        let (s, c) = match k & 3 {
            0 => (sin, cos),
            1 => (cos, -sin),
            2 => (-sin, -cos),
            _ => (-cos, sin),
        };
        (s as f32, c as f32)
    }

    #[test]
    fn the_branchless_quadrant_is_the_match() {
        let bits = |(s, c): (f32, f32)| (s.to_bits(), c.to_bits());
        let mut d = -100_000.0f32;
        while d <= 100_000.0 {
            assert_eq!(bits(sin_cos_half_degrees(d)), bits(with_a_match(d)), "{d}");
            d += 1.37;
        }
        for d in [
            0.0f32, -0.0, 90.0, -90.0, 180.0, -180.0, 270.0, 360.0, 1e9, -3e38, 3e38,
        ] {
            assert_eq!(bits(sin_cos_half_degrees(d)), bits(with_a_match(d)), "{d}");
        }
    }

    #[test]
    fn half_angle_sin_cos_matches_libm() {
        let mut d = -1080.0f32;
        while d <= 1080.0 {
            let (s, c) = sin_cos_half_degrees(d);
            let (es, ec) = (d as f64).to_radians().mul_add(0.5, 0.0).sin_cos();
            assert!(
                (s as f64 - es).abs() < 2e-7 && (c as f64 - ec).abs() < 2e-7,
                "{d}"
            );
            d += 0.37;
        }
    }
}
