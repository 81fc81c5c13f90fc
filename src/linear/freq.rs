//! Frequency response and Bode data.

use super::tridiag::C64;
use crate::error::Result;

/// A logarithmic frequency grid [rad/s] of `n` points from `lo` to `hi`.
pub(crate) fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let n = n.max(2);
    (0..n).map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64)).collect()
}

/// Log-spaced gains (or frequencies) over [lo, hi], `per_decade` points per decade, ends
/// included (at least 3 points). Built in logarithms with the count capped at 10⁵ intervals,
/// so that hi / lo may exceed the f64 range (1e-200 … 1e200) without overflow.
pub fn log_gains(lo: f64, hi: f64, per_decade: usize) -> Vec<f64> {
    let (a, b) = (lo.log10(), hi.log10());
    let n = ((b - a) * per_decade as f64).ceil().clamp(2.0, 1e5) as usize;
    (0..=n).map(|i| 10f64.powf(a + (b - a) * i as f64 / n as f64)).collect()
}

/// Bode data: magnitude \[dB\] and unwrapped phase \[deg\] at each frequency.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Bode {
    pub omega: Vec<f64>,
    pub mag_db: Vec<f64>,
    pub phase_deg: Vec<f64>,
}

/// Bode data of any frequency-response function `h(s)` on the grid `omega`.
pub fn bode(omega: &[f64], h: impl Fn(C64) -> Result<C64>) -> Result<Bode> {
    let mut mag_db = Vec::with_capacity(omega.len());
    let mut phase_deg: Vec<f64> = Vec::with_capacity(omega.len());
    for &w in omega {
        let v = h(C64::new(0.0, w))?;
        mag_db.push(20.0 * v.norm().log10());
        let mut p = v.arg().to_degrees();
        if let Some(&prev) = phase_deg.last() {
            while p - prev > 180.0 {
                p -= 360.0;
            }
            while p - prev < -180.0 {
                p += 360.0;
            }
        }
        phase_deg.push(p);
    }
    Ok(Bode { omega: omega.to_vec(), mag_db, phase_deg })
}
