//! Procedural meshes for tests, benches and demos: icosphere, open cylinder, flat grid.
//!
//! All are built in `f64` and stored as `f32`, consistently oriented (counter-clockwise seen
//! from outside / from +Z), and valid by construction.

use std::collections::HashMap;

use glam::{DVec3, Vec2, Vec3};

use crate::mesh::{TriMesh, Validation, VertexAttributes};

fn build(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>, uvs: Option<Vec<Vec2>>) -> TriMesh {
    let attributes = VertexAttributes {
        uvs,
        ..Default::default()
    };
    TriMesh::with_attributes(positions, triangles, attributes, Validation::Strict)
        .expect("procedural primitives are valid by construction")
        .0
}

/// An icosphere of radius `radius` centred at the origin: the icosahedron with each face split
/// into 4 `subdivisions` times, vertices projected onto the sphere. Closed, manifold, outward
/// normals; `10·4^s + 2` vertices and `20·4^s` faces (s = `subdivisions`, capped at 9).
///
/// # Units
/// `radius` in metres.
pub fn icosphere(radius: f32, subdivisions: u32) -> TriMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut verts: Vec<DVec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut faces: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions.min(9) {
        let mut cache: HashMap<(u32, u32), u32> = HashMap::with_capacity(faces.len() * 3 / 2);
        let mut mid = |a: u32, b: u32, verts: &mut Vec<DVec3>| {
            let key = (a.min(b), a.max(b));
            *cache.entry(key).or_insert_with(|| {
                verts.push(((verts[a as usize] + verts[b as usize]) * 0.5).normalize());
                verts.len() as u32 - 1
            })
        };
        let mut next = Vec::with_capacity(faces.len() * 4);
        for [a, b, c] in faces {
            let ab = mid(a, b, &mut verts);
            let bc = mid(b, c, &mut verts);
            let ca = mid(c, a, &mut verts);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        faces = next;
    }
    let r = radius as f64;
    build(
        verts.iter().map(|v| (*v * r).as_vec3()).collect(),
        faces,
        None,
    )
}

/// An open cylinder (a tube without caps) of radius `radius` around the +Y axis from
/// `y = 0` to `y = height`: `rings + 1` circles of `segments` vertices, `2·segments·rings`
/// faces, outward-facing, with UVs `(around, up)` in `[0, 1)×[0, 1]`. Two boundary loops.
/// `segments` is at least 3 and `rings` at least 1.
///
/// # Units
/// `radius`, `height` in metres.
pub fn cylinder(radius: f32, height: f32, segments: u32, rings: u32) -> TriMesh {
    let (s, r) = (segments.max(3), rings.max(1));
    let mut p = Vec::with_capacity(((r + 1) * s) as usize);
    let mut uv = Vec::with_capacity(p.capacity());
    for j in 0..=r {
        let y = height as f64 * j as f64 / r as f64;
        for i in 0..s {
            let a = std::f64::consts::TAU * i as f64 / s as f64;
            p.push(DVec3::new(radius as f64 * a.cos(), y, -(radius as f64) * a.sin()).as_vec3());
            uv.push(Vec2::new(i as f32 / s as f32, j as f32 / r as f32));
        }
    }
    let mut f = Vec::with_capacity((2 * s * r) as usize);
    for j in 0..r {
        for i in 0..s {
            let a = j * s + i;
            let b = j * s + (i + 1) % s;
            let c = a + s;
            let d = b + s;
            f.push([a, b, d]);
            f.push([a, d, c]);
        }
    }
    build(p, f, Some(uv))
}

/// A flat `nx × ny`-cell grid in the plane `z = 0` covering `[0, width] × [0, height]`, facing
/// +Z, with UVs `(x/width, y/height)`: `(nx+1)(ny+1)` vertices, `2·nx·ny` faces, one boundary
/// loop. `nx`, `ny` are at least 1.
///
/// # Units
/// `width`, `height` in metres.
pub fn grid(width: f32, height: f32, nx: u32, ny: u32) -> TriMesh {
    let (nx, ny) = (nx.max(1), ny.max(1));
    let mut p = Vec::new();
    let mut uv = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            let (u, v) = (i as f32 / nx as f32, j as f32 / ny as f32);
            p.push(Vec3::new(u * width, v * height, 0.0));
            uv.push(Vec2::new(u, v));
        }
    }
    let mut f = Vec::new();
    let w = nx + 1;
    for j in 0..ny {
        for i in 0..nx {
            let a = j * w + i;
            f.push([a, a + 1, a + w + 1]);
            f.push([a, a + w + 1, a + w]);
        }
    }
    build(p, f, Some(uv))
}
