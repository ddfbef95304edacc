//! `vkskin export CLIP.bvh [--mesh CHARACTER] -o OUT.glb | OUT.gltf`: the skinned, animated
//! character as glTF 2.0, for any engine (the library's [`vkskin::export`] makes the bytes;
//! this writes them, atomically).

use std::io::Write as _;
use std::path::{Path, PathBuf};

use vkskin::export::{self, ExportOptions, Keys};
use vkskin::mesh::blend::BlendMode;

use super::bind::RigArgs;
use super::render::FrameRange;

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub rig: RigArgs,
    /// The file to write: .glb (one binary file) or .gltf (JSON, with its buffer in a .bin of
    /// the same name beside it).
    #[arg(short, long)]
    pub output: PathBuf,
    /// rigid (each vertex follows one joint), linear (up to four weighted joints: glTF's own
    /// skinning) or auto: linear where the mesh has weights (the mannequin's smooth ones, a
    /// character's, --bind weights= or smooth), else rigid. glTF has no dual quaternions.
    #[arg(long, default_value = "auto", value_name = "MODE")]
    pub blend: vkskin::options::BlendChoice,
    /// Export frames A to B (inclusive), e.g. 0..120; the animation starts at 0 s.
    #[arg(long, conflicts_with_all = ["from", "rest"])]
    pub frames: Option<FrameRange>,
    /// Export from this time (seconds, 0 to the clip's duration); the animation starts at 0 s.
    #[arg(long, allow_negative_numbers = true, conflicts_with = "rest")]
    pub from: Option<f64>,
    /// With --from: export up to this time (default: the clip's end).
    #[arg(long, allow_negative_numbers = true, requires = "from")]
    pub to: Option<f64>,
    /// Keys per second, blending the clip's frames (0.1 to 1000; default: one key per frame of
    /// the clip, exactly).
    #[arg(long, conflicts_with = "rest")]
    pub fps: Option<f64>,
    /// No mesh and no skin: the joints as nodes and the animation (what Blender writes from a
    /// BVH).
    #[arg(long)]
    pub skeleton_only: bool,
    /// No animation: the character in its bind pose.
    #[arg(long)]
    pub rest: bool,
}

pub fn run(args: Args) -> Result<(), super::Error> {
    let format = output_format(&args.output)?;
    super::check_not_an_input(&args.output, &super::rig_inputs(&args.rig))?;
    super::check_output_file(&args.output, "a .glb or .gltf file")?;
    let bin_path = args.output.with_extension("bin");
    if format == Format::Gltf {
        super::check_not_an_input(&bin_path, &super::rig_inputs(&args.rig))?;
        super::check_output_file(&bin_path, "a .bin file")?;
    }
    if let Some(fps) = args.fps {
        super::check_range("--fps", fps, 0.1..=1000.0)?;
    }
    // Without a mesh to export, the mannequin is not built at all. The clip is not decoded
    // ahead: the export visits each frame once or twice, decoding it as it goes, so a long clip
    // costs its channel values and the output, not 32 bytes more per joint per frame.
    let options = vkskin::rig::RigOptions {
        skeleton_only: args.skeleton_only && args.rig.mesh.is_none(),
        ..args.rig.options()
    };
    options.check()?;
    let bvh = vkskin::anim::bvh::load(&args.rig.file)?;
    for w in &bvh.warnings {
        eprintln!("warning: {w}");
    }
    let clip = vkskin::anim::Clip::new_lazy(bvh, args.rig.translation);
    let rig =
        super::bind::rig_from_clip(&vkskin::input::shown_path(&args.rig.file), &options, clip)?;
    let clip = rig.clip();
    let file = Path::new(&args.rig.file);
    let mode = match args.blend {
        vkskin::options::BlendChoice::Auto if rig.has_blend_weights() => BlendMode::Linear,
        vkskin::options::BlendChoice::Auto => BlendMode::Rigid,
        vkskin::options::BlendChoice::Mode(BlendMode::DualQuat) => {
            return Err(
                "--blend dualquat: glTF skins blend linearly (the specification has no \
                 dual quaternion skinning); use --blend linear or rigid"
                    .into(),
            )
        }
        vkskin::options::BlendChoice::Mode(m) => m,
    };
    let last = clip.frame_count().saturating_sub(1);
    let (first_frame, last_frame) = match args.frames {
        Some(FrameRange { first, last: b }) => {
            if b > last {
                return Err(format!(
                    "{}: --frames {first}..{b} is out of range: the clip has {} frames (0 to \
                     {last})",
                    vkskin::input::shown_path(file),
                    clip.frame_count()
                )
                .into());
            }
            (first, b)
        }
        None => (0, last),
    };
    let ft = clip.frame_time();
    let keys = match (args.from, args.fps) {
        (Some(t0), fps) => {
            super::check_clip_time(file, clip, "--from", t0)?;
            let t1 = args.to.unwrap_or(clip.duration());
            super::check_clip_time(file, clip, "--to", t1)?;
            if t1 < t0 {
                return Err(format!("--from {t0} --to {t1}: --to comes before --from").into());
            }
            let d = clip.duration();
            Keys::Times {
                start: t0.clamp(0.0, d),
                end: t1.clamp(0.0, d),
                fps: fps.unwrap_or(1.0 / ft),
            }
        }
        (None, Some(fps)) => Keys::Times {
            start: first_frame as f64 * ft,
            end: last_frame as f64 * ft,
            fps,
        },
        (None, None) => Keys::Frames {
            first: first_frame,
            last: last_frame,
        },
    };
    let name = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "clip".to_string());
    let options = ExportOptions {
        keys,
        blend: mode,
        skeleton_only: args.skeleton_only,
        rest: args.rest,
        name,
    };
    let written = match format {
        Format::Glb => {
            let (bytes, written) = export::export_glb(&rig, &options)?;
            vkskin::output::AtomicFile::write_file(&args.output, &bytes)?;
            written
        }
        Format::Gltf => {
            let bin_name = bin_path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let (json, bin, written) = export::export_gltf(&rig, &options, &uri_escape(&bin_name))?;
            write_pair(&args.output, &json, &bin_path, &bin)?;
            written
        }
    };
    let what = if args.skeleton_only {
        format!("{} joints, no mesh", written.joints)
    } else {
        format!(
            "{} joints, {} vertices, {} triangles, {} skinning",
            written.joints,
            written.vertices,
            written.triangles,
            mode.name()
        )
    };
    let motion = if written.keys == 0 {
        "no animation".to_string()
    } else {
        format!(
            "{} key{} in {} channels",
            written.keys,
            if written.keys == 1 { "" } else { "s" },
            written.channels
        )
    };
    let also = match format {
        Format::Gltf => format!(" and {}", vkskin::input::shown_path(&bin_path)),
        Format::Glb => String::new(),
    };
    outln!(
        "wrote {}{also} ({what}; {motion})",
        vkskin::input::shown_path(&args.output)
    )
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Format {
    Glb,
    Gltf,
}

/// The output's kind, from its name: `.glb` or `.gltf`, nothing else (an export named
/// `walk.png` would be a glTF under an image's name).
fn output_format(path: &Path) -> Result<Format, super::Error> {
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match extension.as_deref() {
        Some("glb") => Ok(Format::Glb),
        Some("gltf") => Ok(Format::Gltf),
        _ => Err(format!(
            "{}: export writes glTF: name a .glb file (or .gltf, with a .bin beside it)",
            vkskin::input::shown_path(path)
        )
        .into()),
    }
}

/// Writes the `.gltf` and its `.bin` so that neither name ever holds half a file: both are
/// written in full to temporary names first; then the `.bin` is renamed into place, then the
/// `.gltf`, with signals held back between the two. A failure before the renames leaves both
/// older files as they were.
fn write_pair(gltf: &Path, json: &[u8], bin: &Path, data: &[u8]) -> Result<(), super::Error> {
    let mut bin_file = vkskin::output::AtomicFile::create(bin)?;
    bin_file
        .write_all(data)
        .map_err(|e| bin_file.error(format!("cannot write: {e}")))?;
    let mut gltf_file = vkskin::output::AtomicFile::create(gltf)?;
    gltf_file
        .write_all(json)
        .map_err(|e| gltf_file.error(format!("cannot write: {e}")))?;
    vkskin::output::AtomicFile::commit_all(vec![bin_file, gltf_file])?;
    Ok(())
}

/// A file name as a URI reference: the characters a URI cannot hold as they are, percent-encoded
/// (`my walk.bin` → `my%20walk.bin`), as glTF's `uri` must be.
fn uri_escape(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~!$&'()*+,;=@".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}
