//! Step 5: each vertex to the joint of the nearest cone surface, each triangle to the joint
//! most of its corners belong to, through a grid of the cones near each cell.
//!
//! Read next: `weights.rs`.

use glam::Vec3;

use super::cone::Cone;
use super::contour::WALL;
use crate::anim::Skeleton;
use crate::mesh::obj::Mesh;

/// The cones by region of space, so that "which cones are near this point" tests a few cones,
/// not all of them (a 10,000-joint chain has 10,000). Every cone whose surface is within
/// `margin` of a point is among [`ConeIndex::near`]'s answer for it.
pub(super) struct ConeIndex {
    pub(super) cell: f32,
    pub(super) margin: f32,
    pub(super) widest: f32,
    buckets: std::collections::HashMap<[i32; 3], Vec<u32>>,
}

impl ConeIndex {
    pub(super) fn new(cones: &[Cone], margin: f32) -> ConeIndex {
        let margin = margin.max(1e-6);
        let mut index = ConeIndex {
            cell: margin,
            margin,
            widest: cones.iter().map(Cone::max_radius).fold(1e-6, f32::max),
            buckets: std::collections::HashMap::new(),
        };
        for (i, c) in cones.iter().enumerate() {
            // A point outside this box is further than `margin` from the cone's surface: its
            // distance to the axis is more than the largest radius plus the margin.
            let grow = Vec3::splat(c.max_radius() + margin);
            let lo = index.key(c.a.min(c.b) - grow);
            let hi = index.key(c.a.max(c.b) + grow);
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    for x in lo[0]..=hi[0] {
                        index.buckets.entry([x, y, z]).or_default().push(i as u32);
                    }
                }
            }
        }
        index
    }

    fn key(&self, p: Vec3) -> [i32; 3] {
        // Saturating float-to-int casts: a point far off lands in an edge bucket, still correct.
        (p / self.cell).floor().to_array().map(|v| v as i32)
    }

    /// The cones that may be within `margin` of `p` (and maybe others).
    pub(super) fn near(&self, p: Vec3) -> &[u32] {
        self.buckets.get(&self.key(p)).map_or(&[], |v| v.as_slice())
    }

    /// The cone whose surface is nearest `p` (least signed distance), and that distance.
    pub(super) fn nearest(&self, cones: &[Cone], p: Vec3) -> (usize, f32) {
        let best = |list: &mut dyn Iterator<Item = usize>| {
            let mut best = (0usize, f32::INFINITY);
            for i in list {
                let d = cones[i].distance(p);
                if d < best.1 {
                    best = (i, d);
                }
            }
            best
        };
        let found = best(&mut self.near(p).iter().map(|&i| i as usize));
        if found.1 <= self.margin {
            found
        } else {
            // Far from every cone (cannot happen for a surface vertex): ask them all.
            best(&mut (0..cones.len()))
        }
    }
}

/// How near a cone must be to count for a surface vertex, at grid spacing `h`: the surface lies
/// within a wall and a few blend widths of its nearest cone, and a smooth weight reaches one
/// radius further ([`cone_area`](super::cone::cone_area)'s cones have at most `max_radius`).
pub(super) fn near_margin(cones: &[Cone], h: f32) -> f32 {
    let widest = cones.iter().map(Cone::max_radius).fold(0.0, f32::max);
    2.0 * widest + (WALL + 2.0) * h
}

/// Each vertex to the joint of the cone whose surface is nearest, each triangle to the joint of
/// most of its corners (the first corner's on a three-way tie); triangles sorted by joint so
/// that the OBJ has one `g` block per joint.
pub(super) fn assign_groups(
    skeleton: &Skeleton,
    cones: &[Cone],
    index: &ConeIndex,
    mesh: &mut Mesh,
) {
    let vertex_joint: Vec<u32> = mesh
        .positions
        .iter()
        .map(|&p| cones[index.nearest(cones, p).0].joint)
        .collect();
    let mut tri: Vec<(u32, [u32; 3])> = mesh
        .triangles
        .iter()
        .map(|&t| {
            let [a, b, c] = t.map(|v| vertex_joint[v as usize]);
            let j = if b == c { b } else { a };
            (j, t)
        })
        .collect();
    tri.sort_by_key(|(j, _)| *j);
    mesh.groups.clear();
    mesh.triangles.clear();
    mesh.triangle_group.clear();
    let mut last = None;
    for (j, t) in tri {
        if last != Some(j) {
            mesh.groups.push(skeleton.joints[j as usize].name.clone());
            last = Some(j);
        }
        mesh.triangles.push(t);
        mesh.triangle_group.push(mesh.groups.len() as u32 - 1);
    }
}
