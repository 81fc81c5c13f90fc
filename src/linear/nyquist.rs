//! Gain margins from the frequency response: the gains g > 0 at which a closed-loop pole of
//! 1 + g L(s) = 0 crosses the imaginary axis, and the resulting stable gain intervals.
//!
//! This is the root locus seen from the jω axis (the Nyquist criterion in its crossing
//! form): a pole is on the axis at s = jω exactly when L(jω) is real and negative, at the
//! gain g = −1/L(jω). There it moves with ds/dg = 1/(g² L′(jω)), so it enters the right
//! half plane as g grows iff Re L′(jω) > 0, i.e. iff Im L(jω) increases with ω (L′ = −j
//! dL/dω). With Z₀ unstable closed-loop poles for g → 0⁺ (the open-loop RHP poles, plus a
//! marginal pole that leaves to the right), the number of unstable poles at g is
//! Z(g) = Z₀ + Σ_{g_i < g} Δ_i, Δ_i = ±2 for a pair (ω_i > 0) and ±1 for a real pole (ω_i = 0).
//!
//! Why: a root-locus scan needs all closed-loop eigenvalues at many gains (O(n²) to O(n³)
//! each; 0.35 s for the PI loop and 2 s for the full-order P̃ at n = 100). L(jω) costs one
//! O(n) tridiagonal solve, so all crossings of a loop cost a few thousand such solves.
//! The frequency grid is seeded around every lightly damped pole and zero (where the phase
//! turns fast) and refined until the phase changes by less than π/8 between neighbours, so
//! no crossing is skipped; a count that would go negative means one was, and is reported as
//! an error rather than a wrong interval. Tests compare the intervals with the eigenvalue
//! scans of [`crate::analysis::thresholds`].

use crate::error::{Error, Result};
use crate::linear::tridiag::C64;

/// A gain at which closed-loop poles cross the imaginary axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisCrossing {
    /// Frequency of the crossing [rad/s] (0: a real pole through s = 0).
    pub omega: f64,
    /// The gain g = −1/L(jω).
    pub gain: f64,
    /// Change of the number of RHP poles as g grows through `gain` (±1 or ±2).
    pub delta: i32,
}

/// The stability picture of 1 + g L(s) = 0 over g ∈ (0, ∞).
#[derive(Debug, Clone, PartialEq)]
pub struct GainStability {
    /// Unstable closed-loop poles for g → 0⁺.
    pub z0: i32,
    /// All crossings, ascending in gain.
    pub crossings: Vec<AxisCrossing>,
    /// Gain intervals with no RHP pole (the last may end at +∞).
    pub stable: Vec<(f64, f64)>,
    /// Unstable poles as g → ∞ (for relative degree 1 with a positive high-frequency gain
    /// of g L: the number of RHP zeros of L).
    pub z_inf: i32,
    /// Evaluations of L(jω).
    pub evals: usize,
}

impl GainStability {
    /// Lower end of the interval that reaches g = ∞ (the k* of a high-gain loop), if any.
    pub fn k_star(&self) -> Option<f64> {
        self.stable.last().filter(|iv| iv.1.is_infinite()).map(|iv| iv.0)
    }

    /// Whether g is in a stable interval.
    pub(crate) fn is_stable_at(&self, g: f64) -> bool {
        self.stable.iter().any(|&(a, b)| g > a && g < b)
    }
}

/// Finds the axis crossings of 1 + g L(s) = 0 from L(jω).
///
/// * `l(ω)` = L(jω) for ω ≥ 0 (may be infinite at ω = 0 for a loop with an integrator);
/// * `features`: (ω_c, w) of lightly damped poles and zeros (ω_c = |Im|, w = |Re|), where
///   the grid is refined first;
/// * `omega_hi`: above it L is taken to roll off without further crossings.
/// * `z0`: the unstable closed-loop poles for small gains.
pub(crate) fn gain_stability(
    l: &mut dyn FnMut(f64) -> Result<C64>,
    features: &[(f64, f64)],
    omega_lo: f64,
    omega_hi: f64,
    z0: i32,
) -> Result<GainStability> {
    if !(omega_lo > 0.0 && omega_hi > omega_lo && omega_hi.is_finite()) {
        return Err(Error::Degenerate(format!("frequency range [{omega_lo}, {omega_hi}] is not valid")));
    }
    let mut evals = 0usize;
    let mut eval = |w: f64, evals: &mut usize| -> Result<C64> {
        *evals += 1;
        let v = l(w)?;
        if !(v.re.is_finite() && v.im.is_finite()) {
            return Err(Error::Degenerate(format!(
                "L(jω) is not finite at ω = {w:.6e} rad/s (a pole on the imaginary axis?)"
            )));
        }
        Ok(v)
    };
    // seed grid: log grid plus points around each feature
    let decades = (omega_hi / omega_lo).log10();
    let nlog = (decades * 24.0).ceil() as usize;
    let mut grid: Vec<f64> =
        (0..=nlog).map(|i| omega_lo * (omega_hi / omega_lo).powf(i as f64 / nlog as f64)).collect();
    const OFFS: [f64; 9] = [-10.0, -3.0, -1.0, -0.5, 0.0, 0.5, 1.0, 3.0, 10.0];
    for &(wc, w) in features {
        if !(wc > omega_lo && wc < omega_hi) {
            continue;
        }
        let w = w.max(1e-9 * wc);
        for t in OFFS {
            let x = wc + t * w;
            if x > omega_lo && x < omega_hi {
                grid.push(x);
            }
        }
    }
    grid.sort_by(f64::total_cmp);
    grid.dedup_by(|a, b| (*a - *b).abs() <= 1e-13 * b.abs());
    let mut pts: Vec<(f64, C64)> = Vec::with_capacity(grid.len() * 2);
    for &w in &grid {
        pts.push((w, eval(w, &mut evals)?));
    }
    // refine until the phase turns by less than π/8 between neighbours
    let max_evals = 200_000;
    let mut refined: Vec<(f64, C64)> = Vec::with_capacity(pts.len() * 2);
    let mut stack: Vec<(f64, C64)> = Vec::new();
    refined.push(pts[0]);
    for &p in &pts[1..] {
        stack.push(p);
        while let Some(&(wb, lb)) = stack.last() {
            let (wa, la) = *refined.last().unwrap_or(&p);
            let turn = (lb / la).arg().abs();
            if turn > std::f64::consts::PI / 8.0 && wb - wa > 1e-12 * wb && evals < max_evals {
                let wm = 0.5 * (wa + wb);
                let lm = eval(wm, &mut evals)?;
                stack.push((wm, lm));
            } else {
                refined.push((wb, lb));
                stack.pop();
            }
        }
    }
    if evals >= max_evals {
        return Err(Error::NoConvergence {
            what: "Nyquist crossing search".into(),
            detail: format!("more than {max_evals} evaluations of L(jω)"),
        });
    }
    let mut crossings = Vec::new();
    // ω = 0: a real pole crosses s = 0 if L(0) is finite and negative
    let l0 = eval(0.0, &mut evals).ok();
    if let Some(l0) = l0 {
        if l0.re < 0.0 && l0.im.abs() <= 1e-12 * l0.re.abs() {
            // d Im L / dω at 0⁺ from the first grid point
            let (w1, l1) = refined[0];
            let slope = l1.im / w1;
            if slope != 0.0 {
                crossings.push(AxisCrossing {
                    omega: 0.0,
                    gain: -1.0 / l0.re,
                    delta: if slope > 0.0 { 1 } else { -1 },
                });
            }
        }
    }
    // a sample with Im L exactly 0 is moved by a hair toward its left neighbour's side, so
    // that a crossing through a grid point is still seen as one sign change
    for k in 1..refined.len() {
        if refined[k].1.im == 0.0 {
            let prev = refined[k - 1].1.im;
            refined[k].1.im = if prev == 0.0 { f64::MIN_POSITIVE } else { prev.signum() * f64::MIN_POSITIVE };
        }
    }
    for pair in refined.windows(2) {
        let ((mut wa, mut la), (mut wb, mut lb)) = (pair[0], pair[1]);
        if la.im == 0.0 || la.im.signum() == lb.im.signum() {
            continue;
        }
        let rising = lb.im > la.im;
        // Illinois (regula falsi with halving of the retained end's value): superlinear,
        // and the bracket is kept, so it cannot wander off to another crossing
        let (mut fa, mut fb) = (la.im, lb.im);
        let mut side = 0i8;
        for _ in 0..100 {
            if wb - wa <= 1e-13 * wb {
                break;
            }
            let mut wm = wb - fb * (wb - wa) / (fb - fa);
            if !(wm > wa && wm < wb) {
                wm = 0.5 * (wa + wb);
            }
            let lm = eval(wm, &mut evals)?;
            if lm.im == 0.0 {
                (wa, la, wb, lb) = (wm, lm, wm, lm);
                break;
            }
            if lm.im.signum() == fa.signum() {
                (wa, la, fa) = (wm, lm, lm.im);
                if side == -1 {
                    fb *= 0.5;
                }
                side = -1;
            } else {
                (wb, lb, fb) = (wm, lm, lm.im);
                if side == 1 {
                    fa *= 0.5;
                }
                side = 1;
            }
            if (wb - wa).abs() <= 1e-13 * wb {
                break;
            }
        }
        // interpolate Re L at the zero of Im L
        let s = if la.im == lb.im { 0.0 } else { la.im / (la.im - lb.im) };
        let re = la.re + s * (lb.re - la.re);
        if re < 0.0 {
            crossings.push(AxisCrossing {
                omega: wa + s * (wb - wa),
                gain: -1.0 / re,
                delta: if rising { 2 } else { -2 },
            });
        }
    }
    crossings.sort_by(|a, b| a.gain.total_cmp(&b.gain));
    let mut stable = Vec::new();
    let mut z = z0;
    let mut start = if z == 0 { Some(0.0) } else { None };
    for c in &crossings {
        let nz = z + c.delta;
        if nz < 0 {
            return Err(Error::NoConvergence {
                what: "Nyquist crossing count".into(),
                detail: format!(
                    "the count of unstable poles went negative at g = {:.6e} (ω = {:.6e}): a crossing was missed",
                    c.gain, c.omega
                ),
            });
        }
        if z == 0 && nz > 0 {
            if let Some(s) = start.take() {
                if c.gain > s {
                    stable.push((s, c.gain));
                }
            }
        } else if z > 0 && nz == 0 {
            start = Some(c.gain);
        }
        z = nz;
    }
    if let Some(s) = start {
        stable.push((s, f64::INFINITY));
    }
    Ok(GainStability { z0, crossings, stable, z_inf: z, evals })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn third_order_lag_is_stable_below_8() {
        // L = 1/(s+1)³: stable for g < 8, a pair crosses at ω = √3
        let mut l = |w: f64| Ok(C64::new(1.0, 0.0) / (C64::new(1.0, w)).powi(3));
        let gs = gain_stability(&mut l, &[], 1e-3, 1e3, 0).unwrap();
        assert_eq!(gs.crossings.len(), 1);
        assert!((gs.crossings[0].gain - 8.0).abs() < 1e-9, "{:?}", gs.crossings);
        assert!((gs.crossings[0].omega - 3f64.sqrt()).abs() < 1e-9);
        assert_eq!(gs.stable.len(), 1);
        assert!(gs.stable[0].0 == 0.0 && (gs.stable[0].1 - 8.0).abs() < 1e-9);
        assert_eq!(gs.z_inf, 2);
    }

    #[test]
    fn unstable_pole_needs_a_minimum_gain() {
        // L = 1/(s − 1): one RHP pole, stable for g > 1 (real pole through s = 0)
        let mut l = |w: f64| Ok(C64::new(1.0, 0.0) / C64::new(-1.0, w));
        let gs = gain_stability(&mut l, &[], 1e-3, 1e3, 1).unwrap();
        assert_eq!(gs.crossings.len(), 1);
        assert!((gs.k_star().unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(gs.z_inf, 0);
    }

    #[test]
    fn lightly_damped_zero_pair_limits_high_gain() {
        // L = (s² − 0.02 s + 4)/((s+1)(s+2)(s+3)): RHP zero pair at 0.01 ± 2j, relative
        // degree 1: unstable for large g, stable for small g up to the crossing near ω = 2.
        let mut l = |w: f64| {
            let s = C64::new(0.0, w);
            Ok((s * s - s * 0.02 + 4.0) / ((s + 1.0) * (s + 2.0) * (s + 3.0)))
        };
        let gs = gain_stability(&mut l, &[(2.0, 0.01)], 1e-3, 1e3, 0).unwrap();
        assert_eq!(gs.z_inf, 2);
        assert_eq!(gs.stable.len(), 1);
        let g = gs.stable[0].1;
        // check with the characteristic polynomial: (s+1)(s+2)(s+3) + g (s² − 0.02 s + 4)
        let cp = |g: f64| vec![1.0, 6.0 + g, 11.0 - 0.02 * g, 6.0 + 4.0 * g];
        let ab = |p: Vec<f64>| crate::linear::poly::roots(&p).unwrap().iter().map(|r| r.re).fold(f64::MIN, f64::max);
        assert!(ab(cp(g * 0.999)) < 0.0 && ab(cp(g * 1.001)) > 0.0, "boundary {g}");
    }
}
