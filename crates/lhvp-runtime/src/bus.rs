//! The iceoryx2 side: a node per process, the services under a prefix, the
//! one place their quality of service is set and checked (every process
//! opens them alike, and a service someone else created otherwise is
//! refused), the project's own iceoryx2 config, and node liveness.
//!
//! The config is never looked up (iceoryx2 would read
//! `./config/iceoryx2.toml` from the working directory first): every
//! process uses [`config`], whose root is a directory of the user's own
//! (mode 0700) and whose files are prefixed `lhvp_`, or those of the
//! [`Namespace`] that `LHVP_IPC_NAMESPACE` names. Drivers written in C++
//! or Python load the same settings from `<root>/iceoryx2.toml`, which
//! [`Bus::join`] writes.

use std::fmt::Debug;
use std::path::PathBuf;

use iceoryx2::node::NodeView;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

pub use lhvp_msgs::{IpcError, NAMESPACE_ENV, Services, qos};

/// A publisher of `T` on one of the services.
pub type Pub<T> = Publisher<ipc::Service, T, ()>;
/// A subscriber of `T` on one of the services.
pub type Sub<T> = Subscriber<ipc::Service, T, ()>;

fn ipc_err(what: impl Into<String>, why: impl Debug) -> IpcError {
    IpcError {
        what: what.into(),
        why: format!("{why:?}"),
    }
}

/// Where processes meet: an iceoryx2 root directory and file prefix of
/// their own. The default namespace has the root `/tmp/lhvp-<uid>/` and
/// the prefix `lhvp_`; a named one, `/tmp/lhvp-<uid>-<name>/` and
/// `lhvp_<name>_`, so that its services, nodes and node counter (in
/// /dev/shm) are apart from every other namespace's. Processes in
/// different namespaces never see each other, whatever their `--prefix`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Namespace {
    name: Option<String>,
}

impl Namespace {
    /// A named namespace: 1 to 24 of a-z 0-9 and `-`.
    pub fn named(name: &str) -> Result<Self, IpcError> {
        let ok = !name.is_empty()
            && name.len() <= 24
            && name
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-');
        if !ok {
            return Err(IpcError {
                what: format!("iceoryx2 namespace `{name}` ({NAMESPACE_ENV})"),
                why: "allowed: 1 to 24 of a-z 0-9 -".into(),
            });
        }
        Ok(Self {
            name: Some(name.into()),
        })
    }

    /// The namespace [`NAMESPACE_ENV`] names; the default one when it is
    /// unset or empty.
    pub fn from_env() -> Result<Self, IpcError> {
        match std::env::var(NAMESPACE_ENV) {
            Ok(v) if !v.is_empty() => Self::named(&v),
            Ok(_) | Err(std::env::VarError::NotPresent) => Ok(Self::default()),
            Err(std::env::VarError::NotUnicode(v)) => Err(IpcError {
                what: format!("iceoryx2 namespace {v:?} ({NAMESPACE_ENV})"),
                why: "not UTF-8; allowed: 1 to 24 of a-z 0-9 -".into(),
            }),
        }
    }

    /// Its name; `None` for the default namespace.
    pub fn name(&self) -> Option<&str> {
        self.name.as_deref()
    }

    /// The directory under which its iceoryx2 files live, the user's own
    /// (mode 0700).
    pub fn root_dir(&self) -> PathBuf {
        let uid = rustix::process::getuid().as_raw();
        match &self.name {
            None => PathBuf::from(format!("/tmp/lhvp-{uid}/")),
            Some(n) => PathBuf::from(format!("/tmp/lhvp-{uid}-{n}/")),
        }
    }

    /// The prefix of its iceoryx2 files (in the root and in /dev/shm).
    pub fn file_prefix(&self) -> String {
        match &self.name {
            None => "lhvp_".into(),
            Some(n) => format!("lhvp_{n}_"),
        }
    }
}

/// The root directory of the namespace [`NAMESPACE_ENV`] names (the
/// default one's, `/tmp/lhvp-<uid>/`, when it is unset or not a valid
/// name, which [`Bus::join`] refuses).
pub fn root_dir() -> PathBuf {
    Namespace::from_env().unwrap_or_default().root_dir()
}

/// Make sure the root is a directory of this user's, open to nobody else;
/// refuse it otherwise (someone else could then create or read the
/// services).
fn private_root(ns: &Namespace) -> Result<PathBuf, IpcError> {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
    let root = ns.root_dir();
    let what = || format!("iceoryx2 root `{}`", root.display());
    match std::fs::DirBuilder::new().mode(0o700).create(&root) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(ipc_err(what(), e)),
    }
    let md = std::fs::symlink_metadata(&root).map_err(|e| ipc_err(what(), e))?;
    let uid = rustix::process::getuid().as_raw();
    if !md.is_dir() || md.uid() != uid {
        return Err(IpcError {
            what: what(),
            why: format!(
                "must be a directory owned by this user (uid {uid}); it is {} owned by uid {}",
                if md.is_dir() {
                    "a directory"
                } else {
                    "not a directory"
                },
                md.uid()
            ),
        });
    }
    if md.mode() & 0o077 != 0 {
        std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o700))
            .map_err(|e| ipc_err(what(), e))?;
    }
    // What an older process made with a looser umask (iceoryx2's `nodes`
    // and `services` folders live as long as the root): the owner's alone.
    for e in std::fs::read_dir(&root)
        .map_err(|e| ipc_err(what(), e))?
        .flatten()
    {
        if let Ok(m) = e.metadata()
            && m.uid() == uid
            && m.mode() & 0o077 != 0
        {
            let _ = std::fs::set_permissions(
                e.path(),
                std::fs::Permissions::from_mode(m.mode() & 0o700),
            );
        }
    }
    Ok(root)
}

/// A role held under a prefix: an exclusive lock (`flock`) on a file in
/// the namespace's root, taken before any node or service is made, so two
/// processes started together for one role on one prefix cannot both get
/// it (the second is refused at once, naming the first); released when
/// dropped or when the process dies, however it dies.
#[derive(Debug)]
pub struct RoleClaim {
    _file: std::fs::File,
}

/// Open (creating it, mode 0600, read and write, not truncated) a lock
/// file, never through a symbolic link: one at `path` is an error
/// (`ELOOP`), its target left alone.
pub fn open_lock_file(path: &std::path::Path) -> std::io::Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .mode(0o600)
        .custom_flags(rustix::fs::OFlags::NOFOLLOW.bits() as i32)
        .open(path)
}

/// Claim `role` under `prefix` in the namespace [`NAMESPACE_ENV`] names
/// (see [`claim_role_in`]).
pub fn claim_role(prefix: &str, role: &str) -> Result<RoleClaim, IpcError> {
    claim_role_in(&Namespace::from_env()?, prefix, role)
}

/// Claim `role` under `prefix` in `ns`: refused while another process
/// holds it.
pub fn claim_role_in(ns: &Namespace, prefix: &str, role: &str) -> Result<RoleClaim, IpcError> {
    use std::io::{Read, Seek, Write};
    Services::new(prefix)?;
    owner_only();
    let root = private_root(ns)?;
    // `/` may be in a prefix, never `+`: one file per prefix and role.
    let path = root.join(format!(
        "{}claim.{}.{role}",
        ns.file_prefix(),
        prefix.replace('/', "+")
    ));
    let what = || {
        format!(
            "claiming `{role}` on prefix `{prefix}` ({})",
            path.display()
        )
    };
    let mut file = open_lock_file(&path).map_err(|e| ipc_err(what(), e))?;
    if rustix::fs::flock(&file, rustix::fs::FlockOperation::NonBlockingLockExclusive).is_err() {
        let mut holder = String::new();
        let _ = file.read_to_string(&mut holder);
        return Err(IpcError {
            what: what(),
            why: format!(
                "process {} holds it: one `{role}` per prefix; stop it or use another --prefix",
                holder.trim()
            ),
        });
    }
    file.set_len(0)
        .and_then(|()| file.rewind())
        .and_then(|()| write!(file, "{}", std::process::id()))
        .map_err(|e| ipc_err(what(), e))?;
    Ok(RoleClaim { _file: file })
}

/// Set the process's file-creation mask to 077: files and directories it
/// creates are readable and writable by the owning user only.
pub fn owner_only() {
    rustix::process::umask(rustix::fs::Mode::from_raw_mode(0o077));
}

/// The project's iceoryx2 config in the namespace [`NAMESPACE_ENV`] names
/// (see [`config_in`]).
pub fn config() -> Result<Config, IpcError> {
    config_in(&Namespace::from_env()?)
}

/// The project's iceoryx2 config in `ns`: iceoryx2's defaults, with the
/// namespace's root and file prefix. Nothing is read from disk.
pub fn config_in(ns: &Namespace) -> Result<Config, IpcError> {
    // Everything this process creates from here on — iceoryx2's files and
    // segments, the run folder — is the user's own.
    owner_only();
    let root = private_root(ns)?;
    let mut c = Config::default();
    let path = Path::new(root.to_string_lossy().as_bytes())
        .map_err(|e| ipc_err(format!("iceoryx2 root `{}`", root.display()), e))?;
    c.global.set_root_path(&path);
    c.global.prefix =
        FileName::new(ns.file_prefix().as_bytes()).map_err(|e| ipc_err("iceoryx2 prefix", e))?;
    Ok(c)
}

/// Write the config to `<root>/iceoryx2.toml` for drivers in other
/// languages, unless it is there already.
fn write_config_file(ns: &Namespace, c: &Config) -> Result<(), IpcError> {
    let file = ns.root_dir().join("iceoryx2.toml");
    let text = toml::to_string(c).map_err(|e| ipc_err("writing the iceoryx2 config", e))?;
    if std::fs::read_to_string(&file).ok().as_deref() != Some(text.as_str()) {
        use std::io::Write;
        use std::os::unix::fs::OpenOptionsExt;
        let tmp = file.with_extension(format!("toml.{}", std::process::id()));
        std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .mode(0o600)
            .open(&tmp)
            .and_then(|mut f| f.write_all(text.as_bytes()))
            .and_then(|()| std::fs::rename(&tmp, &file))
            .map_err(|e| ipc_err(format!("writing {}", file.display()), e))?;
    }
    Ok(())
}

/// A participant: one iceoryx2 node and the services.
pub struct Bus {
    node: Node<ipc::Service>,
    services: Services,
}

/// A node seen in the system.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Peer {
    /// Its iceoryx2 node id (unique per node).
    pub id: u128,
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
        Self::join_in(&Namespace::from_env()?, prefix, role)
    }

    /// [`Bus::join`] in the namespace `ns` rather than the one the
    /// environment names.
    pub fn join_in(ns: &Namespace, prefix: &str, role: &str) -> Result<Self, IpcError> {
        iceoryx2::prelude::set_log_level(LogLevel::Error);
        let services = Services::new(prefix)?;
        let name = services.node_name(role);
        let node_name =
            NodeName::new(&name).map_err(|e| ipc_err(format!("node name `{name}`"), e))?;
        let config = config_in(ns)?;
        write_config_file(ns, &config)?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| ipc_err(format!("creating node `{name}`"), e))?;
        node.try_cleanup_dead_nodes();
        Ok(Self { node, services })
    }

    /// This node's id.
    pub fn id(&self) -> u128 {
        self.node.id().value()
    }

    /// Refuse to go on when another live node already has `role` under
    /// this prefix (one executor per prefix).
    pub fn refuse_if_alive(&self, role: &str) -> Result<(), IpcError> {
        let name = self.services.node_name(role);
        let me = self.id();
        if let Some(p) = self
            .peers()
            .into_iter()
            .find(|p| p.alive && p.name == name && p.id != me)
        {
            return Err(IpcError {
                what: format!("joining as `{name}`"),
                why: format!(
                    "another `{name}` is alive (process {}); one per prefix: stop it or use another --prefix",
                    p.pid
                ),
            });
        }
        Ok(())
    }

    /// The node ids of the publishers on `service` now (at most one: the
    /// services allow one writer).
    pub fn publisher_nodes<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        service: &str,
    ) -> Result<Vec<u128>, IpcError> {
        let f = self.service::<T>(service)?;
        let mut out = Vec::new();
        f.dynamic_config().list_publishers(|p| {
            out.push(p.node_id.value());
            CallbackProgression::Continue
        });
        Ok(out)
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
        let f = self
            .node
            .service_builder(&sn)
            .publish_subscribe::<T>()
            .enable_safe_overflow(qos::SAFE_OVERFLOW)
            .max_publishers(qos::MAX_PUBLISHERS)
            .max_subscribers(qos::MAX_SUBSCRIBERS)
            .max_nodes(qos::MAX_NODES)
            .subscriber_max_buffer_size(qos::BUFFER)
            .history_size(qos::HISTORY)
            .open_or_create()
            .map_err(|e| ipc_err(format!("opening service `{name}`"), e))?;
        // Opening checks only "at least" for most settings: require exactly
        // what this project creates, so no one else's service is used.
        let c = f.static_config();
        let found = [
            (
                "safe overflow",
                c.has_safe_overflow() as usize,
                qos::SAFE_OVERFLOW as usize,
            ),
            ("max publishers", c.max_publishers(), qos::MAX_PUBLISHERS),
            ("max subscribers", c.max_subscribers(), qos::MAX_SUBSCRIBERS),
            ("max nodes", c.max_nodes(), qos::MAX_NODES),
            (
                "subscriber buffer",
                c.subscriber_max_buffer_size(),
                qos::BUFFER,
            ),
            ("history", c.history_size(), qos::HISTORY),
        ];
        for (what, has, want) in found {
            if has != want {
                return Err(IpcError {
                    what: format!("opening service `{name}`"),
                    why: format!(
                        "it exists with {what} {has}, and lhvp requires {want}: it was not created by lhvp; stop the process that holds it"
                    ),
                });
            }
        }
        Ok(f)
    }

    /// A publisher on `service`.
    pub fn publisher<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        service: &str,
    ) -> Result<Publisher<ipc::Service, T, ()>, IpcError> {
        // Never wait for a reader: a full buffer drops (safe overflow).
        self.service::<T>(service)?
            .publisher_builder()
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .create()
            .map_err(|e| {
                ipc_err(
                    format!("publisher on `{service}` (one writer per service)"),
                    e,
                )
            })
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
        let prefix = format!("{}:", self.services.prefix());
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
                        id: state.node_id().value(),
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

    /// The node with this id, under any name, if it is in the system.
    /// Off the tick: it reads the file system.
    pub fn node(&self, id: u128) -> Option<Peer> {
        let mut out = None;
        let _ = Node::<ipc::Service>::list(self.node.config(), |state| {
            if state.node_id().value() != id {
                return CallbackProgression::Continue;
            }
            let (details, alive) = match &state {
                NodeState::Alive(v) => (v.details().clone(), true),
                NodeState::Dead(v) => (v.details().clone(), false),
                _ => (None, true),
            };
            out = Some(Peer {
                id,
                name: details
                    .as_ref()
                    .map(|d| d.name().as_str().to_string())
                    .unwrap_or_default(),
                pid: details.map(|d| d.process_id().value()).unwrap_or(0),
                alive,
            });
            CallbackProgression::Stop
        });
        out
    }

    /// Whether a publish-subscribe service named `service` exists (someone
    /// created it), without creating it. Off the tick: it reads the file
    /// system.
    pub fn has_service(&self, service: &str) -> Result<bool, IpcError> {
        let sn: ServiceName = service
            .try_into()
            .map_err(|e| ipc_err(format!("service name `{service}`"), e))?;
        ipc::Service::does_exist(&sn, self.node.config(), MessagingPattern::PublishSubscribe)
            .map_err(|e| ipc_err(format!("looking up `{service}`"), e))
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

/// Like [`latest`], with the unique id of the publisher that sent it (a
/// new id on a stream means its writer restarted).
pub fn latest_from<T: Debug + ZeroCopySend + Copy + 'static>(
    sub: &Subscriber<ipc::Service, T, ()>,
) -> Result<Option<(T, u128)>, IpcError> {
    let mut last = None;
    loop {
        match sub.receive() {
            Ok(Some(s)) => last = Some((*s, s.header().publisher_id().value())),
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
