//! Sine and cosine of an `f32` in `f32` arithmetic only.
//!
//! `libm::sinf`/`cosf` (the musl port) reduce and evaluate in `f64`. A
//! Cortex-M4F has a single-precision FPU only, so there every joint's
//! `sin_cos` in the control step ran on software double precision; this
//! module keeps the whole computation in `f32`.
//!
//! Method (Cody and Waite's reduction, the polynomials of Moshier's Cephes
//! `sinf`/`cosf`):
//! 1. `k = round(x · 2/π)`, `r = x − k·π/2` with π/2 split into three
//!    parts whose first two products with `k` are exact, so `r` is correct
//!    to about one unit in the last place of `r` for `|x| ≤ REDUCE_MAX`;
//! 2. `sin r`, `cos r` on `|r| ≤ π/4` from odd and even polynomials of
//!    degree 7 and 8 (relative error ≤ 3·10⁻⁸ on that interval);
//! 3. the quadrant `k mod 4` permutes and negates them.
//!
//! Outside `|x| ≤ REDUCE_MAX` (a joint angle never is; infinities and NaN)
//! it returns `libm::sincosf`, so every input gets a correct answer.
//! Accuracy against `f64` over `|x| ≤ 100` at steps of 10⁻⁴ (the tests):
//! at most 0.64 `f32::EPSILON` absolute for both, against 0.25 for
//! `libm::sinf`, which rounds correctly.

/// 2/π.
const FRAC_2_PI: f32 = core::f32::consts::FRAC_2_PI;
/// π/2 = `PIO2_1 + PIO2_2 + PIO2_3`: the first two have few significant bits
/// (8 and 11), so `k · PIO2_1` and `k · PIO2_2` are exact for `|k| < 2¹³`.
/// (The literals are the shortest that give these `f32` values:
/// `PIO2_2` is 4.837512969970703125·10⁻⁴ exactly.)
const PIO2_1: f32 = 1.570_312_5;
const PIO2_2: f32 = 4.837_513e-4;
const PIO2_3: f32 = 7.549_79e-8;
/// Largest `|x|` reduced here (`|k| ≤ 5216`).
pub const REDUCE_MAX: f32 = 8192.0;

/// `sin r` for `|r| ≤ π/4`.
#[inline(always)]
fn sin_kernel(r: f32) -> f32 {
    let z = r * r;
    ((-1.951_529_6e-4 * z + 8.332_161e-3) * z - 1.666_665_5e-1) * z * r + r
}

/// `cos r` for `|r| ≤ π/4`.
#[inline(always)]
fn cos_kernel(r: f32) -> f32 {
    let z = r * r;
    ((2.443_315_7e-5 * z - 1.388_731_6e-3) * z + 4.166_664_6e-2) * z * z - 0.5 * z + 1.0
}

/// `(sin x, cos x)`, radians.
///
/// Not inlined: one copy on the board (inlined at the control step's 15
/// call sites it saved about 100 instructions and cost 4.6 kB of flash).
#[inline(never)]
pub fn sincosf(x: f32) -> (f32, f32) {
    // `!(a <= b)` is also true for NaN
    if !(libm::fabsf(x) <= REDUCE_MAX) {
        return libm::sincosf(x);
    }
    let t = x * FRAC_2_PI;
    // round half away from zero; |t| ≤ 5216 fits an i32 exactly
    let k = (t + if t < 0.0 { -0.5 } else { 0.5 }) as i32;
    let kf = k as f32;
    let r = ((x - kf * PIO2_1) - kf * PIO2_2) - kf * PIO2_3;
    let (s, c) = (sin_kernel(r), cos_kernel(r));
    match k & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// `sin x`, radians.
#[inline]
pub fn sinf(x: f32) -> f32 {
    sincosf(x).0
}

/// `cos x`, radians.
#[inline]
pub fn cosf(x: f32) -> f32 {
    sincosf(x).1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Largest error against the `f64` functions, in units of `f32::EPSILON`
    /// (absolute: the values are at most 1).
    fn worst(xs: impl Iterator<Item = f32>) -> (f64, f64) {
        let mut w = (0.0f64, 0.0f64);
        for x in xs {
            let (s, c) = sincosf(x);
            let xd = x as f64;
            w.0 = w.0.max((s as f64 - xd.sin()).abs() / f32::EPSILON as f64);
            w.1 = w.1.max((c as f64 - xd.cos()).abs() / f32::EPSILON as f64);
        }
        w
    }

    #[test]
    fn matches_double_precision_over_joint_range_and_beyond() {
        // every 1e-4 rad over ±100 rad: joint angles, Bryant angles, a
        // gait phase of many cycles
        let (ws, wc) = worst((-1_000_000..=1_000_000).map(|i| i as f32 * 1e-4));
        assert!(ws < 1.0 && wc < 1.0, "sin {ws} eps, cos {wc} eps");
        // libm's single-precision functions, measured the same way, are the bar
        let mut lw = 0.0f64;
        for i in -1_000_000..=1_000_000 {
            let x = i as f32 * 1e-4;
            lw = lw.max((libm::sinf(x) as f64 - (x as f64).sin()).abs() / f32::EPSILON as f64);
        }
        assert!(ws <= lw + 0.5, "sin {ws} eps against libm's {lw}");
    }

    #[test]
    fn is_accurate_at_the_reduction_limit_and_near_multiples_of_pi_over_2() {
        let near = (1..5000).flat_map(|k| {
            let x = k as f64 * core::f64::consts::FRAC_PI_2;
            [x as f32, libm::nextafterf(x as f32, 0.0), libm::nextafterf(x as f32, f32::INFINITY)]
        });
        let (ws, wc) = worst(near.chain([REDUCE_MAX, -REDUCE_MAX, 8191.9]));
        assert!(ws < 1.0 && wc < 1.0, "sin {ws} eps, cos {wc} eps");
    }

    #[test]
    fn small_arguments_keep_sine_odd_and_exact() {
        for x in [0.0f32, -0.0, 1e-30, -1e-20, 1e-8, f32::MIN_POSITIVE] {
            let (s, c) = sincosf(x);
            assert_eq!(s, x, "sin {x}");
            assert_eq!(c, 1.0, "cos {x}");
        }
        for i in 0..1000 {
            let x = i as f32 * 0.0137;
            assert_eq!(sinf(-x), -sinf(x));
            assert_eq!(cosf(-x), cosf(x));
        }
    }

    #[test]
    fn outside_the_reduction_range_gives_libm() {
        for x in [1e5f32, -3.5e7, 1e30, f32::MAX, f32::INFINITY, f32::NEG_INFINITY, f32::NAN] {
            let (s, c) = sincosf(x);
            let (ls, lc) = libm::sincosf(x);
            assert!(s.to_bits() == ls.to_bits() || (s.is_nan() && ls.is_nan()), "sin {x}");
            assert!(c.to_bits() == lc.to_bits() || (c.is_nan() && lc.is_nan()), "cos {x}");
        }
    }
}
