//! Candidate views for the next base pose (Algorithm 1 of the paper):
//! sample camera poses the arm could reach in one step, then filter them,
//! cheapest first.

use glam::{Mat3, Quat, Vec3};
use lhvp_kin::math::{Vec3 as KVec3, from_parry_pose, to_parry_pose};
use lhvp_kin::{Iso3, JointVec, MAX_DOF};
use lhvp_world::Pose2;
use nalgebra as na;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::params::Sampler;
use crate::planner::Planner;

/// What each filter removed from one step's samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FilterCounts {
    /// Camera poses sampled.
    pub sampled: u32,
    /// The camera would be outside the grid or in an occupied voxel.
    pub occupied: u32,
    /// The camera would look outside the elevation band (joint sampler:
    /// the Cartesian one draws its directions inside it).
    pub elevation: u32,
    /// IK found no configuration (beyond reach, or not converged).
    pub ik_failed: u32,
    /// Some joint would move farther than the TVP bound allows in one step
    /// (Cartesian sampler), or the camera farther than `v_eef · T_step`
    /// relative to the base (joint sampler: the end-effector speed bound
    /// the Cartesian sampler draws its ball with).
    pub reach: u32,
    /// The configuration breaks a joint position limit.
    pub limits: u32,
    /// The arm or camera would touch the scene (within the margin).
    pub collision: u32,
    /// Survivors.
    pub kept: u32,
}

impl FilterCounts {
    /// Add another step's counts.
    pub fn add(&mut self, o: &Self) {
        self.sampled += o.sampled;
        self.occupied += o.occupied;
        self.elevation += o.elevation;
        self.ik_failed += o.ik_failed;
        self.reach += o.reach;
        self.limits += o.limits;
        self.collision += o.collision;
        self.kept += o.kept;
    }
}

/// A feasible candidate view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// Joint configuration.
    pub q: JointVec,
    /// Camera optical frame in `map`.
    pub camera: Iso3,
}

impl Candidate {
    /// Camera position in `map`, glam.
    pub fn position(&self) -> Vec3 {
        to_parry_pose(&self.camera).translation
    }

    /// Camera orientation in `map`, glam.
    pub fn rotation(&self) -> Quat {
        to_parry_pose(&self.camera).rotation
    }
}

/// A base pose as an isometry of `base_link` in `map`.
pub fn base_iso(p: &Pose2) -> Iso3 {
    Iso3::from_parts(
        na::Translation3::new(p.x_m, p.y_m, 0.0),
        na::UnitQuaternion::from_euler_angles(0.0, 0.0, p.yaw_rad),
    )
}

/// Optical-frame orientation (z along `dir`, image x to the right, y down)
/// for a viewing direction and a roll about it.
pub fn view_rotation(dir: Vec3, roll_rad: f32) -> Quat {
    let z = dir.normalize();
    let x = z.cross(Vec3::Z).normalize_or(Vec3::X);
    let y = z.cross(x);
    Quat::from_axis_angle(z, roll_rad) * Quat::from_mat3(&Mat3::from_cols(x, y, z))
}

/// A stop signal checked between samples: return `true` to stop.
pub type OutOfTime<'a> = &'a mut (dyn FnMut() -> bool + Send);

impl Planner<'_> {
    /// Sample and filter candidate views for the step to `base_next`, the
    /// arm now at `q_curr`. Survivors are appended to `out`. Returns the
    /// filter counts and whether `out_of_time` stopped the sampling early.
    pub fn candidates(
        &self,
        base_next: &Pose2,
        q_curr: &JointVec,
        count: usize,
        rng: &mut ChaCha8Rng,
        out_of_time: OutOfTime<'_>,
        out: &mut Vec<Candidate>,
    ) -> (FilterCounts, bool) {
        self.candidates_within(base_next, q_curr, &self.tvp, count, rng, out_of_time, out)
    }

    /// [`Planner::candidates`] with each joint's reach given: over the
    /// time the arm has for this view, where that is not the planner's
    /// [`Planner::tvp_bound`].
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn candidates_within(
        &self,
        base_next: &Pose2,
        q_curr: &JointVec,
        reach: &[f64; MAX_DOF],
        count: usize,
        rng: &mut ChaCha8Rng,
        out_of_time: OutOfTime<'_>,
        out: &mut Vec<Candidate>,
    ) -> (FilterCounts, bool) {
        match self.params.sampler {
            Sampler::Cartesian => {
                self.cartesian_candidates(base_next, q_curr, reach, count, rng, out_of_time, out)
            }
            Sampler::Joint => {
                self.joint_candidates(base_next, q_curr, reach, count, rng, out_of_time, out)
            }
        }
    }

    /// The band of viewing elevations, as sines.
    fn elevation_band(&self) -> (f64, f64) {
        let p = &self.params;
        (
            p.min_elevation_deg.to_radians().sin(),
            p.max_elevation_deg.to_radians().sin(),
        )
    }

    /// The camera at `pos` (in `map`) is inside the grid, in free space.
    fn camera_free(&self, pos: Vec3) -> bool {
        let spec = self.grid.spec();
        spec.voxel_of(pos)
            .is_some_and(|c| self.grid.label(spec.index(c)).is_free())
    }

    /// The arm at `q` on `base` keeps its margin from the scene.
    fn arm_clear(&self, q: &JointVec, base: &Iso3, frames: &mut [Iso3; MAX_DOF]) -> bool {
        self.robot.chain.joint_frames(q, frames);
        !self
            .collider
            .arm_collides(self.grid, &self.arm, &self.robot.chain, frames, base)
    }

    /// The joint sampler ([`Sampler::Joint`]): each joint uniform in the
    /// part of `q_curr ± reach` within its position limits, then FK; a
    /// camera that would move farther than `v_eef · (T_step + stop_s)`
    /// relative to the base (the Cartesian sampler's ball) is dropped.
    #[allow(clippy::too_many_arguments)]
    fn joint_candidates(
        &self,
        base_next: &Pose2,
        q_curr: &JointVec,
        reach: &[f64; MAX_DOF],
        count: usize,
        rng: &mut ChaCha8Rng,
        out_of_time: OutOfTime<'_>,
        out: &mut Vec<Candidate>,
    ) -> (FilterCounts, bool) {
        let mut counts = FilterCounts::default();
        let base = base_iso(base_next);
        let (sin_lo, sin_hi) = self.elevation_band();
        let dof = self.robot.dof();
        // Each joint's interval: its reach about where it is, within its
        // position limits (a joint outside them is taken back inside).
        let mut lo = [0.0; MAX_DOF];
        let mut hi = [0.0; MAX_DOF];
        for (i, l) in self.robot.limits.iter().enumerate().take(dof) {
            let q = l.clamp(q_curr[i]);
            lo[i] = l.clamp(q - reach[i]);
            hi[i] = l.clamp(q + reach[i]);
        }
        let centre = self.robot.chain.fk(q_curr).translation.vector;
        let radius = self.params.reach_radius_m();
        let mut frames = [Iso3::identity(); MAX_DOF];
        for _ in 0..count {
            if out_of_time() {
                return (counts, true);
            }
            counts.sampled += 1;
            let mut q = *q_curr;
            for i in 0..dof {
                q[i] = if hi[i] > lo[i] {
                    rng.random_range(lo[i]..=hi[i])
                } else {
                    lo[i]
                };
            }
            let local = self.robot.chain.fk(&q);
            if (local.translation.vector - centre).norm() > radius {
                counts.reach += 1;
                continue;
            }
            let camera = base * local;
            let t = camera.translation.vector;
            if !self.camera_free(Vec3::new(t.x as f32, t.y as f32, t.z as f32)) {
                counts.occupied += 1;
                continue;
            }
            // The optical axis (z) against the band of elevations.
            let sin_el = (camera.rotation * KVec3::z()).z;
            if !(sin_lo..=sin_hi).contains(&sin_el) {
                counts.elevation += 1;
                continue;
            }
            if !self.arm_clear(&q, &base, &mut frames) {
                counts.collision += 1;
                continue;
            }
            counts.kept += 1;
            out.push(Candidate { q, camera });
        }
        (counts, false)
    }

    /// The paper's sampler ([`Sampler::Cartesian`], Algorithm 1).
    #[allow(clippy::too_many_arguments)]
    fn cartesian_candidates(
        &self,
        base_next: &Pose2,
        q_curr: &JointVec,
        reach: &[f64; MAX_DOF],
        count: usize,
        rng: &mut ChaCha8Rng,
        out_of_time: OutOfTime<'_>,
        out: &mut Vec<Candidate>,
    ) -> (FilterCounts, bool) {
        let p = &self.params;
        let mut counts = FilterCounts::default();
        let base = base_iso(base_next);
        // The camera moves with the base; the arm moves it within a sphere of
        // v_eef · T_step relative to the base.
        let centre = self.robot.chain.fk(q_curr).translation.vector;
        let radius = p.reach_radius_m();
        let (sin_lo, sin_hi) = self.elevation_band();
        let mut frames = [Iso3::identity(); MAX_DOF];
        for _ in 0..count {
            if out_of_time() {
                return (counts, true);
            }
            counts.sampled += 1;
            // Uniform in the ball.
            let offset = loop {
                let v = KVec3::new(
                    rng.random_range(-1.0..=1.0),
                    rng.random_range(-1.0..=1.0),
                    rng.random_range(-1.0..=1.0),
                );
                if v.norm_squared() <= 1.0 {
                    break v * radius;
                }
            };
            // Uniform over the band of viewing directions (uniform in sin(elevation)).
            let sin_el: f64 = rng.random_range(sin_lo..=sin_hi);
            let az: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let cos_el = (1.0 - sin_el * sin_el).sqrt();
            let dir = Vec3::new(
                (cos_el * az.cos()) as f32,
                (cos_el * az.sin()) as f32,
                sin_el as f32,
            );
            let roll = if p.roll_samples > 1 {
                std::f32::consts::TAU * rng.random_range(0..p.roll_samples) as f32
                    / p.roll_samples as f32
            } else {
                0.0
            };
            let pos_map = base * na::Point3::from(centre + offset);
            let pos_glam = Vec3::new(pos_map.x as f32, pos_map.y as f32, pos_map.z as f32);
            if !self.camera_free(pos_glam) {
                counts.occupied += 1;
                continue;
            }
            let rot = view_rotation(dir, roll);
            let camera = from_parry_pose(&parry3d::math::Pose::from_parts(pos_glam, rot));
            let target = base.inverse() * camera;
            let Ok(sol) = self.robot.ik().solve(&target, q_curr, &p.ik) else {
                counts.ik_failed += 1;
                continue;
            };
            if p.reach_filter
                && (0..self.robot.dof()).any(|i| (sol.q[i] - q_curr[i]).abs() > reach[i])
            {
                counts.reach += 1;
                continue;
            }
            if !self.robot.within_limits(&sol.q) {
                counts.limits += 1;
                continue;
            }
            if !self.arm_clear(&sol.q, &base, &mut frames) {
                counts.collision += 1;
                continue;
            }
            counts.kept += 1;
            out.push(Candidate {
                q: sol.q,
                camera: base * self.robot.chain.fk(&sol.q),
            });
        }
        (counts, false)
    }
}
