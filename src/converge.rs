//! Mesh study: how the low-frequency poles and zeros, the crossings over k_fr, F(s), the
//! gain thresholds and the scenario's nonlinear measures change with the number n of grid
//! intervals of the method of lines, so that a user knows how fine n must be.

use crate::analysis;
use crate::error::Result;
use crate::linear::tridiag::C64;
use crate::scenario::Scenario;
use crate::signal::Signal;
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::time::Instant;

/// The results at one n.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshRow {
    pub n: usize,
    /// The lowest poles and zeros with |s| < 15 rad/s (upper half plane).
    pub low_poles: Vec<C64>,
    pub low_zeros: Vec<C64>,
    /// Largest k_fr below which the low zero pair is in the RHP (paper: −5).
    pub zero_crossing_kfr: Option<f64>,
    /// Largest k_fr below which the real pole is in the RHP (paper: −15).
    pub real_pole_crossing_kfr: Option<f64>,
    /// F(s): high-frequency gain and poles.
    pub f_gain: Option<f64>,
    pub f_poles: Vec<C64>,
    /// PI (16): stable k_P interval (first one).
    pub pi_interval: Option<(f64, Option<f64>)>,
    /// k* of the reduced and of the full-order λ-tracking loop.
    pub k_star_reduced: Option<f64>,
    pub k_star_full: Option<f64>,
    /// The scenario's first case: verdicts and measures after the step.
    pub sim: crate::atlas::SimVerdict,
    /// Wall time of the linear part and of the simulation \[ms\].
    pub wall_ms_linear: f64,
    pub wall_ms_sim: f64,
}

fn upper_low(v: &[C64], cutoff: f64) -> Vec<C64> {
    let mut out: Vec<C64> = v.iter().copied().filter(|z| z.im >= 0.0 && z.norm() < cutoff).collect();
    out.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    out
}

/// Runs the study for each n.
pub fn study(sc: &Scenario, ns: &[usize]) -> Result<Vec<MeshRow>> {
    sc.validate()?;
    let mut rows = Vec::with_capacity(ns.len());
    for &n in ns {
        let mut s = sc.clone();
        s.plant.n = n;
        // a coarser k_fr grid than the sweep of `analyze`: only the crossings are needed,
        // and they are bisected to 1e-7 anyway
        s.analysis.sweep_points = 31;
        s.validate()?;
        let t0 = Instant::now();
        let core = analysis::core(&s)?;
        let sw = analysis::sweep(&s)?;
        let pi = analysis::pi_margins(&core.plant, &core.poles, &core.zeros, s.controller.ti)?;
        let (f_gain, f_poles, k_star_reduced, k_star_full) = match &core.design {
            Ok(d) => {
                let sign = d.aspr_reduced.feedback_sign();
                let full = analysis::pfc_margins(&core.plant, &core.poles, &core.zeros, &d.pfc, sign)?;
                let red = analysis::reduced_k_stable(&s, &core, d)?;
                let ks_red = red.last().filter(|iv| iv.1 >= s.analysis.k_range[1]).map(|iv| iv.0);
                (Some(d.pfc.gain), d.pfc.poles.clone(), ks_red, full.k_star())
            }
            Err(_) => (None, vec![], None, None),
        };
        let wall_ms_linear = t0.elapsed().as_secs_f64() * 1e3;
        let t1 = Instant::now();
        // the measures are those of the first case (the nominal one in the shipped files),
        // with the controller of the design just computed
        let ctrl = crate::sim::controller_from_core(&s, &core)?;
        let c = match s.cases.first() {
            Some(case) => crate::sim::simulate(&s.with_case(case), ctrl, &case.name)?,
            None => crate::sim::simulate(&s, ctrl, &s.name)?,
        };
        let wall_ms_sim = t1.elapsed().as_secs_f64() * 1e3;
        rows.push(MeshRow {
            n,
            low_poles: upper_low(&core.poles, 15.0),
            low_zeros: upper_low(&core.zeros, 15.0),
            zero_crossing_kfr: sw.zero_crossing_kfr,
            real_pole_crossing_kfr: sw.real_pole_crossing_kfr,
            f_gain,
            f_poles,
            pi_interval: pi.stable.first().map(|&(a, b)| (a, b.is_finite().then_some(b))),
            k_star_reduced,
            k_star_full,
            sim: crate::atlas::sim_verdict(&c),
            wall_ms_linear,
            wall_ms_sim,
        });
    }
    Ok(rows)
}

fn g(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| crate::linear::poly::fmt_g(v, 5))
}

fn zs(v: &[C64], k: usize) -> String {
    v.iter()
        .take(k)
        .map(|z| if z.im == 0.0 { format!("{:.4}", z.re) } else { format!("{:.4}±{:.4}j", z.re, z.im) })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The study as text tables.
pub fn text(sc: &Scenario, rows: &[MeshRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "mesh study of '{}' (sim rtol {:e}, atol {:e})", sc.name, sc.sim.rtol, sc.sim.atol);
    let _ = writeln!(s, "linear:");
    let _ = writeln!(
        s,
        "{:>5} {:>10} {:>10} {:>10} {:>11} {:>11} {:>11} {:>11} {:>9}  lowest poles | zeros (upper half plane)",
        "n", "kfr_zero", "kfr_pole", "F gain", "PI lo", "PI hi", "k*_red", "k*_full", "ms"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:>5} {:>10} {:>10} {:>10} {:>11} {:>11} {:>11} {:>11} {:>9.0}  {} | {}",
            r.n,
            g(r.zero_crossing_kfr),
            g(r.real_pole_crossing_kfr),
            g(r.f_gain),
            g(r.pi_interval.map(|iv| iv.0)),
            g(r.pi_interval.and_then(|iv| iv.1)),
            g(r.k_star_reduced),
            g(r.k_star_full),
            r.wall_ms_linear,
            zs(&r.low_poles, 3),
            zs(&r.low_zeros, 2)
        );
    }
    let _ = writeln!(s, "nonlinear ({}; first case):", sc.name);
    let _ = writeln!(
        s,
        "{:>5} {:>9} {:>9} {:>8} {:>9} {:>9} {:>8} {:>10} {:>7} {:>9}",
        "n", "Tr0 s", "Ts0 s", "OS0 %", "TrL s", "TsL s", "OSL %", "k_final", "stable", "ms"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:>5} {:>9} {:>9} {:>8.2} {:>9} {:>9} {:>8.2} {:>10} {:>7} {:>9.0}",
            r.n,
            g(r.sim.omega0_t_rise),
            g(r.sim.omega0_t_settle),
            r.sim.omega0_overshoot_pct,
            g(r.sim.omegal_t_rise),
            g(r.sim.omegal_t_settle),
            r.sim.omegal_overshoot_pct,
            crate::linear::poly::fmt_g(r.sim.k_final, 5),
            r.sim.verdict.is_stable(),
            r.wall_ms_sim
        );
    }
    s
}

/// The study as JSON.
pub fn to_json(sc: &Scenario, rows: &[MeshRow]) -> Value {
    let pairs = |v: &[C64]| v.iter().map(|z| json!([z.re, z.im])).collect::<Vec<_>>();
    json!({
        "scenario": sc.name,
        "rows": rows.iter().map(|r| json!({
            "n": r.n,
            "low_poles": pairs(&r.low_poles),
            "low_zeros": pairs(&r.low_zeros),
            "zero_crossing_kfr": r.zero_crossing_kfr,
            "real_pole_crossing_kfr": r.real_pole_crossing_kfr,
            "f_gain": r.f_gain,
            "f_poles": pairs(&r.f_poles),
            "pi_interval": r.pi_interval.map(|iv| json!([iv.0, iv.1])),
            "k_star_reduced": r.k_star_reduced,
            "k_star_full": r.k_star_full,
            (Signal::Omega0.key()): {"t_rise": r.sim.omega0_t_rise, "t_settle": r.sim.omega0_t_settle, "overshoot_pct": r.sim.omega0_overshoot_pct},
            (Signal::OmegaL.key()): {"t_rise": r.sim.omegal_t_rise, "t_settle": r.sim.omegal_t_settle, "overshoot_pct": r.sim.omegal_overshoot_pct},
            "k_final": r.sim.k_final,
            "stable": r.sim.verdict.is_stable(),
            "wall_ms_linear": r.wall_ms_linear,
            "wall_ms_sim": r.wall_ms_sim,
        })).collect::<Vec<_>>(),
    })
}
