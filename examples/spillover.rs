//! The paper's design against the gain-floor remedy over 400 s.
//!
//! Runs the bundled scenarios `scenario1-long` (the paper's design, scenario 1 over 400 s) and
//! `robust-full-order` (the same design with `controller.gain_floor = 1.2`, fifteen plant
//! variations), and prints each case's verdict with its evidence: the adapted gain, the
//! full-order threshold k*_full at the end state and the margin k_final / k*_full.
//!
//! ```sh
//! cargo run --release --example spillover
//! ```

use pfclab::scenario::bundled;
use std::path::Path;

fn main() -> pfclab::Result<()> {
    for name in ["scenario1-long", "robust-full-order"] {
        let (sc, _) = bundled::resolve(Path::new(name))?;
        println!("{name}: {}", sc.description.lines().next().unwrap_or(""));
        println!("{:<28} {:>12} {:>10} {:>12} {:>8}", "case", "verdict", "k_final", "k*_full", "margin");
        for case in pfclab::sim::run_scenario(&sc)? {
            let full = case.stability.full_order.as_ref();
            let k_star = full.and_then(|f| f.k_star).map_or("—".to_string(), |k| format!("{k:.4e}"));
            let margin = full.and_then(|f| f.margin).map_or("—".to_string(), |m| format!("{m:.3}"));
            println!(
                "{:<28} {:>12} {:>10.4e} {:>12} {:>8}",
                case.name,
                case.stability.verdict.to_string(),
                case.k_final,
                k_star,
                margin
            );
        }
        println!();
    }
    Ok(())
}
