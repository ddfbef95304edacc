//! The box a skinned mesh fills at any pose, without skinning every vertex: two answers to
//! two questions.
//!
//! - **Does anything of the figure lie outside this box?** ([`SkinBounds`]) Culling must never
//!   drop a figure that shows, so its box must *contain* every skinned vertex. Per joint, the
//!   box, capsule and 26-direction polytope (in that joint's space) of every vertex it moves,
//!   computed once at bind time; for the blended modes also, per combination of influences,
//!   pieces of vertices with alike weights and the simplex of weights that holds theirs. Per
//!   frame J shape transforms and a few affine images per piece (most pieces passed over: they
//!   lie inside already) give the posed figure's box in the mode being drawn, the four- and
//!   the eight-influence skinning both. It is larger than the exact box (a polytope turned
//!   inside a box), by 0–14 % rigid and 0–4 % blended on the shared clips
//!   (tests/skinned_bounds.rs measures it).
//!   vkskin frames its cameras by it too (`Rig::figure_box`): a camera framed by a box from
//!   inside can cut a hand off.
//! - **How big is the figure itself?** ([`SupportPoints`], `Rig::box_at`) For each joint, the
//!   handful of its joint-space vertices that lie furthest along 26 directions (the box's
//!   faces, edges and corners). A rigid motion of a joint moves its vertices together, so the
//!   box of those few points, moved by the joint's matrix, is the box of all of them to within a
//!   small margin *from inside*, exact along the principal directions: the figure's own size
//!   (the crowd's height for its tolerances), never a box to cull or frame by.

use std::collections::HashMap;

use glam::{Mat4, Vec3, Vec4};

use super::blend::{BlendMode, BlendVertex, UNORM16_ONE};
use super::blend8::Influences8;
use super::dualquat::DualQuat;
use super::{SkinVertex, VertexWeights};

/// Per joint, its extreme joint-space vertices: the figure's own box from inside (never larger
/// than the rigid mesh's box; [`SkinBounds`] is the box that holds it).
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

/// A box in one joint's space (or, for an influence set, in bind space), as its two corners.
#[derive(Clone, Copy, Debug, PartialEq)]
struct LocalBox {
    min: Vec3,
    max: Vec3,
}

impl LocalBox {
    const EMPTY: LocalBox = LocalBox {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    fn add(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    fn is_empty(&self) -> bool {
        self.min.x > self.max.x
    }

    /// The exact axis-aligned box of this box moved by the affine `m` (Arvo, "Transforming
    /// axis-aligned bounding boxes", Graphics Gems 1990): the centre moves as a point, and the
    /// half-extent along world axis `i` is `Σₖ |m[i][k]| · half[k]`, the most that the eight
    /// corners `centre ± half` reach along it. One matrix–vector product and one with `|M|`:
    /// cheaper than the eight corners, and the same box.
    fn moved(&self, m: &Mat4) -> (Vec3, Vec3) {
        let centre = (self.min + self.max) * 0.5;
        let half = (self.max - self.min) * 0.5;
        let c = m.transform_point3(centre);
        let a = glam::Mat3::from_mat4(*m);
        let h = glam::Mat3::from_cols(a.x_axis.abs(), a.y_axis.abs(), a.z_axis.abs()) * half;
        (c - h, c + h)
    }
}

/// What holds one joint's vertices, in its space: their box, and a capsule (a segment along
/// their principal axis, and the largest distance from it). Both contain every vertex, so their
/// intersection does; posed, the most either reaches along a world axis bounds the vertices
/// there, and the lesser of the two is the tighter bound. Why both: a limb is a tube, and the
/// box of a turned box grows by its corners (a quarter turn of the tube about a diagonal makes
/// it √2 wider), while the capsule turns with the limb at its own width; the box is the
/// tighter of the two at the ends of the limb and for squat parts (the pelvis, the head).
#[derive(Clone, Debug, PartialEq)]
struct JointShape {
    bounds: LocalBox,
    /// The points' support along the 26 directions of a 3×3×3 grid (`Dop::new`): a box with
    /// its edges and corners cut off, which turns far better than the box.
    dop: Dop,
    /// The capsule's segment ends and radius.
    a: Vec3,
    b: Vec3,
    radius: f32,
}

impl JointShape {
    fn new(points: &[Vec3]) -> JointShape {
        let mut bounds = LocalBox::EMPTY;
        points.iter().for_each(|&p| bounds.add(p));
        let dop = Dop::new(points);
        if points.is_empty() {
            return JointShape {
                bounds,
                dop,
                a: Vec3::ZERO,
                b: Vec3::ZERO,
                radius: 0.0,
            };
        }
        // The principal axis: power iteration on the covariance (a few steps are enough: any
        // axis gives a capsule that holds the points, a good one a thin capsule).
        let n = points.len() as f64;
        let mean = points.iter().map(|p| p.as_dvec3()).sum::<glam::DVec3>() / n;
        let mut cov = glam::DMat3::ZERO;
        for p in points {
            let d = p.as_dvec3() - mean;
            cov += glam::DMat3::from_cols(d * d.x, d * d.y, d * d.z);
        }
        let mut axis = glam::DVec3::new(1.0, 0.7, 0.3).normalize();
        for _ in 0..32 {
            let next = cov * axis;
            if next.length_squared() < 1e-300 {
                break;
            }
            axis = next.normalize();
        }
        let (mut t0, mut t1, mut r2) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        for p in points {
            let d = p.as_dvec3() - mean;
            let t = d.dot(axis);
            t0 = t0.min(t);
            t1 = t1.max(t);
            r2 = r2.max((d - axis * t).length_squared());
        }
        // Every point projects inside the segment and lies within the radius of the axis: so
        // within the radius of the segment. A hair more for the rounding to f32.
        let a = (mean + axis * t0).as_vec3();
        let b = (mean + axis * t1).as_vec3();
        let scale = a.abs().max(b.abs()).max_element();
        JointShape {
            bounds,
            dop,
            a,
            b,
            radius: (r2.sqrt() as f32) * (1.0 + 1e-5) + 1e-6 * scale,
        }
    }

    /// The world box of the posed shape: per world axis, the lesser reach of the turned box and
    /// of the capsule. For any affine `m = (M, t)`: a ball of radius `r` posed by `m` reaches
    /// along world axis `e` at most `r · |Mᵀ e|` from its centre (the largest `e · M u` over
    /// `|u| ≤ r`), the length of `M`'s row `e`; for a rigid motion or a uniform scale of one,
    /// as every palette is, each row's length is the scale. A shear stays bounded too.
    fn moved(&self, m: &Mat4) -> (Vec3, Vec3) {
        let (blo, bhi) = self.bounds.moved(m);
        let (a, b) = (m.transform_point3(self.a), m.transform_point3(self.b));
        let s = glam::Mat3::from_mat4(*m);
        let rows = Vec3::new(s.row(0).length(), s.row(1).length(), s.row(2).length());
        let r = rows * self.radius;
        let (dlo, dhi) = self.dop.moved(m);
        (
            blo.max(a.min(b) - r).max(dlo),
            bhi.min(a.max(b) + r).min(dhi),
        )
    }
}

/// A 26-sided "discrete oriented polytope" in a joint's space: for each direction `d` of the
/// 3×3×3 grid but its centre (the box's 6 faces, 12 edges and 8 corners, *not* normalised), the
/// support `h(d) = max over the points of d · p`. It is a box with its edges and corners
/// bevelled, and it is what makes a turned joint's box tight.
///
/// **Why it bounds a turned joint.** Posed by an affine `m = (M, t)`, a point's world coordinate
/// along axis `e` is `e · (M p + t) = (Mᵀ e) · p + e · t`, so the most any point reaches along
/// `e` is `h(u) + e · t` with `u = Mᵀ e`: the support at a direction that is generally not on
/// the grid. A support function is *sublinear* (`h(a + b) ≤ h(a) + h(b)`, `h(λa) = λ h(a)` for
/// `λ ≥ 0`), so any way of writing `u` as a non-negative sum of grid directions bounds `h(u)`
/// from above. With `|u|` sorted `a ≥ b ≥ c` along axes `i, j, k` (signs `s`):
/// `u = (a − b)·sᵢeᵢ + (b − c)·(sᵢeᵢ + sⱼeⱼ) + c·(sᵢeᵢ + sⱼeⱼ + sₖeₖ)`: a face, an edge and a
/// corner direction. Arvo's box rule is the same sum over faces alone, `a·h(sᵢeᵢ) + …`, and
/// sublinearity makes this one never larger; where a joint turned by 45° brings an edge
/// direction onto a world axis, it is exact where the box is √2 too wide.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Dop {
    /// `h(d)` at index `(dx + 1)·9 + (dy + 1)·3 + (dz + 1)`; the centre (13, d = 0) is never
    /// read. −∞ for a joint without points.
    support: [f32; 27],
}

impl Dop {
    const EMPTY: Dop = Dop {
        support: [f32::NEG_INFINITY; 27],
    };

    fn new(points: &[Vec3]) -> Dop {
        let mut dop = Dop::EMPTY;
        points.iter().for_each(|&p| dop.add(p));
        dop
    }

    fn add(&mut self, p: Vec3) {
        for (i, h) in self.support.iter_mut().enumerate() {
            *h = h.max(Self::direction(i).dot(p));
        }
    }

    /// The grid direction at index `i` (0..27).
    fn direction(i: usize) -> Vec3 {
        let c = |k: usize| (k % 3) as f32 - 1.0;
        Vec3::new(c(i / 9), c(i / 3), c(i))
    }

    fn h(&self, d: [i32; 3]) -> f32 {
        self.support[((d[0] + 1) * 9 + (d[1] + 1) * 3 + (d[2] + 1)) as usize]
    }

    /// An upper bound of the points' support at any direction `u` (see the type's docs).
    fn reach(&self, u: Vec3) -> f32 {
        let a = u.abs().to_array();
        let sign = |x: f32| if x < 0.0 { -1 } else { 1 };
        let s = [sign(u.x), sign(u.y), sign(u.z)];
        // The axes by |u|, largest first (three comparisons; ties in either order).
        let [i, j, k] = if a[0] >= a[1] {
            if a[1] >= a[2] {
                [0, 1, 2]
            } else if a[0] >= a[2] {
                [0, 2, 1]
            } else {
                [2, 0, 1]
            }
        } else if a[0] >= a[2] {
            [1, 0, 2]
        } else if a[1] >= a[2] {
            [1, 2, 0]
        } else {
            [2, 1, 0]
        };
        let mut face = [0i32; 3];
        face[i] = s[i];
        let mut edge = face;
        edge[j] = s[j];
        let mut corner = edge;
        corner[k] = s[k];
        (a[i] - a[j]) * self.h(face) + (a[j] - a[k]) * self.h(edge) + a[k] * self.h(corner)
    }

    /// The world box of the polytope posed by `m` (any affine map: `u = Mᵀ e` takes a scale
    /// too), or the empty box for a joint without points.
    fn moved(&self, m: &Mat4) -> (Vec3, Vec3) {
        if self.support[0] == f32::NEG_INFINITY {
            return (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        }
        let rows = glam::Mat3::from_mat4(*m).transpose();
        let t = m.w_axis.truncate();
        let (mut lo, mut hi) = (Vec3::ZERO, Vec3::ZERO);
        for (axis, u) in [rows.x_axis, rows.y_axis, rows.z_axis]
            .into_iter()
            .enumerate()
        {
            hi[axis] = self.reach(u) + t[axis];
            lo[axis] = -self.reach(-u) + t[axis];
        }
        (lo, hi)
    }
}

/// The most influences a vertex has on any path: four on the vertex path, eight on the compute
/// path ([`super::blend8`]).
const MAX_INFLUENCES: usize = 8;

/// The vertices of one combination of influences (the same joints with a weight above 0, the
/// strongest first): what the blended modes' bounds need besides the joints' boxes.
#[derive(Clone, Debug, PartialEq)]
struct InfluenceSet {
    /// The joints, strongest first (`n` of them; the rest repeat the strongest).
    joints: [u32; MAX_INFLUENCES],
    n: usize,
    /// The box of these vertices in bind space, and the sphere around its centre holding them.
    bind: LocalBox,
    /// The same vertices' 26-direction polytope in bind space (posed like the box, tighter).
    bind_dop: Dop,
    radius: f32,
    /// The smallest strongest weight among them (as the shader reads it).
    strongest: f32,
    /// Per slot, the largest weight among them (as the shader reads it).
    most: [f32; MAX_INFLUENCES],
    /// The same vertices split by their weights into pieces, each with the simplex of weights
    /// that holds its vertices' (see [`Piece`]): the tight bound; the margins above are the
    /// fallback for the rare pose it cannot bound.
    pieces: Vec<Piece>,
}

/// Some vertices of an influence set whose weights are alike: their box and polytope in bind
/// space, and a few *corner* weight vectors whose convex hull (a simplex) holds every one of
/// their weight vectors (normalised to sum to 1).
///
/// **The corners.** With `lₖ` the least weight of slot `k ≥ 1` over the piece and `d` the most
/// that `Σₖ≥₁ (wₖ − lₖ)` reaches, every weight vector is `w = c₀ + Σₖ λₖ (cₖ − c₀)` with
/// `c₀ = (1 − Σ lₖ, l₁, l₂, …)`, `cₖ = c₀ + d (eₖ − e₀)` and `λₖ = (wₖ − lₖ)/d ≥ 0`,
/// `Σ λₖ ≤ 1`: a convex combination of the corners. A slot whose weight does not vary needs no
/// corner (its `λₖ` is 0), so a piece whose vertices all have the same weights has one.
#[derive(Clone, Debug, PartialEq)]
struct Piece {
    bind: LocalBox,
    dop: Dop,
    /// The corners, each a weight per slot of the set (summing to 1).
    corners: Vec<[f32; MAX_INFLUENCES]>,
}

/// How an influence set is cut into [`Piece`]s at bind time: halves at the median of the weight
/// that varies most, while that weight spans more than [`PIECE_SPREAD`], each half keeps at
/// least [`PIECE_MIN`] vertices, and at most [`PIECE_DEPTH`] times (so at most 8 pieces).
/// Vertices with alike weights lie side by side (a band around the limb), so a piece is small
/// in space too, and its corners are close in rotation.
const PIECE_MIN: usize = 12;
const PIECE_DEPTH: usize = 3;
const PIECE_SPREAD: f64 = 0.04;

/// The dual quaternion bound of a piece cuts its simplex of corners in two at the edge whose
/// corners' rotations are farthest apart while their cosine ([`Piece`]'s `G` normalised) is
/// below [`SPLIT_COS`], at most [`DQ_DEPTH`] times; a simplex whose corners stay below
/// [`MIN_COS`] falls back to the set's margins.
const SPLIT_COS: f32 = 0.99;
const DQ_DEPTH: usize = 4;
const MIN_COS: f32 = 0.05;

impl Piece {
    /// The piece of `members` (bind-space positions and weights normalised to sum to 1) of a set
    /// of `n` influences.
    fn new(members: &[(Vec3, [f64; MAX_INFLUENCES])], n: usize) -> Piece {
        let mut bind = LocalBox::EMPTY;
        let mut dop = Dop::EMPTY;
        for (p, _) in members {
            bind.add(*p);
            dop.add(*p);
        }
        let mut lo = [f64::INFINITY; MAX_INFLUENCES];
        let mut hi = [f64::NEG_INFINITY; MAX_INFLUENCES];
        for (_, w) in members {
            for k in 1..n {
                lo[k] = lo[k].min(w[k]);
                hi[k] = hi[k].max(w[k]);
            }
        }
        let varying: Vec<usize> = (1..n).filter(|&k| hi[k] > lo[k]).collect();
        let d = members
            .iter()
            .map(|(_, w)| varying.iter().map(|&k| w[k] - lo[k]).sum::<f64>())
            .fold(0.0f64, f64::max);
        let mut c0 = [0.0f64; MAX_INFLUENCES];
        c0[1..n].copy_from_slice(&lo[1..n]);
        c0[0] = 1.0 - lo[1..n].iter().sum::<f64>();
        let to_f32 = |c: [f64; MAX_INFLUENCES]| c.map(|x| x as f32);
        let mut corners = vec![to_f32(c0)];
        if d > 0.0 {
            for &k in &varying {
                let mut c = c0;
                c[k] += d;
                c[0] -= d;
                corners.push(to_f32(c));
            }
        }
        Piece { bind, dop, corners }
    }

    /// Adds to the box `acc` this piece's vertices posed by the affine `m`: the tighter of their
    /// turned box and polytope. When the turned box (cheap: Arvo's rule) already lies inside
    /// `acc`, the polytope cannot widen it and is not computed: the result is the same.
    fn add_moved(&self, m: &Mat4, acc: &mut (Vec3, Vec3)) {
        add_moved(&self.bind, &self.dop, m, acc);
    }
}

impl Piece {
    /// Adds to `acc` the dual quaternion bound of this piece's vertices over the simplex of
    /// `corners` (each corner's blended rotation and dual part, not unit): the union of the
    /// pairs' affine images, after cutting the simplex at its widest edge while some pair's
    /// cosine is below [`SPLIT_COS`] (see [`SkinBounds::world_box`]). `false` when some pair
    /// stays below [`MIN_COS`]: then the caller bounds the set otherwise (what was added to
    /// `acc` stays valid, merely not enough).
    fn add_dualquat(&self, corners: &[(Vec4, Vec4)], depth: usize, acc: &mut (Vec3, Vec3)) -> bool {
        let m = corners.len();
        let (mut worst, mut edge) = (1.0f32, (0, 0));
        for a in 0..m {
            for b in a + 1..m {
                let (qa, qb) = (corners[a].0, corners[b].0);
                let cos = qa.dot(qb) / (qa.length() * qb.length());
                // NaN (a corner of no length) is the worst of all.
                if not_at_least(cos, worst) {
                    worst = cos;
                    edge = (a, b);
                }
            }
        }
        if not_at_least(worst, SPLIT_COS) && depth < DQ_DEPTH {
            // The mid corner of the edge is the blend at the mid weights: the two halves of
            // the simplex hold every weight vector the whole does.
            let (a, b) = edge;
            let mid = (
                (corners[a].0 + corners[b].0) * 0.5,
                (corners[a].1 + corners[b].1) * 0.5,
            );
            let mut half = [(Vec4::ZERO, Vec4::ZERO); MAX_INFLUENCES];
            half[..m].copy_from_slice(corners);
            half[a] = mid;
            let first = self.add_dualquat(&half[..m], depth + 1, acc);
            half[a] = corners[a];
            half[b] = mid;
            return first && self.add_dualquat(&half[..m], depth + 1, acc);
        }
        if not_above(worst, MIN_COS)
            || corners
                .iter()
                .any(|c| not_above(c.0.length_squared(), 1e-12))
        {
            return false;
        }
        for a in 0..m {
            for b in a..m {
                self.add_moved(&pair_map(corners[a], corners[b]), acc);
            }
        }
        true
    }
}

/// See [`Piece::add_moved`].
fn add_moved(bind: &LocalBox, dop: &Dop, m: &Mat4, acc: &mut (Vec3, Vec3)) {
    let (a, b) = bind.moved(m);
    if a.cmpge(acc.0).all() && b.cmple(acc.1).all() {
        return;
    }
    let (c, d) = dop.moved(m);
    acc.0 = acc.0.min(a.max(c));
    acc.1 = acc.1.max(b.min(d));
}

/// Cuts `members` (one influence set's, `n` influences) into [`Piece`]s (see [`PIECE_MIN`]).
fn split(
    members: &mut [(Vec3, [f64; MAX_INFLUENCES])],
    n: usize,
    depth: usize,
    out: &mut Vec<Piece>,
) {
    let mut widest = (0.0f64, 1usize);
    for k in 1..n {
        let (lo, hi) = members
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, w)| {
                (a.min(w[k]), b.max(w[k]))
            });
        if hi - lo > widest.0 {
            widest = (hi - lo, k);
        }
    }
    if depth < PIECE_DEPTH && members.len() >= 2 * PIECE_MIN && widest.0 > PIECE_SPREAD {
        let k = widest.1;
        members.sort_by(|a, b| a.1[k].total_cmp(&b.1[k]));
        let (a, b) = members.split_at_mut(members.len() / 2);
        split(a, n, depth + 1, out);
        split(b, n, depth + 1, out);
    } else {
        out.push(Piece::new(members, n));
    }
}

/// The Hamilton product of two quaternions (x, y, z, w), of any length.
fn qmul(a: Vec4, b: Vec4) -> Vec4 {
    let (u, v) = (a.truncate(), b.truncate());
    (a.w * v + b.w * u + u.cross(v)).extend(a.w * b.w - u.dot(v))
}

/// The conjugate of a quaternion.
fn conj(a: Vec4) -> Vec4 {
    Vec4::new(-a.x, -a.y, -a.z, a.w)
}

/// The affine map `v ↦ A_kl(v) / G_kl` of two blended dual quaternions `(Qₖ, Dₖ)`, `(Qₗ, Dₗ)`
/// (not unit): `A_kl(v) = vec(Qₖ v Qₗ*) + vec(Dₖ Qₗ* + Dₗ Qₖ*)`, `G_kl = Qₖ · Qₗ` (see
/// [`SkinBounds::world_box`]). For `k = l` and a unit `Qₖ` it is the rigid motion itself.
///
/// The linear part written out (with `Qₖ = (a, s)`, `Qₗ = (b, t)`, vector and scalar parts):
/// `vec(Qₖ v Qₗ*) = b (a·v) + a (b·v) + (st − a·b) v + (t a + s b) × v`, which for `Qₖ = Qₗ`
/// unit is the rotation matrix `2aaᵀ + (s² − |a|²) I + 2s [a]×`.
fn pair_map(k: (Vec4, Vec4), l: (Vec4, Vec4)) -> Mat4 {
    let g = k.0.dot(l.0);
    let (a, s) = (k.0.truncate(), k.0.w);
    let (b, t) = (l.0.truncate(), l.0.w);
    let diagonal = s * t - a.dot(b);
    let turn = a * t + b * s;
    let col =
        |e: Vec3| ((b * a.dot(e) + a * b.dot(e) + e * diagonal + turn.cross(e)) / g).extend(0.0);
    let shift = (qmul(k.1, conj(l.0)) + qmul(l.1, conj(k.0))).truncate() / g;
    Mat4::from_cols(col(Vec3::X), col(Vec3::Y), col(Vec3::Z), shift.extend(1.0))
}

/// How much larger than the largest coordinate the boxes are made, for rounding: the box is
/// computed by other products, in another order, than the skinning it holds (`world × (joint ×
/// p)` against `(world × joint) × p`; a dual quaternion's rotation against its matrix), which
/// differ by a few units in the last place of the coordinates (1e-7 of them); 1e-5 of the
/// largest coordinate is a hundred times that.
const ROUNDING: f32 = 1e-5;

/// One way a vertex is skinned: its joints and the weights the shader reads (the `unorm16`
/// codes / 65535), strongest first; unused slots repeat the strongest joint with weight 0.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Influences {
    joints: [u32; MAX_INFLUENCES],
    weights: [f32; MAX_INFLUENCES],
    /// How many leading slots the vertex's influence set takes even where their weight is 0
    /// (see [`Influences::in_order_of`]).
    slots: usize,
}

impl Influences {
    /// The vertex path's four, as [`BlendVertex::new`] codes them.
    fn four(p: Vec3, w: &VertexWeights) -> Influences {
        let mut out = Influences {
            joints: [w.joints[0]; MAX_INFLUENCES],
            weights: [0.0; MAX_INFLUENCES],
            slots: 0,
        };
        out.joints[..4].copy_from_slice(&w.joints);
        let read = BlendVertex::new(p, w).map_or(w.weights, |b| b.weights());
        out.weights[..4].copy_from_slice(&read);
        out
    }

    /// The compute path's eight, as [`Influences8::pack`] codes them (`None` past `u16`
    /// joints, which that path refuses).
    fn eight(p: Vec3, e: &Influences8) -> Option<Influences> {
        let (first, second) = e.pack(p).ok()?;
        let mut weights = [0.0; MAX_INFLUENCES];
        weights[..4].copy_from_slice(&first.weights());
        for (w, &c) in weights[4..].iter_mut().zip(&second.weights) {
            *w = c as f32 / UNORM16_ONE as f32;
        }
        Some(Influences {
            joints: e.joints,
            weights,
            slots: 0,
        })
    }

    /// These influences in the slots of `other`'s (the same vertex's eight), weight 0 in the
    /// slots they lack, so that the vertex's four go into the set of its eight: one set, and
    /// one simplex of weights, for both (a weight of 0 is a weight like any other, `w ≥ 0` is
    /// all the bounds ask). `None` unless both have the same strongest joint (the dual
    /// quaternions flip into its hemisphere) and `other` names every joint of these.
    fn in_order_of(&self, other: &Influences) -> Option<Influences> {
        let n = other.weights.iter().take_while(|&&w| w > 0.0).count();
        if n < 2 || self.joints[0] != other.joints[0] {
            return None;
        }
        let mut out = Influences {
            joints: other.joints,
            weights: [0.0; MAX_INFLUENCES],
            slots: n,
        };
        for (&j, &w) in self.joints.iter().zip(&self.weights) {
            if w > 0.0 {
                let k = other.joints[..n].iter().position(|&o| o == j)?;
                out.weights[k] += w;
            }
        }
        Some(out)
    }

    /// Whether both skin the vertex alike (the same joints with the same weights above 0).
    fn same_as(&self, other: &Influences) -> bool {
        let pairs = |i: &Influences| {
            i.joints
                .iter()
                .zip(&i.weights)
                .filter(|(_, &w)| w > 0.0)
                .map(|(&j, &w)| (j, w.to_bits()))
                .collect::<Vec<_>>()
        };
        pairs(self) == pairs(other)
    }
}

/// Per joint, the box (in that joint's space) of every vertex it moves: what bounds the skinned
/// mesh at any pose from the palette alone.
///
/// **Rigid**: each vertex follows its one joint, so posing joint `j`'s box by `world[j]` holds
/// all of `j`'s vertices, and the union of the J posed boxes holds the mesh.
///
/// **Linear**: a vertex with influences `jᵢ` and weights `wᵢ ≥ 0`, `Σ wᵢ = 1`, goes to
/// `Σ wᵢ · palette[jᵢ] · v`: a *convex combination* of the points its influences alone would
/// carry it to. Each of those points `palette[jᵢ] · v = world[jᵢ] · (joint_from_bind[jᵢ] · v)`
/// lies in joint `jᵢ`'s posed box, because `joint_from_bind[jᵢ] · v` went into that box at bind
/// time (every joint a vertex has a weight above 0 for, not only its strongest). A box is
/// convex, and so is the union's box: it holds every convex combination of points inside it.
///
/// The tight linear bound is per combination of influences, piece by piece: a vertex's weights
/// are a convex combination of its piece's corner weights, so it lies in the box of the
/// corners' blended matrices' images of the piece; both bounds hold, so their intersection does.
///
/// **Dual quaternions** blend rotations, not points, and the blend is *not* a convex
/// combination: the vertex travels on the arc, outside the chord between its influences'
/// points (the bulge at a bent knee that keeps its volume). Written as a ratio of two quadratic
/// forms in the weights, it is bounded, per piece, by a few affine images of the piece (the
/// pairs of its corners), with a margin from the palette alone as the fallback for influences
/// spread past a half turn (see [`SkinBounds::world_box`] for both arguments).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SkinBounds {
    /// The blended palettes' `joint_from_bind` (the inverse bind pose), for the dual quaternions.
    joint_from_bind: Vec<Mat4>,
    /// Per joint, the shape of the vertices bound to it rigidly (joint space).
    rigid: Vec<JointShape>,
    /// Per joint, the shape of every vertex it has a weight above 0 for (joint space).
    weighted: Vec<JointShape>,
    /// Per joint, the shape of the vertices it alone moves (joint space).
    strongest: Vec<JointShape>,
    /// The combinations of two or more influences, those with the same strongest joint side by
    /// side.
    sets: Vec<InfluenceSet>,
    /// The runs of `sets` with the same strongest joint.
    groups: Vec<Group>,
}

/// The influence sets that share their strongest joint (a run of [`SkinBounds`]' `sets`): one
/// cheap box for all of them ([`cheap_box`] over every joint they name), so that a region
/// inside the box is passed over whole.
#[derive(Clone, Debug, PartialEq)]
struct Group {
    sets: std::ops::Range<usize>,
    /// Every joint its sets name, the strongest (the same for all) first.
    joints: Vec<u32>,
    /// The box of its vertices in bind space, and the sphere around its centre holding them.
    bind: LocalBox,
    radius: f32,
}

impl SkinBounds {
    /// The boxes at bind time: `vertices` are the rigid path's joint-space vertices
    /// ([`super::cpu_skin::prepare`]), `positions` the same vertices in bind space with their
    /// `weights` (the blended modes'), and `joint_from_bind` the inverse bind pose. A joint
    /// without vertices has an empty box; a vertex naming a joint past the palette or with a
    /// coordinate that is not finite is left out (no checked mesh has either).
    pub fn new(
        vertices: &[SkinVertex],
        positions: &[Vec3],
        weights: &[VertexWeights],
        joint_from_bind: &[Mat4],
    ) -> SkinBounds {
        SkinBounds::with_eight(vertices, positions, weights, None, joint_from_bind)
    }

    /// [`SkinBounds::new`] for a rig that also has eight influences a vertex (`eight`, one per
    /// vertex: the compute path's, [`super::blend8`]): the boxes then hold the mesh skinned
    /// with its four influences (the vertex path) *and* with its eight (the compute path), in
    /// whichever the frame is drawn. Each vertex is bounded once per distinct way it is
    /// skinned, with the very weights the shaders read (the `unorm16` codes / 65535, which the
    /// four and the eight round differently): a vertex whose eight are its four is bounded
    /// once.
    pub fn with_eight(
        vertices: &[SkinVertex],
        positions: &[Vec3],
        weights: &[VertexWeights],
        eight: Option<&[Influences8]>,
        joint_from_bind: &[Mat4],
    ) -> SkinBounds {
        let joints = joint_from_bind.len();
        let mut rigid = vec![Vec::new(); joints];
        for v in vertices {
            let p = Vec3::from_array(v.position);
            if let (Some(b), true) = (rigid.get_mut(v.joint as usize), p.is_finite()) {
                b.push(p);
            }
        }
        // Every way a vertex is skinned: its four, and its eight where they differ.
        let mut skinned: Vec<(Vec3, Influences)> = Vec::with_capacity(positions.len());
        for (k, (&p, w)) in positions.iter().zip(weights).enumerate() {
            let four = Influences::four(p, w);
            let eight = eight
                .and_then(|e| e.get(k))
                .and_then(|e| Influences::eight(p, e))
                .filter(|e| !e.same_as(&four));
            match eight {
                Some(e) => {
                    skinned.push((p, four.in_order_of(&e).unwrap_or(four)));
                    skinned.push((p, e));
                }
                None => skinned.push((p, four)),
            }
        }
        let mut weighted = vec![Vec::new(); joints];
        let mut strongest = vec![Vec::new(); joints];
        let mut index: HashMap<[u32; MAX_INFLUENCES], usize> = HashMap::new();
        let mut sets: Vec<InfluenceSet> = Vec::new();
        let mut members: Vec<Vec<(Vec3, [f64; MAX_INFLUENCES])>> = Vec::new();
        for (p, w) in &skinned {
            let p = *p;
            if !p.is_finite() || w.joints.iter().any(|&j| j as usize >= joints) {
                continue;
            }
            let j0 = w.joints[0] as usize;
            let mut key = [w.joints[0]; MAX_INFLUENCES];
            let mut slot_weights = [0.0f32; MAX_INFLUENCES];
            let mut n = 0;
            for (slot, (&j, &weight)) in w.joints.iter().zip(&w.weights).enumerate() {
                // Every joint with a weight above 0 moves the vertex: its box must hold it.
                if weight > 0.0 || n == 0 {
                    weighted[j as usize].push(joint_from_bind[j as usize].transform_point3(p));
                }
                if weight > 0.0 || n == 0 || slot < w.slots {
                    key[n] = j;
                    slot_weights[n] = weight;
                    n += 1;
                }
            }
            if n < 2 {
                strongest[j0].push(joint_from_bind[j0].transform_point3(p));
                continue;
            }
            let s = *index.entry(key).or_insert_with(|| {
                sets.push(InfluenceSet {
                    joints: key,
                    n,
                    bind: LocalBox::EMPTY,
                    bind_dop: Dop::EMPTY,
                    radius: 0.0,
                    strongest: 1.0,
                    most: [0.0; MAX_INFLUENCES],
                    pieces: Vec::new(),
                });
                members.push(Vec::new());
                sets.len() - 1
            });
            let set = &mut sets[s];
            set.bind.add(p);
            set.bind_dop.add(p);
            set.strongest = set.strongest.min(slot_weights[0]);
            for (most, &weight) in set.most.iter_mut().zip(&slot_weights) {
                *most = most.max(weight);
            }
            // The weights normalised (the dual quaternions do not mind their sum, and the
            // linear blend's is 1 to the float division).
            let total: f64 = slot_weights.iter().map(|&x| x as f64).sum();
            members[s].push((p, slot_weights.map(|x| x as f64 / total)));
        }
        for (set, members) in sets.iter_mut().zip(&mut members) {
            let centre = (set.bind.min + set.bind.max) * 0.5;
            set.radius = members
                .iter()
                .map(|(p, _)| p.distance(centre))
                .fold(0.0f32, f32::max);
            // The strongest of n weights that sum to 1 is at least 1/n; a hair less for the
            // division.
            set.strongest = set.strongest.max(1.0 / set.n as f32) * (1.0 - 1e-4);
            set.radius *= 1.0 + 1e-5;
            // A hair more than the largest weight, for the rounding.
            set.most = set
                .most
                .map(|w| if w > 0.0 { w * (1.0 + 1e-5) } else { 0.0 });
            split(members, set.n, 0, &mut set.pieces);
        }
        sets.sort_by_key(|set| set.joints[0]);
        let mut groups: Vec<Group> = Vec::new();
        let mut start = 0;
        while start < sets.len() {
            let j0 = sets[start].joints[0];
            let end = start + sets[start..].partition_point(|set| set.joints[0] == j0);
            let run = &sets[start..end];
            let mut joints = vec![j0];
            let mut bind = LocalBox::EMPTY;
            for set in run {
                bind.add(set.bind.min);
                bind.add(set.bind.max);
                for &j in &set.joints[..set.n] {
                    if !joints.contains(&j) {
                        joints.push(j);
                    }
                }
            }
            let centre = (bind.min + bind.max) * 0.5;
            let radius = run
                .iter()
                .map(|set| centre.distance((set.bind.min + set.bind.max) * 0.5) + set.radius)
                .fold(0.0f32, f32::max)
                * (1.0 + 1e-5);
            groups.push(Group {
                sets: start..end,
                joints,
                bind,
                radius,
            });
            start = end;
        }
        SkinBounds {
            joint_from_bind: joint_from_bind.to_vec(),
            rigid: rigid.iter().map(|p| JointShape::new(p)).collect(),
            weighted: weighted.iter().map(|p| JointShape::new(p)).collect(),
            strongest: strongest.iter().map(|p| JointShape::new(p)).collect(),
            sets,
            groups,
        }
    }

    /// Joints with at least one vertex (rigid, weighted).
    pub fn joints_with_vertices(&self) -> (usize, usize) {
        let count = |b: &[JointShape]| b.iter().filter(|b| !b.bounds.is_empty()).count();
        (count(&self.rigid), count(&self.weighted))
    }

    /// The combinations of two or more influences the blended bounds visit per frame.
    pub fn influence_sets(&self) -> usize {
        self.sets.len()
    }

    /// The pieces those combinations are cut into by their weights (`Piece`, a private type:
    /// its docs are in the source).
    pub fn pieces(&self) -> usize {
        self.sets.iter().map(|s| s.pieces.len()).sum()
    }

    /// A box (min, max) holding every vertex of the mesh skinned in `mode` at the pose `world`
    /// (`world_from_joint`, the rig's palette, one matrix per joint): J box transforms and a few
    /// per piece of each combination of influences, no vertex work. `None` when no joint has
    /// vertices or `world` is shorter than the skeleton. For a rig with eight influences
    /// ([`SkinBounds::with_eight`]), the box holds the four-influence and the eight-influence
    /// skinning both.
    ///
    /// **Linear, per piece.** A vertex `v` of a piece with weights `w = Σₖ λₖ cₖ` (`λ ≥ 0`,
    /// `Σ λₖ = 1`: the piece's corners, `Piece`) goes to `Σᵢ wᵢ Pᵢ v = Σₖ λₖ (Σᵢ cₖᵢ Pᵢ) v`:
    /// a convex combination of the points that the corners' blended matrices `P(cₖ)` carry it
    /// to, each inside `P(cₖ)`'s image of the piece's box (and polytope). A box is convex: the
    /// box of those few images holds the vertex. For a piece whose weights do not vary it is
    /// the exact image of its polytope.
    ///
    /// **Dual quaternions, per piece.** With `qᵢ`, `dᵢ` the rotation and dual parts of the
    /// influences (flipped into the strongest one's hemisphere, as the skinning does), the
    /// blend is `Q = Σ wᵢ qᵢ`, `D = Σ wᵢ dᵢ`, and the skinning (dualquat.rs's `transform` of the
    /// normalised blend) puts `v` at `p = [vec(Q v Q*) + 2 vec(D Q*)] / |Q|²`. Write
    /// `w = Σₖ λₖ cₖ` over the piece's corners and let `(Qₖ, Dₖ) = Σᵢ cₖᵢ (qᵢ, dᵢ)`, the corners'
    /// blends (not unit). Both numerator and denominator are quadratic forms in `λ`:
    /// `p = Σₖₗ λₖλₗ A_kl(v) / Σₖₗ λₖλₗ G_kl` with `G_kl = Qₖ · Qₗ` and
    /// `A_kl(v) = vec(Qₖ v Qₗ*) + vec(Dₖ Qₗ* + Dₗ Qₖ*)` (symmetric: `vec(Qₗ v Qₖ*) =
    /// vec(Qₖ v Qₗ*)` for a pure `v`). If every `G_kl > 0`, let `M` be the largest `x` of
    /// `A_kl(v) / G_kl` over the pairs; then `A_kl,x − M G_kl ≤ 0` for every pair, and with
    /// `λₖλₗ ≥ 0` the form `Σ λₖλₗ (A_kl,x − M G_kl) ≤ 0`: `p_x ≤ M`. Likewise from below, and
    /// for `y` and `z`. `v ↦ A_kl(v) / G_kl` is affine (`pair_map`), so over the piece's
    /// vertices it lies in that map's image of their box and polytope: the union over the
    /// `m(m+1)/2` pairs of `m` corners holds every vertex of the piece, at whatever weights
    /// inside its simplex. Nothing asks `λ` to sum to 1 (the form is homogeneous of degree 0), so
    /// the weights' codes and their normalisation do not matter, only `w ≥ 0`. The pair `(k,
    /// k)` is the rigid motion of corner `k`; the pair `(k, l)` is the *tangent* point of the
    /// arc between them: for two rotations `θ` apart about an axis, `v` scaled away from the
    /// axis by `1 / cos(θ/2)` and turned half way. So where the corners are far apart in
    /// rotation the piece's simplex is cut in two at its widest edge (the mid corner is the
    /// blend at the mid weights, so the halves cover it) until every `cos` is above
    /// `SPLIT_COS`; where some `G_kl` stays near 0 or below (influences spread more than a
    /// half turn apart, as no clip bends a limb), the set falls back to the margins below.
    ///
    /// **The margins (the fallback).** A vertex `v` with influences `Tᵢ` (unit dual
    /// quaternions, `T₀` the strongest, each flipped into `T₀`'s hemisphere as the skinning does)
    /// and weights `wᵢ` goes to `T(v)`, the blend `b = Σ wᵢ Tᵢ` normalised by the length `L`
    /// of its rotation part. Blending is invariant under a rigid change of frame on either side,
    /// so take the frame centred at a point `m` and express the `Tᵢ` relative to `T₀`: each is
    /// then a rotation `qᵢ` about `m` and a translation `uᵢ`, `|uᵢ| = |Tᵢ(m) − T₀(m)|`.
    /// Writing the blend out (`θᵢ` the angle between `qᵢ` and the blended rotation, `αᵢⱼ`
    /// between `qᵢ` and `qⱼ`):
    ///
    /// `T(v) = Σ λᵢ Tᵢ(v) + E_rot + E_move`, with `λᵢ = wᵢ cos θᵢ / L` (they sum to 1),
    /// `|E_rot| ≤ |v − m| · Σᵢ<ⱼ 2 wᵢwⱼ sin²αᵢⱼ / L²` (the arc's bulge outside the chord), and
    /// `|E_move| ≤ Σ (wᵢ / L) sin θᵢ |uᵢ|`.
    ///
    /// Per combination of influences this keeps the box and the sphere (centre `m`, radius
    /// `ρ`) of its vertices in bind space. Per frame `c*`, the least `qᵢ · qⱼ` over its pairs,
    /// bounds the rest: when `c* > 0`, every `cos θᵢ ≥ c*` (so `λᵢ ≥ 0`: the first term is a
    /// convex combination of points inside the influences' posed boxes of the set's vertices),
    /// `L² ≥ 1 − 2P(1 − c*)` with `P = (1 − 1/n)/2` the most `Σᵢ<ⱼ wᵢwⱼ` can be for `n`
    /// weights, and so the margin is `ρ · 2P(1 − c*²)/L² + √(1 − c*²) · maxᵢ|uᵢ| / L`. When
    /// `c* ≤ 0` (two influences more than 180° apart, or three spread wide) the `λᵢ` may be
    /// negative; then, centred at `v` itself, `|T(v) − T₀(v)| ≤ maxᵢ |Tᵢ(v) − T₀(v)| / L` with
    /// `L ≥ w₀` (every flipped `qᵢ · q₀ ≥ 0`), and `|Tᵢ(v) − T₀(v)| ≤ |uᵢ| + 2 sin(½ ∠ᵢ₀) ρ`:
    /// a wider margin around the strongest joint's box, needed only in such poses.
    pub fn world_box(&self, mode: BlendMode, world: &[Mat4]) -> Option<(Vec3, Vec3)> {
        let joints = self.joint_from_bind.len();
        if world.len() < joints {
            return None;
        }
        let empty = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        let union_of = |shapes: &[JointShape]| {
            let mut acc = empty;
            for (b, m) in shapes
                .iter()
                .zip(world)
                .filter(|(b, _)| !b.bounds.is_empty())
            {
                let (a, c) = b.moved(m);
                acc.0 = acc.0.min(a);
                acc.1 = acc.1.max(c);
            }
            acc
        };
        // POI 37: skinned bounds: each joint's bind-time box and 26-direction polytope of the
        // vertices it moves, posed by the palette alone (J transforms, no vertex skinned);
        // their union holds the rigid mesh. The blended modes add each combination of
        // influences, piece by piece (a few affine images of its polytope each).
        let (mut lo, mut hi) = match mode {
            BlendMode::Rigid => union_of(&self.rigid),
            BlendMode::Linear | BlendMode::DualQuat => {
                let palette: Vec<Mat4> = world
                    .iter()
                    .zip(&self.joint_from_bind)
                    .map(|(w, b)| *w * *b)
                    .collect();
                let dq: Vec<DualQuat> = match mode {
                    BlendMode::DualQuat => palette.iter().map(DualQuat::from_rigid).collect(),
                    _ => Vec::new(),
                };
                // The vertices one joint alone moves, in that joint's posed shape, first: they
                // make most of the box, so that most pieces' cheap turned boxes fall inside it
                // and their polytopes need not be computed ([`Piece::add_moved`]).
                let mut acc = union_of(&self.strongest);
                // Each group's cheap box (a few point or box transforms) first; the groups
                // whose cheap box reaches farthest along each axis are bounded first, so that
                // the box is nearly whole early, and the many groups and sets inside it (whose
                // cheap box lies in it) can be passed over: their bound could not widen it.
                let cheap: Vec<Option<(Vec3, Vec3)>> = self
                    .groups
                    .iter()
                    .map(|g| cheap_box(mode, &g.joints, &g.bind, g.radius, &palette, &dq))
                    .collect();
                let mut extreme = [(f32::NEG_INFINITY, usize::MAX); 6];
                for (g, b) in cheap.iter().enumerate() {
                    let Some((a, c)) = b else { continue };
                    for axis in 0..3 {
                        for (slot, reach) in [(axis, -a[axis]), (axis + 3, c[axis])] {
                            if reach > extreme[slot].0 {
                                extreme[slot] = (reach, g);
                            }
                        }
                    }
                }
                let mut done = vec![false; self.groups.len()];
                let order = extreme.iter().map(|&(_, g)| g).chain(0..self.groups.len());
                for g in order {
                    let Some(group) = self.groups.get(g) else {
                        continue;
                    };
                    let inside = |acc: &(Vec3, Vec3), (a, c): &(Vec3, Vec3)| {
                        a.cmpge(acc.0).all() && c.cmple(acc.1).all()
                    };
                    if done[g] || cheap[g].as_ref().is_some_and(|b| inside(&acc, b)) {
                        continue;
                    }
                    done[g] = true;
                    for set in &self.sets[group.sets.clone()] {
                        let b = set.cheap_box(mode, &palette, &dq);
                        if !b.as_ref().is_some_and(|b| inside(&acc, b)) {
                            set.add_world_box(mode, &palette, &dq, &mut acc);
                        }
                    }
                }
                if mode == BlendMode::Linear {
                    // The box of every joint's posed shape of the vertices it has a weight for
                    // holds the linear mesh too (a convex combination of points in it): so does
                    // the intersection of the two.
                    let (a, c) = union_of(&self.weighted);
                    acc = (acc.0.max(a), acc.1.min(c));
                }
                acc
            }
        };
        if not_at_least(hi.x, lo.x) {
            return None;
        }
        let slack = ROUNDING * lo.abs().max(hi.abs()).max_element();
        lo -= Vec3::splat(slack);
        hi += Vec3::splat(slack);
        Some((lo, hi))
    }
}

/// A box of vertices with influences among `joints` (the strongest first, the same for all of
/// them; any weights ≥ 0) inside `bind` and within `radius` of its centre, at the pose: see
/// [`InfluenceSet::cheap_box`]. More joints than a vertex has do not matter: the others weigh
/// 0, and `c*` over all their pairs is the least of any vertex's.
fn cheap_box(
    mode: BlendMode,
    joints: &[u32],
    bind: &LocalBox,
    radius: f32,
    palette: &[Mat4],
    dq: &[DualQuat],
) -> Option<(Vec3, Vec3)> {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    if mode != BlendMode::DualQuat {
        for &j in joints {
            let (a, b) = bind.moved(&palette[j as usize]);
            lo = lo.min(a);
            hi = hi.max(b);
        }
        return Some((lo, hi));
    }
    let q0 = Vec4::from_array(dq[joints[0] as usize].real);
    let flipped = |j: u32| {
        let r = Vec4::from_array(dq[j as usize].real);
        if q0.dot(r) < 0.0 {
            -r
        } else {
            r
        }
    };
    let mut c = 1.0f32;
    for (k, &a) in joints.iter().enumerate() {
        let qa = flipped(a);
        for &b in &joints[k + 1..] {
            c = c.min(qa.dot(flipped(b)));
        }
    }
    if not_above(c, 0.0) {
        return None;
    }
    let centre = (bind.min + bind.max) * 0.5;
    let m0 = dq[joints[0] as usize].transform_point3(centre);
    let mut u = 0.0f32;
    for &j in joints {
        let m = dq[j as usize].transform_point3(centre);
        lo = lo.min(m);
        hi = hi.max(m);
        u = u.max(m.distance(m0));
    }
    let c = c.min(1.0);
    let p = (1.0 - 1.0 / joints.len() as f32) * 0.5;
    let l2 = 1.0 - 2.0 * p * (1.0 - c);
    let margin = (1.0 - c * c).max(0.0).sqrt() * u / l2.sqrt() + radius;
    Some((lo - margin, hi + margin))
}

impl InfluenceSet {
    /// A box of this set's vertices at the pose, cheaper and looser than
    /// [`InfluenceSet::add_world_box`]'s, to pass over the sets inside the box: linear, the
    /// union of the set's box turned by each influence (a convex combination of points inside
    /// it); dual quaternions, where `c* > 0` (see [`SkinBounds::world_box`]), the blend of the
    /// set's centre `m` lies within `√(1 − c*²) · maxᵢ|uᵢ| / L` of the box of the influences'
    /// images of `m` (the margin's argument at `v = m`, where the bulge term is 0), and the
    /// blend is a rigid motion, so every vertex lies within `ρ` of where it takes `m`. `None`
    /// where `c* ≤ 0`.
    fn cheap_box(
        &self,
        mode: BlendMode,
        palette: &[Mat4],
        dq: &[DualQuat],
    ) -> Option<(Vec3, Vec3)> {
        cheap_box(
            mode,
            &self.joints[..self.n],
            &self.bind,
            self.radius,
            palette,
            dq,
        )
    }

    /// Adds to `acc` a box of this set's vertices at the pose `palette` (linear) / `dq` (its
    /// dual quaternions), piece by piece (see [`SkinBounds::world_box`]); `false` where the
    /// dual quaternions fell back to the margins.
    fn add_world_box(
        &self,
        mode: BlendMode,
        palette: &[Mat4],
        dq: &[DualQuat],
        acc: &mut (Vec3, Vec3),
    ) -> bool {
        let joints = &self.joints[..self.n];
        match mode {
            BlendMode::DualQuat => {
                let mut parts = [(Vec4::ZERO, Vec4::ZERO); MAX_INFLUENCES];
                for ((part, &j), s) in parts.iter_mut().zip(joints).zip(self.flips(dq)) {
                    let d = &dq[j as usize];
                    *part = (Vec4::from_array(d.real) * s, Vec4::from_array(d.dual) * s);
                }
                let mut ok = true;
                for piece in &self.pieces {
                    let mut corners = [(Vec4::ZERO, Vec4::ZERO); MAX_INFLUENCES];
                    for (corner, c) in corners.iter_mut().zip(&piece.corners) {
                        for (part, &w) in parts[..self.n].iter().zip(c) {
                            corner.0 += part.0 * w;
                            corner.1 += part.1 * w;
                        }
                    }
                    ok &= piece.add_dualquat(&corners[..piece.corners.len()], 0, acc);
                    if !ok {
                        break;
                    }
                }
                if !ok {
                    // Some corners too far apart to bound (see `world_box`): the margins, the
                    // tighter of the two.
                    let (a, c) = self.near_strongest(mode, palette, dq);
                    let (a1, c1) = self.world_box(palette, dq);
                    acc.0 = acc.0.min(a.max(a1));
                    acc.1 = acc.1.max(c.min(c1));
                }
                ok
            }
            _ => {
                for piece in &self.pieces {
                    for c in &piece.corners {
                        let m = joints
                            .iter()
                            .zip(c)
                            .fold(Mat4::ZERO, |m, (&j, &w)| m + palette[j as usize] * w);
                        piece.add_moved(&m, acc);
                    }
                }
                true
            }
        }
    }

    /// The set's vertices posed by the affine `m`: the tighter, axis by axis, of their box and
    /// their polytope (both hold every vertex, so their intersection does).
    fn bind_moved(&self, m: &Mat4) -> (Vec3, Vec3) {
        let (a, b) = self.bind.moved(m);
        let (c, d) = self.bind_dop.moved(m);
        (a.max(c), b.min(d))
    }

    /// The set's rotations at the pose `dq`, each flipped into the strongest one's hemisphere
    /// as the skinning does.
    fn rotations(&self, dq: &[DualQuat]) -> [Vec4; MAX_INFLUENCES] {
        let mut q = [Vec4::ZERO; MAX_INFLUENCES];
        for (k, (&j, s)) in self
            .joints
            .iter()
            .zip(self.flips(dq))
            .enumerate()
            .take(self.n)
        {
            q[k] = Vec4::from_array(dq[j as usize].real) * s;
        }
        q
    }

    /// Per slot, 1 or −1: whether the skinning flips that influence (its rotation and its dual
    /// part) into the strongest one's hemisphere.
    fn flips(&self, dq: &[DualQuat]) -> [f32; MAX_INFLUENCES] {
        let q0 = Vec4::from_array(dq[self.joints[0] as usize].real);
        let mut s = [1.0; MAX_INFLUENCES];
        for (s, &j) in s.iter_mut().zip(&self.joints[..self.n]) {
            if q0.dot(Vec4::from_array(dq[j as usize].real)) < 0.0 {
                *s = -1.0;
            }
        }
        s
    }

    /// A box of this set's vertices at the pose `palette` (linear) / `dq` (dual quaternions),
    /// from where the strongest joint alone carries them (`T₀(v)`, inside `P₀`'s image of the
    /// set's bind-space box) and how far the others can pull them from there.
    ///
    /// Linear: `Σ wᵢ Pᵢ v = P₀ v + Σᵢ≥₁ wᵢ (Pᵢ − P₀) v` (the weights sum to 1); `(Pᵢ − P₀)` is
    /// affine, so over the set's box its values lie in that box's image (Arvo again), and
    /// `wᵢ ∈ [0, the set's largest wᵢ]` scales it toward 0. A joint that moves a vertex with a
    /// small weight moves it little: this keeps MakeHuman's wide, faint weights from spreading
    /// the box. Dual quaternions: centred at `v`, the blend moves `v` by `Σ (wᵢ / L) vec(uᵢ rᵢ)`
    /// relative to `T₀`, with `|vec(uᵢ rᵢ)| ≤ |uᵢ| = |Tᵢ(v) − T₀(v)|` (bounded by the farthest
    /// corner of `(Pᵢ − P₀)`'s image of the box) and `L ≥ Σⱼ wⱼ q₀·qⱼ ≥` the least of those dot
    /// products, and `≥ w₀`: a distance, the same along every axis.
    fn near_strongest(&self, mode: BlendMode, palette: &[Mat4], dq: &[DualQuat]) -> (Vec3, Vec3) {
        let joints = &self.joints[..self.n];
        let p0 = palette[joints[0] as usize];
        let (mut lo, mut hi) = self.bind_moved(&p0);
        let mut reach = 0.0f32;
        for (k, &j) in joints.iter().enumerate().skip(1) {
            let (l, h) = self.bind_moved(&(palette[j as usize] - p0));
            let w = self.most[k];
            match mode {
                BlendMode::DualQuat => reach += w * l.abs().max(h.abs()).length(),
                _ => {
                    lo += (l * w).min(Vec3::ZERO);
                    hi += (h * w).max(Vec3::ZERO);
                }
            }
        }
        if mode == BlendMode::DualQuat {
            let q = self.rotations(dq);
            let c0 = q[..self.n]
                .iter()
                .map(|r| q[0].dot(*r))
                .fold(1.0f32, f32::min);
            let r = reach / c0.max(self.strongest);
            lo -= r;
            hi += r;
        }
        (lo, hi)
    }

    /// `c*`: the least dot product of two of the set's flipped rotations.
    fn c_min(&self, dq: &[DualQuat]) -> f32 {
        let q = self.rotations(dq);
        let mut c_min = 1.0f32;
        for i in 0..self.n {
            for j in i + 1..self.n {
                c_min = c_min.min(q[i].dot(q[j]));
            }
        }
        c_min
    }

    /// The box of this set's vertices skinned by dual quaternions at the pose `palette` (the
    /// linear palette) / `dq` (its dual quaternions): see [`SkinBounds::world_box`].
    fn world_box(&self, palette: &[Mat4], dq: &[DualQuat]) -> (Vec3, Vec3) {
        let joints = &self.joints[..self.n];
        let q = self.rotations(dq);
        let c_min = self.c_min(dq);
        let centre = (self.bind.min + self.bind.max) * 0.5;
        let m0 = dq[joints[0] as usize].transform_point3(centre);
        let u = joints
            .iter()
            .map(|&j| dq[j as usize].transform_point3(centre).distance(m0))
            .fold(0.0f32, f32::max);
        let rho = self.radius;
        let grow = |(a, b): (Vec3, Vec3), margin: f32| (a - margin, b + margin);
        if c_min > 0.0 {
            let c = c_min.min(1.0);
            let p = (1.0 - 1.0 / self.n as f32) * 0.5;
            let l2 = 1.0 - 2.0 * p * (1.0 - c);
            let s2 = (1.0 - c * c).max(0.0);
            let margin = rho * 2.0 * p * s2 / l2 + s2.sqrt() * u / l2.sqrt();
            let mut lo = Vec3::splat(f32::INFINITY);
            let mut hi = Vec3::splat(f32::NEG_INFINITY);
            for &j in joints {
                let (a, b) = self.bind_moved(&palette[j as usize]);
                lo = lo.min(a);
                hi = hi.max(b);
            }
            grow((lo, hi), margin)
        } else {
            let sin_max = q[..self.n]
                .iter()
                .map(|r| (1.0 - q[0].dot(*r).powi(2)).max(0.0).sqrt())
                .fold(0.0f32, f32::max);
            let margin = (u + 2.0 * sin_max * rho) / self.strongest;
            grow(self.bind_moved(&palette[joints[0] as usize]), margin)
        }
    }
}

/// Whether `a` is *not* known to be at least `b`: `a < b`, or either is NaN. The bounds treat
/// a NaN (a corner of no length, a palette that is not finite) as the worst case, never as a
/// pass: `!(a >= b)`, written so that it reads as meant.
fn not_at_least(a: f32, b: f32) -> bool {
    a.partial_cmp(&b)
        .is_none_or(|o| o == std::cmp::Ordering::Less)
}

/// Whether `a` is *not* known to be above `b`: `a <= b`, or either is NaN (see
/// [`not_at_least`]).
fn not_above(a: f32, b: f32) -> bool {
    a.partial_cmp(&b)
        .is_none_or(|o| o != std::cmp::Ordering::Greater)
}

#[cfg(test)]
mod tests {

    #[test]
    fn the_polytope_turns_with_a_round_limb_where_the_box_grows_by_its_corners() {
        // A limb's cross-section, a unit circle, turned by 45° about its axis: its true reach
        // along x is 1; the turned box reaches √2, the 26-direction polytope 1.
        let circle: Vec<Vec3> = (0..64)
            .map(|k| {
                let a = k as f32 / 64.0 * std::f32::consts::TAU;
                Vec3::new(a.cos(), a.sin(), 0.0)
            })
            .collect();
        let m = Mat4::from_rotation_z(std::f32::consts::FRAC_PI_4);
        let mut b = LocalBox::EMPTY;
        circle.iter().for_each(|&p| b.add(p));
        let (_, box_hi) = b.moved(&m);
        let (dop_lo, dop_hi) = Dop::new(&circle).moved(&m);
        let exact = circle
            .iter()
            .map(|p| m.transform_point3(*p).x)
            .fold(f32::NEG_INFINITY, f32::max);
        assert!(
            (box_hi.x - std::f32::consts::SQRT_2).abs() < 1e-5,
            "{box_hi}"
        );
        assert!(
            dop_hi.x >= exact - 1e-6 && dop_hi.x < exact * 1.001,
            "{dop_hi} vs {exact}"
        );
        assert!(
            dop_lo.x <= -exact + 1e-6 && dop_lo.x > -exact * 1.001,
            "{dop_lo}"
        );
        // Never above the box, whatever the turn (sublinearity), and always holding the points.
        for k in 0..50 {
            let t = k as f32 * 0.37;
            let m = Mat4::from_rotation_x(t)
                * Mat4::from_rotation_y(1.3 * t)
                * Mat4::from_scale(Vec3::splat(2.0));
            let (blo, bhi) = b.moved(&m);
            let (lo, hi) = Dop::new(&circle).moved(&m);
            assert!(hi.cmple(bhi + 1e-5).all() && lo.cmpge(blo - 1e-5).all());
            for p in &circle {
                let w = m.transform_point3(*p);
                assert!(
                    w.cmple(hi + 1e-5).all() && w.cmpge(lo - 1e-5).all(),
                    "{w} {lo} {hi}"
                );
            }
        }
    }
    use super::*;
    use crate::mesh::blend::{linear_palette, prepare_blend, skin_linear};
    use crate::mesh::dualquat::{dualquat_palette, skin_dualquat};
    use glam::Quat;

    /// Each bind-space position in its strongest joint's space, as `cpu_skin::prepare` makes
    /// the rigid path's vertices.
    fn joint_space(
        positions: &[Vec3],
        weights: &[VertexWeights],
        joint_from_bind: &[Mat4],
    ) -> Vec<SkinVertex> {
        positions
            .iter()
            .zip(weights)
            .map(|(p, w)| SkinVertex {
                position: joint_from_bind[w.joints[0] as usize]
                    .transform_point3(*p)
                    .to_array(),
                joint: w.joints[0],
            })
            .collect()
    }

    /// A repeatable stream of numbers in [0, 1) from `seed` (a linear congruential generator:
    /// the tests need variety, not quality).
    fn uniform(seed: u32) -> impl FnMut() -> f32 {
        let mut k = seed;
        move || {
            k = k.wrapping_mul(1664525).wrapping_add(1013904223);
            (k >> 8) as f32 / (1u32 << 24) as f32
        }
    }

    /// A small mesh bound to `rest` (bind-space positions and weights): its joint-space
    /// vertices, the bounds, and the mesh skinned in every mode at `world`, each checked to lie
    /// in its box. Returns the boxes.
    fn check(
        positions: &[Vec3],
        weights: &[VertexWeights],
        rest: &[Mat4],
        world: &[Mat4],
    ) -> (SkinBounds, Vec<(Vec3, Vec3)>) {
        let joint_from_bind: Vec<Mat4> = rest.iter().map(|m| m.inverse()).collect();
        let vertices = joint_space(positions, weights, &joint_from_bind);
        let bounds = SkinBounds::new(&vertices, positions, weights, &joint_from_bind);
        let blend = prepare_blend(positions, weights).unwrap();
        let linear = linear_palette(world, &joint_from_bind);
        let skinned = [
            vertices
                .iter()
                .map(|v| world[v.joint as usize].transform_point3(Vec3::from_array(v.position)))
                .collect::<Vec<_>>(),
            skin_linear(&blend, &linear),
            skin_dualquat(&blend, &dualquat_palette(&linear)),
        ];
        let boxes = BlendMode::ALL
            .iter()
            .zip(&skinned)
            .map(|(&mode, points)| {
                let (lo, hi) = bounds.world_box(mode, world).expect("a box");
                assert!(lo.is_finite() && hi.is_finite(), "{mode:?}: {lo} {hi}");
                for p in points {
                    assert!(
                        p.cmpge(lo).all() && p.cmple(hi).all(),
                        "{mode:?}: {p} outside {lo}..{hi}"
                    );
                }
                (lo, hi)
            })
            .collect();
        (bounds, boxes)
    }

    fn two(a: u32, wa: f32, b: u32, wb: f32) -> VertexWeights {
        VertexWeights::from_influences(&[(a, wa), (b, wb)]).unwrap()
    }

    /// A bone along +Y from the origin (joint 0) and one from (0, 1, 0) (joint 1), with a ring
    /// of vertices around the joint blended between them.
    fn limb() -> (Vec<Vec3>, Vec<VertexWeights>, Vec<Mat4>) {
        let rest = vec![Mat4::IDENTITY, Mat4::from_translation(Vec3::Y)];
        let mut positions = Vec::new();
        let mut weights = Vec::new();
        for k in 0..40 {
            let y = k as f32 / 20.0;
            for a in 0..12 {
                let t = a as f32 * std::f32::consts::TAU / 12.0;
                positions.push(Vec3::new(0.2 * t.cos(), y, 0.2 * t.sin()));
                let w1 = ((y - 0.7) / 0.6).clamp(0.0, 1.0);
                weights.push(if w1 <= 0.0 {
                    VertexWeights::rigid(0)
                } else if w1 >= 1.0 {
                    VertexWeights::rigid(1)
                } else {
                    two(0, 1.0 - w1, 1, w1)
                });
            }
        }
        (positions, weights, rest)
    }

    /// A joint's shape posed by any affine map, a shear and a non-uniform scale included (no
    /// palette of vkskin's is one, but `SkinBounds::world_box` takes any matrices): the box
    /// holds every point. The capsule's radius once grew by the largest column's length, which a
    /// shear's row can exceed (x' = x + y + z: the ball reaches √3 r along x, the columns say √2
    /// r), and the capsule is the tightest of the three bounds on a thin limb.
    #[test]
    fn a_sheared_or_stretched_joint_is_still_held() {
        // A long thin limb along y, where the capsule is the tight bound.
        let points: Vec<Vec3> = (0..200)
            .map(|k| {
                let a = k as f32 * 0.7;
                Vec3::new(0.1 * a.cos(), k as f32 / 100.0, 0.1 * a.sin())
            })
            .collect();
        let shape = JointShape::new(&points);
        let shears = [
            // x' = x + y + z: row x is (1, 1, 1), √3 long, every column at most √2.
            Mat4::from_cols_array(&[
                1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
            ]),
            Mat4::from_cols_array(&[
                1.0, 0.0, 0.0, 0.0, 3.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
            ]),
            Mat4::from_cols_array(&[
                1.0, 0.0, 2.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -2.5, 1.0, 0.0, 0.5, 1.0, 0.0, 1.0,
            ]),
            Mat4::from_scale(Vec3::new(0.2, 3.0, 1.0)),
            Mat4::from_rotation_x(0.7) * Mat4::from_scale(Vec3::new(5.0, 0.1, 1.0)),
        ];
        for m in shears {
            let (lo, hi) = shape.moved(&m);
            for p in &points {
                let w = m.transform_point3(*p);
                let slack = 1e-5 * w.abs().max_element().max(1.0);
                assert!(
                    w.cmpge(lo - slack).all() && w.cmple(hi + slack).all(),
                    "{w} outside {lo}..{hi} under {m}"
                );
            }
        }
    }

    #[test]
    fn a_bent_and_a_twisted_limb_stay_inside_in_every_mode() {
        let (positions, weights, rest) = limb();
        for angle in [0.0f32, 30.0, 90.0, 135.0, 170.0, 180.0] {
            let r = angle.to_radians();
            for turn in [Quat::from_rotation_z(r), Quat::from_rotation_y(r)] {
                // The bend (about Z) folds the limb; the twist (about the bone, Y) at 180°
                // takes the two rotations exactly a hemisphere apart: the margin's other case.
                let world = vec![
                    Mat4::from_translation(Vec3::new(3.0, 0.5, -2.0)),
                    Mat4::from_translation(Vec3::new(3.0, 1.5, -2.0)) * Mat4::from_quat(turn),
                ];
                check(&positions, &weights, &rest, &world);
            }
        }
    }

    #[test]
    fn a_joint_without_vertices_a_single_vertex_and_zero_weights_are_bounded() {
        let rest = vec![
            Mat4::IDENTITY,
            Mat4::from_translation(Vec3::X),
            Mat4::from_translation(Vec3::Y),
        ];
        let world = vec![
            Mat4::from_rotation_x(0.4),
            Mat4::from_rotation_z(2.0) * Mat4::from_translation(Vec3::X),
            Mat4::from_translation(Vec3::new(1e3, 0.0, 0.0)), // joint 2: nothing to move
        ];
        // Joint 1 moves one vertex; joint 2 is named with a weight of 0 only.
        let positions = [
            Vec3::new(0.1, 0.2, 0.3),
            Vec3::new(1.5, 0.0, 0.0),
            Vec3::ZERO,
        ];
        let weights = [
            VertexWeights::rigid(0),
            VertexWeights::rigid(1),
            VertexWeights {
                joints: [0, 2, 0, 0],
                weights: [1.0, 0.0, 0.0, 0.0],
            },
        ];
        let (bounds, boxes) = check(&positions, &weights, &rest, &world);
        assert_eq!(bounds.joints_with_vertices(), (2, 2), "joint 2 has no box");
        for (lo, hi) in boxes {
            // The empty joint's far matrix adds nothing.
            assert!(hi.x < 10.0, "{lo} {hi}");
        }
        // Joint 1's single vertex is a box of no size: alone, it is bounded exactly.
        let single = world[1].transform_point3(Vec3::new(0.5, 0.0, 0.0));
        let b = &bounds.rigid[1].bounds;
        assert_eq!(b.min, b.max);
        let (lo, hi) = b.moved(&world[1]);
        assert!(lo.abs_diff_eq(single, 1e-6) && hi.abs_diff_eq(single, 1e-6));
        let joint_from_bind: Vec<Mat4> = rest.iter().map(|m| m.inverse()).collect();
        let none = SkinBounds::new(&[], &[], &[], &joint_from_bind);
        assert_eq!(none.world_box(BlendMode::Linear, &world), None);
        assert_eq!(bounds.world_box(BlendMode::Linear, &world[..2]), None);
    }

    #[test]
    fn every_vertex_on_one_point_is_a_point_box_without_nan() {
        let rest = vec![Mat4::IDENTITY, Mat4::from_translation(Vec3::Y)];
        let p = Vec3::new(0.0, 1.0, 0.0);
        let positions = vec![p; 8];
        let weights = vec![two(0, 0.5, 1, 0.5); 8];
        let world = vec![
            Mat4::from_rotation_x(1.0),
            Mat4::from_rotation_z(-2.5) * Mat4::from_translation(Vec3::Y),
        ];
        let (_, boxes) = check(&positions, &weights, &rest, &world);
        // Rigidly the point stays a point; blended, the box spans the influences' two images
        // of it (and for dual quaternions a margin around them).
        let (lo, hi) = boxes[0];
        assert!((hi - lo).max_element() < 1e-4, "{lo} {hi}");
    }

    /// Random skeletons of four joints, random poses far from the bind pose, random vertices
    /// with up to four influences: every mode's skinned vertices inside its box.
    #[test]
    fn random_poses_and_weights_stay_inside() {
        let mut next = uniform(12345);
        let mut fallbacks = 0;
        let (mut pieces, mut sets, mut piece_fallbacks, mut cheap_ones) = (0, 0, 0, 0);
        let mut groups = 0;
        for _ in 0..200 {
            let mut rest = Vec::new();
            let mut world = Vec::new();
            for _ in 0..4 {
                let t = Vec3::new(next(), next(), next()) * 2.0 - 1.0;
                rest.push(Mat4::from_translation(t));
                let axis = (Vec3::new(next(), next(), next()) - 0.5).normalize_or(Vec3::X);
                let q = Quat::from_axis_angle(axis, next() * 6.3);
                world.push(Mat4::from_rotation_translation(q, t + Vec3::splat(next())));
            }
            let mut positions = Vec::new();
            let mut weights = Vec::new();
            for _ in 0..200 {
                positions.push(Vec3::new(next(), next(), next()) * 2.0 - 1.0);
                let n = 1 + (next() * 4.0) as u32 % 4;
                let influences: Vec<(u32, f32)> = (0..n).map(|j| (j, 0.05 + next())).collect();
                weights.push(VertexWeights::from_influences(&influences).unwrap());
            }
            let (bounds, _) = check(&positions, &weights, &rest, &world);
            // Each combination's own box must hold its vertices by itself: the joints' boxes
            // here are so large that they would hide a margin too small.
            let joint_from_bind: Vec<Mat4> = rest.iter().map(|m| m.inverse()).collect();
            let linear = linear_palette(&world, &joint_from_bind);
            let dq = dualquat_palette(&linear);
            let blend = prepare_blend(&positions, &weights).unwrap();
            let skinned = skin_dualquat(&blend, &dq);
            for (p, w) in skinned.iter().zip(&weights) {
                let n = w.weights.iter().filter(|&&x| x > 0.0).count();
                let Some(set) = bounds
                    .sets
                    .iter()
                    .find(|s| s.n == n && s.joints[..n] == w.joints[..n])
                else {
                    assert_eq!(n, 1);
                    continue;
                };
                let (lo, hi) = set.world_box(&linear, &dq);
                let slack = 1e-5 * lo.abs().max(hi.abs()).max_element();
                assert!(
                    p.cmpge(lo - slack).all() && p.cmple(hi + slack).all(),
                    "{p} outside {lo}..{hi} ({set:?})"
                );
                fallbacks += usize::from(set.c_min(&dq) <= 0.0);
            }
            // And each combination's pieces by themselves, in both blended modes (the linear
            // and dual quaternion bounds over the corners' simplices).
            let skinned_linear = skin_linear(&blend, &linear);
            // Each group's cheap box holds the vertices of all its sets.
            for group in &bounds.groups {
                for (mode, points) in [
                    (BlendMode::Linear, &skinned_linear),
                    (BlendMode::DualQuat, &skinned),
                ] {
                    let Some((lo, hi)) =
                        cheap_box(mode, &group.joints, &group.bind, group.radius, &linear, &dq)
                    else {
                        continue;
                    };
                    groups += 1;
                    let slack = 1e-5 * lo.abs().max(hi.abs()).max_element();
                    for (p, w) in points.iter().zip(&weights) {
                        let n = w.weights.iter().filter(|&&x| x > 0.0).count();
                        let member = bounds.sets[group.sets.clone()]
                            .iter()
                            .any(|set| n == set.n && w.joints[..n] == set.joints[..n]);
                        if member {
                            assert!(
                                p.cmpge(lo - slack).all() && p.cmple(hi + slack).all(),
                                "{mode:?}: {p} outside the group's {lo}..{hi}"
                            );
                        }
                    }
                }
            }
            for (s, set) in bounds.sets.iter().enumerate() {
                for (mode, points) in [
                    (BlendMode::Linear, &skinned_linear),
                    (BlendMode::DualQuat, &skinned),
                ] {
                    let mut acc = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
                    let by_pieces = set.add_world_box(mode, &linear, &dq, &mut acc);
                    if mode == BlendMode::DualQuat {
                        piece_fallbacks += usize::from(!by_pieces);
                        sets += 1;
                    }
                    pieces += set.pieces.len();
                    // The cheap box that lets a set be passed over holds its vertices too.
                    let cheap = set.cheap_box(mode, &linear, &dq);
                    cheap_ones += usize::from(cheap.is_some());
                    for (lo, hi) in std::iter::once(acc).chain(cheap) {
                        let slack = 1e-5 * lo.abs().max(hi.abs()).max_element();
                        for (p, w) in points.iter().zip(&weights) {
                            let n = w.weights.iter().filter(|&&x| x > 0.0).count();
                            if n == set.n && w.joints[..n] == set.joints[..n] {
                                assert!(
                                    p.cmpge(lo - slack).all() && p.cmple(hi + slack).all(),
                                    "{mode:?}: {p} outside {lo}..{hi} of set {s}"
                                );
                            }
                        }
                    }
                }
            }
        }
        // Both cases of the margin are met (wide spreads need the second).
        assert!(fallbacks > 100, "{fallbacks}");
        assert!(groups > 0);
        // The sets were cut into pieces, and the pieces bound the dual quaternions in most of
        // these wild poses by themselves.
        assert!(pieces > 2 * sets, "{pieces} pieces of {sets} sets");
        assert!(
            piece_fallbacks * 4 < sets,
            "{piece_fallbacks} of {sets} sets fell back"
        );
        // Linear always has a cheap box, dual quaternions mostly.
        assert!(cheap_ones > sets + sets / 2, "{cheap_ones} of {}", 2 * sets);
    }

    /// A vertex with six influences whose 5th and 6th joints are carried far off: the bounds
    /// of its four hold the vertex path (which drops them) but not the compute path's eight;
    /// [`SkinBounds::with_eight`] holds both. Then random skeletons of eight joints in random
    /// poses, vertices with up to eight influences: linear8 and dualquat8 inside.
    #[test]
    fn eight_influences_are_held_with_their_eight() {
        use crate::mesh::blend8::{skin_dualquat8, skin_linear8, Influences8};
        let mut next = uniform(777);
        let mut missed_by_four = 0;
        for round in 0..60 {
            let joints = if round == 0 { 6 } else { 8 };
            let mut rest = Vec::new();
            let mut world = Vec::new();
            for j in 0..joints {
                let t = if round == 0 {
                    Vec3::X * j as f32 * 0.3
                } else {
                    Vec3::new(next(), next(), next()) * 2.0 - 1.0
                };
                rest.push(Mat4::from_translation(t));
                let axis = (Vec3::new(next(), next(), next()) - 0.5).normalize_or(Vec3::X);
                let angle = if round == 0 {
                    0.3 * j as f32
                } else {
                    next() * 6.3
                };
                let far = if round == 0 && j >= 4 {
                    Vec3::Y * 5.0
                } else {
                    Vec3::ZERO
                };
                world.push(Mat4::from_rotation_translation(
                    Quat::from_axis_angle(axis, angle),
                    t + far + Vec3::splat(next() * 0.2),
                ));
            }
            let mut positions = Vec::new();
            let mut four = Vec::new();
            let mut eight = Vec::new();
            for _ in 0..120 {
                positions.push(Vec3::new(next(), next(), next()) * 2.0 - 1.0);
                let n = if round == 0 {
                    6
                } else {
                    1 + (next() * joints as f32) as u32 % joints
                };
                let influences: Vec<(u32, f32)> = (0..n)
                    .map(|j| {
                        (
                            j,
                            if round == 0 {
                                1.0 - 0.1 * j as f32
                            } else {
                                0.05 + next()
                            },
                        )
                    })
                    .collect();
                four.push(VertexWeights::from_influences(&influences).unwrap());
                eight.push(Influences8::from_influences(&influences).unwrap());
            }
            let joint_from_bind: Vec<Mat4> = rest.iter().map(|m| m.inverse()).collect();
            let vertices = joint_space(&positions, &four, &joint_from_bind);
            let only_four = SkinBounds::new(&vertices, &positions, &four, &joint_from_bind);
            let both = SkinBounds::with_eight(
                &vertices,
                &positions,
                &four,
                Some(&eight),
                &joint_from_bind,
            );
            let (first, second): (Vec<_>, Vec<_>) = eight
                .iter()
                .zip(&positions)
                .map(|(e, &p)| e.pack(p).unwrap())
                .unzip();
            let blend = prepare_blend(&positions, &four).unwrap();
            let linear = linear_palette(&world, &joint_from_bind);
            let dq = dualquat_palette(&linear);
            for mode in [BlendMode::Linear, BlendMode::DualQuat] {
                let (eight_points, four_points) = match mode {
                    BlendMode::Linear => (
                        skin_linear8(&first, &second, &linear),
                        skin_linear(&blend, &linear),
                    ),
                    _ => (
                        skin_dualquat8(&first, &second, &dq),
                        skin_dualquat(&blend, &dq),
                    ),
                };
                let inside =
                    |(lo, hi): (Vec3, Vec3), p: &Vec3| p.cmpge(lo).all() && p.cmple(hi).all();
                let held = both.world_box(mode, &world).expect("a box");
                for p in eight_points.iter().chain(&four_points) {
                    assert!(
                        inside(held, p),
                        "{mode:?} round {round}: {p} outside {held:?}"
                    );
                }
                let four_box = only_four.world_box(mode, &world).expect("a box");
                assert!(four_points.iter().all(|p| inside(four_box, p)));
                let out = eight_points.iter().filter(|p| !inside(four_box, p)).count();
                if round == 0 {
                    assert!(out > 0, "{mode:?}: the far 5th and 6th joints pull outside");
                }
                missed_by_four += out;
            }
        }
        assert!(missed_by_four > 0);
    }

    /// The dual quaternion blend as a ratio of two quadratic forms in the weights, as
    /// [`SkinBounds::world_box`] writes it: `Σ wₖwₗ A_kl(v) / Σ wₖwₗ G_kl` is the skinning.
    #[test]
    fn the_blend_is_a_ratio_of_quadratic_forms() {
        let a = DualQuat::from_rigid(&Mat4::from_rotation_translation(
            Quat::from_rotation_z(1.1),
            Vec3::new(0.5, -1.0, 2.0),
        ));
        let b = DualQuat::from_rigid(&Mat4::from_rotation_translation(
            Quat::from_axis_angle(Vec3::new(1.0, 2.0, 0.5).normalize(), -0.8),
            Vec3::new(-0.3, 0.2, 1.0),
        ));
        let parts = [a, b].map(|d| (Vec4::from_array(d.real), Vec4::from_array(d.dual)));
        let v = Vec3::new(0.7, -0.2, 1.3);
        for w in [[0.7f32, 0.3], [0.5, 0.5], [0.9, 0.1], [2.0, 1.0]] {
            let (mut num, mut den) = (Vec3::ZERO, 0.0);
            for k in 0..2 {
                for l in 0..2 {
                    let g = parts[k].0.dot(parts[l].0);
                    num += w[k] * w[l] * g * pair_map(parts[k], parts[l]).transform_point3(v);
                    den += w[k] * w[l] * g;
                }
            }
            let vertex = BlendVertex::new(
                v,
                &VertexWeights::from_influences(&[(0, w[0]), (1, w[1])]).unwrap(),
            )
            .unwrap();
            let skinned = skin_dualquat(&[vertex], &[a, b])[0];
            assert!(
                (num / den).abs_diff_eq(skinned, 1e-4),
                "{w:?}: {} vs {skinned}",
                num / den
            );
        }
    }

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
