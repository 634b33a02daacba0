//! The planner worker: a thread of its own that answers the tick's
//! requests with the next views and the motion to the first, and the
//! wait-free handoff between it and the tick.
//!
//! The handoff is three single-producer single-consumer rings (`rtrb`):
//! requests from the tick, results to the tick, and empty result buffers
//! back to the worker. Results are boxed [`PlanResult`]s allocated once, at
//! start, and passed back and forth; pushing and popping moves a pointer.
//! Nothing on the tick side allocates, locks or waits.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;

use lhvp_kin::JointLimits;
use lhvp_motion::{MotionError, MotionGenerator, Setpoint};
use lhvp_plan::{MeasuredState, Method, Planner, WindowPlan};
use lhvp_world::{BasePath, Pose2};
use rtrb::{Consumer, Producer, RingBuffer};

use crate::executor::{ExecOutput, Executor, PlanRequest, PlanResult, PlanStatus};
use crate::tick::TickInput;

/// What a pipelined view's motion leaves of the step, s: the tick from the
/// capture to the adoption, and the odometry period by which the base's
/// arrival at a pose is seen late (both at most 20 ms at the bounds a run
/// accepts), with room.
pub const PIPELINE_MARGIN_S: f64 = 0.05;
/// How the worker's planning time is bounded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Budget {
    /// By work only (M candidates per view): the simulation runtime, where
    /// the clock waits for the plan, so a run is repeatable.
    Work,
    /// By the wall clock: stop sampling this long after the request was
    /// taken (the real-time runtime).
    Wall {
        /// Nanoseconds.
        ns: u64,
    },
}

/// The tick's end of the handoff.
pub struct TickSide {
    requests: Producer<PlanRequest>,
    results: Consumer<Box<PlanResult>>,
    free: Producer<Box<PlanResult>>,
    held: Option<Box<PlanResult>>,
}

/// The worker's end of the handoff.
pub struct WorkerSide {
    requests: Consumer<PlanRequest>,
    results: Producer<Box<PlanResult>>,
    free: Consumer<Box<PlanResult>>,
    dt_s: f64,
    max_trajectory_s: f64,
}

/// The handoff, with `pool` result buffers for trajectories of up to
/// `max_trajectory_s` sampled every `dt_s`. Allocates everything here.
pub fn handoff(pool: usize, dt_s: f64, max_trajectory_s: f64) -> (TickSide, WorkerSide) {
    let pool = pool.max(2);
    let (req_tx, req_rx) = RingBuffer::new(4);
    let (res_tx, res_rx) = RingBuffer::new(pool);
    let (mut free_tx, free_rx) = RingBuffer::new(pool);
    for _ in 0..pool {
        let _ = free_tx.push(Box::new(PlanResult::with_capacity(dt_s, max_trajectory_s)));
    }
    (
        TickSide {
            requests: req_tx,
            results: res_rx,
            free: free_tx,
            held: None,
        },
        WorkerSide {
            requests: req_rx,
            results: res_tx,
            free: free_rx,
            dt_s,
            max_trajectory_s,
        },
    )
}

impl TickSide {
    /// Send a request; false if the ring is full (never waits).
    pub fn send(&mut self, r: PlanRequest) -> bool {
        self.requests.push(r).is_ok()
    }

    /// True when a result is waiting.
    pub fn ready(&self) -> bool {
        self.held.is_some() || !self.results.is_empty()
    }

    /// The next result, if one has arrived, to hand to
    /// [`crate::Executor::tick`]. Call [`TickSide::recycle`] after the tick.
    pub fn take(&mut self) -> Option<&mut PlanResult> {
        if self.held.is_none() {
            self.held = self.results.pop().ok();
        }
        self.held.as_deref_mut()
    }

    /// One tick with its exchange: a result is taken only once its adoption
    /// tick has come ([`Executor::plan_due`]), so when it is taken never
    /// depends on how fast the worker was; it is handed to the tick, its
    /// buffer goes back to the worker, and a request the tick made is sent
    /// on. Returns the output and the request id of the result handed in.
    /// Allocation-free.
    pub fn exchange(
        &mut self,
        exec: &mut Executor,
        input: &TickInput,
    ) -> (ExecOutput, Option<u64>) {
        let delivery = if exec.plan_due() { self.take() } else { None };
        let delivered = delivery.as_ref().map(|r| r.request);
        let out = exec.tick(input, delivery);
        self.recycle();
        if let Some(r) = out.request {
            // One request is outstanding at a time, so the ring has room.
            let _ = self.send(r);
        }
        (out, delivered)
    }

    /// Give the buffer of the last result back to the worker.
    pub fn recycle(&mut self) {
        if let Some(b) = self.held.take() {
            // The pool is sized so this ring never fills; if it did, the
            // buffer is kept for the next call rather than dropped.
            if let Err(rtrb::PushError::Full(b)) = self.free.push(b) {
                self.held = Some(b);
            }
        }
    }
}

/// What the worker did for one request, for the run's records (sent off
/// the tick, over a channel, to the recorder).
#[derive(Clone, Debug)]
pub struct PlanLog {
    /// The request.
    pub request: PlanRequest,
    /// The window planned (its first view is the committed one).
    pub window: WindowPlan,
    /// Outcome.
    pub status: PlanStatus,
    /// The motion error, if the motion failed.
    pub motion_error: Option<MotionError>,
    /// Time spent planning views, ns (wall clock).
    pub plan_ns: u64,
    /// Time spent computing the motion, ns (wall clock).
    pub motion_ns: u64,
    /// Voxels the executed view reported with the request added.
    pub observed: u32,
    /// The trajectory as delivered (for the recording and replay).
    pub samples: Vec<Setpoint>,
    /// Its duration, s.
    pub duration_s: f64,
    /// The sample at which it reaches its view
    /// ([`SampledTrajectory::pass_index`](lhvp_motion::SampledTrajectory::pass_index)).
    pub pass_index: usize,
}

impl PlanLog {
    /// The motion passes through its view (a pass-through view).
    pub fn passes_through(&self) -> bool {
        self.status == PlanStatus::Planned && self.pass_index + 1 < self.samples.len()
    }
}

/// How long before the base's predicted arrival at a view's pose a
/// pass-through passes the view, s: the progress a request is planned from
/// is up to an odometry period old (the base is that much further on), and
/// a pass after the arrival would make the view late. The capture comes
/// that much after the pass, on the stop that follows it.
pub const PASS_LEAD_S: f64 = 0.03;

/// What the worker plans with.
pub struct WorkerJob<'a> {
    /// The planner.
    pub planner: &'a Planner<'a>,
    /// Method.
    pub method: Method,
    /// The path.
    pub path: &'a BasePath,
    /// Its base poses.
    pub poses: &'a [Pose2],
    /// Joint limits of the motion (the generator, a C++ object that may
    /// not cross threads, is made on the worker's own).
    pub limits: &'a [JointLimits],
    /// Budget.
    pub budget: Budget,
    /// What earlier patrols saw (the planner's seen-set starts there).
    pub seen: Option<&'a lhvp_plan::SeenSet>,
    /// The time the arm has to reach a view planned at a step boundary
    /// when that is less than the planner's reach time (pipelined runs,
    /// whose planner is set for the whole step), s.
    pub boundary_reach_s: Option<f64>,
    /// Arc lengths of the base poses, m: a pipelined view's motion has
    /// the base's walk from the pose before (a short last segment gives
    /// it less than a step).
    pub pose_s: &'a [f64],
    /// Ticks from a request to its adoption (the planning budget).
    pub budget_ticks: u64,
    /// Threads that score a step's candidates: a pool of the worker's own
    /// (1: the worker thread alone). The plans do not depend on it.
    pub threads: usize,
    /// The worker's clock and wait.
    pub clock: WorkerClock,
}

/// The worker's time and its wait, given by the runtime: the core reads no
/// clock and sleeps on none of its own.
#[derive(Clone, Copy, Debug)]
pub struct WorkerClock {
    /// Monotonic now, ns: a plan's time against its wall budget, and the
    /// planner's and the motion's times in the log.
    pub now_ns: fn() -> u64,
    /// Wait a little while there is nothing to do (no request yet, no room
    /// for a result).
    pub idle: fn(),
}

/// The planner's threads for a runtime: every core when the planner may
/// have them all (`spare_one`: all but one, left to the tick).
pub fn planner_threads(spare_one: bool) -> usize {
    let n = std::thread::available_parallelism().map_or(1, |n| n.get());
    if spare_one {
        n.saturating_sub(1).max(1)
    } else {
        n
    }
}

impl WorkerJob<'_> {
    /// The time the arm has for a pipelined view at base pose `step`: the
    /// planner's reach time, or less where the base walks less than a
    /// step to it, s.
    fn pipelined_reach_s(&self, step: usize) -> Option<f64> {
        let p = self.planner.params();
        let full = p.reach_time_s.unwrap_or(p.t_step_s);
        let walk = match (
            step.checked_sub(1).map(|i| self.pose_s.get(i)),
            self.pose_s.get(step),
        ) {
            (Some(Some(a)), Some(b)) => (b - a) / p.v_base_mps,
            _ => return None,
        };
        let t = walk + p.stop_s - PIPELINE_MARGIN_S;
        (t < full).then_some(t.max(0.0))
    }

    /// With pass-through views: the time from the start of the motion a
    /// request asks for to the base's arrival at the view's pose (less
    /// [`PASS_LEAD_S`]), on the planner's model of the base (its speed,
    /// its stop at each pose). The view is `next` (a pipelined request's)
    /// or the one after the request's progress. The motion starts at the
    /// request's adoption tick (a boundary request), where the pass-through
    /// before it comes to rest (`after`: its samples; it was adopted when
    /// the request was issued), or at the capture of the view before it.
    fn pass_time_s(
        &self,
        req: &PlanRequest,
        next: Option<usize>,
        after: Option<usize>,
        dt_s: f64,
    ) -> Option<f64> {
        let p = self.planner.params();
        let v = p.v_base_mps;
        let step = next.unwrap_or_else(|| {
            self.pose_s
                .iter()
                .position(|s| *s > req.progress_m + 1e-9)
                .unwrap_or(self.pose_s.len())
        });
        let s_k = *self.pose_s.get(step)?;
        let s_prev = step
            .checked_sub(1)
            .and_then(|i| self.pose_s.get(i).copied())?;
        // The base stops at the pose before unless it has left it (a
        // boundary request comes as it arrives there).
        let stop = if req.progress_m <= s_prev + 0.02 {
            p.stop_s
        } else {
            0.0
        };
        let arrive_s = (s_k - req.progress_m).max(0.0) / v + stop;
        let start_s = match (next, after) {
            (None, _) => self.budget_ticks as f64 * dt_s,
            (Some(_), Some(len)) => len.saturating_sub(1) as f64 * dt_s,
            (Some(_), None) => (s_prev - req.progress_m).max(0.0) / v + dt_s,
        };
        let t = arrive_s - start_s - PASS_LEAD_S;
        (t > 0.0).then_some(t)
    }
}

/// Run the worker until `stop` is set: take each request, plan the window
/// from the measured state, compute the motion to its first view from the
/// request's start setpoint, hand the result to the tick and the log to
/// `log`. The seen-set is what the executed views (reported with the
/// requests) have seen.
pub fn run_worker(job: WorkerJob<'_>, side: WorkerSide, log: Sender<PlanLog>, stop: &AtomicBool) {
    let pool = (job.threads > 1)
        .then(|| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(job.threads)
                .thread_name(|i| format!("lhvp-plan-{i}"))
                .build()
                .ok()
        })
        .flatten();
    match pool {
        Some(pool) => pool.install(|| serve(job, side, log, stop)),
        // No pool (one thread, or none could be made): the worker alone.
        None => serve(job, side, log, stop),
    }
}

fn serve(job: WorkerJob<'_>, mut side: WorkerSide, log: Sender<PlanLog>, stop: &AtomicBool) {
    let mut motion = MotionGenerator::new(job.limits);
    let mut seen = job
        .seen
        .cloned()
        .unwrap_or_else(|| job.planner.empty_seen());
    // The last executed view: the move from it to the next one streamed
    // frames too (counted as the planner predicts them).
    let mut last_view: Option<(Pose2, lhvp_kin::JointVec)> = None;
    // Pass-through views (never for the paper's ablation).
    let pass = job
        .planner
        .params()
        .pass_through
        .filter(|_| job.method != lhvp_plan::Method::LhvpNoFilter);
    // The step of the last view planned, and the samples of its motion
    // when it passes through the view: the pipelined motion after it
    // starts where it comes to rest.
    let mut last_pass: Option<(usize, usize)> = None;
    while !stop.load(Ordering::Acquire) {
        let Ok(req) = side.requests.pop() else {
            (job.clock.idle)();
            continue;
        };
        let now = job.clock.now_ns;
        let t0 = now();
        let mut observed = 0;
        if let Some(e) = req.executed
            && e.q.is_finite()
            && e.base.x_m.is_finite()
            && e.base.y_m.is_finite()
            && e.base.yaw_rad.is_finite()
        {
            if let Some((b, q)) = last_view {
                observed += job.planner.observe_move(&b, &q, &e.base, &e.q, &mut seen);
            }
            observed += job.planner.observe(&e.base, &e.q, &mut seen);
            last_view = Some((e.base, e.q));
        }
        let deadline = match job.budget {
            Budget::Work => None,
            Budget::Wall { ns } => Some(t0.saturating_add(ns)),
        };
        let mut out_of_time = || deadline.is_some_and(|d| now() >= d);
        // Pipelined: the view the arm is on its way to counts as seen, as
        // planned, and the view after it is planned with the whole step.
        let ahead = req
            .ahead_of
            .filter(|c| c.step < job.poses.len() && c.q.is_finite());
        let ahead_seen = ahead.map(|c| {
            let mut s = seen.clone();
            let to = &job.poses[c.step];
            if let Some((b, q)) = last_view {
                job.planner.observe_move(&b, &q, to, &c.q, &mut s);
            }
            job.planner.observe(to, &c.q, &mut s);
            s
        });
        let mut reach_time_s = match ahead {
            Some(c) => job.pipelined_reach_s(c.step + 1),
            None => job.boundary_reach_s,
        };
        // A pass-through passes its view when the base is due there: the
        // arm has from its motion's start until then.
        let pass_at_s = pass.and_then(|_| {
            let after = last_pass
                .filter(|(step, _)| ahead.is_some_and(|c| c.step == *step))
                .map(|(_, len)| len);
            job.pass_time_s(&req, ahead.map(|c| c.step + 1), after, side.dt_s)
        });
        if let Some(t) = pass_at_s {
            reach_time_s = Some(t);
        }
        let state = MeasuredState {
            base: req.base,
            q: req.start.q,
            progress_m: Some(req.progress_m),
            next_step: ahead.map(|c| c.step + 1),
            reach_time_s,
        };
        let window = job.planner.plan_window(
            job.method,
            job.path,
            job.poses,
            &state,
            ahead_seen.as_ref().unwrap_or(&seen),
            &mut out_of_time,
        );
        let plan_ns = now().saturating_sub(t0);

        // A buffer: the pool's, or (should the pool be empty) a new one,
        // since the worker may allocate.
        let mut buf = side.free.pop().unwrap_or_else(|_| {
            Box::new(PlanResult::with_capacity(side.dt_s, side.max_trajectory_s))
        });
        let t1 = now();
        buf.request = req.id;
        buf.at_tick = req.at_tick;
        let mut motion_error = None;
        buf.status = match window.views.first() {
            None => PlanStatus::PathEnd,
            Some(v) => {
                buf.step = v.step;
                buf.target = v.q;
                match crate::pass::plan_view_motion(
                    &mut motion,
                    job.planner.robot(),
                    pass.as_ref().filter(|_| pass_at_s.is_some()),
                    &req.start,
                    &v.q,
                    pass_at_s.unwrap_or(0.0),
                    &mut buf.traj,
                ) {
                    Ok(passes) => {
                        last_pass = passes.then_some((v.step, buf.traj.len()));
                        PlanStatus::Planned
                    }
                    Err(e) => {
                        motion_error = Some(e);
                        PlanStatus::MotionFailed
                    }
                }
            }
        };
        let motion_ns = now().saturating_sub(t1);
        let entry = PlanLog {
            request: req,
            status: buf.status,
            motion_error,
            plan_ns,
            motion_ns,
            observed,
            samples: if buf.status == PlanStatus::Planned {
                buf.traj.samples().to_vec()
            } else {
                Vec::new()
            },
            duration_s: buf.traj.duration_s(),
            pass_index: buf.traj.pass_index(),
            window,
        };
        // The log first: the recorder must have the trajectory before it
        // sees the tick that received it.
        if log.send(entry).is_err() {
            break;
        }
        // One request is outstanding at a time, so the ring has room; the
        // worker (not the tick) would wait if it had not.
        while let Err(rtrb::PushError::Full(b)) = side.results.push(buf) {
            if stop.load(Ordering::Acquire) {
                return;
            }
            buf = b;
            (job.clock.idle)();
        }
    }
}
