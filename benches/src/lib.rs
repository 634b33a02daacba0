//! Criterion benchmarks of lhvp live in `benches/benches/`; this library holds
//! their shared fixtures.

use lhvp_kin::{JointVec, Robot};
use lhvp_plan::{PlannerParams, RayBundle, SceneCollider};
use lhvp_world::{Scene, VoxelGrid};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Random in-limit configurations of `robot` (2% inside each limit, within ±π).
pub fn random_configs(robot: &Robot, n: usize, rng: &mut ChaCha8Rng) -> Vec<JointVec> {
    (0..n)
        .map(|_| {
            let mut q = JointVec::zeros(robot.dof());
            for (i, l) in robot.limits.iter().enumerate() {
                let (lo, hi) = (
                    l.lower.max(-std::f64::consts::PI),
                    l.upper.min(std::f64::consts::PI),
                );
                let m = 0.02 * (hi - lo);
                q[i] = rng.random_range(lo + m..hi - m);
            }
            q
        })
        .collect()
}

/// Median and 99th percentile of a sample, in its unit.
pub fn median_p99(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    (v[v.len() / 2], v[(v.len() * 99 / 100).min(v.len() - 1)])
}

/// The built-in robot and a built-in scene, with everything the planner needs.
pub struct World {
    /// The robot config.
    pub robot: lhvp_io::LoadedRobot,
    /// The scene.
    pub scene: Scene,
    /// Its voxel grid.
    pub grid: VoxelGrid,
    /// Its collision geometry.
    pub collider: SceneCollider,
    /// The information-gain camera bundle.
    pub bundle: RayBundle,
}

impl World {
    /// Load a built-in scene (panics on error: benchmarks only).
    pub fn load(scene: &str) -> Self {
        let robot = lhvp_io::load_robot(None).unwrap_or_else(|e| panic!("{e}"));
        let scene = lhvp_io::load_scene(scene)
            .unwrap_or_else(|e| panic!("{e}"))
            .scene;
        let camera = robot
            .camera
            .downsampled(robot.ray_downsample)
            .unwrap_or(robot.camera);
        Self {
            grid: VoxelGrid::from_scene(&scene),
            collider: SceneCollider::new(&scene),
            bundle: RayBundle::new(&camera),
            robot,
            scene,
        }
    }

    /// Default planner parameters with the robot's collision margin.
    pub fn params(&self) -> PlannerParams {
        PlannerParams {
            collision_margin_m: self.robot.collision_margin_m,
            ..PlannerParams::default()
        }
    }

    /// The default planner, the base poses of `path` and the greedy
    /// (`lhvp`) plan of that patrol from the ready pose.
    pub fn greedy_patrol(
        &self,
        path: &str,
    ) -> (
        lhvp_plan::Planner<'_>,
        Vec<lhvp_world::Pose2>,
        lhvp_plan::ViewPlan,
    ) {
        self.patrol(path, lhvp_plan::Method::Lhvp)
    }

    /// The default planner, the base poses of `path` and `method`'s plan
    /// of that patrol from the ready pose (`lhvp-lookahead`: one beam
    /// search over the whole patrol).
    pub fn patrol(
        &self,
        path: &str,
        method: lhvp_plan::Method,
    ) -> (
        lhvp_plan::Planner<'_>,
        Vec<lhvp_world::Pose2>,
        lhvp_plan::ViewPlan,
    ) {
        let planner = lhvp_plan::Planner::new(
            &self.robot.robot,
            &self.grid,
            &self.collider,
            &self.bundle,
            self.params(),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let poses = planner
            .poses(self.scene.path(path).unwrap_or_else(|| panic!("no {path}")))
            .unwrap_or_else(|e| panic!("{e}"));
        let q0 = self.robot.robot.pose("ready").unwrap_or_else(|| panic!());
        let plan = planner
            .plan_path(
                method,
                &poses,
                &q0,
                planner.empty_seen(),
                &mut || false,
                &mut |_| {},
            )
            .unwrap_or_else(|e| panic!("{e}"));
        (planner, poses, plan)
    }
}
