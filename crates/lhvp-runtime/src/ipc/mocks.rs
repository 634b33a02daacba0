//! The mock base and the mock arm as processes of their own, on the real
//! clock and the services of [`lhvp_msgs`].

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use lhvp_hw::{
    ArmDriver, MockArm, MockArmConfig, MockBase, MockBaseConfig, OdometrySource, TimeNs,
};
use lhvp_msgs::{JointSetpointMsg, JointStateMsg, OdometryMsg};
use serde::Serialize;

use super::{ARM_ROLE, BASE_ROLE, ipc};
use crate::bus::publish;
use crate::clock::sleep_until_ns;
use crate::patrol::{Patrol, RunError};
use crate::validate::{MAX_FUTURE_SKEW_NS, to_array};
use crate::{Bus, Validator, monotonic_ns};

/// How a mock process runs.
#[derive(Clone, Debug)]
pub struct MockConfig {
    /// Service prefix.
    pub prefix: String,
    /// Patrol start, monotonic ns.
    pub start_ns: Option<u64>,
    /// Publish rate, Hz.
    pub rate_hz: f64,
    /// Stop after this long, s.
    pub max_s: f64,
    /// Where the mock arm writes its report (setpoints checked, violations).
    pub report: Option<PathBuf>,
    /// Executor tick rate, Hz (the mock arm checks setpoints at this period).
    pub tick_hz: f64,
    /// (mock arm) Publish `<prefix>/bench/ping` at this rate, Hz, until the
    /// patrol starts.
    pub ping_hz: Option<f64>,
}

/// The mock base as a process: walks the patrol path at `v_base` on the
/// real clock and publishes odometry, until `stop` or `max_s`.
pub fn run_mock_base(
    patrol: &Patrol,
    base_cfg: MockBaseConfig,
    cfg: &MockConfig,
    stop: &AtomicUsize,
) -> Result<u64, RunError> {
    // The role first, before any node or service: one per prefix, atomically.
    let _role = crate::bus::claim_role(&cfg.prefix, BASE_ROLE).map_err(ipc)?;
    let bus = Bus::join(&cfg.prefix, BASE_ROLE).map_err(ipc)?;
    let p = bus
        .publisher::<OdometryMsg>(&bus.services().odometry())
        .map_err(ipc)?;
    let mut base = MockBase::new(
        patrol.path.clone(),
        patrol.base_config(MockBaseConfig {
            rate_hz: cfg.rate_hz,
            ..base_cfg
        }),
    );
    let t0 = cfg.start_ns.unwrap_or_else(monotonic_ns);
    let period = (1e9 / cfg.rate_hz) as u64;
    let mut deadline = monotonic_ns();
    let end = t0 + (cfg.max_s * 1e9) as u64;
    let mut sent = 0;
    let mut last_seq = None;
    while stop.load(Ordering::Acquire) == 0 && deadline < end {
        deadline += period;
        sleep_until_ns(deadline);
        let now = monotonic_ns();
        let t = TimeNs(now.saturating_sub(t0));
        if let Some(o) = base.poll(t)
            && last_seq != Some(o.seq)
        {
            last_seq = Some(o.seq);
            publish(
                &p,
                OdometryMsg {
                    seq: o.seq + 1,
                    stamp_ns: t0 + o.stamp.0,
                    x_m: o.pose.x_m,
                    y_m: o.pose.y_m,
                    yaw_rad: o.pose.yaw_rad,
                    v_mps: o.v_mps,
                    yaw_rate_rps: o.yaw_rate_rps,
                    publish_ns: monotonic_ns(),
                },
            )
            .map_err(ipc)?;
            sent += 1;
        }
    }
    Ok(sent)
}

/// The mock arm's report.
#[derive(Clone, Debug, Serialize)]
pub struct ArmReport {
    /// Setpoints received and checked.
    pub setpoints_checked: u64,
    /// Setpoints rejected by validation.
    pub rejected: u64,
    /// Of those: from the future, sequence or stamp backwards, other.
    pub rejected_why: String,
    /// Limit violations the independent checker found.
    pub violations: Vec<String>,
    /// Joint states published.
    pub joint_states: u64,
    /// Gaps in the setpoint sequence (setpoints lost on the way), and
    /// changes of writer.
    pub gaps: u64,
    /// Setpoints refused, not followed: beyond a limit, or, after a gap,
    /// not continuing from the arm's state (each also a violation).
    pub refused: u64,
}

/// The mock arm as a process: takes every setpoint in order, tracks it,
/// checks it with the independent checker, publishes joint state at its
/// rate; on `stop` writes its report.
pub fn run_mock_arm(
    patrol: &Patrol,
    arm_cfg: MockArmConfig,
    cfg: &MockConfig,
    stop: &AtomicUsize,
) -> Result<ArmReport, RunError> {
    // The role first, before any node or service: one per prefix, atomically.
    let _role = crate::bus::claim_role(&cfg.prefix, ARM_ROLE).map_err(ipc)?;
    let bus = Bus::join(&cfg.prefix, ARM_ROLE).map_err(ipc)?;
    let s = bus.services().clone();
    let sub = bus
        .subscriber::<JointSetpointMsg>(&s.joint_setpoint())
        .map_err(ipc)?;
    let p = bus
        .publisher::<JointStateMsg>(&s.joint_state())
        .map_err(ipc)?;
    let ping = match cfg.ping_hz {
        Some(_) => Some(
            bus.publisher::<lhvp_msgs::PingMsg>(&s.ping())
                .map_err(ipc)?,
        ),
        None => None,
    };
    let ping_period = cfg.ping_hz.map(|h| (1e9 / h) as u64).unwrap_or(u64::MAX);
    let mut next_ping = monotonic_ns();
    let mut ping_seq = 0;
    let limits = &patrol.robot.robot.limits;
    let dof = limits.len();
    let mut arm = MockArm::new(
        limits,
        patrol.q_start,
        MockArmConfig {
            rate_hz: cfg.rate_hz,
            setpoint_dt_s: 1.0 / cfg.tick_hz,
            ..arm_cfg
        },
    );
    let mut v = Validator::new(dof, MAX_FUTURE_SKEW_NS);
    let t0 = cfg.start_ns.unwrap_or_else(monotonic_ns);
    let end = t0 + (cfg.max_s * 1e9) as u64;
    let mut seq = 0u64;
    let mut last_state = None;
    let mut last_sp: Option<(u128, u64)> = None;
    let mut report_err = None;
    while stop.load(Ordering::Acquire) == 0 && monotonic_ns() < end {
        let now = monotonic_ns();
        let t = TimeNs(now.saturating_sub(t0));
        // Every setpoint, in order: the checker differentiates the sequence.
        loop {
            match sub.receive() {
                Ok(Some(m)) => {
                    let from = m.header().publisher_id().value();
                    // Against the clock read now: a setpoint published after
                    // `now` (this process preempted or stopped meanwhile) is
                    // not from the future.
                    if let Ok(sp) = v.from_source(from).setpoint(&m, monotonic_ns()) {
                        // A gap in the sequence, or another writer (whose
                        // sequence says nothing of this one's): the next
                        // setpoint must continue from the arm's state.
                        match last_sp {
                            Some((id, s)) if id == from && m.seq > s + 1 => arm.gap(m.seq - s - 1),
                            Some((id, s)) if id != from || m.seq != s + 1 => arm.gap(0),
                            _ => {}
                        }
                        last_sp = Some((from, m.seq));
                        arm.send(t, &sp);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    report_err = Some(format!("{e:?}"));
                    break;
                }
            }
        }
        if let Some(j) = arm.poll(t)
            && last_state != Some(j.seq)
        {
            last_state = Some(j.seq);
            seq += 1;
            let _ = publish(
                &p,
                JointStateMsg {
                    seq,
                    stamp_ns: t0 + j.stamp.0,
                    n_joints: dof as u32,
                    reserved: 0,
                    q: to_array(&j.q),
                    qd: to_array(&j.qd),
                    publish_ns: monotonic_ns(),
                },
            );
        }
        if let Some(pp) = &ping
            && monotonic_ns() >= next_ping
            && monotonic_ns() < t0
        {
            ping_seq += 1;
            let _ = publish(
                pp,
                lhvp_msgs::PingMsg {
                    seq: ping_seq,
                    publish_ns: monotonic_ns(),
                },
            );
            next_ping += ping_period;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    let report = ArmReport {
        setpoints_checked: arm.received(),
        rejected: v.rejected().total(),
        rejected_why: format!("{:?}", v.rejected()),
        violations: arm.violations().iter().map(|x| format!("{x:?}")).collect(),
        joint_states: seq,
        gaps: arm.gaps(),
        refused: arm.refused(),
    };
    if let Some(f) = &cfg.report {
        let json = serde_json::to_string_pretty(&report)
            .map_err(|e| RunError::Failed(format!("{}: {e}", f.display())))?;
        std::fs::write(f, json + "\n").map_err(RunError::io(f.display()))?;
    }
    if let Some(e) = report_err {
        return Err(RunError::Failed(format!("receiving setpoints: {e}")));
    }
    Ok(report)
}
