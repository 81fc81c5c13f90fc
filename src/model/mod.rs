//! The plant: the distributed elastic shaft by the method of lines (§2.2) and the
//! Stribeck friction load (4).
pub mod friction;
pub mod shaft;
