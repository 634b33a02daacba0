//! # lhvp-msgs — the contract between lhvp and its peers
//!
//! One job: what a driver needs to talk to the executor, and nothing else.
//! A driver (the arm's, the base's, a recorder, a bridge; in Rust, or in C,
//! C++ or Python over iceoryx2's bindings) depends on this crate, or copies
//! what it says:
//!
//! - the payloads ([`types`]): `#[repr(C)]`, fixed size (up to
//!   [`MAX_JOINTS`] joints), each with `seq` (+1 per message) and
//!   `stamp_ns` (`CLOCK_MONOTONIC`, ns: one clock per host), and a stable
//!   type name ([`type_names`]), so that binaries built separately match or
//!   are refused by iceoryx2;
//! - the service names under a prefix ([`Services`]; default `lhvp`, so
//!   that two robots on one host do not collide): `<prefix>/base/odometry`,
//!   `<prefix>/arm/joint_state`, `<prefix>/arm/joint_setpoint`,
//!   `<prefix>/executor/status`, `<prefix>/camera/trigger`;
//! - the quality of service every service is opened with ([`qos`]): one
//!   writer per service, safe overflow, no history.
//!
//! Where the processes meet is the executor's iceoryx2 config: the root
//! `/tmp/lhvp-<uid>/` (or `/tmp/lhvp-<uid>-<name>/` in the namespace
//! [`NAMESPACE_ENV`] names) holds it as `iceoryx2.toml`, written when the
//! executor joins; a driver in another language loads it from there.
//!
//! Its only dependency is iceoryx2 (and `thiserror` for its one error).
//! How the executor opens the services, validates what arrives (every peer
//! is untrusted) and claims its role lives in `lhvp-runtime`.

pub mod services;
pub mod types;

pub use services::{IpcError, NAMESPACE_ENV, Services, qos};
pub use types::{
    JointSetpointMsg, JointStateMsg, MAX_JOINTS, OdometryMsg, PingMsg, StatusMsg, TriggerMsg,
    type_names,
};
