//! The styles that change the head's outline ([`Style::EXTRA`]) at the small fixture size:
//! deterministic, rooted on the scalp, outside the bust, and each with the shape it promises,
//! measured: spiky hair rises steeply, coily hair is a wide volume of coils of the asked
//! period, face locks hang beside the cheeks and on below the chin.

use std::sync::OnceLock;

use glam::Vec3;
use hair_synth::{Bust, Style, SynthCase, SynthOptions, generate_with_bust, polyline_tangents};

fn bust() -> &'static Bust {
    static B: OnceLock<Bust> = OnceLock::new();
    B.get_or_init(|| {
        let o = SynthOptions::default();
        Bust::load(&o.bust_dir, o.collision_voxel).expect("bundled bust loads")
    })
}

fn small() -> SynthOptions {
    SynthOptions::small().with_build_inputs(false)
}

/// The small groom of `style`, generated once per test binary.
fn case(style: Style) -> &'static SynthCase {
    static CASES: [OnceLock<SynthCase>; 3] = [const { OnceLock::new() }; 3];
    let k = Style::EXTRA
        .iter()
        .position(|s| *s == style)
        .expect("a style of Style::EXTRA");
    CASES[k].get_or_init(|| generate_with_bust(style, bust(), &small()).expect("generates"))
}

fn strands(case: &SynthCase) -> impl Iterator<Item = &[Vec3]> {
    let pts = case.groom.points();
    case.groom
        .offsets()
        .windows(2)
        .map(move |w| &pts[w[0]..w[1]])
}

#[test]
fn extra_styles_are_deterministic_rooted_and_outside_the_bust() {
    for style in Style::EXTRA {
        let c = case(style);
        assert_eq!(c.groom.strand_count(), 1600, "{style:?}");
        assert_eq!(c.regions.len(), c.groom.point_count(), "{style:?}");
        let again = generate_with_bust(style, bust(), &small()).expect("generates");
        assert_eq!(again.groom.points(), c.groom.points(), "{style:?}");
        assert_eq!(again.groom.offsets(), c.groom.offsets(), "{style:?}");
        let other = generate_with_bust(style, bust(), &small().with_seed(8)).expect("generates");
        assert_ne!(other.groom.points(), c.groom.points(), "{style:?}");
        let mut worst = 0.0f32;
        for s in strands(c) {
            assert!(s.len() >= 3, "{style:?}: strand of {} points", s.len());
            worst = worst.max(bust().scalp_query.closest_point(s[0]).distance);
        }
        assert!(worst <= 0.001, "{style:?}: a root {worst} m from the scalp");
        let inside = bust().query.are_inside(c.groom.points());
        let n = inside.iter().filter(|&&b| b).count();
        assert_eq!(n, 0, "{style:?}: {n} points inside the bust");
        assert!(c.tie_index.iter().all(Option::is_none), "{style:?}");
        assert_eq!(
            c.parting.is_some(),
            style == Style::FaceLocks,
            "{style:?}: parting"
        );
    }
}

/// Per strand: the largest rise above the root (+Y) over the points within arc length `within`.
fn rises(case: &SynthCase, within: f32) -> Vec<f32> {
    strands(case)
        .map(|s| {
            let mut arc = 0.0f32;
            let mut best = 0.0f32;
            for w in s.windows(2) {
                arc += (w[1] - w[0]).length();
                if arc > within {
                    break;
                }
                best = best.max(w[1].y - s[0].y);
            }
            best
        })
        .collect()
}

#[test]
fn spiky_strands_rise_steeply_to_a_tall_jagged_top() {
    let c = case(Style::Spiky);
    let b = bust();
    let r = rises(c, 0.05);
    let steep = r.iter().filter(|&&d| d >= 0.03).count() as f32 / r.len() as f32;
    println!(
        "spiky: {:.1} % of strands rise ≥ 3 cm in their first 5 cm",
        100.0 * steep
    );
    assert!(steep >= 0.40, "{steep}");
    // Lengths 3–8 cm.
    let lengths: Vec<f32> = strands(c)
        .map(|s| s.windows(2).map(|w| (w[1] - w[0]).length()).sum())
        .collect();
    let max_len = lengths.iter().copied().fold(0.0f32, f32::max);
    let min_len = lengths.iter().copied().fold(f32::INFINITY, f32::min);
    let short = lengths.iter().filter(|&&l| l < 0.0295).count();
    println!("spiky: strand lengths {min_len:.3}–{max_len:.3} m, {short} under 3 cm");
    assert!(
        short == 0 && max_len <= 0.085,
        "{short} under 3 cm, max {max_len}"
    );
    // The top outline seen from the front stands well above the scalp and is jagged, where a
    // smooth crop's is a single dome.
    let (top, jag) = top_outline(c);
    let crop = generate_with_bust(Style::ShortCrop, b, &small()).expect("generates");
    let (crop_top, crop_jag) = top_outline(&crop);
    println!(
        "spiky: top {:.3} m above the scalp, outline jaggedness {jag:.3} m (short crop: {:.3} m, {crop_jag:.3} m)",
        top - b.top,
        crop_top - b.top
    );
    assert!(top - b.top >= 0.06, "{}", top - b.top);
    assert!(jag >= 0.02 && crop_jag <= 0.005, "{jag} vs {crop_jag}");
}

/// The top outline of a groom seen from the front, from the highest points `yᵢ` of 1 cm columns
/// across the head (`x` within ±8 cm of the head centre): its highest point and its jaggedness,
/// the total variation beyond that of a single dome, `Σ|yᵢ₊₁ − yᵢ| − (2 max yᵢ − y₀ − y_last)`
/// (twice the summed depth of its dips; 0 for a dome), both in metres.
fn top_outline(case: &SynthCase) -> (f32, f32) {
    let cx = bust().head_centre.x;
    let cols: Vec<f32> = (0..16)
        .filter_map(|i| {
            let x0 = cx - 0.08 + 0.01 * i as f32;
            case.groom
                .points()
                .iter()
                .filter(|p| p.x >= x0 && p.x < x0 + 0.01)
                .map(|p| p.y)
                .reduce(f32::max)
        })
        .collect();
    assert!(
        cols.len() >= 12,
        "{} columns hold strand points",
        cols.len()
    );
    let top = cols.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let variation: f32 = cols.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
    let dome = 2.0 * top - cols[0] - cols[cols.len() - 1];
    (top, variation - dome)
}

/// Largest `|x − x_head|` of `points` within 1.5 cm of eye height.
fn half_width_at_eyes(points: impl Iterator<Item = Vec3>) -> f32 {
    let b = bust();
    points
        .filter(|p| (p.y - b.mid_eye.y).abs() < 0.015)
        .map(|p| (p.x - b.head_centre.x).abs())
        .fold(0.0, f32::max)
}

/// Per strand with enough coil: the helix pitch, from the tangent autocorrelation
/// `C(k) = mean_j tⱼ·tⱼ₊ₖ` (the first maximum after the first minimum, parabolic refinement,
/// gives the samples per turn `P`) and the mean chord `|pⱼ₊P − pⱼ|` between points one turn
/// apart (linear in the fractional lag).
fn coil_pitches(case: &SynthCase) -> Vec<f32> {
    strands(case)
        .filter_map(|s| {
            // Skip the coil's ramp at the root.
            let s = s.get(20..)?;
            if s.len() < 40 {
                return None;
            }
            let t = polyline_tangents(s);
            let corr = |k: usize| -> f32 {
                let n = t.len() - k;
                (0..n).map(|j| t[j].dot(t[j + k])).sum::<f32>() / n as f32
            };
            let c: Vec<f32> = (0..=20).map(corr).collect();
            let kmin = (1..20).find(|&k| c[k] <= c[k - 1] && c[k] <= c[k + 1])?;
            let kmax = (kmin + 1..20).find(|&k| c[k] >= c[k - 1] && c[k] >= c[k + 1])?;
            let (a, b0, d) = (c[kmax - 1], c[kmax], c[kmax + 1]);
            let den = a - 2.0 * b0 + d;
            let frac = if den.abs() > 1e-9 {
                (0.5 * (a - d) / den).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            let lag = kmax as f32 + frac;
            let chord = |k: usize| -> f32 {
                let n = s.len() - k;
                (0..n).map(|j| (s[j + k] - s[j]).length()).sum::<f32>() / n as f32
            };
            let (k0, f) = (lag.floor() as usize, lag.fract());
            Some(chord(k0) * (1.0 - f) + chord(k0 + 1) * f)
        })
        .collect()
}

#[test]
fn coily_volume_is_wide_and_its_coils_have_the_asked_period() {
    let c = case(Style::Coily);
    let b = bust();
    let env = hair_synth::envelope::build(c, b, &SynthOptions::small()).expect("envelope");
    let hair = env
        .mesh
        .positions()
        .iter()
        .zip(&env.hair_vertex)
        .filter(|(_, h)| **h)
        .map(|(p, _)| *p);
    let env_w = half_width_at_eyes(hair);
    let bust_w = half_width_at_eyes(b.mesh.positions().iter().copied());
    println!(
        "coily: envelope half-width at eye height {env_w:.3} m, bust {bust_w:.3} m ({:.2}×), {} faces",
        env_w / bust_w,
        env.mesh.face_count()
    );
    assert!(env_w >= 1.5 * bust_w, "{env_w} vs {bust_w}");
    // The volume reaches well above and behind the head too.
    let pts = c.groom.points();
    let above = pts.iter().map(|p| p.y).fold(f32::NEG_INFINITY, f32::max) - b.top;
    let (blo, _) = b.scalp.bounding_box();
    let behind = blo.z - pts.iter().map(|p| p.z).fold(f32::INFINITY, f32::min);
    println!("coily: {above:.3} m above the scalp's top, {behind:.3} m behind its back");
    assert!(above >= 0.08 && behind >= 0.08, "{above} {behind}");
    let pitches = coil_pitches(c);
    let mean = pitches.iter().sum::<f32>() / pitches.len() as f32;
    let want = c.params.curl_period;
    println!(
        "coily: mean coil period {:.2} mm over {} strands (parameter {:.2} mm)",
        mean * 1e3,
        pitches.len(),
        want * 1e3
    );
    assert!(
        pitches.len() * 2 > c.groom.strand_count(),
        "{}",
        pitches.len()
    );
    assert!((mean / want - 1.0).abs() <= 0.2, "{mean} vs {want}");
}

#[test]
fn face_locks_pass_beside_the_cheeks_and_fall_below_the_chin() {
    let c = case(Style::FaceLocks);
    let b = bust();
    let cx = b.head_centre.x;
    // The cheek region of the bust: in front of the ears, below the eyes, above the chin, on
    // the side of the face (not the nose and mouth).
    let cheek = |p: Vec3| {
        p.y < b.mid_eye.y - 0.01 && p.y > b.chin.y + 0.015 && p.z > 0.06 && (p.x - cx).abs() > 0.04
    };
    let mut framing = 0usize;
    let mut in_front = 0usize;
    let mut closest = f32::INFINITY;
    for s in strands(c) {
        let near = s.iter().any(|&p| {
            if !(p.y < b.mid_eye.y && p.y > b.chin.y && p.z > 0.04) {
                return false;
            }
            let q = b.query.closest_point(p);
            if cheek(q.point) {
                closest = closest.min(q.distance);
            }
            q.distance <= 0.02 && cheek(q.point)
        });
        let below = s.iter().any(|p| p.y < b.chin.y - 0.03);
        if near && below {
            framing += 1;
            // Below the shoulders' top the lock lies in front of them.
            let low: Vec<&Vec3> = s.iter().filter(|p| p.y < 0.55).collect();
            if !low.is_empty() && low.iter().all(|p| p.z > 0.06) {
                in_front += 1;
            }
        }
    }
    let n = c.groom.strand_count();
    println!(
        "face_locks: {framing} of {n} strands pass within 2 cm of the cheeks and go on below the chin \
         ({in_front} of them in front of the shoulders); closest approach {closest:.4} m"
    );
    assert!(framing * 20 >= n, "{framing} of {n}");
    assert!(in_front * 10 >= framing * 7, "{in_front} of {framing}");
    // The rest falls down the back.
    let back = strands(c)
        .filter(|s| s.last().is_some_and(|p| p.z < 0.0 && p.y < 0.55))
        .count();
    println!("face_locks: {back} strands end behind the shoulders");
    assert!(back * 3 >= n, "{back} of {n}");
}
