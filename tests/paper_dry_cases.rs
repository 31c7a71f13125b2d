//! The paper's dry cases (Table 1: 2, 5, 7), full 0.2 s runs of the shipped case files through
//! the CLI's `run`, checked against what the paper reports (MODEL.md's table).

use std::path::{Path, PathBuf};

struct Porosity {
    initial: f64,
    /// Mean over the last 5 % of the samples (the shaking has tapered off).
    end: f64,
    samples: usize,
}

impl Porosity {
    fn change(&self) -> f64 {
        self.end - self.initial
    }
}

fn run_case(name: &str) -> Porosity {
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../cases/paper/{name}.toml"));
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    let out: PathBuf = dir.join(format!("{name}.h5"));
    let opts = sandquake_run::RunOptions { output: Some(out.clone()), threads: 1, ..Default::default() };
    let report = sandquake_run::run(&case, &opts, Default::default(), &mut sandquake_run::Silent).unwrap();
    assert_eq!(report.steps, 200_000);
    let f = hdf5::File::open(&out).unwrap();
    let status: hdf5::types::VarLenUnicode = f.attr("status").unwrap().read_scalar().unwrap();
    assert_eq!(status.as_str(), "complete");
    let p: Vec<f64> = f.dataset("series/porosity").unwrap().read_raw().unwrap();
    let t: Vec<f64> = f.dataset("series/time").unwrap().read_raw().unwrap();
    assert_eq!(p.len(), t.len());
    assert!((t[t.len() - 1] - 0.2).abs() < 1e-9);
    let tail = &p[p.len() - p.len() / 20..];
    Porosity { initial: p[0], end: tail.iter().sum::<f64>() / tail.len() as f64, samples: p.len() }
}

#[test]
fn dry_cases_reproduce_the_paper() {
    let c2 = run_case("case2");
    let c5 = run_case("case5");
    let c7 = run_case("case7");
    eprintln!("porosity change: case 2 {:+.5} ({} samples), case 5 {:+.5}, case 7 {:+.5}", c2.change(), c2.samples, c5.change(), c7.change());
    // Case 2 (dry, hysteretic, sine): the packing densifies. Margin: 1e-3 of porosity, about
    // ten times the sample-to-sample noise of the surface estimate at rest.
    assert!(c2.change() < -1e-3, "case 2 porosity should fall: {:+.5}", c2.change());
    // Case 5 (dry, elastic, sine): almost unchanged, under a third of case 2's change.
    assert!(c5.change().abs() < c2.change().abs() / 3.0, "case 5 {:+.5} vs case 2 {:+.5}", c5.change(), c2.change());
    // Case 7 (dry, hysteretic, El Centro): falls as in case 2.
    assert!(c7.change() < -1e-3, "case 7 porosity should fall: {:+.5}", c7.change());
}
