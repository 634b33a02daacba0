//! Collision shapes of the arm links, from URDF `<collision>` elements or,
//! for links without usable ones, capsules from config; usable with parry3d.

use parry3d::shape::SharedShape;

use crate::chain::{Chain, ModelError};
use crate::math::{Iso3, MAX_DOF, Vec3, iso_from_xyz_rpy, to_parry_pose};
use nalgebra as na;

/// A primitive collision shape in its link frame.
#[derive(Clone, Debug, PartialEq)]
pub enum CollisionShape {
    /// A box with these half extents.
    Box {
        /// Half extents, metres.
        half_extents: Vec3,
    },
    /// A sphere.
    Sphere {
        /// Radius, metres.
        radius: f64,
    },
    /// A cylinder along the local z axis (URDF convention).
    Cylinder {
        /// Radius, metres.
        radius: f64,
        /// Half length, metres.
        half_length: f64,
    },
    /// A capsule between two points.
    Capsule {
        /// First end, metres.
        a: Vec3,
        /// Second end, metres.
        b: Vec3,
        /// Radius, metres.
        radius: f64,
    },
    /// The convex hull of a collision mesh.
    ConvexHull {
        /// The hull's vertices, metres (the URDF's scale applied).
        points: Vec<Vec3>,
        /// The mesh file, as the URDF names it.
        file: String,
    },
}

fn parry_points(points: &[Vec3]) -> Vec<parry3d::math::Vector> {
    points.iter().map(crate::math::to_parry_vec).collect()
}

impl CollisionShape {
    /// The parry shape, and the extra local transform parry's axis
    /// conventions need (parry's cylinder is along y, URDF's along z).
    pub fn to_parry(&self) -> (SharedShape, Iso3) {
        self.to_parry_inflated(0.0)
    }

    /// Like [`CollisionShape::to_parry`], grown by `margin_m` in every
    /// direction (rounded edges), so that an intersection test against it is
    /// a clearance test against the shape.
    pub fn to_parry_inflated(&self, margin_m: f64) -> (SharedShape, Iso3) {
        let m = margin_m.max(0.0) as f32;
        if m > 0.0 {
            match self {
                Self::Box { half_extents: h } => {
                    return (
                        SharedShape::round_cuboid(h.x as f32, h.y as f32, h.z as f32, m),
                        Iso3::identity(),
                    );
                }
                Self::Sphere { radius } => {
                    return (SharedShape::ball(*radius as f32 + m), Iso3::identity());
                }
                Self::Cylinder {
                    radius,
                    half_length,
                } => {
                    let (_, fix) = Self::Cylinder {
                        radius: *radius,
                        half_length: *half_length,
                    }
                    .to_parry_inflated(0.0);
                    return (
                        SharedShape::round_cylinder(*half_length as f32, *radius as f32, m),
                        fix,
                    );
                }
                Self::Capsule { a, b, radius } => {
                    return (
                        SharedShape::capsule(
                            crate::math::to_parry_vec(a),
                            crate::math::to_parry_vec(b),
                            *radius as f32 + m,
                        ),
                        Iso3::identity(),
                    );
                }
                Self::ConvexHull { points, .. } => {
                    // Checked solid when built (ArmCollision::new).
                    let pts = parry_points(points);
                    let s = SharedShape::round_convex_hull(&pts, m)
                        .unwrap_or_else(|| SharedShape::ball(m));
                    return (s, Iso3::identity());
                }
            }
        }
        match self {
            Self::Box { half_extents: h } => (
                SharedShape::cuboid(h.x as f32, h.y as f32, h.z as f32),
                Iso3::identity(),
            ),
            Self::Sphere { radius } => (SharedShape::ball(*radius as f32), Iso3::identity()),
            Self::Cylinder {
                radius,
                half_length,
            } => (
                SharedShape::cylinder(*half_length as f32, *radius as f32),
                // parry y → URDF z: rotate +90° about x.
                Iso3::from_parts(
                    na::Translation3::identity(),
                    na::UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
                ),
            ),
            Self::Capsule { a, b, radius } => (
                SharedShape::capsule(
                    crate::math::to_parry_vec(a),
                    crate::math::to_parry_vec(b),
                    *radius as f32,
                ),
                Iso3::identity(),
            ),
            Self::ConvexHull { points, .. } => (
                SharedShape::convex_hull(&parry_points(points))
                    .unwrap_or_else(|| SharedShape::ball(1e-6)),
                Iso3::identity(),
            ),
        }
    }
}

/// One collision shape attached to a chain link.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkCollision {
    /// Index into [`Chain::links`].
    pub link: usize,
    /// Pose of the shape in the link frame.
    pub local: Iso3,
    /// The shape.
    pub shape: CollisionShape,
}

/// A capsule for a link, from config.
#[derive(Clone, Debug, PartialEq)]
pub struct CapsuleSpec {
    /// Link name.
    pub link: String,
    /// First end in the link frame, metres.
    pub a: [f64; 3],
    /// Second end in the link frame, metres.
    pub b: [f64; 3],
    /// Radius, metres.
    pub radius_m: f64,
}

/// The convex hull of the mesh `file` (its vertices in `meshes`) scaled by
/// `scale`, for link `link`.
fn hull(
    link: &str,
    file: &str,
    scale: Option<[f64; 3]>,
    meshes: &[(String, Vec<[f64; 3]>)],
) -> Result<CollisionShape, ModelError> {
    let Some((_, vertices)) = meshes.iter().find(|(f, _)| f == file) else {
        return Err(ModelError::MeshCollisionNeedsCapsule {
            link: link.to_string(),
            file: file.to_string(),
        });
    };
    let s = scale.unwrap_or([1.0; 3]);
    if !s.iter().all(|v| v.is_finite() && *v != 0.0) {
        return Err(ModelError::BadShape {
            link: link.to_string(),
            field: "mesh scale",
            value: s
                .iter()
                .copied()
                .find(|v| !(v.is_finite() && *v != 0.0))
                .unwrap_or(0.0),
        });
    }
    let pts: Vec<parry3d::math::Vector> = vertices
        .iter()
        .filter(|v| v.iter().all(|c| c.is_finite()))
        .map(|v| {
            parry3d::math::Vector::new(
                (v[0] * s[0]) as f32,
                (v[1] * s[1]) as f32,
                (v[2] * s[2]) as f32,
            )
        })
        .collect();
    let degenerate = || ModelError::DegenerateMesh {
        link: link.to_string(),
        file: file.to_string(),
        vertices: vertices.len(),
    };
    if pts.len() < 4 {
        return Err(degenerate());
    }
    let (hull, tris) = parry3d::transformation::convex_hull(&pts);
    let points: Vec<Vec3> = hull
        .iter()
        .map(|p| Vec3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z)))
        .collect();
    // Its volume, from its triangles (a flat mesh has none: under a cubic
    // millimetre is no solid).
    let volume: f64 = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| points[i as usize]);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum();
    if points.len() < 4
        || volume.abs() < 1e-9
        || SharedShape::convex_hull(&parry_points(&points)).is_none()
    {
        return Err(degenerate());
    }
    Ok(CollisionShape::ConvexHull {
        points,
        file: file.to_string(),
    })
}

/// Vertices of collision meshes, by the file name the URDF gives, in the
/// mesh's own units.
pub type MeshVertices = Vec<(String, Vec<[f64; 3]>)>;

/// The collision geometry of every link that a joint of the chain moves.
#[derive(Clone)]
pub struct ArmCollision {
    shapes: Vec<LinkCollision>,
    parry: Vec<(SharedShape, Iso3)>,
}

impl std::fmt::Debug for ArmCollision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmCollision")
            .field("shapes", &self.shapes)
            .finish()
    }
}

fn positive(link: &str, field: &'static str, v: f64) -> Result<f64, ModelError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(ModelError::BadShape {
            link: link.to_string(),
            field,
            value: v,
        })
    }
}

impl ArmCollision {
    /// Shapes of the moving links of `chain`: the link's URDF `<collision>`
    /// primitives, replaced by the config capsules where config gives any for
    /// that link (so a user can override coarse or mesh geometry).
    ///
    /// A `<mesh>` becomes the convex hull of its vertices (`meshes`, by the
    /// file name the URDF gives, scaled as the URDF says).
    pub fn new(
        robot: &urdf_rs::Robot,
        chain: &Chain,
        capsules: &[CapsuleSpec],
        meshes: &[(String, Vec<[f64; 3]>)],
    ) -> Result<Self, ModelError> {
        let moving: Vec<usize> = chain
            .links()
            .iter()
            .enumerate()
            .filter(|(_, l)| l.after_joint.is_some())
            .map(|(i, _)| i)
            .collect();
        for c in capsules {
            let ok = moving.iter().any(|&i| chain.links()[i].name == c.link);
            if !ok {
                return Err(ModelError::NotInChain {
                    what: "collision capsule link",
                    name: c.link.clone(),
                    available: moving
                        .iter()
                        .map(|&i| chain.links()[i].name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
        }
        let mut shapes = Vec::new();
        for &li in &moving {
            let name = &chain.links()[li].name;
            let from_config: Vec<&CapsuleSpec> =
                capsules.iter().filter(|c| &c.link == name).collect();
            if !from_config.is_empty() {
                for c in from_config {
                    if !(c.radius_m.is_finite() && c.radius_m > 0.0 && c.radius_m <= 2.0) {
                        return Err(ModelError::BadCapsule {
                            link: name.clone(),
                            field: "radius_m",
                            value: c.radius_m,
                            allowed: "allowed (0, 2] m",
                        });
                    }
                    let radius = c.radius_m;
                    for v in c.a.iter().chain(c.b.iter()) {
                        if !v.is_finite() {
                            return Err(ModelError::BadCapsule {
                                link: name.clone(),
                                field: "a/b",
                                value: *v,
                                allowed: "finite coordinates in metres",
                            });
                        }
                    }
                    shapes.push(LinkCollision {
                        link: li,
                        local: Iso3::identity(),
                        shape: CollisionShape::Capsule {
                            a: Vec3::from(c.a),
                            b: Vec3::from(c.b),
                            radius,
                        },
                    });
                }
                continue;
            }
            let Some(link) = robot.links.iter().find(|l| &l.name == name) else {
                continue;
            };
            for col in &link.collision {
                let local = iso_from_xyz_rpy(col.origin.xyz.0, col.origin.rpy.0);
                use urdf_rs::Geometry as G;
                let shape = match &col.geometry {
                    G::Box { size } => {
                        for (k, v) in size.0.iter().enumerate() {
                            positive(name, ["box size x", "box size y", "box size z"][k], *v)?;
                        }
                        CollisionShape::Box {
                            half_extents: Vec3::from(size.0) * 0.5,
                        }
                    }
                    G::Sphere { radius } => CollisionShape::Sphere {
                        radius: positive(name, "sphere radius", *radius)?,
                    },
                    G::Cylinder { radius, length } => CollisionShape::Cylinder {
                        radius: positive(name, "cylinder radius", *radius)?,
                        half_length: 0.5 * positive(name, "cylinder length", *length)?,
                    },
                    G::Capsule { radius, length } => {
                        let h = 0.5 * positive(name, "capsule length", *length)?;
                        CollisionShape::Capsule {
                            a: Vec3::new(0.0, 0.0, -h),
                            b: Vec3::new(0.0, 0.0, h),
                            radius: positive(name, "capsule radius", *radius)?,
                        }
                    }
                    G::Mesh { filename, scale } => {
                        hull(name, filename, scale.map(|s| s.0), meshes)?
                    }
                };
                shapes.push(LinkCollision {
                    link: li,
                    local,
                    shape,
                });
            }
        }
        let parry = shapes
            .iter()
            .map(|s| {
                let (shape, fix) = s.shape.to_parry();
                (shape, s.local * fix)
            })
            .collect();
        Ok(Self { shapes, parry })
    }

    /// The same shapes grown by `margin_m` (for clearance tests).
    pub fn inflated(&self, margin_m: f64) -> Self {
        let parry = self
            .shapes
            .iter()
            .map(|s| {
                let (shape, fix) = s.shape.to_parry_inflated(margin_m);
                (shape, s.local * fix)
            })
            .collect();
        Self {
            shapes: self.shapes.clone(),
            parry,
        }
    }

    /// The shapes, in chain order.
    pub fn shapes(&self) -> &[LinkCollision] {
        &self.shapes
    }

    /// Call `f(shape index, parry shape, pose in the chain base frame)` for
    /// every shape, given joint frames from [`Chain::joint_frames`].
    pub fn for_each_posed(
        &self,
        chain: &Chain,
        frames: &[Iso3; MAX_DOF],
        mut f: impl FnMut(usize, &SharedShape, &Iso3),
    ) {
        for (i, (s, (shape, local))) in self.shapes.iter().zip(&self.parry).enumerate() {
            let pose = chain.link_pose_from_frames(s.link, frames) * local;
            f(i, shape, &pose);
        }
    }

    /// Like [`ArmCollision::for_each_posed`], with the pose already in
    /// parry's `f32` vocabulary and composed with `base_in_world`.
    pub fn for_each_in_world(
        &self,
        chain: &Chain,
        frames: &[Iso3; MAX_DOF],
        base_in_world: &Iso3,
        mut f: impl FnMut(usize, &SharedShape, &parry3d::math::Pose),
    ) {
        self.for_each_posed(chain, frames, |i, shape, pose| {
            f(i, shape, &to_parry_pose(&(base_in_world * pose)));
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::JointVec;
    use parry3d::query;

    const ARM: &str = r#"<robot name="arm">
      <link name="base"/>
      <link name="upper"><collision><origin xyz="0.25 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.05" length="0.5"/></geometry></collision></link>
      <link name="hand"><collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="hand.stl"/></geometry></collision></link>
      <joint name="j0" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
      <joint name="j1" type="fixed"><parent link="upper"/><child link="hand"/><origin xyz="0.5 0 0" rpy="0 0 0"/></joint>
    </robot>"#;

    #[test]
    fn shapes_follow_the_links_and_collide_in_parry() {
        let robot = urdf_rs::read_from_string(ARM).unwrap_or_else(|e| panic!("{e}"));
        let chain = Chain::from_urdf(&robot, "base", "hand").unwrap_or_else(|e| panic!("{e}"));
        // The hand's collision is a mesh: without a capsule it is an error.
        assert!(matches!(
            ArmCollision::new(&robot, &chain, &[], &[]),
            Err(ModelError::MeshCollisionNeedsCapsule { .. })
        ));
        let capsule = CapsuleSpec {
            link: "hand".into(),
            a: [0.0; 3],
            b: [0.1, 0.0, 0.0],
            radius_m: 0.03,
        };
        // The same mesh, loaded: its convex hull, scaled as the URDF says
        // (1 here), in the hand's frame; a flat one is refused.
        let cube: Vec<[f64; 3]> = (0..8)
            .map(|i| {
                let c = |b: usize| if i >> b & 1 == 1 { 0.04 } else { -0.04 };
                [c(0) + 0.04, c(1), c(2)]
            })
            .collect();
        let meshed = ArmCollision::new(&robot, &chain, &[], &[("hand.stl".into(), cube.clone())])
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(matches!(
            &meshed.shapes()[1].shape,
            CollisionShape::ConvexHull { points, file } if points.len() == 8 && file == "hand.stl"
        ));
        // Scaled as the URDF says; a vertex that is not finite is dropped;
        // a zero scale, three points and a 0.9 mm cube (under 1 mm³) are
        // refused; a tetrahedron is the least a hull is.
        let hull_of = |v: Vec<[f64; 3]>, scale: &str| {
            let urdf = ARM.replace(
                "<mesh filename=\"hand.stl\"/>",
                &format!("<mesh filename=\"hand.stl\" scale=\"{scale}\"/>"),
            );
            let robot = urdf_rs::read_from_string(&urdf).unwrap_or_else(|e| panic!("{e}"));
            let chain = Chain::from_urdf(&robot, "base", "hand").unwrap_or_else(|e| panic!("{e}"));
            ArmCollision::new(&robot, &chain, &[], &[("hand.stl".into(), v)])
                .map(|a| a.shapes()[1].shape.clone())
        };
        let mut cube_nan = cube.clone();
        cube_nan.push([f64::NAN, 0.0, 0.0]);
        // Each axis by its own scale (none of them 1, so a division would
        // show).
        match hull_of(cube_nan, "2 3 0.5") {
            Ok(CollisionShape::ConvexHull { points, .. }) => {
                assert_eq!(points.len(), 8);
                let max = |a: usize| points.iter().map(|p| p[a]).fold(f64::MIN, f64::max);
                assert!(
                    (max(0) - 0.16).abs() < 1e-6
                        && (max(1) - 0.12).abs() < 1e-6
                        && (max(2) - 0.02).abs() < 1e-6,
                    "{points:?}"
                );
            }
            other => panic!("{other:?}"),
        }
        // A scale that is zero or not finite is refused, naming the value.
        for (scale, want) in [("2 0 1", 0.0), ("1 inf 1", f64::INFINITY)] {
            match hull_of(cube.clone(), scale) {
                Err(ModelError::BadShape {
                    field: "mesh scale",
                    value,
                    ..
                }) => assert_eq!(value, want, "{scale}"),
                other => panic!("{scale}: {other:?}"),
            }
        }
        assert!(matches!(
            hull_of(cube[..3].to_vec(), "1 1 1"),
            Err(ModelError::DegenerateMesh { .. })
        ));
        let tiny: Vec<[f64; 3]> = cube.iter().map(|p| p.map(|c| c * 0.0009 / 0.08)).collect();
        assert!(matches!(
            hull_of(tiny, "1 1 1"),
            Err(ModelError::DegenerateMesh { .. })
        ));
        let tetra = vec![[0.0; 3], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]];
        assert!(matches!(
            hull_of(tetra, "1 1 1"),
            Ok(CollisionShape::ConvexHull { points, .. }) if points.len() == 4
        ));
        let flat = vec![[0.0; 3], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.1, 0.1, 0.0]];
        assert!(matches!(
            ArmCollision::new(&robot, &chain, &[], &[("hand.stl".into(), flat)]),
            Err(ModelError::DegenerateMesh { .. })
        ));
        let arm =
            ArmCollision::new(&robot, &chain, &[capsule], &[]).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(arm.shapes().len(), 2);

        let obstacle = parry3d::shape::Cuboid::new(parry3d::math::Vector::new(0.05, 0.05, 0.05));
        let collides_at = |q0: f64, at: [f32; 3]| {
            let q = JointVec::from_slice(&[q0]).unwrap_or(JointVec::zeros(1));
            let mut frames = [Iso3::identity(); MAX_DOF];
            chain.joint_frames(&q, &mut frames);
            let obstacle_pose = parry3d::math::Pose::from_translation(parry3d::math::Vector::new(
                at[0], at[1], at[2],
            ));
            let mut any = false;
            arm.for_each_in_world(&chain, &frames, &Iso3::identity(), |_, shape, pose| {
                any |= query::intersection_test(pose, shape.as_ref(), &obstacle_pose, &obstacle)
                    .is_ok_and(|i| i.intersecting);
            });
            any
        };
        // Along +x at q = 0: the upper arm's cylinder (along x after the
        // URDF-to-parry axis fix) and the hand capsule at 0.5 .. 0.6 m.
        assert!(collides_at(0.0, [0.25, 0.0, 0.0]));
        assert!(collides_at(0.0, [0.62, 0.0, 0.0]));
        assert!(!collides_at(0.0, [0.25, 0.2, 0.0]));
        assert!(
            !collides_at(0.0, [0.25, 0.0, 0.2]),
            "cylinder must lie along x, not z"
        );
        // The hull: the hand's 8 cm cube at 0.5 .. 0.58 m along x.
        let hull_hits = |at: [f32; 3]| {
            let q = JointVec::from_slice(&[0.0]).unwrap_or(JointVec::zeros(1));
            let mut frames = [Iso3::identity(); MAX_DOF];
            chain.joint_frames(&q, &mut frames);
            let p = parry3d::math::Pose::from_translation(parry3d::math::Vector::new(
                at[0], at[1], at[2],
            ));
            let small = parry3d::shape::Ball::new(0.005);
            let mut any = false;
            meshed.for_each_in_world(&chain, &frames, &Iso3::identity(), |i, shape, pose| {
                any |= i == 1
                    && query::intersection_test(pose, shape.as_ref(), &p, &small)
                        .is_ok_and(|r| r.intersecting);
            });
            any
        };
        assert!(hull_hits([0.55, 0.03, 0.03]));
        assert!(!hull_hits([0.55, 0.06, 0.0]));
        assert!(!hull_hits([0.62, 0.0, 0.0]));
        // Turned 90°, the arm lies along +y.
        assert!(collides_at(std::f64::consts::FRAC_PI_2, [0.0, 0.3, 0.0]));
        assert!(!collides_at(std::f64::consts::FRAC_PI_2, [0.3, 0.0, 0.0]));
    }
}
