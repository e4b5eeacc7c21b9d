//! ARCHITECTURE.md is true against the code, where a test can tell: every Rust path it cites in
//! backticks (`eval::kernel::evaluate_batch`, `JointLimits::limb_slack`, `render::page`) names a
//! module that exists and, after the modules, items that are defined there; every
//! `crates/…` path it names exists; and its table of the library's layers lists exactly the
//! modules each layer's folder holds, as the library's own module table in `src/lib.rs` does.
//! The same checks run on made-up texts, so that a citation of something that is not there is
//! seen to fail.

#[path = "../../uru3/tests/support/module_graph.rs"]
mod module_graph;

use module_graph::sources;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// The crates whose modules the document may cite: the name a path may start with, and the
/// source folder. A bare path (`eval::kernel`) is looked up in each, in this order.
fn crate_roots(root: &Path) -> Vec<(String, PathBuf)> {
    let mut roots = vec![("uru3".to_string(), root.join("crates/uru3/src"))];
    for entry in std::fs::read_dir(root.join("crates")).unwrap() {
        let dir = entry.unwrap().path();
        let name = dir.file_name().unwrap().to_string_lossy().to_string();
        if name != "uru3" && dir.join("src").is_dir() {
            roots.push((name.replace('-', "_"), dir.join("src")));
        }
    }
    roots
}

/// The files of a module: `m.rs`, or every `.rs` file under the folder `m/`.
fn module_files(dir: &Path, name: &str) -> Option<Vec<PathBuf>> {
    let file = dir.join(format!("{name}.rs"));
    let folder = dir.join(name);
    let mut files = Vec::new();
    if file.is_file() {
        files.push(file);
    }
    if folder.is_dir() {
        sources(&folder, &mut files);
    }
    (!files.is_empty()).then_some(files)
}

/// The identifiers of a source text, in order (comments included: they do no harm here, and
/// an item is looked for after a keyword).
fn words(text: &str) -> Vec<&str> {
    text.split(|c: char| !(c.is_alphanumeric() || c == '_'))
        .filter(|w| !w.is_empty())
        .collect()
}

/// Whether the files define `name` as an item (after `fn`, `struct`, `enum`, `trait`, `type`,
/// `const`, `static`, `mod`, `union` or `macro_rules`), re-export it in a `pub use`, or (for a
/// variant or a field) name it at the start of a line before `,`, `(`, `{` or `:`.
fn defines(files: &[PathBuf], name: &str) -> bool {
    const KEYWORDS: [&str; 10] = [
        "fn",
        "struct",
        "enum",
        "trait",
        "type",
        "const",
        "static",
        "mod",
        "union",
        "macro_rules",
    ];
    files.iter().any(|f| {
        let text = std::fs::read_to_string(f).unwrap();
        let w = words(&text);
        if w.windows(2)
            .any(|p| KEYWORDS.contains(&p[0]) && p[1] == name)
        {
            return true;
        }
        let reexported = text.split("pub use ").skip(1).any(|u| {
            let statement = u.split(';').next().unwrap_or("");
            words(statement).contains(&name)
        });
        reexported
            || text.lines().any(|l| {
                let l = l.trim_start().trim_start_matches("pub ");
                l.strip_prefix(name)
                    .and_then(|rest| rest.chars().next())
                    .is_some_and(|c| matches!(c, ',' | '(' | '{' | ':' | ' '))
                    && !l.starts_with("//")
            })
    })
}

/// Resolves `segments` from a source folder: modules while they exist as files or folders,
/// then each remaining segment must be defined in the last module's files. `None` when the
/// first segment is not a module of `dir`.
fn resolve_in(dir: &Path, segments: &[&str]) -> Option<Result<(), String>> {
    let mut files = module_files(dir, segments[0])?;
    let mut here = dir.join(segments[0]);
    let mut rest = &segments[1..];
    while let Some((next, tail)) = rest.split_first() {
        match module_files(&here, next) {
            Some(f) => {
                files = f;
                here = here.join(next);
                rest = tail;
            }
            None => break,
        }
    }
    for item in rest {
        if !defines(&files, item) {
            return Some(Err(format!(
                "`{item}` is not defined in {}",
                here.display()
            )));
        }
    }
    Some(Ok(()))
}

/// Every module path of the crates whose last segment is `name` (so that `design_file::X` or
/// `page::report_page`, written without their layer, are found).
fn modules_named(root: &Path, name: &str) -> Vec<PathBuf> {
    let mut found = Vec::new();
    for (_, src) in crate_roots(root) {
        let mut files = Vec::new();
        sources(&src, &mut files);
        for f in files {
            let stem = f.file_stem().unwrap().to_string_lossy().to_string();
            let parent = f.parent().unwrap();
            if stem == name {
                found.push(parent.to_path_buf());
            } else if stem == "mod" && parent.file_name().is_some_and(|p| p == name) {
                found.push(parent.parent().unwrap().to_path_buf());
            }
        }
    }
    found.sort();
    found.dedup();
    found
}

/// Whether a backticked span is a Rust path this check reads: identifiers joined by `::`
/// (at least two), nothing else.
fn rust_path(span: &str) -> Option<Vec<&str>> {
    let span = span.trim_end_matches("()").trim_end_matches('!');
    let segments: Vec<&str> = span.split("::").collect();
    let ident = |s: &str| {
        !s.is_empty()
            && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            && !s.starts_with(|c: char| c.is_ascii_digit())
    };
    (segments.len() >= 2 && segments.iter().all(|s| ident(s))).then_some(segments)
}

/// What is wrong with one cited path, if anything.
fn check_path(root: &Path, segments: &[&str]) -> Option<String> {
    if ["core", "std", "alloc"].contains(&segments[0]) {
        return None;
    }
    let roots = crate_roots(root);
    let (crates, segments): (Vec<&PathBuf>, &[&str]) =
        match roots.iter().find(|(name, _)| name == segments[0]) {
            Some((_, src)) => (vec![src], &segments[1..]),
            None => (roots.iter().map(|(_, s)| s).collect(), segments),
        };
    if segments.is_empty() {
        return None;
    }
    let mut problems = Vec::new();
    for src in &crates {
        match resolve_in(src, segments) {
            Some(Ok(())) => return None,
            Some(Err(e)) => problems.push(e),
            None => {}
        }
    }
    // A module cited without its layer, or a type with its method or variant.
    for dir in modules_named(root, segments[0]) {
        match resolve_in(&dir, segments) {
            Some(Ok(())) => return None,
            Some(Err(e)) => problems.push(e),
            None => {}
        }
    }
    if segments[0].starts_with(|c: char| c.is_ascii_uppercase()) {
        for src in &crates {
            let mut files = Vec::new();
            sources(src, &mut files);
            let owners: Vec<PathBuf> = files
                .into_iter()
                .filter(|f| defines(std::slice::from_ref(f), segments[0]))
                .collect();
            if !owners.is_empty() && segments[1..].iter().all(|s| defines(&owners, s)) {
                return None;
            }
        }
        problems.push(format!(
            "no type `{}` with {:?}",
            segments[0],
            &segments[1..]
        ));
    }
    if problems.is_empty() {
        problems.push(format!("`{}` is not a module of any crate", segments[0]));
    }
    problems.dedup();
    Some(problems.join("; "))
}

/// The backticked spans of a text, with their line numbers.
fn spans(text: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let parts: Vec<&str> = line.split('`').collect();
        for (i, part) in parts.iter().enumerate() {
            if i % 2 == 1 && i + 1 < parts.len() {
                out.push((n + 1, *part));
            }
        }
    }
    out
}

/// The problems of a document's citations: unresolved Rust paths and missing `crates/…` paths.
fn citation_problems(root: &Path, text: &str) -> Vec<String> {
    let mut problems = Vec::new();
    for (line, span) in spans(text) {
        if let Some(segments) = rust_path(span) {
            if let Some(p) = check_path(root, &segments) {
                problems.push(format!("line {line}: `{span}`: {p}"));
            }
        } else if span.starts_with("crates/") && !span.contains(' ') && !root.join(span).exists() {
            problems.push(format!("line {line}: `{span}` does not exist"));
        }
    }
    problems
}

/// The modules of a library layer's folder: its files (but `mod.rs`) and its sub-folders.
fn layer_modules(root: &Path, layer: &str) -> BTreeSet<String> {
    std::fs::read_dir(root.join("crates/uru3/src").join(layer))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter_map(|p| {
            let name = p.file_name()?.to_string_lossy().to_string();
            if p.is_dir() {
                Some(name)
            } else {
                name.strip_suffix(".rs")
                    .filter(|n| *n != "mod")
                    .map(str::to_string)
            }
        })
        .collect()
}

/// For each row of a table whose first cell is a layer (`` `eval/` `` or `` [`eval`] ``), the
/// modules its `modules_cell`-th cell lists against those its folder holds.
fn layer_table_problems(root: &Path, text: &str, modules_cell: usize) -> Vec<String> {
    let mut problems = Vec::new();
    let layers: BTreeSet<String> = std::fs::read_dir(root.join("crates/uru3/src"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .map(|p| p.file_name().unwrap().to_string_lossy().to_string())
        // The vector lanes are a utility below the layers, a module with a folder of its own.
        .filter(|name| name != "lanes")
        .collect();
    let mut seen = BTreeSet::new();
    for line in text.lines() {
        let line = line.trim_start_matches("//!").trim();
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        if !line.starts_with('|') || cells.len() <= modules_cell {
            continue;
        }
        let first = cells[0].trim_matches(|c| "[]`/".contains(c));
        if !layers.contains(first) {
            continue;
        }
        seen.insert(first.to_string());
        // A folder module may be written `fk/` and followed by its own modules.
        let listed: BTreeSet<String> = spans(cells[modules_cell])
            .into_iter()
            .map(|(_, s)| s.trim_end_matches('/').to_string())
            .collect();
        let actual = layer_modules(root, first);
        let nested: BTreeSet<String> = actual
            .iter()
            .filter(|m| listed.contains(*m))
            .filter(|m| root.join("crates/uru3/src").join(first).join(m).is_dir())
            .flat_map(|m| layer_modules(root, &format!("{first}/{m}")))
            .collect();
        for m in actual.difference(&listed) {
            problems.push(format!("layer {first}: module `{m}` is not listed"));
        }
        for m in listed.difference(&actual) {
            // A file of a folder module, named by its path (`kernel/classes.rs`).
            let path = root.join("crates/uru3/src").join(first).join(m);
            if m.contains('/') && path.is_file() {
                continue;
            }
            if !nested.contains(m) {
                problems.push(format!("layer {first}: `{m}` is listed but not there"));
            }
        }
    }
    for l in layers.difference(&seen) {
        problems.push(format!("layer {l} has no row"));
    }
    problems
}

#[test]
fn architecture_cites_only_what_exists() {
    let root = repo_root();
    let text = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let mut problems = citation_problems(&root, &text);
    problems.extend(layer_table_problems(&root, &text, 2));
    assert!(
        problems.is_empty(),
        "ARCHITECTURE.md:\n{}",
        problems.join("\n")
    );
    assert!(
        spans(&text)
            .iter()
            .filter(|(_, s)| rust_path(s).is_some())
            .count()
            > 20,
        "the check read too few paths to mean anything"
    );
}

#[test]
fn the_librarys_module_table_lists_every_module() {
    let root = repo_root();
    let text = std::fs::read_to_string(root.join("crates/uru3/src/lib.rs")).unwrap();
    let problems = layer_table_problems(&root, &text, 1);
    assert!(problems.is_empty(), "src/lib.rs:\n{}", problems.join("\n"));
}

#[test]
fn the_checks_find_what_is_not_there() {
    let root = repo_root();
    let good = "`eval::kernel::evaluate_batch`, `uru3::model::pose::Pose`, \
                `Mechanism::try_new`, `screw::Transform`, `crates/uru3/src/lib.rs`, `Q`";
    assert_eq!(citation_problems(&root, good), Vec::<String>::new());
    for bad in [
        "`eval::kernel::no_such_function`",
        "`eval::no_such_module::evaluate`",
        "`no_such_layer::kernel`",
        "`Mechanism::no_such_method`",
        "`NoSuchType::new`",
        "`crates/uru3/src/no_such_file.rs`",
    ] {
        assert_eq!(citation_problems(&root, bad).len(), 1, "{bad}");
    }
    let table = "| layer | owns | modules |\n| --- | --- | --- |\n\
                 | `eval/` | evaluating | `kernel`, `no_such_module` |";
    let problems = layer_table_problems(&root, table, 2);
    assert!(
        problems
            .iter()
            .any(|p| p.contains("`no_such_module` is listed")),
        "{problems:?}"
    );
    assert!(
        problems.iter().any(|p| p.contains("`batch` is not listed")),
        "{problems:?}"
    );
    assert!(
        problems
            .iter()
            .any(|p| p.contains("layer model has no row")),
        "{problems:?}"
    );
}
