//! Linear analysis of the linearized plant (10)-(11): poles, zeros, relative degree,
//! frequency response, modal truncation, root loci.
pub mod freq;
pub mod locus;
pub mod nyquist;
pub mod periodic;
pub mod poly;
pub mod reduce;
pub mod statespace;
pub mod tf;
pub mod tridiag;

/// A root of `f` in [lo, hi], where f changes sign: the midpoint of the bracket after
/// `halvings` bisections (each keeps the half whose ends differ in sign).
pub fn bisect(f: impl Fn(f64) -> f64, lo: f64, hi: f64, halvings: usize) -> f64 {
    let (mut lo, mut hi) = (lo, hi);
    for _ in 0..halvings {
        let m = 0.5 * (lo + hi);
        if f(m).signum() == f(lo).signum() {
            lo = m
        } else {
            hi = m
        }
    }
    0.5 * (lo + hi)
}
