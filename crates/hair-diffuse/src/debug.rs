//! Debug output: the orientation field as coloured PLY points.

use std::io::Write;
use std::path::Path;

use glam::Vec3;

use crate::DiffuseError;

/// The RGB colour of an orientation: `255 · (o + 1) / 2` per component (+X red, +Y green,
/// +Z blue; the opposite orientation gets the complementary colour). Zero vectors are grey.
pub fn orientation_colour(o: Vec3) -> [u8; 3] {
    let o = o.normalize_or_zero();
    (o * 0.5 + Vec3::splat(0.5))
        .to_array()
        .map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// Writes the field as an ASCII PLY point cloud: one vertex per sample with its position
/// (`x y z`, metres), its unit orientation (`nx ny nz`) and [`orientation_colour`]
/// (`red green blue`). Opens in MeshLab / Blender / CloudCompare.
///
/// # Errors
/// [`DiffuseError::InvalidInput`] when the lengths differ or a value is not finite;
/// [`DiffuseError::Io`] when the file cannot be written.
pub fn write_field_ply(
    path: &Path,
    positions: &[Vec3],
    orientations: &[Vec3],
) -> Result<(), DiffuseError> {
    if positions.len() != orientations.len() {
        return Err(DiffuseError::InvalidInput(format!(
            "write_field_ply: {} positions but {} orientations",
            positions.len(),
            orientations.len()
        )));
    }
    if let Some(i) =
        (0..positions.len()).find(|&i| !(positions[i].is_finite() && orientations[i].is_finite()))
    {
        return Err(DiffuseError::InvalidInput(format!(
            "write_field_ply: sample {i} has a non-finite position or orientation"
        )));
    }
    let io = |e: std::io::Error| DiffuseError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut w = std::io::BufWriter::new(file);
    write!(
        w,
        "ply\nformat ascii 1.0\ncomment hair-diffuse orientation field\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n\
         property float nx\nproperty float ny\nproperty float nz\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n",
        positions.len()
    )
    .map_err(io)?;
    for (p, o) in positions.iter().zip(orientations) {
        let n = o.normalize_or_zero();
        let [r, g, b] = orientation_colour(n);
        writeln!(
            w,
            "{} {} {} {} {} {} {r} {g} {b}",
            p.x, p.y, p.z, n.x, n.y, n.z
        )
        .map_err(io)?;
    }
    w.flush().map_err(io)
}
