//! Building blocks of the kernels' hot loops: an exponential the compiler can vectorise, and
//! runtime dispatch of a loop body to the widest vector unit the processor has.
//!
//! Results do not depend on the dispatch: the bodies use no fused multiply-add (Rust never
//! contracts `a * b + c` on its own), so every lane performs the same IEEE operations as the
//! scalar code would.

/// `e^x` to within about one unit in the last place, branch-free so that loops over it
/// vectorise (the standard library's `exp` is an opaque libm call).
///
/// Cody-Waite reduction `x = n ln 2 + r`, `|r| <= ln 2 / 2`, and the Taylor polynomial of
/// degree 13 (truncation error below `5e-18` relative). Results that would be subnormal
/// (`x < -708`) are returned as 0, an absolute error below `3.3e-308`; overflow gives
/// infinity and NaN stays NaN.
#[inline(always)]
pub(crate) fn exp(x: f64) -> f64 {
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    // ln 2 split so that n * LN2_HI is exact for |n| < 2^11.
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    // 1.5 * 2^52: adding it rounds to an integer held in the low mantissa bits.
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    const LO: f64 = -708.0;
    const HI: f64 = 709.782_712_893_384;
    const C: [f64; 12] = [
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5_040.0,
        1.0 / 40_320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
        1.0 / 6_227_020_800.0,
    ];
    // clamp (not max/min) lets a NaN through.
    let xc = x.clamp(LO, HI);
    let t = xc * LOG2E + SHIFT;
    let n = t - SHIFT;
    let r = (xc - n * LN2_HI) - n * LN2_LO;
    let mut q = C[11];
    for &c in C[..11].iter().rev() {
        q = q * r + c;
    }
    let p = 1.0 + (r + r * r * q);
    // 2^(n-1) from the integer in t's low bits: (n + 1022) << 52, the high bits shifted out
    // (n - 1 keeps n = 1024 representable; -1021 <= n <= 1024 here). Doubling is exact.
    let half_scale = f64::from_bits(t.to_bits().wrapping_add(1022) << 52);
    let y = (p * half_scale) * 2.0;
    if x < LO {
        0.0
    } else if x > HI {
        f64::INFINITY
    } else {
        y
    }
}

/// Runs `$body` (an expression, typically a call of an `#[inline(always)]` function) compiled
/// for AVX-512 or AVX2 when the processor has them, else for the baseline target.
macro_rules! dispatch {
    ($body:expr) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx512f")]
            unsafe fn wide512<R>(f: impl FnOnce() -> R) -> R {
                f()
            }
            #[target_feature(enable = "avx2")]
            unsafe fn wide256<R>(f: impl FnOnce() -> R) -> R {
                f()
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the feature was detected at run time.
                unsafe { wide512(|| $body) }
            } else if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the feature was detected at run time.
                unsafe { wide256(|| $body) }
            } else {
                $body
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            $body
        }
    }};
}
pub(crate) use dispatch;

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn exp_matches_libm_to_two_ulps() {
        let mut state = 12345u64;
        let mut worst = 0;
        for i in 0..200_000 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            // Dense near 0 (where kernels live), and the whole range.
            let x = if i % 2 == 0 {
                -8.0 * u
            } else {
                -708.0 + 1417.0 * u
            };
            let (a, b) = (exp(x), x.exp());
            worst = worst.max(ulps(a, b));
            assert!(ulps(a, b) <= 2, "exp({x}) = {a}, libm {b}");
        }
        assert!(worst <= 2);
        for x in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            1e-300,
            -1e-300,
            709.0,
            709.78,
            -708.0,
            0.5 * std::f64::consts::LN_2,
        ] {
            assert!(ulps(exp(x), x.exp()) <= 1, "exp({x})");
        }
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-708.5), 0.0);
        assert_eq!(exp(-1e10), 0.0);
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp(709.8), f64::INFINITY);
        assert_eq!(exp(710.0), f64::INFINITY);
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert!(exp(f64::NAN).is_nan());
    }

    #[test]
    fn dispatch_gives_the_scalar_result() {
        #[inline(always)]
        fn body(xs: &[f64], out: &mut [f64]) {
            for (o, &x) in out.iter_mut().zip(xs) {
                *o = exp(-0.5 * x * x);
            }
        }
        let xs: Vec<f64> = (0..1000).map(|i| i as f64 * 0.037 - 20.0).collect();
        let mut wide = vec![0.0; xs.len()];
        dispatch!(body(&xs, &mut wide));
        let scalar: Vec<f64> = xs.iter().map(|&x| exp(-0.5 * x * x)).collect();
        assert_eq!(wide, scalar);
    }
}
