//! Procedural refinery assets, generated in code as sets of closed meshes.
//!
//! Every asset is built in its own frame: origin on the floor at the centre
//! of its footprint, z up, x along its long side. Sizes are those of real
//! small process equipment, scaled to what a Spot-class robot inspects.

use std::f32::consts::{FRAC_PI_2, TAU};

use crate::math::{Quat, Vec3};
use crate::mesh::Part;

/// The procedural asset kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum ProceduralKind {
    /// Vertical storage tank with a conical roof and a side nozzle.
    VerticalTank,
    /// Horizontal pressure vessel with hemispherical heads, on two saddles.
    HorizontalVessel,
    /// Pipe header on risers, with valves, handwheels and flanges.
    PipeManifold,
    /// Pump and motor on a skid, with coupling guard and piping.
    PumpSkid,
    /// Shell-and-tube heat exchanger with channel head, nozzles and saddles.
    HeatExchanger,
    /// Instrument panel (gauge rack) on legs under a canopy.
    InstrumentPanel,
    /// Unit box: x, y in [−0.5, 0.5], z in [0, 1]; give it size with `scale`.
    Box,
    /// Unit cylinder: radius 0.5, z in [0, 1]; give it size with `scale`.
    Cylinder,
}

impl ProceduralKind {
    /// Every kind with its scene-file name.
    pub const ALL: [(&'static str, Self); 8] = [
        ("vertical_tank", Self::VerticalTank),
        ("horizontal_vessel", Self::HorizontalVessel),
        ("pipe_manifold", Self::PipeManifold),
        ("pump_skid", Self::PumpSkid),
        ("heat_exchanger", Self::HeatExchanger),
        ("instrument_panel", Self::InstrumentPanel),
        ("box", Self::Box),
        ("cylinder", Self::Cylinder),
    ];

    /// Look a kind up by its scene-file name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().find(|(n, _)| *n == name).map(|(_, k)| *k)
    }

    /// The scene-file name.
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(_, k)| *k == self)
            .map(|(n, _)| *n)
            .unwrap_or("?")
    }

    /// The closed parts of this asset in its own frame.
    pub fn parts(self) -> Vec<Part> {
        match self {
            Self::VerticalTank => vertical_tank(),
            Self::HorizontalVessel => horizontal_vessel(),
            Self::PipeManifold => pipe_manifold(),
            Self::PumpSkid => pump_skid(),
            Self::HeatExchanger => heat_exchanger(),
            Self::InstrumentPanel => instrument_panel(),
            Self::Box => vec![cuboid(Vec3::new(0.0, 0.0, 0.5), Vec3::splat(0.5))],
            Self::Cylinder => vec![cylinder(Vec3::ZERO, Vec3::Z, 0.5, 32)],
        }
    }
}

/// Revolve a profile of `(radius, height)` points about the z axis. The first
/// and last points must have radius 0 (the poles), so the result is closed.
pub fn lathe(profile: &[(f32, f32)], segments: u32) -> Part {
    let mut vertices = Vec::new();
    let mut rings: Vec<Vec<u32>> = Vec::new();
    for &(r, z) in profile {
        if r <= 0.0 {
            vertices.push(Vec3::new(0.0, 0.0, z));
            rings.push(vec![vertices.len() as u32 - 1; segments as usize]);
        } else {
            let mut ring = Vec::with_capacity(segments as usize);
            for j in 0..segments {
                let a = TAU * j as f32 / segments as f32;
                vertices.push(Vec3::new(r * a.cos(), r * a.sin(), z));
                ring.push(vertices.len() as u32 - 1);
            }
            rings.push(ring);
        }
    }
    let mut triangles = Vec::new();
    for w in rings.windows(2) {
        let (lo, hi) = (&w[0], &w[1]);
        for j in 0..segments as usize {
            let k = (j + 1) % segments as usize;
            for t in [[lo[j], lo[k], hi[k]], [lo[j], hi[k], hi[j]]] {
                if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                    triangles.push(t);
                }
            }
        }
    }
    Part {
        vertices,
        triangles,
    }
}

/// Move a part built along +z from the origin so that it starts at `a` and
/// points along `dir`.
fn along(part: Part, a: Vec3, dir: Vec3) -> Part {
    let q = Quat::from_rotation_arc(Vec3::Z, dir.normalize());
    Part {
        vertices: part.vertices.iter().map(|&v| a + q * v).collect(),
        triangles: part.triangles,
    }
}

/// Closed cylinder from `a` to `b`.
pub fn cylinder(a: Vec3, b: Vec3, radius: f32, segments: u32) -> Part {
    let h = (b - a).length();
    along(
        lathe(
            &[(0.0, 0.0), (radius, 0.0), (radius, h), (0.0, h)],
            segments,
        ),
        a,
        b - a,
    )
}

/// Closed truncated cone from `a` (radius `ra`) to `b` (radius `rb`).
pub fn frustum(a: Vec3, b: Vec3, ra: f32, rb: f32, segments: u32) -> Part {
    let h = (b - a).length();
    along(
        lathe(&[(0.0, 0.0), (ra, 0.0), (rb, h), (0.0, h)], segments),
        a,
        b - a,
    )
}

/// Closed cylinder of radius `r` from `a` to `b` with hemispherical ends
/// beyond both (a pressure vessel shell with its heads).
pub fn pill(a: Vec3, b: Vec3, r: f32, segments: u32) -> Part {
    let h = (b - a).length();
    let n = 8;
    let mut profile = vec![(0.0, -r)];
    for i in 1..n {
        let phi = -FRAC_PI_2 + FRAC_PI_2 * i as f32 / n as f32;
        profile.push((r * phi.cos(), r * phi.sin()));
    }
    profile.push((r, 0.0));
    profile.push((r, h));
    for i in 1..n {
        let phi = FRAC_PI_2 * i as f32 / n as f32;
        profile.push((r * phi.cos(), h + r * phi.sin()));
    }
    profile.push((0.0, h + r));
    along(lathe(&profile, segments), a, b - a)
}

/// Axis-aligned closed box.
pub fn cuboid(center: Vec3, half: Vec3) -> Part {
    let c = |sx: f32, sy: f32, sz: f32| center + half * Vec3::new(sx, sy, sz);
    let vertices = vec![
        c(-1., -1., -1.),
        c(1., -1., -1.),
        c(1., 1., -1.),
        c(-1., 1., -1.),
        c(-1., -1., 1.),
        c(1., -1., 1.),
        c(1., 1., 1.),
        c(-1., 1., 1.),
    ];
    let triangles = vec![
        [0, 3, 2],
        [0, 2, 1],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 0, 4],
        [3, 4, 7],
    ];
    Part {
        vertices,
        triangles,
    }
}

/// A flange: a short fat disc centred at `at`, normal `dir`.
fn flange(at: Vec3, dir: Vec3, radius: f32, thickness: f32) -> Part {
    let d = dir.normalize() * (0.5 * thickness);
    cylinder(at - d, at + d, radius, 24)
}

fn vertical_tank() -> Vec<Part> {
    // Shell r 0.6 m, 1.8 m high, conical roof to 2.1 m.
    let shell = lathe(
        &[(0.0, 0.0), (0.6, 0.0), (0.6, 1.8), (0.12, 2.1), (0.0, 2.1)],
        32,
    );
    let nozzle_a = Vec3::new(0.5, 0.0, 1.2);
    let nozzle_b = Vec3::new(0.85, 0.0, 1.2);
    vec![
        shell,
        cylinder(nozzle_a, nozzle_b, 0.08, 16),
        flange(nozzle_b, Vec3::X, 0.14, 0.04),
        // Manway on the other side, low.
        cylinder(
            Vec3::new(-0.5, 0.0, 0.5),
            Vec3::new(-0.72, 0.0, 0.5),
            0.2,
            24,
        ),
    ]
}

fn horizontal_vessel() -> Vec<Part> {
    // Shell r 0.45 m, 1.6 m straight length, centre 1.0 m up; heads beyond.
    let axis_z = 1.0;
    let mut parts = vec![pill(
        Vec3::new(-0.8, 0.0, axis_z),
        Vec3::new(0.8, 0.0, axis_z),
        0.45,
        32,
    )];
    for x in [-0.55, 0.55] {
        parts.push(cuboid(Vec3::new(x, 0.0, 0.36), Vec3::new(0.12, 0.38, 0.36)));
    }
    let top = Vec3::new(0.3, 0.0, axis_z + 0.35);
    let end = Vec3::new(0.3, 0.0, axis_z + 0.7);
    parts.push(cylinder(top, end, 0.1, 16));
    parts.push(flange(end, Vec3::Z, 0.17, 0.04));
    parts
}

fn pipe_manifold() -> Vec<Part> {
    let header_z = 1.0;
    let mut parts = vec![cylinder(
        Vec3::new(-1.1, 0.0, header_z),
        Vec3::new(1.1, 0.0, header_z),
        0.1,
        20,
    )];
    for x in [-1.1, 1.1] {
        parts.push(flange(Vec3::new(x, 0.0, header_z), Vec3::X, 0.17, 0.05));
    }
    for x in [-0.75, -0.25, 0.25, 0.75] {
        parts.push(cylinder(
            Vec3::new(x, 0.0, 0.0),
            Vec3::new(x, 0.0, header_z),
            0.07,
            16,
        ));
        parts.push(flange(Vec3::new(x, 0.0, 0.33), Vec3::Z, 0.12, 0.03));
        parts.push(flange(Vec3::new(x, 0.0, 0.67), Vec3::Z, 0.12, 0.03));
        // Valve body, stem and handwheel facing +y.
        parts.push(cuboid(Vec3::new(x, 0.0, 0.5), Vec3::splat(0.08)));
        parts.push(cylinder(
            Vec3::new(x, 0.07, 0.5),
            Vec3::new(x, 0.2, 0.5),
            0.015,
            8,
        ));
        parts.push(flange(Vec3::new(x, 0.2, 0.5), Vec3::Y, 0.12, 0.025));
    }
    for x in [-0.98, 0.98] {
        parts.push(cuboid(Vec3::new(x, 0.0, 0.45), Vec3::new(0.05, 0.15, 0.45)));
    }
    parts
}

fn pump_skid() -> Vec<Part> {
    let shaft_z = 0.45;
    vec![
        // Skid.
        cuboid(Vec3::new(0.0, 0.0, 0.075), Vec3::new(0.8, 0.35, 0.075)),
        // Motor, its feet and fan cowl.
        cylinder(
            Vec3::new(-0.7, 0.0, shaft_z),
            Vec3::new(-0.08, 0.0, shaft_z),
            0.22,
            24,
        ),
        cuboid(Vec3::new(-0.39, 0.0, 0.2), Vec3::new(0.25, 0.18, 0.06)),
        frustum(
            Vec3::new(-0.7, 0.0, shaft_z),
            Vec3::new(-0.78, 0.0, shaft_z),
            0.2,
            0.12,
            24,
        ),
        // Coupling guard.
        cuboid(Vec3::new(0.04, 0.0, shaft_z), Vec3::new(0.12, 0.1, 0.1)),
        // Pump volute and its foot.
        cylinder(
            Vec3::new(0.16, 0.0, shaft_z),
            Vec3::new(0.44, 0.0, shaft_z),
            0.27,
            24,
        ),
        cuboid(Vec3::new(0.3, 0.0, 0.2), Vec3::new(0.12, 0.15, 0.06)),
        // Suction along +x, discharge up.
        cylinder(
            Vec3::new(0.44, 0.0, shaft_z),
            Vec3::new(0.78, 0.0, shaft_z),
            0.1,
            16,
        ),
        flange(Vec3::new(0.76, 0.0, shaft_z), Vec3::X, 0.16, 0.04),
        cylinder(
            Vec3::new(0.3, 0.0, shaft_z + 0.2),
            Vec3::new(0.3, 0.0, 1.1),
            0.08,
            16,
        ),
        flange(Vec3::new(0.3, 0.0, 1.08), Vec3::Z, 0.14, 0.04),
    ]
}

fn heat_exchanger() -> Vec<Part> {
    let axis_z = 0.8;
    let mut parts = vec![
        cylinder(
            Vec3::new(-1.0, 0.0, axis_z),
            Vec3::new(1.0, 0.0, axis_z),
            0.32,
            32,
        ),
        // Channel head with a dished bonnet.
        cylinder(
            Vec3::new(1.0, 0.0, axis_z),
            Vec3::new(1.25, 0.0, axis_z),
            0.36,
            32,
        ),
        frustum(
            Vec3::new(1.25, 0.0, axis_z),
            Vec3::new(1.37, 0.0, axis_z),
            0.36,
            0.2,
            32,
        ),
        flange(Vec3::new(1.0, 0.0, axis_z), Vec3::X, 0.41, 0.05),
        flange(Vec3::new(-1.0, 0.0, axis_z), Vec3::X, 0.39, 0.06),
    ];
    for x in [-0.6, 0.6] {
        parts.push(cylinder(
            Vec3::new(x, 0.0, axis_z + 0.2),
            Vec3::new(x, 0.0, axis_z + 0.55),
            0.09,
            16,
        ));
        parts.push(flange(
            Vec3::new(x, 0.0, axis_z + 0.53),
            Vec3::Z,
            0.15,
            0.04,
        ));
        parts.push(cuboid(Vec3::new(x, 0.0, 0.28), Vec3::new(0.1, 0.3, 0.28)));
    }
    // Channel nozzles, side.
    for (y, d) in [(0.3, Vec3::Y), (-0.3, -Vec3::Y)] {
        let a = Vec3::new(1.12, y * 0.5, axis_z);
        let b = Vec3::new(1.12, y + d.y * 0.25, axis_z);
        parts.push(cylinder(a, b, 0.08, 16));
        parts.push(flange(b, d, 0.13, 0.035));
    }
    parts
}

fn instrument_panel() -> Vec<Part> {
    let mut parts = vec![
        // Cabinet 1.2 wide, 0.3 deep, 0.3 .. 1.7 m.
        cuboid(Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.6, 0.15, 0.7)),
        // Legs.
        cuboid(Vec3::new(-0.5, 0.0, 0.15), Vec3::new(0.05, 0.1, 0.15)),
        cuboid(Vec3::new(0.5, 0.0, 0.15), Vec3::new(0.05, 0.1, 0.15)),
        // Canopy.
        cuboid(Vec3::new(0.0, -0.05, 1.8), Vec3::new(0.7, 0.28, 0.025)),
        // Canopy posts.
        cuboid(Vec3::new(-0.62, 0.1, 1.74), Vec3::new(0.02, 0.02, 0.05)),
        cuboid(Vec3::new(0.62, 0.1, 1.74), Vec3::new(0.02, 0.02, 0.05)),
    ];
    // Two rows of three gauges on the front (−y) face, and a transmitter below.
    for z in [1.45, 1.05] {
        for col in 0..3 {
            let x = -0.36 + 0.36 * col as f32;
            parts.push(cylinder(
                Vec3::new(x, -0.14, z),
                Vec3::new(x, -0.22, z),
                0.1,
                24,
            ));
        }
    }
    parts.push(cuboid(
        Vec3::new(0.0, -0.22, 0.6),
        Vec3::new(0.12, 0.07, 0.1),
    ));
    parts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_part_of_every_asset_is_closed_and_outward() {
        for (name, kind) in ProceduralKind::ALL {
            let parts = kind.parts();
            assert!(!parts.is_empty(), "{name}");
            for (i, p) in parts.iter().enumerate() {
                assert!(p.is_closed(), "{name} part {i} is not closed");
                assert!(
                    p.signed_volume() > 0.0,
                    "{name} part {i} is wound inward (volume {})",
                    p.signed_volume()
                );
                assert!(
                    p.aabb().min.z >= -1e-5,
                    "{name} part {i} is below the floor"
                );
            }
        }
    }

    #[test]
    fn cylinder_volume_is_close_to_analytic() {
        let c = cylinder(Vec3::ZERO, Vec3::new(0.0, 0.0, 2.0), 0.5, 64);
        let exact = std::f32::consts::PI * 0.25 * 2.0;
        assert!((c.signed_volume() - exact).abs() / exact < 0.01);
    }

    #[test]
    fn names_round_trip() {
        for (name, kind) in ProceduralKind::ALL {
            assert_eq!(ProceduralKind::from_name(name), Some(kind));
            assert_eq!(kind.name(), name);
        }
        assert_eq!(ProceduralKind::from_name("teapot"), None);
    }
}
