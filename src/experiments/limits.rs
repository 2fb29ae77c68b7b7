//! Documented limits of the experiment definitions, and the checks every runner applies
//! to a definition, whole, before anything is simulated or allocated.
//!
//! Every rate must be finite and in `(0, MAX_RATE_HZ]`, every duration finite and
//! positive. Durations become ticks of the 1 kHz loop with checked arithmetic: one
//! tabulated trajectory (a cycle of a figure-8, PE or asterisk, a motor-babbling run)
//! may last at most [`MAX_TRAJECTORY_S`], and everything one run of an experiment
//! simulates (one seed; every controller, condition and cycle together) at most
//! [`MAX_SIMULATED_TICKS`] ticks. `--seeds` is at most [`MAX_SEEDS`]; GP capacities in
//! definitions at most [`MAX_GP_CAPACITY`].

use super::ExperimentError;

/// The control period of every experiment, s (1 kHz).
pub const DT: f64 = 1e-3;

/// Largest learner or background rate in a definition, Hz: the loop rate. One training
/// sample arrives per tick of the 1 kHz loop, so a faster rate can never update more
/// often.
pub const MAX_RATE_HZ: f64 = 1000.0;

/// Most ticks of the 1 kHz loop one run of an experiment may simulate (one seed, every
/// stage together): 1e8 ticks, 27.8 simulated hours. The longest shipped definition
/// (`ch6-payload`: six learners' runs of 50 to 100 cycles of 8 s and three FF runs)
/// simulates about 3.3 million ticks; the limit leaves a factor of 30 for edited copies
/// while refusing durations that would run for days (`extra = 1e9` was one tick per
/// millisecond of 31 years).
pub const MAX_SIMULATED_TICKS: u64 = 100_000_000;

/// Longest tabulated trajectory, s (600,000 samples at 1 kHz). Trajectories are stored
/// sample by sample (`q`, `qd`, `qdd`: 86 MB for a 6-joint arm at this length) and task
/// paths are converted by one IK solve per sample, so the length is checked before
/// anything is tabulated. The shipped cycles last 4 to 8 s and the longest babbling run
/// 50 s.
pub const MAX_TRAJECTORY_S: f64 = 600.0;

/// Shortest cycle of a periodic trajectory, s (10 ticks): the task-space conversion needs
/// several samples per cycle, and a shorter cycle is no motion an arm can follow.
pub const MIN_CYCLE_S: f64 = 0.01;

/// Largest `--seeds K`. Every seed is a whole run, and the mean and standard deviation
/// the table prints at two decimals settle long before 100 runs (the standard error of
/// the mean is a tenth of the spread at K = 100).
pub const MAX_SEEDS: usize = 100;

/// Largest GP capacity (SOGP basis vectors, SPGP pseudo-inputs) in a definition. The
/// thesis uses 35; an update costs `O(M^2)` and the cost clock of the experiments
/// charges every update the same 50 us, which stops meaning anything long before
/// `M = 1000`.
pub const MAX_GP_CAPACITY: usize = 1000;

/// Largest number of harmonics of the PE trajectory (4.2) (`pe_harmonics`): each sample
/// sums that many terms.
pub const MAX_PE_HARMONICS: u32 = 100;

pub(crate) fn bad(msg: impl Into<String>) -> ExperimentError {
    ExperimentError::Config(msg.into())
}

/// `v` is finite.
pub(crate) fn finite(key: &str, v: f64) -> Result<f64, ExperimentError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(bad(format!("`{key}` must be finite, got {v}")))
    }
}

/// `v` is finite and > 0.
pub(crate) fn positive(key: &str, v: f64) -> Result<f64, ExperimentError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(bad(format!("`{key}` must be finite and positive, got {v}")))
    }
}

/// `v` is finite and >= 0.
pub(crate) fn non_negative(key: &str, v: f64) -> Result<f64, ExperimentError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(bad(format!(
            "`{key}` must be finite and non-negative, got {v}"
        )))
    }
}

/// Every value finite.
pub(crate) fn all_finite(key: &str, v: &[f64]) -> Result<(), ExperimentError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(bad(format!("`{key}[{i}]` must be finite, got {}", v[i]))),
        None => Ok(()),
    }
}

/// A rate in `(0, MAX_RATE_HZ]`.
pub(crate) fn rate(key: &str, hz: f64) -> Result<f64, ExperimentError> {
    if hz.is_finite() && hz > 0.0 && hz <= MAX_RATE_HZ {
        Ok(hz)
    } else {
        Err(bad(format!(
            "`{key}` must be a rate in (0, {MAX_RATE_HZ}] Hz (MAX_RATE_HZ, the loop rate), got {hz}"
        )))
    }
}

/// `quick_divisor`: finite and at least 1.
pub(crate) fn quick_divisor(v: f64) -> Result<f64, ExperimentError> {
    if v.is_finite() && v >= 1.0 {
        Ok(v)
    } else {
        Err(bad(format!(
            "`quick_divisor` must be finite and >= 1, got {v}"
        )))
    }
}

/// A count in `1..=max`.
pub(crate) fn count(
    key: &str,
    v: usize,
    max: usize,
    limit: &str,
) -> Result<usize, ExperimentError> {
    if (1..=max).contains(&v) {
        Ok(v)
    } else {
        Err(bad(format!(
            "`{key}` must lie in 1..={max} ({limit}), got {v}"
        )))
    }
}

/// A GP capacity in `1..=MAX_GP_CAPACITY`.
pub(crate) fn gp_capacity(key: &str, v: usize) -> Result<usize, ExperimentError> {
    count(key, v, MAX_GP_CAPACITY, "MAX_GP_CAPACITY")
}

/// Ticks of the 1 kHz loop in `seconds / scale` (as the runners round them: at least
/// one), checked against [`MAX_SIMULATED_TICKS`] before any conversion to an integer.
pub(crate) fn ticks(key: &str, seconds: f64, scale: f64) -> Result<u64, ExperimentError> {
    positive(key, seconds)?;
    let t = ((seconds / scale) / DT).round().max(1.0);
    if t > MAX_SIMULATED_TICKS as f64 {
        return Err(bad(format!(
            "`{key}` = {seconds} s is {t:.3e} ticks of the 1 kHz loop{}, more than \
             MAX_SIMULATED_TICKS = {MAX_SIMULATED_TICKS} ({:.1} simulated hours)",
            if scale != 1.0 {
                format!(" (after dividing by {scale})")
            } else {
                String::new()
            },
            MAX_SIMULATED_TICKS as f64 * DT / 3600.0
        )));
    }
    Ok(t as u64)
}

/// Samples of one tabulated trajectory of `seconds` at 1 kHz (`round(seconds / DT)`),
/// checked against [`MAX_TRAJECTORY_S`] (and [`MIN_CYCLE_S`] for a cycle).
pub(crate) fn trajectory(key: &str, seconds: f64) -> Result<u64, ExperimentError> {
    if !(seconds.is_finite() && (MIN_CYCLE_S..=MAX_TRAJECTORY_S).contains(&seconds)) {
        return Err(bad(format!(
            "`{key}` makes a trajectory of {seconds} s; it must last between MIN_CYCLE_S = \
             {MIN_CYCLE_S} s and MAX_TRAJECTORY_S = {MAX_TRAJECTORY_S} s"
        )));
    }
    Ok((seconds / DT).round() as u64)
}

/// The total work of one run, in ticks, summed with checked arithmetic.
#[derive(Debug, Default)]
pub(crate) struct Budget {
    ticks: u64,
}

impl Budget {
    /// Adds `times x ticks` for `what`.
    pub(crate) fn add(
        &mut self,
        what: &str,
        times: u64,
        ticks: u64,
    ) -> Result<(), ExperimentError> {
        let total = times
            .checked_mul(ticks)
            .and_then(|t| t.checked_add(self.ticks))
            .filter(|t| *t <= MAX_SIMULATED_TICKS);
        match total {
            Some(t) => {
                self.ticks = t;
                Ok(())
            }
            None => Err(bad(format!(
                "the run would simulate more than MAX_SIMULATED_TICKS = {MAX_SIMULATED_TICKS} \
                 ticks of the 1 kHz loop ({:.1} simulated hours; {what}: {times} x {ticks} \
                 ticks on top of {} already): shorten the durations or cycles",
                MAX_SIMULATED_TICKS as f64 * DT / 3600.0,
                self.ticks
            ))),
        }
    }

    /// Ticks so far.
    pub(crate) fn total(&self) -> u64 {
        self.ticks
    }
}

/// `--seeds K` within `0..=MAX_SEEDS` (0 and 1 are one run).
pub(crate) fn seeds(k: usize) -> Result<(), ExperimentError> {
    if k > MAX_SEEDS {
        return Err(bad(format!(
            "--seeds {k} is more than MAX_SEEDS = {MAX_SEEDS}"
        )));
    }
    Ok(())
}

/// Checks a GP configuration table of a definition (GpConfig keys) by building the
/// learner once: unknown keys, every size and value the learner crate checks.
pub(crate) fn gp_learner(
    key: &str,
    cfg: &invdyn_sogp::GpConfig,
    n_in: usize,
    n_out: usize,
) -> Result<(), ExperimentError> {
    if let Some(c) = cfg.capacity {
        gp_capacity(&format!("{key}.capacity"), c)?;
    }
    if let Some(w) = cfg.window {
        count(&format!("{key}.window"), w, MAX_GP_WINDOW, "MAX_GP_WINDOW")?;
    }
    invdyn_sogp::Sogp::new(cfg.clone(), n_in, n_out).map_err(|e| bad(format!("{key}: {e}")))?;
    Ok(())
}

/// Largest GP `window` (recent samples kept for hyperparameter learning) in a
/// definition: 100 times the default of SOGP.
pub const MAX_GP_WINDOW: usize = 10_000;

/// Most training points the prediction-time experiment collects (its last checkpoint):
/// each is stored (`[q, qd, qdd]` and the torque, 192 bytes for the PUMA 560), and every
/// learner processes all of them. Figure 5.8 goes to 14,000.
pub const MAX_TRAINING_POINTS: usize = 1_000_000;

/// Most held-out query points of the prediction-time experiment (`queries`); they are
/// also at most the ticks of one asterisk cycle, from which they are taken.
pub const MAX_QUERIES: usize = 100_000;

/// Most timed passes over the query points per learner and checkpoint (`rounds`).
pub const MAX_ROUNDS: usize = 10_000;
