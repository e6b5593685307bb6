//! `iibt`: the one command of the IIBT swarm (the library `iibt_daemon`
//! holds it, so that a binary of one's own can add robots' leaves and task
//! models with `iibt_daemon::main_with`).

/// mimalloc rather than the system's allocator: a robot handles every
/// peer's plan each step (many small strings made and freed), and glibc's
/// malloc spent a third of a 100-robot in-process run in its own
/// bookkeeping (consolidating freed small blocks before each larger one;
/// docs/BENCHMARKS.md).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    iibt_daemon::main()
}
