//! Converts a strand file to another format, by extension:
//! `cargo run -p hair-groom --example convert -- in.hair out.usda`.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [input, output] = &args[..] else {
        return Err("usage: convert <input> <output> (.hair .data .bin .ply .obj .usda)".into());
    };
    let options =
        hair_groom::ReadOptions::default().with_short_strands(hair_groom::ShortStrands::Drop);
    let read = hair_groom::read_groom_with(input, &options)?;
    if read.dropped_short_strands > 0 {
        eprintln!(
            "dropped {} strands of fewer than 2 points",
            read.dropped_short_strands
        );
    }
    hair_groom::write_groom(output, &read.groom)?;
    let g = &read.groom;
    eprintln!(
        "{} strands, {} points -> {output}",
        g.strand_count(),
        g.point_count()
    );
    Ok(())
}
