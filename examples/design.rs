//! The PFC design of the paper step by step, as a library user calls it.
//!
//! Linearizes the shaft at the design slope, prints the right-half-plane zeros of the plant
//! (why plain high-gain feedback fails), the designed compensator F(s) of (20), whether the
//! reduced P_r + F is ASPR, and the gain threshold k*_full of the full-order P + F from the
//! Nyquist crossings, at n = 100 and at n = 400.
//!
//! ```sh
//! cargo run --release --example design
//! ```

use pfclab::scenario::Scenario;

fn main() -> pfclab::Result<()> {
    for n in [100, 400] {
        let mut sc = Scenario::paper();
        sc.plant.n = n;
        let core = pfclab::analysis::core(&sc)?;
        let rhp_zeros: Vec<_> = core.zeros.iter().filter(|z| z.re > 0.0).collect();
        println!(
            "n = {n}: slope k_fr = {} N m s, {} poles, {} finite zeros",
            core.slope.kfr,
            core.poles.len(),
            core.zeros.len()
        );
        for z in &rhp_zeros {
            println!("  RHP zero of P: {:.4} {:+.4}j", z.re, z.im);
        }
        let d = match &core.design {
            Ok(d) => d,
            Err(e) => {
                println!("  no PFC design: {e}");
                continue;
            }
        };
        println!("  F(s) numerator   {:?}", d.pfc.num);
        println!("  F(s) denominator {:?}", d.pfc.den);
        println!("  P_r + F ASPR: {}", d.aspr_reduced.aspr);
        let margins = pfclab::analysis::pfc_margins(
            &core.plant,
            &core.poles,
            &core.zeros,
            &d.pfc,
            d.aspr_reduced.feedback_sign(),
        )?;
        match margins.k_star() {
            Some(k) => println!("  k*_full = {k:.4e} (full-order P + F, u = sign·k·e)"),
            None => println!("  k*_full: no gain stabilizes the full-order loop"),
        }
    }
    Ok(())
}
