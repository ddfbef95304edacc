//! `vkskin pose FILE.bvh`: world positions (and matrices) of every joint at chosen frames or
//! times, in the file's own units and axes.

use std::path::PathBuf;

use std::io::Write;

use glam::Mat4;
use vkskin::anim::{Clip, PoseAt, TranslationMode, Wrap};

#[derive(clap::Args)]
pub struct Args {
    /// The BVH file, or a glTF character (.glb/.gltf): its animation's joints, in the
    /// character's frame (its joint order, parents first).
    pub file: PathBuf,
    /// glTF FILE: the animation, by name or index (default: the first).
    #[arg(long, value_name = "NAME|INDEX", allow_hyphen_values = true)]
    pub animation: Option<String>,
    /// glTF FILE: the node whose skinned mesh gives the skeleton (default: the first).
    #[arg(long, value_name = "NAME")]
    pub node: Option<String>,
    /// A frame index (repeatable, at most 100000 --frame and --time in all). With neither
    /// --frame nor --time: frames 0, n/3, 2n/3, n-1.
    #[arg(long = "frame")]
    pub frames: Vec<usize>,
    /// A time in seconds (repeatable), sampled between frames; 0 to the clip's duration.
    #[arg(long = "time", allow_negative_numbers = true)]
    pub times: Vec<f64>,
    /// How position channels combine with OFFSET: auto, add or replace.
    #[arg(long, default_value = "auto")]
    pub translation: TranslationMode,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also print each joint's world matrix (16 numbers, column-major).
    #[arg(long)]
    pub matrices: bool,
}

/// Most `--frame` and `--time` values one command takes (each is one pose in the output).
pub const MAX_SAMPLES: usize = 100_000;

pub fn run(args: Args) -> Result<(), super::Error> {
    let requested = args.frames.len() + args.times.len();
    if requested > MAX_SAMPLES {
        return Err(format!(
            "{requested} --frame and --time values given; at most {MAX_SAMPLES} are allowed"
        )
        .into());
    }
    let clip = super::load_any_clip(
        &args.file,
        args.translation,
        &args.animation,
        args.node.as_deref(),
    )?;
    let n = clip.frame_count();
    let mut frames = args.frames.clone();
    if frames.is_empty() && args.times.is_empty() {
        frames = default_frames(n);
    }
    for &f in &frames {
        super::check_frame(&args.file, &clip, f)?;
    }
    // One rule with render and skin: a time outside the clip is an error, not clamped.
    for &t in &args.times {
        super::check_clip_time(&args.file, &clip, "--time", t)?;
    }
    let samples: Vec<Sample> = frames
        .iter()
        .map(|&f| Sample::Frame(f))
        .chain(args.times.iter().map(|&t| Sample::Time(t)))
        .collect();

    // Every pose is checked before anything is printed, so that a clip whose values overflow
    // gives one error line, not half an output. Poses are computed again while printing, one at
    // a time: the output may be far larger than memory should hold (a million joints).
    let mut world = Vec::new();
    for s in &samples {
        s.pose(&clip, &mut world);
        clip.check_finite(s.at(), &world)
            .map_err(|e| format!("{}: {e}", vkskin::input::shown_path(&args.file)))?;
    }

    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::with_capacity(1 << 16, stdout.lock());
    let written = if args.json {
        write_json(&mut out, &clip, &samples, args.matrices)
    } else {
        write_table(&mut out, &clip, &samples, args.matrices)
    };
    written
        .and_then(|()| out.flush())
        .map_err(super::info::stdout_failed)
}

/// Frames 0, n/3, 2n/3 and n-1 (the frames the reference data uses), without repeats.
fn default_frames(n: usize) -> Vec<usize> {
    let mut v: Vec<usize> = [0, n / 3, 2 * n / 3, n.saturating_sub(1)]
        .into_iter()
        .collect();
    v.dedup();
    v
}

/// One requested pose.
#[derive(Clone, Copy)]
enum Sample {
    Frame(usize),
    Time(f64),
}

impl Sample {
    fn pose(self, clip: &Clip, world: &mut Vec<Mat4>) {
        match self {
            Sample::Frame(f) => clip.world_at_frame(f, world),
            Sample::Time(t) => clip.world_at_time(t, Wrap::Clamp, world),
        }
    }

    fn at(self) -> PoseAt {
        match self {
            Sample::Frame(f) => PoseAt::Frame(f),
            Sample::Time(t) => PoseAt::Time(t),
        }
    }

    /// The key in the JSON maps and the table's heading.
    fn key(self) -> String {
        match self {
            Sample::Frame(f) => f.to_string(),
            Sample::Time(t) => t.to_string(),
        }
    }
}

/// The JSON, written as it is produced:
///
/// `{"joints":[...],"frame_count":N,"frame_time":T,"translation":{...},"frames":{...}`
/// then `"times"` (with `--time`), `"matrices"` and `"time_matrices"` (with `--matrices`).
///
/// The bytes are those `serde_json` gives for the same document built in memory (tested): keys
/// in that order, a repeated key kept at its first place, numbers spelled by `serde_json`.
fn write_json(
    out: &mut impl Write,
    clip: &Clip,
    samples: &[Sample],
    with_matrices: bool,
) -> std::io::Result<()> {
    let joints = &clip.skeleton.joints;
    out.write_all(b"{\"joints\":[")?;
    for (i, j) in joints.iter().enumerate() {
        if i > 0 {
            out.write_all(b",")?;
        }
        serde_json::to_writer(&mut *out, &j.name)?;
    }
    write!(
        out,
        "],\"frame_count\":{},\"frame_time\":",
        clip.frame_count()
    )?;
    serde_json::to_writer(&mut *out, &clip.frame_time())?;
    // A name given to two joints is one key: the first joint's place, the last joint's rule.
    let mut translation: Vec<(&str, &str)> = Vec::new();
    for (j, rule) in joints.iter().zip(&clip.rules) {
        if let Some(r) = rule {
            match translation.iter_mut().find(|(name, _)| *name == j.name) {
                Some(entry) => entry.1 = r.name(),
                None => translation.push((&j.name, r.name())),
            }
        }
    }
    out.write_all(b",\"translation\":{")?;
    for (i, (name, rule)) in translation.iter().enumerate() {
        if i > 0 {
            out.write_all(b",")?;
        }
        serde_json::to_writer(&mut *out, name)?;
        out.write_all(b":")?;
        serde_json::to_writer(&mut *out, rule)?;
    }
    out.write_all(b"}")?;

    // Each sample once, at its first place (the same key always holds the same pose).
    let mut seen = std::collections::HashSet::new();
    let unique: Vec<(String, Sample)> = samples
        .iter()
        .map(|s| (s.key(), *s))
        .filter(|(key, s)| seen.insert((key.clone(), matches!(s, Sample::Frame(_)))))
        .collect();
    let frames: Vec<&(String, Sample)> = unique
        .iter()
        .filter(|(_, s)| matches!(s, Sample::Frame(_)))
        .collect();
    let times: Vec<&(String, Sample)> = unique
        .iter()
        .filter(|(_, s)| matches!(s, Sample::Time(_)))
        .collect();
    let mut world = Vec::new();
    let mut section = |out: &mut dyn Write,
                       name: &str,
                       list: &[&(String, Sample)],
                       matrices: bool|
     -> std::io::Result<()> {
        write!(out, ",\"{name}\":{{")?;
        for (i, (key, sample)) in list.iter().enumerate() {
            if i > 0 {
                out.write_all(b",")?;
            }
            serde_json::to_writer(&mut *out, key)?;
            out.write_all(b":[")?;
            sample.pose(clip, &mut world);
            for (k, m) in world.iter().enumerate() {
                if k > 0 {
                    out.write_all(b",")?;
                }
                if matrices {
                    serde_json::to_writer(&mut *out, &m.to_cols_array().map(short))?;
                } else {
                    serde_json::to_writer(&mut *out, &m.w_axis.truncate().to_array().map(short))?;
                }
            }
            out.write_all(b"]")?;
        }
        out.write_all(b"}")
    };
    section(out, "frames", &frames, false)?;
    if !times.is_empty() {
        section(out, "times", &times, false)?;
    }
    if with_matrices {
        section(out, "matrices", &frames, true)?;
        if !times.is_empty() {
            section(out, "time_matrices", &times, true)?;
        }
    }
    out.write_all(b"}\n")
}

/// An f32 as the f64 with the same shortest decimal spelling, so JSON says `148.82938`, not
/// the f32's exact binary value `148.82937622070312`.
fn short(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(x as f64)
}

fn write_table(
    out: &mut impl Write,
    clip: &Clip,
    samples: &[Sample],
    with_matrices: bool,
) -> std::io::Result<()> {
    // Names escaped: a joint named with an ESC would drive the terminal (`--json` leaves
    // that to JSON's own escapes).
    let names: Vec<String> = clip
        .skeleton
        .joints
        .iter()
        .map(|j| vkskin::input::escaped(&j.name))
        .collect();
    let width = names
        .iter()
        .map(|n| n.chars().count())
        .max()
        .unwrap_or(5)
        .max(5);
    let mut world = Vec::new();
    for sample in samples {
        match sample {
            Sample::Frame(f) => writeln!(out, "frame {f}")?,
            Sample::Time(t) => writeln!(out, "time {t} s")?,
        }
        sample.pose(clip, &mut world);
        writeln!(
            out,
            "  {:width$}  {:>12} {:>12} {:>12}",
            "joint", "x", "y", "z"
        )?;
        for (name, m) in names.iter().zip(&world) {
            let p = m.w_axis;
            writeln!(
                out,
                "  {:width$}  {:12.5} {:12.5} {:12.5}",
                name, p.x, p.y, p.z
            )?;
            if with_matrices {
                let c = m.to_cols_array();
                writeln!(out, "  {:width$}  matrix (column-major) {:?}", "", c)?;
            }
        }
        writeln!(out)?;
    }
    Ok(())
}
