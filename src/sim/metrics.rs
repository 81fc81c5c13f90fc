//! Performance measures of §5 (Tables 2, 3) and the verdicts of a run.

/// Step-response measures of one signal after the measured step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StepMetrics {
    /// Time from the step until the signal first reaches 98 % of the reference \[s\].
    pub t_rise: Option<f64>,
    /// Time from the step after which the signal stays within ±2 % of the reference \[s\].
    pub t_settle: Option<f64>,
    /// Relative overshoot over the reference [%] (0 if it never exceeds it).
    pub overshoot_pct: f64,
}

/// Measures of `y` sampled at `t`, after the step at `t_step` to the reference `r`.
pub(crate) fn step_metrics(t: &[f64], y: &[f64], t_step: f64, r: f64) -> StepMetrics {
    let start = t.iter().position(|&x| x >= t_step - 1e-9).unwrap_or(t.len());
    let (tt, yy) = (&t[start..], &y[start..]);
    if tt.is_empty() || r == 0.0 {
        return StepMetrics { t_rise: None, t_settle: None, overshoot_pct: 0.0 };
    }
    let t_rise = tt.iter().zip(yy).find(|(_, &v)| v / r >= 0.98).map(|(&x, _)| x - t_step);
    let band = 0.02 * r.abs();
    let t_settle = match yy.iter().rposition(|&v| (v - r).abs() > band) {
        None => Some(0.0),
        Some(i) if i + 1 < tt.len() => Some(tt[i + 1] - t_step),
        Some(_) => None,
    };
    let peak = yy.iter().map(|&v| v / r).fold(f64::NEG_INFINITY, f64::max);
    StepMetrics { t_rise, t_settle, overshoot_pct: ((peak - 1.0) * 100.0).max(0.0) }
}

/// The time after which |e| stays ≤ λ \[s\] (None if it is above λ at the end).
pub(crate) fn adapted_time(t: &[f64], e: &[f64], lambda: f64) -> Option<f64> {
    match e.iter().rposition(|v| v.abs() > lambda) {
        None => Some(t.first().copied().unwrap_or(0.0)),
        Some(i) if i + 1 < t.len() => Some(t[i + 1]),
        Some(_) => None,
    }
}

/// A sustained oscillation at the end of a run (kept for the `oscillations` key of the
/// JSON report): a ripple that does not decay.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Oscillation {
    /// The [`Signal::name`](crate::signal::Signal::name) of the signal (`omega_0`, `omega_L`).
    pub signal: String,
    /// Envelope amplitude of the dominant component at the end of the run [rad/s].
    pub amplitude: f64,
    /// Start of the window it was measured over \[s\].
    pub from: f64,
}

/// The residual oscillation of one signal over the end of a run: its dominant component
/// A e^{σ t} cos(ω t + φ), measured, not assumed.
///
/// How: the window's samples, less their least-squares straight line, are Hann-windowed and
/// zero-padded; the largest peak of their spectrum (above four periods per window, below
/// 0.8 of the Nyquist frequency), refined by a parabola through the log-magnitudes, gives
/// ω. The envelope is the amplitude of that component in consecutive blocks of whole
/// periods (at least 2 s long, so that shaft modes 3 rad/s or more apart do not leak into
/// it; at least 3 blocks): 2/N |Σ y e^{−jωt}|. A straight-line fit of ln(envelope) over the
/// block centres gives σ and its standard error.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Ripple {
    /// The [`Signal::name`](crate::signal::Signal::name) of the signal (`omega_0`, `omega_L`).
    pub signal: String,
    /// The window \[s\].
    pub window: [f64; 2],
    /// Dominant angular frequency ω [rad/s].
    pub freq: f64,
    /// Envelope amplitude in the last block [rad/s].
    pub amplitude: f64,
    /// Half the peak-to-peak of the detrended signal over the last block [rad/s].
    pub half_p2p: f64,
    /// Growth rate σ of the envelope [1/s] (> 0 growing); None with fewer than 3 blocks.
    pub growth_rate: Option<f64>,
    /// Standard error of σ [1/s].
    pub growth_se: Option<f64>,
    /// Blocks of the envelope fit.
    pub blocks: usize,
}

impl Ripple {
    /// σ significantly above zero (more than two standard errors).
    pub fn growing(&self) -> bool {
        matches!((self.growth_rate, self.growth_se), (Some(g), Some(se)) if g > 2.0 * se && g > 0.0)
    }

    /// σ significantly below zero.
    pub fn decaying(&self) -> bool {
        matches!((self.growth_rate, self.growth_se), (Some(g), Some(se)) if g < -2.0 * se && g < 0.0)
    }
}

/// Least-squares line through (x, y): (intercept, slope, standard error of the slope).
fn line_fit(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - mx) * (v - mx)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let icpt = my - slope * mx;
    let rss: f64 = x.iter().zip(y).map(|(a, b)| (b - icpt - slope * a).powi(2)).sum();
    let se = if x.len() > 2 && sxx > 0.0 { (rss / (n - 2.0) / sxx).sqrt() } else { f64::INFINITY };
    (icpt, slope, se)
}

/// Measures the [`Ripple`] of `y` (sampled at the uniform times `t`) over `t ≥ t_from`.
/// `None` if the window holds fewer than 64 samples or the signal is a line to rounding.
pub fn ripple(name: &str, t: &[f64], y: &[f64], t_from: f64) -> Option<Ripple> {
    ripple_near(name, t, y, t_from, None)
}

/// [`ripple`] with the spectral peak searched only within `band` = [ω_lo, ω_hi] [rad/s]
/// (e.g. around a predicted mode); `None` as the whole range.
pub(crate) fn ripple_near(name: &str, t: &[f64], y: &[f64], t_from: f64, band: Option<[f64; 2]>) -> Option<Ripple> {
    use rustfft::{num_complex::Complex, FftPlanner};
    let i0 = t.iter().position(|&x| x >= t_from)?;
    let (tt, yy) = (&t[i0..], &y[i0..]);
    let n = tt.len();
    if n < 64 || yy.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let dt = (tt[n - 1] - tt[0]) / (n - 1) as f64;
    let w = tt[n - 1] - tt[0] + dt;
    if !(dt > 0.0) {
        return None;
    }
    let (a, b, _) = line_fit(tt, yy);
    let yd: Vec<f64> = tt.iter().zip(yy).map(|(x, v)| v - a - b * x).collect();
    // nothing but rounding left once the line is removed: no oscillation at all
    let scale = yy.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if yd.iter().all(|&v| v.abs() <= 1e-12 * scale) {
        return None;
    }
    let nfft = (4 * n).next_power_of_two();
    let mut buf: Vec<Complex<f64>> = vec![Complex::new(0.0, 0.0); nfft];
    for (i, v) in yd.iter().enumerate() {
        let hann = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / (n - 1) as f64).cos();
        buf[i] = Complex::new(v * hann, 0.0);
    }
    FftPlanner::new().plan_fft_forward(nfft).process(&mut buf);
    let dw = 2.0 * std::f64::consts::PI / (nfft as f64 * dt);
    let mut lo = ((8.0 * std::f64::consts::PI / w) / dw).ceil().max(1.0) as usize;
    let mut hi = ((0.8 * std::f64::consts::PI / dt) / dw).floor() as usize;
    if let Some([a, b]) = band {
        lo = lo.max((a / dw).floor() as usize);
        hi = hi.min((b / dw).ceil() as usize);
    }
    if hi <= lo + 2 {
        return None;
    }
    let mag = |k: usize| buf[k].norm();
    let kp = (lo..=hi).max_by(|&i, &j| mag(i).total_cmp(&mag(j)))?;
    let mut freq = kp as f64 * dw;
    if kp > lo && kp < hi {
        let (l, c, r) = (mag(kp - 1).max(1e-300).ln(), mag(kp).max(1e-300).ln(), mag(kp + 1).max(1e-300).ln());
        let den = l - 2.0 * c + r;
        if den < 0.0 {
            freq += 0.5 * (l - r) / den * dw;
        }
    }
    // envelope in blocks of whole periods, ≥ 2 s (and ≥ one period), at least 3 blocks if possible
    let period = 2.0 * std::f64::consts::PI / freq;
    let target = 2.0f64.max(period).min(w / 3.0).max(period);
    let per_block = (target / period).ceil().max(1.0);
    let nb_len = ((per_block * period / dt).round() as usize).clamp(2, n);
    let blocks = n / nb_len;
    let mut centres = Vec::with_capacity(blocks);
    let mut amps = Vec::with_capacity(blocks);
    // align the blocks with the end of the run, where the verdict is read
    let first = n - blocks * nb_len;
    for bi in 0..blocks {
        let s = first + bi * nb_len;
        let (mut re, mut im) = (0.0, 0.0);
        for i in s..s + nb_len {
            let ph = freq * tt[i];
            re += yd[i] * ph.cos();
            im -= yd[i] * ph.sin();
        }
        amps.push(2.0 * (re * re + im * im).sqrt() / nb_len as f64);
        centres.push(0.5 * (tt[s] + tt[s + nb_len - 1]));
    }
    let amplitude = amps.last().copied().unwrap_or(0.0);
    let last = &yd[n - nb_len.min(n)..];
    let (mn, mx) = last.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let (growth_rate, growth_se) = if blocks >= 3 && amps.iter().all(|&v| v > 0.0) {
        let la: Vec<f64> = amps.iter().map(|v| v.ln()).collect();
        let (_, sl, se) = line_fit(&centres, &la);
        (Some(sl), Some(se))
    } else {
        (None, None)
    };
    Some(Ripple {
        signal: name.into(),
        window: [tt[0], tt[n - 1]],
        freq,
        amplitude,
        half_p2p: 0.5 * (mx - mn),
        growth_rate,
        growth_se,
        blocks,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_step() {
        // y = 2 (1 − e^{−t/τ}): 98 % at τ ln 50, settles at the same time, no overshoot
        let tau = 2.0;
        let t: Vec<f64> = (0..20001).map(|i| i as f64 * 1e-3).collect();
        let y: Vec<f64> = t.iter().map(|&x| 2.0 * (1.0 - (-x / tau).exp())).collect();
        let m = step_metrics(&t, &y, 0.0, 2.0);
        assert!((m.t_rise.unwrap() - tau * 50f64.ln()).abs() < 2e-3);
        assert!((m.t_settle.unwrap() - tau * 50f64.ln()).abs() < 2e-3);
        assert_eq!(m.overshoot_pct, 0.0);
    }

    #[test]
    fn second_order_overshoot() {
        // ζ = 0.5, ω = 1: overshoot exp(−ζπ/√(1−ζ²)) = 16.3 %
        let z: f64 = 0.5;
        let wd = (1.0 - z * z).sqrt();
        let t: Vec<f64> = (0..30001).map(|i| i as f64 * 1e-3).collect();
        let y: Vec<f64> =
            t.iter().map(|&x| 1.0 - (-z * x).exp() * ((wd * x).cos() + z / wd * (wd * x).sin())).collect();
        let m = step_metrics(&t, &y, 0.0, 1.0);
        let want = (-z * std::f64::consts::PI / wd).exp() * 100.0;
        assert!((m.overshoot_pct - want).abs() < 1e-3, "{} vs {want}", m.overshoot_pct);
    }

    #[test]
    fn ripple_of_a_growing_sinusoid() {
        // 0.01 e^{0.02 t} cos(31.4 t + 0.3) on a slow exponential and an offset, 100 s at 100 Hz,
        // plus a smaller decaying neighbour 6.6 rad/s away
        let t: Vec<f64> = (0..10001).map(|i| i as f64 * 1e-2).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&x| {
                2.0 + 0.3 * (-x / 20.0).exp()
                    + 0.01 * (0.02 * x).exp() * (31.4 * x + 0.3).cos()
                    + 0.003 * (-0.01 * x).exp() * (38.0 * x).sin()
            })
            .collect();
        let r = ripple("omega_0", &t, &y, 40.0).unwrap();
        assert!((r.freq - 31.4).abs() < 0.02, "freq {}", r.freq);
        let g = r.growth_rate.unwrap();
        // the neighbour beats with the envelope at ±0.3 of its amplitude ratio; 10 % is ample
        assert!((g - 0.02).abs() < 0.002, "growth {g} ± {:?}", r.growth_se);
        assert!(r.growing() && !r.decaying());
        let want = 0.01 * (0.02f64 * 99.0).exp();
        assert!((r.amplitude - want).abs() < 0.05 * want, "amplitude {} vs {want}", r.amplitude);
    }

    #[test]
    fn ripple_of_a_decaying_sinusoid_and_of_a_line() {
        let t: Vec<f64> = (0..6001).map(|i| i as f64 * 1e-2).collect();
        let y: Vec<f64> = t.iter().map(|&x| 1.0 + 0.05 * (-0.1 * x).exp() * (26.0 * x).sin()).collect();
        let r = ripple("omega_L", &t, &y, 20.0).unwrap();
        assert!((r.freq - 26.0).abs() < 0.03, "freq {}", r.freq);
        assert!((r.growth_rate.unwrap() + 0.1).abs() < 0.005, "{:?}", r.growth_rate);
        assert!(r.decaying());
        let line: Vec<f64> = t.iter().map(|&x| 1.0 + 0.1 * x).collect();
        assert!(ripple("omega_L", &t, &line, 20.0).is_none());
    }
}
