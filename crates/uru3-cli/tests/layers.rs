//! The binary's architecture as a test, as `crates/uru3/tests/layers.rs` checks the library's:
//! its top-level modules are ranked, and a module may use (through a `crate::` path) only
//! modules of a lower rank,
//!
//! - rank 0: `args` (the command line's syntax, clap) and `output` (stdout that survives a
//!   closed pipe, output sets replaced as one);
//! - rank 1: `settings` (the parsed flags validated, over `args`) and `render` (the pages and
//!   figures; it may write through `output`);
//! - rank 2: `cmd` (the subcommands: settings into work, its outputs drawn by `render` and
//!   written through `output`);
//! - rank 3: `main` (the crate root: dispatch and exit statuses),
//!
//! so that `render` and `output` never import `cmd`, nothing but `main` imports `cmd`, and two
//! modules of one rank do not use each other. Within `cmd` and `render` the modules (a folder
//! module counts as one) may use each other, but no two modules use each other, directly or
//! through others (no import cycle). Every `crate::` path outside comments, tests included, is
//! an edge, in a `use` or inline, grouped (`crate::{a, b}`) or not; the modules shared with
//! the other front ends are uru3-answers', outside this crate.

#[path = "../../uru3/tests/support/module_graph.rs"]
mod module_graph;

use module_graph::{import_cycles, sources};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The top-level modules, each with its rank (module docs).
const RANKS: [(&str, usize); 6] = [
    ("args", 0),
    ("output", 0),
    ("settings", 1),
    ("render", 1),
    ("cmd", 2),
    ("main", 3),
];

/// The top-level modules that are folders, whose modules are the nodes of the cycle check.
const FOLDERS: [&str; 2] = ["cmd", "render"];

fn rank(top: &str) -> Option<usize> {
    RANKS.iter().find(|(m, _)| *m == top).map(|&(_, r)| r)
}

/// The module of a source file: `args` for `args.rs`, `cmd::chart` for `cmd/chart.rs` and
/// `cmd/chart/table.rs` (a module split into a folder is one module), `cmd` for `cmd/mod.rs`.
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap();
    let parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    match parts.as_slice() {
        [one] => one.clone(),
        [top, m] if m == "mod" => top.clone(),
        [top, m, ..] => format!("{top}::{m}"),
        [] => unreachable!(),
    }
}

fn ident(s: &str) -> String {
    s.chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
        .collect()
}

/// The module a path after `crate::` names (`args`, `cmd::chart`), if it names one.
fn module_named(path: &str) -> Option<String> {
    let top = ident(path);
    if top.is_empty() {
        return None;
    }
    if FOLDERS.contains(&top.as_str()) {
        if let Some(m) = path[top.len()..].strip_prefix("::") {
            let m = ident(m);
            if !m.is_empty() && m.chars().next().is_some_and(|c| c.is_ascii_lowercase()) {
                return Some(format!("{top}::{m}"));
            }
        }
    }
    Some(top)
}

/// Every `crate::…` module a source uses outside comments (a grouped `crate::{a, b::c}` gives
/// each of its items).
fn uses(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in text.lines() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(i) = rest.find("crate::") {
            rest = &rest[i + "crate::".len()..];
            if let Some(group) = rest.strip_prefix('{') {
                let mut depth = 0;
                let mut item = String::new();
                for c in group.chars() {
                    match c {
                        '{' => depth += 1,
                        '}' if depth == 0 => break,
                        '}' => depth -= 1,
                        ',' if depth == 0 => {
                            out.extend(module_named(item.trim()));
                            item.clear();
                            continue;
                        }
                        _ => {}
                    }
                    item.push(c);
                }
                out.extend(module_named(item.trim()));
            } else {
                out.extend(module_named(rest));
            }
        }
    }
    out
}

#[test]
fn modules_import_only_downwards_and_no_module_cycle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut wrong = Vec::new();
    for f in &files {
        let me = module_of(&src, f);
        let my_top = me.split("::").next().unwrap().to_string();
        let Some(my_rank) = rank(&my_top) else {
            wrong.push(format!("{me}: a top-level module without a rank in RANKS"));
            continue;
        };
        for u in uses(&std::fs::read_to_string(f).unwrap()) {
            let top = u.split("::").next().unwrap();
            match rank(top) {
                None => wrong.push(format!("{me} uses crate::{u}, not a ranked module")),
                Some(r) if top != my_top && r >= my_rank => {
                    wrong.push(format!("{me} (rank {my_rank}) uses {u} (rank {r})"))
                }
                _ => {}
            }
            if u != me && !me.starts_with(&format!("{u}::")) {
                graph.entry(me.clone()).or_default().insert(u);
            }
        }
        graph.entry(me).or_default();
    }
    assert!(wrong.is_empty(), "layer violations:\n{}", wrong.join("\n"));
    let cycles = import_cycles(&graph);
    assert!(cycles.is_empty(), "import cycles:\n{}", cycles.join("\n"));
}

/// The checker sees what it must: an upward path inline, in a group and in a folder module,
/// and nothing in a comment.
#[test]
fn the_checker_finds_crate_paths() {
    let text = "use crate::{args::EvalArgs, render::{page, charts}};\n\
                let x = crate::cmd::chart::MAX_SWEEP_POINTS; // crate::settings\n\
                /// [`crate::output`]\n\
                $crate::output::write_stdout(a)";
    let want: BTreeSet<String> = ["args", "render", "cmd::chart", "output"]
        .map(String::from)
        .into();
    assert_eq!(uses(text), want);
    assert_eq!(module_named("cmd::Kind"), Some("cmd".into()));
}
