//! Data parallelism over index ranges on scoped threads (no pool): the
//! results come back in range order, so a parallel pass gives exactly what
//! the serial one would.

use std::ops::Range;

/// Threads to use: the machine's, at most `n / min_per_thread`, at least 1.
pub fn threads_for(n: usize, min_per_thread: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    cores.min(n / min_per_thread.max(1)).max(1)
}

/// `f` over contiguous ranges covering `0..n`, one per thread, in order.
pub fn map_ranges<T: Send>(n: usize, min_per_thread: usize, f: impl Fn(Range<usize>) -> T + Sync) -> Vec<T> {
    let t = threads_for(n, min_per_thread);
    if t == 1 {
        return vec![f(0..n)];
    }
    let per = n.div_ceil(t);
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..t)
            .map(|k| {
                let f = &f;
                s.spawn(move || f(k * per..((k + 1) * per).min(n)))
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("a worker thread panicked")).collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_cover_everything_once_in_order() {
        for n in [0, 1, 7, 100_003] {
            let parts = map_ranges(n, 10, |r| r.collect::<Vec<_>>());
            let all: Vec<usize> = parts.into_iter().flatten().collect();
            assert_eq!(all, (0..n).collect::<Vec<_>>());
        }
    }
}
