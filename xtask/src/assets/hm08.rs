//! A minimal reader for MakeHuman's `base.obj` (hm08) that keeps the **global** vertex indices
//! and the face groups (`g body`, `g joint-l-eye`, `g helper-hair`, ...).
//!
//! Written by hand rather than with `tobj` because the hair proxies reference vertices by
//! their index in the whole file, and `tobj` renumbers vertices per group.

use glam::{DVec2, DVec3};

/// A group's faces and, parallel to them, their corners' `vt` indices.
pub type FacesWithUvs<'a> = (&'a [Vec<u32>], &'a [Vec<u32>]);

/// The parsed file: every `v` and `vt` line, and the faces (0-based vertex indices, any arity)
/// of each group in first-appearance order (a group that appears twice is merged), with each
/// face's 0-based texture-coordinate indices where the file gives them.
pub struct GroupedObj {
    /// All vertex positions, in file order (file units: hm08 uses decimetres).
    pub positions: Vec<DVec3>,
    /// All texture coordinates (`vt u v`, OBJ convention: v up), in file order.
    pub uvs: Vec<DVec2>,
    /// `(group name, faces)`.
    pub groups: Vec<(String, Vec<Vec<u32>>)>,
    /// Per group (parallel to `groups`), per face: its corners' `vt` indices (empty when the
    /// face has none).
    pub group_uvs: Vec<Vec<Vec<u32>>>,
}

impl GroupedObj {
    /// Parses OBJ text. Errors name the 1-based line.
    pub fn parse(text: &str) -> Result<GroupedObj, String> {
        let mut positions = Vec::new();
        let mut uvs = Vec::new();
        let mut groups: Vec<(String, Vec<Vec<u32>>)> = Vec::new();
        let mut group_uvs: Vec<Vec<Vec<u32>>> = Vec::new();
        let mut current: Option<usize> = None;
        for (ln, line) in text.lines().enumerate() {
            let ln = ln + 1;
            let mut it = line.split_whitespace();
            match it.next() {
                Some("v") => {
                    let mut c = [0.0f64; 3];
                    for x in &mut c {
                        *x = it
                            .next()
                            .and_then(|s| s.parse().ok())
                            .filter(|v: &f64| v.is_finite())
                            .ok_or_else(|| format!("base.obj:{ln}: bad vertex line {line:?}"))?;
                    }
                    positions.push(DVec3::from_array(c));
                }
                Some("vt") => {
                    let mut c = [0.0f64; 2];
                    for x in &mut c {
                        *x = it
                            .next()
                            .and_then(|s| s.parse().ok())
                            .filter(|v: &f64| v.is_finite())
                            .ok_or_else(|| format!("base.obj:{ln}: bad texture line {line:?}"))?;
                    }
                    uvs.push(DVec2::from_array(c));
                }
                Some("g") => {
                    let name = it.next().unwrap_or("").to_string();
                    current = Some(match groups.iter().position(|(n, _)| *n == name) {
                        Some(i) => i,
                        None => {
                            groups.push((name, Vec::new()));
                            group_uvs.push(Vec::new());
                            groups.len() - 1
                        }
                    });
                }
                Some("f") => {
                    let mut face = Vec::new();
                    let mut face_uv = Vec::new();
                    for tok in it {
                        let mut parts = tok.split('/');
                        let v: i64 = parts
                            .next()
                            .and_then(|s| s.parse().ok())
                            .ok_or_else(|| format!("base.obj:{ln}: bad face corner {tok:?}"))?;
                        if let Some(t) = parts.next().filter(|t| !t.is_empty()) {
                            let t: i64 = t.parse().map_err(|_| {
                                format!("base.obj:{ln}: bad texture index in {tok:?}")
                            })?;
                            let nt = uvs.len() as i64;
                            let ti = if t > 0 { t - 1 } else { nt + t };
                            if ti < 0 || ti >= nt {
                                return Err(format!(
                                    "base.obj:{ln}: face references texture coordinate {t}, only \
                                     {nt} defined so far"
                                ));
                            }
                            face_uv.push(ti as u32);
                        }
                        let n = positions.len() as i64;
                        let idx = if v > 0 { v - 1 } else { n + v };
                        if idx < 0 || idx >= n {
                            return Err(format!(
                                "base.obj:{ln}: face references vertex {v}, only {n} defined so far"
                            ));
                        }
                        face.push(idx as u32);
                    }
                    if face.len() < 3 {
                        return Err(format!("base.obj:{ln}: face with fewer than 3 corners"));
                    }
                    if !face_uv.is_empty() && face_uv.len() != face.len() {
                        return Err(format!(
                            "base.obj:{ln}: some corners have texture coordinates, some not"
                        ));
                    }
                    let g = match current {
                        Some(g) => g,
                        None => {
                            groups.push((String::new(), Vec::new()));
                            group_uvs.push(Vec::new());
                            current = Some(groups.len() - 1);
                            groups.len() - 1
                        }
                    };
                    groups[g].1.push(face);
                    group_uvs[g].push(face_uv);
                }
                _ => {}
            }
        }
        Ok(GroupedObj {
            positions,
            uvs,
            groups,
            group_uvs,
        })
    }

    /// The faces of group `name`.
    pub fn group(&self, name: &str) -> Result<&[Vec<u32>], String> {
        self.groups
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, f)| f.as_slice())
            .ok_or_else(|| format!("base.obj has no group {name:?}"))
    }

    /// The faces of group `name` with their corners' `vt` indices (parallel lists).
    pub fn group_with_uvs(&self, name: &str) -> Result<FacesWithUvs<'_>, String> {
        let g = self
            .groups
            .iter()
            .position(|(n, _)| n == name)
            .ok_or_else(|| format!("base.obj has no group {name:?}"))?;
        Ok((&self.groups[g].1, &self.group_uvs[g]))
    }

    /// The distinct vertex indices of group `name`, sorted.
    pub fn group_vertices(&self, name: &str) -> Result<Vec<u32>, String> {
        let mut v: Vec<u32> = self.group(name)?.iter().flatten().copied().collect();
        v.sort_unstable();
        v.dedup();
        Ok(v)
    }
}

/// Splits a quad `[a, b, c, d]` along its shorter diagonal (ties: `a–c`), keeping the winding;
/// triangles pass through; larger polygons are fanned from the first corner.
pub fn triangulate(face: &[u32], positions: &[DVec3]) -> Vec<[u32; 3]> {
    match face {
        [a, b, c] => vec![[*a, *b, *c]],
        [a, b, c, d] => {
            let p = |i: &u32| positions[*i as usize];
            if p(a).distance_squared(p(c)) <= p(b).distance_squared(p(d)) {
                vec![[*a, *b, *c], [*a, *c, *d]]
            } else {
                vec![[*a, *b, *d], [*b, *c, *d]]
            }
        }
        _ => (1..face.len() - 1)
            .map(|i| [face[0], face[i], face[i + 1]])
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_groups_with_global_indices() {
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\ng a\nf 1/1 2/2 3/3\ng b\nf 1 3 4\ng a\nf 2 3 4\n";
        let o = GroupedObj::parse(text).unwrap();
        assert_eq!(o.positions.len(), 4);
        assert_eq!(o.groups.len(), 2);
        assert_eq!(o.group("a").unwrap(), &[vec![0, 1, 2], vec![1, 2, 3]]);
        assert_eq!(o.group("b").unwrap(), &[vec![0, 2, 3]]);
        assert_eq!(o.group_vertices("a").unwrap(), vec![0, 1, 2, 3]);
        assert!(o.group("c").is_err());
        assert_eq!(o.uvs.len(), 3);
        assert_eq!(o.group_with_uvs("a").unwrap().1, &[vec![0, 1, 2], vec![]]);
        // A texture index past the `vt` lines read so far is an error naming the line.
        let e = GroupedObj::parse("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1/1 2/1 3/1\n")
            .err()
            .unwrap();
        assert!(e.contains(":4:"), "{e}");
        let text =
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\ng a\nf 1/1 2/2 3/3\nf 1 2 3\n";
        let o = GroupedObj::parse(text).unwrap();
        let (faces, uvs) = o.group_with_uvs("a").unwrap();
        assert_eq!(faces.len(), 2);
        assert_eq!(uvs, &[vec![0, 1, 2], vec![]]);
        assert_eq!(o.uvs[2], DVec2::new(1.0, 1.0));
    }

    #[test]
    fn rejects_bad_lines_with_line_numbers() {
        let e = GroupedObj::parse("v 0 0 0\nv 1 x 0\n").err().unwrap();
        assert!(e.contains(":2:"), "{e}");
        let e = GroupedObj::parse("v 0 0 0\nf 1 2 3\n").err().unwrap();
        assert!(e.contains(":2:"), "{e}");
        let e = GroupedObj::parse("v 0 0 0\nv nan 0 0\n").err().unwrap();
        assert!(e.contains(":2:"), "{e}");
    }

    #[test]
    fn quads_split_on_the_shorter_diagonal() {
        // A rhombus: a–c is long, b–d short.
        let p = [
            DVec3::new(-2.0, 0.0, 0.0),
            DVec3::new(0.0, -1.0, 0.0),
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        assert_eq!(triangulate(&[0, 1, 2, 3], &p), vec![[0, 1, 3], [1, 2, 3]]);
        let q = [p[1], p[2], p[3], p[0]];
        assert_eq!(triangulate(&[0, 1, 2, 3], &q), vec![[0, 1, 2], [0, 2, 3]]);
    }
}
