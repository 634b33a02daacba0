//! Jerk-limited trajectories from Ruckig, sampled into preallocated buffers.

use lhvp_kin::{JointLimits, JointVec, MAX_DOF};
use ruckig::{
    ControlInterface, InputParameter, Result as RuckigResult, Ruckig, Synchronization, Trajectory,
};

/// One commanded joint state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// Position, rad.
    pub q: JointVec,
    /// Velocity, rad/s.
    pub qd: JointVec,
    /// Acceleration, rad/s².
    pub qdd: JointVec,
}

impl Setpoint {
    /// At rest at `q`.
    pub fn at_rest(q: JointVec) -> Self {
        Self {
            q,
            qd: JointVec::zeros(q.len()),
            qdd: JointVec::zeros(q.len()),
        }
    }

    /// True when every value is finite.
    pub fn is_finite(&self) -> bool {
        self.q.is_finite() && self.qd.is_finite() && self.qdd.is_finite()
    }
}

/// A trajectory sampled every `dt_s`: the tick reads sample `k` at `k · dt_s`
/// after the trajectory's start; past the end it holds the last sample.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledTrajectory {
    dt_s: f64,
    duration_s: f64,
    samples: Vec<Setpoint>,
}

impl SampledTrajectory {
    /// An empty buffer for trajectories of up to `max_duration_s`, sampled
    /// every `dt_s`: allocates once, here.
    pub fn with_capacity(dt_s: f64, max_duration_s: f64) -> Self {
        let n = (max_duration_s / dt_s).ceil().max(1.0) as usize + 2;
        Self {
            dt_s,
            duration_s: 0.0,
            samples: Vec::with_capacity(n),
        }
    }

    /// Refill from recorded samples (replay): `duration_s` as recorded.
    /// Fails, leaving the buffer empty, when they do not fit its capacity.
    pub fn fill_from(&mut self, samples: &[Setpoint], duration_s: f64) -> Result<(), MotionError> {
        self.samples.clear();
        self.duration_s = 0.0;
        if samples.len() > self.samples.capacity() {
            return Err(MotionError::TooLong {
                duration_s,
                capacity_s: self.samples.capacity().saturating_sub(2) as f64 * self.dt_s,
            });
        }
        self.samples.extend_from_slice(samples);
        self.duration_s = duration_s;
        Ok(())
    }

    /// Sample period, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Duration of the trajectory, s.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// Number of samples (the last one is at the end, at rest).
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// True when nothing has been planned.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The setpoint for tick `k` after the start (held at the end). `None`
    /// only when empty.
    #[inline]
    pub fn at(&self, k: usize) -> Option<&Setpoint> {
        self.samples
            .get(k.min(self.samples.len().saturating_sub(1)))
    }

    /// All samples.
    pub fn samples(&self) -> &[Setpoint] {
        &self.samples
    }

    /// Offset the position of joint 0 at sample `k` by `dq` (fault injection
    /// in tests; never used by lhvp itself).
    #[doc(hidden)]
    pub fn corrupt_for_test(&mut self, k: usize, dq: f64) {
        if let Some(s) = self.samples.get_mut(k) {
            s.q[0] += dq;
        }
    }

    /// How many samples fit without reallocating.
    pub fn capacity(&self) -> usize {
        self.samples.capacity()
    }
}

/// Why a trajectory could not be planned.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MotionError {
    /// A state or target has the wrong number of joints.
    #[error("expected {expected} joints, got {got}")]
    DofMismatch {
        /// Joints of the arm.
        expected: usize,
        /// Joints given.
        got: usize,
    },
    /// A value is not finite.
    #[error("the current state or the target is not finite")]
    NonFinite,
    /// The target is outside a joint's position limits.
    #[error("target of joint {joint} = {value} rad is outside its limits [{lower}, {upper}]")]
    TargetOutsideLimits {
        /// Joint index.
        joint: usize,
        /// Target, rad.
        value: f64,
        /// Lower limit, rad.
        lower: f64,
        /// Upper limit, rad.
        upper: f64,
    },
    /// The time-optimal trajectory would leave a joint's position limits on the way.
    #[error("the trajectory would take joint {joint} to {value} rad, outside [{lower}, {upper}]")]
    PathOutsideLimits {
        /// Joint index.
        joint: usize,
        /// Position reached, rad.
        value: f64,
        /// Lower limit, rad.
        lower: f64,
        /// Upper limit, rad.
        upper: f64,
    },
    /// The trajectory is longer than the buffer holds.
    #[error("the trajectory takes {duration_s:.3} s; the buffer holds {capacity_s:.3} s")]
    TooLong {
        /// Trajectory duration, s.
        duration_s: f64,
        /// Buffer length, s.
        capacity_s: f64,
    },
    /// Ruckig refused the problem.
    #[error("Ruckig could not compute the trajectory: {0}")]
    Ruckig(String),
}

/// Plans jerk-limited, time-synchronized point-to-point motions with Ruckig.
pub struct MotionGenerator {
    dofs: usize,
    limits: Vec<JointLimits>,
    ruckig: Ruckig,
    input: InputParameter,
    trajectory: Trajectory,
}

impl MotionGenerator {
    /// A generator for an arm with these limits (one per joint).
    pub fn new(limits: &[JointLimits]) -> Self {
        let dofs = limits.len().min(MAX_DOF);
        let mut input = InputParameter::new(dofs);
        input.max_velocity = limits.iter().map(|l| l.dynamics.max_velocity).collect();
        input.max_acceleration = limits.iter().map(|l| l.dynamics.max_acceleration).collect();
        input.max_jerk = limits.iter().map(|l| l.dynamics.max_jerk).collect();
        input.synchronization = Synchronization::Time;
        Self {
            dofs,
            limits: limits[..dofs].to_vec(),
            ruckig: Ruckig::new_direct_and_offline(dofs),
            input,
            trajectory: Trajectory::new_direct(dofs),
        }
    }

    /// Joints.
    pub fn dofs(&self) -> usize {
        self.dofs
    }

    fn check_state(&self, s: &Setpoint) -> Result<(), MotionError> {
        for v in [&s.q, &s.qd, &s.qdd] {
            if v.len() != self.dofs {
                return Err(MotionError::DofMismatch {
                    expected: self.dofs,
                    got: v.len(),
                });
            }
        }
        if !s.is_finite() {
            return Err(MotionError::NonFinite);
        }
        Ok(())
    }

    fn load_state(&mut self, from: &Setpoint) {
        self.input.current_position = from.q.as_slice().to_vec();
        self.input.current_velocity = from.qd.as_slice().to_vec();
        self.input.current_acceleration = from.qdd.as_slice().to_vec();
    }

    fn run(&mut self, out: &mut SampledTrajectory) -> Result<(), MotionError> {
        let r = self.ruckig.calculate(&mut self.input, &mut self.trajectory);
        match r {
            RuckigResult::Working | RuckigResult::Finished => {}
            other => return Err(MotionError::Ruckig(format!("{other:?}"))),
        }
        let duration = self.trajectory.get_duration();
        let capacity_s = (out.samples.capacity().saturating_sub(2)) as f64 * out.dt_s;
        if !(duration.is_finite() && duration <= capacity_s) {
            return Err(MotionError::TooLong {
                duration_s: duration,
                capacity_s,
            });
        }
        let n = (duration / out.dt_s).ceil() as usize;
        out.samples.clear();
        out.duration_s = duration;
        for k in 0..=n {
            let t = (k as f64 * out.dt_s).min(duration);
            let (p, v, a) = self.trajectory.at_time(t);
            let mut sp = Setpoint::at_rest(JointVec::zeros(self.dofs));
            for i in 0..self.dofs {
                sp.q[i] = p[i];
                sp.qd[i] = v[i];
                sp.qdd[i] = a[i];
                let l = &self.limits[i];
                if !l.contains(p[i]) {
                    out.samples.clear();
                    return Err(MotionError::PathOutsideLimits {
                        joint: i,
                        value: p[i],
                        lower: l.lower,
                        upper: l.upper,
                    });
                }
            }
            out.samples.push(sp);
        }
        Ok(())
    }

    /// Plan, off the tick, the time-optimal jerk-limited motion from the
    /// state `from` to rest at `target`, every joint arriving together, and
    /// sample it into `out` (its capacity is reused; nothing is allocated in
    /// `out`). On error `out` is left empty and the caller keeps its old plan.
    pub fn plan_into(
        &mut self,
        from: &Setpoint,
        target: &JointVec,
        out: &mut SampledTrajectory,
    ) -> Result<(), MotionError> {
        self.check_state(from)?;
        if target.len() != self.dofs {
            return Err(MotionError::DofMismatch {
                expected: self.dofs,
                got: target.len(),
            });
        }
        if !target.is_finite() {
            return Err(MotionError::NonFinite);
        }
        for (i, l) in self.limits.iter().enumerate() {
            if !l.contains(target[i]) {
                return Err(MotionError::TargetOutsideLimits {
                    joint: i,
                    value: target[i],
                    lower: l.lower,
                    upper: l.upper,
                });
            }
        }
        self.load_state(from);
        self.input.control_interface = ControlInterface::Position;
        self.input.target_position = target.as_slice().to_vec();
        self.input.target_velocity = vec![0.0; self.dofs];
        self.input.target_acceleration = vec![0.0; self.dofs];
        self.run(out)
    }

    /// Plan the fastest jerk-limited stop from `from` (velocity and
    /// acceleration to zero) into `out`.
    pub fn stop_into(
        &mut self,
        from: &Setpoint,
        out: &mut SampledTrajectory,
    ) -> Result<(), MotionError> {
        self.check_state(from)?;
        self.load_state(from);
        self.input.control_interface = ControlInterface::Velocity;
        self.input.target_velocity = vec![0.0; self.dofs];
        self.input.target_acceleration = vec![0.0; self.dofs];
        let r = self.run(out);
        self.input.control_interface = ControlInterface::Position;
        r
    }
}
