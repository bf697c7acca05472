//! What image-to-3D tools write in glTF, read back with asserted numbers: base-colour factors
//! next to textures, `KHR_texture_transform`, several textures merged into an atlas, WebP
//! images, COLOR_0 layouts and node hierarchies, Draco and meshopt compression (fixtures in
//! `tests/data`, see its README), and bad input in each of these paths.

use std::collections::HashMap;

use glam::{Quat, Vec2, Vec3};
use hair_mesh::io::{self, IoError};
use hair_mesh::{Texture, TriMesh, Validation};
use serde_json::{Value, json};

// ---------------------------------------------------------------------------------------------
// A small GLB builder: JSON by hand, one BIN buffer.

#[derive(Default)]
struct Glb {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Glb {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }
    fn accessor(
        &mut self,
        bytes: &[u8],
        component: u32,
        count: usize,
        ty: &str,
        norm: bool,
    ) -> usize {
        let v = self.view(bytes);
        self.accessors.push(
            json!({"bufferView": v, "componentType": component, "count": count,
            "type": ty, "normalized": norm}),
        );
        self.accessors.len() - 1
    }
    fn floats(&mut self, data: &[f32], ty: &str, dims: usize) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.accessor(&bytes, 5126, data.len() / dims, ty, false)
    }
    fn vec3(&mut self, p: &[[f32; 3]]) -> usize {
        self.floats(p.as_flattened(), "VEC3", 3)
    }
    fn vec2(&mut self, p: &[[f32; 2]]) -> usize {
        self.floats(p.as_flattened(), "VEC2", 2)
    }
    fn indices(&mut self, idx: &[u32]) -> usize {
        let bytes: Vec<u8> = idx.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.accessor(&bytes, 5125, idx.len(), "SCALAR", false)
    }
    fn png(&mut self, tex: &Texture) -> Value {
        let mut out = Vec::new();
        image::RgbaImage::from_raw(tex.width, tex.height, tex.rgba.clone())
            .unwrap()
            .write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
            .unwrap();
        let v = self.view(&out);
        json!({"bufferView": v, "mimeType": "image/png"})
    }
    fn webp(&mut self, tex: &Texture) -> Value {
        let mut out = Vec::new();
        image::RgbaImage::from_raw(tex.width, tex.height, tex.rgba.clone())
            .unwrap()
            .write_to(
                &mut std::io::Cursor::new(&mut out),
                image::ImageFormat::WebP,
            )
            .unwrap();
        let v = self.view(&out);
        json!({"bufferView": v, "mimeType": "image/webp"})
    }
    /// A unit quad in the z = 0 plane at `x0` (4 vertices, 2 triangles) with `uvs`; returns
    /// its attributes object and index accessor.
    fn quad(&mut self, x0: f32, uvs: Option<[[f32; 2]; 4]>) -> (Value, usize) {
        let p = [
            [x0, 0., 0.],
            [x0 + 1., 0., 0.],
            [x0 + 1., 1., 0.],
            [x0, 1., 0.],
        ];
        let pos = self.vec3(&p);
        let mut attrs = json!({"POSITION": pos});
        if let Some(uvs) = uvs {
            attrs["TEXCOORD_0"] = json!(self.vec2(&uvs));
        }
        (attrs, self.indices(&[0, 1, 2, 0, 2, 3]))
    }
    /// The GLB bytes of `doc` plus the accumulated buffer views and accessors.
    fn finish(mut self, mut doc: Value) -> Vec<u8> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        doc["asset"] = json!({"version": "2.0"});
        doc["buffers"] = json!([{"byteLength": self.bin.len()}]);
        doc["bufferViews"] = Value::Array(self.views);
        doc["accessors"] = Value::Array(self.accessors);
        glb_of(&doc, &self.bin)
    }
}

fn glb_of(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut j = serde_json::to_vec(doc).unwrap();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}

/// Splits a GLB into its JSON and BIN chunk.
fn split(glb: &[u8]) -> (Value, Vec<u8>) {
    let n = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let doc = serde_json::from_slice(&glb[20..20 + n]).unwrap();
    (doc, glb[20 + n + 8..].to_vec())
}

fn read(glb: &[u8]) -> TriMesh {
    io::read_gltf_from_slice(glb, Validation::Strict).unwrap().0
}

fn read_err(glb: &[u8]) -> IoError {
    io::read_gltf_from_slice(glb, Validation::Strict).unwrap_err()
}

/// A `w × h` texture whose texel (x, y) is `(40x + 10, 40y + 10, 7(x + y) + 100, 255)`.
fn gradient(w: u32, h: u32) -> Texture {
    let mut rgba = Vec::new();
    for y in 0..h {
        for x in 0..w {
            rgba.extend_from_slice(&[
                (40 * x + 10) as u8,
                (40 * y + 10) as u8,
                (7 * (x + y) + 100) as u8,
                255,
            ]);
        }
    }
    Texture {
        width: w,
        height: h,
        rgba,
    }
}

fn texel(t: &Texture, x: u32, y: u32) -> [f32; 4] {
    let i = ((y * t.width + x) * 4) as usize;
    std::array::from_fn(|k| t.rgba[i + k] as f32 / 255.0)
}

fn srgb_to_linear(s: f32) -> f32 {
    if s <= 0.04045 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

fn linear_to_srgb(l: f32) -> f32 {
    if l <= 0.003_130_8 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

fn assert_close(a: [f32; 4], b: [f32; 4], tol: f32, what: &str) {
    for k in 0..4 {
        assert!((a[k] - b[k]).abs() <= tol, "{what}: {a:?} vs {b:?}");
    }
}

/// The colour the mesh texture gives vertex `v`.
fn sampled(m: &TriMesh, v: usize) -> [f32; 4] {
    m.texture().unwrap().sample(m.uvs().unwrap()[v])
}

const ONE_LEVEL: f32 = 1.0 / 255.0;

// ---------------------------------------------------------------------------------------------
// baseColorFactor

/// Texel centres of a 2×2 texture, in glTF UVs (v down), one per quad corner.
const CENTRES_2X2: [[f32; 2]; 4] = [[0.25, 0.75], [0.75, 0.75], [0.75, 0.25], [0.25, 0.25]];

/// Hair: a quad textured with a 2×2 gradient under factor `hair_factor`; skin: an untextured
/// quad with factor (0.8, 0.5, 0.4, 1), optionally with a COLOR_0.
fn hair_and_skin(hair_factor: [f32; 4], skin_color0: Option<[f32; 4]>) -> (Vec<u8>, Texture) {
    let tex = gradient(2, 2);
    let mut g = Glb::default();
    let image = g.png(&tex);
    let (hair, hair_idx) = g.quad(0.0, Some(CENTRES_2X2));
    let (mut skin, skin_idx) = g.quad(2.0, None);
    if let Some(c) = skin_color0 {
        skin["COLOR_0"] = json!(g.floats(&c.repeat(4), "VEC4", 4));
    }
    let doc = json!({
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "images": [image], "textures": [{"source": 0}],
        "materials": [
            {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "baseColorFactor": hair_factor}},
            {"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.5, 0.4, 1.0]}}
        ],
        "meshes": [{"primitives": [
            {"attributes": hair, "indices": hair_idx, "material": 0},
            {"attributes": skin, "indices": skin_idx, "material": 1}
        ]}]
    });
    (g.finish(doc), tex)
}

#[test]
fn textured_hair_and_factor_only_skin_keep_their_colours() {
    let factor = [1.0, 0.5, 1.0, 1.0];
    let (glb, tex) = hair_and_skin(factor, None);
    let m = read(&glb);
    assert_eq!(m.vertex_count(), 8);
    // No COLOR_0 anywhere: colour is in the texture alone (an atlas of the hair image and a
    // solid skin tile), as hair-align and the renderer read it.
    assert!(m.colors().is_none());
    let corner_texel = [(0, 1), (1, 1), (1, 0), (0, 0)];
    for (v, &(x, y)) in corner_texel.iter().enumerate() {
        let t = texel(&tex, x, y);
        let want = [
            linear_to_srgb(srgb_to_linear(t[0]) * factor[0]),
            linear_to_srgb(srgb_to_linear(t[1]) * factor[1]),
            linear_to_srgb(srgb_to_linear(t[2]) * factor[2]),
            1.0,
        ];
        assert_close(sampled(&m, v), want, ONE_LEVEL, &format!("hair vertex {v}"));
    }
    // sRGB of the linear skin factor (0.8, 0.5, 0.4): 231, 188, 170.
    let skin = [231.0 / 255.0, 188.0 / 255.0, 170.0 / 255.0, 1.0];
    for v in 4..8 {
        assert_close(sampled(&m, v), skin, ONE_LEVEL, &format!("skin vertex {v}"));
    }
}

/// A texture whose `mimeType` does not match its bytes (Hunyuan3D 2.1 labels its images so):
/// the bytes decide, and the mesh reads exactly as with the right label.
#[test]
fn a_mislabelled_texture_is_decoded_by_its_bytes() {
    let (glb, _) = hair_and_skin([1.0; 4], None);
    let (mut doc, bin) = split(&glb);
    assert_eq!(doc["images"][0]["mimeType"], "image/png");
    doc["images"][0]["mimeType"] = json!("image/jpeg");
    let m = read(&glb_of(&doc, &bin));
    let want = read(&glb);
    assert_eq!(m.texture(), want.texture());
    assert_eq!(m.uvs(), want.uvs());
}

#[test]
fn with_color0_vertex_colours_carry_the_whole_base_colour() {
    let factor = [1.0, 0.5, 1.0, 1.0];
    let (glb, tex) = hair_and_skin(factor, Some([0.5, 1.0, 1.0, 1.0]));
    let m = read(&glb);
    let c = m.colors().unwrap();
    let corner_texel = [(0, 1), (1, 1), (1, 0), (0, 0)];
    for (v, &(x, y)) in corner_texel.iter().enumerate() {
        let t = texel(&tex, x, y);
        let want = [0, 1, 2].map(|k| srgb_to_linear(t[k]) * factor[k]);
        assert_close(c[v], [want[0], want[1], want[2], 1.0], 1e-5, "hair");
    }
    // COLOR_0 × factor = (0.5·0.8, 0.5, 0.4).
    for cv in &c[4..8] {
        assert_close(*cv, [0.4, 0.5, 0.4, 1.0], 1e-6, "skin");
    }
    // The texture still renders both.
    assert_close(
        sampled(&m, 5),
        [231.0, 188.0, 170.0, 255.0].map(|x| x / 255.0),
        ONE_LEVEL,
        "skin tile",
    );
}

#[test]
fn untextured_factors_become_vertex_colours_and_one_texture_keeps_its_size() {
    let mut g = Glb::default();
    let (a, ai) = g.quad(0.0, None);
    let (b, bi) = g.quad(2.0, None);
    let doc = json!({
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.3, 0.4, 0.5]}}],
        "meshes": [{"primitives": [
            {"attributes": a, "indices": ai, "material": 0},
            {"attributes": b, "indices": bi}
        ]}]
    });
    let m = read(&g.finish(doc));
    assert!(m.texture().is_none());
    let c = m.colors().unwrap();
    assert_eq!(c[0], [0.2, 0.3, 0.4, 0.5]);
    assert_eq!(c[7], [1.0; 4]); // glTF's default material is white

    // One textured primitive with a factor: the texture keeps its size, the factor in its texels.
    let (glb, tex) = {
        let tex = gradient(2, 2);
        let mut g = Glb::default();
        let image = g.png(&tex);
        let (q, qi) = g.quad(0.0, Some(CENTRES_2X2));
        let doc = json!({
            "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
            "images": [image], "textures": [{"source": 0}],
            "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
                "baseColorFactor": [0.5, 1.0, 1.0, 1.0]}}],
            "meshes": [{"primitives": [{"attributes": q, "indices": qi, "material": 0}]}]
        });
        (g.finish(doc), tex)
    };
    let m = read(&glb);
    let t = m.texture().unwrap();
    assert_eq!((t.width, t.height), (2, 2));
    let red = linear_to_srgb(srgb_to_linear(texel(&tex, 0, 0)[0]) * 0.5);
    assert!((texel(t, 0, 0)[0] - red).abs() <= ONE_LEVEL);
    assert_eq!(texel(t, 0, 0)[1], texel(&tex, 0, 0)[1]);
    assert_eq!(m.uvs().unwrap()[3], Vec2::new(0.25, 0.75));
}

// ---------------------------------------------------------------------------------------------
// KHR_texture_transform

/// One quad with a 4×4 gradient; TEXCOORD_0 = `uv0`, TEXCOORD_1 = `uv1`; `info` is the
/// baseColorTexture object.
fn transformed(uv0: [[f32; 2]; 4], uv1: [[f32; 2]; 4], info: Value) -> Vec<u8> {
    let tex = gradient(4, 4);
    let mut g = Glb::default();
    let image = g.png(&tex);
    let (mut q, qi) = g.quad(0.0, Some(uv0));
    q["TEXCOORD_1"] = json!(g.vec2(&uv1));
    let doc = json!({
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "extensionsUsed": ["KHR_texture_transform"],
        "images": [image], "textures": [{"source": 0}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": info}}],
        "meshes": [{"primitives": [{"attributes": q, "indices": qi, "material": 0}]}]
    });
    g.finish(doc)
}

#[test]
fn texture_transform_samples_the_right_texel() {
    let tex = gradient(4, 4);
    let uv0 = [[0.3, 0.6], [0.1, 0.6], [0.9, 0.1], [0.0, 0.0]];
    let uv1 = [[0.6, 0.3], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]];

    // Offset (0.5, 0) and scale 0.5: (0.3, 0.6) → (0.65, 0.3): texel (2, 1).
    let info = json!({"index": 0, "extensions": {"KHR_texture_transform":
        {"offset": [0.5, 0.0], "scale": [0.5, 0.5]}}});
    let m = read(&transformed(uv0, uv1, info));
    assert_eq!(sampled(&m, 0), texel(&tex, 2, 1));
    // Without the transform the same vertex reads texel (1, 2).
    let m = read(&transformed(uv0, uv1, json!({"index": 0})));
    assert_eq!(sampled(&m, 0), texel(&tex, 1, 2));

    // Rotation π/2 with offset (0, 1): (u, v) → (v, 1 − u); (0.1, 0.6) → (0.6, 0.9): texel (2, 3).
    let info = json!({"index": 0, "extensions": {"KHR_texture_transform":
        {"offset": [0.0, 1.0], "rotation": std::f32::consts::FRAC_PI_2}}});
    let m = read(&transformed(uv0, uv1, info));
    assert_eq!(sampled(&m, 1), texel(&tex, 2, 3));

    // texCoord override: the transform reads TEXCOORD_1, (0.6, 0.3) → (0.3, 0.15): texel (1, 0).
    let info = json!({"index": 0, "extensions": {"KHR_texture_transform":
        {"scale": [0.5, 0.5], "texCoord": 1}}});
    let m = read(&transformed(uv0, uv1, info));
    assert_eq!(sampled(&m, 0), texel(&tex, 1, 0));
}

#[test]
fn a_non_finite_texture_transform_is_an_error() {
    let uv = [[0.0, 0.0]; 4];
    // 1e39 overflows f32 to infinity (JSON has no NaN; this is how a broken exporter's
    // overflow reaches us).
    let info = json!({"index": 0, "extensions": {"KHR_texture_transform":
        {"scale": [1e39, 1.0]}}});
    let e = read_err(&transformed(uv, uv, info));
    assert!(matches!(e, IoError::Malformed { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("material 0") && msg.contains("KHR_texture_transform"),
        "{msg}"
    );
}

// ---------------------------------------------------------------------------------------------
// Atlas

#[test]
fn atlas_samples_the_same_colours_as_the_separate_textures() {
    // Three parts, three images of different sizes and samplers; UVs at texel centres, some
    // outside [0, 1] (REPEAT shifts a part lying in [1, 2]; MIRRORED_REPEAT mirrors per vertex;
    // CLAMP clamps).
    let images = [gradient(2, 2), gradient(3, 1), gradient(4, 4)];
    let uvs: [[[f32; 2]; 4]; 3] = [
        [[1.25, 1.25], [1.75, 1.25], [1.75, 1.75], [1.25, 1.75]],
        [[-0.5, 0.5], [1.5, 0.5], [0.5, 0.5], [2.5, 0.5]],
        [[-3.0, 0.125], [0.875, 9.0], [0.375, 0.625], [0.625, 0.375]],
    ];
    let samplers = json!([{}, {"wrapS": 33648, "wrapT": 33648}, {"wrapS": 33071, "wrapT": 33071}]);
    let mut g = Glb::default();
    let mut prims = Vec::new();
    let mut imgs = Vec::new();
    for (i, tex) in images.iter().enumerate() {
        imgs.push(g.png(tex));
        let (q, qi) = g.quad(2.0 * i as f32, Some(uvs[i]));
        prims.push(json!({"attributes": q, "indices": qi, "material": i}));
    }
    let doc = json!({
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "images": imgs, "samplers": samplers,
        "textures": [{"source": 0, "sampler": 0}, {"source": 1, "sampler": 1}, {"source": 2, "sampler": 2}],
        "materials": (0..3).map(|i| json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": i}}})).collect::<Vec<_>>(),
        "meshes": [{"primitives": prims}]
    });
    let m = read(&g.finish(doc));
    let atlas = m.texture().unwrap();
    assert!(atlas.width <= 8192 && atlas.height <= 8192);
    // Expected texel per vertex, after each sampler's wrap (glTF UV, v down → pixel row).
    let expected: [[(u32, u32); 4]; 3] = [
        [(0, 0), (1, 0), (1, 1), (0, 1)],
        // mirrored u: −0.5 → 0.5, 1.5 → 0.5, 0.5, 2.5 → 0.5 (all texel 1); v 0.5 → row 0
        [(1, 0), (1, 0), (1, 0), (1, 0)],
        // clamp: (−3, 0.125) → (0, 0.125); (0.875, 9) → (0.875, 1)
        [(0, 0), (3, 3), (1, 2), (2, 1)],
    ];
    for (part, (texels, image)) in expected.iter().zip(&images).enumerate() {
        for (corner, &(x, y)) in texels.iter().enumerate() {
            let v = part * 4 + corner;
            assert_eq!(
                sampled(&m, v),
                texel(image, x, y),
                "part {part} corner {corner}"
            );
        }
    }
}

#[test]
fn an_atlas_with_a_missing_image_names_it() {
    let mut g = Glb::default();
    let image = g.png(&gradient(2, 2));
    let (a, ai) = g.quad(0.0, Some(CENTRES_2X2));
    let (b, bi) = g.quad(2.0, Some(CENTRES_2X2));
    let doc = |textures: Value, images: Value| {
        json!({
            "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
            "images": images, "textures": textures,
            "materials": [
                {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
                {"pbrMetallicRoughness": {"baseColorTexture": {"index": 1}}}
            ],
            "meshes": [{"primitives": [
                {"attributes": a, "indices": ai, "material": 0},
                {"attributes": b, "indices": bi, "material": 1}
            ]}]
        })
    };
    let (views, accessors, bin) = (g.views.clone(), g.accessors.clone(), g.bin.clone());
    let rebuild = |d: Value| {
        let g = Glb {
            bin: bin.clone(),
            views: views.clone(),
            accessors: accessors.clone(),
        };
        g.finish(d)
    };
    // Texture 1 points at image 7, which does not exist.
    let e = read_err(&rebuild(doc(
        json!([{"source": 0}, {"source": 7}]),
        json!([image.clone()]),
    )));
    assert!(matches!(e, IoError::Malformed { .. }), "{e}");
    assert!(
        e.to_string()
            .contains("texture 1: image index 7 out of range"),
        "{e}"
    );
    // Image 1 is a file that cannot be resolved from memory.
    let e = read_err(&rebuild(doc(
        json!([{"source": 0}, {"source": 1}]),
        json!([image, {"uri": "hair.png"}]),
    )));
    assert!(
        matches!(&e, IoError::MissingResource { resource, .. } if resource.ends_with("hair.png")),
        "{e}"
    );
}

// ---------------------------------------------------------------------------------------------
// WebP

fn webp_glb(bytes_of_webp: Option<&[u8]>) -> (Vec<u8>, Texture) {
    let tex = gradient(2, 2);
    let mut g = Glb::default();
    let png = g.png(&Texture {
        width: 1,
        height: 1,
        rgba: vec![255, 0, 255, 255],
    });
    let webp = match bytes_of_webp {
        None => g.webp(&tex),
        Some(b) => json!({"bufferView": g.view(b), "mimeType": "image/webp"}),
    };
    let (q, qi) = g.quad(0.0, Some(CENTRES_2X2));
    let doc = json!({
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "extensionsUsed": ["EXT_texture_webp"],
        "images": [png, webp],
        // The WebP source replaces the PNG fallback.
        "textures": [{"source": 0, "extensions": {"EXT_texture_webp": {"source": 1}}}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "meshes": [{"primitives": [{"attributes": q, "indices": qi, "material": 0}]}]
    });
    (g.finish(doc), tex)
}

#[test]
fn webp_textures_are_read() {
    let (glb, tex) = webp_glb(None);
    let m = read(&glb);
    assert_eq!(m.texture(), Some(&tex));

    // Required, without a fallback source.
    let (mut doc, bin) = split(&glb);
    doc["extensionsRequired"] = json!(["EXT_texture_webp"]);
    doc["textures"][0].as_object_mut().unwrap().remove("source");
    assert_eq!(read(&glb_of(&doc, &bin)).texture(), Some(&tex));

    // A KTX2-only texture is a clear "unsupported".
    doc["textures"][0]["extensions"] = json!({"KHR_texture_basisu": {"source": 1}});
    doc["extensionsRequired"] = json!([]);
    let e = read_err(&glb_of(&doc, &bin));
    assert!(matches!(e, IoError::Unsupported { .. }), "{e}");
    assert!(e.to_string().contains("KHR_texture_basisu"), "{e}");
}

#[test]
fn a_truncated_webp_names_the_image() {
    let (glb, _) = webp_glb(None);
    let (doc, bin) = split(&glb);
    let view = &doc["bufferViews"][doc["images"][1]["bufferView"].as_u64().unwrap() as usize];
    let (at, len) = (
        view["byteOffset"].as_u64().unwrap() as usize,
        view["byteLength"].as_u64().unwrap() as usize,
    );
    let cut = &bin[at..at + len / 2];
    let (glb, _) = webp_glb(Some(cut));
    let e = read_err(&glb);
    assert!(matches!(e, IoError::GltfImage { .. }), "{e}");
    assert!(
        e.to_string().contains("image 1 (image/webp, buffer view"),
        "{e}"
    );
}

// ---------------------------------------------------------------------------------------------
// COLOR_0 layouts and node transforms

#[test]
fn color0_layouts_and_a_node_hierarchy() {
    // Mesh 0 has two primitives: a triangle with float RGB COLOR_0 and one with u8 RGBA; mesh 1
    // a triangle with u16 RGB. Mesh 0 is instanced twice (under a matrix node and a TRS child
    // of it); mesh 1 sits under a mirrored, non-uniformly scaled node.
    let tri = [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]];
    let normals = [[0f32, 0., 1.]; 3];
    let mut g = Glb::default();
    let pos = g.vec3(&tri);
    let nrm = g.vec3(&normals);
    let idx = g.indices(&[0, 1, 2]);
    let rgb_f32 = g.floats(&[0.25, 0.5, 0.75, 1.0, 0.0, 0.5, 0.0, 0.0, 0.0], "VEC3", 3);
    let rgba_u8 = g.accessor(
        &[255, 0, 0, 128, 0, 255, 0, 255, 0, 0, 255, 0],
        5121,
        3,
        "VEC4",
        true,
    );
    let mut u16s = Vec::new();
    for x in [65535u16, 32768, 0, 0, 65535, 0, 0, 0, 65535] {
        u16s.extend_from_slice(&x.to_le_bytes());
    }
    let rgb_u16 = g.accessor(&u16s, 5123, 3, "VEC3", true);
    // Column-major matrix: rotation 90° about +Y, then translation (0, 0, 5).
    let matrix = [
        0.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0, 1.0,
    ];
    let q = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
    let doc = json!({
        "scene": 0, "scenes": [{"nodes": [0, 2]}],
        "nodes": [
            {"matrix": matrix, "mesh": 0, "children": [1]},
            {"translation": [1.0, 0.0, 0.0], "rotation": q.to_array(), "scale": [2.0, 2.0, 2.0], "mesh": 0},
            {"scale": [-1.0, 3.0, 1.0], "mesh": 1}
        ],
        "meshes": [
            {"primitives": [
                {"attributes": {"POSITION": pos, "NORMAL": nrm, "COLOR_0": rgb_f32}, "indices": idx},
                {"attributes": {"POSITION": pos, "NORMAL": nrm, "COLOR_0": rgba_u8}, "indices": idx}
            ]},
            {"primitives": [{"attributes": {"POSITION": pos, "NORMAL": nrm, "COLOR_0": rgb_u16}, "indices": idx}]}
        ]
    });
    let m = read(&g.finish(doc));
    // Depth first in file order: node 0 (2 primitives), its child node 1 (2), node 2 (1).
    assert_eq!((m.vertex_count(), m.face_count()), (15, 5));
    let p = m.positions();
    let close = |a: Vec3, b: Vec3| (a - b).length() < 1e-6;
    // Node 0: x → −z, z → x, then +5 z.
    assert!(close(p[1], Vec3::new(0.0, 0.0, 4.0)), "{}", p[1]);
    assert!(close(p[5], Vec3::new(0.0, 1.0, 5.0)), "{}", p[5]);
    // Node 1 inside node 0: scale 2, rotate 90° about z, translate +x, then node 0's matrix.
    let node0 = |v: Vec3| Vec3::new(v.z, v.y, -v.x + 5.0);
    let node1 = |v: Vec3| q * (2.0 * v) + Vec3::X;
    for (k, t) in tri.iter().enumerate() {
        let want = node0(node1(Vec3::from(*t)));
        assert!(
            close(p[6 + k], want),
            "vertex {}: {} vs {want}",
            6 + k,
            p[6 + k]
        );
        assert!(close(p[9 + k], want));
    }
    // Node 2: mirrored in x, stretched ×3 in y.
    assert!(close(p[13], Vec3::new(-1.0, 0.0, 0.0)) && close(p[14], Vec3::new(0.0, 3.0, 0.0)));
    // Normals: rotated with the nodes (the inverse-transpose of node 2 keeps +z); the mirrored
    // triangle's winding is flipped so it still faces its normal.
    let n = m.normals().unwrap();
    assert!(close(n[0], Vec3::X) && close(n[6], Vec3::X) && close(n[12], Vec3::Z));
    for f in 0..m.face_count() {
        let [a, b, c] = m.face_positions(f);
        let nv = n[m.triangles()[f][0] as usize];
        assert!((b - a).cross(c - a).dot(nv) > 0.0, "face {f} winding");
    }
    // Colours: float RGB (alpha 1), u8 RGBA normalised, u16 RGB normalised.
    let c = m.colors().unwrap();
    assert_eq!(c[0], [0.25, 0.5, 0.75, 1.0]);
    assert_eq!(c[3], [1.0, 0.0, 0.0, 128.0 / 255.0]);
    assert_eq!(c[12], [1.0, 32768.0 / 65535.0, 0.0, 1.0]);
    assert_eq!(c[14], [0.0, 0.0, 1.0, 1.0]);
}

// ---------------------------------------------------------------------------------------------
// Draco and meshopt

fn data(name: &str) -> Vec<u8> {
    std::fs::read(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(name),
    )
    .unwrap()
}

/// For each vertex of `got`, the vertex of `want` nearest in position and UV (a sphere's pole
/// and seam vertices share positions), by brute force.
fn matching(got: &TriMesh, want: &TriMesh) -> Vec<usize> {
    let (gu, wu) = (got.uvs().unwrap(), want.uvs().unwrap());
    (0..got.vertex_count())
        .map(|i| {
            (0..want.vertex_count())
                .min_by(|&a, &b| {
                    let d = |j: usize| {
                        (got.positions()[i] - want.positions()[j]).length()
                            + (gu[i] - wu[j]).length()
                    };
                    d(a).total_cmp(&d(b))
                })
                .unwrap()
        })
        .collect()
}

/// Asserts that `got` is the sphere fixture within the given quantisation tolerances, face for
/// face.
fn assert_is_sphere(got: &TriMesh, tol_pos: f32, tol_normal: f32, tol_uv: f32, what: &str) {
    let want = read(&data("sphere.glb"));
    assert_eq!(got.face_count(), want.face_count(), "{what}: faces");
    // 117 written, 115 used (the first vertex of the north ring and the last of the south one
    // are in no face).
    assert_eq!(got.vertex_count(), 115, "{what}: vertices");
    let map = matching(got, &want);
    let (gn, wn) = (got.normals().unwrap(), want.normals().unwrap());
    let (gc, wc) = (got.colors().unwrap(), want.colors().unwrap());
    for (i, &j) in map.iter().enumerate() {
        assert!(
            (got.positions()[i] - want.positions()[j]).length() <= tol_pos,
            "{what}: position {i}"
        );
        assert!((gn[i] - wn[j]).length() <= tol_normal, "{what}: normal {i}");
        let duv = (got.uvs().unwrap()[i] - want.uvs().unwrap()[j]).length();
        assert!(
            duv <= tol_uv,
            "{what}: uv {i} off by {duv}: {} vs {}",
            got.uvs().unwrap()[i],
            want.uvs().unwrap()[j]
        );
        assert_close(gc[i], wc[j], ONE_LEVEL, &format!("{what}: colour {i}"));
    }
    let canon = |t: [u32; 3]| {
        let r = t.iter().position(|x| x == t.iter().min().unwrap()).unwrap();
        [t[r], t[(r + 1) % 3], t[(r + 2) % 3]]
    };
    let mut gf: Vec<[u32; 3]> = got
        .triangles()
        .iter()
        .map(|t| canon(t.map(|v| map[v as usize] as u32)))
        .collect();
    let mut wf: Vec<[u32; 3]> = want.triangles().iter().map(|t| canon(*t)).collect();
    gf.sort();
    wf.sort();
    assert_eq!(gf, wf, "{what}: faces differ");
}

#[test]
fn draco_sphere_decodes_to_its_source() {
    let got = read(&data("sphere_draco.glb"));
    // Quantisation: positions 14 bits over 0.2 m, normals 10 bits, UVs 12 bits.
    assert_is_sphere(&got, 0.2 / 16383.0, 2e-2, 1.0 / 4095.0, "draco");
    // No texture: COLOR_0 × baseColorFactor (0.8, 0.6, 0.4): the pole vertex of ring 8 (colour
    // (0, 1, 0.5)) reads (0, 0.6, 0.2).
    let south = (0..got.vertex_count())
        .find(|&i| got.positions()[i].y < -0.0999 && got.uvs().unwrap()[i].x < 0.01)
        .unwrap();
    assert_close(
        got.colors().unwrap()[south],
        [0.0, 0.6, 128.0 / 255.0 * 0.4, 1.0],
        ONE_LEVEL,
        "south pole",
    );
}

#[test]
fn meshopt_sphere_decodes_to_its_source() {
    let got = read(&data("sphere_meshopt.glb"));
    // gltf-transform's quantisation: positions 14 bits (stored as i16 under a 0.1 node scale),
    // normals 8 bits (i8, octahedral filter), UVs 12 bits (stored as u16).
    assert_is_sphere(&got, 0.2 / 16383.0, 2e-2, 1.0 / 4095.0, "meshopt");
}

#[test]
fn draco_bob_decodes_to_the_synth_full_mesh() {
    let got = read(&data("bob_draco.glb"));
    let want = read(
        &std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../fixtures/synth/bob/full.glb"
        ))
        .unwrap(),
    );
    assert_eq!((got.vertex_count(), got.face_count()), (14_620, 29_156));
    assert_eq!((want.vertex_count(), want.face_count()), (14_620, 29_156));
    let (lo, hi) = want.bounding_box();
    let tol = (hi - lo).max_element() / 16383.0;
    // Nearest source vertex through a hash grid of cell `tol`.
    let cell = |p: Vec3| ((p - lo) / tol).floor().as_ivec3();
    let mut grid: HashMap<glam::IVec3, Vec<usize>> = HashMap::new();
    for (j, p) in want.positions().iter().enumerate() {
        grid.entry(cell(*p)).or_default().push(j);
    }
    let (gc, wc) = (got.colors().unwrap(), want.colors().unwrap());
    let mut worst = 0.0f32;
    for (i, p) in got.positions().iter().enumerate() {
        let c = cell(*p);
        let mut best = (f32::MAX, 0);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for &j in grid
                        .get(&(c + glam::IVec3::new(dx, dy, dz)))
                        .into_iter()
                        .flatten()
                    {
                        let d = (*p - want.positions()[j]).length();
                        if d < best.0 {
                            best = (d, j);
                        }
                    }
                }
            }
        }
        assert!(best.0 <= tol, "vertex {i} is {} m from the source", best.0);
        worst = worst.max(best.0);
        assert_close(gc[i], wc[best.1], ONE_LEVEL, &format!("colour {i}"));
    }
    assert!(worst > 0.0); // it was quantised, not copied
}

/// The Draco fixture with its compressed bytes replaced by `stream`.
fn draco_with(stream: &[u8]) -> Vec<u8> {
    let (mut doc, _) = split(&data("sphere_draco.glb"));
    doc["bufferViews"][0]["byteLength"] = json!(stream.len());
    let mut bin = stream.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    doc["buffers"][0]["byteLength"] = json!(bin.len());
    glb_of(&doc, &bin)
}

#[test]
fn bad_draco_data_is_an_error_not_a_panic() {
    let (_, bin) = split(&data("sphere_draco.glb"));
    let stream = &bin[..1116];
    let e = read_err(&draco_with(b"DRACO garbage, not a stream at all"));
    assert!(matches!(e, IoError::Malformed { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("mesh 0 primitive 0: KHR_draco_mesh_compression"),
        "{msg}"
    );
    // Every truncation is an error; seeded single-byte corruptions are errors or meshes, never
    // panics.
    for cut in 0..stream.len() {
        let r = io::read_gltf_from_slice(&draco_with(&stream[..cut]), Validation::Clean);
        assert!(
            r.is_err(),
            "a Draco stream cut at {cut} of {} bytes decoded",
            stream.len()
        );
    }
    let mut state = 0x2545_f491_4f6c_dd1du64;
    for _ in 0..400 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let mut s = stream.to_vec();
        let at = (state % s.len() as u64) as usize;
        s[at] ^= (state >> 32) as u8 | 1;
        let _ = io::read_gltf_from_slice(&draco_with(&s), Validation::Clean);
    }
    // An attribute id that the stream lacks.
    let (mut doc, bin) = split(&data("sphere_draco.glb"));
    doc["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["attributes"]["NORMAL"] =
        json!(9);
    let e = read_err(&glb_of(&doc, &bin));
    assert!(e.to_string().contains("NORMAL to attribute id 9"), "{e}");
}

#[test]
fn bad_meshopt_data_is_an_error_not_a_panic() {
    let glb = data("sphere_meshopt.glb");
    let (doc, mut bin) = split(&glb);
    let e = read_err(&{
        let mut bad = bin.clone();
        bad[..216].fill(0xA5); // the index stream of buffer view 0
        glb_of(&doc, &bad)
    });
    assert!(matches!(e, IoError::Malformed { .. }), "{e}");
    assert!(
        e.to_string()
            .contains("buffer view 0: EXT_meshopt_compression"),
        "{e}"
    );
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let n = bin.len();
    for _ in 0..400 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let at = (state % n as u64) as usize;
        bin[at] ^= (state >> 40) as u8 | 1;
        let _ = io::read_gltf_from_slice(&glb_of(&doc, &bin), Validation::Clean);
        bin[at] ^= (state >> 40) as u8 | 1;
    }
    // A compressed range beyond its buffer.
    let mut d = doc.clone();
    d["bufferViews"][1]["extensions"]["EXT_meshopt_compression"]["byteLength"] = json!(1 << 20);
    let e = read_err(&glb_of(&d, &bin));
    assert!(matches!(e, IoError::Truncated { .. }), "{e}");
}
