//! Second-order Butterworth low-pass filter (thesis 6.3.1), discretised by the bilinear
//! transform with frequency pre-warping so that the gain at the cut-off is exactly
//! `1/sqrt(2)` (-3.01 dB).

use crate::error::{Result, invalid, positive};

/// A biquad low-pass section with Butterworth (Q = 1/sqrt 2) poles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Butterworth2 {
    b0: f64,
    b1: f64,
    b2: f64,
    a1: f64,
    a2: f64,
    x1: f64,
    x2: f64,
    y1: f64,
    y2: f64,
    primed: bool,
}

impl Butterworth2 {
    /// A filter with cut-off `cutoff_hz` at sampling rate `sample_hz`. The cut-off must be
    /// below the Nyquist frequency.
    pub fn new(cutoff_hz: f64, sample_hz: f64) -> Result<Self> {
        positive("cutoff_hz", cutoff_hz)?;
        positive("sample_hz", sample_hz)?;
        if cutoff_hz >= 0.5 * sample_hz {
            return Err(invalid(
                "cutoff_hz",
                format!(
                    "{cutoff_hz} Hz is not below the Nyquist frequency {} Hz",
                    0.5 * sample_hz
                ),
            ));
        }
        // Pre-warped analogue frequency, then the bilinear transform of
        // H(s) = 1 / (s^2 + sqrt(2) s + 1).
        let k = (std::f64::consts::PI * cutoff_hz / sample_hz).tan();
        let r2 = std::f64::consts::SQRT_2;
        let norm = 1.0 / (1.0 + r2 * k + k * k);
        let b0 = k * k * norm;
        Ok(Self {
            b0,
            b1: 2.0 * b0,
            b2: b0,
            a1: 2.0 * (k * k - 1.0) * norm,
            a2: (1.0 - r2 * k + k * k) * norm,
            x1: 0.0,
            x2: 0.0,
            y1: 0.0,
            y2: 0.0,
            primed: false,
        })
    }

    /// Filters one sample. The first sample initialises the filter at steady state on it
    /// (no start-up transient from zero).
    #[inline]
    pub fn filter(&mut self, x: f64) -> f64 {
        if !self.primed {
            self.x1 = x;
            self.x2 = x;
            self.y1 = x;
            self.y2 = x;
            self.primed = true;
        }
        let y = self.b0 * x + self.b1 * self.x1 + self.b2 * self.x2
            - self.a1 * self.y1
            - self.a2 * self.y2;
        self.x2 = self.x1;
        self.x1 = x;
        self.y2 = self.y1;
        self.y1 = y;
        y
    }

    /// Forgets the history (the next sample primes the filter again).
    pub fn reset(&mut self) {
        self.primed = false;
    }

    /// Magnitude of the frequency response at `f_hz` for sampling rate `sample_hz`.
    pub fn gain(&self, f_hz: f64, sample_hz: f64) -> f64 {
        let w = 2.0 * std::f64::consts::PI * f_hz / sample_hz;
        let (s1, c1) = w.sin_cos();
        let (s2, c2) = (2.0 * w).sin_cos();
        // z^-1 = cos w - j sin w
        let num = nalgebra::Complex::new(
            self.b0 + self.b1 * c1 + self.b2 * c2,
            -(self.b1 * s1 + self.b2 * s2),
        );
        let den = nalgebra::Complex::new(
            1.0 + self.a1 * c1 + self.a2 * c2,
            -(self.a1 * s1 + self.a2 * s2),
        );
        (num / den).norm()
    }
}
