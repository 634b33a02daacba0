//! What a peer built elsewhere relies on: the type names it must declare
//! are the ones iceoryx2 compares, and the service names are the prefix's.
#![allow(unsafe_code)]

use iceoryx2::prelude::ZeroCopySend;
use lhvp_msgs::{
    JointSetpointMsg, JointStateMsg, OdometryMsg, PingMsg, Services, StatusMsg, TriggerMsg,
    type_names,
};

fn name_of<T: ZeroCopySend>() -> &'static str {
    // SAFETY: `type_name` only reads the name the derive gave the type.
    unsafe { <T as ZeroCopySend>::type_name() }
}

#[test]
fn the_published_type_names_are_the_ones_iceoryx2_compares() {
    assert_eq!(name_of::<OdometryMsg>(), type_names::ODOMETRY);
    assert_eq!(name_of::<JointStateMsg>(), type_names::JOINT_STATE);
    assert_eq!(name_of::<JointSetpointMsg>(), type_names::JOINT_SETPOINT);
    assert_eq!(name_of::<StatusMsg>(), type_names::STATUS);
    assert_eq!(name_of::<TriggerMsg>(), type_names::TRIGGER);
    assert_eq!(name_of::<PingMsg>(), type_names::PING);
}

#[test]
fn service_names_are_under_the_prefix_and_bad_prefixes_are_named() {
    let s = Services::new("robot-2/lhvp").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.odometry(), "robot-2/lhvp/base/odometry");
    assert_eq!(s.joint_state(), "robot-2/lhvp/arm/joint_state");
    assert_eq!(s.joint_setpoint(), "robot-2/lhvp/arm/joint_setpoint");
    assert_eq!(s.status(), "robot-2/lhvp/executor/status");
    assert_eq!(s.trigger(), "robot-2/lhvp/camera/trigger");
    for bad in ["", "/lhvp", "lhvp/", "lh vp", "lhvp+1", &"x".repeat(65)] {
        let e = Services::new(bad)
            .err()
            .unwrap_or_else(|| panic!("`{bad}` accepted"));
        assert!(e.to_string().contains("service prefix"), "{e}");
    }
}
