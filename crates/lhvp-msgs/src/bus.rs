//! The iceoryx2 side: a node per process, the services under a prefix, the
//! one place their quality of service is set (every process must open them
//! alike), and node liveness.

use std::fmt::Debug;

use iceoryx2::node::NodeView;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

/// A publisher of `T` on one of the services.
pub type Pub<T> = Publisher<ipc::Service, T, ()>;
/// A subscriber of `T` on one of the services.
pub type Sub<T> = Subscriber<ipc::Service, T, ()>;

/// An iceoryx2 failure, with what was being done.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("iceoryx2: {what}: {why}")]
pub struct IpcError {
    /// What was being done.
    pub what: String,
    /// What iceoryx2 said.
    pub why: String,
}

fn ipc_err(what: impl Into<String>, why: impl Debug) -> IpcError {
    IpcError {
        what: what.into(),
        why: format!("{why:?}"),
    }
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

/// A participant: one iceoryx2 node and the services.
pub struct Bus {
    node: Node<ipc::Service>,
    services: Services,
}

/// A node seen in the system.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Peer {
    /// Its name.
    pub name: String,
    /// Its process.
    pub pid: i32,
    /// False when its process died without cleaning up.
    pub alive: bool,
}

impl Bus {
    /// Join as `role` under `prefix`. Resources left by participants that
    /// were killed are removed first, so a start after a crash needs no
    /// manual cleanup. Signals are left to the caller.
    pub fn join(prefix: &str, role: &str) -> Result<Self, IpcError> {
        iceoryx2::prelude::set_log_level(LogLevel::Error);
        let services = Services::new(prefix)?;
        let name = services.node_name(role);
        let node_name =
            NodeName::new(&name).map_err(|e| ipc_err(format!("node name `{name}`"), e))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| ipc_err(format!("creating node `{name}`"), e))?;
        node.try_cleanup_dead_nodes();
        Ok(Self { node, services })
    }

    /// The services.
    pub fn services(&self) -> &Services {
        &self.services
    }

    fn service<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        name: &str,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
        IpcError,
    > {
        let sn: ServiceName = name
            .try_into()
            .map_err(|e| ipc_err(format!("service name `{name}`"), e))?;
        self.node
            .service_builder(&sn)
            .publish_subscribe::<T>()
            .max_publishers(2)
            .max_subscribers(4)
            .max_nodes(8)
            .subscriber_max_buffer_size(64)
            .history_size(0)
            .open_or_create()
            .map_err(|e| ipc_err(format!("opening service `{name}`"), e))
    }

    /// A publisher on `service`.
    pub fn publisher<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        service: &str,
    ) -> Result<Publisher<ipc::Service, T, ()>, IpcError> {
        self.service::<T>(service)?
            .publisher_builder()
            .create()
            .map_err(|e| ipc_err(format!("publisher on `{service}`"), e))
    }

    /// A subscriber on `service`.
    pub fn subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        service: &str,
    ) -> Result<Subscriber<ipc::Service, T, ()>, IpcError> {
        self.service::<T>(service)?
            .subscriber_builder()
            .create()
            .map_err(|e| ipc_err(format!("subscriber on `{service}`"), e))
    }

    /// Every node in the system with a name under this prefix, alive or
    /// dead. Off the tick: it reads the file system.
    pub fn peers(&self) -> Vec<Peer> {
        let mut out = Vec::new();
        let prefix = format!("{}:", self.services.prefix);
        let _ = Node::<ipc::Service>::list(self.node.config(), |state| {
            let (details, alive) = match &state {
                NodeState::Alive(v) => (v.details().clone(), true),
                NodeState::Dead(v) => (v.details().clone(), false),
                _ => (None, true),
            };
            if let Some(d) = details {
                let name = d.name().as_str().to_string();
                if name.starts_with(&prefix) {
                    out.push(Peer {
                        name,
                        pid: d.process_id().value(),
                        alive,
                    });
                }
            }
            CallbackProgression::Continue
        });
        out
    }

    /// Remove what dead participants left behind.
    pub fn cleanup_dead(&self) -> u64 {
        self.node.try_cleanup_dead_nodes().cleanups
    }
}

/// The newest sample on a subscriber, draining the older ones (the tick
/// wants the latest state, not a queue). Allocation-free.
pub fn latest<T: Debug + ZeroCopySend + Copy + 'static>(
    sub: &Subscriber<ipc::Service, T, ()>,
) -> Result<Option<T>, IpcError> {
    let mut last = None;
    loop {
        match sub.receive() {
            Ok(Some(s)) => last = Some(*s),
            Ok(None) => return Ok(last),
            Err(e) => return Err(ipc_err("receiving", e)),
        }
    }
}

/// Publish by copy (the payloads are a few hundred bytes).
pub fn publish<T: Debug + ZeroCopySend + Copy + 'static>(
    p: &Publisher<ipc::Service, T, ()>,
    v: T,
) -> Result<(), IpcError> {
    p.send_copy(v)
        .map(|_| ())
        .map_err(|e| ipc_err("publishing", e))
}
