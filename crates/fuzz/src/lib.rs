//! Mutation fuzzing of everything that reads text a user (or someone who sends them a file)
//! controls: graph files and their validation, node manifests, the WGSL `#include`
//! preprocessor, and the command line's value parsers.
//!
//! Each target starts from real inputs (the shipped graphs, manifests and shaders, and
//! typical command-line values) and feeds them mutated: bytes flipped, inserted, deleted,
//! duplicated, tokens of the format spliced in, parts of other seeds spliced in, cut short.
//! A target fails only by panicking; errors are the expected outcome for most inputs. The
//! run is deterministic for a given seed, so a finding can be replayed.

use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};

use warpgraph_graph::{Catalog, Graph, NodeKind, ParamKind, edit, group, proxy, validate};
use warpgraph_runtime::shader::{self, ShaderSource};

/// A small, fast, seedable generator (xorshift64*); fuzzing needs no better.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// A number in `0..n` (`n` > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// The largest input a target is given.
pub const MAX_INPUT: usize = 64 * 1024;

/// Applies 1 to 8 random edits to `input`.
pub fn mutate(input: &[u8], seeds: &[Vec<u8>], tokens: &[&str], rng: &mut Rng) -> Vec<u8> {
    let mut out = input.to_vec();
    for _ in 0..1 + rng.below(8) {
        let at = if out.is_empty() {
            0
        } else {
            rng.below(out.len() + 1)
        };
        match rng.below(8) {
            0 if !out.is_empty() => {
                let i = rng.below(out.len());
                out[i] ^= 1 << rng.below(8);
            }
            1 => out.insert(at, rng.next_u64() as u8),
            2 if !out.is_empty() => {
                let start = rng.below(out.len());
                let end = (start + 1 + rng.below(16)).min(out.len());
                out.drain(start..end);
            }
            3 if !out.is_empty() => {
                let start = rng.below(out.len());
                let end = (start + 1 + rng.below(64)).min(out.len());
                let copy = out[start..end].to_vec();
                out.splice(at..at, copy);
            }
            4 | 5 => {
                let token = tokens[rng.below(tokens.len())].as_bytes();
                out.splice(at..at, token.iter().copied());
            }
            6 if !seeds.is_empty() => {
                let other = &seeds[rng.below(seeds.len())];
                if !other.is_empty() {
                    let start = rng.below(other.len());
                    let end = (start + 1 + rng.below(256)).min(other.len());
                    out.splice(at..at, other[start..end].iter().copied());
                }
            }
            _ => out.truncate(at),
        }
    }
    out.truncate(MAX_INPUT);
    out
}

/// The function a target tests: one input, any outcome but a panic.
pub type TargetFn = Box<dyn Fn(&[u8])>;

/// What a fuzz target needs: its seeds, the tokens of its format, and the function under
/// test, which gets one input and may return anything but must not panic.
pub struct Target {
    pub name: &'static str,
    pub seeds: Vec<Vec<u8>>,
    pub tokens: Vec<&'static str>,
    pub run: TargetFn,
}

/// The outcome of fuzzing one target.
#[derive(Clone, Debug, Default)]
pub struct Outcome {
    pub executions: u64,
    /// Inputs that panicked, kept so that they can be replayed.
    pub panics: Vec<Vec<u8>>,
}

/// Runs `target` on `iterations` mutated inputs (the seeds first, unmutated).
pub fn fuzz(target: &Target, iterations: u64, seed: u64) -> Outcome {
    let mut rng = Rng::new(seed);
    let mut outcome = Outcome::default();
    let previous_hook = std::panic::take_hook();
    // A panic is a finding, collected below; printing each would drown the report.
    std::panic::set_hook(Box::new(|_| {}));
    let mut corpus: Vec<Vec<u8>> = target.seeds.clone();
    for i in 0..iterations {
        let input = if (i as usize) < target.seeds.len() {
            target.seeds[i as usize].clone()
        } else {
            let base = &corpus[rng.below(corpus.len())];
            mutate(base, &target.seeds, &target.tokens, &mut rng)
        };
        let result = std::panic::catch_unwind(AssertUnwindSafe(|| (target.run)(&input)));
        outcome.executions += 1;
        match result {
            Err(_) => outcome.panics.push(input),
            // Mutants that still parse far are worth mutating further; keep a bounded few.
            Ok(()) if corpus.len() < 256 && rng.below(64) == 0 => corpus.push(input),
            Ok(()) => {}
        }
    }
    std::panic::set_hook(previous_hook);
    outcome
}

fn project() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn files_with(dir: &Path, ext: &str) -> Vec<Vec<u8>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().is_some_and(|x| x == ext));
    files.sort();
    files.iter().filter_map(|p| std::fs::read(p).ok()).collect()
}

const RON_TOKENS: [&str; 24] = [
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    "\"",
    "version: 1",
    "nodes: [",
    "edges: [",
    "(id: \"a\", kind: \"gaussian_blur\")",
    "(from: \"a.output\", to: \"b.input\")",
    "Some(",
    "1e309",
    "-0.0",
    "NaN",
    "inf",
    "18446744073709551616",
    "\u{feff}",
    "\\u{0}",
    "//",
    "/*",
];

/// Graph files: parsed, then validated against the project's node kinds, then edited by
/// exposed name as the command line does.
pub fn graph_target(catalog: Catalog) -> Target {
    Target {
        name: "graph loader and validator",
        seeds: files_with(&project().join("graphs"), "ron"),
        tokens: RON_TOKENS.to_vec(),
        run: Box::new(move |bytes| {
            let text = String::from_utf8_lossy(bytes);
            if let Ok(mut graph) = Graph::from_ron(&text, Path::new("fuzz.ron")) {
                let _ = validate(&graph, &catalog);
                let names: Vec<String> = graph.parameters.iter().map(|p| p.name.clone()).collect();
                for name in names {
                    let _ = edit::set_param_text(&mut graph, &catalog, &name, "1e300");
                }
                let _ = graph.to_ron();
            }
        }),
    }
}

/// Groups: graph files (the attack graphs among them: nested groups, a group that uses
/// itself) flattened for evaluation, given a proxy copy, and edited as the editor does:
/// every other node collapsed into a group, then that group and every group node put back.
pub fn group_target(catalog: Catalog) -> Target {
    let mut seeds = files_with(&project().join("graphs"), "ron");
    // The 10,000-node chain is a benchmark of the lifetimes, not a seed: one execution
    // would take as long as thousands of others.
    seeds.extend(
        files_with(&project().join("crates/cli/tests/attacks"), "ron")
            .into_iter()
            .filter(|bytes| bytes.len() < 64 * 1024),
    );
    let mut tokens = RON_TOKENS.to_vec();
    tokens.extend([
        "groups: {",
        "\"g\": (version: 1, nodes: [",
        "(id: \"u\", kind: \"g\")",
        "inputs: [(name: \"image\", node: \"a\")]",
        "outputs: [(name: \"out\", port: \"a.output\")]",
        "parameters: [(name: \"sigma\", targets: [\"a.sigma\"])]",
    ]);
    Target {
        name: "groups: flatten, proxy, collapse, ungroup",
        seeds,
        tokens,
        run: Box::new(move |bytes| {
            let text = String::from_utf8_lossy(bytes);
            let Ok(graph) = Graph::from_ron(&text, Path::new("fuzz.ron")) else {
                return;
            };
            let _ = validate(&graph, &catalog);
            if let Ok(flat) = group::flatten(&graph, &catalog) {
                let _ = proxy::with_proxy(&flat.graph, &catalog, 0.5);
            }
            let every_other: Vec<String> = graph
                .nodes
                .iter()
                .step_by(2)
                .map(|n| n.id.clone())
                .collect();
            let mut grouped = graph.clone();
            if let Ok(id) = group::collapse(&mut grouped, &catalog, &every_other) {
                let _ = group::ungroup(&mut grouped, &catalog, &id);
            }
            for node in graph
                .nodes
                .iter()
                .filter(|n| graph.groups.contains_key(&n.kind))
            {
                let mut opened = graph.clone();
                let _ = group::ungroup(&mut opened, &catalog, &node.id);
            }
        }),
    }
}

/// Node manifests: parsed and checked on their own.
pub fn manifest_target() -> Target {
    let mut tokens = RON_TOKENS.to_vec();
    tokens.extend([
        "host: ImageInput,",
        "host: ImageOutput,",
        "repeat: Param(\"n\"),",
        "Int(default: 1)",
        "ordered: [(\"a\", \"b\")],",
        "size: Like(\"input\"),",
        "levels: Full,",
    ]);
    Target {
        name: "manifest loader",
        seeds: files_with(&project().join("nodes"), "ron"),
        tokens,
        run: Box::new(|bytes| {
            let text = String::from_utf8_lossy(bytes);
            if let Ok(kind) = NodeKind::from_ron(&text, Path::new("fuzz.ron")) {
                let _ = kind.check();
            }
        }),
    }
}

/// The WGSL preprocessor (`#include`, `#requires`, the map back to files and lines) and
/// naga's parser behind it, with the project's shader folders as include roots.
pub fn include_target() -> Target {
    let shaders = project().join("shaders");
    let mut seeds = files_with(&shaders, "wgsl");
    seeds.extend(files_with(&shaders.join("lib"), "wgsl"));
    let roots = vec![shaders.clone()];
    let main = shaders.join("fuzz.wgsl");
    Target {
        name: "WGSL include preprocessor",
        seeds,
        tokens: vec![
            "#include \"lib/color.wgsl\"\n",
            "#include \"../../etc/passwd\"\n",
            "#include \"/etc/passwd\"\n",
            "#include \"lib/none.wgsl\"\n",
            "#include \n",
            "#include \"\n",
            "#requires A\n",
            "\n",
            "fn f() {}",
            "@compute @workgroup_size(8)",
            "var<uniform> params: Params;",
            "}",
            "{",
            "\"",
            "\u{0}",
        ],
        run: Box::new(move |bytes| {
            let text = String::from_utf8_lossy(bytes);
            if let Ok(source) = ShaderSource::from_text(&main, &text, &roots) {
                let _ = shader::parse(source);
            }
        }),
    }
}

/// The command line's value parsers and `batch`'s templates, sequence patterns, frame
/// ranges and shards, and parameter text as `--set` reads it for every
/// parameter type.
pub fn cli_target(catalog: Catalog) -> Target {
    let kinds: Vec<ParamKind> = catalog
        .iter()
        .flat_map(|k| k.params.iter().map(|p| p.value.clone()))
        .collect();
    Target {
        name: "command-line value parsers",
        seeds: [
            "alpha=-1,1",
            "1600x1200",
            "16",
            "2.5",
            "sigma=3",
            "image=photo.jpg",
            "1,0.5,0",
            "true",
            "srgb",
            "-1e-300",
            "0x0",
            "NAME=",
            "=",
            "out/{stem}_{index}.png",
            "shot/%04d.exr",
            "10-200",
            "3/8",
        ]
        .iter()
        .map(|s| s.as_bytes().to_vec())
        .collect(),
        tokens: vec![
            ",",
            "=",
            "x",
            "-",
            ".",
            "e",
            "inf",
            "nan",
            "9999999999",
            " ",
            "\u{0}",
            "{",
            "}",
            "%",
            "%0",
            "d",
            "/",
            "{frame}",
        ],
        run: Box::new(move |bytes| {
            use warpgraph_cli::{parse, pattern};
            let text = String::from_utf8_lossy(bytes);
            if let Ok(template) = pattern::Template::parse(&text) {
                let _ = template.render(&pattern::Fields::default());
            }
            if let Ok(Some(sequence)) = pattern::SequencePattern::parse(&text) {
                let _ = sequence.frame_of(&text);
            }
            let _ = pattern::parse_frames(&text);
            if let Ok(shard) = pattern::parse_shard(&text) {
                let _ = shard.slice(text.len());
            }
            let _ = pattern::natural_cmp(&text, "img10.png");
            let _ = parse::parse_size(&text);
            let _ = parse::parse_bits(&text);
            let _ = parse::parse_seconds(&text);
            let _ = parse::list_values(&text);
            if let Ok((_, value)) = parse::split_assignment(&text, "--set") {
                for kind in &kinds {
                    let _ = kind.parse_text(value);
                }
            }
        }),
    }
}

/// Every target, with the project's catalog where a target needs one.
pub fn all_targets() -> Vec<Target> {
    let nodes = project().join("nodes");
    let (catalog, _) = Catalog::read_dirs(&[nodes]);
    vec![
        graph_target(catalog.clone()),
        group_target(catalog.clone()),
        manifest_target(),
        include_target(),
        cli_target(catalog),
    ]
}
