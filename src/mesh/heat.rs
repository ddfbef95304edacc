//! Automatic weights for any mesh: **bone heat** (Baran & Popović, "Automatic Rigging and
//! Animation of 3D Characters", SIGGRAPH 2007, the method behind Blender's "With Automatic
//! Weights" and `--bind smooth`).
//!
//! Think of each bone as a heater glued inside the skin. A vertex is warmed by the bone nearest
//! to it, strongly when that bone is close, and heat spreads over the surface. The steady
//! temperature of bone `b` at every vertex is its weight:
//!
//! ```text
//! (−Δ + H) · w_b = H · p_b
//! ```
//!
//! - `Δ` is the surface Laplacian, from the cotangent formula:
//!   `(Δf)_i = 1/A_i · Σ_j ½(cot α_ij + cot β_ij)(f_j − f_i)`, with `A_i` a third of the area
//!   of the triangles around vertex `i` and `α_ij`, `β_ij` the angles opposite edge `ij`.
//!   Spreading is what makes the weights smooth across a joint.
//! - `H` is diagonal: `H_ii = c / d_i²`, with `d_i` the distance from vertex `i` to its nearest
//!   bone and `c = 1` (Pinocchio's value): near bones pin the weights hard, far ones softly.
//! - `p_b,i` is 1 when bone `b` is vertex `i`'s nearest (shared `1/k` between `k` bones at the
//!   same distance), else 0.
//!
//! Multiplied by the diagonal of areas `A`, the system is `(L + A·H) · w_b = A·H · p_b`, with
//! `L` the symmetric, positive semidefinite cotangent matrix: symmetric positive definite (each
//! piece has some `H_ii > 0`), so one sparse Cholesky factorisation per piece serves every bone,
//! and each bone is one pair of triangular solves. The weights of all bones at a vertex sum to 1
//! by construction (the sum solves the same system with `p = 1`, whose solution is 1).
//!
//! **Visibility.** Pinocchio also asks that the bone be *visible* from the vertex (the segment
//! from the vertex to the bone must not leave the body), so that an arm vertex that happens to
//! lie nearer a rib than its own bone is not warmed by the rib. This implementation does **not**
//! test visibility: every vertex is heated by its nearest bone, whatever lies between. Where that
//! matters (a hand resting on a thigh in the rest pose), the heat of the wrong bone spreads into
//! the vertices it reaches first; bodies in a T- or A-pose, with limbs apart, are mostly spared.
//!
//! **Pieces.** A mesh may be several disconnected pieces (a body and its eyes, a robot's
//! plates). Heat does not flow between pieces, so each connected piece is its own system, solved
//! alone. A vertex in no triangle (or only in degenerate ones) has no surface to spread heat on:
//! it is bound rigidly to its nearest bone and counted.
//!
//! **The solver.** `faer`'s sparse Cholesky (`sp_cholesky`): pure Rust (nothing to install,
//! builds on stable), maintained, with a fill-reducing (AMD) ordering and supernodal
//! factorisation, so a 20,000-vertex body factors in milliseconds. `sprs` needs a second crate
//! (`sprs-ldl`) with only a bandwidth ordering, and `nalgebra-sparse`'s Cholesky has no
//! fill-reducing ordering at all. faer is also most of the CPU half's dependency tree, so it is
//! behind the `heat` feature (the program turns it on): without it [`weights`] answers
//! [`HeatError::Unavailable`], and everything else here (the budgets, the error) still builds, so
//! code that offers bone heat compiles either way.

#[cfg(feature = "heat")]
use faer::linalg::solvers::Solve;
#[cfg(feature = "heat")]
use faer::sparse::{SparseColMat, Triplet};
#[cfg(feature = "heat")]
use faer::{Mat, Side};
#[cfg(feature = "heat")]
use glam::DVec3;
use glam::Mat4;

use super::bind::VertexWeights;
#[cfg(feature = "heat")]
use super::bind::{nearest_segment, segments, Segment};
use super::obj::Mesh;
use super::Result;
use crate::anim::Skeleton;

/// Pinocchio's heat constant `c` in `H_ii = c / d_i²`.
#[cfg(feature = "heat")]
pub(crate) const HEAT: f64 = 1.0;

/// The most vertices bone heat takes: a vertex budget, checked before anything is allocated.
///
/// What a vertex costs, measured (`/usr/bin/time -f %M vkskin bind walk.bvh --bind smooth
/// --detail N` against `--bind nearest`, on the walk's 21 joints): 1.35 KB a vertex at 48,562
/// vertices, 1.64 KB at 194,480, 1.72 KB at 776,000, growing slowly as the factor's fill-in
/// does (the issue's 1.96M vertices took 4.0 GB). Of that, 16 bytes per vertex and heating
/// joint are the dense right-hand sides and solutions ([`DENSE_BYTES`]); the rest is the sparse
/// matrix, its Cholesky factor and the per-vertex heat. A million vertices is then about 2 GB
/// on a CMU skeleton (31 joints) and 4 GB on MakeHuman's 163: room to spare on a 24 GB
/// machine, and 15 to 20 s of solving. A body needs far fewer (MakeHuman's has 13,380; a
/// million-vertex mesh is a scan, whose weights are better made in a modelling program).
pub const MAX_VERTICES: usize = 1_000_000;

/// Bytes per vertex besides the dense columns, rounded up from the measurements of
/// [`MAX_VERTICES`].
pub const SPARSE_BYTES: usize = 2048;

/// Bytes per vertex and heating joint: one `f64` of the right-hand side, one of the solution.
pub const DENSE_BYTES: usize = 16;

/// The most memory one piece's solve may take, by [`SPARSE_BYTES`] and [`DENSE_BYTES`]: a
/// skeleton of many joints makes the dense columns the larger part (a piece of 100,000
/// vertices heated by 10,000 joints would need 16 GB).
pub const MAX_BYTES: usize = 4 << 30;

/// Why bone heat refused a mesh, or could not solve it. The texts state the problem and the way
/// round it in the library's terms; the program adds its flags (`--bind smooth`, `--bind
/// nearest`) to them, so no command-line flag is named here.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HeatError {
    /// This build of vkskin has no bone heat: it was built without the `heat` feature.
    #[error(
        "bone heat is not built in (vkskin was built without its `heat` feature); bind to the \
         nearest bones, or with weights made elsewhere"
    )]
    Unavailable,
    /// More vertices than [`MAX_VERTICES`], refused before anything of the mesh's size is
    /// allocated.
    #[error(
        "{vertices} vertices, more than bone heat takes ({MAX_VERTICES}; it needs at least 2 KB \
         of memory a vertex)"
    )]
    TooManyVertices {
        /// The mesh's vertex count.
        vertices: usize,
    },
    /// One connected piece whose solve would need more than [`MAX_BYTES`].
    #[error(
        "a piece of {vertices} vertices heated by {joints} joints would need about {:.1} GB, \
         more than bone heat's {} GB",
        *bytes as f64 / f64::from(1u32 << 30),
        MAX_BYTES >> 30
    )]
    TooMuchMemory {
        /// The piece's vertices.
        vertices: usize,
        /// The joints whose bones heat some vertex of the piece.
        joints: usize,
        /// The estimated memory, by [`SPARSE_BYTES`] and [`DENSE_BYTES`].
        bytes: usize,
    },
    /// A piece whose system could not be solved (triangles so thin that rounding breaks the
    /// factorisation).
    #[error("piece {piece} of the mesh ({vertices} vertices) could not be solved: {reason}")]
    Unsolved {
        /// The piece's number, in the order of its first vertex.
        piece: usize,
        /// The piece's vertices.
        vertices: usize,
        /// What went wrong, in words.
        reason: String,
    },
}

/// Bone heat without its solver (a build without the `heat` feature): always
/// [`HeatError::Unavailable`].
#[cfg(not(feature = "heat"))]
pub fn weights(_mesh: &Mesh, _skeleton: &Skeleton, _rest_world: &[Mat4]) -> Result<HeatWeights> {
    Err(HeatError::Unavailable.into())
}

/// The weights [`weights`] found, and what it had to work around.
#[derive(Clone, Debug, PartialEq)]
pub struct HeatWeights {
    /// Per vertex, in the mesh's `v` order: the four largest heat weights, renormalised.
    pub weights: Vec<VertexWeights>,
    /// The connected pieces solved, each alone.
    pub pieces: usize,
    /// Vertices in no (non-degenerate) triangle: bound rigidly to the nearest bone.
    pub isolated: usize,
}

/// Bone-heat weights for every vertex of `mesh`, from the rest pose `rest_world` (in the mesh's
/// frame, as [`super::bind::bind`] takes it).
#[cfg(feature = "heat")]
pub fn weights(mesh: &Mesh, skeleton: &Skeleton, rest_world: &[Mat4]) -> Result<HeatWeights> {
    if skeleton.is_empty() {
        return Err(super::MeshError::Bind("the skeleton has no joints".into()));
    }
    let n = mesh.positions.len();
    // The vertex budget, before anything of the size of the mesh is allocated.
    if n > MAX_VERTICES {
        return Err(HeatError::TooManyVertices { vertices: n }.into());
    }
    let segs = segments(skeleton, rest_world);
    let heat = nearest_bones(mesh, skeleton.len(), &segs);
    let (laplacian, area) = cotangent_laplacian(mesh);

    // Pieces: vertices joined by non-degenerate triangles (union–find).
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn root(parent: &mut [u32], mut v: u32) -> u32 {
        while parent[v as usize] != v {
            parent[v as usize] = parent[parent[v as usize] as usize];
            v = parent[v as usize];
        }
        v
    }
    for &(i, j, _) in &laplacian {
        let (a, b) = (root(&mut parent, i), root(&mut parent, j));
        if a != b {
            parent[a.max(b) as usize] = a.min(b);
        }
    }
    let mut piece_of_root = vec![u32::MAX; n];
    let mut pieces: Vec<Vec<u32>> = Vec::new();
    let mut isolated = 0;
    let mut out: Vec<Option<VertexWeights>> = vec![None; n];
    for v in 0..n as u32 {
        if area[v as usize] <= 0.0 {
            isolated += 1;
            out[v as usize] = Some(VertexWeights::rigid(heat[v as usize].joints[0].0));
            continue;
        }
        let r = root(&mut parent, v) as usize;
        if piece_of_root[r] == u32::MAX {
            piece_of_root[r] = pieces.len() as u32;
            pieces.push(Vec::new());
        }
        pieces[piece_of_root[r] as usize].push(v);
    }

    // Off-diagonal entries by piece (both ends of an edge lie in the same piece).
    let mut local = vec![u32::MAX; n];
    let mut entries: Vec<Vec<(u32, u32, f64)>> = vec![Vec::new(); pieces.len()];
    for verts in &pieces {
        for (k, &v) in verts.iter().enumerate() {
            local[v as usize] = k as u32;
        }
    }
    for &(i, j, w) in &laplacian {
        let r = root(&mut parent, i) as usize;
        let p = piece_of_root[r] as usize;
        entries[p].push((local[i as usize], local[j as usize], w));
    }

    // The memory budget, piece by piece (they are solved one after the other), before the
    // piece's matrix is made: its dense columns grow with the joints that heat it.
    let mut heating = vec![false; skeleton.len()];
    for verts in &pieces {
        heating.iter_mut().for_each(|h| *h = false);
        for &v in verts {
            for &(j, _) in &heat[v as usize].joints {
                heating[j as usize] = true;
            }
        }
        let joints = heating.iter().filter(|&&h| h).count();
        let bytes = verts
            .len()
            .saturating_mul(SPARSE_BYTES.saturating_add(DENSE_BYTES.saturating_mul(joints)));
        if bytes > MAX_BYTES {
            return Err(HeatError::TooMuchMemory {
                vertices: verts.len(),
                joints,
                bytes,
            }
            .into());
        }
    }
    for (p, verts) in pieces.iter().enumerate() {
        solve_piece(verts, &entries[p], &area, &heat, &mut out).map_err(|reason| {
            HeatError::Unsolved {
                piece: p,
                vertices: verts.len(),
                reason,
            }
        })?;
    }
    Ok(HeatWeights {
        weights: out
            .into_iter()
            .map(|w| w.expect("every vertex is isolated or in a piece"))
            .collect(),
        pieces: pieces.len(),
        isolated,
    })
}

#[cfg(feature = "heat")]
/// A vertex's heat source: `H_ii`, and the joints of its nearest bones with their share of `p`.
#[derive(Clone, Debug)]
struct Heat {
    h: f64,
    joints: Vec<(u32, f64)>,
}

#[cfg(feature = "heat")]
/// Per vertex: the nearest bones (all within a relative 1e-4 of the nearest distance share the
/// heat) and `H_ii = c / d²`. A vertex on a bone is treated as `1e-4 · mesh size` away, so `H`
/// stays finite.
fn nearest_bones(mesh: &Mesh, joints: usize, segs: &[Segment]) -> Vec<Heat> {
    let floor = (1e-4 * mesh.size() as f64).max(f64::MIN_POSITIVE);
    let mut per_joint = vec![f32::INFINITY; joints];
    mesh.positions
        .iter()
        .map(|&p| {
            per_joint.iter_mut().for_each(|d| *d = f32::INFINITY);
            for s in segs {
                let d = s.distance_squared(p);
                let slot = &mut per_joint[s.joint as usize];
                *slot = slot.min(d);
            }
            let best = nearest_segment(segs, p).1 as f64;
            let limit = best * (1.0 + 1e-4) * (1.0 + 1e-4);
            let near: Vec<u32> = (0..joints as u32)
                .filter(|&j| (per_joint[j as usize] as f64) <= limit)
                .collect();
            let share = 1.0 / near.len() as f64;
            let d = best.sqrt().max(floor);
            Heat {
                h: HEAT / (d * d),
                joints: near.into_iter().map(|j| (j, share)).collect(),
            }
        })
        .collect()
}

#[cfg(feature = "heat")]
/// The cotangent matrix `L` as off-diagonal edge weights `(i, j, ½(cot α + cot β))` (one entry
/// per triangle side, `i < j`; duplicates are summed later), and every vertex's area `A_i` (a
/// third of its triangles' areas). Degenerate triangles (no area to speak of) are skipped.
fn cotangent_laplacian(mesh: &Mesh) -> (Vec<(u32, u32, f64)>, Vec<f64>) {
    let mut area = vec![0.0f64; mesh.positions.len()];
    let mut edges = Vec::with_capacity(mesh.triangles.len() * 3);
    let size = mesh.size() as f64;
    let tiny = (1e-12 * size * size).max(f64::MIN_POSITIVE);
    for tri in &mesh.triangles {
        let p = tri.map(|i| mesh.positions[i as usize].as_dvec3());
        let twice_area = (p[1] - p[0]).cross(p[2] - p[0]).length();
        if twice_area <= tiny || tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
            continue;
        }
        for k in 0..3 {
            area[tri[k] as usize] += twice_area / 6.0;
            // The side opposite corner k, and the cotangent of the angle at k.
            let (i, j) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
            let cot = cotangent(p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
            edges.push((i.min(j), i.max(j), 0.5 * cot));
        }
    }
    (edges, area)
}

#[cfg(feature = "heat")]
/// The cotangent of the angle at `corner` between the sides to `a` and `b`.
fn cotangent(corner: DVec3, a: DVec3, b: DVec3) -> f64 {
    let (u, v) = (a - corner, b - corner);
    u.dot(v) / u.cross(v).length()
}

#[cfg(feature = "heat")]
/// One piece: `(L + A·H) · W = A·H · P` for every joint that heats some vertex of the piece,
/// one factorisation, all right-hand sides at once; then each vertex's four largest weights.
fn solve_piece(
    verts: &[u32],
    edges: &[(u32, u32, f64)],
    area: &[f64],
    heat: &[Heat],
    out: &mut [Option<VertexWeights>],
) -> std::result::Result<(), String> {
    let n = verts.len();
    // The joints heating this piece, numbered as columns.
    let mut column_of: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
    let mut columns: Vec<u32> = Vec::new();
    for &v in verts {
        for &(j, _) in &heat[v as usize].joints {
            column_of.entry(j).or_insert_with(|| {
                columns.push(j);
                columns.len() - 1
            });
        }
    }
    // The matrix: −w on both off-diagonals of each edge, +w twice on the diagonal, A·H on it.
    let mut triplets: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(edges.len() * 2 + n);
    let mut diagonal: Vec<f64> = verts
        .iter()
        .map(|&v| area[v as usize] * heat[v as usize].h)
        .collect();
    for &(i, j, w) in edges {
        triplets.push(Triplet::new(i as usize, j as usize, -w));
        triplets.push(Triplet::new(j as usize, i as usize, -w));
        diagonal[i as usize] += w;
        diagonal[j as usize] += w;
    }
    for (k, &d) in diagonal.iter().enumerate() {
        triplets.push(Triplet::new(k, k, d));
    }
    let matrix = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &triplets)
        .map_err(|_| "its matrix could not be built".to_string())?;
    // Cholesky fails on a piece whose matrix is not positive definite: in exact arithmetic
    // it always is, but a triangle so thin that it is nearly a line has cotangent weights so
    // large that rounding leaves a pivot at zero or below. That is the mesh's shape, not a
    // bug the user can report usefully: say it in words (faer's `NonPositivePivot { index }`
    // means nothing to them), and the way round it.
    let cholesky = matrix.sp_cholesky(Side::Lower).map_err(|_| {
        "it has triangles so thin (degenerate) that bone heat cannot solve for it".to_string()
    })?;
    let rhs = {
        let mut b = Mat::<f64>::zeros(n, columns.len());
        for (k, &v) in verts.iter().enumerate() {
            let h = &heat[v as usize];
            for &(j, share) in &h.joints {
                b[(k, column_of[&j])] = area[v as usize] * h.h * share;
            }
        }
        b
    };
    let w = cholesky.solve(&rhs);
    let mut influences: Vec<(u32, f32)> = Vec::with_capacity(columns.len());
    for (k, &v) in verts.iter().enumerate() {
        influences.clear();
        influences.extend(
            columns
                .iter()
                .enumerate()
                .map(|(c, &j)| (j, w[(k, c)] as f32)),
        );
        out[v as usize] = Some(
            VertexWeights::from_influences(&influences)
                .unwrap_or_else(|| VertexWeights::rigid(heat[v as usize].joints[0].0)),
        );
    }
    Ok(())
}
