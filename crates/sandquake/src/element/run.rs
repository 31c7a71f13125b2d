//! An element case from its file to its series: the sample made, the test run, the events of
//! liquefaction found.

use super::sample::{prepare, Compression, GasSpec, Prepared};
use super::{CellSample, CellSnapshot, CellSpec, ElementTest};
use crate::case::element::{ElementCase, TestSection, Undrained};
use crate::cell::{CellControl, Drive};
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// A cyclic test stops once the single-amplitude shear strain is this many times `stop_strain`:
/// a liquefied sample flows, and the shear stress may never come back to the amplitude to
/// reverse it.
pub const FLOWING: f64 = 4.0;

/// What an element run found.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ElementOutcome {
    /// The vertical effective stress at the start of the test, N/m (syy of the sample).
    pub sigma_v0: f64,
    /// The void ratio at the start of the test.
    pub void_ratio: f64,
    /// Cyclic simple shear: the cycles to r_u >= stop_ru, and to a single-amplitude shear
    /// strain >= stop_strain (none if not reached).
    pub cycles_to_ru: Option<f64>,
    pub cycles_to_strain: Option<f64>,
    /// The cycles run.
    pub cycles: f64,
    /// The largest inertial number of the test.
    pub max_inertial_number: f64,
    /// Why the test stopped.
    pub stopped: String,
    /// Steps of the preparation and the test.
    pub steps: u64,
    /// Cyclic simple shear: the fewest steps a half cycle took (u64::MAX: none completed).
    pub fewest_steps_per_half_cycle: u64,
    /// Drained biaxial compression: what its series shows.
    pub biaxial: Option<BiaxialOutcome>,
}

/// What a drained biaxial compression shows (2D: sin phi = (s1 - s3) / (s1 + s3), the
/// volumetric strain eps_v = eps_1 + eps_3, compression positive).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub struct BiaxialOutcome {
    /// The lateral stress held, N/m (the sample's sxx at the start).
    pub lateral_stress: f64,
    /// The lateral stress's error over the test as a fraction of it, over every step: its
    /// mean (the bias) and its mean magnitude.
    pub lateral_error_mean: f64,
    pub lateral_error_mean_abs: f64,
    /// The largest mobilised friction angle, degrees (of its running mean over an axial strain
    /// of `DILATANCY_SPAN`), and the axial strain where it was.
    pub peak_friction_angle: f64,
    pub peak_strain: f64,
    /// Over the last `critical_window` of the strain: the mean mobilised friction angle
    /// (degrees), void ratio, mean stress (N/m), and the volumetric strain's slope against the
    /// axial strain (zero at a critical state: it says how near the test came to one).
    pub critical_friction_angle: f64,
    pub critical_void_ratio: f64,
    pub critical_mean_stress: f64,
    pub critical_dilatancy: f64,
    /// The largest dilatancy angle, degrees: sin psi = -D / (2 - D) with D = d eps_v / d eps_1,
    /// the slope between series samples an axial strain of `DILATANCY_SPAN` apart.
    pub max_dilatancy_angle: f64,
}

/// The axial strain over which the dilatancy's slope is taken and the friction angle's peak
/// averaged (a shorter span sees the sample's stick-slip, not its dilatancy or its peak).
pub const DILATANCY_SPAN: f64 = 0.01;

/// The mobilised friction angle (degrees) of a biaxial sample's (sxx, syy): sin phi =
/// (s1 - s3) / (s1 + s3) with s1 the axial syy and s3 the lateral sxx.
pub fn friction_angle(stress: [f64; 3]) -> f64 {
    let (s3, s1) = (stress[0], stress[1]);
    if s1 + s3 > 0.0 {
        ((s1 - s3) / (s1 + s3)).clamp(-1.0, 1.0).asin().to_degrees()
    } else {
        f64::NAN
    }
}

/// What the series `samples` of a biaxial test that began at the strain `start` show, with
/// the critical state over the last `window` of `max_strain`.
pub fn biaxial_outcome(samples: &[CellSample], start: [f64; 3], window: f64, max_strain: f64) -> BiaxialOutcome {
    let axial = |s: &CellSample| s.strain[1] - start[1];
    let volumetric = |s: &CellSample| s.strain[0] + s.strain[1] - start[0] - start[1];
    let mut o = BiaxialOutcome { peak_friction_angle: f64::NAN, max_dilatancy_angle: f64::NAN, ..Default::default() };
    // the peak of the angle's running mean over DILATANCY_SPAN of axial strain: the peak of
    // the samples themselves is the largest of the stick-slip's fluctuations
    let phi: Vec<f64> = samples.iter().map(|s| friction_angle(s.stress)).collect();
    let (mut first, mut last, mut sum) = (0, 0, 0.0);
    for s in samples {
        while last < samples.len() && axial(&samples[last]) <= axial(s) + 0.5 * DILATANCY_SPAN {
            sum += phi[last];
            last += 1;
        }
        while axial(&samples[first]) < axial(s) - 0.5 * DILATANCY_SPAN {
            sum -= phi[first];
            first += 1;
        }
        let mean = sum / (last - first) as f64;
        if !(mean <= o.peak_friction_angle) {
            o.peak_friction_angle = mean;
            o.peak_strain = axial(s);
        }
    }
    // the slope of eps_v against eps_1 between samples DILATANCY_SPAN apart
    let mut j = 0;
    for (i, s) in samples.iter().enumerate() {
        while j + 1 < i && axial(s) - axial(&samples[j + 1]) >= DILATANCY_SPAN {
            j += 1;
        }
        let d1 = axial(s) - axial(&samples[j]);
        if d1 >= DILATANCY_SPAN {
            let dilatancy = (volumetric(s) - volumetric(&samples[j])) / d1;
            let psi = (-dilatancy / (2.0 - dilatancy)).clamp(-1.0, 1.0).asin().to_degrees();
            if !(psi <= o.max_dilatancy_angle) {
                o.max_dilatancy_angle = psi;
            }
        }
    }
    let from = (1.0 - window) * max_strain;
    let last: Vec<&CellSample> = samples.iter().filter(|s| axial(s) >= from).collect();
    let n = last.len() as f64;
    if last.len() >= 2 {
        o.critical_friction_angle = last.iter().map(|s| friction_angle(s.stress)).sum::<f64>() / n;
        o.critical_void_ratio = last.iter().map(|s| s.void_ratio).sum::<f64>() / n;
        o.critical_mean_stress = last.iter().map(|s| 0.5 * (s.stress[0] + s.stress[1])).sum::<f64>() / n;
        // the least-squares slope of eps_v against eps_1
        let mx = last.iter().map(|s| axial(s)).sum::<f64>() / n;
        let my = last.iter().map(|s| volumetric(s)).sum::<f64>() / n;
        let sxy: f64 = last.iter().map(|s| (axial(s) - mx) * (volumetric(s) - my)).sum();
        let sxx: f64 = last.iter().map(|s| (axial(s) - mx).powi(2)).sum();
        o.critical_dilatancy = sxy / sxx;
    } else {
        o.critical_friction_angle = f64::NAN;
        o.critical_void_ratio = f64::NAN;
        o.critical_mean_stress = f64::NAN;
        o.critical_dilatancy = f64::NAN;
    }
    o
}

/// A finished element run.
pub struct ElementRun {
    pub prepared: Prepared,
    pub samples: Vec<CellSample>,
    pub snapshots: Vec<CellSnapshot>,
    pub outcome: ElementOutcome,
    pub test: ElementTest,
}

/// The cycles of a stress-amplitude test so far: the first reversal comes at a quarter cycle,
/// each next one half a cycle later; within a half cycle, the share of the way from one
/// amplitude to the other the shear stress has come.
pub fn cycles(control: &CellControl, tau: f64, amplitude: f64) -> f64 {
    let r = control.reversals[2];
    if r == 0 {
        0.25 * (tau / amplitude).clamp(0.0, 1.0)
    } else {
        let progress = ((control.direction[2] * tau + amplitude) / (2.0 * amplitude)).clamp(0.0, 1.0);
        0.25 + 0.5 * (r - 1) as f64 + 0.5 * progress
    }
}

/// The sample of the case: its gas compressed to p0 with the preparation friction, then in
/// equilibrium under the test's law, on `threads` threads.
/// `stop`, when given, interrupts it.
pub fn prepare_case(case: &ElementCase, threads: usize, stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>) -> Result<(ElementTest, Prepared)> {
    let f = &case.file;
    let g = &f.sample;
    let gas = gas_of(case);
    let spec = CellSpec {
        contact: f.contact.clone(),
        integrator: f.simulation.integrator,
        step: case.step.clone(),
        skin: f.broad_phase.skin,
        max_overlap: f.guard.max_overlap,
        max_step_displacement: f.guard.max_step_displacement,
    };
    prepare(&gas, f.material.density, case.mass, &spec, g.preparation_friction, &compression(case), threads, stop)
}

/// The random gas a case's sample starts from.
pub fn gas_of(case: &ElementCase) -> GasSpec {
    let g = &case.file.sample;
    GasSpec {
        grains: g.grains,
        radius_median: g.radius_median,
        radius_log_sd: g.radius_log_sd,
        radius_min: g.radius_min,
        radius_max: g.radius_max,
        solid_fraction: g.gas_solid_fraction,
        seed: g.seed,
    }
}

fn compression(case: &ElementCase) -> Compression {
    let g = &case.file.sample;
    Compression {
        stress: g.stress,
        servo_time: g.servo_time,
        max_rate: g.max_rate,
        tolerance: g.tolerance,
        unbalanced_force: g.unbalanced_force,
        max_time: g.max_time,
    }
}

/// What of a case makes its sample (every section but `[test]` and `[output]`), as TOML text:
/// two cases with the same text make the same sample, bit for bit.
pub fn sample_key_text(case: &ElementCase) -> String {
    let f = &case.file;
    #[derive(serde::Serialize)]
    struct Key<'a> {
        simulation: &'a crate::case::element::ElementSimulation,
        material: &'a crate::case::element::GrainMaterial,
        contact: &'a crate::case::ContactSection,
        sample: &'a crate::case::element::SampleSection,
        broad_phase: &'a crate::case::BroadPhaseSection,
        guard: &'a crate::case::GuardSection,
    }
    let key = Key { simulation: &f.simulation, material: &f.material, contact: &f.contact, sample: &f.sample, broad_phase: &f.broad_phase, guard: &f.guard };
    toml::to_string(&key).unwrap_or_default()
}

/// Runs the case on `threads` threads, calling `progress` with each series sample.
pub fn run_case(case: &ElementCase, threads: usize, progress: &mut dyn FnMut(&CellSample)) -> Result<ElementRun> {
    let (test, prepared) = prepare_case(case, threads, None)?;
    run_test(case, test, prepared, progress)
}

/// A test under way: what it has found so far, and what a resumed run needs to go on (the
/// rest is the [`ElementTest`]'s own checkpoint).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TestProgress {
    pub outcome: ElementOutcome,
    /// The series so far, the test's start first.
    pub samples: Vec<CellSample>,
    /// The snapshots so far (with `output.snapshot_interval`), the test's start first.
    pub snapshots: Vec<CellSnapshot>,
    /// Biaxial: the lateral stress's relative error summed over the steps so far, its
    /// magnitude summed, and the steps.
    error_sum: f64,
    error_abs: f64,
    error_steps: u64,
    /// Whether the test has ended.
    pub done: bool,
}

impl TestProgress {
    fn start(&self) -> &CellSample {
        &self.samples[0]
    }
}

/// What an interrupted element run's `/checkpoint/element` holds (CBOR, sealed): the sample's
/// preparation, the test's progress, the test's own checkpoint, and the steps and wall time
/// of the run so far.
#[derive(Serialize, Deserialize)]
pub struct RunCheckpoint {
    pub prepared: Prepared,
    pub progress: TestProgress,
    pub test: Vec<u8>,
    pub steps_run: u64,
    pub wall_time_s: f64,
}

/// Sets the case's loading on the sample `test` and records its start (refused when a pore
/// network cannot be sealed in it or its water needs a smaller fixed step).
pub fn begin_test(case: &ElementCase, test: &mut ElementTest) -> Result<TestProgress> {
    let start = test.sample();
    let outcome = ElementOutcome {
        sigma_v0: start.stress[1],
        void_ratio: start.void_ratio,
        cycles_to_ru: None,
        cycles_to_strain: None,
        cycles: 0.0,
        max_inertial_number: 0.0,
        stopped: String::new(),
        steps: test.world().step,
        fewest_steps_per_half_cycle: u64::MAX,
        biaxial: None,
    };
    let mut done = false;
    match case.file.test {
        TestSection::Isotropic {} => done = true,
        TestSection::CyclicSimpleShear { csr, shear_rate, half_period, undrained, .. } => {
            let amplitude = csr * start.stress[1];
            let cycles = Drive::Cycles { amplitude, rate: shear_rate, half_period };
            match undrained {
                Undrained::ConstantVolume {} => test.set_control(CellControl::new([Drive::Held, Drive::Held, cycles])),
                Undrained::Sealed { bulk_modulus, thickness, servo_time, integral_time, max_rate }
                | Undrained::Network { bulk_modulus, thickness, servo_time, integral_time, max_rate, .. } => {
                    match undrained.network() {
                        Some(network) => test.seal_network(network)?,
                        None => test.seal_water(Some(bulk_modulus * thickness)),
                    }
                    let vertical = Drive::Stress { target: start.stress[1], time: servo_time, integral_time, max_rate };
                    test.set_control(CellControl::new([Drive::Held, vertical, cycles]));
                }
            }
        }
        TestSection::Biaxial { axial_rate, servo_time, integral_time, max_lateral_rate, .. } => {
            let servo = Drive::Stress { target: start.stress[0], time: servo_time, integral_time, max_rate: max_lateral_rate };
            test.set_control(CellControl::new([servo, Drive::Rate(axial_rate), Drive::Held]));
        }
    }
    let snapshots = if case.file.output.snapshot_interval.is_some() { vec![test.snapshot()] } else { Vec::new() };
    let mut progress = TestProgress { outcome, samples: vec![start], snapshots, error_sum: 0.0, error_abs: 0.0, error_steps: 0, done };
    if done {
        progress.outcome.stopped = "the sample is the test".into();
    }
    Ok(progress)
}

/// Goes on with the test begun by [`begin_test`] (or restored with its progress) to its end,
/// a series interval at a time, calling `observe` with each series sample. Interrupted (the
/// test's stop flag), it returns [`crate::Error::Interrupted`] between two intervals, with
/// `progress` and `test` at the same step: a checkpoint of both goes on bit for bit.
pub fn continue_test(case: &ElementCase, test: &mut ElementTest, progress: &mut TestProgress, observe: &mut dyn FnMut(&CellSample)) -> Result<()> {
    let f = &case.file;
    let every = ((f.output.series_interval / test.dt()).round() as u64).max(1);
    let snapshot_every = f.output.snapshot_interval.map(|t| ((t / f.output.series_interval).round() as usize).max(1));
    let start = *progress.start();
    let push = |progress: &mut TestProgress, test: &ElementTest, observe: &mut dyn FnMut(&CellSample)| {
        let sample = test.sample();
        progress.samples.push(sample);
        if snapshot_every.is_some_and(|k| (progress.samples.len() - 1).is_multiple_of(k)) {
            progress.snapshots.push(test.snapshot());
        }
        observe(&sample);
    };
    while !progress.done {
        match f.test {
            TestSection::Isotropic {} => progress.done = true,
            TestSection::CyclicSimpleShear { csr, max_cycles, stop_ru, stop_strain, .. } => {
                let (sigma_v0, gamma0) = (start.stress[1], start.strain[2]);
                let amplitude = csr * sigma_v0;
                let outcome = &mut progress.outcome;
                let mut done = None;
                let mut n = 0.0;
                // each step checked for the criteria
                test.step_until(every, |t| {
                    let s = t.stress().components();
                    n = cycles(t.control(), s[2], amplitude);
                    let ru = 1.0 - s[1] / sigma_v0;
                    let gamma = (t.strain()[2] - gamma0).abs();
                    outcome.max_inertial_number = outcome.max_inertial_number.max(t.inertial_number());
                    if outcome.cycles_to_ru.is_none() && ru >= stop_ru {
                        outcome.cycles_to_ru = Some(n);
                    }
                    if outcome.cycles_to_strain.is_none() && gamma >= stop_strain {
                        outcome.cycles_to_strain = Some(n);
                    }
                    done = if outcome.cycles_to_ru.is_some() && outcome.cycles_to_strain.is_some() {
                        Some(format!("r_u reached {stop_ru} and the shear strain {stop_strain}"))
                    } else if gamma >= FLOWING * stop_strain {
                        // a sample that flows may never bring the shear stress back to the amplitude
                        Some(format!("the shear strain reached {} x {stop_strain}: the sample flows", FLOWING))
                    } else if n >= max_cycles {
                        Some(format!("{max_cycles} cycles"))
                    } else {
                        None
                    };
                    done.is_some()
                })?;
                outcome.cycles = n;
                if let Some(why) = done {
                    outcome.fewest_steps_per_half_cycle = test.control().fewest_steps[2];
                    outcome.stopped = why;
                    progress.done = true;
                }
            }
            TestSection::Biaxial { max_strain, .. } => {
                let (lateral, strain0) = (start.stress[0], start.strain);
                let p = &mut *progress;
                (_, p.done) = test.step_until(every, |t| {
                    let e = t.stress().components()[0] / lateral - 1.0;
                    p.error_sum += e;
                    p.error_abs += e.abs();
                    p.error_steps += 1;
                    p.outcome.max_inertial_number = p.outcome.max_inertial_number.max(t.inertial_number());
                    t.strain()[1] - strain0[1] >= max_strain
                })?;
            }
        }
        push(progress, test, observe);
    }
    if let TestSection::Biaxial { max_strain, critical_window, .. } = f.test {
        // what the whole series shows, the last sample in it
        let mut b = biaxial_outcome(&progress.samples, start.strain, critical_window, max_strain);
        b.lateral_stress = start.stress[0];
        b.lateral_error_mean = progress.error_sum / progress.error_steps.max(1) as f64;
        b.lateral_error_mean_abs = progress.error_abs / progress.error_steps.max(1) as f64;
        progress.outcome.biaxial = Some(b);
        progress.outcome.stopped = format!("the axial strain reached {max_strain}");
    }
    progress.outcome.steps = test.world().step;
    Ok(())
}

/// Runs the case's test on its sample `test` (made by [`prepare_case`], or restored from a
/// checkpoint of one), calling `observe` with each series sample.
pub fn run_test(case: &ElementCase, mut test: ElementTest, prepared: Prepared, observe: &mut dyn FnMut(&CellSample)) -> Result<ElementRun> {
    let mut progress = begin_test(case, &mut test)?;
    observe(&progress.samples[0]);
    continue_test(case, &mut test, &mut progress, observe)?;
    Ok(ElementRun { prepared, samples: progress.samples, snapshots: progress.snapshots, outcome: progress.outcome, test })
}
