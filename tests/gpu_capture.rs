//! The GPU's own skinning output, captured, against the CPU reference: world = M[joint] * pos,
//! normal = normalize(cross(w1 - w0, w2 - w0)). Runs on lavapipe under validation; any
//! validation message or gpu-allocator leak warning fails the test.

use std::sync::atomic::Ordering;

use vkskin::gpu::testing::{arm_mesh, arm_pose, cpu_reference, CountingLogger};
use vkskin::gpu::{NormalMode, Renderer, RendererOptions};

fn options(normals: NormalMode) -> RendererOptions {
    RendererOptions {
        validation: true,
        width: 64,
        height: 64,
        msaa: 1,
        normals: Some(normals),
        ..RendererOptions::default()
    }
}

/// Captures two poses on one normal path and compares each with the CPU.
fn capture_matches_cpu(normals: NormalMode) {
    let log = CountingLogger::install();
    let mut r = Renderer::new(&options(normals)).expect("a Vulkan device (run scripts/deps.sh)");
    assert!(
        r.validation_active(),
        "VK_LAYER_KHRONOS_validation must be installed for tests"
    );
    let messages = r.validation_messages();
    let (vertices, indices) = arm_mesh();
    r.upload_mesh(&vertices, &indices, 2).expect("upload");
    // The mesh is about 2 units long; positions agree to 1e-4 of that. lavapipe's transform
    // feedback is bit-identical to f32 CPU math; real GPUs differ by FMA and rsqrt, far below.
    let tolerance = 1e-4 * 2.0;
    for elbow in [0.0, 75.0] {
        let joints = arm_pose(elbow);
        let cap = r.capture(&joints).expect("capture");
        let (corners, face_normals) = cpu_reference(&vertices, &indices, &joints);
        assert_eq!(cap.positions.len(), indices.len());
        assert_eq!(cap.normals.len(), indices.len() / 3);
        assert_eq!(cap.normals_from_gpu, normals == NormalMode::Geometry);
        for (k, (gpu, cpu)) in cap.positions.iter().zip(&corners).enumerate() {
            let d = (glam::Vec3::from(*gpu) - *cpu).abs().max_element();
            assert!(
                d <= tolerance,
                "{normals:?} elbow {elbow}: corner {k}: {gpu:?} vs {cpu}"
            );
        }
        for (t, (gpu, cpu)) in cap.normals.iter().zip(&face_normals).enumerate() {
            let d = (glam::Vec3::from(*gpu) - *cpu).abs().max_element();
            assert!(
                d <= 1e-4,
                "{normals:?} elbow {elbow}: triangle {t}: {gpu:?} vs {cpu}"
            );
        }
    }
    r.destroy();
    assert_eq!(
        messages.load(Ordering::SeqCst),
        0,
        "validation messages (see stderr)"
    );
    assert_eq!(
        log.warnings(),
        0,
        "warnings logged, e.g. gpu-allocator leaks (see stderr)"
    );
}

#[test]
fn geometry_stage_capture_matches_cpu() {
    capture_matches_cpu(NormalMode::Geometry);
}

#[test]
fn derivative_path_capture_matches_cpu() {
    capture_matches_cpu(NormalMode::Derivatives);
}
