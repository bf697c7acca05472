//! The `hairgen` command-line tool.

fn main() {
    eprintln!("hairgen: not yet implemented");
    std::process::exit(2);
}
