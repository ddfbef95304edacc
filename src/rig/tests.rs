//! Tests of the rig: the palette in the mesh's frame, the bones overlay, the options checked
//! before any work, the follow box.

use glam::{Mat4, Vec3};

use super::bones::bone_lines;
use super::error::RigError;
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
        Some("--scale 0: must be 1e-6 to 1e6 (mesh units per BVH unit)")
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
    let bounds = rig.bounds();
    assert!(bounds.min.cmplt(bounds.max).all());
    let mut palette = Vec::new();
    rig.palette_at_time(0.3, Wrap::Clamp, &mut palette);
    let (a, b) = rig.follow_box(&palette, &bounds);
    assert!((b - a).abs_diff_eq(bounds.figure_size, 1e-4));
    assert!(((a.y + b.y) * 0.5 - (bounds.min.y + bounds.max.y) * 0.5).abs() < 1e-4);
}
