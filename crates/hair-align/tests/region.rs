//! Hair region accuracy against the synth fixtures' vertex-colour truth, with vertex colours,
//! with a baked texture, on soups, and under random similarity transforms.

mod common;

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
