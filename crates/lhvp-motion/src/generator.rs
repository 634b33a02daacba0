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
///
/// Its view is at sample [`SampledTrajectory::pass_index`]: the last one
/// for a motion to rest at the view, an earlier one for a pass-through
/// ([`MotionGenerator::plan_pass_into`]), which goes on through the view
/// and comes to rest after it.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledTrajectory {
    dt_s: f64,
    duration_s: f64,
    samples: Vec<Setpoint>,
    pass: usize,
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
            pass: 0,
        }
    }

    /// Refill from recorded samples (replay): `duration_s` and the view's
    /// sample `pass` as recorded. Fails, leaving the buffer empty, when
    /// they do not fit its capacity or `pass` is not one of the samples.
    pub fn fill_from(
        &mut self,
        samples: &[Setpoint],
        duration_s: f64,
        pass: usize,
    ) -> Result<(), MotionError> {
        self.samples.clear();
        self.duration_s = 0.0;
        self.pass = 0;
        if pass >= samples.len().max(1) {
            return Err(MotionError::PassOutside {
                pass,
                samples: samples.len(),
            });
        }
        if samples.len() > self.samples.capacity() {
            return Err(MotionError::TooLong {
                duration_s,
                capacity_s: self.samples.capacity().saturating_sub(2) as f64 * self.dt_s,
            });
        }
        self.samples.extend_from_slice(samples);
        self.duration_s = duration_s;
        self.pass = pass;
        Ok(())
    }

    /// The sample at which the arm is at the view: the last for a motion
    /// to rest there; earlier for a pass-through, the arm still moving.
    pub fn pass_index(&self) -> usize {
        self.pass
    }

    /// True when the view is passed through, not reached at rest.
    pub fn passes_through(&self) -> bool {
        self.pass + 1 < self.samples.len()
    }

    /// Time from the view to rest, s (0 for a motion to rest at the view).
    pub fn tail_s(&self) -> f64 {
        self.samples
            .len()
            .saturating_sub(1)
            .saturating_sub(self.pass) as f64
            * self.dt_s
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
    /// A recorded view sample is not among the trajectory's samples.
    #[error("the view is at sample {pass}, and the trajectory has {samples}")]
    PassOutside {
        /// The view's sample.
        pass: usize,
        /// Samples of the trajectory.
        samples: usize,
    },
    /// A pass-through would reach its view later than asked.
    #[error("the pass-through reaches its view at {duration_s:.3} s, later than {wanted_s:.3} s")]
    PassLate {
        /// When it reaches the view, s.
        duration_s: f64,
        /// When it was asked to, s.
        wanted_s: f64,
    },
}

/// A trajectory of `duration_s` fits `out`'s samples, or the error saying
/// by how much it does not.
fn fits(duration_s: f64, out: &SampledTrajectory) -> Result<(), MotionError> {
    let capacity_s = (out.samples.capacity().saturating_sub(2)) as f64 * out.dt_s;
    if duration_s.is_finite() && duration_s <= capacity_s {
        Ok(())
    } else {
        Err(MotionError::TooLong {
            duration_s,
            capacity_s,
        })
    }
}

/// Plans jerk-limited, time-synchronized point-to-point motions with Ruckig.
pub struct MotionGenerator {
    dofs: usize,
    limits: Vec<JointLimits>,
    ruckig: Ruckig,
    input: InputParameter,
    trajectory: Trajectory,
    /// The pass-through's approach: the arm's joints and one more, a
    /// phantom joint whose time-optimal motion takes exactly the time
    /// asked, so that Ruckig's time synchronization makes every joint
    /// reach the view then (this edition of the wrapper has no minimum
    /// duration).
    pass_ruckig: Ruckig,
    pass_input: InputParameter,
    pass_trajectory: Trajectory,
}

/// The phantom joint's limits: it cruises at 1 (unit/s), reached in
/// `T_a = 1/A + A/J` s (the double-S ramp; `1 = A²/J`), so its
/// rest-to-rest motion over `d ≥ T_a` takes exactly `d + T_a` s.
const PHANTOM_A: f64 = 100.0;
const PHANTOM_J: f64 = 10_000.0;

impl MotionGenerator {
    /// A generator for an arm with these limits (one per joint).
    pub fn new(limits: &[JointLimits]) -> Self {
        let dofs = limits.len().min(MAX_DOF);
        let mut input = InputParameter::new(dofs);
        input.max_velocity = limits.iter().map(|l| l.dynamics.max_velocity).collect();
        input.max_acceleration = limits.iter().map(|l| l.dynamics.max_acceleration).collect();
        input.max_jerk = limits.iter().map(|l| l.dynamics.max_jerk).collect();
        input.synchronization = Synchronization::Time;
        let mut pass_input = InputParameter::new(dofs + 1);
        pass_input.max_velocity = input.max_velocity.iter().copied().chain([1.0]).collect();
        pass_input.max_acceleration = input
            .max_acceleration
            .iter()
            .copied()
            .chain([PHANTOM_A])
            .collect();
        pass_input.max_jerk = input.max_jerk.iter().copied().chain([PHANTOM_J]).collect();
        pass_input.synchronization = Synchronization::Time;
        Self {
            dofs,
            limits: limits[..dofs].to_vec(),
            ruckig: Ruckig::new_direct_and_offline(dofs),
            input,
            trajectory: Trajectory::new_direct(dofs),
            pass_ruckig: Ruckig::new_direct_and_offline(dofs + 1),
            pass_input,
            pass_trajectory: Trajectory::new_direct(dofs + 1),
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
        fits(duration, out)?;
        let n = (duration / out.dt_s).ceil() as usize;
        out.samples.clear();
        out.duration_s = duration;
        for k in 0..=n {
            let t = (k as f64 * out.dt_s).min(duration);
            let (p, v, a) = self.trajectory.at_time(t);
            match self.sample(&p, &v, &a) {
                Ok(sp) => out.samples.push(sp),
                Err(e) => {
                    out.samples.clear();
                    return Err(e);
                }
            }
        }
        out.pass = n;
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
        self.check_target(target)?;
        self.load_state(from);
        self.input.control_interface = ControlInterface::Position;
        self.input.target_position = target.as_slice().to_vec();
        self.input.target_velocity = vec![0.0; self.dofs];
        self.input.target_acceleration = vec![0.0; self.dofs];
        self.run(out)
    }

    /// Plan, off the tick, a pass-through of the view `target`: from the
    /// state `from` the arm reaches `target` with joint velocity
    /// `target_qd` (acceleration zero) no sooner than `pass_at_s` after the
    /// start, every joint together, then comes to rest by the fastest
    /// jerk-limited stop. The samples are `dt_s` apart throughout; the view
    /// is the first sample at or after the pass
    /// ([`SampledTrajectory::pass_index`]). Fails with
    /// [`MotionError::PassLate`] when the joints cannot reach the view by
    /// `pass_at_s` plus one sample period, and like
    /// [`MotionGenerator::plan_into`] otherwise; on error `out` is empty.
    pub fn plan_pass_into(
        &mut self,
        from: &Setpoint,
        target: &JointVec,
        target_qd: &JointVec,
        pass_at_s: f64,
        out: &mut SampledTrajectory,
    ) -> Result<(), MotionError> {
        out.samples.clear();
        self.check_state(from)?;
        self.check_target(target)?;
        if target_qd.len() != self.dofs {
            return Err(MotionError::DofMismatch {
                expected: self.dofs,
                got: target_qd.len(),
            });
        }
        if !(target_qd.is_finite() && pass_at_s.is_finite() && pass_at_s > 0.0) {
            return Err(MotionError::NonFinite);
        }
        // The phantom joint covers d in exactly pass_at_s (see PHANTOM_A).
        let ramp = 1.0 / PHANTOM_A + PHANTOM_A / PHANTOM_J;
        let d = (pass_at_s - ramp).max(ramp);
        let n = self.dofs;
        let inp = &mut self.pass_input;
        inp.control_interface = ControlInterface::Position;
        inp.current_position = from.q.as_slice().iter().copied().chain([0.0]).collect();
        inp.current_velocity = from.qd.as_slice().iter().copied().chain([0.0]).collect();
        inp.current_acceleration = from.qdd.as_slice().iter().copied().chain([0.0]).collect();
        inp.target_position = target.as_slice().iter().copied().chain([d]).collect();
        inp.target_velocity = target_qd.as_slice().iter().copied().chain([0.0]).collect();
        inp.target_acceleration = vec![0.0; n + 1];
        match self.pass_ruckig.calculate(inp, &mut self.pass_trajectory) {
            RuckigResult::Working | RuckigResult::Finished => {}
            other => return Err(MotionError::Ruckig(format!("{other:?}"))),
        }
        let approach_s = self.pass_trajectory.get_duration();
        if !(approach_s.is_finite() && approach_s <= pass_at_s + out.dt_s) {
            return Err(MotionError::PassLate {
                duration_s: approach_s,
                wanted_s: pass_at_s,
            });
        }
        // The stop after the view.
        let (p, v, a) = self.pass_trajectory.at_time(approach_s);
        self.input.current_position = p[..n].to_vec();
        self.input.current_velocity = v[..n].to_vec();
        self.input.current_acceleration = a[..n].to_vec();
        self.input.control_interface = ControlInterface::Velocity;
        self.input.target_velocity = vec![0.0; n];
        self.input.target_acceleration = vec![0.0; n];
        let r = self.ruckig.calculate(&mut self.input, &mut self.trajectory);
        self.input.control_interface = ControlInterface::Position;
        match r {
            RuckigResult::Working | RuckigResult::Finished => {}
            other => return Err(MotionError::Ruckig(format!("{other:?}"))),
        }
        let duration = approach_s + self.trajectory.get_duration();
        fits(duration, out)?;
        let last = (duration / out.dt_s).ceil() as usize;
        out.duration_s = duration;
        for k in 0..=last {
            let t = (k as f64 * out.dt_s).min(duration);
            let (p, v, a) = if t <= approach_s {
                self.pass_trajectory.at_time(t)
            } else {
                self.trajectory.at_time(t - approach_s)
            };
            match self.sample(&p, &v, &a) {
                Ok(sp) => out.samples.push(sp),
                Err(e) => {
                    out.samples.clear();
                    return Err(e);
                }
            }
        }
        out.pass = ((approach_s / out.dt_s).ceil() as usize).min(last);
        Ok(())
    }

    /// A sample of Ruckig's state (positions, velocities, accelerations),
    /// or the joint it takes outside its position limits.
    fn sample(&self, p: &[f64], v: &[f64], a: &[f64]) -> Result<Setpoint, MotionError> {
        let mut sp = Setpoint::at_rest(JointVec::zeros(self.dofs));
        for (i, l) in self.limits.iter().enumerate() {
            sp.q[i] = p[i];
            sp.qd[i] = v[i];
            sp.qdd[i] = a[i];
            if !l.contains(p[i]) {
                return Err(MotionError::PathOutsideLimits {
                    joint: i,
                    value: p[i],
                    lower: l.lower,
                    upper: l.upper,
                });
            }
        }
        Ok(sp)
    }

    fn check_target(&self, target: &JointVec) -> Result<(), MotionError> {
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
        Ok(())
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
