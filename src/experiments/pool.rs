//! Bounded parallelism for every parallel runner of the experiments (`--seeds K`, the
//! runs of a chapter-6 experiment, the experiments of `thesis-claims`).
//!
//! [`in_parallel`] queues its jobs and runs them on at most [`pool_size`] threads: the
//! calling thread itself and up to `pool_size - 1` helpers. Helper threads are counted
//! process-wide, so nested pools (a `thesis-claims` job running a chapter-6 experiment
//! whose runs are themselves parallel) never hold more than
//! `available_parallelism() - 1` helpers in all: a pool that finds no free helper runs
//! its jobs on its own thread, one after the other. Results come back in job order and,
//! because every job owns everything it computes with, they do not depend on the pool
//! size or on scheduling.

use std::cell::Cell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use super::ExperimentError;

/// Helper threads currently running pool jobs, process-wide.
static HELPERS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// The pool size asked for on this thread (0: [`available`]).
    static REQUESTED: Cell<usize> = const { Cell::new(0) };
}

/// The number of threads the machine can run at once
/// (`std::thread::available_parallelism`, 1 if unknown): the largest pool.
pub fn available() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The pool size on this thread: the size set by [`with_pool_size`] (at most
/// [`available`]), or [`available`].
pub fn pool_size() -> usize {
    let a = available();
    match REQUESTED.with(Cell::get) {
        0 => a,
        r => r.min(a),
    }
}

/// Runs `f` with pools of at most `threads` threads (0: [`available`]; more than
/// [`available`] is capped to it) on this thread and on every helper its pools start.
/// Results do not depend on the size; this exists to show that, and to run serially.
pub fn with_pool_size<R>(threads: usize, f: impl FnOnce() -> R) -> R {
    let before = REQUESTED.with(|c| c.replace(threads));
    struct Restore(usize);
    impl Drop for Restore {
        fn drop(&mut self) {
            REQUESTED.with(|c| c.set(self.0));
        }
    }
    let _restore = Restore(before);
    f()
}

/// Reserves up to `wanted` helper slots of the process-wide `limit`; returns how many.
fn reserve(wanted: usize, limit: usize) -> usize {
    let mut cur = HELPERS.load(Ordering::Relaxed);
    loop {
        let take = wanted.min(limit.saturating_sub(cur));
        if take == 0 {
            return 0;
        }
        match HELPERS.compare_exchange_weak(cur, cur + take, Ordering::AcqRel, Ordering::Relaxed) {
            Ok(_) => return take,
            Err(now) => cur = now,
        }
    }
}

/// Runs the jobs on a pool of at most [`pool_size`] threads and returns their results in
/// job order, or the first error in that order (once a job fails, jobs not yet started
/// are skipped; every job before the failing one has started, so which error is returned
/// does not depend on the pool). A job that panics is an error naming `what`.
pub fn in_parallel<T: Send>(
    what: &str,
    jobs: Vec<impl FnOnce() -> Result<T, ExperimentError> + Send>,
) -> Result<Vec<T>, ExperimentError> {
    let n = jobs.len();
    let requested = REQUESTED.with(Cell::get);
    let wanted = pool_size().min(n).saturating_sub(1);
    let helpers = reserve(wanted, available().saturating_sub(1));
    let queue: Vec<Mutex<Option<_>>> = jobs.into_iter().map(|j| Mutex::new(Some(j))).collect();
    let results: Vec<Mutex<Option<Result<T, ExperimentError>>>> =
        (0..n).map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let work = || {
        loop {
            if failed.load(Ordering::Acquire) {
                break;
            }
            let i = next.fetch_add(1, Ordering::AcqRel);
            if i >= n {
                break;
            }
            let job = queue[i].lock().unwrap_or_else(|p| p.into_inner()).take();
            let Some(job) = job else { continue };
            let r = catch_unwind(AssertUnwindSafe(job))
                .unwrap_or_else(|_| Err(ExperimentError::Config(format!("{what} panicked"))));
            if r.is_err() {
                failed.store(true, Ordering::Release);
            }
            *results[i].lock().unwrap_or_else(|p| p.into_inner()) = Some(r);
        }
    };
    std::thread::scope(|s| {
        for _ in 0..helpers {
            s.spawn(|| {
                REQUESTED.with(|c| c.set(requested));
                work();
            });
        }
        work();
    });
    HELPERS.fetch_sub(helpers, Ordering::AcqRel);
    let mut out = Vec::with_capacity(n);
    for r in results {
        match r.into_inner().unwrap_or_else(|p| p.into_inner()) {
            Some(Ok(v)) => out.push(v),
            Some(Err(e)) => return Err(e),
            // Skipped after an earlier failure (which the loop has returned).
            None => {
                return Err(ExperimentError::Config(format!(
                    "{what} was not run after an earlier failure"
                )));
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// Jobs that record how many of them run at once.
    fn jobs(
        k: usize,
        active: &AtomicUsize,
        peak: &AtomicUsize,
    ) -> Vec<impl FnOnce() -> Result<usize, ExperimentError> + Send> {
        (0..k)
            .map(|i| {
                move || {
                    let now = active.fetch_add(1, Ordering::SeqCst) + 1;
                    peak.fetch_max(now, Ordering::SeqCst);
                    std::thread::sleep(Duration::from_millis(5));
                    active.fetch_sub(1, Ordering::SeqCst);
                    if i == 13 {
                        Err(ExperimentError::Config(format!("job {i} failed")))
                    } else {
                        Ok(i * i)
                    }
                }
            })
            .collect()
    }

    #[test]
    fn at_most_the_pool_runs_at_once_and_results_keep_their_order() {
        for size in [1, 2, available()] {
            let (active, peak) = (AtomicUsize::new(0), AtomicUsize::new(0));
            let r = with_pool_size(size, || in_parallel("a job", jobs(12, &active, &peak)));
            assert_eq!(r.unwrap(), (0..12).map(|i| i * i).collect::<Vec<_>>());
            let p = peak.load(Ordering::SeqCst);
            assert!(
                p >= 1 && p <= size.min(available()),
                "size {size}: peak {p}"
            );
        }
        // 40 jobs, far more than the cores: never more than `available()` at once.
        let (active, peak) = (AtomicUsize::new(0), AtomicUsize::new(0));
        let e = in_parallel("a job", jobs(40, &active, &peak)).unwrap_err();
        assert!(e.to_string().contains("job 13 failed"), "{e}");
        assert!(peak.load(Ordering::SeqCst) <= available());
    }

    #[test]
    fn a_panicking_job_is_an_error() {
        let jobs: Vec<Box<dyn FnOnce() -> Result<u8, ExperimentError> + Send>> =
            vec![Box::new(|| Ok(1)), Box::new(|| panic!("deliberate"))];
        let e = in_parallel("a test job", jobs).unwrap_err();
        assert!(e.to_string().contains("a test job panicked"), "{e}");
    }
}
