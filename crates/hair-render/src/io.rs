//! Writers and readers: PNG (8 and 16 bit), EXR float buffers, and contact sheets.
//!
//! Every writer is atomic: it writes `<path>.tmp-<pid>` next to the target and renames it, so a
//! reader never sees half a file (docs/design.md §2).

use std::io::Cursor;
use std::path::{Path, PathBuf};

use glam::Vec3;
use image::{DynamicImage, ImageBuffer, ImageFormat, Luma, Rgb, RgbImage};

use crate::error::RenderError;

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RenderError> {
    let tmp = temp_path(path);
    let io = |source| RenderError::Io {
        path: path.to_path_buf(),
        source,
    };
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(e)
    })
}

fn temp_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(format!(".tmp-{}", std::process::id()));
    path.with_file_name(name)
}

/// Encodes any 8- or 16-bit image (grey, grey+alpha, RGB, RGBA) as PNG bytes.
pub fn encode_png(image: &DynamicImage) -> Result<Vec<u8>, image::ImageError> {
    let mut out = Cursor::new(Vec::new());
    image.write_to(&mut out, ImageFormat::Png)?;
    Ok(out.into_inner())
}

/// Writes an 8- or 16-bit image as PNG (atomically).
pub fn write_png(path: &Path, image: &DynamicImage) -> Result<(), RenderError> {
    let bytes = encode_png(image).map_err(|source| RenderError::Image {
        path: path.to_path_buf(),
        source,
    })?;
    write_atomic(path, &bytes)
}

/// Writes an 8-bit RGB image as PNG.
pub fn write_png_rgb8(path: &Path, image: &RgbImage) -> Result<(), RenderError> {
    write_png(path, &DynamicImage::ImageRgb8(image.clone()))
}

/// Encodes 8-bit RGB frames of one size as an animated PNG (APNG) that loops forever, each
/// frame shown for `delay_ms` milliseconds. Viewers without APNG support show the first frame.
/// Errors: no frames, or frames of different sizes.
pub fn encode_apng(frames: &[RgbImage], delay_ms: u16) -> Result<Vec<u8>, RenderError> {
    let first = frames.first().ok_or(RenderError::InvalidOption {
        option: "frames",
        reason: "an animation needs at least one frame".into(),
    })?;
    let (w, h) = first.dimensions();
    if let Some(k) = frames.iter().position(|f| f.dimensions() != (w, h)) {
        return Err(RenderError::InvalidOption {
            option: "frames",
            reason: format!(
                "frame {k} is {}×{}, frame 0 is {w}×{h}",
                frames[k].width(),
                frames[k].height()
            ),
        });
    }
    let err = |e: png::EncodingError| RenderError::InvalidOption {
        option: "frames",
        reason: format!("APNG encoding: {e}"),
    };
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Fast);
        enc.set_animated(frames.len() as u32, 0).map_err(err)?;
        enc.set_frame_delay(delay_ms.max(1), 1000).map_err(err)?;
        let mut writer = enc.write_header().map_err(err)?;
        for f in frames {
            writer.write_image_data(f.as_raw()).map_err(err)?;
        }
        writer.finish().map_err(err)?;
    }
    Ok(out)
}

/// Writes a 16-bit single-channel PNG from a row-major buffer of shape `[width · height]`.
pub fn write_png_gray16(
    path: &Path,
    width: u32,
    height: u32,
    values: &[u16],
) -> Result<(), RenderError> {
    let img: ImageBuffer<Luma<u16>, Vec<u16>> =
        ImageBuffer::from_raw(width, height, values.to_vec()).ok_or(RenderError::BufferSize {
            what: "gray16 pixels",
            expected: width as usize * height as usize,
            got: values.len(),
        })?;
    write_png(path, &DynamicImage::ImageLuma16(img))
}

/// Writes a 16-bit RGB PNG from a row-major buffer of shape `[width · height · 3]`.
pub fn write_png_rgb16(
    path: &Path,
    width: u32,
    height: u32,
    values: &[u16],
) -> Result<(), RenderError> {
    let img: ImageBuffer<Rgb<u16>, Vec<u16>> =
        ImageBuffer::from_raw(width, height, values.to_vec()).ok_or(RenderError::BufferSize {
            what: "rgb16 samples",
            expected: width as usize * height as usize * 3,
            got: values.len(),
        })?;
    write_png(path, &DynamicImage::ImageRgb16(img))
}

/// Reads a PNG (or JPEG) file.
pub fn read_image(path: &Path) -> Result<DynamicImage, RenderError> {
    image::open(path).map_err(|source| RenderError::Image {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes float channels to an EXR file (lossless ZIP compression, one layer, f32 samples).
/// Each channel is `(name, row-major values of shape [width · height])`. Readers see the
/// channels sorted by name (the EXR rule).
pub fn write_exr(
    path: &Path,
    width: u32,
    height: u32,
    channels: &[(&str, &[f32])],
) -> Result<(), RenderError> {
    use exr::prelude::*;
    let n = width as usize * height as usize;
    let mut list = Vec::with_capacity(channels.len());
    for (name, values) in channels {
        if values.len() != n {
            return Err(RenderError::BufferSize {
                what: "exr channel",
                expected: n,
                got: values.len(),
            });
        }
        list.push(AnyChannel::new(*name, FlatSamples::F32(values.to_vec())));
    }
    let layer = Layer::new(
        (width as usize, height as usize),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(list)),
    );
    let image = Image::from_layer(layer);
    let tmp = temp_path(path);
    image.write().to_file(&tmp).map_err(|e| RenderError::Exr {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    std::fs::rename(&tmp, path).map_err(|source| RenderError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes a depth buffer (camera z in metres, `+inf` where empty) as a single-channel `Z` EXR.
pub fn write_exr_depth(
    path: &Path,
    width: u32,
    height: u32,
    depth: &[f32],
) -> Result<(), RenderError> {
    write_exr(path, width, height, &[("Z", depth)])
}

/// Writes per-pixel vectors (directions, normals) as an `R, G, B` EXR (x → R, y → G, z → B).
pub fn write_exr_vectors(
    path: &Path,
    width: u32,
    height: u32,
    vectors: &[Vec3],
) -> Result<(), RenderError> {
    let r: Vec<f32> = vectors.iter().map(|v| v.x).collect();
    let g: Vec<f32> = vectors.iter().map(|v| v.y).collect();
    let b: Vec<f32> = vectors.iter().map(|v| v.z).collect();
    write_exr(path, width, height, &[("R", &r), ("G", &g), ("B", &b)])
}

/// Float channels read back from an EXR file.
#[derive(Clone, Debug, PartialEq)]
pub struct ExrChannels {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `(name, row-major values of shape [width · height])`, sorted by name.
    pub channels: Vec<(String, Vec<f32>)>,
}

impl ExrChannels {
    /// The values of channel `name`, if present.
    pub fn channel(&self, name: &str) -> Option<&[f32]> {
        self.channels
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }
}

/// Reads the first layer of an EXR file as `f32` channels.
pub fn read_exr(path: &Path) -> Result<ExrChannels, RenderError> {
    use exr::prelude::*;
    let err = |e: exr::error::Error| RenderError::Exr {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(err)?;
    let layer = image.layer_data;
    let size = layer.size;
    Ok(ExrChannels {
        width: size.width() as u32,
        height: size.height() as u32,
        channels: layer
            .channel_data
            .list
            .iter()
            .map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect()))
            .collect(),
    })
}

/// Height of a contact-sheet label strip.
///
/// # Units
/// Pixels (before scaling: the glyphs are 5×7 cells drawn at `scale` pixels per cell).
const LABEL_ROWS: u32 = 7;

/// Arranges `images` in a grid of `columns` columns (row by row), each cell the size of the
/// largest image, with a light grey gutter; when `labels` is given, each cell gets its label
/// drawn above it in a small built-in bitmap font (letters, digits, `_`, `-`, `.`; other
/// characters are drawn as blanks).
pub fn contact_sheet(
    images: &[&RgbImage],
    labels: Option<&[&str]>,
    columns: u32,
) -> Result<RgbImage, RenderError> {
    if images.is_empty() {
        return Err(RenderError::EmptyContactSheet);
    }
    if let Some(l) = labels
        && l.len() != images.len()
    {
        return Err(RenderError::BufferSize {
            what: "contact sheet labels",
            expected: images.len(),
            got: l.len(),
        });
    }
    let columns = columns.clamp(1, images.len() as u32);
    let rows = (images.len() as u32).div_ceil(columns);
    let cw = images.iter().map(|i| i.width()).max().unwrap_or(1);
    let ch = images.iter().map(|i| i.height()).max().unwrap_or(1);
    let gutter = (cw.min(ch) / 64).max(2);
    let scale = (ch / 256).max(1) * 2;
    let label_h = if labels.is_some() {
        LABEL_ROWS * scale + 2 * gutter
    } else {
        0
    };
    let sw = columns * cw + (columns + 1) * gutter;
    let sh = rows * (ch + label_h) + (rows + 1) * gutter;
    let mut sheet = RgbImage::from_pixel(sw, sh, Rgb([200, 200, 200]));
    for (k, img) in images.iter().enumerate() {
        let (c, r) = (k as u32 % columns, k as u32 / columns);
        let x0 = gutter + c * (cw + gutter);
        let y0 = gutter + r * (ch + label_h + gutter);
        if let Some(l) = labels {
            for y in y0..y0 + label_h {
                for x in x0..x0 + cw {
                    sheet.put_pixel(x, y, Rgb([255, 255, 255]));
                }
            }
            draw_text(&mut sheet, l[k], x0 + gutter, y0 + gutter, scale);
        }
        image::imageops::replace(&mut sheet, *img, x0 as i64, (y0 + label_h) as i64);
    }
    Ok(sheet)
}

/// A 5×7 bitmap glyph: seven rows, the low five bits of each row, bit 4 = leftmost column.
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_lowercase() {
        'a' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'b' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'c' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'd' => [0x1E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1E],
        'e' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'f' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'g' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'h' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'i' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'j' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'k' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'l' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'm' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'n' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'o' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'p' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'r' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        's' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        't' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'u' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'v' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'w' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'x' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'y' => [0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04],
        'z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        '_' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F],
        '-' => [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00],
        '.' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C],
        _ => [0; 7],
    }
}

/// Draws `text` in dark grey with its top-left corner at `(x0, y0)`, `scale` pixels per glyph
/// cell; clipped to the image.
pub fn draw_text(image: &mut RgbImage, text: &str, x0: u32, y0: u32, scale: u32) {
    let scale = scale.max(1);
    for (k, c) in text.chars().enumerate() {
        let g = glyph(c);
        let gx = x0 + k as u32 * 6 * scale;
        for (row, bits) in g.iter().enumerate() {
            for col in 0..5u32 {
                if bits & (0x10 >> col) == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let (x, y) = (gx + col * scale + dx, y0 + row as u32 * scale + dy);
                        if x < image.width() && y < image.height() {
                            image.put_pixel(x, y, Rgb([40, 40, 40]));
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png8_and_png16_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let mut img = RgbImage::new(7, 5);
        for (x, y, p) in img.enumerate_pixels_mut() {
            *p = Rgb([x as u8 * 30, y as u8 * 40, 200]);
        }
        let p8 = dir.path().join("a.png");
        write_png_rgb8(&p8, &img).unwrap();
        assert_eq!(read_image(&p8).unwrap().to_rgb8(), img);

        let vals: Vec<u16> = (0..35).map(|i| (i * 1871) as u16).collect();
        let p16 = dir.path().join("b.png");
        write_png_gray16(&p16, 7, 5, &vals).unwrap();
        let back = read_image(&p16).unwrap();
        assert_eq!(back.color(), image::ColorType::L16);
        assert_eq!(back.to_luma16().into_raw(), vals);

        let rgb: Vec<u16> = (0..105).map(|i| (i * 613) as u16).collect();
        let p16c = dir.path().join("c.png");
        write_png_rgb16(&p16c, 7, 5, &rgb).unwrap();
        assert_eq!(read_image(&p16c).unwrap().to_rgb16().into_raw(), rgb);

        assert!(matches!(
            write_png_gray16(&p16, 7, 6, &vals),
            Err(RenderError::BufferSize { .. })
        ));
        // No temporary files are left behind.
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 3);
    }

    #[test]
    fn exr_round_trip_depth_and_vectors() {
        let dir = tempfile::tempdir().unwrap();
        let depth: Vec<f32> = (0..12)
            .map(|i| {
                if i == 3 {
                    f32::INFINITY
                } else {
                    0.5 + i as f32 * 0.125
                }
            })
            .collect();
        let p = dir.path().join("d.exr");
        write_exr_depth(&p, 4, 3, &depth).unwrap();
        let back = read_exr(&p).unwrap();
        assert_eq!((back.width, back.height), (4, 3));
        assert_eq!(back.channel("Z").unwrap(), depth.as_slice());

        let v: Vec<Vec3> = (0..12)
            .map(|i| Vec3::new(i as f32, -(i as f32) * 0.5, 1.0 / (1.0 + i as f32)))
            .collect();
        let p = dir.path().join("n.exr");
        write_exr_vectors(&p, 4, 3, &v).unwrap();
        let back = read_exr(&p).unwrap();
        let (r, g, b) = (
            back.channel("R").unwrap(),
            back.channel("G").unwrap(),
            back.channel("B").unwrap(),
        );
        for i in 0..12 {
            assert_eq!(Vec3::new(r[i], g[i], b[i]), v[i]);
        }
        assert!(write_exr_depth(&p, 5, 3, &depth).is_err());
    }

    #[test]
    fn apng_round_trips_frame_count_and_size() {
        let frames: Vec<RgbImage> = (0..5)
            .map(|k| RgbImage::from_pixel(20, 12, Rgb([k as u8 * 50, 10, 200])))
            .collect();
        let bytes = encode_apng(&frames, 80).unwrap();
        let mut reader = png::Decoder::new(Cursor::new(&bytes)).read_info().unwrap();
        let ac = reader.info().animation_control.unwrap();
        assert_eq!(ac.num_frames, 5);
        assert_eq!((reader.info().width, reader.info().height), (20, 12));
        let mut buf = vec![0u8; reader.output_buffer_size().unwrap()];
        for k in 0..5u8 {
            reader.next_frame(&mut buf).unwrap();
            assert_eq!(&buf[..3], &[k * 50, 10, 200]);
        }
        assert!(encode_apng(&[], 80).is_err());
        let mixed = [RgbImage::new(4, 4), RgbImage::new(4, 5)];
        assert!(encode_apng(&mixed, 80).is_err());
    }

    #[test]
    fn contact_sheet_layout_and_labels() {
        let imgs: Vec<RgbImage> = (0..6)
            .map(|k| RgbImage::from_pixel(40, 30, Rgb([k as u8 * 40, 0, 0])))
            .collect();
        let refs: Vec<&RgbImage> = imgs.iter().collect();
        let sheet = contact_sheet(&refs, None, 3).unwrap();
        let g = 2;
        assert_eq!(sheet.width(), 3 * 40 + 4 * g);
        assert_eq!(sheet.height(), 2 * 30 + 3 * g);
        // Image 4 sits in row 1, column 1.
        let (x, y) = (g + 40 + g + 5, g + 30 + g + 5);
        assert_eq!(sheet.get_pixel(x, y), &Rgb([160, 0, 0]));
        let labels = ["front", "left", "back", "right", "top_left", "top_right"];
        let labelled = contact_sheet(&refs, Some(&labels), 3).unwrap();
        assert!(labelled.height() > sheet.height());
        let dark = labelled.pixels().filter(|p| p.0 == [40, 40, 40]).count();
        assert!(dark > 50, "labels drawn: {dark}");
        assert!(contact_sheet(&[], None, 2).is_err());
        assert!(contact_sheet(&refs, Some(&labels[..2]), 2).is_err());
    }
}
