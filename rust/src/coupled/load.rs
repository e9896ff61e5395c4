//! The consistent block load vector: nodal (piecewise-linear) or Gauss-point loads, condensed
//! onto the element end nodes.

use super::system::*;
use super::{CoupledLoad, CoupledSystem};
use crate::error::{try_zeroed, CoreResult};

impl<'a> CoupledSystem<'a> {
    /// Condensed loads `(f_0, f_1)` of element `e` (1-based) at its two end nodes.
    pub(super) fn element_loads(
        &self,
        e: usize,
        el: &ElementBlocks,
        f0: &mut [f64],
        f1: &mut [f64],
    ) {
        let d = self.dof;
        let h = el.h;
        f0.fill(0.0);
        f1.fill(0.0);
        let Some(load) = self.load else { return };
        let mut buf = [0.0f64; 16];
        let mut heap = Vec::new();
        let fq: &mut [f64] = if el.nq * d <= buf.len() {
            &mut buf[..el.nq * d]
        } else {
            heap.resize(el.nq * d, 0.0);
            &mut heap
        };
        // The load at a point: the given values, or W u through the load map.
        let w = self.load_width();
        let mut mapped = vec![0.0; if self.load_map.is_some() { 3 * d } else { 0 }];
        let at = |v: &'a [f64], k: usize, slot: usize, mapped: &mut [f64]| -> Option<usize> {
            let m = self.load_map?;
            let out = &mut mapped[slot * d..(slot + 1) * d];
            out.fill(0.0);
            add_mat_vec(out, m, &v[k * w..(k + 1) * w], 1.0);
            Some(slot)
        };
        match load {
            CoupledLoad::Nodal(v) => {
                let ia = at(v, e - 1, 0, &mut mapped);
                let ib = at(v, e, 1, &mut mapped);
                let (fa, fb) = match (ia, ib) {
                    (Some(_), Some(_)) => (&mapped[..d], &mapped[d..2 * d]),
                    _ => (&v[(e - 1) * d..e * d], &v[e * d..(e + 1) * d]),
                };
                for i in 0..d {
                    f0[i] = -h * (fa[i] / 3.0 + fb[i] / 6.0);
                    f1[i] = -h * (fa[i] / 6.0 + fb[i] / 3.0);
                }
                if el.nq > 0 {
                    let mq = &el.mq;
                    for q in 0..el.nq {
                        for i in 0..d {
                            fq[q * d + i] = -h * (mq[q][0] * fa[i] + mq[q][1] * fb[i]);
                        }
                    }
                }
            }
            CoupledLoad::Gauss(v) => {
                let pts = &el.load_points;
                let base = (e - 1) * pts.len();
                for (gi, &(s, wt, phi)) in pts.iter().enumerate() {
                    let fg = match at(v, base + gi, 2, &mut mapped) {
                        Some(_) => &mapped[2 * d..3 * d],
                        None => &v[(base + gi) * d..(base + gi + 1) * d],
                    };
                    for i in 0..d {
                        f0[i] -= h * wt * (1.0 - s) * fg[i];
                        f1[i] -= h * wt * s * fg[i];
                        for q in 0..el.nq {
                            fq[q * d + i] -= h * wt * phi[q] * fg[i];
                        }
                    }
                }
            }
        }
        if el.nq > 0 {
            add_mat_vec(f0, &el.g[0], fq, -1.0);
            add_mat_vec(f1, &el.g[1], fq, -1.0);
        }
    }

    /// The assembled consistent load `f_i` at every node, row-major `(n + 1) x dof`.
    pub(super) fn assembled_load(&self) -> CoreResult<Option<Vec<f64>>> {
        if self.load.is_none() {
            return Ok(None);
        }
        let d = self.dof;
        let mut f = try_zeroed((self.n_elements + 1) * d)?;
        let (mut f0, mut f1) = (vec![0.0; d], vec![0.0; d]);
        self.for_each_element(|e, el| {
            self.element_loads(e, el, &mut f0, &mut f1);
            for i in 0..d {
                f[(e - 1) * d + i] += f0[i];
                f[e * d + i] += f1[i];
            }
            Ok(())
        })?;
        Ok(Some(f))
    }
}
