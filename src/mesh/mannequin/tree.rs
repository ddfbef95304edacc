//! The joint tree: the lowest common ancestor of two joints and the way along the bones
//! between them, by binary lifting, in O(log n) steps whatever the depth.
//!
//! Read next: `related.rs`, which uses it to say which cones may blend.

/// The joint tree, for the way along the bones between two joints: from each up to their lowest
/// common ancestor. `up[k][j]` is joint j's ancestor 2^k generations up (binary lifting), so one
/// question costs O(log n) steps whatever the depth. (A table of every pair, filled by walking up
/// from each joint, was n² memory and cubic time on a long chain: 40 s for 4,000 joints.) Most
/// questions the mannequin asks are about two joints of one limb, one above the other; the
/// joints numbered in depth-first order (`first`, `size`) answer those in one comparison.
pub(super) struct Tree {
    /// A joint's number in depth-first order: its descendants are the next `size - 1` numbers.
    pub(super) first: Vec<u32>,
    pub(super) size: Vec<u32>,
    pub(super) depth: Vec<u32>,
    /// Length of the bones from the joint's root down to it. `f64`, so that a difference of two
    /// long sums along a chain of thousands of bones keeps the length of a short bone.
    from_root: Vec<f64>,
    pub(super) root: Vec<u32>,
    pub(super) up: Vec<Vec<u32>>,
}

impl Tree {
    pub(super) fn new(parent: &[Option<usize>], bone: impl Fn(usize) -> f32) -> Tree {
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
    pub(super) fn common(&self, i: usize, j: usize) -> Option<usize> {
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
    pub(super) fn between(&self, i: usize, j: usize) -> Option<(f32, u32)> {
        let a = self.common(i, j)?;
        let along = self.from_root[i] + self.from_root[j] - 2.0 * self.from_root[a];
        Some((
            along as f32,
            self.depth[i] + self.depth[j] - 2 * self.depth[a],
        ))
    }
}
