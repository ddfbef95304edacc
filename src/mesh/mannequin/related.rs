//! Step 3: blended, but not welded. Two cones are related (their fields blend) when the way
//! between them along the bones is short for their straight distance, or when both lie in one
//! compact limb end; unrelated ones keep an empty wall between them.
//!
//! Read next: `contour.rs`, the field these rules shape.

use super::body::{Body, NO_JOINT};

/// Two cones whose bones meet at a joint within this share of the figure's size of every end
/// of both are parts of one compact limb end (the toes of a foot, the fingers of a hand, a
/// face) and always blend. The way along the bones alone does not say so: MakeHuman's toes
/// hang from the ankle on metatarsals a seventh of the height long, so the way from one toe
/// tip to the next is more than 15% of the size, and the wall kept between them cut the middle
/// toes away (joints left outside the mannequin).
const COMPACT: f32 = 0.2;

/// What the bones say about a pair of cones, whatever the points on them: either they always
/// blend, or the length along the bones between each end of one and each end of the other.
/// [`Body::unrelated`] adds the part of each cone between the point and its end. Looking this up
/// is the costly part (four common-ancestor questions), and it is the same for every sample
/// where the same two cones meet, so [`contour`](super::contour::contour) keeps the last pair's.
#[derive(Clone, Copy, Debug)]
pub(super) enum Relation {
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
    pub(super) fn relation(&self, i: usize, j: usize) -> Relation {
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
    pub(super) fn unrelated(&self, i: usize, ti: f32, ri: f32, j: usize, tj: f32, rj: f32) -> f32 {
        self.unrelated_as(self.relation(i, j), i, ti, ri, j, tj, rj)
    }

    /// [`Body::unrelated`] with the pair's [`Relation`] already known.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn unrelated_as(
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
pub(super) fn smoothstep(lo: f32, hi: f32, x: f32) -> f32 {
    let t = ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}
