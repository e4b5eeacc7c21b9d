//! `uru3 chart`: the typed rows. A table as the chart writes it, with every
//! status, empty cells and a failure message holding a quote and HTML characters, is read into
//! typed rows and written again byte for byte, in a resumed run and in a merge; the page's
//! table shows exactly the table's cells; the findings are computed from the typed fields.

mod chart_support;

use chart_support::*;

/// Rows of the sweep `--xi-x-max 0.2,0.4 --zeta -0.1,0`, every status the chart writes.
fn rows() -> Vec<Vec<String>> {
    let mut misses = chart_row("0.400000", "-0.100000", 1, 48);
    misses[2] = "field misses a margin".into();
    misses[7] = String::new();
    misses[4] = "1.2".into();
    misses[8] = "3.2597976975036026e-12".into();
    let mut failed = chart_row_no_field("0.400000", "0.000000", 1, 48);
    failed[2] = "no design: the \"flow\" failed; <b> & more".into();
    failed[15] = "0.0".into();
    vec![
        chart_row("0.200000", "-0.100000", 1, 48),
        chart_row_no_field("0.200000", "0.000000", 1, 48),
        misses,
        failed,
    ]
}

/// A cell as the page shows it: HTML-escaped, quotes too (the page's template engine escapes
/// them).
fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[test]
fn a_table_is_read_into_rows_and_written_again_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let text = csv_text(CHART_HEADER, &rows());
    assert!(text.contains("\"no design: the \"\"flow\"\" failed; <b> & more\""));
    let d = dir.path().join("a");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("chart.csv"), &text).unwrap();
    let o = uru3_quick(&[
        "chart",
        "--quiet",
        "--out",
        s(&d),
        "--xi-x-max",
        "0.2,0.4",
        "--zeta",
        "-0.1,0",
        "--budget",
        "48",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("(0 computed now"));
    assert_eq!(std::fs::read_to_string(d.join("chart.csv")).unwrap(), text);

    // The page's table: the header, then each row's cells as the table holds them.
    let html = std::fs::read_to_string(d.join("chart.html")).unwrap();
    let mut want = String::from("<table><tr>");
    for h in CHART_HEADER.split(',') {
        want.push_str(&format!("<th>{h}</th>"));
    }
    want.push_str("</tr>\n");
    for r in rows() {
        want.push_str("<tr>");
        for c in &r {
            want.push_str(&format!("<td>{}</td>", html_escape(c)));
        }
        want.push_str("</tr>\n");
    }
    want.push_str("</table>");
    assert!(html.contains(&want), "{html}");
    // Findings from typed fields: by zeta (two inclinations, two zeta values: by xi_x_max),
    // the points without a field named with their reach.
    assert!(html.contains(
        "xi_x_max = 0.200000: no continuous singularity-free field; one reaches 0.1 rad."
    ));
    assert!(html.contains(
        "xi_x_max = 0.400000: no continuous singularity-free field; one reaches 0.0 rad."
    ));

    // A merge of the table writes the same table and page.
    let m = dir.path().join("m");
    let o = uru3_quick(&["chart", "merge", "--out", s(&m), s(&d)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(m.join("chart.csv")).unwrap(), text);
    assert_eq!(std::fs::read_to_string(m.join("chart.html")).unwrap(), html);
}
