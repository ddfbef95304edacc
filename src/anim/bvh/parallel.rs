//! The optimisation of stage 3 for large files: the motion block split at line ends and parsed
//! on all cores with [`std::thread::scope`]. It handles only the regular case — one frame per
//! line, every value a plain number — and returns `None` for anything else, so that every
//! message comes from the sequential loop in [`motion`](super::motion). The tests check that it
//! gives the same values as [`parse_plain`](super::parse_plain).

use super::number::fast_prefix;

/// The fast path for large, regular files: when the motion block is one frame per line, split it
/// at line ends and parse the pieces on all cores. Any irregularity at all (a short or long line,
/// a bad value, a frame count that differs from the declared one) returns `None`, and the
/// sequential loop, which knows how to explain each of them, parses the block again.
pub(super) fn rows(block: &[u8], channels: usize, wanted: usize) -> Option<Vec<f32>> {
    const MIN_PIECE: usize = 1 << 20;
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(8);
    if threads < 2 || block.len() < 8 * MIN_PIECE {
        return None;
    }
    // Several pieces per thread, taken from a shared counter: when another program holds one
    // core, the other thread simply parses more pieces, instead of waiting for a fixed half.
    let pieces = (threads * 4).min(block.len() / MIN_PIECE);
    let mut bounds = vec![0usize];
    for k in 1..pieces {
        let guess = block.len() * k / pieces;
        let cut = block[guess..].iter().position(|&b| b == b'\n')? + guess + 1;
        if cut > *bounds.last()? {
            bounds.push(cut);
        }
    }
    bounds.push(block.len());
    let parsed = crate::anim::pieces::each(bounds.len() - 1, |k| {
        whole_rows(&block[bounds[k]..bounds[k + 1]], channels)
    });
    let mut total = 0usize;
    for piece in &parsed {
        total += piece.as_ref()?.len();
    }
    if total != wanted {
        return None;
    }
    let mut values = Vec::with_capacity(total);
    for piece in parsed {
        values.extend_from_slice(&piece?);
    }
    Some(values)
}

/// Every line of `piece` holds exactly `channels` numbers (blank lines aside), or `None`.
fn whole_rows(piece: &[u8], channels: usize) -> Option<Vec<f32>> {
    let n = piece.len();
    let mut values = Vec::with_capacity(n / 8);
    let mut i = 0;
    let mut in_line = 0usize;
    loop {
        while i < n {
            match piece[i] {
                b' ' | b'\t' => i += 1,
                b'\n' | b'\r' => {
                    if in_line != 0 && in_line != channels {
                        return None;
                    }
                    in_line = 0;
                    i += 1;
                }
                _ => break,
            }
        }
        if i >= n {
            break;
        }
        let (v, len) = fast_prefix(&piece[i..])?;
        values.push(v);
        in_line += 1;
        i += len;
    }
    (in_line == 0 || in_line == channels).then_some(values)
}
