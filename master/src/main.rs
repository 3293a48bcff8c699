//! `biped`: the co-simulation master's command line (see `master::cli`).

use clap::Parser;

fn main() {
    let cli = master::cli::Cli::parse();
    if let Err(e) = master::cli::run(&cli) {
        eprintln!("biped: error: {e}");
        std::process::exit(1);
    }
}
