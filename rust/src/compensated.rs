//! Compensated (two-sum) arithmetic: error-free sums and values carried as `hi + lo`. A leaf
//! module used by the modal solvers, the segmented marching and the coupled marching.
//! [`Compensated::mul`] multiplies two such values (the powers of a segment map).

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
