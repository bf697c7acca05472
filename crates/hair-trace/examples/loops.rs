//! Counts strands that turn back on themselves in a `.hair` groom (the boundary-sliding loop
//! artifact), with the median strand length.
//!
//! `cargo run --release -p hair-trace --example loops -- strands.hair [window_m] [angle_deg]`
//!
//! A strand **loops** when two of its tangents at most `window` (default 0.04 m) of arc apart
//! differ by more than `angle` (default 135°): it turned back within a few centimetres (hair
//! that gathers or curls turns more slowly). Prints the count, the median length of all strands
//! and of the looping ones, and the first few loop positions (where the turn completes).

use glam::Vec3;

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .expect("usage: loops strands.hair [window_m] [angle_deg]");
    let window: f32 = args
        .next()
        .map_or(0.04, |s| s.parse().expect("window in metres"));
    let angle: f32 = args
        .next()
        .map_or(135.0, |s| s.parse().expect("angle in degrees"));
    let bytes = std::fs::read(&path).expect("read the groom");
    let groom = hair_groom::io::hair::read(&bytes).expect("a .hair groom");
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
    if let Ok(csv) = std::env::var("LOOPS_CSV") {
        let text: String = where_
            .iter()
            .map(|q| format!("{},{},{}\n", q.x, q.y, q.z))
            .collect();
        std::fs::write(csv, text).expect("write LOOPS_CSV");
    }
    for q in where_.iter().take(12) {
        println!("  loop at ({:.3}, {:.3}, {:.3})", q.x, q.y, q.z);
    }
}
