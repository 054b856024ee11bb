//! The MD step fused into one sweep over the chunks of particles, for the steps whose forces
//! nothing reads between the force evaluation and the integration: each chunk's pairs, and as
//! soon as every chunk up to it has its pairs, its walls and its integration. A chunk's particles
//! are then advanced while they are still in the core's cache from their pairs, instead of in a
//! later pass over all particles. It is safe because a pair sits in the row of its lower particle:
//! each chunk's pairs read and write only particles and slots of rows from their own chunk on, so
//! integrate can overwrite a chunk's particles in place ([`super::motion`]) once every chunk up to
//! it has its pairs. Every stage computes each particle as the stage-by-stage step does: the
//! results are the same bit for bit, whatever the threads and the order the chunks run in.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Runs `pairs(c)` for every chunk c of `chunks`, and `finish(c)` once `pairs` has run for every
/// chunk up to c, on every thread of the current pool; each chunk's `pairs` and `finish` run
/// once. A thread finishes what is ready before it takes the next chunk's pairs.
pub fn sweep(chunks: usize, pairs: &(dyn Fn(usize) + Sync), finish: &(dyn Fn(usize) + Sync)) {
    let paired: Vec<AtomicBool> = (0..chunks).map(|_| AtomicBool::new(false)).collect();
    // The chunks taken for their pairs, the length of the run of chunks with their pairs done
    // from the first, and the chunks taken to finish.
    let (taken, ready, finishing) = (AtomicUsize::new(0), AtomicUsize::new(0), AtomicUsize::new(0));
    rayon::broadcast(|_| loop {
        let f = finishing.load(Ordering::Acquire);
        if f >= chunks {
            return;
        }
        if f < ready.load(Ordering::Acquire) {
            if finishing.compare_exchange(f, f + 1, Ordering::AcqRel, Ordering::Relaxed).is_ok() {
                finish(f);
            }
            continue;
        }
        if taken.load(Ordering::Relaxed) >= chunks {
            std::hint::spin_loop();
            continue;
        }
        let c = taken.fetch_add(1, Ordering::AcqRel);
        if c >= chunks {
            continue;
        }
        pairs(c);
        // Extend the run of chunks done from the first as far as it goes. Sequentially
        // consistent: of two threads that mark neighbouring chunks at once, one must see the
        // other's mark, or the run would stop short for good.
        paired[c].store(true, Ordering::SeqCst);
        loop {
            let r = ready.load(Ordering::SeqCst);
            if r >= chunks || !paired[r].load(Ordering::SeqCst) {
                break;
            }
            let _ = ready.compare_exchange(r, r + 1, Ordering::SeqCst, Ordering::SeqCst);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn each_chunk_is_finished_once_after_its_pairs_and_all_before_it() {
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let chunks = 97;
            let log = Mutex::new(vec![]);
            let done: Vec<AtomicBool> = (0..chunks).map(|_| AtomicBool::new(false)).collect();
            pool.install(|| {
                sweep(
                    chunks,
                    &|c| {
                        assert!(!done[c].swap(true, Ordering::SeqCst), "pairs of chunk {c} twice");
                        log.lock().unwrap().push(('p', c));
                    },
                    &|c| {
                        assert!(done[..=c].iter().all(|d| d.load(Ordering::SeqCst)), "chunk {c} finished before the pairs up to it");
                        log.lock().unwrap().push(('f', c));
                    },
                )
            });
            let log = log.into_inner().unwrap();
            for kind in ['p', 'f'] {
                let mut seen: Vec<usize> = log.iter().filter(|e| e.0 == kind).map(|e| e.1).collect();
                seen.sort();
                assert_eq!(seen, (0..chunks).collect::<Vec<_>>(), "{threads} threads: every chunk once ({kind})");
            }
        }
    }
}
