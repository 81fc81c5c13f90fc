//! Result types of the linear analysis, like python-control's `TransferFunction` and
//! `PoleZeroData`: a rational transfer function N(s)/D(s) with its poles, zeros, value
//! and closed loop, and the root locus (closed-loop poles over a gain grid).

use super::poly;
use super::tridiag::C64;
use crate::error::Result;
use serde::ser::SerializeSeq;
use serde::Serializer;

/// A rational transfer function N(s)/D(s), polynomials highest power first.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TransferFunction {
    /// Numerator N(s).
    pub num: Vec<f64>,
    /// Denominator D(s).
    pub den: Vec<f64>,
}

impl TransferFunction {
    /// N(s)/D(s).
    pub fn new(num: Vec<f64>, den: Vec<f64>) -> Self {
        TransferFunction { num, den }
    }

    /// Poles: the roots of D ([`poly::roots`]).
    pub fn poles(&self) -> Result<Vec<C64>> {
        poly::roots(&self.den)
    }

    /// Finite zeros: the roots of N ([`poly::roots`]).
    pub fn zeros(&self) -> Result<Vec<C64>> {
        poly::roots(&self.num)
    }

    /// The value N(s)/D(s) at a complex point (e.g. s = jω for the frequency response).
    pub fn eval(&self, s: C64) -> C64 {
        poly::eval(&self.num, s) / poly::eval(&self.den, s)
    }

    /// The parallel connection G + H: (N_G D_H + N_H D_G) / (D_G D_H), e.g. the augmented
    /// plant P̃ = P + F of (19).
    pub fn parallel(&self, h: &TransferFunction) -> TransferFunction {
        let num = poly::add(&poly::mul(&self.den, &h.num), &poly::mul(&self.num, &h.den));
        TransferFunction { num, den: poly::mul(&self.den, &h.den) }
    }

    /// The characteristic polynomial D + sign·k·N of the loop u = sign·k·e, e = r − y, closed
    /// around this transfer function.
    pub(crate) fn closed_loop_den(&self, k: f64, sign: f64) -> Vec<f64> {
        poly::add(&self.den, &poly::scale(&self.num, sign * k))
    }

    /// The closed loop r → y of u = sign·k·e, e = r − y, around this transfer function:
    /// sign·k·N / (D + sign·k·N). Its poles are the closed-loop poles of a root locus.
    pub fn closed_loop(&self, k: f64, sign: f64) -> TransferFunction {
        TransferFunction { num: poly::scale(&self.num, sign * k), den: self.closed_loop_den(k, sign) }
    }

    /// The root locus over `gains` of the loop u = sign·k·e ([`Self::closed_loop`]).
    pub fn locus(&self, sign: f64, gains: &[f64]) -> Result<Locus> {
        Locus::new(gains, |k| poly::roots(&self.closed_loop_den(k, sign)))
    }
}

/// Serializes complex numbers as `[re, im]` pairs (the JSON outputs' form).
pub(crate) fn serialize_pairs<S: Serializer>(v: &[C64], s: S) -> std::result::Result<S::Ok, S::Error> {
    let mut seq = s.serialize_seq(Some(v.len()))?;
    for z in v {
        seq.serialize_element(&[z.re, z.im])?;
    }
    seq.end()
}

fn serialize_pair_lists<S: Serializer>(v: &[Vec<C64>], s: S) -> std::result::Result<S::Ok, S::Error> {
    struct Pairs<'a>(&'a [C64]);
    impl serde::Serialize for Pairs<'_> {
        fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
            serialize_pairs(self.0, s)
        }
    }
    let mut seq = s.serialize_seq(Some(v.len()))?;
    for l in v {
        seq.serialize_element(&Pairs(l))?;
    }
    seq.end()
}

/// A root locus: the closed-loop poles at each gain of a grid (Figs. 4 and 9).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Locus {
    /// The gains, ascending.
    pub gains: Vec<f64>,
    /// The closed-loop poles at each gain, as `[re, im]` pairs in JSON.
    #[serde(serialize_with = "serialize_pair_lists")]
    pub poles: Vec<Vec<C64>>,
}

impl Locus {
    /// The locus of `poles_at(k)` over `gains`.
    pub fn new(gains: &[f64], mut poles_at: impl FnMut(f64) -> Result<Vec<C64>>) -> Result<Locus> {
        let poles = gains.iter().map(|&k| poles_at(k)).collect::<Result<Vec<_>>>()?;
        Ok(Locus { gains: gains.to_vec(), poles })
    }

    /// Number of gains.
    pub fn len(&self) -> usize {
        self.gains.len()
    }

    /// True without gains.
    pub fn is_empty(&self) -> bool {
        self.gains.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_loop_of_an_integrator_with_lag() {
        // G = 1 / (s (s + 2)); u = k e: s² + 2 s + k, poles −1 ± j √(k − 1)
        let g = TransferFunction::new(vec![1.0], vec![1.0, 2.0, 0.0]);
        assert_eq!(g.closed_loop_den(5.0, 1.0), vec![1.0, 2.0, 5.0]);
        let cl = g.closed_loop(5.0, 1.0);
        assert_eq!(cl.num, vec![5.0]);
        let p = cl.poles().unwrap();
        assert_eq!(p.len(), 2);
        assert!(p.iter().all(|z| (z.re + 1.0).abs() < 1e-12 && (z.im.abs() - 2.0).abs() < 1e-12), "{p:?}");
        // static gain of the closed loop: 5 / 5
        assert!((cl.eval(C64::new(0.0, 0.0)).re - 1.0).abs() < 1e-15);
        // with sign −1 the loop is u = −k e: s² + 2 s − k, one pole in the RHP
        let neg = g.closed_loop(3.0, -1.0).poles().unwrap();
        assert!(neg.iter().any(|z| z.re > 0.0));
        let locus = g.locus(1.0, &[1.0, 2.0, 10.0]).unwrap();
        assert_eq!(locus.len(), 3);
        assert!(locus.poles[2].iter().all(|z| (z.re + 1.0).abs() < 1e-12 && (z.im.abs() - 3.0).abs() < 1e-12));
        assert_eq!(serde_json::to_value(&locus).unwrap()["poles"][0][0].as_array().unwrap().len(), 2);
    }

    #[test]
    fn parallel_adds_the_fractions() {
        // 1/(s+1) + 1/(s+2) = (2 s + 3) / (s² + 3 s + 2)
        let a = TransferFunction::new(vec![1.0], vec![1.0, 1.0]);
        let b = TransferFunction::new(vec![1.0], vec![1.0, 2.0]);
        let p = a.parallel(&b);
        assert_eq!(p.num, vec![2.0, 3.0]);
        assert_eq!(p.den, vec![1.0, 3.0, 2.0]);
        let s = C64::new(0.3, 0.7);
        assert!((p.eval(s) - (a.eval(s) + b.eval(s))).norm() < 1e-14);
        let z = p.zeros().unwrap();
        assert!((z[0].re + 1.5).abs() < 1e-14);
    }
}
