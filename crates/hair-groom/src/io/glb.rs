//! glTF 2.0 binary (`.glb`): the strands as one line-set primitive, for web viewers and any
//! glTF viewer that draws `LINES`.
//!
//! Layout (one buffer, the GLB's `BIN` chunk; every buffer view starts on a 4-byte boundary):
//!
//! | glTF | what | type |
//! | --- | --- | --- |
//! | mesh `strands`, one primitive, mode `1` (`LINES`) | every strand | |
//! | `indices` | segment pairs `(i, i+1)` inside each strand, none between strands | `u32` |
//! | `POSITION` | the points, with `min` / `max` | `f32` `VEC3` |
//! | `COLOR_0` | per-point linear RGB colour, alpha 1; only when the groom has colours | normalized `u8` `VEC4` |
//! | `_STRAND_T` | root-to-tip parameter by arc length: 0 at the root, 1 at the tip | `f32` `SCALAR` |
//! | `_GUIDE` | 1 on the points of guide strands; only when the groom marks guides | `u8` `SCALAR` |
//! | `_ORIGIN` | the strand's [`StrandOrigin::code`] on each of its points | `u8` `SCALAR` |
//!
//! glTF asks every vertex attribute element to start on a 4-byte boundary, so the two `u8`
//! attributes sit in buffer views of stride 4. The mesh's `extras` say
//! `{"strands": S, "points": P, "origins": ["root_traced", "gap_filled", "synthetic"]}` (the
//! names of the `_ORIGIN` codes). [`write_scene`] adds triangle meshes (a head for the strands to
//! sit on) as further meshes and nodes of the same scene.
//!
//! Written with `gltf-json` (the glTF 2.0 schema as serde types); the GLB container (a 12-byte
//! header, a JSON chunk padded with spaces, a BIN chunk padded with zeros) is assembled here.
//! Writing is sequential, so the bytes depend only on the groom. Reading `.glb` back into a
//! [`Groom`] is not offered: the format is for viewers, and `.hair` / `.abc` / `.usda` / `.ply`
//! carry the groom losslessly.
//!
//! # Units
//! Metres, +Y up, the face toward +Z: the glTF frame, so no transform is written.

use std::collections::BTreeMap;
use std::io::Write;

use glam::Vec3;
use gltf_json as json;
use json::validation::{Checked, USize64};

use super::FormatError;
use crate::groom::{Groom, StrandOrigin, arc_lengths};

const FORMAT: &str = "glTF";
/// `glTF` in little-endian.
const GLB_MAGIC: u32 = 0x4654_6C67;
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

/// Names of the `_ORIGIN` codes, indexed by [`StrandOrigin::code`].
pub const ORIGIN_NAMES: [&str; 3] = ["root_traced", "gap_filled", "synthetic"];

/// A triangle mesh to put beside the strands (e.g. the head they grow on), as plain arrays.
#[derive(Clone, Copy, Debug)]
pub struct TriangleMesh<'a> {
    /// Mesh and node name.
    pub name: &'a str,
    /// Vertex positions (metres).
    pub positions: &'a [Vec3],
    /// Unit vertex normals, one per position, if any.
    pub normals: Option<&'a [Vec3]>,
    /// Triangles, counter-clockwise seen from outside.
    pub triangles: &'a [[u32; 3]],
    /// Linear RGBA base colour of its material.
    pub color: [f32; 4],
}

/// Writes the strands alone (see the module docs).
pub fn write<W: Write>(groom: &Groom, writer: W) -> Result<(), FormatError> {
    write_scene(groom, &[], writer)
}

/// Writes the strands and `meshes` into one GLB (see the module docs).
pub fn write_scene<W: Write>(
    groom: &Groom,
    meshes: &[TriangleMesh<'_>],
    mut writer: W,
) -> Result<(), FormatError> {
    writer.write_all(&to_bytes(groom, meshes)?)?;
    Ok(())
}

/// The GLB bytes of the strands and `meshes` (see the module docs).
pub fn to_bytes(groom: &Groom, meshes: &[TriangleMesh<'_>]) -> Result<Vec<u8>, FormatError> {
    let mut b = Builder::default();
    let mut nodes = Vec::new();
    if !groom.is_empty() {
        let mesh = b.strands(groom)?;
        nodes.push(b.root.push(json::Node {
            mesh: Some(mesh),
            name: Some("strands".into()),
            ..Default::default()
        }));
    }
    for m in meshes {
        let mesh = b.triangles(m)?;
        nodes.push(b.root.push(json::Node {
            mesh: Some(mesh),
            name: Some(m.name.into()),
            ..Default::default()
        }));
    }
    // An empty scene is left out: glTF allows one without nodes, but some readers do not.
    if !nodes.is_empty() {
        let scene = b.root.push(json::Scene {
            extensions: None,
            extras: None,
            name: None,
            nodes,
        });
        b.root.scene = Some(scene);
    }
    b.finish()
}

#[derive(Default)]
struct Builder {
    root: json::Root,
    bin: Vec<u8>,
}

fn unsupported(feature: String) -> FormatError {
    FormatError::Unsupported {
        format: FORMAT,
        feature,
    }
}

/// A count as a glTF index (`u32`), or an error naming what is too large.
fn index_count(n: usize, what: &str) -> Result<u32, FormatError> {
    u32::try_from(n)
        .map_err(|_| unsupported(format!("{n} {what}: more than u32::MAX cannot be indexed")))
}

fn raw(value: serde_json::Value) -> Result<Box<serde_json::value::RawValue>, FormatError> {
    serde_json::value::to_raw_value(&value).map_err(|e| FormatError::Inconsistent {
        format: FORMAT,
        message: format!("extras: {e}"),
    })
}

/// What [`Builder::mesh`] makes its one primitive of.
struct Primitive {
    attributes: BTreeMap<Checked<json::mesh::Semantic>, json::Index<json::Accessor>>,
    indices: json::Index<json::Accessor>,
    material: json::Index<json::Material>,
    mode: json::mesh::Mode,
}

struct AccessorSpec {
    component: json::accessor::ComponentType,
    kind: json::accessor::Type,
    normalized: bool,
    count: usize,
    min_max: Option<(Vec<f32>, Vec<f32>)>,
}

impl Builder {
    /// Appends `bytes` as a buffer view (4-byte aligned start).
    fn view(
        &mut self,
        bytes: &[u8],
        stride: Option<usize>,
        target: json::buffer::Target,
        name: &str,
    ) -> json::Index<json::buffer::View> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64(bytes.len() as u64),
            byte_offset: Some(USize64(offset as u64)),
            byte_stride: stride.map(json::buffer::Stride),
            name: Some(name.into()),
            target: Some(Checked::Valid(target)),
            extensions: None,
            extras: None,
        })
    }

    fn accessor(
        &mut self,
        view: json::Index<json::buffer::View>,
        spec: AccessorSpec,
    ) -> json::Index<json::Accessor> {
        let (min, max) = match spec.min_max {
            Some((lo, hi)) => (Some(lo.into()), Some(hi.into())),
            None => (None, None),
        };
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64(spec.count as u64),
            component_type: Checked::Valid(json::accessor::GenericComponentType(spec.component)),
            extensions: None,
            extras: None,
            type_: Checked::Valid(spec.kind),
            min,
            max,
            name: None,
            normalized: spec.normalized,
            sparse: None,
        })
    }

    fn material(
        &mut self,
        name: &str,
        color: [f32; 4],
        roughness: f32,
    ) -> json::Index<json::Material> {
        self.root.push(json::Material {
            name: Some(name.into()),
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor(color),
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(roughness),
                ..Default::default()
            },
            ..Default::default()
        })
    }

    /// Positions as a `POSITION` accessor (with the `min` / `max` glTF requires).
    fn positions(&mut self, points: &[Vec3], name: &str) -> json::Index<json::Accessor> {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        let mut bytes = Vec::with_capacity(points.len() * 12);
        for p in points {
            lo = lo.min(*p);
            hi = hi.max(*p);
            for c in p.to_array() {
                bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
        let view = self.view(&bytes, None, json::buffer::Target::ArrayBuffer, name);
        self.accessor(
            view,
            AccessorSpec {
                component: json::accessor::ComponentType::F32,
                kind: json::accessor::Type::Vec3,
                normalized: false,
                count: points.len(),
                min_max: Some((lo.to_array().to_vec(), hi.to_array().to_vec())),
            },
        )
    }

    fn indices(&mut self, indices: &[u32], name: &str) -> json::Index<json::Accessor> {
        let bytes: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes, None, json::buffer::Target::ElementArrayBuffer, name);
        self.accessor(
            view,
            AccessorSpec {
                component: json::accessor::ComponentType::U32,
                kind: json::accessor::Type::Scalar,
                normalized: false,
                count: indices.len(),
                min_max: None,
            },
        )
    }

    /// One `u8` per point in a view of stride 4 (the vertex-attribute alignment).
    fn u8_attribute(&mut self, values: &[u8], name: &str) -> json::Index<json::Accessor> {
        let bytes: Vec<u8> = values.iter().flat_map(|&v| [v, 0, 0, 0]).collect();
        self.vertex_attribute(
            &bytes,
            Some(4),
            name,
            AccessorSpec {
                component: json::accessor::ComponentType::U8,
                kind: json::accessor::Type::Scalar,
                normalized: false,
                count: values.len(),
                min_max: None,
            },
        )
    }

    /// A mesh of one primitive.
    fn mesh(
        &mut self,
        name: &str,
        extras: Option<Box<serde_json::value::RawValue>>,
        p: Primitive,
    ) -> json::Index<json::Mesh> {
        self.root.push(json::Mesh {
            extensions: None,
            extras,
            name: Some(name.into()),
            primitives: vec![json::mesh::Primitive {
                attributes: p.attributes,
                extensions: None,
                extras: None,
                indices: Some(p.indices),
                material: Some(p.material),
                mode: Checked::Valid(p.mode),
                targets: None,
            }],
            weights: None,
        })
    }

    /// A vertex attribute: `bytes` in a buffer view of its own, read by an accessor.
    fn vertex_attribute(
        &mut self,
        bytes: &[u8],
        stride: Option<usize>,
        name: &str,
        spec: AccessorSpec,
    ) -> json::Index<json::Accessor> {
        let view = self.view(bytes, stride, json::buffer::Target::ArrayBuffer, name);
        self.accessor(view, spec)
    }

    fn strands(&mut self, groom: &Groom) -> Result<json::Index<json::Mesh>, FormatError> {
        let n_points = groom.point_count();
        index_count(n_points, "points")?;
        let mut indices = Vec::with_capacity(2 * n_points.saturating_sub(groom.strand_count()));
        let mut t = Vec::with_capacity(n_points);
        let mut origin = Vec::with_capacity(n_points);
        let mut guide = Vec::with_capacity(n_points);
        for s in groom.strands() {
            let start = groom.offsets()[s.index];
            for k in 1..s.len() {
                // `start + k < n_points ≤ u32::MAX`, checked above.
                indices.push((start + k - 1) as u32);
                indices.push((start + k) as u32);
            }
            let arc = arc_lengths(s.points);
            let total = arc.last().copied().unwrap_or(0.0);
            t.extend(
                arc.iter()
                    .map(|&a| if total > 0.0 { (a / total) as f32 } else { 0.0 }),
            );
            origin.extend(std::iter::repeat_n(s.attributes.origin.code(), s.len()));
            guide.extend(std::iter::repeat_n(u8::from(s.attributes.guide), s.len()));
        }
        let mut attributes = BTreeMap::new();
        let pos = self.positions(groom.points(), "strand positions");
        attributes.insert(Checked::Valid(json::mesh::Semantic::Positions), pos);
        if let Some(colors) = groom.point_colors() {
            let bytes: Vec<u8> = colors
                .iter()
                .flat_map(|c| {
                    let q = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
                    [q(c.x), q(c.y), q(c.z), 255]
                })
                .collect();
            let acc = self.vertex_attribute(
                &bytes,
                Some(4),
                "strand colours",
                AccessorSpec {
                    component: json::accessor::ComponentType::U8,
                    kind: json::accessor::Type::Vec4,
                    normalized: true,
                    count: n_points,
                    min_max: None,
                },
            );
            attributes.insert(Checked::Valid(json::mesh::Semantic::Colors(0)), acc);
        }
        let t_bytes: Vec<u8> = t.iter().flat_map(|v| v.to_le_bytes()).collect();
        let acc = self.vertex_attribute(
            &t_bytes,
            None,
            "strand t",
            AccessorSpec {
                component: json::accessor::ComponentType::F32,
                kind: json::accessor::Type::Scalar,
                normalized: false,
                count: n_points,
                min_max: None,
            },
        );
        attributes.insert(
            Checked::Valid(json::mesh::Semantic::Extras("STRAND_T".into())),
            acc,
        );
        if groom.guides().iter().any(|&g| g) {
            let acc = self.u8_attribute(&guide, "strand guide flags");
            attributes.insert(
                Checked::Valid(json::mesh::Semantic::Extras("GUIDE".into())),
                acc,
            );
        }
        let acc = self.u8_attribute(&origin, "strand origins");
        attributes.insert(
            Checked::Valid(json::mesh::Semantic::Extras("ORIGIN".into())),
            acc,
        );
        let idx = self.indices(&indices, "strand segments");
        let material = self.material("hair", [0.30, 0.18, 0.09, 1.0], 0.5);
        let extras = raw(serde_json::json!({
            "strands": groom.strand_count(),
            "points": n_points,
            "origins": ORIGIN_NAMES,
        }))?;
        debug_assert_eq!(
            ORIGIN_NAMES.len(),
            StrandOrigin::Synthetic.code() as usize + 1
        );
        let primitive = Primitive {
            attributes,
            indices: idx,
            material,
            mode: json::mesh::Mode::Lines,
        };
        Ok(self.mesh("strands", Some(extras), primitive))
    }

    fn triangles(&mut self, m: &TriangleMesh<'_>) -> Result<json::Index<json::Mesh>, FormatError> {
        let n = m.positions.len();
        let n32 = index_count(n, "mesh vertices")?;
        if n == 0 || m.triangles.is_empty() {
            return Err(unsupported(format!("mesh {:?} has no triangles", m.name)));
        }
        if let Some(bad) = m.triangles.iter().flatten().find(|&&i| i >= n32) {
            return Err(FormatError::Inconsistent {
                format: FORMAT,
                message: format!("mesh {:?}: vertex index {bad} ≥ its {n} vertices", m.name),
            });
        }
        if let Some(p) = m.positions.iter().find(|p| !p.is_finite()) {
            return Err(FormatError::Inconsistent {
                format: FORMAT,
                message: format!("mesh {:?}: non-finite vertex {p:?}", m.name),
            });
        }
        let mut attributes = BTreeMap::new();
        let pos = self.positions(m.positions, &format!("{} positions", m.name));
        attributes.insert(Checked::Valid(json::mesh::Semantic::Positions), pos);
        if let Some(normals) = m.normals {
            if normals.len() != n {
                return Err(FormatError::Inconsistent {
                    format: FORMAT,
                    message: format!(
                        "mesh {:?}: {} normals for {n} vertices",
                        m.name,
                        normals.len()
                    ),
                });
            }
            let bytes: Vec<u8> = normals
                .iter()
                .flat_map(|v| {
                    let v = v.normalize_or(Vec3::Y);
                    v.to_array().into_iter().flat_map(f32::to_le_bytes)
                })
                .collect();
            let view = self.view(
                &bytes,
                None,
                json::buffer::Target::ArrayBuffer,
                &format!("{} normals", m.name),
            );
            let acc = self.accessor(
                view,
                AccessorSpec {
                    component: json::accessor::ComponentType::F32,
                    kind: json::accessor::Type::Vec3,
                    normalized: false,
                    count: n,
                    min_max: None,
                },
            );
            attributes.insert(Checked::Valid(json::mesh::Semantic::Normals), acc);
        }
        let flat: Vec<u32> = m.triangles.iter().flatten().copied().collect();
        let idx = self.indices(&flat, &format!("{} triangles", m.name));
        let material = self.material(m.name, m.color, 0.8);
        let primitive = Primitive {
            attributes,
            indices: idx,
            material,
            mode: json::mesh::Mode::Triangles,
        };
        Ok(self.mesh(m.name, None, primitive))
    }

    fn finish(mut self) -> Result<Vec<u8>, FormatError> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        if !self.bin.is_empty() {
            self.root.buffers.push(json::Buffer {
                byte_length: USize64(self.bin.len() as u64),
                name: None,
                uri: None,
                extensions: None,
                extras: None,
            });
        }
        self.root.asset = json::Asset {
            generator: Some(concat!("hair-groom ", env!("CARGO_PKG_VERSION")).into()),
            ..Default::default()
        };
        let mut text =
            json::serialize::to_vec(&self.root).map_err(|e| FormatError::Inconsistent {
                format: FORMAT,
                message: format!("JSON chunk: {e}"),
            })?;
        while !text.len().is_multiple_of(4) {
            text.push(b' ');
        }
        let bin_chunk = if self.bin.is_empty() {
            0
        } else {
            8 + self.bin.len()
        };
        let total = 12 + 8 + text.len() + bin_chunk;
        let total32 = u32::try_from(total).map_err(|_| {
            unsupported(format!("a {total}-byte file: GLB files hold at most 4 GiB"))
        })?;
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(&GLB_MAGIC.to_le_bytes());
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&total32.to_le_bytes());
        out.extend_from_slice(&(text.len() as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
        out.extend_from_slice(&text);
        if !self.bin.is_empty() {
            out.extend_from_slice(&(self.bin.len() as u32).to_le_bytes());
            out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
            out.extend_from_slice(&self.bin);
        }
        Ok(out)
    }
}
