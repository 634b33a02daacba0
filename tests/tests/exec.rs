//! End to end: a full zig-zag patrol of the triangle layout in the
//! simulation runtime (tick, planner worker and mock hardware on a manual
//! clock), its run folder, its determinism and its replay.

// A test reads as one story, from its setup to its last check.
#![allow(clippy::too_many_lines)]

use std::path::Path;

use lhvp_exec::{ViewOutcome, telemetry::Percentiles};
use lhvp_record::record::read_recording;
use lhvp_record::replay::replay;
use lhvp_runtime::patrol::{Patrol, PatrolSpec};
use lhvp_runtime::run_folder::sim_to_folder;
use lhvp_runtime::sim::SimConfig;
use lhvp_tests::Scratch;

#[path = "../support/setpoint_check.rs"]
mod setpoint_check;

#[path = "../support/mcap_chunks.rs"]
mod mcap_chunks;

fn patrol() -> Patrol {
    Patrol::load(&PatrolSpec {
        scene: "triangle".into(),
        path: "zigzag".into(),
        ..PatrolSpec::default()
    })
    .unwrap_or_else(|e| panic!("{e}"))
}

/// A run folder, not yet created, removed when the test is done (kept when
/// it fails).
fn out_dir(name: &str) -> Scratch {
    Scratch::at(&format!("lhvp-e2e-{}-{name}", std::process::id()))
}

/// Committed views with a zero gain, their move's frames included,
/// counted from `views.csv`'s `ig` and `transit_ig` columns (not from the
/// summary).
fn zero_gain_in_views_csv(dir: &Path) -> u64 {
    let csv = String::from_utf8(read(&dir.join("views.csv"))).unwrap_or_default();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let ig = header
        .iter()
        .position(|h| *h == "ig")
        .unwrap_or_else(|| panic!("no ig column: {header:?}"));
    assert_eq!(header.get(ig + 1), Some(&"transit_ig"), "{header:?}");
    lines
        .filter(|l| {
            let cols: Vec<&str> = l.split(',').collect();
            cols.get(ig) == Some(&"0") && cols.get(ig + 1) == Some(&"0")
        })
        .count() as u64
}

/// A planner starved of candidates (M = 2) commits views that see nothing
/// new, and `summary.json` counts them as views.csv shows them.
#[test]
fn zero_gain_views_are_counted_in_the_summary() {
    let mut patrol = patrol();
    patrol.params.max_candidates = 2;
    let dir = out_dir("zero-gain");
    let (summary, _, _) =
        sim_to_folder(&patrol, &SimConfig::default(), &dir).unwrap_or_else(|e| panic!("{e}"));
    let zero = zero_gain_in_views_csv(&dir);
    assert!(zero > 0, "no zero-gain view with M = 2");
    assert_eq!(summary.views.zero_gain as u64, zero);
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_full_zigzag_patrol_in_sim_is_safe_reaches_its_views_and_replays_bit_identically() {
    let patrol = patrol();
    // The start's wall time fixed, and the Foxglove channels off: they
    // hold the planner's measured times, the one thing that differs
    // between two runs (the replay channels never hold a clock's reading).
    let cfg = SimConfig {
        start_unix_ns: Some(1_800_000_000_000_000_000),
        foxglove: false,
        ..SimConfig::default()
    };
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
    // The independent check (limits read from the robot's files, finite
    // differences between samples), which shares no code with the tick's.
    let rows = setpoint_check::parse_csv(
        &String::from_utf8_lossy(&read(&dir_a.join("setpoints.csv"))),
        dof,
    );
    assert_eq!(rows.len() as u64, run.setpoints_checked);
    assert!(rows.iter().filter(|r| !setpoint_check::at_rest(r)).count() > 1000);
    let rec =
        read_recording(&read(&dir_a.join("recording.mcap"))).unwrap_or_else(|e| panic!("{e}"));
    // The check starts from the arm's measured state before the first
    // setpoint, one tick before it: a jump from where the arm is to where
    // the first setpoint says is a break like any other.
    let stream = from_measured_start(&rec, rows);
    let broken = setpoint_check::check(&stream, &setpoint_check::spot_limits(), 0.01, 1e-9);
    assert!(broken.is_empty(), "{:?}", &broken[..broken.len().min(5)]);
    // That start is what it says: a first setpoint moved by 1 mrad from
    // the measured state is found, at the first difference.
    let mut jumped = stream.clone();
    jumped[1].q[0] += 1e-3;
    let broken = setpoint_check::check(&jumped, &setpoint_check::spot_limits(), 0.01, 1e-9);
    assert!(
        broken
            .iter()
            .any(|b| b.index == 1 && b.joint == 0 && b.what.starts_with("position")),
        "{broken:?}"
    );
    assert_eq!(run.final_mode, lhvp_exec::Mode::Running, "{:?}", run.fault);

    // Every view fell due once; each was reached before the base reached
    // the next pose, or its miss is counted and explained.
    let steps = run.poses.len() - 1;
    let outcomes = check_view_account(&rec, &run);
    assert_eq!(outcomes.len(), steps);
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
        let Some(v) = &p.view else {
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
    // summary.json holds the same figures as the run.
    let json: serde_json::Value = serde_json::from_slice(&read(&dir_a.join("summary.json")))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(json["scene"], "triangle");
    assert_eq!(json["path"], "zigzag");
    assert_eq!(
        json["views"]["on_time"].as_u64(),
        Some(summary.views.on_time)
    );
    assert_eq!(json["views"]["due"].as_u64(), Some(steps as u64));
    assert_eq!(
        json["safety"]["setpoints_checked"].as_u64(),
        Some(run.setpoints_checked)
    );
    assert_eq!(
        json["timing"]["tick_compute"]["count"].as_u64(),
        Some(run.ticks)
    );
    assert!(
        json["timing"]["tick_compute"]["p999_us"]
            .as_f64()
            .is_some_and(|p| p > 0.0)
    );

    assert_eq!(
        json["views"]["zero_gain"].as_u64(),
        Some(zero_gain_in_views_csv(&dir_a)),
        "{json}"
    );
    // And it reads back as the same typed summary, of this layout, naming
    // its runtime and its enums as snake_case strings.
    let back = lhvp_runtime::summary::read(&dir_a).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(back, summary);
    assert_eq!(
        json["schema_version"],
        lhvp_runtime::summary::SCHEMA_VERSION
    );
    assert_eq!(json["runtime"], "sim");
    assert_eq!(json["safety"]["fault"], "none");
    assert!(json["lhvp_version"].as_str().is_some_and(|v| !v.is_empty()));
    for (m, j) in summary.views.misses.iter().zip(
        json["views"]["misses"]
            .as_array()
            .unwrap_or_else(|| panic!("no misses list")),
    ) {
        assert_eq!(j["step"].as_u64(), Some(m.step as u64));
        assert!(j["reason"].is_string(), "{j}");
    }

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

    // A byte flipped anywhere in a chunk's records (zstd-compressed), even
    // where the replay would not see it (a message's sequence or publish
    // time), is refused: by the zstd frame, or by the chunk's CRC of what
    // it decompresses to. 60 flips spread over every chunk.
    let chunks = mcap_chunks::chunks(&bytes);
    let total: usize = chunks.iter().map(|c| c.records_len).sum();
    assert!(chunks.len() > 1 && total > 0, "{chunks:?}");
    assert!(chunks.iter().all(|c| c.compressed), "{chunks:?}");
    for n in 0..60 {
        let mut at = n * total / 60 + 7;
        let c = chunks
            .iter()
            .find(|c| {
                let inside = at < c.records_len;
                if !inside {
                    at -= c.records_len;
                }
                inside
            })
            .unwrap_or_else(|| panic!("flip {n}"));
        let mut flipped = bytes.clone();
        flipped[c.records_at + at] ^= 0x10;
        match read_recording(&flipped) {
            Err(e) => assert!(
                ["CRC", "zstd", "sizes disagree"]
                    .iter()
                    .any(|w| e.to_string().contains(w)),
                "flip {n}: {e}"
            ),
            Ok(_) => panic!(
                "flip {n} at byte {} read as a sound recording",
                c.records_at + at
            ),
        }
    }
}

#[test]
fn a_different_seed_gives_a_different_patrol() {
    let mut patrol = patrol();
    patrol.params.max_candidates = 200;
    let cfg = SimConfig::default();
    let run = |p: &Patrol, name: &str| {
        let d = out_dir(name);
        sim_to_folder(p, &cfg, &d).unwrap_or_else(|e| panic!("{e}"));
        read(&d.join("setpoints.csv"))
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
    // The view account holds on noisy, late, dropped odometry too.
    let rec = read_recording(&read(&dir.join("recording.mcap"))).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(check_view_account(&rec, &run).len(), steps);
    // Stopping only gives the arm more time.
    assert!(
        summary.views.on_time as usize >= steps - 1,
        "{:?}",
        summary.views
    );
    // The walk took a second longer per pose (the last segment is short).
    assert!(run.sim_s > (steps - 1) as f64 * (patrol.params.t_step_s + 1.0));
}

/// The stream the tick sent, led by the arm's measured state before it:
/// the last joint state the executor took before its first published
/// setpoint (at rest, so no velocity or acceleration), stamped one tick
/// before the first row.
fn from_measured_start(
    rec: &lhvp_record::record::Recording,
    rows: Vec<setpoint_check::Sample>,
) -> Vec<setpoint_check::Sample> {
    let mut measured = None;
    for (r, _) in &rec.ticks {
        if let Some(j) = r.input.joints {
            measured = Some(j);
        }
        if r.output.core.publish {
            break;
        }
    }
    let j = measured.unwrap_or_else(|| panic!("no joint state before the first setpoint"));
    let dof = j.q.len();
    assert!(dof > 0 && j.qd.as_slice().iter().all(|v| *v == 0.0));
    let first_t = rows
        .first()
        .map(|r| r.t_s)
        .unwrap_or_else(|| panic!("no setpoints"));
    let start = setpoint_check::Sample {
        t_s: first_t - 1.0 / rec.init.cfg.tick_hz,
        q: j.q.as_slice().to_vec(),
        qd: vec![0.0; dof],
        qdd: vec![0.0; dof],
    };
    std::iter::once(start).chain(rows).collect()
}

/// The arc length of each base pose, found by the test: each pose projected
/// onto the path polyline, searched forward from the last one.
fn own_pose_s(path: &[[f64; 2]], poses: &[lhvp_world::Pose2]) -> Vec<f64> {
    let total: f64 = path
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    let mut out: Vec<f64> = Vec::new();
    for p in poses {
        let lo = out.last().copied().unwrap_or(0.0);
        let s = arc_near(path, p.x_m, p.y_m, lo, total);
        out.push(s);
    }
    out
}

/// The account of each view, recomputed from what the recording holds
/// (odometry, commanded setpoints, the plans handed over) by the test's own
/// rules, and the base poses' arc lengths by its own projection, not the
/// executor's: it must be the executor's account. Returns the outcomes.
fn check_view_account<W>(
    rec: &lhvp_record::record::Recording,
    run: &lhvp_runtime::patrol::PatrolRun<W>,
) -> Vec<ViewOutcome> {
    let path = &rec.init.path.points_m;
    let pose_s = own_pose_s(path, &run.poses);
    assert_eq!(pose_s.len(), rec.init.pose_s.len());
    for (k, (a, b)) in pose_s.iter().zip(&rec.init.pose_s).enumerate() {
        assert!(
            (a - b).abs() < 1e-6,
            "pose {k}: at {a} m, the executor's at {b} m"
        );
    }
    let recomputed = account_views(path, &pose_s, rec);
    let reported: Vec<(usize, ViewOutcome)> = {
        let mut v: Vec<_> = run.views.iter().map(|v| (v.step, v.outcome)).collect();
        v.sort_by_key(|x| x.0);
        v
    };
    assert_eq!(
        recomputed.len(),
        reported.len(),
        "{recomputed:?}\n{reported:?}"
    );
    for ((k, mine), (k2, theirs)) in recomputed.iter().zip(&reported) {
        assert_eq!(k, k2);
        match (mine, theirs) {
            (ViewOutcome::Late { ticks: a }, ViewOutcome::Late { ticks: b }) => {
                assert!(a.abs_diff(*b) <= 1, "view {k}: late {a} vs {b} ticks")
            }
            _ => assert_eq!(mine, theirs, "view {k}"),
        }
    }
    recomputed.into_iter().map(|(_, o)| o).collect()
}

/// Nearest point of a polyline to (x, y) among arc lengths in [lo, hi]:
/// the test's own projection (the base only moves forward, a little per
/// odometry message).
fn arc_near(points: &[[f64; 2]], x: f64, y: f64, lo: f64, hi: f64) -> f64 {
    let (mut best, mut best_d, mut s0) = (lo.max(0.0), f64::INFINITY, 0.0);
    for w in points.windows(2) {
        let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
        let len = dx.hypot(dy);
        if len > 0.0 {
            let t = (((x - w[0][0]) * dx + (y - w[0][1]) * dy) / (len * len)).clamp(0.0, 1.0);
            let s = (s0 + t * len).clamp(lo, hi);
            let u = ((s - s0) / len).clamp(0.0, 1.0);
            let d = (w[0][0] + u * dx - x).hypot(w[0][1] + u * dy - y);
            if d < best_d {
                (best, best_d) = (s, d);
            }
        }
        s0 += len;
    }
    best
}

/// Each view's outcome from the recorded inputs and outputs: the base
/// reaches pose k when its projected odometry passes `pose_s[k]`; the arm
/// arrives when the commanded setpoint is at the plan's target at rest
/// after the plan's adoption tick. On time if the arm was there when the
/// base arrived, late if it got there before the base reached the next
/// pose (or the run ended), overtaken if not, not adopted if the
/// commanded motion never followed a plan for that step.
fn account_views(
    path: &[[f64; 2]],
    pose_s: &[f64],
    rec: &lhvp_record::record::Recording,
) -> Vec<(usize, ViewOutcome)> {
    let mut s = 0.0f64;
    let mut reach = vec![None; pose_s.len()];
    let mut started = false;
    for (r, _) in &rec.ticks {
        let tick = r.output.core.tick;
        if !started {
            // The first step boundary: the executor ready with fresh inputs.
            started = r.output.request.is_some();
        }
        if let Some(o) = r.input.odom {
            s = s.max(arc_near(path, o.pose.x_m, o.pose.y_m, s - 0.25, s + 1.0));
        }
        for k in 1..pose_s.len() {
            if started
                && reach[k].is_none()
                && (k == 1 || reach[k - 1].is_some())
                && s >= pose_s[k] - 1e-9
            {
                reach[k] = Some(tick);
            }
        }
    }
    let mut out = Vec::new();
    for k in 1..pose_s.len() {
        let Some(due) = reach[k] else { continue };
        let next = reach.get(k + 1).copied().flatten().unwrap_or(u64::MAX);
        // A plan was adopted where the commanded setpoints run through its
        // first samples (up to 3; a plan already at its view has one) on
        // consecutive ticks, from its due tick on (at it, planned at a
        // boundary; at the capture before it, pipelined).
        let adopted_at = |p: &lhvp_record::wire::PlanRecord| {
            let n = p.samples.len().min(3);
            rec.ticks.windows(n.max(1)).find_map(|w| {
                let t = w[0].0.output.core.tick;
                let follows = w
                    .iter()
                    .zip(&p.samples)
                    .all(|((r, _), sp)| sp.q.max_abs_diff(&r.output.core.setpoint.q) < 1e-12);
                (t + 1 >= p.at_tick && n > 0 && follows).then_some(t)
            })
        };
        let plan = rec.plans.values().find_map(|p| {
            (p.step == k && p.status == lhvp_exec::PlanStatus::Planned)
                .then(|| adopted_at(p).map(|t| (p, t)))
                .flatten()
        });
        let outcome = match plan {
            None => ViewOutcome::NotAdopted,
            Some((p, from)) => {
                let arrived = rec.ticks.iter().map(|(r, _)| &r.output.core).find(|c| {
                    c.tick >= from
                        && c.setpoint.q.max_abs_diff(&p.target) < 1e-6
                        && c.setpoint.qd.as_slice().iter().all(|v| v.abs() < 1e-9)
                });
                match arrived.map(|c| c.tick) {
                    Some(t) if t <= due => ViewOutcome::OnTime,
                    Some(t) if t < next => ViewOutcome::Late { ticks: t - due },
                    _ => ViewOutcome::Overtaken,
                }
            }
        };
        out.push((k, outcome));
    }
    out
}

/// `nearest` through the executor: every committed view looks at the target
/// nearest its base pose (its gaze is closer to that target's centre than
/// LHVP's views are on average), and the views differ from LHVP's.
#[test]
fn nearest_through_the_executor_aims_at_the_nearest_target() {
    let mut patrol = patrol();
    patrol.params.max_candidates = 200;
    let scene = &patrol.scene.scene;
    // Target boxes and centres, from the scene's own triangles.
    let boxes: Vec<([f32; 3], [f32; 3])> = scene
        .assets
        .iter()
        .filter(|a| a.role == lhvp_world::Role::Target)
        .map(|a| {
            let mut lo = [f32::INFINITY; 3];
            let mut hi = [f32::NEG_INFINITY; 3];
            for p in &a.parts {
                for v in &p.vertices {
                    for i in 0..3 {
                        lo[i] = lo[i].min(v[i]);
                        hi[i] = hi[i].max(v[i]);
                    }
                }
            }
            (lo, hi)
        })
        .collect();
    let nearest_centre = |x: f64, y: f64| {
        let d = |b: &([f32; 3], [f32; 3])| {
            let dx = (b.0[0] as f64 - x).max(x - b.1[0] as f64).max(0.0);
            let dy = (b.0[1] as f64 - y).max(y - b.1[1] as f64).max(0.0);
            dx.hypot(dy)
        };
        let b = boxes
            .iter()
            .min_by(|a, b| d(a).total_cmp(&d(b)))
            .unwrap_or_else(|| panic!("no targets"));
        [0, 1, 2].map(|i| 0.5 * (b.0[i] + b.1[i]) as f64)
    };
    let run = |method: lhvp_plan::Method, name: &str| {
        let cfg = SimConfig {
            method,
            ..SimConfig::default()
        };
        let d = out_dir(name);
        let (summary, run, _) = sim_to_folder(&patrol, &cfg, &d).unwrap_or_else(|e| panic!("{e}"));
        let views = read(&d.join("views.csv"));
        (summary, run, views)
    };
    let (s_near, near, v_near) = run(lhvp_plan::Method::Nearest, "nearest");
    let (s_lhvp, lhvp, v_lhvp) = run(lhvp_plan::Method::Lhvp, "lhvp-for-nearest");
    assert!(v_near != v_lhvp, "nearest and lhvp commit the same views");
    let aim = |r: &lhvp_runtime::patrol::PatrolRun<_>| -> Vec<f64> {
        r.recorded
            .plans
            .iter()
            .filter_map(|p| p.view.as_ref())
            .map(|v| {
                let c = nearest_centre(v.base.x_m, v.base.y_m);
                let t = v.camera.translation.vector;
                let want = nalgebra::Vector3::new(c[0] - t.x, c[1] - t.y, c[2] - t.z).normalize();
                let gaze = v.camera.rotation * nalgebra::Vector3::z();
                gaze.dot(&want)
            })
            .collect()
    };
    let (a_near, a_lhvp) = (aim(&near), aim(&lhvp));
    assert!(!a_near.is_empty());
    let mean = |a: &[f64]| a.iter().sum::<f64>() / a.len() as f64;
    eprintln!("gaze·(nearest target): nearest {a_near:.2?}, lhvp {a_lhvp:.2?}");
    // Most views face the nearest target (where the arm can reach a view
    // of it at all).
    let facing = a_near.iter().filter(|a| **a > 0.5).count();
    assert!(
        facing * 4 >= a_near.len() * 3,
        "{facing} of {} face it",
        a_near.len()
    );
    assert!(
        mean(&a_near) > mean(&a_lhvp) + 0.2,
        "nearest {:.3} vs lhvp {:.3}",
        mean(&a_near),
        mean(&a_lhvp)
    );
    assert_eq!(s_near.method, "nearest");
    assert_eq!(s_lhvp.method, "lhvp");
}

/// The independent checker itself: a clean stream passes; each kind of
/// break, put in by hand, is found at its sample and joint.
#[test]
fn the_independent_setpoint_check_finds_each_kind_of_break() {
    use setpoint_check::{Sample, check, spot_limits};
    let lims = spot_limits();
    assert_eq!(lims.len(), 6);
    assert_eq!(
        (lims[0].lower, lims[3].upper, lims[0].j),
        (-2.61799, 2.79253, 10.0)
    );
    // A jerk-limited ramp of joint 1: exact cubic samples at 500 Hz.
    let dt = 0.002;
    let j = 8.0;
    let clean: Vec<Sample> = (0..100)
        .map(|k| {
            let t = k as f64 * dt;
            let mut s = Sample {
                t_s: t,
                q: vec![0.0, -1.0, 1.9, 0.0, -0.9, 0.0],
                qd: vec![0.0; 6],
                qdd: vec![0.0; 6],
            };
            s.q[1] += j * t * t * t / 6.0;
            s.qd[1] = j * t * t / 2.0;
            s.qdd[1] = j * t;
            s
        })
        .collect();
    assert!(
        check(&clean, &lims, 0.01, 1e-9).is_empty(),
        "{:?}",
        check(&clean, &lims, 0.01, 1e-9)
    );
    type Edit = fn(&mut Vec<Sample>);
    let cases: [(Edit, &str); 6] = [
        (|s| s[50].q[2] = 3.2, "position"),
        (|s| s[50].qd[0] = 1.2, "velocity"),
        (|s| s[50].qdd[3] = 3.5, "acceleration"),
        (|s| s[50].qdd[1] += 0.05, "jerk"),
        (|s| s[50].qd[1] += 0.001, "position vs velocity"),
        (|s| s[50].q[4] += 0.01, "position change"),
    ];
    for (edit, what) in cases {
        let mut s = clean.clone();
        edit(&mut s);
        let broken = check(&s, &lims, 0.01, 1e-9);
        assert!(
            broken
                .iter()
                .any(|b| b.what == what && (b.index == 50 || b.index == 51)),
            "{what}: {broken:?}"
        );
    }
}

/// The largest joint move a committed view asks for, as a multiple of that
/// joint's jerk-limited reach in `reach_s` (> 1: beyond the bound).
fn reach_ratios(
    run: &lhvp_runtime::patrol::PatrolRun<std::io::Cursor<Vec<u8>>>,
    patrol: &Patrol,
    reach_s: f64,
) -> Vec<f64> {
    let lims = &patrol.robot.robot.limits;
    run.recorded
        .plans
        .iter()
        .filter_map(|p| p.view.as_ref().map(|v| (p, v)))
        .map(|(p, v)| {
            (0..lims.len())
                .map(|i| {
                    let d = &lims[i].dynamics;
                    let bound = lhvp_kin::jerk_reach_rad(
                        d.max_velocity,
                        d.max_acceleration,
                        d.max_jerk,
                        reach_s,
                    );
                    (v.q[i] - p.request.start.q[i]).abs() / bound
                })
                .fold(0.0, f64::max)
        })
        .collect()
}

fn sim_run(
    patrol: &Patrol,
    method: lhvp_plan::Method,
) -> (
    lhvp_runtime::summary::Summary,
    lhvp_runtime::patrol::PatrolRun<std::io::Cursor<Vec<u8>>>,
) {
    sim_run_with(
        patrol,
        SimConfig {
            method,
            ..SimConfig::default()
        },
    )
}

fn sim_run_with(
    patrol: &Patrol,
    cfg: SimConfig,
) -> (
    lhvp_runtime::summary::Summary,
    lhvp_runtime::patrol::PatrolRun<std::io::Cursor<Vec<u8>>>,
) {
    let run = lhvp_runtime::sim::run_sim(
        patrol,
        &cfg,
        lhvp_runtime::sim::SimSinks {
            mcap: std::io::Cursor::new(Vec::new()),
            setpoints: None,
            camera_poses: None,
            metadata: Default::default(),
            start_unix_ns: 0,
            foxglove: None,
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let summary = lhvp_runtime::run_folder::summarize(patrol, &cfg, &run);
    (summary, run)
}

/// `lhvp-nofilter` in the executor plans without the reach filter: it
/// commits views beyond the jerk-limited reach of the time the arm has,
/// which `lhvp` never does, and the executor then tries them: more of its
/// views are late or overtaken.
#[test]
fn nofilter_in_the_executor_commits_views_beyond_the_reach_bound_and_misses_more() {
    let mut patrol = patrol();
    patrol.params.max_candidates = 200;
    let (s_f, with) = sim_run(&patrol, lhvp_plan::Method::Lhvp);
    let (s_n, without) = sim_run(&patrol, lhvp_plan::Method::LhvpNoFilter);
    // The view account, recomputed on the patrol that misses views: late
    // and overtaken views are decided by the test's rules too.
    let rec = read_recording(without.recorded.mcap.get_ref()).unwrap_or_else(|e| panic!("{e}"));
    let outcomes = check_view_account(&rec, &without);
    let count = |f: fn(&ViewOutcome) -> bool| outcomes.iter().filter(|o| f(o)).count();
    let (late, overtaken) = (
        count(|o| matches!(o, ViewOutcome::Late { .. })),
        count(|o| *o == ViewOutcome::Overtaken),
    );
    eprintln!("nofilter outcomes: {outcomes:?}");
    // Pipelined, a late view's successor waits for its capture, so late
    // views outnumber overtaken ones.
    assert!(late + overtaken >= 3, "{outcomes:?}");
    let reach_s = s_f.params.reach_time_s;
    let rf = reach_ratios(&with, &patrol, reach_s);
    let rn = reach_ratios(&without, &patrol, reach_s);
    eprintln!("reach ratios: lhvp {rf:.2?}\nnofilter {rn:.2?}");
    assert!(
        rf.iter().all(|r| *r <= 1.0 + 1e-9),
        "lhvp beyond its bound: {rf:?}"
    );
    assert!(
        rn.iter().filter(|r| **r > 1.0).count() >= 2,
        "nofilter within the bound: {rn:?}"
    );
    let missed = |s: &lhvp_runtime::summary::Summary| s.views.late + s.views.overtaken;
    eprintln!(
        "late+overtaken: lhvp {}, nofilter {}",
        missed(&s_f),
        missed(&s_n)
    );
    assert!(
        missed(&s_n) > missed(&s_f),
        "{:?}\n{:?}",
        s_n.views,
        s_f.views
    );
    assert_eq!(s_n.method, "lhvp-nofilter");
    // Its summary says what the ablation ran with, not the settings.
    let p = &s_n.params;
    assert_eq!(p.sampler, "cartesian");
    assert_eq!(
        (p.transit_frames, p.later_poses, p.seek_unseen),
        (0, Some(0), Some(false))
    );
    let (p, set) = (&s_f.params, &patrol.params);
    assert!(set.later_poses > 0 && set.seek_unseen);
    assert_eq!(
        (p.later_poses, p.seek_unseen),
        (Some(set.later_poses), Some(set.seek_unseen))
    );
}

/// `lhvp-lookahead` in the executor is the beam search over the window:
/// its committed views differ from greedy's, and each window it plans
/// holds W views (greedy plans one).
#[test]
fn lookahead_in_the_executor_searches_the_window_and_commits_other_views() {
    let mut patrol = patrol();
    patrol.params.max_candidates = 120;
    let (_, greedy) = sim_run(&patrol, lhvp_plan::Method::Lhvp);
    let (s_l, look) = sim_run(&patrol, lhvp_plan::Method::LhvpLookahead);
    let committed = |r: &lhvp_runtime::patrol::PatrolRun<_>| -> Vec<Vec<u64>> {
        r.recorded
            .plans
            .iter()
            .filter_map(|p| p.view.as_ref())
            .map(|v| v.q.as_slice().iter().map(|x| x.to_bits()).collect())
            .collect()
    };
    assert!(
        committed(&greedy) != committed(&look),
        "lookahead committed greedy's views"
    );
    let w = patrol.params.window;
    assert!(greedy.recorded.plans.iter().all(|p| p.window_len <= 1));
    // Windows that reach W poses before the path ends hold W views.
    let full = look
        .recorded
        .plans
        .iter()
        .filter(|p| p.window_len == w)
        .count();
    assert!(full * 2 > look.recorded.plans.len(), "{full} full windows");
    assert_eq!(s_l.method, "lhvp-lookahead");
}

/// `--stop-at-poses S`: the base stands S at every pose, and the planner
/// knows the arm has T_step + S: it commits views beyond what the walking
/// arm could reach, and reaches them on time.
#[test]
fn stopping_at_poses_gives_the_arm_more_time_and_the_planner_uses_it() {
    let mut patrol = patrol();
    patrol.params.max_candidates = 200;
    let (walk, _) = sim_run(&patrol, lhvp_plan::Method::Lhvp);
    patrol
        .set_stop_at_poses(1.5)
        .unwrap_or_else(|e| panic!("{e}"));
    let (stop, run) = sim_run(&patrol, lhvp_plan::Method::Lhvp);
    assert!((stop.params.reach_time_s - walk.params.reach_time_s - 1.5).abs() < 1e-9);
    assert_eq!(stop.params.stop_at_poses_s, 1.5);
    let r = reach_ratios(&run, &patrol, walk.params.reach_time_s);
    assert!(
        r.iter().any(|x| *x > 1.0),
        "no view beyond the walking reach: {r:?}"
    );
    let steps = run.poses.len() - 1;
    assert!(
        run.sim_s > walk.sim_s + 1.5 * (steps - 2) as f64,
        "{} vs {}",
        run.sim_s,
        walk.sim_s
    );
    assert!(stop.views.on_time as usize >= steps - 1, "{:?}", stop.views);
    assert!(patrol.set_stop_at_poses(-1.0).is_err());
    assert!(patrol.set_stop_at_poses(f64::NAN).is_err());
}

/// Found by the soak: a base fault across the end of the patrol. Stale
/// odometry, or a localization jump, in the last step cut the last view's
/// trajectory short; the view must be settled (overtaken) and the patrol
/// end, and a jump once over must be taken up again (the progress check
/// measures from the last message taken), not hold for ever.
#[test]
fn a_base_fault_across_the_end_of_the_patrol_still_ends_it() {
    let mut patrol = Patrol::load(&PatrolSpec {
        scene: "triangle".into(),
        path: "zigzag".into(),
        robot: None,
        planner: None,
    })
    .unwrap_or_else(|e| panic!("{e}"));
    patrol.params.max_candidates = 200;
    let end_s = patrol.path.length_m() / patrol.params.v_base_mps;
    for (what, fault) in [
        ("stale", lhvp_hw::BaseFault::Stale),
        ("jump", lhvp_hw::BaseFault::Jump(1.0)),
    ] {
        let mut cfg = SimConfig::default();
        cfg.base_faults[0] = Some((end_s - 0.5, end_s + 0.2, fault));
        let run = lhvp_runtime::sim::run_sim(
            &patrol,
            &cfg,
            lhvp_runtime::sim::SimSinks {
                mcap: std::io::Cursor::new(Vec::new()),
                setpoints: None,
                camera_poses: None,
                metadata: Default::default(),
                start_unix_ns: 0,
                foxglove: None,
            },
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            run.views.len() + 1,
            run.poses.len(),
            "{what}: every view fell due"
        );
        assert!(
            run.sim_s < end_s + 10.0,
            "{what}: ran {} s for a {end_s} s walk",
            run.sim_s
        );
        assert!(run.violations.is_empty());
    }
}

/// The two schedules do what they say: pipelined, every view after the
/// first is adopted at the capture of the one before it and its motion
/// has the whole step (the reach time is the step, and the views are
/// planned for it); at the boundary none is, and the arm has the step less
/// the budget. Every pipelined view is on time (the last, after a short
/// last segment, too), and the plans differ.
#[test]
fn pipelined_plans_are_adopted_at_the_captures_and_give_the_arm_the_whole_step() {
    let mut patrol = patrol();
    patrol.params.max_candidates = 200;
    let at = |schedule| {
        let mut cfg = SimConfig::default();
        cfg.exec.schedule = schedule;
        sim_run_with(&patrol, cfg)
    };
    let (s_p, p) = at(lhvp_exec::Schedule::Pipelined);
    let (s_b, b) = at(lhvp_exec::Schedule::AtBoundary);
    let views = s_p.views.due as u64;
    assert_eq!(s_p.views.on_time, views, "{:?}", s_p.views);
    // The first is planned at the boundary; each after it at a capture.
    assert_eq!(s_p.plans.pipelined, views - 1);
    // One request per view: none after the last pose's.
    assert_eq!(s_p.plans.requests, views);
    assert_eq!(s_p.plans.empty, 0);
    assert_eq!(s_b.plans.pipelined, 0);
    assert_eq!(s_p.plans.replans, 0);
    let t = patrol.params.t_step_s;
    assert!((s_p.params.reach_time_s - (t - lhvp_exec::worker::PIPELINE_MARGIN_S)).abs() < 1e-9);
    assert!((s_b.params.reach_time_s - t * (1.0 - 0.2)).abs() < 1e-9);
    assert_eq!(
        (s_p.params.schedule.as_str(), s_b.params.schedule.as_str()),
        ("pipelined", "at-boundary")
    );
    // Each pipelined request names the view it is planned ahead of, and
    // that view is the one the plan before committed.
    let requests: Vec<_> = p.recorded.plans.iter().map(|d| d.request).collect();
    assert!(requests[0].ahead_of.is_none());
    for w in p.recorded.plans.windows(2) {
        let (prev, next) = (&w[0], &w[1]);
        let ahead = next
            .request
            .ahead_of
            .unwrap_or_else(|| panic!("{:?}", next.request));
        let v = prev.view.unwrap_or_else(|| panic!("no view"));
        assert_eq!((ahead.step, ahead.q), (v.step, v.q));
        assert_eq!(next.view.map(|n| n.step), Some(v.step + 1));
    }
    assert!(
        b.recorded
            .plans
            .iter()
            .all(|d| d.request.ahead_of.is_none())
    );
    let qs = |r: &lhvp_runtime::patrol::PatrolRun<_>| -> Vec<_> {
        r.recorded
            .plans
            .iter()
            .filter_map(|d| d.view.map(|v| v.q))
            .collect()
    };
    assert_ne!(qs(&p), qs(&b), "the schedules plan the same views");
}

/// Pass-through views: the arm passes each view still moving and stops
/// after it. Checked from the recorded stream alone, not the planner's
/// model: at every view frame of `camera_poses.csv`, the camera's motion
/// relative to the base, from the FK of the commanded positions of
/// `setpoints.csv` one tick either side, is under the blur limit; and the
/// setpoints still pass the independent limit check.
#[test]
fn pass_through_views_are_captured_moving_and_never_over_the_blur_limit() {
    let limit = lhvp_plan::PassThrough {
        max_speed_mps: 0.2,
        max_rate_radps: 0.5,
    };
    let mut patrol = patrol();
    patrol.params.pass_through = Some(limit);
    // Settings greedy does not use, which its summary records all the same.
    patrol.params.beam_width = 3;
    patrol.params.beam_candidates = Some(77);
    let dir = out_dir("pass");
    let (summary, run, _) =
        sim_to_folder(&patrol, &SimConfig::default(), &dir).unwrap_or_else(|e| panic!("{e}"));
    let steps = run.poses.len() - 1;
    assert_eq!(summary.params.pass_max_speed_mps, Some(0.2));
    let (sp, pp) = (&summary.params, &patrol.params);
    assert_eq!((sp.beam_width, sp.beam_candidates), (Some(3), Some(77)));
    assert_eq!(
        (sp.later_poses, sp.later_discount, sp.seek_unseen),
        (
            Some(pp.later_poses),
            Some(pp.later_discount),
            Some(pp.seek_unseen)
        )
    );
    assert_eq!(
        (sp.roll_samples, sp.min_elevation_deg, sp.max_elevation_deg),
        (
            Some(pp.roll_samples),
            Some(pp.min_elevation_deg),
            Some(pp.max_elevation_deg)
        )
    );
    assert!(
        summary.plans.pass_through * 4 >= steps * 3,
        "most motions pass through their views: {:?}",
        summary.plans
    );
    assert!(
        summary.views.on_time as usize >= steps - 2 && summary.views.max_late_s <= 0.2,
        "{:?}",
        summary.views
    );
    let dof = patrol.robot.robot.dof();
    let rows = setpoint_check::parse_csv(
        &String::from_utf8_lossy(&read(&dir.join("setpoints.csv"))),
        dof,
    );
    let broken = setpoint_check::check(&rows, &setpoint_check::spot_limits(), 0.01, 1e-9);
    assert!(broken.is_empty(), "{:?}", &broken[..broken.len().min(5)]);
    let chain = &patrol.robot.robot.chain;
    let camera = |r: &setpoint_check::Sample| {
        chain.fk(&lhvp_kin::JointVec::from_slice(&r.q).unwrap_or_else(|| panic!("dof")))
    };
    let cams = String::from_utf8_lossy(&read(&dir.join("camera_poses.csv"))).into_owned();
    let view_times: Vec<f64> = cams
        .lines()
        .skip(1)
        .filter_map(|l| {
            let v: Vec<f64> = l
                .split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect();
            (v[8] == 1.0).then_some(v[0])
        })
        .collect();
    assert_eq!(
        view_times.len() as u64,
        summary.views.on_time + summary.views.late
    );
    let (mut moving, mut fastest) = (0, (0.0f64, 0.0f64));
    for t in &view_times {
        let k = rows
            .iter()
            .position(|r| (r.t_s - t).abs() < 1e-6)
            .unwrap_or_else(|| panic!("no setpoint at the view frame {t} s"));
        for w in [&rows[k - 1], &rows[k], &rows[k + 1]].windows(2) {
            let dt = w[1].t_s - w[0].t_s;
            let (a, b) = (camera(w[0]), camera(w[1]));
            let speed = (b.translation.vector - a.translation.vector).norm() / dt;
            let rate = a.rotation.angle_to(&b.rotation) / dt;
            assert!(
                speed <= limit.max_speed_mps * 1.01 && rate <= limit.max_rate_radps * 1.01,
                "the view at {t} s: camera at {speed} m/s, {rate} rad/s relative to the base"
            );
            fastest = (fastest.0.max(speed), fastest.1.max(rate));
        }
        if rows[k].qd.iter().any(|v| v.abs() > 1e-3) {
            moving += 1;
        }
    }
    // Captured moving, and near the limit: the limit is what bounds them.
    assert!(
        moving * 4 >= view_times.len() * 3,
        "{moving} of {}",
        view_times.len()
    );
    assert!(
        fastest.0 > 0.3 * limit.max_speed_mps || fastest.1 > 0.3 * limit.max_rate_radps,
        "{fastest:?}"
    );
    // The recording carries where each motion passes its view: the replay
    // rebuilds the same ticks.
    let rec = read_recording(&read(&dir.join("recording.mcap"))).unwrap_or_else(|e| panic!("{e}"));
    let report = replay(&rec).unwrap_or_else(|e| panic!("{e}"));
    assert!(report.identical(), "{report:?}");
    // Without pass-through the same patrol stops at every view.
    let (stopped, _) = sim_run(&patrol_stopping(), lhvp_plan::Method::Lhvp);
    assert_eq!(stopped.plans.pass_through, 0);
    assert_eq!(stopped.params.pass_max_speed_mps, None);
}

fn patrol_stopping() -> Patrol {
    let p = patrol();
    assert_eq!(
        p.params.pass_through, None,
        "the default stops at the views"
    );
    p
}
