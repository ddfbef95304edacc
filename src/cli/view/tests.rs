//! Tests of the viewer's pure parts.

use glam::Vec3;
use vkskin::gpu::camera::Camera;
use vkskin::rig::UP;

use super::orbit::Orbit;

#[test]
fn orbit_reproduces_the_framing_camera() {
    let framed = Camera::frame_box(
        Vec3::new(-1.0, 0.0, -0.5),
        Vec3::new(1.0, 1.8, 0.5),
        UP,
        1.5,
    );
    let orbit = Orbit::from_camera(&framed);
    let camera = orbit.camera(1.5, 10.0);
    assert!(camera.eye.abs_diff_eq(framed.eye, 1e-4));
    assert!(camera.view.abs_diff_eq(framed.view, 1e-4));
}
