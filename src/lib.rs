//! pfclab: the paper "PFC-Based Control of Friction-Induced Instabilities in Drive Systems"
//! as software. Pure numerics (model, linear, design, sim) take plain structs and return
//! plain structs; front doors (CLI, GUI, tests) call the same pipeline.
pub mod error;
pub mod linear;
pub mod model;
pub mod scenario;

pub use error::{Error, Result};
