//! The README's lists of output columns are the columns the tool writes: each list is read out
//! of the README's text and compared with the header of a real run, so a column added to a
//! table without its documentation (or a documented column that is gone) fails here. And the
//! repository stands alone: no tracked text file cites the old external specification or a
//! folder beside the repository, and every "CONVENTIONS §n" (and every link to a section of
//! docs/CONVENTIONS.md) names a section that docs/CONVENTIONS.md has.

use std::path::Path;
use std::process::Command;

const README: &str = include_str!("../../../README.md");

/// The comma-separated names inside the first backtick span that follows `anchor` in the
/// README, line breaks and spaces removed.
fn listed_after(anchor: &str) -> Vec<String> {
    let at = README
        .find(anchor)
        .unwrap_or_else(|| panic!("README no longer contains {anchor:?}"));
    let rest = &README[at + anchor.len()..];
    let open = rest.find('`').expect("a backtick span after the anchor") + 1;
    let close = open + rest[open..].find('`').expect("the span's closing backtick");
    rest[open..close]
        .split(',')
        .map(|s| s.split_whitespace().collect::<String>())
        .collect()
}

fn header_of(text: &str) -> Vec<String> {
    text.lines()
        .next()
        .expect("a header line")
        .split(',')
        .map(str::to_string)
        .collect()
}

fn uru3(dir: &Path, args: &[&str]) -> std::process::Output {
    let o = Command::new(env!("CARGO_BIN_EXE_uru3"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run uru3");
    assert!(
        o.status.success(),
        "uru3 {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn examples() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

#[test]
fn readme_lists_the_columns_of_eval_poses() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("p.csv"), "xi_z,xi_x,phi\n0.3,0.5,0.9\n").unwrap();
    let design = examples().join("reference.toml");
    let o = uru3(
        dir.path(),
        &[
            "eval",
            "--design",
            design.to_str().unwrap(),
            "--poses",
            "p.csv",
        ],
    );
    assert_eq!(
        listed_after("with the columns"),
        header_of(&String::from_utf8_lossy(&o.stdout))
    );
}

#[test]
fn readme_lists_the_columns_of_chart_csv() {
    let dir = tempfile::tempdir().unwrap();
    uru3(
        dir.path(),
        &[
            "chart",
            "--quiet",
            "--out",
            "c",
            "--xi-x-max",
            "0.2",
            "--zeta",
            "0",
            "--budget",
            "10",
        ],
    );
    let table = std::fs::read_to_string(dir.path().join("c/chart.csv")).unwrap();
    let header: Vec<String> = header_of(
        table
            .lines()
            .find(|l| !l.starts_with('#'))
            .expect("a header line"),
    );
    assert_eq!(listed_after("tabulated in `DIR/chart.csv` ("), header);
}

/// The repository's root (this crate is `crates/uru3-cli`).
fn repo_root() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every tracked file (`git ls-files`), or, where git or the repository's history is not at
/// hand (a source archive), every file under the root except `target/`, `node_modules/` and
/// dot-folders; paths relative to the root.
fn tracked_files() -> Vec<String> {
    let root = repo_root();
    if let Ok(o) = Command::new("git")
        .current_dir(&root)
        .args(["ls-files", "-z"])
        .output()
    {
        if o.status.success() && !o.stdout.is_empty() {
            return String::from_utf8(o.stdout)
                .expect("UTF-8 paths")
                .split('\0')
                .filter(|p| !p.is_empty())
                .map(str::to_string)
                .collect();
        }
    }
    fn walk(root: &Path, dir: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(dir).unwrap().map(Result::unwrap) {
            let name = e.file_name().to_string_lossy().into_owned();
            let path = e.path();
            if e.file_type().unwrap().is_dir() {
                if name != "target" && name != "node_modules" && !name.starts_with('.') {
                    walk(root, &path, out);
                }
            } else {
                let rel = path.strip_prefix(root).unwrap();
                out.push(rel.to_string_lossy().into_owned());
            }
        }
    }
    let mut out = Vec::new();
    walk(&root, &root, &mut out);
    out
}

/// The tracked text files (UTF-8; binary files are skipped) and their contents.
fn tracked_texts() -> Vec<(String, String)> {
    let root = repo_root();
    tracked_files()
        .into_iter()
        .filter_map(|p| {
            let bytes = std::fs::read(root.join(&p)).ok()?;
            String::from_utf8(bytes).ok().map(|t| (p, t))
        })
        .collect()
}

/// The section numbers of a conventions text (its `## n. …` headings) with their GitHub
/// anchors (lower case; letters, digits, `-` and `_` kept, spaces to `-`, the rest dropped).
fn sections_of(conventions: &str) -> Vec<(u32, String)> {
    conventions
        .lines()
        .filter_map(|l| {
            let title = l.strip_prefix("## ")?;
            let (n, _) = title.split_once(". ")?;
            let n: u32 = n.parse().ok()?;
            let anchor: String = title
                .to_lowercase()
                .chars()
                .filter_map(|c| match c {
                    ' ' => Some('-'),
                    c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
                    _ => None,
                })
                .collect();
            Some((n, anchor))
        })
        .collect()
}

/// The section numbers `text` cites after each `CONVENTIONS §` or `CONVENTIONS.md §`: the first
/// number and those that follow in a list (`§1, §3 and §4`, `§3–§4`), with their line numbers.
fn cited_sections(text: &str) -> Vec<(usize, u32)> {
    let mut out = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let mut rest = line;
        while let Some(at) = rest.find("CONVENTIONS") {
            rest = &rest[at + "CONVENTIONS".len()..];
            let mut s = rest.strip_prefix(".md").unwrap_or(rest);
            let Some(after) = s.strip_prefix(" §") else {
                continue;
            };
            s = after;
            loop {
                let digits: String = s.chars().take_while(char::is_ascii_digit).collect();
                // "§n" written as a placeholder is no citation.
                let Ok(n) = digits.parse() else { break };
                out.push((ln + 1, n));
                s = &s[digits.len()..];
                let next = [", §", " and §", "–§", "-§", ", and §"]
                    .iter()
                    .find_map(|sep| s.strip_prefix(sep));
                match next {
                    Some(n) => s = n,
                    None => break,
                }
            }
        }
    }
    out
}

/// The anchors of every link into docs/CONVENTIONS.md in `text` (`CONVENTIONS.md#anchor`).
fn linked_anchors(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        for (at, _) in line.match_indices("CONVENTIONS.md#") {
            let anchor: String = line[at + "CONVENTIONS.md#".len()..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '-' || *c == '_')
                .collect();
            out.push((ln + 1, anchor));
        }
    }
    out
}

/// What is wrong with the repository's self-containedness, one line per finding: citations of
/// the old external specification ("SPEC" followed by a section sign and number), mentions of
/// folders beside the repository, and citations or links of sections that `conventions`
/// (docs/CONVENTIONS.md's text) lacks. `pending` are (path, line) pairs allowed to keep an old
/// citation for now.
fn self_containedness(
    texts: &[(String, String)],
    conventions: &str,
    pending: &[(&str, usize)],
) -> Vec<String> {
    // Spelled in two pieces so that this file does not match itself.
    let old_citation = concat!("SPEC", " §");
    let outside = [
        concat!("..", "/shared"),
        concat!("shared/", "peers"),
        concat!("shared/", "SPEC.md"),
        concat!("shared/", "reference/"),
    ];
    let sections = sections_of(conventions);
    let mut problems = Vec::new();
    for (path, text) in texts {
        for (ln, line) in text.lines().enumerate() {
            let ln = ln + 1;
            if line.contains(old_citation) && !pending.contains(&(path.as_str(), ln)) {
                problems.push(format!("{path}:{ln}: cites {old_citation}…: {line}"));
            }
            // One finding per line, the first folder it names.
            if let Some(o) = outside.iter().find(|o| line.contains(**o)) {
                problems.push(format!(
                    "{path}:{ln}: points outside the repository ({o}): {line}"
                ));
            }
        }
        // This file's own examples of wrong citations are not citations.
        if path == THIS_FILE {
            continue;
        }
        for (ln, n) in cited_sections(text) {
            if !sections.iter().any(|(s, _)| *s == n) {
                problems.push(format!(
                    "{path}:{ln}: cites CONVENTIONS §{n}, which docs/CONVENTIONS.md lacks"
                ));
            }
        }
        for (ln, anchor) in linked_anchors(text) {
            if !sections.iter().any(|(_, a)| *a == anchor) {
                problems.push(format!(
                    "{path}:{ln}: links docs/CONVENTIONS.md#{anchor}, no such heading"
                ));
            }
        }
    }
    problems
}

/// This file, relative to the repository's root.
const THIS_FILE: &str = "crates/uru3-cli/tests/docs.rs";

/// Lines allowed to keep an old citation while they wait to be fixed (path, 1-based line): none
/// now. Each entry must still hold an old citation, so that the list can only shrink.
const PENDING: [(&str, usize); 0] = [];

#[test]
fn the_repository_is_self_contained_and_cites_only_existing_conventions() {
    let texts = tracked_texts();
    assert!(
        texts.iter().any(|(p, _)| p == "docs/CONVENTIONS.md"),
        "docs/CONVENTIONS.md is not among the {} tracked text files",
        texts.len()
    );
    let conventions = std::fs::read_to_string(repo_root().join("docs/CONVENTIONS.md")).unwrap();
    let numbers: Vec<u32> = sections_of(&conventions).iter().map(|s| s.0).collect();
    assert_eq!(
        numbers,
        [1, 2, 3, 4, 5, 6, 7],
        "the sections of docs/CONVENTIONS.md"
    );
    let problems = self_containedness(&texts, &conventions, &PENDING);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    for (path, line) in PENDING {
        let text = &texts.iter().find(|(p, _)| p == path).expect(path).1;
        let l = text.lines().nth(line - 1).unwrap_or("");
        assert!(
            l.contains(concat!("SPEC", " §")),
            "{path}:{line} no longer cites the old specification: remove it from PENDING"
        );
    }
}

#[test]
fn the_self_containedness_check_finds_what_it_looks_for() {
    let conventions = "# c\n\n## 1. Geometry and conventions\n\n## 3. Inverse kinematics\n";
    let file = |t: &str| vec![("a/b.rs".to_string(), t.to_string())];
    let ok = file("// CONVENTIONS §1, §3 and [it](docs/CONVENTIONS.md#3-inverse-kinematics)\n");
    assert_eq!(
        self_containedness(&ok, conventions, &[]),
        Vec::<String>::new()
    );
    for (text, finding) in [
        (
            concat!("x\n/// SPEC", " §1: frames\n"),
            "a/b.rs:2: cites SPEC",
        ),
        (
            concat!("see ..", "/sha", "red/peers/x.py\n"),
            "a/b.rs:1: points outside",
        ),
        ("CONVENTIONS §2\n", "a/b.rs:1: cites CONVENTIONS §2, which"),
        ("docs/CONVENTIONS.md §1, §9\n", "cites CONVENTIONS §9"),
        ("(CONVENTIONS §1–§4)\n", "cites CONVENTIONS §4"),
        (
            "[x](CONVENTIONS.md#3-inverse)\n",
            "links docs/CONVENTIONS.md#3-inverse,",
        ),
    ] {
        let found = self_containedness(&file(text), conventions, &[]);
        assert!(
            found.len() == 1 && found[0].contains(finding),
            "{text:?}: {found:?}"
        );
    }
    // A pending line is allowed; only that one.
    let old = file(concat!("# SPEC", " §6\n# SPEC", " §6\n"));
    assert_eq!(
        self_containedness(&old, conventions, &[("a/b.rs", 1)]).len(),
        1
    );
}
