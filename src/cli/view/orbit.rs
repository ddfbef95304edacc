//! The camera on a sphere around a target: yaw, pitch and distance, dragged by the mouse
//! (left orbits, right pans) and zoomed by the wheel; made from and back into a [`Camera`].
//!
//! Read next: `shots.rs`.

use glam::{Mat4, Vec2, Vec3};
use vkskin::gpu::camera::{Camera, FOV_Y_DEGREES};
use vkskin::rig::UP;

/// A turntable camera around a target point: azimuth round the up axis, elevation above the
/// ground plane, distance from the target.
#[derive(Clone, Copy, Debug)]
pub(super) struct Orbit {
    azimuth: f32,
    elevation: f32,
    pub(super) distance: f32,
    pub(super) target: Vec3,
    /// Added to the target by right-drag panning (kept while following).
    pub(super) pan: Vec3,
}

impl Orbit {
    /// The orbit that gives `Camera::frame_box`'s view.
    pub(super) fn from_camera(camera: &Camera) -> Orbit {
        let offset = camera.eye - camera.target;
        let dir = offset.normalize_or(Vec3::Z);
        Orbit {
            // Y-up: front is +Z, right is +X (see camera.rs).
            azimuth: dir.x.atan2(dir.z),
            elevation: dir.y.clamp(-1.0, 1.0).asin(),
            distance: offset.length(),
            target: camera.target,
            pan: Vec3::ZERO,
        }
    }

    fn direction(&self) -> Vec3 {
        let (e, a) = (self.elevation, self.azimuth);
        e.cos() * (a.cos() * Vec3::Z + a.sin() * Vec3::X) + e.sin() * UP
    }

    /// The camera for a picture of `aspect`; `reach` is how far past the target the scene (the
    /// ground) goes, which sets the far plane.
    pub(super) fn camera(&self, aspect: f32, reach: f32) -> Camera {
        let z = self.direction();
        let target = self.target + self.pan;
        let eye = target + z * self.distance;
        let x = UP.cross(z).normalize();
        let near = (self.distance * 0.01).max(1e-4);
        let far = self.distance + reach;
        let view = Mat4::look_at_rh(eye, target, UP);
        let mut proj = Mat4::perspective_rh(FOV_Y_DEGREES.to_radians(), aspect, near, far);
        proj.y_axis.y = -proj.y_axis.y; // Vulkan's y points down
        Camera {
            view,
            proj,
            eye,
            target,
            up: UP,
            // The lights of Camera::frame_box, which move with the camera.
            key_light: (UP * 0.8 - x * 0.9 + z * 0.35).normalize(),
            fill_light: (x * 0.8 + z * 0.5 - UP * 0.2).normalize(),
        }
    }

    /// Drag by `delta` pixels: orbit (left button) or pan (right).
    pub(super) fn drag(&mut self, delta: Vec2, pan: bool, window_height: f32) {
        if pan {
            // Move the target so the point under the cursor follows it.
            let z = self.direction();
            let x = UP.cross(z).normalize();
            let y = z.cross(x);
            let per_pixel =
                2.0 * (FOV_Y_DEGREES.to_radians() * 0.5).tan() * self.distance / window_height;
            self.pan += (-x * delta.x + y * delta.y) * per_pixel;
        } else {
            self.azimuth -= delta.x * 0.008;
            self.elevation =
                (self.elevation + delta.y * 0.008).clamp(-85f32.to_radians(), 85f32.to_radians());
        }
    }
}
