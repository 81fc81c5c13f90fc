//! `pfclab scenarios`: the scenarios on offer, and one of them as TOML.

use pfclab::scenario::bundled;
use pfclab::Result;
use std::path::{Path, PathBuf};

/// The arguments of `pfclab scenarios`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    sub: Option<Sub>,
}

#[derive(clap::Subcommand)]
enum Sub {
    /// Print a scenario's TOML (`pfclab scenarios show NAME > my.toml`, edit, `pfclab run my.toml`).
    Show {
        /// A scenario name (or file).
        name: PathBuf,
    },
}

/// Lists the catalogue, or prints one scenario (and says on stderr which file it came from).
pub fn run(a: Args) -> Result<()> {
    let local = Path::new(bundled::LOCAL_DIR);
    match a.sub {
        None => print!("{}", bundled::list_text(&bundled::catalogue(local)?)),
        Some(Sub::Show { name }) => {
            let o = bundled::resolve_origin(&name, local)?;
            if let bundled::Origin::File(p) = &o {
                eprintln!("(from {})", p.display());
            }
            print!("{}", o.text()?);
        }
    }
    Ok(())
}
