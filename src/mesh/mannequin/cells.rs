//! Marching cubes inside one cell: the surface read from the cell's faces, the one ambiguous
//! face always read the same way (inside corners joined) so that neighbours agree, and the
//! polygons fanned into triangles wound outwards.
//!
//! Read next: `groups.rs`.

use glam::Vec3;

/// The surface being made: vertices and triangles.
pub(super) struct Contour {
    pub(super) positions: Vec<Vec3>,
    pub(super) triangles: Vec<[u32; 3]>,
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
    pub(super) fn cell(
        &mut self,
        v: &[f32; 8],
        vertex: &mut impl FnMut(usize, &mut Vec<Vec3>) -> u32,
    ) {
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
pub(super) const CORNER: [Vec3; 8] = [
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
pub(super) const EDGES: [(usize, usize); 12] = [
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
