//! What the controller sees: encoder-quantised joint angles, optional Gaussian noise,
//! and velocity and acceleration estimated by finite differences smoothed with a
//! second-order Butterworth low-pass filter (thesis 6.3.1).
//!
//! * Quantisation: an encoder with `lines` lines per motor revolution read in quadrature
//!   gives `4 lines` counts per motor turn, so `4 lines |g_r|` counts per joint turn and a
//!   step of `2 pi / (4 lines |g_r|)` rad. The reading is `floor(q / step) step`.
//! * Velocity: backward difference of successive (quantised, noisy) readings divided by
//!   `dt`, then the low-pass filter; acceleration: backward difference of the filtered
//!   velocity, then a second filter with the same cut-off.
//! * `ideal` mode passes the true state through unchanged (for experiments that ask for
//!   it, e.g. the simulations of chapters 4-5).

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use invdyn_dynamics::Model;

use crate::butterworth::Butterworth2;
use crate::error::{Result, check_dt, in_range, invalid};
use crate::limits::{MAX_COUNTS_PER_REV, MAX_NOISE_STD, MIN_COUNTS_PER_REV};

/// Settings of the sensor model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Pass the true state through (no quantisation, noise or filtering).
    pub ideal: bool,
    /// Quantise angles with each joint's encoder (needs motor constants, or `counts`).
    pub quantize: bool,
    /// Counts per joint revolution, overriding the motors' `4 lines |g_r|`; one value per
    /// joint, each finite in `[MIN_COUNTS_PER_REV, MAX_COUNTS_PER_REV]`
    /// ([`crate::limits`]).
    pub counts_per_rev: Option<Vec<f64>>,
    /// Standard deviation of additive Gaussian noise on the angle, rad (0: none); finite
    /// and in `[0, MAX_NOISE_STD]`.
    pub noise_std: f64,
    /// Cut-off of the velocity and acceleration filters, Hz (`None`: raw differences);
    /// finite, positive and below the Nyquist frequency `1 / (2 dt)`.
    pub cutoff_hz: Option<f64>,
    /// Seed of the noise generator.
    pub seed: u64,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            ideal: true,
            quantize: false,
            counts_per_rev: None,
            noise_std: 0.0,
            cutoff_hz: None,
            seed: 0,
        }
    }
}

/// A measured joint state.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// Measured angles.
    pub q: Vec<f64>,
    /// Estimated velocities.
    pub qd: Vec<f64>,
    /// Estimated accelerations.
    pub qdd: Vec<f64>,
}

impl Measurement {
    /// Zeros for `n` joints.
    pub fn zeros(n: usize) -> Self {
        Self {
            q: vec![0.0; n],
            qd: vec![0.0; n],
            qdd: vec![0.0; n],
        }
    }
}

/// The sensor chain of every joint.
#[derive(Debug, Clone)]
pub struct Sensors {
    config: SensorConfig,
    dt: f64,
    step: Vec<f64>,
    rng: Xoshiro256PlusPlus,
    prev_q: Vec<f64>,
    prev_qd: Vec<f64>,
    vel_filters: Vec<Butterworth2>,
    acc_filters: Vec<Butterworth2>,
    started: bool,
}

impl Sensors {
    /// Sensors for `model` sampled every `dt` seconds.
    ///
    /// The whole configuration is checked, even the parts an ideal sensor does not use:
    /// `dt` finite in `[MIN_DT, MAX_DT]`, `noise_std` finite in `[0, MAX_NOISE_STD]`,
    /// `counts_per_rev` one value per joint in `[MIN_COUNTS_PER_REV,
    /// MAX_COUNTS_PER_REV]`, the cut-off finite, positive and below Nyquist (see
    /// [`crate::limits`]); each error names the setting, its value and the bound.
    pub fn new(model: &Model, dt: f64, config: SensorConfig) -> Result<Self> {
        check_dt("dt", dt)?;
        let n = model.dof();
        in_range(
            "sensors.noise_std",
            config.noise_std,
            0.0,
            MAX_NOISE_STD,
            "MAX_NOISE_STD",
        )?;
        if let Some(c) = &config.counts_per_rev {
            if c.len() != n {
                return Err(invalid(
                    "sensors.counts_per_rev",
                    format!("has {} values; needs {n}, one per joint", c.len()),
                ));
            }
            for (i, &v) in c.iter().enumerate() {
                in_range(
                    &format!("sensors.counts_per_rev[{i}]"),
                    v,
                    MIN_COUNTS_PER_REV,
                    MAX_COUNTS_PER_REV,
                    "MIN_COUNTS_PER_REV, MAX_COUNTS_PER_REV",
                )?;
            }
        }
        let step = if config.quantize && !config.ideal {
            let counts: Vec<f64> = match &config.counts_per_rev {
                Some(c) => c.clone(),
                None => model
                    .joints()
                    .iter()
                    .enumerate()
                    .map(|(i, j)| {
                        j.motor
                            .map(|m| 4.0 * m.encoder_lines as f64 * j.drive.gear_ratio.abs())
                            .ok_or_else(|| {
                                invalid(
                                    format!("sensors.quantize (joint {i})"),
                                    "the model has no encoder lines; give counts_per_rev",
                                )
                            })
                    })
                    .collect::<Result<_>>()?,
            };
            if counts.len() != n {
                return Err(invalid(
                    "sensors.counts_per_rev",
                    format!("needs {n} values"),
                ));
            }
            counts
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    in_range(
                        &format!("sensors.counts_per_rev[{i}]"),
                        *c,
                        MIN_COUNTS_PER_REV,
                        MAX_COUNTS_PER_REV,
                        "MIN_COUNTS_PER_REV, MAX_COUNTS_PER_REV",
                    )?;
                    Ok(2.0 * std::f64::consts::PI / c)
                })
                .collect::<Result<Vec<f64>>>()?
        } else {
            vec![0.0; n]
        };
        let filters = match config.cutoff_hz {
            Some(fc) if !config.ideal => vec![Butterworth2::new(fc, 1.0 / dt)?; n],
            Some(fc) => {
                Butterworth2::new(fc, 1.0 / dt)?;
                Vec::new()
            }
            None => Vec::new(),
        };
        Ok(Self {
            rng: Xoshiro256PlusPlus::seed_from_u64(config.seed),
            config,
            dt,
            step,
            prev_q: vec![0.0; n],
            prev_qd: vec![0.0; n],
            acc_filters: filters.clone(),
            vel_filters: filters,
            started: false,
        })
    }

    /// Angle quantisation step per joint, rad (0 when not quantising).
    pub fn quantization_step(&self) -> &[f64] {
        &self.step
    }

    /// Forgets the history (after a plant reset).
    pub fn reset(&mut self) {
        self.started = false;
        for f in self
            .vel_filters
            .iter_mut()
            .chain(self.acc_filters.iter_mut())
        {
            f.reset();
        }
    }

    /// One sample of the true state `(q, qd, qdd)`; writes what the controller sees into
    /// `out`. The first sample after a reset reports zero velocity and acceleration unless
    /// ideal. Never allocates.
    ///
    /// Errors on wrong lengths, on a non-finite input (naming `q[i]`, `qd[i]` or
    /// `qdd[i]`; nothing is changed then), and on a measurement that would be non-finite
    /// (naming `measurement.q[i]` etc.: an input so large that its differences
    /// overflow; the filters' history is then undefined, call [`Sensors::reset`]).
    pub fn measure(
        &mut self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        out: &mut Measurement,
    ) -> Result<()> {
        let n = self.step.len();
        for (name, v) in [
            ("q", q),
            ("qd", qd),
            ("qdd", qdd),
            ("out.q", &out.q[..]),
            ("out.qd", &out.qd[..]),
            ("out.qdd", &out.qdd[..]),
        ] {
            if v.len() != n {
                return Err(invalid(
                    name,
                    format!("has length {}, expected {n}", v.len()),
                ));
            }
        }
        for (name, v) in [("q", q), ("qd", qd), ("qdd", qdd)] {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(invalid(
                    format!("{name}[{i}]"),
                    format!("is not finite ({})", v[i]),
                ));
            }
        }
        if self.config.ideal {
            out.q.copy_from_slice(q);
            out.qd.copy_from_slice(qd);
            out.qdd.copy_from_slice(qdd);
            return Ok(());
        }
        for i in 0..n {
            let mut v = q[i];
            if self.config.noise_std > 0.0 {
                v += self.config.noise_std * gaussian(&mut self.rng);
            }
            if self.step[i] > 0.0 {
                v = (v / self.step[i]).floor() * self.step[i];
            }
            let (vel, acc) = if self.started {
                let raw_v = (v - self.prev_q[i]) / self.dt;
                let fv = match self.vel_filters.get_mut(i) {
                    Some(f) => f.filter(raw_v),
                    None => raw_v,
                };
                let raw_a = (fv - self.prev_qd[i]) / self.dt;
                let fa = match self.acc_filters.get_mut(i) {
                    Some(f) => f.filter(raw_a),
                    None => raw_a,
                };
                (fv, fa)
            } else {
                (0.0, 0.0)
            };
            out.q[i] = v;
            out.qd[i] = vel;
            out.qdd[i] = acc;
            self.prev_q[i] = v;
            self.prev_qd[i] = vel;
        }
        self.started = true;
        for (name, v) in [
            ("measurement.q", &out.q),
            ("measurement.qd", &out.qd),
            ("measurement.qdd", &out.qdd),
        ] {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(invalid(
                    format!("{name}[{i}]"),
                    format!("would not be finite ({}): the input is too large", v[i]),
                ));
            }
        }
        Ok(())
    }
}

/// A standard normal draw (Box-Muller), deterministic given the generator's seed.
pub(crate) fn gaussian(rng: &mut Xoshiro256PlusPlus) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}
