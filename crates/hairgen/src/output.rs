//! The output folder (docs/design.md §2), written atomically: everything goes into a temporary
//! sibling folder that is renamed into place at the end, so a failure leaves no half-written
//! folder behind.

use std::path::{Path, PathBuf};

use hair_groom::Groom;
use hair_render::{StrandOptions, Strands, View, rasterize_strands};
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
    move |e| PipelineError::Input(format!("{}: {e}", path.display()))
}

/// Renders the strands from every view over the bust's depth (Kajiya–Kay shading) and lays the
/// pictures out in a labelled contact sheet.
pub fn strand_contact_sheet(
    groom: &Groom,
    views: &[View],
    occluders: Option<&[Vec<f32>]>,
) -> Result<RgbImage, PipelineError> {
    let strands = Strands::new(groom.points(), groom.offsets())
        .map_err(|e| PipelineError::Internal(e.to_string()))?;
    let mut images = Vec::new();
    for (k, v) in views.iter().enumerate() {
        let occ = occluders.and_then(|o| o.get(k)).map(Vec::as_slice);
        let img = rasterize_strands(&strands, &v.camera, occ, &StrandOptions::default())
            .map_err(|e| PipelineError::Internal(e.to_string()))?;
        images.push(img.to_rgb([0.95, 0.95, 0.95]));
    }
    let refs: Vec<&RgbImage> = images.iter().collect();
    let names: Vec<&str> = views.iter().map(|v| v.name.as_str()).collect();
    hair_render::io::contact_sheet(&refs, Some(&names), 3)
        .map_err(|e| PipelineError::Internal(e.to_string()))
}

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
            hair_groom::write_groom(&path, groom)
                .map_err(|e| PipelineError::Internal(format!("{}: {e}", path.display())))?;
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
/// `strands.abc`), `hair_mesh.ply`, `views/cameras.json` + `views/<name>.render.png`, `preview/strands.png`,
/// `preview/renders.png`, `report.json`. Returns the final folder.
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
        return Err(PipelineError::Input(format!(
            "{} already exists; choose another --out or pass --force to replace it",
            out.display()
        )));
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
    hair_render::write_views_dir(dir, views, renders)
        .map_err(|e| PipelineError::Internal(e.to_string()))?;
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
    hair_mesh::io::write_mesh(&dir.join("hair_mesh.ply"), &rec.hair_mesh)
        .map_err(|e| PipelineError::Internal(e.to_string()))?;
    hair_render::write_cameras_json(&views_dir.join("cameras.json"), &rec.views)
        .map_err(|e| PipelineError::Internal(e.to_string()))?;
    for (v, img) in rec.views.iter().zip(&rec.renders) {
        hair_render::io::write_png_rgb8(&views_dir.join(format!("{}.render.png", v.name)), img)
            .map_err(|e| PipelineError::Internal(e.to_string()))?;
    }
    let refs: Vec<&RgbImage> = rec.renders.iter().collect();
    let names: Vec<&str> = rec.views.iter().map(|v| v.name.as_str()).collect();
    let sheet = hair_render::io::contact_sheet(&refs, Some(&names), 3)
        .map_err(|e| PipelineError::Internal(e.to_string()))?;
    hair_render::io::write_png_rgb8(&preview.join("renders.png"), &sheet)
        .map_err(|e| PipelineError::Internal(e.to_string()))?;
    let strands = strand_contact_sheet(&rec.groom, &rec.views, Some(&rec.bust_depth))?;
    hair_render::io::write_png_rgb8(&preview.join("strands.png"), &strands)
        .map_err(|e| PipelineError::Internal(e.to_string()))?;
    let mut report = rec.report.clone();
    report.files = files;
    let report = serde_json::to_string_pretty(&report)
        .map_err(|e| PipelineError::Internal(e.to_string()))?;
    std::fs::write(dir.join("report.json"), report).map_err(io_err(dir))?;
    Ok(())
}
