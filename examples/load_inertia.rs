//! How the load inertia J₂ changes the paper's design: scenario 1 (60 s) with the controller
//! designed for the nominal plant, run on plants with J₂ × 0.5, × 1 and × 2.
//!
//! A scenario is a plain value: load a bundled one, change a field, run it. The run checks
//! the changed value exactly as a scenario file would be checked.
//!
//! ```sh
//! cargo run --release --example load_inertia
//! ```

use pfclab::scenario::bundled;
use std::path::Path;

fn main() -> pfclab::Result<()> {
    let (nominal, _) = bundled::resolve(Path::new("scenario1-tracking"))?;
    // the design is made on the nominal plant, as in the paper's robustness study
    let controller = pfclab::sim::controller_for(&nominal)?;
    println!("{:>6} {:>10} {:>10} {:>11} {:>10}  verdict", "J2 ×", "rise [s]", "settle [s]", "overshoot", "k_final");
    for factor in [0.5, 1.0, 2.0] {
        let mut plant = nominal.clone();
        plant.plant.j2 = nominal.plant.j2 * factor;
        plant.validate()?;
        let case = pfclab::sim::simulate(&plant, controller.clone(), "J2")?;
        let m = &case.omega0;
        let s = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.2}"));
        println!(
            "{factor:>6} {:>10} {:>10} {:>10.2}% {:>10.4e}  {}",
            s(m.t_rise),
            s(m.t_settle),
            m.overshoot_pct,
            case.k_final,
            case.stability.verdict
        );
    }
    Ok(())
}
