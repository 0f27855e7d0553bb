//! A short fuzz run of every target, as CI affords it; the long run is
//! `cargo run --release -p warpgraph-fuzz` (see docs/reliability.md).

#[test]
fn no_target_panics_on_mutated_inputs() {
    // A different seed each day spreads CI's short runs over more inputs; the seed is
    // printed so that a failure can be replayed with the long runner.
    let seed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(1, |d| d.as_secs() / 86_400);
    for target in warpgraph_fuzz::all_targets() {
        assert!(!target.seeds.is_empty(), "{}: no seeds", target.name);
        let outcome = warpgraph_fuzz::fuzz(&target, 3_000, seed);
        assert_eq!(outcome.executions, 3_000);
        assert!(
            outcome.panics.is_empty(),
            "{}: {} inputs panicked (seed {seed}); first: {:?}",
            target.name,
            outcome.panics.len(),
            String::from_utf8_lossy(&outcome.panics[0])
        );
    }
}

#[test]
fn the_harness_reports_a_panicking_target() {
    // The harness itself must not hide findings.
    let target = warpgraph_fuzz::Target {
        name: "panics on a 7",
        seeds: vec![b"123".to_vec()],
        tokens: vec!["7"],
        run: Box::new(|bytes| assert!(!bytes.contains(&b'7'))),
    };
    let outcome = warpgraph_fuzz::fuzz(&target, 500, 3);
    assert!(!outcome.panics.is_empty());
    assert!(outcome.panics.iter().all(|input| input.contains(&b'7')));
}
