//! The stamp rule end to end: inputs built by hand, through the validator
//! as the real-clock runtime takes them, into the tick core.

use lhvp_exec::{Core, ExecConfig, HoldReason, Mode, TickInput};
use lhvp_hw::TimeNs;
use lhvp_kin::{JointDynamics, JointLimits, JointVec};
use lhvp_msgs::{JointStateMsg, OdometryMsg};
use lhvp_runtime::Validator;
use lhvp_runtime::validate::{MAX_FUTURE_SKEW_NS, to_array};

const PERIOD: u64 = 2_000_000;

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

fn joints_msg(seq: u64, stamp_ns: u64) -> JointStateMsg {
    JointStateMsg {
        seq,
        stamp_ns,
        n_joints: 3,
        q: to_array(&jv(&[0.1, -0.2, 0.3])),
        ..JointStateMsg::default()
    }
}

fn odom_msg(seq: u64, stamp_ns: u64) -> OdometryMsg {
    OdometryMsg {
        seq,
        stamp_ns,
        ..OdometryMsg::default()
    }
}

#[test]
fn a_sample_published_between_the_clock_read_and_the_receive_is_valid_input() {
    let mut core = Core::new(ExecConfig::default(), &limits(), 20.0);
    let mut jv_ = Validator::new(3, MAX_FUTURE_SKEW_NS);
    let mut ov = Validator::new(0, MAX_FUTURE_SKEW_NS);
    for k in 1..200u64 {
        let now = k * PERIOD;
        // Stamped 20 µs after the tick read its clock.
        let stamp = now + 20_000;
        let joints = jv_.joint_state(&joints_msg(k, stamp), now).ok();
        let odom = ov.odometry(&odom_msg(k, stamp), now).ok();
        assert!(joints.is_some() && odom.is_some(), "rejected at tick {k}");
        let o = core.tick(&TickInput {
            now: TimeNs(now),
            odom,
            joints,
            driver_dead: false,
            base_dead: false,
            stop: false,
        });
        assert_eq!(o.hold, HoldReason::None, "tick {k}: {o:?}");
        assert_ne!(o.mode, Mode::Holding, "tick {k}");
    }
    assert_eq!(
        core.counters().odom_rejected + core.counters().joints_rejected,
        0
    );
}
