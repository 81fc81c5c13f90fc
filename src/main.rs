//! The `pfclab` binary: the command line ([`cli`]) over the pfclab library.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
