//! `biped`: the command line of the biped co-simulation kit (see [`cli`]).

mod cli;
mod commands;
mod progress;

use clap::Parser;

fn main() {
    quiet_on_closed_stdout();
    let cli = cli::Cli::parse();
    if let Err(e) = cli::run(&cli) {
        eprintln!("biped: error: {e}");
        std::process::exit(1);
    }
}

/// `biped ... | head` closes stdout early; `println!` then panics. Ends quietly instead, with the
/// status of a process killed by SIGPIPE (128 + 13), as other command-line tools do.
fn quiet_on_closed_stdout() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let p = info.payload();
        let msg =
            p.downcast_ref::<String>().map(String::as_str).or_else(|| p.downcast_ref::<&str>().copied()).unwrap_or("");
        if msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info)
    }));
}
