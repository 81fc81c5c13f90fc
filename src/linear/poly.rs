//! Real polynomials, highest power first (as in python-control and the JSON outputs).

use super::tridiag::{conjugate_pairs, dense_eigenvalues, C64};
use crate::error::Result;
use nalgebra::DMatrix;

/// Removes leading coefficients that are exactly zero or negligible relative to the largest
/// (|c| ≤ `rel` · max |c|). Keeps at least one coefficient.
pub fn trim(p: &[f64], rel: f64) -> Vec<f64> {
    let m = p.iter().fold(0.0f64, |a, &c| a.max(c.abs()));
    let first = p.iter().position(|&c| c.abs() > rel * m).unwrap_or(p.len().saturating_sub(1));
    if p.is_empty() {
        vec![0.0]
    } else {
        p[first..].to_vec()
    }
}

/// Degree (after exact leading-zero trimming).
pub fn degree(p: &[f64]) -> usize {
    trim(p, 0.0).len() - 1
}

/// Product of two polynomials.
pub(crate) fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    if a.is_empty() || b.is_empty() {
        return vec![0.0];
    }
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, &x) in a.iter().enumerate() {
        for (j, &y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// Sum of two polynomials (aligned at the constant term).
pub fn add(a: &[f64], b: &[f64]) -> Vec<f64> {
    let n = a.len().max(b.len());
    let mut out = vec![0.0; n];
    for (k, &x) in a.iter().rev().enumerate() {
        out[n - 1 - k] += x;
    }
    for (k, &x) in b.iter().rev().enumerate() {
        out[n - 1 - k] += x;
    }
    out
}

/// Scales a polynomial.
pub fn scale(a: &[f64], s: f64) -> Vec<f64> {
    a.iter().map(|&x| x * s).collect()
}

/// Evaluates at a complex point (Horner).
pub fn eval(p: &[f64], s: C64) -> C64 {
    p.iter().fold(C64::new(0.0, 0.0), |acc, &c| acc * s + c)
}

/// The monic real polynomial with the given roots (conjugate pairs must be complete; the
/// imaginary parts of the product are dropped).
pub(crate) fn from_roots(roots: &[C64]) -> Vec<f64> {
    let mut p = vec![C64::new(1.0, 0.0)];
    for &r in roots {
        let mut q = vec![C64::new(0.0, 0.0); p.len() + 1];
        for (i, &c) in p.iter().enumerate() {
            q[i] += c;
            q[i + 1] -= c * r;
        }
        p = q;
    }
    p.iter().map(|c| c.re).collect()
}

/// Roots as the eigenvalues of the companion matrix (after trimming negligible leading
/// coefficients at 1e-14 relative).
pub fn roots(p: &[f64]) -> Result<Vec<C64>> {
    let p = trim(p, 1e-14);
    let n = p.len() - 1;
    if n == 0 {
        return Ok(vec![]);
    }
    let mut c = DMatrix::zeros(n, n);
    for j in 0..n {
        c[(0, j)] = -p[j + 1] / p[0];
    }
    for i in 1..n {
        c[(i, i - 1)] = 1.0;
    }
    Ok(conjugate_pairs(dense_eigenvalues(&c)?))
}

/// Human-readable form, e.g. `1 s^2 + 0.8 s + 0.3`.
pub fn format(p: &[f64]) -> String {
    let n = p.len();
    let mut s = String::new();
    for (k, &c) in p.iter().enumerate() {
        let pow = n - 1 - k;
        if k > 0 {
            s.push_str(if c < 0.0 { " - " } else { " + " });
        } else if c < 0.0 {
            s.push('-');
        }
        let a = c.abs();
        s.push_str(&fmt_g(a, 6));
        match pow {
            0 => {}
            1 => s.push_str(" s"),
            _ => s.push_str(&format!(" s^{pow}")),
        }
    }
    s
}

/// Formats like C's `%.{sig}g`: fixed notation for moderate magnitudes, exponent otherwise.
pub(crate) fn fmt_g(x: f64, sig: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if e < -4 || e >= sig as i32 {
        let s = format!("{:.*e}", sig.saturating_sub(1), x);
        // trim zeros in the mantissa
        match s.split_once('e') {
            Some((m, ex)) if m.contains('.') => format!("{}e{}", m.trim_end_matches('0').trim_end_matches('.'), ex),
            _ => s,
        }
    } else {
        let dec = (sig as i32 - 1 - e).max(0) as usize;
        let s = format!("{:.*}", dec, x);
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_of_product_are_the_factors_roots() {
        let p = mul(&mul(&[1.0, 0.8], &[1.0, 0.8, 0.3]), &[1.0, -2.0]);
        let r = roots(&p).unwrap();
        let mut re: Vec<f64> = r.iter().map(|x| x.re).collect();
        re.sort_by(f64::total_cmp);
        assert!((re[0] + 0.8).abs() < 1e-12);
        assert!((re[1] + 0.4).abs() < 1e-12 && (re[2] + 0.4).abs() < 1e-12);
        assert!((re[3] - 2.0).abs() < 1e-12);
        let back = from_roots(&r);
        for (a, b) in back.iter().zip(p.iter()) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn add_aligns_constant_terms() {
        assert_eq!(add(&[1.0, 2.0, 3.0], &[10.0]), vec![1.0, 2.0, 13.0]);
    }
}
