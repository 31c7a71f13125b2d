//! A batch system's SIGTERM (and a closed terminal's SIGHUP) stops `sandquake run` as Ctrl-C
//! does: between two output intervals, with the file closed, readable and marked interrupted;
//! and the run killed by SIGTERM resumes (`sandquake resume`) to the numbers of the run made at
//! once.

mod common;

use common::{assert_same_output, case, status, wait_for_output};
use std::path::Path;
use std::process::Command;
use std::time::Duration;

#[cfg(unix)]
#[test]
fn sigterm_and_sighup_close_the_output_as_sigint_does() {
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases/paper/case2.toml");
    for signal in ["TERM", "HUP", "INT"] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out.h5");
        // 20 s of simulated time: far longer than the test waits
        let mut child = Command::new(env!("CARGO_BIN_EXE_sandquake"))
            .args(["run", case.to_str().unwrap(), "-o", out.to_str().unwrap(), "--until", "20", "--quiet", "--threads", "1"])
            .spawn()
            .unwrap();
        wait_for_output(&out, 100_000);
        std::thread::sleep(Duration::from_millis(500));
        let killed = Command::new("kill").args([format!("-{signal}"), child.id().to_string()]).status().unwrap();
        assert!(killed.success());
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(130), "SIG{signal}: exit {status:?}");
        let f = hdf5::File::open(&out).unwrap();
        let s: hdf5::types::VarLenUnicode = f.attr("status").unwrap().read_scalar().unwrap();
        assert_eq!(s.as_str(), "interrupted", "SIG{signal}");
        let t: Vec<f64> = f.dataset("series/time").unwrap().read_raw().unwrap();
        assert!(t.len() > 1 && *t.last().unwrap() < 20.0, "SIG{signal}: {} samples", t.len());
    }
}

#[cfg(unix)]
#[test]
fn a_run_killed_by_sigterm_resumes_to_the_numbers_of_the_run_made_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let (killed, whole) = (dir.path().join("killed.h5"), dir.path().join("whole.h5"));
    let sandquake = env!("CARGO_BIN_EXE_sandquake");
    let c = case("case1.toml");
    // 20 s of simulated time: far longer than the test waits
    let mut child = Command::new(sandquake)
        .args(["run", c.to_str().unwrap(), "-o", killed.to_str().unwrap(), "--until", "20", "--quiet", "--checkpoint-interval", "0.005"])
        .spawn()
        .unwrap();
    wait_for_output(&killed, 200_000);
    // while the run writes it, the file is not resumed
    let busy = Command::new(sandquake).args(["resume", killed.to_str().unwrap(), "--quiet"]).output().unwrap();
    let message = String::from_utf8_lossy(&busy.stderr);
    assert_eq!(busy.status.code(), Some(2), "{message}");
    assert!(message.contains("open for writing in another process"), "{message}");
    assert!(Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap().success());
    assert_eq!(child.wait().unwrap().code(), Some(130));
    assert_eq!(status(&killed), "interrupted");
    let stopped: f64 = hdf5::File::open(&killed).unwrap().attr("time").unwrap().read_scalar().unwrap();
    assert!(stopped > 0.0 && stopped < 20.0, "stopped at {stopped} s");
    // both go to 20 ms past where the run stopped
    let until = format!("{:.4}", stopped + 0.02);
    let ok = Command::new(sandquake).args(["resume", killed.to_str().unwrap(), "--until", &until, "--quiet", "--threads", "2"]).status().unwrap();
    assert!(ok.success(), "resume: {ok:?}");
    let ok = Command::new(sandquake).args(["run", c.to_str().unwrap(), "-o", whole.to_str().unwrap(), "--until", &until, "--quiet"]).status().unwrap();
    assert!(ok.success());
    assert_eq!(status(&killed), "complete");
    assert_same_output(&whole, &killed);
}
