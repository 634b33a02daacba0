//! The supervisor under random input sequences (proptest): whatever the
//! inputs do — stale, NaN, out of range, from the future, backwards,
//! duplicated, jumping, a dead driver or base, a stop, trajectories adopted
//! at random ticks and some of them corrupted — no setpoint that leaves is
//! beyond a limit or a jump (the independent checker, on the published
//! stream), and after any fault the arm is at rest, and silent, within the
//! brake's time.

#[path = "../support/proptest_config.rs"]
mod proptest_config;
#[path = "../support/setpoint_check.rs"]
mod setpoint_check;

use lhvp_exec::{Core, ExecConfig, Mode, TickInput};
use lhvp_hw::{JointState, Odometry, TimeNs};
use lhvp_kin::{JointDynamics, JointLimits, JointVec};
use lhvp_motion::MotionGenerator;
use lhvp_world::Pose2;
use proptest::prelude::*;
use setpoint_check::{Lim, Sample, check};

const DOF: usize = 3;

fn limits() -> Vec<JointLimits> {
    [(1.0, 2.0, 10.0), (1.5, 3.0, 15.0), (0.8, 1.5, 8.0)]
        .iter()
        .map(|&(v, a, j)| JointLimits {
            lower: -2.5,
            upper: 2.5,
            dynamics: JointDynamics {
                max_velocity: v,
                max_acceleration: a,
                max_jerk: j,
            },
        })
        .collect()
}

/// What the inputs do for a stretch of ticks.
#[derive(Clone, Copy, Debug)]
enum Event {
    Good,
    /// Neither stream sends anything new.
    Silent,
    /// No new odometry.
    StaleOdometry,
    NanJoints,
    NanOdometry,
    /// Joint state stamped in the future.
    FutureJoints,
    /// Odometry sequence going backwards.
    BackwardsOdometry,
    /// The same joint-state message again and again.
    DuplicateJoints,
    /// The measured joints jump by this much.
    JointJump(f64),
    /// A joint count that is not the robot's.
    WrongSize,
    DriverDead,
    BaseDead,
    Stop,
    /// A new trajectory to this target, adopted a few ticks on; corrupted
    /// at this sample by this much when the second is not zero.
    Command([f64; DOF], usize, f64),
}

fn event() -> impl Strategy<Value = Event> {
    let target = prop::array::uniform3(-2.0f64..2.0);
    prop_oneof![
        4 => Just(Event::Good),
        1 => Just(Event::Silent),
        1 => Just(Event::StaleOdometry),
        1 => Just(Event::NanJoints),
        1 => Just(Event::NanOdometry),
        1 => Just(Event::FutureJoints),
        1 => Just(Event::BackwardsOdometry),
        1 => Just(Event::DuplicateJoints),
        1 => (-1.0f64..1.0).prop_map(Event::JointJump),
        1 => Just(Event::WrongSize),
        1 => Just(Event::DriverDead),
        1 => Just(Event::BaseDead),
        1 => Just(Event::Stop),
        4 => (target, 0usize..400, prop_oneof![3 => Just(0.0), 1 => -0.5f64..0.5])
            .prop_map(|(t, k, dq)| Event::Command(t, k, dq)),
    ]
}

struct Run {
    core: Core,
    motion: MotionGenerator,
    q: JointVec,
    seq: u64,
    odom_seq: u64,
    published: Vec<(u64, lhvp_motion::Setpoint)>,
    faulted_at: Option<u64>,
    at_rest_after_fault: Option<u64>,
    published_after_rest: u64,
}

impl Run {
    fn tick(&mut self, e: Event) {
        let k = self.core.next_tick();
        let now = TimeNs(1_000_000_000 + k * 2_000_000);
        let fresh_joints = !matches!(e, Event::Silent | Event::DuplicateJoints);
        if fresh_joints {
            self.seq += 1;
        }
        let fresh_odom = !matches!(e, Event::Silent | Event::StaleOdometry);
        if fresh_odom {
            self.odom_seq += 1;
        }
        let mut q = self.q;
        if let Event::JointJump(d) = e {
            q[0] += d;
        }
        if matches!(e, Event::NanJoints) {
            q[1] = f64::NAN;
        }
        let joints = JointState {
            seq: self.seq,
            stamp: if matches!(e, Event::FutureJoints) {
                TimeNs(now.0 + 1_000_000_000)
            } else if fresh_joints {
                now
            } else {
                TimeNs(now.0.saturating_sub(2_000_000))
            },
            q: if matches!(e, Event::WrongSize) {
                JointVec::zeros(DOF + 1)
            } else {
                q
            },
            qd: JointVec::zeros(if matches!(e, Event::WrongSize) {
                DOF + 1
            } else {
                DOF
            }),
        };
        let odom = Odometry {
            seq: if matches!(e, Event::BackwardsOdometry) {
                1
            } else {
                self.odom_seq
            },
            stamp: now,
            pose: Pose2 {
                x_m: if matches!(e, Event::NanOdometry) {
                    f64::NAN
                } else {
                    0.0
                },
                y_m: 0.0,
                yaw_rad: 0.0,
            },
            v_mps: 0.0,
            yaw_rate_rps: 0.0,
        };
        if let Event::Command(target, bad_at, dq) = e {
            let at = k + 3;
            let from = self.core.setpoint_at(at);
            let slot = self.core.next_slot();
            if self
                .motion
                .plan_into(
                    &from,
                    &JointVec::from_slice(&target).unwrap_or(self.q),
                    slot,
                )
                .is_ok()
            {
                if dq != 0.0 {
                    slot.corrupt_for_test(bad_at, dq);
                }
                self.core.adopt_at(at);
            }
        }
        let out = self.core.tick(&TickInput {
            now,
            odom: Some(odom),
            joints: Some(joints),
            driver_dead: matches!(e, Event::DriverDead),
            base_dead: matches!(e, Event::BaseDead),
            stop: matches!(e, Event::Stop),
        });
        if out.mode == Mode::Faulted && self.faulted_at.is_none() {
            self.faulted_at = Some(k);
        }
        if out.publish {
            if self.at_rest_after_fault.is_some() {
                self.published_after_rest += 1;
            }
            self.published.push((k, out.setpoint));
            // Ideal tracking.
            self.q = out.setpoint.q;
        }
        let rest = out.setpoint.qd.as_slice().iter().all(|v| *v == 0.0)
            && out.setpoint.qdd.as_slice().iter().all(|v| *v == 0.0);
        if self.faulted_at.is_some() && self.at_rest_after_fault.is_none() && rest {
            self.at_rest_after_fault = Some(k);
        }
    }
}

proptest! {
    #![proptest_config(proptest_config::config(48, 0x5afe_5afe))]

    #[test]
    fn no_setpoint_beyond_a_limit_and_rest_within_the_brake_time_after_any_fault(
        events in prop::collection::vec((event(), 1usize..150), 1..40)
    ) {
        let lim = limits();
        let mut run = Run {
            core: Core::new(ExecConfig::default(), &lim, 20.0),
            motion: MotionGenerator::new(&lim),
            q: JointVec::from_slice(&[0.1, -0.2, 0.3]).unwrap_or(JointVec::zeros(DOF)),
            seq: 0,
            odom_seq: 0,
            published: Vec::new(),
            faulted_at: None,
            at_rest_after_fault: None,
            published_after_rest: 0,
        };
        for &(e, n) in &events {
            // A command is one event; the rest last their stretch.
            let n = if matches!(e, Event::Command(..)) { 1 } else { n };
            for _ in 0..n {
                run.tick(e);
            }
        }
        // And time for any brake to finish.
        for _ in 0..1000 {
            run.tick(Event::Good);
        }
        // The published stream, checked independently. A stream resumes
        // after a silence (Init, a fault reset never happens here): check
        // each unbroken run of consecutive ticks.
        let lims: Vec<Lim> = lim
            .iter()
            .map(|l| Lim {
                lower: l.lower,
                upper: l.upper,
                v: l.dynamics.max_velocity,
                a: l.dynamics.max_acceleration,
                j: l.dynamics.max_jerk,
            })
            .collect();
        let mut start = 0;
        let p = &run.published;
        for i in 1..=p.len() {
            if i == p.len() || p[i].0 != p[i - 1].0 + 1 {
                let stream: Vec<Sample> = p[start..i]
                    .iter()
                    .map(|(k, s)| Sample {
                        t_s: *k as f64 / 500.0,
                        q: s.q.as_slice().to_vec(),
                        qd: s.qd.as_slice().to_vec(),
                        qdd: s.qdd.as_slice().to_vec(),
                    })
                    .collect();
                let broken = check(&stream, &lims, 0.01, 1e-9);
                prop_assert!(broken.is_empty(), "{:?}", &broken[..broken.len().min(3)]);
                start = i;
            }
        }
        if let Some(f) = run.faulted_at {
            // The brake's worst case at these limits: v/a + 3·a/j ≤ 1.0 s.
            let rest = run.at_rest_after_fault;
            prop_assert!(rest.is_some(), "never at rest after the fault at tick {f}");
            let ticks = rest.unwrap_or(0) - f;
            prop_assert!(ticks <= 500, "{ticks} ticks from the fault to rest");
            prop_assert_eq!(run.published_after_rest, 0);
        }
    }
}
