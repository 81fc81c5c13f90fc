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
