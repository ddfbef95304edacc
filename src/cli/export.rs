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
    /// No mesh: the joints as nodes, their skin (the joints and their inverse bind matrices)
    /// and the animation, as Blender writes a BVH; the mannequin is not built.
    #[arg(long)]
    pub skeleton_only: bool,
    /// No animation: the character in its bind pose.
    #[arg(long)]
    pub rest: bool,
}

pub fn run(args: Args) -> Result<(), super::Error> {
    let format = output_format(&args.output)?;
    // What the command reads: the clip, the mesh, the weights — and the buffers an input .gltf
    // names, which are inputs too (`--mesh mine.gltf -o char.gltf`, where mine.gltf reads
    // char.bin, would otherwise replace the character's own data while reading it).
    let inputs = super::rig_inputs(&args.rig);
    let buffers: Vec<PathBuf> = inputs.iter().flat_map(|p| gltf_buffers(p)).collect();
    let mut all_inputs = inputs.clone();
    all_inputs.extend(buffers.iter().map(PathBuf::as_path));
    super::check_not_an_input(&args.output, &all_inputs)?;
    super::check_output_file(&args.output, "a .glb or .gltf file")?;
    // The .bin goes beside the file the .gltf name finally is (a symlink's target), since the
    // .gltf names it by a path relative to itself.
    let is_link = std::fs::symlink_metadata(&args.output).is_ok_and(|m| m.file_type().is_symlink());
    let bin_path = if is_link {
        std::fs::canonicalize(&args.output).unwrap_or_else(|_| args.output.clone())
    } else {
        args.output.clone()
    }
    .with_extension("bin");
    if format == Format::Gltf {
        super::check_not_an_input(&bin_path, &all_inputs)?;
        if bin_path.is_dir() {
            return Err(format!(
                "{}: its buffer would be {}, which is a folder",
                vkskin::input::shown_path(&args.output),
                vkskin::input::shown_path(&bin_path)
            )
            .into());
        }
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
    let rig = super::bind::load_rig_with(&args.rig, options.clone(), true)?;
    let clip = rig.clip();
    let file = Path::new(&args.rig.file);
    if !super::is_gltf(&args.rig.file) {
        warn_units(&rig, &options, &args.output);
    }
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
                return Err(format!(
                    "{}: --from {t0} --to {t1}: --to comes before --from",
                    vkskin::input::shown_path(file)
                )
                .into());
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
            let bin_name = bin_path.file_name().unwrap_or_default();
            let (json, bin, written) = export::export_gltf(&rig, &options, &uri_escape(bin_name))?;
            write_pair(&args.output, &json, &bin_path, &bin)?;
            written
        }
    };
    let joints = plural(written.joints, "joint");
    let what = if args.skeleton_only {
        format!("{joints}, no mesh")
    } else {
        format!(
            "{joints}, {}, {}, {} skinning",
            plural(written.vertices, "vertex"),
            plural(written.triangles, "triangle"),
            mode.name()
        )
    };
    let motion = if written.keys == 0 {
        "no animation".to_string()
    } else {
        format!(
            "{} in {}",
            plural(written.keys, "key"),
            plural(written.channels, "channel")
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

/// glTF's unit is the metre, and a figure in a clip's own units (CMU's are about 5.6 cm,
/// MakeHuman's decimetres, many files' centimetres) is a giant in every engine: one warning
/// with the `--scale` that makes it a figure of about 1.7 m. Not for a character (`--mesh
/// X.glb`, `.mhskel`), which keeps its own units, and `--scale` would be refused with it.
fn warn_units(rig: &vkskin::rig::Rig, options: &vkskin::rig::RigOptions, output: &Path) {
    if options.is_character() {
        return;
    }
    let points: Vec<glam::Vec3> = if rig.mesh().positions.is_empty() {
        // No mesh: the joints and the bone tips (the head's End Site is the top of the head).
        let world = rig.rest_palette();
        let mut p: Vec<glam::Vec3> = world.iter().map(|m| m.w_axis.truncate()).collect();
        p.extend(rig.skeleton().end_site_positions(world));
        p
    } else {
        rig.mesh().positions.clone()
    };
    let (lo, hi) = vkskin::mesh::obj::bounds(&points);
    let height = hi.y - lo.y;
    if height.is_finite() && height > 0.0 && !(0.3..=3.0).contains(&height) {
        eprintln!(
            "warning: {}: the figure is {} units tall, and glTF's unit is the metre: --scale {} \
             makes it about 1.7 m",
            vkskin::input::shown_path(output),
            vkskin::input::compact_f32(height),
            vkskin::input::compact_f32(1.7 / height * options.scale)
        );
    }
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

/// `1 joint`, `31 joints`, `9713 vertices`.
fn plural(n: usize, one: &str) -> String {
    match (n, one) {
        (1, _) => format!("1 {one}"),
        (_, "vertex") => format!("{n} vertices"),
        _ => format!("{n} {one}s"),
    }
}

/// The buffer files a `.gltf` input names (relative `uri`s that are not `data:`), as paths
/// beside it; none for any other file, or a `.gltf` that cannot be read (its reader says why).
fn gltf_buffers(path: &Path) -> Vec<PathBuf> {
    let is_gltf = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf"));
    let Some(json) = is_gltf
        .then(|| std::fs::read(path).ok())
        .flatten()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
    else {
        return Vec::new();
    };
    let dir = path.parent().unwrap_or(Path::new(""));
    json["buffers"]
        .as_array()
        .map(|buffers| {
            buffers
                .iter()
                .filter_map(|b| b["uri"].as_str())
                .filter(|uri| !uri.starts_with("data:"))
                .map(|uri| dir.join(percent_decode(uri)))
                .collect()
        })
        .unwrap_or_default()
}

/// `%XX` escapes decoded (as a glTF reader resolves a `uri`); anything else kept.
fn percent_decode(uri: &str) -> PathBuf {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let (Some(h), Some(l)) = (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    bytes_path(out)
}

#[cfg(unix)]
fn bytes_path(bytes: Vec<u8>) -> PathBuf {
    use std::os::unix::ffi::OsStringExt;
    PathBuf::from(std::ffi::OsString::from_vec(bytes))
}

#[cfg(not(unix))]
fn bytes_path(bytes: Vec<u8>) -> PathBuf {
    PathBuf::from(String::from_utf8_lossy(&bytes).into_owned())
}

/// A file name as a URI reference: every byte a URI cannot hold as it is, percent-encoded
/// (`my walk.bin` → `my%20walk.bin`; a name that is not UTF-8 keeps its own bytes), as glTF's
/// `uri` must be.
fn uri_escape(name: &std::ffi::OsStr) -> String {
    #[cfg(unix)]
    let bytes = std::os::unix::ffi::OsStrExt::as_bytes(name).to_vec();
    #[cfg(not(unix))]
    let bytes = name.to_string_lossy().into_owned().into_bytes();
    let mut out = String::with_capacity(bytes.len());
    for b in bytes {
        if b.is_ascii_alphanumeric() || b"-._~!$&'()*+,;=@".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}
