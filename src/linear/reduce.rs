//! Modal truncation (§4.3, Fig. 8): keep n_r dominant modes of P(s) = Σ r_i / (s − λ_i).

use super::poly;
use super::tridiag::C64;
use crate::error::{invalid, Result};
use serde::{Deserialize, Serialize};

/// How modal truncation picks the kept modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModeSelection {
    /// Largest modal dominance |r_i| / |Re λ_i| (peak of the modal term on the jω axis).
    Dominance,
    /// Smallest |λ_i| (lowest frequency), the paper's argument for Fig. 8.
    Lowest,
}

/// The residue of P(s) = K Π(s − z_j) / Π(s − p_k) at each (simple) pole, computed as
/// K Π_j (p_i − z_j) / Π_{k≠i} (p_i − p_k): numerator and denominator are multiplied out
/// separately and brought back to [1, 2) by a power of two (exact) every 16 factors, the
/// exponents kept apart, so nothing overflows at n = 400 and no logarithm is needed.
pub fn residues(gain: f64, poles: &[C64], zeros: &[C64]) -> Vec<C64> {
    poles
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            let (mut num, mut den) = (Scaled::new(C64::new(gain, 0.0)), Scaled::new(C64::new(1.0, 0.0)));
            for z in zeros.chunks(16) {
                for &z in z {
                    num.c *= p - z;
                }
                num.renorm();
            }
            for (c, q) in poles.chunks(16).enumerate() {
                for (k, &q) in q.iter().enumerate() {
                    if c * 16 + k != i {
                        den.c *= p - q;
                    }
                }
                den.renorm();
            }
            num.div(den)
        })
        .collect()
}

/// A complex number c · 2^e (e kept apart so long products neither overflow nor underflow).
#[derive(Clone, Copy)]
struct Scaled {
    c: C64,
    e: i32,
}

/// 2^k, exactly, for −1022 ≤ k ≤ 1023 (k is clamped to that range).
fn pow2(k: i32) -> f64 {
    f64::from_bits(((1023 + k.clamp(-1022, 1023)) as u64) << 52)
}

impl Scaled {
    fn new(c: C64) -> Self {
        let mut s = Scaled { c, e: 0 };
        s.renorm();
        s
    }

    /// Moves the binary exponent of max(|re|, |im|) into `e` (nothing for 0 or inf; a NaN part
    /// is skipped by `max`, and the NaN stays).
    fn renorm(&mut self) {
        let m = self.c.re.abs().max(self.c.im.abs());
        if m > 0.0 && m.is_finite() {
            // m = 2^k · f with f ∈ [1, 2): the exponent bits (subnormals go through a scale)
            let k = if m < f64::MIN_POSITIVE {
                ((m * pow2(600)).to_bits() >> 52) as i32 - 1023 - 600
            } else {
                (m.to_bits() >> 52) as i32 - 1023
            };
            // two factors, so that k = ±1074 (subnormals) stays in pow2's range
            let (a, b) = (-k / 2, -k - (-k / 2));
            self.c = self.c * pow2(a) * pow2(b);
            self.e += k;
        }
    }

    /// self / d as a plain number (0 or ∞ where the true value is out of range).
    fn div(self, d: Scaled) -> C64 {
        let q = self.c / d.c;
        let k = self.e as i64 - d.e as i64;
        let k = k.clamp(-3000, 3000) as i32;
        let (a, b, c) = (k / 3, k / 3, k - 2 * (k / 3));
        q * pow2(a) * pow2(b) * pow2(c)
    }
}

/// A modally truncated model M(s)/D(s).
#[derive(Debug, Clone, PartialEq)]
pub struct Reduced {
    /// Kept poles λ_i (complete conjugate pairs).
    pub poles: Vec<C64>,
    /// Their residues r_i.
    pub residues: Vec<C64>,
    /// Indices of the kept poles in the full pole list.
    pub kept: Vec<usize>,
    /// Numerator M(s), highest power first.
    pub num: Vec<f64>,
    /// Denominator D(s), monic, highest power first.
    pub den: Vec<f64>,
    /// Zeros: roots of M(s).
    pub zeros: Vec<C64>,
}

impl Reduced {
    /// P_r(jω) etc.
    pub fn eval(&self, s: C64) -> C64 {
        poly::eval(&self.num, s) / poly::eval(&self.den, s)
    }
}

/// Keeps `order` modes chosen by `sel`, conjugate pairs together.
pub(crate) fn modal_truncation(poles: &[C64], residues: &[C64], order: usize, sel: ModeSelection) -> Result<Reduced> {
    let measure = |i: usize| -> f64 {
        match sel {
            ModeSelection::Lowest => poles[i].norm(),
            // larger dominance first: sort ascending on the negative
            ModeSelection::Dominance => -(residues[i].norm() / poles[i].re.abs().max(1e-300)),
        }
    };
    let mut idx: Vec<usize> = (0..poles.len()).collect();
    idx.sort_by(|&a, &b| measure(a).total_cmp(&measure(b)).then(poles[a].im.total_cmp(&poles[b].im)));
    let mut kept: Vec<usize> = Vec::new();
    let mut count = 0;
    let mut used = vec![false; poles.len()];
    for &i in &idx {
        if used[i] || count == order {
            continue;
        }
        let p = poles[i];
        if p.im == 0.0 {
            used[i] = true;
            kept.push(i);
            count += 1;
        } else {
            // find the conjugate partner
            let partner = idx.iter().copied().find(|&j| !used[j] && j != i && poles[j] == p.conj());
            if let Some(j) = partner {
                if count + 2 <= order {
                    used[i] = true;
                    used[j] = true;
                    kept.push(i);
                    kept.push(j);
                    count += 2;
                }
            }
        }
    }
    if count != order {
        return Err(invalid(
            "design.reduced_order",
            order,
            &format!("cannot be met with complete conjugate pairs of the dominant modes (reached {count})"),
        ));
    }
    let kp: Vec<C64> = kept.iter().map(|&i| poles[i]).collect();
    let kr: Vec<C64> = kept.iter().map(|&i| residues[i]).collect();
    let den = poly::from_roots(&kp);
    // M(s) = Σ r_i Π_{k≠i} (s − λ_k)
    let mut num_c = vec![C64::new(0.0, 0.0); order];
    for (i, &r_i) in kr.iter().enumerate().take(order) {
        let mut p = vec![r_i];
        for (k, &l) in kp.iter().enumerate() {
            if k == i {
                continue;
            }
            let mut q = vec![C64::new(0.0, 0.0); p.len() + 1];
            for (j, &c) in p.iter().enumerate() {
                q[j] += c;
                q[j + 1] -= c * l;
            }
            p = q;
        }
        for (j, c) in p.iter().enumerate() {
            num_c[j] += c;
        }
    }
    let num: Vec<f64> = poly::trim(&num_c.iter().map(|c| c.re).collect::<Vec<_>>(), 1e-14);
    let zeros = poly::roots(&num)?;
    Ok(Reduced { poles: kp, residues: kr, kept, num, den, zeros })
}

#[cfg(test)]
mod residue_tests {
    use super::*;
    use crate::model::params::PlantParams;
    use crate::model::shaft::Shaft;

    /// Σ r_i / (s − p_i) must be P(s) itself (the continued fraction, no roots involved), at
    /// n = 400 where the products run far outside f64's range, and at n = 50.
    #[test]
    fn residues_sum_to_the_transfer_function() {
        for (n, kfr) in [(50, -20.0), (400, -75.0), (400, 0.0)] {
            let p = PlantParams { n, ..PlantParams::default() };
            let m = Shaft::new(&p).velocity_realization(kfr);
            let (poles, zeros) = (m.poles().unwrap(), m.zeros().unwrap());
            let r = residues(m.b0, &poles, &zeros);
            assert!(r.iter().all(|x| x.re.is_finite() && x.im.is_finite()), "n = {n}");
            for s in [C64::new(0.3, 2.0), C64::new(-1.0, 40.0), C64::new(5.0, -700.0)] {
                let sum: C64 = poles.iter().zip(&r).map(|(&pi, &ri)| ri / (s - pi)).sum();
                let want = m.eval(s).unwrap();
                assert!((sum - want).norm() < 1e-8 * want.norm(), "n = {n}, s = {s}: {sum} vs {want}");
            }
        }
    }

    /// The scaled products agree with the same products summed as logarithms, also for a
    /// negative gain and a zero on a pole.
    #[test]
    fn scaled_products_match_logarithms() {
        let poles = [C64::new(-1.0, 3.0), C64::new(-1.0, -3.0), C64::new(-1e-3, 0.0), C64::new(-2e4, 0.0)];
        let zeros = [C64::new(-0.5, 0.0), C64::new(-3e4, 1.0), C64::new(-3e4, -1.0)];
        for gain in [2.5, -1e-7] {
            let r = residues(gain, &poles, &zeros);
            for (i, &p) in poles.iter().enumerate() {
                let mut lg = C64::new(gain.abs().ln(), if gain < 0.0 { std::f64::consts::PI } else { 0.0 });
                lg += zeros.iter().map(|&z| (p - z).ln()).sum::<C64>();
                lg -= poles.iter().enumerate().filter(|&(k, _)| k != i).map(|(_, &q)| (p - q).ln()).sum::<C64>();
                let want = lg.exp();
                assert!((r[i] - want).norm() < 1e-13 * want.norm(), "{i}: {} vs {want}", r[i]);
            }
        }
        let r = residues(1.0, &poles, &[poles[2]]);
        assert_eq!(r[2], C64::new(0.0, 0.0));
    }
}
