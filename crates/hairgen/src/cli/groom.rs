//! `hairgen groom` (artist modifiers) and `hairgen eval`.

use super::*;

#[allow(clippy::too_many_arguments)]
pub(crate) fn groom_cmd(
    input: &Path,
    out: &Path,
    scale: Option<f32>,
    fuzz: Option<f32>,
    curl: Option<f32>,
    clump: Option<f32>,
    densify: Option<usize>,
    guides: Option<usize>,
    seed: u64,
    force: bool,
) -> Result<(), CliError> {
    use hair_groom::modifiers as m;
    if out.exists() && !force {
        return Err(CliError::input(
            out.display(),
            "already exists; choose another --out or pass --force to replace it",
        ));
    }
    let mut g = read_any_groom(input)?;
    let e = CliError::from;
    if let Some(f) = scale {
        g = m::scale_length(
            &g,
            &m::LengthScaleOptions::default()
                .with_factor(f)
                .with_seed(seed),
        )
        .map_err(e)?;
    }
    if let Some(r) = curl {
        g = m::curl(
            &g,
            &m::CurlOptions::default().with_radius(r).with_seed(seed),
        )
        .map_err(e)?;
    }
    if let Some(a) = clump {
        g = m::clump(&g, &m::ClumpOptions::default().with_amount(a)).map_err(e)?;
    }
    if let Some(a) = fuzz {
        g = m::fuzz(
            &g,
            &m::FuzzOptions::default().with_amplitude(a).with_seed(seed),
        )
        .map_err(e)?;
    }
    if let Some(n) = densify {
        g = m::densify(
            &g,
            &m::DensifyOptions::default()
                .with_children_per_source(n)
                .with_seed(seed),
        )
        .map_err(e)?;
    }
    if let Some(n) = guides {
        g = m::select_guides(
            &g,
            &m::GuideSelectionOptions::default()
                .with_count(m::GuideCount::Count(n))
                .with_seed(seed),
        )
        .map_err(e)?;
    }
    hair_groom::write_groom(out, &g).map_err(|e| PipelineError::write(out, e))?;
    println!(
        "hairgen: wrote {} strands ({} points) to {}",
        g.strand_count(),
        g.point_count(),
        out.display()
    );
    Ok(())
}

pub(crate) fn eval_cmd(pred: &Path, gt: &Path, out: Option<&Path>) -> Result<(), CliError> {
    let p = read_any_groom(pred)?;
    let g = read_any_groom(gt)?;
    let bust = BustTemplate::bundled()?;
    let ctx = hairgen::eval::EvalContext::new()
        .with_bust(&bust.mesh)
        .with_scalp(&bust.scalp_patch);
    let r = hairgen::eval::evaluate(&p, &g, &ctx, &hairgen::eval::EvalOptions::default())
        .map_err(|e| CliError::input(format!("{} vs {}", pred.display(), gt.display()), e))?;
    let json = r.to_json();
    println!("{json}");
    if let Some(o) = out {
        std::fs::write(o, &json).map_err(|e| PipelineError::write(o, e))?;
    }
    Ok(())
}

pub(crate) fn export_cmd(input: &Path, to: &Path) -> Result<(), CliError> {
    let g = read_any_groom(input)?;
    hair_groom::write_groom(to, &g).map_err(|e| PipelineError::write(to, e))?;
    println!(
        "hairgen: wrote {} strands to {}",
        g.strand_count(),
        to.display()
    );
    Ok(())
}

pub(crate) fn preview_cmd(input: &Path, out: &Path, size: u32, head: bool) -> Result<(), CliError> {
    let g = read_any_groom(input)?;
    if g.strand_count() == 0 {
        return Err(CliError::input(input.display(), "the groom has no strands"));
    }
    if !(16..=4096).contains(&size) {
        return Err(CliError::usage(
            "--size",
            format!("must be in 16..=4096 pixels, got {size}"),
        ));
    }
    let bust = head.then(BustTemplate::bundled).transpose()?;
    let mut framed = g.points().to_vec();
    if let Some(b) = &bust {
        framed.extend_from_slice(b.mesh.positions());
    }
    let vopts = hair_render::ViewOptions::default().with_size(size);
    let views = hair_render::standard_views_for_points(&framed, &vopts)?;
    let sheet = strand_contact_sheet(&g, &views, bust.as_ref().map(|b| &b.mesh))?;
    hair_render::io::write_png_rgb8(out, &sheet)?;
    println!("hairgen: wrote {}", out.display());
    Ok(())
}
