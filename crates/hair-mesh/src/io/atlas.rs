//! One texture from several: a texture atlas for meshes whose parts each have their own
//! base-colour image or colour (a [`TriMesh`](crate::TriMesh) carries one texture).
//!
//! **Layout.** Tiles (images, and small solid tiles of [`SOLID_TILE_SIZE`] px for parts that
//! have a colour but no image) are packed on shelves: sorted by height (tallest first, ties in
//! input order), placed left to right in rows of width `max(widest tile, ⌈√(Σ area)⌉)`, each row
//! as tall as its tallest tile, rows stacked top to bottom; no gutter between tiles (the
//! project samples nearest texels and never across a tile, see [`Atlas::map_uv`]). Unused
//! pixels are transparent black. Packing is deterministic: same tiles, same atlas.
//!
//! **Bound.** When the atlas would exceed [`MAX_ATLAS_SIDE`] px on a side, every image tile is
//! downscaled by one common factor (triangle filter) until it fits, and each tile's
//! [`Placement`] has the downscaled size. A single image is never put in an atlas, so it keeps
//! its size.
//!
//! **Colour.** Texels are 8-bit sRGB; factors and vertex colours are linear (glTF's
//! conventions). [`tinted`] multiplies an image by a linear factor the way a renderer does:
//! decode to linear, multiply, encode back (alpha is linear and multiplied as is).
//!
//! Written by hand: packing a handful of rectangles on shelves is a few lines, and rectangle
//! allocators such as `guillotiere` or `etagere` would only place them: the blit, the common
//! downscale and the half-texel UV mapping would still be ours.

use glam::Vec2;

use crate::mesh::Texture;

/// The largest atlas side in pixels; larger atlases are downscaled to fit (8192² RGBA8 is
/// 256 MiB).
pub(crate) const MAX_ATLAS_SIDE: u32 = 8192;

/// The side in pixels of a solid-colour tile.
pub(crate) const SOLID_TILE_SIZE: u32 = 4;

/// One tile of an atlas.
pub(crate) enum TileSource<'a> {
    /// An image, copied (and maybe downscaled) into its tile.
    Image(&'a Texture),
    /// A solid sRGB colour, [`SOLID_TILE_SIZE`] px square.
    Solid([u8; 4]),
}

/// Where one tile lies in the atlas, in pixels (row 0 at the top).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Placement {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width.
    pub w: u32,
    /// Height.
    pub h: u32,
}

/// A packed atlas: the texture and where each input tile went.
pub(crate) struct Atlas {
    /// The atlas image.
    pub texture: Texture,
    /// One placement per input tile, in input order.
    pub placements: Vec<Placement>,
}

impl Atlas {
    /// Maps a UV inside a tile (`local` in `[0, 1]²`, v up, as [`Texture::sample`] reads it) to
    /// the atlas UV that samples the same texel. The tile-local pixel position is clamped half
    /// a pixel inside the tile, so a UV of exactly 0 or 1 stays in its tile (nearest lookup
    /// gives the same texel as `local` in the tile's own image for every `local` in `[0, 1)`).
    pub fn map_uv(&self, tile: usize, local: Vec2) -> Vec2 {
        let p = self.placements[tile];
        let (aw, ah) = (self.texture.width as f32, self.texture.height as f32);
        let (w, h) = (p.w as f32, p.h as f32);
        let px = p.x as f32 + (local.x * w).clamp(0.5, w - 0.5);
        let py = p.y as f32 + ((1.0 - local.y) * h).clamp(0.5, h - 0.5);
        Vec2::new(px / aw, 1.0 - py / ah)
    }
}

/// Shelf-packs `sizes` into rows of `width` px: placements (in input order) and the height.
fn shelf_pack(sizes: &[(u32, u32)], width: u32) -> (Vec<Placement>, u32) {
    let mut order: Vec<usize> = (0..sizes.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(sizes[i].1)); // stable: ties keep input order
    let mut placements = vec![
        Placement {
            x: 0,
            y: 0,
            w: 0,
            h: 0
        };
        sizes.len()
    ];
    let (mut x, mut y, mut row_h) = (0u32, 0u32, 0u32);
    for i in order {
        let (w, h) = sizes[i];
        if x > 0 && x + w > width {
            y += row_h;
            x = 0;
            row_h = 0;
        }
        placements[i] = Placement { x, y, w, h };
        x += w;
        row_h = row_h.max(h);
    }
    (placements, y + row_h)
}

/// Packs `tiles` into one atlas no larger than `max_side` px on a side (see the module docs).
pub(crate) fn pack(tiles: &[TileSource<'_>], max_side: u32) -> Atlas {
    let max_side = max_side.max(SOLID_TILE_SIZE);
    let full: Vec<(u32, u32)> = tiles
        .iter()
        .map(|t| match t {
            TileSource::Image(tex) => (tex.width.max(1), tex.height.max(1)),
            TileSource::Solid(_) => (SOLID_TILE_SIZE, SOLID_TILE_SIZE),
        })
        .collect();
    let mut scale = 1.0f32;
    let (sizes, placements, width, height) = loop {
        let sizes: Vec<(u32, u32)> = tiles
            .iter()
            .zip(&full)
            .map(|(t, &(w, h))| match t {
                TileSource::Image(_) if scale < 1.0 => (
                    ((w as f32 * scale) as u32).clamp(1, max_side),
                    ((h as f32 * scale) as u32).clamp(1, max_side),
                ),
                _ => (w, h),
            })
            .collect();
        let area: u64 = sizes.iter().map(|&(w, h)| w as u64 * h as u64).sum();
        let widest = sizes.iter().map(|s| s.0).max().unwrap_or(1);
        let width = widest.max((area as f64).sqrt().ceil() as u32).min(max_side);
        let width = width.max(widest);
        let (placements, height) = shelf_pack(&sizes, width);
        let side = width.max(height);
        if side <= max_side || scale < 1e-4 {
            break (sizes, placements, width, height);
        }
        // Shrink by the overshoot, and a little more so that rounding cannot stall the loop.
        scale *= (max_side as f32 / side as f32).min(0.999) * 0.98;
    };
    let (width, height) = (width.max(1), height.max(1));
    let mut rgba = vec![0u8; width as usize * height as usize * 4];
    for (i, tile) in tiles.iter().enumerate() {
        let p = placements[i];
        let scaled;
        let src: &Texture = match tile {
            TileSource::Image(tex) if (tex.width, tex.height) == sizes[i] => tex,
            TileSource::Image(tex) => {
                scaled = resized(tex, sizes[i].0, sizes[i].1);
                &scaled
            }
            TileSource::Solid(c) => {
                for row in 0..p.h {
                    for col in 0..p.w {
                        let at = (((p.y + row) * width + p.x + col) * 4) as usize;
                        rgba[at..at + 4].copy_from_slice(c);
                    }
                }
                continue;
            }
        };
        let row_bytes = p.w as usize * 4;
        for row in 0..p.h as usize {
            let from = row * src.width as usize * 4;
            let to = ((p.y as usize + row) * width as usize + p.x as usize) * 4;
            rgba[to..to + row_bytes].copy_from_slice(&src.rgba[from..from + row_bytes]);
        }
    }
    Atlas {
        texture: Texture {
            width,
            height,
            rgba,
        },
        placements,
    }
}

/// `tex` resampled to `w × h` px with a triangle filter (deterministic).
fn resized(tex: &Texture, w: u32, h: u32) -> Texture {
    let img = image::RgbaImage::from_raw(tex.width, tex.height, tex.rgba.clone())
        .expect("a Texture has width·height·4 bytes (checked when it was built)");
    let out = image::imageops::resize(&img, w, h, image::imageops::FilterType::Triangle);
    Texture {
        width: w,
        height: h,
        rgba: out.into_raw(),
    }
}

/// How texture coordinates outside `[0, 1]` are folded back (glTF sampler `wrapS`/`wrapT`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Wrap {
    /// The image repeats (glTF's default).
    Repeat,
    /// The image repeats, every other copy mirrored.
    MirroredRepeat,
    /// Coordinates are clamped to the edge.
    ClampToEdge,
}

fn wrap_one(t: f32, wrap: Wrap) -> f32 {
    match wrap {
        Wrap::Repeat => t - t.floor(),
        Wrap::MirroredRepeat => {
            let f = t.rem_euclid(2.0);
            if f > 1.0 { 2.0 - f } else { f }
        }
        Wrap::ClampToEdge => t.clamp(0.0, 1.0),
    }
}

/// Folds one coordinate channel of a mesh part into `[0, 1]` per `wrap`, as a sampler with
/// that mode would read it. When every value lies in one period `[k, k + 1]` the whole part is
/// shifted by `k` (mirrored when the period is), so faces keep their interpolation; otherwise
/// each value is folded on its own (exact at the vertices; a face that straddles a period
/// boundary then interpolates across the tile instead of wrapping, which an atlas cannot
/// express). Non-finite values become 0.
pub(crate) fn wrap_channel(values: &mut [f32], wrap: Wrap) {
    for v in values.iter_mut() {
        if !v.is_finite() {
            *v = 0.0;
        }
    }
    if wrap == Wrap::ClampToEdge {
        values.iter_mut().for_each(|v| *v = v.clamp(0.0, 1.0));
        return;
    }
    let (lo, hi) = values
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return;
    }
    let k = lo.floor();
    if hi - k <= 1.0 {
        let mirrored = wrap == Wrap::MirroredRepeat && (k as i64).rem_euclid(2) == 1;
        for v in values.iter_mut() {
            let t = *v - k;
            *v = if mirrored { 1.0 - t } else { t };
        }
    } else {
        values.iter_mut().for_each(|v| *v = wrap_one(*v, wrap));
    }
}

/// The sRGB transfer function, 8-bit code → linear `[0, 1]`.
pub(crate) fn srgb_to_linear(c: u8) -> f32 {
    let s = c as f32 / 255.0;
    if s <= 0.04045 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear `[0, 1]` → 8-bit sRGB code (rounded, clamped).
pub(crate) fn linear_to_srgb8(l: f32) -> u8 {
    let l = if l.is_finite() {
        l.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = if l <= 0.003_130_8 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

/// A linear RGBA factor as an 8-bit sRGB colour with linear alpha.
pub(crate) fn factor_to_srgb8(f: [f32; 4]) -> [u8; 4] {
    [
        linear_to_srgb8(f[0]),
        linear_to_srgb8(f[1]),
        linear_to_srgb8(f[2]),
        (f[3].clamp(0.0, 1.0) * 255.0 + 0.5) as u8,
    ]
}

/// `tex` with every texel multiplied by the linear RGBA `factor` (sRGB decoded, multiplied,
/// encoded; alpha multiplied as is). A factor of 1 returns an exact copy.
pub(crate) fn tinted(tex: &Texture, factor: [f32; 4]) -> Texture {
    if factor == [1.0; 4] {
        return tex.clone();
    }
    // Per channel, a 256-entry table: 8-bit code in → 8-bit code out.
    let lut: [[u8; 256]; 4] = std::array::from_fn(|c| {
        std::array::from_fn(|v| {
            if c == 3 {
                (v as f32 * factor[3].clamp(0.0, 1.0) + 0.5) as u8
            } else {
                linear_to_srgb8(srgb_to_linear(v as u8) * factor[c])
            }
        })
    });
    Texture {
        width: tex.width,
        height: tex.height,
        rgba: tex
            .rgba
            .iter()
            .enumerate()
            .map(|(i, &v)| lut[i % 4][v as usize])
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solid(w: u32, h: u32, c: [u8; 4]) -> Texture {
        Texture {
            width: w,
            height: h,
            rgba: c.repeat((w * h) as usize),
        }
    }

    #[test]
    fn srgb_round_trips_every_code() {
        for c in 0..=255u8 {
            assert_eq!(linear_to_srgb8(srgb_to_linear(c)), c);
        }
    }

    #[test]
    fn packed_tiles_sample_as_their_images() {
        // A 3x2 gradient, a 5x5 and a solid tile.
        let a = Texture {
            width: 3,
            height: 2,
            rgba: (0..24).map(|i| i as u8 * 10).collect(),
        };
        let b = solid(5, 5, [9, 8, 7, 6]);
        let tiles = [
            TileSource::Image(&a),
            TileSource::Image(&b),
            TileSource::Solid([1, 2, 3, 4]),
        ];
        let atlas = pack(&tiles, MAX_ATLAS_SIDE);
        let sizes: Vec<_> = atlas.placements.iter().map(|p| (p.w, p.h)).collect();
        assert_eq!(sizes, vec![(3, 2), (5, 5), (4, 4)]);
        // No two placements overlap.
        let p = &atlas.placements;
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let apart = p[i].x + p[i].w <= p[j].x
                    || p[j].x + p[j].w <= p[i].x
                    || p[i].y + p[i].h <= p[j].y
                    || p[j].y + p[j].h <= p[i].y;
                assert!(apart, "{:?} overlaps {:?}", p[i], p[j]);
            }
        }
        for (s, t) in [(0.0, 0.0), (0.1, 0.9), (0.5, 0.5), (0.99, 0.01), (1.0, 1.0)] {
            let uv = Vec2::new(s, t);
            // At 1.0 the tile's own image wraps to texel 0; the atlas keeps the last texel.
            if s < 1.0 {
                assert_eq!(atlas.texture.sample(atlas.map_uv(0, uv)), a.sample(uv));
            }
            assert_eq!(atlas.texture.sample(atlas.map_uv(1, uv)), b.sample(uv));
            let c = atlas.texture.sample(atlas.map_uv(2, uv));
            assert_eq!(c, [1.0, 2.0, 3.0, 4.0].map(|x| x / 255.0));
        }
    }

    #[test]
    fn oversized_atlases_are_downscaled() {
        // 600 + 300 px wide on shelves: 600 x 302 px, over a 410 px bound.
        let a = solid(600, 2, [200, 0, 0, 255]);
        let b = solid(300, 300, [0, 200, 0, 255]);
        let atlas = pack(&[TileSource::Image(&a), TileSource::Image(&b)], 410);
        assert!(atlas.texture.width <= 410 && atlas.texture.height <= 410);
        // One common factor, 0.98 × 410/600 = 0.67: 600 → 401 px, 300 → 200 px.
        let sizes: Vec<_> = atlas.placements.iter().map(|p| (p.w, p.h)).collect();
        assert_eq!(sizes, vec![(401, 1), (200, 200)]);
        let c = atlas.texture.sample(atlas.map_uv(1, Vec2::splat(0.5)));
        assert_eq!(c, [0.0, 200.0 / 255.0, 0.0, 1.0]);
    }

    #[test]
    fn wrap_shifts_whole_periods_and_folds_the_rest() {
        let mut v = vec![1.25, 2.0, 1.5];
        wrap_channel(&mut v, Wrap::Repeat);
        assert_eq!(v, vec![0.25, 1.0, 0.5]);
        let mut v = vec![1.25, 2.0, 1.5];
        wrap_channel(&mut v, Wrap::MirroredRepeat);
        assert_eq!(v, vec![0.75, 0.0, 0.5]);
        let mut v = vec![-0.25, 1.5, 0.5];
        wrap_channel(&mut v, Wrap::Repeat);
        assert_eq!(v, vec![0.75, 0.5, 0.5]);
        let mut v = vec![-0.25, 1.5, f32::NAN];
        wrap_channel(&mut v, Wrap::ClampToEdge);
        assert_eq!(v, vec![0.0, 1.0, 0.0]);
        let mut v = vec![-0.25, 1.5];
        wrap_channel(&mut v, Wrap::MirroredRepeat);
        assert_eq!(v, vec![0.25, 0.5]);
    }

    #[test]
    fn tint_multiplies_in_linear_space() {
        let t = solid(1, 1, [255, 128, 0, 200]);
        assert_eq!(tinted(&t, [1.0; 4]), t);
        let half = tinted(&t, [0.5, 1.0, 1.0, 0.5]);
        // linear 1.0 × 0.5 = 0.5 → sRGB 188; alpha 200 × 0.5 = 100.
        assert_eq!(half.rgba, vec![188, 128, 0, 100]);
    }
}
