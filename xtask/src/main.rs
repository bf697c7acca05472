//! `cargo xtask <command>`: the project's chores (assets, fixtures, eval, bench tables).

fn main() {
    eprintln!("usage: cargo xtask <assets|fixtures|eval|dcc-check>");
    std::process::exit(2);
}
