//! The tick core in closed loop with the mock base and arm, on a manual clock.

use lhvp_exec::{Core, ExecConfig, FaultReason, HoldReason, Mode, TickInput, TickOutput};
use lhvp_hw::{
    ArmDriver, ArmFault, BaseFault, MockArm, MockArmConfig, MockBase, MockBaseConfig,
    OdometrySource, TimeNs,
};
use lhvp_kin::{JointDynamics, JointLimits, JointVec};
use lhvp_motion::{MotionGenerator, Setpoint};
use lhvp_world::BasePath;

fn limits() -> Vec<JointLimits> {
    let d = JointDynamics {
        max_velocity: 1.0,
        max_acceleration: 2.0,
        max_jerk: 10.0,
    };
    vec![
        JointLimits {
            lower: -3.0,
            upper: 3.0,
            dynamics: d
        };
        3
    ]
}

fn jv(v: &[f64]) -> JointVec {
    JointVec::from_slice(v).unwrap_or(JointVec::zeros(0))
}

struct Rig {
    core: Core,
    base: MockBase,
    arm: MockArm,
    motion: MotionGenerator,
    period: u64,
    outputs: Vec<TickOutput>,
    driver_dead: bool,
    stop: bool,
}

impl Rig {
    fn new() -> Self {
        let cfg = ExecConfig::default();
        let path = BasePath {
            name: "p".into(),
            points_m: vec![[0.0, 0.0], [20.0, 0.0]],
        };
        Self {
            core: Core::new(cfg, &limits(), 20.0),
            base: MockBase::new(path, MockBaseConfig::default()),
            arm: MockArm::new(
                &limits(),
                jv(&[0.1, -0.2, 0.3]),
                MockArmConfig {
                    setpoint_dt_s: 1.0 / cfg.tick_hz,
                    ..MockArmConfig::default()
                },
            ),
            motion: MotionGenerator::new(&limits()),
            period: cfg.period_ns(),
            outputs: Vec::new(),
            driver_dead: false,
            stop: false,
        }
    }

    fn now(&self) -> TimeNs {
        TimeNs(self.core.next_tick() * self.period)
    }

    fn step(&mut self) -> TickOutput {
        let now = self.now();
        let input = TickInput {
            now,
            odom: self.base.poll(now),
            joints: self.arm.poll(now),
            driver_dead: self.driver_dead,
            base_dead: false,
            stop: self.stop,
        };
        let out = self.core.tick(&input);
        if out.publish {
            self.arm.send(now, &out.setpoint);
        }
        self.outputs.push(out);
        out
    }

    fn run(&mut self, ticks: usize) -> TickOutput {
        let mut last = self.step();
        for _ in 1..ticks {
            last = self.step();
        }
        last
    }

    /// Plan off the tick to `target` from where the current trajectory will
    /// be at `in_ticks`, and adopt it then.
    fn command(&mut self, target: &[f64], in_ticks: u64) {
        let at = self.core.next_tick() + in_ticks;
        let from = self.core.setpoint_at(at);
        let slot = self.core.next_slot();
        self.motion
            .plan_into(&from, &jv(target), slot)
            .unwrap_or_else(|e| panic!("{e}"));
        self.core.adopt_at(at);
    }
}

#[test]
fn init_ready_running_and_the_view_is_reached() {
    let mut rig = Rig::new();
    assert_eq!(
        rig.step().mode,
        Mode::Ready,
        "valid joint state and odometry at once"
    );
    assert_eq!(
        rig.core.setpoint().q,
        jv(&[0.1, -0.2, 0.3]),
        "starts where the arm is"
    );
    rig.run(10);
    rig.command(&[0.8, 0.4, -0.5], 5);
    assert_eq!(rig.run(5).mode, Mode::Ready, "not before its tick");
    let out = rig.step();
    assert_eq!(out.mode, Mode::Running);
    // Run to the end; it arrives exactly once, and rests at the view.
    rig.run(2000);
    let triggers = rig.outputs.iter().filter(|o| o.arrived).count();
    assert_eq!(triggers, 1);
    let last = rig.outputs.last().copied().unwrap_or_else(|| panic!());
    assert_eq!((last.mode, last.hold), (Mode::Running, HoldReason::None));
    assert!(rig.arm.q().max_abs_diff(&jv(&[0.8, 0.4, -0.5])) < 1e-6);
    assert!(
        rig.arm.violations().is_empty(),
        "{:?}",
        rig.arm.violations()
    );
    let streams = rig.outputs.iter().filter(|o| o.stream_trigger).count();
    assert!((40..=43).contains(&streams), "10 Hz over ~4 s: {streams}");
    // A second view, from rest.
    rig.command(&[0.0, 0.0, 0.0], 3);
    rig.run(2000);
    assert_eq!(rig.outputs.iter().filter(|o| o.arrived).count(), 2);
    assert_eq!(rig.core.counters().adopted, 2);
    // Nothing new for longer than the dwell timeout: hold for want of a plan.
    let last = rig.run(1500);
    assert_eq!((last.mode, last.hold), (Mode::Holding, HoldReason::NoPlan));
}

#[test]
fn a_trajectory_that_does_not_start_where_the_arm_is_is_refused() {
    let mut rig = Rig::new();
    rig.run(5);
    let at = rig.core.next_tick() + 2;
    let wrong = Setpoint::at_rest(jv(&[1.0, 1.0, 1.0]));
    let slot = rig.core.next_slot();
    rig.motion
        .plan_into(&wrong, &jv(&[0.0, 0.0, 0.0]), slot)
        .unwrap_or_else(|e| panic!("{e}"));
    rig.core.adopt_at(at);
    let out = rig.run(5);
    assert_eq!(out.mode, Mode::Ready);
    assert_eq!(rig.core.counters().refused, 1);
}

#[test]
fn stale_odometry_holds_with_a_jerk_limited_stop_and_fresh_input_resumes() {
    let mut rig = Rig::new();
    rig.base.inject(TimeNs::from_secs(0.6), BaseFault::Stale);
    rig.run(5);
    rig.command(&[2.0, -1.5, 1.5], 2);
    let mut hold_at = None;
    for _ in 0..1000 {
        let o = rig.step();
        if o.mode == Mode::Holding && hold_at.is_none() {
            hold_at = Some(o.tick);
            assert_eq!(o.hold, HoldReason::StaleOdometry);
        }
    }
    let hold_at = hold_at.unwrap_or_else(|| panic!("never held"));
    // The last message was measured at 0.58 s (50 Hz); stale 100 ms later.
    assert!((339..=342).contains(&hold_at), "held at tick {hold_at}");
    let last = rig.outputs.last().copied().unwrap_or_else(|| panic!());
    assert!(
        last.setpoint.qd.as_slice().iter().all(|v| *v == 0.0),
        "braked to rest"
    );
    assert!(
        rig.arm.violations().is_empty(),
        "the stop broke a limit: {:?}",
        rig.arm.violations()
    );
    // Fresh odometry again (a new base), and a new trajectory from where it stopped.
    let path = BasePath {
        name: "p".into(),
        points_m: vec![[0.0, 0.0], [20.0, 0.0]],
    };
    rig.base = MockBase::new(path, MockBaseConfig::default());
    rig.command(&[0.0, 0.0, 0.0], 2);
    let o = rig.run(3);
    assert_eq!((o.mode, o.hold), (Mode::Running, HoldReason::None));
}

#[test]
fn nan_joint_state_is_rejected_and_holds() {
    let mut rig = Rig::new();
    rig.run(5);
    rig.command(&[1.0, 0.0, 0.0], 2);
    rig.arm.inject(TimeNs::from_secs(0.2), ArmFault::NaN);
    rig.run(200);
    let o = rig.outputs.last().copied().unwrap_or_else(|| panic!());
    assert_eq!((o.mode, o.hold), (Mode::Holding, HoldReason::InvalidInput));
    assert!(rig.core.counters().joints_rejected > 5);
    assert!(rig.arm.violations().is_empty());
}

/// The fault-time brake: from the tick a fault latches, the outputs are
/// published brake steps (each within every limit, as the arm's own checker
/// sees them) until every joint is at rest, then nothing more is streamed.
/// Returns how many brake steps were published.
fn assert_braked_to_rest_then_silent(rig: &Rig, from: usize) -> usize {
    let after = &rig.outputs[from..];
    assert!(after.iter().all(|o| o.mode == Mode::Faulted), "latched");
    let braking = after.iter().take_while(|o| o.publish).count();
    let last = &after[braking.max(1) - 1].setpoint;
    assert!(
        last.qd.as_slice().iter().all(|v| *v == 0.0)
            && last.qdd.as_slice().iter().all(|v| *v == 0.0),
        "the last setpoint sent is at rest: {last:?}"
    );
    assert!(
        after[braking..].iter().all(|o| !o.publish),
        "nothing streams once at rest"
    );
    assert!(
        rig.arm.violations().is_empty(),
        "the brake stayed within the limits: {:?}",
        rig.arm.violations()
    );
    assert_eq!(rig.core.counters().brake_refused, 0);
    braking
}

fn max_speed(o: &TickOutput) -> f64 {
    o.setpoint
        .qd
        .as_slice()
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
}

#[test]
fn a_limit_violating_setpoint_faults_is_never_sent_the_arm_brakes_to_rest_and_it_latches() {
    let mut rig = Rig::new();
    rig.run(5);
    // A trajectory with a jump in it (fault injection through the handoff),
    // mid-motion.
    let at = rig.core.next_tick() + 2;
    let from = rig.core.setpoint_at(at);
    let slot = rig.core.next_slot();
    rig.motion
        .plan_into(&from, &jv(&[0.9, 0.0, 0.3]), slot)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut bad = SetpointHack::new(slot);
    bad.corrupt(150, 0.2);
    rig.core.adopt_at(at);
    let start = rig.outputs.len();
    rig.run(1000);
    let first = rig.outputs[start..]
        .iter()
        .position(|o| o.mode == Mode::Faulted)
        .unwrap_or_else(|| panic!("never faulted"))
        + start;
    assert_eq!(first - start, 2 + 150, "faulted at the bad sample");
    assert_eq!(rig.outputs[first].fault, FaultReason::LimitViolation);
    let v = max_speed(&rig.outputs[first - 1]);
    assert!(v > 0.2, "moving when it faulted ({v} rad/s)");
    // The bad sample (a 0.2 rad jump: 100 rad/s) would be a violation at
    // the arm; none arrived, and the brake took it from there to rest.
    let braking = assert_braked_to_rest_then_silent(&rig, first);
    // Bounded by the brake's worst case from (v, a ≤ a_max): ramp the
    // acceleration from +a_max to −a_max (2·a_max/j_max), brake (v/a_max),
    // ramp to zero (a_max/j_max): 0.4 + 0.2 + 0.2 s at these limits.
    let bound = (v / 2.0 + 3.0 * 2.0 / 10.0) * 500.0;
    assert!(
        braking > 10 && braking as f64 <= bound + 2.0,
        "{braking} brake steps from {v} rad/s (bound {bound:.0})"
    );
    rig.core.reset();
    let o = rig.run(2);
    assert_eq!(o.mode, Mode::Ready);
}

/// Rewrites a sample of a planned trajectory (tests only).
struct SetpointHack<'a>(&'a mut lhvp_motion::SampledTrajectory);

impl<'a> SetpointHack<'a> {
    fn new(t: &'a mut lhvp_motion::SampledTrajectory) -> Self {
        Self(t)
    }
    fn corrupt(&mut self, k: usize, dq: f64) {
        self.0.corrupt_for_test(k, dq);
    }
}

#[test]
fn a_dead_driver_faults_within_its_timeout() {
    let mut rig = Rig::new();
    rig.run(5);
    rig.arm.inject(TimeNs::from_secs(0.1), ArmFault::Stall);
    let mut faulted = None;
    for _ in 0..1000 {
        let o = rig.step();
        if o.mode == Mode::Faulted {
            faulted = Some((o.tick, o.fault));
            break;
        }
    }
    let (tick, fault) = faulted.unwrap_or_else(|| panic!("never faulted"));
    assert_eq!(fault, FaultReason::DriverDead);
    let t = tick as f64 / 500.0;
    assert!(
        t > 0.59 && t < 0.62,
        "faulted at {t} s (last state at 0.09 s, timeout 0.5 s)"
    );
}

#[test]
fn the_same_inputs_give_bit_identical_outputs() {
    let run = || {
        let mut rig = Rig::new();
        rig.base.inject(TimeNs::from_secs(1.5), BaseFault::Stale);
        rig.run(5);
        rig.command(&[0.9, -0.8, 0.7], 4);
        rig.run(1500);
        rig.outputs
            .iter()
            .flat_map(|o| {
                o.setpoint
                    .q
                    .as_slice()
                    .iter()
                    .chain(o.setpoint.qd.as_slice())
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<u64>>()
    };
    assert_eq!(run(), run());
}

#[test]
fn a_dead_driver_process_faults_at_once_and_the_arm_is_braked_to_rest() {
    let mut rig = Rig::new();
    rig.run(10);
    rig.command(&[0.8, 0.4, -0.5], 2);
    rig.run(200);
    let v = max_speed(rig.outputs.last().unwrap_or_else(|| panic!()));
    assert!(v > 0.2, "moving when the driver dies ({v} rad/s)");
    rig.driver_dead = true;
    let from = rig.outputs.len();
    let out = rig.step();
    assert_eq!(
        (out.mode, out.fault),
        (Mode::Faulted, FaultReason::DriverDead)
    );
    assert!(
        out.publish,
        "the first brake step goes out on the fault's tick"
    );
    rig.run(1000);
    let braking = assert_braked_to_rest_then_silent(&rig, from);
    assert!(braking > 10, "{braking} brake steps from {v} rad/s");
}

#[test]
fn a_stop_request_brakes_to_rest_and_holds() {
    let mut rig = Rig::new();
    rig.run(10);
    rig.command(&[2.5, -2.0, 2.0], 2);
    rig.run(400);
    assert!(
        rig.core.setpoint().qd.max_abs_diff(&JointVec::zeros(3)) > 0.1,
        "moving"
    );
    rig.stop = true;
    let out = rig.run(1500);
    assert_eq!((out.mode, out.hold), (Mode::Holding, HoldReason::Shutdown));
    assert!(
        out.setpoint.qd.max_abs_diff(&JointVec::zeros(3)) < 1e-12,
        "at rest"
    );
    assert!(
        rig.arm.violations().is_empty(),
        "{:?}",
        rig.arm.violations()
    );
    // Nothing new is adopted while stopping.
    rig.command(&[0.0, 0.0, 0.0], 2);
    assert_eq!(rig.run(10).mode, Mode::Holding);
}

/// Inputs built by hand: one stamp rule end to end (through the validator
/// as the real-clock runtime takes them: `lhvp-runtime`'s `tests/stamps.rs`).
mod stamps {
    use super::*;
    use lhvp_hw::{JointState, Odometry};

    const PERIOD: u64 = 2_000_000;

    #[test]
    fn an_old_stamped_joint_state_does_not_make_a_live_driver_dead() {
        let mut core = Core::new(ExecConfig::default(), &limits(), 20.0);
        let state = |seq: u64, stamp: u64| JointState {
            seq,
            stamp: TimeNs(stamp),
            q: jv(&[0.1, -0.2, 0.3]),
            qd: jv(&[0.0, 0.0, 0.0]),
        };
        let odom = |seq: u64, stamp: u64| Odometry {
            seq,
            stamp: TimeNs(stamp),
            pose: lhvp_world::Pose2 {
                x_m: 0.0,
                y_m: 0.0,
                yaw_rad: 0.0,
            },
            v_mps: 0.0,
            yaw_rate_rps: 0.0,
        };
        for k in 1..2000u64 {
            let now = 1_000_000_000 + k * PERIOD;
            // Tick 500: one sample stamped a second ago (a driver's clock
            // hiccup); fresh ones before and after.
            let stamp = if k == 500 { now - 1_000_000_000 } else { now };
            let o = core.tick(&TickInput {
                now: TimeNs(now),
                odom: Some(odom(k, now)),
                joints: Some(state(k, stamp)),
                driver_dead: false,
                base_dead: false,
                stop: false,
            });
            assert_ne!(o.mode, Mode::Faulted, "tick {k}: {o:?}");
        }
    }
}
