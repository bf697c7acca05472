//! Hair region accuracy against the synth fixtures' vertex-colour truth, with vertex colours,
//! with a baked texture, on soups, and under random similarity transforms.

use crate::common;
use common::*;
use hair_align::{ColourSource, HairRegionOptions, hair_region};

#[test]
fn vertex_colours_give_at_least_97_percent() {
    for style in ["ponytail", "bob"] {
        let full = fixture_full(style);
        let truth = truth(&full);
        let r = hair_region(&full, &HairRegionOptions::default()).expect("region");
        let acc = agreement(&r.hair, &truth);
        let true_share = truth.iter().filter(|t| **t).count() as f64 / truth.len() as f64;
        eprintln!(
            "{style}: accuracy {acc:.4}, share {:.3} (truth {true_share:.3}), components {} (kept {})",
            r.share, r.components, r.kept_components
        );
        assert_eq!(r.source, ColourSource::VertexColours);
        assert!(acc >= 0.97, "{style}: {acc}");
        assert!((r.share - true_share).abs() < 0.03);
    }
}

#[test]
fn baked_texture_gives_the_same_labels() {
    for style in ["ponytail", "bob"] {
        let full = fixture_full(style);
        let truth = truth(&full);
        let tex = bake_texture(&full);
        assert!(tex.colors().is_none());
        let r = hair_region(&tex, &HairRegionOptions::default()).expect("region");
        let acc = agreement(&r.hair, &truth);
        eprintln!("{style} textured: accuracy {acc:.4}");
        assert_eq!(r.source, ColourSource::Texture);
        assert!(acc >= 0.97, "{style}: {acc}");
        let rv = hair_region(&full, &HairRegionOptions::default()).expect("region");
        assert!(agreement(&r.hair, &rv.hair) > 0.999);
    }
}

#[test]
fn soups_give_the_same_accuracy() {
    for style in ["ponytail", "bob"] {
        let full = fixture_full(style);
        let s = soup(&full, 5, 6, 0.01);
        assert!(
            s.vertex_count() > 2 * full.vertex_count(),
            "duplicated vertices"
        );
        let truth = truth(&s);
        let r = hair_region(&s, &HairRegionOptions::default()).expect("region");
        let acc = agreement(&r.hair, &truth);
        eprintln!(
            "{style} soup: accuracy {acc:.4}, components {}",
            r.components
        );
        assert!(acc >= 0.97, "{style}: {acc}");
    }
}

#[test]
fn invariant_under_random_similarities() {
    let full = fixture_full("ponytail");
    let base = hair_region(&full, &HairRegionOptions::default()).expect("region");
    for seed in 0..5 {
        let moved = random_similarity(seed).apply_mesh(&full);
        let r = hair_region(&moved, &HairRegionOptions::default()).expect("region");
        let a = agreement(&r.hair, &base.hair);
        assert!(a > 0.995, "seed {seed}: {a}");
    }
}

#[test]
fn hair_coloured_speckles_on_the_face_are_dropped() {
    let full = fixture_full("ponytail");
    let truth = truth(&full);
    // Paint a patch (1.5 cm radius) on the cheek hair-coloured: a small hair component inside
    // skin.
    let p = full.positions();
    let target = glam::Vec3::new(0.05, 0.69, 0.11);
    let cheek = (0..p.len())
        .filter(|&i| !truth[i])
        .min_by(|&a, &b| {
            (p[a] - target)
                .length()
                .total_cmp(&(p[b] - target).length())
        })
        .map(|i| p[i])
        .expect("skin");
    let mut cols = full.colors().expect("colours").to_vec();
    let mut painted = 0;
    for (i, c) in cols.iter_mut().enumerate() {
        if (p[i] - cheek).length() < 0.015 && !truth[i] {
            *c = hair_synth::envelope::HAIR_COLOR;
            painted += 1;
        }
    }
    assert!(painted > 0, "the patch lies on the skin");
    let mut m = full.clone();
    m.set_colors(cols).expect("colours");
    let r = hair_region(&m, &HairRegionOptions::default()).expect("region");
    assert!(agreement(&r.hair, &truth) >= 0.999, "speckle kept");
    assert!(r.components > r.kept_components);
    // With every component kept the speckle comes back.
    let all = hair_region(
        &m,
        &HairRegionOptions::default().with_min_component_share(0.0),
    )
    .expect("region");
    let wrong = all.hair.iter().zip(&truth).filter(|(a, b)| a != b).count();
    assert!(wrong >= painted, "{wrong} < {painted}");
}

#[test]
fn garbage_options_do_not_panic() {
    let full = fixture_full("bob");
    for o in [
        HairRegionOptions::default().with_top_fraction(f32::NAN),
        HairRegionOptions::default().with_front_fraction(-1.0),
        HairRegionOptions::default().with_weld_relative(f32::INFINITY),
        HairRegionOptions::default().with_min_separation(10.0),
    ] {
        let _ = hair_region(&full, &o);
    }
}
