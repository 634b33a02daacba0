//! `lhvp mock-base` and `lhvp mock-arm`: the mock hardware as processes on
//! iceoryx2, each with the flags it takes.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use lhvp_hw::{MockArmConfig, MockBaseConfig};
use lhvp_runtime::ipc::{MockConfig, run_mock_arm, run_mock_base};
use lhvp_runtime::patrol::Patrol;

use crate::patrol_args::{Common, stop_flag};

/// The mock base as a process.
#[derive(Args)]
pub struct MockBaseArgs {
    #[command(flatten)]
    common: Common,
    /// Odometry rate, Hz.
    #[arg(long, default_value_t = 50.0)]
    rate_hz: f64,
}

/// The mock arm as a process.
#[derive(Args)]
pub struct MockArmArgs {
    #[command(flatten)]
    common: Common,
    /// Joint-state rate, Hz.
    #[arg(long, default_value_t = 100.0)]
    rate_hz: f64,
    /// Write the report (setpoints checked, violations) here.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Publish `<prefix>/bench/ping` at this rate, Hz.
    #[arg(long)]
    ping_hz: Option<f64>,
}

fn mock_cfg(
    common: &Common,
    patrol: &Patrol,
    rate_hz: f64,
    report: Option<PathBuf>,
    ping_hz: Option<f64>,
) -> Result<MockConfig> {
    if !(rate_hz > 0.0 && rate_hz <= 10_000.0) {
        bail!("--rate-hz {rate_hz}: allowed (0, 10000]");
    }
    Ok(MockConfig {
        prefix: common.prefix.clone(),
        start_ns: common.start_ns,
        rate_hz,
        max_s: common.patrol_s(patrol) + 120.0,
        report,
        tick_hz: common.tick_hz,
        ping_hz,
    })
}

pub fn mock_base(a: &MockBaseArgs) -> Result<()> {
    let patrol = a.common.patrol()?;
    let stop = stop_flag()?;
    let cfg = mock_cfg(&a.common, &patrol, a.rate_hz, None, None)?;
    let n = run_mock_base(&patrol, MockBaseConfig::default(), &cfg, &stop)?;
    println!("mock-base: {n} odometry messages published");
    Ok(())
}

pub fn mock_arm(a: &MockArmArgs) -> Result<()> {
    let patrol = a.common.patrol()?;
    let stop = stop_flag()?;
    let cfg = mock_cfg(&a.common, &patrol, a.rate_hz, a.report.clone(), a.ping_hz)?;
    let r = run_mock_arm(&patrol, MockArmConfig::default(), &cfg, &stop)?;
    println!(
        "mock-arm: {} setpoints checked, {} beyond a limit ({} refused, not followed), {} rejected ({}), {} gaps in their sequence or changes of writer, {} joint states published",
        r.setpoints_checked,
        r.violations.len(),
        r.refused,
        r.rejected,
        r.rejected_why,
        r.gaps,
        r.joint_states
    );
    if !r.violations.is_empty() {
        crate::output::check_failed!("{} setpoints broke a limit", r.violations.len());
    }
    Ok(())
}
