//! `docking`: the `iibt` command with this example's leaves, predicate and
//! task model on every robot (`docking sim docking.toml`, `docking run
//! docking.toml`).

use std::process::ExitCode;

fn main() -> ExitCode {
    match iibt_example_docking::extensions() {
        Ok(ext) => iibt_daemon::main_with(ext),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
