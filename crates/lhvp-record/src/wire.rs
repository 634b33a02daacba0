//! The recording's binary encoding: little-endian, fixed field order, every
//! `f64` as its exact bits (NaN included), so that a replay reads back the
//! very values the tick saw and compares what it computes byte for byte.
//!
//! Layout rules: integers are `u64` (tags and counts `u8`/`u32`), floats
//! are `f64` bits, an `Option` is a `u8` tag (0 none, 1 some) then the
//! value, a joint vector is a `u8` length then that many `f64`, an enum is
//! a `u8` tag (its declaration order). Types are written field by field in
//! declaration order.

use lhvp_hw::{JointState, Odometry, TimeNs};
use lhvp_kin::{JointDynamics, JointLimits, JointVec, MAX_DOF};
use lhvp_motion::Setpoint;
use lhvp_world::{BasePath, Pose2};

use lhvp_exec::executor::{
    CommittedView, Delivery, ExecOutput, ExecutedView, PlanRequest, PlanStatus, Trigger, ViewEvent,
    ViewOutcome,
};
use lhvp_exec::tick::{ExecConfig, FaultReason, HoldReason, Mode, Schedule, TickInput, TickOutput};

/// A payload that does not decode.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{what} at byte {at}: {why}")]
pub struct WireError {
    /// What was being read.
    pub what: &'static str,
    /// Byte offset.
    pub at: usize,
    /// What was wrong.
    pub why: &'static str,
}

/// Writes values.
pub struct Enc<'a>(pub &'a mut Vec<u8>);

/// Reads values.
pub struct Dec<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl Enc<'_> {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
}

impl<'a> Dec<'a> {
    /// Read from `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        Self { buf, pos: 0 }
    }
    /// Bytes read so far.
    pub fn pos(&self) -> usize {
        self.pos
    }
    /// True when everything was read.
    pub fn done(&self) -> bool {
        self.pos == self.buf.len()
    }
    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }
    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], WireError> {
        if self.buf.len() - self.pos < n {
            return Err(WireError {
                what,
                at: self.pos,
                why: "payload ends early",
            });
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn u8(&mut self, what: &'static str) -> Result<u8, WireError> {
        Ok(self.take(1, what)?[0])
    }
    fn u64(&mut self, what: &'static str) -> Result<u64, WireError> {
        let mut b = [0u8; 8];
        b.copy_from_slice(self.take(8, what)?);
        Ok(u64::from_le_bytes(b))
    }
    fn f64(&mut self, what: &'static str) -> Result<f64, WireError> {
        Ok(f64::from_bits(self.u64(what)?))
    }
    fn bad(&self, what: &'static str, why: &'static str) -> WireError {
        WireError {
            what,
            at: self.pos,
            why,
        }
    }
}

/// A type with a recording encoding.
pub trait Wire: Sized {
    /// Append the encoding.
    fn put(&self, e: &mut Enc<'_>);
    /// Read one back.
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError>;
}

impl Wire for u64 {
    fn put(&self, e: &mut Enc<'_>) {
        e.u64(*self);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        d.u64("u64")
    }
}

impl Wire for f64 {
    fn put(&self, e: &mut Enc<'_>) {
        e.f64(*self);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        d.f64("f64")
    }
}

impl Wire for bool {
    fn put(&self, e: &mut Enc<'_>) {
        e.u8(*self as u8);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        match d.u8("bool")? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(d.bad("bool", "not 0 or 1")),
        }
    }
}

impl<T: Wire> Wire for Option<T> {
    fn put(&self, e: &mut Enc<'_>) {
        match self {
            None => e.u8(0),
            Some(v) => {
                e.u8(1);
                v.put(e);
            }
        }
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        match d.u8("option tag")? {
            0 => Ok(None),
            1 => Ok(Some(T::get(d)?)),
            _ => Err(d.bad("option tag", "not 0 or 1")),
        }
    }
}

impl Wire for JointVec {
    fn put(&self, e: &mut Enc<'_>) {
        e.u8(self.len() as u8);
        for v in self.as_slice() {
            e.f64(*v);
        }
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        let n = d.u8("joint count")? as usize;
        if n > MAX_DOF {
            return Err(d.bad("joint count", "more joints than MAX_DOF"));
        }
        let mut v = JointVec::zeros(n);
        for x in v.as_mut_slice() {
            *x = d.f64("joint value")?;
        }
        Ok(v)
    }
}

impl Wire for TimeNs {
    fn put(&self, e: &mut Enc<'_>) {
        e.u64(self.0);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        Ok(TimeNs(d.u64("time")?))
    }
}

impl Wire for Pose2 {
    fn put(&self, e: &mut Enc<'_>) {
        e.f64(self.x_m);
        e.f64(self.y_m);
        e.f64(self.yaw_rad);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        Ok(Pose2 {
            x_m: d.f64("pose x")?,
            y_m: d.f64("pose y")?,
            yaw_rad: d.f64("pose yaw")?,
        })
    }
}

impl Wire for Setpoint {
    fn put(&self, e: &mut Enc<'_>) {
        self.q.put(e);
        self.qd.put(e);
        self.qdd.put(e);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        Ok(Setpoint {
            q: JointVec::get(d)?,
            qd: JointVec::get(d)?,
            qdd: JointVec::get(d)?,
        })
    }
}

impl Wire for Odometry {
    fn put(&self, e: &mut Enc<'_>) {
        e.u64(self.seq);
        self.stamp.put(e);
        self.pose.put(e);
        e.f64(self.v_mps);
        e.f64(self.yaw_rate_rps);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        Ok(Odometry {
            seq: d.u64("odometry seq")?,
            stamp: TimeNs::get(d)?,
            pose: Pose2::get(d)?,
            v_mps: d.f64("odometry v")?,
            yaw_rate_rps: d.f64("odometry yaw rate")?,
        })
    }
}

impl Wire for JointState {
    fn put(&self, e: &mut Enc<'_>) {
        e.u64(self.seq);
        self.stamp.put(e);
        self.q.put(e);
        self.qd.put(e);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        Ok(JointState {
            seq: d.u64("joint state seq")?,
            stamp: TimeNs::get(d)?,
            q: JointVec::get(d)?,
            qd: JointVec::get(d)?,
        })
    }
}

impl Wire for TickInput {
    fn put(&self, e: &mut Enc<'_>) {
        self.now.put(e);
        self.odom.put(e);
        self.joints.put(e);
        self.driver_dead.put(e);
        self.base_dead.put(e);
        self.stop.put(e);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        Ok(TickInput {
            now: TimeNs::get(d)?,
            odom: Option::get(d)?,
            joints: Option::get(d)?,
            driver_dead: bool::get(d)?,
            base_dead: bool::get(d)?,
            stop: bool::get(d)?,
        })
    }
}

macro_rules! wire_enum {
    ($t:ty, $what:literal, [$($v:path),+ $(,)?]) => {
        impl Wire for $t {
            fn put(&self, e: &mut Enc<'_>) {
                let all = [$($v),+];
                let i = all.iter().position(|x| x == self).unwrap_or(0);
                e.u8(i as u8);
            }
            fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
                let all = [$($v),+];
                let i = d.u8($what)? as usize;
                all.get(i).copied().ok_or_else(|| d.bad($what, "unknown tag"))
            }
        }
    };
}

wire_enum!(
    Mode,
    "mode",
    [
        Mode::Init,
        Mode::Ready,
        Mode::Running,
        Mode::Holding,
        Mode::Faulted
    ]
);
wire_enum!(
    HoldReason,
    "hold reason",
    [
        HoldReason::None,
        HoldReason::StaleOdometry,
        HoldReason::StaleJoints,
        HoldReason::InvalidInput,
        HoldReason::NoPlan,
        HoldReason::Shutdown,
        HoldReason::BaseOffPath,
        HoldReason::BaseJump,
        HoldReason::BaseDead
    ]
);
wire_enum!(
    FaultReason,
    "fault reason",
    [
        FaultReason::None,
        FaultReason::LimitViolation,
        FaultReason::DriverDead
    ]
);
wire_enum!(
    Delivery,
    "delivery",
    [
        Delivery::None,
        Delivery::Accepted,
        Delivery::Late,
        Delivery::Stale,
        Delivery::Empty
    ]
);
wire_enum!(
    Trigger,
    "trigger",
    [Trigger::None, Trigger::View, Trigger::Stream]
);
wire_enum!(
    PlanStatus,
    "plan status",
    [
        PlanStatus::Planned,
        PlanStatus::PathEnd,
        PlanStatus::MotionFailed
    ]
);

impl Wire for TickOutput {
    fn put(&self, e: &mut Enc<'_>) {
        e.u64(self.tick);
        self.mode.put(e);
        self.hold.put(e);
        self.fault.put(e);
        self.setpoint.put(e);
        self.publish.put(e);
        self.arrived.put(e);
        self.stream_trigger.put(e);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        Ok(TickOutput {
            tick: d.u64("tick")?,
            mode: Mode::get(d)?,
            hold: HoldReason::get(d)?,
            fault: FaultReason::get(d)?,
            setpoint: Setpoint::get(d)?,
            publish: bool::get(d)?,
            arrived: bool::get(d)?,
            stream_trigger: bool::get(d)?,
        })
    }
}

impl Wire for ExecutedView {
    fn put(&self, e: &mut Enc<'_>) {
        e.u64(self.step as u64);
        self.base.put(e);
        self.q.put(e);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        Ok(ExecutedView {
            step: d.u64("view step")? as usize,
            base: Pose2::get(d)?,
            q: JointVec::get(d)?,
        })
    }
}

impl Wire for CommittedView {
    fn put(&self, e: &mut Enc<'_>) {
        e.u64(self.step as u64);
        self.q.put(e);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        Ok(CommittedView {
            step: d.u64("committed step")? as usize,
            q: JointVec::get(d)?,
        })
    }
}

impl Wire for PlanRequest {
    fn put(&self, e: &mut Enc<'_>) {
        e.u64(self.id);
        e.u64(self.step as u64);
        e.u64(self.at_tick);
        self.start.put(e);
        self.base.put(e);
        e.f64(self.progress_m);
        self.executed.put(e);
        self.ahead_of.put(e);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        Ok(PlanRequest {
            id: d.u64("request id")?,
            step: d.u64("request step")? as usize,
            at_tick: d.u64("request tick")?,
            start: Setpoint::get(d)?,
            base: Pose2::get(d)?,
            progress_m: d.f64("request progress")?,
            executed: Option::get(d)?,
            ahead_of: Option::get(d)?,
        })
    }
}

impl Wire for ViewEvent {
    fn put(&self, e: &mut Enc<'_>) {
        e.u64(self.step as u64);
        match self.outcome {
            ViewOutcome::OnTime => e.u8(0),
            ViewOutcome::Late { ticks } => {
                e.u8(1);
                e.u64(ticks);
            }
            ViewOutcome::NotAdopted => e.u8(2),
            ViewOutcome::Overtaken => e.u8(3),
        }
        e.f64(self.q_err_rad);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        let step = d.u64("view step")? as usize;
        let outcome = match d.u8("view outcome")? {
            0 => ViewOutcome::OnTime,
            1 => ViewOutcome::Late {
                ticks: d.u64("late ticks")?,
            },
            2 => ViewOutcome::NotAdopted,
            3 => ViewOutcome::Overtaken,
            _ => return Err(d.bad("view outcome", "unknown tag")),
        };
        Ok(ViewEvent {
            step,
            outcome,
            q_err_rad: d.f64("view error")?,
        })
    }
}

impl Wire for ExecOutput {
    fn put(&self, e: &mut Enc<'_>) {
        self.core.put(e);
        e.f64(self.progress_m);
        e.u64(self.step as u64);
        self.request.put(e);
        self.delivery.put(e);
        self.view.put(e);
        self.settled.put(e);
        self.trigger.put(e);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        Ok(ExecOutput {
            core: TickOutput::get(d)?,
            progress_m: d.f64("progress")?,
            step: d.u64("step")? as usize,
            request: Option::get(d)?,
            delivery: Delivery::get(d)?,
            view: Option::get(d)?,
            settled: Option::get(d)?,
            trigger: Trigger::get(d)?,
        })
    }
}

impl Wire for ExecConfig {
    fn put(&self, e: &mut Enc<'_>) {
        e.f64(self.tick_hz);
        e.u64(self.odom_timeout_ns);
        e.u64(self.joints_timeout_ns);
        e.u64(self.driver_dead_ns);
        e.f64(self.camera_rate_hz);
        e.f64(self.check_tolerance);
        e.u64(self.dwell_timeout_ns);
        e.f64(self.max_lateral_m);
        e.f64(self.max_base_speed_mps);
        e.u64((self.schedule == Schedule::Pipelined) as u64);
        e.f64(self.replan_deviation_rad);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        Ok(ExecConfig {
            tick_hz: d.f64("tick_hz")?,
            odom_timeout_ns: d.u64("odom_timeout_ns")?,
            joints_timeout_ns: d.u64("joints_timeout_ns")?,
            driver_dead_ns: d.u64("driver_dead_ns")?,
            camera_rate_hz: d.f64("camera_rate_hz")?,
            check_tolerance: d.f64("check_tolerance")?,
            dwell_timeout_ns: d.u64("dwell_timeout_ns")?,
            max_lateral_m: d.f64("max_lateral_m")?,
            max_base_speed_mps: d.f64("max_base_speed_mps")?,
            schedule: match d.u64("schedule")? {
                0 => Schedule::AtBoundary,
                1 => Schedule::Pipelined,
                _ => return Err(d.bad("schedule", "not 0 or 1")),
            },
            replan_deviation_rad: d.f64("replan_deviation_rad")?,
        })
    }
}

impl Wire for JointLimits {
    fn put(&self, e: &mut Enc<'_>) {
        e.f64(self.lower);
        e.f64(self.upper);
        e.f64(self.dynamics.max_velocity);
        e.f64(self.dynamics.max_acceleration);
        e.f64(self.dynamics.max_jerk);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        Ok(JointLimits {
            lower: d.f64("lower limit")?,
            upper: d.f64("upper limit")?,
            dynamics: JointDynamics {
                max_velocity: d.f64("max velocity")?,
                max_acceleration: d.f64("max acceleration")?,
                max_jerk: d.f64("max jerk")?,
            },
        })
    }
}

/// Everything needed to rebuild the executor for a replay.
#[derive(Clone, Debug, PartialEq)]
pub struct ExecInit {
    /// Executor settings.
    pub cfg: ExecConfig,
    /// Joint limits.
    pub limits: Vec<JointLimits>,
    /// Longest trajectory the buffers hold, s.
    pub max_trajectory_s: f64,
    /// The base path.
    pub path: BasePath,
    /// Arc lengths of its base poses, m.
    pub pose_s: Vec<f64>,
    /// Ticks from a request to its adoption.
    pub budget_ticks: u64,
}

impl ExecInit {
    /// Check what a recording's init says before anything is built from it
    /// (a replay sizes its buffers from these): every value finite and in
    /// the range a run could have written. The first bad field, by name.
    pub fn validate(&self) -> Result<(), String> {
        let c = &self.cfg;
        let finite_pos = |what: &str, v: f64, max: f64| {
            if v.is_finite() && v > 0.0 && v <= max {
                Ok(())
            } else {
                Err(format!("{what} {v}: allowed > 0 and ≤ {max}"))
            }
        };
        if !(100.0..=1000.0).contains(&c.tick_hz) {
            return Err(format!("tick_hz {}: allowed 100 ..= 1000", c.tick_hz));
        }
        finite_pos("camera_rate_hz", c.camera_rate_hz, c.tick_hz)?;
        finite_pos("max_lateral_m", c.max_lateral_m, 1e6)?;
        finite_pos("max_base_speed_mps", c.max_base_speed_mps, 1e6)?;
        if !(c.replan_deviation_rad.is_finite()
            && (0.0..=std::f64::consts::TAU).contains(&c.replan_deviation_rad))
        {
            return Err(format!(
                "replan_deviation_rad {}: allowed 0 ..= 2π",
                c.replan_deviation_rad
            ));
        }
        if !(c.check_tolerance.is_finite() && (0.0..=1.0).contains(&c.check_tolerance)) {
            return Err(format!(
                "check_tolerance {}: allowed 0 ..= 1",
                c.check_tolerance
            ));
        }
        for (what, ns) in [
            ("odom_timeout_ns", c.odom_timeout_ns),
            ("joints_timeout_ns", c.joints_timeout_ns),
            ("driver_dead_ns", c.driver_dead_ns),
            ("dwell_timeout_ns", c.dwell_timeout_ns),
        ] {
            if ns == 0 || ns > 3_600_000_000_000 {
                return Err(format!("{what} {ns}: allowed 1 ns ..= 1 h"));
            }
        }
        if self.limits.is_empty() {
            return Err("no joint limits".into());
        }
        for (i, l) in self.limits.iter().enumerate() {
            let d = &l.dynamics;
            if !(l.lower.is_finite() && l.upper.is_finite() && l.lower < l.upper) {
                return Err(format!("joint {i}: limits {} .. {}", l.lower, l.upper));
            }
            finite_pos(&format!("joint {i} max velocity"), d.max_velocity, 1e3)?;
            finite_pos(
                &format!("joint {i} max acceleration"),
                d.max_acceleration,
                1e4,
            )?;
            finite_pos(&format!("joint {i} max jerk"), d.max_jerk, 1e6)?;
        }
        // The trajectory buffers hold this many seconds at the tick rate.
        finite_pos("max_trajectory_s", self.max_trajectory_s, 600.0)?;
        if self.path.points_m.len() < 2
            || self
                .path
                .points_m
                .iter()
                .any(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err("the path: at least two finite points".into());
        }
        let len = self.path.length_m();
        if !len.is_finite() {
            return Err("the path's length is not finite".into());
        }
        if self.pose_s.is_empty()
            || self.pose_s.iter().any(|s| !s.is_finite())
            || self.pose_s.windows(2).any(|w| w[1] < w[0])
        {
            return Err("base poses: finite arc lengths, increasing".into());
        }
        if self.budget_ticks == 0 || self.budget_ticks > 10_000_000 {
            return Err(format!(
                "budget_ticks {}: allowed 1 ..= 10^7",
                self.budget_ticks
            ));
        }
        Ok(())
    }
}

fn put_vec<T: Wire>(v: &[T], e: &mut Enc<'_>) {
    e.u64(v.len() as u64);
    for x in v {
        x.put(e);
    }
}

fn get_vec<T: Wire>(d: &mut Dec<'_>, what: &'static str, max: usize) -> Result<Vec<T>, WireError> {
    let n = d.u64(what)? as usize;
    if n > max {
        return Err(d.bad(what, "count too large"));
    }
    // Every element takes at least one byte: a count the payload cannot
    // hold is refused before anything is allocated for it.
    if n > d.remaining() {
        return Err(d.bad(what, "count beyond the payload"));
    }
    let mut v = Vec::with_capacity(n);
    for _ in 0..n {
        v.push(T::get(d)?);
    }
    Ok(v)
}

impl Wire for ExecInit {
    fn put(&self, e: &mut Enc<'_>) {
        self.cfg.put(e);
        put_vec(&self.limits, e);
        e.f64(self.max_trajectory_s);
        e.u64(self.path.name.len() as u64);
        e.0.extend_from_slice(self.path.name.as_bytes());
        e.u64(self.path.points_m.len() as u64);
        for p in &self.path.points_m {
            e.f64(p[0]);
            e.f64(p[1]);
        }
        put_vec(&self.pose_s, e);
        e.u64(self.budget_ticks);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        let cfg = ExecConfig::get(d)?;
        let limits = get_vec(d, "joint count", MAX_DOF)?;
        let max_trajectory_s = d.f64("max trajectory")?;
        let n = d.u64("path name length")? as usize;
        let name = String::from_utf8(d.take(n, "path name")?.to_vec())
            .map_err(|_| d.bad("path name", "not UTF-8"))?;
        let n = d.u64("path points")? as usize;
        if n > 1_000_000 {
            return Err(d.bad("path points", "count too large"));
        }
        if n > d.remaining() / 16 {
            return Err(d.bad("path points", "count beyond the payload"));
        }
        let mut points_m = Vec::with_capacity(n);
        for _ in 0..n {
            points_m.push([d.f64("path x")?, d.f64("path y")?]);
        }
        Ok(ExecInit {
            cfg,
            limits,
            max_trajectory_s,
            path: BasePath { name, points_m },
            pose_s: get_vec(d, "pose count", 10_000_000)?,
            budget_ticks: d.u64("budget ticks")?,
        })
    }
}

/// A delivered plan as recorded: what the tick was handed.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanRecord {
    /// The request it answers.
    pub request: u64,
    /// Adoption tick.
    pub at_tick: u64,
    /// Outcome.
    pub status: PlanStatus,
    /// Committed view's step.
    pub step: usize,
    /// Its joint configuration.
    pub target: JointVec,
    /// Trajectory duration, s.
    pub duration_s: f64,
    /// Trajectory samples.
    pub samples: Vec<Setpoint>,
    /// The sample at which it reaches its view (the last, unless it
    /// passes through the view).
    pub pass_index: u64,
}

impl Wire for PlanRecord {
    fn put(&self, e: &mut Enc<'_>) {
        e.u64(self.request);
        e.u64(self.at_tick);
        self.status.put(e);
        e.u64(self.step as u64);
        self.target.put(e);
        e.f64(self.duration_s);
        put_vec(&self.samples, e);
        e.u64(self.pass_index);
    }
    fn get(d: &mut Dec<'_>) -> Result<Self, WireError> {
        Ok(PlanRecord {
            request: d.u64("plan request")?,
            at_tick: d.u64("plan tick")?,
            status: PlanStatus::get(d)?,
            step: d.u64("plan step")? as usize,
            target: JointVec::get(d)?,
            duration_s: d.f64("plan duration")?,
            samples: get_vec(d, "plan samples", 10_000_000)?,
            pass_index: d.u64("plan view sample")?,
        })
    }
}

/// Encode into a fresh buffer.
pub fn to_bytes<T: Wire>(v: &T) -> Vec<u8> {
    let mut b = Vec::new();
    v.put(&mut Enc(&mut b));
    b
}

/// Decode a whole payload.
pub fn from_bytes<T: Wire>(b: &[u8], what: &'static str) -> Result<T, WireError> {
    let mut d = Dec::new(b);
    let v = T::get(&mut d)?;
    if !d.done() {
        return Err(d.bad(what, "trailing bytes"));
    }
    Ok(v)
}
