//! A driver in Python: the executor (`lhvp run`) drives the arm driver and
//! the odometry source of `examples/python/` — iceoryx2's Python binding,
//! the payloads of `bindings/python/lhvp_msgs.py` — through a short patrol
//! on the real clock, as it drives the mocks.
//!
//! The Python is `LHVP_PYTHON` (a Python with `iceoryx2` installed:
//! `examples/python/requirements.txt`; `.ci/run` makes one); without it
//! the test says so and passes, unless `LHVP_REQUIRE_ALL_TESTS=1`.

#[path = "../../../tests/support/kid.rs"]
mod kid;
#[path = "../../../tests/support/skip.rs"]
mod skip;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

use kid::Kid;
use lhvp_runtime::bus::NAMESPACE_ENV;
use lhvp_runtime::monotonic_ns;
use rustix::process::{Pid, Signal, kill_process};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `LHVP_PYTHON`, if it has iceoryx2.
fn python() -> Result<PathBuf, String> {
    let p = std::env::var("LHVP_PYTHON")
        .map_err(|_| "LHVP_PYTHON (a Python with iceoryx2) is not set".to_string())?;
    let ok = Command::new(&p)
        .args(["-c", "import iceoryx2"])
        .output()
        .map_err(|e| format!("LHVP_PYTHON={p}: {e}"))?;
    if !ok.status.success() {
        return Err(format!(
            "LHVP_PYTHON={p} cannot import iceoryx2: {}",
            String::from_utf8_lossy(&ok.stderr)
        ));
    }
    Ok(p.into())
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn spawn(c: &mut Command) -> Kid {
    Kid::new(
        c.env(NAMESPACE_ENV, format!("py-{}", std::process::id()))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("{e}")),
    )
}

/// Stop a Python peer (SIGTERM) and read the JSON line it prints.
fn stop(c: Kid, what: &str) -> serde_json::Value {
    if let Some(pid) = Pid::from_raw(c.id() as i32) {
        let _ = kill_process(pid, Signal::TERM);
    }
    let o = c.wait_for(Duration::from_secs(10), what);
    assert!(o.status.success(), "{what}: {}\n{}", o.status, text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let line = out.lines().last().unwrap_or("");
    serde_json::from_str(line).unwrap_or_else(|e| panic!("{what}: `{line}`: {e}\n{}", text(&o)))
}

#[test]
fn the_executor_drives_a_python_arm_driver_and_odometry_source_through_a_patrol() {
    let py = python();
    if skip::skipped(
        "the Python driver",
        py.as_ref().map(|_| ()).map_err(Clone::clone),
    ) {
        return;
    }
    let py = py.unwrap_or_default();
    let out = std::env::temp_dir().join(format!("lhvp-py-driver-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let prefix = format!("lhvp-py-{}", std::process::id());
    let start = (monotonic_ns() + 5_000_000_000).to_string();
    let steps = 3;
    let exec = spawn(Command::new(env!("CARGO_BIN_EXE_lhvp")).args([
        "run",
        "--steps",
        &steps.to_string(),
        "--candidates",
        "100",
        "--prefix",
        &prefix,
        "--start-ns",
        &start,
        "--no-coverage",
        "--out",
        &out.to_string_lossy(),
    ]));
    let examples = root().join("examples/python");
    let arm = spawn(
        Command::new(&py)
            .current_dir(&examples)
            .arg("arm_driver.py")
            .args(["--prefix", &prefix, "--pose", "ready", "--max-s", "120"])
            .arg("--robot")
            .arg(root().join("hw/spot/robot.toml")),
    );
    // The patrol's steps are 1 m apart (v_base 0.5 m/s, T_step 2 s).
    let base = spawn(
        Command::new(&py)
            .current_dir(&examples)
            .arg("odometry_source.py")
            .args(["--prefix", &prefix, "--path", "zigzag", "--length-m"])
            .arg(steps.to_string())
            .args(["--start-ns", &start, "--max-s", "120"])
            .arg("--scene")
            .arg(root().join("config/scenes/triangle.toml")),
    );
    let o = exec.wait_for(Duration::from_secs(90), "the executor");
    let arm = stop(arm, "the Python arm driver");
    let base = stop(base, "the Python odometry source");
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("stopped: the patrol finished; the arm braked to rest; exit 0"),
        "{}",
        text(&o)
    );
    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("summary.json")).unwrap_or_else(|e| panic!("{e}")),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let views = &s["views"];
    // Every view due was taken, on time or late; none missed.
    assert_eq!(views["due"].as_u64(), Some(steps), "{s}");
    assert_eq!(
        views["on_time"].as_u64().unwrap_or(0) + views["late"].as_u64().unwrap_or(0),
        steps,
        "{s}"
    );
    assert_eq!(s["safety"]["fault"], "none", "{s}");
    // The executor rejected nothing the Python peers sent, and they got
    // and followed its setpoints.
    assert_eq!(s["safety"]["odom_rejected"].as_u64(), Some(0), "{s}");
    assert_eq!(s["safety"]["joints_rejected"].as_u64(), Some(0), "{s}");
    assert!(
        arm["setpoints_followed"].as_u64().unwrap_or(0) > 1000,
        "{arm}"
    );
    assert_eq!(arm["setpoints_refused"].as_u64(), Some(0), "{arm}");
    assert!(
        base["walked_m"].as_f64().unwrap_or(0.0) >= steps as f64 - 1e-6,
        "{base}"
    );
    let _ = std::fs::remove_dir_all(&out);
}
