//! The previews (`output::strand_contact_sheet`'s views, `output::turntable_png`): the bundled
//! head is drawn in skin grey where the bust projects, strands take the groom's colours and
//! strands behind the head are hidden; the turntable decodes back to its frame count and size.

use glam::Vec3;
use hairgen::BustTemplate;
use hairgen::groom::{Groom, GroomParts};
use hairgen::render::{PreviewOptions, Strands, ViewOptions, frame_points, render_preview};

/// Vertical strands of `color` in a 10 cm wide curtain at depth `z`, from y = 0.82 to 0.66
/// (the bust's head spans y 0.43–0.85, z −0.06–0.17).
fn curtain(z: f32, color: Vec3) -> Groom {
    let strands: Vec<Vec<Vec3>> = (0..60)
        .map(|i| {
            let x = -0.05 + 0.1 * i as f32 / 59.0;
            (0..20)
                .map(|k| Vec3::new(x, 0.82 - 0.16 * k as f32 / 19.0, z))
                .collect()
        })
        .collect();
    let g = Groom::from_polylines(strands).unwrap();
    let mut parts: GroomParts = g.into_parts();
    parts.point_color = Some(vec![color; parts.points.len()]);
    Groom::new(parts).unwrap()
}

fn preview(groom: &Groom, bust: &BustTemplate) -> (hairgen::render::GroomPreview, usize) {
    let view = frame_points(
        "front",
        bust.mesh.positions(),
        Vec3::Z,
        &ViewOptions::default().with_size(128),
    )
    .unwrap();
    let s = Strands::new(groom.points(), groom.offsets())
        .unwrap()
        .with_colors(groom.point_colors().unwrap())
        .unwrap();
    let p = render_preview(
        &s,
        Some(&bust.mesh),
        &view.camera,
        &PreviewOptions::default(),
    )
    .unwrap();
    (p, view.camera.width as usize)
}

#[test]
fn the_head_shows_in_skin_grey_and_hides_the_strands_behind_it() {
    let bust = BustTemplate::bundled().unwrap();
    let red = Vec3::new(0.45, 0.06, 0.02);
    // Behind the back of the head: every strand pixel would lie on the head's silhouette.
    let (behind, _) = preview(&curtain(-0.09, red), &bust);
    let head_px = behind.head.iter().filter(|&&h| h).count();
    assert!(head_px > 128 * 128 / 8, "{head_px} head pixels");
    assert_eq!(behind.hair.iter().filter(|&&a| a > 0.0).count(), 0);
    let bg = PreviewOptions::default()
        .background
        .map(hairgen::render::shade::linear_to_srgb8);
    let mut grey = 0;
    for (i, p) in behind.image.pixels().enumerate() {
        if behind.head[i] {
            let [r, g, b] = p.0;
            assert!(p.0 != bg, "head pixel {i} is background");
            // Skin grey: nearly neutral, slightly warm.
            assert!(r >= b && r - b < 30 && r.abs_diff(g) < 20, "{:?}", p.0);
            grey += 1;
        }
    }
    assert_eq!(grey, head_px);
    // In front of the face: the strands show over the head, in the groom's colour.
    let (front, w) = preview(&curtain(0.19, red), &bust);
    let hair: Vec<usize> = (0..front.hair.len())
        .filter(|&i| front.hair[i] > 0.9)
        .collect();
    assert!(hair.len() > 500, "{} hair pixels", hair.len());
    for &i in &hair {
        let [r, g, b] = front.image.get_pixel((i % w) as u32, (i / w) as u32).0;
        assert!(
            r > g && g >= b && r > 2 * b,
            "hair pixel {i}: {:?}",
            [r, g, b]
        );
    }
}

#[test]
fn the_turntable_is_an_apng_with_one_frame_per_step() {
    use image::AnimationDecoder;
    let bust = BustTemplate::bundled().unwrap();
    let groom = curtain(0.19, Vec3::new(0.3, 0.2, 0.1));
    let bytes = hairgen::output::turntable_png(&groom, Some(&bust.mesh), 6, 64).unwrap();
    let dec = image::codecs::png::PngDecoder::new(std::io::Cursor::new(&bytes)).unwrap();
    assert!(dec.is_apng().unwrap());
    let frames = dec.apng().unwrap().into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), 6);
    for f in &frames {
        assert_eq!(f.buffer().dimensions(), (64, 64));
    }
    // The head turns: the first (front) and the fourth (back) frame differ.
    assert!(frames[0].buffer() != frames[3].buffer());
    assert!(hairgen::output::turntable_png(&groom, Some(&bust.mesh), 0, 64).is_err());
}
