//! Property tests (proptest) of invariants a control engineer relies on.

mod common;

use pfclab::analysis;
use pfclab::design::pfc;
use pfclab::linear::poly;
use pfclab::linear::tridiag::C64;
use pfclab::model::shaft::Shaft;
use pfclab::scenario::{ControllerKind, MotorDamping, PlantParams, Scenario};
use proptest::prelude::*;
use std::sync::OnceLock;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// A passive shaft — viscous motor friction β > 0, structural damping γ > 0 and a friction
    /// slope k_fr ≥ 0 that only dissipates — has every pole in the open left half plane.
    #[test]
    fn passive_shaft_poles_are_in_the_lhp(
        beta in 1e-3f64..1e4, gamma in 1e-5f64..10.0, kfr in 0.0f64..200.0,
        j1 in 1.0f64..1e4, j2 in 1.0f64..1e4, l in 10.0f64..3000.0, n in 2usize..40,
        derived in any::<bool>(),
    ) {
        let p = PlantParams {
            beta, gamma, j1, j2, l, n,
            motor_damping: if derived { MotorDamping::Derived } else { MotorDamping::Paper },
            ..PlantParams::default()
        };
        p.validate().unwrap();
        let poles = Shaft::new(&p).velocity_realization(kfr).poles().unwrap();
        prop_assert_eq!(poles.len(), 2 * n + 1);
        for z in &poles {
            // the eigenvalue solver is accurate to ~1e-12 |λ|; an instability of this shaft
            // would show up orders of magnitude above that
            prop_assert!(z.re < 1e-10 * (1.0 + z.norm()), "pole {} of a passive shaft (β {}, γ {}, k_fr {}, n {})", z, beta, gamma, kfr, n);
        }
    }

    /// (20): for random stable L_d of the degree (21) asks for (2 n_r − 1 = 9 for the paper's
    /// reduced plant), s D(s) A(s) + M(s) B(s) = L_d(s) holds: the numerator of P̃_r = P_r + F
    /// is L_d up to its leading coefficient.
    #[test]
    fn diophantine_identity_holds_for_random_stable_ld(
        // roots around the plant's modes (0.2 … 10 rad/s, as (23)); an L_d whose pairs sit
        // at 40-60 rad/s makes the Sylvester system ill-conditioned (errors ≈ 1e-5)
        real in -10.0f64..-0.1,
        pairs in proptest::collection::vec((0.1f64..1.0, 0.2f64..10.0), 4),
    ) {
        let core = paper_core();
        let mut factors = vec![vec![1.0, -real]];
        for (zeta, w) in &pairs {
            factors.push(vec![1.0, 2.0 * zeta * w, w * w]);
        }
        let ld = pfc::ld_from_factors(&factors);
        prop_assert_eq!(poly::degree(&ld), 9);
        let d = pfc::design(&core.reduced.num, &core.reduced.den, &ld).unwrap();
        let (num, _den) = pfc::augmented_tf(&core.reduced.num, &core.reduced.den, &d);
        let num = poly::trim(&num, 1e-13);
        prop_assert_eq!(poly::degree(&num), 9);
        let scale = ld[0] / num[0];
        for s in [C64::new(0.3, 0.0), C64::new(-1.0, 2.0), C64::new(0.0, 5.0), C64::new(-0.5, 0.7)] {
            let (l, x) = (poly::eval(&ld, s), poly::eval(&num, s) * scale);
            // relative to the scale of the evaluation Σ|l_i||s|^i; the Sylvester solve has a
            // condition of ≈ 1e6 here, so 1e-7 leaves a margin above rounding
            let mag: f64 = ld.iter().rev().enumerate().map(|(i, c)| c.abs() * s.norm().powi(i as i32)).sum();
            prop_assert!((l - x).norm() <= 1e-7 * mag, "L_d({}) = {} but sDA + MB = {}", s, l, x);
        }
        prop_assert_eq!(d.f0, 0.0);
    }
}

fn paper_core() -> &'static analysis::Core {
    static CORE: OnceLock<analysis::Core> = OnceLock::new();
    CORE.get_or_init(|| analysis::core(&Scenario::paper()).unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// A run's CSV never holds NaN or inf: a diverging run stops at the bound and is reported
    /// (small n and a short run keep this fast).
    #[test]
    fn run_csv_never_holds_nan(
        n in 2usize..12, t_end in 0.2f64..2.0, kind in 0u8..3, kp in 1.0f64..1e6, k0 in 0.0f64..1e5,
        xi in 0.0f64..1e9, noise in prop_oneof![Just(0.0), 1e-6f64..1e-2], j2 in 0.1f64..3.0, seed in any::<u64>(),
    ) {
        let mut sc = Scenario::paper();
        sc.plant.n = n;
        sc.sim.t_end = t_end;
        (sc.sim.rtol, sc.sim.atol) = (1e-3, 1e-4);
        sc.controller.kind = [ControllerKind::Pfc, ControllerKind::Pi, ControllerKind::None][kind as usize];
        sc.controller.kp = kp;
        sc.controller.k0 = k0;
        sc.controller.xi = xi;
        sc.noise.variance = noise;
        sc.noise.seed = seed;
        sc.plant.j2 *= j2;
        let Ok(cases) = pfclab::sim::run_scenario(&sc) else { return Ok(()) };
        let dir = common::TempDir::new(&format!("csv-{seed}"));
        let path = dir.join("run.csv");
        pfclab::report::write_csv(&path, &[(sc, cases)]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        prop_assert!(text.lines().count() > 1);
        for line in text.lines().skip(1) {
            for v in line.split(',').skip(1) {
                let x: f64 = v.parse().unwrap();
                prop_assert!(x.is_finite(), "{}", line);
            }
        }
    }
}
