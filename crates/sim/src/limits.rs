//! Documented bounds on the simulator's settings and sizes.
//!
//! Every setting of a [`crate::Plant`], [`crate::Sensors`] or trajectory is checked
//! against these (and must be finite) when it is built, before anything is allocated or
//! simulated; an error names the setting, its value and the bound. The robot itself is
//! bounded by [`invdyn_dynamics::limits`] (e.g. `MAX_DOF` joints).

/// Shortest control period `dt` (s) of a plant or sensors: 1e-6, a 1 MHz loop.
///
/// Real joint-level control loops run at 1 to 10 kHz (the thesis at 1 kHz); a shorter
/// period only multiplies the number of steps a duration needs.
pub const MIN_DT: f64 = 1e-6;

/// Longest control period `dt` (s): 1, a 1 Hz loop; longer is not a control loop, and
/// the fixed-step integrators would be far outside their stable range for any arm.
pub const MAX_DT: f64 = 1.0;

/// Most integrator sub-steps per control period: 1000.
///
/// One step then costs 1000 (semi-implicit Euler) or 4000 (RK4) forward-dynamics
/// evaluations; the experiments use 1.
pub const MAX_SUBSTEPS: usize = 1000;

/// Largest sensor noise standard deviation (rad, or m for a prismatic joint): 1. A
/// standard deviation of a radian (57 degrees) is no longer a sensor.
pub const MAX_NOISE_STD: f64 = 1.0;

/// Largest encoder resolution in counts per joint revolution: 1e15.
///
/// A 32-bit absolute encoder behind a 1e4:1 gearbox has 4.3e13 counts per joint turn;
/// the model's own `4 lines |G|` is at most `4 * 2^32 * 1e4 = 1.7e14`. Finer steps would
/// make `q / step` overflow for large angles.
pub const MAX_COUNTS_PER_REV: f64 = 1e15;

/// Smallest encoder resolution in counts per joint revolution: 1.
pub const MIN_COUNTS_PER_REV: f64 = 1.0;

/// Most values in one tabulated trajectory, samples times joints: `2^25` (33.5 million).
///
/// Each of `q`, `qd` and `qdd` then takes 256 MiB; for a 6-joint arm that is 5.6 million
/// samples, 93 minutes at 1 kHz (the thesis' trajectories are tabulated one period of
/// 5 to 8 s, babbling for minutes). Checked with checked arithmetic from `duration / dt`
/// before anything is allocated, so that `duration = 1e9` is an error instead of an
/// allocation failure.
pub const MAX_TRAJECTORY_VALUES: usize = 1 << 25;

/// Most harmonic terms of a persistently exciting waveform
/// ([`crate::trajectory::PeForm::Harmonics`]): 100. Each sample costs two `sin_cos` per
/// term.
pub const MAX_PE_TERMS: u32 = 100;
