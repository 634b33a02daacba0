//! The payloads. Each is plain data: `#[repr(C)]`, no pointers, fixed
//! size; the type name is part of the contract.

use iceoryx2::prelude::ZeroCopySend;

/// Joints a payload can carry.
pub const MAX_JOINTS: usize = 8;

/// `<prefix>/base/odometry`: pose and twist of the base in `map`.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("lhvp::OdometryMsg::v1")]
pub struct OdometryMsg {
    /// Sequence number, +1 per message.
    pub seq: u64,
    /// Monotonic time of the measurement, ns (CLOCK_MONOTONIC).
    pub stamp_ns: u64,
    /// x in `map`, m.
    pub x_m: f64,
    /// y in `map`, m.
    pub y_m: f64,
    /// Heading, rad.
    pub yaw_rad: f64,
    /// Forward speed, m/s.
    pub v_mps: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate_rps: f64,
    /// When it was published, ns (for latency measurement).
    pub publish_ns: u64,
}

/// `<prefix>/arm/joint_state`: measured joint positions and velocities.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("lhvp::JointStateMsg::v1")]
pub struct JointStateMsg {
    /// Sequence number.
    pub seq: u64,
    /// Monotonic time of the measurement, ns.
    pub stamp_ns: u64,
    /// Joints used (the rest are zero).
    pub n_joints: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// Positions, rad.
    pub q: [f64; MAX_JOINTS],
    /// Velocities, rad/s.
    pub qd: [f64; MAX_JOINTS],
    /// When it was published, ns.
    pub publish_ns: u64,
}

/// `<prefix>/arm/joint_setpoint`: commanded positions, velocities and
/// accelerations.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("lhvp::JointSetpointMsg::v1")]
pub struct JointSetpointMsg {
    /// Sequence number.
    pub seq: u64,
    /// The tick's time, ns.
    pub stamp_ns: u64,
    /// Joints used.
    pub n_joints: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// Positions, rad.
    pub q: [f64; MAX_JOINTS],
    /// Velocities, rad/s.
    pub qd: [f64; MAX_JOINTS],
    /// Accelerations, rad/s².
    pub qdd: [f64; MAX_JOINTS],
    /// Publish time of the newest odometry the tick had read, ns (0: none).
    pub odom_publish_ns: u64,
    /// Publish time of the newest joint state the tick had read, ns.
    pub joints_publish_ns: u64,
    /// Set when this odometry or joint state was first used by this tick
    /// (bit 0: odometry, bit 1: joint state): the end-to-end latency
    /// samples.
    pub fresh: u32,
    /// Reserved, zero.
    pub reserved2: u32,
}

/// `<prefix>/executor/status`: mode, step, view, counters, last fault.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("lhvp::StatusMsg::v1")]
pub struct StatusMsg {
    /// Sequence number.
    pub seq: u64,
    /// Time, ns.
    pub stamp_ns: u64,
    /// Tick index.
    pub tick: u64,
    /// 0 Init, 1 Ready, 2 Running, 3 Holding, 4 Faulted.
    pub mode: u8,
    /// Hold reason (0 none, 1 stale odometry, 2 stale joints, 3 invalid
    /// input, 4 no plan, 5 shutdown, 6 base off the path, 7 base jump,
    /// 8 base dead).
    pub hold: u8,
    /// Fault (0 none, 1 limit violation, 2 driver dead).
    pub fault: u8,
    /// 1 when the executor has finished the patrol.
    pub finished: u8,
    /// Last base pose reached.
    pub step: u32,
    /// Views on time so far.
    pub views_on_time: u32,
    /// Views late so far.
    pub views_late: u32,
    /// Views missed so far (not adopted or overtaken).
    pub views_missed: u32,
    /// Plans adopted.
    pub adopted: u32,
    /// Plans late.
    pub late_plans: u32,
    /// Inputs rejected by validation.
    pub rejected: u32,
    /// Reserved, zero.
    pub reserved: u32,
}

/// `<prefix>/camera/trigger`: a frame to keep.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("lhvp::TriggerMsg::v1")]
pub struct TriggerMsg {
    /// Sequence number.
    pub seq: u64,
    /// Time, ns.
    pub stamp_ns: u64,
    /// 1 a planned view, 2 a stream frame.
    pub kind: u32,
    /// The view's step (for kind 1).
    pub step: u32,
}

/// `<prefix>/bench/ping`: a stamp, for the raw publish→receive latency
/// between two processes (the reference of the latency benchmark).
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("lhvp::PingMsg::v1")]
pub struct PingMsg {
    /// Sequence number.
    pub seq: u64,
    /// When it was published, ns.
    pub publish_ns: u64,
}

/// The payloads' type names, as iceoryx2 compares them: a peer built
/// elsewhere (C, C++, Python) must declare its payload types under these
/// names, with the same layout, or iceoryx2 refuses the connection.
pub mod type_names {
    /// [`super::OdometryMsg`].
    pub const ODOMETRY: &str = "lhvp::OdometryMsg::v1";
    /// [`super::JointStateMsg`].
    pub const JOINT_STATE: &str = "lhvp::JointStateMsg::v1";
    /// [`super::JointSetpointMsg`].
    pub const JOINT_SETPOINT: &str = "lhvp::JointSetpointMsg::v1";
    /// [`super::StatusMsg`].
    pub const STATUS: &str = "lhvp::StatusMsg::v1";
    /// [`super::TriggerMsg`].
    pub const TRIGGER: &str = "lhvp::TriggerMsg::v1";
    /// [`super::PingMsg`].
    pub const PING: &str = "lhvp::PingMsg::v1";
}
