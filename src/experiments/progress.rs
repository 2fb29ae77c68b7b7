//! The progress of a run: simulated ticks (or, for the claims report, experiments) done
//! against the total, which the definition's check computes before anything runs. It
//! is shown as a bar on stderr (`RunOptions::progress`) and/or reported to a callback
//! (`RunOptions::on_progress`, a [`ProgressHook`]; Python's `invdyn.run(progress=f)`).
//!
//! A run builds its [`Progress`] with [`Progress::from_options`], which honours both
//! options; [`Progress::new`] shows the bar only.

use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

use super::RunOptions;

/// One report of a run's progress to a [`ProgressHook`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProgressEvent<'a> {
    /// Work done so far, at most `total`; never smaller than in the previous report.
    pub done: u64,
    /// The work of the whole run (computed before the run starts).
    pub total: u64,
    /// What `done` and `total` count, e.g. `ticks` or `experiments`.
    pub unit: &'a str,
    /// What is being done now (e.g. the controller being run); may be empty.
    pub message: &'a str,
}

/// A callback receiving a run's progress (`RunOptions::on_progress`).
///
/// It is called on the run's threads, one call at a time and in order (`done` never
/// decreases): when `done` has grown by at least 1 % of `total` or 100 ms have passed
/// since the previous call, when the message changes, and once more with `done == total`
/// when the run's work is complete. It should return quickly and must not panic.
pub type ProgressHook = Arc<dyn Fn(&ProgressEvent<'_>) + Send + Sync>;

/// The least time between two reports, unless the work grew by 1 % of the total.
const MIN_INTERVAL: Duration = Duration::from_millis(100);

/// What the hook was last told, and the progress since.
struct HookState {
    /// Work done (may exceed `total` if a run miscounted; reports clamp it).
    done: u64,
    message: String,
    /// `done` of the last report (`None`: nothing reported yet).
    reported: Option<u64>,
    /// The message changed since the last report.
    message_changed: bool,
    /// When the last report was made.
    at: Instant,
    /// The final report was made: nothing more is reported.
    finished: bool,
}

/// A hook with the state its reports are computed from.
struct Hooked {
    hook: ProgressHook,
    total: u64,
    unit: String,
    state: Mutex<HookState>,
}

impl Hooked {
    fn lock(&self) -> MutexGuard<'_, HookState> {
        // A hook that panicked left the state consistent (it is updated before the call).
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Reports if the work grew by a step, enough time passed, the message changed or the
    /// work is complete (`force`: once more in any case, as the final report).
    fn maybe_report(&self, s: &mut HookState, force: bool) {
        if s.finished {
            return;
        }
        let done = s.done.min(self.total);
        // 1 % of the total.
        let step = (self.total / 100).max(1);
        let due = match s.reported {
            None => true,
            Some(last) => {
                s.message_changed
                    || (done == self.total && last < done)
                    || done >= last.saturating_add(step)
                    || (done > last && s.at.elapsed() >= MIN_INTERVAL)
            }
        };
        if !(due || force) {
            return;
        }
        s.reported = Some(done);
        s.message_changed = false;
        s.at = Instant::now();
        s.finished = force;
        // Called with the state locked: reports are serialised and in order.
        (self.hook)(&ProgressEvent {
            done,
            total: self.total,
            unit: &self.unit,
            message: &s.message,
        });
    }
}

/// A progress bar and/or hook, or nothing. Clones share both, so the runs of a pool can
/// all advance them.
#[derive(Clone, Default)]
pub(crate) struct Progress {
    bar: Option<ProgressBar>,
    hook: Option<Arc<Hooked>>,
}

impl Progress {
    /// A bar of `total` `unit`s (e.g. "ticks") on stderr if `show`, else nothing (no
    /// hook: runs use [`Progress::from_options`]).
    pub(crate) fn new(show: bool, total: u64, unit: &str) -> Self {
        let bar = show.then(|| {
            let p = ProgressBar::new(total);
            let template = format!(
                "{{msg}} [{{bar:30}}] {{human_pos}}/{{human_len}} {unit} ({{percent}} %, eta {{eta}})"
            );
            p.set_style(
                ProgressStyle::with_template(&template)
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            p
        });
        Self { bar, hook: None }
    }

    /// The progress of a run with `opts`: a bar on stderr if `opts.progress`, reports to
    /// `opts.on_progress` if set.
    pub(crate) fn from_options(opts: &RunOptions, total: u64, unit: &str) -> Self {
        let mut p = Self::new(opts.progress, total, unit);
        p.hook = opts.on_progress.clone().map(|hook| {
            Arc::new(Hooked {
                hook,
                total,
                unit: unit.to_string(),
                state: Mutex::new(HookState {
                    done: 0,
                    message: String::new(),
                    reported: None,
                    message_changed: false,
                    at: Instant::now(),
                    finished: false,
                }),
            })
        });
        p
    }

    /// `n` more done.
    pub(crate) fn inc(&self, n: u64) {
        if let Some(p) = &self.bar {
            p.inc(n);
        }
        if let Some(h) = &self.hook {
            let mut s = h.lock();
            s.done = s.done.saturating_add(n);
            h.maybe_report(&mut s, false);
        }
    }

    /// What is being done now.
    pub(crate) fn message(&self, what: &str) {
        if let Some(p) = &self.bar {
            p.set_message(what.to_string());
        }
        if let Some(h) = &self.hook {
            let mut s = h.lock();
            if s.message != what {
                s.message.clear();
                s.message.push_str(what);
                s.message_changed = true;
                h.maybe_report(&mut s, false);
            }
        }
    }

    /// Removes the bar (the run's table follows) and makes the hook's final report, with
    /// `done == total` (the run's work is complete); later calls report nothing.
    pub(crate) fn finish(&self) {
        if let Some(p) = &self.bar {
            p.finish_and_clear();
        }
        if let Some(h) = &self.hook {
            let mut s = h.lock();
            s.done = s.done.max(h.total);
            let complete = s.reported == Some(h.total) && !s.message_changed;
            if complete {
                s.finished = true;
            } else {
                h.maybe_report(&mut s, true);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every event seen, as (done, total, unit, message).
    type Seen = Arc<Mutex<Vec<(u64, u64, String, String)>>>;

    /// A hook recording every event.
    fn recorder() -> (ProgressHook, Seen) {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let s = seen.clone();
        let hook: ProgressHook = Arc::new(move |e: &ProgressEvent<'_>| {
            s.lock()
                .unwrap()
                .push((e.done, e.total, e.unit.to_string(), e.message.to_string()));
        });
        (hook, seen)
    }

    fn options(hook: &ProgressHook) -> RunOptions {
        RunOptions {
            on_progress: Some(hook.clone()),
            ..RunOptions::default()
        }
    }

    #[test]
    fn reports_every_percent_in_order_and_ends_at_total() {
        let (hook, seen) = recorder();
        let p = Progress::from_options(&options(&hook), 10_000, "ticks");
        p.message("PD");
        for _ in 0..10_000 {
            p.inc(1);
        }
        p.finish();
        p.inc(5);
        p.finish();
        let seen = seen.lock().unwrap();
        // The first report (the message), then one per 100 ticks (1 %), possibly a few
        // more after 100 ms pauses, never one per tick.
        assert!((101..=150).contains(&seen.len()), "{}", seen.len());
        assert_eq!(seen[0], (0, 10_000, "ticks".into(), "PD".into()));
        assert!(seen.windows(2).all(|w| w[0].0 < w[1].0), "done increases");
        assert!(seen.iter().all(|e| e.1 == 10_000 && e.3 == "PD"));
        assert_eq!(seen.last().unwrap().0, 10_000, "ends at the total, once");
    }

    #[test]
    fn final_report_at_total_even_when_miscounted() {
        let (hook, seen) = recorder();
        let p = Progress::from_options(&options(&hook), 7, "experiments");
        p.inc(3);
        p.message("claims");
        p.finish();
        let seen = seen.lock().unwrap();
        let done: Vec<u64> = seen.iter().map(|e| e.0).collect();
        assert_eq!(done, [3, 3, 7]);
        assert_eq!(seen[1].3, "claims");
        // Overshooting is clamped to the total.
        let (hook, seen) = recorder();
        let p = Progress::from_options(&options(&hook), 4, "ticks");
        p.inc(10);
        p.inc(1);
        p.finish();
        let done: Vec<u64> = seen.lock().unwrap().iter().map(|e| e.0).collect();
        assert_eq!(done, [4]);
    }

    #[test]
    fn clones_on_threads_share_one_ordered_report() {
        let (hook, seen) = recorder();
        let p = Progress::from_options(&options(&hook), 4 * 2_500, "ticks");
        std::thread::scope(|s| {
            for _ in 0..4 {
                let p = p.clone();
                s.spawn(move || {
                    for _ in 0..2_500 {
                        p.inc(1);
                    }
                });
            }
        });
        p.finish();
        let seen = seen.lock().unwrap();
        assert!(seen.windows(2).all(|w| w[0].0 < w[1].0));
        assert_eq!(seen.last().unwrap().0, 10_000);
    }

    #[test]
    fn no_hook_no_reports() {
        // `new` and options without a hook: a bar at most, and nothing else to call.
        let p = Progress::new(false, 10, "ticks");
        p.inc(10);
        p.finish();
        assert!(p.hook.is_none() && p.bar.is_none());
        let p = Progress::from_options(&RunOptions::default(), 10, "ticks");
        assert!(p.hook.is_none() && p.bar.is_none());
    }
}
