//! Every real BVH file in the shared assets parses, and its joint positions match those of an
//! independent implementation (three.js's BVHLoader, see `reference/README.md`) within 1e-4 of
//! the skeleton's size.

mod common;

use vkskin::anim::{bvh, Clip, TranslationMode};

#[test]
fn every_asset_matches_the_independent_reference() {
    let Some(assets) = common::assets("the reference comparison") else {
        return;
    };
    let files = common::asset_bvhs(&assets);
    assert_eq!(files.len(), 9, "expected the nine shared BVH files");
    for path in files {
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        let reference: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(assets.join("reference").join(format!("{stem}.json")))
                .unwrap(),
        )
        .unwrap();
        let clip = Clip::new(bvh::load(&path).unwrap(), TranslationMode::Auto);

        let names: Vec<&str> = clip
            .skeleton
            .joints
            .iter()
            .map(|j| j.name.as_str())
            .collect();
        let ref_names: Vec<&str> = reference["joints"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert_eq!(names, ref_names, "{stem}: joint names");
        assert_eq!(
            clip.frame_count() as u64,
            reference["frame_count"].as_u64().unwrap(),
            "{stem}: frame count"
        );
        for (joint, rule) in reference["translation"].as_object().unwrap() {
            let j = clip.skeleton.find(joint).unwrap();
            assert_eq!(
                clip.rules[j].map(|r| r.name()),
                rule.as_str(),
                "{stem}: translation rule of {joint}"
            );
        }

        let (min, max) = clip.bounds();
        let size = (max - min).length();
        let tolerance = 1e-4 * size;
        let mut worst = 0.0f32;
        for (frame, joints) in reference["frames"].as_object().unwrap() {
            let frame: usize = frame.parse().unwrap();
            let ours = clip.positions_at_frame(frame);
            for (j, p) in joints.as_array().unwrap().iter().enumerate() {
                let p = glam::Vec3::new(
                    p[0].as_f64().unwrap() as f32,
                    p[1].as_f64().unwrap() as f32,
                    p[2].as_f64().unwrap() as f32,
                );
                let err = (ours[j] - p).length();
                worst = worst.max(err);
                assert!(
                    err <= tolerance,
                    "{stem}: frame {frame} joint {} off by {err} (tolerance {tolerance})",
                    names[j]
                );
            }
        }
        eprintln!(
            "{stem}: {} joints, {} frames, worst error {worst:.2e} (tolerance {tolerance:.2e})",
            names.len(),
            clip.frame_count()
        );
    }
}
