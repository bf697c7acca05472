//! Wavefront OBJ reading (by hand; MTL libraries via `tobj`) and writing.
//!
//! Why not `tobj` for the OBJ itself: it renumbers vertices in first-use order per group (so the
//! file's vertex indices, which scalp masks and landmarks refer to, are lost), its errors carry
//! no line numbers, and some relative indices overflow in it (a panic in debug builds).

use std::io::Write;
use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};

use super::{
    Format, IoError, Location, encode_png, io_error, load_texture_file, malformed, memory_path,
    mesh_error, read_file, unsupported, write_atomic,
};
use crate::mesh::{MeshDiagnostics, Texture, TriMesh, Validation, VertexAttributes};

/// Reads an OBJ file into one mesh (all objects and groups merged, sharing the file's vertex
/// array). Polygons are triangulated as fans `(0, i, i+1)`; points and lines are ignored.
/// Vertex colours (`v x y z r g b`) are kept.
///
/// **Vertex order is the file's**: vertex `i` of the mesh is the `i`-th `v` line, so vertex
/// index lists written against the file (scalp masks, landmarks) stay valid. A vertex used with
/// several different `vt`/`vn` indices (a UV seam) keeps its index for the first combination
/// met and gets copies, appended after all file vertices, for the others.
///
/// UVs are kept when the faces have `vt` indices (then every corner must have one); normals
/// when every corner has a `vn` index. The `map_Kd` texture of the material library (resolved
/// next to the file) becomes the mesh texture.
///
/// # Errors
/// [`IoError`] naming the file and line for syntax errors and out-of-range indices; a missing
/// MTL or texture file is [`IoError::MissingResource`]; two different diffuse textures are
/// [`IoError::Unsupported`] (a [`TriMesh`] has one texture).
pub fn read_obj(
    path: &Path,
    validation: Validation,
) -> Result<(TriMesh, MeshDiagnostics), IoError> {
    let bytes = read_file(path)?;
    let base = super::ply::dir_of(path);
    let parsed = parse(&bytes).map_err(|e| e.at_path(path))?;
    build(parsed, Some(&base), validation).map_err(|e| e.at_path(path))
}

/// Reads OBJ data from `reader`. `base_dir` is where `mtllib` and texture files are looked up;
/// with `None`, material libraries are ignored (no texture). See [`read_obj`].
pub fn read_obj_from(
    mut reader: impl std::io::Read,
    base_dir: Option<&Path>,
    validation: Validation,
) -> Result<(TriMesh, MeshDiagnostics), IoError> {
    let bytes = super::read_all(&mut reader)?;
    build(parse(&bytes)?, base_dir, validation)
}

/// A named group of faces of an OBJ file (`g` or `o` statements; faces before the first
/// statement belong to the group `""`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ObjGroup {
    /// The group name as written after `g`/`o` (whole rest of the line, trimmed).
    pub name: String,
    /// Indices of the mesh's triangles in this group, ascending.
    pub faces: Vec<u32>,
}

/// Reads an OBJ file as [`read_obj`] does, in [`Validation::Strict`] mode (so triangle indices
/// match the file's faces after fan triangulation), and also returns its groups. Groups with the
/// same name are merged; groups without faces are omitted.
pub fn read_obj_groups(path: &Path) -> Result<(TriMesh, Vec<ObjGroup>), IoError> {
    let bytes = read_file(path)?;
    let base = super::ply::dir_of(path);
    let parsed = parse(&bytes).map_err(|e| e.at_path(path))?;
    let mut groups: Vec<ObjGroup> = Vec::new();
    for (g, &name_id) in parsed.face_group.iter().enumerate() {
        let name = &parsed.group_names[name_id as usize];
        match groups.iter_mut().find(|x| &x.name == name) {
            Some(x) => x.faces.push(g as u32),
            None => groups.push(ObjGroup {
                name: name.clone(),
                faces: vec![g as u32],
            }),
        }
    }
    let (mesh, _) = build(parsed, Some(&base), Validation::Strict).map_err(|e| e.at_path(path))?;
    Ok((mesh, groups))
}

const NONE: u32 = u32::MAX;

/// One face corner: 0-based position, texcoord and normal indices (`NONE` when absent).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
struct Corner {
    v: u32,
    vt: u32,
    vn: u32,
}

#[derive(Default)]
struct Parsed {
    positions: Vec<Vec3>,
    colors: Vec<[f32; 4]>,
    texcoords: Vec<Vec2>,
    normals: Vec<Vec3>,
    triangles: Vec<[Corner; 3]>,
    face_material: Vec<u32>,
    face_group: Vec<u32>,
    materials: Vec<String>,
    group_names: Vec<String>,
    mtllibs: Vec<String>,
    all_have_vn: bool,
    any_vt: bool,
}

fn line_error(line: usize, message: impl Into<String>) -> IoError {
    malformed(Format::Obj, Location::Line(line), message)
}

#[inline]
fn float(tok: Option<&str>, line: usize, what: &str) -> Result<f32, IoError> {
    let t = tok.ok_or_else(|| line_error(line, format!("missing {what}")))?;
    t.parse::<f32>()
        .map_err(|_| line_error(line, format!("bad {what} {t:?}")))
}

/// Resolves a 1-based (or negative, relative) OBJ index against `n` defined elements.
#[inline]
fn resolve(tok: &str, n: usize, what: &str, line: usize) -> Result<u32, IoError> {
    let idx: i64 = tok
        .parse()
        .map_err(|_| line_error(line, format!("bad {what} index {tok:?}")))?;
    let n = n as i64;
    let i = if idx > 0 && idx <= n {
        idx - 1
    } else if idx < 0 && -idx <= n {
        n + idx
    } else {
        return Err(line_error(
            line,
            format!(
                "{what} index {idx} is out of range ({n} defined so far; indices start at 1, negative ones count back)"
            ),
        ));
    };
    Ok(i as u32)
}

fn parse(bytes: &[u8]) -> Result<Parsed, IoError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        line_error(line, "the file is not UTF-8 text")
    })?;
    let mut p = Parsed {
        all_have_vn: true,
        group_names: vec![String::new()],
        ..Default::default()
    };
    // Rough capacity from the size: ~30 bytes per vertex line, faces twice as many.
    p.positions.reserve(bytes.len() / 90);
    p.triangles.reserve(bytes.len() / 45);
    let mut colors: Option<bool> = None;
    let mut corner_vt: Option<bool> = None;
    let mut material = NONE;
    let mut group = 0u32;
    let mut corners: Vec<Corner> = Vec::with_capacity(8);
    for (i, raw) in text.split('\n').enumerate() {
        let lineno = i + 1;
        let line = raw.trim();
        let mut words = line.split_ascii_whitespace();
        let Some(key) = words.next() else { continue };
        match key {
            "v" => {
                let x = float(words.next(), lineno, "vertex x")?;
                let y = float(words.next(), lineno, "vertex y")?;
                let z = float(words.next(), lineno, "vertex z")?;
                let rest: [Option<&str>; 4] =
                    [words.next(), words.next(), words.next(), words.next()];
                let has_color = match rest {
                    [None, ..] => {
                        p.positions.push(Vec3::new(x, y, z));
                        false
                    }
                    [Some(w), None, ..] => {
                        let w = float(Some(w), lineno, "vertex weight w")?;
                        if w == 0.0 {
                            return Err(line_error(lineno, "vertex weight w is 0"));
                        }
                        p.positions.push(Vec3::new(x / w, y / w, z / w));
                        false
                    }
                    [Some(r), Some(g), Some(b), None] => {
                        let c = [
                            float(Some(r), lineno, "vertex colour")?,
                            float(Some(g), lineno, "vertex colour")?,
                            float(Some(b), lineno, "vertex colour")?,
                            1.0,
                        ];
                        p.positions.push(Vec3::new(x, y, z));
                        p.colors.push(c);
                        true
                    }
                    _ => {
                        return Err(line_error(
                            lineno,
                            "a vertex needs 3 (x y z), 4 (x y z w) or 6 (x y z r g b) numbers",
                        ));
                    }
                };
                match colors {
                    None => colors = Some(has_color),
                    Some(c) if c != has_color => {
                        return Err(line_error(
                            lineno,
                            "some vertices have colours and others do not",
                        ));
                    }
                    _ => {}
                }
            }
            "vt" => {
                let u = float(words.next(), lineno, "texture u")?;
                // A 1D texture coordinate has v = 0.
                let v = match words.next() {
                    Some(t) => float(Some(t), lineno, "texture v")?,
                    None => 0.0,
                };
                p.texcoords.push(Vec2::new(u, v));
            }
            "vn" => {
                let x = float(words.next(), lineno, "normal x")?;
                let y = float(words.next(), lineno, "normal y")?;
                let z = float(words.next(), lineno, "normal z")?;
                p.normals.push(Vec3::new(x, y, z));
            }
            "f" => {
                corners.clear();
                for w in words {
                    let mut parts = w.split('/');
                    let v = match parts.next() {
                        Some(t) if !t.is_empty() => {
                            resolve(t, p.positions.len(), "vertex", lineno)?
                        }
                        _ => {
                            return Err(line_error(
                                lineno,
                                format!("face corner {w:?} has no vertex index"),
                            ));
                        }
                    };
                    let vt = match parts.next() {
                        Some(t) if !t.is_empty() => {
                            resolve(t, p.texcoords.len(), "texture coordinate", lineno)?
                        }
                        _ => NONE,
                    };
                    let vn = match parts.next() {
                        Some(t) if !t.is_empty() => resolve(t, p.normals.len(), "normal", lineno)?,
                        _ => NONE,
                    };
                    if parts.next().is_some() {
                        return Err(line_error(
                            lineno,
                            format!("face corner {w:?} has more than 3 indices"),
                        ));
                    }
                    let has_vt = vt != NONE;
                    match corner_vt {
                        None => corner_vt = Some(has_vt),
                        Some(c) if c != has_vt => {
                            return Err(line_error(
                                lineno,
                                "some face corners have texture coordinates and others do not",
                            ));
                        }
                        _ => {}
                    }
                    p.all_have_vn &= vn != NONE;
                    corners.push(Corner { v, vt, vn });
                }
                if corners.len() < 3 {
                    return Err(line_error(
                        lineno,
                        format!("a face needs at least 3 corners, found {}", corners.len()),
                    ));
                }
                for k in 1..corners.len() - 1 {
                    p.triangles.push([corners[0], corners[k], corners[k + 1]]);
                    p.face_material.push(material);
                    p.face_group.push(group);
                }
            }
            "usemtl" => {
                let name = line[key.len()..].trim();
                if name.is_empty() {
                    return Err(line_error(lineno, "`usemtl` needs a material name"));
                }
                material = match p.materials.iter().position(|m| m == name) {
                    Some(i) => i as u32,
                    None => {
                        p.materials.push(name.to_string());
                        p.materials.len() as u32 - 1
                    }
                };
            }
            "mtllib" => {
                let name = line[key.len()..].trim();
                if name.is_empty() {
                    return Err(line_error(lineno, "`mtllib` needs a file name"));
                }
                p.mtllibs.push(name.to_string());
            }
            "g" | "o" => {
                let name = line[key.len()..].trim();
                group = match p.group_names.iter().position(|m| m == name) {
                    Some(i) => i as u32,
                    None => {
                        p.group_names.push(name.to_string());
                        p.group_names.len() as u32 - 1
                    }
                };
            }
            _ => {} // comments, l, p, s, vp, curves, ...: ignored
        }
    }
    p.any_vt = corner_vt == Some(true);
    if p.triangles.is_empty() {
        p.all_have_vn = false;
    }
    Ok(p)
}

/// Loads the materials of `mtllibs` (relative to `base`) and returns the diffuse texture the
/// faces use, if any.
fn diffuse_texture(p: &Parsed, base: &Path) -> Result<Option<Texture>, IoError> {
    let mut map_kd: Vec<(String, Option<String>, PathBuf)> = Vec::new(); // (material, map_Kd, mtl)
    for lib in &p.mtllibs {
        let full = base.join(lib);
        let data = std::fs::read(&full).map_err(|e| IoError::MissingResource {
            path: memory_path(),
            resource: full.clone(),
            reason: e.to_string(),
        })?;
        let (mats, _) = tobj::load_mtl_buf(&mut &data[..]).map_err(|e| IoError::Malformed {
            path: full.clone(),
            format: Format::Mtl,
            location: Location::File,
            message: e.to_string(),
        })?;
        for m in mats {
            map_kd.push((m.name, m.diffuse_texture, full.clone()));
        }
    }
    let mut used = vec![false; p.materials.len()];
    for &m in &p.face_material {
        if m != NONE {
            used[m as usize] = true;
        }
    }
    let mut chosen: Option<(&str, &Path)> = None;
    for (name, _) in p.materials.iter().zip(&used).filter(|(_, u)| **u) {
        let Some((_, Some(tex), mtl)) = map_kd.iter().find(|(n, _, _)| n == name) else {
            continue;
        };
        match chosen {
            None => chosen = Some((tex.as_str(), mtl.as_path())),
            Some((t, _)) if t != tex => {
                return Err(unsupported(
                    Format::Obj,
                    Location::File,
                    format!(
                        "several diffuse textures ({t:?}, {tex:?}); a TriMesh has one texture: bake them into one atlas"
                    ),
                ));
            }
            _ => {}
        }
    }
    match chosen {
        // map_Kd may carry options (`-bm 1 file.png`): the file name is the last word.
        Some((tex, mtl)) => {
            let file = tex.split_ascii_whitespace().last().unwrap_or(tex);
            let dir = super::ply::dir_of(mtl);
            Ok(Some(load_texture_file(&dir.join(file), &memory_path())?))
        }
        None => Ok(None),
    }
}

fn build(
    p: Parsed,
    base_dir: Option<&Path>,
    validation: Validation,
) -> Result<(TriMesh, MeshDiagnostics), IoError> {
    let texture = match base_dir {
        Some(b) => diffuse_texture(&p, b)?,
        None => None,
    };
    let nv = p.positions.len();
    let (use_vt, use_vn) = (p.any_vt, p.all_have_vn);
    // slot[v] = the (vt, vn) combination vertex v was first used with.
    let mut slot: Vec<(u32, u32)> = vec![(NONE, NONE); nv];
    let mut used = vec![false; nv];
    let mut extra: std::collections::HashMap<Corner, u32> = Default::default();
    let mut extra_src: Vec<Corner> = Vec::new();
    let key = |c: &Corner| {
        (
            if use_vt { c.vt } else { NONE },
            if use_vn { c.vn } else { NONE },
        )
    };
    let mut triangles = Vec::with_capacity(p.triangles.len());
    for tri in &p.triangles {
        let mut t = [0u32; 3];
        for (k, c) in tri.iter().enumerate() {
            let v = c.v as usize;
            let want = key(c);
            t[k] = if !used[v] {
                used[v] = true;
                slot[v] = want;
                c.v
            } else if slot[v] == want {
                c.v
            } else {
                let c2 = Corner {
                    v: c.v,
                    vt: want.0,
                    vn: want.1,
                };
                *extra.entry(c2).or_insert_with(|| {
                    extra_src.push(c2);
                    (nv + extra_src.len() - 1) as u32
                })
            };
        }
        triangles.push(t);
    }
    let total = nv + extra_src.len();
    let mut positions = p.positions;
    positions.reserve(extra_src.len());
    for c in &extra_src {
        positions.push(positions[c.v as usize]);
    }
    let colors = (!p.colors.is_empty()).then(|| {
        let mut cs = p.colors;
        cs.reserve(extra_src.len());
        for c in &extra_src {
            cs.push(cs[c.v as usize]);
        }
        cs
    });
    let gather = |which: fn(&(u32, u32)) -> u32, src_extra: fn(&Corner) -> u32| {
        let mut ids: Vec<u32> = slot.iter().map(which).collect();
        ids.extend(extra_src.iter().map(src_extra));
        ids
    };
    let uvs = use_vt.then(|| {
        gather(|s| s.0, |c| c.vt)
            .into_iter()
            .map(|i| p.texcoords.get(i as usize).copied().unwrap_or(Vec2::ZERO))
            .collect::<Vec<_>>()
    });
    let normals = use_vn.then(|| {
        gather(|s| s.1, |c| c.vn)
            .into_iter()
            .map(|i| p.normals.get(i as usize).copied().unwrap_or(Vec3::Z))
            .collect::<Vec<_>>()
    });
    debug_assert!(uvs.as_ref().is_none_or(|u| u.len() == total));
    let attributes = VertexAttributes {
        normals,
        colors,
        texture: if uvs.is_some() { texture } else { None },
        uvs,
    };
    TriMesh::with_attributes(positions, triangles, attributes, validation).map_err(mesh_error)
}

/// Writes `mesh` as OBJ to `path`. With a texture (and UVs), also writes `<stem>.mtl` and
/// `<stem>.png` next to it and references them (`mtllib`, `usemtl`, `map_Kd`). Vertex colours
/// are written as `v x y z r g b`. Files are written atomically (temp + rename).
pub fn write_obj(path: &Path, mesh: &TriMesh) -> Result<(), IoError> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mesh".into());
    let dir = path.parent().unwrap_or(Path::new(""));
    let mtl = match (mesh.texture(), mesh.uvs()) {
        (Some(tex), Some(_)) => {
            let png_name = format!("{stem}.png");
            let png_path = dir.join(&png_name);
            write_atomic(&png_path, &encode_png(tex, &png_path)?)?;
            let mtl_name = format!("{stem}.mtl");
            let mtl_text =
                format!("# written by hair-mesh\nnewmtl {MATERIAL}\nKd 1 1 1\nmap_Kd {png_name}\n");
            write_atomic(&dir.join(&mtl_name), mtl_text.as_bytes())?;
            Some(mtl_name)
        }
        _ => None,
    };
    let mut buf = Vec::with_capacity(mesh.vertex_count() * 80 + mesh.face_count() * 40);
    write_obj_to(&mut buf, mesh, mtl.as_deref()).map_err(|e| io_error(path, e))?;
    write_atomic(path, &buf)
}

const MATERIAL: &str = "material0";

/// Writes `mesh` as OBJ text to `out`: `v` (with `r g b` when the mesh has colours), `vt`,
/// `vn`, then `f a/a/a ...` (1-based, one index per corner shared by all attributes). With
/// `mtllib = Some(name)`, adds `mtllib name` and `usemtl material0`.
pub fn write_obj_to(
    mut out: impl Write,
    mesh: &TriMesh,
    mtllib: Option<&str>,
) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::with_capacity(1 << 20, &mut out);
    writeln!(
        w,
        "# written by hair-mesh: {} vertices, {} triangles",
        mesh.vertex_count(),
        mesh.face_count()
    )?;
    if let Some(lib) = mtllib {
        writeln!(w, "mtllib {lib}")?;
    }
    match mesh.colors() {
        Some(cs) => {
            for (p, c) in mesh.positions().iter().zip(cs) {
                writeln!(w, "v {} {} {} {} {} {}", p.x, p.y, p.z, c[0], c[1], c[2])?;
            }
        }
        None => {
            for p in mesh.positions() {
                writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
            }
        }
    }
    if let Some(uvs) = mesh.uvs() {
        for t in uvs {
            writeln!(w, "vt {} {}", t.x, t.y)?;
        }
    }
    if let Some(ns) = mesh.normals() {
        for n in ns {
            writeln!(w, "vn {} {} {}", n.x, n.y, n.z)?;
        }
    }
    if mtllib.is_some() {
        writeln!(w, "usemtl {MATERIAL}")?;
    }
    let (has_uv, has_n) = (mesh.uvs().is_some(), mesh.normals().is_some());
    for t in mesh.triangles() {
        let [a, b, c] = t.map(|i| i + 1);
        match (has_uv, has_n) {
            (false, false) => writeln!(w, "f {a} {b} {c}")?,
            (true, false) => writeln!(w, "f {a}/{a} {b}/{b} {c}/{c}")?,
            (false, true) => writeln!(w, "f {a}//{a} {b}//{b} {c}//{c}")?,
            (true, true) => writeln!(w, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}")?,
        }
    }
    w.flush()
}
