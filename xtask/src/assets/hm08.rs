//! A minimal reader for MakeHuman's `base.obj` (hm08) that keeps the **global** vertex indices
//! and the face groups (`g body`, `g joint-l-eye`, `g helper-hair`, ...).
//!
//! Written by hand rather than with `tobj` because the hair proxies reference vertices by
//! their index in the whole file, and `tobj` renumbers vertices per group.

use glam::DVec3;

/// The parsed file: every `v` line, and the faces (0-based vertex indices, any arity) of each
/// group in first-appearance order (a group that appears twice is merged).
pub struct GroupedObj {
    /// All vertex positions, in file order (file units: hm08 uses decimetres).
    pub positions: Vec<DVec3>,
    /// `(group name, faces)`.
    pub groups: Vec<(String, Vec<Vec<u32>>)>,
}

impl GroupedObj {
    /// Parses OBJ text. Errors name the 1-based line.
    pub fn parse(text: &str) -> Result<GroupedObj, String> {
        let mut positions = Vec::new();
        let mut groups: Vec<(String, Vec<Vec<u32>>)> = Vec::new();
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
                Some("g") => {
                    let name = it.next().unwrap_or("").to_string();
                    current = Some(match groups.iter().position(|(n, _)| *n == name) {
                        Some(i) => i,
                        None => {
                            groups.push((name, Vec::new()));
                            groups.len() - 1
                        }
                    });
                }
                Some("f") => {
                    let mut face = Vec::new();
                    for tok in it {
                        let v: i64 = tok
                            .split('/')
                            .next()
                            .and_then(|s| s.parse().ok())
                            .ok_or_else(|| format!("base.obj:{ln}: bad face corner {tok:?}"))?;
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
                    let g = match current {
                        Some(g) => g,
                        None => {
                            groups.push((String::new(), Vec::new()));
                            current = Some(groups.len() - 1);
                            groups.len() - 1
                        }
                    };
                    groups[g].1.push(face);
                }
                _ => {}
            }
        }
        Ok(GroupedObj { positions, groups })
    }

    /// The faces of group `name`.
    pub fn group(&self, name: &str) -> Result<&[Vec<u32>], String> {
        self.groups
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, f)| f.as_slice())
            .ok_or_else(|| format!("base.obj has no group {name:?}"))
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
        let text =
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\ng a\nf 1/1 2/2 3/3\ng b\nf 1 3 4\ng a\nf 2 3 4\n";
        let o = GroupedObj::parse(text).unwrap();
        assert_eq!(o.positions.len(), 4);
        assert_eq!(o.groups.len(), 2);
        assert_eq!(o.group("a").unwrap(), &[vec![0, 1, 2], vec![1, 2, 3]]);
        assert_eq!(o.group("b").unwrap(), &[vec![0, 2, 3]]);
        assert_eq!(o.group_vertices("a").unwrap(), vec![0, 1, 2, 3]);
        assert!(o.group("c").is_err());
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
