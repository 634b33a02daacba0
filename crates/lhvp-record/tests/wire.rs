//! The recording's binary encoding: every record type round-trips to the
//! same bytes (NaN payloads included), and a payload cut at any length, or
//! with any byte changed, decodes to an error or a value, never a panic.

use lhvp_exec::{
    CommittedView, Delivery, ExecConfig, ExecOutput, ExecutedView, FaultReason, HoldReason, Mode,
    PlanRequest, PlanStatus, TickInput, TickOutput, Trigger, ViewEvent, ViewOutcome,
};
use lhvp_hw::{JointState, Odometry, TimeNs};
use lhvp_kin::{JointDynamics, JointLimits, JointVec};
use lhvp_motion::Setpoint;
use lhvp_record::record::TickRecord;
use lhvp_record::wire::{ExecInit, PlanRecord, Wire, from_bytes, to_bytes};
use lhvp_world::{BasePath, Pose2};

fn jv(v: &[f64]) -> JointVec {
    JointVec::from_slice(v).unwrap_or_else(|| panic!("too many joints"))
}

/// A NaN with a payload: only an encoding of the exact bits keeps it.
const ODD_NAN: f64 = f64::from_bits(0x7ff8_dead_beef_0001);

fn sp(k: f64) -> Setpoint {
    Setpoint {
        q: jv(&[k, -k, 0.5 * k, ODD_NAN, -0.0, 1e-300]),
        qd: jv(&[0.1 * k, 0.0, f64::INFINITY, f64::NEG_INFINITY, 2.0, 3.0]),
        qdd: jv(&[0.0; 6]),
    }
}

fn pose(k: f64) -> Pose2 {
    Pose2 {
        x_m: k,
        y_m: -2.0 * k,
        yaw_rad: 0.25 * k,
    }
}

fn inputs() -> Vec<TickInput> {
    let odom = Odometry {
        seq: 7,
        stamp: TimeNs(123_456_789),
        pose: pose(1.5),
        v_mps: 0.5,
        yaw_rate_rps: ODD_NAN,
    };
    let joints = JointState {
        seq: u64::MAX,
        stamp: TimeNs(u64::MAX - 1),
        q: jv(&[0.0, 1.0]),
        qd: jv(&[]),
    };
    let mut v = Vec::new();
    for (o, j) in [
        (None, None),
        (Some(odom), None),
        (None, Some(joints)),
        (Some(odom), Some(joints)),
    ] {
        // Every combination of the three flags.
        for bits in 0..8u8 {
            v.push(TickInput {
                now: TimeNs(42),
                odom: o,
                joints: j,
                driver_dead: bits & 1 != 0,
                base_dead: bits & 2 != 0,
                stop: bits & 4 != 0,
            });
        }
    }
    v
}

/// Every hold reason. The match below stops compiling when a reason is
/// added and not listed here, so none goes untested.
const ALL_HOLDS: [HoldReason; 9] = [
    HoldReason::None,
    HoldReason::StaleOdometry,
    HoldReason::StaleJoints,
    HoldReason::InvalidInput,
    HoldReason::NoPlan,
    HoldReason::Shutdown,
    HoldReason::BaseOffPath,
    HoldReason::BaseJump,
    HoldReason::BaseDead,
];

fn listed(h: HoldReason) -> bool {
    match h {
        HoldReason::None
        | HoldReason::StaleOdometry
        | HoldReason::StaleJoints
        | HoldReason::InvalidInput
        | HoldReason::NoPlan
        | HoldReason::Shutdown
        | HoldReason::BaseOffPath
        | HoldReason::BaseJump
        | HoldReason::BaseDead => ALL_HOLDS.contains(&h),
    }
}

fn core_outputs() -> Vec<TickOutput> {
    let modes = [
        Mode::Init,
        Mode::Ready,
        Mode::Running,
        Mode::Holding,
        Mode::Faulted,
    ];
    let holds = ALL_HOLDS;
    let faults = [
        FaultReason::None,
        FaultReason::LimitViolation,
        FaultReason::DriverDead,
    ];
    let mut v = Vec::new();
    for (i, mode) in modes.iter().enumerate() {
        for (j, hold) in holds.iter().enumerate() {
            v.push(TickOutput {
                tick: (i * 10 + j) as u64,
                mode: *mode,
                hold: *hold,
                fault: faults[(i + j) % 3],
                setpoint: sp(i as f64),
                publish: j % 2 == 0,
                arrived: i % 2 == 0,
                stream_trigger: (i + j) % 2 == 1,
            });
        }
    }
    v
}

fn outputs() -> Vec<ExecOutput> {
    let outcomes = [
        ViewOutcome::OnTime,
        ViewOutcome::Late { ticks: 99 },
        ViewOutcome::NotAdopted,
        ViewOutcome::Overtaken,
    ];
    let deliveries = [
        Delivery::None,
        Delivery::Accepted,
        Delivery::Late,
        Delivery::Stale,
        Delivery::Empty,
    ];
    let triggers = [Trigger::None, Trigger::View, Trigger::Stream];
    let request = PlanRequest {
        id: 3,
        step: 4,
        at_tick: 5000,
        start: sp(0.3),
        base: pose(2.0),
        progress_m: 3.25,
        executed: Some(ExecutedView {
            step: 3,
            base: pose(1.0),
            q: jv(&[0.1; 6]),
        }),
        ahead_of: Some(CommittedView {
            step: 4,
            q: jv(&[0.2; 6]),
        }),
    };
    let mut v = Vec::new();
    for (k, core) in core_outputs().into_iter().enumerate() {
        let ev = |o: usize| ViewEvent {
            step: k,
            outcome: outcomes[o % 4],
            q_err_rad: if o.is_multiple_of(2) { f64::NAN } else { 1e-4 },
        };
        v.push(ExecOutput {
            core,
            progress_m: k as f64 * 0.1,
            step: k,
            request: (k % 3 == 0).then_some(PlanRequest {
                executed: (k % 2 == 0).then_some(request.executed).flatten(),
                ahead_of: (k % 4 == 0).then_some(request.ahead_of).flatten(),
                ..request
            }),
            delivery: deliveries[k % 5],
            view: (k % 2 == 0).then(|| ev(k)),
            settled: (k % 3 == 1).then(|| ev(k + 1)),
            trigger: triggers[k % 3],
        });
    }
    v
}

fn init() -> ExecInit {
    ExecInit {
        cfg: ExecConfig::default(),
        limits: vec![
            JointLimits {
                lower: -1.0,
                upper: 2.0,
                dynamics: JointDynamics {
                    max_velocity: 1.0,
                    max_acceleration: 2.0,
                    max_jerk: 10.0,
                },
            };
            6
        ],
        max_trajectory_s: 10.0,
        path: BasePath {
            name: "zigzag-ü".into(),
            points_m: vec![[0.0, 0.0], [1.0, 2.0], [-3.5, 4.0]],
        },
        pose_s: vec![0.0, 1.0, 2.0],
        budget_ticks: 200,
    }
}

fn plans() -> Vec<PlanRecord> {
    [
        PlanStatus::Planned,
        PlanStatus::PathEnd,
        PlanStatus::MotionFailed,
    ]
    .iter()
    .enumerate()
    .map(|(k, status)| PlanRecord {
        request: k as u64,
        at_tick: 200 + k as u64,
        status: *status,
        step: k + 1,
        target: jv(&[0.5; 6]),
        duration_s: 1.25,
        samples: (0..k * 3).map(|i| sp(i as f64)).collect(),
        pass_index: (k * 2) as u64,
    })
    .collect()
}

fn ticks() -> Vec<TickRecord> {
    let ins = inputs();
    outputs()
        .into_iter()
        .enumerate()
        .map(|(k, output)| TickRecord {
            input: ins[k % ins.len()],
            delivered: (k % 2 == 0).then_some(k as u64),
            output,
        })
        .collect()
}

/// Encode, decode, encode again: the same bytes; then every cut and every
/// changed byte of the encoding decodes without a panic, and every cut is
/// an error.
fn round_trip_and_corrupt<T: Wire>(values: &[T], what: &'static str) -> usize {
    let mut checked = 0;
    for v in values {
        let b = to_bytes(v);
        let back: T = from_bytes(&b, what).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_eq!(to_bytes(&back), b, "{what}: re-encoding differs");
        for n in 0..b.len() {
            let e = from_bytes::<T>(&b[..n], what);
            assert!(e.is_err(), "{what} cut to {n} of {} bytes decoded", b.len());
        }
        let mut longer = b.clone();
        longer.push(0);
        let e = from_bytes::<T>(&longer, what).err();
        assert!(
            e.as_ref()
                .is_some_and(|e| e.why == "trailing bytes" && e.at == b.len()),
            "{what}: {e:?}"
        );
        for i in 0..b.len() {
            for x in [0x00u8, 0xff, b[i] ^ 0x01, b[i] ^ 0x80] {
                let mut c = b.clone();
                c[i] = x;
                let _ = from_bytes::<T>(&c, what);
            }
        }
        checked += 1;
    }
    checked
}

#[test]
fn every_record_type_round_trips_to_the_same_bytes_and_survives_corruption() {
    assert_eq!(round_trip_and_corrupt(&inputs(), "input"), 32);
    assert_eq!(round_trip_and_corrupt(&core_outputs(), "core output"), 45);
    assert_eq!(round_trip_and_corrupt(&outputs(), "output"), 45);
    assert_eq!(round_trip_and_corrupt(&ticks(), "tick"), 45);
    assert_eq!(round_trip_and_corrupt(&plans(), "plan"), 3);
    assert_eq!(round_trip_and_corrupt(&[init()], "init"), 1);
}

#[test]
fn decoded_values_are_the_encoded_ones_bit_for_bit() {
    assert!(ALL_HOLDS.iter().all(|&h| listed(h)));
    // The recording's hold codes are fixed, the status message's (0 none
    // ... 8 base dead): a recording replays with the reasons it was
    // written with.
    for (code, h) in ALL_HOLDS.iter().enumerate() {
        assert_eq!(to_bytes(h), vec![code as u8], "{h:?}");
    }
    // Every flag of the input, and every hold reason, decodes as itself.
    let ins = inputs();
    assert!(ins.iter().any(|i| i.base_dead) && ins.iter().any(|i| !i.base_dead));
    for i in &ins {
        let back: TickInput = from_bytes(&to_bytes(i), "input").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            (back.driver_dead, back.base_dead, back.stop),
            (i.driver_dead, i.base_dead, i.stop)
        );
    }
    for o in core_outputs() {
        let back: TickOutput =
            from_bytes(&to_bytes(&o), "core output").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            (back.mode, back.hold, back.fault),
            (o.mode, o.hold, o.fault)
        );
    }
    for t in ticks() {
        let back: TickRecord = from_bytes(&to_bytes(&t), "tick").unwrap_or_else(|e| panic!("{e}"));
        // PartialEq fails on NaN; the Debug text shows every field, and
        // the bits of the NaN with a payload are checked on their own.
        assert_eq!(format!("{back:?}"), format!("{t:?}"));
        assert_eq!(back.output.core.setpoint.q[3].to_bits(), ODD_NAN.to_bits());
    }
    let i = init();
    let back: ExecInit = from_bytes(&to_bytes(&i), "init").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(back, i);
    let p = plans();
    for p in &p {
        let back: PlanRecord = from_bytes(&to_bytes(p), "plan").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(format!("{back:?}"), format!("{p:?}"));
    }
}

#[test]
fn bad_tags_and_counts_are_named() {
    // An option tag that is neither 0 nor 1.
    let mut b = to_bytes(&inputs()[0]);
    b[8] = 2;
    let e = from_bytes::<TickInput>(&b, "input").err();
    assert!(
        e.as_ref()
            .is_some_and(|e| e.why == "not 0 or 1" && e.at == 9),
        "{e:?}"
    );
    // A joint vector longer than MAX_DOF.
    let mut b = to_bytes(&sp(1.0));
    b[0] = 200;
    let e = from_bytes::<Setpoint>(&b, "setpoint").err();
    assert!(
        e.as_ref().is_some_and(|e| e.why.contains("MAX_DOF")),
        "{e:?}"
    );
    // A sample count beyond what a plan can hold.
    let p = &plans()[0];
    let mut b = to_bytes(p);
    // The count of an empty sample list comes last but the view's sample.
    let at = b.len() - 16;
    b[at..at + 8].copy_from_slice(&u64::MAX.to_le_bytes());
    let e = from_bytes::<PlanRecord>(&b, "plan").err();
    assert!(
        e.as_ref().is_some_and(|e| e.why == "count too large"),
        "{e:?}"
    );
    // A mode past the last.
    let mut b = to_bytes(&core_outputs()[0]);
    b[8] = 5;
    let e = from_bytes::<TickOutput>(&b, "core output").err();
    assert!(
        e.as_ref()
            .is_some_and(|e| e.why == "unknown tag" && e.what == "mode"),
        "{e:?}"
    );
}
