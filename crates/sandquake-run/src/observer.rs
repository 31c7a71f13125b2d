//! What a run tells the one who started it, as it goes: the preparation's steps, warnings, the
//! progress of the stepping and the end-of-run summary. The libraries only report; how it is
//! shown is the caller's: the CLI draws a progress bar and prints to stderr, Python turns
//! warnings into `warnings.warn` and shows nothing else.

/// Receives what a run reports. Every method has a default that ignores it.
pub trait Observer {
    /// A step of the preparation ("packing NAME (PATH)", "settled and cached", the relaxation
    /// before t = 0, the unbalanced force at t = 0), one line.
    fn note(&mut self, _line: &str) {}
    /// Something the user should act on or know (a time step above an advisory limit, a
    /// checkpoint passed over, a failed error estimate), one line that says what to do.
    fn warning(&mut self, _line: &str) {}
    /// The packing is settling: simulated time, s, and the grains' rms speed, m/s (called about
    /// once per simulated millisecond).
    fn settling(&mut self, _time: f64, _rms_speed: f64) {}
    /// The stepping starts at step `from` and ends at step `total`.
    fn stepping(&mut self, _from: u64, _total: u64) {}
    /// The run has reached step `step`, simulated time `time`, s (called at every output
    /// interval).
    fn progress(&mut self, _step: u64, _time: f64) {}
    /// The stepping is over (the output is complete).
    fn stepped(&mut self) {}
    /// The end-of-run summary: status, speed, energy and water balance, error estimate, stage
    /// timings, a line each.
    fn summary(&mut self, _lines: &[String]) {}
}

/// Shows nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct Silent;

impl Observer for Silent {}

/// Keeps the warnings for the caller to show (Python's `warnings.warn`), shows nothing else.
/// Its clones share one list, so a thread that waits for a run on another can take them as
/// they come ([`Self::take`]).
#[derive(Debug, Default, Clone)]
pub struct Warnings(std::sync::Arc<std::sync::Mutex<Vec<String>>>);

impl Warnings {
    /// The warnings kept since the last take, in order.
    pub fn take(&self) -> Vec<String> {
        self.0.lock().map(|mut w| std::mem::take(&mut *w)).unwrap_or_default()
    }
}

impl Observer for Warnings {
    fn warning(&mut self, line: &str) {
        if let Ok(mut w) = self.0.lock() {
            w.push(line.to_string());
        }
    }
}
