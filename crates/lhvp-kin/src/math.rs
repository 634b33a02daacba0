//! The math vocabulary of lhvp at crate boundaries, and the one place where
//! it is converted to and from parry's glam-based `f32` types.
//!
//! Kinematics speaks `f64` nalgebra. Ray casting and collision (parry3d ≥ 0.26)
//! speak glam `f32`; [`to_parry_pose`] and friends are the only bridges.

use nalgebra as na;

/// 3-vector in metres (or a unit axis).
pub type Vec3 = na::Vector3<f64>;
/// A rigid transform (rotation + translation), `f64`.
pub type Iso3 = na::Isometry3<f64>;
/// A unit quaternion, `f64`.
pub type UnitQuat = na::UnitQuaternion<f64>;
/// A spatial 6-vector: linear part first, then angular.
pub type Vec6 = na::Vector6<f64>;

/// The most joints a chain may have. Messages and hot-path buffers are sized
/// by it.
pub const MAX_DOF: usize = 8;

/// Joint positions (or velocities, …) of a chain: fixed capacity, no heap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointVec {
    len: usize,
    values: [f64; MAX_DOF],
}

impl JointVec {
    /// All zero, `len` joints. `len` is clamped to [`MAX_DOF`].
    pub fn zeros(len: usize) -> Self {
        Self {
            len: len.min(MAX_DOF),
            values: [0.0; MAX_DOF],
        }
    }

    /// From a slice; `None` if it is longer than [`MAX_DOF`].
    pub fn from_slice(values: &[f64]) -> Option<Self> {
        if values.len() > MAX_DOF {
            return None;
        }
        let mut v = Self::zeros(values.len());
        v.values[..values.len()].copy_from_slice(values);
        Some(v)
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when there are no joints.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The values as a slice of `len()` elements.
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len]
    }

    /// The values as a mutable slice of `len()` elements.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.values[..self.len]
    }

    /// True when every value is finite.
    pub fn is_finite(&self) -> bool {
        self.as_slice().iter().all(|v| v.is_finite())
    }

    /// Largest absolute per-joint difference to `other` (same length assumed).
    pub fn max_abs_diff(&self, other: &Self) -> f64 {
        self.as_slice()
            .iter()
            .zip(other.as_slice())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    }
}

impl std::ops::Index<usize> for JointVec {
    type Output = f64;
    fn index(&self, i: usize) -> &f64 {
        &self.as_slice()[i]
    }
}

impl std::ops::IndexMut<usize> for JointVec {
    fn index_mut(&mut self, i: usize) -> &mut f64 {
        &mut self.as_mut_slice()[i]
    }
}

/// URDF `<origin xyz rpy>`: R = Rz(yaw)·Ry(pitch)·Rx(roll), then translate.
pub fn iso_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Iso3 {
    Iso3::from_parts(
        na::Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuat::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// Rotation error between two orientations, radians (angle of `a⁻¹·b`).
pub fn angle_between(a: &UnitQuat, b: &UnitQuat) -> f64 {
    a.angle_to(b)
}

/// nalgebra `f64` isometry → parry `f32` pose.
pub fn to_parry_pose(iso: &Iso3) -> parry3d::math::Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    parry3d::math::Pose::from_parts(
        to_parry_vec(&t),
        parry3d::math::Rot3::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

/// nalgebra `f64` vector → parry/glam `f32` vector.
pub fn to_parry_vec(v: &Vec3) -> parry3d::math::Vector {
    parry3d::math::Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

/// parry/glam `f32` vector → nalgebra `f64` vector.
pub fn from_parry_vec(v: parry3d::math::Vector) -> Vec3 {
    Vec3::new(v.x as f64, v.y as f64, v.z as f64)
}

/// parry `f32` pose → nalgebra `f64` isometry.
pub fn from_parry_pose(p: &parry3d::math::Pose) -> Iso3 {
    let r = p.rotation;
    Iso3::from_parts(
        na::Translation3::from(from_parry_vec(p.translation)),
        UnitQuat::from_quaternion(na::Quaternion::new(
            r.w as f64, r.x as f64, r.y as f64, r.z as f64,
        )),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_matches_urdf_convention() {
        // yaw 90°: x axis maps to y.
        let iso = iso_from_xyz_rpy([0.0; 3], [0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let x = iso * na::Point3::new(1.0, 0.0, 0.0);
        assert!((x.coords - Vec3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
        // roll 90° then yaw 90°: z maps to -y by roll, then to x by yaw.
        let iso = iso_from_xyz_rpy(
            [0.0; 3],
            [
                std::f64::consts::FRAC_PI_2,
                0.0,
                std::f64::consts::FRAC_PI_2,
            ],
        );
        let z = iso * na::Point3::new(0.0, 0.0, 1.0);
        assert!((z.coords - Vec3::new(1.0, 0.0, 0.0)).norm() < 1e-12, "{z}");
    }

    #[test]
    fn parry_round_trip() {
        let iso = iso_from_xyz_rpy([1.0, -2.0, 0.5], [0.3, -0.2, 1.1]);
        let back = from_parry_pose(&to_parry_pose(&iso));
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-6);
        assert!(angle_between(&back.rotation, &iso.rotation) < 1e-6);
    }

    #[test]
    fn joint_vec_rejects_too_many() {
        assert!(JointVec::from_slice(&[0.0; MAX_DOF + 1]).is_none());
        let v = JointVec::from_slice(&[1.0, 2.0]).unwrap_or(JointVec::zeros(0));
        assert_eq!(v.as_slice(), &[1.0, 2.0]);
    }
}
