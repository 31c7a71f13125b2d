//! A batch system's SIGTERM (and a closed terminal's SIGHUP) stops `sandquake run` as Ctrl-C
//! does: between two output intervals, with the file closed, readable and marked interrupted.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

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
        // wait until the run has written its first samples
        let t0 = Instant::now();
        while !(out.exists() && std::fs::metadata(&out).map(|m| m.len() > 100_000).unwrap_or(false)) {
            assert!(t0.elapsed() < Duration::from_secs(120), "no output after 2 minutes");
            std::thread::sleep(Duration::from_millis(100));
        }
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
