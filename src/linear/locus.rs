//! Root-locus studies: the gain intervals in which a closed loop is stable.

use crate::error::Result;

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
