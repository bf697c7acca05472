//! The base colour of glTF primitives, turned into what a [`TriMesh`](crate::TriMesh) holds:
//! per-vertex colours, UVs and one texture.
//!
//! glTF's base colour is `baseColorFactor × baseColorTexture(uv) × COLOR_0` (factor and
//! `COLOR_0` linear, the texture sRGB), with the texture's UVs moved by `KHR_texture_transform`
//! and read through the sampler's wrap modes. A mesh merged from several primitives keeps it
//! this way (see [`resolve`]):
//!
//! - **No primitive has a texture**: the vertex colours are `COLOR_0 × factor` (a primitive
//!   without `COLOR_0` gets its factor), present when any primitive has `COLOR_0` or a factor
//!   other than white; UVs are kept as read.
//! - **One texture, one factor** (every textured primitive uses the same image and factor, and
//!   no primitive is untextured): the texture is that image with the factor multiplied into
//!   its texels (sRGB decoded, multiplied, encoded); UVs are the transformed UVs, folded into
//!   `[0, 1]` only for non-`REPEAT` samplers (a texture sample repeats by itself).
//! - **Anything else** (several images, one image under several factors, or textured next to
//!   untextured primitives): an atlas (`io::atlas`) with one tile per (image, factor) pair,
//!   the factor multiplied into the tile, and a small solid tile per factor of the untextured
//!   primitives; every primitive's UVs are transformed, folded into `[0, 1]` by its sampler's
//!   wrap modes, and mapped into its tile (an untextured primitive's vertices all sample the
//!   centre of its solid tile). Renders and hair-region colour then read the texture alone.
//!
//! With a texture, vertex colours exist only when some primitive has `COLOR_0`, and then they
//! carry the whole base colour, `COLOR_0 × factor × linear(texel at the vertex UV)`, since
//! consumers that prefer vertex colours to the texture (hair-align's colour cue) would
//! otherwise miss the texture.

use glam::Vec2;
use gltf::json;
use json::validation::Checked;

use super::Doc;
use crate::io::atlas::{self, TileSource, Wrap};
use crate::io::{IoError, Location, unsupported};
use crate::mesh::Texture;

/// A `KHR_texture_transform`: `uv' = T · R · S · uv` in glTF's UV space (v down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct UvTransform {
    /// Translation, in UV units.
    pub offset: Vec2,
    /// Rotation in radians, counter-clockwise in UV space (v down).
    pub rotation: f32,
    /// Scale per axis.
    pub scale: Vec2,
}

impl UvTransform {
    /// The transformed glTF UV.
    pub fn apply(&self, uv: Vec2) -> Vec2 {
        let (s, c) = self.rotation.sin_cos();
        let (u, v) = (uv.x * self.scale.x, uv.y * self.scale.y);
        Vec2::new(c * u + s * v, -s * u + c * v) + self.offset
    }
}

/// A primitive's base-colour texture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct TextureRef {
    /// The glTF image index (after `EXT_texture_webp`).
    pub image: usize,
    /// Which `TEXCOORD_n` set it reads (after the transform's `texCoord` override).
    pub uv_set: u32,
    /// The UV transform, if any.
    pub transform: Option<UvTransform>,
    /// Wrap modes along u (`wrapS`) and v (`wrapT`).
    pub wrap: [Wrap; 2],
}

/// A primitive's base colour: a linear RGBA factor and an optional texture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct BaseColour {
    /// `baseColorFactor` (linear RGBA, clamped to `[0, 1]`; white without a material).
    pub factor: [f32; 4],
    /// `baseColorTexture`.
    pub texture: Option<TextureRef>,
}

impl BaseColour {
    /// The UV set to read for this primitive.
    pub fn uv_set(&self) -> u32 {
        self.texture.map(|t| t.uv_set).unwrap_or(0)
    }
}

fn wrap_of(mode: &Checked<json::texture::WrappingMode>) -> Wrap {
    use json::texture::WrappingMode as W;
    match mode {
        Checked::Valid(W::ClampToEdge) => Wrap::ClampToEdge,
        Checked::Valid(W::MirroredRepeat) => Wrap::MirroredRepeat,
        _ => Wrap::Repeat,
    }
}

/// Texture extensions that carry an image format this reader cannot decode.
const UNDECODABLE_SOURCES: [&str; 2] = ["KHR_texture_basisu", "EXT_texture_avif"];

/// The base colour of material `material` (glTF's default material when `None`).
pub(super) fn base_colour(
    doc: &Doc<'_>,
    material: Option<&json::Index<json::Material>>,
) -> Result<BaseColour, IoError> {
    let Some(index) = material else {
        return Ok(BaseColour {
            factor: [1.0; 4],
            texture: None,
        });
    };
    let m = index.value();
    let mat = doc
        .root
        .materials
        .get(m)
        .ok_or_else(|| doc.bad(format!("material index {m} out of range")))?;
    let pbr = &mat.pbr_metallic_roughness;
    let f = pbr.base_color_factor.0;
    if !f.iter().all(|x| x.is_finite()) {
        return Err(doc.bad(format!("material {m}: baseColorFactor {f:?} is not finite")));
    }
    let factor = f.map(|x| x.clamp(0.0, 1.0));
    let Some(info) = &pbr.base_color_texture else {
        return Ok(BaseColour {
            factor,
            texture: None,
        });
    };
    let t = info.index.value();
    let tex = doc.root.textures.get(t).ok_or_else(|| {
        doc.bad(format!(
            "material {m}: base-colour texture index {t} out of range"
        ))
    })?;
    let others = tex.extensions.as_ref().map(|e| &e.others);
    let webp = others
        .and_then(|o| o.get("EXT_texture_webp"))
        .and_then(|w| w.get("source"));
    let image = match webp {
        Some(s) => s
            .as_u64()
            .and_then(|s| usize::try_from(s).ok())
            .ok_or_else(|| {
                doc.bad(format!(
                    "texture {t}: EXT_texture_webp source {s} is not an image index"
                ))
            })?,
        None => tex.source.value(),
    };
    if image == u32::MAX as usize {
        // `source` absent: the texture only has an image in an extension we cannot decode.
        let ext = UNDECODABLE_SOURCES
            .iter()
            .find(|e| others.is_some_and(|o| o.contains_key(**e)));
        return Err(match ext {
            Some(ext) => doc.unsupported(format!(
                "texture {t} has only a {ext} image (re-export the textures as PNG, JPEG or WebP)"
            )),
            None => doc.bad(format!("texture {t} has no image source")),
        });
    }
    if image >= doc.root.images.len() {
        return Err(doc.bad(format!("texture {t}: image index {image} out of range")));
    }
    let (mut uv_set, mut transform) = (info.tex_coord, None);
    if let Some(tt) = info
        .extensions
        .as_ref()
        .and_then(|e| e.texture_transform.as_ref())
    {
        let (o, r, s) = (tt.offset.0, tt.rotation.0, tt.scale.0);
        if !(o.iter().chain(&s).all(|x| x.is_finite()) && r.is_finite()) {
            return Err(doc.bad(format!(
                "material {m}: KHR_texture_transform of its base-colour texture is not finite \
                 (offset {o:?}, rotation {r}, scale {s:?})"
            )));
        }
        transform = Some(UvTransform {
            offset: Vec2::from(o),
            rotation: r,
            scale: Vec2::from(s),
        });
        if let Some(set) = tt.tex_coord {
            uv_set = set;
        }
    }
    let wrap = match &tex.sampler {
        None => [Wrap::Repeat; 2],
        Some(s) => {
            let sampler = doc.root.samplers.get(s.value()).ok_or_else(|| {
                doc.bad(format!(
                    "texture {t}: sampler index {} out of range",
                    s.value()
                ))
            })?;
            [wrap_of(&sampler.wrap_s), wrap_of(&sampler.wrap_t)]
        }
    };
    Ok(BaseColour {
        factor,
        texture: Some(TextureRef {
            image,
            uv_set,
            transform,
            wrap,
        }),
    })
}

/// One merged primitive: its vertex range and base colour.
pub(super) struct Part {
    /// First vertex in the merged arrays.
    pub start: usize,
    /// Number of vertices.
    pub len: usize,
    /// Its base colour.
    pub colour: BaseColour,
}

/// What [`resolve`] makes of the merged attributes.
pub(super) struct Resolved {
    /// Per-vertex linear RGBA colours.
    pub colors: Option<Vec<[f32; 4]>>,
    /// Per-vertex UVs (v up).
    pub uvs: Option<Vec<Vec2>>,
    /// The texture those UVs sample.
    pub texture: Option<Texture>,
}

/// glTF UV (v down) → [`TriMesh`](crate::TriMesh) UV (v up).
fn flip(uv: Vec2) -> Vec2 {
    Vec2::new(uv.x, 1.0 - uv.y)
}

/// Folds `uvs` (v up) into `[0, 1]²` by the wrap modes (u by `wrap[0]`, v by `wrap[1]`).
fn fold(uvs: &mut [Vec2], wrap: [Wrap; 2]) {
    let mut us: Vec<f32> = uvs.iter().map(|p| p.x).collect();
    let mut vs: Vec<f32> = uvs.iter().map(|p| p.y).collect();
    atlas::wrap_channel(&mut us, wrap[0]);
    atlas::wrap_channel(&mut vs, wrap[1]);
    for (p, (u, v)) in uvs.iter_mut().zip(us.into_iter().zip(vs)) {
        *p = Vec2::new(u, v);
    }
}

/// Turns the merged per-primitive attributes into vertex colours, UVs and one texture (see
/// the module docs). `colors` holds `COLOR_0` (white where a primitive has none) and `uvs`
/// each primitive's UV set in glTF's convention (`(0, 0)` where it has none); `any_colors` /
/// `any_uvs` say whether some primitive had them. `load_image` decodes a glTF image.
pub(super) fn resolve(
    parts: &[Part],
    mut colors: Vec<[f32; 4]>,
    any_colors: bool,
    mut uvs: Vec<Vec2>,
    any_uvs: bool,
    mut load_image: impl FnMut(usize) -> Result<Texture, IoError>,
) -> Result<Resolved, IoError> {
    let textured = parts.iter().any(|p| p.colour.texture.is_some());
    if !textured {
        let tinted = parts.iter().any(|p| p.colour.factor != [1.0; 4]);
        let colors = (any_colors || tinted).then(|| {
            for p in parts {
                let f = p.colour.factor;
                for c in &mut colors[p.start..p.start + p.len] {
                    *c = std::array::from_fn(|k| c[k] * f[k]);
                }
            }
            colors
        });
        let uvs = any_uvs.then(|| uvs.into_iter().map(flip).collect());
        return Ok(Resolved {
            colors,
            uvs,
            texture: None,
        });
    }

    // Decode each image once, in order of first use.
    let mut images: Vec<(usize, Texture)> = Vec::new();
    for p in parts {
        if let Some(t) = p.colour.texture
            && !images.iter().any(|(i, _)| *i == t.image)
        {
            images.push((t.image, load_image(t.image)?));
        }
    }
    let image = |i: usize| {
        &images
            .iter()
            .find(|(j, _)| *j == i)
            .expect("decoded above")
            .1
    };

    // Transformed, v-up UVs of textured parts, folded into [0, 1] where they must be.
    #[derive(PartialEq)]
    enum Key {
        Image(usize, [u32; 4]),
        Solid([u32; 4]),
    }
    let bits = |f: [f32; 4]| f.map(f32::to_bits);
    let mut keys: Vec<Key> = Vec::new();
    let mut tile_of: Vec<usize> = Vec::with_capacity(parts.len());
    for p in parts {
        let key = match p.colour.texture {
            Some(t) => Key::Image(t.image, bits(p.colour.factor)),
            None => Key::Solid(bits(p.colour.factor)),
        };
        let k = keys.iter().position(|k| *k == key).unwrap_or_else(|| {
            keys.push(key);
            keys.len() - 1
        });
        tile_of.push(k);
    }
    let single = keys.len() == 1;
    for p in parts {
        let Some(t) = p.colour.texture else { continue };
        let part = &mut uvs[p.start..p.start + p.len];
        for uv in part.iter_mut() {
            let moved = t.transform.map_or(*uv, |tt| tt.apply(*uv));
            *uv = flip(moved);
        }
        if !single || t.wrap != [Wrap::Repeat; 2] {
            fold(part, t.wrap);
        }
    }

    // Vertex colours carry the full base colour where COLOR_0 exists.
    let colors = any_colors.then(|| {
        for p in parts {
            let f = p.colour.factor;
            for v in p.start..p.start + p.len {
                let texel = match p.colour.texture {
                    Some(t) => {
                        let s = image(t.image).sample(uvs[v]);
                        let q = |x: f32| (x * 255.0).round() as u8;
                        [
                            atlas::srgb_to_linear(q(s[0])),
                            atlas::srgb_to_linear(q(s[1])),
                            atlas::srgb_to_linear(q(s[2])),
                            s[3],
                        ]
                    }
                    None => [1.0; 4],
                };
                colors[v] = std::array::from_fn(|k| colors[v][k] * f[k] * texel[k]);
            }
        }
        colors
    });

    if single {
        let p = &parts[0];
        let t = p
            .colour
            .texture
            .expect("a single tile of a textured mesh is an image");
        return Ok(Resolved {
            colors,
            uvs: Some(uvs),
            texture: Some(atlas::tinted(image(t.image), p.colour.factor)),
        });
    }

    let tinted: Vec<Option<Texture>> = keys
        .iter()
        .map(|k| match k {
            Key::Image(i, f) => {
                let f = f.map(f32::from_bits);
                (f != [1.0; 4]).then(|| atlas::tinted(image(*i), f))
            }
            Key::Solid(_) => None,
        })
        .collect();
    let sources: Vec<TileSource<'_>> = keys
        .iter()
        .zip(&tinted)
        .map(|(k, t)| match (k, t) {
            (_, Some(t)) => TileSource::Image(t),
            (Key::Image(i, _), None) => TileSource::Image(image(*i)),
            (Key::Solid(f), None) => {
                TileSource::Solid(atlas::factor_to_srgb8(f.map(f32::from_bits)))
            }
        })
        .collect();
    let packed = atlas::pack(&sources, atlas::MAX_ATLAS_SIDE);
    for (p, &tile) in parts.iter().zip(&tile_of) {
        let part = &mut uvs[p.start..p.start + p.len];
        match p.colour.texture {
            Some(_) => part
                .iter_mut()
                .for_each(|uv| *uv = packed.map_uv(tile, *uv)),
            None => {
                let centre = packed.map_uv(tile, Vec2::splat(0.5));
                part.iter_mut().for_each(|uv| *uv = centre);
            }
        }
    }
    Ok(Resolved {
        colors,
        uvs: Some(uvs),
        texture: Some(packed.texture),
    })
}

/// An image that names its origin in errors: `"image 2 (image/webp, buffer view 5)"`.
pub(super) fn describe_image(doc: &Doc<'_>, i: usize) -> String {
    let Some(img) = doc.root.images.get(i) else {
        return format!("image {i}");
    };
    let mime = img.mime_type.as_ref().map(|m| m.0.as_str());
    let place = match (&img.buffer_view, &img.uri) {
        (Some(v), _) => format!("buffer view {}", v.value()),
        (None, Some(u)) if u.starts_with("data:") => "data URI".to_string(),
        (None, Some(u)) => format!("{u:?}"),
        (None, None) => "no data".to_string(),
    };
    match mime {
        Some(m) => format!("image {i} ({m}, {place})"),
        None => format!("image {i} ({place})"),
    }
}

/// Rejects an image whose MIME type this reader cannot decode, before trying.
pub(super) fn check_mime(doc: &Doc<'_>, i: usize) -> Result<(), IoError> {
    let mime = doc
        .root
        .images
        .get(i)
        .and_then(|img| img.mime_type.as_ref())
        .map(|m| m.0.as_str());
    match mime {
        None | Some("image/png" | "image/jpeg" | "image/webp") => Ok(()),
        Some(other) => Err(unsupported(
            doc.format,
            Location::File,
            format!(
                "{} of type {other} (only PNG, JPEG and WebP are decoded)",
                describe_image(doc, i)
            ),
        )),
    }
}
