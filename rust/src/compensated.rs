//! Compensated (two-sum) arithmetic: error-free sums and values carried as `hi + lo`. A leaf
//! module used by the modal solvers, the segmented marching and the coupled marching.
//! [`Compensated::mul`] multiplies two such values; [`step_power`] raises the map of one run
//! of identical rows to a long run of them (the segment maps of the marches).

/// Error-free sum: `a + b = s + e` exactly.
#[inline(always)]
pub fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// A value carried as an unevaluated sum `hi + lo` (compensated accumulation).
#[derive(Clone, Copy, Debug)]
pub struct Compensated {
    pub hi: f64,
    pub lo: f64,
}

impl Compensated {
    #[inline(always)]
    pub fn new(x: f64) -> Self {
        Compensated { hi: x, lo: 0.0 }
    }
    #[inline(always)]
    pub fn add(&mut self, x: f64) {
        let (s, e) = two_sum(self.hi, x);
        let t = self.lo + e;
        let hi = s + t;
        self.lo = t - (hi - s);
        self.hi = hi;
    }
    /// Add another compensated value (its low part joins the running correction).
    #[inline(always)]
    pub fn add_compensated(&mut self, x: Compensated) {
        self.add(x.hi);
        self.lo += x.lo;
    }
    #[inline(always)]
    pub fn value(&self) -> f64 {
        self.hi + self.lo
    }
    /// `self * x` to about twice the float64 precision (the leading product is error-free
    /// through a fused multiply-add).
    #[inline(always)]
    pub fn mul(self, x: Compensated) -> Compensated {
        let p = self.hi * x.hi;
        let e = self.hi.mul_add(x.hi, -p);
        let (hi, lo) = two_sum(p, e + (self.hi * x.lo + self.lo * x.hi));
        Compensated { hi, lo }
    }
    /// `self + x`, normalised (`|lo| <= ulp(hi) / 2`).
    #[inline(always)]
    pub fn plus(self, x: Compensated) -> Compensated {
        let (s, e) = two_sum(self.hi, x.hi);
        let (hi, lo) = two_sum(s, e + self.lo + x.lo);
        Compensated { hi, lo }
    }
}

/// `a b` of two `m x m` row-major matrices of compensated entries.
pub fn mat_mul(a: &[Compensated], b: &[Compensated], m: usize) -> Vec<Compensated> {
    let mut c = Vec::with_capacity(m * m);
    for i in 0..m {
        for j in 0..m {
            let mut acc = a[i * m].mul(b[j]);
            for k in 1..m {
                acc = acc.plus(a[i * m + k].mul(b[k * m + j]));
            }
            c.push(acc);
        }
    }
    c
}

/// Squarings in [`step_power`]: its march covers 1 / 2^STEP_SQUARINGS of the run.
const STEP_SQUARINGS: u32 = 4;

/// The `m x m` linear map of `len` identical rows, from `march(steps)`, the map of `steps` of
/// them marched: the map of `len >> k` rows squared `k` times, then the leftover rows. Powers of
/// one map commute, so the order of the factors is free; the march is 2^k times shorter.
pub fn step_power(
    len: usize,
    m: usize,
    mut march: impl FnMut(usize) -> Vec<Compensated>,
) -> Vec<Compensated> {
    let k = STEP_SQUARINGS.min((len / 256).max(1).ilog2());
    let q = len >> k;
    let mut t = march(q);
    for _ in 0..k {
        t = mat_mul(&t, &t, m);
    }
    let rest = len - (q << k);
    if rest > 0 {
        t = mat_mul(&march(rest), &t, m);
    }
    t
}
