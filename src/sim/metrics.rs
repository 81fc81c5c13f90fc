//! Performance measures of §5 (Tables 2, 3) and the verdicts of a run.

/// Step-response measures of one signal after the measured step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StepMetrics {
    /// Time from the step until the signal first reaches 98 % of the reference [s].
    pub t_rise: Option<f64>,
    /// Time from the step after which the signal stays within ±2 % of the reference [s].
    pub t_settle: Option<f64>,
    /// Relative overshoot over the reference [%] (0 if it never exceeds it).
    pub overshoot_pct: f64,
}

/// Measures of `y` sampled at `t`, after the step at `t_step` to the reference `r`.
pub fn step_metrics(t: &[f64], y: &[f64], t_step: f64, r: f64) -> StepMetrics {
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

/// The time after which |e| stays ≤ λ [s] (None if it is above λ at the end).
pub fn adapted_time(t: &[f64], e: &[f64], lambda: f64) -> Option<f64> {
    match e.iter().rposition(|v| v.abs() > lambda) {
        None => Some(t.first().copied().unwrap_or(0.0)),
        Some(i) if i + 1 < t.len() => Some(t[i + 1]),
        Some(_) => None,
    }
}

/// A sustained oscillation at the end of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Oscillation {
    /// "omega_0" or "omega_L".
    pub signal: String,
    /// Half the peak-to-peak over the last window [rad/s].
    pub amplitude: f64,
    /// Since when the peak-to-peak has stayed above the threshold [s].
    pub from: f64,
}

/// Half the peak-to-peak of `y` over [t_end − window, t_end].
pub fn tail_amplitude(t: &[f64], y: &[f64], window: f64) -> f64 {
    let tend = t.last().copied().unwrap_or(0.0);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (&tt, &v) in t.iter().zip(y) {
        if tt >= tend - window {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if hi >= lo { 0.5 * (hi - lo) } else { 0.0 }
}

/// Detects a sustained oscillation: half peak-to-peak over the last `window` seconds above
/// `threshold`; `from` is the start of the last run of 2-s windows above the threshold.
pub fn oscillation(name: &str, t: &[f64], y: &[f64], window: f64, threshold: f64) -> Option<Oscillation> {
    let amp = tail_amplitude(t, y, window);
    if amp <= threshold {
        return None;
    }
    let tend = t.last().copied().unwrap_or(0.0);
    let w = 2.0;
    let mut from = tend - window;
    let mut a = tend - window;
    while a >= t[0] {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (&tt, &v) in t.iter().zip(y) {
            if tt >= a && tt <= a + w {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        if 0.5 * (hi - lo) > threshold {
            from = a;
            a -= w;
        } else {
            break;
        }
    }
    Some(Oscillation { signal: name.into(), amplitude: amp, from: from.max(t[0]) })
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
        let y: Vec<f64> = t.iter().map(|&x| 1.0 - (-z * x).exp() * ((wd * x).cos() + z / wd * (wd * x).sin())).collect();
        let m = step_metrics(&t, &y, 0.0, 1.0);
        let want = (-z * std::f64::consts::PI / wd).exp() * 100.0;
        assert!((m.overshoot_pct - want).abs() < 1e-3, "{} vs {want}", m.overshoot_pct);
    }
}
