//! The consistent block load vector: nodal (piecewise-linear) or Gauss-point loads, condensed
//! onto the element end nodes.

use super::system::*;
use super::{CoupledLoad, CoupledSystem};
use crate::error::{try_zeroed, CoreResult};

/// Load values at their points: `width` values per point side by side (`Rows`), or one
/// slice per input (`Planes`, the inputs of a load map).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Values<'a> {
    Rows(&'a [f64]),
    Planes(&'a [&'a [f64]]),
}

impl Values<'_> {
    /// Value `j` of point `k` (`width` values per point).
    #[inline(always)]
    pub(super) fn get(self, k: usize, j: usize, width: usize) -> f64 {
        match self {
            Values::Rows(v) => v[k * width + j],
            Values::Planes(p) => p[j][k],
        }
    }

    /// The `width` values of the `out.len() / width` points from point `first`, side by side.
    #[inline(always)]
    pub(super) fn gather(self, first: usize, points: usize, width: usize, out: &mut [f64]) {
        match self {
            Values::Rows(v) => out.copy_from_slice(&v[first * width..(first + points) * width]),
            Values::Planes(p) => {
                for (j, plane) in p.iter().enumerate().take(width) {
                    for (k, &value) in plane[first..first + points].iter().enumerate() {
                        out[k * width + j] = value;
                    }
                }
            }
        }
    }
}

/// A per-element load as taps (see [`CoupledSystem::end_load_taps`]): element `e` reads one
/// point per block of `u` from point `(e - 1) stride` of `values`, `width` values each.
pub(super) struct LoadTaps<'a> {
    pub(super) values: Values<'a>,
    pub(super) stride: usize,
    pub(super) width: usize,
    pub(super) u: Vec<f64>,
}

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
        // Points mapped through the load map (W u) land in `mapped`: three slots of `d`.
        let mut mapped_buf = [0.0f64; 24];
        let mut mapped_heap = Vec::new();
        let mapped: &mut [f64] = if 3 * d <= mapped_buf.len() {
            &mut mapped_buf[..3 * d]
        } else {
            mapped_heap.resize(3 * d, 0.0);
            &mut mapped_heap
        };
        let (slot_a, rest) = mapped.split_at_mut(d);
        let (slot_b, slot_g) = rest.split_at_mut(d);
        let v = load.values();
        match load {
            CoupledLoad::Nodal(_) => {
                let fa = self.load_at(v, e - 1, slot_a);
                let fb = self.load_at(v, e, slot_b);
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
            CoupledLoad::Gauss(_) | CoupledLoad::GaussInputs(_) => {
                let pts = &el.load_points;
                let base = (e - 1) * pts.len();
                for (gi, &(s, wt, phi)) in pts.iter().enumerate() {
                    let fg = self.load_at(v, base + gi, slot_g);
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

    /// The condensed end load `f_1` of every element of length `el.h` as taps, premultiplied
    /// by `pre` (row-major `d x d`): `pre f_1(e) = sum_k U_k v[(e - 1) stride + k]` over the
    /// load points of element `e` (its two nodes, or its Gauss points), each `U_k` a row-major
    /// `d x width` block with the load map applied. `None` without load. The operations of
    /// [`Self::element_loads`] regrouped per point, so equal to it up to rounding.
    pub(super) fn end_load_taps(&self, el: &ElementBlocks, pre: &[f64]) -> Option<LoadTaps<'a>> {
        let load = self.load?;
        let d = self.dof;
        let h = el.h;
        let (stride, blocks) = match load {
            CoupledLoad::Nodal(_) => {
                let ca = [h * el.mq[0][0], h * el.mq[1][0]];
                let cb = [h * el.mq[0][1], h * el.mq[1][1]];
                let a1 = el.load_block(d, 1, -h / 6.0, &ca);
                let b1 = el.load_block(d, 1, -h / 3.0, &cb);
                (1, vec![a1, b1])
            }
            CoupledLoad::Gauss(_) | CoupledLoad::GaussInputs(_) => {
                let pts = &el.load_points;
                let blocks = pts
                    .iter()
                    .map(|&(s, w, phi)| {
                        el.load_block(d, 1, -h * w * s, &[h * w * phi[0], h * w * phi[1]])
                    })
                    .collect();
                (pts.len(), blocks)
            }
        };
        let width = self.load_width();
        let mut u = Vec::with_capacity(blocks.len() * d * width);
        for m in &blocks {
            self.push_mapped(pre, m, &mut u);
        }
        Some(LoadTaps {
            values: load.values(),
            stride,
            width,
            u,
        })
    }

    /// Append `pre m W` (row-major `d x width`; `pre m` without a load map) to `out`, for the
    /// row-major `d x d` blocks `pre` and `m` and the load map `W`.
    pub(super) fn push_mapped(&self, pre: &[f64], m: &[f64], out: &mut Vec<f64>) {
        let d = self.dof;
        let mut pm = vec![0.0; d * d];
        for i in 0..d {
            for j in 0..d {
                let mut acc = 0.0;
                for k in 0..d {
                    acc += pre[i * d + k] * m[k * d + j];
                }
                pm[i * d + j] = acc;
            }
        }
        match self.load_map {
            None => out.extend_from_slice(&pm),
            Some(map) => {
                let width = self.load_width();
                for i in 0..d {
                    for j in 0..width {
                        let mut acc = 0.0;
                        for k in 0..d {
                            acc += pm[i * d + k] * map[k * width + j];
                        }
                        out.push(acc);
                    }
                }
            }
        }
    }

    /// The load at point `k` of the values `v`: the values themselves, or `W u` through the
    /// load map, written to `out` (`dof` long).
    fn load_at<'v>(&self, v: Values<'v>, k: usize, out: &'v mut [f64]) -> &'v [f64] {
        match (self.load_map, v) {
            (None, Values::Rows(v)) => &v[k * self.dof..(k + 1) * self.dof],
            (None, Values::Planes(p)) => {
                // One plane per coordinate (no map): gathered.
                for (o, plane) in out.iter_mut().zip(p) {
                    *o = plane[k];
                }
                out
            }
            (Some(m), v) => {
                let w = self.load_width();
                out.fill(0.0);
                for (i, o) in out.iter_mut().enumerate() {
                    let mut s = 0.0;
                    for j in 0..w {
                        s += m[i * w + j] * v.get(k, j, w);
                    }
                    *o += s;
                }
                out
            }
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
