//! Progress on the terminal for the long commands: a bar for a known number of runs, shown once a run has taken a second, and a spinner with the elapsed time; both on stderr and off when stdout is not a terminal or with `--quiet`.

use std::io::IsTerminal;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

/// Whether to draw progress: not with `--quiet`, not when stdout or stderr is not a terminal.
pub fn wanted(quiet: bool) -> bool {
    !quiet && std::io::stdout().is_terminal() && std::io::stderr().is_terminal()
}

/// A bar over `total` items that appears after a second.
pub struct Bar {
    total: u64,
    on: bool,
    start: Instant,
    bar: OnceLock<ProgressBar>,
}

impl Bar {
    /// A bar over `total` items, drawn if [`wanted`].
    pub fn new(total: usize, quiet: bool) -> Bar {
        Bar { total: total as u64, on: wanted(quiet), start: Instant::now(), bar: OnceLock::new() }
    }

    /// `done` items are done (from any thread).
    pub fn set(&self, done: usize) {
        if !self.on || (self.bar.get().is_none() && self.start.elapsed() < Duration::from_secs(1)) {
            return;
        }
        let bar = self.bar.get_or_init(|| {
            let b = ProgressBar::new(self.total);
            b.set_style(
                ProgressStyle::with_template("{elapsed_precise} [{wide_bar}] {pos}/{len} runs, {per_sec}, eta {eta}")
                    .expect("a valid template")
                    .progress_chars("=> "),
            );
            b
        });
        bar.set_position(done as u64);
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(b) = self.bar.get() {
            b.finish_and_clear();
        }
    }
}

/// A spinner with a message and the elapsed time, ticking on its own until dropped.
pub struct Spinner(Option<ProgressBar>);

impl Spinner {
    /// Starts a spinner showing `message`, if [`wanted`].
    pub fn start(message: &str, quiet: bool) -> Spinner {
        if !wanted(quiet) {
            return Spinner(None);
        }
        let b = ProgressBar::new_spinner();
        b.set_style(ProgressStyle::with_template("{spinner} {elapsed} {msg}").expect("a valid template"));
        b.set_message(message.to_string());
        b.enable_steady_tick(Duration::from_millis(120));
        Spinner(Some(b))
    }

    /// Changes the message.
    pub fn say(&self, message: &str) {
        if let Some(b) = &self.0 {
            b.set_message(message.to_string());
        }
    }
}

impl Drop for Spinner {
    fn drop(&mut self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}
