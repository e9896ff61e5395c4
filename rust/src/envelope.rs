//! Scaled unknowns for the reduced systems of segmented marching (multiple shooting).
//!
//! The states at the segment starts of a two-point problem follow the model's slowest
//! homogeneous solution, `e^{mu t}` with `mu` the largest real part of the characteristic roots.
//! Over a horizon of more than ~708 decay times that leaves float64's normal range: the states
//! become subnormal or zero, the reduced system keeps only a few digits of the far condition's
//! weight, and the two-point solution is wrong without any sign of it. The reduced system is
//! therefore solved for `Y_s = X_s / 2^{k_s}`, where `k_s ln 2` follows the envelope
//! (`mu` times the time marched) and never falls below the segment's own load response, so
//! that a forced solution that does not decay stays O(1) too. Scales are powers of two, so
//! scaling is exact; only the exponents are stored, since `2^{k_s}` may be far outside
//! float64's range.

/// Exponents `k_s` of the scales of the unknowns at the segment starts `s = 0..=K`:
/// `spans[s]` is the length in time of segment `s`, `load_size[s]` the largest magnitude of
/// its load response (empty without load), `mu` the dominant rate in marching orientation.
pub(crate) fn exponents(mu: f64, spans: &[f64], load_size: &[f64]) -> Vec<i64> {
    let mut k = Vec::with_capacity(spans.len() + 1);
    // Natural logarithm of the scale, rounded to a power of two for each unknown.
    let mut cur = 0.0f64;
    k.push(0);
    for (s, &span) in spans.iter().enumerate() {
        let homogeneous = cur + mu * span;
        let forced = load_size.get(s).map_or(f64::NEG_INFINITY, |&p| {
            if p > 0.0 {
                p.ln()
            } else {
                f64::NEG_INFINITY
            }
        });
        // Non-finite rates or spans leave the unknowns unscaled rather than poisoning them.
        if homogeneous.is_finite() {
            cur = homogeneous.max(forced);
        }
        // Scales within 2^(+-4e15) (far beyond any float64 value) keep the exponents exact.
        k.push((cur / std::f64::consts::LN_2).round().clamp(-4e15, 4e15) as i64);
    }
    k
}

/// `v 2^e`, rounded once: exact unless the result is subnormal, zero or infinite.
#[inline]
pub(crate) fn times_pow2(mut v: f64, mut e: i64) -> f64 {
    // Steps of 2^(+-1000) move monotonically from v to the result, so every intermediate
    // product lies between the two and is exact.
    while e > 1000 {
        v *= pow2(1000);
        e -= 1000;
        if v.is_infinite() || v == 0.0 {
            return v;
        }
    }
    while e < -1000 {
        v *= pow2(-1000);
        e += 1000;
        if v == 0.0 || v.is_infinite() {
            return v;
        }
    }
    v * pow2(e)
}

/// `2^e` for `-1022 <= e <= 1023`, exactly.
#[inline]
fn pow2(e: i64) -> f64 {
    debug_assert!((-1022..=1023).contains(&e));
    f64::from_bits(((1023 + e) as u64) << 52)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponents_follow_the_envelope_and_the_load() {
        let ln2 = std::f64::consts::LN_2;
        let k = exponents(-20.0 * ln2, &[1.0, 1.0, 1.0], &[0.0, 2f64.powi(-5), 0.0]);
        // The load response 2^-5 outweighs the envelope 2^-40 after the second segment.
        assert_eq!(k, vec![0, -20, -5, -25]);
        assert_eq!(exponents(-1.0, &[1.0, 2.0], &[]).len(), 3);
        assert_eq!(exponents(f64::NAN, &[1.0], &[]), vec![0, 0]);
    }

    #[test]
    fn scaling_by_powers_of_two_is_exact_far_outside_the_range() {
        // Steps of 2^1000 and more, each result in range: exact both ways.
        let v = 0.3e300f64;
        assert_eq!(times_pow2(times_pow2(v, -2000), 2000), v);
        let w = -7.25e-300f64;
        assert_eq!(times_pow2(times_pow2(w, 1990), -1990), w);
        assert!(times_pow2(0.3, 2000).is_infinite());
        assert_eq!(times_pow2(0.3, -2000), 0.0);
        assert_eq!(times_pow2(1.5, -1075), f64::from_bits(1)); // rounds to the least subnormal
        assert_eq!(times_pow2(3.0, 4), 48.0);
        assert_eq!(times_pow2(0.0, 5000), 0.0);
        assert!(times_pow2(f64::NAN, 10).is_nan());
    }
}
