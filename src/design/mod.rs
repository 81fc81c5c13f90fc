//! The PFC design of §4.2.
pub mod pfc;
