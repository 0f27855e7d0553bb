//! The long fuzz run, by hand:
//! `cargo run --release -p warpgraph-fuzz -- [ITERATIONS_PER_TARGET] [SEED]`.
//! Prints executions, rate and findings per target; inputs that panicked are written to
//! `fuzz-findings/` in the current folder, and the exit code is 1 if there are any.

use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let iterations: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(250_000);
    let seed: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let mut total = 0;
    let mut findings = 0;
    for target in warpgraph_fuzz::all_targets() {
        let started = Instant::now();
        let outcome = warpgraph_fuzz::fuzz(&target, iterations, seed);
        let seconds = started.elapsed().as_secs_f64();
        println!(
            "{:32} {:>9} executions in {seconds:7.1} s ({:>8.0}/s), {} panics",
            target.name,
            outcome.executions,
            outcome.executions as f64 / seconds,
            outcome.panics.len()
        );
        total += outcome.executions;
        for (i, input) in outcome.panics.iter().enumerate() {
            let dir = std::path::Path::new("fuzz-findings");
            let _ = std::fs::create_dir_all(dir);
            let name = format!("{}-{i}.bin", target.name.replace(' ', "_"));
            let _ = std::fs::write(dir.join(name), input);
        }
        findings += outcome.panics.len();
    }
    println!("{total} executions in all, {findings} panics (seed {seed})");
    if findings > 0 {
        std::process::exit(1);
    }
}
