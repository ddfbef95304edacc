//! Step 4: the blended distance field sampled on a grid, one z-slab at a time (the slabs'
//! fields made on all cores), and marching cubes over it into a closed mesh.
//!
//! Read next: `cells.rs`, what marching cubes does inside one cell.

use glam::Vec3;

use super::body::Body;
use super::cells::{Contour, CORNER, EDGES};
use super::cone::{blend_width, Cone};
use super::related::Relation;
use crate::mesh::obj::Mesh;

/// Smooth minimum of `a` and `b` over a width `k` (polynomial, as in Quílez's
/// "smooth minimum"): `min(a, b)` where they differ by more than `k`, rounder in between.
fn smin(a: f32, b: f32, k: f32) -> f32 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// A cone with the grid box it can change.
struct Placed {
    pub(super) cone: Cone,
    blend: f32,
    pub(super) lo: [usize; 3],
    pub(super) hi: [usize; 3],
}

/// The widest wall between unrelated parts, in grid spacings of field value (the field grows
/// by up to two per unit across a wall, so about two cells of space: enough that no cell has
/// inside corners on both sides, which would join the pieces at a vertex).
pub(super) const WALL: f32 = 4.0;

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
pub(super) fn contour(body: &Body, h: f32, full: bool) -> Mesh {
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
