//! `vkskin info FILE.bvh`: what a BVH file holds and how vkskin reads it.

use std::path::PathBuf;

use vkskin::anim::pose::BOUNDS_BUDGET;
use vkskin::anim::{Clip, TranslationMode};

#[derive(clap::Args)]
pub struct Args {
    /// The BVH file, or a glTF character (.glb/.gltf): its animation as a clip on its
    /// skeleton.
    pub file: PathBuf,
    /// glTF FILE: the animation, by name or index (default: the first).
    #[arg(long, value_name = "NAME|INDEX", allow_hyphen_values = true)]
    pub animation: Option<String>,
    /// glTF FILE: the node whose skinned mesh gives the skeleton (default: the first).
    #[arg(long, value_name = "NAME")]
    pub node: Option<String>,
    /// How position channels combine with OFFSET: auto, add or replace.
    #[arg(long, default_value = "auto")]
    pub translation: TranslationMode,
}

pub fn run(args: Args) -> Result<(), super::Error> {
    if super::is_gltf(&args.file) {
        let animated = super::load_gltf_clip(
            &args.file,
            args.translation,
            &args.animation,
            args.node.as_deref(),
        )?;
        // A skinned glTF is a character in its own frame, bound by its inverse bind matrices:
        // the bind-pose search and the up-axis guess are the mannequin's, not its. (A glTF of
        // joints alone is played with the mannequin, like a BVH, and gets them.)
        let skinned = !animated.skeleton_only;
        let text = describe(
            &vkskin::input::shown_path(&args.file),
            &animated.clip,
            skinned,
        );
        return write_stdout(text.as_bytes());
    }
    if args.animation.is_some() || args.node.is_some() {
        // Not a glTF: the one line that says these flags are a glTF's.
        super::load_any_clip(
            &args.file,
            args.translation,
            &args.animation,
            args.node.as_deref(),
        )?;
    }
    // `load_clip` without the decode: `info` never plays the clip, it only summarises it, and
    // the bounds and the bind-pose search decode each frame as they reach it (see
    // `Clip::new_lazy`), keeping nothing: on the 100 MB benchmark file a third less work
    // after the parse, and 100 MB less memory (BENCHMARKS.md, "Loading").
    let clip = Clip::new_lazy(super::load_bvh(&args.file)?, args.translation);
    let text = describe(&vkskin::input::shown_path(&args.file), &clip, false);
    write_stdout(text.as_bytes())
}

/// Writes all of `bytes` to standard output and flushes it; a failure (`> /dev/full`, a closed
/// terminal) is one error line and exit 2, never `print!`'s panic.
pub(super) fn write_stdout(bytes: &[u8]) -> Result<(), super::Error> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(bytes)
        .and_then(|()| out.flush())
        .map_err(stdout_failed)
}

/// The one line for a failed write to standard output.
pub(super) fn stdout_failed(e: std::io::Error) -> super::Error {
    format!("cannot write to standard output: {e}").into()
}

/// Tree levels shown by indentation; deeper joints print their depth.
const MAX_INDENT: usize = 24;

/// The summary `info` prints. `character`: the clip is a skinned glTF's own animation, drawn in
/// the file's frame with its own bind pose, so the bind-pose and up-axis lines say that instead
/// of what the mannequin would choose.
fn describe(name: &str, clip: &Clip, character: bool) -> String {
    use std::fmt::Write;
    let s = &clip.skeleton;
    let mut out = String::new();
    let roots = s.roots().count();
    let _ = writeln!(out, "file:        {name}");
    let _ = writeln!(
        out,
        "joints:      {} ({} root{}, {} End Sites, {} channels per frame)",
        s.len(),
        roots,
        if roots == 1 { "" } else { "s" },
        s.end_sites.len(),
        s.channel_count()
    );
    let _ = writeln!(
        out,
        "frames:      {} at {} s ({} fps), duration {} s",
        clip.frame_count(),
        clip.frame_time(),
        three(1.0 / clip.frame_time()),
        three(clip.duration())
    );
    if character {
        let _ = writeln!(
            out,
            "bind pose:   the file's own (its inverse bind matrices: a character in its own frame)"
        );
        let _ = writeln!(out, "up axis:     +Y (glTF's)");
    } else {
        bind_and_up(&mut out, name, clip);
    }
    describe_rest(out, name, clip)
}

/// The bind pose the binding commands choose by default for the mannequin, and the up axis
/// guessed in it, with one warning when either is in doubt.
fn bind_and_up(out: &mut String, name: &str, clip: &Clip) {
    use std::fmt::Write;
    let s = &clip.skeleton;
    let bind = clip
        .bind_pose(vkskin::anim::BindPose::Auto)
        .expect("auto never names a frame out of range");
    let _ = writeln!(out, "bind pose:   {} ({})", bind.name(), bind.reason);
    let up = vkskin::anim::UpAxis::guess_in(s, &bind.world);
    let from = match bind.frame {
        None => "the rest pose".to_string(),
        Some(f) => format!("frame {f}, the bind pose"),
    };
    let _ = writeln!(out, "up axis:     {} (guessed from {from})", up.up.name());
    // One warning line for a doubtful figure, whichever the doubts: both fixes named, the
    // frame a concrete one (a star rest pose lies down whatever `--up` says; a frame where the
    // figure stands fixes it).
    let mut doubts = Vec::new();
    if let Some(why) = &bind.doubt {
        doubts.push(format!(
            "the rest pose is not a plausible figure ({why}) and no frame tried is either"
        ));
    }
    if !up.confident {
        doubts.push(format!(
            "the up axis guess {} is not sure: {}",
            up.up.name(),
            up.doubt
        ));
    }
    if !doubts.is_empty() {
        eprintln!(
            "warning: {name}: {}; if the figure lies down or looks wrong, give the other commands {}",
            doubts.join("; "),
            super::hint::figure_fixes(clip.suggested_bind_frame())
        );
    }
}

/// The rest of the summary: the bounds, the translation rules, the joint tree.
fn describe_rest(mut out: String, name: &str, clip: &Clip) -> String {
    use std::fmt::Write;
    let s = &clip.skeleton;
    // A frame whose values overflow (a rotation of 3e38) has no place to be: the bounds leave
    // it out. Say so, naming the first such frame and joint as `pose` does, rather than let
    // the bounds quietly describe a different clip from the one in the file.
    if let Err(e) = first_non_finite(clip) {
        eprintln!("warning: {name}: {e}; the bounds leave out the frames that are not finite");
    }
    let (min, max) = clip.bounds();
    let _ = writeln!(
        out,
        "bounds:      min [{}, {}, {}]  max [{}, {}, {}]  (all frames, joints and End Sites)",
        three(min.x.into()),
        three(min.y.into()),
        three(min.z.into()),
        three(max.x.into()),
        three(max.y.into()),
        three(max.z.into())
    );
    let _ = writeln!(
        out,
        "\njoint tree (channels in file order; translation rule):"
    );
    let depths = s.depths();
    let ends_per_joint = {
        let mut v = vec![0usize; s.len()];
        for e in &s.end_sites {
            v[e.parent] += 1;
        }
        v
    };
    for (i, j) in s.joints.iter().enumerate() {
        let channels: Vec<&str> = j.channels.iter().map(|c| c.name()).collect();
        let order: String = j
            .channels
            .iter()
            .filter(|c| c.is_rotation())
            .map(|c| &c.name()[..1])
            .collect();
        let rule = match clip.rules[i] {
            Some(r) => format!("; translation {}", r.name()),
            None => String::new(),
        };
        // Deep chains are shown with their depth, not with thousands of spaces.
        let indent = |depth: usize| {
            if depth <= MAX_INDENT {
                "  ".repeat(depth)
            } else {
                format!("{}(depth {depth}) ", "  ".repeat(MAX_INDENT))
            }
        };
        // The name escaped: a joint named with an ESC would drive the terminal.
        let _ = writeln!(
            out,
            "{:3} {}{}  [{}{}]{}",
            i,
            indent(depths[i]),
            vkskin::input::escaped(&j.name),
            channels.join(" "),
            if order.is_empty() {
                String::new()
            } else {
                format!("; rotation order {order}")
            },
            rule
        );
        for _ in 0..ends_per_joint[i] {
            let _ = writeln!(out, "    {}End Site", indent(depths[i] + 1));
        }
    }
    out
}

/// A number as `info` prints it: three decimals as it always has (`30.000`, `-1.234`), but
/// with four significant digits in scientific notation where three decimals would hide it
/// (`1.000e-6` s, not `0.000`; `2.778e-4` fps for a frame time of an hour) or stretch it to
/// forty digits (`3.400e38`). Zero stays `0.000`.
fn three(x: f64) -> String {
    let a = x.abs();
    if x.is_finite() && a != 0.0 && !(1e-3..1e9).contains(&a) {
        format!("{x:.3e}")
    } else {
        format!("{x:.3}")
    }
}

/// The first frame (at most [`BOUNDS_BUDGET`] joint poses in all, sampled as
/// `Clip::bounds` samples a long clip) whose pose is not finite, as `pose` names it.
fn first_non_finite(clip: &Clip) -> Result<(), vkskin::anim::NonFinite> {
    let n = clip.frame_count();
    let stride = (n.saturating_mul(clip.skeleton.len().max(1)) / BOUNDS_BUDGET).max(1);
    let mut world = Vec::new();
    for frame in (0..n).step_by(stride).chain(n.checked_sub(1)) {
        clip.world_at_frame(frame, &mut world);
        clip.check_finite_at_frame(frame, &world)?;
    }
    Ok(())
}
