//! Node sampling on a real closed hair volume: a thick spherical shell made by `A \ B`.

use hair_diffuse::Region;
use hair_diffuse::{NodeOptions, VertexData, sample_nodes};
use hair_mesh::Sym3;
use hair_mesh::primitives::icosphere;
use hair_mesh::query::MeshQuery;
use hair_mesh::volume::{BooleanOp, SdfOptions, SurfaceOptions, boolean_sdf, extract_surface};

#[test]
fn shell_nodes_hit_the_target_count_and_lie_in_and_on_the_volume() {
    let outer = icosphere(0.14, 4);
    let inner = icosphere(0.10, 4);
    let (qo, qi) = (MeshQuery::new(&outer), MeshQuery::new(&inner));
    let sdf = boolean_sdf(
        BooleanOp::Difference,
        &qo,
        &qi,
        0.004,
        &SdfOptions::default(),
    )
    .unwrap();
    let omega = extract_surface(&sdf, &SurfaceOptions::default()).unwrap();
    let n = omega.vertex_count();
    let tensors = vec![Sym3::from_direction(glam::Vec3::Y); n];
    let conf = vec![1.0; n];
    let parting = vec![false; n];
    let regions: Vec<Region> = omega
        .positions()
        .iter()
        .map(|p| {
            if p.length() < 0.12 {
                Region::Scalp
            } else {
                Region::Loose
            }
        })
        .collect();
    let v = VertexData {
        tensors: &tensors,
        confidence: &conf,
        parting: &parting,
        regions: &regions,
    };
    let nodes = sample_nodes(
        &omega,
        &sdf,
        v,
        &NodeOptions::default().with_target_samples(4000),
    )
    .unwrap();
    let total = nodes.surface.len() + nodes.volume.len();
    assert!((2600..=5400).contains(&total), "total {total}");
    assert!(
        nodes.radius > 0.001 && nodes.radius < 0.02,
        "radius {}",
        nodes.radius
    );
    for p in &nodes.volume {
        let l = p.length();
        assert!(l > 0.099 && l < 0.141, "volume node at radius {l}");
    }
    let q = MeshQuery::new(&omega);
    for (i, p) in nodes.surface.iter().enumerate() {
        assert!(q.closest_point(*p).distance < 1e-4);
        // Scalp normals point away from the head centre (into Ω), others outward of Ω.
        let dot = nodes.inputs.normals[i].dot(p.normalize());
        assert!(dot > 0.5, "node {i}: normal·radial = {dot}");
    }
    assert!(nodes.inputs.regions.contains(&Region::Scalp));
    // Deterministic.
    let again = sample_nodes(
        &omega,
        &sdf,
        v,
        &NodeOptions::default().with_target_samples(4000),
    )
    .unwrap();
    assert_eq!(again.volume, nodes.volume);
    assert_eq!(again.surface, nodes.surface);
}

#[test]
fn field_ply_round_trips_header_and_rows() {
    use glam::Vec3;
    let dir = std::env::temp_dir().join(format!("hair-diffuse-ply-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("field.ply");
    let pos = [Vec3::new(0.0, 1.0, 2.0), Vec3::new(-1.0, 0.5, 0.25)];
    let ori = [Vec3::X, Vec3::new(0.0, -2.0, 0.0)];
    hair_diffuse::write_field_ply(&path, &pos, &ori).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with("ply\nformat ascii 1.0\n"));
    assert!(text.contains("element vertex 2\n"));
    let rows: Vec<&str> = text.split("end_header\n").nth(1).unwrap().lines().collect();
    assert_eq!(
        rows,
        ["0 1 2 1 0 0 255 128 128", "-1 0.5 0.25 0 -1 0 128 0 128"]
    );
    // Mismatched lengths and NaN are errors, not files.
    assert!(hair_diffuse::write_field_ply(&path, &pos, &ori[..1]).is_err());
    assert!(hair_diffuse::write_field_ply(&path, &[Vec3::NAN], &[Vec3::X]).is_err());
    assert!(matches!(
        hair_diffuse::write_field_ply(&dir.join("no/such/dir/f.ply"), &pos, &ori),
        Err(hair_diffuse::DiffuseError::Io { .. })
    ));
    std::fs::remove_dir_all(&dir).ok();
}
