//! Many condition sets for one coupled model on one mesh, in parallel.

use super::{solve_coupled_into, CoupledConditions, CoupledMethod, CoupledReport, CoupledSystem};
use crate::error::{CoreError, CoreResult};

/// One problem of a coupled batch: its conditions (the model and mesh are shared).
#[derive(Debug, Clone, Copy)]
pub struct CoupledItem<'a> {
    pub cond: CoupledConditions<'a>,
}

/// Many condition sets for one model on one mesh, in parallel (`threads = Some(1)` or small
/// work: sequential). `x` holds `items.len()` blocks of `(n + 1) dof` values; a failed item
/// leaves NaN in its block.
pub fn solve_coupled_batch(
    sys: &CoupledSystem,
    items: &[CoupledItem],
    method: CoupledMethod,
    residual: bool,
    x: &mut [f64],
    threads: Option<usize>,
) -> CoreResult<Vec<CoreResult<CoupledReport>>> {
    sys.validate()?;
    let block = (sys.n_elements + 1) * sys.dof;
    let total = block
        .checked_mul(items.len())
        .ok_or(CoreError::Memory { bytes: usize::MAX })?;
    if x.len() != total {
        return Err(CoreError::Shape {
            argument: "x",
            expected: total,
            got: x.len(),
        });
    }
    if items.is_empty() {
        return Ok(Vec::new());
    }
    let run = |(item, out): (&CoupledItem, &mut [f64])| {
        let r = solve_coupled_into(sys, item.cond, method, residual, out);
        if r.is_err() {
            out.fill(f64::NAN);
        }
        r
    };
    let work: Vec<(&CoupledItem, &mut [f64])> = items.iter().zip(x.chunks_mut(block)).collect();
    let sequential = threads == Some(1) || total < 20_000 || items.len() == 1;
    crate::batch::run_work(work, sequential, threads, run)
}
