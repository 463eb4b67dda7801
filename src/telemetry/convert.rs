//! The numeric conversions the telemetry shares: the run's `f64`s to the `f32`s rerun
//! takes, and counts to `f64`.

/// `[f64; N]` → `[f32; N]` (rerun's positions, vectors and quaternions).
#[allow(clippy::cast_possible_truncation)]
pub(super) fn f32s<const N: usize>(v: [f64; N]) -> [f32; N] {
    v.map(|x| x as f32)
}

/// A count as a number (mesh and path spacing).
#[allow(clippy::cast_precision_loss)]
pub(super) fn to_f64(n: usize) -> f64 {
    n as f64
}
