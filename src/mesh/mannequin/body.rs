//! Steps 1 and 2: the cones of a skeleton. Each joint's radius from the body that hangs below
//! it; the bones left out (the head and what lies in it, short side branches, a root handle);
//! the head as one ball. The result is a `Body`: cones, the joints at their ends, the tree.
//!
//! Read next: `head.rs`, the head ball; then `tree.rs`, how far apart two joints are along the
//! bones.

use glam::{Mat4, Vec3};

use super::cone::Cone;
use super::head::head_ball;
use super::tree::Tree;
use crate::anim::{Skeleton, UpAxis};
use crate::mesh::obj::bounds;

/// No joint: the free end of a cone (an End Site's, the head ball's).
pub(super) const NO_JOINT: u32 = u32::MAX;

/// The cones, the joints at the ends of each (`ends[i]`: at `a`, at `b` or [`NO_JOINT`]), and
/// the joint tree ([`Tree`]) that says how far apart two joints are along the bones, which says
/// which parts may blend ([`Body::unrelated`]).
pub(super) struct Body {
    pub(super) cones: Vec<Cone>,
    pub(super) ends: Vec<[u32; 2]>,
    pub(super) tree: Tree,
    pub(super) size: f32,
    /// Every joint's position (the mesh's frame), for `COMPACT` (in `related.rs`).
    pub(super) joints_at: Vec<Vec3>,
}

/// The rounded cones of a skeleton in the pose `bvh_world` (see the module documentation for
/// the radii and for the bones that are left out), with what [`Body`] needs to keep unrelated parts apart.
pub(super) fn body(skeleton: &Skeleton, bvh_world: &[Mat4], mesh_from_bvh: Mat4) -> Body {
    let n = skeleton.len();
    let parents: Vec<Option<usize>> = skeleton.joints.iter().map(|j| j.parent).collect();
    let mut body = Body {
        cones: Vec::new(),
        ends: Vec::new(),
        tree: Tree::new(&[], |_| 0.0),
        size: 1.0,
        joints_at: Vec::new(),
    };
    if n == 0 {
        return body;
    }
    let world: Vec<Mat4> = bvh_world.iter().map(|m| mesh_from_bvh * *m).collect();
    let pos: Vec<Vec3> = world.iter().map(|m| m.w_axis.truncate()).collect();
    let ends = skeleton.end_site_positions(&world);
    body.joints_at = pos.clone();
    let (lo, hi) = bounds(&[pos.as_slice(), ends.as_slice()].concat());
    let mut size = (hi - lo).max_element();
    if size <= 0.0 || !size.is_finite() {
        size = 1.0;
    }
    body.size = size;
    // Children lists in one pass (`Skeleton::children` scans every joint: n² on a long chain).
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (c, p) in parents.iter().enumerate() {
        if let Some(p) = *p {
            children[p].push(c);
        }
    }
    let bone = |c: usize| {
        skeleton.joints[c]
            .parent
            .map_or(0.0, |p| (pos[c] - pos[p]).length())
    };

    // D: the longest chain of bones below each joint. Children come after parents, so one
    // backward pass sees every child's D before its parent.
    let mut chain = vec![0.0f32; n];
    for (e, site) in skeleton.end_sites.iter().enumerate() {
        let p = site.parent;
        chain[p] = chain[p].max((ends[e] - pos[p]).length());
    }
    for c in (0..n).rev() {
        if let Some(p) = skeleton.joints[c].parent {
            chain[p] = chain[p].max(chain[c] + bone(c));
        }
    }
    // The longest bone at each joint (to its parent, children, End Sites): no joint is fatter
    // than 3/4 of it, so a root placed away from the body does not swell into a ball. A joint
    // with only zero-length bones has no such limit.
    let mut longest = vec![0.0f32; n];
    for (c, j) in skeleton.joints.iter().enumerate() {
        if let Some(p) = j.parent {
            longest[p] = longest[p].max(bone(c));
            longest[c] = longest[c].max(bone(c));
        }
    }
    for (e, site) in skeleton.end_sites.iter().enumerate() {
        let p = site.parent;
        longest[p] = longest[p].max((ends[e] - pos[p]).length());
    }
    let limit = |r: f32, l: f32| {
        let r = if l > 0.0 { r.min(0.75 * l) } else { r };
        r.clamp(0.004 * size, 0.08 * size)
    };
    let mut radius: Vec<f32> = chain
        .iter()
        .zip(&longest)
        .map(|(&d, &l)| limit(0.063 * size * (d / size).powf(2.0 / 3.0), l))
        .collect();
    // Down a limb (a joint that is its parent's only child: knee, ankle, toe) the thickness
    // falls to no less than 0.6 of the parent's per joint, so that a foot or a hand stays a
    // foot or a hand instead of running out to a spike (`D` is small at the end of a chain).
    for c in 0..n {
        if let Some(p) = parents[c] {
            if children[p].len() == 1 {
                radius[c] = limit(radius[c].max(0.6 * radius[p]), longest[c]);
            }
        }
    }

    body.tree = Tree::new(&parents, bone);

    // Up in the pose the mannequin is built in, not in the rest pose: a star rest pose's up is
    // a guess along an arm, and the head ball went onto a hand.
    let up = mesh_from_bvh.transform_vector3(UpAxis::guess_in(skeleton, bvh_world).up.vector());
    let up = if up.length_squared() > 0.0 {
        up.normalize()
    } else {
        Vec3::Y
    };

    // What is left out (see the module documentation). `hidden[j]`: no cones of joint j.
    let mut hidden = vec![false; n];
    let head = head_ball(skeleton, &pos, &ends, up);
    let mut in_head = vec![false; n];
    let mut neck = vec![false; n];
    if let Some((head_joint, ball)) = head {
        in_head[head_joint] = true;
        let mut k = Some(head_joint);
        while let Some(a) = k {
            neck[a] = true;
            k = skeleton.joints[a].parent;
        }
        // The neck: the head joint and its ancestors down to the joint where the arms branch
        // off (the first with other children) are at least half as thick as the head, as a
        // person's neck is (the chain rule alone makes it a stalk: little hangs below it).
        let mut k = head_joint;
        loop {
            radius[k] = limit(radius[k].max(0.5 * ball.r0), longest[k]);
            match parents[k] {
                Some(p) if children[p].len() == 1 => k = p,
                _ => break,
            }
        }
    }
    // The two longest chains below each joint, so that each child's longest sibling is one look.
    let mut top2 = vec![(usize::MAX, 0.0f32, 0.0f32); n];
    for (c, p) in parents.iter().enumerate() {
        if let Some(p) = *p {
            let t = &mut top2[p];
            if chain[c] > t.1 {
                *t = (c, chain[c], t.1);
            } else {
                t.2 = t.2.max(chain[c]);
            }
        }
    }
    for c in 0..n {
        let Some(p) = skeleton.joints[c].parent else {
            continue;
        };
        in_head[c] |= in_head[p];
        let t = top2[p];
        let longest_sibling = if t.0 == c { t.2 } else { t.1 };
        if hidden[p] || (!neck[c] && chain[c] < 0.3 * longest_sibling) {
            hidden[c] = true;
        }
    }
    for r in skeleton.roots() {
        let kids = &children[r];
        if let Some(&first) = kids.first() {
            let away = (pos[first] - pos[r]).length() > 1e-4 * size;
            if away
                && kids
                    .iter()
                    .all(|&c| (pos[c] - pos[first]).length() < 1e-4 * size)
            {
                hidden[r] = true;
            }
        }
    }
    // Head bones are left out only where they lie in (or near) the ball.
    let in_ball = |j: usize, a: Vec3, b: Vec3| match head {
        Some((_, ball)) if in_head[j] => {
            let reach = 2.0 * ball.r0;
            (a - ball.a).length() < reach && (b - ball.a).length() < reach
        }
        _ => false,
    };

    let push = |body: &mut Body, cone: Cone, b_joint: u32| {
        body.ends.push([cone.joint, b_joint]);
        body.cones.push(cone);
    };
    for (c, j) in skeleton.joints.iter().enumerate() {
        if let Some(p) = j.parent {
            if hidden[p] || in_ball(p, pos[p], pos[c]) {
                continue;
            }
            let cone = Cone {
                joint: p as u32,
                a: pos[p],
                b: pos[c],
                r0: radius[p],
                r1: radius[c],
            };
            push(&mut body, cone, c as u32);
        }
    }
    for (e, site) in skeleton.end_sites.iter().enumerate() {
        let p = site.parent;
        let (a, tip) = (pos[p], ends[e]);
        if hidden[p] || in_ball(p, a, tip) {
            continue;
        }
        let len = (tip - a).length();
        let dir = if len > 0.0 { (tip - a) / len } else { up };
        let r0 = radius[p];
        // The end keeps the joint's thickness, rounded off (a tapered end is a spike).
        let r1 = r0.min(0.5 * len).max(0.004 * size);
        // Pull the tip in by its radius, so that the surface ends at the End Site.
        let b = a + dir * (len - r1).max(0.0);
        let cone = Cone {
            joint: p as u32,
            a,
            b,
            r0,
            r1,
        };
        push(&mut body, cone, NO_JOINT);
    }
    if let Some((head_joint, ball)) = head {
        // The head: the ball, and a neck from the head joint into it.
        let neck = Cone {
            joint: head_joint as u32,
            a: pos[head_joint],
            b: ball.a,
            r0: radius[head_joint].min(0.5 * ball.r0),
            r1: 0.5 * ball.r0,
        };
        push(&mut body, neck, NO_JOINT);
        push(&mut body, ball, NO_JOINT);
        // The face: joints of the head whose bones were left out for lying near the ball but
        // that are not in it (lips, a tongue, eyes and brows stand out of a round head) get a
        // cone out to them from the ball, so that the head still holds every joint it is bound
        // to. Only the joints the ball misses: a ball that holds them all is left as it was.
        let mut covered = vec![false; n];
        for (c, ends) in body.cones.iter().zip(&body.ends) {
            for (&e, at) in ends.iter().zip([c.a, c.b]) {
                if e != NO_JOINT && at == pos[e as usize] {
                    covered[e as usize] = true;
                }
            }
        }
        let out: Vec<usize> = (0..n)
            .filter(|&j| in_head[j] && !covered[j] && (pos[j] - ball.a).length() > 0.9 * ball.r0)
            .collect();
        // First one cone for them all, a face: from the ball's centre (its radius there) out
        // towards their middle, just long enough to reach each and just wide enough to hold
        // each, at most as wide as the ball (a jaw, a brow). One cone, because every sample
        // of the head tests every cone there: thirty small ones, one per lip and eyelid joint,
        // made the head the costliest part of the figure.
        let margin = 0.1 * ball.r0;
        if !out.is_empty() {
            let middle = out.iter().map(|&j| pos[j]).sum::<Vec3>() / out.len() as f32;
            let dir = (middle - ball.a).try_normalize().unwrap_or(up);
            let reach = out
                .iter()
                .map(|&j| (pos[j] - ball.a).dot(dir))
                .fold(0.0f32, f32::max);
            if reach > 0.0 {
                let wide = out
                    .iter()
                    .filter_map(|&j| {
                        let along = (pos[j] - ball.a).dot(dir);
                        let t = along / reach;
                        let off = (pos[j] - (ball.a + dir * along)).length();
                        // r0 + t·(r1 − r0) ≥ off + margin at this joint's place on the axis.
                        (t > 1e-3).then(|| ball.r0 + (off + margin - ball.r0) / t)
                    })
                    .fold(0.3 * ball.r0, f32::max)
                    .min(ball.r0);
                let face = Cone {
                    joint: head_joint as u32,
                    a: ball.a,
                    b: ball.a + dir * reach,
                    r0: ball.r0,
                    r1: wide,
                };
                // Its ends are the head joint's (the ball stands for it): so it always blends
                // with the ball and what else hangs in the head, never walled off.
                body.ends.push([head_joint as u32, NO_JOINT]);
                body.cones.push(face);
            }
        }
        // Then a short cone of its own for a joint that face does not hold (one far to a side).
        let first_face = body.cones.len().saturating_sub(1);
        for &j in &out {
            if body.cones[first_face..]
                .iter()
                .any(|c| c.distance(pos[j]) < -margin)
            {
                continue;
            }
            let to = pos[j] - ball.a;
            let len = to.length();
            // From inside the ball (so that it grows out of it) rather than from its centre:
            // a shorter cone, in fewer samples' way.
            let face = Cone {
                joint: j as u32,
                a: ball.a + to * (0.6 * ball.r0 / len),
                b: pos[j],
                r0: 0.3 * ball.r0,
                r1: 0.15 * ball.r0,
            };
            body.ends.push([head_joint as u32, j as u32]);
            body.cones.push(face);
        }
    }
    let mut has_cone = vec![false; n];
    for c in &body.cones {
        has_cone[c.joint as usize] = true;
    }
    for j in 0..n {
        if !has_cone[j] && !hidden[j] && !in_head[j] {
            let cone = Cone {
                joint: j as u32,
                a: pos[j],
                b: pos[j],
                r0: radius[j],
                r1: radius[j],
            };
            push(&mut body, cone, NO_JOINT);
        }
    }
    body
}
