//! The plant: the distributed elastic shaft by the method of lines (§2.2) and the
//! Stribeck friction load (4). How pfclab reads the paper's model, and the choices it makes
//! where the paper is ambiguous or silent, are in [`choices`].
pub mod choices;
pub mod friction;
pub mod params;
pub mod shaft;
