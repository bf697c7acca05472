//! Tolerant "golden image" tests: render procedural geometry and check statistics and regions,
//! not bytes.

use glam::{Affine3A, Vec3};
use hair_mesh::TriMesh;
use hair_render::procedural::{grooved_head, strands_on_head};
use hair_render::shade::{TextureLighting, TextureOptions};
use hair_render::strands::StrandShading;
use hair_render::{
    Camera, RasterOptions, ShadeOptions, StrandOptions, Strands, View, ViewOptions, rasterize,
    rasterize_strands, render_grey, shade_textured, standard_views,
};
use image::RgbImage;

const SIZE: u32 = 256;

fn views(mesh: &TriMesh) -> Vec<View> {
    let (lo, hi) = mesh.bounding_box();
    standard_views(lo, hi, &ViewOptions::default().with_size(SIZE)).unwrap()
}

fn grey(mesh: &TriMesh, cam: &Camera) -> RgbImage {
    render_grey(
        mesh,
        cam,
        &RasterOptions::default(),
        &ShadeOptions::default(),
    )
    .unwrap()
    .1
}

/// Mean |horizontal difference| of grey levels over covered pixels in a window.
fn texture_energy(img: &RgbImage, x0: u32, x1: u32, y0: u32, y1: u32) -> f64 {
    let mut sum = 0.0;
    let mut n = 0;
    for y in y0..y1 {
        for x in x0..x1 {
            let a = img.get_pixel(x, y).0[0] as f64;
            let b = img.get_pixel(x + 1, y).0[0] as f64;
            if a < 250.0 && b < 250.0 {
                sum += (a - b).abs();
                n += 1;
            }
        }
    }
    sum / n.max(1) as f64
}

#[test]
fn grooves_show_in_the_grey_render_and_the_face_stays_smooth() {
    let grooved = grooved_head(120, 240, 24, 0.04);
    let smooth = grooved_head(120, 240, 24, 0.0);
    let v = views(&grooved);
    let (front, back) = (&v[0].camera, &v[2].camera);
    let g_back = grey(&grooved, back);
    let s_back = grey(&smooth, back);
    // Back of the head: a window in the middle.
    let (a, b, c, d) = (SIZE / 2 - 40, SIZE / 2 + 40, SIZE / 2 - 20, SIZE / 2 + 20);
    let eg = texture_energy(&g_back, a, b, c, d);
    let es = texture_energy(&s_back, a, b, c, d);
    eprintln!("back texture energy: grooved {eg:.2}, smooth {es:.2}");
    assert!(eg > 4.0 * es && eg > 1.5, "grooves visible: {eg} vs {es}");
    // Count the dark creases along the centre row: about one per groove in view.
    let y = SIZE / 2;
    let row: Vec<f64> = (0..SIZE)
        .map(|x| g_back.get_pixel(x, y).0[0] as f64)
        .collect();
    let mut dips = 0;
    for x in 3..SIZE as usize - 3 {
        let l = row[x - 3..x].iter().cloned().fold(f64::MIN, f64::max);
        let r = row[x + 1..x + 4].iter().cloned().fold(f64::MIN, f64::max);
        if row[x] < 250.0
            && row[x] + 6.0 < l
            && row[x] + 6.0 < r
            && row[x] <= row[x - 1]
            && row[x] < row[x + 1]
        {
            dips += 1;
        }
    }
    eprintln!("creases on the centre row: {dips}");
    assert!(
        (6..=14).contains(&dips),
        "{dips} creases (24 grooves, about half in view)"
    );
    // The face (front view, lower middle) is smooth in both.
    let g_front = grey(&grooved, front);
    let s_front = grey(&smooth, front);
    let (a, b, c, d) = (SIZE / 2 - 25, SIZE / 2 + 25, SIZE / 2, SIZE / 2 + 40);
    let ef = texture_energy(&g_front, a, b, c, d);
    let sf = texture_energy(&s_front, a, b, c, d);
    assert!(ef < 1.5 * sf + 0.5, "face smooth: {ef} vs {sf}");
    // White background in the corners, mid-grey subject.
    assert_eq!(g_back.get_pixel(2, 2).0, [255, 255, 255]);
    let centre = g_back.get_pixel(SIZE / 2, SIZE / 2).0[0];
    assert!((90..=230).contains(&centre), "{centre}");
}

#[test]
fn renders_are_deterministic_and_move_with_the_scene() {
    let mesh = grooved_head(80, 160, 20, 0.04);
    let v = views(&mesh);
    let cam = v[4].camera;
    let a = grey(&mesh, &cam);
    assert_eq!(a, grey(&mesh, &cam), "byte-identical reruns");
    // Rotate + translate mesh and camera together: the image barely changes.
    let m = Affine3A::from_rotation_translation(
        glam::Quat::from_axis_angle(Vec3::new(1.0, 2.0, 0.5).normalize(), 0.7),
        Vec3::new(0.3, -1.2, 2.0),
    );
    let mut moved = mesh.clone();
    moved.transform(
        |p| m.transform_point3(p),
        Some(&|n: Vec3| m.transform_vector3(n)),
    );
    let mut cam2 = cam;
    cam2.world_from_camera = m * cam.world_from_camera;
    let b = grey(&moved, &cam2);
    let mut diff = 0u64;
    let mut big = 0;
    for (p, q) in a.pixels().zip(b.pixels()) {
        let d = (p.0[0] as i32 - q.0[0] as i32).unsigned_abs() as u64;
        diff += d;
        big += (d > 8) as usize;
    }
    let mean = diff as f64 / (SIZE * SIZE) as f64;
    eprintln!("metamorphic: mean diff {mean:.3}, {big} pixels > 8 levels");
    assert!(mean < 0.5, "{mean}");
    assert!(big < (SIZE * SIZE / 200) as usize, "{big}");
}

#[test]
fn textured_render_uses_vertex_colours_and_textures() {
    let mut mesh = grooved_head(40, 80, 0, 0.0);
    // Red above y = 0, blue below.
    let colors = mesh
        .positions()
        .iter()
        .map(|p| {
            if p.y > 0.0 {
                [1.0, 0.0, 0.0, 1.0]
            } else {
                [0.0, 0.0, 1.0, 1.0]
            }
        })
        .collect();
    mesh.set_colors(colors).unwrap();
    let v = views(&mesh);
    let cam = &v[0].camera;
    let g = rasterize(&mesh, cam, &RasterOptions::default()).unwrap();
    let img = shade_textured(&mesh, cam, &g, &TextureOptions::default()).unwrap();
    let top = img.get_pixel(SIZE / 2, SIZE / 2 - 50).0;
    let bottom = img.get_pixel(SIZE / 2, SIZE / 2 + 50).0;
    assert_eq!(top, [255, 0, 0]);
    assert_eq!(bottom, [0, 0, 255]);
    assert_eq!(img.get_pixel(1, 1).0, [255, 255, 255]);
    let lit = shade_textured(
        &mesh,
        cam,
        &g,
        &TextureOptions::default().with_lighting(TextureLighting::Headlight),
    )
    .unwrap();
    let l = lit.get_pixel(SIZE / 2, SIZE / 2 - 50).0;
    assert!(l[0] > 180 && l[0] < 255 && l[1] == 0, "{l:?}");
    // A texture: u ≥ 0.5 green, else black; UV u = x > 0.
    let (p, t, _) = mesh.clone().into_parts();
    let uvs = p
        .iter()
        .map(|q| glam::Vec2::new(if q.x > 0.0 { 0.75 } else { 0.25 }, 0.5))
        .collect();
    let mut rgba = Vec::new();
    for _y in 0..4 {
        for x in 0..4 {
            rgba.extend_from_slice(if x >= 2 {
                &[0, 255, 0, 255]
            } else {
                &[0, 0, 0, 255]
            });
        }
    }
    let tex = hair_mesh::Texture {
        width: 4,
        height: 4,
        rgba,
    };
    let textured = TriMesh::with_attributes(
        p,
        t,
        hair_mesh::VertexAttributes {
            uvs: Some(uvs),
            texture: Some(tex),
            ..Default::default()
        },
        hair_mesh::Validation::Strict,
    )
    .unwrap()
    .0;
    let img = shade_textured(&textured, cam, &g, &TextureOptions::default()).unwrap();
    // +X is on the image's right in the front view.
    assert_eq!(img.get_pixel(SIZE / 2 + 40, SIZE / 2).0, [0, 255, 0]);
    assert_eq!(img.get_pixel(SIZE / 2 - 40, SIZE / 2).0, [0, 0, 0]);
}

#[test]
fn strand_preview_silhouette_and_orientation() {
    let (points, offsets) = strands_on_head(3000, 40, 3);
    let strands = Strands::new(&points, &offsets).unwrap();
    let head = grooved_head(60, 120, 0, 0.0);
    let (lo, hi) = (Vec3::new(-0.15, -0.2, -0.15), Vec3::new(0.15, 0.15, 0.15));
    let v = standard_views(lo, hi, &ViewOptions::default().with_size(SIZE)).unwrap();
    let back = &v[2].camera;
    let occ = rasterize(&head, back, &RasterOptions::default()).unwrap();
    let img =
        rasterize_strands(&strands, back, Some(&occ.depth), &StrandOptions::default()).unwrap();
    let mask = img.mask(0.5);
    let covered = mask.iter().filter(|&&m| m).count();
    let head_px = occ.covered_count();
    eprintln!("strand pixels {covered}, head pixels {head_px}");
    // The strands cover most of the head's back and hang below it.
    assert!(
        covered as f64 > 0.6 * head_px as f64,
        "{covered} vs {head_px}"
    );
    // Strands flow downward on the back: image orientation mostly vertical.
    let ang = img.orientation_angle();
    let mut vertical = 0usize;
    let mut n = 0usize;
    for (i, a) in ang.iter().enumerate() {
        if mask[i] {
            n += 1;
            vertical += (a.sin().abs() > 0.8) as usize;
        }
    }
    assert!(
        vertical as f64 > 0.8 * n as f64,
        "{vertical} of {n} vertical"
    );
    // Oriented colouring: root → tip runs downward, so the world tangent has y < 0 → green < 0.5.
    let oriented = rasterize_strands(
        &strands,
        back,
        Some(&occ.depth),
        &StrandOptions::default().with_shading(StrandShading::Oriented),
    )
    .unwrap();
    let down = oriented
        .color
        .iter()
        .zip(&mask)
        .filter(|(c, m)| **m && c[1] < 0.5)
        .count();
    assert!(down as f64 > 0.9 * n as f64);
    // Rendering is deterministic.
    assert_eq!(
        img,
        rasterize_strands(&strands, back, Some(&occ.depth), &StrandOptions::default()).unwrap()
    );
}
