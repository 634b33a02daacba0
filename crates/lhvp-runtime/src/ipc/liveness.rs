//! The executor's threads beside the tick that watch its peers: the
//! liveness watch (the arm driver's and the base's processes, and the
//! executor's resident memory) and the ping receiver of the latency
//! benchmark. Both run off the tick and talk to it through [`Shared`].

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use lhvp_exec::telemetry::Latency;
use lhvp_msgs::{JointStateMsg, OdometryMsg};

use super::PanicSite;
use crate::{Bus, monotonic_ns};

/// What the executor's threads and its tick tell one another, each flag
/// written by one side.
#[derive(Default)]
pub(super) struct Shared {
    /// Tick → worker: stop.
    pub stop_worker: AtomicBool,
    /// Tick → recorder: flush and stop.
    pub stop_recorder: AtomicBool,
    /// Tick → watch and ping: stop.
    pub stop_watch: AtomicBool,
    /// Watch → tick: the arm driver's process died.
    pub arm_dead: AtomicBool,
    /// When the watch saw it dead, CLOCK_MONOTONIC ns (0: never).
    pub arm_dead_at: AtomicU64,
    /// Watch → tick: the base's process died (until a new writer appears).
    pub base_dead: AtomicBool,
    /// Watch: the resident memory at the patrol's start, KiB.
    pub rss_at_start: AtomicU64,
    /// Watch: the most it reached since, KiB.
    pub rss_max: AtomicU64,
    /// Tick → a thread: panic now (fault injection for tests).
    inject_worker: AtomicBool,
    inject_recorder: AtomicBool,
    inject_watch: AtomicBool,
}

impl Shared {
    /// `site`'s injection flag, and the stop flag set with it (none for
    /// the tick, whose own panic is the caller's).
    fn injection(&self, site: PanicSite) -> Option<(&AtomicBool, Option<&AtomicBool>)> {
        match site {
            PanicSite::Tick => None,
            PanicSite::Worker => Some((&self.inject_worker, Some(&self.stop_worker))),
            PanicSite::Recorder => Some((&self.inject_recorder, Some(&self.stop_recorder))),
            PanicSite::Watch => Some((&self.inject_watch, None)),
        }
    }

    /// Make `site`'s thread panic (the tick's own panic is the caller's).
    /// A worker or recorder told to panic is also told to stop, so it
    /// panics as it leaves its loop.
    pub fn inject(&self, site: PanicSite) {
        if let Some((flag, stop)) = self.injection(site) {
            flag.store(true, Ordering::Release);
            if let Some(s) = stop {
                s.store(true, Ordering::Release);
            }
        }
    }

    /// Panic if the tick asked `site`'s thread to.
    pub fn panic_if_injected(&self, site: PanicSite) {
        if self
            .injection(site)
            .is_some_and(|(flag, _)| flag.load(Ordering::Acquire))
        {
            panic!("injected panic (--inject-panic {})", site.name());
        }
    }

    /// Tell every thread to stop.
    pub fn stop_all(&self) {
        self.stop_watch.store(true, Ordering::Release);
        self.stop_worker.store(true, Ordering::Release);
        self.stop_recorder.store(true, Ordering::Release);
    }
}

/// A writer's node: its id and process.
type Writer = (u128, i32);

/// Liveness, off the tick: the arm driver's node, once seen alive, must
/// stay alive (a subscriber is never told its publisher died). The driver
/// is the node that writes joint state (one writer per service), known by
/// its node id and process, not by a name anyone could take; the base is
/// the writer of odometry, whose death holds (until a new writer appears)
/// rather than faults. Also samples the resident memory once a second from
/// the patrol's start `t0`. Returns once the driver is dead, or when told
/// to stop.
pub(super) fn watch(prefix: &str, t0: u64, sh: &Shared) {
    let Ok(watch) = Bus::join(prefix, "executor-watch") else {
        return;
    };
    let joint_state = watch.services().joint_state();
    let odometry = watch.services().odometry();
    let mut driver: Option<Writer> = None;
    let mut base: Option<Writer> = None;
    let mut next_rss = t0;
    while !sh.stop_watch.load(Ordering::Acquire) {
        let now = monotonic_ns();
        if now >= next_rss {
            let kib = crate::soak::rss_kib();
            if next_rss == t0 {
                sh.rss_at_start.store(kib, Ordering::Relaxed);
            }
            sh.rss_max.fetch_max(kib, Ordering::Relaxed);
            next_rss = now + 1_000_000_000;
        }
        sh.panic_if_injected(PanicSite::Watch);
        if driver.is_none()
            && let Ok(ids) = watch.publisher_nodes::<JointStateMsg>(&joint_state)
            && let Some(id) = ids.first()
        {
            driver = watch.node(*id).filter(|p| p.alive).map(|p| (p.id, p.pid));
        }
        let dead = |w: Option<Writer>| {
            w.is_some_and(|(id, pid)| watch.node(id).is_none_or(|p| !p.alive || p.pid != pid))
        };
        if dead(base) {
            base = None;
            sh.base_dead.store(true, Ordering::Release);
        }
        if base.is_none()
            && let Ok(ids) = watch.publisher_nodes::<OdometryMsg>(&odometry)
            && let Some(id) = ids.first()
            && let Some(w) = watch.node(*id).filter(|p| p.alive)
        {
            base = Some((w.id, w.pid));
            sh.base_dead.store(false, Ordering::Release);
        }
        if dead(driver) {
            sh.arm_dead_at.store(monotonic_ns(), Ordering::Release);
            sh.arm_dead.store(true, Ordering::Release);
            watch.cleanup_dead();
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// iceoryx2's raw publish→receive latency: busy-poll `<prefix>/bench/ping`
/// until the patrol starts at `t0` (so the busy poll does not take a core
/// from the patrol it is the reference for), or until told to stop.
pub(super) fn ping(prefix: &str, t0: u64, stop: &AtomicBool, raw: &mut Latency) {
    let Ok(bus) = Bus::join(prefix, "executor-ping") else {
        return;
    };
    let Ok(sub) = bus.subscriber::<lhvp_msgs::PingMsg>(&bus.services().ping()) else {
        return;
    };
    while !stop.load(Ordering::Acquire) && monotonic_ns() < t0 {
        while let Ok(Some(m)) = sub.receive() {
            raw.record(monotonic_ns().saturating_sub(m.publish_ns));
        }
        std::hint::spin_loop();
    }
}
