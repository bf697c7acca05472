//! The `hairgen` command-line tool.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use hairgen::output::{Existing, strand_contact_sheet, write_output};
use hairgen::{BustTemplate, Config, reconstruct_cards};

#[derive(Parser)]
#[command(
    name = "hairgen",
    version,
    about = "Strand-based 3D hairstyles from one portrait (or a head+hair mesh)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args, Clone)]
struct Common {
    /// Number of strands to trace.
    #[arg(long)]
    strands: Option<usize>,
    /// Number of graph samples (volume + surface).
    #[arg(long)]
    samples: Option<usize>,
    /// Master seed (same inputs + seed ⇒ identical output).
    #[arg(long)]
    seed: Option<u64>,
    /// Size of the rendered views in pixels.
    #[arg(long)]
    view_size: Option<u32>,
    /// A TOML configuration file (CLI flags override it).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Replace the output folder if it exists.
    #[arg(long)]
    force: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Runs the whole pipeline offline on the bundled default (a MakeHuman ponytail proxy on the
    /// bundled bust, with its strand texture as classical guidance).
    Demo {
        /// Output folder.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Which bundled hair proxy: ponytail01, long01, bob01, short02.
        #[arg(long, default_value = "ponytail01")]
        hair: String,
        #[command(flatten)]
        common: Common,
    },
    /// Reconstructs strands from hair cards (OBJ/GLB/PLY with UVs and a strand texture) on a bust.
    Cards {
        /// The hair cards mesh, in the bust's frame.
        #[arg(long)]
        cards: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Bust mesh (default: the bundled MakeHuman bust).
        #[arg(long, requires_all = ["scalp", "landmarks"])]
        bust: Option<PathBuf>,
        /// Scalp vertex list JSON `{"vertices":[...]}`.
        #[arg(long)]
        scalp: Option<PathBuf>,
        /// Landmarks JSON.
        #[arg(long)]
        landmarks: Option<PathBuf>,
        #[command(flatten)]
        common: Common,
    },
    /// Converts a groom file; the format follows the extension (.hair .data .bin .ply .obj .usda .abc).
    Export {
        /// Input groom.
        input: PathBuf,
        /// Output groom.
        #[arg(long)]
        to: PathBuf,
    },
    /// Renders a six-view contact sheet PNG of any groom file.
    Preview {
        /// Input groom.
        input: PathBuf,
        /// Output PNG.
        #[arg(long)]
        out: PathBuf,
        /// View size in pixels.
        #[arg(long, default_value_t = 512)]
        size: u32,
    },
}

fn config_from(common: &Common, base: Config) -> Result<Config, String> {
    let mut cfg = match &common.config {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
            Config::from_toml(&text).map_err(|e| format!("{}: {e}", p.display()))?
        }
        None => base,
    };
    if let Some(n) = common.strands {
        cfg.trace.strands = n;
    }
    if let Some(n) = common.samples {
        cfg.nodes.target_samples = n;
    }
    if let Some(s) = common.seed {
        cfg.seed = s;
    }
    if let Some(s) = common.view_size {
        cfg.view_size = s;
    }
    cfg.validate()?;
    Ok(cfg)
}

fn read_cards(path: &Path) -> Result<hair_mesh::TriMesh, String> {
    hair_mesh::io::read_mesh(path, hair_mesh::Validation::Clean)
        .map(|(m, _)| m)
        .map_err(|e| e.to_string())
}

fn run_cards(
    cards: &Path,
    bust: BustTemplate,
    out: &Path,
    cfg: &Config,
    force: bool,
) -> Result<(), String> {
    if out.exists() && !force {
        return Err(format!(
            "{} already exists; choose another --out or pass --force to replace it",
            out.display()
        ));
    }
    let t = Instant::now();
    let cards = read_cards(cards)?;
    eprintln!(
        "hairgen: reconstructing ({} strands, {} samples, {}² views)…",
        cfg.trace.strands, cfg.nodes.target_samples, cfg.view_size
    );
    let rec = reconstruct_cards(&cards, &bust, cfg).map_err(|e| e.to_string())?;
    let existing = if force {
        Existing::Replace
    } else {
        Existing::Refuse
    };
    let dir = write_output(out, &rec, existing).map_err(|e| e.to_string())?;
    let r = &rec.report;
    println!("hairgen: done in {:.1} s", t.elapsed().as_secs_f64());
    for (name, s) in &r.stage_seconds {
        println!("  {name:<16} {s:>7.2} s");
    }
    println!(
        "  hair volume {:.2} L, {} faces, {} scalp vertices; {} of {} vertices observed",
        r.hair_volume_m3 * 1000.0,
        r.hair_faces,
        r.scalp_vertices,
        r.observed_vertices,
        rec.hair_mesh.vertex_count()
    );
    println!(
        "  {} surface + {} volume samples (r = {:.1} mm), {} edges",
        r.surface_nodes,
        r.volume_nodes,
        r.sample_radius * 1000.0,
        r.graph.edges
    );
    if let Some(t) = &r.trace {
        println!(
            "  strands: {} traced + {} gap-filled = {} ({} dropped), coverage {:.1}%",
            t.traced,
            t.gap_filled,
            rec.groom.strand_count(),
            t.gap_dropped,
            100.0 * t.coverage
        );
    }
    for w in &r.warnings {
        println!("  warning: {w}");
    }
    println!("  output: {}", dir.display());
    println!("  preview: {}", dir.join("preview/strands.png").display());
    Ok(())
}

/// Reads any groom format (the extension picks it).
fn read_any_groom(p: &Path) -> Result<hair_groom::Groom, String> {
    hair_groom::read_groom(p).map_err(|e| e.to_string())
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Demo { out, hair, common } => {
            let mut base = Config::default();
            // The demo favours speed: 512² views, 20k strands (flags override).
            base.view_size = 512;
            base.trace.strands = 20_000;
            let cfg = config_from(&common, base)?;
            let cards = hairgen::bust::bundled_fixtures_dir()
                .join("hair")
                .join(&hair)
                .join("hair.obj");
            if !cards.exists() {
                return Err(format!(
                    "no bundled hair proxy `{hair}` (try ponytail01, long01, bob01, short02)"
                ));
            }
            let bust = BustTemplate::bundled().map_err(|e| e.to_string())?;
            run_cards(&cards, bust, &out, &cfg, common.force)
        }
        Command::Cards {
            cards,
            out,
            bust,
            scalp,
            landmarks,
            common,
        } => {
            let cfg = config_from(&common, Config::default())?;
            let bust = match (bust, scalp, landmarks) {
                (Some(b), Some(s), Some(l)) => BustTemplate::load(&b, &s, &l),
                _ => BustTemplate::bundled(),
            }
            .map_err(|e| e.to_string())?;
            run_cards(&cards, bust, &out, &cfg, common.force)
        }
        Command::Export { input, to } => {
            let g = read_any_groom(&input)?;
            hair_groom::write_groom(&to, &g).map_err(|e| e.to_string())?;
            println!(
                "hairgen: wrote {} strands to {}",
                g.strand_count(),
                to.display()
            );
            Ok(())
        }
        Command::Preview { input, out, size } => {
            let g = read_any_groom(&input)?;
            if g.strand_count() == 0 {
                return Err(format!("{}: the groom has no strands", input.display()));
            }
            let mut vopts = hair_render::ViewOptions::default();
            vopts.size = size;
            let views = hair_render::standard_views_for_points(g.points(), &vopts)
                .map_err(|e| e.to_string())?;
            let sheet = strand_contact_sheet(&g, &views, None).map_err(|e| e.to_string())?;
            hair_render::io::write_png_rgb8(&out, &sheet).map_err(|e| e.to_string())?;
            println!("hairgen: wrote {}", out.display());
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hairgen: error: {e}");
            ExitCode::FAILURE
        }
    }
}
