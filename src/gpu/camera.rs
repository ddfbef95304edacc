//! A camera that frames a box, and the ground plane under it. Pure glam: no Vulkan objects.
//!
//! Teaches Vulkan's clip conventions: x right, **y down**, depth **0..1** (glam's
//! `perspective_rh` gives 0..1 depth; its y is up, so the projection's y row is negated).

use glam::{Mat4, Vec3};

/// View and projection for one picture, plus the lights that go with the view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// view_from_world: right-handed, looking down -Z in view space.
    pub view: Mat4,
    /// clip_from_view: Vulkan clip space (y down, depth 0..1).
    pub proj: Mat4,
    /// The camera's position (world).
    pub eye: Vec3,
    /// The point it looks at (world).
    pub target: Vec3,
    /// The world's up axis (unit).
    pub up: Vec3,
    /// Unit direction towards the key light: above, left of and behind the camera.
    pub key_light: Vec3,
    /// Unit direction towards the fill light: low on the camera's right.
    pub fill_light: Vec3,
}

/// Vertical field of view of [`Camera::frame_box`].
pub const FOV_Y_DEGREES: f32 = 35.0;
/// Fraction of the picture left free at the tightest edge.
pub const MARGIN: f32 = 0.06;

impl Camera {
    /// A three-quarter view of the box `min..max` (world space) for a picture of `aspect` =
    /// width / height: 35° round from the front, 20° above, far enough that every corner lies
    /// inside the picture with a [`MARGIN`] to spare. `up` is the world's up axis (`Vec3::Y`
    /// for most BVH files, `Vec3::Z` for some); "front" is +Z for Y-up and -Y for Z-up.
    pub fn frame_box(min: Vec3, max: Vec3, up: Vec3, aspect: f32) -> Camera {
        let up = up.try_normalize().unwrap_or(Vec3::Y);
        let (front, _) = front_right(up);
        Camera::frame_box_facing(min, max, up, front, aspect)
    }

    /// [`Camera::frame_box`] for a figure that faces `front` (a character that faces +X, as
    /// the Godot man does, is seen from its front too). `front` is made perpendicular to `up`;
    /// one along `up` falls back to `frame_box`'s.
    pub fn frame_box_facing(min: Vec3, max: Vec3, up: Vec3, front: Vec3, aspect: f32) -> Camera {
        let up = up.try_normalize().unwrap_or(Vec3::Y);
        let front = (front - up * front.dot(up))
            .try_normalize()
            .unwrap_or_else(|| front_right(up).0);
        let right = up.cross(front).normalize();
        let (az, el) = (35f32.to_radians(), 20f32.to_radians());
        let dir = (el.cos() * (az.cos() * front + az.sin() * right) + el.sin() * up).normalize();
        let target = (min + max) * 0.5;

        // View-space basis (the same look_at_rh builds): x = side, y = true up, z = towards eye.
        let z = dir;
        let x = up.cross(z).normalize();
        let y = z.cross(x);
        let tan_y = (FOV_Y_DEGREES.to_radians() * 0.5).tan() * (1.0 - MARGIN);
        let tan_x = tan_y * aspect.max(1e-3);
        // A corner c at view coordinates (cx, cy, cz) relative to the target projects inside
        // the picture when |cx| <= tan_x * (d - cz) and |cy| <= tan_y * (d - cz).
        let mut distance = 0f32;
        let mut radius = 0f32;
        for i in 0..8 {
            let corner = Vec3::new(
                if i & 1 == 0 { min.x } else { max.x },
                if i & 2 == 0 { min.y } else { max.y },
                if i & 4 == 0 { min.z } else { max.z },
            ) - target;
            let (cx, cy, cz) = (corner.dot(x), corner.dot(y), corner.dot(z));
            distance = distance
                .max(cz + cx.abs() / tan_x)
                .max(cz + cy.abs() / tan_y);
            radius = radius.max(corner.length());
        }
        let radius = radius.max(1e-3);
        let distance = distance.max(radius * 1.01);
        let eye = target + dir * distance;

        let near = ((distance - radius) * 0.5).max(distance * 0.01);
        // Far enough for the ground plane, which reaches GROUND_SCALE radii out.
        let far = distance + radius * (Ground::SCALE + 2.0);
        let view = Mat4::look_at_rh(eye, target, up);
        let mut proj = Mat4::perspective_rh(FOV_Y_DEGREES.to_radians(), aspect, near, far);
        proj.y_axis.y = -proj.y_axis.y; // Vulkan's y points down

        let key_light = (up * 0.8 - x * 0.9 + z * 0.35).normalize();
        let fill_light = (x * 0.8 + z * 0.5 - up * 0.2).normalize();
        Camera {
            view,
            proj,
            eye,
            target,
            up,
            key_light,
            fill_light,
        }
    }

    /// clip_from_world = clip_from_view * view_from_world.
    pub fn clip_from_world(&self) -> Mat4 {
        self.proj * self.view
    }
}

/// "Front" and "right" for an up axis: +Z / +X for Y-up, -Y / +X for Z-up, else any
/// perpendicular pair.
fn front_right(up: Vec3) -> (Vec3, Vec3) {
    let front = if up.y.abs() > 0.9 {
        Vec3::Z * up.y.signum()
    } else if up.z.abs() > 0.9 {
        -Vec3::Y * up.z.signum()
    } else {
        up.any_orthonormal_vector()
    };
    let right = up.cross(front).normalize();
    (front, right)
}

/// A square ground plane under a box: the figure's place to stand, drawn as a checkerboard.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ground {
    /// Height of the plane along `up`: the box's lowest point along `up`.
    pub height: f32,
    /// The world's up axis (unit): the plane's normal.
    pub up: Vec3,
    /// The plane's centre (under the box's centre).
    pub center: Vec3,
    /// Half the side of the square.
    pub half_extent: f32,
    /// Side of one checker cell.
    pub cell: f32,
}

impl Ground {
    /// How many box radii the plane reaches out from the centre.
    pub const SCALE: f32 = 4.0;

    /// The ground under the box `min..max` for the up axis `up`.
    pub fn under_box(min: Vec3, max: Vec3, up: Vec3) -> Ground {
        let up = up.try_normalize().unwrap_or(Vec3::Y);
        let height = ground_height(min, max, up);
        let mid = (min + max) * 0.5;
        let center = mid - up * (mid.dot(up) - height);
        let radius = ((max - min).length() * 0.5).max(1e-3);
        // Cells of a round size (1, 2 or 5 × a power of ten) about a quarter of the box.
        let raw = radius * 0.5;
        let p = 10f32.powf(raw.log10().floor());
        let cell = [1.0, 2.0, 5.0, 10.0]
            .into_iter()
            .map(|m| m * p)
            .find(|c| *c >= raw * 0.7)
            .unwrap_or(raw);
        Ground {
            height,
            up,
            center,
            half_extent: radius * Self::SCALE,
            cell,
        }
    }

    /// The square's four corners, counter-clockwise seen from above (from +up).
    pub fn corners(&self) -> [Vec3; 4] {
        let (front, right) = front_right(self.up);
        let (f, r) = (front * self.half_extent, right * self.half_extent);
        let c = self.center;
        // right = up × front, so (f) × (r + f) points along up: this order is counter-clockwise.
        [c - r - f, c - r + f, c + r + f, c + r - f]
    }
}

/// The lowest point of the box `min..max` along `up` (any unit vector).
pub fn ground_height(min: Vec3, max: Vec3, up: Vec3) -> f32 {
    (0..8)
        .map(|i| {
            Vec3::new(
                if i & 1 == 0 { min.x } else { max.x },
                if i & 2 == 0 { min.y } else { max.y },
                if i & 4 == 0 { min.z } else { max.z },
            )
            .dot(up)
        })
        .fold(f32::INFINITY, f32::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_every_corner_inside_the_picture() {
        for up in [Vec3::Y, Vec3::Z] {
            let (min, max) = (Vec3::new(-0.3, -0.2, 0.0), Vec3::new(0.4, 1.8, 0.5));
            let cam = Camera::frame_box(min, max, up, 16.0 / 9.0);
            let m = cam.clip_from_world();
            for i in 0..8 {
                let c = Vec3::new(
                    if i & 1 == 0 { min.x } else { max.x },
                    if i & 2 == 0 { min.y } else { max.y },
                    if i & 4 == 0 { min.z } else { max.z },
                );
                let p = m.project_point3(c);
                assert!(p.x.abs() <= 1.0 && p.y.abs() <= 1.0, "{up}: {c} -> {p}");
                assert!((0.0..=1.0).contains(&p.z), "{up}: depth {p}");
            }
        }
    }

    #[test]
    fn up_is_up_on_screen_and_ground_is_the_lowest_point() {
        let cam = Camera::frame_box(Vec3::ZERO, Vec3::new(1.0, 1.0, 2.0), Vec3::Z, 1.0);
        let m = cam.clip_from_world();
        let low = m.project_point3(Vec3::new(0.5, 0.5, 0.0));
        let high = m.project_point3(Vec3::new(0.5, 0.5, 2.0));
        assert!(
            high.y < low.y,
            "y down: the top of the box has the smaller clip y"
        );
        let g = Ground::under_box(Vec3::ZERO, Vec3::new(1.0, 1.0, 2.0), Vec3::Z);
        assert_eq!(g.height, 0.0);
        let [a, b, c, _] = g.corners();
        assert!(
            (b - a).cross(c - a).dot(Vec3::Z) > 0.0,
            "counter-clockwise from above"
        );
    }
}
