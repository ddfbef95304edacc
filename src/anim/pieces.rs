//! Work cut into numbered pieces and run on all cores, the pieces taken in turn from a shared
//! counter: when another program holds one core, the other threads simply take more pieces
//! instead of waiting for a fixed share. Used by the parser's parallel rows, the clip's
//! decode and bounds, and the mannequin's field (`mesh::mannequin`).

use std::sync::atomic::{AtomicUsize, Ordering};

/// `work(k)` for every piece `k` in `0..pieces`, results in order. With one piece or one core the
/// pieces run here, one after the other; the results are the same either way. A panic in `work`
/// is a bug, passed on as if it had happened here.
pub(crate) fn each<T: Send>(pieces: usize, work: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(8)
        .min(pieces);
    if threads < 2 {
        return (0..pieces).map(&work).collect();
    }
    let next = AtomicUsize::new(0);
    let mut done: Vec<(usize, T)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        if k >= pieces {
                            return mine;
                        }
                        mine.push((k, work(k)));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    done.sort_unstable_by_key(|(k, _)| *k);
    done.into_iter().map(|(_, t)| t).collect()
}
