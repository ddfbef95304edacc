//! Subcommands. Each file holds one subcommand's `Args` and its `run`.

use clap::{Parser, Subcommand};

/// `println!` that reports a failed write instead of panicking: with stdout on a full disk
/// (`> /dev/full`) `println!` panics ("failed printing to stdout", exit 101), while this gives
/// the command an error, printed as one line with exit 2 like every other. (A closed pipe
/// never gets here: `main` restores SIGPIPE's default, which ends the process quietly.)
///
/// When an output is being written to stdout itself (`-o /dev/stdout`), these lines go to
/// stderr instead: in stdout they would end up inside the data (a "wrote" line after the OBJ).
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if vkskin::output::stdout_taken() {
            writeln!(std::io::stderr().lock(), $($arg)*).map_err($crate::cli::stdout_failed)
        } else {
            writeln!(std::io::stdout().lock(), $($arg)*).map_err($crate::cli::stdout_failed)
        }
    }};
}

#[cfg(feature = "bench")]
mod bench;
mod bind;
mod crowd;
mod demo;
mod demo_bvh;
mod devices;
mod export;
pub mod hint;
mod info;
mod lost_x;
mod mannequin;
mod motion;
mod pose;
mod render;
mod retarget;
mod skin;
mod view;

/// Every CLI error ends the process with exit code 2 and this one line on stderr.
pub type Error = Box<dyn std::error::Error>;

#[derive(Parser)]
#[command(
    name = "vkskin",
    version,
    about = "GPU skinning of BVH motion capture in explicit Vulkan"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Describe a BVH file: joints, channels, frames, translation rules, up axis, bounds.
    Info(info::Args),
    /// World positions (and matrices) of every joint at chosen frames or times.
    Pose(pose::Args),
    /// Render the built-in demo clip on the mannequin to vkskin-demo.gif: needs no files.
    Demo(demo::Args),
    /// Write the built-in demo clip (a walk cycle vkskin makes itself) as a BVH file.
    DemoBvh(demo_bvh::Args),
    /// Which joint every vertex of a mesh (or the mannequin) belongs to.
    Bind(bind::Args),
    /// The mesh posed at a frame or time, as OBJ: from the CPU reference, or with --gpu what the
    /// GPU pipeline itself computed.
    Skin(skin::Args),
    /// A smooth closed mannequin around the skeleton in its bind pose, as OBJ.
    Mannequin(mannequin::Args),
    /// Draw the figure with the Vulkan renderer: one frame to a PNG, a clip to a GIF or PNGs.
    Render(Box<render::Args>),
    /// Play the figure in a window. Left-drag orbits, right-drag pans, the wheel zooms; Space
    /// play/pause, Left/Right step a frame, +/- speed, R restart, B bones, J joint colours,
    /// F follow, C culling (crowd), S screenshot, Esc quits.
    View(Box<view::Args>),
    /// The humanoid bones (VRM 1.0 names) found in a clip or a character, and which are missing.
    Map(retarget::MapArgs),
    /// Put a clip on another skeleton (a .glb/.gltf or .mhskel character, or another BVH's rest
    /// pose) and write it as BVH, for any tool.
    Retarget(retarget::RetargetArgs),
    /// Write the skinned, animated character as glTF 2.0 (.glb or .gltf + .bin) for any engine,
    /// the Khronos validator, three.js or Blender: the joints as nodes, the mesh with its skin,
    /// the clip as one animation.
    Export(Box<export::Args>),
    /// List the Vulkan devices: index (for --device), name, type, version, geometryShader,
    /// transformFeedback.
    Devices(devices::Args),
    /// The renderer benchmarks: GPU skinning against static and CPU skinning, bytes
    /// per frame, time to first frame, 10k to 1M vertices; Markdown tables on stdout.
    #[cfg(feature = "bench")]
    Bench(bench::Args),
}

pub fn run(cli: Cli) -> Result<(), Error> {
    match cli.command {
        Command::Info(a) => info::run(a),
        Command::Pose(a) => pose::run(a),
        Command::Demo(a) => demo::run(a),
        Command::DemoBvh(a) => demo_bvh::run(a),
        Command::Bind(a) => bind::run(a),
        Command::Skin(a) => skin::run(a),
        Command::Mannequin(a) => mannequin::run(a),
        Command::Render(a) => render::run(*a),
        Command::View(a) => view::run(*a),
        Command::Map(a) => retarget::run_map(a),
        Command::Retarget(a) => retarget::run_retarget(a),
        Command::Export(a) => export::run(*a),
        Command::Devices(a) => devices::run(a),
        #[cfg(feature = "bench")]
        Command::Bench(a) => bench::run(a),
    }
}

/// The error of a failed write to stdout, in one line.
pub fn stdout_failed(e: std::io::Error) -> Error {
    format!("cannot write to standard output: {e}").into()
}

/// Loads a BVH file as a clip, printing the parser's warnings to stderr.
pub fn load_clip(
    path: &std::path::Path,
    mode: vkskin::anim::TranslationMode,
) -> Result<vkskin::anim::Clip, Error> {
    Ok(vkskin::anim::Clip::new(load_bvh(path)?, mode))
}

/// Parses a BVH file, printing the parser's warnings to stderr; for a command that makes the
/// clip lazily ([`vkskin::anim::Clip::new_lazy`]: `info`, `export`, which visit each frame once
/// and keep no decoded frames).
pub fn load_bvh(path: &std::path::Path) -> Result<vkskin::anim::Bvh, Error> {
    let bvh = vkskin::anim::bvh::load(path)?;
    for w in &bvh.warnings {
        eprintln!("warning: {w}");
    }
    Ok(bvh)
}

/// Whether `path` names a glTF file (`.glb` or `.gltf`), whose animation is the clip.
pub fn is_gltf(path: &std::path::Path) -> bool {
    matches!(
        vkskin::character::extension(path).as_deref(),
        Some("glb" | "gltf")
    )
}

/// `--animation` as the glTF reader takes it.
pub fn animation_choice(
    animation: &Option<String>,
) -> vkskin::character::gltf::animation::AnimationChoice {
    use vkskin::character::gltf::animation::AnimationChoice;
    match animation {
        Some(a) => AnimationChoice::Named(a.clone()),
        None => AnimationChoice::First,
    }
}

/// The clip of a BVH file, or of a glTF file's animation (`animation`, `node` as
/// `--animation`, `--node` say) on its character's skeleton, printing the warnings; `-v`
/// notes are not printed. `mode` applies to a BVH only.
pub fn load_any_clip(
    path: &std::path::Path,
    mode: vkskin::anim::TranslationMode,
    animation: &Option<String>,
    node: Option<&str>,
) -> Result<vkskin::anim::Clip, Error> {
    let name = vkskin::input::shown_path(path);
    if !is_gltf(path) {
        if animation.is_some() || node.is_some() {
            return Err(format!(
                "--animation and --node apply to a glTF FILE (.glb or .gltf); {name} is not one"
            )
            .into());
        }
        return load_clip(path, mode);
    }
    Ok(load_gltf_clip(path, mode, animation, node)?.clip)
}

/// A glTF FILE's animation as a clip, with the character it is on, printing its warnings.
pub fn load_gltf_clip(
    path: &std::path::Path,
    mode: vkskin::anim::TranslationMode,
    animation: &Option<String>,
    node: Option<&str>,
) -> Result<vkskin::character::gltf::animation::Animated, Error> {
    if mode != vkskin::anim::TranslationMode::Auto {
        return Err(format!(
            "--translation applies to a BVH FILE; {}'s animation says where its joints are",
            vkskin::input::shown_path(path)
        )
        .into());
    }
    let animated =
        vkskin::character::gltf::animation::load(path, node, &animation_choice(animation))?;
    for w in &animated.character.warnings {
        eprintln!("warning: {w}");
    }
    Ok(animated)
}

/// Refuses a frame index outside the clip, naming the file and the valid range.
pub fn check_frame(
    file: &std::path::Path,
    clip: &vkskin::anim::Clip,
    frame: usize,
) -> Result<(), Error> {
    let n = clip.frame_count();
    if frame >= n.max(1) {
        return Err(format!(
            "{}: frame {frame} is out of range: the clip has {n} frames (0 to {})",
            vkskin::input::shown_path(file),
            n.saturating_sub(1)
        )
        .into());
    }
    Ok(())
}

/// Refuses a time outside the clip (0 to its duration, both ends included), naming the flag,
/// the file and the valid range: the same rule as [`check_frame`]. Clamping quietly would
/// draw something other than what was asked (`--from 3` on a 2.4 s clip drew one picture of
/// the last frame).
pub fn check_clip_time(
    file: &std::path::Path,
    clip: &vkskin::anim::Clip,
    flag: &str,
    seconds: f64,
) -> Result<(), Error> {
    check_time(seconds)?;
    let duration = clip.duration();
    // Slack for times typed with fewer digits than the frame time has: the duration as this
    // message and `info` print it (4 decimals) must be accepted (`--time 2.4` on a clip of 72
    // frames at 0.0333333 s, which lasts 2.3999976 s), but never half a frame or more, so a
    // time accepted past the end is still the last frame (the pose there is clamped to it).
    let printed = 5e-5_f64.min(clip.frame_time() / 2.0);
    let slack = (1e-9 * duration.max(1.0)).max(printed);
    if seconds < -slack || seconds > duration + slack {
        return Err(format!(
            "{}: {flag} {} is out of range: the clip's times are 0 to {} s",
            vkskin::input::shown_path(file),
            vkskin::input::compact(seconds),
            short(duration)
        )
        .into());
    }
    Ok(())
}

/// A number of seconds with at most 4 decimals and no trailing zeros (`2.4`, `0.0083`), or
/// 4 significant digits below a hundredth (`7.2e-5`), where 4 decimals would round away the
/// very digits that tell the limit.
fn short(seconds: f64) -> String {
    let trim = |s: &str| s.trim_end_matches('0').trim_end_matches('.').to_string();
    if seconds != 0.0 && seconds.abs() < 0.01 {
        let s = format!("{seconds:.3e}");
        return match s.split_once('e') {
            Some((mantissa, exponent)) => format!("{}e{exponent}", trim(mantissa)),
            None => s,
        };
    }
    trim(&format!("{seconds:.4}"))
}

/// Refuses an output file name that cannot be written, before any work: an existing folder (a
/// file `isdir.png` cannot replace it), a file in a folder that does not exist, a symlink loop
/// or a symlink into a missing folder ([`vkskin::output::check_writable`]). `what` names the
/// kind of file wanted (`"an .obj file"`).
pub fn check_output_file(path: &std::path::Path, what: &str) -> Result<(), Error> {
    if path.is_dir() {
        return Err(format!(
            "{}: is a folder; name {what}",
            vkskin::input::shown_path(path)
        )
        .into());
    }
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        if !parent.is_dir() {
            return Err(format!(
                "{}: cannot write there: {}",
                vkskin::input::shown_path(path),
                vkskin::output::folder_words(parent)
            )
            .into());
        }
    }
    vkskin::output::check_writable(path)?;
    Ok(())
}

/// Refuses a number outside its stated limits (the ones `--help` gives), in one line naming
/// the flag: `--speed 0: must be 0.01 to 100`. A NaN is outside every range.
pub fn check_range<T: PartialOrd + std::fmt::Display>(
    flag: &str,
    value: T,
    range: std::ops::RangeInclusive<T>,
) -> Result<(), Error> {
    if range.contains(&value) {
        Ok(())
    } else {
        Err(format!(
            "{flag} {value}: must be {} to {}",
            range.start(),
            range.end()
        )
        .into())
    }
}

/// Playback speeds `render` and `view` take: from a hundredth of real time to 100 times it.
pub const SPEEDS: std::ops::RangeInclusive<f64> = 0.01..=100.0;

/// Refuses a time that is not a finite number of seconds.
pub fn check_time(seconds: f64) -> Result<(), Error> {
    if seconds.is_finite() {
        Ok(())
    } else {
        Err(format!("--time {seconds} is not a finite number of seconds").into())
    }
}

/// The help text of every `--blend` flag.
pub const BLEND_HELP: &str = "How vertices follow joints: rigid (one joint per vertex, the \
original article's method), linear (linear blend skinning of up to four weighted joints, \
eight with --skinning compute), dualquat (dual quaternion skinning of the same weights: keeps \
volume under twist) or auto: linear with --bind weights=FILE or --bind smooth, else rigid. \
The mannequin carries smooth weights of its own for linear and dualquat.";

/// The blend mode `choice` means for `rig`, with a warning when a blended mode was asked for a
/// rig whose every vertex has one joint (it then looks exactly like rigid). The warning says
/// why the weights came out rigid, and recommends the weight flags only when neither was given:
/// after `--bind smooth`, "give weights with --bind smooth" would send the user round in a
/// circle.
pub fn blend_mode(
    choice: vkskin::options::BlendChoice,
    rig: &vkskin::rig::Rig,
) -> vkskin::mesh::blend::BlendMode {
    use vkskin::mesh::bind::Source;
    let mode = choice.resolve(rig);
    if mode == vkskin::mesh::blend::BlendMode::Rigid || rig.has_blend_weights() {
        return mode;
    }
    let binding = rig.binding();
    let vertices = rig.mesh().positions.len();
    let (why, advice) = match binding.source {
        Source::Smooth => {
            let why = if rig.skeleton().len() == 1 {
                "bone heat on a skeleton of one joint".to_string()
            } else if binding.unweighted >= vertices {
                "bone heat found no triangle with an area to spread over, so every vertex took \
                 its nearest bone"
                    .to_string()
            } else {
                "bone heat gave every vertex one bone: each connected piece of the mesh lies \
                 nearest one bone, and heat does not flow between pieces"
                    .to_string()
            };
            (why, "")
        }
        Source::Weights
            if vkskin::character::is_character_file(std::path::Path::new(rig.mesh_name())) =>
        {
            (
                "the character's own weights give every vertex one joint".to_string(),
                "",
            )
        }
        Source::Weights => (
            "the weight file gives every vertex one joint of this skeleton".to_string(),
            "; --bind smooth computes blended weights",
        ),
        other => (
            format!("bound by {}", other.name()),
            "; give weights with --bind weights=FILE or --bind smooth",
        ),
    };
    eprintln!(
        "warning: {}: --blend {}: every vertex has one joint ({why}), so it poses exactly as \
         rigid{advice}",
        rig.mesh_name(),
        mode.name(),
    );
    mode
}

/// The files a [`bind::RigArgs`] reads: the clip, the mesh (`--mesh`) and the weight file
/// (`--bind weights=FILE`), for [`check_not_an_input`].
pub fn rig_inputs(rig: &bind::RigArgs) -> Vec<&std::path::Path> {
    let mut inputs = vec![rig.file.as_path()];
    inputs.extend(rig.mesh.as_deref());
    inputs.extend(rig.skeleton.as_deref());
    inputs.extend(rig.map.as_deref());
    if let vkskin::mesh::bind::BindSource::Weights(path) = &rig.bind {
        inputs.push(path.as_path());
    }
    inputs
}

/// Refuses an output that is one of the command's inputs, before any work: `skin c.bvh -o
/// c.bvh` read the clip and then replaced it with an OBJ, and the clip was gone. The same file
/// is found however it is named (`./c.bvh`, a symlink to it, a hard link): by device and inode
/// where the output exists (the file a path names once symlinks are followed), else by the
/// two paths made absolute. A missing output cannot be an input.
pub fn check_not_an_input(
    output: &std::path::Path,
    inputs: &[&std::path::Path],
) -> Result<(), Error> {
    for input in inputs {
        if same_file(output, input) {
            return Err(format!(
                "{}: -o names an input of this command ({}): writing it would replace what is \
                 being read; name another file",
                vkskin::input::shown_path(output),
                vkskin::input::shown_path(input)
            )
            .into());
        }
    }
    Ok(())
}

/// Whether two paths name the same existing file, symlinks followed.
fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) else {
        return false;
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt as _;
        ma.dev() == mb.dev() && ma.ino() == mb.ino()
    }
    #[cfg(not(unix))]
    {
        let _ = (ma, mb);
        match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        }
    }
}

/// Refuses an OBJ command's output named like another kind of file (`skin ... -o x.png`):
/// the file would hold OBJ text under a name that every other program reads as an image, a
/// clip or a weight file. Any other name (no extension, `.txt`, `/dev/stdout`) is the user's
/// choice and stays allowed.
pub fn check_obj_name(command: &str, output: &std::path::Path) -> Result<(), Error> {
    const OTHER_KINDS: &[&str] = &["png", "gif", "bvh", "glb", "gltf", "mhw"];
    let extension = output
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match extension {
        Some(e) if OTHER_KINDS.contains(&e.as_str()) => Err(format!(
            "{}: {command} writes OBJ: name a .obj file",
            vkskin::input::shown_path(output)
        )
        .into()),
        _ => Ok(()),
    }
}
