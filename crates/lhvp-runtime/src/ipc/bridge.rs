//! The message bridge between the tick and iceoryx2: the latest valid
//! odometry and joint state in (validated, stamped relative to the
//! patrol's start), the setpoint, camera trigger and status out. It runs
//! on the tick: no allocation, no lock, no wait.

use lhvp_exec::executor::{ExecOutput, Executor, Trigger};
use lhvp_exec::telemetry::Latency;
use lhvp_hw::{JointState, Odometry, TimeNs};
use lhvp_motion::Setpoint;
use lhvp_msgs::{JointSetpointMsg, JointStateMsg, OdometryMsg, StatusMsg, TriggerMsg};

use crate::bus::{Pub, Sub, latest_from, publish};
use crate::patrol::RunError;
use crate::validate::{MAX_FUTURE_SKEW_NS, to_array};
use crate::{Bus, Validator, monotonic_ns};

use super::ipc;

/// One stream in: its subscriber, its validator and its latest valid
/// sample.
struct Inbound<T: Copy + std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static, V> {
    sub: Sub<T>,
    validator: Validator,
    last: Option<V>,
    /// When the latest sample was published, CLOCK_MONOTONIC ns.
    publish_ns: u64,
    /// A sample came since the last setpoint.
    fresh: bool,
    /// Setpoint publish minus the publish of the newest sample it used.
    e2e: Latency,
}

impl<T: Copy + std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static, V> Inbound<T, V> {
    fn new(sub: Sub<T>, dof: usize) -> Self {
        Self {
            sub,
            validator: Validator::new(dof, MAX_FUTURE_SKEW_NS),
            last: None,
            publish_ns: 0,
            fresh: false,
            e2e: Latency::new(),
        }
    }

    /// Take the newest sample, if it is valid; a receive error is counted.
    fn read(
        &mut self,
        receive_errors: &mut u64,
        check: impl FnOnce(&mut Validator, &T, u64) -> Option<V>,
        publish_ns: impl FnOnce(&T) -> u64,
    ) {
        match latest_from(&self.sub) {
            Ok(Some((m, from))) => {
                // Validated against the clock read after it was received (a
                // sample published after the wake-up is not from the future,
                // however long the tick was preempted in between).
                if let Some(v) = check(self.validator.from_source(from), &m, monotonic_ns()) {
                    self.last = Some(v);
                    self.publish_ns = publish_ns(&m);
                    self.fresh = true;
                }
            }
            Ok(None) => {}
            Err(_) => *receive_errors += 1,
        }
    }

    /// A setpoint went out at `sent`: its latency from this stream's
    /// newest sample, if that came since the last one (samples from before
    /// the patrol's start `t0` were waiting, not in flight).
    fn sent(&mut self, sent: u64, t0: u64) {
        if self.fresh && self.publish_ns >= t0 {
            self.e2e.record(sent.saturating_sub(self.publish_ns));
        }
        self.fresh = false;
    }
}

/// The executor's side of the services.
pub(super) struct Bridge {
    odom: Inbound<OdometryMsg, Odometry>,
    joints: Inbound<JointStateMsg, JointState>,
    setpoint: Pub<JointSetpointMsg>,
    status: Pub<StatusMsg>,
    trigger: Pub<TriggerMsg>,
    dof: usize,
    /// The patrol's start, CLOCK_MONOTONIC ns.
    pub t0: u64,
    /// Setpoints sent.
    pub seq: u64,
    /// The last setpoint sent: a brake after a panic starts from it.
    pub last_sent: Option<JointSetpointMsg>,
    /// Receive errors from iceoryx2 on the subscribers.
    pub receive_errors: u64,
}

impl Bridge {
    /// Open the executor's publishers and subscribers on `bus`.
    pub fn open(bus: &Bus, dof: usize) -> Result<Self, RunError> {
        let s = bus.services();
        Ok(Self {
            setpoint: bus
                .publisher::<JointSetpointMsg>(&s.joint_setpoint())
                .map_err(ipc)?,
            status: bus.publisher::<StatusMsg>(&s.status()).map_err(ipc)?,
            trigger: bus.publisher::<TriggerMsg>(&s.trigger()).map_err(ipc)?,
            odom: Inbound::new(bus.subscriber(&s.odometry()).map_err(ipc)?, 0),
            joints: Inbound::new(bus.subscriber(&s.joint_state()).map_err(ipc)?, dof),
            dof,
            t0: 0,
            seq: 0,
            last_sent: None,
            receive_errors: 0,
        })
    }

    /// The setpoint publisher (the brake after a panic writes on it).
    pub fn setpoint_publisher(&self) -> &Pub<JointSetpointMsg> {
        &self.setpoint
    }

    /// The latest valid odometry and joint state at a tick that woke at
    /// `wake`, in time relative to the start; a stamp after the wake-up is
    /// taken as the tick's now.
    pub fn read(&mut self, wake: u64) -> (Option<Odometry>, Option<JointState>) {
        let t0 = self.t0;
        let rel = |ns: u64| TimeNs(ns.min(wake).saturating_sub(t0));
        let errors = &mut self.receive_errors;
        self.odom.read(
            errors,
            |v, m, now| {
                v.odometry(m, now).ok().map(|mut o| {
                    o.stamp = rel(o.stamp.0);
                    o
                })
            },
            |m| m.publish_ns,
        );
        self.joints.read(
            errors,
            |v, m, now| {
                v.joint_state(m, now).ok().map(|mut j| {
                    j.stamp = rel(j.stamp.0);
                    j
                })
            },
            |m| m.publish_ns,
        );
        (self.odom.last, self.joints.last)
    }

    /// Send the setpoint `sp`, stamped `now_abs`.
    pub fn send_setpoint(&mut self, sp: &Setpoint, now_abs: u64) {
        self.seq += 1;
        let msg = JointSetpointMsg {
            seq: self.seq,
            stamp_ns: now_abs,
            n_joints: self.dof as u32,
            reserved: 0,
            q: to_array(&sp.q),
            qd: to_array(&sp.qd),
            qdd: to_array(&sp.qdd),
            odom_publish_ns: self.odom.publish_ns,
            joints_publish_ns: self.joints.publish_ns,
            fresh: self.odom.fresh as u32 | (self.joints.fresh as u32) << 1,
            reserved2: 0,
        };
        let _ = publish(&self.setpoint, msg);
        self.last_sent = Some(msg);
        let sent = monotonic_ns();
        self.odom.sent(sent, self.t0);
        self.joints.sent(sent, self.t0);
    }

    /// Send tick `k`'s camera trigger, if it has one.
    pub fn send_trigger(&self, out: &ExecOutput, k: u64, now_abs: u64) {
        if out.trigger == Trigger::None {
            return;
        }
        let _ = publish(
            &self.trigger,
            TriggerMsg {
                seq: k,
                stamp_ns: now_abs,
                kind: if out.trigger == Trigger::View { 1 } else { 2 },
                step: out.view.map(|v| v.step as u32).unwrap_or(0),
            },
        );
    }

    /// Send the status after tick `k`.
    pub fn send_status(&self, out: &ExecOutput, exec: &Executor, k: u64, now_abs: u64) {
        let c = exec.counters();
        let _ = publish(
            &self.status,
            StatusMsg {
                seq: k,
                stamp_ns: now_abs,
                tick: k,
                mode: out.core.mode as u8,
                hold: out.core.hold as u8,
                fault: out.core.fault as u8,
                finished: exec.finished() as u8,
                step: out.step as u32,
                views_on_time: c.views_on_time as u32,
                views_late: c.views_late as u32,
                views_missed: (c.views_not_adopted + c.views_overtaken) as u32,
                adopted: exec.core().counters().adopted as u32,
                late_plans: c.late_plans as u32,
                rejected: self.rejected().iter().sum::<u64>() as u32,
                reserved: 0,
            },
        );
    }

    /// Payloads rejected by validation: odometry, joint state.
    pub fn rejected(&self) -> [u64; 2] {
        [
            self.odom.validator.rejected().total(),
            self.joints.validator.rejected().total(),
        ]
    }

    /// Times each writer restarted: odometry, joint state.
    pub fn restarts(&self) -> [u64; 2] {
        [
            self.odom.validator.restarts(),
            self.joints.validator.restarts(),
        ]
    }

    /// The end-to-end latencies: odometry, joint state.
    pub fn e2e(&self) -> [&Latency; 2] {
        [&self.odom.e2e, &self.joints.e2e]
    }
}
