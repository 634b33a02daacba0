//! URDF → serial kinematic chain between two named links; forward kinematics
//! and the geometric Jacobian.

use std::collections::BTreeMap;

use nalgebra as na;

use crate::math::{Iso3, JointVec, MAX_DOF, Vec3, Vec6, iso_from_xyz_rpy};

/// The kind of a movable joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis, with position limits.
    Revolute,
    /// Rotation about the axis, unbounded.
    Continuous,
    /// Translation along the axis, with position limits.
    Prismatic,
}

/// One movable joint of a chain.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Joint name from the URDF.
    pub name: String,
    /// Kind.
    pub kind: JointKind,
    /// Unit axis in the joint frame.
    pub axis: Vec3,
    /// Lower position limit (−∞ when continuous).
    pub lower: f64,
    /// Upper position limit (+∞ when continuous).
    pub upper: f64,
}

/// A link of the chain and where it sits.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainLink {
    /// Link name from the URDF.
    pub name: String,
    /// Index of the last movable joint before this link, or `None` when the
    /// link is rigidly attached to the chain base.
    pub after_joint: Option<usize>,
    /// Pose of the link in the frame of that joint after its motion (or in
    /// the base link frame when `after_joint` is `None`).
    pub offset: Iso3,
}

/// Errors building a chain from a URDF.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ModelError {
    /// The URDF text could not be parsed.
    #[error("invalid URDF: {message}")]
    Urdf {
        /// What the parser said.
        message: String,
    },
    /// A configured link does not exist in the URDF.
    #[error("{role} `{name}` is not a link of the URDF (links: {available})")]
    UnknownLink {
        /// `base_link` or `tip_link`.
        role: &'static str,
        /// The name asked for.
        name: String,
        /// The links that exist, comma separated.
        available: String,
    },
    /// No chain of joints leads from the base link down to the tip link.
    #[error("no chain of joints leads from base_link `{base}` down to tip_link `{tip}`")]
    NoPath {
        /// Base link.
        base: String,
        /// Tip link.
        tip: String,
    },
    /// A link has more than one parent joint.
    #[error("link `{link}` is the child of more than one joint; a URDF must be a tree")]
    NotATree {
        /// Link name.
        link: String,
    },
    /// A mimic joint is in the chain.
    #[error("joint `{joint}` is a mimic joint; mimic joints are not supported in the chain")]
    Mimic {
        /// Joint name.
        joint: String,
    },
    /// A floating, planar or spherical joint is in the chain.
    #[error(
        "joint `{joint}` has type {kind}; allowed in the chain: revolute, continuous, prismatic, fixed"
    )]
    UnsupportedJoint {
        /// Joint name.
        joint: String,
        /// Its type.
        kind: String,
    },
    /// The axis is zero or not finite.
    #[error("joint `{joint}`: <axis xyz> must be a finite non-zero vector")]
    BadAxis {
        /// Joint name.
        joint: String,
    },
    /// The origin is not finite.
    #[error("joint `{joint}`: <origin> must be finite")]
    BadOrigin {
        /// Joint name.
        joint: String,
    },
    /// Position limits that are not `lower ≤ upper`, both finite.
    #[error(
        "joint `{joint}`: <limit lower=\"{lower}\" upper=\"{upper}\"> must be finite with lower <= upper"
    )]
    BadLimits {
        /// Joint name.
        joint: String,
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
    /// Too many movable joints.
    #[error("the chain has {count} movable joints; at most {max} are supported")]
    TooManyJoints {
        /// Movable joints found.
        count: usize,
        /// The maximum.
        max: usize,
    },
    /// A collision capsule or limit names a link or joint outside the chain.
    #[error(
        "{what} `{name}` is not in the chain from base_link to tip_link (allowed: {available})"
    )]
    NotInChain {
        /// `link` or `joint`.
        what: &'static str,
        /// The name given.
        name: String,
        /// The names that are allowed, comma separated.
        available: String,
    },
    /// A movable joint has no velocity/acceleration/jerk limits.
    #[error(
        "joint `{joint}` has no velocity, acceleration and jerk limits; add a [joint.{joint}] table"
    )]
    MissingDynamics {
        /// Joint name.
        joint: String,
    },
    /// A velocity, acceleration or jerk limit is out of range.
    #[error("joint `{joint}`: `{field}` = {value} is out of range; allowed: a finite value > 0")]
    BadDynamics {
        /// Joint name.
        joint: String,
        /// The field.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A URDF collision primitive has a size out of range.
    #[error(
        "link `{link}`: <collision> {field} = {value} is out of range; allowed: a finite value > 0"
    )]
    BadShape {
        /// Link name.
        link: String,
        /// The field.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A config capsule is out of range.
    #[error("collision capsule of link `{link}`: `{field}` = {value} is out of range; {allowed}")]
    BadCapsule {
        /// Link name.
        link: String,
        /// The field.
        field: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// An arm link's collision is a mesh whose vertices were not given
    /// (lhvp-io loads them from the file the URDF names).
    #[error(
        "link `{link}`: collision mesh `{file}` was not loaded; make it resolvable (robot config [packages], ROS_PACKAGE_PATH, a path relative to the URDF) or give the link a capsule ([[collision.capsule]] link = \"{link}\")"
    )]
    MeshCollisionNeedsCapsule {
        /// Link name.
        link: String,
        /// The mesh file, as the URDF names it.
        file: String,
    },
    /// The mount's frame is a link of the URDF already.
    #[error(
        "mount: its frame `{root}` is already a link of the URDF; name the mobile base's frame otherwise"
    )]
    MountClash {
        /// The frame.
        root: String,
    },
    /// A collision mesh whose convex hull is degenerate (flat, or fewer
    /// than four points).
    #[error(
        "link `{link}`: collision mesh `{file}` has no solid convex hull ({vertices} vertices)"
    )]
    DegenerateMesh {
        /// Link name.
        link: String,
        /// The mesh file.
        file: String,
        /// Its vertex count.
        vertices: usize,
    },
    /// A named configuration is malformed.
    #[error("pose `{name}`: {reason}")]
    BadPose {
        /// Pose name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// The chain has no movable joint.
    #[error("the chain from `{base}` to `{tip}` has no movable joint")]
    NoJoints {
        /// Base link.
        base: String,
        /// Tip link.
        tip: String,
    },
}

/// A serial chain from a base link to a tip link.
///
/// FK composes, for movable joint `i`, `T_i = T_{i-1} · pre[i] · motion_i(q_i)`
/// and ends with the fixed `tail` to the tip.
#[derive(Clone, Debug)]
pub struct Chain {
    base_link: String,
    tip_link: String,
    joints: Vec<Joint>,
    pre: Vec<Iso3>,
    tail: Iso3,
    links: Vec<ChainLink>,
}

/// The geometric Jacobian of a chain at a configuration: column `i` is the
/// spatial velocity (linear, angular) of the tip, in the base frame, per unit
/// velocity of joint `i`. Fixed capacity.
#[derive(Clone, Copy, Debug)]
pub struct Jacobian {
    /// Number of valid columns.
    pub dof: usize,
    /// Columns; only the first `dof` are meaningful.
    pub cols: [Vec6; MAX_DOF],
}

impl Jacobian {
    /// An empty Jacobian with `dof` zero columns.
    pub fn zeros(dof: usize) -> Self {
        Self {
            dof,
            cols: [Vec6::zeros(); MAX_DOF],
        }
    }

    /// As a heap matrix (6 × dof), for inspection and tests.
    pub fn to_matrix(&self) -> na::Matrix6xX<f64> {
        na::Matrix6xX::from_columns(&self.cols[..self.dof])
    }
}

impl Chain {
    /// Extract the chain from `base_link` to `tip_link` of a URDF document.
    pub fn from_urdf_str(urdf: &str, base_link: &str, tip_link: &str) -> Result<Self, ModelError> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| ModelError::Urdf {
            message: e.to_string(),
        })?;
        Self::from_urdf(&robot, base_link, tip_link)
    }

    /// Extract the chain from `base_link` to `tip_link` of a parsed URDF.
    pub fn from_urdf(
        robot: &urdf_rs::Robot,
        base_link: &str,
        tip_link: &str,
    ) -> Result<Self, ModelError> {
        let link_names: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        for (role, name) in [("base_link", base_link), ("tip_link", tip_link)] {
            if !link_names.contains(&name) {
                return Err(ModelError::UnknownLink {
                    role,
                    name: name.to_string(),
                    available: link_names.join(", "),
                });
            }
        }
        // child link → joint
        let mut parent_joint: BTreeMap<&str, &urdf_rs::Joint> = BTreeMap::new();
        for j in &robot.joints {
            if parent_joint.insert(j.child.link.as_str(), j).is_some() {
                return Err(ModelError::NotATree {
                    link: j.child.link.clone(),
                });
            }
        }
        // Walk up from the tip to the base.
        let mut path: Vec<&urdf_rs::Joint> = Vec::new();
        let mut cur = tip_link;
        while cur != base_link {
            let Some(j) = parent_joint.get(cur) else {
                return Err(ModelError::NoPath {
                    base: base_link.to_string(),
                    tip: tip_link.to_string(),
                });
            };
            path.push(j);
            cur = j.parent.link.as_str();
            if path.len() > robot.joints.len() {
                return Err(ModelError::NoPath {
                    base: base_link.to_string(),
                    tip: tip_link.to_string(),
                });
            }
        }
        path.reverse();

        let mut joints = Vec::new();
        let mut pre = Vec::new();
        let mut links = vec![ChainLink {
            name: base_link.to_string(),
            after_joint: None,
            offset: Iso3::identity(),
        }];
        // Accumulated fixed transform since the last movable joint's motion frame.
        let mut acc = Iso3::identity();
        for j in path {
            let name = j.name.clone();
            if j.mimic.is_some() {
                return Err(ModelError::Mimic { joint: name });
            }
            let origin = iso_from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0);
            if !(j.origin.xyz.0.iter().chain(j.origin.rpy.0.iter())).all(|v| v.is_finite()) {
                return Err(ModelError::BadOrigin { joint: name });
            }
            use urdf_rs::JointType as T;
            let kind = match j.joint_type {
                T::Fixed => None,
                T::Revolute => Some(JointKind::Revolute),
                T::Continuous => Some(JointKind::Continuous),
                T::Prismatic => Some(JointKind::Prismatic),
                ref other => {
                    return Err(ModelError::UnsupportedJoint {
                        joint: name,
                        kind: format!("{other:?}").to_lowercase(),
                    });
                }
            };
            acc *= origin;
            if let Some(kind) = kind {
                let a = Vec3::from(j.axis.xyz.0);
                let n = a.norm();
                if !(n.is_finite() && n > 1e-9) {
                    return Err(ModelError::BadAxis { joint: name });
                }
                let (lower, upper) = match kind {
                    JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
                    _ => {
                        let (lo, hi) = (j.limit.lower, j.limit.upper);
                        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                            return Err(ModelError::BadLimits {
                                joint: name,
                                lower: lo,
                                upper: hi,
                            });
                        }
                        (lo, hi)
                    }
                };
                joints.push(Joint {
                    name,
                    kind,
                    axis: a / n,
                    lower,
                    upper,
                });
                pre.push(acc);
                acc = Iso3::identity();
            }
            let after_joint = joints.len().checked_sub(1);
            links.push(ChainLink {
                name: j.child.link.clone(),
                after_joint,
                offset: acc,
            });
        }
        if joints.is_empty() {
            return Err(ModelError::NoJoints {
                base: base_link.to_string(),
                tip: tip_link.to_string(),
            });
        }
        if joints.len() > MAX_DOF {
            return Err(ModelError::TooManyJoints {
                count: joints.len(),
                max: MAX_DOF,
            });
        }
        Ok(Self {
            base_link: base_link.to_string(),
            tip_link: tip_link.to_string(),
            joints,
            pre,
            tail: acc,
            links,
        })
    }

    /// The chain mounted on another frame: `root` is its new base link,
    /// and the old base sits at `mount` in it (a vendor's arm URDF on a
    /// mobile base, the base poses given in `root`).
    pub fn mounted(mut self, root: &str, mount: Iso3) -> Self {
        self.pre[0] = mount * self.pre[0];
        for l in &mut self.links {
            if l.after_joint.is_none() {
                l.offset = mount * l.offset;
            }
        }
        self.links.insert(
            0,
            ChainLink {
                name: root.to_string(),
                after_joint: None,
                offset: Iso3::identity(),
            },
        );
        self.base_link = root.to_string();
        self
    }

    /// Number of movable joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The movable joints, base to tip.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Every link of the chain, base to tip (fixed-attached links included).
    pub fn links(&self) -> &[ChainLink] {
        &self.links
    }

    /// Name of the base link.
    pub fn base_link(&self) -> &str {
        &self.base_link
    }

    /// Name of the tip link.
    pub fn tip_link(&self) -> &str {
        &self.tip_link
    }

    /// Index of a link of the chain by name.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// The motion of joint `i` at position `q` (a rotation about, or a
    /// translation along, its axis).
    fn motion(&self, i: usize, q: f64) -> Iso3 {
        let j = &self.joints[i];
        match j.kind {
            JointKind::Revolute | JointKind::Continuous => Iso3::from_parts(
                na::Translation3::identity(),
                na::UnitQuaternion::from_axis_angle(&na::Unit::new_unchecked(j.axis), q),
            ),
            JointKind::Prismatic => Iso3::from_parts(
                na::Translation3::from(j.axis * q),
                na::UnitQuaternion::identity(),
            ),
        }
    }

    /// Frames of every movable joint after its motion, in the base frame,
    /// written to `out[..dof]`; returns the tip pose. `q` must have `dof`
    /// values (checked in debug builds).
    pub fn joint_frames(&self, q: &JointVec, out: &mut [Iso3; MAX_DOF]) -> Iso3 {
        debug_assert_eq!(q.len(), self.dof());
        let mut t = Iso3::identity();
        for i in 0..self.dof() {
            t = t * self.pre[i] * self.motion(i, q[i]);
            out[i] = t;
        }
        t * self.tail
    }

    /// Pose of the tip link in the base frame.
    pub fn fk(&self, q: &JointVec) -> Iso3 {
        let mut frames = [Iso3::identity(); MAX_DOF];
        self.joint_frames(q, &mut frames)
    }

    /// The tip's speed relative to the base in the joint state `(q, qd)`
    /// (from the Jacobian): linear (m/s) and angular (rad/s).
    pub fn tip_speed(&self, q: &JointVec, qd: &JointVec) -> (f64, f64) {
        let (_, jac) = self.jacobian(q);
        let mut twist = Vec6::zeros();
        for (col, v) in jac.cols.iter().zip(qd.as_slice()) {
            twist += col * *v;
        }
        let lin = Vec3::new(twist[0], twist[1], twist[2]).norm();
        let ang = Vec3::new(twist[3], twist[4], twist[5]).norm();
        (lin, ang)
    }

    /// An upper bound on the tip's distance from joint `i`'s origin,
    /// whatever the configuration: the lengths of every fixed offset after
    /// it (prismatic travel included), m.
    pub fn lever_bound_m(&self, i: usize) -> f64 {
        let mut r: f64 = self
            .pre
            .iter()
            .skip(i + 1)
            .map(|p| p.translation.vector.norm())
            .sum();
        r += self.tail.translation.vector.norm();
        for j in self.joints.iter().skip(i) {
            if j.kind == JointKind::Prismatic {
                r += j.lower.abs().max(j.upper.abs());
            }
        }
        r
    }

    /// Poses of every chain link in the base frame, in [`Chain::links`] order.
    pub fn link_poses(&self, q: &JointVec) -> Vec<Iso3> {
        let mut frames = [Iso3::identity(); MAX_DOF];
        self.joint_frames(q, &mut frames);
        self.links
            .iter()
            .map(|l| match l.after_joint {
                None => l.offset,
                Some(i) => frames[i] * l.offset,
            })
            .collect()
    }

    /// Pose of chain link `link` (index into [`Chain::links`]) given the joint
    /// frames computed by [`Chain::joint_frames`].
    pub fn link_pose_from_frames(&self, link: usize, frames: &[Iso3; MAX_DOF]) -> Iso3 {
        let l = &self.links[link];
        match l.after_joint {
            None => l.offset,
            Some(i) => frames[i] * l.offset,
        }
    }

    /// Tip pose and geometric Jacobian (base frame, linear then angular).
    pub fn jacobian(&self, q: &JointVec) -> (Iso3, Jacobian) {
        let mut frames = [Iso3::identity(); MAX_DOF];
        let tip = self.joint_frames(q, &mut frames);
        let mut jac = Jacobian::zeros(self.dof());
        let p_tip = tip.translation.vector;
        for ((f, joint), col) in frames.iter().zip(&self.joints).zip(jac.cols.iter_mut()) {
            let z = f.rotation * joint.axis;
            *col = match joint.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    let v = z.cross(&(p_tip - f.translation.vector));
                    Vec6::new(v.x, v.y, v.z, z.x, z.y, z.z)
                }
                JointKind::Prismatic => Vec6::new(z.x, z.y, z.z, 0.0, 0.0, 0.0),
            };
        }
        (tip, jac)
    }

    /// An upper bound on how far the tip can be from the first joint's origin:
    /// the sum of the lengths of every fixed offset after it (prismatic
    /// travel included).
    pub fn reach_bound_m(&self) -> f64 {
        self.lever_bound_m(0)
    }

    /// Position of the first joint's origin in the base frame (it does not
    /// depend on `q`).
    pub fn root_position(&self) -> Vec3 {
        self.pre[0].translation.vector
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::{IkParams, IkSolver};
    use crate::limits::{JointDynamics, JointLimits};

    /// A gantry: prismatic x on a rail, a continuous turntable, a revolute
    /// tilt, a fixed tool; plus a side branch that is not in the chain.
    const GANTRY: &str = r#"<robot name="gantry">
      <link name="world"/><link name="carriage"/><link name="turntable"/><link name="head"/>
      <link name="tool"/><link name="side"/>
      <joint name="rail" type="prismatic"><parent link="world"/><child link="carriage"/>
        <origin xyz="0 0 1" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="spin" type="continuous"><parent link="carriage"/><child link="turntable"/>
        <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
      <joint name="tilt" type="revolute"><parent link="turntable"/><child link="head"/>
        <origin xyz="0.5 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
      <joint name="tool_fixed" type="fixed"><parent link="head"/><child link="tool"/>
        <origin xyz="0.2 0 0" rpy="0 0 0"/></joint>
      <joint name="side_fixed" type="fixed"><parent link="carriage"/><child link="side"/>
        <origin xyz="0 1 0" rpy="0 0 0"/></joint>
    </robot>"#;

    fn gantry() -> Chain {
        Chain::from_urdf_str(GANTRY, "world", "tool").unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn prismatic_continuous_revolute_and_fixed_joints() {
        let c = gantry();
        assert_eq!(c.dof(), 3);
        let kinds: Vec<JointKind> = c.joints().iter().map(|j| j.kind).collect();
        assert_eq!(
            kinds,
            [
                JointKind::Prismatic,
                JointKind::Continuous,
                JointKind::Revolute
            ]
        );
        assert!(c.joints()[1].lower.is_infinite() && c.joints()[1].upper.is_infinite());
        // The side branch is not part of the chain.
        assert!(c.link_index("side").is_none());
        assert_eq!(c.links().len(), 5);
        let q = JointVec::from_slice(&[0.3, std::f64::consts::FRAC_PI_2, 0.0])
            .unwrap_or(JointVec::zeros(3));
        let tip = c.fk(&q).translation.vector;
        assert!((tip - Vec3::new(0.3, 0.7, 1.0)).norm() < 1e-12, "{tip}");
        // Tilt down 90°: the tool hangs below the tilt axis.
        let q = JointVec::from_slice(&[0.0, 0.0, std::f64::consts::FRAC_PI_2])
            .unwrap_or(JointVec::zeros(3));
        let tip = c.fk(&q).translation.vector;
        assert!((tip - Vec3::new(0.5, 0.0, 0.8)).norm() < 1e-12, "{tip}");
        // Prismatic Jacobian column is the axis, no rotation.
        let (_, j) = c.jacobian(&q);
        assert!((j.cols[0] - Vec6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0)).norm() < 1e-12);
        // Reach bound counts the prismatic travel.
        assert!((c.reach_bound_m() - (0.5 + 0.2 + 1.0)).abs() < 1e-12);
    }

    #[test]
    fn ik_on_a_chain_with_a_prismatic_joint() {
        let c = gantry();
        let dynamics = JointDynamics {
            max_velocity: 1.0,
            max_acceleration: 1.0,
            max_jerk: 1.0,
        };
        let limits: Vec<JointLimits> = c
            .joints()
            .iter()
            .map(|j| JointLimits {
                lower: j.lower,
                upper: j.upper,
                dynamics,
            })
            .collect();
        let ik = IkSolver {
            chain: &c,
            limits: &limits,
        };
        let q_true = JointVec::from_slice(&[0.4, 2.5, -0.6]).unwrap_or(JointVec::zeros(3));
        let target = c.fk(&q_true);
        let seed = JointVec::from_slice(&[0.3, 2.4, -0.5]).unwrap_or(JointVec::zeros(3));
        let sol = ik
            .solve(&target, &seed, &IkParams::default())
            .unwrap_or_else(|e| panic!("{e}"));
        assert!((c.fk(&sol.q).translation.vector - target.translation.vector).norm() < 1e-3);
        // Beyond the rail: no solution within the limits.
        let far = Iso3::translation(1.9, 0.0, 1.0);
        assert!(ik.solve(&far, &seed, &IkParams::default()).is_err());
    }

    #[test]
    fn chain_errors() {
        assert!(matches!(
            Chain::from_urdf_str("<robot", "a", "b"),
            Err(ModelError::Urdf { .. })
        ));
        assert!(matches!(
            Chain::from_urdf_str(GANTRY, "world", "nope"),
            Err(ModelError::UnknownLink {
                role: "tip_link",
                ..
            })
        ));
        assert!(matches!(
            Chain::from_urdf_str(GANTRY, "tool", "world"),
            Err(ModelError::NoPath { .. })
        ));
        assert!(matches!(
            Chain::from_urdf_str(GANTRY, "head", "tool"),
            Err(ModelError::NoJoints { .. })
        ));
        assert!(matches!(
            Chain::from_urdf_str(GANTRY, "carriage", "side"),
            Err(ModelError::NoJoints { .. })
        ));
    }
}
