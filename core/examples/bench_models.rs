//! Writes the navigation-sized benchmark model (b) of docs/BENCHMARKS.md as a
//! model file, for `iibt infer --repeat` and the pymdp comparison.
//!
//! `cargo run --release -p iibt --example bench_models -- DIR`

#[path = "../benches/grid_models.rs"]
mod grid_models;

fn main() -> std::process::ExitCode {
    let Some(dir) = std::env::args().nth(1) else {
        eprintln!("usage: bench_models DIR");
        return std::process::ExitCode::from(2);
    };
    let path = std::path::Path::new(&dir).join("navigation-7x7.json");
    let text = grid_models::navigation_7x7().to_json().to_string();
    if let Err(e) = std::fs::create_dir_all(&dir).and_then(|_| std::fs::write(&path, text)) {
        eprintln!("{}: cannot write: {e}", path.display());
        return std::process::ExitCode::from(2);
    }
    println!("{}", path.display());
    std::process::ExitCode::SUCCESS
}
