//! The test case the original article points at ("when an elbow *twists* 180 degrees"): a tube
//! around a two-bone arm, its weights fading from the upper to the lower bone across the elbow,
//! and the two measures that show what each skinning mode does to it: the area of a cross-section
//! (a twist) and the enclosed volume (a bend).
//!
//! Used by tests/mesh_blend.rs (which asserts the numbers) and meant for pictures of the three
//! modes side by side.

use std::f32::consts::TAU;

use glam::{Mat4, Vec3};

use super::bind::VertexWeights;
use super::blend::{joint_from_bind, linear_palette, prepare_blend, skin_linear, BlendMode};
use super::cpu_skin::{prepare, skin};
use super::dualquat::{dualquat_palette, skin_dualquat};
use super::obj::Mesh;
use crate::anim::{EndSite, Joint, Skeleton};

/// A tube of radius `radius` along +X around two bones of length `bone`: the upper bone (joint
/// 0, at the origin) and the lower bone (joint 1, the elbow, at `x = bone`), capped at both ends
/// so that it encloses a volume.
#[derive(Clone, Debug)]
pub struct Arm {
    /// Two joints: the upper bone at the origin, the elbow at `x = bone`.
    pub skeleton: Skeleton,
    /// The closed tube.
    pub mesh: Mesh,
    /// Per vertex: the upper and the lower joint, the lower's weight rising smoothly from 0 at
    /// `x = bone − blend` to 1 at `x = bone + blend`.
    pub weights: Vec<VertexWeights>,
    /// Each bone's length.
    pub bone: f32,
    /// The tube's radius.
    pub radius: f32,
    /// Half the length of the weights' blend about the elbow.
    pub blend: f32,
    /// Rings along the tube, `segments` vertices each (ring `k`'s vertices are
    /// `k·segments ..`), then the two cap centres.
    pub rings: usize,
    /// Vertices per ring.
    pub segments: usize,
}

/// The lower joint's weight at `x`: smoothstep from `bone − blend` to `bone + blend`.
fn lower_weight(x: f32, bone: f32, blend: f32) -> f32 {
    let t = ((x - (bone - blend)) / (2.0 * blend)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl Arm {
    /// Builds the arm: `rings` rings of `segments` vertices from `x = 0` to `x = 2·bone`.
    ///
    /// # Panics
    /// With fewer than 2 rings or 3 segments, or a size that is not a positive finite number
    /// (an infinite bone gave NaN positions; a NaN one fails `> 0` but an infinite one passes).
    pub fn new(bone: f32, radius: f32, blend: f32, rings: usize, segments: usize) -> Arm {
        assert!(rings >= 2 && segments >= 3, "a tube needs 2 rings of 3");
        let sizes = [bone, radius, blend];
        assert!(
            sizes.iter().all(|&s| s > 0.0 && s.is_finite()),
            "positive finite sizes"
        );
        let joint = |name: &str, parent, x| Joint {
            name: name.into(),
            parent,
            offset: Vec3::new(x, 0.0, 0.0),
            channels: Vec::new(),
            channel_start: 0,
            line: 0,
        };
        let skeleton = Skeleton {
            joints: vec![joint("upper", None, 0.0), joint("lower", Some(0), bone)],
            end_sites: vec![EndSite {
                parent: 1,
                offset: Vec3::new(bone, 0.0, 0.0),
            }],
        };
        let mut positions = Vec::with_capacity(rings * segments + 2);
        let mut weights = Vec::with_capacity(rings * segments + 2);
        let weight_at = |x: f32| {
            let w = lower_weight(x, bone, blend);
            VertexWeights::from_influences(&[(0, 1.0 - w), (1, w)])
                .expect("the two weights sum to 1")
        };
        for k in 0..rings {
            let x = 2.0 * bone * k as f32 / (rings - 1) as f32;
            for s in 0..segments {
                let phi = TAU * s as f32 / segments as f32;
                positions.push(Vec3::new(x, radius * phi.cos(), radius * phi.sin()));
                weights.push(weight_at(x));
            }
        }
        positions.push(Vec3::ZERO);
        weights.push(weight_at(0.0));
        positions.push(Vec3::new(2.0 * bone, 0.0, 0.0));
        weights.push(weight_at(2.0 * bone));

        let idx = |k: usize, s: usize| (k * segments + s % segments) as u32;
        let mut triangles = Vec::with_capacity(2 * (rings - 1) * segments + 2 * segments);
        for k in 0..rings - 1 {
            for s in 0..segments {
                // Counter-clockwise seen from outside.
                let (a, b, c, d) = (idx(k, s), idx(k, s + 1), idx(k + 1, s + 1), idx(k + 1, s));
                triangles.push([a, b, c]);
                triangles.push([a, c, d]);
            }
        }
        let (start, end) = ((rings * segments) as u32, (rings * segments + 1) as u32);
        for s in 0..segments {
            triangles.push([start, idx(0, s + 1), idx(0, s)]);
            triangles.push([end, idx(rings - 1, s), idx(rings - 1, s + 1)]);
        }
        let n_triangles = triangles.len();
        Arm {
            skeleton,
            mesh: Mesh {
                positions,
                triangles,
                groups: vec!["arm".into()],
                triangle_group: vec![0; n_triangles],
            },
            weights,
            bone,
            radius,
            blend,
            rings,
            segments,
        }
    }

    /// The arm the tests measure: bones of length 1, radius 0.2, the weights fading over
    /// 0.6 around the elbow, rings 0.01 apart (60 across the fade), 48 segments.
    pub fn standard() -> Arm {
        Arm::new(1.0, 0.2, 0.3, 201, 48)
    }

    /// The world matrices with the lower bone twisted about its own axis by `twist` and then
    /// bent about +Z by `bend` (radians), the upper bone at rest.
    pub fn pose(&self, twist: f32, bend: f32) -> Vec<Mat4> {
        vec![
            Mat4::IDENTITY,
            Mat4::from_translation(Vec3::new(self.bone, 0.0, 0.0))
                * Mat4::from_rotation_z(bend)
                * Mat4::from_rotation_x(twist),
        ]
    }

    /// The posed tube in one mode, through the CPU references. `rigid` binds each vertex to its
    /// strongest joint (ties: the upper), as `--bind weights` does.
    pub fn skin(&self, mode: BlendMode, world: &[Mat4]) -> Vec<Vec3> {
        let rest = self.skeleton.rest_world();
        match mode {
            BlendMode::Rigid => {
                let joints: Vec<u32> = self.weights.iter().map(|w| w.strongest()).collect();
                skin(&prepare(&self.mesh, &joints, &rest), world)
            }
            BlendMode::Linear | BlendMode::DualQuat => {
                let verts =
                    prepare_blend(&self.mesh.positions, &self.weights).expect("two joints fit u16");
                let palette = linear_palette(world, &joint_from_bind(&rest));
                if mode == BlendMode::Linear {
                    skin_linear(&verts, &palette)
                } else {
                    skin_dualquat(&verts, &dualquat_palette(&palette))
                }
            }
        }
    }

    /// The triangles of the band between ring `k` and ring `k + 1`: the only ones a plane
    /// across the tube between those two rings can cut, as long as the pose keeps every
    /// vertex's x (a twist does).
    pub fn band_triangles(&self, k: usize) -> &[[u32; 3]] {
        let per_band = 2 * self.segments;
        &self.mesh.triangles[k * per_band..(k + 1) * per_band]
    }

    /// The rest x of ring `k`.
    pub fn ring_x(&self, k: usize) -> f32 {
        2.0 * self.bone * k as f32 / (self.rings - 1) as f32
    }

    /// The volume enclosed between rings `a` and `b` (`a < b`) of the posed tube, closed by a
    /// fan from each ring's centroid.
    pub fn volume_between(&self, positions: &[Vec3], a: usize, b: usize) -> f32 {
        assert!(a < b && b < self.rings, "rings {a}..{b} of {}", self.rings);
        let n = self.segments;
        let ring = |k: usize, s: usize| positions[k * n + s % n];
        let centroid = |k: usize| (0..n).map(|s| ring(k, s)).sum::<Vec3>() / n as f32;
        let (ca, cb) = (centroid(a), centroid(b));
        let mut six_v = 0.0f64;
        let mut add = |p: Vec3, q: Vec3, r: Vec3| six_v += p.dot(q.cross(r)) as f64;
        for k in a..b {
            for s in 0..n {
                let (p, q, r, t) = (
                    ring(k, s),
                    ring(k, s + 1),
                    ring(k + 1, s + 1),
                    ring(k + 1, s),
                );
                add(p, q, r);
                add(p, r, t);
            }
        }
        for s in 0..n {
            add(ca, ring(a, s + 1), ring(a, s));
            add(cb, ring(b, s), ring(b, s + 1));
        }
        (six_v / 6.0) as f32
    }
}

crate::testing_pub! {
/// The area of the cross-section of a closed, consistently wound triangle mesh by the plane
/// through `origin` with unit normal `normal`: each triangle that the plane cuts gives one
/// segment, oriented by the winding, and the segments' shoelace sum is the area enclosed
/// (the absolute value: the loop's direction depends on the normal's side).
fn slice_area(positions: &[Vec3], triangles: &[[u32; 3]], origin: Vec3, normal: Vec3) -> f32 {
    let mut twice = 0.0f64;
    for tri in triangles {
        let p = tri.map(|i| positions[i as usize] - origin);
        let s = p.map(|q| q.dot(normal));
        let (mut up, mut down) = (None, None);
        for e in 0..3 {
            let (a, b) = (e, (e + 1) % 3);
            let (below_a, below_b) = (s[a] < 0.0, s[b] < 0.0);
            if below_a != below_b {
                let hit = p[a] + (p[b] - p[a]) * (s[a] / (s[a] - s[b]));
                if below_a {
                    up = Some(hit);
                } else {
                    down = Some(hit);
                }
            }
        }
        if let (Some(u), Some(d)) = (up, down) {
            twice += d.cross(u).dot(normal) as f64;
        }
    }
    (twice * 0.5).abs() as f32
}
}

#[cfg(test)]
mod tests {
    /// An infinite size is refused as a NaN or negative one is (it passed `> 0` and made NaN
    /// positions).
    #[test]
    fn sizes_must_be_finite() {
        for (bone, radius, blend) in [(f32::INFINITY, 0.2, 0.3), (1.0, f32::INFINITY, 0.3)] {
            let made = std::panic::catch_unwind(|| super::Arm::new(bone, radius, blend, 3, 4));
            assert!(made.is_err(), "{bone} {radius} {blend}");
        }
        let arm = super::Arm::new(1.0, 0.2, 0.3, 3, 4);
        assert!(arm.mesh.positions.iter().all(|p| p.is_finite()));
    }
}
