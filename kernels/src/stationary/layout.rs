//! Points stored by coordinate, which the vectorised loops read.

use ndarray::ArrayView2;

/// The rows of a `dim x n` row-major buffer, one slice per coordinate.
pub(super) fn coordinates(t: &[f64], n: usize, dim: usize) -> Vec<&[f64]> {
    (0..dim).map(|d| &t[d * n..(d + 1) * n]).collect()
}

/// The columns of `x` (`n x dim`) as contiguous slices, one per coordinate, when `x` is
/// stored by column (e.g. a column block of a `dim x N` row-major array, transposed), so
/// that the kernels read it without transposing; `None` otherwise.
pub(super) fn coordinate_columns(x: ArrayView2<'_, f64>) -> Option<Vec<&[f64]>> {
    (0..x.ncols())
        .map(|d| x.index_axis_move(ndarray::Axis(1), d).to_slice())
        .collect()
}

/// `n x dim` row-major points as `dim x n` (one contiguous row per coordinate).
pub(super) fn transpose(x: &[f64], n: usize, dim: usize) -> Vec<f64> {
    let mut t = vec![0.0; n * dim];
    for (i, p) in x.chunks_exact(dim).enumerate() {
        for (d, &v) in p.iter().enumerate() {
            t[d * n + i] = v;
        }
    }
    t
}
