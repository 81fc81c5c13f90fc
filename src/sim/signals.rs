//! Exogenous signals of a run: reference r(t), precompensator T_p(t) of (28), measurement
//! noise (held between samples, seeded), disturbance torques. All piecewise constant, so the
//! integrator steps exactly onto each switch (`breakpoints`) and sees constants in between.

use crate::scenario::Scenario;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Values of the exogenous signals on one segment between breakpoints.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Inputs {
    /// Reference r [rad/s].
    pub r: f64,
    /// Precompensator time constant T_p \[s\].
    pub tp: f64,
    /// Measurement noise added to y = φ̇₀ [rad/s].
    pub noise: f64,
    /// Disturbance torque on the motor mass [N m].
    pub tau_d1: f64,
    /// Disturbance torque on the load mass [N m].
    pub tau_d2: f64,
}

/// The signal generator of a scenario.
#[derive(Debug, Clone)]
pub struct Signals {
    steps: Vec<[f64; 2]>,
    tp: Vec<[f64; 2]>,
    noise: Vec<f64>,
    noise_dt: f64,
    disturbances: Vec<crate::scenario::Disturbance>,
    breakpoints: Vec<f64>,
}

fn piecewise(v: &[[f64; 2]], t: f64) -> f64 {
    let mut val = v.first().map_or(0.0, |p| p[1]);
    for p in v {
        if p[0] <= t {
            val = p[1];
        } else {
            break;
        }
    }
    val
}

impl Signals {
    /// Builds the signals of a scenario up to `t_end`; the noise sequence is drawn once from
    /// ChaCha8 seeded with `noise.seed`, so the same seed gives bit-identical runs.
    pub fn new(sc: &Scenario, t_end: f64) -> Self {
        let nz = &sc.noise;
        let noise = if nz.variance > 0.0 {
            let count = (t_end / nz.sample_time).ceil() as usize + 1;
            let mut rng = ChaCha8Rng::seed_from_u64(nz.seed);
            match Normal::new(0.0, nz.variance.sqrt()) {
                Ok(d) => (0..count).map(|_| d.sample(&mut rng)).collect(),
                Err(_) => vec![],
            }
        } else {
            vec![]
        };
        let mut bp: Vec<f64> = Vec::new();
        bp.extend(sc.reference.steps.iter().map(|p| p[0]));
        bp.extend(sc.reference.tp.iter().map(|p| p[0]));
        for d in &sc.disturbances {
            bp.push(d.start);
            bp.push(d.start + d.width);
        }
        if !noise.is_empty() {
            let mut k = 1usize;
            loop {
                let t = k as f64 * nz.sample_time;
                if t >= t_end {
                    break;
                }
                bp.push(t);
                k += 1;
            }
        }
        bp.push(t_end);
        bp.retain(|&t| t > 0.0 && t <= t_end);
        bp.sort_by(f64::total_cmp);
        bp.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * (1.0 + b.abs()));
        Self {
            steps: sc.reference.steps.clone(),
            tp: sc.reference.tp.clone(),
            noise,
            noise_dt: nz.sample_time,
            disturbances: sc.disturbances.clone(),
            breakpoints: bp,
        }
    }

    /// Segment ends in ascending order, the last one t_end.
    pub fn breakpoints(&self) -> &[f64] {
        &self.breakpoints
    }

    /// Reference r at t.
    pub fn r(&self, t: f64) -> f64 {
        piecewise(&self.steps, t)
    }

    /// The inputs on the segment that starts at `t` (values right after t).
    pub fn at(&self, t: f64) -> Inputs {
        let noise = if self.noise.is_empty() {
            0.0
        } else {
            let k = ((t / self.noise_dt) + 1e-9).floor() as usize;
            self.noise[k.min(self.noise.len() - 1)]
        };
        let (mut d1, mut d2) = (0.0, 0.0);
        for d in &self.disturbances {
            let eps = 1e-12 * (1.0 + t.abs());
            if t + eps >= d.start && t + eps < d.start + d.width {
                if d.mass == 1 {
                    d1 += d.torque;
                } else {
                    d2 += d.torque;
                }
            }
        }
        Inputs {
            r: self.r(t + 1e-12 * (1.0 + t)),
            tp: piecewise(&self.tp, t + 1e-12 * (1.0 + t)),
            noise,
            tau_d1: d1,
            tau_d2: d2,
        }
    }
}
