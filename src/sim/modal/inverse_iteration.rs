//! Eigenvectors of a tridiagonal matrix for known eigenvalues, by inverse iteration: one
//! O(m) factorization of T − σI per eigenvalue (σ a hair off it) and a few O(m) solves. The
//! decomposition needs one per mode, so they are run [`LANES`] at a time, side by side.

use crate::linear::tridiag::{TriLu, C64};

/// Inverse iterations run side by side (their recurrences are serial; several independent
/// ones keep the core busy).
const LANES: usize = 4;

/// Inverse-iteration solves before a vector's residual is tested. One solve from the fixed
/// start vector already meets the residual test ([`RESIDUAL_TOLERANCE`]) for almost every
/// eigenvalue, but leaves the other modes' components at up to ≈ residual / gap, worst at the
/// load-end speed: too coarse for the probe of [`super::basis_tolerance`] at rtol 1e-8
/// (scenario 1, n = 100 … 400), where a refused basis leaves the run to Rodas4. A second
/// solve squares that contamination away (the bases then reproduce a probe state to
/// 1e-14 … 4e-13), for one more O(n) solve per mode.
const MIN_SOLVES: usize = 2;

/// Inverse-iteration solves at most before an eigenvalue is given up.
const MAX_SOLVES: usize = 4;

/// The shift's distance from the eigenvalue, relative to ‖T‖ (in both the real and the
/// imaginary part): close enough for fast convergence, far enough to keep T − σI regular.
const SHIFT_OFFSET: f64 = 1e-13;

/// The residual max_i |(T v − λ v)_i| a vector (scaled to max_i |v_i| = 1) must meet,
/// relative to ‖T‖.
const RESIDUAL_TOLERANCE: f64 = 1e-9;

/// |Re z| + |Im z| (LAPACK's cabs1): the cheap norm the pivoting and scaling use.
#[inline]
pub(super) fn manhattan_norm(z: C64) -> f64 {
    z.re.abs() + z.im.abs()
}

/// The shift σ of the inverse iteration for the eigenvalue `lam` of a matrix of norm `norm`.
fn shift_for(lam: C64, norm: f64) -> C64 {
    lam + C64::new(SHIFT_OFFSET * norm, SHIFT_OFFSET * norm)
}

/// Entry i of the start vector of every inverse iteration (fixed, so that a decomposition is
/// reproducible, and with no zero component along any mode in practice).
fn start_entry(i: usize) -> C64 {
    C64::new(1.0 + 0.1 * (i as f64 * 0.7).sin(), 0.0)
}

/// Eigenvector of a tridiagonal matrix (given by its diagonals) for the eigenvalue lam, by
/// inverse iteration with a shift [`SHIFT_OFFSET`]·‖T‖ off lam ([`TriLu`], O(m) per solve);
/// `None` if the residual stays above [`RESIDUAL_TOLERANCE`]·‖T‖ (or the shifted matrix is
/// exactly singular).
pub(super) fn inverse_iteration(lower: &[f64], diag: &[f64], upper: &[f64], lam: C64, norm: f64) -> Option<Vec<C64>> {
    let m = diag.len();
    if m == 0 {
        return None;
    }
    let shift = shift_for(lam, norm);
    let lu = TriLu::factor(
        lower.iter().map(|&x| C64::new(x, 0.0)).collect(),
        diag.iter().map(|&x| C64::new(x, 0.0) - shift).collect(),
        upper.iter().map(|&x| C64::new(x, 0.0)).collect(),
    )
    .ok()?;
    let mut v: Vec<C64> = (0..m).map(start_entry).collect();
    for it in 0..MAX_SOLVES {
        lu.solve_in_place(&mut v);
        let mx = v.iter().fold(0.0f64, |a, x| a.max(manhattan_norm(*x)));
        if !(mx > 0.0 && mx.is_finite()) {
            return None;
        }
        let inv = 1.0 / mx;
        for x in v.iter_mut() {
            *x *= inv;
        }
        if it + 1 >= MIN_SOLVES && residual(lower, diag, upper, lam, &v) <= RESIDUAL_TOLERANCE * norm {
            return Some(v);
        }
    }
    None
}

/// The residual max_i |(T v − λ v)_i| (in |re| + |im|) of a tridiagonal T.
pub(super) fn residual(lower: &[f64], diag: &[f64], upper: &[f64], lam: C64, v: &[C64]) -> f64 {
    let m = diag.len();
    let mut res = 0.0f64;
    for i in 0..m {
        let mut r = (C64::new(diag[i], 0.0) - lam) * v[i];
        if i > 0 {
            r += lower[i - 1] * v[i - 1];
        }
        if i + 1 < m {
            r += upper[i] * v[i + 1];
        }
        res = res.max(manhattan_norm(r));
    }
    res
}

/// The LU factorizations of T − σ_q I for [`LANES`] shifts σ_q side by side, with partial
/// pivoting as [`TriLu`] does it (LAPACK's zgttrf), lane q of every row next to the others.
struct InterleavedLu {
    /// U's diagonal, as reciprocals after [`InterleavedLu::factor`]
    pivots: Vec<[C64; LANES]>,
    /// U's first superdiagonal
    upper1: Vec<[C64; LANES]>,
    /// U's second superdiagonal (fill-in of the row swaps)
    upper2: Vec<[C64; LANES]>,
    /// L's multipliers
    multipliers: Vec<[C64; LANES]>,
    /// whether rows i and i + 1 were swapped
    swapped: Vec<[bool; LANES]>,
}

impl InterleavedLu {
    /// The workspace for m × m matrices (m ≥ 2).
    fn new(m: usize) -> Self {
        let zero = [C64::new(0.0, 0.0); LANES];
        InterleavedLu {
            pivots: vec![zero; m],
            upper1: vec![zero; m],
            upper2: vec![zero; m],
            multipliers: vec![zero; m],
            swapped: vec![[false; LANES]; m],
        }
    }

    /// Factors T − σ_q I for the lanes' shifts; a lane whose factorization meets a zero pivot
    /// comes back false.
    fn factor(&mut self, lower: &[f64], diag: &[f64], upper: &[f64], shift: &[C64; LANES]) -> [bool; LANES] {
        let m = diag.len();
        let zero = C64::new(0.0, 0.0);
        let (d, du, du2) = (&mut self.pivots, &mut self.upper1, &mut self.upper2);
        for i in 0..m {
            d[i] = shift.map(|s| C64::new(diag[i], 0.0) - s);
            du[i] = [C64::new(if i + 1 < m { upper[i] } else { 0.0 }, 0.0); LANES];
            du2[i] = [zero; LANES];
        }
        let mut ok = [true; LANES];
        for i in 0..m - 1 {
            let dl = lower[i];
            for q in 0..LANES {
                let di = d[i][q];
                if manhattan_norm(di) >= dl.abs() {
                    let ns = di.norm_sqr();
                    if !(ns > 0.0) {
                        ok[q] = false;
                        d[i][q] = C64::new(1.0, 0.0);
                        continue;
                    }
                    let f = di.conj() * (dl / ns);
                    self.multipliers[i][q] = f;
                    self.swapped[i][q] = false;
                    let t = f * du[i][q];
                    d[i + 1][q] -= t;
                } else {
                    let f = di / dl;
                    self.multipliers[i][q] = f;
                    self.swapped[i][q] = true;
                    d[i][q] = C64::new(dl, 0.0);
                    let temp = d[i + 1][q];
                    d[i + 1][q] = du[i][q] - f * temp;
                    if i + 2 < m {
                        du2[i][q] = du[i + 1][q];
                        du[i + 1][q] = -f * du[i + 1][q];
                    }
                    du[i][q] = temp;
                }
            }
        }
        // the pivots' reciprocals, so that a solve multiplies only (a zero last pivot: that
        // lane fails)
        for row in d.iter_mut() {
            for q in 0..LANES {
                let x = row[q];
                let ns = x.norm_sqr();
                if ns > 0.0 {
                    row[q] = x.conj() * (1.0 / ns);
                } else {
                    ok[q] = false;
                    row[q] = zero;
                }
            }
        }
        ok
    }

    /// b ← (T − σ_q I)⁻¹ b in every lane.
    fn solve(&self, b: &mut [[C64; LANES]]) {
        let m = b.len();
        let (d, du, du2) = (&self.pivots, &self.upper1, &self.upper2);
        for i in 0..m - 1 {
            for q in 0..LANES {
                if self.swapped[i][q] {
                    let tb = b[i][q];
                    b[i][q] = b[i + 1][q];
                    b[i + 1][q] = tb - self.multipliers[i][q] * b[i + 1][q];
                } else {
                    let t = self.multipliers[i][q] * b[i][q];
                    b[i + 1][q] -= t;
                }
            }
        }
        for q in 0..LANES {
            b[m - 1][q] *= d[m - 1][q];
            b[m - 2][q] = (b[m - 2][q] - du[m - 2][q] * b[m - 1][q]) * d[m - 2][q];
        }
        for i in (0..m - 2).rev() {
            for q in 0..LANES {
                b[i][q] = (b[i][q] - du[i][q] * b[i + 1][q] - du2[i][q] * b[i + 2][q]) * d[i][q];
            }
        }
    }
}

/// Scales every lane of `b` to max_i |b_i| = 1 (a lane already done too, so that nothing
/// overflows); a lane with no finite, nonzero maximum fails.
fn normalize_lanes(b: &mut [[C64; LANES]], ok: &mut [bool; LANES]) {
    let mut mx = [0.0f64; LANES];
    for x in b.iter() {
        for q in 0..LANES {
            mx[q] = mx[q].max(manhattan_norm(x[q]));
        }
    }
    let mut inv = [0.0; LANES];
    for q in 0..LANES {
        if !(mx[q] > 0.0 && mx[q].is_finite()) {
            ok[q] = false;
        }
        inv[q] = if ok[q] { 1.0 / mx[q] } else { 0.0 };
    }
    for x in b.iter_mut() {
        for q in 0..LANES {
            x[q] *= inv[q];
        }
    }
}

/// [`inverse_iteration`] for many eigenvalues, written into `out` (mode-major,
/// `lams.len()` × m): the factorization and solve of [`inverse_iteration`] (the same partial
/// pivoting, the same start vector), for [`LANES`] shifts at a time. The pivots' reciprocals
/// are taken once per factorization, so a solve multiplies only. Up to [`MAX_SOLVES`] solves,
/// as [`inverse_iteration`]; a lane that fails (a zero pivot, no convergence) is redone by
/// [`inverse_iteration`] alone. `Err(j)`: eigenvalue `j` has no vector.
pub(super) fn inverse_iterations_into(
    lower: &[f64],
    diag: &[f64],
    upper: &[f64],
    lams: &[C64],
    norm: f64,
    out: &mut [C64],
) -> Result<(), usize> {
    let m = diag.len();
    if m < 2 {
        for (j, &l) in lams.iter().enumerate() {
            out[j * m..(j + 1) * m].copy_from_slice(&inverse_iteration(lower, diag, upper, l, norm).ok_or(j)?);
        }
        return Ok(());
    }
    let mut lu = InterleavedLu::new(m);
    let mut b = vec![[C64::new(0.0, 0.0); LANES]; m];
    for (c, chunk) in lams.chunks(LANES).enumerate() {
        let j0 = c * LANES;
        let shift: [C64; LANES] = std::array::from_fn(|q| shift_for(chunk[q.min(chunk.len() - 1)], norm));
        let mut ok = lu.factor(lower, diag, upper, &shift);
        for i in 0..m {
            b[i] = [start_entry(i); LANES];
        }
        let mut found = [false; LANES];
        for it in 0..MAX_SOLVES {
            lu.solve(&mut b);
            normalize_lanes(&mut b, &mut ok);
            if it + 1 < MIN_SOLVES {
                continue;
            }
            for (q, &lam) in chunk.iter().enumerate() {
                if ok[q] && !found[q] {
                    let v = &mut out[(j0 + q) * m..(j0 + q + 1) * m];
                    for (o, x) in v.iter_mut().zip(&b) {
                        *o = x[q];
                    }
                    found[q] = residual(lower, diag, upper, lam, v) <= RESIDUAL_TOLERANCE * norm;
                }
            }
            if (0..chunk.len()).all(|q| found[q] || !ok[q]) {
                break;
            }
        }
        // a lane without a vector: its own inverse iteration (a singular pivot here is an exact
        // zero of the interleaved factorization, which the scalar one meets too)
        for (q, &lam) in chunk.iter().enumerate() {
            if !found[q] {
                let v = inverse_iteration(lower, diag, upper, lam, norm).ok_or(j0 + q)?;
                out[(j0 + q) * m..(j0 + q + 1) * m].copy_from_slice(&v);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linear::tridiag::Tridiag;

    /// The interleaved inverse iterations give each eigenvalue's own eigenvector (residual
    /// within the 1e-9·‖T‖ they promise, parallel to the scalar iteration's), for a count of
    /// eigenvalues that is not a multiple of the lanes, on a shaft-like matrix.
    #[test]
    fn interleaved_eigenvectors_match_the_scalar_ones() {
        let m = 61;
        let lower: Vec<f64> = (0..m - 1).map(|i| -1.0 - 0.3 * (i as f64 * 0.37).sin()).collect();
        let upper: Vec<f64> = (0..m - 1).map(|i| 2.0 + 0.5 * (i as f64 * 0.91).cos()).collect();
        let diag: Vec<f64> = (0..m).map(|i| if i % 2 == 0 { -0.02 * (1.0 + (i as f64).sqrt()) } else { 0.0 }).collect();
        let t = Tridiag { lower: lower.clone(), diag: diag.clone(), upper: upper.clone() };
        let lams: Vec<C64> = t.eigenvalues().unwrap().into_iter().filter(|z| z.im >= 0.0).take(2 * LANES + 3).collect();
        assert_eq!(lams.len(), 2 * LANES + 3);
        let norm = 4.0;
        let mut batch = vec![C64::new(0.0, 0.0); lams.len() * m];
        inverse_iterations_into(&lower, &diag, &upper, &lams, norm, &mut batch).expect("eigenvectors");
        for (lam, v) in lams.iter().zip(batch.chunks(m)) {
            assert!(residual(&lower, &diag, &upper, *lam, v) <= 1e-9 * norm, "λ = {lam}");
            let w = inverse_iteration(&lower, &diag, &upper, *lam, norm).expect("the scalar one");
            // parallel: |vᴴw| = |v| |w|
            let vw = v.iter().zip(&w).fold(C64::new(0.0, 0.0), |a, (x, y)| a + x.conj() * y).norm();
            let (nv, nw) = (
                v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt(),
                w.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt(),
            );
            assert!((vw / (nv * nw) - 1.0).abs() < 1e-9, "λ = {lam}: cos = {}", vw / (nv * nw));
        }
    }
}
