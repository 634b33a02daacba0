//! Hardware in the loop: the executor, the mock base and the mock arm as
//! three processes on iceoryx2, on the real clock.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

fn lhvp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lhvp"))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run lhvp: {e}"))
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lhvp-hil-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn json(p: &Path) -> serde_json::Value {
    let t = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&t).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn hil(prefix: &str, out: &Path, extra: &[&str]) -> Output {
    let o = out.to_string_lossy().into_owned();
    let mut args = vec![
        "hil",
        "--scene",
        "triangle",
        "--path",
        "zigzag",
        "--steps",
        "2",
        "--candidates",
        "200",
        "--prefix",
        prefix,
        "--out",
        &o,
    ];
    args.extend_from_slice(extra);
    lhvp(&args)
}

#[test]
fn a_short_hil_patrol_passes_the_arm_side_check_and_writes_the_sim_run_folder() {
    let prefix = format!("lhvp-t-ok-{}", std::process::id());
    let out = dir("ok");
    let o = hil(&prefix, &out, &[]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("0 beyond a limit"), "{t}");
    // The files of `lhvp sim`, plus the latency figures and the arm's report.
    for f in [
        "summary.json",
        "camera_poses.csv",
        "setpoints.csv",
        "views.csv",
        "recording.mcap",
        "scene.obj",
        "top_down.png",
        "latency.json",
        "arm_report.json",
    ] {
        let len = std::fs::metadata(out.join(f)).map(|m| m.len()).unwrap_or(0);
        assert!(len > 0, "{f} missing or empty:\n{t}");
    }
    let s = json(&out.join("summary.json"));
    assert_eq!(s["runtime"], "hil");
    assert_eq!(s["safety"]["limit_violations"], 0);
    assert!(
        s["safety"]["setpoints_checked"].as_u64().unwrap_or(0) > 1000,
        "{s}"
    );
    assert_eq!(s["views"]["due"], 2, "{s}");
    let arm = json(&out.join("arm_report.json"));
    assert_eq!(arm["violations"].as_array().map(|a| a.len()), Some(0));
    // The recording of a real-clock run replays bit-identically too.
    let rec = out.join("recording.mcap");
    let o = lhvp(&["replay", &rec.to_string_lossy()]);
    assert!(
        o.status.success() && text(&o).contains("bit-identical"),
        "{}",
        text(&o)
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn killing_the_mock_arm_faults_the_executor_within_100_ms_and_a_restart_needs_no_cleanup() {
    let prefix = format!("lhvp-t-kill-{}", std::process::id());
    let out = dir("kill");
    let o = hil(&prefix, &out, &["--kill-arm-after-s", "1.5"]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let lat = json(&out.join("latency.json"));
    let ms = lat["kill_to_fault_ms"].as_f64().unwrap_or(f64::INFINITY);
    println!("Faulted {ms:.1} ms after SIGKILL of the mock arm");
    assert!(ms < 100.0, "Faulted {ms} ms after the kill:\n{t}");
    assert_eq!(lat["published_after_fault"], 0, "streaming stopped");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["safety"]["final_mode"], "Faulted");
    assert_eq!(s["safety"]["fault"], "DriverDead");

    // A mock base killed outright leaves its node behind; the next start on
    // the same prefix cleans up and runs.
    let mut base = Command::new(env!("CARGO_BIN_EXE_lhvp"))
        .args(["mock-base", "--steps", "2", "--prefix", &prefix])
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    std::thread::sleep(Duration::from_secs(2));
    let _ = base.kill();
    let _ = base.wait();
    // And so does an executor killed outright.
    let run_dir = dir("killed-run");
    let mut run = Command::new(env!("CARGO_BIN_EXE_lhvp"))
        .args([
            "run",
            "--steps",
            "2",
            "--candidates",
            "100",
            "--prefix",
            &prefix,
            "--out",
        ])
        .arg(&run_dir)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    std::thread::sleep(Duration::from_secs(2));
    let _ = run.kill();
    let _ = run.wait();
    let _ = std::fs::remove_dir_all(&run_dir);
    let again = dir("again");
    let o = hil(&prefix, &again, &[]);
    let t = text(&o);
    assert!(o.status.success(), "restart after SIGKILL:\n{t}");
    assert_eq!(
        json(&again.join("summary.json"))["safety"]["final_mode"],
        "Holding"
    );
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&again);
}

#[test]
fn sigterm_stops_the_executor_cleanly_with_a_complete_recording() {
    let prefix = format!("lhvp-t-term-{}", std::process::id());
    let out = dir("term");
    let o = out.to_string_lossy().into_owned();
    let start = (lhvp_msgs::monotonic_ns() + 1_500_000_000).to_string();
    let common = [
        "--steps",
        "10",
        "--candidates",
        "200",
        "--prefix",
        &prefix,
        "--start-ns",
        &start,
    ];
    let spawn = |what: &str, extra: &[&str]| {
        let mut args = vec![what];
        args.extend_from_slice(&common);
        args.extend_from_slice(extra);
        Command::new(env!("CARGO_BIN_EXE_lhvp"))
            .args(&args)
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let mut arm = spawn("mock-arm", &[]);
    let mut base = spawn("mock-base", &[]);
    let exec = spawn("run", &["--out", &o]);
    std::thread::sleep(Duration::from_secs(5));
    let pid = rustix::process::Pid::from_raw(exec.id() as i32).unwrap_or_else(|| panic!("pid"));
    rustix::process::kill_process(pid, rustix::process::Signal::TERM)
        .unwrap_or_else(|e| panic!("{e}"));
    let status = exec
        .wait_with_output()
        .unwrap_or_else(|e| panic!("{e}"))
        .status;
    for c in [&mut arm, &mut base] {
        let _ = c.kill();
        let _ = c.wait();
    }
    assert!(status.success(), "exit {status}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["safety"]["final_mode"], "Holding", "{s}");
    // Stopped mid-patrol: not every view fell due.
    assert!(s["views"]["due"].as_u64().unwrap_or(99) < 10, "{s}");
    // The recording holds every tick up to the stop, and replays.
    let rec = out.join("recording.mcap");
    let o = lhvp(&["replay", &rec.to_string_lossy()]);
    let t = text(&o);
    assert!(o.status.success() && t.contains("bit-identical"), "{t}");
    assert!(!t.contains("ends early"), "{t}");
    // The last setpoint streamed is at rest: it stopped with a brake.
    let csv = std::fs::read_to_string(out.join("setpoints.csv")).unwrap_or_default();
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap_or("")
        .split(',')
        .map(|x| x.parse().unwrap_or(f64::NAN))
        .collect();
    let dof = (last.len() - 1) / 3;
    assert!(
        last[1 + dof..1 + 2 * dof].iter().all(|v| *v == 0.0),
        "{last:?}"
    );
    let _ = std::fs::remove_dir_all(&out);
}
