//! The output folder (docs/design.md §2), written atomically: everything goes into a temporary
//! sibling folder that is renamed into place at the end, so a failure leaves no half-written
//! folder behind.

use std::path::{Path, PathBuf};

use hair_groom::Groom;
use hair_mesh::TriMesh;
use hair_render::{PreviewOptions, Strands, View, render_preview};
use image::RgbImage;

use rayon::prelude::*;

use crate::config::{DEFAULT_FORMATS, GroomFile};
use crate::pipeline::{FileReport, PipelineError, Reconstruction};

/// What to do when the output folder exists.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Existing {
    /// Refuse (the default: inputs and earlier results are never overwritten silently).
    Refuse,
    /// Replace it.
    Replace,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> PipelineError + '_ {
    move |e| PipelineError::write(path, e)
}

/// The groom as [`hair_render::render_preview`] draws it: its points, offsets and (when it
/// has them) per-point colours.
fn preview_strands(groom: &Groom) -> Result<Strands<'_>, PipelineError> {
    let s = Strands::new(groom.points(), groom.offsets())
        .map_err(|e| PipelineError::Internal(e.to_string()))?;
    match groom.point_colors() {
        Some(c) => s
            .with_colors(c)
            .map_err(|e| PipelineError::Internal(e.to_string())),
        None => Ok(s),
    }
}

/// The groom over `head` from every view ([`hair_render::render_preview`], default options),
/// in parallel over views, in the order of `views`.
fn preview_images(
    groom: &Groom,
    views: &[View],
    head: Option<&TriMesh>,
) -> Result<Vec<RgbImage>, PipelineError> {
    let strands = preview_strands(groom)?;
    let opts = PreviewOptions::default();
    views
        .par_iter()
        .map(|v| {
            render_preview(&strands, head, &v.camera, &opts)
                .map(|p| p.image)
                .map_err(|e| PipelineError::Internal(e.to_string()))
        })
        .collect()
}

/// Renders the groom from every view over the head (`head`: shaded skin grey, hiding strands
/// behind it) with the hair model of [`hair_render::preview`] in the groom's colours (its
/// per-point colours, else a brown), in parallel over views, and lays the pictures out in a
/// labelled contact sheet.
pub fn strand_contact_sheet(
    groom: &Groom,
    views: &[View],
    head: Option<&TriMesh>,
) -> Result<RgbImage, PipelineError> {
    let images = preview_images(groom, views, head)?;
    let refs: Vec<&RgbImage> = images.iter().collect();
    let names: Vec<&str> = views.iter().map(|v| v.name.as_str()).collect();
    hair_render::io::contact_sheet(&refs, Some(&names), 3)
        .map_err(|e| PipelineError::Internal(e.to_string()))
}

/// Frame delay of the turntable.
///
/// # Units
/// Milliseconds.
pub const TURNTABLE_FRAME_MS: u16 = 80;

/// The turntable: `frames` views of `size`² pixels orbiting the head and the groom about the
/// vertical axis ([`hair_render::turntable_views`], 15° above the centre), rendered like
/// [`strand_contact_sheet`]'s views, as an animated PNG (APNG, looping,
/// [`TURNTABLE_FRAME_MS`] per frame). Errors: `frames == 0`, an empty groom without a head.
pub fn turntable_png(
    groom: &Groom,
    head: Option<&TriMesh>,
    frames: usize,
    size: u32,
) -> Result<Vec<u8>, PipelineError> {
    let mut points = groom.points().to_vec();
    if let Some(h) = head {
        points.extend_from_slice(h.positions());
    }
    let vopts = hair_render::ViewOptions::default().with_size(size);
    let views = hair_render::turntable_views(
        &points,
        frames,
        hair_render::preview::DEFAULT_TURNTABLE_ELEVATION_DEG,
        &vopts,
    )
    .map_err(|e| PipelineError::input("--turntable", e))?;
    let images = preview_images(groom, &views, head)?;
    hair_render::io::encode_apng(&images, TURNTABLE_FRAME_MS)
        .map_err(|e| PipelineError::Internal(e.to_string()))
}

/// Longest side of each view of `preview/strands.png`: the views' cameras scaled down to it
/// (the six views of a 50k-strand groom take 1.0 s on 2 cores at 512², 2.0 s at 1024², for a
/// sheet of 3072 × 2048 pixels where 1536 × 1024 shows the same groom; `hairgen preview
/// --size` draws larger ones).
///
/// # Units
/// Pixels.
pub const MAX_PREVIEW_SIZE: u32 = 512;

/// Side of the turntable's frames: the views' size, at most [`MAX_TURNTABLE_SIZE`].
///
/// # Units
/// Pixels.
pub const MAX_TURNTABLE_SIZE: u32 = 512;

/// Writes `groom` as `dir/strands.<ext>` for every format, in parallel (one task per file; each
/// writer is sequential, so the bytes do not depend on the thread count), each file written to a
/// temporary sibling and renamed into place. Returns the bytes and write seconds per file, in
/// the order of `formats`; on an error the first failing file (in that order) is reported.
pub fn write_groom_files(
    dir: &Path,
    groom: &Groom,
    formats: &[GroomFile],
) -> Result<Vec<FileReport>, PipelineError> {
    formats
        .par_iter()
        .map(|f| {
            let name = f.file_name();
            let path = dir.join(&name);
            let t = std::time::Instant::now();
            hair_groom::write_groom(&path, groom).map_err(|e| PipelineError::write(&path, e))?;
            let write_seconds = t.elapsed().as_secs_f64();
            let bytes = std::fs::metadata(&path).map_err(io_err(&path))?.len();
            Ok(FileReport {
                name,
                bytes,
                write_seconds,
            })
        })
        .collect::<Vec<_>>()
        .into_iter()
        .collect()
}

/// Writes a reconstruction into `out`: the groom files of `[output] formats` (default
/// `strands.abc`), `hair_mesh.ply`, `views/cameras.json` +
/// `views/<name>.render.png`, `preview/strands.png` (the groom over the shaded head),
/// `preview/renders.png`, `preview/turntable.png` when `[output] turntable` asks for one,
/// `report.json`. Returns the final folder.
pub fn write_output(
    out: &Path,
    rec: &Reconstruction,
    existing: Existing,
) -> Result<PathBuf, PipelineError> {
    write_dir_atomically(out, existing, |tmp| write_reconstruction(tmp, rec))
}

/// Runs `fill` on a temporary sibling folder of `out` and renames it to `out` when `fill`
/// succeeds; on failure the temporary folder is removed and `out` is untouched.
pub fn write_dir_atomically(
    out: &Path,
    existing: Existing,
    fill: impl FnOnce(&Path) -> Result<(), PipelineError>,
) -> Result<PathBuf, PipelineError> {
    if out.exists() && existing == Existing::Refuse {
        return Err(PipelineError::input(
            out.display(),
            "already exists; choose another --out or pass --force to replace it",
        ));
    }
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(io_err(parent))?;
    let name = out
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(io_err(&tmp))?;
    }
    std::fs::create_dir_all(&tmp).map_err(io_err(&tmp))?;
    if let Err(e) = fill(&tmp) {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    if out.exists() {
        std::fs::remove_dir_all(out).map_err(io_err(out))?;
    }
    std::fs::rename(&tmp, out).map_err(io_err(out))?;
    Ok(out.to_path_buf())
}

/// Writes a views folder for an LMM or a person: `cameras.json`, `<name>.render.png` per view
/// and `PROMPTS.md` (the three prompts and the file names to fill in).
pub fn write_views_folder(
    dir: &Path,
    views: &[View],
    renders: &[RgbImage],
) -> Result<(), PipelineError> {
    hair_render::write_views_dir(dir, views, renders).map_err(|e| PipelineError::write(dir, e))?;
    let names: Vec<&str> = views.iter().map(|v| v.name.as_str()).collect();
    let (w, h) = views
        .first()
        .map(|v| (v.camera.width, v.camera.height))
        .unwrap_or((0, 0));
    foundation_clients::write_prompts_md(
        dir,
        &names,
        &foundation_clients::PromptSet::default(),
        w,
        h,
    )
    .map_err(|e| PipelineError::Internal(e.to_string()))?;
    Ok(())
}

/// Writes a reconstruction's files into an existing folder `dir` (see [`write_output`]).
pub fn write_reconstruction(dir: &Path, rec: &Reconstruction) -> Result<(), PipelineError> {
    write_into(dir, rec)
}

fn write_into(dir: &Path, rec: &Reconstruction) -> Result<(), PipelineError> {
    let views_dir = dir.join("views");
    let preview = dir.join("preview");
    std::fs::create_dir_all(&views_dir).map_err(io_err(&views_dir))?;
    std::fs::create_dir_all(&preview).map_err(io_err(&preview))?;
    let formats = rec
        .report
        .config
        .as_ref()
        .map_or(DEFAULT_FORMATS.to_vec(), |c| c.output.formats.clone());
    let files = write_groom_files(dir, &rec.groom, &formats)?;
    let mesh_path = dir.join("hair_mesh.ply");
    hair_mesh::io::write_mesh(&mesh_path, &rec.hair_mesh)
        .map_err(|e| PipelineError::write(&mesh_path, e))?;
    let cameras = views_dir.join("cameras.json");
    hair_render::write_cameras_json(&cameras, &rec.views)
        .map_err(|e| PipelineError::write(&cameras, e))?;
    for (v, img) in rec.views.iter().zip(&rec.renders) {
        let path = views_dir.join(format!("{}.render.png", v.name));
        hair_render::io::write_png_rgb8(&path, img).map_err(|e| PipelineError::write(&path, e))?;
    }
    let refs: Vec<&RgbImage> = rec.renders.iter().collect();
    let names: Vec<&str> = rec.views.iter().map(|v| v.name.as_str()).collect();
    let sheet = hair_render::io::contact_sheet(&refs, Some(&names), 3)
        .map_err(|e| PipelineError::Internal(e.to_string()))?;
    let path = preview.join("renders.png");
    hair_render::io::write_png_rgb8(&path, &sheet).map_err(|e| PipelineError::write(&path, e))?;
    let t = std::time::Instant::now();
    let small: Vec<View> = rec
        .views
        .iter()
        .map(|v| View::new(v.name.clone(), v.camera.downscaled(MAX_PREVIEW_SIZE)))
        .collect();
    let strands = strand_contact_sheet(&rec.groom, &small, Some(&rec.head))?;
    let preview_seconds = t.elapsed().as_secs_f64();
    let path = preview.join("strands.png");
    hair_render::io::write_png_rgb8(&path, &strands).map_err(|e| PipelineError::write(&path, e))?;
    let mut report = rec.report.clone();
    report.files = files;
    report
        .stage_seconds
        .push(("preview".to_string(), preview_seconds));
    let frames = rec.report.config.as_ref().map_or(0, |c| c.output.turntable);
    if frames > 0 {
        let t = std::time::Instant::now();
        let size = rec.views.first().map_or(MAX_TURNTABLE_SIZE, |v| {
            v.camera.width.min(MAX_TURNTABLE_SIZE)
        });
        let apng = turntable_png(&rec.groom, Some(&rec.head), frames, size)?;
        let path = preview.join("turntable.png");
        hair_render::io::write_atomic(&path, &apng).map_err(|e| PipelineError::write(&path, e))?;
        report
            .stage_seconds
            .push(("turntable".to_string(), t.elapsed().as_secs_f64()));
    }
    let report = serde_json::to_string_pretty(&report)
        .map_err(|e| PipelineError::Internal(e.to_string()))?;
    std::fs::write(dir.join("report.json"), report).map_err(io_err(dir))?;
    Ok(())
}
