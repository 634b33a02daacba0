//! The one clock every process stamps with: `CLOCK_MONOTONIC`, system-wide,
//! so stamps compare across processes on one host.

/// Now, ns since an arbitrary start (boot), from `CLOCK_MONOTONIC`.
pub fn monotonic_ns() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    (t.tv_sec as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(t.tv_nsec as u64)
}

/// Now on the wall clock, ns since the Unix epoch (0 before it): the
/// recording's log times start here.
pub fn unix_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Sleep until the absolute monotonic time `deadline_ns` (no drift: a late
/// wake-up does not push the next deadline).
pub fn sleep_until_ns(deadline_ns: u64) {
    let t = rustix::time::Timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as i64,
        tv_nsec: (deadline_ns % 1_000_000_000) as _,
    };
    loop {
        match rustix::thread::clock_nanosleep_absolute(rustix::thread::ClockId::Monotonic, &t) {
            Err(rustix::io::Errno::INTR) => continue,
            _ => return,
        }
    }
}

/// The planner worker's clock: this one, and a 100 µs sleep while it
/// waits.
pub const WORKER_CLOCK: lhvp_exec::worker::WorkerClock = lhvp_exec::worker::WorkerClock {
    now_ns: monotonic_ns,
    idle: || std::thread::sleep(std::time::Duration::from_micros(100)),
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_clock_moves_forward_and_absolute_sleep_waits() {
        let a = monotonic_ns();
        sleep_until_ns(a + 2_000_000);
        let b = monotonic_ns();
        assert!(b >= a + 2_000_000, "{a} -> {b}");
    }
}
