//! The friction load (4) with the Stribeck effect.

use super::params::FrictionParams;

/// Friction curve (4): τ_fr(φ̇_L) = τ_co tanh(k φ̇_L) + τ_vi φ̇_L +
/// (τ_st − τ_co) exp(−|φ̇_L / b_sb|) tanh(k φ̇_L), with k = `tanh_steepness`
/// ([not the design slope](crate::model::choices#design-slope-and-tanh-steepness)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    /// Coulomb torque τ_co [N m].
    pub tau_co: f64,
    /// Viscous coefficient τ_vi [N m s].
    pub tau_vi: f64,
    /// Static torque τ_st [N m].
    pub tau_st: f64,
    /// Stribeck velocity b_sb [rad/s].
    pub b_sb: f64,
    /// tanh steepness near zero speed [s/rad].
    pub steepness: f64,
}

impl From<&FrictionParams> for Friction {
    fn from(p: &FrictionParams) -> Self {
        Self { tau_co: p.tau_co, tau_vi: p.tau_vi, tau_st: p.tau_st, b_sb: p.b_sb, steepness: p.tanh_steepness }
    }
}

impl Friction {
    /// Torque τ_fr(ω) of (4) [N m] at load speed ω [rad/s].
    pub fn torque(&self, w: f64) -> f64 {
        let t = (self.steepness * w).tanh();
        let ex = (-(w / self.b_sb).abs()).exp();
        self.tau_co * t + self.tau_vi * w + (self.tau_st - self.tau_co) * ex * t
    }

    /// Torque and slope dτ_fr/dω [N m s] of (4) at ω; the slope is continuous at ω = 0.
    pub(crate) fn torque_and_slope(&self, w: f64) -> (f64, f64) {
        let k = self.steepness;
        let t = (k * w).tanh();
        let sech2 = 1.0 - t * t;
        let ex = (-(w / self.b_sb).abs()).exp();
        let ds = self.tau_st - self.tau_co;
        let tau = self.tau_co * t + self.tau_vi * w + ds * ex * t;
        // d/dω [exp(-|ω|/b) tanh(kω)] = exp(-|ω|/b) (k sech² − sign(ω) tanh(kω) / b);
        // sign(ω) tanh(kω) = |tanh(kω)| keeps it continuous at 0.
        let slope = self.tau_co * k * sech2 + self.tau_vi + ds * ex * (k * sech2 - t.abs() / self.b_sb);
        (tau, slope)
    }

    /// Slope dτ_fr/dω [N m s] at ω (the k_fr of (10)-(11) at that operating point).
    pub fn slope(&self, w: f64) -> f64 {
        self.torque_and_slope(w).1
    }

    /// The intervals of positive speed on which the slope of (4) is negative
    /// (the region of unstable operating points of Fig. 2 left), searched on (0, w_max].
    /// Edges are bisected to a relative width of 1e-12 (so the search converges at any speed;
    /// an absolute 1e-10 rad/s could not be reached above ≈ 5e5 rad/s, where neighbouring
    /// doubles are further apart), at most 200 halvings.
    pub fn negative_slope_intervals(&self, w_max: f64) -> Vec<(f64, f64)> {
        let npts = 4000;
        let w_min = 1e-6_f64.min(w_max / 10.0);
        let grid: Vec<f64> = (0..=npts).map(|i| w_min * (w_max / w_min).powf(i as f64 / npts as f64)).collect();
        let neg = |w: f64| self.slope(w) < 0.0;
        let edge = |mut a: f64, mut b: f64| {
            // invariant: neg(a) != neg(b)
            let na = neg(a);
            let mut halvings = 0;
            while b - a > 1e-12 * b.abs() && halvings < 200 {
                halvings += 1;
                let m = 0.5 * (a + b);
                if neg(m) == na {
                    a = m;
                } else {
                    b = m;
                }
            }
            0.5 * (a + b)
        };
        let mut out = Vec::new();
        let mut start: Option<f64> = if neg(grid[0]) { Some(0.0) } else { None };
        for win in grid.windows(2) {
            let (a, b) = (win[0], win[1]);
            match (neg(a), neg(b)) {
                (false, true) => start = Some(edge(a, b)),
                (true, false) => {
                    out.push((start.unwrap_or(0.0), edge(a, b)));
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(s) = start {
            out.push((s, w_max));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_matches_finite_difference() {
        let f = Friction::from(&FrictionParams::default());
        for &w in &[-3.0, -0.5, -0.01, 0.003, 0.02, 0.5, 1.0, 2.0, 4.0] {
            let d = 1e-6;
            let fd = (f.torque(w + d) - f.torque(w - d)) / (2.0 * d);
            let s = f.slope(w);
            assert!((fd - s).abs() < 1e-5 * (1.0 + s.abs()), "w={w}: fd {fd} vs {s}");
        }
    }

    #[test]
    fn table1_slope_and_negative_region() {
        // (4) as written: slope about −75 near 1 rad/s, increasing above ≈ 1.8 rad/s
        // (model::choices, "The friction curve as written").
        let f = Friction::from(&FrictionParams::default());
        // analytic for tanh saturated: τ_vi − (τ_st−τ_co)/b e^{−ω/b}
        let s1 = 20.0 - 350.0 / 0.5 * (-2.0f64).exp();
        assert!((f.slope(1.0) - s1).abs() < 1e-9);
        let iv = f.negative_slope_intervals(10.0);
        assert_eq!(iv.len(), 1);
        let upper = 0.5 * (700.0f64 / 20.0).ln(); // e^{-ω/b} = τ_vi b/(τ_st−τ_co)
        assert!((iv[0].1 - upper).abs() < 1e-8, "{:?} vs {upper}", iv);
        assert!(iv[0].0 > 0.0 && iv[0].0 < 0.1);
    }

    #[test]
    fn negative_slope_search_converges_at_high_speed() {
        // a Stribeck velocity of 1e6 rad/s moves the upper edge to ≈ 1e6 · ln(τ_st−τ_co)/(b τ_vi)…
        // far above 5e5 rad/s, where an absolute tolerance of 1e-10 cannot converge
        let p = FrictionParams { b_sb: 1e6, tau_vi: 1e-6, ..FrictionParams::default() };
        let f = Friction::from(&p);
        let iv = f.negative_slope_intervals(1e8);
        assert_eq!(iv.len(), 1, "{iv:?}");
        // the edge where τ_vi = (τ_st − τ_co)/b e^{−ω/b}: ω = b ln((τ_st − τ_co)/(b τ_vi))
        let upper = 1e6 * (350.0f64 / (1e6 * 1e-6)).ln();
        assert!((iv[0].1 / upper - 1.0).abs() < 1e-9, "{:?} vs {upper}", iv);
    }
}
