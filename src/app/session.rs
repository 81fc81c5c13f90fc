//! The app's session: every simulation shown is a step on the `design_iteration` timeline
//! (recorded when its verdicts arrive).
//! The steps are kept here as the app's own views; the Rerun side (streaming, saving) is the
//! adapter's [`crate::record::session`], which receives plain [`SessionStep`] values.

use super::compute::{AnalysisView, CaseView, SimView};
use crate::error::Result;
use crate::record::session::{self as rs, PzSet, SessionStep};
use std::path::{Path, PathBuf};

pub use crate::record::session::{Target, DESIGN_ITERATION};

/// At most this many steps are kept for "save session".
pub(crate) const MAX_HISTORY: usize = 500;

/// The edited parameters a step records besides k_fr, by their scenario keys (`table.key`);
/// the recording names each by its key.
const PARAMS: &str = "plant.J2 plant.J1 friction.tau_st friction.tau_co plant.beta plant.n design.reduced_order \
                      controller.lambda controller.xi controller.k0 controller.kp controller.ti sim.t_end sim.rtol";

/// One step of the session.
#[derive(Debug, Clone)]
pub struct Step {
    pub analysis: AnalysisView,
    pub sim: SimView,
}

impl Step {
    /// The plain data the recording shows of this step.
    pub(crate) fn to_record(&self) -> SessionStep {
        let sc = &self.sim.scenario;
        let values = serde_json::to_value(sc).unwrap_or_default();
        let params = std::iter::once(("k_fr", self.analysis.kfr))
            .chain(PARAMS.split_whitespace().map(|key| {
                let (table, name) = key.split_once('.').unwrap_or(("", key));
                (name, values[table][name].as_f64().unwrap_or(f64::NAN))
            }))
            .collect();
        let (measures, verdict) = match self.sim.cases.first() {
            Some(CaseView { measures: m, verdict, .. }) => (
                vec![
                    ("omega0_t_rise", m.omega0.t_rise),
                    ("omega0_t_settle", m.omega0.t_settle),
                    ("omega0_overshoot_pct", Some(m.omega0.overshoot_pct)),
                    ("omegaL_overshoot_pct", Some(m.omega_l.overshoot_pct)),
                    ("k_final", Some(m.k_final)),
                    ("t_adapted", m.t_adapted),
                ],
                verdict.as_ref().map(|v| (v.verdict, v.text.clone())),
            ),
            None => (vec![], None),
        };
        let a = &self.analysis;
        let mut pz = vec![
            (PzSet::PlantPoles, a.poles.clone()),
            (PzSet::PlantZeros, a.zeros.clone()),
            (PzSet::ReducedPoles, a.reduced_poles.clone()),
            (PzSet::ReducedZeros, a.reduced_zeros.clone()),
        ];
        if let Ok(f) = &a.pfc {
            pz.push((PzSet::PTildeZeros, f.ptilde_zeros.clone()));
            pz.push((PzSet::PfcPoles, f.poles.clone()));
            pz.push((PzSet::PfcZeros, f.zeros.clone()));
        }
        SessionStep {
            params,
            measures,
            verdict,
            pz,
            t: self.sim.t.clone(),
            r: self.sim.r.clone(),
            omega0: self.sim.omega0.clone(),
            omega_l: self.sim.omega_l.clone(),
            scenario_toml: sc.to_toml().unwrap_or_default(),
        }
    }
}

/// The session: the steps so far and, when streaming, the live stream.
#[derive(Default)]
pub struct Session {
    pub steps: Vec<Step>,
    /// Index of the first kept step (older ones were dropped past `MAX_HISTORY`).
    pub first: usize,
    live: Option<rs::Live>,
}

impl Session {
    /// True while a live stream is open.
    pub fn streaming(&self) -> bool {
        self.live.is_some()
    }

    /// Opens the live stream and sends the steps so far.
    pub fn start(&mut self, target: &Target) -> Result<()> {
        let live = rs::Live::open(target)?;
        for (k, s) in self.steps.iter().enumerate() {
            live.push(self.first + k, &s.to_record())?;
        }
        self.live = Some(live);
        Ok(())
    }

    /// Closes the live stream (flushed in the background, so an unreachable viewer does not
    /// block the UI).
    pub fn stop(&mut self) {
        if let Some(live) = self.live.take() {
            live.close();
        }
    }

    /// Adds a step; streams it when live. Returns its iteration number.
    pub fn push(&mut self, s: Step) -> Result<usize> {
        let i = self.first + self.steps.len();
        let res = match &self.live {
            Some(live) => live.push(i, &s.to_record()),
            None => Ok(()),
        };
        self.steps.push(s);
        if self.steps.len() > MAX_HISTORY {
            self.steps.remove(0);
            self.first += 1;
        }
        res.map(|()| i)
    }

    /// Writes the kept steps to an .rrd file (in a background thread); the result comes
    /// back through the returned handle.
    pub fn save(&self, path: &Path) -> std::thread::JoinHandle<Result<PathBuf>> {
        let steps: Vec<(usize, SessionStep)> =
            self.steps.iter().enumerate().map(|(k, s)| (self.first + k, s.to_record())).collect();
        let path = path.to_path_buf();
        std::thread::spawn(move || rs::save(&path, &steps))
    }
}
