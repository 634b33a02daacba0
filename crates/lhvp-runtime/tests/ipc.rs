//! Messages through iceoryx2: in one process, and between two (this test
//! binary re-runs itself as the publisher).

use std::process::Command;
use std::time::{Duration, Instant};

use lhvp_msgs::{JointStateMsg, OdometryMsg};
use lhvp_runtime::bus::{latest, publish};
use lhvp_runtime::{Bus, Validator, monotonic_ns};

fn prefix(tag: &str) -> String {
    format!("lhvp-test-{tag}-{}", std::process::id())
}

fn odom(seq: u64) -> OdometryMsg {
    let now = monotonic_ns();
    OdometryMsg {
        seq,
        stamp_ns: now,
        x_m: 0.5 * seq as f64,
        y_m: -1.25,
        yaw_rad: 0.3,
        v_mps: 0.5,
        yaw_rate_rps: 0.0,
        publish_ns: now,
    }
}

#[test]
fn a_message_round_trips_in_one_process_and_is_validated() {
    let p = prefix("inproc");
    let a = Bus::join(&p, "pub").unwrap_or_else(|e| panic!("{e}"));
    let b = Bus::join(&p, "sub").unwrap_or_else(|e| panic!("{e}"));
    let name = a.services().odometry();
    assert_eq!(name, format!("{p}/base/odometry"));
    let sub = b
        .subscriber::<OdometryMsg>(&name)
        .unwrap_or_else(|e| panic!("{e}"));
    let pubr = a
        .publisher::<OdometryMsg>(&name)
        .unwrap_or_else(|e| panic!("{e}"));
    for seq in 1..=3 {
        publish(&pubr, odom(seq)).unwrap_or_else(|e| panic!("{e}"));
    }
    // The newest of the three, bit for bit.
    let got = latest(&sub).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(got.map(|m| m.seq), Some(3));
    assert_eq!(got.map(|m| m.x_m.to_bits()), Some(1.5f64.to_bits()));
    let mut v = Validator::new(6, 10_000);
    let o = v
        .odometry(&got.unwrap_or_default(), monotonic_ns())
        .unwrap_or_else(|e| panic!("{e:?}"));
    assert_eq!(o.pose.y_m, -1.25);
    // The same message again is a sequence going backwards.
    assert!(
        v.odometry(&got.unwrap_or_default(), monotonic_ns())
            .is_err()
    );
    assert_eq!(v.rejected().seq_backwards, 1);
    // Nothing new: nothing.
    assert_eq!(latest(&sub).unwrap_or_else(|e| panic!("{e}")), None);

    // Bad payloads through the bus are rejected and counted by kind.
    let mut nan = odom(4);
    nan.x_m = f64::NAN;
    let mut future = odom(5);
    future.stamp_ns += 10_000_000_000;
    for (m, _) in [(nan, "nan"), (future, "future"), (odom(2), "backwards")] {
        publish(&pubr, m).unwrap_or_else(|e| panic!("{e}"));
        let got = latest(&sub)
            .unwrap_or_else(|e| panic!("{e}"))
            .unwrap_or_default();
        assert!(v.odometry(&got, monotonic_ns()).is_err());
    }
    let r = v.rejected();
    assert_eq!(
        (r.non_finite, r.from_future, r.seq_backwards),
        (1, 1, 2),
        "{r:?}"
    );
}

#[test]
fn a_bad_prefix_is_refused_with_what_is_allowed() {
    for bad in ["", "/lhvp", "lhvp/", "robot one", "a*b"] {
        let e = Bus::join(bad, "x")
            .err()
            .unwrap_or_else(|| panic!("`{bad}` accepted"));
        assert!(e.to_string().contains("allowed"), "{e}");
    }
}

const CHILD: &str = "LHVP_MSGS_TEST_CHILD_PREFIX";

/// The publisher side of the cross-process test. It is not a test of its
/// own: `a_message_crosses_processes` runs it in a child process with the
/// prefix to publish under (so it is ignored in every other run).
#[test]
#[ignore = "the child of a_message_crosses_processes, which runs it"]
fn child_publisher() {
    let p = std::env::var(CHILD)
        .unwrap_or_else(|_| panic!("run by a_message_crosses_processes, which sets {CHILD}"));
    let bus = Bus::join(&p, "child").unwrap_or_else(|e| panic!("{e}"));
    let pubr = bus
        .publisher::<JointStateMsg>(&bus.services().joint_state())
        .unwrap_or_else(|e| panic!("{e}"));
    for seq in 1..=4000u64 {
        let mut m = JointStateMsg {
            seq,
            stamp_ns: monotonic_ns(),
            n_joints: 6,
            ..JointStateMsg::default()
        };
        m.q[0] = seq as f64 * 0.001;
        m.publish_ns = m.stamp_ns;
        publish(&pubr, m).unwrap_or_else(|e| panic!("publish {seq}: {e}"));
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_message_crosses_processes() {
    let p = prefix("xproc");
    let bus = Bus::join(&p, "parent").unwrap_or_else(|e| panic!("{e}"));
    let sub = bus
        .subscriber::<JointStateMsg>(&bus.services().joint_state())
        .unwrap_or_else(|e| panic!("{e}"));
    let exe = std::env::current_exe().unwrap_or_else(|e| panic!("{e}"));
    let mut child = Command::new(exe)
        .args(["--exact", "child_publisher", "--ignored", "--nocapture"])
        .env(CHILD, &p)
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    let child_pid = child.id() as i32;
    let mut v = Validator::new(6, 1_000_000);
    let t0 = Instant::now();
    let mut got = None;
    while t0.elapsed() < Duration::from_secs(20) {
        if let Some(m) = latest(&sub).unwrap_or_else(|e| panic!("{e}")) {
            let s = v
                .joint_state(&m, monotonic_ns())
                .unwrap_or_else(|e| panic!("{e:?}"));
            // The other process's stamps are on the same clock.
            assert!(monotonic_ns() >= s.stamp.0);
            assert!((s.q[0] - m.seq as f64 * 0.001).abs() < 1e-15);
            got = Some(s.seq);
            if s.seq > 20 {
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    // The child's node is listed under the prefix, alive, with its pid.
    let peers = bus.peers();
    let seen = peers
        .iter()
        .any(|q| q.name == format!("{p}:child") && q.alive && q.pid == child_pid);
    let _ = child.kill();
    let _ = child.wait();
    assert!(got.is_some_and(|s| s > 20), "received up to {got:?}");
    assert!(seen, "child {child_pid} not among {peers:?}");
}
