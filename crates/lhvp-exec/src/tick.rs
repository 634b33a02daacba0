//! The tick: inputs in, one setpoint out, deterministic.

use lhvp_hw::{JointState, Odometry, TimeNs};
use lhvp_kin::{JointLimits, JointVec};
use lhvp_motion::{Brake, SampledTrajectory, Setpoint, SetpointChecker};

/// When the executor plans each view.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Schedule {
    /// While the arm travels to the view before it, from the committed
    /// configuration there; the motion starts at that view's capture, so
    /// the arm has the whole step.
    Pipelined,
    /// At each step boundary, from the setpoint a planning budget ahead
    /// (the paper's executor): the arm has the step less the budget.
    AtBoundary,
}

impl Schedule {
    /// Every schedule.
    pub const ALL: [Schedule; 2] = [Schedule::Pipelined, Schedule::AtBoundary];

    /// Its name in configs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Schedule::Pipelined => "pipelined",
            Schedule::AtBoundary => "at-boundary",
        }
    }

    /// The planning budget as a fraction of `T_step` when none is given:
    /// at a boundary it is taken from the arm's time (0.2, the paper's
    /// split); pipelined, the plan for a view runs beside the motion to the
    /// one before it and is needed a step after its request, so half the
    /// step leaves the other half for a capture that comes late.
    pub fn default_budget_fraction(self) -> f64 {
        match self {
            Schedule::Pipelined => 0.5,
            Schedule::AtBoundary => 0.2,
        }
    }

    /// The schedule of a name, if there is one.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// Executor settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExecConfig {
    /// Tick rate, Hz (100 ..= 1000).
    pub tick_hz: f64,
    /// Odometry older than this puts the executor in Holding, ns.
    pub odom_timeout_ns: u64,
    /// Joint state older than this puts the executor in Holding, ns.
    pub joints_timeout_ns: u64,
    /// No joint state for this long means the driver is dead: Faulted, ns.
    pub driver_dead_ns: u64,
    /// Camera stream trigger rate, Hz.
    pub camera_rate_hz: f64,
    /// Relative tolerance of the outgoing setpoint check.
    pub check_tolerance: f64,
    /// How long the arm may rest at a reached view with no new trajectory
    /// before the executor holds for want of a plan, ns. Resting at a view
    /// until the next one is adopted is normal operation.
    pub dwell_timeout_ns: u64,
    /// The base farther than this from the path: Holding
    /// ([`HoldReason::BaseOffPath`]), m.
    pub max_lateral_m: f64,
    /// Progress along the path faster than this between two odometry
    /// messages (plus 5 cm of noise) is a jump: the message is not taken
    /// and the executor holds ([`HoldReason::BaseJump`]), m/s.
    pub max_base_speed_mps: f64,
    /// When each view is planned.
    pub schedule: Schedule,
    /// Pipelined: a view captured with the measured arm farther than this
    /// from its commanded setpoint (the committed configuration, or past it
    /// on the stop after a pass-through; largest joint difference) drops
    /// the plan made from the committed one and replans from the measured
    /// capture, rad.
    pub replan_deviation_rad: f64,
}

impl Default for ExecConfig {
    fn default() -> Self {
        Self {
            tick_hz: 500.0,
            odom_timeout_ns: 100_000_000,
            joints_timeout_ns: 50_000_000,
            driver_dead_ns: 500_000_000,
            camera_rate_hz: 10.0,
            check_tolerance: 0.01,
            dwell_timeout_ns: 3_000_000_000,
            max_lateral_m: 1.0,
            max_base_speed_mps: 2.0,
            schedule: Schedule::Pipelined,
            replan_deviation_rad: 0.05,
        }
    }
}

impl ExecConfig {
    /// Tick period, ns.
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.tick_hz).round() as u64
    }
}

/// The supervisor's mode (in a run's summary: `init`, `ready`, `running`,
/// `holding`, `faulted`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// No valid joint state yet.
    Init,
    /// Inputs valid, at rest, waiting for a trajectory.
    Ready,
    /// Streaming a trajectory.
    Running,
    /// Braking to, or holding at, rest until inputs are valid and a new
    /// trajectory is adopted.
    Holding,
    /// Latched until [`Core::reset`]: the arm is braked to rest with the
    /// jerk-limited brake from the last setpoint sent, then nothing more is
    /// streamed.
    Faulted,
}

/// Why the executor holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HoldReason {
    /// Not holding.
    None,
    /// Odometry is missing or too old.
    StaleOdometry,
    /// Joint state is too old.
    StaleJoints,
    /// An input was rejected (non-finite, wrong size, sequence backwards,
    /// stamped in the future).
    InvalidInput,
    /// The arm rested at its last view for longer than the dwell timeout
    /// and no new trajectory was adopted.
    NoPlan,
    /// Shutting down: braking to rest, nothing new adopted.
    Shutdown,
    /// The base is farther from the path than `max_lateral_m`.
    BaseOffPath,
    /// The odometry moved the base along the path faster than it can walk.
    BaseJump,
    /// The base's process died (the liveness watch): holding until a new
    /// writer of odometry appears.
    BaseDead,
}

/// Why the executor faulted (in a run's summary: `none`,
/// `limit_violation`, `driver_dead`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultReason {
    /// Not faulted.
    None,
    /// A setpoint about to leave broke a limit; it was not sent.
    LimitViolation,
    /// No joint state for longer than the driver timeout.
    DriverDead,
}

/// What the tick gets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickInput {
    /// Now, from the runtime's clock.
    pub now: TimeNs,
    /// The latest odometry received, if any.
    pub odom: Option<Odometry>,
    /// The latest joint state received, if any.
    pub joints: Option<JointState>,
    /// The runtime's liveness watch found the arm driver's process dead
    /// (a subscriber is never told its publisher died): Faulted at once.
    pub driver_dead: bool,
    /// The liveness watch found the base's process (the writer of
    /// odometry) dead: Holding until a new one writes.
    pub base_dead: bool,
    /// A clean shutdown was asked for (SIGINT/SIGTERM): stop with a
    /// jerk-limited brake and stay at rest.
    pub stop: bool,
}

/// What the tick gives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickOutput {
    /// Tick index.
    pub tick: u64,
    /// Mode after this tick.
    pub mode: Mode,
    /// Why it holds, if it does.
    pub hold: HoldReason,
    /// Why it faulted, if it did.
    pub fault: FaultReason,
    /// The setpoint; sent only when `publish`.
    pub setpoint: Setpoint,
    /// Send the setpoint to the driver.
    pub publish: bool,
    /// The setpoint reached the view of the adopted trajectory this tick:
    /// its end, or for a pass-through the sample at which the arm passes
    /// the view ([`SampledTrajectory::pass_index`]).
    pub arrived: bool,
    /// A camera stream frame is due this tick.
    pub stream_trigger: bool,
}

/// Counters the tick keeps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Odometry messages rejected.
    pub odom_rejected: u64,
    /// Joint states rejected.
    pub joints_rejected: u64,
    /// Ticks spent holding.
    pub holding_ticks: u64,
    /// Trajectories adopted.
    pub adopted: u64,
    /// Trajectories refused at adoption (not starting where the arm is).
    pub refused: u64,
    /// Fault-brake steps the checker refused (streaming then ended there;
    /// 0 unless the state braked from was already beyond a limit).
    pub brake_refused: u64,
}

fn is_at_rest(sp: &Setpoint) -> bool {
    sp.qd.as_slice().iter().all(|v| *v == 0.0) && sp.qdd.as_slice().iter().all(|v| *v == 0.0)
}

/// The executor's tick state machine.
pub struct Core {
    cfg: ExecConfig,
    limits: Vec<JointLimits>,
    checker: SetpointChecker,
    mode: Mode,
    hold: HoldReason,
    fault: FaultReason,
    tick: u64,
    setpoint: Setpoint,
    last_odom_seq: Option<u64>,
    last_joints_seq: Option<u64>,
    last_joints_at: Option<TimeNs>,
    traj: SampledTrajectory,
    traj_start: u64,
    traj_done: bool,
    /// The setpoint has reached the trajectory's view (its end, or the
    /// sample a pass-through passes it at): set no later than `traj_done`.
    traj_passed: bool,
    traj_end: u64,
    next: SampledTrajectory,
    next_start: Option<u64>,
    stream_every: u64,
    counters: Counters,
    brake_done: bool,
    base_check: Result<(), HoldReason>,
}

impl Core {
    /// A core for an arm with these limits, trajectories of up to
    /// `max_trajectory_s`. Allocates its buffers here, once.
    pub fn new(cfg: ExecConfig, limits: &[JointLimits], max_trajectory_s: f64) -> Self {
        let dt = 1.0 / cfg.tick_hz;
        let dofs = limits.len();
        Self {
            checker: SetpointChecker::new(limits, dt, cfg.check_tolerance),
            limits: limits.to_vec(),
            mode: Mode::Init,
            hold: HoldReason::None,
            fault: FaultReason::None,
            tick: 0,
            setpoint: Setpoint::at_rest(JointVec::zeros(dofs)),
            last_odom_seq: None,
            last_joints_seq: None,
            last_joints_at: None,
            traj: SampledTrajectory::with_capacity(dt, max_trajectory_s),
            traj_start: 0,
            traj_done: true,
            traj_passed: true,
            traj_end: 0,
            next: SampledTrajectory::with_capacity(dt, max_trajectory_s),
            next_start: None,
            stream_every: (cfg.tick_hz / cfg.camera_rate_hz).round().max(1.0) as u64,
            cfg,
            counters: Counters::default(),
            brake_done: false,
            base_check: Ok(()),
        }
    }

    /// The mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Why it faulted (`None` when it did not).
    pub fn fault(&self) -> FaultReason {
        self.fault
    }

    /// The counters.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The last commanded setpoint (the state a new trajectory must start from).
    pub fn setpoint(&self) -> &Setpoint {
        &self.setpoint
    }

    /// True when the setpoint has reached the adopted trajectory's view
    /// (the arm has been commanded all the way to it): it rests at the end,
    /// or for a pass-through has passed the view.
    pub fn at_end(&self) -> bool {
        self.traj_passed && matches!(self.mode, Mode::Running | Mode::Holding)
    }

    /// The adopted trajectory.
    pub fn trajectory(&self) -> &SampledTrajectory {
        &self.traj
    }

    /// The tick at which the adopted trajectory comes to rest (its last
    /// sample): where a trajectory planned from its end may be adopted.
    pub fn rest_tick(&self) -> u64 {
        self.traj_start + self.traj.len().saturating_sub(1) as u64
    }

    /// The adopted trajectory's last sample, at rest (the commanded
    /// setpoint when there is none).
    pub fn rest_setpoint(&self) -> Setpoint {
        self.traj.at(usize::MAX).copied().unwrap_or(self.setpoint)
    }

    /// The next tick's index.
    pub fn next_tick(&self) -> u64 {
        self.tick
    }

    /// Off the tick: the slot to write the next trajectory into. Its first
    /// sample must be the setpoint the current trajectory commands at the
    /// adoption tick.
    pub fn next_slot(&mut self) -> &mut SampledTrajectory {
        self.next_start = None;
        &mut self.next
    }

    /// The setpoint the current trajectory commands at `tick` (where a
    /// trajectory adopted then must start).
    pub fn setpoint_at(&self, tick: u64) -> Setpoint {
        if self.mode == Mode::Running && !self.traj_done {
            self.traj
                .at((tick.saturating_sub(self.traj_start)) as usize)
                .copied()
                .unwrap_or(self.setpoint)
        } else {
            self.setpoint
        }
    }

    /// Adopt the trajectory in [`Core::next_slot`] at tick `at` (deterministic
    /// whatever the planner's timing).
    pub fn adopt_at(&mut self, at: u64) {
        self.next_start = Some(at);
    }

    /// What the base supervision (off the core: it needs the path) found
    /// for the next tick's odometry: `Ok`, or why to hold.
    pub fn set_base_check(&mut self, check: Result<(), HoldReason>) {
        self.base_check = check;
    }

    /// The base supervision's last verdict.
    pub fn base_check(&self) -> Result<(), HoldReason> {
        self.base_check
    }

    /// Leave Faulted: back to Init, waiting for valid inputs.
    pub fn reset(&mut self) {
        self.mode = Mode::Init;
        self.fault = FaultReason::None;
        self.hold = HoldReason::None;
        self.traj_done = true;
        self.traj_passed = true;
        self.next_start = None;
        self.brake_done = false;
        self.checker.reset();
    }

    fn odom_ok(&mut self, now: TimeNs, o: &Option<Odometry>) -> Result<(), HoldReason> {
        let Some(o) = o else {
            return Err(HoldReason::StaleOdometry);
        };
        if self.last_odom_seq != Some(o.seq) {
            let valid = o.pose.x_m.is_finite()
                && o.pose.y_m.is_finite()
                && o.pose.yaw_rad.is_finite()
                && o.v_mps.is_finite()
                && o.stamp <= now
                && self.last_odom_seq.is_none_or(|s| o.seq > s);
            if !valid {
                self.counters.odom_rejected += 1;
                return Err(HoldReason::InvalidInput);
            }
            self.last_odom_seq = Some(o.seq);
        }
        if now.since(o.stamp) > self.cfg.odom_timeout_ns {
            return Err(HoldReason::StaleOdometry);
        }
        Ok(())
    }

    fn joints_ok(&mut self, now: TimeNs, j: &Option<JointState>) -> Result<(), HoldReason> {
        let Some(j) = j else {
            return Err(HoldReason::StaleJoints);
        };
        if self.last_joints_seq != Some(j.seq) {
            let valid = j.q.len() == self.limits.len()
                && j.qd.len() == self.limits.len()
                && j.q.is_finite()
                && j.qd.is_finite()
                && j.stamp <= now
                && self.last_joints_seq.is_none_or(|s| j.seq > s);
            if !valid {
                self.counters.joints_rejected += 1;
                return Err(HoldReason::InvalidInput);
            }
            self.last_joints_seq = Some(j.seq);
            // Liveness never goes backwards: an old-stamped sample does not
            // make a live driver look dead.
            self.last_joints_at = Some(self.last_joints_at.map_or(j.stamp, |t| t.max(j.stamp)));
        }
        if now.since(j.stamp) > self.cfg.joints_timeout_ns {
            return Err(HoldReason::StaleJoints);
        }
        Ok(())
    }

    /// One tick. Allocation-free.
    pub fn tick(&mut self, input: &TickInput) -> TickOutput {
        let tick = self.tick;
        self.tick += 1;
        let now = input.now;
        let mut arrived = false;

        if self.mode == Mode::Faulted {
            return self.fault_brake(tick);
        }
        let joints = self.joints_ok(now, &input.joints);
        // A driver that has not reported for too long is dead.
        let dead = input.driver_dead
            || match self.last_joints_at {
                Some(t) => now.since(t) > self.cfg.driver_dead_ns,
                None => false,
            };
        if dead && self.mode != Mode::Init {
            self.mode = Mode::Faulted;
            self.fault = FaultReason::DriverDead;
            return self.fault_brake(tick);
        }
        if self.mode == Mode::Init {
            match (joints, &input.joints) {
                (Ok(()), Some(j)) => {
                    self.setpoint = Setpoint::at_rest(j.q);
                    self.checker.reset();
                    self.mode = Mode::Ready;
                }
                _ => return self.output(tick, false, false),
            }
        }
        let odom = self.odom_ok(now, &input.odom);
        let base = if input.base_dead {
            Err(HoldReason::BaseDead)
        } else {
            self.base_check
        };
        let inputs = if input.stop {
            Err(HoldReason::Shutdown)
        } else {
            joints.and(odom).and(base)
        };

        // Adopt a prepared trajectory at its tick, if it starts where we are.
        if self.next_start == Some(tick) {
            self.next_start = None;
            // It must start in the state the current one commands now.
            let here = self.setpoint_at(tick);
            let starts_here = self.next.at(0).is_some_and(|s| {
                s.q.max_abs_diff(&here.q) < 1e-9
                    && s.qd.max_abs_diff(&here.qd) < 1e-9
                    && s.qdd.max_abs_diff(&here.qdd) < 1e-9
            });
            if starts_here && inputs.is_ok() {
                std::mem::swap(&mut self.traj, &mut self.next);
                self.traj_start = tick;
                self.traj_done = false;
                self.traj_passed = false;
                self.mode = Mode::Running;
                self.hold = HoldReason::None;
                self.counters.adopted += 1;
            } else {
                self.counters.refused += 1;
            }
        }

        let mut next = self.setpoint;
        match (self.mode, inputs) {
            (Mode::Running, Ok(())) => {
                let k = (tick - self.traj_start) as usize;
                if let Some(s) = self.traj.at(k) {
                    next = *s;
                }
                if k >= self.traj.pass_index() && !self.traj_passed {
                    self.traj_passed = true;
                    arrived = true;
                }
                if k + 1 >= self.traj.len() && !self.traj_done {
                    self.traj_done = true;
                    self.traj_end = tick;
                }
            }
            (Mode::Running, Err(reason)) | (Mode::Holding, Err(reason)) => {
                self.mode = Mode::Holding;
                self.hold = reason;
                Brake::step(&self.limits, &mut next, 1.0 / self.cfg.tick_hz);
            }
            (Mode::Holding, Ok(())) | (Mode::Ready, _) => {
                // At rest (or braking to it) until a trajectory is adopted.
                Brake::step(&self.limits, &mut next, 1.0 / self.cfg.tick_hz);
                if self.mode == Mode::Ready {
                    self.hold = inputs.err().unwrap_or(HoldReason::None);
                } else if self.hold != HoldReason::NoPlan {
                    // Holding with valid inputs again: the input problem is
                    // over (the patrol's next step may be planned); only the
                    // want of a plan remains a reason.
                    self.hold = HoldReason::None;
                }
            }
            _ => {}
        }
        // At the view for too long with nothing new adopted: hold there.
        let dwell_ns = (tick - self.traj_end) * self.cfg.period_ns();
        if self.mode == Mode::Running && self.traj_done && dwell_ns > self.cfg.dwell_timeout_ns {
            self.mode = Mode::Holding;
            self.hold = HoldReason::NoPlan;
        }
        if self.mode == Mode::Holding {
            self.counters.holding_ticks += 1;
        }
        // Nothing leaves that breaks a limit: the bad setpoint is dropped and
        // the brake starts from the last one sent.
        if self.checker.check(&next).is_some() {
            self.mode = Mode::Faulted;
            self.fault = FaultReason::LimitViolation;
            self.checker.resume_from(&self.setpoint);
            return self.fault_brake(tick);
        }
        self.setpoint = next;
        self.output(tick, true, arrived)
    }

    /// Faulted: one brake step from the last setpoint sent, checked like any
    /// other, until every joint is at rest; then silence. A brake step the
    /// checker refuses (it cannot happen from a state within the limits) ends
    /// streaming at once, since nothing better can be sent.
    fn fault_brake(&mut self, tick: u64) -> TickOutput {
        if self.brake_done || is_at_rest(&self.setpoint) {
            self.brake_done = true;
            return self.output(tick, false, false);
        }
        let mut next = self.setpoint;
        Brake::step(&self.limits, &mut next, 1.0 / self.cfg.tick_hz);
        if self.checker.check(&next).is_some() {
            self.brake_done = true;
            self.counters.brake_refused += 1;
            return self.output(tick, false, false);
        }
        self.setpoint = next;
        self.output(tick, true, false)
    }

    fn output(&self, tick: u64, publish: bool, arrived: bool) -> TickOutput {
        TickOutput {
            tick,
            mode: self.mode,
            hold: self.hold,
            fault: self.fault,
            setpoint: self.setpoint,
            publish,
            arrived,
            stream_trigger: publish && tick.is_multiple_of(self.stream_every),
        }
    }
}
