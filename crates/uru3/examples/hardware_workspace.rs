//! A saved design's field over its workspace against a hardware set: the largest
//! U-joint bend, the elbow angles' range and the least clearance, each where it occurs, and how
//! many poses break each limit.
//!
//!     cargo run --release -p uru3 --example hardware_workspace [-- DESIGN HARDWARE [NXxNZ]]
//!
//! `DESIGN` is a design file with `[workspace]` and `[field]` (default `examples/optimum.toml`,
//! the paper's case as `uru3 design` delivers it), `HARDWARE` a design file whose `[hardware]`
//! is used (default `examples/hardware.toml`, the reference set), the grid 27x144 by default.

use std::path::Path;
use uru3::eval::hardware::hardware_over_workspace;
use uru3::eval::workspace::Resolution;
use uru3::io::design_file::DesignFile;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let design = args
        .first()
        .cloned()
        .unwrap_or(format!("{root}/examples/optimum.toml"));
    let hardware = args
        .get(1)
        .cloned()
        .unwrap_or(format!("{root}/examples/hardware.toml"));
    let grid = args.get(2).cloned().unwrap_or("27x144".into());
    let fail = |m: String| -> ! {
        eprintln!("hardware_workspace: {m}");
        std::process::exit(2)
    };
    let d = DesignFile::load(Path::new(&design)).unwrap_or_else(|e| fail(e.to_string()));
    let h = DesignFile::load(Path::new(&hardware)).unwrap_or_else(|e| fail(e.to_string()));
    let (Some(w), Some(field)) = (&d.workspace, &d.field) else {
        fail(format!(
            "{design}: needs [workspace] and [field] (a saved design)"
        ))
    };
    let res = grid
        .split_once('x')
        .and_then(|(a, b)| {
            Some(Resolution {
                n_x: a.parse().ok()?,
                n_z: b.parse().ok()?,
            })
        })
        .filter(|r| r.n_x >= 2 && r.n_z >= 3 && r.n_x * r.n_z <= 1_000_000)
        .unwrap_or_else(|| {
            fail(format!(
                "grid '{grid}': NXxNZ with NX >= 2, NZ >= 3, at most 10^6 poses"
            ))
        });
    let hw = h.hardware;
    if hw.is_empty() {
        fail(format!("{hardware}: no [hardware] limits"));
    }
    let s = hardware_over_workspace(&d.mechanism, &hw, field, w.xi_x_max, res);
    println!(
        "{design} over 0 <= xi_x <= {} rad ({} x {} poses, {} assembled), hardware of {hardware}:",
        w.xi_x_max, res.n_x, res.n_z, s.checked
    );
    let at = |p: uru3::model::pose::Pose| format!("xi_x = {:.4}, xi_z = {:.4}", p.xi_x, p.xi_z);
    let lim = |v: Option<f64>| v.map_or("not checked".into(), |x| format!("{x:.4}"));
    if let Some(b) = s.max_bend {
        println!(
            "  largest U-joint bend {:.4} rad at {} (limit {})",
            b.value,
            at(b.pose),
            lim(hw.u_joint_max_bend)
        );
    }
    if let (Some(lo), Some(hi)) = (s.min_elbow, s.max_elbow) {
        println!(
            "  elbow angle {:.4} .. {:.4} rad (at {} and {}; range {} .. {})",
            lo.value,
            hi.value,
            at(lo.pose),
            at(hi.pose),
            lim(hw.elbow_min),
            lim(hw.elbow_max)
        );
    }
    if let Some((c, p)) = s.least_clearance {
        println!(
            "  least clearance {:.6} between {} and {} at {} (required {})",
            c.distance,
            c.a,
            c.b,
            at(p),
            lim(hw.min_clearance)
        );
    }
    println!(
        "  poses breaking a limit: bend {}, elbow {}, clearance {} of {}",
        s.broken[0], s.broken[1], s.broken[2], s.checked
    );
}
