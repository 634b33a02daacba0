//! `lhvp bench latency`: the HIL setup at a tick rate for a while, and its
//! latency figures.

use std::path::PathBuf;

use crate::choices::{MethodArg, WakeupArg};
use crate::hil_cmd::{HilArgs, hil_cmd_inner};
use crate::patrol_args::{Common, ScheduleArgs};
use anyhow::{Context, Result, bail};
use clap::Args;
use lhvp_plan::Method;

/// `lhvp bench latency`: the HIL setup at a tick rate for a while, and its
/// latency figures.
#[derive(Args)]
pub struct LatencyArgs {
    /// Tick rate, Hz.
    #[arg(long, default_value_t = 500.0)]
    rate: f64,
    /// Seconds of patrol (rounded up to whole steps).
    #[arg(long, default_value_t = 20.0)]
    seconds: f64,
    /// How the tick waits.
    #[arg(long, value_enum, default_value = "sleep")]
    wakeup: WakeupArg,
    /// The JSON file of figures (default: runs/bench-latency-RATE-WAKEUP.json).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Do not ask for real-time scheduling and locked memory.
    #[arg(long)]
    no_rt: bool,
}

pub fn bench_latency(a: &LatencyArgs) -> Result<()> {
    if !(100.0..=1000.0).contains(&a.rate) {
        bail!("--rate {}: allowed 100 ..= 1000", a.rate);
    }
    if !(a.seconds > 0.0 && a.seconds <= 3600.0) {
        bail!("--seconds {}: allowed (0, 3600]", a.seconds);
    }
    let t_step = lhvp_io::load_planner(None)?.params.t_step_s;
    let steps = (a.seconds / t_step).ceil().max(1.0) as usize;
    let dir = PathBuf::from(format!("runs/bench-latency-{}-{}", a.rate, a.wakeup.name()));
    let hil = HilArgs {
        common: Common {
            scene: "linear".into(),
            path: "loop".into(),
            laps: 1,
            steps: Some(steps),
            robot: None,
            planner: None,
            prefix: "lhvp".into(),
            start_ns: None,
            candidates: None,
            tick_hz: a.rate,
            stop_at_poses: 0.0,
        },
        method: MethodArg(Method::Lhvp),
        out: Some(dir.clone()),
        kill_arm_after_s: None,
        inject_panic: None,
        inject_panic_after_s: 1.0,
        wakeup: a.wakeup,
        schedule: ScheduleArgs {
            schedule: lhvp_exec::Schedule::Pipelined,
            replan_deviation_rad: lhvp_exec::ExecConfig::default().replan_deviation_rad,
        },
        ping_hz: Some(1000.0),
        rt: !a.no_rt,
        coverage: crate::sim_cmd::CoverageArgs {
            registration_m: 0.05,
            sample_density: 1000.0,
            pixel_stride: 2,
            no_coverage: true,
        },
        json: false,
        foxglove: crate::patrol_args::FoxgloveArgs {
            foxglove: None,
            no_foxglove_channels: false,
        },
    };
    hil_cmd_inner(&hil)?;
    let lat_file = dir.join("latency.json");
    let text = std::fs::read_to_string(&lat_file)
        .with_context(|| format!("reading {}", lat_file.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text).context("latency.json")?;
    let period_us = 1e6 / a.rate;
    println!();
    println!(
        "latency at {} Hz (period {period_us:.0} us), wake-up: {}",
        a.rate, v["wakeup"]
    );
    let show = |name: &str, key: &str| {
        let p = &v[key];
        if p.is_null() {
            println!("{name:>28}: none");
        } else {
            println!(
                "{name:>28}: p50 {:.1} us  p99 {:.1} us  p99.9 {:.1} us  max {:.1} us  (n = {})",
                p["p50_us"].as_f64().unwrap_or(f64::NAN),
                p["p99_us"].as_f64().unwrap_or(f64::NAN),
                p["p999_us"].as_f64().unwrap_or(f64::NAN),
                p["max_us"].as_f64().unwrap_or(f64::NAN),
                p["count"]
            );
        }
    };
    show("tick jitter vs deadline", "tick_jitter");
    show("tick compute", "tick_compute");
    show("e2e joint state -> setpoint", "e2e_joint_state");
    show("e2e odometry -> setpoint", "e2e_odometry");
    show("iceoryx2 raw pub -> recv", "ipc_raw");
    println!(
        "{:>28}: {} (targets: jitter p99.9 < 200 us; e2e p99 < {:.0} us)",
        "deadline misses",
        v["deadline_misses"],
        period_us + 50.0
    );
    let out = a.out.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "runs/bench-latency-{}-{}.json",
            a.rate,
            a.wakeup.name()
        ))
    });
    std::fs::write(&out, text).with_context(|| format!("writing {}", out.display()))?;
    println!("wrote {}", out.display());
    Ok(())
}
