//! Validation of what a backend returned, before anything downstream trusts it.
//!
//! - Images: decode (PNG/JPEG/WebP), size as requested ([`SizeCheck`]), not all black.
//! - GLB (glTF 2.0 binary, Khronos spec §"GLB File Format Specification"): 12-byte header
//!   `magic = 0x46546C67 ("glTF"), version = 2, length = total bytes`, then chunks
//!   `(chunkLength: u32, chunkType: u32, data)`, little-endian; the first chunk is JSON
//!   (`0x4E4F534A`) and parses as a JSON object with an `asset`; an optional BIN chunk
//!   (`0x004E4942`) follows; every chunk lies inside `length` and `chunkLength` is a multiple of 4.
//!   No geometry is decoded here (that is `hair-mesh`'s job).
//! - Text meshes (OBJ/PLY/glTF JSON): a cheap sanity check of the header.

use image::GenericImageView;

use crate::error::ClientError;
use crate::types::{MeshFormat, SizeCheck};

/// GLB magic, `"glTF"` read as little-endian u32.
pub const GLB_MAGIC: u32 = 0x4654_6C67;
/// GLB JSON chunk type, `"JSON"`.
pub const GLB_CHUNK_JSON: u32 = 0x4E4F_534A;
/// GLB binary chunk type, `"BIN\0"`.
pub const GLB_CHUNK_BIN: u32 = 0x004E_4942;
/// A pixel counts as black when every channel is at most this value (0–255).
pub const DEFAULT_BLACK_THRESHOLD: u8 = 8;

/// What [`validate_glb`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GlbInfo {
    /// Length of the JSON chunk.
    ///
    /// # Units
    /// bytes.
    pub json_length: u32,
    /// Length of the BIN chunk, if there is one.
    ///
    /// # Units
    /// bytes.
    pub bin_length: Option<u32>,
}

fn le_u32(bytes: &[u8], at: usize) -> Option<u32> {
    bytes
        .get(at..at + 4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Checks the GLB container of `bytes` (see the module docs). `what` names the file in errors.
///
/// # Errors
/// [`ClientError::InvalidGlb`] saying which field is wrong.
pub fn validate_glb(bytes: &[u8], what: &str) -> Result<GlbInfo, ClientError> {
    let bad = |reason: String| ClientError::InvalidGlb {
        what: what.to_owned(),
        reason,
    };
    if bytes.len() < 20 {
        return Err(bad(format!(
            "only {} bytes; a GLB has a 12-byte header and a JSON chunk",
            bytes.len()
        )));
    }
    let magic = le_u32(bytes, 0).expect("length checked above");
    if magic != GLB_MAGIC {
        let head: String = String::from_utf8_lossy(&bytes[..bytes.len().min(16)]).into();
        return Err(bad(format!("magic is {head:?}, not \"glTF\"")));
    }
    let version = le_u32(bytes, 4).expect("length checked above");
    if version != 2 {
        return Err(bad(format!(
            "container version {version}, only 2 is supported"
        )));
    }
    let total = le_u32(bytes, 8).expect("length checked above") as usize;
    if total > bytes.len() {
        return Err(bad(format!(
            "header declares {total} bytes but only {} arrived (truncated download?)",
            bytes.len()
        )));
    }
    if total < 20 {
        return Err(bad(format!(
            "header declares {total} bytes, less than header + chunk header"
        )));
    }
    let json_length = le_u32(bytes, 12).expect("length checked above");
    let json_type = le_u32(bytes, 16).expect("length checked above");
    if json_type != GLB_CHUNK_JSON {
        return Err(bad(format!(
            "first chunk has type 0x{json_type:08X}, not JSON (0x4E4F534A)"
        )));
    }
    let json_end = 20usize
        .checked_add(json_length as usize)
        .filter(|&e| e <= total)
        .ok_or_else(|| {
            bad(format!(
                "JSON chunk of {json_length} bytes runs past the declared length {total}"
            ))
        })?;
    if !json_length.is_multiple_of(4) {
        return Err(bad(format!(
            "JSON chunk length {json_length} is not a multiple of 4"
        )));
    }
    let json: serde_json::Value = serde_json::from_slice(&bytes[20..json_end])
        .map_err(|e| bad(format!("JSON chunk does not parse: {e}")))?;
    if json.get("asset").is_none() {
        return Err(bad("JSON chunk has no \"asset\" object".to_owned()));
    }
    let mut bin_length = None;
    if json_end < total {
        let len = le_u32(bytes, json_end)
            .ok_or_else(|| bad("truncated chunk header after JSON".to_owned()))?;
        let ty = le_u32(bytes, json_end + 4)
            .ok_or_else(|| bad("truncated chunk header after JSON".to_owned()))?;
        let end = (json_end + 8)
            .checked_add(len as usize)
            .filter(|&e| e <= total)
            .ok_or_else(|| {
                bad(format!(
                    "chunk of {len} bytes after JSON runs past the declared length {total}"
                ))
            })?;
        let _ = end;
        if ty == GLB_CHUNK_BIN {
            bin_length = Some(len);
        }
    }
    Ok(GlbInfo {
        json_length,
        bin_length,
    })
}

/// Validates a mesh in `format`: GLB via [`validate_glb`], text formats by their header.
///
/// # Errors
/// [`ClientError::InvalidGlb`] or [`ClientError::InvalidMesh`].
pub fn validate_mesh(bytes: &[u8], format: MeshFormat, what: &str) -> Result<(), ClientError> {
    let bad = |reason: &str| ClientError::InvalidMesh {
        what: what.to_owned(),
        format: format.extension().to_owned(),
        reason: reason.to_owned(),
    };
    match format {
        MeshFormat::Glb => validate_glb(bytes, what).map(|_| ()),
        MeshFormat::Obj => {
            let text = String::from_utf8_lossy(&bytes[..bytes.len().min(1 << 20)]);
            let has_v = text.lines().any(|l| l.trim_start().starts_with("v "));
            if has_v {
                Ok(())
            } else {
                Err(bad("no vertex (`v x y z`) line"))
            }
        }
        MeshFormat::Ply => {
            if bytes.starts_with(b"ply") && bytes.windows(10).any(|w| w == b"end_header") {
                Ok(())
            } else {
                Err(bad("missing `ply` magic or `end_header`"))
            }
        }
        MeshFormat::Gltf => {
            let v: serde_json::Value =
                serde_json::from_slice(bytes).map_err(|e| bad(&format!("not JSON: {e}")))?;
            if v.get("asset").is_some() {
                Ok(())
            } else {
                Err(bad("no \"asset\" object"))
            }
        }
        MeshFormat::Stl | MeshFormat::Fbx => {
            if bytes.len() >= 84 {
                Ok(())
            } else {
                Err(bad("file too short"))
            }
        }
    }
}

/// Image validation options.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct ImageChecks {
    /// Reject images whose every pixel is black (default true): a failed generation.
    pub reject_all_black: bool,
    /// Channel value at or below which a pixel is black (default [`DEFAULT_BLACK_THRESHOLD`]).
    pub black_threshold: u8,
}

impl Default for ImageChecks {
    fn default() -> Self {
        ImageChecks {
            reject_all_black: true,
            black_threshold: DEFAULT_BLACK_THRESHOLD,
        }
    }
}

impl ImageChecks {
    /// Sets [`Self::reject_all_black`].
    pub fn with_reject_all_black(mut self, v: bool) -> Self {
        self.reject_all_black = v;
        self
    }
}

/// Width and height of encoded image bytes, read from the header only.
///
/// # Errors
/// [`ClientError::InvalidImage`] when the format is unknown or the header is broken.
pub fn image_dimensions(bytes: &[u8], what: &str) -> Result<(u32, u32), ClientError> {
    image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| ClientError::InvalidImage {
            what: what.to_owned(),
            reason: e.to_string(),
        })?
        .into_dimensions()
        .map_err(|e| ClientError::InvalidImage {
            what: what.to_owned(),
            reason: e.to_string(),
        })
}

/// Decodes `bytes`, checks its size against `expected` (`None` = any) and blackness.
/// Returns `(width, height)` in pixels.
///
/// # Errors
/// [`ClientError::InvalidImage`], [`ClientError::ImageSizeMismatch`], [`ClientError::BlackImage`].
pub fn validate_image(
    bytes: &[u8],
    expected: Option<(u32, u32)>,
    checks: &ImageChecks,
    what: &str,
) -> Result<(u32, u32), ClientError> {
    let img = image::load_from_memory(bytes).map_err(|e| ClientError::InvalidImage {
        what: what.to_owned(),
        reason: e.to_string(),
    })?;
    let (w, h) = img.dimensions();
    if let Some((ew, eh)) = expected
        && (ew, eh) != (w, h)
    {
        return Err(ClientError::ImageSizeMismatch {
            what: what.to_owned(),
            expected_width: ew,
            expected_height: eh,
            got_width: w,
            got_height: h,
        });
    }
    if checks.reject_all_black {
        let rgb = img.to_rgb8();
        let max_value = rgb.as_raw().iter().copied().max().unwrap_or(0);
        if max_value <= checks.black_threshold {
            return Err(ClientError::BlackImage {
                what: what.to_owned(),
                max_value,
            });
        }
    }
    Ok((w, h))
}

/// The size an answer must have for `check`, given the input image.
///
/// # Errors
/// [`ClientError::InvalidImage`] when `check` is `SameAsInput` and the input does not decode.
pub fn expected_size(check: SizeCheck, input: &[u8]) -> Result<Option<(u32, u32)>, ClientError> {
    match check {
        SizeCheck::Any => Ok(None),
        SizeCheck::Exact { width, height } => Ok(Some((width, height))),
        SizeCheck::SameAsInput => image_dimensions(input, "input image").map(Some),
    }
}

/// A minimal valid GLB (one JSON chunk `{"asset":{"version":"2.0"}}` + an empty BIN chunk), for
/// tests and mocks.
pub fn minimal_glb() -> Vec<u8> {
    let mut json = br#"{"asset":{"version":"2.0"}}"#.to_vec();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let bin = [0u8; 4];
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(&GLB_MAGIC.to_le_bytes());
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(&GLB_CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(&GLB_CHUNK_BIN.to_le_bytes());
    out.extend_from_slice(&bin);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(w: u32, h: u32, value: u8) -> Vec<u8> {
        let img = image::RgbImage::from_pixel(w, h, image::Rgb([value, value, value]));
        let mut out = Vec::new();
        image::DynamicImage::ImageRgb8(img)
            .write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
            .unwrap();
        out
    }

    #[test]
    fn good_glb_passes() {
        let g = minimal_glb();
        let info = validate_glb(&g, "t").unwrap();
        assert_eq!(info.json_length % 4, 0);
        assert_eq!(info.bin_length, Some(4));
        assert_eq!(MeshFormat::sniff(&g), Some(MeshFormat::Glb));
    }

    #[test]
    fn broken_glbs_fail_with_reasons() {
        let g = minimal_glb();
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (b"not a glb at all, really".to_vec(), "magic"),
            (g[..g.len() - 3].to_vec(), "truncated"),
            (
                {
                    let mut b = g.clone();
                    b[4] = 1;
                    b
                },
                "version",
            ),
            (
                {
                    let mut b = g.clone();
                    b[16] = b'X';
                    b
                },
                "not JSON",
            ),
            (
                {
                    let mut b = g.clone();
                    b[12] = 200;
                    b
                },
                "runs past",
            ),
            (
                {
                    let mut b = g.clone();
                    b[20] = b'#';
                    b
                },
                "does not parse",
            ),
            (g[..10].to_vec(), "only 10 bytes"),
        ];
        for (bytes, needle) in cases {
            let e = validate_glb(&bytes, "x.glb").unwrap_err().to_string();
            assert!(e.contains(needle), "{e:?} should mention {needle:?}");
        }
    }

    #[test]
    fn image_checks() {
        let ok = png(8, 6, 128);
        assert_eq!(
            validate_image(&ok, Some((8, 6)), &ImageChecks::default(), "t").unwrap(),
            (8, 6)
        );
        let e = validate_image(&ok, Some((8, 8)), &ImageChecks::default(), "t").unwrap_err();
        assert!(matches!(
            e,
            ClientError::ImageSizeMismatch {
                got_width: 8,
                got_height: 6,
                ..
            }
        ));
        let black = png(4, 4, 3);
        assert!(matches!(
            validate_image(&black, None, &ImageChecks::default(), "t"),
            Err(ClientError::BlackImage { max_value: 3, .. })
        ));
        assert!(
            validate_image(
                &black,
                None,
                &ImageChecks::default().with_reject_all_black(false),
                "t"
            )
            .is_ok()
        );
        assert!(matches!(
            validate_image(b"garbage", None, &ImageChecks::default(), "t"),
            Err(ClientError::InvalidImage { .. })
        ));
        assert_eq!(image_dimensions(&ok, "t").unwrap(), (8, 6));
    }

    #[test]
    fn text_meshes() {
        assert!(
            validate_mesh(
                b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
                MeshFormat::Obj,
                "t"
            )
            .is_ok()
        );
        assert!(validate_mesh(b"<html>", MeshFormat::Obj, "t").is_err());
        assert!(
            validate_mesh(b"ply\nformat ascii 1.0\nend_header\n", MeshFormat::Ply, "t").is_ok()
        );
        assert!(validate_mesh(b"ply\nformat", MeshFormat::Ply, "t").is_err());
    }
}
