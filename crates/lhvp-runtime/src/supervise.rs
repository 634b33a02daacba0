//! Supervision of a real-clock setup's processes, shared by `lhvp hil`,
//! `lhvp soak --real-s` and the HIL tests: [`Procs`] starts the executor
//! and the mocks from one binary and stops them in the order that keeps
//! the arm safe (the executor first, so it brakes the arm to rest while the
//! mock arm still follows); [`BusWatch`] is an outside observer's
//! subscriber on every service of a prefix, on a thread of its own.

use std::io;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use lhvp_msgs::{IpcError, JointSetpointMsg, JointStateMsg, OdometryMsg, StatusMsg};
use rustix::process::{Pid, Signal, kill_process};

use crate::bus::Namespace;
use crate::{Bus, monotonic_ns};

/// The names [`Procs::shutdown`] stops first: the executor.
pub const EXECUTOR: &str = "executor";

/// How long [`Procs::shutdown`] waits after SIGTERM before SIGKILL.
pub const GRACE: Duration = Duration::from_secs(5);

/// The processes of a setup, each by a name, all started from one binary.
pub struct Procs {
    exe: PathBuf,
    env: Vec<(String, String)>,
    own_group: bool,
    piped: bool,
    children: Vec<(String, Child)>,
}

impl Procs {
    /// Processes of the binary `exe`.
    pub fn new(exe: impl Into<PathBuf>) -> Self {
        Self {
            exe: exe.into(),
            env: Vec::new(),
            own_group: false,
            piped: false,
            children: Vec::new(),
        }
    }

    /// Every process started gets this environment variable.
    pub fn env(mut self, key: &str, value: &str) -> Self {
        self.env.push((key.into(), value.into()));
        self
    }

    /// Each process in a process group of its own: a Ctrl-C at the
    /// terminal then reaches the supervisor alone, which stops them in
    /// order (the mocks dying with the executor would cut its brake short).
    pub fn own_groups(mut self) -> Self {
        self.own_group = true;
        self
    }

    /// Their stdout and stderr piped (to be read by [`Procs::take`]'s
    /// caller) rather than inherited.
    pub fn piped(mut self) -> Self {
        self.piped = true;
        self
    }

    /// Start `name` with `args`; a process already of that name is stopped
    /// first (SIGKILL) and replaced.
    pub fn spawn(&mut self, name: &str, args: &[String]) -> io::Result<()> {
        use std::os::unix::process::CommandExt;
        if let Some(mut old) = self.take(name) {
            let _ = old.kill();
            let _ = old.wait();
        }
        let mut c = Command::new(&self.exe);
        c.args(args);
        for (k, v) in &self.env {
            c.env(k, v);
        }
        if self.own_group {
            c.process_group(0);
        }
        if self.piped {
            c.stdout(Stdio::piped()).stderr(Stdio::piped());
        }
        let child = c
            .spawn()
            .map_err(|e| io::Error::new(e.kind(), format!("starting {name}: {e}")))?;
        self.children.push((name.into(), child));
        Ok(())
    }

    /// The process `name`, if started.
    pub fn child(&mut self, name: &str) -> Option<&mut Child> {
        self.children
            .iter_mut()
            .find(|(n, _)| n == name)
            .map(|(_, c)| c)
    }

    /// Take `name` out of supervision (it is no longer stopped by
    /// [`Procs::shutdown`]).
    pub fn take(&mut self, name: &str) -> Option<Child> {
        let i = self.children.iter().position(|(n, _)| n == name)?;
        Some(self.children.remove(i).1)
    }

    /// Send `sig` to `name`, if it runs.
    pub fn signal(&mut self, name: &str, sig: Signal) {
        if let Some(c) = self.child(name) {
            signal(c, sig);
        }
    }

    /// The first process that has exited, and its status.
    pub fn exited(&mut self) -> Option<(String, std::process::ExitStatus)> {
        self.children
            .iter_mut()
            .find_map(|(n, c)| c.try_wait().ok().flatten().map(|s| (n.clone(), s)))
    }

    /// Stop everyone still running: the executor first, so it brakes the
    /// arm to rest while the mock arm still follows and flushes its run
    /// folder; then the rest. Each gets SIGTERM, then SIGKILL after
    /// [`GRACE`].
    pub fn shutdown(&mut self) {
        for first in [true, false] {
            let group = |n: &str| (n == EXECUTOR) == first;
            for (n, c) in &mut self.children {
                if group(n) && matches!(c.try_wait(), Ok(None)) {
                    signal(c, Signal::TERM);
                }
            }
            let t0 = Instant::now();
            for (n, c) in &mut self.children {
                if !group(n) {
                    continue;
                }
                while matches!(c.try_wait(), Ok(None)) && t0.elapsed() < GRACE {
                    std::thread::sleep(Duration::from_millis(10));
                }
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
}

impl Drop for Procs {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// Send `sig` to `c` (nothing if it is gone).
pub fn signal(c: &Child, sig: Signal) {
    if let Some(pid) = Pid::from_raw(c.id() as i32) {
        let _ = kill_process(pid, sig);
    }
}

/// One sample an observer received, with its own receive time
/// (CLOCK_MONOTONIC, ns).
#[derive(Clone, Copy, Debug)]
pub enum Observed {
    /// A setpoint to the arm.
    Setpoint(u64, JointSetpointMsg),
    /// The executor's status.
    Status(u64, StatusMsg),
    /// The base's odometry.
    Odometry(u64, OdometryMsg),
    /// The arm's joint state.
    JointState(u64, JointStateMsg),
}

/// An outside observer: a subscriber on every service of a prefix, on a
/// thread of its own that polls every `poll` and hands each sample to a
/// callback. The services buffer 64 samples, so a millisecond's poll
/// misses none at the executor's rates.
pub struct BusWatch {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl BusWatch {
    /// Join `prefix` in `ns` as `role` and call `on` with every sample,
    /// until dropped. Returns once subscribed, or the error joining.
    pub fn start(
        ns: Namespace,
        prefix: &str,
        role: &str,
        poll: Duration,
        mut on: impl FnMut(Observed) + Send + 'static,
    ) -> Result<Self, IpcError> {
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let what = format!("the observer `{role}` on `{prefix}`");
        let (prefix, role) = (prefix.to_string(), role.to_string());
        let stopped = Arc::clone(&stop);
        let thread = std::thread::spawn(move || {
            let joined = Bus::join_in(&ns, &prefix, &role).and_then(|bus| {
                let s = bus.services().clone();
                let subs = (
                    bus.subscriber::<JointSetpointMsg>(&s.joint_setpoint())?,
                    bus.subscriber::<StatusMsg>(&s.status())?,
                    bus.subscriber::<OdometryMsg>(&s.odometry())?,
                    bus.subscriber::<JointStateMsg>(&s.joint_state())?,
                );
                Ok((bus, subs))
            });
            let (_bus, (sp, st, od, js)) = match joined {
                Ok(v) => {
                    let _ = ready_tx.send(Ok(()));
                    v
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                    return;
                }
            };
            while !stopped.load(Ordering::Acquire) {
                while let Ok(Some(m)) = sp.receive() {
                    on(Observed::Setpoint(monotonic_ns(), *m));
                }
                while let Ok(Some(m)) = st.receive() {
                    on(Observed::Status(monotonic_ns(), *m));
                }
                while let Ok(Some(m)) = od.receive() {
                    on(Observed::Odometry(monotonic_ns(), *m));
                }
                while let Ok(Some(m)) = js.receive() {
                    on(Observed::JointState(monotonic_ns(), *m));
                }
                std::thread::sleep(poll);
            }
        });
        match ready_rx.recv_timeout(Duration::from_secs(10)) {
            Ok(Ok(())) => Ok(Self {
                stop,
                thread: Some(thread),
            }),
            Ok(Err(e)) => Err(e),
            Err(_) => Err(IpcError {
                what,
                why: "it never joined the bus in 10 s".into(),
            }),
        }
    }

    /// Stop the watch and wait for its thread.
    pub fn stop(mut self) {
        self.halt();
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for BusWatch {
    fn drop(&mut self) {
        self.halt();
    }
}
