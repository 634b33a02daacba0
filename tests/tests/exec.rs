//! End to end: a full zig-zag patrol of the triangle layout in the
//! simulation runtime (tick, planner worker and mock hardware on a manual
//! clock), its run folder, its determinism and its replay.

use std::path::{Path, PathBuf};

use lhvp_exec::record::read_recording;
use lhvp_exec::replay::replay;
use lhvp_exec::run_folder::sim_to_folder;
use lhvp_exec::sim::{Patrol, PatrolSpec, SimConfig};
use lhvp_exec::{ViewOutcome, telemetry::Percentiles};
use lhvp_kin::JointVec;
use lhvp_motion::{Setpoint, SetpointChecker};

fn patrol() -> Patrol {
    Patrol::load(&PatrolSpec {
        scene: "triangle".into(),
        path: "zigzag".into(),
        ..PatrolSpec::default()
    })
    .unwrap_or_else(|e| panic!("{e}"))
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lhvp-e2e-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Parse `setpoints.csv` back into setpoints.
fn setpoints(csv: &[u8], dof: usize) -> Vec<(f64, Setpoint)> {
    let text = String::from_utf8_lossy(csv);
    let mut lines = text.lines();
    assert_eq!(
        lines.next().map(|h| h.split(',').count()),
        Some(1 + 3 * dof),
        "header"
    );
    lines
        .map(|l| {
            let v: Vec<f64> = l
                .split(',')
                .map(|x| x.parse().unwrap_or_else(|e| panic!("{x}: {e}")))
                .collect();
            let jv = |k: usize| JointVec::from_slice(&v[1 + k * dof..1 + (k + 1) * dof]);
            let sp = Setpoint {
                q: jv(0).unwrap_or_else(|| panic!()),
                qd: jv(1).unwrap_or_else(|| panic!()),
                qdd: jv(2).unwrap_or_else(|| panic!()),
            };
            (v[0], sp)
        })
        .collect()
}

#[test]
fn a_full_zigzag_patrol_in_sim_is_safe_reaches_its_views_and_replays_bit_identically() {
    let patrol = patrol();
    let cfg = SimConfig::default();
    let dir_a = out_dir("a");
    let (summary, run, files) =
        sim_to_folder(&patrol, &cfg, &dir_a).unwrap_or_else(|e| panic!("{e}"));
    for f in &files.files {
        let len = std::fs::metadata(f).map(|m| m.len()).unwrap_or(0);
        assert!(len > 0, "{} is empty", f.display());
    }

    // Every setpoint passed the mock arm's checker, and passes an
    // independent check of the file, including the jump from rest at the
    // first one.
    assert!(run.violations.is_empty(), "{:?}", run.violations);
    assert_eq!(summary.safety.limit_violations, 0);
    let dof = patrol.robot.robot.dof();
    let sps = setpoints(&read(&dir_a.join("setpoints.csv")), dof);
    assert_eq!(sps.len() as u64, run.setpoints_checked);
    let mut checker =
        SetpointChecker::new(&patrol.robot.robot.limits, 1.0 / cfg.exec.tick_hz, 0.01);
    for (t, sp) in &sps {
        assert!(
            checker.check(sp).is_none(),
            "at {t} s: {:?}",
            checker.check(sp)
        );
    }
    assert_eq!(run.final_mode, lhvp_exec::Mode::Running, "{:?}", run.fault);

    // Every view fell due once; each was reached before the base reached
    // the next pose, or its miss is counted and explained.
    let steps = run.poses.len() - 1;
    let mut due: Vec<usize> = run.views.iter().map(|v| v.step).collect();
    due.sort();
    assert_eq!(due, (1..=steps).collect::<Vec<_>>(), "{:?}", run.views);
    let missed = run
        .views
        .iter()
        .filter(|v| v.outcome != ViewOutcome::OnTime)
        .count();
    assert_eq!(summary.views.misses.len(), missed);
    assert_eq!(summary.views.on_time as usize + missed, steps);
    assert!(
        summary.views.on_time as usize >= steps - 2,
        "most views on time: {:?}",
        summary.views
    );
    for v in &run.views {
        if matches!(v.outcome, ViewOutcome::OnTime | ViewOutcome::Late { .. }) {
            assert!(
                v.q_err_rad < 1e-3,
                "view {}: {} rad off",
                v.step,
                v.q_err_rad
            );
        }
    }
    // At an on-time view the camera is where the plan put it (the base is
    // at the view's pose, within one odometry period of walking).
    let cams = String::from_utf8_lossy(&read(&dir_a.join("camera_poses.csv"))).into_owned();
    let view_frames: Vec<Vec<f64>> = cams
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect::<Vec<_>>()
        })
        .filter(|r| r[8] == 1.0)
        .collect();
    assert_eq!(
        view_frames.len() as u64,
        summary.views.on_time + summary.views.late
    );
    let on_time: Vec<usize> = run
        .views
        .iter()
        .filter(|v| v.outcome == ViewOutcome::OnTime)
        .map(|v| v.step)
        .collect();
    let mut checked = 0;
    for p in &run.recorded.plans {
        let Some(v) = p.window.views.first() else {
            continue;
        };
        if !on_time.contains(&v.step) {
            continue;
        }
        let planned = v.camera.translation.vector;
        let near = view_frames.iter().any(|r| {
            (r[1] - planned.x)
                .hypot(r[2] - planned.y)
                .hypot(r[3] - planned.z)
                < 0.03
        });
        assert!(
            near,
            "view {}: no camera frame within 3 cm of the plan",
            v.step
        );
        checked += 1;
    }
    assert_eq!(checked, on_time.len());

    // Timing was measured.
    let p: Percentiles = summary
        .timing
        .tick_compute
        .unwrap_or_else(|| panic!("no tick timing"));
    assert_eq!(p.count, run.ticks);
    assert_eq!(
        summary.timing.planner.map(|p| p.count),
        Some(run.counters.requests)
    );
    let json = String::from_utf8_lossy(&read(&dir_a.join("summary.json"))).into_owned();
    assert!(json.contains("\"scene\": \"triangle\"") && json.contains("\"p999_us\""));

    // The same seed again: the same setpoints and the same recording, byte
    // for byte.
    let dir_b = out_dir("b");
    sim_to_folder(&patrol, &cfg, &dir_b).unwrap_or_else(|e| panic!("{e}"));
    for f in [
        "setpoints.csv",
        "recording.mcap",
        "camera_poses.csv",
        "views.csv",
    ] {
        assert!(read(&dir_a.join(f)) == read(&dir_b.join(f)), "{f} differs");
    }

    // Replay re-executes every tick bit-identically ...
    let bytes = read(&dir_a.join("recording.mcap"));
    let rec = read_recording(&bytes).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(rec.ticks.len() as u64, run.ticks);
    assert_eq!(rec.metadata.get("path").map(String::as_str), Some("zigzag"));
    let report = replay(&rec).unwrap_or_else(|e| panic!("{e}"));
    assert!(report.identical(), "{report:?}");
    assert_eq!(report.ticks, run.ticks);
    assert_eq!(report.plans, run.counters.requests);
    // ... and sees a recorded output that is not what the tick computes.
    let mut tampered = rec;
    let k = tampered.ticks.len() / 2;
    let last = tampered.ticks[k].1.len() - 1;
    tampered.ticks[k].1[last] ^= 1;
    let report = replay(&tampered).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(report.mismatches, 1);
    assert_eq!(report.first_mismatch.map(|m| m.tick), Some(k as u64));

    let _ = std::fs::remove_dir_all(&dir_a);
    let _ = std::fs::remove_dir_all(&dir_b);
}

#[test]
fn a_different_seed_gives_a_different_patrol() {
    let mut patrol = patrol();
    patrol.params.max_candidates = 200;
    let cfg = SimConfig::default();
    let run = |p: &Patrol, name: &str| {
        let d = out_dir(name);
        sim_to_folder(p, &cfg, &d).unwrap_or_else(|e| panic!("{e}"));
        let s = read(&d.join("setpoints.csv"));
        let _ = std::fs::remove_dir_all(&d);
        s
    };
    let a = run(&patrol, "seed0");
    patrol.params.seed = 7;
    let b = run(&patrol, "seed7");
    assert!(a != b, "the seed changes the plan, so the setpoints");
}

/// A base that stops at every pose for a second, with 2 cm of odometry
/// noise, 20 ms of latency and 5 % dropouts, and an arm that lags its
/// setpoints: progress is tracked from the odometry, so views still fall
/// due when the base really reaches their poses; nothing breaks a limit.
#[test]
fn a_late_noisy_base_and_a_lagging_arm_still_give_a_safe_patrol() {
    let mut patrol = patrol();
    patrol.params.max_candidates = 150;
    let spacing = patrol.params.spacing_m();
    let mut cfg = SimConfig::default();
    cfg.base.stop_every_m = spacing;
    cfg.base.stop_s = 1.0;
    cfg.base.noise_m = 0.02;
    cfg.base.latency_s = 0.02;
    cfg.base.dropout = 0.05;
    cfg.arm.tracking = lhvp_hw::Tracking::Lag(0.03);
    let dir = out_dir("late");
    let (summary, run, _) = sim_to_folder(&patrol, &cfg, &dir).unwrap_or_else(|e| panic!("{e}"));
    assert!(run.violations.is_empty(), "{:?}", run.violations);
    assert_eq!(run.final_mode, lhvp_exec::Mode::Running, "{:?}", run.fault);
    let steps = run.poses.len() - 1;
    assert_eq!(run.views.len(), steps, "{:?}", run.views);
    // Stopping only gives the arm more time.
    assert!(
        summary.views.on_time as usize >= steps - 1,
        "{:?}",
        summary.views
    );
    // The walk took a second longer per pose (the last segment is short).
    assert!(run.sim_s > (steps - 1) as f64 * (patrol.params.t_step_s + 1.0));
    let _ = std::fs::remove_dir_all(&dir);
}
