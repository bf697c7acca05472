//! Procedural grooms shared by the integration tests.
#![allow(dead_code)]

use glam::Vec3;
use hair_groom::{Groom, GroomParts};
use hair_render::procedural::{strands_on_head, unit_hash};

/// `n` strands of 40 points over the procedural head.
pub fn head_groom(n: usize, seed: u64) -> Groom {
    let (p, o) = strands_on_head(n, 40, seed);
    Groom::new(GroomParts::from_points(p, o)).expect("procedural groom is valid")
}

/// A fixed unit direction per strand, hashed from `seed`.
pub fn strand_dir(seed: u64, s: usize) -> Vec3 {
    let z = 2.0 * unit_hash(seed, 2 * s as u64) - 1.0;
    let phi = std::f32::consts::TAU * unit_hash(seed, 2 * s as u64 + 1);
    let r = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Every strand translated rigidly by `amount · strand_dir(seed, s)` (metres).
pub fn jittered(g: &Groom, amount: f32, seed: u64) -> Groom {
    let mut pts = g.points().to_vec();
    let off = g.offsets();
    for s in 0..g.strand_count() {
        let d = strand_dir(seed, s) * amount;
        for p in &mut pts[off[s]..off[s + 1]] {
            *p += d;
        }
    }
    g.with_points(pts).expect("same layout")
}

/// The groom with the strands whose index `s % 100 < percent` reversed (tip ↔ root).
pub fn flipped(g: &Groom, percent: usize) -> Groom {
    let mut pts = g.points().to_vec();
    let off = g.offsets();
    for s in 0..g.strand_count() {
        if s % 100 < percent {
            pts[off[s]..off[s + 1]].reverse();
        }
    }
    g.with_points(pts).expect("same layout")
}
