//! Validation field by field: every number of every payload, non-finite in
//! each of its three ways; joint counts; the clock-skew boundary; the
//! sequence rule; and the counters, which count each rejection once.

use lhvp_msgs::{JointSetpointMsg, JointStateMsg, MAX_JOINTS, OdometryMsg};
use lhvp_runtime::{Reject, Validator};

const BAD: [f64; 3] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
const NOW: u64 = 1_000_000_000;
const SKEW: u64 = 50_000;

fn odom(seq: u64) -> OdometryMsg {
    OdometryMsg {
        seq,
        stamp_ns: NOW - 1000,
        x_m: 1.0,
        y_m: 2.0,
        yaw_rad: 0.5,
        v_mps: 0.5,
        yaw_rate_rps: 0.1,
        publish_ns: NOW,
    }
}

fn joints(seq: u64, n: u32) -> JointStateMsg {
    JointStateMsg {
        seq,
        stamp_ns: NOW - 1000,
        n_joints: n,
        q: [0.25; MAX_JOINTS],
        qd: [0.0; MAX_JOINTS],
        ..JointStateMsg::default()
    }
}

fn setpoint(seq: u64, n: u32) -> JointSetpointMsg {
    JointSetpointMsg {
        seq,
        stamp_ns: NOW - 1000,
        n_joints: n,
        q: [0.25; MAX_JOINTS],
        ..JointSetpointMsg::default()
    }
}

#[test]
fn every_non_finite_odometry_field_is_rejected_and_counted() {
    let fields: [fn(&mut OdometryMsg) -> &mut f64; 5] = [
        |m| &mut m.x_m,
        |m| &mut m.y_m,
        |m| &mut m.yaw_rad,
        |m| &mut m.v_mps,
        |m| &mut m.yaw_rate_rps,
    ];
    let mut v = Validator::new(6, SKEW);
    let mut seq = 1;
    assert!(v.odometry(&odom(seq), NOW).is_ok());
    for (f, field) in fields.iter().enumerate() {
        for bad in BAD {
            let mut m = odom(seq + 1);
            *field(&mut m) = bad;
            assert_eq!(
                v.odometry(&m, NOW),
                Err(Reject::NonFinite),
                "field {f} = {bad}"
            );
        }
        // A rejected message does not move the sequence on.
        seq += 1;
        let ok = v
            .odometry(&odom(seq), NOW)
            .unwrap_or_else(|e| panic!("{e:?}"));
        assert_eq!(ok.seq, seq);
    }
    let r = v.rejected();
    assert_eq!(r.non_finite, 15);
    assert_eq!(r.total(), 15);
}

#[test]
fn every_non_finite_joint_value_in_use_is_rejected_and_the_rest_not_looked_at() {
    for dof in [1usize, 6, MAX_JOINTS] {
        let mut v = Validator::new(dof, SKEW);
        let mut s = Validator::new(dof, SKEW);
        let mut seq = 0;
        let mut expected = 0;
        for i in 0..MAX_JOINTS {
            for bad in BAD {
                seq += 1;
                let in_use = i < dof;
                for which in 0..2 {
                    let mut m = joints(seq, dof as u32);
                    if which == 0 {
                        m.q[i] = bad
                    } else {
                        m.qd[i] = bad
                    }
                    let r = v.joint_state(&m, NOW);
                    if in_use {
                        assert_eq!(
                            r.err(),
                            Some(Reject::NonFinite),
                            "dof {dof} joint {i} = {bad}"
                        );
                        expected += 1;
                    } else {
                        let st = r.unwrap_or_else(|e| panic!("dof {dof} joint {i}: {e:?}"));
                        assert_eq!(st.q.len(), dof);
                        seq += 1;
                    }
                }
                for which in 0..3 {
                    let mut m = setpoint(seq, dof as u32);
                    match which {
                        0 => m.q[i] = bad,
                        1 => m.qd[i] = bad,
                        _ => m.qdd[i] = bad,
                    }
                    let r = s.setpoint(&m, NOW);
                    assert_eq!(
                        r.is_err(),
                        in_use,
                        "setpoint dof {dof} joint {i} field {which}"
                    );
                    if in_use {
                        assert_eq!(r.err(), Some(Reject::NonFinite));
                    } else {
                        seq += 1;
                    }
                }
            }
        }
        assert_eq!(v.rejected().non_finite, expected);
        assert_eq!(v.rejected().total(), expected);
        assert_eq!(s.rejected().non_finite, expected / 2 * 3);
    }
}

#[test]
fn a_joint_count_other_than_the_robots_is_rejected_and_so_is_a_robot_beyond_max_joints() {
    let mut v = Validator::new(6, SKEW);
    for (k, n) in [
        0u32,
        5,
        7,
        MAX_JOINTS as u32,
        MAX_JOINTS as u32 + 1,
        u32::MAX,
    ]
    .iter()
    .enumerate()
    {
        assert_eq!(
            v.joint_state(&joints(k as u64 + 1, *n), NOW).err(),
            Some(Reject::JointCount),
            "n = {n}"
        );
        assert_eq!(
            v.setpoint(&setpoint(k as u64 + 1, *n), NOW).err(),
            Some(Reject::JointCount),
            "n = {n}"
        );
    }
    assert_eq!(v.rejected().joint_count, 12);
    assert!(v.joint_state(&joints(1, 6), NOW).is_ok());
    // A robot with more joints than a payload holds: nothing is accepted,
    // and nothing reads past the arrays.
    let mut big = Validator::new(MAX_JOINTS + 1, SKEW);
    let n = MAX_JOINTS as u32 + 1;
    assert_eq!(
        big.joint_state(&joints(1, n), NOW).err(),
        Some(Reject::JointCount)
    );
    assert_eq!(
        big.setpoint(&setpoint(1, n), NOW).err(),
        Some(Reject::JointCount)
    );
}

#[test]
fn the_skew_boundary_is_exact() {
    let mut v = Validator::new(6, SKEW);
    let mut m = odom(1);
    m.stamp_ns = NOW + SKEW;
    assert!(
        v.odometry(&m, NOW).is_ok(),
        "exactly the allowed skew ahead"
    );
    let mut m = odom(2);
    m.stamp_ns = NOW + SKEW + 1;
    assert_eq!(v.odometry(&m, NOW), Err(Reject::FromFuture));
    // Near the end of the clock nothing overflows.
    let mut m = odom(3);
    m.stamp_ns = u64::MAX;
    assert!(v.odometry(&m, u64::MAX - SKEW).is_ok());
    let mut j = Validator::new(6, 0);
    let mut s = joints(1, 6);
    s.stamp_ns = NOW;
    assert!(
        j.joint_state(&s, NOW).is_ok(),
        "a stamp of now is not from the future"
    );
    s.seq = 2;
    s.stamp_ns = NOW + 1;
    assert_eq!(j.joint_state(&s, NOW).err(), Some(Reject::FromFuture));
    assert_eq!((v.rejected().from_future, j.rejected().from_future), (1, 1));
}

#[test]
fn the_sequence_must_rise_and_may_jump() {
    let mut v = Validator::new(6, SKEW);
    assert!(v.odometry(&odom(0), NOW).is_ok(), "any first number");
    assert_eq!(
        v.odometry(&odom(0), NOW),
        Err(Reject::SeqBackwards),
        "the same again"
    );
    assert!(
        v.odometry(&odom(1_000_000), NOW).is_ok(),
        "a jump forward (messages lost)"
    );
    assert_eq!(v.odometry(&odom(999_999), NOW), Err(Reject::SeqBackwards));
    // The sequence is checked before the values: a repeated message with
    // a NaN counts as a repeat.
    let mut m = odom(5);
    m.x_m = f64::NAN;
    assert_eq!(v.odometry(&m, NOW), Err(Reject::SeqBackwards));
    let r = v.rejected();
    assert_eq!((r.seq_backwards, r.non_finite, r.total()), (3, 0, 3));
}

#[test]
fn a_stamp_within_the_skew_is_taken_as_now_and_one_going_backwards_is_rejected() {
    let mut v = Validator::new(6, SKEW);
    let mut m = joints(1, 6);
    m.stamp_ns = NOW + SKEW / 2;
    let j = v.joint_state(&m, NOW).unwrap_or_else(|e| panic!("{e:?}"));
    assert_eq!(
        j.stamp.0, NOW,
        "clamped to now: never from the future downstream"
    );
    let mut old = joints(2, 6);
    old.stamp_ns = NOW - 10_000_000;
    assert_eq!(v.joint_state(&old, NOW), Err(Reject::StampBackwards));
    assert_eq!(v.rejected().stamp_backwards, 1);
    assert_eq!(v.rejected().total(), 1);
}

#[test]
fn a_restarted_writer_is_resynchronised_counted_and_the_domain_sequence_keeps_rising() {
    let mut v = Validator::new(6, SKEW);
    let mut seqs = Vec::new();
    for s in 100..105 {
        let o = v
            .from_source(7)
            .odometry(&odom(s), NOW)
            .unwrap_or_else(|e| panic!("{e:?}"));
        seqs.push(o.seq);
    }
    // The same writer going backwards is still refused.
    assert_eq!(
        v.from_source(7).odometry(&odom(1), NOW),
        Err(Reject::SeqBackwards)
    );
    // A new writer (the base restarted) starts from 1 again: accepted.
    for s in 1..4 {
        let o = v
            .from_source(8)
            .odometry(&odom(s), NOW)
            .unwrap_or_else(|e| panic!("{e:?}"));
        seqs.push(o.seq);
    }
    assert_eq!(v.restarts(), 1);
    assert_eq!(v.rejected().total(), 1);
    assert!(seqs.windows(2).all(|w| w[1] > w[0]), "{seqs:?}");
}

/// The total is the sum of every reason's count, each counted once.
#[test]
fn the_total_is_every_reason_counted_once() {
    let mut v = Validator::new(6, SKEW);
    assert_eq!(v.rejected().total(), 0);
    assert!(v.odometry(&odom(5), NOW).is_ok());
    let mut nan = odom(6);
    nan.x_m = f64::NAN;
    let mut future = odom(7);
    future.stamp_ns = NOW + 10 * SKEW;
    let rejects = [
        v.odometry(&odom(5), NOW).err(), // sequence backwards
        v.odometry(&nan, NOW).err(),     // non-finite
        v.odometry(&future, NOW).err(),  // from the future
        v.odometry(&future, NOW).err(),  // again
    ];
    assert_eq!(
        rejects,
        [
            Some(Reject::SeqBackwards),
            Some(Reject::NonFinite),
            Some(Reject::FromFuture),
            Some(Reject::FromFuture)
        ]
    );
    let mut j = Validator::new(6, SKEW);
    assert_eq!(
        j.joint_state(&joints(1, 3), NOW).err(),
        Some(Reject::JointCount)
    );
    let r = v.rejected();
    assert_eq!((r.seq_backwards, r.non_finite, r.from_future), (1, 1, 2));
    assert_eq!(r.total(), 4);
    assert_eq!(j.rejected().total(), 1);
}

/// A writer that changes before any sample of the stream was accepted is
/// no restart (nothing to resynchronise); two changes after are two.
#[test]
fn restarts_count_writer_changes_after_a_sample_was_taken() {
    let mut v = Validator::new(6, SKEW);
    assert_eq!(v.restarts(), 0);
    let mut bad = odom(1);
    bad.y_m = f64::INFINITY;
    assert!(v.from_source(1).odometry(&bad, NOW).is_err());
    assert!(v.from_source(2).odometry(&odom(1), NOW).is_ok());
    assert_eq!(v.restarts(), 0, "a change before anything was accepted");
    assert!(v.from_source(2).odometry(&odom(2), NOW).is_ok());
    assert_eq!(v.restarts(), 0, "the same writer");
    assert!(v.from_source(3).odometry(&odom(1), NOW).is_ok());
    assert!(v.from_source(4).odometry(&odom(1), NOW).is_ok());
    assert_eq!(v.restarts(), 2);
}

/// A joint vector into a payload array: its values first, zeros after.
#[test]
fn to_array_copies_the_joints_in_use_and_zeroes_the_rest() {
    let v = lhvp_kin::JointVec::from_slice(&[0.5, -1.5, 2.0]).unwrap_or_else(|| panic!("dof"));
    let a = lhvp_runtime::validate::to_array(&v);
    assert_eq!(&a[..3], &[0.5, -1.5, 2.0]);
    assert!(a[3..].iter().all(|x| *x == 0.0), "{a:?}");
    assert_eq!(a.len(), MAX_JOINTS);
}
