//! Parallel feed-forward compensator F(s) = s A(s) / B(s) (18) from the Diophantine
//! equation (20), s D(s) A(s) + M(s) B(s) = L_d(s), solved with a Sylvester matrix, and the
//! ASPR checks of §4.1 on the augmented plant P̃ = P + F (19).

use crate::error::{Error, Result};
use crate::linear::poly;
use crate::linear::tf::{serialize_pairs, TransferFunction};
use crate::linear::tridiag::C64;
use nalgebra::{DMatrix, DVector};

/// The designed compensator and the checks of the design (serialized as the `pfc` object of
/// `pfclab analyze --json`, poles and zeros as `[re, im]` pairs, without `a`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Pfc {
    /// Numerator s A(s), highest power first.
    pub num: Vec<f64>,
    /// Denominator B(s), monic, degree d.
    pub den: Vec<f64>,
    /// A(s) (numerator without the factor s), scaled with B monic.
    #[serde(skip)]
    pub a: Vec<f64>,
    /// Leading coefficient of s A(s) (F's high-frequency gain for m < d; paper (24): −0.02).
    pub gain: f64,
    /// Poles of F: roots of B.
    #[serde(serialize_with = "serialize_pairs")]
    pub poles: Vec<C64>,
    /// Zeros of F: roots of s A(s) (one of them s = 0).
    #[serde(serialize_with = "serialize_pairs")]
    pub zeros: Vec<C64>,
    /// F(0): zero by construction (no static contribution).
    pub f0: f64,
    /// ‖s D A + M B − L_d / b_d‖∞ / ‖L_d / b_d‖∞ with the normalized A, B.
    pub residual: f64,
    /// Condition number of the Sylvester matrix (2-norm).
    pub sylvester_cond: f64,
    /// L_d as used (monic product of the factors).
    pub ld: Vec<f64>,
}

impl Pfc {
    /// F(s) = s A(s) / B(s) (18) as a transfer function.
    pub(crate) fn tf(&self) -> TransferFunction {
        TransferFunction::new(self.num.clone(), self.den.clone())
    }
}

/// Multiplies out polynomial factors (highest power first), e.g. those of L_d (23).
pub fn ld_from_factors<F: AsRef<[f64]>>(factors: &[F]) -> Vec<f64> {
    factors.iter().fold(vec![1.0], |acc, f| poly::mul(&acc, f.as_ref()))
}

/// Solves (20) for a plant M(s)/D(s) (D of degree d, M of degree m ≤ d) and a desired L_d
/// of degree (21): 2d − 1 if m < d, 2d if m = d. Unknowns: A of degree d − 2 (m < d) or
/// d − 1 (m = d), B of degree d. Errors: wrong degree of L_d; singular Sylvester matrix
/// (sD and M share a factor); B of degree < d.
pub fn design(m_num: &[f64], d_den: &[f64], ld: &[f64]) -> Result<Pfc> {
    let d_den = poly::trim(d_den, 0.0);
    let m_num = poly::trim(m_num, 1e-14);
    let d = d_den.len() - 1;
    let m = m_num.len() - 1;
    if d == 0 {
        return Err(Error::Design("PFC design: the plant denominator D(s) has degree 0".into()));
    }
    if m > d {
        return Err(Error::Design(format!("PFC design: improper plant (deg M = {m} > deg D = {d})")));
    }
    let ld = poly::trim(ld, 0.0);
    let deg_l = ld.len() - 1;
    let (deg_a, want) = if m < d { (d.saturating_sub(2), 2 * d - 1) } else { (d - 1, 2 * d) };
    if deg_l != want || (m < d && d < 2) {
        return Err(Error::LdDegree { got: deg_l, expected: want, d, m });
    }
    // ascending coefficient vectors
    let sd: Vec<f64> = poly::mul(&[1.0, 0.0], &d_den).into_iter().rev().collect();
    let mm: Vec<f64> = m_num.iter().rev().copied().collect();
    let l: Vec<f64> = ld.iter().rev().copied().collect();
    let nrow = deg_l + 1;
    let ncol = (deg_a + 1) + (d + 1);
    debug_assert_eq!(nrow, ncol);
    let mut syl = DMatrix::<f64>::zeros(nrow, ncol);
    for j in 0..=deg_a {
        for (k, &c) in sd.iter().enumerate() {
            if j + k < nrow {
                syl[(j + k, j)] += c;
            }
        }
    }
    for j in 0..=d {
        for (k, &c) in mm.iter().enumerate() {
            if j + k < nrow {
                syl[(j + k, deg_a + 1 + j)] += c;
            }
        }
    }
    // nalgebra's `singular_values()` iterates without a limit and never returns on a matrix
    // with a NaN (`[plant] G = 7e-4, n = 8` gives M = [NaN], see `tests/core.rs`), so:
    // finite entries only, then an SVD with an iteration cap.
    let no_svd = |why: &str| Error::NoConvergence {
        what: "SVD of the Sylvester matrix of (20)".into(),
        detail: format!("{nrow}×{ncol} matrix, {why}"),
    };
    if syl.iter().any(|x| !x.is_finite()) {
        return Err(no_svd("non-finite entries (the reduced plant M(s)/D(s) is not finite)"));
    }
    let sv =
        nalgebra::linalg::SVD::try_new_unordered(syl.clone(), false, false, 5.0 * f64::EPSILON, 200 * nrow.max(10))
            .ok_or_else(|| no_svd("no convergence in the iteration limit"))?
            .singular_values;
    let smax = sv.iter().copied().fold(0.0, f64::max);
    let smin = sv.iter().copied().fold(f64::INFINITY, f64::min);
    let cond = if smin > 0.0 { smax / smin } else { f64::INFINITY };
    if !(cond < 1e13) {
        // name the closest pair of roots of sD and M
        let rd = poly::roots(&poly::mul(&[1.0, 0.0], &d_den)).unwrap_or_default();
        let rm = poly::roots(&m_num).unwrap_or_default();
        let mut best = (f64::INFINITY, C64::new(0.0, 0.0), C64::new(0.0, 0.0));
        for &a in &rd {
            for &b in &rm {
                if (a - b).norm() < best.0 {
                    best = ((a - b).norm(), a, b);
                }
            }
        }
        return Err(Error::SingularSylvester {
            cond,
            root_d: format!("{:.6}", best.1),
            root_m: format!("{:.6}", best.2),
        });
    }
    let x = syl.clone().lu().solve(&DVector::from_vec(l.clone())).ok_or_else(|| Error::SingularSylvester {
        cond,
        root_d: "?".into(),
        root_m: "?".into(),
    })?;
    let a_asc: Vec<f64> = x.rows(0, deg_a + 1).iter().copied().collect();
    let b_asc: Vec<f64> = x.rows(deg_a + 1, d + 1).iter().copied().collect();
    let bd = b_asc[d];
    let bmax = b_asc.iter().fold(0.0f64, |a, &c| a.max(c.abs()));
    if bd.abs() <= 1e-12 * bmax {
        return Err(Error::Design(format!(
            "PFC design: B(s) came out with degree < {d} (leading coefficient {bd:e}); F would be improper"
        )));
    }
    let a: Vec<f64> = a_asc.iter().rev().map(|c| c / bd).collect();
    let den: Vec<f64> = b_asc.iter().rev().map(|c| c / bd).collect();
    let num = poly::mul(&[1.0, 0.0], &a);
    // residual of (20) with the normalized solution against L_d / b_d
    let lhs = poly::add(&poly::mul(&poly::mul(&[1.0, 0.0], &d_den), &a), &poly::mul(&m_num, &den));
    let target = poly::scale(&ld, 1.0 / bd);
    let diff = poly::add(&lhs, &poly::scale(&target, -1.0));
    let nt = target.iter().fold(0.0f64, |a, &c| a.max(c.abs()));
    let residual = diff.iter().fold(0.0f64, |a, &c| a.max(c.abs())) / nt;
    let f0 = poly::eval(&num, C64::new(0.0, 0.0)).re / poly::eval(&den, C64::new(0.0, 0.0)).re;
    let gain = poly::trim(&num, 0.0)[0];
    Ok(Pfc {
        poles: poly::roots(&den)?,
        zeros: poly::roots(&num)?,
        num,
        den,
        a,
        gain,
        f0,
        residual,
        sylvester_cond: cond,
        ld,
    })
}

/// A compensator given as a rational function (not designed by (20)), e.g. the paper's
/// printed (24): the same fields as a design, with the Diophantine ones left empty
/// (`residual` and `sylvester_cond` NaN, `ld` empty).
pub fn given(num: &[f64], den: &[f64]) -> Result<Pfc> {
    let den = poly::trim(den, 0.0);
    let num = poly::trim(num, 0.0);
    if den.len() < 2 || num.len() > den.len() {
        return Err(Error::Design(format!(
            "given F: needs 1 <= deg den and deg num <= deg den (got {}/{})",
            num.len() - 1,
            den.len() - 1
        )));
    }
    let lead = den[0];
    let den: Vec<f64> = den.iter().map(|c| c / lead).collect();
    let num: Vec<f64> = num.iter().map(|c| c / lead).collect();
    let z = C64::new(0.0, 0.0);
    let d0 = poly::eval(&den, z).re;
    let f0 = if d0 != 0.0 { poly::eval(&num, z).re / d0 } else { f64::INFINITY };
    let a = if num.last() == Some(&0.0) && num.len() > 1 { num[..num.len() - 1].to_vec() } else { num.clone() };
    Ok(Pfc {
        poles: poly::roots(&den)?,
        zeros: if num.len() > 1 { poly::roots(&num)? } else { vec![] },
        gain: num[0],
        a,
        num,
        den,
        f0,
        residual: f64::NAN,
        sylvester_cond: f64::NAN,
        ld: vec![],
    })
}

/// The ASPR properties of §4.1 for an augmented plant (zeros serialized as `[re, im]` pairs).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AsprCheck {
    /// Zeros of P̃.
    #[serde(serialize_with = "serialize_pairs")]
    pub zeros: Vec<C64>,
    /// Relative degree of P̃.
    pub relative_degree: usize,
    /// High-frequency gain of P̃ (leading coefficient ratio / Markov parameter).
    pub hf_gain: f64,
    /// All zeros strictly in the LHP.
    pub minimum_phase: bool,
    /// Minimum phase and relative degree 0 or 1: ASPR up to the sign of the hf gain
    /// (with hf gain < 0, −P̃ is ASPR and the λ-tracking law carries a minus, [the gain sign](crate::model::choices#the-sign-of-the-adaptive-gain)).
    pub aspr: bool,
}

impl AsprCheck {
    /// Builds the verdict from zeros, relative degree and hf gain.
    pub fn new(zeros: Vec<C64>, relative_degree: usize, hf_gain: f64) -> Self {
        let minimum_phase = zeros.iter().all(|z| z.re < 0.0);
        Self {
            aspr: minimum_phase && relative_degree <= 1 && hf_gain != 0.0,
            zeros,
            relative_degree,
            hf_gain,
            minimum_phase,
        }
    }

    /// Sign of the λ-tracking law u = sign · k e: the sign of the hf gain
    /// ([the gain sign](crate::model::choices#the-sign-of-the-adaptive-gain)).
    pub fn feedback_sign(&self) -> f64 {
        if self.hf_gain < 0.0 {
            -1.0
        } else {
            1.0
        }
    }
}

/// P̃ = M/D + s A / B (19) as one rational function: numerator s D A + M B, denominator D B.
pub fn augmented(m_num: &[f64], d_den: &[f64], f: &Pfc) -> TransferFunction {
    TransferFunction::new(m_num.to_vec(), d_den.to_vec()).parallel(&f.tf())
}

/// [`augmented`] as its (numerator, denominator).
pub fn augmented_tf(m_num: &[f64], d_den: &[f64], f: &Pfc) -> (Vec<f64>, Vec<f64>) {
    let t = augmented(m_num, d_den, f);
    (t.num, t.den)
}

/// ASPR check of the reduced augmented plant from its polynomials (zeros computed from the
/// actual numerator, not assumed equal to L_d).
pub fn aspr_reduced(m_num: &[f64], d_den: &[f64], f: &Pfc) -> Result<AsprCheck> {
    let (num, den) = augmented_tf(m_num, d_den, f);
    let num = poly::trim(&num, 1e-13);
    let den = poly::trim(&den, 0.0);
    Ok(AsprCheck::new(poly::roots(&num)?, den.len() - num.len(), num[0] / den[0]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diophantine_identity_and_no_static_contribution() {
        // unstable, non-minimum-phase plant of degree 3: (s−1)(s+2) / ((s−0.5)(s^2+0.2s+4))
        let m = poly::mul(&[1.0, -1.0], &[1.0, 2.0]);
        let dd = poly::mul(&[1.0, -0.5], &[1.0, 0.2, 4.0]);
        let ld = ld_from_factors(&[vec![1.0, 1.0], vec![1.0, 2.0, 5.0], vec![1.0, 3.0, 9.0]]);
        let f = design(&m, &dd, &ld).unwrap();
        assert!(f.residual < 1e-9, "{}", f.residual);
        assert_eq!(f.f0, 0.0);
        assert_eq!(poly::degree(&f.den), 3);
        // P + F has exactly the roots of L_d as zeros
        let chk = aspr_reduced(&m, &dd, &f).unwrap();
        let want = poly::roots(&ld).unwrap();
        for w in &want {
            assert!(chk.zeros.iter().any(|z| (z - w).norm() < 1e-8), "{w} missing in {:?}", chk.zeros);
        }
        assert_eq!(chk.relative_degree, 1);
        assert!(chk.aspr);
    }

    #[test]
    fn biproper_case_of_21() {
        let m = poly::mul(&[2.0, 1.0], &[1.0, -3.0]);
        let dd = poly::mul(&[1.0, -0.5], &[1.0, 1.0]);
        let ld = ld_from_factors(&[vec![1.0, 1.0], vec![1.0, 2.0], vec![1.0, 3.0], vec![1.0, 4.0]]);
        let f = design(&m, &dd, &ld).unwrap();
        assert!(f.residual < 1e-9);
        let chk = aspr_reduced(&m, &dd, &f).unwrap();
        assert_eq!(chk.relative_degree, 0);
        assert!(chk.minimum_phase);
    }

    #[test]
    fn common_factor_is_reported() {
        // sD and M share the factor (s + 2)
        let m = poly::mul(&[1.0, -1.0], &[1.0, 2.0]);
        let dd = poly::mul(&[1.0, 2.0], &[1.0, 0.2, 4.0]);
        let ld = ld_from_factors(&[vec![1.0, 1.0], vec![1.0, 2.0, 5.0], vec![1.0, 3.0, 9.0]]);
        match design(&m, &dd, &ld) {
            Err(Error::SingularSylvester { root_d, root_m, .. }) => {
                assert!(root_d.contains("-2.0") && root_m.contains("-2.0"), "{root_d} {root_m}");
            }
            other => panic!("expected SingularSylvester, got {other:?}"),
        }
    }

    #[test]
    fn wrong_ld_degree_is_reported() {
        let m = vec![1.0, 1.0];
        let dd = vec![1.0, 1.0, 1.0];
        assert!(matches!(design(&m, &dd, &[1.0, 1.0]), Err(Error::LdDegree { got: 1, expected: 3, .. })));
    }
}
