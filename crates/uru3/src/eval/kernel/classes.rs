//! The kernel's class evaluation: every elbow class of [`crate::model::modes::ELBOW_CLASSES`]
//! at once from the elbow-independent geometry that [`KernelDesign`]'s limbs compute for both
//! elbows (the design search's bounds and sampling use it). Its own file because it is a
//! second consumer of the limbs' lanes, with its own output ([`ClassOut`]).

// Lane loops index several arrays by the lane number; iterators would hide that.
#![allow(clippy::needless_range_loop)]

use super::{classes_poses_chunk, rotation, KernelDesign, Poses, Reported, SIMD};
use crate::accuracy::worst_case::worst_over_signs_lanes;
use crate::eval::batch::{ClassOut, Code, KernelOut};
use crate::lanes::{Scalar, Simd as Unit, MAX_LANES, V, V3};

impl KernelDesign {
    /// The normalised index and joint slack of every elbow class of
    /// [`crate::model::modes::ELBOW_CLASSES`] at rotation `r` (rows), with the determinants,
    /// least limb and elbow measures; `None` where a limb is singular or out of reach or `Jx`
    /// is singular.
    pub fn evaluate_classes(&self, r: &[[f64; 3]; 3]) -> Option<ClassOut> {
        let mut out = [None];
        self.classes_lanes::<Scalar>(&r.map(|row| row.map(V::splat)), &mut out);
        out[0]
    }

    /// [`Self::evaluate_classes`] at the rotations of many poses (paper eq. 1, computed in the
    /// kernel's own arithmetic), into `out` (the shortest length), on the calling thread.
    /// Non-finite angles give `None`.
    pub fn evaluate_classes_poses(&self, poses: Poses, out: &mut [Option<ClassOut>]) {
        let n = poses.len().min(out.len());
        classes_poses_chunk(*SIMD, self, poses.range(0, n), &mut out[..n])
    }

    #[inline(always)]
    pub(super) fn classes_poses_chunk<S: Unit>(&self, poses: Poses, out: &mut [Option<ClassOut>]) {
        let n = out.len();
        let full = n - n % S::LANES;
        // Non-finite angles need no care: their sin_cos is NaN (libm), so the lane is
        // decided singular.
        for (g, o) in out[..full].chunks_exact_mut(S::LANES).enumerate() {
            let from = g * S::LANES;
            let lanes = |s: &[f64]| V::<S>::load(&s[from..]);
            let r = rotation(lanes(poses.xi_z), lanes(poses.xi_x), lanes(poses.phi));
            self.classes_lanes(&r, o);
        }
        if full < n {
            let lanes = |s: &[f64]| V::<S>::load_padded(&s[full..n]);
            let mut o = [None; MAX_LANES];
            let r = rotation(lanes(poses.xi_z), lanes(poses.xi_x), lanes(poses.phi));
            self.classes_lanes(&r, &mut o[..S::LANES]);
            out[full..].copy_from_slice(&o[..n - full]);
        }
    }

    /// The classes of [`Self::evaluate_classes`] in `S::LANES` lanes into `out` (that long).
    #[inline(always)]
    pub(super) fn classes_lanes<S: Unit>(&self, r: &[V3<S>; 3], out: &mut [Option<ClassOut>]) {
        let zero = V::splat(0.0);
        let l = if self.clearance.is_some() {
            self.limbs::<S, true, true>(r, zero)
        } else {
            self.limbs::<S, true, false>(r, zero)
        };
        // A loop, not `array::map`: its closure would not inline into the vector context.
        let mut idx = [[0.0; MAX_LANES]; 4];
        let mut slack = [[0.0; MAX_LANES]; 4];
        let mut short = [[0.0; MAX_LANES]; 4];
        // The clearance per class: the pairs of limbs and the limbs' solids per elbow slot
        // (`[+1, −1]`), each computed once; the classes take only the slot pairs `++`, `−−`, `+−`.
        let mut base = zero;
        let mut solids = [[zero; 2]; 3];
        let mut pairs = [[zero; 3]; 3];
        if let Some(c) = &self.clearance {
            let n = [r[0][2], r[1][2], r[2][2]];
            let p = &l.points;
            base = c.platform_base(r);
            // Only limbs whose joints are in range with that elbow count (a class with a limb
            // out of range is inadmissible whatever its clearance): elsewhere 0, and a group of
            // lanes with none in range is not computed.
            let mut in_range = [[zero.eq(zero); 2]; 3];
            for i in 0..3 {
                for e in 0..2 {
                    in_range[i][e] = zero.le(l.joint[i][e]);
                    if !(!in_range[i][e]).all() {
                        solids[i][e] = in_range[i][e].select(c.limb_solids(p, i, e, n), zero);
                    }
                }
            }
            const LIMB_PAIRS: [(usize, usize); 3] = [(0, 1), (0, 2), (1, 2)];
            const SLOT_PAIRS: [(usize, usize); 3] = [(0, 0), (1, 1), (0, 1)];
            for (q, &(i, j)) in LIMB_PAIRS.iter().enumerate() {
                for (k, &(ei, ej)) in SLOT_PAIRS.iter().enumerate() {
                    let both = in_range[i][ei] & in_range[j][ej];
                    if !(!both).all() {
                        pairs[q][k] = both.select(c.limb_pair(p, (i, ei), (j, ej)), zero);
                    }
                }
            }
        }
        for (c, elbows) in crate::model::modes::ELBOW_CLASSES.iter().enumerate() {
            let e = |i: usize| usize::from(elbows[i].sign() < 0.0);
            let k = [l.ksum[0][e(0)], l.ksum[1][e(1)], l.ksum[2][e(2)]];
            idx[c] = (worst_over_signs_lanes(&l.c, k) * l.scale).to_array();
            slack[c] = l.joint[0][e(0)]
                .min(l.joint[1][e(1)])
                .min(l.joint[2][e(2)])
                .to_array();
            if self.clearance.is_some() {
                let combo = |i: usize, j: usize| match (e(i), e(j)) {
                    (0, 0) => 0,
                    (1, 1) => 1,
                    (0, 1) => 2,
                    _ => unreachable!("no elbow class has limb {i} at −1 and limb {j} at +1"),
                };
                short[c] = base
                    .max(solids[0][e(0)])
                    .max(solids[1][e(1)])
                    .max(solids[2][e(2)])
                    .max(pairs[0][combo(0, 1)])
                    .max(pairs[1][combo(0, 2)])
                    .max(pairs[2][combo(1, 2)])
                    .to_array();
            }
        }
        let mut k = [KernelOut::default(); MAX_LANES];
        Reported::new(&l, zero, &[zero; 4], [zero; 2]).store_rows(&mut k[..S::LANES]);
        let out = &mut out[..S::LANES];
        for lane in 0..S::LANES {
            out[lane] = if k[lane].code == Code::Ok {
                let at =
                    |v: &[[f64; MAX_LANES]; 4]| [v[0][lane], v[1][lane], v[2][lane], v[3][lane]];
                Some(ClassOut {
                    out: k[lane],
                    index: at(&idx),
                    joint_slack: at(&slack),
                    clearance_shortfall: at(&short),
                })
            } else {
                None
            };
        }
    }
}
