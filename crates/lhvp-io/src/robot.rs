//! Loading a robot config: `robot.toml`, the URDF, `limits.toml` and
//! `camera.toml` it names.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use lhvp_kin::{CapsuleSpec, JointDynamics, Robot, RobotSpec};
use lhvp_world::Camera;

use crate::embedded;
use crate::error::{LoadError, LoadErrorKind, parse_toml};
use crate::source::Source;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    urdf: String,
    limits: String,
    camera: String,
    base_link: String,
    tip_link: String,
    #[serde(default)]
    poses: BTreeMap<String, Vec<f64>>,
    base: RawBase,
    #[serde(default)]
    collision: RawCollision,
    /// `package://` names → directories, relative to this file.
    #[serde(default)]
    packages: BTreeMap<String, String>,
    #[serde(default)]
    mount: Option<RawMount>,
}

/// Where the URDF's `base_link` sits on the mobile base (a vendor's arm).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMount {
    /// The mobile base's frame: base poses are given in it.
    frame: String,
    /// The URDF's `base_link` in it, metres.
    xyz: [f64; 3],
    /// ... and its roll, pitch, yaw, radians.
    #[serde(default)]
    rpy: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBase {
    footprint_m: [f64; 2],
    height_m: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCollision {
    #[serde(default = "default_margin")]
    margin_m: f64,
    #[serde(default)]
    capsule: Vec<RawCapsule>,
}

impl Default for RawCollision {
    fn default() -> Self {
        Self {
            margin_m: default_margin(),
            capsule: Vec::new(),
        }
    }
}

fn default_margin() -> f64 {
    0.05
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCapsule {
    link: String,
    a: [f64; 3],
    b: [f64; 3],
    radius_m: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLimits {
    joint: BTreeMap<String, RawJointLimits>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJointLimits {
    max_velocity_rps: f64,
    max_acceleration_rps2: f64,
    max_jerk_rps3: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    width_px: u32,
    height_px: u32,
    hfov_deg: f64,
    vfov_deg: f64,
    depth_min_m: f64,
    depth_max_m: f64,
    #[serde(default = "default_downsample")]
    ray_downsample: u32,
    #[serde(default = "default_rate")]
    rate_hz: f64,
}

fn default_downsample() -> u32 {
    10
}

fn default_rate() -> f64 {
    10.0
}

/// A robot config, loaded and validated.
#[derive(Clone, Debug)]
pub struct LoadedRobot {
    /// The robot model.
    pub robot: Robot,
    /// The camera at full resolution.
    pub camera: Camera,
    /// Ray downsample factor for information gain.
    pub ray_downsample: u32,
    /// Camera stream rate, frames per second.
    pub camera_rate_hz: f64,
    /// Clearance the planner keeps between the arm and the scene, metres.
    pub collision_margin_m: f64,
    /// Length and width of the base body, metres (x along the heading).
    pub base_footprint_m: [f64; 2],
    /// Height of the base with the arm stowed, metres.
    pub base_height_m: f64,
    /// The files it came from: robot config, URDF, limits, camera.
    pub files: [String; 4],
}

/// The file a robot's folder holds its config in (`hw/spot/robot.toml`).
pub const ROBOT_FILE: &str = "robot.toml";

/// Load a robot config from `path`, or the built-in Spot when `None`. A
/// folder stands for the [`ROBOT_FILE`] in it, so that `--robot hw/ur5e`
/// and `--robot hw/ur5e/robot.toml` load the same robot.
pub fn load_robot(path: Option<&Path>) -> Result<LoadedRobot, LoadError> {
    let src = match path {
        Some(p) if p.is_dir() => Source::File(p.join(ROBOT_FILE)),
        Some(p) => Source::File(p.to_path_buf()),
        None => Source::Embedded(embedded::DEFAULT_ROBOT),
    };
    load_robot_from(&src)
}

/// Load a robot config from a source.
pub fn load_robot_from(src: &Source) -> Result<LoadedRobot, LoadError> {
    let file = src.display();
    let raw: RawRobot = parse_toml(&file, &src.read_text()?)?;
    let invalid = |key: &str, message: String| {
        LoadError::new(
            file.clone(),
            LoadErrorKind::Invalid {
                key: key.into(),
                message,
            },
        )
    };
    let margin = raw.collision.margin_m;
    if !(margin.is_finite() && (0.0..=1.0).contains(&margin)) {
        return Err(invalid(
            "collision.margin_m",
            format!("{margin} is out of range; allowed 0 ..= 1 m"),
        ));
    }

    let fp = raw.base.footprint_m;
    if !(fp.iter().all(|v| v.is_finite() && *v > 0.0 && *v <= 10.0)) {
        return Err(invalid(
            "base.footprint_m",
            format!("{fp:?} is out of range; give [length, width] in metres, each in (0, 10]"),
        ));
    }
    if !(raw.base.height_m.is_finite() && raw.base.height_m > 0.0 && raw.base.height_m <= 5.0) {
        return Err(invalid(
            "base.height_m",
            format!("{} is out of range; allowed (0, 5] m", raw.base.height_m),
        ));
    }

    let urdf_src = src.sibling(&raw.urdf);
    let limits_src = src.sibling(&raw.limits);
    let camera_src = src.sibling(&raw.camera);

    let limits: RawLimits = parse_toml(&limits_src.display(), &limits_src.read_text()?)?;
    let dynamics = limits
        .joint
        .into_iter()
        .map(|(name, l)| {
            (
                name,
                JointDynamics {
                    max_velocity: l.max_velocity_rps,
                    max_acceleration: l.max_acceleration_rps2,
                    max_jerk: l.max_jerk_rps3,
                },
            )
        })
        .collect();
    let mut spec = RobotSpec {
        base_link: raw.base_link,
        tip_link: raw.tip_link,
        dynamics,
        capsules: raw
            .collision
            .capsule
            .into_iter()
            .map(|c| CapsuleSpec {
                link: c.link,
                a: c.a,
                b: c.b,
                radius_m: c.radius_m,
            })
            .collect(),
        poses: raw.poses.into_iter().collect(),
        meshes: Vec::new(),
        mount: None,
    };
    let urdf = parse_urdf(&urdf_src)?;
    spec.meshes = meshes_of(&urdf, &spec, src, &urdf_src, &raw.packages)?;
    if let Some(m) = &raw.mount {
        if !m
            .xyz
            .iter()
            .chain(&m.rpy)
            .all(|v| v.is_finite() && v.abs() <= 10.0)
        {
            return Err(invalid("mount.xyz/rpy", mount_range(m)));
        }
        spec.mount = Some((m.frame.clone(), lhvp_kin::iso_from_xyz_rpy(m.xyz, m.rpy)));
    }
    let robot = Robot::from_urdf(&urdf, &spec).map_err(|e| {
        // Errors about limits belong to limits.toml, about the chain to the
        // URDF, about poses and capsules to the robot config.
        use lhvp_kin::ModelError as M;
        let owner = match &e {
            M::MissingDynamics { .. } | M::BadDynamics { .. } => limits_src.display(),
            M::NotInChain { what: "joint", .. } => limits_src.display(),
            M::Urdf { .. }
            | M::BadShape { .. }
            | M::NotATree { .. }
            | M::Mimic { .. }
            | M::UnsupportedJoint { .. }
            | M::BadAxis { .. }
            | M::BadOrigin { .. }
            | M::BadLimits { .. }
            | M::TooManyJoints { .. }
            | M::MeshCollisionNeedsCapsule { .. }
            | M::DegenerateMesh { .. } => urdf_src.display(),
            // Which links make the chain, its capsules and poses: the robot config.
            M::UnknownLink { .. }
            | M::NoPath { .. }
            | M::NoJoints { .. }
            | M::NotInChain { .. }
            | M::BadCapsule { .. }
            | M::MountClash { .. }
            | M::BadPose { .. } => file.clone(),
        };
        LoadError::new(owner, e)
    })?;

    let cam_file = camera_src.display();
    let rc: RawCamera = parse_toml(&cam_file, &camera_src.read_text()?)?;
    let camera = Camera::from_fov(
        rc.width_px,
        rc.height_px,
        rc.hfov_deg,
        rc.vfov_deg,
        rc.depth_min_m,
        rc.depth_max_m,
    )
    .map_err(|e| LoadError::new(cam_file.clone(), e))?;
    camera
        .downsampled(rc.ray_downsample)
        .map_err(|e| LoadError::new(cam_file.clone(), e))?;
    if !(rc.rate_hz.is_finite() && rc.rate_hz > 0.0 && rc.rate_hz <= 1000.0) {
        return Err(LoadError::new(
            cam_file,
            LoadErrorKind::Invalid {
                key: "rate_hz".into(),
                message: format!("{} is out of range; allowed (0, 1000] Hz", rc.rate_hz),
            },
        ));
    }
    Ok(LoadedRobot {
        robot,
        camera,
        ray_downsample: rc.ray_downsample,
        camera_rate_hz: rc.rate_hz,
        collision_margin_m: raw.collision.margin_m,
        base_footprint_m: fp,
        base_height_m: raw.base.height_m,
        files: [
            file,
            urdf_src.display(),
            limits_src.display(),
            camera_src.display(),
        ],
    })
}

fn mount_range(m: &RawMount) -> String {
    format!(
        "{:?} {:?}: allowed finite values within ±10 (m, rad)",
        m.xyz, m.rpy
    )
}

/// The URDF `src` names, parsed (once: the meshes and the model both
/// read it).
fn parse_urdf(src: &Source) -> Result<urdf_rs::Robot, LoadError> {
    urdf_rs::read_from_string(&src.read_text()?).map_err(|e| {
        LoadError::new(
            src.display(),
            lhvp_kin::ModelError::Urdf {
                message: e.to_string(),
            },
        )
    })
}

/// The collision meshes of the arm's moving links that no capsule
/// replaces, read from the files the URDF names.
fn meshes_of(
    parsed: &urdf_rs::Robot,
    spec: &RobotSpec,
    src: &Source,
    urdf_src: &Source,
    packages: &BTreeMap<String, String>,
) -> Result<lhvp_kin::MeshVertices, LoadError> {
    // A URDF that has no such chain: the model's own error says so when
    // the robot is built.
    let Ok(chain) = lhvp_kin::Chain::from_urdf(parsed, &spec.base_link, &spec.tip_link) else {
        return Ok(Vec::new());
    };
    let links: Vec<&str> = chain
        .links()
        .iter()
        .filter(|l| l.after_joint.is_some() && !spec.capsules.iter().any(|c| c.link == l.name))
        .map(|l| l.name.as_str())
        .collect();
    let dir = match src {
        Source::File(p) => p.parent(),
        Source::Embedded(_) => None,
    };
    let packages = crate::meshes::Packages::new(packages, dir);
    crate::meshes::collision_meshes(parsed, &links, urdf_src, &packages)
}
