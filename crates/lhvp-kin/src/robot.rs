//! A robot: its chain, the limits of every joint, the arm collision shapes
//! and named configurations.

use crate::chain::{Chain, ModelError};
use crate::collision::{ArmCollision, CapsuleSpec};
use crate::ik::IkSolver;
use crate::limits::{JointDynamics, JointLimits};
use crate::math::{Iso3, JointVec};

/// What the robot config adds to the URDF.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobotSpec {
    /// Root of the chain (the frame base poses are given in).
    pub base_link: String,
    /// End of the chain (the camera optical frame for lhvp).
    pub tip_link: String,
    /// Velocity, acceleration and jerk limits per joint name.
    pub dynamics: Vec<(String, JointDynamics)>,
    /// Capsules for arm links.
    pub capsules: Vec<CapsuleSpec>,
    /// Named configurations (e.g. `stow`), joint values in chain order.
    pub poses: Vec<(String, Vec<f64>)>,
    /// Vertices of the collision meshes the URDF names, by the file name
    /// as the URDF writes it, in the mesh's own units (before the URDF's
    /// scale).
    pub meshes: crate::collision::MeshVertices,
    /// Where the URDF's `base_link` sits on the frame base poses are given
    /// in, and that frame's name (a vendor's arm on a mobile base).
    pub mount: Option<(String, Iso3)>,
}

/// The robot model lhvp plans and moves with.
#[derive(Clone, Debug)]
pub struct Robot {
    /// The kinematic chain.
    pub chain: Chain,
    /// Limits of every movable joint, in chain order.
    pub limits: Vec<JointLimits>,
    /// Collision shapes of the moving links.
    pub collision: ArmCollision,
    /// Named configurations, validated against the limits.
    pub poses: Vec<(String, JointVec)>,
}

impl Robot {
    /// Build from URDF text and the config's additions.
    pub fn from_urdf_str(urdf: &str, spec: &RobotSpec) -> Result<Self, ModelError> {
        let parsed = urdf_rs::read_from_string(urdf).map_err(|e| ModelError::Urdf {
            message: e.to_string(),
        })?;
        Self::from_urdf(&parsed, spec)
    }

    /// [`Robot::from_urdf_str`] from a URDF already parsed.
    pub fn from_urdf(parsed: &urdf_rs::Robot, spec: &RobotSpec) -> Result<Self, ModelError> {
        let mut chain = Chain::from_urdf(parsed, &spec.base_link, &spec.tip_link)?;
        if let Some((root, mount)) = &spec.mount {
            if parsed.links.iter().any(|l| &l.name == root) {
                return Err(ModelError::MountClash { root: root.clone() });
            }
            chain = chain.mounted(root, *mount);
        }
        let joint_names = || {
            chain
                .joints()
                .iter()
                .map(|j| j.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        };
        for (name, _) in &spec.dynamics {
            if !chain.joints().iter().any(|j| &j.name == name) {
                return Err(ModelError::NotInChain {
                    what: "joint",
                    name: name.clone(),
                    available: joint_names(),
                });
            }
        }
        let mut limits = Vec::with_capacity(chain.dof());
        for j in chain.joints() {
            let Some((_, d)) = spec.dynamics.iter().find(|(n, _)| n == &j.name) else {
                return Err(ModelError::MissingDynamics {
                    joint: j.name.clone(),
                });
            };
            for (field, v) in [
                ("max_velocity", d.max_velocity),
                ("max_acceleration", d.max_acceleration),
                ("max_jerk", d.max_jerk),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(ModelError::BadDynamics {
                        joint: j.name.clone(),
                        field,
                        value: v,
                    });
                }
            }
            limits.push(JointLimits {
                lower: j.lower,
                upper: j.upper,
                dynamics: *d,
            });
        }
        let collision = ArmCollision::new(parsed, &chain, &spec.capsules, &spec.meshes)?;
        let mut poses = Vec::new();
        for (name, values) in &spec.poses {
            if values.len() != chain.dof() {
                return Err(ModelError::BadPose {
                    name: name.clone(),
                    reason: format!(
                        "has {} values, the chain has {} joints ({})",
                        values.len(),
                        chain.dof(),
                        joint_names()
                    ),
                });
            }
            let q = JointVec::from_slice(values).ok_or_else(|| ModelError::BadPose {
                name: name.clone(),
                reason: "too many values".into(),
            })?;
            for (i, l) in limits.iter().enumerate() {
                if !(q[i].is_finite() && l.contains(q[i])) {
                    return Err(ModelError::BadPose {
                        name: name.clone(),
                        reason: format!(
                            "joint `{}` = {} is outside its limits [{}, {}]",
                            chain.joints()[i].name,
                            q[i],
                            l.lower,
                            l.upper
                        ),
                    });
                }
            }
            poses.push((name.clone(), q));
        }
        Ok(Self {
            chain,
            limits,
            collision,
            poses,
        })
    }

    /// Number of movable joints.
    pub fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// The IK solver of this robot.
    pub fn ik(&self) -> IkSolver<'_> {
        IkSolver {
            chain: &self.chain,
            limits: &self.limits,
        }
    }

    /// A named configuration.
    pub fn pose(&self, name: &str) -> Option<JointVec> {
        self.poses.iter().find(|(n, _)| n == name).map(|(_, q)| *q)
    }

    /// True when `q` has the right length, is finite and within the position
    /// limits.
    pub fn within_limits(&self, q: &JointVec) -> bool {
        q.len() == self.dof()
            && self
                .limits
                .iter()
                .zip(q.as_slice())
                .all(|(l, v)| v.is_finite() && l.contains(*v))
    }
}
