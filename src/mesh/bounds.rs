//! The box a skinned mesh fills at any pose, without skinning every vertex.
//!
//! Framing a clip needs the skinned mesh's bounding box at every frame. Skinning all vertices
//! for every frame would cost as much as the whole CPU path; instead, for each joint, keep the
//! handful of its joint-space vertices that lie furthest along 26 directions (the box's faces,
//! edges and corners). A rigid motion of a joint moves its vertices together, so the box of
//! those few points, moved by the joint's matrix, is the box of all of them to within a small
//! margin — exact along the principal directions.

use glam::{Mat4, Vec3};

use super::SkinVertex;

/// Per joint, its extreme joint-space vertices.
#[derive(Clone, Debug, Default)]
pub struct SupportPoints {
    per_joint: Vec<Vec<Vec3>>,
}

impl SupportPoints {
    /// Picks the extreme vertices of every joint among `vertices` (joint-space, as
    /// [`super::cpu_skin::prepare`] makes them). Joints without vertices get none.
    pub fn new(vertices: &[SkinVertex], joint_count: usize) -> SupportPoints {
        let mut directions = Vec::with_capacity(26);
        for x in -1i32..=1 {
            for y in -1i32..=1 {
                for z in -1i32..=1 {
                    if (x, y, z) != (0, 0, 0) {
                        directions.push(Vec3::new(x as f32, y as f32, z as f32));
                    }
                }
            }
        }
        // best[joint][direction] = (score, point)
        let mut best = vec![vec![(f32::NEG_INFINITY, Vec3::ZERO); directions.len()]; joint_count];
        for v in vertices {
            let Some(slots) = best.get_mut(v.joint as usize) else {
                continue;
            };
            let p = Vec3::from_array(v.position);
            for (slot, d) in slots.iter_mut().zip(&directions) {
                let s = p.dot(*d);
                if s > slot.0 {
                    *slot = (s, p);
                }
            }
        }
        let per_joint = best
            .into_iter()
            .map(|slots| {
                let mut points: Vec<Vec3> = slots
                    .into_iter()
                    .filter(|(s, _)| s.is_finite())
                    .map(|(_, p)| p)
                    .collect();
                points.sort_by(|a, b| {
                    a.to_array()
                        .partial_cmp(&b.to_array())
                        .unwrap_or(std::cmp::Ordering::Equal)
                });
                points.dedup();
                points
            })
            .collect();
        SupportPoints { per_joint }
    }

    /// The box (min, max) of the skinned mesh for these world_from_joint matrices; `None` when
    /// no joint has vertices.
    pub fn world_box(&self, joints: &[Mat4]) -> Option<(Vec3, Vec3)> {
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for (points, m) in self.per_joint.iter().zip(joints) {
            for p in points {
                let w = m.transform_point3(*p);
                min = min.min(w);
                max = max.max(w);
            }
        }
        min.x.is_finite().then_some((min, max))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_of_a_turned_joint_matches_skinning_every_vertex() {
        let mut vertices = Vec::new();
        let mut k = 0u32;
        for joint in 0..2u32 {
            for _ in 0..500 {
                k = k.wrapping_mul(1664525).wrapping_add(1013904223);
                let f = |s: u32| ((k >> s) & 1023) as f32 / 1023.0 - 0.5;
                vertices.push(SkinVertex {
                    position: [f(0), f(10) * 3.0, f(20)],
                    joint,
                });
            }
        }
        let joints = [
            Mat4::from_rotation_z(0.7) * Mat4::from_translation(Vec3::X),
            Mat4::from_rotation_x(-1.1),
        ];
        let (min, max) = SupportPoints::new(&vertices, 2).world_box(&joints).unwrap();
        let (mut emin, mut emax) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for v in &vertices {
            let w = joints[v.joint as usize].transform_point3(Vec3::from_array(v.position));
            emin = emin.min(w);
            emax = emax.max(w);
        }
        // Never larger than the true box, and within 5% of its size of it.
        let size = (emax - emin).length();
        assert!(min.cmpge(emin - 1e-5).all() && max.cmple(emax + 1e-5).all());
        assert!((min - emin).length() < 0.05 * size && (max - emax).length() < 0.05 * size);
    }
}
