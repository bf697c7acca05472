//! Strands that turn back on themselves in a `.hair` groom (the boundary-sliding loop artefact),
//! with the median strand length.
//!
//! ```text
//! cargo xtask lab trace-loops --help
//! cargo xtask lab trace-loops --groom strands.hair --window 0.04 --angle 135 --csv loops.csv
//! ```
//! A strand **loops** when two of its tangents at most `--window` of arc apart differ by more
//! than `--angle`: it turned back within a few centimetres (hair that gathers or curls turns
//! more slowly). Prints the count, the median length of all strands and of the looping ones, and
//! the first few loop positions (where the turn completes); `--csv` writes every loop position.

use std::path::PathBuf;

use glam::Vec3;

/// Flags.
#[derive(clap::Args)]
pub struct Args {
    /// The groom to inspect (a `.hair` file).
    #[arg(long)]
    groom: PathBuf,
    /// Arc-length window of a turn (metres).
    #[arg(long, default_value_t = 0.04)]
    window: f32,
    /// Turn angle above which a strand loops (degrees).
    #[arg(long, default_value_t = 135.0)]
    angle: f32,
    /// Writes every loop position as `x,y,z` lines (metres) to this file.
    #[arg(long)]
    csv: Option<PathBuf>,
}

/// Runs the experiment.
pub fn run(a: Args) -> Result<(), String> {
    let path = a.groom.display();
    let (window, angle) = (a.window, a.angle);
    let bytes = std::fs::read(&a.groom).map_err(|e| format!("--groom {path}: {e}"))?;
    let groom = hair_groom::io::hair::read(&bytes).map_err(|e| format!("--groom {path}: {e}"))?;
    let cos_max = angle.to_radians().cos();
    let mut lengths = Vec::new();
    let mut loop_lengths = Vec::new();
    let mut where_ = Vec::new();
    for s in groom.strands() {
        let p = s.points;
        let mut arc = vec![0.0f32; p.len()];
        for i in 1..p.len() {
            arc[i] = arc[i - 1] + p[i].distance(p[i - 1]);
        }
        lengths.push(*arc.last().unwrap_or(&0.0));
        let tangents: Vec<Vec3> = p
            .windows(2)
            .map(|w| (w[1] - w[0]).normalize_or_zero())
            .collect();
        let mut hit = None;
        'outer: for i in 0..tangents.len() {
            for j in i + 1..tangents.len() {
                if arc[j] - arc[i] > window {
                    break;
                }
                if tangents[i].dot(tangents[j]) < cos_max {
                    hit = Some(p[j]);
                    break 'outer;
                }
            }
        }
        if let Some(q) = hit {
            loop_lengths.push(*arc.last().unwrap_or(&0.0));
            where_.push(q);
        }
    }
    let median = |v: &mut Vec<f32>| {
        v.sort_by(f32::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    println!(
        "{path}: {} strands, median length {:.1} mm; looping (turn > {angle}° within {:.0} mm): {} (median length {:.1} mm)",
        lengths.len(),
        1e3 * median(&mut lengths),
        1e3 * window,
        loop_lengths.len(),
        1e3 * median(&mut loop_lengths)
    );
    if let Some(csv) = &a.csv {
        let text: String = where_
            .iter()
            .map(|q| format!("{},{},{}\n", q.x, q.y, q.z))
            .collect();
        std::fs::write(csv, text).map_err(|e| format!("--csv {}: {e}", csv.display()))?;
    }
    for q in where_.iter().take(12) {
        println!("  loop at ({:.3}, {:.3}, {:.3})", q.x, q.y, q.z);
    }
    Ok(())
}
