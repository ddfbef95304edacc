//! Tests of the rig: the palette in the mesh's frame, the bones overlay, the options checked
//! before any work, the follow box.

use glam::{Mat4, Vec3};

use super::bones::bone_lines;
use super::error::{RigError, RigWarning};
use super::names::name_list;
use super::options::RigOptions;
use super::palette::premultiply;
use super::parts::Rig;
use crate::anim::{bvh, Clip, TranslationMode, UpAxis, Wrap};
use crate::mesh::SkinVertex;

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
        Some("a scale of 0 (RigOptions::scale): must be 1e-6 to 1e6 mesh units per BVH unit")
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
    for mode in crate::mesh::blend::BlendMode::ALL {
        let bounds = rig.bounds(&[mode]);
        assert!(bounds.min.cmplt(bounds.max).all());
        let mut palette = Vec::new();
        rig.palette_at_time(0.3, Wrap::Clamp, &mut palette);
        let (a, b) = rig.follow_box(&palette, &[mode], &bounds);
        assert!((b - a).abs_diff_eq(bounds.figure_size, 1e-4));
        assert!(((a.y + b.y) * 0.5 - (bounds.min.y + bounds.max.y) * 0.5).abs() < 1e-4);
    }
}

/// Names every variant, so that a new one fails to compile here until it is added to
/// [`rig_texts_name_no_command_line_flag`]'s list.
fn error_kind(e: &RigError) -> &'static str {
    match e {
        RigError::Ignored { .. } => "Ignored",
        RigError::Character(_) => "Character",
        RigError::Retarget(_) => "Retarget",
        RigError::Scale(_) => "Scale",
        RigError::Size { .. } => "Size",
        RigError::Pose { .. } => "Pose",
        RigError::Detail(_) => "Detail",
        RigError::Bvh(_) => "Bvh",
        RigError::BindPose { .. } => "BindPose",
        RigError::NoJoints { .. } => "NoJoints",
        RigError::TooManyJoints { .. } => "TooManyJoints",
        RigError::Mesh(_) => "Mesh",
        RigError::TooManyHides(_) => "TooManyHides",
        RigError::HideLeftNothing { .. } => "HideLeftNothing",
        RigError::Bind { .. } => "Bind",
        RigError::Blend { .. } => "Blend",
    }
}

fn warning_kind(w: &RigWarning) -> &'static str {
    match w {
        RigWarning::Character(_) => "Character",
        RigWarning::Bvh(_) => "Bvh",
        RigWarning::Unweighted { .. } => "Unweighted",
        RigWarning::UnknownBones { .. } => "UnknownBones",
        RigWarning::UpUnsure { .. } => "UpUnsure",
        RigWarning::NotAFigure { .. } => "NotAFigure",
        RigWarning::SizeMismatch { .. } => "SizeMismatch",
        RigWarning::HideMatchedNothing { .. } => "HideMatchedNothing",
    }
}

/// The library's texts state the problem and name no command-line flag (an engine has no
/// `--scale`; the program adds its flags, `src/cli/hint.rs`). One of each variant (and each
/// text a variant can have), made the way the rig makes it where that needs no file.
#[test]
fn rig_texts_name_no_command_line_flag() {
    use super::error::{Ignored, RigOption, RigWarning};
    use crate::anim::{BindPose, NonFinite, PoseAt};
    use crate::mesh::MeshError;
    use std::path::PathBuf;

    let clip = demo_clip();
    let rest = clip.skeleton.rest_world();
    let size = |m: Mat4| {
        super::mannequin_skin::check_mannequin_size(&clip.skeleton, &rest, m, 2.5, "walk.bvh")
            .expect_err("a size the mannequin refuses")
    };
    let rig_err = |options: RigOptions| {
        Rig::from_clip(demo_clip(), "walk.bvh", &options)
            .err()
            .expect("options it refuses")
    };
    let character = |skeleton: Option<&str>| {
        super::character::load_character(&RigOptions {
            skeleton: skeleton.map(PathBuf::from),
            ..RigOptions::default()
        })
        .expect_err("no character")
    };
    let mut errors = vec![
        size(Mat4::from_scale(Vec3::splat(f32::MAX))),
        size(Mat4::ZERO),
        size(Mat4::from_scale(Vec3::splat(1e20))),
        rig_err(RigOptions {
            scale: 0.0,
            ..RigOptions::default()
        }),
        rig_err(RigOptions {
            detail: 10,
            ..RigOptions::default()
        }),
        rig_err(RigOptions {
            bind_pose: BindPose::Frame(1_000_000),
            ..RigOptions::default()
        }),
        rig_err(RigOptions {
            hide: vec!["x".to_string(); 1001],
            ..RigOptions::default()
        }),
        rig_err(RigOptions {
            hide: vec!["*".to_string()],
            ..RigOptions::default()
        }),
        character(Some("rig.bvh")),
        character(Some("rig.txt")),
        character(None),
        RigError::Retarget(crate::retarget::RetargetError("no hips".to_string())),
        RigError::Pose {
            file: "walk.bvh".to_string(),
            source: NonFinite {
                at: PoseAt::Frame(3),
                joint: 0,
                joint_name: "Hips".to_string(),
                channels: "Xrotation 1e38".to_string(),
            },
        },
        RigError::Bvh(crate::anim::BvhError {
            file: "walk.bvh".to_string(),
            line: 3,
            col: 1,
            message: "a number was expected".to_string(),
        }),
        RigError::NoJoints {
            file: "walk.bvh".to_string(),
        },
        RigError::TooManyJoints {
            file: "walk.bvh".to_string(),
            joints: 20_000,
        },
        RigError::Mesh(MeshError::NoTriangles {
            file: "m.obj".to_string(),
            vertices: 3,
        }),
        RigError::Bind {
            mesh: Some("m.obj".to_string()),
            source: MeshError::NoTriangles {
                file: "m.obj".to_string(),
                vertices: 3,
            },
        },
        RigError::Blend {
            mesh: "m.obj".to_string(),
            mode: "linear",
            message: "joint 70000 is past 65535".to_string(),
        },
    ];
    for option in [
        RigOption::Map,
        RigOption::Node,
        RigOption::RetargetOff,
        RigOption::Skeleton,
        RigOption::Up,
        RigOption::Scale,
        RigOption::Offset,
        RigOption::Bind,
        RigOption::BindPose,
    ] {
        for reason in [
            Ignored::NoCharacter,
            Ignored::OwnSkeleton {
                mesh: "c.glb".to_string(),
            },
            Ignored::NotGltf,
            Ignored::OwnFrame,
        ] {
            errors.push(RigError::Ignored { option, reason });
        }
    }
    let mut kinds: Vec<&str> = errors.iter().map(error_kind).collect();
    kinds.sort_unstable();
    kinds.dedup();
    assert_eq!(kinds.len(), 16, "one of each RigError variant: {kinds:?}");
    for e in &errors {
        let text = e.to_string();
        assert!(!text.contains("--"), "{}: {text}", error_kind(e));
    }

    let warnings = [
        RigWarning::Character("c.glb: a warning".to_string()),
        RigWarning::Bvh("walk.bvh:3: a warning".to_string()),
        RigWarning::Unweighted {
            file: "w.json".to_string(),
            count: 3,
            vertices: 10,
        },
        RigWarning::UnknownBones {
            file: "w.json".to_string(),
            count: 2,
        },
        RigWarning::UpUnsure {
            file: "walk.bvh".to_string(),
            up: "+Y".to_string(),
            doubt: "a flat figure".to_string(),
            frame: Some(12),
        },
        RigWarning::UpUnsure {
            file: "walk.bvh".to_string(),
            up: "+Y".to_string(),
            doubt: "a flat figure".to_string(),
            frame: None,
        },
        RigWarning::NotAFigure {
            file: "walk.bvh".to_string(),
            pose: "rest".to_string(),
            why: "its limbs overlap".to_string(),
            frame: Some(4),
        },
        RigWarning::SizeMismatch {
            mesh: "m.obj".to_string(),
            ratio: 0.01,
            shared: 0.3,
            scale: 0.01,
            empty_joints: 5,
            joints: 20,
        },
        RigWarning::SizeMismatch {
            mesh: "m.obj".to_string(),
            ratio: 1e20,
            shared: 0.0,
            scale: 1e20,
            empty_joints: 5,
            joints: 20,
        },
        RigWarning::HideMatchedNothing {
            file: "m.obj".to_string(),
            patterns: "\"Hed\"".to_string(),
            count: 1,
            groups: "Head, Body".to_string(),
        },
        RigWarning::HideMatchedNothing {
            file: "m.obj".to_string(),
            patterns: "\"Hed\", \"Bdy\"".to_string(),
            count: 2,
            groups: "Head, Body".to_string(),
        },
    ];
    let mut kinds: Vec<&str> = warnings.iter().map(warning_kind).collect();
    kinds.sort_unstable();
    kinds.dedup();
    assert_eq!(kinds.len(), 8, "one of each RigWarning variant: {kinds:?}");
    for w in &warnings {
        let text = w.to_string();
        assert!(!text.contains("--"), "{}: {text}", warning_kind(w));
    }
}
