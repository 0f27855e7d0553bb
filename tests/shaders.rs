//! Every WGSL file in the repository parses and validates with naga, includes resolved, and
//! every node manifest in nodes/ loads with its shaders matching it.

use std::path::{Path, PathBuf};

use warpgraph_runtime::shader::{ShaderSource, is_template, parse};
use warpgraph_runtime::{LibraryPaths, NodeLibrary, testing::checkout};

fn wgsl_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name();
        if path.is_dir() {
            if name != "target" && name != ".git" {
                wgsl_files(&path, out);
            }
        } else if path.extension().is_some_and(|e| e == "wgsl") {
            out.push(path);
        }
    }
}

/// Every file validates on its own, except templates (`#requires`), which use names their
/// includers define: each of those must be included by at least one file, whose validation
/// covers it.
#[test]
fn every_wgsl_file_in_the_repository_validates() {
    let root = checkout();
    let mut files = Vec::new();
    wgsl_files(&root, &mut files);
    assert!(files.len() >= 8, "found only {files:?}");
    let roots = vec![root.join("shaders")];
    let mut failures = Vec::new();
    let mut templates = Vec::new();
    let mut included = Vec::new();
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        if is_template(&text) {
            templates.push(file.canonicalize().unwrap());
            continue;
        }
        match ShaderSource::load(file, &roots).and_then(parse) {
            Ok(shader) => included.extend(
                shader
                    .source
                    .files
                    .iter()
                    .map(|f| f.canonicalize().unwrap()),
            ),
            Err(e) => failures.push(e.to_string()),
        }
    }
    assert!(
        failures.is_empty(),
        "invalid shaders:\n{}",
        failures.join("\n")
    );
    for template in &templates {
        assert!(
            included.contains(template),
            "{} is a template that no shader includes",
            template.display()
        );
    }
}

#[test]
fn every_node_manifest_loads_and_matches_its_shaders() {
    let library = NodeLibrary::load(&LibraryPaths::project(&checkout()));
    let errors: Vec<String> = library.errors().iter().map(|e| e.to_string()).collect();
    assert!(errors.is_empty(), "refused:\n{}", errors.join("\n"));
    let manifests = std::fs::read_dir(checkout().join("nodes"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "ron")
        })
        .count();
    assert_eq!(library.catalog().len(), manifests);
}
