//! `pfclab run`: the command-line overrides and the scenario folder. The run reports (text,
//! JSON, CSV) are in [`crate::report`].

use crate::error::{Error, Result};
use crate::scenario::Scenario;
use std::path::{Path, PathBuf};

/// Command-line overrides of `[sim]` and `[plant]`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Overrides {
    pub rtol: Option<f64>,
    pub atol: Option<f64>,
    pub n: Option<usize>,
    pub t_end: Option<f64>,
}

impl Overrides {
    /// Applies the overrides.
    pub fn apply(&self, sc: &mut Scenario) {
        if let Some(v) = self.rtol {
            sc.sim.rtol = v;
        }
        if let Some(v) = self.atol {
            sc.sim.atol = v;
        }
        if let Some(v) = self.n {
            sc.plant.n = v;
        }
        if let Some(v) = self.t_end {
            sc.sim.t_end = v;
        }
    }
}

/// The scenario files of a folder, sorted.
pub fn scenario_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let rd = std::fs::read_dir(dir)
        .map_err(|e| Error::Other(format!("cannot list the scenario folder {}: {e}", dir.display())))?;
    let mut v: Vec<PathBuf> =
        rd.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "toml")).collect();
    v.sort();
    Ok(v)
}
