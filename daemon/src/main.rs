//! `iibt`: the one command of the IIBT swarm (the library `iibt_daemon`
//! holds it, so that a binary of one's own can add robots' leaves and task
//! models with `iibt_daemon::main_with`).

fn main() -> std::process::ExitCode {
    iibt_daemon::main()
}
