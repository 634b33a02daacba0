//! The executor tick's handoff and view accounting, driven by hand on a
//! manual clock: a plan on time is adopted at its tick, a late or stale one
//! is dropped and counted, a view with no plan is counted as not adopted.

use lhvp_exec::{
    CommittedView, Delivery, ExecConfig, Executor, Mode, PlanResult, PlanStatus, Schedule,
    TickInput, Trigger, ViewOutcome,
};
use lhvp_hw::{JointState, Odometry, TimeNs};
use lhvp_kin::{JointDynamics, JointLimits, JointVec};
use lhvp_motion::MotionGenerator;
use lhvp_world::{BasePath, Pose2};

fn limits() -> Vec<JointLimits> {
    vec![
        JointLimits {
            lower: -3.0,
            upper: 3.0,
            dynamics: JointDynamics {
                max_velocity: 1.0,
                max_acceleration: 2.0,
                max_jerk: 10.0,
            },
        };
        2
    ]
}

fn jv(v: &[f64]) -> JointVec {
    JointVec::from_slice(v).unwrap_or(JointVec::zeros(0))
}

/// A straight 4 m path, poses 1 m apart, walked at 0.5 m/s; the arm holds
/// wherever it is commanded (ideal tracking), its measured state off by
/// `offset` on joint 0.
struct Bench {
    exec: Executor,
    period: u64,
    q: JointVec,
    offset: f64,
}

impl Bench {
    /// Planning at the boundaries (the tests before the pipelined ones).
    fn new() -> Self {
        Self::with_poses(vec![0.0, 1.0, 2.0, 3.0, 4.0])
    }

    /// Base poses at these arc lengths of the 4 m line.
    fn with_poses(pose_s: Vec<f64>) -> Self {
        Self::with(pose_s, Schedule::AtBoundary, 200)
    }

    /// Poses 1 m apart, pipelined, plans due `budget_ticks` after their
    /// request.
    fn pipelined(budget_ticks: u64) -> Self {
        Self::with(
            vec![0.0, 1.0, 2.0, 3.0, 4.0],
            Schedule::Pipelined,
            budget_ticks,
        )
    }

    fn with(pose_s: Vec<f64>, schedule: Schedule, budget_ticks: u64) -> Self {
        let cfg = ExecConfig {
            schedule,
            ..ExecConfig::default()
        };
        let path = BasePath {
            name: "line".into(),
            points_m: vec![[0.0, 0.0], [4.0, 0.0]],
        };
        Self {
            exec: Executor::new(cfg, &limits(), 10.0, path, pose_s, budget_ticks),
            period: cfg.period_ns(),
            q: jv(&[0.0, 0.0]),
            offset: 0.0,
        }
    }

    fn tick(&mut self, delivery: Option<&mut PlanResult>) -> lhvp_exec::ExecOutput {
        let k = self.exec.core().next_tick();
        let x = 0.5 * TimeNs(k * self.period).secs();
        self.tick_with(delivery, x, 0.02, false)
    }

    /// A tick with the base at (x, y) and its process dead or alive.
    fn tick_with(
        &mut self,
        delivery: Option<&mut PlanResult>,
        x: f64,
        y: f64,
        base_dead: bool,
    ) -> lhvp_exec::ExecOutput {
        let input = self.input(x, y, base_dead);
        let out = self.exec.tick(&input, delivery);
        if out.core.publish {
            self.q = out.core.setpoint.q;
        }
        out
    }

    /// The next tick's input: the base at (x, y), the arm where it was
    /// commanded.
    fn input(&self, x: f64, y: f64, base_dead: bool) -> TickInput {
        let k = self.exec.core().next_tick();
        let now = TimeNs(k * self.period);
        TickInput {
            now,
            odom: Some(Odometry {
                seq: k + 1,
                stamp: now,
                pose: Pose2 {
                    x_m: x,
                    y_m: y,
                    yaw_rad: 0.0,
                },
                v_mps: 0.5,
                yaw_rate_rps: 0.0,
            }),
            joints: Some(JointState {
                seq: k + 1,
                stamp: now,
                q: jv(&[self.q[0] + self.offset, self.q[1]]),
                qd: JointVec::zeros(2),
            }),
            driver_dead: false,
            base_dead,
            stop: false,
        }
    }

    /// The first request answered with the motion to `target`, handed over
    /// and adopted at its tick (200).
    fn first_plan_adopted(&mut self, target: &[f64]) {
        let req = self.tick(None).request.unwrap_or_else(|| panic!("request"));
        let mut res = self.answer(&req, target);
        for _ in 1..200 {
            self.tick(None);
        }
        assert_eq!(self.tick(Some(&mut res)).delivery, Delivery::Accepted);
    }

    /// Answer a request as the worker would: the motion to `target`.
    fn answer(&self, req: &lhvp_exec::PlanRequest, target: &[f64]) -> PlanResult {
        let mut r = PlanResult::with_capacity(0.002, 10.0);
        r.request = req.id;
        r.at_tick = req.at_tick;
        r.step = req.step + 1;
        r.target = jv(target);
        r.status = PlanStatus::Planned;
        MotionGenerator::new(&limits())
            .plan_into(&req.start, &r.target, &mut r.traj)
            .unwrap_or_else(|e| panic!("{e}"));
        r
    }
}

#[test]
fn on_time_plans_are_adopted_at_their_tick_and_their_views_reached() {
    let mut b = Bench::new();
    let first = b.tick(None);
    assert_eq!(first.core.mode, Mode::Ready);
    let req = first
        .request
        .unwrap_or_else(|| panic!("a request at the first boundary"));
    assert_eq!((req.step, req.at_tick), (0, 200));
    let mut res = b.answer(&req, &[0.6, -0.4]);
    for _ in 1..200 {
        assert!(b.tick(None).request.is_none());
    }
    let out = b.tick(Some(&mut res));
    assert_eq!(out.delivery, Delivery::Accepted);
    assert_eq!(out.core.mode, Mode::Running, "adopted at its tick");
    // The base reaches P_1 at 2 s (tick 1000); the arm got there before.
    let mut view = None;
    for _ in 201..1100 {
        let o = b.tick(None);
        if let Some(v) = o.view {
            assert_eq!(o.trigger, Trigger::View);
            view = Some((o.core.tick, v));
            break;
        }
    }
    let (tick, v) = view.unwrap_or_else(|| panic!("view 1 never fell due"));
    assert!((999..=1001).contains(&tick), "at P_1: tick {tick}");
    assert_eq!((v.step, v.outcome), (1, ViewOutcome::OnTime));
    assert!(v.q_err_rad < 1e-9);
    assert_eq!(b.exec.counters().views_on_time, 1);
}

#[test]
fn a_late_plan_is_dropped_and_counted_and_its_view_not_adopted() {
    let mut b = Bench::new();
    let req = b.tick(None).request.unwrap_or_else(|| panic!("request"));
    let mut res = b.answer(&req, &[0.6, -0.4]);
    for _ in 1..=200 {
        b.tick(None);
    }
    // One tick after its adoption tick.
    let out = b.tick(Some(&mut res));
    assert_eq!(out.delivery, Delivery::Late);
    assert_eq!(out.core.mode, Mode::Ready, "the arm keeps what it has");
    assert_eq!(b.exec.counters().late_plans, 1);
    assert!(b.exec.pending().is_none());
    // A result for no outstanding request is stale.
    assert_eq!(b.tick(Some(&mut res)).delivery, Delivery::Stale);
    let mut outcome = None;
    for _ in 0..1000 {
        if let Some(v) = b.tick(None).view {
            outcome = Some(v.outcome);
            break;
        }
    }
    assert_eq!(outcome, Some(ViewOutcome::NotAdopted));
    assert_eq!(b.exec.counters().views_not_adopted, 1);
    // The next boundary asks again.
    assert_eq!(b.exec.counters().requests, 2);
}

#[test]
fn a_plan_that_does_not_start_where_the_arm_will_be_is_refused_at_its_tick() {
    let mut b = Bench::new();
    let mut req = b.tick(None).request.unwrap_or_else(|| panic!("request"));
    req.start.q = jv(&[0.3, 0.3]);
    let mut res = b.answer(&req, &[0.6, -0.4]);
    for _ in 1..200 {
        b.tick(None);
    }
    let out = b.tick(Some(&mut res));
    assert_eq!(out.delivery, Delivery::Accepted);
    assert_eq!(out.core.mode, Mode::Ready);
    assert_eq!(b.exec.core().counters().refused, 1);
    // Refused, it is no commitment: its view is not adopted when the base
    // gets there, not waited for as one coming.
    let ev = until_view(&mut b, 900, None);
    assert_eq!(
        ev.first()
            .map(|(t, v)| (v.step, v.outcome, (999..=1001).contains(t))),
        Some((1, ViewOutcome::NotAdopted, true)),
        "{ev:?}"
    );
    assert_eq!(b.exec.counters().views_not_adopted, 1);
}

/// Tick until the view for a step falls due or settles; returns the tick
/// and the event.
fn until_view(
    b: &mut Bench,
    limit: usize,
    res: Option<&mut PlanResult>,
) -> Vec<(u64, lhvp_exec::ViewEvent)> {
    let mut res = res;
    let mut events = Vec::new();
    for _ in 0..limit {
        let o = b.tick(res.take());
        for v in [o.view, o.settled].into_iter().flatten() {
            events.push((o.core.tick, v));
        }
    }
    events
}

#[test]
fn a_plan_with_no_view_or_no_motion_is_empty_and_its_view_not_adopted() {
    for status in [PlanStatus::PathEnd, PlanStatus::MotionFailed] {
        let mut b = Bench::new();
        let req = b.tick(None).request.unwrap_or_else(|| panic!("request"));
        let mut res = b.answer(&req, &[0.6, -0.4]);
        res.status = status;
        for _ in 1..200 {
            b.tick(None);
        }
        let out = b.tick(Some(&mut res));
        assert_eq!(out.delivery, Delivery::Empty, "{status:?}");
        assert_eq!(out.core.mode, Mode::Ready, "{status:?}: nothing adopted");
        assert_eq!(b.exec.counters().empty_plans, 1);
        assert_eq!(b.exec.counters().accepted, 0);
        assert!(b.exec.pending().is_none(), "answered");
        let ev = until_view(&mut b, 900, None);
        assert_eq!(
            ev.first().map(|(_, v)| (v.step, v.outcome)),
            Some((1, ViewOutcome::NotAdopted)),
            "{status:?}: {ev:?}"
        );
        assert!(ev.first().is_some_and(|(_, v)| v.q_err_rad.is_nan()));
    }
}

#[test]
fn a_view_the_arm_reaches_after_the_base_is_late_by_the_ticks_it_took() {
    let mut b = Bench::new();
    let req = b.tick(None).request.unwrap_or_else(|| panic!("request"));
    // 1.5 rad at 1 rad/s: about 2.2 s of motion from tick 200, so the arm
    // arrives after the base reaches P_1 at 2 s (tick 1000).
    let mut res = b.answer(&req, &[1.5, -1.5]);
    let arrival = 200 + (res.traj.duration_s() / 0.002).ceil() as u64;
    assert!(
        arrival > 1000 && arrival < 2000,
        "arrives at tick {arrival}"
    );
    for _ in 1..200 {
        b.tick(None);
    }
    assert_eq!(b.tick(Some(&mut res)).delivery, Delivery::Accepted);
    let ev = until_view(&mut b, 1500, None);
    let (tick, v) = ev
        .iter()
        .find(|(_, v)| v.step == 1)
        .copied()
        .unwrap_or_else(|| panic!("view 1 never settled: {ev:?}"));
    let ViewOutcome::Late { ticks } = v.outcome else {
        panic!("view 1: {:?}", v.outcome);
    };
    // Settled at the arrival, late by the ticks since the base got there.
    assert!(
        tick.abs_diff(arrival) <= 1,
        "settled at {tick}, arrival {arrival}"
    );
    assert!(
        (ticks + 1000).abs_diff(tick) <= 1,
        "{ticks} ticks late at tick {tick}"
    );
    // Measured one tick behind the command: within that tick's motion.
    assert!(v.q_err_rad < 1e-3, "{} rad off", v.q_err_rad);
    assert_eq!(b.exec.counters().views_late, 1);
    assert_eq!(b.exec.counters().views_on_time, 0);
}

#[test]
fn a_view_the_arm_has_not_reached_by_the_next_pose_is_overtaken() {
    // P_1 at 2 s, P_2 at 3 s; 2.5 rad takes about 3.1 s from tick 200.
    let mut b = Bench::with_poses(vec![0.0, 1.0, 1.5, 4.0]);
    let req = b.tick(None).request.unwrap_or_else(|| panic!("request"));
    let mut res = b.answer(&req, &[2.5, -2.5]);
    assert!(
        0.4 + res.traj.duration_s() > 3.0,
        "{}",
        res.traj.duration_s()
    );
    for _ in 1..200 {
        b.tick(None);
    }
    assert_eq!(b.tick(Some(&mut res)).delivery, Delivery::Accepted);
    let ev = until_view(&mut b, 1400, None);
    let (tick, v) = ev
        .iter()
        .find(|(_, v)| v.step == 1)
        .copied()
        .unwrap_or_else(|| panic!("view 1 never settled: {ev:?}"));
    assert_eq!(v.outcome, ViewOutcome::Overtaken, "{ev:?}");
    assert!(
        (1499..=1501).contains(&tick),
        "overtaken at P_2 (tick 1500), not {tick}"
    );
    assert!(v.q_err_rad > 0.1, "the arm was still on its way");
    assert_eq!(b.exec.counters().views_overtaken, 1);
}

#[test]
fn a_boundary_while_a_request_is_outstanding_skips_its_request() {
    // P_1 at 0.2 m (0.4 s, tick 200): the first request is still pending
    // there, adopted only at tick 200.
    let mut b = Bench::with_poses(vec![0.0, 0.1, 2.0, 4.0]);
    let first = b.tick(None).request.unwrap_or_else(|| panic!("request"));
    let mut skipped_at = None;
    for _ in 1..199 {
        let o = b.tick(None);
        assert!(o.request.is_none());
        if b.exec.counters().requests_skipped == 1 && skipped_at.is_none() {
            skipped_at = Some(o.core.tick);
        }
    }
    let at = skipped_at.unwrap_or_else(|| panic!("no request skipped"));
    assert!(
        (99..=101).contains(&at),
        "skipped at P_1 (tick 100), not {at}"
    );
    assert_eq!(b.exec.counters().requests, 1);
    // Answering the first still works; the next boundary asks again. Its
    // view (P_1, passed at tick 100 while the plan was on its way) was
    // waited for, and taken late when the arm got there.
    let mut res = b.answer(&first, &[0.2, 0.1]);
    assert_eq!(b.tick(Some(&mut res)).delivery, Delivery::Accepted);
    let ev = until_view(&mut b, 600, None);
    assert!(
        matches!(ev.first(), Some((_, v)) if v.step == 1 && matches!(v.outcome, ViewOutcome::Late { .. })),
        "{ev:?}"
    );
    for _ in 0..3000 {
        if b.tick(None).request.is_some() {
            break;
        }
    }
    assert_eq!(b.exec.counters().requests, 2);
    assert_eq!(b.exec.counters().requests_skipped, 1);
}

#[test]
fn a_result_for_another_request_id_is_stale_and_the_real_one_still_adopted() {
    let mut b = Bench::new();
    let req = b.tick(None).request.unwrap_or_else(|| panic!("request"));
    let mut wrong = b.answer(&req, &[0.6, -0.4]);
    wrong.request = req.id + 1;
    assert_eq!(b.tick(Some(&mut wrong)).delivery, Delivery::Stale);
    assert_eq!(
        b.exec.pending().map(|p| p.0),
        Some(req.id),
        "still outstanding"
    );
    let mut res = b.answer(&req, &[0.6, -0.4]);
    for _ in 2..200 {
        b.tick(None);
    }
    let out = b.tick(Some(&mut res));
    assert_eq!(out.delivery, Delivery::Accepted);
    assert_eq!(out.core.mode, Mode::Running);
    let c = b.exec.counters();
    assert_eq!((c.accepted, c.late_plans, c.empty_plans), (1, 0, 0));
}

/// Base supervision: off the path, a jump along it, a dead base process:
/// each holds (the arm braked, the message not taken into progress), and a
/// base back on track resumes.
#[test]
fn a_base_off_the_path_jumping_along_it_or_dead_holds_and_back_on_track_resumes() {
    use lhvp_exec::HoldReason;
    let mut b = Bench::new();
    let x = |k: u64| 0.5 * k as f64 * 0.002;
    for k in 0..100 {
        let o = b.tick_with(None, x(k), 0.0, false);
        assert_eq!(o.core.hold, HoldReason::None, "tick {k}");
    }
    let cases: [(&str, f64, f64, bool, HoldReason); 3] = [
        // 1.5 m to the side (the default bound is 1 m).
        ("off the path", 0.0, 1.5, false, HoldReason::BaseOffPath),
        // 0.6 m along the path in one 2 ms message.
        ("a jump", 0.6, 0.0, false, HoldReason::BaseJump),
        ("a dead base", 0.0, 0.0, true, HoldReason::BaseDead),
    ];
    let mut k = 100;
    for (what, dx, y, dead, reason) in cases {
        let progress = b.exec.progress_m();
        let o = b.tick_with(None, x(k) + dx, y, dead);
        k += 1;
        assert_eq!(o.core.hold, reason, "{what}");
        assert_eq!(b.exec.progress_m(), progress, "{what}: progress moved");
        // On track again: resumes.
        let o = b.tick_with(None, x(k), 0.0, false);
        k += 1;
        assert_eq!(o.core.hold, HoldReason::None, "{what}: not resumed");
        assert!(b.exec.progress_m() >= progress);
    }
    // The bounds come from the config.
    let cfg = ExecConfig {
        max_lateral_m: 2.0,
        schedule: Schedule::AtBoundary,
        ..ExecConfig::default()
    };
    let path = BasePath {
        name: "line".into(),
        points_m: vec![[0.0, 0.0], [4.0, 0.0]],
    };
    let mut wide = Bench {
        exec: Executor::new(cfg, &limits(), 10.0, path, vec![0.0, 1.0, 2.0], 200),
        period: cfg.period_ns(),
        q: jv(&[0.0, 0.0]),
        offset: 0.0,
    };
    wide.tick_with(None, 0.0, 0.0, false);
    let o = wide.tick_with(None, 0.001, 1.5, false);
    assert_eq!(o.core.hold, HoldReason::None, "1.5 m is within a 2 m bound");
}

/// A plan handed over before its tick (the runtime may, the contract
/// allows it) is held until then; a pose reached in between waits for it,
/// and its view is taken late when the arm arrives, not lost.
#[test]
fn a_plan_handed_over_early_is_adopted_at_its_tick_and_its_view_waited_for() {
    // P_1 at 0.05 m: reached at tick 50, before the adoption at 200.
    let mut b = Bench::with_poses(vec![0.0, 0.05, 2.0, 4.0]);
    let req = b.tick(None).request.unwrap_or_else(|| panic!("request"));
    let mut res = b.answer(&req, &[0.2, 0.1]);
    for _ in 1..20 {
        b.tick(None);
    }
    assert!(!b.exec.plan_due(), "due only at its tick");
    let o = b.tick(Some(&mut res));
    assert_eq!(o.delivery, Delivery::Accepted);
    assert_eq!(o.core.mode, Mode::Ready, "held until its tick");
    let mut ev = Vec::new();
    for _ in 21..1000 {
        let o = b.tick(None);
        if o.core.tick == 200 {
            assert_eq!(o.core.mode, Mode::Running, "adopted at its tick");
        }
        ev.extend(
            [o.view, o.settled]
                .into_iter()
                .flatten()
                .map(|v| (o.core.tick, v)),
        );
    }
    let first = ev.first().copied();
    assert!(
        matches!(first, Some((t, v)) if v.step == 1 && t > 200 && matches!(v.outcome, ViewOutcome::Late { ticks } if ticks + 50 >= t - 1)),
        "{ev:?}"
    );
}

/// When a plan is due: from its adoption tick on, not before.
#[test]
fn a_plan_is_due_from_its_adoption_tick() {
    let mut b = Bench::new();
    assert!(!b.exec.plan_due(), "nothing outstanding");
    let req = b.tick(None).request.unwrap_or_else(|| panic!("request"));
    for k in 1..req.at_tick {
        assert!(!b.exec.plan_due(), "due at tick {k}");
        b.tick(None);
    }
    assert_eq!(b.exec.core().next_tick(), req.at_tick);
    assert!(b.exec.plan_due(), "not due at its tick");
    b.tick(None);
    assert!(b.exec.plan_due(), "no longer due once late");
}

/// Nothing is planned before the executor is ready: no joint state yet,
/// no step reached and no request.
#[test]
fn no_step_is_reached_and_nothing_requested_before_the_executor_is_ready() {
    let mut b = Bench::new();
    for k in 0..5 {
        let input = TickInput {
            now: TimeNs(k * b.period),
            odom: None,
            joints: None,
            driver_dead: false,
            base_dead: false,
            stop: false,
        };
        let o = b.exec.tick(&input, None);
        assert_eq!(o.core.mode, Mode::Init, "tick {k}");
        assert!(o.request.is_none(), "tick {k}: a request before ready");
        assert_eq!(b.exec.counters().requests, 0);
    }
    assert!(b.tick(None).request.is_some(), "ready: the first request");
}

/// The progress along the path is the base's arc length, and its distance
/// from the path what odometry says: on the 4 m line, x and |y|. A pose
/// with one coordinate not finite moves neither.
#[test]
fn progress_and_distance_from_the_path_follow_the_odometry() {
    let mut b = Bench::new();
    for k in 0..400u64 {
        let x = 0.5 * k as f64 * 0.002;
        b.tick_with(None, x, 0.25, false);
        assert!(
            (b.exec.progress_m() - x).abs() < 1e-12,
            "tick {k}: {}",
            b.exec.progress_m()
        );
        assert!(
            (b.exec.lateral_m() - 0.25).abs() < 1e-12,
            "tick {k}: {}",
            b.exec.lateral_m()
        );
    }
    let (p, d) = (b.exec.progress_m(), b.exec.lateral_m());
    for (x, y) in [(p + 0.01, f64::NAN), (f64::NAN, 0.1), (f64::INFINITY, 0.1)] {
        b.tick_with(None, x, y, false);
        assert_eq!(
            (b.exec.progress_m(), b.exec.lateral_m()),
            (p, d),
            "({x}, {y})"
        );
    }
}

/// The supervision bounds are inclusive: a base exactly 1 m from the path
/// (the default bound) is on it, a hair more is off it.
#[test]
fn a_base_exactly_at_the_lateral_bound_is_on_the_path() {
    use lhvp_exec::HoldReason;
    let mut b = Bench::new();
    for k in 0..50u64 {
        let o = b.tick_with(None, 0.5 * k as f64 * 0.002, 1.0, false);
        assert_eq!(o.core.hold, HoldReason::None, "tick {k}");
    }
    assert_eq!(b.exec.lateral_m(), 1.0);
    let o = b.tick_with(None, 0.05, 1.0 + 1e-9, false);
    assert_eq!(o.core.hold, HoldReason::BaseOffPath);
}

/// A view the arm is at is taken as executed: the measured base and arm of
/// that tick, with the view's step; a tick without a view takes none.
#[test]
fn a_view_taken_is_the_measured_base_and_arm_of_its_tick() {
    let mut b = Bench::new();
    b.first_plan_adopted(&[0.6, -0.4]);
    let mut taken = Vec::new();
    for k in 201..1100u64 {
        let x = 0.5 * TimeNs(k * b.period).secs();
        let input = b.input(x, 0.125, false);
        let o = b.exec.tick(&input, None);
        if o.core.publish {
            b.q = o.core.setpoint.q;
        }
        match o.executed(&input) {
            Some(e) => {
                assert_eq!(o.trigger, Trigger::View);
                let q = input.joints.map(|j| j.q);
                assert_eq!(
                    (e.step, e.base.x_m, e.base.y_m, Some(e.q)),
                    (1, x, 0.125, q)
                );
                taken.push(k);
            }
            None => assert_ne!(o.trigger, Trigger::View, "tick {k}"),
        }
    }
    assert_eq!(taken.len(), 1, "{taken:?}");
    assert!((999..=1001).contains(&taken[0]), "{taken:?}");
}

/// A view settled for one step is measured against that step's target
/// only: a view not adopted after another step's plan has no error.
#[test]
fn a_views_error_is_against_its_own_steps_target() {
    let mut b = Bench::new();
    b.first_plan_adopted(&[0.6, -0.4]);
    // View 1 on time; the request made there (tick 1000) answered late.
    let mut ev = Vec::new();
    let mut second = None;
    for _ in 201..1001 {
        let o = b.tick(None);
        ev.extend(o.view.map(|v| (o.core.tick, v)));
        second = second.or(o.request);
    }
    let req = second.unwrap_or_else(|| panic!("no request at P_1"));
    let mut res = b.answer(&req, &[0.1, 0.1]);
    while b.exec.core().next_tick() <= req.at_tick {
        b.tick(None);
    }
    assert_eq!(b.tick(Some(&mut res)).delivery, Delivery::Late);
    ev.extend(until_view(&mut b, 1000, None));
    let outcomes: Vec<_> = ev.iter().map(|(_, v)| (v.step, v.outcome)).collect();
    assert_eq!(
        outcomes,
        vec![(1, ViewOutcome::OnTime), (2, ViewOutcome::NotAdopted)],
        "{ev:?}"
    );
    assert!(ev[0].1.q_err_rad < 1e-9);
    assert!(ev[1].1.q_err_rad.is_nan(), "{:?}", ev[1]);
}

/// A patrol is finished once its last pose is reached and its view
/// settled, not before.
#[test]
fn a_patrol_is_finished_once_its_last_view_is_settled() {
    // P_1 at 0.2 m, reached at tick 200 as the plan for it is adopted.
    let mut b = Bench::with_poses(vec![0.0, 0.2]);
    assert!(!b.exec.finished());
    b.first_plan_adopted(&[0.3, -0.2]);
    let mut settled_at = None;
    for _ in 0..2000 {
        let o = b.tick(None);
        if o.view.or(o.settled).is_some_and(|v| v.step == 1) {
            settled_at = Some(o.core.tick);
        }
        assert_eq!(
            b.exec.finished(),
            settled_at.is_some(),
            "tick {}",
            o.core.tick
        );
        if settled_at.is_some() {
            break;
        }
    }
    assert!(settled_at.is_some_and(|t| t > 200), "{settled_at:?}");
}

/// A view that fell due while its plan was on its way, whose plan then
/// comes late: it is not adopted, at once, and a patrol whose last view
/// that was finishes (it waited for ever before, and a real-clock run
/// went on to its time limit).
#[test]
fn a_due_view_whose_plan_comes_late_is_not_adopted_and_the_patrol_finishes() {
    // P_1 (the last pose) at 0.1 m, reached at tick 100; its plan is due at 200.
    let mut b = Bench::with_poses(vec![0.0, 0.1]);
    let req = b.tick(None).request.unwrap_or_else(|| panic!("request"));
    let mut res = b.answer(&req, &[0.2, 0.1]);
    while b.exec.core().next_tick() <= req.at_tick {
        let o = b.tick(None);
        assert!(
            o.view.or(o.settled).is_none(),
            "tick {}: waited for",
            o.core.tick
        );
    }
    assert!(!b.exec.finished());
    let o = b.tick(Some(&mut res));
    assert_eq!(o.delivery, Delivery::Late);
    assert_eq!(
        o.settled.map(|v| (v.step, v.outcome)),
        Some((1, ViewOutcome::NotAdopted))
    );
    assert_eq!(b.exec.counters().views_not_adopted, 1);
    assert!(b.exec.finished());
}

/// Pipelined: the first plan (requested at the first boundary) adopted at
/// its tick; returns the request for the view after it, which the tick
/// issues at that adoption.
fn pipelined_start(b: &mut Bench, target: &[f64]) -> lhvp_exec::PlanRequest {
    let req = b.tick(None).request.unwrap_or_else(|| panic!("request"));
    assert_eq!(
        req.ahead_of, None,
        "the first view is planned at the boundary"
    );
    let mut res = b.answer(&req, target);
    let at = req.at_tick;
    while b.exec.core().next_tick() < at {
        assert!(b.tick(None).request.is_none());
    }
    let out = b.tick(Some(&mut res));
    assert_eq!(out.delivery, Delivery::Accepted);
    assert_eq!(out.core.mode, Mode::Running);
    let next = out
        .request
        .unwrap_or_else(|| panic!("the view after is requested at the adoption"));
    assert_eq!(
        next.ahead_of,
        Some(CommittedView {
            step: 1,
            q: jv(target),
        })
    );
    assert_eq!(next.step, 1);
    assert_eq!(next.start, lhvp_motion::Setpoint::at_rest(jv(target)));
    next
}

/// Tick until a view is taken; its tick and the output.
fn until_taken(b: &mut Bench, limit: u64) -> (u64, lhvp_exec::ExecOutput) {
    for _ in 0..limit {
        let o = b.tick(None);
        if o.trigger == Trigger::View {
            return (o.core.tick, o);
        }
    }
    panic!("no view taken in {limit} ticks");
}

#[test]
fn a_pipelined_plan_is_adopted_at_the_capture_of_the_view_before_and_the_arm_starts_on_the_next_tick()
 {
    let mut b = Bench::pipelined(200);
    let next = pipelined_start(&mut b, &[0.6, -0.4]);
    let mut res = b.answer(&next, &[0.2, 0.3]);
    while b.exec.core().next_tick() < next.at_tick {
        b.tick(None);
    }
    let out = b.tick(Some(&mut res));
    assert_eq!(out.delivery, Delivery::Accepted);
    assert_eq!(
        b.exec.core().counters().adopted,
        1,
        "kept until the capture of view 1"
    );
    let (t, o) = until_taken(&mut b, 1000);
    assert!((999..=1001).contains(&t), "view 1 at P_1: tick {t}");
    assert_eq!(
        o.view.map(|v| (v.step, v.outcome)),
        Some((1, ViewOutcome::OnTime))
    );
    assert!(o.core.setpoint.q.max_abs_diff(&jv(&[0.6, -0.4])) < 1e-12);
    // The next tick adopts the motion to view 2; the one after moves.
    let o1 = b.tick(None);
    assert_eq!(
        b.exec.core().counters().adopted,
        2,
        "adopted at tick {t} + 1"
    );
    assert_eq!(o1.core.mode, Mode::Running);
    assert_eq!(b.exec.counters().pipelined, 1);
    let ahead = o1
        .request
        .unwrap_or_else(|| panic!("view 3 is requested at the adoption"));
    assert_eq!(ahead.ahead_of.map(|c| c.step), Some(2));
    assert_eq!(ahead.executed.map(|e| e.step), Some(1));
    let o2 = b.tick(None);
    assert!(o2.core.setpoint.q.max_abs_diff(&jv(&[0.6, -0.4])) > 1e-9);
    // View 2 has the whole step: the base is at P_2 at tick 2000.
    let (t2, o) = until_taken(&mut b, 1100);
    assert!((1999..=2001).contains(&t2), "view 2 at P_2: tick {t2}");
    assert_eq!(
        o.view.map(|v| (v.step, v.outcome)),
        Some((2, ViewOutcome::OnTime))
    );
    assert_eq!(b.exec.counters().replans, 0);
}

#[test]
fn a_capture_deviating_beyond_the_threshold_replans_from_the_measured_state() {
    let threshold = ExecConfig::default().replan_deviation_rad;
    for (offset, replans) in [(0.9 * threshold, 0), (1.1 * threshold, 1)] {
        let mut b = Bench::pipelined(200);
        let next = pipelined_start(&mut b, &[0.6, -0.4]);
        let mut res = b.answer(&next, &[0.2, 0.3]);
        while b.exec.core().next_tick() < next.at_tick {
            b.tick(None);
        }
        b.tick(Some(&mut res));
        // The measured arm is off its commanded state by `offset`.
        b.offset = offset;
        let (t, o) = until_taken(&mut b, 1000);
        assert_eq!(b.exec.counters().replans, replans, "offset {offset}");
        if replans == 0 {
            assert!(o.request.is_none());
            b.tick(None);
            assert_eq!(b.exec.core().counters().adopted, 2);
            continue;
        }
        // Replanned at once, from the measured capture.
        let r = o
            .request
            .unwrap_or_else(|| panic!("a replan at the capture"));
        assert_eq!(r.ahead_of, None);
        assert_eq!((r.step, r.at_tick), (1, t + 200));
        let e = r.executed.unwrap_or_else(|| panic!("the measured capture"));
        assert_eq!(e.step, 1);
        assert!((e.q[0] - (0.6 + offset)).abs() < 1e-12);
        assert!(r.start.q.max_abs_diff(&jv(&[0.6, -0.4])) < 1e-12);
        assert!(r.start.qd.max_abs_diff(&jv(&[0.0, 0.0])) < 1e-12);
        // The plan made from the committed view is not adopted.
        b.tick(None);
        assert_eq!(b.exec.core().counters().adopted, 1);
        // The replan is, at its tick.
        let mut res = b.answer(&r, &[0.2, 0.3]);
        while b.exec.core().next_tick() < r.at_tick {
            b.tick(None);
        }
        assert_eq!(b.tick(Some(&mut res)).delivery, Delivery::Accepted);
        assert_eq!(b.exec.core().counters().adopted, 2);
    }
}

#[test]
fn a_pipelined_plan_after_its_capture_is_adopted_on_arrival_and_a_late_one_replanned() {
    for late in [false, true] {
        // Plans due 600 ticks after their request: the ahead request at the
        // first adoption (tick 600) is due at 1200, after view 1 (1000).
        let mut b = Bench::pipelined(600);
        let next = pipelined_start(&mut b, &[0.05, 0.0]);
        let mut res = b.answer(&next, &[0.1, 0.1]);
        let (t, o) = until_taken(&mut b, 1000);
        assert!(t < next.at_tick);
        assert!(o.request.is_none(), "its plan is on its way");
        b.tick(None);
        assert_eq!(b.exec.core().counters().adopted, 1, "waiting for it");
        while b.exec.core().next_tick() < next.at_tick + late as u64 {
            b.tick(None);
        }
        let out = b.tick(Some(&mut res));
        if late {
            assert_eq!(out.delivery, Delivery::Late);
            let r = out
                .request
                .unwrap_or_else(|| panic!("replanned when its plan came late"));
            assert_eq!(r.ahead_of, None);
            assert_eq!(b.exec.counters().pipelined, 0);
        } else {
            assert_eq!(out.delivery, Delivery::Accepted);
            assert_eq!(b.exec.core().counters().adopted, 2, "adopted on arrival");
            assert_eq!(out.core.mode, Mode::Running);
            assert_eq!(b.exec.counters().pipelined, 1);
        }
    }
}
