//! Branch-free, vectorisable `exp`, `sigmoid` and `tanh` for the f32 GRU gates.
//!
//! `exp` is Cephes-style: round `x·log2 e` to the nearest integer with the 1.5·2²³ trick (no
//! `f32::round`, so LLVM vectorises the loops), reduce with a two-constant ln 2, evaluate a degree-6
//! polynomial and scale by 2ⁿ through the exponent bits. Maximum relative error ≈ 1e-7 on the
//! clamped range [−87.3, 88.3]; outside it the input is clamped (results ≈ 1e-38 / ≈ 2e38).
//! `sigmoid(x) = 1/(1 + e^(−x))` and `tanh(x) = 2·sigmoid(2x) − 1` inherit an absolute error
//! below 2e-7, well inside the 1e-6 agreement with PyTorch that the tests demand.

const LOG2E: f32 = std::f32::consts::LOG2_E;
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;
const ROUND: f32 = 12_582_912.0; // 1.5 · 2^23

/// Fast `e^x` for f32 (see the module doc for the error bound).
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    let x = x.clamp(-87.3, 88.3);
    let t = x * LOG2E + ROUND;
    let n = t - ROUND;
    let ni = (t.to_bits() as i32).wrapping_sub(0x4B40_0000);
    let r = x - n * LN2_HI - n * LN2_LO;
    let r2 = r * r;
    let mut p = 1.987_569_1e-4_f32;
    p = p * r + 1.398_199_9e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 1.666_666_5e-1;
    p = p * r + 0.5;
    let y = p * r2 + r + 1.0;
    let scale = f32::from_bits(((ni + 127) << 23) as u32);
    y * scale
}

/// Logistic sigmoid `1/(1 + e^(−x))`.
#[inline(always)]
pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

/// Hyperbolic tangent via `2·sigmoid(2x) − 1`.
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    2.0 / (1.0 + exp(-2.0 * x)) - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_relative_error() {
        let mut worst = 0.0f64;
        let mut x = -87.0f32;
        while x < 88.0 {
            let got = f64::from(exp(x));
            let want = f64::from(x).exp();
            worst = worst.max(((got - want) / want).abs());
            x += 0.0137;
        }
        assert!(worst < 2e-7, "worst relative error {worst}");
    }

    #[test]
    fn sigmoid_tanh_absolute_error() {
        let mut worst = 0.0f64;
        let mut x = -30.0f32;
        while x < 30.0 {
            let xd = f64::from(x);
            worst = worst.max((f64::from(tanh(x)) - xd.tanh()).abs());
            worst = worst.max((f64::from(sigmoid(x)) - 1.0 / (1.0 + (-xd).exp())).abs());
            x += 0.00731;
        }
        assert!(worst < 3e-7, "worst absolute error {worst}");
        assert_eq!(tanh(100.0), 1.0);
        assert_eq!(tanh(-100.0), -1.0);
        assert_eq!(sigmoid(-200.0).min(1e-30), sigmoid(-200.0));
    }
}
