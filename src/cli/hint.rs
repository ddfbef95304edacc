//! The program's last word on an error: the library's one line, with the command-line flags put
//! back in.
//!
//! **Why the library names no flag.** `vkskin::crowd` cannot know that its member count came
//! from `--crowd`: an engine calling it has no such flag, and an error telling its user to "use
//! --crowd-path palettes" would send them looking for a command line that is not there. So the
//! library states the problem ("a spread of -3: the side of the crowd's square is a positive
//! number of metres"), and the program, which knows which flag set what, says it in its own
//! terms ("--spread -3: ...").
//!
//! **How.** An error reaches `main` wrapped (a `RigError` around a `MeshError` around a
//! `HeatError`), and each wrapper adds its own words (the file's name in front). So [`message`]
//! takes the whole line as the library prints it, walks the chain of sources, and for each error
//! it has a hint for, replaces that error's own text, where it appears in the line, with the
//! program's version of it. Errors without a hint, and wrappers the program does not know, pass
//! through unchanged. The rig's errors ([`RigError`]) carry the fields of their text, so their
//! lines are written whole here; its warnings go through [`warning`] the same way; the GPU
//! half's ([`GpuError`]) name the library's API (`NormalMode::Derivatives`), which becomes the
//! flag (`--normals derivatives`).

use std::error::Error as StdError;

use vkskin::anim::bvh::BvhError;
use vkskin::character::CharacterError;
use vkskin::crowd::{CrowdError, MAX_MEMBERS};
use vkskin::export::gltf::ExportError;
use vkskin::gpu::Error as GpuError;
use vkskin::input::{compact_f32, Foreign, InputError, InputErrorKind, GLTF_NEXT_STEP};
use vkskin::mesh::heat::HeatError;
use vkskin::mesh::obj::MAX_HIDE_PATTERNS;
use vkskin::retarget::RetargetError;
use vkskin::rig::{Ignored, RigError, RigOption, RigWarning};

/// The next step for a glTF file given where a clip or an OBJ was expected, in the program's
/// commands and flags (the library's [`GLTF_NEXT_STEP`] says it in library terms).
const GLTF_NEXT_STEP_CLI: &str = "a character, not a clip or an OBJ mesh: give it as --mesh \
beside a BVH clip, named .glb or .gltf, or as the FILE of render, view, skin, bind, pose or \
info, which play its own animation (`vkskin map` lists its humanoid bones)";

/// What bone heat's refusals offer instead, with the flags.
const HEAT_INSTEAD: &str = "use --bind nearest, or --bind weights=FILE with weights made elsewhere";

/// `e`'s one line as the program prints it (after `vkskin: `).
pub fn message(e: &(dyn StdError + 'static)) -> String {
    let mut line = e.to_string();
    let mut next: Option<&(dyn StdError + 'static)> = Some(e);
    // A chain is a handful of errors long; the bound only guards against a source loop.
    for _ in 0..32 {
        let Some(err) = next else { break };
        if let Some((plain, hinted)) = hint(err) {
            if plain != hinted {
                line = line.replacen(&plain, &hinted, 1);
            }
        }
        next = transparent(err).or_else(|| err.source());
    }
    line
}

/// The error inside a wrapper that is `#[error(transparent)]`: its text is the inner error's,
/// and its `source()` is the inner error's source, which would skip the inner error itself
/// (a `RigError::Scale` inside an `ExportError::Rig` would keep the library's words).
fn transparent<'a>(e: &'a (dyn StdError + 'static)) -> Option<&'a (dyn StdError + 'static)> {
    if let Some(ExportError::Rig(inner)) = e.downcast_ref::<ExportError>() {
        return Some(inner);
    }
    #[cfg(feature = "bench")]
    match e.downcast_ref::<vkskin::bench::Error>() {
        Some(vkskin::bench::Error::Rig(inner)) => return Some(inner),
        Some(vkskin::bench::Error::Gpu(inner)) => return Some(inner),
        _ => {}
    }
    match e.downcast_ref::<RigError>() {
        Some(RigError::Bvh(inner)) => Some(inner),
        Some(RigError::Mesh(inner)) => Some(inner),
        _ => None,
    }
}

/// The error's own text and the program's version of it, for the errors the program has words
/// for.
fn hint(e: &(dyn StdError + 'static)) -> Option<(String, String)> {
    let plain = e.to_string();
    let hinted = if let Some(e) = e.downcast_ref::<HeatError>() {
        heat(e, &plain)
    } else if let Some(e) = e.downcast_ref::<CrowdError>() {
        crowd(e, &plain)
    } else if let Some(e) = e.downcast_ref::<InputError>() {
        input(e, &plain)
    } else if let Some(e) = e.downcast_ref::<BvhError>() {
        bvh(e, &plain)
    } else if let Some(e) = e.downcast_ref::<CharacterError>() {
        character(e, &plain)
    } else if let Some(e) = e.downcast_ref::<ExportError>() {
        export(e, &plain)
    } else if let Some(e) = e.downcast_ref::<RigError>() {
        rig(e, &plain)
    } else if let Some(e) = e.downcast_ref::<GpuError>() {
        gpu(e, &plain)
    } else if e.downcast_ref::<RetargetError>().is_some() {
        retarget(&plain)
    } else {
        return bench(e, plain);
    };
    Some((plain, hinted))
}

/// The benchmark's refusals of too few frames, with `--frames`.
#[cfg(feature = "bench")]
fn bench(e: &(dyn StdError + 'static), plain: String) -> Option<(String, String)> {
    use vkskin::bench::Error;
    let hinted = match e.downcast_ref::<Error>()? {
        Error::TooFewFrames { frames, needed } => {
            format!("--frames {frames}: need at least {needed} (two per round)")
        }
        Error::NothingMeasured { what } => format!("no {what} was measured; raise --frames"),
        _ => return None,
    };
    Some((plain, hinted))
}

#[cfg(not(feature = "bench"))]
fn bench(_: &(dyn StdError + 'static), _: String) -> Option<(String, String)> {
    None
}

fn heat(e: &HeatError, plain: &str) -> String {
    match e {
        HeatError::TooManyVertices { .. } | HeatError::TooMuchMemory { .. } => {
            format!("--bind smooth: {plain}; {HEAT_INSTEAD}")
        }
        HeatError::Unsolved { .. } => format!(
            "--bind smooth: {plain}; use --bind nearest, or remove or merge the degenerate \
             triangles"
        ),
        _ => format!("--bind smooth: {plain}"),
    }
}

fn crowd(e: &CrowdError, plain: &str) -> String {
    match e {
        CrowdError::Count(n) => format!("--crowd {n}: a crowd has 1 to {MAX_MEMBERS} members"),
        CrowdError::Spread(s) => {
            plain.replacen(&format!("a spread of {s}:"), &format!("--spread {s}:"), 1)
        }
        CrowdError::TooLongToBake { .. } => plain.replacen(
            "or draw the crowd by its palettes",
            "or use --crowd-path palettes",
            1,
        ),
        CrowdError::NotRigid {
            mesh,
            mode,
            message,
        } => format!("{mesh}: --blend {mode} needs rigid skin transforms, but {message}"),
        _ => plain.to_string(),
    }
}

fn input(e: &InputError, plain: &str) -> String {
    match &e.kind {
        InputErrorKind::ObjNotBvh { file } => input_phrases(plain, file),
        InputErrorKind::TooLarge { .. } | InputErrorKind::Foreign(Foreign::Gltf | Foreign::Glb) => {
            input_phrases(plain, &e.file)
        }
        _ => plain.to_string(),
    }
}

/// A BVH file that could not be read keeps only the reader's words (`BvhError` is a message
/// with a place), so its hints are the phrases of [`InputErrorKind`]'s texts.
fn bvh(e: &BvhError, plain: &str) -> String {
    if e.line == 0 {
        input_phrases(plain, &e.file)
    } else {
        plain.to_string()
    }
}

/// The input layer's phrases with the program's words: the glTF next step in commands and
/// flags, the OBJ as `--mesh FILE`, and the environment variable that raises the size limit.
fn input_phrases(plain: &str, file: &str) -> String {
    let mut text = plain
        .replacen(GLTF_NEXT_STEP, GLTF_NEXT_STEP_CLI, 1)
        .replacen(
            "an OBJ mesh, not a BVH clip: give it as the mesh of a BVH clip",
            &format!("an OBJ mesh, not a BVH clip: give it as --mesh {file} with a BVH clip"),
            1,
        );
    if let Some(at) = text.find("; inputs are limited to ") {
        // The limit's number ends the library's sentence: the hint goes right after it.
        let end = text[at..]
            .find(" bytes")
            .map_or(text.len(), |i| at + i + " bytes".len());
        text.insert_str(end, " (set VKSKIN_MAX_INPUT_BYTES to raise the limit)");
    }
    text
}

fn character(e: &CharacterError, plain: &str) -> String {
    match e {
        CharacterError::NoBaseMesh { file, mesh } => {
            format!("{file}: its base mesh {mesh} is not there; give the mesh with --mesh BASE.obj")
        }
        CharacterError::Animation {
            file,
            choice,
            problem,
        } => format!("{file}: --animation {choice}: {problem}"),
        // `load_character`'s refusals of a skeleton (`src/rig/character.rs`).
        CharacterError::Invalid { .. } => [
            (
                "a BVH skeleton needs the OBJ mesh it rigs (RigOptions::mesh)",
                "a BVH --skeleton needs the OBJ it rigs: give --mesh M.obj",
            ),
            (
                "a skeleton is a MakeHuman .mhskel or a .bvh",
                "--skeleton takes a MakeHuman .mhskel or a .bvh",
            ),
        ]
        .iter()
        .fold(plain.to_string(), |text, (from, to)| {
            text.replacen(from, to, 1)
        }),
        _ => plain.to_string(),
    }
}

fn export(e: &ExportError, plain: &str) -> String {
    match e {
        ExportError::DualQuat { file } => format!(
            "{file}: --blend dualquat: glTF skins blend linearly (the specification has no \
             dual quaternion skinning); use --blend linear or rigid"
        ),
        ExportError::TooLarge(_) => [
            (
                "export fewer frames or fewer keys (a lower key rate)",
                "export fewer frames (--frames A..B, --from/--to) or fewer keys (--fps)",
            ),
            (
                "export fewer frames over a shorter time, or at a lower key rate",
                "export fewer frames (--frames A..B, --from/--to) or a lower --fps",
            ),
            (
                "export fewer frames or at a lower key rate",
                "export fewer frames or a lower --fps",
            ),
        ]
        .iter()
        .fold(plain.to_string(), |text, (from, to)| {
            text.replacen(from, to, 1)
        }),
        _ => plain.to_string(),
    }
}

/// A retargeting error is one line of text (`RetargetError` is a string), so its hints are its
/// phrases: each names, in the library's words, what a flag sets.
fn retarget(plain: &str) -> String {
    [
        (
            "; give a map of its humanoid bones",
            "; give --map FILE.json",
        ),
        (
            "a humanoid map has no use with retargeting off",
            "--map has no use with --retarget off",
        ),
        ("with retargeting off, ", "--retarget off: "),
        (
            "; retarget it instead",
            "; leave --retarget auto to retarget",
        ),
    ]
    .iter()
    .fold(plain.to_string(), |text, (from, to)| {
        text.replacen(from, to, 1)
    })
}

/// The flag that sets each option a [`RigError::Ignored`] names.
fn flag(option: RigOption) -> &'static str {
    match option {
        RigOption::Map => "--map",
        RigOption::Node => "--node",
        RigOption::RetargetOff => "--retarget off",
        RigOption::Skeleton => "--skeleton",
        RigOption::Up => "--up",
        RigOption::Scale => "--scale",
        RigOption::Offset => "--offset",
        RigOption::Bind => "--bind",
        RigOption::BindPose => "--bind-pose",
    }
}

/// The rig's errors. Most variants carry every field of their text, so the program writes
/// its line whole; the few that carry a free message (`Size`) get their phrases replaced.
/// Every variant is listed, so that a new one is a decision here and not a flagless line.
fn rig(e: &RigError, plain: &str) -> String {
    match e {
        RigError::Ignored { option, reason } => {
            let flag = flag(*option);
            match reason {
                Ignored::NoCharacter => format!(
                    "{flag} applies to a character of its own skeleton (--mesh C.glb, C.gltf or \
                     R.mhskel, or --skeleton): without one the mesh is made for the clip"
                ),
                Ignored::OwnSkeleton { mesh } => format!(
                    "{flag} gives an OBJ its rig, but {mesh} is a character with a skeleton of \
                     its own: leave {flag} out"
                ),
                Ignored::NotGltf => {
                    format!("{flag} names a node of a glTF mesh (--mesh C.glb or C.gltf)")
                }
                Ignored::OwnFrame => format!(
                    "{flag} does not apply to a character with a skeleton of its own: it is \
                     drawn in its own frame with its own weights, and the clip is retargeted \
                     onto it"
                ),
            }
        }
        RigError::Scale(s) => format!(
            "--scale {}: must be 1e-6 to 1e6 (mesh units per BVH unit)",
            compact_f32(*s)
        ),
        RigError::Detail(n) => plain.replacen(
            &format!("a mannequin detail of {n} triangles (RigOptions::detail)"),
            &format!("--detail {n}"),
            1,
        ),
        RigError::BindPose { file, message } => format!("{file}: {message} (--bind-pose)"),
        RigError::TooManyJoints { .. } => {
            plain.replacen("(give a mesh of its own)", "(give a mesh with --mesh)", 1)
        }
        RigError::TooManyHides(n) => format!(
            "--hide given {n} times; it takes at most {MAX_HIDE_PATTERNS} patterns (a trailing \
             * matches many groups)"
        ),
        RigError::HideLeftNothing { file } => format!("{file}: --hide left no triangles"),
        RigError::Blend {
            mesh,
            mode,
            message,
        } => format!("{mesh}: --blend {mode}: {message}; use --blend rigid"),
        RigError::Size { .. } => [
            ("at a scale of ", "at --scale "),
            (
                "(change the scale, or give a mesh of its own)",
                "(change --scale, or give a mesh with --mesh)",
            ),
            ("(give a mesh of its own)", "(give a mesh with --mesh)"),
        ]
        .iter()
        .fold(plain.to_string(), |text, (from, to)| {
            text.replacen(from, to, 1)
        }),
        // No flag in these: a file's problem, or a wrapper whose source has its own hint.
        RigError::Character(_)
        | RigError::Retarget(_)
        | RigError::Pose { .. }
        | RigError::Bvh(_)
        | RigError::NoJoints { .. }
        | RigError::Mesh(_)
        | RigError::Bind { .. } => plain.to_string(),
    }
}

/// A rig's warning as the program prints it (after `warning: `): the library's text with the
/// flags put back in, as [`message`] does for errors.
pub fn warning(w: &RigWarning) -> String {
    let plain = w.to_string();
    match w {
        RigWarning::UpUnsure { frame, .. } | RigWarning::NotAFigure { frame, .. } => {
            plain.replacen(&vkskin::rig::figure_fixes(*frame), &figure_fixes(*frame), 1)
        }
        RigWarning::SizeMismatch { scale, .. } => {
            let library = vkskin::rig::size_fix(*scale);
            // The library suggests a scale only where its options would take it.
            let program = if library.starts_with("try ") {
                format!("try --scale {scale:.4} (mesh units per BVH unit) and --offset X,Y,Z")
            } else {
                format!(
                    "--scale would have to be {scale:.1e}, outside its 1e-6 to 1e6: check the \
                     mesh's units"
                )
            };
            plain.replacen(&library, &program, 1)
        }
        RigWarning::HideMatchedNothing {
            file,
            patterns,
            count,
            groups,
        } => format!(
            "{file}: --hide {patterns} {} no group; the groups are: {groups}",
            if *count == 1 { "matches" } else { "match" }
        ),
        RigWarning::Character(_)
        | RigWarning::Bvh(_)
        | RigWarning::Unweighted { .. }
        | RigWarning::UnknownBones { .. } => plain,
    }
}

/// The two fixes for a figure that lies down or looks wrong, in flags: the up axis, and a bind
/// pose where the figure stands (the library's [`vkskin::rig::figure_fixes`] in its words).
pub fn figure_fixes(frame: Option<usize>) -> String {
    match frame {
        Some(f) => format!("--up y|z, or --bind-pose frame:{f} (bind in a frame where it stands)"),
        None => "--up y|z".to_string(),
    }
}

/// The GPU half's errors: the library names its own API (`NormalMode::Derivatives`,
/// `mesh::cpu_skin`); the program names its commands and flags.
fn gpu(e: &GpuError, plain: &str) -> String {
    match e {
        GpuError::DeviceNotFound { .. } => {
            plain.replacen("; the devices are: ", "; `vkskin devices` lists them: ", 1)
        }
        GpuError::TooManyJoints { .. } => plain.replacen(
            "or a device with a larger maxStorageBufferRange",
            "or another device (--device)",
            1,
        ),
        GpuError::MissingFeature { advice, .. } => {
            let program = match *advice {
                "compare with the CPU reference (mesh::cpu_skin) instead" => {
                    "compare the CPU reference (vkskin skin without --gpu)".to_string()
                }
                "use one sample (no MSAA)" => "use --msaa 1".to_string(),
                other => other.replace("(NormalMode::Derivatives)", "(--normals derivatives)"),
            };
            plain.replacen(advice, &program, 1)
        }
        GpuError::Usage(_) => {
            let text = match plain.strip_prefix("blend mode ") {
                Some(rest) => format!("--blend {rest}"),
                None => plain.to_string(),
            };
            text.replacen("(upload_blend first)", "(upload_blend)", 1)
                .replacen("the MSAA sample count must be", "--msaa must be", 1)
                // The crowd's baked path too long for one buffer, in `CrowdError`'s words
                // (src/gpu/crowd.rs still names the flag itself; then this changes nothing).
                .replacen(
                    "or draw the crowd by its palettes",
                    "or use --crowd-path palettes",
                    1,
                )
        }
        _ => plain.to_string(),
    }
}

#[cfg(test)]
mod tests {
    //! The program's lines for library errors that name no flag: the flag comes back, and the
    //! rest of the library's text stays.

    use super::*;

    #[test]
    fn gpu_errors_get_the_programs_flags() {
        let missing = |feature, advice| GpuError::MissingFeature {
            device: "llvmpipe".to_string(),
            feature,
            advice,
        };
        let cases = [
            (
                missing(
                    "geometryShader",
                    "use the derivative-normal path (NormalMode::Derivatives)",
                ),
                "device `llvmpipe` lacks geometryShader: use the derivative-normal path \
                 (--normals derivatives)",
            ),
            (
                missing(
                    "transformFeedback (VK_EXT_transform_feedback)",
                    "compare with the CPU reference (mesh::cpu_skin) instead",
                ),
                "device `llvmpipe` lacks transformFeedback (VK_EXT_transform_feedback): compare \
                 the CPU reference (vkskin skin without --gpu)",
            ),
            (
                missing(
                    "4× multisampling of colour and depth",
                    "use one sample (no MSAA)",
                ),
                "device `llvmpipe` lacks 4× multisampling of colour and depth: use --msaa 1",
            ),
            (
                GpuError::Usage(
                    "blend mode linear: the mesh has no blended vertices (upload_blend first)"
                        .to_string(),
                ),
                "--blend linear: the mesh has no blended vertices (upload_blend)",
            ),
            (
                GpuError::Usage("the MSAA sample count must be 1 or 4, not 2".to_string()),
                "--msaa must be 1 or 4, not 2",
            ),
            (
                GpuError::TooManyJoints {
                    joints: 9,
                    bytes: 576,
                    max_joints: 8,
                    max_bytes: 512,
                    device: "tiny".to_string(),
                },
                "9 joints need 576 bytes of joint matrices, but `tiny` allows storage buffers of \
                 at most 512 bytes (8 joints); use a skeleton with fewer joints or another \
                 device (--device)",
            ),
        ];
        for (e, line) in cases {
            assert!(!e.to_string().contains("--"), "{e}");
            assert_eq!(message(&e), line);
        }
    }

    #[test]
    fn rig_errors_and_warnings_get_the_programs_flags() {
        let cases = [
            (
                RigError::Detail(10),
                "--detail 10: the mannequin takes 64 to 4000000 triangles",
            ),
            (
                RigError::TooManyHides(1001),
                "--hide given 1001 times; it takes at most 1000 patterns (a trailing * matches \
                 many groups)",
            ),
            (
                RigError::HideLeftNothing {
                    file: "m.obj".to_string(),
                },
                "m.obj: --hide left no triangles",
            ),
            (
                RigError::BindPose {
                    file: "walk.bvh".to_string(),
                    message: "frame 99 is past the clip's 10 frames".to_string(),
                },
                "walk.bvh: frame 99 is past the clip's 10 frames (--bind-pose)",
            ),
            (
                RigError::Ignored {
                    option: RigOption::Node,
                    reason: Ignored::NotGltf,
                },
                "--node names a node of a glTF mesh (--mesh C.glb or C.gltf)",
            ),
            (
                RigError::Size {
                    file: "walk.bvh".to_string(),
                    message: "the skeleton is 1e20 mesh units across at a scale of 2; the \
                              mannequin is built for 1e-12 to 1e12 (change the scale, or give a \
                              mesh of its own)"
                        .to_string(),
                },
                "walk.bvh: the skeleton is 1e20 mesh units across at --scale 2; the mannequin is \
                 built for 1e-12 to 1e12 (change --scale, or give a mesh with --mesh)",
            ),
        ];
        for (e, line) in cases {
            assert!(!e.to_string().contains("--"), "{e}");
            assert_eq!(message(&e), line);
        }
        // Inside a transparent wrapper (its `source()` skips the rig's error) the same line.
        let wrapped = ExportError::Rig(RigError::HideLeftNothing {
            file: "m.obj".to_string(),
        });
        assert_eq!(message(&wrapped), "m.obj: --hide left no triangles");
        let w = RigWarning::UpUnsure {
            file: "walk.bvh".to_string(),
            up: "+Y".to_string(),
            doubt: "a flat figure".to_string(),
            frame: Some(7),
        };
        assert_eq!(
            warning(&w),
            "walk.bvh: the up axis was guessed as +Y, but not with confidence (a flat figure); \
             if the figure lies down, set --up y|z, or --bind-pose frame:7 (bind in a frame \
             where it stands)"
        );
        let w = RigWarning::SizeMismatch {
            mesh: "m.obj".to_string(),
            ratio: 1e20,
            shared: 0.0,
            scale: 1e20,
            empty_joints: 5,
            joints: 20,
        };
        assert!(
            warning(&w).ends_with(
                "--scale would have to be 1.0e20, outside its 1e-6 to 1e6: check the mesh's units"
            ),
            "{}",
            warning(&w)
        );
    }

    #[cfg(feature = "bench")]
    #[test]
    fn bench_refusals_get_frames_back() {
        let e = vkskin::bench::Error::TooFewFrames {
            frames: 4,
            needed: 10,
        };
        assert!(!e.to_string().contains("--"), "{e}");
        assert_eq!(message(&e), "--frames 4: need at least 10 (two per round)");
        let e = vkskin::bench::Error::NothingMeasured { what: "frame" };
        assert_eq!(message(&e), "no frame was measured; raise --frames");
    }
}
