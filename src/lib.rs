//! pfclab: the paper "PFC-Based Control of Friction-Induced Instabilities in Drive Systems"
//! as software. Pure numerics (model, linear, design, sim) take plain structs and return
//! plain structs; front doors (the `pfclab` binary's command line, the app, tests) call the
//! same pipeline.
// Deliberate idioms that clippy's defaults flag:
// - `!(x > 0.0)` and the like are NaN-aware on purpose: a NaN takes the failing branch
//   (`x <= 0.0` would let it through), so the comparison stays as written;
// - small tables of tuples (label, colour, accessor, …) read better inline than behind a
//   `type` alias used once.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::type_complexity)]
pub mod analysis;
#[cfg(feature = "gui")]
pub mod app;
pub mod atlas;
pub mod converge;
pub mod design;
pub mod error;
pub mod figures;
pub mod fsio;
pub mod linear;
pub mod model;
pub mod paper;
#[cfg(feature = "rerun")]
pub mod record;
pub mod report;
pub mod scenario;
pub mod signal;
pub mod sim;

pub use error::{Error, Result};
