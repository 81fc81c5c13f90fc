//! Root-locus studies: the gain intervals in which a closed loop is stable.

use crate::error::{Error, Result};
use crate::linear::periodic::{continue_branches, with_conjugates};
use crate::linear::tridiag::{sort_spectrum, EigMethod, MethodCounts, Tridiag, C64};
use crate::scenario::limits;

/// The spectra of a tridiagonal closed loop along a root locus, gain after gain: each one
/// continued from the last ([`continue_branches`], O(1) work per eigenvalue), the start of
/// each branch predicted by the secant through its last two roots in the parameter `p` in
/// which the characteristic polynomial is linear (the gain of a loop u = k·e: a branch that
/// runs off to infinity moves in proportion to it). Where the continued roots are not the
/// whole spectrum (two branches met), the spectrum is found afresh
/// ([`Tridiag::eigenvalues_with_method`]), and the methods used are counted. The time those
/// fresh spectra take is estimated as they come (O(n²) each, O(n³) where the QL fails too);
/// past a quarter of the analysis budget the tracker refuses to go on (at extreme gains, where the
/// matrix's largest entry dwarfs the rest, the continued and the transfer-form spectra cannot
/// show the band's roots apart, and every gain would fall back).
#[derive(Debug, Default)]
pub struct Tracker {
    /// The branches (roots with Im ≥ 0, in branch order) at the last two parameters.
    last: Option<(f64, Vec<C64>)>,
    before: Option<(f64, Vec<C64>)>,
    /// The spectra each method gave.
    pub counts: MethodCounts,
    /// The estimated time of the fresh spectra so far \[s\].
    fresh_s: f64,
}

impl Tracker {
    /// A tracker with no spectrum yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// All eigenvalues of `t`, the closed loop at the parameter `p` (sorted as
    /// [`Tridiag::eigenvalues`] sorts them; conjugate pairs exact).
    pub fn spectrum(&mut self, p: f64, t: &Tridiag) -> Result<Vec<C64>> {
        let starts = self.predict(p);
        if let (Some(starts), Some((_, b1))) = (&starts, &self.last) {
            if let Some(roots) = continue_branches(t, starts, b1) {
                self.counts.add(EigMethod::Continued);
                let mut v = with_conjugates(roots.clone());
                sort_spectrum(&mut v);
                self.before = self.last.replace((p, roots));
                return Ok(v);
            }
        }
        let (v, how) = t.eigenvalues_with_method()?;
        self.counts.add(how);
        self.fresh_s += fresh_cost_s(how, t.dim());
        if self.fresh_s > FRESH_BUDGET_S {
            return Err(Error::NoConvergence {
                what: "root locus".into(),
                detail: format!(
                    "the spectra of {} gains up to p = {p:e} could not be continued ({} by the QL, {} dense): the fresh ones would take more than {FRESH_BUDGET_S:.0} s; narrow the gain range",
                    self.counts.total() - self.counts.continued,
                    self.counts.ql,
                    self.counts.dense,
                ),
            });
        }
        let fresh: Vec<C64> = v.iter().copied().filter(|z| z.im >= 0.0).collect();
        // the fresh roots in the order of the branches they continue, where that is one to one
        // (so that the next gain has its secant); otherwise the branches start anew here
        match starts.as_deref().and_then(|s| match_branches(s, &fresh)) {
            Some(ordered) => self.before = self.last.replace((p, ordered)),
            None => {
                self.before = None;
                self.last = Some((p, fresh));
            }
        }
        Ok(v)
    }

    /// The predicted roots at p, one for each branch: the secant through the last two, or the
    /// last roots where there is only one set (or the sets are of different branches).
    fn predict(&self, p: f64) -> Option<Vec<C64>> {
        let (p1, b1) = self.last.as_ref()?;
        Some(match &self.before {
            Some((p0, b0)) if b0.len() == b1.len() && p1 != p0 => {
                let r = (p - p1) / (p1 - p0);
                b1.iter().zip(b0).map(|(z1, z0)| z1 + (z1 - z0) * r).collect()
            }
            _ => b1.clone(),
        })
    }
}

/// The most time a [`Tracker`]'s fresh spectra may take \[s\]: a quarter of the analysis
/// budget (the analysis tracks two loci, and the sweep its poles and zeros).
const FRESH_BUDGET_S: f64 = limits::ANALYSIS_BUDGET_S / 4.0;

/// The estimated time of a fresh spectrum of order m found by `how` \[s\]: the transfer
/// form's distinctness test is O(m²) (≈ 1.1e-9 m² s measured at n = 2000), the QL O(m²)
/// (≈ 1.8e-8 m²), a dense Schur decomposition O(m³).
fn fresh_cost_s(how: EigMethod, m: usize) -> f64 {
    let m = m as f64;
    match how {
        EigMethod::Continued | EigMethod::TransferForm => 1.5e-9 * m * m,
        EigMethod::Ql => 2e-8 * m * m,
        EigMethod::Dense => limits::DENSE_EIG_S_PER_M3 * m * m * m,
    }
}

/// `roots` reordered so that the i-th is the one nearest to `predicted[i]`, if that pairs them
/// one to one (as many roots as predictions, no root nearest to two).
fn match_branches(predicted: &[C64], roots: &[C64]) -> Option<Vec<C64>> {
    if predicted.len() != roots.len() {
        return None;
    }
    let mut taken = vec![false; roots.len()];
    let mut out = Vec::with_capacity(roots.len());
    for q in predicted {
        let (j, _) =
            roots.iter().enumerate().map(|(j, z)| (j, (z - q).norm_sqr())).min_by(|a, b| a.1.total_cmp(&b.1))?;
        if std::mem::replace(&mut taken[j], true) {
            return None;
        }
        out.push(roots[j]);
    }
    Some(out)
}

/// Stable gain intervals of a loop whose closed-loop spectral abscissa (largest real part
/// of the closed-loop poles) is `abscissa(k)`. The range [lo, hi] is scanned on a log grid
/// with `per_decade` points per decade; each change of stability is bisected (in log k) to a
/// relative width of 1e-7. Stable means abscissa < 0. Intervals that touch `lo` or `hi`
/// are clipped there (the caller reports the scanned range).
pub(crate) fn stable_intervals(
    lo: f64,
    hi: f64,
    per_decade: usize,
    abscissa: &mut dyn FnMut(f64) -> Result<f64>,
) -> Result<Vec<(f64, f64)>> {
    // in logarithms: hi / lo may overflow (1e-200 … 1e200); the point count is computed in
    // f64 and capped (the scenario validator refuses scans above 1e4 points)
    let (llo, lhi) = (lo.log10(), hi.log10());
    let decades = lhi - llo;
    let npts = (decades * per_decade as f64).ceil().clamp(2.0, 1e6) as usize;
    let grid: Vec<f64> = (0..=npts).map(|i| 10f64.powf(llo + decades * i as f64 / npts as f64)).collect();
    let mut stable = Vec::with_capacity(grid.len());
    for &k in &grid {
        stable.push(abscissa(k)? < 0.0);
    }
    let mut edge = |mut a: f64, mut b: f64, sa: bool| -> Result<f64> {
        while b / a > 1.0 + 1e-7 {
            let m = (a * b).sqrt();
            if (abscissa(m)? < 0.0) == sa {
                a = m;
            } else {
                b = m;
            }
        }
        Ok((a * b).sqrt())
    };
    let mut out = Vec::new();
    let mut start = if stable[0] { Some(lo) } else { None };
    for i in 0..npts {
        match (stable[i], stable[i + 1]) {
            (false, true) => start = Some(edge(grid[i], grid[i + 1], false)?),
            (true, false) => {
                let e = edge(grid[i], grid[i + 1], true)?;
                out.push((start.unwrap_or(lo), e));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, hi));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_bisected_interval() {
        // stable for 90 < k < 1500
        let mut f = |k: f64| Ok(if k > 90.0 && k < 1500.0 { -1.0 } else { 1.0 });
        let iv = stable_intervals(1.0, 1e7, 8, &mut f).unwrap();
        assert_eq!(iv.len(), 1);
        assert!((iv[0].0 / 90.0 - 1.0).abs() < 1e-6 && (iv[0].1 / 1500.0 - 1.0).abs() < 1e-6, "{iv:?}");
    }

    #[test]
    fn huge_range_does_not_overflow() {
        // hi / lo = 1e400 overflows to inf: the grid is built in logarithms (no capacity overflow)
        let mut f = |k: f64| Ok(if k > 90.0 && k < 1500.0 { -1.0 } else { 1.0 });
        let iv = stable_intervals(1e-200, 1e200, 2, &mut f).unwrap();
        assert_eq!(iv.len(), 1);
        assert!((iv[0].0 / 90.0 - 1.0).abs() < 1e-6 && (iv[0].1 / 1500.0 - 1.0).abs() < 1e-6, "{iv:?}");
    }
}
