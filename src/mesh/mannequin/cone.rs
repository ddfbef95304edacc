//! One rounded cone (radius `r0` at `a`, `r1` at `b`): the signed distance to it, its radius
//! along the bone, and the sizes the field derives from it (its area, its blend width).
//!
//! Read next: `body.rs`, the cones a skeleton gets.

use glam::Vec3;

/// One rounded cone of the mannequin: radius `r0` at `a`, `r1` at `b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Cone {
    pub(crate) joint: u32,
    pub(crate) a: Vec3,
    pub(crate) b: Vec3,
    pub(crate) r0: f32,
    pub(crate) r1: f32,
}

impl Cone {
    /// Distance from `p` to the cone's surface, negative inside: the distance to the axis
    /// segment minus the radius interpolated along it. Not exact for very different radii,
    /// but smooth, and exact where the surface is (which is all the meshing needs).
    pub(crate) fn distance(&self, p: Vec3) -> f32 {
        self.distance_along(p).0
    }

    /// [`Cone::distance`] and where along the axis the nearest point is (0 at `a`, 1 at `b`).
    pub(super) fn distance_along(&self, p: Vec3) -> (f32, f32) {
        let d = self.b - self.a;
        let len2 = d.length_squared();
        let t = if len2 > 0.0 {
            ((p - self.a).dot(d) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        ((p - (self.a + d * t)).length() - self.radius_at(t), t)
    }

    pub(super) fn radius_at(&self, t: f32) -> f32 {
        self.r0 + (self.r1 - self.r0) * t
    }

    pub(super) fn max_radius(&self) -> f32 {
        self.r0.max(self.r1)
    }
}

/// A cone's surface area, ignoring overlaps (only the order of magnitude matters).
pub(super) fn cone_area(c: &Cone) -> f32 {
    let len = (c.b - c.a).length();
    std::f32::consts::PI * ((c.r0 + c.r1) * len + 2.0 * (c.r0 * c.r0 + c.r1 * c.r1))
}

/// The smooth-min width of a cone: half its radius (the larger radius halved, for cones that
/// taper to a point).
pub(super) fn blend_width(c: &Cone) -> f32 {
    (0.5 * c.r0.min(c.r1).max(c.max_radius() * 0.5)).max(1e-6)
}
