//! How the command line shows a run: notes and warnings on stderr, one line each, a progress
//! bar while stepping (indicatif), and the summary at the end. `--quiet` keeps the warnings
//! and the summary and leaves out the rest.

use indicatif::{ProgressBar, ProgressStyle};
use sandquake_run::Observer;
use std::time::Instant;

/// The console's [`Observer`].
pub struct Console {
    quiet: bool,
    /// Show the packing's settling and nothing else (`check`, whose report has the rest).
    settling_only: bool,
    bar: Option<ProgressBar>,
    last_settle_line: Instant,
}

impl Console {
    pub fn new(quiet: bool) -> Self {
        Self { quiet, settling_only: false, bar: None, last_settle_line: Instant::now() }
    }

    /// What `check` shows while it prepares: a packing's settling, which may take minutes.
    pub fn settling_only() -> Self {
        Self { quiet: false, settling_only: true, bar: None, last_settle_line: Instant::now() }
    }
}

impl Observer for Console {
    fn note(&mut self, line: &str) {
        if !self.quiet && !self.settling_only {
            eprintln!("{line}");
        }
    }

    fn warning(&mut self, line: &str) {
        if self.settling_only {
            return;
        }
        match &self.bar {
            Some(bar) => bar.suspend(|| eprintln!("warning: {line}")),
            None => eprintln!("warning: {line}"),
        }
    }

    fn settling(&mut self, time: f64, rms_speed: f64) {
        if !self.quiet && self.last_settle_line.elapsed().as_secs_f64() > 1.0 {
            eprintln!("  settling packing: t = {time:.3} s, rms speed {rms_speed:.2e} m/s");
            self.last_settle_line = Instant::now();
        }
    }

    fn stepping(&mut self, from: u64, total: u64) {
        if self.quiet {
            return;
        }
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} steps  t = {msg}  {per_sec}  ETA {eta}").unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_position(from);
        self.bar = Some(bar);
    }

    fn progress(&mut self, step: u64, time: f64) {
        if let Some(bar) = &self.bar {
            bar.set_position(step);
            bar.set_message(format!("{time:.4} s"));
        }
    }

    fn stepped(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }

    fn summary(&mut self, lines: &[String]) {
        for l in lines {
            eprintln!("{l}");
        }
    }
}
