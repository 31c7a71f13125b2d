//! Ground motion: the horizontal acceleration that drives the frame, with its velocity and
//! displacement integrated exactly and corrected so the frame does not drift.
//!
//! Every input (sine or accelerogram) becomes a piecewise-linear acceleration on a uniform grid
//! over the shaking window, tapered at both ends by a cosine ramp. Velocity and displacement
//! are the exact integrals of that piecewise-linear function. A baseline correction
//! a_c(t) = c0 + c1 (t - t_start) is then added so that velocity and displacement are both zero
//! at the end of the window: the box ends at rest where it started, never drifts, and outside
//! the window the ground is still. The size of the correction is reported by `check`.

use crate::case::MotionSection;
use crate::error::{Error, Result};
use crate::world::GroundState;
use std::path::Path;

/// Piecewise-linear ground acceleration with exact velocity and displacement.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct GroundMotion {
    /// Start of the shaking, s.
    start: f64,
    /// Grid spacing, s.
    h: f64,
    /// Acceleration at the grid points, m/s^2 (baseline-corrected).
    acceleration: Vec<f64>,
    velocity: Vec<f64>,
    displacement: Vec<f64>,
    /// The baseline correction's largest magnitude, m/s^2.
    pub correction_peak: f64,
    /// Peak |a| of the input before correction, m/s^2.
    pub input_peak: f64,
    /// Short description for reports.
    pub description: String,
    /// Constant added to the displacement, m: where the ground stood when this motion took
    /// over from another ([`Self::continuing_from`]); 0 for a motion from the start.
    offset: f64,
}

impl GroundMotion {
    /// No shaking.
    pub fn still() -> Self {
        Self {
            start: 0.0,
            h: 1.0,
            acceleration: vec![0.0, 0.0],
            velocity: vec![0.0, 0.0],
            displacement: vec![0.0, 0.0],
            correction_peak: 0.0,
            input_peak: 0.0,
            description: "none".into(),
            offset: 0.0,
        }
    }

    /// This motion shifted so that at time `t` its displacement is `displacement` (m): taking
    /// over from another motion mid-run, the frame goes on from where it stands instead of
    /// jumping (a jump of the ground particles is a contact overlap and a drift velocity of
    /// jump / dt in one step). Its velocity is its own: if it differs from the old motion's at
    /// `t`, the frame's velocity steps (bounded, a change of speed, not of place).
    pub fn continuing_from(mut self, t: f64, displacement: f64) -> Self {
        self.offset = 0.0;
        self.offset = displacement - self.state(t).displacement;
        self
    }

    /// A sine of `amplitude` m/s^2 and `frequency` Hz over `duration` s from `start`, tapered.
    pub fn sine(amplitude: f64, frequency: f64, start: f64, duration: f64, taper: f64) -> Self {
        let per_period = 256.0;
        let n = ((duration * frequency * per_period).ceil() as usize).max(16);
        let h = duration / n as f64;
        let a: Vec<f64> = (0..=n).map(|k| amplitude * (std::f64::consts::TAU * frequency * k as f64 * h).sin()).collect();
        let desc = format!("sine {amplitude} m/s^2, {frequency} Hz, {duration} s from {start} s, taper {taper} s");
        Self::from_samples(start, h, a, taper, desc)
    }

    /// From samples on a uniform grid of spacing `h` starting at `start`; tapers and corrects.
    pub fn from_samples(start: f64, h: f64, mut a: Vec<f64>, taper: f64, description: String) -> Self {
        let n = a.len();
        let input_peak = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if taper > 0.0 {
            let span = (n - 1) as f64 * h;
            for (k, v) in a.iter_mut().enumerate() {
                let t = k as f64 * h;
                let edge = t.min(span - t);
                if edge < taper {
                    *v *= 0.5 * (1.0 - (std::f64::consts::PI * edge / taper).cos());
                }
            }
        }
        // Baseline: solve for c0, c1 so that v(T) = d(T) = 0.
        let (v_end, d_end) = {
            let (v, d) = integrate(&a, h);
            (v[n - 1], d[n - 1])
        };
        let t_end = (n - 1) as f64 * h;
        // v(T) += c0 T + c1 T^2/2 ; d(T) += c0 T^2/2 + c1 T^3/6
        let (a11, a12, a21, a22) = (t_end, t_end * t_end / 2.0, t_end * t_end / 2.0, t_end.powi(3) / 6.0);
        let det = a11 * a22 - a12 * a21;
        let c0 = (-v_end * a22 + d_end * a12) / det;
        let c1 = (-d_end * a11 + v_end * a21) / det;
        let mut correction_peak = 0.0f64;
        for (k, v) in a.iter_mut().enumerate() {
            let c = c0 + c1 * k as f64 * h;
            correction_peak = correction_peak.max(c.abs());
            *v += c;
        }
        let (velocity, displacement) = integrate(&a, h);
        Self { start, h, acceleration: a, velocity, displacement, correction_peak, input_peak, description, offset: 0.0 }
    }

    /// A recorded motion given as samples: `time` (s, strictly increasing) and `acceleration`
    /// (m/s^2), resampled at its finest spacing, played from `start` (s) with a cosine taper of
    /// `taper` s at both ends and the baseline corrected, as a case's record is.
    pub fn from_record(time: &[f64], acceleration: &[f64], start: f64, taper: f64) -> Result<Self> {
        let bad = |m: String| Error::InvalidArgument(m);
        if time.len() != acceleration.len() || time.len() < 2 {
            return Err(bad(format!("a record needs at least two samples and as many times as accelerations, got {} and {}", time.len(), acceleration.len())));
        }
        if let Some(k) = (0..time.len()).find(|&k| !(time[k].is_finite() && acceleration[k].is_finite())) {
            return Err(bad(format!("sample {k} of the record is not finite")));
        }
        let (t0, t1) = (time[0], time[time.len() - 1]);
        if !(start.is_finite() && taper >= 0.0 && 2.0 * taper <= t1 - t0) {
            return Err(bad(format!("need a finite start (s) and 0 <= taper <= half the record's {} s, got start {start}, taper {taper}", t1 - t0)));
        }
        let (h, samples) = resample(time, acceleration, 1.0, t0, t1)
            .ok_or_else(|| bad("the record's times must increase strictly, and its finest spacing give at most 1e7 samples".into()))?;
        let peak = samples.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        Ok(Self::from_samples(start, h, samples, taper, format!("record of {} samples, {} s, peak {peak:.4} m/s^2, from {start} s", time.len(), t1 - t0)))
    }

    /// Builds the motion a case section describes; relative paths resolve against `base_dir`.
    pub fn from_case(m: &MotionSection, base_dir: &Path, case_name: &str) -> Result<Self> {
        match m {
            MotionSection::None {} => Ok(Self::still()),
            MotionSection::Sine(s) => Ok(Self::sine(s.amplitude, s.frequency, s.start, s.duration, s.taper)),
            MotionSection::Record(m) => {
                let file = m.file.as_str();
                let path = base_dir.join(file);
                let (t, a) = read_csv_columns(&path, &m.time_column, &m.acceleration_column).map_err(|e| match e {
                    Error::Input { path, message } => Error::case(case_name, "motion.file", format!("{path}: {message}")),
                    e => e,
                })?;
                let unit = m.acceleration_unit.to_si();
                let rec_end = m.record_duration.map(|d| m.record_start + d).unwrap_or(t[t.len() - 1]);
                if rec_end > t[t.len() - 1] + 1e-9 || m.record_start >= rec_end {
                    return Err(Error::case(
                        case_name,
                        "motion.record_duration",
                        format!("window [{}, {rec_end}] s is outside the record [{}, {}] s", m.record_start, t[0], t[t.len() - 1]),
                    ));
                }
                let (h_rec, mut samples) = resample(&t, &a, unit, m.record_start, rec_end).ok_or_else(|| {
                    Error::case(
                        case_name,
                        "motion.file",
                        "time column must increase strictly, and its finest spacing give at most 1e7 samples over the window".to_string(),
                    )
                })?;
                let peak = samples.iter().fold(0.0f64, |s, v| s.max(v.abs()));
                if let Some(p) = m.peak {
                    if peak == 0.0 {
                        return Err(Error::case(case_name, "motion.peak", "the record window is all zero; cannot scale".to_string()));
                    }
                    samples.iter_mut().for_each(|v| *v *= p / peak);
                }
                let h = h_rec / m.time_compression;
                let desc = format!(
                    "record {file}: {} s from {} s of record, compressed x{}, peak {:.4} m/s^2",
                    rec_end - m.record_start,
                    m.record_start,
                    m.time_compression,
                    m.peak.unwrap_or(peak)
                );
                Ok(Self::from_samples(m.start, h, samples, m.taper, desc))
            }
        }
    }

    /// Ground state at time `t`, s.
    pub fn state(&self, t: f64) -> GroundState {
        let tau_total = t - self.start;
        let last = self.acceleration.len() - 1;
        if tau_total <= 0.0 {
            return GroundState { displacement: self.offset, ..GroundState::default() };
        }
        let k = (tau_total / self.h).floor() as usize;
        if k >= last {
            return GroundState { displacement: self.offset + self.displacement[last], velocity: self.velocity[last], acceleration: 0.0 };
        }
        let tau = tau_total - k as f64 * self.h;
        let a0 = self.acceleration[k];
        let da = (self.acceleration[k + 1] - a0) / self.h;
        GroundState {
            acceleration: a0 + da * tau,
            velocity: self.velocity[k] + a0 * tau + 0.5 * da * tau * tau,
            displacement: self.offset + self.displacement[k] + self.velocity[k] * tau + 0.5 * a0 * tau * tau + da * tau.powi(3) / 6.0,
        }
    }

    /// End of the shaking window, s.
    pub fn end(&self) -> f64 {
        self.start + (self.acceleration.len() - 1) as f64 * self.h
    }

    /// The motion's mean frequency, Hz: from its acceleration's sign changes (zeros skipped,
    /// each crossing's time interpolated on the grid), half their number less one over the
    /// time from the first to the last (a sine's own frequency whatever its ends; a record's
    /// mean frequency); none with fewer than two crossings.
    pub fn zero_crossing_frequency(&self) -> Option<f64> {
        let mut last: Option<(usize, f64)> = None;
        let (mut first_time, mut last_time, mut crossings) = (0.0, 0.0, 0usize);
        for (k, &a) in self.acceleration.iter().enumerate().filter(|(_, a)| **a != 0.0) {
            if let Some((kl, al)) = last {
                if (a < 0.0) != (al < 0.0) {
                    let t = self.h * (kl as f64 + (k - kl) as f64 * al / (al - a));
                    if crossings == 0 {
                        first_time = t;
                    }
                    last_time = t;
                    crossings += 1;
                }
            }
            last = Some((k, a));
        }
        (crossings >= 2 && last_time > first_time).then(|| 0.5 * (crossings - 1) as f64 / (last_time - first_time))
    }

    /// Largest |displacement| of the ground, m.
    pub fn peak_displacement(&self) -> f64 {
        // The grid values bound it closely enough for a report.
        self.displacement.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    }
}

/// Exact velocity and displacement of a piecewise-linear acceleration starting at rest.
fn integrate(a: &[f64], h: f64) -> (Vec<f64>, Vec<f64>) {
    let mut v = vec![0.0; a.len()];
    let mut d = vec![0.0; a.len()];
    for k in 1..a.len() {
        v[k] = v[k - 1] + 0.5 * (a[k - 1] + a[k]) * h;
        d[k] = d[k - 1] + v[k - 1] * h + h * h * (a[k - 1] / 3.0 + a[k] / 6.0);
    }
    (v, d)
}

fn interpolate(t: &[f64], a: &[f64], x: f64) -> f64 {
    let k = t.partition_point(|v| *v <= x);
    if k == 0 {
        return a[0];
    }
    if k >= t.len() {
        return a[t.len() - 1];
    }
    let w = (x - t[k - 1]) / (t[k] - t[k - 1]);
    a[k - 1] + w * (a[k] - a[k - 1])
}

/// The window [t0, t1] of samples (t, a) resampled onto a uniform grid at their finest spacing
/// and multiplied by `unit`: (spacing, samples); None when t does not increase strictly or the
/// grid would exceed ten million samples.
fn resample(t: &[f64], a: &[f64], unit: f64, t0: f64, t1: f64) -> Option<(f64, Vec<f64>)> {
    let h = t.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min);
    if !(h > 0.0) {
        return None;
    }
    // at most ten million samples (a record with two nearly equal times would ask for more)
    let n = ((t1 - t0) / h).round();
    if !(n <= 1.0e7) {
        return None;
    }
    let n = (n as usize).max(1);
    let h = (t1 - t0) / n as f64;
    Some((h, (0..=n).map(|k| unit * interpolate(t, a, t0 + k as f64 * h)).collect()))
}

/// Reads two named columns of a CSV file (lines starting with '#' are comments; the first other
/// line is the header).
pub fn read_csv_columns(path: &Path, time_col: &str, value_col: &str) -> Result<(Vec<f64>, Vec<f64>)> {
    let io = |message: String| Error::Input { path: path.display().to_string(), message };
    let text = std::fs::read_to_string(path).map_err(|e| io(format!("cannot read: {e}")))?;
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (_, header) = lines.next().ok_or_else(|| io("no header line".into()))?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |name: &str| names.iter().position(|n| *n == name).ok_or_else(|| io(format!("no column `{name}`; columns are {names:?}")));
    let (ct, cv) = (col(time_col)?, col(value_col)?);
    let (mut t, mut v) = (Vec::new(), Vec::new());
    for (lineno, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let get = |c: usize| -> Result<f64> {
            fields
                .get(c)
                .and_then(|s| s.parse::<f64>().ok())
                .filter(|x| x.is_finite())
                .ok_or_else(|| io(format!("line {}: column {} is not a number", lineno + 1, names[c])))
        };
        t.push(get(ct)?);
        v.push(get(cv)?);
    }
    if t.len() < 2 {
        return Err(io("needs at least two samples".into()));
    }
    Ok((t, v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sine_ends_at_rest_where_it_started() {
        let m = GroundMotion::sine(18.0, 50.0, 0.0, 0.2, 0.01);
        let end = m.state(0.2 + 1e-9);
        assert!(end.velocity.abs() < 1e-12 && end.displacement.abs() < 1e-14, "{end:?}");
        // bounded: a 50 Hz sine of 18 m/s^2 moves about A/w^2 = 0.18 mm; no drift beyond a few times that
        assert!(m.peak_displacement() < 3.0 * 18.0 / (std::f64::consts::TAU * 50.0).powi(2));
        // the correction is small against the input
        assert!(m.correction_peak < 0.05 * 18.0, "{}", m.correction_peak);
    }

    #[test]
    fn state_is_exact_integral_of_acceleration() {
        let m = GroundMotion::sine(10.0, 7.0, 0.05, 0.3, 0.02);
        // finite differences of displacement and velocity match velocity and acceleration
        for &t in &[0.06, 0.1, 0.2111, 0.33] {
            let h = 1e-6;
            let (a, b) = (m.state(t - h), m.state(t + h));
            let s = m.state(t);
            assert!(((b.displacement - a.displacement) / (2.0 * h) - s.velocity).abs() < 1e-7);
            assert!(((b.velocity - a.velocity) / (2.0 * h) - s.acceleration).abs() < 1e-4);
        }
        assert_eq!(m.state(0.0), GroundState::default());
    }
}
