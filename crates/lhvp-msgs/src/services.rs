//! The service names under a prefix, the one quality of service they are
//! opened with, and the error of a name that is not one.

/// An iceoryx2 failure, with what was being done.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("iceoryx2: {what}: {why}")]
pub struct IpcError {
    /// What was being done.
    pub what: String,
    /// What iceoryx2 said.
    pub why: String,
}

/// The service names under a prefix.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Services {
    prefix: String,
}

impl Services {
    /// Under `prefix`: letters, digits, `_`, `-` and `/`, not starting or
    /// ending with `/`.
    pub fn new(prefix: &str) -> Result<Self, IpcError> {
        let ok = !prefix.is_empty()
            && prefix.len() <= 64
            && !prefix.starts_with('/')
            && !prefix.ends_with('/')
            && prefix
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '/'));
        if !ok {
            return Err(IpcError {
                what: format!("service prefix `{prefix}`"),
                why: "allowed: 1 to 64 of A-Z a-z 0-9 _ - /, not starting or ending with /".into(),
            });
        }
        Ok(Self {
            prefix: prefix.into(),
        })
    }

    /// The prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// `<prefix>/base/odometry`.
    pub fn odometry(&self) -> String {
        format!("{}/base/odometry", self.prefix)
    }
    /// `<prefix>/arm/joint_state`.
    pub fn joint_state(&self) -> String {
        format!("{}/arm/joint_state", self.prefix)
    }
    /// `<prefix>/arm/joint_setpoint`.
    pub fn joint_setpoint(&self) -> String {
        format!("{}/arm/joint_setpoint", self.prefix)
    }
    /// `<prefix>/executor/status`.
    pub fn status(&self) -> String {
        format!("{}/executor/status", self.prefix)
    }
    /// `<prefix>/camera/trigger`.
    pub fn trigger(&self) -> String {
        format!("{}/camera/trigger", self.prefix)
    }
    /// `<prefix>/bench/ping`.
    pub fn ping(&self) -> String {
        format!("{}/bench/ping", self.prefix)
    }
    /// The node name of a process role (`executor`, `mock-base`, …).
    pub fn node_name(&self, role: &str) -> String {
        format!("{}:{role}", self.prefix)
    }
}

/// The environment variable that names the iceoryx2 namespace a process
/// joins (`lhvp_runtime::bus::Namespace::from_env`); unset or empty, the
/// default one.
pub const NAMESPACE_ENV: &str = "LHVP_IPC_NAMESPACE";

/// The quality of service every service is opened with, and required of a
/// service that exists already.
pub mod qos {
    /// Safe overflow: a full subscriber buffer loses its oldest sample; a
    /// publisher never waits for a reader.
    pub const SAFE_OVERFLOW: bool = true;
    /// One writer per service.
    pub const MAX_PUBLISHERS: usize = 1;
    /// Readers: the executor or driver, a recorder or bridge, tests.
    pub const MAX_SUBSCRIBERS: usize = 8;
    /// Nodes with the service open.
    pub const MAX_NODES: usize = 16;
    /// Samples a subscriber's buffer holds.
    pub const BUFFER: usize = 64;
    /// No history for late joiners: a stale sample is worse than none.
    pub const HISTORY: usize = 0;
}
