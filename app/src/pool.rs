//! A fixed number of workers taking pieces of work in turn: how the commands that run
//! several simulators at once (each in a process of its own) share them out.

use std::sync::atomic::{AtomicUsize, Ordering};

/// `run` applied to every piece of `work` by at most `workers` threads at once, each
/// taking the next piece when it is done with one; the results in the order of `work`,
/// one for each piece.
pub fn in_turn<T: Sync, R: Send>(workers: u64, work: &[T], run: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let workers = usize::try_from(workers).unwrap_or(usize::MAX).clamp(1, work.len().max(1));
    let mut done: Vec<(usize, R)> = std::thread::scope(|scope| {
        let threads: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(piece) = work.get(i) else { return mine };
                        mine.push((i, run(piece)));
                    }
                })
            })
            .collect();
        // A worker's panic is the caller's: no result goes missing without one.
        threads.into_iter().flat_map(|t| t.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))).collect()
    });
    done.sort_by_key(|(i, _)| *i);
    done.into_iter().map(|(_, r)| r).collect()
}

#[cfg(test)]
mod tests {
    use std::collections::HashSet;
    use std::sync::Mutex;

    use super::*;

    #[test]
    fn every_piece_is_run_once_and_results_keep_the_order_of_the_work() {
        let work: Vec<u64> = (0..23).collect();
        let threads = Mutex::new(HashSet::new());
        let squares = in_turn(3, &work, |&w| {
            threads.lock().unwrap().insert(std::thread::current().id());
            std::thread::sleep(std::time::Duration::from_millis(5));
            w * w
        });
        assert_eq!(squares, work.iter().map(|w| w * w).collect::<Vec<_>>());
        let used = threads.lock().unwrap().len();
        assert!((2..=3).contains(&used), "{used} threads");
    }

    #[test]
    fn no_more_workers_than_pieces_and_none_for_no_work() {
        let threads = Mutex::new(HashSet::new());
        let out = in_turn(8, &[1, 2], |&w| {
            threads.lock().unwrap().insert(std::thread::current().id());
            w + 1
        });
        assert_eq!(out, vec![2, 3]);
        assert!(threads.lock().unwrap().len() <= 2);
        assert!(in_turn(4, &[] as &[u8], |&w| w).is_empty());
    }

    #[test]
    fn a_worker_that_panics_panics_the_caller() {
        let caught =
            std::panic::catch_unwind(|| in_turn(2, &[1, 2, 3], |&w| if w == 2 { panic!("piece {w}") } else { w }));
        assert!(caught.is_err());
    }
}
