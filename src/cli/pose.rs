//! `vkskin pose FILE.bvh`: world positions (and matrices) of every joint at chosen frames or
//! times, in the file's own units and axes.

use std::path::PathBuf;

use serde_json::{json, Map, Value};
use vkskin::anim::{Clip, TranslationMode, Wrap};

#[derive(clap::Args)]
pub struct Args {
    /// The BVH file.
    pub file: PathBuf,
    /// A frame index (repeatable). With neither --frame nor --time: frames 0, n/3, 2n/3, n-1.
    #[arg(long = "frame")]
    pub frames: Vec<usize>,
    /// A time in seconds (repeatable), sampled between frames (clamped to the clip).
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

pub fn run(args: Args) -> Result<(), super::Error> {
    let clip = super::load_clip(&args.file, args.translation)?;
    let n = clip.frame_count();
    let mut frames = args.frames.clone();
    if frames.is_empty() && args.times.is_empty() {
        frames = default_frames(n);
    }
    for &f in &frames {
        super::check_frame(&args.file, &clip, f)?;
    }
    for &t in &args.times {
        super::check_time(t)?;
    }

    // (key, matrices) for every requested sample, frames first.
    let mut samples = Vec::new();
    for &f in &frames {
        let mut world = Vec::new();
        clip.world_at_frame(f, &mut world);
        samples.push((f.to_string(), world, true));
    }
    for &t in &args.times {
        let mut world = Vec::new();
        clip.world_at_time(t, Wrap::Clamp, &mut world);
        samples.push((t.to_string(), world, false));
    }

    if args.json {
        println!("{}", to_json(&clip, &samples, args.matrices));
    } else {
        print_table(&clip, &samples, args.matrices);
    }
    Ok(())
}

/// Frames 0, n/3, 2n/3 and n-1 (the frames the reference data uses), without repeats.
fn default_frames(n: usize) -> Vec<usize> {
    let mut v: Vec<usize> = [0, n / 3, 2 * n / 3, n.saturating_sub(1)]
        .into_iter()
        .collect();
    v.dedup();
    v
}

type Sample = (String, Vec<glam::Mat4>, bool);

fn to_json(clip: &Clip, samples: &[Sample], with_matrices: bool) -> String {
    let joints: Vec<&str> = clip
        .skeleton
        .joints
        .iter()
        .map(|j| j.name.as_str())
        .collect();
    let mut translation = Map::new();
    for (j, rule) in clip.skeleton.joints.iter().zip(&clip.rules) {
        if let Some(r) = rule {
            translation.insert(j.name.clone(), json!(r.name()));
        }
    }
    let (mut frames, mut times, mut matrices, mut time_matrices) =
        (Map::new(), Map::new(), Map::new(), Map::new());
    for (key, world, is_frame) in samples {
        let positions: Vec<[f64; 3]> = world
            .iter()
            .map(|m| m.w_axis.truncate().to_array().map(short))
            .collect();
        let mats: Vec<[f64; 16]> = world.iter().map(|m| m.to_cols_array().map(short)).collect();
        if *is_frame {
            frames.insert(key.clone(), json!(positions));
            matrices.insert(key.clone(), json!(mats));
        } else {
            times.insert(key.clone(), json!(positions));
            time_matrices.insert(key.clone(), json!(mats));
        }
    }
    let mut out = Map::new();
    out.insert("joints".into(), json!(joints));
    out.insert("frame_count".into(), json!(clip.frame_count()));
    out.insert("frame_time".into(), json!(clip.frame_time()));
    out.insert("translation".into(), Value::Object(translation));
    out.insert("frames".into(), Value::Object(frames));
    if !times.is_empty() {
        out.insert("times".into(), Value::Object(times));
    }
    if with_matrices {
        out.insert("matrices".into(), Value::Object(matrices));
        if !time_matrices.is_empty() {
            out.insert("time_matrices".into(), Value::Object(time_matrices));
        }
    }
    Value::Object(out).to_string()
}

/// An f32 as the f64 with the same shortest decimal spelling, so JSON says `148.82938`, not
/// the f32's exact binary value `148.82937622070312`.
fn short(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(x as f64)
}

fn print_table(clip: &Clip, samples: &[Sample], with_matrices: bool) {
    let width = clip
        .skeleton
        .joints
        .iter()
        .map(|j| j.name.chars().count())
        .max()
        .unwrap_or(5)
        .max(5);
    for (key, world, is_frame) in samples {
        if *is_frame {
            println!("frame {key}");
        } else {
            println!("time {key} s");
        }
        println!("  {:width$}  {:>12} {:>12} {:>12}", "joint", "x", "y", "z");
        for (j, m) in clip.skeleton.joints.iter().zip(world) {
            let p = m.w_axis;
            println!(
                "  {:width$}  {:12.5} {:12.5} {:12.5}",
                j.name, p.x, p.y, p.z
            );
            if with_matrices {
                let c = m.to_cols_array();
                println!("  {:width$}  matrix (column-major) {:?}", "", c);
            }
        }
        println!();
    }
}
