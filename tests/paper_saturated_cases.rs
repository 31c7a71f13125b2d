//! The paper's saturated cases (Table 1: 1, 3, 4, 6), full 0.2 s runs of the shipped case files
//! through the CLI's `run`, against what the paper reports (MODEL.md's table and issue 3).
//!
//! One of the paper's findings, case 3's near-zero pressure, is not reproduced (see
//! docs/model-notes.md, "Saturated cases"); its check is kept here, marked `#[ignore]` with the
//! reason, and runs with `cargo test --release -p sandquake-tests --test paper_saturated_cases -- --ignored`.

use std::f64::consts::PI;
use std::path::Path;
use std::sync::OnceLock;

struct Run {
    time: Vec<f64>,
    porosity: Vec<f64>,
    /// (T, 6) block excess pressures, N/m (empty for a dry case).
    blocks: Vec<[f64; 6]>,
}

impl Run {
    fn porosity_change(&self) -> f64 {
        let tail = &self.porosity[self.porosity.len() - self.porosity.len() / 20..];
        tail.iter().sum::<f64>() / tail.len() as f64 - self.porosity[0]
    }
    /// Mean over the last quarter of the run of the mean of the given blocks (0-based).
    fn last_quarter(&self, blocks: &[usize]) -> f64 {
        let t_end = self.time[self.time.len() - 1];
        self.window_mean(blocks, |t| t >= 0.75 * t_end)
    }
    /// Mean over the first quarter of the run of the mean of the given blocks (0-based).
    fn first_quarter(&self, blocks: &[usize]) -> f64 {
        let t_end = self.time[self.time.len() - 1];
        self.window_mean(blocks, |t| t <= 0.25 * t_end)
    }
    fn window_mean(&self, blocks: &[usize], within: impl Fn(f64) -> bool) -> f64 {
        let rows: Vec<&[f64; 6]> = self.time.iter().zip(&self.blocks).filter(|(t, _)| within(**t)).map(|(_, b)| b).collect();
        rows.iter().map(|b| blocks.iter().map(|&k| b[k]).sum::<f64>() / blocks.len() as f64).sum::<f64>() / rows.len() as f64
    }
    fn lower(&self) -> Vec<f64> {
        self.blocks.iter().map(|b| (b[0] + b[1] + b[2] + b[3]) / 4.0).collect()
    }
    fn largest_magnitude(&self) -> f64 {
        self.blocks.iter().flat_map(|b| b.iter()).fold(0.0f64, |m, u| m.max(u.abs()))
    }
}

fn run_case(name: &str) -> Run {
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../cases/paper/{name}.toml"));
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    let out = dir.join(format!("{name}.h5"));
    let opts = sandquake_run::RunOptions { output: Some(out.clone()), threads: 1, ..Default::default() };
    sandquake_run::run(&case, &opts, Default::default(), &mut sandquake_run::Silent).unwrap();
    let f = hdf5::File::open(&out).unwrap();
    let time: Vec<f64> = f.dataset("series/time").unwrap().read_raw().unwrap();
    let porosity: Vec<f64> = f.dataset("series/porosity").unwrap().read_raw().unwrap();
    let blocks = match f.dataset("series/block_excess_pore_pressure") {
        Ok(d) => {
            let flat: Vec<f64> = d.read_raw().unwrap();
            flat.chunks(6).map(|c| [c[0], c[1], c[2], c[3], c[4], c[5]]).collect()
        }
        Err(_) => Vec::new(),
    };
    Run { time, porosity, blocks }
}

/// Each case runs once per test binary, shared by the tests below.
fn case(name: &'static str) -> &'static Run {
    static RUNS: OnceLock<std::sync::Mutex<std::collections::HashMap<&'static str, &'static Run>>> = OnceLock::new();
    let runs = RUNS.get_or_init(Default::default);
    let mut map = runs.lock().unwrap();
    map.entry(name).or_insert_with(|| Box::leak(Box::new(run_case(name))))
}

/// Amplitude of the 50 Hz component of a series, over the whole run.
fn amplitude_at(time: &[f64], x: &[f64], hz: f64) -> f64 {
    let dt = time[1] - time[0];
    let (mut re, mut im) = (0.0, 0.0);
    for (t, v) in time.iter().zip(x) {
        re += v * (2.0 * PI * hz * t).cos() * dt;
        im += v * (2.0 * PI * hz * t).sin() * dt;
    }
    2.0 * (re * re + im * im).sqrt() / time[time.len() - 1]
}

/// Running mean over one input period (0.02 s).
fn running_mean(time: &[f64], x: &[f64]) -> Vec<f64> {
    let w = (0.02 / (time[1] - time[0])).round() as usize;
    x.windows(w).map(|s| s.iter().sum::<f64>() / w as f64).collect()
}

#[test]
fn case1_pressure_oscillates_at_the_input_frequency_and_its_running_mean_rises() {
    let c1 = case("case1");
    let lower = c1.lower();
    let a50 = amplitude_at(&c1.time, &lower, 50.0);
    let a37 = amplitude_at(&c1.time, &lower, 37.0); // a frequency the input does not have
    eprintln!("case 1 blocks 1-4: 50 Hz amplitude {a50:.4} N/m, 37 Hz {a37:.4} N/m");
    assert!(a50 > 0.05 && a50 > 3.0 * a37, "dynamic part at the input frequency: {a50} vs {a37}");
    let rm = running_mean(&c1.time, &lower);
    let q = rm.len() / 4;
    let (first, last) = (rm[..q].iter().sum::<f64>() / q as f64, rm[rm.len() - q..].iter().sum::<f64>() / q as f64);
    eprintln!("case 1 blocks 1-4 running mean: first quarter {first:.4}, last quarter {last:.4} N/m");
    assert!(last > first, "running mean rises through the run: {first} -> {last}");
}

#[test]
fn case1_porosity_falls_less_than_dry_case2() {
    let (c1, c2) = (case("case1"), case("case2"));
    eprintln!("porosity change: case 1 {:+.5}, case 2 {:+.5}", c1.porosity_change(), c2.porosity_change());
    assert!(c2.porosity_change() < 0.0);
    assert!(c1.porosity_change() > c2.porosity_change() + 1e-3);
}

#[test]
fn case1_pressure_accumulates_in_blocks_1_to_4() {
    let c1 = case("case1");
    let (low, top) = (c1.last_quarter(&[0, 1, 2, 3]), c1.last_quarter(&[4, 5]));
    eprintln!("case 1 last quarter: blocks 1-4 {low:.4}, blocks 5-6 {top:.4} N/m");
    assert!(low > 0.0 && low >= 3.0 * top.max(0.0));
}

/// Fig. 15: the drained assembly's porosity change is intermediate between the undrained (case 1)
/// and the dry (case 2) ones.
#[test]
fn case3_porosity_falls_between_undrained_case1_and_dry_case2() {
    let (c1, c2, c3) = (case("case1"), case("case2"), case("case3"));
    let (d1, d2, d3) = (c1.porosity_change(), c2.porosity_change(), c3.porosity_change());
    eprintln!("porosity change: case 1 {d1:+.5}, case 3 {d3:+.5}, case 2 {d2:+.5}");
    // strictly inside, by at least a fifth of the gap at each end
    let gap = d1 - d2;
    assert!(d3 < d1 - 0.2 * gap && d3 > d2 + 0.2 * gap, "case 3 {d3} not between case 1 {d1} and case 2 {d2}");
}

#[test]
#[ignore = "not reproduced: at Table 3's drained permeabilities the water still carries load (blocks 1-4 swing in porosity a tenth to a quarter as much as dry); drained needs ~1000x; see docs/model-notes.md"]
fn case3_pressure_stays_near_zero() {
    let (c1, c3) = (case("case1"), case("case3"));
    eprintln!("largest |block pressure|: case 1 {:.4}, case 3 {:.4} N/m", c1.largest_magnitude(), c3.largest_magnitude());
    assert!(c3.largest_magnitude() < 0.1 * c1.largest_magnitude());
}

#[test]
fn case4_elastic_has_no_accumulation_and_negative_pressures() {
    let (c1, c4) = (case("case1"), case("case4"));
    let (l1, l4) = (c1.last_quarter(&[0, 1, 2, 3]), c4.last_quarter(&[0, 1, 2, 3]));
    let min4 = c4.blocks.iter().flat_map(|b| b.iter()).fold(f64::INFINITY, |m, u| m.min(*u));
    eprintln!("case 4: last quarter blocks 1-4 {l4:.4} (case 1 {l1:.4}), lowest block pressure {min4:.4}, porosity change {:+.6}", c4.porosity_change());
    // "No accumulation", read two ways, both required: the last-quarter mean is under a fifth of
    // case 1's (the wording; a negative mean, suction, is no accumulation), and the mean
    // rises, first quarter to last, by under a fifth of case 1's rise (a DC part that builds up).
    let (r1, r4) = (l1 - c1.first_quarter(&[0, 1, 2, 3]), l4 - c4.first_quarter(&[0, 1, 2, 3]));
    eprintln!("case 4: rise of blocks 1-4, first to last quarter, {r4:.4} (case 1 {r1:.4})");
    assert!(l1 > 0.0 && l4 < l1 / 5.0, "no accumulation: {l4} vs case 1 {l1}");
    assert!(r1 > 0.0 && r4 < r1 / 5.0, "no build-up: rise {r4} vs case 1 {r1}");
    assert!(min4 < 0.0, "pressure takes negative values");
    assert!(c4.porosity_change().abs() < 1e-4, "porosity almost unchanged");
}

#[test]
fn case6_el_centro_accumulates_in_blocks_1_to_4() {
    let c6 = case("case6");
    let (low, top) = (c6.last_quarter(&[0, 1, 2, 3]), c6.last_quarter(&[4, 5]));
    eprintln!("case 6 last quarter: blocks 1-4 {low:.4}, blocks 5-6 {top:.4} N/m");
    assert!(low > 0.0 && low > top, "blocks 1-4 {low} vs 5-6 {top}");
}
