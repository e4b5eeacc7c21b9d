//! The checks of the fuzz targets (`fuzz/fuzz_targets/*.rs`), shared with their replay in
//! `tests/input_fuzz.rs`: both include this file (`#[path]`), and each provides
//! `crate::pose_csv_reader::PoseCsv`, the pose-CSV block reader.

use uru3::eval::report::{evaluate_pose, Detail};
use uru3::io::design_file::DesignFile;
use uru3::io::spec_file::{parse_chart_sweep, parse_spec};
use uru3::model::outcome::Status;
use uru3::model::pose::Pose;

/// An error message is one line `FILE:LINE: …`.
pub fn located(e: &str, file: &str) {
    assert_eq!(e.lines().count(), 1, "{e}");
    let rest = e.strip_prefix(&format!("{file}:")).unwrap_or_default();
    let line = rest.split(':').next().unwrap_or_default();
    assert!(line.parse::<u64>().is_ok(), "not located: {e}");
}

/// The design-file parser: no panic; a located error; finite numbers under `ok`.
pub fn design_file(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match DesignFile::parse(text, "d.toml") {
        Ok(d) => {
            for pose in [Pose::new(0.3, 0.5, 0.9), Pose::new(2.0, 1.1, -0.4)] {
                let e = evaluate_pose(&d.mechanism, d.tolerance.angle, &pose, Detail::Full);
                if e.status == Status::Ok {
                    assert!(e.error_index.is_some_and(f64::is_finite), "{e:?}");
                }
            }
        }
        Err(e) => located(&e.to_string(), "d.toml"),
    }
}

/// The spec-file parser and the `[chart]` sweep reader: no panic; a located error; finite
/// accepted values.
pub fn spec_file(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match parse_spec(text, "s.toml") {
        Ok(s) => assert!(s.xi_x_max.is_finite() && s.zeta.is_finite() && s.xi_x_max >= 1e-3),
        Err(e) => located(&e.to_string(), "s.toml"),
    }
    if let Err(e) = parse_chart_sweep(text, "s.toml") {
        assert_eq!(e.to_string().lines().count(), 1, "{e}");
    }
}

/// The pose-CSV block reader on `data` (the first byte picks the block size, the rest is the
/// file, written to `path`): no panic; finite poses; a located error.
pub fn pose_csv(data: &[u8], path: &std::path::Path) {
    let Some((&first, body)) = data.split_first() else {
        return;
    };
    let block = [1usize, 2, 3, 7, 16, 64, 300, 1 << 16][usize::from(first) % 8];
    std::fs::write(path, body).unwrap();
    let mut finite = true;
    let r = crate::pose_csv_reader::PoseCsv::open(path)
        .map_err(anyhow::Error::from)
        .and_then(|csv| {
            csv.for_each_block(block, Ok, |b| {
                finite &= b
                    .xi_z
                    .iter()
                    .chain(&b.xi_x)
                    .chain(&b.phi)
                    .all(|v| v.is_finite());
                Ok(())
            })
        });
    assert!(finite);
    if let Err(e) = r {
        located(&e.to_string(), &path.display().to_string());
    }
}
