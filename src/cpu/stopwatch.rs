//! Wall-clock time per stage of the CPU step, the twin of the GPU's timestamps
//! (`src/gpu/profiler.rs`): off unless switched on, and then read and reset by
//! [`Stopwatch::take`]. Stage names are the kernels' (`src/cpu/<stage>.rs`).

use std::sync::Mutex;
use std::time::{Duration, Instant};

#[derive(Default)]
pub struct Stopwatch {
    on: bool,
    /// Time per stage, in the order the stages first ran (behind a lock so that the stages
    /// that only read the engine can be timed too).
    totals: Mutex<Vec<(&'static str, Duration)>>,
}

impl Stopwatch {
    pub fn set_enabled(&mut self, on: bool) {
        self.on = on;
    }

    /// The start of a stage, when timing is on.
    pub fn start(&self) -> Option<Instant> {
        self.on.then(Instant::now)
    }

    /// Adds the time since `start` to `stage`.
    pub fn stop(&self, stage: &'static str, start: Option<Instant>) {
        let Some(t0) = start else { return };
        let dt = t0.elapsed();
        let mut totals = self.totals.lock().expect("not poisoned");
        match totals.iter_mut().find(|(s, _)| *s == stage) {
            Some((_, total)) => *total += dt,
            None => totals.push((stage, dt)),
        }
    }

    /// Milliseconds per stage since timing was switched on or last taken.
    pub fn take(&self) -> Vec<(String, f64)> {
        std::mem::take(&mut *self.totals.lock().expect("not poisoned")).into_iter().map(|(s, d)| (s.to_string(), 1e3 * d.as_secs_f64())).collect()
    }
}
