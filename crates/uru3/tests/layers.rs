//! The architecture as a test: the library's folders are layers, and a module may
//! use only modules of its own layer or of the layers below,
//!
//! `model` ← `kinematics` ← `accuracy` ← `eval` ← `certify` ← `design` ← `calibration`, with `io` above them all,
//!
//! and no two modules use each other, directly or through others (no import cycle). The check
//! reads the sources: every `crate::LAYER::MODULE` path outside comments, tests included, is an
//! edge. `lanes` (the SIMD lane type) and `interval` (outward-rounded enclosures) are utilities below
//! every layer; `test_support` (test-only
//! builders) may use any layer and is used only by tests.

#[path = "support/module_graph.rs"]
mod module_graph;

use module_graph::{import_cycles, sources};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

const LAYERS: [&str; 8] = [
    "model",
    "kinematics",
    "accuracy",
    "eval",
    "certify",
    "design",
    "calibration",
    "io",
];

/// Rank of a top-level module: its layer's index; the utilities below them all.
fn rank(top: &str) -> Option<usize> {
    match top {
        "lanes" | "interval" => Some(0),
        "test_support" => None,
        t => LAYERS.iter().position(|l| *l == t),
    }
}

/// `layer::module` (or `lanes`) of a source file; `None` for lib.rs and the layers' mod.rs. A
/// module split into a folder (`layer/module/mod.rs`, `layer/module/part.rs`) is one module.
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).unwrap();
    let parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    match parts.as_slice() {
        [one] if one != "lib" => Some(one.clone()),
        [layer, m] if m != "mod" => Some(format!("{layer}::{m}")),
        [layer, m, _, ..] => Some(format!("{layer}::{m}")),
        _ => None,
    }
}

/// Every `crate::…` module a source uses outside comments: `layer::module` or a utility.
fn uses(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in text.lines() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(i) = rest.find("crate::") {
            rest = &rest[i + "crate::".len()..];
            let ident = |s: &str| -> String {
                s.chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect()
            };
            let top = ident(rest);
            if top == "lanes" || top == "interval" || top == "test_support" {
                out.insert(top);
            } else if LAYERS.contains(&top.as_str()) {
                let after = &rest[top.len()..];
                if let Some(m) = after.strip_prefix("::") {
                    let m = ident(m);
                    if !m.is_empty() {
                        out.insert(format!("{top}::{m}"));
                    }
                }
            }
        }
    }
    out
}

#[test]
fn layers_import_only_downwards_and_no_module_cycle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut wrong = Vec::new();
    for f in &files {
        let Some(me) = module_of(&src, f) else {
            continue;
        };
        let used = uses(&std::fs::read_to_string(f).unwrap());
        let my_top = me.split("::").next().unwrap().to_string();
        for u in &used {
            let top = u.split("::").next().unwrap();
            if let (Some(a), Some(b)) = (rank(&my_top), rank(top)) {
                if b > a {
                    wrong.push(format!("{me} uses {u} (a higher layer)"));
                }
            }
            if top == "test_support" || my_top == "test_support" {
                continue;
            }
            if *u != me {
                graph.entry(me.clone()).or_default().insert(u.clone());
            }
        }
        graph.entry(me).or_default();
    }
    assert!(wrong.is_empty(), "layer violations:\n{}", wrong.join("\n"));
    let cycles = import_cycles(&graph);
    assert!(cycles.is_empty(), "import cycles:\n{}", cycles.join("\n"));
    // The check sees the modules (a reader that found nothing would pass vacuously).
    assert!(graph.len() >= 20, "{graph:?}");
    assert!(graph["design::problem"].contains("eval::kernel"));
}
