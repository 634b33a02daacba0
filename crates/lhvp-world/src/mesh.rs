//! Triangle meshes ("parts"), and import from OBJ and STL bytes.

use crate::math::{Aabb, Pose, Vec3};

/// One closed triangle mesh. Assets are sets of parts; voxelization treats
/// each part as a solid.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Part {
    /// Vertex positions, metres.
    pub vertices: Vec<Vec3>,
    /// Triangles, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// Errors importing a mesh.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MeshError {
    /// The OBJ text could not be parsed.
    #[error("not a valid OBJ mesh: {message}")]
    Obj {
        /// What the parser said.
        message: String,
    },
    /// The STL data could not be parsed.
    #[error("not a valid STL mesh (binary or ASCII): {message}")]
    Stl {
        /// What the parser said.
        message: String,
    },
    /// The mesh has no triangle.
    #[error("the mesh has no triangles")]
    Empty,
    /// A vertex is not finite.
    #[error("vertex {index} is not finite")]
    NonFinite {
        /// Vertex index.
        index: usize,
    },
    /// A face references a vertex that does not exist.
    #[error("triangle {triangle} references vertex {vertex}, but there are only {count} vertices")]
    BadIndex {
        /// Triangle index.
        triangle: usize,
        /// The vertex index.
        vertex: u32,
        /// Number of vertices.
        count: usize,
    },
}

impl Part {
    /// Build and check a part.
    pub fn new(vertices: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Result<Self, MeshError> {
        if triangles.is_empty() {
            return Err(MeshError::Empty);
        }
        if let Some(index) = vertices.iter().position(|v| !v.is_finite()) {
            return Err(MeshError::NonFinite { index });
        }
        for (t, tri) in triangles.iter().enumerate() {
            for &v in tri {
                if v as usize >= vertices.len() {
                    return Err(MeshError::BadIndex {
                        triangle: t,
                        vertex: v,
                        count: vertices.len(),
                    });
                }
            }
        }
        Ok(Self {
            vertices,
            triangles,
        })
    }

    /// The corners of triangle `i`.
    pub fn triangle(&self, i: usize) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[i];
        [
            self.vertices[a as usize],
            self.vertices[b as usize],
            self.vertices[c as usize],
        ]
    }

    /// Bounding box.
    pub fn aabb(&self) -> Aabb {
        let mut b = Aabb::EMPTY;
        for &v in &self.vertices {
            b.grow(v);
        }
        b
    }

    /// Total surface area, m².
    pub fn area(&self) -> f32 {
        (0..self.triangles.len())
            .map(|i| {
                let [a, b, c] = self.triangle(i);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    /// This part scaled per axis, then moved by `pose`.
    pub fn transformed(&self, scale: Vec3, pose: &Pose) -> Self {
        let mut triangles = self.triangles.clone();
        // A mirroring scale flips the winding.
        if scale.x * scale.y * scale.z < 0.0 {
            for t in &mut triangles {
                t.swap(1, 2);
            }
        }
        Self {
            vertices: self
                .vertices
                .iter()
                .map(|&v| pose.transform_point(v * scale))
                .collect(),
            triangles,
        }
    }

    /// Signed volume (positive for a closed, outward-wound mesh).
    pub fn signed_volume(&self) -> f32 {
        (0..self.triangles.len())
            .map(|i| {
                let [a, b, c] = self.triangle(i);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// True when every edge is shared by exactly two triangles with opposite
    /// directions (a closed, consistently wound surface).
    pub fn is_closed(&self) -> bool {
        let mut edges: Vec<(u32, u32)> = Vec::with_capacity(self.triangles.len() * 3);
        for t in &self.triangles {
            for k in 0..3 {
                edges.push((t[k], t[(k + 1) % 3]));
            }
        }
        edges.sort_unstable();
        edges.iter().all(|&(a, b)| {
            a != b
                && edges.binary_search(&(b, a)).is_ok()
                && edges.partition_point(|e| *e < (a, b)) + 1
                    == edges.partition_point(|e| *e <= (a, b))
        })
    }

    /// The same surface with coincident vertices merged (STL stores every
    /// triangle's corners separately).
    pub fn welded(&self) -> Self {
        let mut order: Vec<u32> = (0..self.vertices.len() as u32).collect();
        let key = |v: Vec3| (v.x.to_bits(), v.y.to_bits(), v.z.to_bits());
        order.sort_by_key(|&i| key(self.vertices[i as usize]));
        let mut remap = vec![0u32; self.vertices.len()];
        let mut vertices: Vec<Vec3> = Vec::new();
        for (k, &i) in order.iter().enumerate() {
            let v = self.vertices[i as usize];
            if k == 0 || key(self.vertices[order[k - 1] as usize]) != key(v) {
                vertices.push(v);
            }
            remap[i as usize] = vertices.len() as u32 - 1;
        }
        let triangles = self
            .triangles
            .iter()
            .map(|t| {
                [
                    remap[t[0] as usize],
                    remap[t[1] as usize],
                    remap[t[2] as usize],
                ]
            })
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect();
        Self {
            vertices,
            triangles,
        }
    }
}

/// Parse an OBJ document. Every object (`o`) or group becomes one part;
/// polygons are triangulated. Materials are ignored.
pub fn parse_obj(bytes: &[u8]) -> Result<Vec<Part>, MeshError> {
    let mut reader = std::io::BufReader::new(bytes);
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, _) = tobj::load_obj_buf(&mut reader, &options, |_| {
        Err(tobj::LoadError::MaterialParseError)
    })
    .map_err(|e| MeshError::Obj {
        message: e.to_string(),
    })?;
    let mut parts = Vec::new();
    for m in models {
        let p = &m.mesh.positions;
        let vertices: Vec<Vec3> = p
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
        let triangles: Vec<[u32; 3]> = m
            .mesh
            .indices
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        if triangles.is_empty() {
            continue;
        }
        parts.push(Part::new(vertices, triangles)?);
    }
    if parts.is_empty() {
        return Err(MeshError::Empty);
    }
    Ok(parts)
}

/// Parse an STL document (binary or ASCII) into one part.
pub fn parse_stl(bytes: &[u8]) -> Result<Vec<Part>, MeshError> {
    let mut cursor = std::io::Cursor::new(bytes);
    let mesh = stl_io::read_stl(&mut cursor).map_err(|e| MeshError::Stl {
        message: e.to_string(),
    })?;
    let vertices: Vec<Vec3> = mesh
        .vertices
        .iter()
        .map(|v| Vec3::new(v[0], v[1], v[2]))
        .collect();
    let triangles: Vec<[u32; 3]> = mesh
        .faces
        .iter()
        .map(|f| {
            [
                f.vertices[0] as u32,
                f.vertices[1] as u32,
                f.vertices[2] as u32,
            ]
        })
        .collect();
    Ok(vec![Part::new(vertices, triangles)?.welded()])
}

#[cfg(test)]
mod tests {
    use super::*;

    const CUBE_OBJ: &str = "o cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";

    #[test]
    fn obj_cube_is_closed_with_unit_volume() {
        let parts = parse_obj(CUBE_OBJ.as_bytes()).unwrap_or_default();
        assert_eq!(parts.len(), 1);
        assert_eq!(parts[0].triangles.len(), 12);
        assert!(parts[0].is_closed());
        assert!((parts[0].signed_volume() - 1.0).abs() < 1e-6);
        assert!((parts[0].area() - 6.0).abs() < 1e-5);
    }

    #[test]
    fn obj_garbage_is_an_error() {
        assert!(matches!(
            parse_obj(b"f 1 2 3\n"),
            Err(MeshError::Obj { .. }) | Err(MeshError::Empty) | Err(MeshError::BadIndex { .. })
        ));
        assert_eq!(parse_obj(b"# nothing\n"), Err(MeshError::Empty));
    }

    #[test]
    fn stl_garbage_is_an_error() {
        assert!(parse_stl(b"solid x\nfacet nonsense").is_err());
        assert!(parse_stl(b"").is_err());
    }

    #[test]
    fn open_mesh_is_not_closed() {
        let p = Part::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]]).unwrap_or_default();
        assert!(!p.is_closed());
    }
}
