//! The closed-mesh check: whether a mesh's back faces may be culled. Pure index arithmetic:
//! owns no Vulkan objects.

/// Whether the triangles make a closed surface whose faces all turn the same way, so that from
/// outside only front faces can be seen: every directed edge a→b of a triangle is matched by a
/// b→a of another (as often), and no triangle repeats a corner. A lone triangle, an open mesh
/// (a hole, a one-sided sheet), a flipped face or a zero-area triangle make it `false`.
///
/// The plain way to check it sorts the edges (`closed_and_consistent_by_sorting`, the test
/// oracle); this one adds up a hash of every edge and of every reversed edge and compares the
/// sums, one pass and no allocation, because it runs on every upload and a million-triangle
/// mesh should not wait a second for it. The multisets are equal exactly when the sums are,
/// except for a chance of 2⁻⁶⁴ per mesh that an open mesh's sums collide — and then it is only
/// drawn one-sided, as every mesh was before.
pub(crate) fn closed_and_consistent(indices: &[u32]) -> bool {
    // SplitMix64's finaliser: a good 64-bit mix of an ordered pair of indices.
    fn hash(a: u32, b: u32) -> u64 {
        let mut z = ((a as u64) << 32 | b as u64).wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    if indices.is_empty() {
        return false;
    }
    let (mut forward, mut backward) = (0u64, 0u64);
    for t in indices.chunks_exact(3) {
        let (a, b, c) = (t[0], t[1], t[2]);
        if a == b || b == c || c == a {
            return false;
        }
        forward = forward
            .wrapping_add(hash(a, b))
            .wrapping_add(hash(b, c))
            .wrapping_add(hash(c, a));
        backward = backward
            .wrapping_add(hash(b, a))
            .wrapping_add(hash(c, b))
            .wrapping_add(hash(a, c));
    }
    forward == backward
}

/// [`closed_and_consistent`], the plain way: sort every directed edge and look each one's
/// reverse up, counting both. The oracle the fast check is tested against.
#[cfg(test)]
fn closed_and_consistent_by_sorting(indices: &[u32]) -> bool {
    if indices.is_empty() {
        return false;
    }
    let mut edges: Vec<(u32, u32)> = Vec::new();
    for t in indices.chunks_exact(3) {
        if t[0] == t[1] || t[1] == t[2] || t[2] == t[0] {
            return false;
        }
        edges.extend([(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]);
    }
    let mut reversed: Vec<(u32, u32)> = edges.iter().map(|&(a, b)| (b, a)).collect();
    edges.sort_unstable();
    reversed.sort_unstable();
    edges == reversed
}

#[cfg(test)]
mod tests {
    use super::{closed_and_consistent, closed_and_consistent_by_sorting};

    fn both(indices: &[u32]) -> bool {
        let fast = closed_and_consistent(indices);
        assert_eq!(
            fast,
            closed_and_consistent_by_sorting(indices),
            "{indices:?}"
        );
        fast
    }

    #[test]
    fn a_closed_consistent_box_is_closed_and_a_triangle_or_a_flipped_face_is_not() {
        let (_, box_indices) =
            crate::gpu::testing::box_mesh(glam::Vec3::ZERO, glam::Vec3::ONE, 0, 0);
        assert!(both(&box_indices));
        assert!(!both(&[0, 1, 2]));
        assert!(!both(&[]));
        // One face turned round: its edges now run the same way as its neighbours'.
        let mut flipped = box_indices.clone();
        flipped.swap(0, 1);
        assert!(!both(&flipped));
        // A hole: one triangle left out.
        assert!(!both(&box_indices[3..]));
        // A zero-area triangle added (the arm mesh has one).
        let mut degenerate = box_indices.clone();
        degenerate.extend([0, 1, 1]);
        assert!(!both(&degenerate));
        // Two boxes, one drawn twice: still closed, each edge matched as often.
        let mut twice = box_indices.clone();
        twice.extend(&box_indices);
        assert!(both(&twice));
    }

    #[test]
    fn the_hashed_check_agrees_with_sorting_on_damaged_boxes() {
        let (_, base) = crate::gpu::testing::box_mesh(glam::Vec3::ZERO, glam::Vec3::ONE, 0, 0);
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..2000 {
            let mut indices = base.clone();
            // Change one to three indices to something else in 0..9 (8 corners and a stranger).
            for _ in 0..=next() % 3 {
                let i = (next() % indices.len() as u64) as usize;
                indices[i] = (next() % 9) as u32;
            }
            both(&indices);
        }
    }
}
