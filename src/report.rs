//! The CLI's reports: text and JSON of an analysis (`pfclab analyze`), text, JSON and CSV of
//! scenario runs (`pfclab run`), with the paper's numbers beside ours wherever the paper
//! gives one. The signals' keys and names come from [`Signal`].

use crate::analysis::{Analysis, IntervalMethod};
use crate::design::pfc::ld_from_factors;
use crate::error::Result;
use crate::linear::poly::{self, fmt_g};
use crate::linear::tridiag::C64;
use crate::paper;
use crate::scenario::{Linearize, PaperRun, Scenario};
use crate::signal::Signal;
use crate::sim::metrics::StepMetrics;
use crate::sim::CaseResult;
use serde_json::{json, Value};
use std::fmt::Write;
use std::path::Path;

fn pairs(v: &[C64]) -> Value {
    Value::Array(v.iter().map(|z| json!([z.re, z.im])).collect())
}

fn interval(iv: &[(f64, f64)]) -> Value {
    iv.first().map_or(Value::Null, |x| json!([x.0, x.1]))
}

fn intervals(iv: &[(f64, f64)]) -> Value {
    Value::Array(iv.iter().map(|x| json!([x.0, x.1])).collect())
}

/// How a stage's intervals were found, as JSON.
fn interval_method(m: &IntervalMethod) -> Value {
    match m {
        IntervalMethod::Nyquist { confirmed } => json!({ "method": m.name(), "confirmed_gains": confirmed }),
        IntervalMethod::Scan { why, spectra } => json!({ "method": m.name(), "why": why, "spectra": spectra }),
        IntervalMethod::Unconfirmed { why } => json!({ "method": m.name(), "why": why }),
        IntervalMethod::None => json!({ "method": m.name() }),
    }
}

/// How the loci, the thresholds and the full-order ASPR zeros were computed, and which of
/// them fell back to a dense eigenvalue problem.
fn methods_json(a: &Analysis) -> Value {
    let loci = a.loci.as_ref().ok();
    json!({
        "pi_locus": loci.map(|l| l.pi_methods),
        "p_tilde_full_locus": loci.and_then(|l| l.p_tilde_full_methods),
        "pi_intervals": interval_method(&a.thresholds.method_pi),
        "full_intervals": interval_method(&a.thresholds.method_full),
        "aspr_full": a.aspr_full_method.map(|m| m.name()),
        "dense_fallback": a.dense_fallbacks(),
    })
}

/// The JSON object of `pfclab analyze --json`.
pub fn analysis_json(sc: &Scenario, a: &Analysis) -> Value {
    let core = &a.core;
    let thr = &a.thresholds;
    let (pfc, aspr_red) = match &core.design {
        Ok(d) => (json!(d.pfc), Some(&d.aspr_reduced)),
        Err(e) => (json!({ "error": e.to_string() }), None),
    };
    let full = a.aspr_full.as_ref().and_then(|r| r.as_ref().ok());
    let full_err = a.aspr_full.as_ref().and_then(|r| r.as_ref().err()).map(|e| e.to_string());
    json!({
        "scenario": sc.name,
        "n": sc.plant.n,
        "kfr": core.slope.kfr,
        "kfr_source": match core.slope.source { Linearize::DesignSlope => "design_slope", Linearize::OperatingSpeed => "operating_speed" },
        "operating_speed": core.slope.speed,
        "motor_damping": sc.plant.motor_damping,
        "relative_degree": core.relative_degree,
        "hf_gain": core.hf_gain,
        "poles": pairs(&core.poles),
        "zeros": pairs(&core.zeros),
        "angle_mode": "the pole at s = 0 of (10) (rigid-body angle) cancels a zero at s = 0 for y = φ̇0; both are left out",
        "zero_crossing_kfr": a.sweep.zero_crossing_kfr,
        "real_pole_crossing_kfr": a.sweep.real_pole_crossing_kfr,
        "complex_pole_crossing_kfr": a.sweep.complex_pole_crossing_kfr,
        "reduced": {
            "order": core.reduced.poles.len(),
            "num": core.reduced.num, "den": core.reduced.den,
            "poles": pairs(&core.reduced.poles), "zeros": pairs(&core.reduced.zeros),
        },
        "pfc": pfc,
        "augmented": {
            "hf_gain": aspr_red.map(|x| x.hf_gain),
            "hf_gain_full": full.map(|x| x.hf_gain),
            "feedback_sign": aspr_red.map(|x| x.feedback_sign()),
            "zeros_reduced": aspr_red.map(|x| pairs(&x.zeros)),
            "zeros_full": full.map(|x| pairs(&x.zeros)),
            "aspr_reduced": aspr_red.map(|x| x.aspr),
            "aspr_full": full.map(|x| x.aspr),
            "reduced": aspr_red,
            "full": full,
            "full_error": full_err,
        },
        "thresholds": {
            "pi_kp_stable": interval(&thr.pi_kp_stable),
            "pi_kp_intervals": intervals(&thr.pi_kp_stable),
            "pi_ti": sc.controller.ti,
            "k_star_reduced": thr.k_star_reduced,
            "k_star_full": thr.k_star_full,
            "k_intervals_reduced": intervals(&thr.k_stable_reduced),
            "k_intervals_full": intervals(&thr.k_stable_full),
            "kp_range": thr.kp_range,
            "k_range": thr.k_range,
        },
        "friction": {
            "negative_slope_intervals": intervals(&a.friction_negative_slope),
            "slope_at_operating_speed": crate::model::friction::Friction::from(&sc.friction).slope(sc.design.operating_speed),
            "operating_speed": sc.design.operating_speed,
        },
        "paper": {
            "zero_crossing_kfr": paper::ZERO_CROSSING_KFR,
            "real_pole_crossing_kfr": paper::REAL_POLE_CROSSING_KFR,
            "pi_kp_stable": paper::PI_KP_STABLE,
            "k_star": paper::K_STAR,
            "pfc_gain": paper::PFC_GAIN,
        },
        "methods": methods_json(a),
        "bode": {
            "omega": a.bode.full.omega,
            "full_mag_db": a.bode.full.mag_db,
            "full_phase_deg": a.bode.full.phase_deg,
            "reduced_mag_db": a.bode.reduced.mag_db,
            "reduced_phase_deg": a.bode.reduced.phase_deg,
        },
        "timing_ms": {
            "core": core.wall_ms,
            "aspr_full": a.wall_ms_aspr_full,
            "root_locus_pi": thr.wall_ms_pi,
            "root_locus_reduced": thr.wall_ms_reduced,
            "root_locus_full": thr.wall_ms_full,
            "loci_and_thresholds": a.wall_ms_loci,
            "sweep": a.sweep.wall_ms,
        },
    })
}

/// A complex number as `a + bj` (5 significant digits).
fn complex_text(z: &C64) -> String {
    if z.im == 0.0 {
        fmt_g(z.re, 5)
    } else {
        format!("{} {} {}j", fmt_g(z.re, 5), if z.im < 0.0 { "-" } else { "+" }, fmt_g(z.im.abs(), 5))
    }
}

/// The upper-half-plane points with |s| < `cut`, by magnitude.
fn low(v: &[C64], cut: f64) -> String {
    let mut w: Vec<&C64> = v.iter().filter(|z| z.norm() < cut && z.im >= 0.0).collect();
    w.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    w.iter()
        .map(|z| if z.im == 0.0 { complex_text(z) } else { format!("{}(pair)", complex_text(z)) })
        .collect::<Vec<_>>()
        .join(", ")
}

/// A threshold or crossing (4 significant digits), `none in range` when there is none.
fn found_text(x: Option<f64>) -> String {
    x.map_or("none in range".into(), |v| fmt_g(v, 4))
}

/// Intervals as `a … b, c … d`.
fn intervals_text(v: &[(f64, f64)]) -> String {
    if v.is_empty() {
        return "none".into();
    }
    v.iter().map(|x| format!("{} … {}", fmt_g(x.0, 4), fmt_g(x.1, 4))).collect::<Vec<_>>().join(", ")
}

/// Polynomial factors as `(…)(…)`.
fn factors_text(f: &[&[f64]]) -> String {
    f.iter().map(|p| format!("({})", poly::format(p))).collect::<Vec<_>>().join("")
}

/// Real factors of a monic polynomial from its roots: (s + a) and (s² + b s + c).
fn factor_roots(r: &[C64]) -> String {
    let mut v: Vec<&C64> = r.iter().filter(|z| z.im >= 0.0).collect();
    v.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    v.iter()
        .map(|z| {
            if z.im == 0.0 {
                if z.re.abs() < 1e-12 {
                    "s".to_string()
                } else {
                    format!("(s {} {})", if z.re > 0.0 { "-" } else { "+" }, fmt_g(z.re.abs(), 4))
                }
            } else {
                let b = -2.0 * z.re;
                format!(
                    "(s^2 {} {} s + {})",
                    if b < 0.0 { "-" } else { "+" },
                    fmt_g(b.abs(), 4),
                    fmt_g(z.norm_sqr(), 4)
                )
            }
        })
        .collect::<Vec<_>>()
        .join("")
}

/// The readable report of `pfclab analyze`.
pub fn analysis_text(sc: &Scenario, a: &Analysis) -> String {
    let core = &a.core;
    let thr = &a.thresholds;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "pfclab analyze: scenario '{}', n = {}, d1 = {:?} form",
        sc.name, sc.plant.n, sc.plant.motor_damping
    );
    let _ = writeln!(
        s,
        "linearization: k_fr = {} N m s ({})",
        fmt_g(core.slope.kfr, 5),
        match core.slope.speed {
            Some(w) => format!("slope of (4) at φ̇_L = {} rad/s", fmt_g(w, 4)),
            None => "design slope".into(),
        }
    );
    let _ = writeln!(
        s,
        "relative degree (15): {}   high-frequency gain C B = {}",
        core.relative_degree,
        fmt_g(core.hf_gain, 5)
    );
    let _ = writeln!(
        s,
        "{} poles, {} zeros (angle mode at s = 0 and its cancelling zero left out)",
        core.poles.len(),
        core.zeros.len()
    );
    let _ = writeln!(s, "low-frequency poles (|s| < 15): {}", low(&core.poles, 15.0));
    let _ = writeln!(s, "low-frequency zeros (|s| < 15): {}", low(&core.zeros, 15.0));
    let _ = writeln!(
        s,
        "friction (4): negative slope for φ̇_L in {} rad/s; slope at {} rad/s = {} N m s",
        intervals_text(&a.friction_negative_slope),
        fmt_g(sc.design.operating_speed, 3),
        fmt_g(crate::model::friction::Friction::from(&sc.friction).slope(sc.design.operating_speed), 4)
    );
    let _ = writeln!(
        s,
        "\nreduced model (modal truncation, n_r = {}, {:?}):",
        core.reduced.poles.len(),
        sc.design.mode_selection
    );
    let _ = writeln!(s, "  M(s) = {}", poly::format(&core.reduced.num));
    let _ = writeln!(s, "  D(s) = {}", factor_roots(&core.reduced.poles));
    let _ = writeln!(s, "  zeros: {}", low(&core.reduced.zeros, 1e9));
    match &core.design {
        Ok(d) => {
            let f = &d.pfc;
            let _ = writeln!(
                s,
                "\nPFC (20), L_d = {}",
                factors_text(&sc.design.ld_factors.iter().map(|v| v.as_slice()).collect::<Vec<_>>())
            );
            let _ =
                writeln!(s, "  F(s) = {} {} / {}", fmt_g(f.gain, 4), factor_roots(&f.zeros), factor_roots(&f.poles));
            let _ = writeln!(
                s,
                "  paper (24): F(s) = {} s{} / {}",
                paper::PFC_GAIN,
                factors_text(&paper::PFC_NUM_FACTORS),
                factors_text(&paper::PFC_DEN_FACTORS)
            );
            let _ = writeln!(
                s,
                "  identity residual {:.2e}, F(0) = {}, Sylvester condition {:.2e}",
                f.residual,
                f.f0.abs(),
                f.sylvester_cond
            );
            let red = &d.aspr_reduced;
            let _ = writeln!(
                s,
                "  ASPR, reduced P_r + F: zeros in LHP: {}, relative degree {}, hf gain {} → {}",
                red.minimum_phase,
                red.relative_degree,
                fmt_g(red.hf_gain, 4),
                if red.aspr { "ASPR" } else { "NOT ASPR" }
            );
            match &a.aspr_full {
                Some(Ok(f)) => {
                    let worst = f.zeros.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
                    let _ = writeln!(
                        s,
                        "  ASPR, full P + F:      zeros in LHP: {} (max Re = {}), relative degree {}, hf gain {} → {}",
                        f.minimum_phase,
                        fmt_g(worst, 3),
                        f.relative_degree,
                        fmt_g(f.hf_gain, 4),
                        if f.aspr { "ASPR" } else { "NOT ASPR" }
                    );
                }
                Some(Err(e)) => {
                    let _ = writeln!(s, "  ASPR, full P + F: failed: {e}");
                }
                None => {}
            }
            let _ = writeln!(
                s,
                "  λ-tracking sign (that of the hf gain of P_r + F): u = {}k(t) e(t)",
                if red.feedback_sign() < 0.0 { "−" } else { "+" }
            );
        }
        Err(e) => {
            let _ = writeln!(s, "\nPFC design failed: {e}");
        }
    }
    let _ = writeln!(s, "\npaper vs pfclab");
    let _ = writeln!(s, "  {:<42} {:>34} {:>36}", "quantity", "paper", "pfclab");
    let row = |s: &mut String, quantity: &str, theirs: String, ours: String| {
        let _ = writeln!(s, "  {quantity:<42} {theirs:>34} {ours:>36}");
    };
    row(
        &mut s,
        "zero pair enters RHP for k_fr <",
        fmt_g(paper::ZERO_CROSSING_KFR, 3),
        found_text(a.sweep.zero_crossing_kfr),
    );
    row(
        &mut s,
        "real pole enters RHP for k_fr <",
        fmt_g(paper::REAL_POLE_CROSSING_KFR, 3),
        found_text(a.sweep.real_pole_crossing_kfr),
    );
    row(&mut s, "complex pole pair enters RHP for k_fr <", "-".into(), found_text(a.sweep.complex_pole_crossing_kfr));
    row(
        &mut s,
        &format!("PI stable k_P (T_I = {} s)", sc.controller.ti),
        format!("{} … {}", paper::PI_KP_STABLE[0], paper::PI_KP_STABLE[1]),
        intervals_text(&thr.pi_kp_stable),
    );
    row(&mut s, "reduced order n_r", paper::REDUCED_ORDER.to_string(), core.reduced.poles.len().to_string());
    if let Ok(d) = &core.design {
        row(&mut s, "F gain (leading coefficient)", fmt_g(paper::PFC_GAIN, 3), fmt_g(d.pfc.gain, 4));
        let pz = poly::roots(&ld_from_factors(&paper::PFC_NUM_FACTORS)).unwrap_or_default();
        let pp = poly::roots(&ld_from_factors(&paper::PFC_DEN_FACTORS)).unwrap_or_default();
        let ours_z: Vec<C64> = d.pfc.zeros.iter().copied().filter(|z| z.norm() > 1e-9).collect();
        row(&mut s, "F zeros besides s = 0", low(&pz, 1e9), low(&ours_z, 1e9));
        row(&mut s, "F poles", low(&pp, 1e9), low(&d.pfc.poles, 1e9));
    }
    row(&mut s, "k* reduced P_r + F (stable for k >)", fmt_g(paper::K_STAR, 3), found_text(thr.k_star_reduced));
    row(&mut s, "k* full-order P + F, same F", "-".into(), found_text(thr.k_star_full));
    let _ = writeln!(s, "  L_d of (23) used as given: {}", poly::format(&ld_from_factors(&sc.design.ld_factors)));
    let _ = writeln!(
        s,
        "  root-locus scans: k_P in [{}, {}], k in [{}, {}]",
        fmt_g(thr.kp_range[0], 3),
        fmt_g(thr.kp_range[1], 3),
        fmt_g(thr.k_range[0], 3),
        fmt_g(thr.k_range[1], 3)
    );
    let _ = writeln!(s, "  {}", methods_text(a));
    if let (Some(reduced), Some(full)) = (thr.k_star_reduced, thr.k_star_full) {
        if (full / reduced - 1.0).abs() > 0.05 {
            let _ = writeln!(s, "  note: the full-order loop needs k > {} while the reduced model promises stability above {}: the modes left out by the truncation matter.", fmt_g(full, 3), fmt_g(reduced, 3));
        }
    }
    let _ = writeln!(s, "\ntiming: core {:.1} ms, full-order ASPR {:.1} ms, PI locus {:.1} ms, reduced locus {:.1} ms, full locus {:.1} ms (loci and thresholds {:.1} ms), k_fr sweep {:.0} ms",
        core.wall_ms, a.wall_ms_aspr_full, thr.wall_ms_pi, thr.wall_ms_reduced, thr.wall_ms_full, a.wall_ms_loci, a.sweep.wall_ms);
    s
}

/// The line on how the loci and thresholds were computed: the structured closed loop, and a
/// dense fallback named wherever one was used.
fn methods_text(a: &Analysis) -> String {
    let thr = &a.thresholds;
    let gains = |l: Option<&crate::linear::tf::Locus>| l.map_or(0, |l| l.len());
    let (pi_gains, full_gains) = match &a.loci {
        Ok(l) => (gains(Some(&l.pi)), gains(l.p_tilde_full.as_ref())),
        Err(_) => (0, 0),
    };
    let mut s = format!(
        "loci and thresholds from the structured closed loop: spectra at {pi_gains} + {full_gains} gains; PI intervals: {}; full-order intervals: {}",
        thr.method_pi.describe(),
        thr.method_full.describe()
    );
    if let Err(e) = &a.loci {
        let _ = write!(s, "; the root loci failed: {e}");
    }
    let dense = a.dense_fallbacks();
    if dense.is_empty() {
        s.push_str("; no dense fallback");
    } else {
        let _ = write!(s, "; DENSE FALLBACK (O(n³) eigenvalue problems) for: {}", dense.join(", "));
    }
    s
}

// ---- `pfclab run`: text, JSON and CSV of scenario runs, with the paper's Table 2 ----

/// A time \[s\] with two decimals, `—` when there is none.
fn secs(x: Option<f64>) -> String {
    x.map_or("—".into(), |v| format!("{v:.2}"))
}

/// The step measures of the motor and load speeds ([`Signal::SPEEDS`]).
fn speed_metrics(case: &CaseResult, s: Signal) -> &StepMetrics {
    if s == Signal::OmegaL {
        &case.omega_l
    } else {
        &case.omega0
    }
}

/// The units of the measure tables ([`run_text`], [`summary_text`]): their columns carry
/// short names only, the unit of the gain comes from [`Signal::K`].
fn units_line() -> String {
    format!("units: times in s, overshoots in % of the step, k_final in {}", Signal::K.unit())
}

/// The text report of one scenario.
pub fn run_text(sc: &Scenario, cases: &[CaseResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "pfclab run: scenario '{}' ({}), n = {}, rtol = {:e}, t_end = {} s",
        sc.name, sc.description, sc.plant.n, sc.sim.rtol, sc.sim.t_end
    );
    let run = sc.paper_run;
    let table2 = run == PaperRun::Scenario3;
    let _ = writeln!(
        s,
        "measures after the step at t = {} s (rise to 98 %, settle to ±2 %, overshoot){}",
        sc.measure_from(),
        if table2 { "; paper Table 2 (φ̇0) in brackets" } else { "" }
    );
    let _ = writeln!(s, "{}", units_line());
    let _ = writeln!(
        s,
        "{:<22} {:>15} {:>15} {:>15} {:>8} {:>8} {:>8} {:>11} {:>9}  verdict",
        "case", "φ̇0 t_rise", "φ̇0 t_settle", "φ̇0 overshoot%", "φ̇L rise", "φ̇L set", "φ̇L os%", "k_final", "t_adapt"
    );
    for (i, case) in cases.iter().enumerate() {
        let paper_value = |v: &[f64; 9]| if table2 && i < 9 { format!(" [{:.2}]", v[i]) } else { String::new() };
        let _ = writeln!(
            s,
            "{:<22} {:>15} {:>15} {:>15} {:>8} {:>8} {:>8.2} {:>11} {:>9}  {}",
            case.name,
            format!("{}{}", secs(case.omega0.t_rise), paper_value(&paper::TABLE2_T_RISE)),
            format!("{}{}", secs(case.omega0.t_settle), paper_value(&paper::TABLE2_T_SETTLE)),
            format!("{:.2}{}", case.omega0.overshoot_pct, paper_value(&paper::TABLE2_OVERSHOOT)),
            secs(case.omega_l.t_rise),
            secs(case.omega_l.t_settle),
            case.omega_l.overshoot_pct,
            fmt_g(case.k_final, 4),
            secs(case.t_adapted),
            case.stability.verdict.word()
        );
    }
    let _ =
        writeln!(s, "verdicts (full-order loop linearized at the end state; ripple over the last third of the run):");
    for case in cases {
        let _ = writeln!(s, "  {}: {}", case.name, case.stability.text);
    }
    if run != PaperRun::None {
        let _ = writeln!(
            s,
            "paper §5.1 (case 1): |e| ≤ λ after ≈ {} s, k → {}",
            paper::T_ADAPTED,
            fmt_g(paper::K_ADAPTED, 3)
        );
    }
    let (steps, rhs_evals, wall_ms) =
        cases.iter().fold((0, 0, 0.0), |a, c| (a.0 + c.stats.steps, a.1 + c.stats.rhs_evals, a.2 + c.wall_ms));
    let _ = writeln!(s, "integration: {steps} steps, {rhs_evals} rhs evaluations, {wall_ms:.1} ms wall");
    s
}

/// The JSON object of one scenario. The keys of the speeds are [`Signal::key`]s.
pub fn run_json(sc: &Scenario, cases: &[CaseResult]) -> Value {
    let per_speed = |f: &dyn Fn(Signal) -> Value| {
        Value::Object(Signal::SPEEDS.into_iter().map(|s| (s.key().to_string(), f(s))).collect())
    };
    let cs: Vec<_> = cases
        .iter()
        .map(|case| {
            json!({
                "name": case.name,
                "stable": case.is_stable(),
                "verdict": case.stability.verdict.word(),
                "verdict_text": case.stability.text,
                "lambda_tracking": case.stability.lambda_tracking,
                "full_order": case.stability.full_order,
                "ripple": case.stability.ripple(),
                "ripples": case.stability.ripples,
                "mode_ripple": case.stability.mode_ripple,
                "k_final": case.k_final,
                "t_adapted": case.t_adapted,
                "metrics": per_speed(&|s| json!(speed_metrics(case, s))),
                "final": per_speed(&|s| json!(case.trace.signal(s).last())),
                "divergence": case.divergence.as_ref().map(|d| json!({"signal": d.signal, "t": d.t, "value": d.value})),
                "oscillations": case.oscillations,
                "steps": case.stats.steps,
                "rhs_evals": case.stats.rhs_evals,
                "wall_ms": case.wall_ms,
            })
        })
        .collect();
    json!({
        "scenario": sc.name,
        "cases": cs,
        "steps": cases.iter().map(|c| c.stats.steps).sum::<usize>(),
        "rhs_evals": cases.iter().map(|c| c.stats.rhs_evals).sum::<usize>(),
        "wall_ms": cases.iter().map(|c| c.wall_ms).sum::<f64>(),
    })
}

/// The CSV of every case of every run: `case,t,` and the [`Signal::key`]s of
/// [`Signal::TRACE`] (`case,t,r,yr,omega0,omegaL,ytilde,e,u,k`), one row per output sample.
pub fn csv(runs: &[(Scenario, Vec<CaseResult>)]) -> String {
    let mut s = format!("case,t,{}\n", Signal::TRACE.map(Signal::key).join(","));
    for (sc, cases) in runs {
        for c in cases {
            let name = if runs.len() > 1 { format!("{}/{}", sc.name, c.name) } else { c.name.clone() };
            let name = name.replace(',', ";");
            let tr = &c.trace;
            let columns = Signal::TRACE.map(|sig| tr.signal(sig));
            for (i, t) in tr.t.iter().enumerate() {
                let _ = write!(s, "{name},{t}");
                for col in &columns {
                    let _ = write!(s, ",{}", col[i]);
                }
                s.push('\n');
            }
        }
    }
    s
}

/// Writes [`csv`] to `path` (atomically).
pub fn write_csv(path: &Path, runs: &[(Scenario, Vec<CaseResult>)]) -> Result<()> {
    crate::fsio::write_atomic(path, csv(runs).as_bytes(), "the CSV file")
}

/// The summary table of `pfclab run --all`; `timing`: with the `wall ms` column (without it,
/// `--no-timing`, the same inputs give the same text).
pub fn summary_text(runs: &[(Scenario, Vec<CaseResult>)], timing: bool) -> String {
    let mut s = String::new();
    let wall_head = if timing { format!(" {:>9}", "wall ms") } else { String::new() };
    let _ = writeln!(
        s,
        "{:<24} {:<20} {:>9} {:>9} {:>9} {:>9} {:>10} {:>8}{wall_head}  verdict",
        "scenario", "case", "φ̇0 rise", "φ̇0 set", "φ̇0 os%", "φ̇L os%", "k_final", "steps"
    );
    for (sc, cases) in runs {
        for c in cases {
            let wall = if timing { format!(" {:>9.1}", c.wall_ms) } else { String::new() };
            let _ = writeln!(
                s,
                "{:<24} {:<20} {:>9} {:>9} {:>9.2} {:>9.2} {:>10} {:>8}{wall}  {}",
                sc.name,
                c.name,
                secs(c.omega0.t_rise),
                secs(c.omega0.t_settle),
                c.omega0.overshoot_pct,
                c.omega_l.overshoot_pct,
                fmt_g(c.k_final, 4),
                c.stats.steps,
                c.stability.verdict.word()
            );
        }
    }
    let _ = writeln!(s, "{}", units_line());
    s
}

/// Removes the wall-time fields (`wall_ms`, `wall_ms_*`, `timing_ms`) from a JSON report
/// (`--no-timing`: reports that compare equal run to run).
pub fn strip_timing(v: &mut Value) {
    match v {
        Value::Object(m) => {
            m.retain(|k, _| !(k == "timing_ms" || k.starts_with("wall_ms")));
            m.values_mut().for_each(strip_timing);
        }
        Value::Array(a) => a.iter_mut().for_each(strip_timing),
        _ => {}
    }
}

/// Removes the lines of a text report that hold wall times.
/// The blank line that set the timing lines apart goes with them.
pub fn drop_timing_lines(text: &str) -> String {
    let kept: Vec<&str> =
        text.lines().filter(|l| !(l.starts_with("timing:") || l.starts_with("integration:"))).collect();
    let end = kept.iter().rposition(|l| !l.trim().is_empty()).map_or(0, |i| i + 1);
    kept[..end].iter().map(|l| format!("{l}\n")).collect()
}
