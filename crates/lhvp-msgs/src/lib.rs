//! # lhvp-msgs — the IPC wire
//!
//! One job: what crosses process boundaries over iceoryx2 (zero-copy shared
//! memory), and how it gets in. Every payload is `#[repr(C)]`, fixed size
//! (up to [`MAX_JOINTS`] joints), carries `seq` and `stamp_ns`, and has a
//! stable type name (`lhvp::…::v1`), so binaries built separately match or
//! are refused by iceoryx2. Validation from raw payload to the executor's
//! domain values ([`validate`]) is the only way in.
//!
//! Services, under a configurable prefix (default `lhvp`) so that two robots
//! on one host do not collide: `<prefix>/base/odometry`,
//! `<prefix>/arm/joint_state`, `<prefix>/arm/joint_setpoint`,
//! `<prefix>/executor/status`, `<prefix>/camera/trigger`.

pub mod bus;
pub mod clock;
pub mod types;
pub mod validate;

pub use bus::{Bus, IpcError, Services};
pub use clock::monotonic_ns;
pub use types::{
    JointSetpointMsg, JointStateMsg, MAX_JOINTS, OdometryMsg, PingMsg, StatusMsg, TriggerMsg,
};
pub use validate::{Reject, Rejected, Validator};
