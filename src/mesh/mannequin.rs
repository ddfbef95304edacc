//! A skin for any BVH: smooth, closed surfaces around the rest-pose bones.
//!
//! 1. **Radii.** A joint's thickness follows how much body hangs below it: `D`, the longest chain
//!    of bones from the joint to a tip. The torso carries arms and head (large `D`), a fingertip
//!    nothing, so `r = 0.063 · size · (D / size)^(2/3)` (a human's thigh, forearm and finger
//!    come out at about 8, 4.5 and 1 cm on 1.75 m), clamped to `[0.004, 0.08] · size`, where
//!    `size` is the largest extent of the rest skeleton. Down a limb a joint keeps at least 0.6
//!    of its parent's radius, so hands and feet do not end in spikes. Every bone is a rounded
//!    cone from its joint's radius to its child's. A bone that ends in an End Site keeps its
//!    radius to a rounded end, pulled in so that the surface ends at the End Site.
//! 2. **What is left out.** Small bones that would poke out as sticks or lumps get no cone:
//!    - the head is one ball ([`head_ball`]) on a neck at least half as thick; the bones of the head
//!      joint and below (MakeHuman's face, eyes, tongue; mh2bot's eyebrows) lie in it and are
//!      left out; a joint of theirs that stands out of the ball (lips, eyes, brows: a face is
//!      not round) gets a short cone out to it from the ball's centre, so that the mannequin
//!      still holds every joint it is bound to;
//!    - a side branch far shorter than its siblings (MakeHuman's breasts beside the spine, under
//!      30% of the longest sibling chain) keeps the bone that leads to it but not its own bones;
//!    - a root whose children all sit at one point away from it is a handle, not body
//!      (MakeHuman's and mh2bot's, behind the pelvis): its bones are left out.
//! 3. **Blended, but not welded.** The signed distance to each cone is blended with a polynomial
//!    smooth-min whose width is half the cone's radius, so joints merge softly (shoulders, hips,
//!    elbows, knees). Parts that touch only by accident of the rest pose (a hand against a
//!    thigh, arms hanging down, knees together) must not: for the cone nearest a point and each
//!    other cone near it, the way from one to the other along the bones is compared with the
//!    straight distance between them. Where it is more than 3 to 5 times
//!    longer, and longer than 15–30% of the skeleton's size (so not between the fingers of a
//!    hand), the two are unrelated there — unless both lie within a fifth of the size of the
//!    joint where their bones meet ([`COMPACT`]: the toes of a foot, strung from the ankle on
//!    long metatarsals, are far apart along the bones but one foot) — and are not blended: an empty wall of about two
//!    grid cells (less for thin parts) is kept between them. Bones whose ends are at most two
//!    joints apart (a bone and its child, a neck and a collar bone) are always related. So a rest
//!    pose with limbs against the body may give several closed pieces (a hand sunk into a
//!    thigh is cut off: the figure needs a bind pose with the limbs apart, which
//!    `--bind-pose auto` looks for, `anim::bind_pose::touching`); one whose limbs are apart
//!    (T-pose) gives one.
//! 4. **Meshing.** Marching cubes on a grid whose spacing is chosen for the requested triangle
//!    count, one z-slab at a time (memory grows with a few slabs, not the volume, so a million
//!    triangles are cheap; the slabs' fields are made on all cores). Each cell's surface is read from its faces, and the one ambiguous
//!    face (two inside corners diagonally opposite) is always read the same way, inside corners
//!    joined, so neighbouring cells agree ([`Contour::cell`]). The grid is padded with outside
//!    samples, so the surface is a true 2-manifold: every edge in exactly two triangles, wound
//!    consistently (counter-clockwise seen from outside), each piece closed. It is centred on
//!    the skeleton, so a left–right symmetric skeleton gives a symmetric mesh.
//! 5. **Groups.** Each vertex belongs to the bone whose cone surface is nearest; each triangle
//!    to the joint most of its corners belong to. Groups are named after joints, so `groups`
//!    binding reads them back. Joints whose bones were left out have no group.
//! 6. **Smooth weights** ([`build_weighted`]), from the same cones: a vertex near a joint is
//!    shared by the bones that meet there, with a smooth falloff, so any BVH can bend smoothly
//!    with linear or dual-quaternion blending; the strongest joint is always the vertex's group,
//!    so the rigid binding is the same as without weights.

use glam::{Mat4, Vec3};

use super::bind::VertexWeights;
use super::obj::{bounds, Mesh};
use crate::anim::{Skeleton, UpAxis};

/// Triangles of the default mannequin.
pub const DEFAULT_TRIANGLES: usize = 20_000;
/// The most triangles [`build`] makes, whatever is asked.
pub const MAX_TRIANGLES: usize = 4_000_000;
/// The most joints the command line (through [`crate::rig::mannequin_for`]) builds a mannequin
/// for; a bigger skeleton needs a mesh of its own (`--mesh`). Work grows about linearly with
/// the joints, but a long chain is the worst case (every bone's cone overlaps hundreds of
/// others): 10,000 joints in a coil take about 7 s on one core. [`build`] itself has no limit.
pub const MAX_JOINTS: usize = 10_000;

/// One rounded cone of the mannequin: radius `r0` at `a`, `r1` at `b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone {
    pub joint: u32,
    pub a: Vec3,
    pub b: Vec3,
    pub r0: f32,
    pub r1: f32,
}

impl Cone {
    /// Distance from `p` to the cone's surface, negative inside: the distance to the axis
    /// segment minus the radius interpolated along it. Not exact for very different radii,
    /// but smooth, and exact where the surface is (which is all the meshing needs).
    pub fn distance(&self, p: Vec3) -> f32 {
        self.distance_along(p).0
    }

    /// [`Cone::distance`] and where along the axis the nearest point is (0 at `a`, 1 at `b`).
    fn distance_along(&self, p: Vec3) -> (f32, f32) {
        let d = self.b - self.a;
        let len2 = d.length_squared();
        let t = if len2 > 0.0 {
            ((p - self.a).dot(d) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        ((p - (self.a + d * t)).length() - self.radius_at(t), t)
    }

    fn radius_at(&self, t: f32) -> f32 {
        self.r0 + (self.r1 - self.r0) * t
    }

    fn max_radius(&self) -> f32 {
        self.r0.max(self.r1)
    }
}

/// A mannequin for `skeleton` in its own frame with about `triangles` triangles; see the module
/// documentation. Groups are named after joints.
pub fn build(skeleton: &Skeleton, triangles: usize) -> Mesh {
    build_in(skeleton, Mat4::IDENTITY, triangles)
}

/// [`build`] around the rest skeleton premultiplied by `mesh_from_bvh` (for example turned
/// Y-up with [`super::bind::Alignment::mesh_from_bvh`]), so that the mesh is written in the
/// frame a mesh is expected in.
pub fn build_in(skeleton: &Skeleton, mesh_from_bvh: Mat4, triangles: usize) -> Mesh {
    build_in_pose(skeleton, &skeleton.rest_world(), mesh_from_bvh, triangles)
}

/// [`build_in`] around the skeleton in the pose `bvh_world` (every joint's world matrix in the
/// BVH's frame, e.g. a frame chosen as the bind pose by [`crate::anim::Clip::bind_pose`]) rather
/// than in its rest pose: a clip whose rest pose is a flat star gets a figure built around the
/// frame where it stands.
pub fn build_in_pose(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    mesh_from_bvh: Mat4,
    triangles: usize,
) -> Mesh {
    if bvh_world.len() != skeleton.len() {
        log::warn!(
            "mannequin: a pose of {} matrices for {} joints; built in the rest pose instead",
            bvh_world.len(),
            skeleton.len()
        );
        return build_in(skeleton, mesh_from_bvh, triangles);
    }
    let (mut mesh, _, _, unit) = make(skeleton, bvh_world, mesh_from_bvh, triangles);
    unit.restore(&mut mesh);
    mesh
}

/// [`build_in`], and smooth weights for every vertex from the same cones ([`smooth_weights`]):
/// up to four joints per vertex, strongest first, summing to 1, the strongest always the
/// vertex's group (so rigid binding through `groups` is unchanged). For linear-blend and
/// dual-quaternion skinning of a BVH that came without a mesh.
pub fn build_weighted(
    skeleton: &Skeleton,
    mesh_from_bvh: Mat4,
    triangles: usize,
) -> (Mesh, Vec<VertexWeights>) {
    build_weighted_in_pose(skeleton, &skeleton.rest_world(), mesh_from_bvh, triangles)
}

/// [`build_weighted`] around the pose `bvh_world` (as [`build_in_pose`]).
pub fn build_weighted_in_pose(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    mesh_from_bvh: Mat4,
    triangles: usize,
) -> (Mesh, Vec<VertexWeights>) {
    if bvh_world.len() != skeleton.len() {
        log::warn!(
            "mannequin: a pose of {} matrices for {} joints; built in the rest pose instead",
            bvh_world.len(),
            skeleton.len()
        );
        return build_weighted(skeleton, mesh_from_bvh, triangles);
    }
    let (mut mesh, body, index, unit) = make(skeleton, bvh_world, mesh_from_bvh, triangles);
    // The weights are made where the cones are, in the unit frame ([`UnitFrame`]).
    let weights = smooth_weights(&body, &index, &mesh.positions);
    unit.restore(&mut mesh);
    (mesh, weights)
}

/// The coarsest mannequin: one closed, low-poly prism per cone of the smooth one ([`build`]),
/// each a ring of `k` sides at either end of the cone's axis (radius `r0` and `r1`) and a point
/// beyond each end, about `triangles` triangles in all (4k a cone, k from 3 to 24), every
/// vertex in its cone's joint's group, with weight 1 on that joint. For the far levels of detail
/// of a crowd (`vkskin::crowd::CrowdRig`): a figure a few dozen pixels tall, where the smooth
/// surface's marching cubes, at a spacing that coarse, would lose the thin limbs (a
/// 300-triangle smooth mannequin falls apart into blobs) while prisms keep every bone.
pub fn build_prisms_in_pose(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    mesh_from_bvh: Mat4,
    triangles: usize,
) -> (Mesh, Vec<VertexWeights>) {
    let rest;
    let world = if bvh_world.len() == skeleton.len() {
        bvh_world
    } else {
        log::warn!(
            "mannequin: a pose of {} matrices for {} joints; built in the rest pose instead",
            bvh_world.len(),
            skeleton.len()
        );
        rest = skeleton.rest_world();
        &rest
    };
    let body = body(skeleton, world, mesh_from_bvh);
    let cones = &body.cones;
    if cones.is_empty() {
        return (Mesh::default(), Vec::new());
    }
    let k = (triangles / (4 * cones.len())).clamp(3, 24);
    // Grouped by joint: a group is a run of triangles.
    let mut order: Vec<usize> = (0..cones.len()).collect();
    order.sort_by_key(|&c| cones[c].joint);
    let mut mesh = Mesh::default();
    let mut weights = Vec::new();
    let mut last_joint = None;
    for c in order {
        let cone = &cones[c];
        let axis = cone.b - cone.a;
        let dir = axis.try_normalize().unwrap_or(Vec3::Y);
        // u, v and dir right-handed (u × v = dir), so rings turn counter-clockwise about dir.
        let u = dir.any_orthonormal_vector();
        let v = dir.cross(u);
        let base = mesh.positions.len() as u32;
        // A ball (the head: a cone shorter than half its radius) gets two rings across it, as a
        // sphere's slices, so it is as tall as it is wide; a bone gets a ring at either end.
        let r = cone.r0.max(cone.r1);
        let ball = axis.length() < 0.5 * r;
        let mid = (cone.a + cone.b) * 0.5;
        let rings = if ball {
            [
                (mid - dir * 0.5 * r, 0.87 * r),
                (mid + dir * 0.5 * r, 0.87 * r),
            ]
        } else {
            [(cone.a, cone.r0), (cone.b, cone.r1)]
        };
        for (centre, radius) in rings {
            for i in 0..k {
                let t = i as f32 / k as f32 * std::f32::consts::TAU;
                mesh.positions
                    .push(centre + (u * t.cos() + v * t.sin()) * radius);
            }
        }
        // Rounded-off ends: a point beyond each ring, so bones overlap at their joints.
        if ball {
            mesh.positions.push(mid - dir * r);
            mesh.positions.push(mid + dir * r);
        } else {
            mesh.positions.push(cone.a - dir * cone.r0 * 0.8);
            mesh.positions.push(cone.b + dir * cone.r1 * 0.8);
        }
        let (ring0, ring1) = (base, base + k as u32);
        let (tip0, tip1) = (base + 2 * k as u32, base + 2 * k as u32 + 1);
        // A new group for each joint (by index: two joints may share a name).
        if last_joint != Some(cone.joint) {
            mesh.groups
                .push(skeleton.joints[cone.joint as usize].name.clone());
            last_joint = Some(cone.joint);
        }
        let group = mesh.groups.len() as u32 - 1;
        for i in 0..k as u32 {
            let j = (i + 1) % k as u32;
            // Counter-clockwise seen from outside: the sides, the far cap, the near cap.
            for t in [
                [ring0 + i, ring0 + j, ring1 + j],
                [ring0 + i, ring1 + j, ring1 + i],
                [ring1 + i, ring1 + j, tip1],
                [ring0 + j, ring0 + i, tip0],
            ] {
                mesh.triangles.push(t);
                mesh.triangle_group.push(group);
            }
        }
        weights.extend(std::iter::repeat_n(
            VertexWeights::rigid(cone.joint),
            2 * k + 2,
        ));
    }
    (mesh, weights)
}

/// The frame the smooth mannequin is made in: the mesh's frame scaled by a power of two, so
/// that the skeleton is 1 to 2 units across, whatever its size.
///
/// Why: the meshing has a few absolute floors (a blend width of at least 1e-6, a distance of
/// at least 1e-12, so that nothing divides by zero), harmless on a figure 1.8 m tall but the
/// whole figure on one of 1e-9 m, where the grid then spanned the floors, not the figure:
/// billions of samples, memory without bound. A skeleton of 1e-20 made the spacing underflow
/// to zero (a grid of `usize::MAX` samples: `capacity overflow`), and one of 3e19 overflowed
/// the area (`inf`). In the unit frame every size is relative to the skeleton's own, so a
/// skeleton of 1e-9 m, 1.8 m or 1e9 m gets the same grid for the same `--detail`.
///
/// A power of two, because scaling by one is exact in floating point (only the exponent
/// changes): for a skeleton of ordinary size the mesh is the same, bit for bit, as one made
/// without it, and scaling back gives the positions exactly.
#[derive(Clone, Copy, Debug)]
struct UnitFrame {
    /// 2^-e: mesh units → unit frame.
    to_unit: f32,
    /// 2^e: back.
    back: f32,
}

impl UnitFrame {
    /// The power of two that brings `size` to [1, 2) (as near as a normal `f32` power of two
    /// can: between 2^-126 and 2^126).
    fn for_size(size: f32) -> UnitFrame {
        let e = if size.is_finite() && size > 0.0 {
            size.log2().floor() as i32
        } else {
            0
        }
        .clamp(-126, 126);
        let power = |p: i32| f32::from_bits(((127 + p) as u32) << 23);
        UnitFrame {
            to_unit: power(-e),
            back: power(e),
        }
    }

    /// The mesh made in the unit frame, back in the mesh's frame.
    fn restore(self, mesh: &mut Mesh) {
        if self.back != 1.0 {
            for p in &mut mesh.positions {
                *p *= self.back;
            }
        }
    }
}

/// The mesh, with the cones and their index for [`smooth_weights`], all in the unit frame
/// ([`UnitFrame`]; [`UnitFrame::restore`] brings the mesh back).
fn make(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    mesh_from_bvh: Mat4,
    triangles: usize,
) -> (Mesh, Body, ConeIndex, UnitFrame) {
    let mut body = body(skeleton, bvh_world, mesh_from_bvh);
    let unit = UnitFrame::for_size(body.size);
    if unit.to_unit != 1.0 {
        body = self::body(
            skeleton,
            bvh_world,
            Mat4::from_scale(Vec3::splat(unit.to_unit)) * mesh_from_bvh,
        );
    }
    // A non-finite joint (a pose that overflowed) would size the grid from infinities: no
    // figure. Callers check poses first ([`crate::rig`] refuses them in one line).
    let (lo, hi) = body.cones.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), c| (lo.min(c.a.min(c.b)), hi.max(c.a.max(c.b))),
    );
    let finite = (hi - lo).is_finite()
        && body
            .cones
            .iter()
            .all(|c| c.a.is_finite() && c.b.is_finite() && c.r0.is_finite() && c.r1.is_finite());
    if body.cones.is_empty() || !finite {
        if !body.cones.is_empty() {
            log::warn!("mannequin: the skeleton has a joint that is not finite; no mesh made");
        }
        body.cones.clear();
        let index = ConeIndex::new(&[], 1.0);
        return (Mesh::default(), body, index, unit);
    }
    let target = triangles.clamp(64, MAX_TRIANGLES) as f32;
    // The mesher gives about three triangles per h² of surface; a coarse first pass measures
    // the real constant for this figure, then the spacing is set for the target.
    let area: f32 = body.cones.iter().map(cone_area).sum();
    let probe_target = (target / 4.0).clamp(64.0, 5_000.0);
    let h_probe = (3.0 * area / probe_target).sqrt();
    let probe = contour(&body, h_probe, false);
    let per_h2 = probe.triangles.len().max(1) as f32 * h_probe * h_probe;
    let mut h = (per_h2 / target).sqrt();
    let mut mesh = contour(&body, h, true);
    // Thin parts thicken less at the finer spacing, so the count can fall short: up to two more
    // tries (a long thin chain needs both).
    for _ in 0..2 {
        let ratio = mesh.triangles.len() as f32 / target;
        if (ratio - 1.0).abs() <= 0.1 {
            break;
        }
        h *= ratio.sqrt();
        mesh = contour(&body, h, true);
    }
    let index = ConeIndex::new(&body.cones, near_margin(&body.cones, h));
    assign_groups(skeleton, &body.cones, &index, &mut mesh);
    (mesh, body, index, unit)
}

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
fn smooth_weights(body: &Body, index: &ConeIndex, positions: &[Vec3]) -> Vec<VertexWeights> {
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

/// The rounded cones of a rest skeleton; see the module documentation for the radii and for
/// the bones that are left out.
pub fn cones(skeleton: &Skeleton, mesh_from_bvh: Mat4) -> Vec<Cone> {
    body(skeleton, &skeleton.rest_world(), mesh_from_bvh).cones
}

/// No joint: the free end of a cone (an End Site's, the head ball's).
const NO_JOINT: u32 = u32::MAX;

/// The cones, the joints at the ends of each (`ends[i]`: at `a`, at `b` or [`NO_JOINT`]), and
/// the joint tree ([`Tree`]) that says how far apart two joints are along the bones, which says
/// which parts may blend ([`Body::unrelated`]).
struct Body {
    cones: Vec<Cone>,
    ends: Vec<[u32; 2]>,
    tree: Tree,
    size: f32,
    /// Every joint's position (the mesh's frame), for [`COMPACT`].
    joints_at: Vec<Vec3>,
}

/// Two cones whose bones meet at a joint within this share of the figure's size of every end
/// of both are parts of one compact limb end (the toes of a foot, the fingers of a hand, a
/// face) and always blend. The way along the bones alone does not say so: MakeHuman's toes
/// hang from the ankle on metatarsals a seventh of the height long, so the way from one toe
/// tip to the next is more than 15% of the size, and the wall kept between them cut the middle
/// toes away (joints left outside the mannequin).
const COMPACT: f32 = 0.2;

/// The joint tree, for the way along the bones between two joints: from each up to their lowest
/// common ancestor. `up[k][j]` is joint j's ancestor 2^k generations up (binary lifting), so one
/// question costs O(log n) steps whatever the depth. (A table of every pair, filled by walking up
/// from each joint, was n² memory and cubic time on a long chain: 40 s for 4,000 joints.) Most
/// questions the mannequin asks are about two joints of one limb, one above the other; the
/// joints numbered in depth-first order (`first`, `size`) answer those in one comparison.
struct Tree {
    /// A joint's number in depth-first order: its descendants are the next `size - 1` numbers.
    first: Vec<u32>,
    size: Vec<u32>,
    depth: Vec<u32>,
    /// Length of the bones from the joint's root down to it. `f64`, so that a difference of two
    /// long sums along a chain of thousands of bones keeps the length of a short bone.
    from_root: Vec<f64>,
    root: Vec<u32>,
    up: Vec<Vec<u32>>,
}

impl Tree {
    fn new(parent: &[Option<usize>], bone: impl Fn(usize) -> f32) -> Tree {
        let n = parent.len();
        let mut tree = Tree {
            first: vec![0; n],
            size: vec![1; n],
            depth: vec![0; n],
            from_root: vec![0.0; n],
            root: (0..n as u32).collect(),
            up: Vec::new(),
        };
        // Parents come before their children, so one forward pass sees each parent first.
        let mut first: Vec<u32> = (0..n as u32).collect();
        for (c, p) in parent.iter().enumerate() {
            if let Some(p) = *p {
                tree.depth[c] = tree.depth[p] + 1;
                tree.from_root[c] = tree.from_root[p] + f64::from(bone(c));
                tree.root[c] = tree.root[p];
                first[c] = p as u32;
            }
        }
        // Depth-first numbers without a walk: subtree sizes from the leaves up (children come
        // after their parents), then each child takes the next free number in its parent's
        // range, and each root the next free number after the trees before it.
        for c in (0..n).rev() {
            if let Some(p) = parent[c] {
                tree.size[p] += tree.size[c];
            }
        }
        let mut next_free: Vec<u32> = vec![0; n];
        let mut next_root = 0;
        for (c, p) in parent.iter().enumerate() {
            let number = match *p {
                Some(p) => {
                    let k = next_free[p];
                    next_free[p] += tree.size[c];
                    k
                }
                None => {
                    let k = next_root;
                    next_root += tree.size[c];
                    k
                }
            };
            tree.first[c] = number;
            next_free[c] = number + 1;
        }
        let deepest = tree.depth.iter().copied().max().unwrap_or(0);
        tree.up.push(first);
        while (1u64 << tree.up.len()) <= u64::from(deepest) {
            let last = tree.up.last().expect("one level was pushed");
            let next = last.iter().map(|&a| last[a as usize]).collect();
            tree.up.push(next);
        }
        tree
    }

    /// Whether `a` is `b` or one of its ancestors.
    fn holds(&self, a: usize, b: usize) -> bool {
        (self.first[a]..self.first[a] + self.size[a]).contains(&self.first[b])
    }

    /// The lowest common ancestor of `i` and `j`, or `None` in different trees.
    fn common(&self, i: usize, j: usize) -> Option<usize> {
        if self.root[i] != self.root[j] {
            return None;
        }
        if self.holds(i, j) {
            return Some(i);
        }
        if self.holds(j, i) {
            return Some(j);
        }
        let (mut a, mut b) = if self.depth[i] >= self.depth[j] {
            (i, j)
        } else {
            (j, i)
        };
        let mut lift = self.depth[a] - self.depth[b];
        let mut k = 0;
        while lift > 0 {
            if lift & 1 == 1 {
                a = self.up[k][a] as usize;
            }
            lift >>= 1;
            k += 1;
        }
        if a == b {
            return Some(a);
        }
        for level in self.up.iter().rev() {
            let (x, y) = (level[a] as usize, level[b] as usize);
            if x != y {
                (a, b) = (x, y);
            }
        }
        Some(self.up[0][a] as usize)
    }

    /// The length of the bones between joints `i` and `j` and how many bones that is; `None`
    /// when they are in different trees.
    fn between(&self, i: usize, j: usize) -> Option<(f32, u32)> {
        let a = self.common(i, j)?;
        let along = self.from_root[i] + self.from_root[j] - 2.0 * self.from_root[a];
        Some((
            along as f32,
            self.depth[i] + self.depth[j] - 2 * self.depth[a],
        ))
    }
}

/// What the bones say about a pair of cones, whatever the points on them: either they always
/// blend, or the length along the bones between each end of one and each end of the other.
/// [`Body::unrelated`] adds the part of each cone between the point and its end. Looking this up
/// is the costly part (four common-ancestor questions), and it is the same for every sample
/// where the same two cones meet, so [`contour`] keeps the last pair's.
#[derive(Clone, Copy, Debug)]
enum Relation {
    /// A bone and its child, a neck and a collar bone, bones that meet through zero-length
    /// bones, or two cones so short a way apart along the bones that no points on them can be
    /// unrelated.
    Blend,
    /// `along[ei][ej]`: the bones between end `ei` of the one cone and end `ej` of the other
    /// (infinite where an end is free or the two are in different trees), and the two cones'
    /// lengths.
    Along {
        along: [[f32; 2]; 2],
        lengths: [f32; 2],
    },
}

impl Body {
    /// How cones `i` and `j` are related along the bones ([`Relation`]).
    fn relation(&self, i: usize, j: usize) -> Relation {
        let mut along = [[f32::INFINITY; 2]; 2];
        for (a, ei) in self.ends[i].iter().enumerate() {
            for (b, ej) in self.ends[j].iter().enumerate() {
                if *ei == NO_JOINT || *ej == NO_JOINT {
                    continue;
                }
                let Some((t, hops)) = self.tree.between(*ei as usize, *ej as usize) else {
                    continue;
                };
                if t == 0.0 || hops <= 2 {
                    return Relation::Blend;
                }
                along[a][b] = t;
            }
        }
        let (ci, cj) = (&self.cones[i], &self.cones[j]);
        let meet = self
            .tree
            .common(self.ends[i][0] as usize, self.ends[j][0] as usize)
            .and_then(|c| self.joints_at.get(c));
        if let Some(&at) = meet {
            let reach = COMPACT * self.size;
            if [ci.a, ci.b, cj.a, cj.b]
                .iter()
                .all(|p| p.distance(at) <= reach)
            {
                return Relation::Blend;
            }
        }
        let lengths = [(ci.b - ci.a).length(), (cj.b - cj.a).length()];
        // The way between any two points of the cones is at most the shortest way between
        // their ends plus both lengths; where even that is within 15% of the size,
        // `unrelated_as` gives 0 everywhere (summed in its order, so the bound holds in
        // floating point too).
        let shortest = along
            .iter()
            .flatten()
            .copied()
            .fold(f32::INFINITY, f32::min);
        if shortest.is_finite() && (lengths[0] + shortest + lengths[1]) / self.size <= 0.15 {
            return Relation::Blend;
        }
        Relation::Along { along, lengths }
    }

    /// How unrelated cones `i` and `j` are at the points of their axes at `ti` and `tj`
    /// (radii `ri`, `rj` there): 0 where they may blend, 1 where a wall goes between them,
    /// from the way along the bones against the straight distance (see the module
    /// documentation). Bones whose ends are at most two joints apart (a bone and its child, a
    /// neck and a collar bone), or meet through zero-length bones, always blend.
    fn unrelated(&self, i: usize, ti: f32, ri: f32, j: usize, tj: f32, rj: f32) -> f32 {
        self.unrelated_as(self.relation(i, j), i, ti, ri, j, tj, rj)
    }

    /// [`Body::unrelated`] with the pair's [`Relation`] already known.
    #[allow(clippy::too_many_arguments)]
    fn unrelated_as(
        &self,
        relation: Relation,
        i: usize,
        ti: f32,
        ri: f32,
        j: usize,
        tj: f32,
        rj: f32,
    ) -> f32 {
        let Relation::Along {
            along,
            lengths: [li, lj],
        } = relation
        else {
            return 0.0;
        };
        let (ci, cj) = (&self.cones[i], &self.cones[j]);
        let mut path = f32::INFINITY;
        for (row, di) in along.iter().zip([ti * li, (1.0 - ti) * li]) {
            for (t, dj) in row.iter().zip([tj * lj, (1.0 - tj) * lj]) {
                if t.is_finite() {
                    path = path.min(di + t + dj);
                }
            }
        }
        let qi = ci.a + (ci.b - ci.a) * ti;
        let qj = cj.a + (cj.b - cj.a) * tj;
        let straight = (qi - qj).length().max(ri.min(rj)).max(1e-12);
        // Parts a short way apart along the bones (the fingers of a hand) blend, as they did:
        // at low detail a wall would leave them in crumbs.
        smoothstep(3.0, 5.0, path / straight) * smoothstep(0.15, 0.3, path / self.size)
    }
}

/// 0 below `lo`, 1 above `hi`, a smooth cubic between.
fn smoothstep(lo: f32, hi: f32, x: f32) -> f32 {
    let t = ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The cones of [`cones`] with what [`Body`] needs to keep unrelated parts apart.
fn body(skeleton: &Skeleton, bvh_world: &[Mat4], mesh_from_bvh: Mat4) -> Body {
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

/// The head: its joint and a ball from it to the top of the skeleton. Chains of bones do not
/// say how big a head is (CMU's head is one short bone, MakeHuman's a fan of tiny face bones),
/// so the topmost point (joint or End Site) is taken as the crown, the head joint is its first
/// ancestor at least 7% of the height below it, and the ball spans the two, its radius held to
/// 5.5–6.5% of the height (a person's head is about 6.5%, crown to chin 13%: a larger ball
/// swallows the neck). It is centred across on the head
/// joint and everything below it (so a left–right symmetric head gives a centred ball) and its
/// top is at the crown. Face joints then lie inside it.
fn head_ball(skeleton: &Skeleton, pos: &[Vec3], ends: &[Vec3], up: Vec3) -> Option<(usize, Cone)> {
    let height_of = |p: Vec3| p.dot(up);
    // (point, owning joint) of every joint and End Site.
    let points = || {
        pos.iter().enumerate().map(|(j, &p)| (p, j)).chain(
            ends.iter()
                .zip(&skeleton.end_sites)
                .map(|(&p, e)| (p, e.parent)),
        )
    };
    let (mut top, mut owner, mut lowest) = (Vec3::ZERO, 0usize, f32::INFINITY);
    let mut highest = f32::NEG_INFINITY;
    for (p, j) in points() {
        let h = height_of(p);
        lowest = lowest.min(h);
        if h > highest {
            (highest, top, owner) = (h, p, j);
        }
    }
    let height = highest - lowest;
    if height.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let mut head = owner;
    while highest - height_of(pos[head]) < 0.07 * height {
        head = skeleton.joints[head].parent?;
    }
    let r = ((top - pos[head]).length() * 0.6).clamp(0.055 * height, 0.065 * height);
    // The joints (and End Sites) of the head, for its middle across.
    let mut below = vec![false; pos.len()];
    below[head] = true;
    for (j, joint) in skeleton.joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            below[j] |= below[p];
        }
    }
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for (p, j) in points() {
        if below[j] {
            (lo, hi) = (lo.min(p), hi.max(p));
        }
    }
    let mid = (lo + hi) * 0.5;
    let centre = mid + up * (height_of(top) - r - height_of(mid));
    Some((
        head,
        Cone {
            joint: head as u32,
            a: centre,
            b: centre,
            r0: r,
            r1: r,
        },
    ))
}

/// A cone's surface area, ignoring overlaps (only the order of magnitude matters).
fn cone_area(c: &Cone) -> f32 {
    let len = (c.b - c.a).length();
    std::f32::consts::PI * ((c.r0 + c.r1) * len + 2.0 * (c.r0 * c.r0 + c.r1 * c.r1))
}

/// Smooth minimum of `a` and `b` over a width `k` (polynomial, as in Quílez's
/// "smooth minimum"): `min(a, b)` where they differ by more than `k`, rounder in between.
fn smin(a: f32, b: f32, k: f32) -> f32 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// The smooth-min width of a cone: half its radius (the larger radius halved, for cones that
/// taper to a point).
fn blend_width(c: &Cone) -> f32 {
    (0.5 * c.r0.min(c.r1).max(c.max_radius() * 0.5)).max(1e-6)
}

/// A cone with the grid box it can change.
struct Placed {
    cone: Cone,
    blend: f32,
    lo: [usize; 3],
    hi: [usize; 3],
}

/// The widest wall between unrelated parts, in grid spacings of field value (the field grows
/// by up to two per unit across a wall, so about two cells of space: enough that no cell has
/// inside corners on both sides, which would join the pieces at a vertex).
const WALL: f32 = 4.0;

/// How many layers of the field [`contour`] makes at once, one per core: memory grows with
/// this many layers, not with the volume.
const LAYERS_AT_ONCE: usize = 8;

/// The samples tested against cones (summed over the cones' boxes) from which [`contour`]
/// shares its layers among the cores: about 60 ms of work on one (some 60 ns a sample). The
/// demo walk's 20,000 triangles test 0.6 million, MakeHuman's 1.3 million, a 1,000-joint
/// chain's 6 million.
const PARALLEL_WORK: usize = 1_000_000;

/// The most samples in one layer of [`contour`]'s grid (about 20 bytes each, a few layers at
/// once), and in the whole grid (each visited once): a backstop far above what any detail
/// asks for.
const MAX_LAYER_SAMPLES: usize = 1 << 24;
const MAX_GRID_SAMPLES: usize = 1 << 35;

/// Marching cubes over the blended distance field, one z-slab at a time. With `full`
/// false only the triangle count is wanted (positions are still made, but no groups).
fn contour(body: &Body, h: f32, full: bool) -> Mesh {
    let cones = &body.cones;
    let bounds_at = |h: f32| {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for c in cones {
            let c = &Cone {
                r0: c.r0.max(0.75 * h),
                r1: c.r1.max(0.75 * h),
                ..*c
            };
            // smin can push the surface out by a quarter of the blend width.
            let r = Vec3::splat(c.max_radius() + blend_width(c));
            lo = lo.min(c.a.min(c.b) - r);
            hi = hi.max(c.a.max(c.b) + r);
        }
        (lo, hi)
    };
    let (mut lo, mut hi) = bounds_at(h);
    // A backstop: the spacing comes from the detail ([`make`], in the unit frame), so a grid
    // stays within these bounds for any figure (a 4,000,000-triangle human is about
    // 1,600 × 600 samples a layer); should a spacing ever come out too fine, or not be a
    // number, it is coarsened to fit (or nothing is made) rather than allocating without bound.
    let extent = hi - lo;
    if !(h.is_finite() && h > 0.0 && extent.is_finite()) {
        log::warn!("mannequin: a grid spacing of {h} over {extent}; no mesh made");
        return Mesh::default();
    }
    let fits = (extent.x * extent.y / MAX_LAYER_SAMPLES as f32)
        .sqrt()
        .max((extent.x * extent.y * extent.z / MAX_GRID_SAMPLES as f32).cbrt());
    let h = if h < fits {
        log::warn!("mannequin: grid spacing {h} raised to {fits} to bound the grid");
        (lo, hi) = bounds_at(fits);
        fits
    } else {
        h
    };
    let centre = (lo + hi) * 0.5;
    // Two samples of outside padding on every side keep the surface closed.
    let dims: [usize; 3] =
        std::array::from_fn(|i| (((hi[i] - lo[i]) / h).ceil() as usize + 5).max(4));
    let origin = centre - Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32) * 0.5 * h
        + Vec3::splat(0.5 * h);
    let at = |x: usize, y: usize, z: usize| origin + Vec3::new(x as f32, y as f32, z as f32) * h;

    let wall = WALL * h;
    let placed: Vec<Placed> = cones
        .iter()
        .map(|&cone| {
            // A cone thinner than the grid would break into beads (or vanish): hold every
            // radius to 0.75 h, so that only the thinnest parts (fingertips) thicken, and
            // only at low detail.
            let cone = Cone {
                r0: cone.r0.max(0.75 * h),
                r1: cone.r1.max(0.75 * h),
                ..cone
            };
            let blend = blend_width(&cone);
            // Beyond this box the cone's distance exceeds every nearby sample's by more than
            // the blend width and the wall, so it changes nothing there.
            let reach = Vec3::splat(cone.max_radius() + 2.0 * blend.max(wall));
            let cl = (cone.a.min(cone.b) - reach - origin) / h;
            let ch = (cone.a.max(cone.b) + reach - origin) / h;
            Placed {
                cone,
                blend,
                lo: std::array::from_fn(|i| (cl[i].floor().max(0.0) as usize).min(dims[i] - 1)),
                hi: std::array::from_fn(|i| (ch[i].ceil().max(0.0) as usize).min(dims[i] - 1)),
            }
        })
        .collect();

    let (nx, ny, nz) = (dims[0], dims[1], dims[2]);
    // Outside, far enough that smin leaves it alone.
    let far = h * 4.0 + wall + placed.iter().map(|p| p.blend).fold(0.0, f32::max);
    // Per sample of a layer: the nearest cone (index, distance, where along its axis), then the
    // field. First pass: the nearest cone. Second: blend in the cones related to it there, and
    // keep a wall from those that are not. Layers do not depend on each other, so a few are
    // made at a time on all cores ([`LAYERS_AT_ONCE`]).
    const KNOWN: usize = 4096;
    let layer = |z: usize| -> Vec<f32> {
        let mut nearest = vec![(u32::MAX, far, 0.0f32); nx * ny];
        let mut known = vec![(u32::MAX, u32::MAX, Relation::Blend); KNOWN];
        let mut out = Vec::with_capacity(nx * ny);
        for (i, p) in placed.iter().enumerate() {
            if z < p.lo[2] || z > p.hi[2] {
                continue;
            }
            for y in p.lo[1]..=p.hi[1] {
                for x in p.lo[0]..=p.hi[0] {
                    let (d, t) = p.cone.distance_along(at(x, y, z));
                    let s = &mut nearest[y * nx + x];
                    if d < s.1 {
                        *s = (i as u32, d, t);
                    }
                }
            }
        }
        out.extend(nearest.iter().map(|s| s.1));
        let mut walls = vec![f32::NEG_INFINITY; nx * ny];
        for (i, p) in placed.iter().enumerate() {
            if z < p.lo[2] || z > p.hi[2] {
                continue;
            }
            for y in p.lo[1]..=p.hi[1] {
                for x in p.lo[0]..=p.hi[0] {
                    let k = y * nx + x;
                    let (first, d1, t1) = nearest[k];
                    // No cone comes within `far` (and so none can change it), or it is this one.
                    if first == u32::MAX || first as usize == i {
                        continue;
                    }
                    let (d, t) = p.cone.distance_along(at(x, y, z));
                    let ahead = d - d1;
                    if ahead >= p.blend.max(wall) {
                        continue;
                    }
                    let q = &placed[first as usize].cone;
                    let (r1, r) = (q.radius_at(t1), p.cone.radius_at(t));
                    // The same two cones meet at many samples: their relation is looked up
                    // once and kept (a table by the nearest cone's index, large enough for the cones that
                    // crowd one sample on a long coiled chain).
                    let slot = &mut known[first as usize % KNOWN];
                    if slot.0 != first || slot.1 != i as u32 {
                        *slot = (first, i as u32, body.relation(first as usize, i));
                    }
                    let u = body.unrelated_as(slot.2, first as usize, t1, r1, i, t, r);
                    let s = &mut out[k];
                    if u < 1.0 {
                        *s = smin(*s, d, p.blend * (1.0 - u));
                    } else {
                        *s = s.min(d);
                    }
                    if u > 0.0 {
                        // Thin parts get a thinner wall, so that their middles stay inside.
                        let g = u * wall.min(r1 + r);
                        walls[k] = walls[k].max(g - ahead);
                    }
                }
            }
        }
        for (s, w) in out.iter_mut().zip(&walls) {
            *s = s.max(*w);
        }
        out
    };
    // The layers in order, made `LAYERS_AT_ONCE` at a time when there is enough work to share
    // (samples tested against cones; a figure of a few dozen joints has too little: waiting
    // for a busy core costs it more than the second core gives).
    let work: usize = placed
        .iter()
        .map(|p| (0..3).map(|i| p.hi[i] + 1 - p.lo[i]).product::<usize>())
        .sum();
    let at_once = if work >= PARALLEL_WORK {
        LAYERS_AT_ONCE
    } else {
        1
    };
    log::debug!(
        "mannequin: grid {nx}x{ny}x{nz} at {h}, {} cones, {work} samples tested, {at_once} layer(s) at once",
        placed.len()
    );
    let mut made = Vec::new().into_iter();
    let mut next_z = 0;
    let mut next_layer = || -> Vec<f32> {
        if made.len() == 0 {
            let count = at_once.min(nz - next_z);
            made = crate::anim::pieces::each(count, |k| layer(next_z + k)).into_iter();
            next_z += count;
        }
        made.next()
            .expect("no more layers are asked for than the grid has")
    };

    // Marching cubes, slab by slab. A vertex sits where the field crosses zero on a sample
    // edge; the maps give each crossed edge of the two layers (x and y edges) and between them
    // (z edges) its vertex, so that the cells around an edge share it.
    let mut mesh = Contour {
        positions: Vec::new(),
        triangles: Vec::new(),
    };
    let none = u32::MAX;
    let mut x_edges = [vec![none; (nx - 1) * ny], vec![none; (nx - 1) * ny]];
    let mut y_edges = [vec![none; nx * (ny - 1)], vec![none; nx * (ny - 1)]];
    let mut z_edges = vec![none; nx * ny];
    let mut s0 = next_layer();
    for z in 0..nz - 1 {
        let s1 = next_layer();
        z_edges.fill(none);
        for y in 0..ny - 1 {
            for x in 0..nx - 1 {
                let value = |i: usize| {
                    let s = if i & 4 == 0 { &s0 } else { &s1 };
                    s[(y + ((i >> 1) & 1)) * nx + x + (i & 1)]
                };
                let v: [f32; 8] = std::array::from_fn(value);
                let inside = v.iter().filter(|&&d| d < 0.0).count();
                if inside == 0 || inside == 8 {
                    continue;
                }
                // The vertex on the cell's edge `e` (an index into EDGES), made on first use.
                let mut vertex = |e: usize, positions: &mut Vec<Vec3>| {
                    let (i, j) = EDGES[e];
                    let (dx, dy, dz) = (i & 1, (i >> 1) & 1, (i >> 2) & 1);
                    let (cx, cy) = (x + dx, y + dy);
                    let slot = match j - i {
                        1 => &mut x_edges[dz][cy * (nx - 1) + cx],
                        2 => &mut y_edges[dz][cy * nx + cx],
                        _ => &mut z_edges[cy * nx + cx],
                    };
                    if *slot == none {
                        // Kept off the samples themselves, so that no two vertices coincide.
                        let t = (v[i] / (v[i] - v[j])).clamp(0.01, 0.99);
                        let local = CORNER[i] + (CORNER[j] - CORNER[i]) * t;
                        *slot = positions.len() as u32;
                        positions.push(at(x, y, z) + local * h);
                    }
                    *slot
                };
                mesh.cell(&v, &mut vertex);
            }
        }
        s0 = s1;
        x_edges.swap(0, 1);
        y_edges.swap(0, 1);
        x_edges[1].fill(none);
        y_edges[1].fill(none);
    }
    let Contour {
        mut positions,
        triangles,
    } = mesh;
    if !full {
        positions.clear();
    }
    Mesh {
        positions,
        triangles,
        groups: Vec::new(),
        triangle_group: Vec::new(),
    }
}

/// The surface being made: vertices and triangles.
struct Contour {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
}

impl Contour {
    /// The surface in one cell whose corner values `v` disagree in sign, as closed polygons
    /// through the crossed edges (`vertex(e)`: the vertex on edge `e`).
    ///
    /// Each face of the cell is walked counter-clockwise seen from outside the cell; every run
    /// of inside corners gives one directed piece of boundary, from the edge where the run
    /// starts to the edge where it ends. Two choices make the surface a true 2-manifold:
    /// - a face with two inside corners diagonally opposite (the classic ambiguous face) is
    ///   always read as one run: the inside corners joined across the face, so that a part as
    ///   thin as the grid stays in one piece (read apart, fingertips came off as crumbs). The
    ///   rule looks at that face only, so the two cells that share it read it the same way and
    ///   meet along the same pieces (surface nets, with one vertex per cell whatever the cell
    ///   holds, gives edges in four triangles there);
    /// - the neighbour walks the shared face the other way round, so it gets each piece
    ///   reversed: the polygons on both sides are wound the same way (counter-clockwise seen
    ///   from outside the body).
    ///
    /// Every crossed edge starts one piece and ends one, so the pieces chain into loops, one per
    /// sheet of surface in the cell. A loop of three is a triangle; a loop of four is split
    /// along its shorter diagonal unless that diagonal joins two edges of one face (where the
    /// neighbour might use the same diagonal); anything else is a fan around its middle. So each
    /// edge of the mesh is either a piece of a face (in one polygon on each side) or inside one
    /// polygon: in exactly two triangles.
    fn cell(&mut self, v: &[f32; 8], vertex: &mut impl FnMut(usize, &mut Vec<Vec3>) -> u32) {
        let inside = |c: usize| v[c] < 0.0;
        // next[e]: the crossed edge the boundary goes to from edge e.
        let mut next = [u8::MAX; 12];
        for face in &FACES {
            for k in 0..4 {
                let (prev, here) = (face[(k + 3) % 4], face[k]);
                if inside(prev) || !inside(here) {
                    continue;
                }
                // A run of inside corners starts at `here`; find where it ends. Two inside
                // corners diagonally opposite are one run, joined across the face.
                let mut end = k;
                if inside(face[(k + 2) % 4]) && !inside(face[(k + 1) % 4]) {
                    end = (k + 2) % 4;
                } else {
                    while inside(face[(end + 1) % 4]) {
                        end = (end + 1) % 4;
                    }
                }
                let from = edge_between(prev, here);
                let to = edge_between(face[end], face[(end + 1) % 4]);
                next[from] = to as u8;
            }
        }
        let mut done = [false; 12];
        for start in 0..12 {
            if next[start] == u8::MAX || done[start] {
                continue;
            }
            let mut ring: [usize; 12] = [0; 12];
            let mut len = 0;
            let mut e = start;
            while !done[e] {
                done[e] = true;
                ring[len] = e;
                len += 1;
                e = next[e] as usize;
            }
            self.polygon(&ring[..len], vertex);
        }
    }

    /// One loop of crossed edges, counter-clockwise seen from outside; see [`Contour::cell`].
    fn polygon(&mut self, ring: &[usize], vertex: &mut impl FnMut(usize, &mut Vec<Vec3>) -> u32) {
        let ids: Vec<u32> = ring
            .iter()
            .map(|&e| vertex(e, &mut self.positions))
            .collect();
        let p = |k: usize| self.positions[ids[k] as usize];
        match ids.len() {
            3 => self.triangles.push([ids[0], ids[1], ids[2]]),
            4 => {
                let short_02 = (p(0) - p(2)).length_squared() <= (p(1) - p(3)).length_squared();
                let ok_02 = !share_face(ring[0], ring[2]);
                let ok_13 = !share_face(ring[1], ring[3]);
                if ok_02 && (short_02 || !ok_13) {
                    self.triangles.push([ids[0], ids[1], ids[2]]);
                    self.triangles.push([ids[0], ids[2], ids[3]]);
                } else if ok_13 {
                    self.triangles.push([ids[1], ids[2], ids[3]]);
                    self.triangles.push([ids[1], ids[3], ids[0]]);
                } else {
                    self.fan(&ids);
                }
            }
            _ => self.fan(&ids),
        }
    }

    /// A loop as a fan of triangles around a new vertex at its middle.
    fn fan(&mut self, ids: &[u32]) {
        let middle = ids
            .iter()
            .map(|&i| self.positions[i as usize])
            .sum::<Vec3>()
            / ids.len() as f32;
        let c = self.positions.len() as u32;
        self.positions.push(middle);
        for k in 0..ids.len() {
            self.triangles.push([c, ids[k], ids[(k + 1) % ids.len()]]);
        }
    }
}

/// The faces of a unit cell: corners counter-clockwise seen from outside the cell.
const FACES: [[usize; 4]; 6] = [
    [0, 4, 6, 2], // x = 0
    [1, 3, 7, 5], // x = 1
    [0, 1, 5, 4], // y = 0
    [2, 6, 7, 3], // y = 1
    [0, 2, 3, 1], // z = 0
    [4, 5, 7, 6], // z = 1
];

/// The index in [`EDGES`] of the edge between corners `a` and `b`.
fn edge_between(a: usize, b: usize) -> usize {
    let key = (a.min(b), a.max(b));
    EDGES
        .iter()
        .position(|&e| e == key)
        .expect("FACES walks along cell edges")
}

/// Whether edges `e` and `f` of a cell lie on one face.
fn share_face(e: usize, f: usize) -> bool {
    let on = |face: &[usize; 4], e: usize| face.contains(&EDGES[e].0) && face.contains(&EDGES[e].1);
    FACES.iter().any(|face| on(face, e) && on(face, f))
}

/// Corner `i` of a unit cell: bit 0 = x, bit 1 = y, bit 2 = z.
const CORNER: [Vec3; 8] = [
    Vec3::new(0.0, 0.0, 0.0),
    Vec3::new(1.0, 0.0, 0.0),
    Vec3::new(0.0, 1.0, 0.0),
    Vec3::new(1.0, 1.0, 0.0),
    Vec3::new(0.0, 0.0, 1.0),
    Vec3::new(1.0, 0.0, 1.0),
    Vec3::new(0.0, 1.0, 1.0),
    Vec3::new(1.0, 1.0, 1.0),
];

/// The 12 edges of a cell, as corner pairs.
const EDGES: [(usize, usize); 12] = [
    (0, 1),
    (2, 3),
    (4, 5),
    (6, 7),
    (0, 2),
    (1, 3),
    (4, 6),
    (5, 7),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];

/// The cones by region of space, so that "which cones are near this point" tests a few cones,
/// not all of them (a 10,000-joint chain has 10,000). Every cone whose surface is within
/// `margin` of a point is among [`ConeIndex::near`]'s answer for it.
struct ConeIndex {
    cell: f32,
    margin: f32,
    widest: f32,
    buckets: std::collections::HashMap<[i32; 3], Vec<u32>>,
}

impl ConeIndex {
    fn new(cones: &[Cone], margin: f32) -> ConeIndex {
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
    fn near(&self, p: Vec3) -> &[u32] {
        self.buckets.get(&self.key(p)).map_or(&[], |v| v.as_slice())
    }

    /// The cone whose surface is nearest `p` (least signed distance), and that distance.
    fn nearest(&self, cones: &[Cone], p: Vec3) -> (usize, f32) {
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
/// radius further ([`cone_area`]'s cones have at most `max_radius`).
fn near_margin(cones: &[Cone], h: f32) -> f32 {
    let widest = cones.iter().map(Cone::max_radius).fold(0.0, f32::max);
    2.0 * widest + (WALL + 2.0) * h
}

/// Each vertex to the joint of the cone whose surface is nearest, each triangle to the joint of
/// most of its corners (the first corner's on a three-way tie); triangles sorted by joint so
/// that the OBJ has one `g` block per joint.
fn assign_groups(skeleton: &Skeleton, cones: &[Cone], index: &ConeIndex, mesh: &mut Mesh) {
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

#[cfg(test)]
mod tests {
    use super::Tree;

    /// The prism mannequin: every prism closed and wound outwards, every vertex in the group of
    /// its cone's joint with weight 1 on it, the triangle budget about kept.
    #[test]
    fn prisms_are_closed_outward_and_grouped_by_their_joints() {
        use glam::Vec3;
        let bvh = crate::anim::bvh::parse(crate::anim::demo::walk_bvh(1).as_bytes(), "walk.bvh")
            .expect("the demo walk parses");
        let sk = bvh.skeleton;
        let (mesh, weights) =
            super::build_prisms_in_pose(&sk, &sk.rest_world(), glam::Mat4::IDENTITY, 1_000);
        assert_eq!(weights.len(), mesh.positions.len());
        assert!(
            (500..=2_000).contains(&mesh.triangles.len()),
            "{}",
            mesh.triangles.len()
        );
        // Closed: every directed edge a→b meets a b→a.
        let mut edges = std::collections::HashMap::new();
        for t in &mesh.triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *edges.entry((a, b)).or_insert(0i32) += 1;
                *edges.entry((b, a)).or_insert(0i32) -= 1;
            }
        }
        assert!(edges.values().all(|&n| n == 0), "an open or flipped prism");
        // Outward: every prism is convex, so each face's normal points away from the centre
        // of the prism it belongs to (its connected piece of the mesh).
        let mut root: Vec<usize> = (0..mesh.positions.len()).collect();
        fn find(root: &mut [usize], v: usize) -> usize {
            let mut v = v;
            while root[v] != v {
                root[v] = root[root[v]];
                v = root[v];
            }
            v
        }
        for t in &mesh.triangles {
            for e in [t[1], t[2]] {
                let (x, y) = (find(&mut root, t[0] as usize), find(&mut root, e as usize));
                root[x] = y;
            }
        }
        let mut sum = std::collections::HashMap::<usize, (Vec3, f32)>::new();
        for (v, p) in mesh.positions.iter().enumerate() {
            let e = sum.entry(find(&mut root, v)).or_insert((Vec3::ZERO, 0.0));
            e.0 += *p;
            e.1 += 1.0;
        }
        let mut faces = 0;
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|v| mesh.positions[v as usize]);
            let n = (b - a).cross(c - a);
            if n.length() < 1e-6 * (b - a).length().max(1e-6) {
                continue; // a zero-area face (a zero radius)
            }
            let (s, count) = sum[&find(&mut root, t[0] as usize)];
            let centre = s / count;
            assert!(
                n.dot((a + b + c) / 3.0 - centre) > 0.0,
                "a face turned inwards"
            );
            faces += 1;
        }
        assert!(faces > mesh.triangles.len() / 2);
        for (v, w) in weights.iter().enumerate() {
            assert_eq!(w.weights[0], 1.0);
            let group = mesh
                .triangles
                .iter()
                .position(|t| t.contains(&(v as u32)))
                .map(|t| mesh.triangle_group[t]);
            if let Some(g) = group {
                assert_eq!(
                    mesh.groups[g as usize],
                    sk.joints[w.joints[0] as usize].name
                );
            }
        }
    }

    /// The common ancestor by the plain walk: up from `i`, the first joint that `j`'s walk
    /// up meets.
    fn common_by_walking(parent: &[Option<usize>], i: usize, j: usize) -> Option<usize> {
        let mut up_from_i = vec![false; parent.len()];
        let mut k = Some(i);
        while let Some(a) = k {
            up_from_i[a] = true;
            k = parent[a];
        }
        let mut k = Some(j);
        while let Some(a) = k {
            if up_from_i[a] {
                return Some(a);
            }
            k = parent[a];
        }
        None
    }

    /// Two trees of branches and chains (parents before children, as in a skeleton): every
    /// pair's common ancestor and distance along the bones agree with the plain walk, through
    /// both the depth-first shortcut (one joint above the other) and binary lifting.
    #[test]
    fn the_tree_finds_the_common_ancestor_of_every_pair() {
        let mut parent = vec![None];
        let mut seed = 7u32;
        for c in 1..300 {
            seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12_345);
            parent.push(match c {
                150 => None,
                _ if seed % 4 == 0 => Some((seed as usize >> 8) % c),
                _ => Some(c - 1),
            });
        }
        let tree = Tree::new(&parent, |c| 1.0 + (c % 3) as f32);
        for i in 0..parent.len() {
            for j in 0..parent.len() {
                let want = common_by_walking(&parent, i, j);
                assert_eq!(tree.common(i, j), want, "{i} {j}");
                if let Some(a) = want {
                    let (_, hops) = tree.between(i, j).expect("one tree");
                    assert_eq!(hops, tree.depth[i] + tree.depth[j] - 2 * tree.depth[a]);
                }
            }
        }
    }

    /// The grid's backstop: a spacing that is not a positive number makes no grid at all (a
    /// spacing of zero once meant a grid of `usize::MAX` samples), at once.
    #[test]
    fn a_spacing_that_is_not_a_positive_number_makes_no_grid() {
        let bvh = crate::anim::bvh::parse(crate::anim::demo::walk_bvh(1).as_bytes(), "walk.bvh")
            .expect("the demo walk parses");
        let sk = bvh.skeleton;
        let body = super::body(&sk, &sk.rest_world(), glam::Mat4::IDENTITY);
        let start = std::time::Instant::now();
        for h in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            let mesh = super::contour(&body, h, true);
            assert!(mesh.triangles.is_empty(), "{h}");
            assert!(mesh.positions.iter().all(|p| p.is_finite()), "{h}");
        }
        assert!(start.elapsed().as_secs() < 30, "{:?}", start.elapsed());
    }
}
