//! Linear analysis of the linearized plant (10)-(11): poles, zeros, relative degree,
//! frequency response, modal truncation, root loci.
pub mod poly;
pub mod statespace;
pub mod tridiag;
pub mod periodic;
pub mod freq;
pub mod locus;
pub mod reduce;
pub mod nyquist;
pub mod tf;
