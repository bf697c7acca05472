//! The [`TriMesh`] type and its validating constructor.
//!
//! A `TriMesh` is an indexed triangle mesh with `f32` positions (metres, +Y up, face toward +Z,
//! see docs/design.md §1) and `u32` triangle indices. It may carry per-vertex normals, per-vertex
//! colours, per-vertex UVs and one base-colour texture. Every `TriMesh` that exists has passed
//! validation: finite positions, indices in range, no zero-area faces, attribute arrays of the
//! right length. Nothing else is promised: an LRM mesh is a *soup* (holes, self-intersections,
//! duplicate vertices, inconsistent winding), and every algorithm in this crate accepts soups
//! unless its documentation says otherwise.

use glam::{Vec2, Vec3};

/// What the validating constructor does with a defect it finds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Validation {
    /// The first defect is a typed [`MeshError`].
    #[default]
    Strict,
    /// Defects are repaired (bad faces dropped, unused NaN vertices dropped) and counted in
    /// [`MeshDiagnostics`].
    Clean,
}

/// Counts of what [`Validation::Clean`] repaired. All zero for a mesh that was already valid.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct MeshDiagnostics {
    /// Vertices with a NaN or infinite coordinate (removed, with every face that used them).
    pub non_finite_vertices: usize,
    /// Faces that referenced a vertex index `>= vertex_count` (removed).
    pub out_of_range_faces: usize,
    /// Faces with a repeated index or (numerically) zero area (removed).
    pub degenerate_faces: usize,
}

impl MeshDiagnostics {
    /// True when nothing was repaired.
    pub fn is_clean(&self) -> bool {
        *self == Self::default()
    }

    /// Adds the counts of `other` to `self` (for meshes assembled from several primitives).
    pub fn merge(&mut self, other: &MeshDiagnostics) {
        self.non_finite_vertices += other.non_finite_vertices;
        self.out_of_range_faces += other.out_of_range_faces;
        self.degenerate_faces += other.degenerate_faces;
    }
}

/// A defect found by [`TriMesh::new`] in [`Validation::Strict`] mode, or an attribute array of
/// the wrong length.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// A vertex position has a NaN or infinite coordinate.
    #[error(
        "vertex {index} has a non-finite coordinate {position:?}; remove it or load with Validation::Clean"
    )]
    NonFiniteVertex {
        /// Index of the vertex.
        index: usize,
        /// Its coordinates as read.
        position: [f32; 3],
    },
    /// A face references a vertex that does not exist.
    #[error(
        "face {face} references vertex {vertex}, but the mesh has only {vertex_count} vertices"
    )]
    IndexOutOfRange {
        /// Index of the face.
        face: usize,
        /// The offending vertex index.
        vertex: u32,
        /// Number of vertices in the mesh.
        vertex_count: usize,
    },
    /// A face has a repeated vertex or zero area.
    #[error(
        "face {face} is degenerate (repeated vertex or zero area); load with Validation::Clean to drop it"
    )]
    DegenerateFace {
        /// Index of the face.
        face: usize,
    },
    /// A per-vertex attribute array does not have one entry per vertex.
    #[error("attribute `{attribute}` has {len} entries but the mesh has {vertex_count} vertices")]
    AttributeLength {
        /// Name of the attribute (`normals`, `colors`, `uvs`).
        attribute: &'static str,
        /// Its length.
        len: usize,
        /// Number of vertices.
        vertex_count: usize,
    },
    /// A texture's pixel buffer does not match its declared size.
    #[error("texture is {width}x{height} but has {len} bytes (expected {width}*{height}*4)")]
    TextureSize {
        /// Declared width.
        width: u32,
        /// Declared height.
        height: u32,
        /// Actual byte count.
        len: usize,
    },
    /// The mesh has no faces left (empty input, or everything was degenerate).
    #[error("the mesh has no valid faces")]
    Empty,
}

/// A base-colour texture: 8-bit sRGB RGBA, row-major, row 0 at the **top** of the image
/// (so UV `(u, v)` samples pixel `(u·w, (1−v)·h)`, the OBJ/OpenGL convention; glTF UVs are
/// converted on load).
#[derive(Clone, PartialEq, Eq)]
pub struct Texture {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes, RGBA8.
    pub rgba: Vec<u8>,
}

impl std::fmt::Debug for Texture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Texture({}x{})", self.width, self.height)
    }
}

impl Texture {
    /// Nearest-pixel lookup of UV `(u, v)` (wrapping), as linear-ish `[0,1]` RGBA floats
    /// (the stored sRGB values divided by 255; no gamma conversion).
    pub fn sample(&self, uv: Vec2) -> [f32; 4] {
        let (w, h) = (self.width.max(1) as f32, self.height.max(1) as f32);
        let u = uv.x - uv.x.floor();
        let v = uv.y - uv.y.floor();
        let x = ((u * w) as u32).min(self.width.saturating_sub(1));
        let y = (((1.0 - v) * h) as u32).min(self.height.saturating_sub(1));
        let i = ((y * self.width + x) * 4) as usize;
        match self.rgba.get(i..i + 4) {
            Some(p) => [
                p[0] as f32 / 255.0,
                p[1] as f32 / 255.0,
                p[2] as f32 / 255.0,
                p[3] as f32 / 255.0,
            ],
            None => [0.0; 4],
        }
    }
}

/// Optional per-vertex attributes handed to [`TriMesh::new`]. Each array, when present, has one
/// entry per input vertex.
#[derive(Clone, Debug, Default)]
pub struct VertexAttributes {
    /// Unit normals.
    pub normals: Option<Vec<Vec3>>,
    /// Linear RGBA colours in `[0, 1]`.
    pub colors: Option<Vec<[f32; 4]>>,
    /// Texture coordinates (OBJ convention, v up).
    pub uvs: Option<Vec<Vec2>>,
    /// Base-colour texture sampled with `uvs`.
    pub texture: Option<Texture>,
}

/// An indexed, validated triangle mesh (possibly a soup). See the module docs.
///
/// # Units
/// Positions in metres.
#[derive(Clone, Debug)]
pub struct TriMesh {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    normals: Option<Vec<Vec3>>,
    colors: Option<Vec<[f32; 4]>>,
    uvs: Option<Vec<Vec2>>,
    texture: Option<Texture>,
}

/// Twice the area below which a face counts as degenerate, relative to the squared bounding
/// box diagonal of the mesh (scale-free).
const RELATIVE_DOUBLE_AREA_EPS: f32 = 1e-14;

impl TriMesh {
    /// Builds a mesh from positions and triangles without attributes.
    /// Shorthand for [`TriMesh::with_attributes`].
    pub fn new(
        positions: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
        validation: Validation,
    ) -> Result<(TriMesh, MeshDiagnostics), MeshError> {
        Self::with_attributes(
            positions,
            triangles,
            VertexAttributes::default(),
            validation,
        )
    }

    /// Builds a mesh, validating it.
    ///
    /// In [`Validation::Strict`] mode the first defect is returned as an error. In
    /// [`Validation::Clean`] mode non-finite vertices are removed (with their faces, and with
    /// vertex indices compacted), out-of-range and degenerate faces are removed, and the counts
    /// are returned. A face is degenerate when two of its indices are equal or its double area
    /// `‖(b−a)×(c−a)‖` is below `1e-14 · diag²` (diag = bounding-box diagonal).
    ///
    /// Attribute arrays of the wrong length and an inconsistent texture are errors in both modes.
    pub fn with_attributes(
        positions: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
        attributes: VertexAttributes,
        validation: Validation,
    ) -> Result<(TriMesh, MeshDiagnostics), MeshError> {
        let n = positions.len();
        let check_len = |attribute: &'static str, len: Option<usize>| match len {
            Some(len) if len != n => Err(MeshError::AttributeLength {
                attribute,
                len,
                vertex_count: n,
            }),
            _ => Ok(()),
        };
        check_len("normals", attributes.normals.as_ref().map(Vec::len))?;
        check_len("colors", attributes.colors.as_ref().map(Vec::len))?;
        check_len("uvs", attributes.uvs.as_ref().map(Vec::len))?;
        if let Some(t) = &attributes.texture
            && t.rgba.len() != t.width as usize * t.height as usize * 4
        {
            return Err(MeshError::TextureSize {
                width: t.width,
                height: t.height,
                len: t.rgba.len(),
            });
        }

        let mut diag = MeshDiagnostics::default();
        let finite: Vec<bool> = positions.iter().map(|p| p.is_finite()).collect();
        if let Some(index) = finite.iter().position(|f| !f)
            && validation == Validation::Strict
        {
            return Err(MeshError::NonFiniteVertex {
                index,
                position: positions[index].to_array(),
            });
        }
        let (lo, hi) = positions.iter().filter(|p| p.is_finite()).fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let diag2 = if lo.x <= hi.x {
            (hi - lo).length_squared()
        } else {
            0.0
        };
        let area_eps = RELATIVE_DOUBLE_AREA_EPS * diag2;

        let mut kept = Vec::with_capacity(triangles.len());
        for (face, t) in triangles.iter().enumerate() {
            if let Some(&vertex) = t.iter().find(|&&i| i as usize >= n) {
                if validation == Validation::Strict {
                    return Err(MeshError::IndexOutOfRange {
                        face,
                        vertex,
                        vertex_count: n,
                    });
                }
                diag.out_of_range_faces += 1;
                continue;
            }
            if t.iter().any(|&i| !finite[i as usize]) {
                // Only reachable in Clean mode (Strict returned above). Counted with the vertex.
                continue;
            }
            let [a, b, c] = t.map(|i| positions[i as usize]);
            let double_area = (b - a).cross(c - a).length();
            if t[0] == t[1]
                || t[1] == t[2]
                || t[0] == t[2]
                || double_area <= area_eps
                || !double_area.is_finite()
            {
                if validation == Validation::Strict {
                    return Err(MeshError::DegenerateFace { face });
                }
                diag.degenerate_faces += 1;
                continue;
            }
            kept.push(*t);
        }

        let VertexAttributes {
            mut normals,
            mut colors,
            mut uvs,
            texture,
        } = attributes;
        let mut positions = positions;
        diag.non_finite_vertices = finite.iter().filter(|f| !**f).count();
        if diag.non_finite_vertices > 0 {
            // Compact vertex indices, dropping the non-finite vertices.
            let mut remap = vec![u32::MAX; n];
            let mut next = 0u32;
            for (i, f) in finite.iter().enumerate() {
                if *f {
                    remap[i] = next;
                    next += 1;
                }
            }
            fn compact<T: Copy>(v: &mut Vec<T>, finite: &[bool]) {
                let mut i = 0;
                v.retain(|_| {
                    i += 1;
                    finite[i - 1]
                });
            }
            compact(&mut positions, &finite);
            if let Some(v) = normals.as_mut() {
                compact(v, &finite);
            }
            if let Some(v) = colors.as_mut() {
                compact(v, &finite);
            }
            if let Some(v) = uvs.as_mut() {
                compact(v, &finite);
            }
            for t in &mut kept {
                *t = t.map(|i| remap[i as usize]);
            }
        }
        if kept.is_empty() {
            return Err(MeshError::Empty);
        }
        Ok((
            TriMesh {
                positions,
                triangles: kept,
                normals,
                colors,
                uvs,
                texture,
            },
            diag,
        ))
    }

    /// Vertex positions (metres).
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }
    /// Triangles as vertex index triples (counter-clockwise seen from outside, when the source
    /// was consistently oriented; soups promise nothing).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }
    /// Per-vertex normals, if the mesh carries them.
    pub fn normals(&self) -> Option<&[Vec3]> {
        self.normals.as_deref()
    }
    /// Per-vertex linear RGBA colours, if any.
    pub fn colors(&self) -> Option<&[[f32; 4]]> {
        self.colors.as_deref()
    }
    /// Per-vertex UVs, if any.
    pub fn uvs(&self) -> Option<&[Vec2]> {
        self.uvs.as_deref()
    }
    /// The base-colour texture, if any.
    pub fn texture(&self) -> Option<&Texture> {
        self.texture.as_ref()
    }
    /// The surface colour at the point of face `f` with barycentric coordinates `barycentric`
    /// (e.g. a [`crate::query::ClosestPoint`]), as linear RGB: the vertex colours interpolated
    /// when the mesh has them (they are linear), else the base-colour texture at the
    /// interpolated UV (nearest texel, its sRGB code decoded to linear); `None` without either.
    ///
    /// # Panics
    /// If `f >= face_count()`.
    pub fn color_at(&self, f: usize, barycentric: [f32; 3]) -> Option<[f32; 3]> {
        let t = self.triangles[f];
        if let Some(c) = &self.colors {
            let mut out = [0.0f32; 3];
            for (k, &v) in t.iter().enumerate() {
                for (o, x) in out.iter_mut().zip(&c[v as usize][..3]) {
                    *o += barycentric[k] * x;
                }
            }
            return Some(out);
        }
        let (uvs, tex) = (self.uvs.as_ref()?, self.texture.as_ref()?);
        let uv = t
            .iter()
            .zip(barycentric)
            .fold(Vec2::ZERO, |acc, (&v, b)| acc + uvs[v as usize] * b);
        let s = tex.sample(uv);
        let code = |x: f32| (x * 255.0).round().clamp(0.0, 255.0) as u8;
        Some([0, 1, 2].map(|k| crate::io::atlas::srgb_to_linear(code(s[k]))))
    }
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }
    /// Number of triangles.
    pub fn face_count(&self) -> usize {
        self.triangles.len()
    }
    /// The three corner positions of face `f`.
    ///
    /// # Panics
    /// If `f >= face_count()`.
    pub fn face_positions(&self, f: usize) -> [Vec3; 3] {
        self.triangles[f].map(|i| self.positions[i as usize])
    }
    /// Axis-aligned bounding box `(min, max)` in metres.
    pub fn bounding_box(&self) -> (Vec3, Vec3) {
        self.positions.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        )
    }
    /// Replaces (or adds) per-vertex normals.
    pub fn set_normals(&mut self, normals: Vec<Vec3>) -> Result<(), MeshError> {
        if normals.len() != self.positions.len() {
            return Err(MeshError::AttributeLength {
                attribute: "normals",
                len: normals.len(),
                vertex_count: self.positions.len(),
            });
        }
        self.normals = Some(normals);
        Ok(())
    }
    /// Replaces (or adds) per-vertex colours.
    pub fn set_colors(&mut self, colors: Vec<[f32; 4]>) -> Result<(), MeshError> {
        if colors.len() != self.positions.len() {
            return Err(MeshError::AttributeLength {
                attribute: "colors",
                len: colors.len(),
                vertex_count: self.positions.len(),
            });
        }
        self.colors = Some(colors);
        Ok(())
    }
    /// Applies `f` to every position (and rotates normals by `normal_f`, if given); use for
    /// rigid/similarity transforms. The caller keeps positions finite.
    pub fn transform(&mut self, f: impl Fn(Vec3) -> Vec3, normal_f: Option<&dyn Fn(Vec3) -> Vec3>) {
        for p in &mut self.positions {
            *p = f(*p);
        }
        if let (Some(ns), Some(nf)) = (self.normals.as_mut(), normal_f) {
            for n in ns {
                *n = nf(*n).normalize_or_zero();
            }
        }
    }
    /// Takes the mesh apart: `(positions, triangles, attributes)`.
    pub fn into_parts(self) -> (Vec<Vec3>, Vec<[u32; 3]>, VertexAttributes) {
        (
            self.positions,
            self.triangles,
            VertexAttributes {
                normals: self.normals,
                colors: self.colors,
                uvs: self.uvs,
                texture: self.texture,
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        (
            vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
            vec![[0, 1, 2], [0, 2, 3]],
        )
    }

    #[test]
    fn strict_accepts_valid() {
        let (p, t) = tri();
        let (m, d) = TriMesh::new(p, t, Validation::Strict).unwrap();
        assert_eq!(m.face_count(), 2);
        assert!(d.is_clean());
    }

    #[test]
    fn strict_rejects_each_defect() {
        let (mut p, t) = tri();
        p[1] = Vec3::new(f32::NAN, 0.0, 0.0);
        assert!(matches!(
            TriMesh::new(p, t.clone(), Validation::Strict),
            Err(MeshError::NonFiniteVertex { index: 1, .. })
        ));
        let (p, mut t) = tri();
        t.push([0, 1, 9]);
        assert!(matches!(
            TriMesh::new(p, t, Validation::Strict),
            Err(MeshError::IndexOutOfRange {
                face: 2,
                vertex: 9,
                ..
            })
        ));
        let (mut p, mut t) = tri();
        p.push(Vec3::new(2.0, 0.0, 0.0));
        t.push([0, 1, 4]); // collinear
        assert!(matches!(
            TriMesh::new(p, t, Validation::Strict),
            Err(MeshError::DegenerateFace { face: 2 })
        ));
    }

    #[test]
    fn clean_repairs_and_counts() {
        let (mut p, mut t) = tri();
        p.push(Vec3::splat(f32::INFINITY)); // vertex 4
        t.push([0, 1, 4]); // uses the bad vertex
        t.push([0, 0, 1]); // degenerate
        t.push([0, 1, 7]); // out of range
        let (m, d) = TriMesh::new(p, t, Validation::Clean).unwrap();
        assert_eq!(m.face_count(), 2);
        assert_eq!(m.vertex_count(), 4);
        assert_eq!(
            d,
            MeshDiagnostics {
                non_finite_vertices: 1,
                out_of_range_faces: 1,
                degenerate_faces: 1
            }
        );
    }

    #[test]
    fn clean_compacts_indices_past_a_bad_vertex() {
        let p = vec![Vec3::splat(f32::NAN), Vec3::ZERO, Vec3::X, Vec3::Y];
        let (m, _) = TriMesh::new(p, vec![[1, 2, 3]], Validation::Clean).unwrap();
        assert_eq!(m.triangles(), &[[0, 1, 2]]);
    }

    #[test]
    fn attribute_length_is_checked() {
        let (p, t) = tri();
        let attrs = VertexAttributes {
            uvs: Some(vec![Vec2::ZERO; 3]),
            ..Default::default()
        };
        assert!(matches!(
            TriMesh::with_attributes(p, t, attrs, Validation::Clean),
            Err(MeshError::AttributeLength {
                attribute: "uvs",
                len: 3,
                vertex_count: 4
            })
        ));
    }

    #[test]
    fn empty_is_an_error() {
        assert_eq!(
            TriMesh::new(vec![], vec![], Validation::Clean).unwrap_err(),
            MeshError::Empty
        );
    }
}
