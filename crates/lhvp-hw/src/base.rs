//! The mock base: walks a path at a set speed and publishes odometry.

use lhvp_world::{BasePath, PathIndex, Pose2};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use crate::ports::{Odometry, OdometrySource};
use crate::time::TimeNs;

/// How the mock base behaves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MockBaseConfig {
    /// Walking speed, m/s.
    pub v_mps: f64,
    /// Odometry rate, Hz.
    pub rate_hz: f64,
    /// Delay between measuring and publishing, s.
    pub latency_s: f64,
    /// Standard deviation of position noise, m (0: none).
    pub noise_m: f64,
    /// Probability that a message is lost.
    pub dropout: f64,
    /// Stop at every `stop_every_m` of arc length for `stop_s` (0: never).
    pub stop_every_m: f64,
    /// How long each stop lasts, s.
    pub stop_s: f64,
    /// Stand still `stop_s` at the start too, before the first leg.
    pub stop_at_start: bool,
    /// Seed of the noise and dropout RNG.
    pub seed: u64,
}

impl Default for MockBaseConfig {
    fn default() -> Self {
        Self {
            v_mps: 0.5,
            rate_hz: 50.0,
            latency_s: 0.0,
            noise_m: 0.0,
            dropout: 0.0,
            stop_every_m: 0.0,
            stop_s: 0.0,
            stop_at_start: false,
            seed: 0,
        }
    }
}

/// Faults to inject from a time on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BaseFault {
    /// Stop publishing (a dead or stale feed).
    Stale,
    /// Publish NaN poses.
    NaN,
    /// Add this offset (m) to x from now on (a localization jump).
    Jump(f64),
}

/// A base walking a path.
pub struct MockBase {
    /// The path, indexed: the pose at a time in O(log n) of its vertices.
    path: PathIndex,
    cfg: MockBaseConfig,
    rng: ChaCha8Rng,
    next_pub: TimeNs,
    seq: u64,
    latest: Option<Odometry>,
    faults: Vec<(TimeNs, TimeNs, BaseFault)>,
}

impl MockBase {
    /// A base at the start of `path` at time 0.
    pub fn new(path: BasePath, cfg: MockBaseConfig) -> Self {
        Self {
            path: PathIndex::new(&path),
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            cfg,
            next_pub: TimeNs(0),
            seq: 0,
            latest: None,
            faults: Vec::new(),
        }
    }

    /// Inject `fault` from time `at` on.
    pub fn inject(&mut self, at: TimeNs, fault: BaseFault) {
        self.faults.push((at, TimeNs(u64::MAX), fault));
    }

    /// Inject `fault` from time `at` until `until` (then the feed is well
    /// again; a jump is undone).
    pub fn inject_for(&mut self, at: TimeNs, until: TimeNs, fault: BaseFault) {
        self.faults.push((at, until, fault));
    }

    /// Arc length walked by time `t`, m (with the configured stops).
    pub fn progress_m(&self, t: TimeNs) -> f64 {
        let s_free = self.cfg.v_mps * t.secs();
        let total = self.path.length_m();
        let s = if self.cfg.stop_every_m > 0.0 && self.cfg.stop_s > 0.0 {
            // Each leg: walk stop_every_m, then stand still stop_s.
            let leg_s = self.cfg.stop_every_m / self.cfg.v_mps + self.cfg.stop_s;
            let t_s = if self.cfg.stop_at_start {
                (t.secs() - self.cfg.stop_s).max(0.0)
            } else {
                t.secs()
            };
            let legs = (t_s / leg_s).floor();
            let within = t_s - legs * leg_s;
            legs * self.cfg.stop_every_m + (within * self.cfg.v_mps).min(self.cfg.stop_every_m)
        } else {
            s_free
        };
        s.min(total)
    }

    /// True pose at time `t`.
    pub fn true_pose(&self, t: TimeNs) -> Pose2 {
        self.path.pose_at(self.progress_m(t))
    }

    /// True when the base has reached the end of its path by `t`.
    pub fn finished(&self, t: TimeNs) -> bool {
        self.progress_m(t) >= self.path.length_m() - 1e-9
    }

    fn fault_at(&self, t: TimeNs) -> (bool, bool, f64) {
        let (mut stale, mut nan, mut jump) = (false, false, 0.0);
        for (at, until, f) in &self.faults {
            if t >= *at && t < *until {
                match f {
                    BaseFault::Stale => stale = true,
                    BaseFault::NaN => nan = true,
                    BaseFault::Jump(dx) => jump += dx,
                }
            }
        }
        (stale, nan, jump)
    }
}

impl OdometrySource for MockBase {
    fn poll(&mut self, now: TimeNs) -> Option<Odometry> {
        let period = TimeNs::from_secs(1.0 / self.cfg.rate_hz).0.max(1);
        let latency = TimeNs::from_secs(self.cfg.latency_s).0;
        // Publish every message due by now (a message is published `latency`
        // after it was measured).
        while self.next_pub.plus_ns(latency) <= now {
            let measured = self.next_pub;
            self.next_pub = self.next_pub.plus_ns(period);
            let (stale, nan, jump) = self.fault_at(measured);
            let dropped = self.cfg.dropout > 0.0 && self.rng.random::<f64>() < self.cfg.dropout;
            if stale || dropped {
                continue;
            }
            let mut pose = self.true_pose(measured);
            if self.cfg.noise_m > 0.0 {
                // Sum of uniforms: zero mean, deterministic per seed.
                let n = |r: &mut ChaCha8Rng| {
                    (0..4).map(|_| r.random::<f64>() - 0.5).sum::<f64>() * self.cfg.noise_m
                };
                pose.x_m += n(&mut self.rng);
                pose.y_m += n(&mut self.rng);
            }
            pose.x_m += jump;
            if nan {
                pose.x_m = f64::NAN;
            }
            let moving = self.progress_m(measured.plus_ns(period)) > self.progress_m(measured);
            self.seq += 1;
            self.latest = Some(Odometry {
                seq: self.seq,
                stamp: measured,
                pose,
                v_mps: if moving { self.cfg.v_mps } else { 0.0 },
                yaw_rate_rps: 0.0,
            });
        }
        self.latest
    }
}
