//! The analysis figures of the paper (2, 4, 8, 9): the friction curve and the poles and zeros
//! over k_fr, the PI root locus, the Bode diagram of the reduction, the root locus of P̃_r.

use super::{cpts, opt, s, Figure, Mark, Panel, BLUE, GRAY, GREEN, ORANGE, PURPLE, RED};
use crate::analysis::{self, Core};
use crate::error::{Error, Result};
use crate::linear::freq::log_gains;
use crate::linear::poly::fmt_g;
use crate::model::friction::Friction;
use crate::paper;
use crate::scenario::Scenario;

/// Fig. 2: the friction curve (4) with its negative slope, and the low poles and zeros over
/// k_fr (the sweep).
pub(crate) fn fig2(sc: &Scenario) -> Result<Figure> {
    let f = Friction::from(&sc.friction);
    let curve: Vec<(f64, f64)> = (0..=600).map(|i| 6.0 * i as f64 / 600.0).map(|w| (w, f.torque(w))).collect();
    let neg = f.negative_slope_intervals(6.0);
    let left = Panel {
        title: "friction curve (4)".into(),
        x_label: "φ̇_L [rad/s]".into(),
        y_label: "τ_fr [N m]".into(),
        series: vec![s("τ_fr(φ̇_L) (4)", BLUE, Mark::Line(3), curve)],
        spans: neg.clone(),
        ..Default::default()
    };
    let sw = analysis::sweep(sc)?;
    let (mut pl, mut pr, mut zl, mut zr) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (ps, zs) in sw.low_poles.iter().zip(&sw.low_zeros) {
        for p in ps.iter().filter(|z| z.norm() < 6.0) {
            if p.re > 0.0 {
                pr.push((p.re, p.im))
            } else {
                pl.push((p.re, p.im))
            }
        }
        for z in zs.iter().filter(|z| z.norm() < 6.0) {
            if z.re > 0.0 {
                zr.push((z.re, z.im))
            } else {
                zl.push((z.re, z.im))
            }
        }
    }
    let right = Panel {
        title: format!(
            "low poles and zeros for k_fr = {} … {} N m s",
            fmt_g(sw.kfr[0], 3),
            fmt_g(*sw.kfr.last().unwrap_or(&0.0), 3)
        ),
        x_label: "Re s [1/s]".into(),
        y_label: "Im s [1/s]".into(),
        series: vec![
            s("poles (LHP)", BLUE, Mark::Cross(4), pl),
            s("zeros (LHP)", GREEN, Mark::Circle(3), zl),
            s("poles in the RHP", RED, Mark::Cross(5), pr),
            s("zeros in the RHP", ORANGE, Mark::Circle(4), zr),
        ],
        spans: vec![(0.0, 1e9)],
        ..Default::default()
    };
    let negtxt = neg.iter().map(|(a, b)| format!("{a:.2} … {b:.2}")).collect::<Vec<_>>().join(", ");
    Ok(Figure {
        file: "fig02-friction-and-poles-zeros-over-kfr".into(),
        caption: format!(
            "Fig. 2 of the paper. Left: friction curve (4), negative slope (shaded) for φ̇_L in {negtxt} rad/s [paper: negative slope up to 5 rad/s, unstable operating points ≈ 0.1 … 4 rad/s]. Right: low-frequency poles and zeros of (10)–(11) over k_fr. pfclab: the zero pair enters the RHP for k_fr < {}, the real pole for k_fr < {} N m s [paper: −5, −15].",
            opt(sw.zero_crossing_kfr),
            opt(sw.real_pole_crossing_kfr)
        ),
        panels: vec![left, right],
    })
}

/// Fig. 4: the PI loop's root locus over k_P (T_I of the scenario), with k_P = 405 and 2·10⁵.
pub fn fig4(sc: &Scenario, core: &Core) -> Result<Figure> {
    let ti = sc.controller.ti;
    let gains = analysis::log_gains(1.0, 1e6, 40);
    let locus = analysis::rlocus_pi(&core.plant, ti, &gains)?;
    let at =
        |kp: f64| analysis::rlocus_pi(&core.plant, ti, &[kp]).map(|v| v.poles.into_iter().next().unwrap_or_default());
    let (p405, p2e5) = (at(405.0)?, at(2e5)?);
    let th = analysis::thresholds(sc, core)?;
    let iv = th
        .pi_kp_stable
        .iter()
        .map(|(a, b)| format!("{} … {}", fmt_g(*a, 3), fmt_g(*b, 3)))
        .collect::<Vec<_>>()
        .join(", ");
    let panel = |r: f64, title: &str| {
        let all: Vec<(f64, f64)> = locus.poles.iter().flat_map(|v| cpts(v, r)).collect();
        Panel {
            title: title.into(),
            x_label: "Re s [1/s]".into(),
            y_label: "Im s [1/s]".into(),
            series: vec![
                s("closed-loop poles, k_P = 1 … 1e6", GRAY, Mark::Dot(1), all),
                s("open-loop poles", BLUE, Mark::Cross(6), cpts(&core.poles, r)),
                s("zeros", PURPLE, Mark::Circle(5), cpts(&core.zeros, r)),
                s("k_P = 405", GREEN, Mark::Dot(5), cpts(&p405, r)),
                s("k_P = 2·10⁵", RED, Mark::Dot(5), cpts(&p2e5, r)),
            ],
            spans: vec![(0.0, 1e9)],
            ..Default::default()
        }
    };
    Ok(Figure {
        file: "fig04-pi-root-locus".into(),
        caption: format!(
            "Fig. 4 of the paper: root locus of the PI loop (16), T_I = {ti} s, k_fr = {} N m s, over k_P. pfclab: stable for k_P in {iv} [paper: {} … {}]; k_P = 405 stable and slow, k_P = 2·10⁵ unstable (poles at the RHP zeros).",
            fmt_g(core.slope.kfr, 3),
            paper::PI_KP_STABLE[0],
            paper::PI_KP_STABLE[1]
        ),
        panels: vec![panel(30.0, "low-frequency part (|s| < 30)"), panel(4.0, "zoom: the four low modes (|s| < 4)")],
    })
}

/// Fig. 8: Bode diagram of the full and the reduced model.
pub(crate) fn fig8(core: &Core) -> Result<Figure> {
    let omega = log_gains(1e-2, 1e3, 60);
    let analysis::Bodes { full, reduced: red } = analysis::bode_full_reduced(core, &omega)?;
    let lx: Vec<f64> = omega.iter().map(|w| w.log10()).collect();
    let xy = |y: &[f64]| lx.iter().zip(y).map(|(a, b)| (*a, *b)).collect::<Vec<_>>();
    let nr = core.reduced.poles.len();
    let mag = Panel {
        title: "magnitude".into(),
        x_label: "ω [rad/s]".into(),
        y_label: "|P(jω)| [dB]".into(),
        series: vec![
            s(&format!("full model (n = {})", core.shaft.n), BLUE, Mark::Line(3), xy(&full.mag_db)),
            s(&format!("reduced (n_r = {nr})"), GREEN, Mark::Dashed(3), xy(&red.mag_db)),
        ],
        x_log10: true,
        ..Default::default()
    };
    let ph = Panel {
        title: "phase".into(),
        x_label: "ω [rad/s]".into(),
        y_label: "arg P(jω) [deg]".into(),
        series: vec![
            s("full model", BLUE, Mark::Line(3), xy(&full.phase_deg)),
            s("reduced", GREEN, Mark::Dashed(3), xy(&red.phase_deg)),
        ],
        x_log10: true,
        ..Default::default()
    };
    Ok(Figure {
        file: "fig08-bode-full-vs-reduced".into(),
        caption: format!("Fig. 8 of the paper: Bode diagram of the linearized plant, full order (solid) and modal truncation to n_r = {nr} (dashed) [paper: n_r = {}].", paper::REDUCED_ORDER),
        panels: vec![mag, ph],
    })
}

/// Fig. 9: root locus of P̃_r = P_r + F under u = sign·k·e.
pub(crate) fn fig9(sc: &Scenario, core: &Core) -> Result<Figure> {
    let d = core
        .design
        .as_ref()
        .map_err(|e| Error::NeedsDesign { what: "Fig. 9 needs the PFC design".into(), source: Box::new(e.clone()) })?;
    let gains = analysis::log_gains(1.0, 1e8, 30);
    let locus = analysis::rlocus_pfc_reduced(core, d, &gains)?;
    let r = 40.0;
    let all: Vec<(f64, f64)> = locus.poles.iter().flat_map(|v| cpts(v, r)).collect();
    let ol = [core.reduced.poles.clone(), d.pfc.poles.clone()].concat();
    let th = analysis::thresholds(sc, core)?;
    Ok(Figure {
        file: "fig09-root-locus-p-tilde".into(),
        caption: format!(
            "Fig. 9 of the paper: root locus of the augmented reduced plant P̃ = P_r + F under u = −k e, k = 1 … 1e8. pfclab: stable for k > {} [paper: k > {}]; F's gain {} [paper (24): {}].",
            opt(th.k_star_reduced),
            fmt_g(paper::K_STAR, 3),
            fmt_g(d.pfc.gain, 3),
            paper::PFC_GAIN
        ),
        panels: vec![Panel {
            title: "P̃_r = P_r + F over k".into(),
            x_label: "Re s [1/s]".into(),
            y_label: "Im s [1/s]".into(),
            series: vec![
                s("closed-loop poles over k", GRAY, Mark::Dot(1), all),
                s("open-loop poles (P_r and F)", BLUE, Mark::Cross(6), cpts(&ol, r)),
                s("zeros of P̃ (roots of L_d)", GREEN, Mark::Circle(5), cpts(&d.aspr_reduced.zeros, r)),
            ],
            spans: vec![(0.0, 1e9)],
            ..Default::default()
        }],
    })
}

/// The analysis figures (2, 4, 8, 9) of a scenario's design.
pub(crate) fn analysis_figures(sc: &Scenario) -> Result<Vec<Figure>> {
    let core = analysis::core(sc)?;
    let mut v = vec![fig2(sc)?, fig4(sc, &core)?, fig8(&core)?];
    v.push(fig9(sc, &core)?);
    Ok(v)
}
