//! The executor's tick: the [`Core`] plus what ties it to the patrol —
//! progress along the base path, the exchange with the planner worker, and
//! the account of every committed view.
//!
//! One [`Executor::tick`] per period, on the tick thread. It allocates
//! nothing, locks nothing, never blocks and never logs: a plan arrives as a
//! preallocated [`PlanResult`] the runtime hands in, and a request leaves as
//! a plain value in [`ExecOutput::request`] that the runtime pushes to the
//! worker without waiting.
//!
//! The step timeline, for base poses `P_0 … P_{N-1}` at arc lengths
//! `s_0 … s_{N-1}`:
//! - when the tracked progress reaches `s_k` (a *step boundary*), the tick
//!   requests the next views from the measured state, naming in advance the
//!   tick at which the result will be adopted: `budget_ticks` later;
//! - the worker plans the window, and the motion to its first view from the
//!   setpoint the tick will command at that adoption tick;
//! - the tick adopts it there (the core refuses a trajectory that does not
//!   start in the state it commands then); a result that arrives after its
//!   adoption tick is late: it is dropped and counted, and the arm stays at
//!   the view it has;
//! - when progress reaches `s_{k+1}`, the view committed for `k + 1` is due:
//!   on time if the arm has arrived, late if it arrives after, missed if it
//!   was never adopted or the next boundary comes first.
//!
//! Pipelined ([`Schedule::Pipelined`], the default), the next view is
//! planned while the arm travels to the one before it:
//! - when a trajectory to view `k` is adopted, the tick requests view
//!   `k + 1` from the committed configuration of `k`, at rest
//!   ([`PlanRequest::ahead_of`]); the worker counts view `k` as seen as
//!   planned;
//! - at the capture of view `k` (on time or late) that plan is adopted on
//!   the next tick, so the motion to `k + 1` has the whole step; if it has
//!   not arrived yet it is adopted the tick it does;
//! - a capture with the measured arm farther than
//!   [`ExecConfig::replan_deviation_rad`] from its commanded setpoint (the
//!   committed configuration) drops it and replans at once from the measured capture (counted in
//!   [`ExecCounters::replans`]), as does a capture with nothing on its way;
//! - the first view, and any step boundary with nothing planned for the
//!   next view (after a hold, a late or empty plan), is planned at the
//!   boundary as above.
//!
//! With pass-through views (the planner's `pass_through`), a view's
//! motion passes it as the base arrives, moving under the blur limit, and
//! comes to rest after it
//! ([`SampledTrajectory::pass_index`](lhvp_motion::SampledTrajectory::pass_index)):
//! the arm is at the view once the setpoint passes it (on time if that is
//! before the base arrives, else late, captured at the pass), and the
//! pipelined plan after it starts where the arm comes to rest, adopted at
//! the capture or once the stop is done, whichever is later.

use lhvp_hw::{JointState, Odometry, TimeNs};
use lhvp_kin::{JointLimits, JointVec};
use lhvp_motion::{SampledTrajectory, Setpoint};
use lhvp_world::{BasePath, PathIndex, Pose2};

use crate::tick::{Core, ExecConfig, HoldReason, Mode, Schedule, TickInput, TickOutput};

/// How far back and ahead of the tracked progress odometry is projected
/// onto the path, m. Wide enough for any honest motion in one odometry
/// period and for localization noise; narrow enough that a path crossing
/// itself is not mistaken for a jump.
const TRACK_BACK_M: f64 = 0.25;
const TRACK_AHEAD_M: f64 = 1.0;
/// Odometry noise a progress jump is allowed beyond the base's top speed.
const JUMP_NOISE_M: f64 = 0.05;

/// What the tick asks of the planner worker at a step boundary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanRequest {
    /// Request number, from 0.
    pub id: u64,
    /// The base pose just reached.
    pub step: usize,
    /// The tick at which the result will be adopted.
    pub at_tick: u64,
    /// The setpoint the tick will command at `at_tick`: where the motion to
    /// the next view must start.
    pub start: Setpoint,
    /// Measured base pose.
    pub base: Pose2,
    /// Tracked arc length along the path, m.
    pub progress_m: f64,
    /// The view executed since the previous request, if any, so the worker
    /// knows what has really been seen.
    pub executed: Option<ExecutedView>,
    /// Pipelined: the committed view the arm is on its way to. The worker
    /// plans the view after it (counting this one as seen, as planned),
    /// with the motion from `start`, the arm at rest there. `None`: plan
    /// the view after `progress_m` from `start`.
    pub ahead_of: Option<CommittedView>,
}

/// A view committed to and not yet taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommittedView {
    /// Its step.
    pub step: usize,
    /// Its joint configuration.
    pub q: JointVec,
}

/// A view as executed: where the base and the arm really were when it was
/// taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExecutedView {
    /// Its step.
    pub step: usize,
    /// Measured base pose.
    pub base: Pose2,
    /// Measured joint positions.
    pub q: JointVec,
}

/// What the worker made of a request.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlanStatus {
    /// A view and the motion to it.
    Planned,
    /// The window is empty: the path ends.
    PathEnd,
    /// The motion to the view could not be computed.
    MotionFailed,
}

/// A planner result: a preallocated buffer passed between the worker and
/// the tick and reused, so that the exchange allocates nothing.
#[derive(Debug)]
pub struct PlanResult {
    /// The request it answers.
    pub request: u64,
    /// Its adoption tick (the request's).
    pub at_tick: u64,
    /// Outcome.
    pub status: PlanStatus,
    /// Step of the committed view (valid when `Planned`).
    pub step: usize,
    /// Joint configuration of the committed view.
    pub target: JointVec,
    /// The sampled motion to it (valid when `Planned`).
    pub traj: SampledTrajectory,
}

impl PlanResult {
    /// An empty result with room for trajectories of `max_trajectory_s`.
    pub fn with_capacity(dt_s: f64, max_trajectory_s: f64) -> Self {
        Self {
            request: 0,
            at_tick: 0,
            status: PlanStatus::PathEnd,
            step: 0,
            target: JointVec::zeros(0),
            traj: SampledTrajectory::with_capacity(dt_s, max_trajectory_s),
        }
    }
}

/// What became of a committed view when it fell due.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewOutcome {
    /// The arm was there when the base reached the view's pose.
    OnTime,
    /// The arm arrived this many ticks after the base reached the pose.
    Late {
        /// Ticks late.
        ticks: u64,
    },
    /// No trajectory to it was adopted (the plan was late, refused, or
    /// the executor was holding).
    NotAdopted,
    /// The base reached the next pose before the arm arrived.
    Overtaken,
}

/// A view falling due.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewEvent {
    /// Its step.
    pub step: usize,
    /// What became of it.
    pub outcome: ViewOutcome,
    /// Largest joint error of the measured state against the view, rad
    /// (NaN when there is none).
    pub q_err_rad: f64,
}

/// A camera frame to keep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Trigger {
    /// None this tick.
    None,
    /// A planned view.
    View,
    /// A stream frame at the camera rate.
    Stream,
}

/// What became of a result handed to the tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Delivery {
    /// None this tick.
    None,
    /// Prepared for adoption at its tick.
    Accepted,
    /// Arrived after its adoption tick; dropped.
    Late,
    /// Not for the outstanding request; dropped.
    Stale,
    /// No view or no motion; nothing to adopt.
    Empty,
}

/// What the executor tick gives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExecOutput {
    /// The core's output (mode, setpoint, publish, …).
    pub core: TickOutput,
    /// Tracked arc length, m.
    pub progress_m: f64,
    /// Last step boundary reached.
    pub step: usize,
    /// A request to push to the worker.
    pub request: Option<PlanRequest>,
    /// What became of the result handed in.
    pub delivery: Delivery,
    /// The view that fell due this tick (the base reached its pose).
    pub view: Option<ViewEvent>,
    /// An earlier view settled this tick: it arrived late, or the base
    /// reached the next pose first.
    pub settled: Option<ViewEvent>,
    /// The camera frame to keep.
    pub trigger: Trigger,
}

impl ExecOutput {
    /// The view taken this tick, as executed (the measured base and arm),
    /// if one was.
    pub fn executed(&self, input: &TickInput) -> Option<ExecutedView> {
        if self.trigger != Trigger::View {
            return None;
        }
        let (o, j) = (input.odom?, input.joints?);
        let step = [self.settled, self.view]
            .into_iter()
            .flatten()
            .filter(|v| matches!(v.outcome, ViewOutcome::OnTime | ViewOutcome::Late { .. }))
            .map(|v| v.step)
            .next_back()?;
        Some(ExecutedView {
            step,
            base: o.pose,
            q: j.q,
        })
    }
}

/// Counters of the patrol.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ExecCounters {
    /// Requests issued.
    pub requests: u64,
    /// Results accepted for adoption.
    pub accepted: u64,
    /// Results that arrived after their adoption tick.
    pub late_plans: u64,
    /// Results with no view or no motion.
    pub empty_plans: u64,
    /// Views reached on time.
    pub views_on_time: u64,
    /// Views reached late (after the base reached their pose).
    pub views_late: u64,
    /// Views never adopted.
    pub views_not_adopted: u64,
    /// Views overtaken by the next base pose.
    pub views_overtaken: u64,
    /// Step boundaries at which no request could be issued (one was
    /// outstanding, or the executor was faulted).
    pub requests_skipped: u64,
    /// Pipelined plans adopted at the capture of the view before them.
    pub pipelined: u64,
    /// Pipelined plans dropped because the measured capture deviated from
    /// the committed view beyond the threshold (each replanned at once).
    pub replans: u64,
}

/// The base pose of this tick's odometry (NaN without one).
/// What the phases of one tick share.
struct Now<'a> {
    tick: u64,
    input: &'a TickInput,
    /// The core's output this tick.
    core: TickOutput,
    /// The arm's measured joints (the last finite ones).
    q_meas: Option<JointVec>,
    /// The measured base pose (NaN without odometry).
    base: Pose2,
}

fn measured_base(input: &TickInput) -> Pose2 {
    input.odom.map(|o| o.pose).unwrap_or(Pose2 {
        x_m: f64::NAN,
        y_m: f64::NAN,
        yaw_rad: f64::NAN,
    })
}

#[derive(Clone, Copy, Debug)]
struct Commit {
    step: usize,
    target: JointVec,
}

/// The executor's tick state.
pub struct Executor {
    core: Core,
    path: BasePath,
    index: PathIndex,
    max_lateral_m: f64,
    max_base_speed_mps: f64,
    last_odom: Option<(u64, TimeNs)>,
    last_taken: Option<TimeNs>,
    lateral_m: f64,
    pose_s: Vec<f64>,
    budget_ticks: u64,
    progress_m: f64,
    step: Option<usize>,
    next_id: u64,
    pending: Option<(u64, u64)>,
    prepared: Option<(u64, Commit)>,
    commit: Option<Commit>,
    due: Option<(usize, u64)>,
    executed: Option<ExecutedView>,
    last_joints: Option<JointVec>,
    counters: ExecCounters,
    pipeline: bool,
    replan_deviation_rad: f64,
    /// The step an outstanding pipelined request plans.
    ahead: Option<usize>,
    /// A pipelined plan received, its trajectory in the core's next slot,
    /// waiting for the capture of the view before it.
    staged: Option<Commit>,
    /// A view captured whose pipelined successor has not arrived yet.
    waiting: Option<usize>,
}

impl Executor {
    /// An executor for an arm with these limits, walking `path` with base
    /// poses at arc lengths `pose_s` (increasing, from 0), adopting plans
    /// `budget_ticks` after each request. Allocates its buffers here, once.
    pub fn new(
        cfg: ExecConfig,
        limits: &[JointLimits],
        max_trajectory_s: f64,
        path: BasePath,
        pose_s: Vec<f64>,
        budget_ticks: u64,
    ) -> Self {
        Self {
            core: Core::new(cfg, limits, max_trajectory_s),
            index: PathIndex::new(&path),
            max_lateral_m: cfg.max_lateral_m,
            max_base_speed_mps: cfg.max_base_speed_mps,
            last_odom: None,
            last_taken: None,
            lateral_m: 0.0,
            path,
            pose_s,
            budget_ticks: budget_ticks.max(1),
            progress_m: 0.0,
            step: None,
            next_id: 0,
            pending: None,
            prepared: None,
            commit: None,
            due: None,
            executed: None,
            last_joints: None,
            counters: ExecCounters::default(),
            pipeline: cfg.schedule == Schedule::Pipelined,
            replan_deviation_rad: cfg.replan_deviation_rad,
            ahead: None,
            staged: None,
            waiting: None,
        }
    }

    /// The core.
    pub fn core(&self) -> &Core {
        &self.core
    }

    /// The core, to reset it after a fault.
    pub fn core_mut(&mut self) -> &mut Core {
        &mut self.core
    }

    /// The counters.
    pub fn counters(&self) -> ExecCounters {
        self.counters
    }

    /// The outstanding request and its adoption tick, if any.
    pub fn pending(&self) -> Option<(u64, u64)> {
        self.pending
    }

    /// True when the outstanding request's adoption tick has come: the
    /// runtime hands its result over now (or, on the real clock, whenever
    /// it arrives after; it is late then).
    pub fn plan_due(&self) -> bool {
        self.pending
            .is_some_and(|(_, at)| at <= self.core.next_tick())
    }

    /// The path.
    pub fn path(&self) -> &BasePath {
        &self.path
    }

    /// True once the last base pose is reached and its view accounted for.
    pub fn finished(&self) -> bool {
        self.step.is_some_and(|k| k + 1 >= self.pose_s.len()) && self.due.is_none()
    }

    /// Progress along the path, m (arc length; it only goes forward).
    pub fn progress_m(&self) -> f64 {
        self.progress_m
    }

    /// The base's distance from the path at the last odometry, m.
    pub fn lateral_m(&self) -> f64 {
        self.lateral_m
    }

    /// Progress along the path from a new odometry message, and the base
    /// supervision the core applies this tick: off the path, or a jump
    /// along it faster than the base can walk, holds (and the message does
    /// not move progress). Cost: the path's segments in the tracking
    /// window, whatever the path's length.
    fn track(&mut self, odom: &Option<Odometry>) -> Result<(), HoldReason> {
        let Some(o) = odom else { return Ok(()) };
        if !(o.pose.x_m.is_finite() && o.pose.y_m.is_finite()) {
            return Ok(());
        }
        if self.last_odom.is_some_and(|(seq, _)| seq == o.seq) {
            // The same message as last tick: the verdict stands.
            return self.core.base_check();
        }
        let (s, d) = self.index.project_between(
            o.pose.x_m,
            o.pose.y_m,
            self.progress_m - TRACK_BACK_M,
            self.progress_m + TRACK_AHEAD_M,
        );
        self.lateral_m = d;
        // Against the last message taken: while messages are refused the
        // time grows, so a base that really went on is taken up again.
        let dt_s = self
            .last_taken
            .map(|t| o.stamp.since(t) as f64 * 1e-9)
            .unwrap_or(f64::INFINITY);
        self.last_odom = Some((o.seq, o.stamp));
        let verdict = if d > self.max_lateral_m {
            Err(HoldReason::BaseOffPath)
        } else if s - self.progress_m > self.max_base_speed_mps * dt_s + JUMP_NOISE_M {
            Err(HoldReason::BaseJump)
        } else {
            Ok(())
        };
        if verdict.is_ok() {
            self.last_taken = Some(o.stamp);
            // Progress only goes forward: noise does not walk it back.
            if s > self.progress_m {
                self.progress_m = s;
            }
        }
        verdict
    }

    fn measured_q(&self, j: &Option<JointState>) -> Option<JointVec> {
        j.filter(|j| j.q.is_finite())
            .map(|j| j.q)
            .or(self.last_joints)
    }

    fn settle(
        &mut self,
        step: usize,
        outcome: ViewOutcome,
        q: Option<JointVec>,
        base: Pose2,
    ) -> ViewEvent {
        let q_err_rad = match (q, self.commit) {
            (Some(q), Some(c)) if c.step == step => q.max_abs_diff(&c.target),
            _ => f64::NAN,
        };
        match outcome {
            ViewOutcome::OnTime => self.counters.views_on_time += 1,
            ViewOutcome::Late { .. } => self.counters.views_late += 1,
            ViewOutcome::NotAdopted => self.counters.views_not_adopted += 1,
            ViewOutcome::Overtaken => self.counters.views_overtaken += 1,
        }
        if matches!(outcome, ViewOutcome::OnTime | ViewOutcome::Late { .. })
            && let Some(q) = q
        {
            self.executed = Some(ExecutedView { step, base, q });
        }
        ViewEvent {
            step,
            outcome,
            q_err_rad,
        }
    }

    /// One tick. `delivery` is a result the runtime took from the worker
    /// since the last tick; the executor swaps its trajectory out (the
    /// buffer handed back holds the old one, for reuse). Allocation-free.
    pub fn tick(&mut self, input: &TickInput, delivery: Option<&mut PlanResult>) -> ExecOutput {
        let tick = self.core.next_tick();
        let mut delivered = Delivery::None;
        if let Some(r) = delivery {
            delivered = self.receive(tick, r);
        }
        let adopted_before = self.core.counters().adopted;
        // A dead base's last odometry moves nothing.
        let base = if input.base_dead {
            Err(HoldReason::BaseDead)
        } else {
            self.track(&input.odom)
        };
        self.core.set_base_check(base);
        let core = self.core.tick(input);
        let mut request = self.on_adoption(tick, input, adopted_before);
        if let Some(j) = input.joints.filter(|j| j.q.is_finite()) {
            self.last_joints = Some(j.q);
        }
        let n = Now {
            tick,
            input,
            core,
            q_meas: self.measured_q(&input.joints),
            base: measured_base(input),
        };
        let mut settled = self.settle_due(&n, delivered);
        let view = self.at_boundary(&n, &mut settled, &mut request);
        self.after_capture(&n, [view, settled], delivered, &mut request);
        let taken = |v: Option<ViewEvent>| {
            v.is_some_and(|v| matches!(v.outcome, ViewOutcome::OnTime | ViewOutcome::Late { .. }))
        };
        let trigger = if taken(view) || taken(settled) {
            Trigger::View
        } else if core.stream_trigger {
            Trigger::Stream
        } else {
            Trigger::None
        };
        ExecOutput {
            core,
            progress_m: self.progress_m,
            step: self.step.unwrap_or(0),
            request,
            delivery: delivered,
            view,
            settled,
            trigger,
        }
    }

    /// A trajectory the core adopted this tick: its view is committed and,
    /// pipelined, the view after it requested. A prepared trajectory the
    /// core refused at its tick is dropped.
    fn on_adoption(
        &mut self,
        tick: u64,
        input: &TickInput,
        adopted_before: u64,
    ) -> Option<PlanRequest> {
        let mut request = None;
        if self.core.counters().adopted > adopted_before
            && let Some((_, c)) = self.prepared.take()
        {
            self.commit = Some(c);
            // Pipelined: the view after it is planned while the arm travels,
            // from where the arm comes to rest (at the view, or after it
            // for a pass-through).
            if self.pipeline && c.step + 1 < self.pose_s.len() && self.pending.is_none() {
                // (A motion to rest ends at its target, up to Ruckig's
                // rounding: the target itself keeps the plans exact.)
                let start = if self.core.trajectory().passes_through() {
                    self.core.rest_setpoint()
                } else {
                    Setpoint::at_rest(c.target)
                };
                request = Some(self.request(
                    tick,
                    c.step,
                    start,
                    input,
                    Some(CommittedView {
                        step: c.step,
                        q: c.target,
                    }),
                ));
            }
        }
        if self
            .prepared
            .is_some_and(|(at, _)| at <= tick && self.core.counters().adopted == adopted_before)
        {
            // Refused at its tick (the core counts it): it is gone.
            self.prepared = None;
        }
        request
    }

    /// A view that fell due and is still outstanding: settled when its plan
    /// came late or empty, when the arm arrives late, or when a hold cut
    /// the last view's trajectory short.
    fn settle_due(&mut self, n: &Now<'_>, delivered: Delivery) -> Option<ViewEvent> {
        let mut settled = None;

        // The plan a view that fell due was waiting for came late or empty:
        // nothing will take the arm there (without this, the last view of a
        // patrol would wait, and the patrol not finish, for ever).
        if matches!(delivered, Delivery::Late | Delivery::Empty)
            && let Some((k, _)) = self.due
            && self.commit.is_none_or(|c| c.step != k)
        {
            self.due = None;
            settled = Some(self.settle(k, ViewOutcome::NotAdopted, n.q_meas, n.base));
        }

        // A late view arrives.
        if let Some((k, since)) = self.due
            && n.core.arrived
            && self.commit.is_some_and(|c| c.step == k)
        {
            self.due = None;
            settled = Some(self.settle(
                k,
                ViewOutcome::Late {
                    ticks: n.tick - since,
                },
                n.q_meas,
                n.base,
            ));
        }

        // The last view due, its trajectory cut short by a hold (the core
        // only leaves Holding with a new trajectory, and none comes after
        // the last pose): it will never be reached.
        if let Some((k, _)) = self.due
            && k + 1 >= self.pose_s.len()
            && n.core.mode == Mode::Holding
            && !self.core.at_end()
        {
            self.due = None;
            settled = Some(self.settle(k, ViewOutcome::Overtaken, n.q_meas, n.base));
        }
        settled
    }

    /// A step boundary reached this tick: its view falls due (one still
    /// outstanding is overtaken, into `settled`), and the plan for the next
    /// is requested unless one is on its way. Returns the view settled at
    /// once.
    fn at_boundary(
        &mut self,
        n: &Now<'_>,
        settled: &mut Option<ViewEvent>,
        request: &mut Option<PlanRequest>,
    ) -> Option<ViewEvent> {
        let mut view = None;
        // Step boundaries. The first is reached as soon as the executor is
        // ready with fresh inputs.
        let ready = matches!(n.core.mode, Mode::Ready | Mode::Running | Mode::Holding)
            && matches!(n.core.hold, HoldReason::None | HoldReason::NoPlan);
        let mut reached = None;
        match self.step {
            None if ready => {
                self.step = Some(0);
                reached = Some(0);
            }
            Some(k)
                if k + 1 < self.pose_s.len() && self.progress_m >= self.pose_s[k + 1] - 1e-9 =>
            {
                self.step = Some(k + 1);
                reached = Some(k + 1);
            }
            _ => {}
        }
        if let Some(k) = reached {
            if k > 0 {
                // The view for k falls due; one still outstanding is overtaken.
                if let Some((late_k, _)) = self.due.take() {
                    *settled = Some(self.settle(late_k, ViewOutcome::Overtaken, n.q_meas, n.base));
                }
                let committed = self.commit.is_some_and(|c| c.step == k);
                // Its plan may still be on its way (a pose that came sooner
                // than the budget, like a short last segment): then it is
                // late, not missed, if the arm gets there before the next.
                let coming =
                    self.pending.is_some() || self.prepared.is_some_and(|(_, c)| c.step == k);
                if !committed && !coming {
                    view = Some(self.settle(k, ViewOutcome::NotAdopted, n.q_meas, n.base));
                } else if !committed {
                    self.due = Some((k, n.tick));
                } else if self.core.at_end() {
                    view = Some(self.settle(k, ViewOutcome::OnTime, n.q_meas, n.base));
                } else {
                    self.due = Some((k, n.tick));
                }
            }
            // Pipelined, a plan for the next view already on its way
            // (or adopted) needs no request here.
            let covered = self.pipeline
                && (self.ahead == Some(k + 1)
                    || self.staged.is_some_and(|c| c.step == k + 1)
                    || self.prepared.is_some_and(|(_, c)| c.step == k + 1)
                    || self.commit.is_some_and(|c| c.step == k + 1));
            if self.staged.is_some_and(|c| c.step <= k) {
                // For a view whose turn has passed.
                self.staged = None;
            }
            if k + 1 < self.pose_s.len() && !covered {
                if self.pending.is_none() && request.is_none() && n.core.mode != Mode::Faulted {
                    *request = Some(self.boundary_request(n.tick, k, n.input));
                } else {
                    self.counters.requests_skipped += 1;
                }
            }
        }
        view
    }

    /// Pipelined: the capture of a view this tick starts the motion to the
    /// next, planned from the committed view if the arm is there, or
    /// replanned; a plan a captured view waited for that came late or empty
    /// is requested again.
    fn after_capture(
        &mut self,
        n: &Now<'_>,
        events: [Option<ViewEvent>; 2],
        delivered: Delivery,
        request: &mut Option<PlanRequest>,
    ) {
        // Pipelined: the capture of a view starts the motion to the next.
        let taken_now = events
            .into_iter()
            .flatten()
            .filter(|v| matches!(v.outcome, ViewOutcome::OnTime | ViewOutcome::Late { .. }))
            .map(|v| v.step)
            .next_back();
        if self.pipeline
            && let Some(k) = taken_now
            && k + 1 < self.pose_s.len()
            && n.core.mode != Mode::Faulted
        {
            // Against the setpoint the arm was commanded to: at rest at the
            // committed view, or past it on the stop after a pass-through.
            let deviation = match (n.q_meas, self.commit) {
                (Some(q), Some(c)) if c.step == k => q.max_abs_diff(&self.core.setpoint().q),
                _ => f64::NAN,
            };
            let staged = self.staged.filter(|c| c.step == k + 1);
            let mut replan = false;
            // NaN (no measured arm) deviates too.
            let within = deviation <= self.replan_deviation_rad;
            if !within {
                // The plan made from the committed view does not hold.
                if staged.is_some() || self.ahead == Some(k + 1) {
                    self.counters.replans += 1;
                }
                replan = true;
            } else if let Some(c) = staged {
                // Planned from where the arm comes to rest: after a
                // pass-through's stop, which may still be under way.
                let at = (n.tick + 1).max(self.core.rest_tick());
                self.staged = None;
                self.core.adopt_at(at);
                self.prepared = Some((at, c));
                self.counters.pipelined += 1;
            } else if self.ahead == Some(k + 1) {
                self.waiting = Some(k);
            } else {
                replan = true;
            }
            if replan {
                self.staged = None;
                self.waiting = None;
                if self.ahead.take().is_some() {
                    // Its result will be stale.
                    self.pending = None;
                }
                if self.pending.is_none() && request.is_none() {
                    *request = Some(self.boundary_request(n.tick, k, n.input));
                } else {
                    self.counters.requests_skipped += 1;
                }
            }
        }
        // Pipelined: the plan a captured view waited for came late or empty.
        if matches!(delivered, Delivery::Late | Delivery::Empty)
            && let Some(k) = self.waiting.take()
            && self.pending.is_none()
            && request.is_none()
            && n.core.mode != Mode::Faulted
        {
            *request = Some(self.boundary_request(n.tick, k, n.input));
        }
    }

    /// A request issued at `tick`, adopted `budget_ticks` later, for the
    /// view after `step` (after `ahead_of`'s, when given), with the motion
    /// from `start`.
    fn request(
        &mut self,
        tick: u64,
        step: usize,
        start: Setpoint,
        input: &TickInput,
        ahead_of: Option<CommittedView>,
    ) -> PlanRequest {
        let at_tick = tick + self.budget_ticks;
        let r = PlanRequest {
            id: self.next_id,
            step,
            at_tick,
            start,
            base: measured_base(input),
            progress_m: self.progress_m,
            executed: self.executed.take(),
            ahead_of,
        };
        self.next_id += 1;
        self.pending = Some((r.id, at_tick));
        self.ahead = ahead_of.map(|c| c.step + 1);
        self.counters.requests += 1;
        r
    }

    /// The request at a step boundary (or a capture that must replan):
    /// from the setpoint the tick will command at the adoption tick.
    fn boundary_request(&mut self, tick: u64, step: usize, input: &TickInput) -> PlanRequest {
        let start = self.core.setpoint_at(tick + self.budget_ticks);
        self.staged = None;
        self.request(tick, step, start, input, None)
    }

    fn receive(&mut self, tick: u64, r: &mut PlanResult) -> Delivery {
        let Some((id, at)) = self.pending else {
            return Delivery::Stale;
        };
        if r.request != id {
            return Delivery::Stale;
        }
        self.pending = None;
        let ahead = self.ahead.take();
        if at < tick {
            self.counters.late_plans += 1;
            return Delivery::Late;
        }
        if r.status != PlanStatus::Planned {
            self.counters.empty_plans += 1;
            return Delivery::Empty;
        }
        std::mem::swap(self.core.next_slot(), &mut r.traj);
        let c = Commit {
            step: r.step,
            target: r.target,
        };
        self.counters.accepted += 1;
        if ahead.is_some() {
            if self.waiting.is_some_and(|k| k + 1 == c.step) {
                // Its view before is taken: now, or once the arm is at rest
                // after a pass-through.
                let at = tick.max(self.core.rest_tick());
                self.waiting = None;
                self.core.adopt_at(at);
                self.prepared = Some((at, c));
                self.counters.pipelined += 1;
            } else {
                self.staged = Some(c);
            }
            return Delivery::Accepted;
        }
        self.core.adopt_at(at);
        self.prepared = Some((at, c));
        Delivery::Accepted
    }
}
