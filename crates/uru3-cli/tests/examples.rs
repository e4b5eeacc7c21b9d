//! The example files are what the tool delivers: `examples/optimum.toml` is, below its preface
//! of comment lines, byte for byte the `design.toml` that `uru3 design` (its defaults: the
//! paper's case, seed 1, budget 1200) writes. A change of the design flow that changes the
//! delivered design fails here until the example is regenerated (the preface says how).

use std::process::Command;

/// The lines of `examples/optimum.toml` from the tool's own header on (the preface is the comment
/// lines before the line the tool writes first, `# uru3 design, …`).
fn delivered_part(text: &str) -> String {
    let start = text
        .find("# uru3 design, ")
        .expect("examples/optimum.toml has no `# uru3 design, ` header");
    assert!(
        text[..start].lines().all(|l| l.starts_with('#')),
        "examples/optimum.toml: the preface is comment lines only"
    );
    text[start..].to_string()
}

#[test]
fn optimum_toml_is_what_the_default_design_delivers() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("design");
    let o = Command::new(env!("CARGO_BIN_EXE_uru3"))
        .args(["design", "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    // Exit 0: the paper's case is not met at 1.3 rad, and the default run says so without
    // --strict.
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let delivered = std::fs::read_to_string(out.join("design.toml")).unwrap();
    let example = std::fs::read_to_string(format!("{root}/examples/optimum.toml")).unwrap();
    assert!(
        delivered_part(&example) == delivered,
        "examples/optimum.toml is not what `uru3 design` delivers: regenerate it from \
         out/design/design.toml (keep its preface)"
    );
}
