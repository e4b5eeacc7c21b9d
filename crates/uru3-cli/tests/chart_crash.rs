//! `uru3 chart`: a run killed at any write step leaves a folder that the next run resumes to
//! the uninterrupted run's table. The states a kill can leave are made by
//! hand from an uninterrupted run's files: the table's last row torn at every byte, the
//! header's temporary file torn, stray temporaries of the pages, pages missing, torn or from
//! an older table.

mod chart_support;

use chart_support::*;
use std::path::Path;
use std::time::Duration;

/// Two points at the smallest budget; `ONE` is the first of them.
const TWO: [&str; 6] = ["--xi-x-max", "0.2,0.3", "--zeta", "0", "--budget", "10"];
const ONE: [&str; 6] = ["--xi-x-max", "0.2", "--zeta", "0", "--budget", "10"];

/// The pages of a chart folder: every file but the table and the lock.
fn pages(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".svg") || n.ends_with(".html"))
        .collect();
    v.sort();
    v
}

fn run(out: &Path, sweep: &[&str]) -> std::process::Output {
    let mut a = vec!["chart", "--quiet", "--out", s(out)];
    a.extend(sweep);
    let o = uru3_within(&a, Duration::from_secs(300));
    assert!(o.status.success(), "{}", stderr(&o));
    o
}

fn computed_now(o: &std::process::Output) -> String {
    let t = String::from_utf8_lossy(&o.stdout).into_owned();
    let i = t.find(" computed now").expect("a summary line");
    t[..i].rsplit('(').next().unwrap().to_string()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap()
}

/// No temporary file is left in the folder.
fn no_temporaries(d: &Path) {
    for e in std::fs::read_dir(d).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        assert!(!name.ends_with(".tmp"), "{name} left in {}", d.display());
    }
}

#[test]
fn a_kill_at_any_write_step_resumes_to_the_uninterrupted_table() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full");
    run(&full, &TWO);
    let reference = read(&full.join("chart.csv"));
    let lines: Vec<&str> = reference.split_inclusive('\n').collect();
    assert_eq!(lines.len(), 3, "{reference}");
    let (header_end, row1_end) = (lines[0].len(), lines[0].len() + lines[1].len());
    let one_row = &reference[..row1_end];

    // A kill while the second row is appended (or between the rows): the torn row is dropped
    // and the first reused as it is. Cut at both sides of every field boundary, and at the
    // row's first and last bytes: inside a field, at its end, after its comma. (Run with the
    // first point only, so that nothing is computed.)
    let d = dir.path().join("torn");
    std::fs::create_dir_all(&d).unwrap();
    let row2 = lines[2].as_bytes();
    let mut cuts = vec![0, 1, 2, row2.len() - 2, row2.len() - 1];
    cuts.extend(
        (0..row2.len())
            .filter(|&i| row2[i] == b',')
            .flat_map(|i| [i, i + 1]),
    );
    for cut in cuts.into_iter().map(|c| row1_end + c) {
        std::fs::write(d.join("chart.csv"), &reference[..cut]).unwrap();
        let o = run(&d, &ONE);
        assert_eq!(computed_now(&o), "0", "cut at {cut}");
        assert_eq!(read(&d.join("chart.csv")), one_row, "cut at {cut}");
    }

    // The same kill in the real sweep, after an earlier run was killed while writing its pages
    // (their temporaries left, some pages torn or missing): the torn point is computed again,
    // every page drawn again, and the result is the uninterrupted run's.
    let d = dir.path().join("resume");
    std::fs::create_dir_all(&d).unwrap();
    let mid = row1_end + lines[2].len() / 2;
    std::fs::write(d.join("chart.csv"), &reference[..mid]).unwrap();
    std::fs::write(d.join("chart.csv.tmp"), &reference[..mid / 2]).unwrap();
    std::fs::write(d.join("psi.svg.tmp"), "<svg").unwrap();
    std::fs::write(d.join("chart.html.tmp"), "<!doctype").unwrap();
    std::fs::write(d.join("rb_over_rp.svg"), "<svg torn").unwrap();
    let o = run(&d, &TWO);
    assert_eq!(computed_now(&o), "1");
    assert_eq!(
        without_seconds(&read(&d.join("chart.csv"))),
        without_seconds(&reference)
    );
    let pages = pages(&full);
    assert_eq!(pages.len(), 8, "{pages:?}");
    for p in pages.iter().filter(|p| p.ends_with(".svg")) {
        assert_eq!(read(&d.join(p)), read(&full.join(p)), "{p}");
    }
    no_temporaries(&d);

    // A kill while the header is written: through its temporary file (torn), or in place as
    // earlier versions wrote it (the table holding a torn header, which they then refused for
    // ever as "not a uru3 chart file"). The run starts afresh.
    let d = dir.path().join("header");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("chart.csv.tmp"), &reference[..header_end / 2]).unwrap();
    std::fs::write(d.join("chart.csv"), &reference[..header_end / 3]).unwrap();
    let o = run(&d, &ONE);
    assert_eq!(computed_now(&o), "1");
    assert_eq!(
        without_seconds(&read(&d.join("chart.csv"))),
        without_seconds(one_row)
    );
    no_temporaries(&d);

    // A kill after the last row, while the table is rewritten sorted or while the pages are
    // written: the table is complete, so nothing is computed and every page equals the
    // uninterrupted run's, byte for byte.
    let d = dir.path().join("pages");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("chart.csv"), &reference).unwrap();
    std::fs::write(d.join("chart.csv.tmp"), &reference[..reference.len() - 9]).unwrap();
    std::fs::write(d.join("max_error_index.svg.tmp"), "<svg").unwrap();
    std::fs::write(d.join("chart.html"), "<!doctype html><html>an older table").unwrap();
    std::fs::write(d.join("surface_bound.svg"), "").unwrap();
    let o = run(&d, &TWO);
    assert_eq!(computed_now(&o), "0");
    assert_eq!(read(&d.join("chart.csv")), reference);
    for p in &pages {
        assert_eq!(read(&d.join(p)), read(&full.join(p)), "{p}");
    }
    no_temporaries(&d);
}
