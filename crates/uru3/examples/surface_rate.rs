//! The price of smoothness: ring-wise and surface bounds of one design against the rate limit
//! and the grid. `cargo run --release -p uru3 --example surface_rate -- FILE
//! [XI_X_MAX]`: FILE a design file; its own elbows, and the signs of det Q and det M at the
//! middle of its workspace, make the working mode.
use std::path::Path;
use uru3::design::bounds::{BoundResolution, Mode};
use uru3::design::problem::WorkspaceProblem;
use uru3::io::design_file::DesignFile;
use uru3::model::modes::{Margins, ELBOW_CLASSES};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        eprintln!("usage: surface_rate DESIGN.toml [XI_X_MAX] [DET_Q_SIGN DET_M_SIGN]");
        std::process::exit(2);
    };
    let d = match DesignFile::load(Path::new(path)) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let x = args
        .get(1)
        .and_then(|a| a.parse().ok())
        .or(d.workspace.as_ref().map(|w| w.xi_x_max))
        .unwrap_or(1.0);
    let sq: i8 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(1);
    let sm: i8 = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(-1);
    let margins = d.workspace.map(|w| w.margins).unwrap_or_default();
    let margins = Margins {
        det_q: margins.det_q * 1.005,
        det_m: margins.det_m * 1.005,
        limb: margins.limb * 1.005,
    };
    let class = ELBOW_CLASSES
        .iter()
        .position(|c| *c == d.mechanism.elbows())
        .unwrap_or(0);
    let mode = Mode {
        elbow_class: class,
        signs: uru3::model::modes::Signs {
            det_q: sq,
            det_m: sm,
        },
    };
    let grids = [
        BoundResolution {
            n_rings: 8,
            n_z: 36,
            n_s: 72,
        },
        BoundResolution {
            n_rings: 14,
            n_z: 72,
            n_s: 144,
        },
        BoundResolution {
            n_rings: 27,
            n_z: 144,
            n_s: 288,
        },
    ];
    println!("rate   grid           ring-wise   surface   labels' rate   seconds");
    for rate in [0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, f64::INFINITY] {
        for res in &grids {
            let t = std::time::Instant::now();
            let mut problem = WorkspaceProblem::new(&d.mechanism, x, *res, margins, rate);
            let (g, s) = problem.mode_surface(mode);
            let dt = t.elapsed().as_secs_f64();
            let rw = problem
                .ranked_modes()
                .iter()
                .find(|m| m.mode == mode)
                .map(|m| m.ring_wise);
            println!(
                "{rate:<6} {}x{}x{:<8} {:>10} {:>9} {:>12} {dt:8.3}",
                res.n_rings,
                res.n_z,
                res.n_s,
                rw.map_or("-".into(), |v| format!("{v:.3}")),
                s.as_ref()
                    .map_or("none".into(), |s| format!("{:.3}", s.level)),
                s.as_ref()
                    .map_or("-".into(), |s| format!("{:.2}", g.rate_of(&s.labels))),
            );
        }
    }
}
