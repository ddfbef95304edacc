//! Step 6: the smooth weights. A vertex near a joint is shared by the bones that meet there,
//! with a smooth falloff; its strongest joint is always its group.
//!
//! Read next: `prisms.rs`, the low-poly alternative.

use glam::Vec3;

use super::body::Body;
use super::groups::ConeIndex;
use super::related::smoothstep;
use crate::mesh::bind::VertexWeights;

/// Smooth weights from the cones. A vertex belongs fully to the cone whose surface is nearest
/// (its group); every other cone related to that one ([`Body::unrelated`]: not a hand
/// against a thigh) shares it as its surface comes near: weight `1 - smoothstep(0, k, d - d_own)`
/// where `d` is the distance to each cone's surface and `k` the mean of the two radii there.
/// So across a joint, where the cone of the bone in and the cone of the bone out meet, the
/// vertex moves from one bone to the other over a band about 1.7 radii either side of the
/// joint (for two cones in line, `d - d_own` reaches one radius there), and in the middle of a
/// bone longer than that band the weight is 1 on that bone alone. A joint's weight is that of
/// its nearest cone; the four strongest are kept, the owner's joint first, and scaled to sum
/// to 1.
pub(super) fn smooth_weights(
    body: &Body,
    index: &ConeIndex,
    positions: &[Vec3],
) -> Vec<VertexWeights> {
    let cones = &body.cones;
    positions
        .iter()
        .map(|&p| {
            let (own, _) = index.nearest(cones, p);
            let (d0, t0) = cones[own].distance_along(p);
            let r0 = cones[own].radius_at(t0);
            let joint = cones[own].joint;
            // (joint, weight), the owner's first.
            let mut list: Vec<(u32, f32)> = vec![(joint, 1.0)];
            let widest = index.widest;
            let mut consider = |i: usize| {
                let c = &cones[i];
                if i == own || c.joint == joint {
                    return;
                }
                let (d, t) = c.distance_along(p);
                let r = c.radius_at(t);
                let k = (0.5 * (r0 + r)).max(1e-12);
                let near = 1.0 - smoothstep(0.0, k, d - d0);
                if near <= 0.0 {
                    return;
                }
                let w = near * (1.0 - body.unrelated(own, t0, r0, i, t, r));
                if w <= 0.0 {
                    return;
                }
                match list.iter_mut().find(|(j, _)| *j == c.joint) {
                    Some(e) => e.1 = e.1.max(w),
                    None => list.push((c.joint, w)),
                }
            };
            // Every cone within `widest` of the owner's distance is among `near(p)` when the
            // owner is close (as for every surface vertex); else ask them all.
            if d0 + widest <= index.margin {
                for &i in index.near(p) {
                    consider(i as usize);
                }
            } else {
                for i in 0..cones.len() {
                    consider(i);
                }
            }
            // Strongest first; the owner (weight 1) stays first on a tie.
            list[1..].sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            list.truncate(4);
            let sum: f32 = list.iter().map(|e| e.1).sum();
            let mut out = VertexWeights {
                joints: [joint; 4],
                weights: [0.0; 4],
            };
            for (k, &(j, w)) in list.iter().enumerate() {
                out.joints[k] = j;
                out.weights[k] = w / sum;
            }
            out
        })
        .collect()
}
