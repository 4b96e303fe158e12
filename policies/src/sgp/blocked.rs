//! The `O(N M^2)` passes of the bound and its gradient, over fixed blocks of data columns.
//!
//! The `N` data points are cut into blocks of [`block_cols`] columns (a block of `K_mn`, `A`
//! and `dF/dK_mn` stays in the L2 cache), each block held row-major (`M x w`, one contiguous
//! row per pseudo-input, so that the elementwise loops run over long rows even for small
//! `M`), and the blocks into at most [`MAX_CHUNKS`] chunks of
//! consecutive blocks. Chunks run in parallel (rayon); each accumulates its blocks in order
//! into its own partial sums, and the partial sums are added in chunk order. The layout depends
//! only on `N` and `M`, never on the number of threads, so the results are bit-identical
//! whatever the thread count.

use crate::error::GpError;
use crate::linalg::Cholesky;
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{matmul as tri_matmul, BlockStructure};
use faer::{Accum, MatMut, MatRef, Par};
use gpstps_kernels::Kernel;
use ndarray::{s, Array2, ArrayView2, ArrayViewMut2, ShapeBuilder};
use rayon::prelude::*;
use std::ops::Range;

/// Most chunks (units of parallel work and of the fixed-order reduction) per pass. Enough to
/// balance a few threads; each chunk holds an `M x M` partial sum in the first pass.
pub(super) const MAX_CHUNKS: usize = 16;

/// Columns per block for `M` pseudo-inputs: about 256 KiB of `K_mn` per block, from 64 to 512
/// columns, a multiple of 8.
pub(super) fn block_cols(m: usize) -> usize {
    ((32_768 / m.max(1)).clamp(64, 512) / 8) * 8
}

/// The fixed split of `N` columns into chunks of whole blocks.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Layout {
    /// Pseudo-inputs `M` (rows of a block).
    pub m: usize,
    /// Columns per block (the last block of a chunk may be shorter).
    pub nb: usize,
    /// Column ranges of the chunks, in order.
    pub chunks: Vec<Range<usize>>,
}

impl Layout {
    /// The layout of `N` columns for `M` pseudo-inputs.
    pub fn new(m: usize, n: usize) -> Self {
        let nb = block_cols(m);
        let blocks = n.div_ceil(nb);
        let count = blocks.min(MAX_CHUNKS);
        let chunks = (0..count)
            .map(|c| {
                let (b0, b1) = (c * blocks / count, (c + 1) * blocks / count);
                (b0 * nb).min(n)..(b1 * nb).min(n)
            })
            .collect();
        Self { m, nb, chunks }
    }
}

/// Buffers of the passes, kept between evaluations so that a fit does not allocate the large
/// arrays again at each L-BFGS step.
#[derive(Debug, Clone, Default)]
pub(super) struct Buffers {
    /// `K_mn`, block after block, each block row-major (`M x w`).
    pub kmn: Vec<f64>,
    /// One `M x nb` block buffer per chunk (`A`, then `dF/dK_mn`).
    pub scratch: Vec<Vec<f64>>,
    /// `K_mn^T beta` of one block, per chunk.
    pub s: Vec<Vec<f64>>,
}

impl Buffers {
    /// Sizes the buffers for `layout` (no allocation when they already fit).
    pub fn ensure(&mut self, layout: &Layout, n: usize) {
        let m = layout.m;
        if self.kmn.len() != m * n {
            self.kmn = vec![0.0; m * n];
        }
        let k = layout.chunks.len();
        if self.scratch.len() != k || self.scratch.first().map(Vec::len) != Some(m * layout.nb) {
            self.scratch = vec![vec![0.0; m * layout.nb]; k];
            self.s = vec![vec![0.0; layout.nb]; k];
        }
    }
}

/// One chunk's view of the buffers.
struct ChunkBufs<'a> {
    cols: Range<usize>,
    kmn: &'a mut [f64],
    scratch: &'a mut [f64],
    s: &'a mut [f64],
}

/// Splits the buffers by chunk (disjoint column ranges of `K_mn`).
fn split<'a>(layout: &Layout, bufs: &'a mut Buffers) -> Vec<ChunkBufs<'a>> {
    let m = layout.m;
    let mut rest = bufs.kmn.as_mut_slice();
    let mut out = Vec::with_capacity(layout.chunks.len());
    for ((cols, scratch), s) in layout
        .chunks
        .iter()
        .zip(bufs.scratch.iter_mut())
        .zip(bufs.s.iter_mut())
    {
        let (head, tail) = rest.split_at_mut(m * cols.len());
        rest = tail;
        out.push(ChunkBufs {
            cols: cols.clone(),
            kmn: head,
            scratch,
            s,
        });
    }
    out
}

/// Runs `f` on every chunk, in parallel when there is more than one, and returns the results
/// in chunk order; on failure, the error of the lowest-numbered failing chunk, whatever the
/// order in which the chunks finished.
fn each_chunk<T: Send>(
    chunks: Vec<ChunkBufs<'_>>,
    f: impl Fn(ChunkBufs<'_>) -> Result<T, GpError> + Sync + Send,
) -> Result<Vec<T>, GpError> {
    if chunks.len() <= 1 {
        chunks.into_iter().map(f).collect()
    } else {
        let results: Vec<_> = chunks.into_par_iter().map(f).collect();
        results.into_iter().collect()
    }
}

fn fa(buf: &[f64], m: usize, w: usize) -> MatRef<'_, f64> {
    MatRef::from_row_major_slice(&buf[..m * w], m, w)
}

fn fa_mut(buf: &mut [f64], m: usize, w: usize) -> MatMut<'_, f64> {
    MatMut::from_row_major_slice_mut(&mut buf[..m * w], m, w)
}

fn nd_mut(buf: &mut [f64], m: usize, w: usize) -> ArrayViewMut2<'_, f64> {
    ArrayViewMut2::from_shape((m, w), &mut buf[..m * w]).expect("length m * w")
}

fn nd(buf: &[f64], m: usize, w: usize) -> ArrayView2<'_, f64> {
    ArrayView2::from_shape((m, w), &buf[..m * w]).expect("length m * w")
}

/// Runs `$body` compiled for AVX-512 or AVX2 when the processor has them (the elementwise
/// block loops; no fused multiply-add, so the results do not depend on it).
macro_rules! wide {
    ($body:expr) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx512f")]
            unsafe fn w512<R>(f: impl FnOnce() -> R) -> R {
                f()
            }
            #[target_feature(enable = "avx2")]
            unsafe fn w256<R>(f: impl FnOnce() -> R) -> R {
                f()
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the feature was detected at run time.
                unsafe { w512(|| $body) }
            } else if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the feature was detected at run time.
                unsafe { w256(|| $body) }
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

/// `a = k diag(sp)` for row-major `M x w` blocks.
#[inline(always)]
fn scale_rows(a: &mut [f64], k: &[f64], sp: &[f64]) {
    let w = sp.len();
    for (arow, krow) in a.chunks_exact_mut(w).zip(k.chunks_exact(w)) {
        for ((ai, &ki), &spj) in arow.iter_mut().zip(krow).zip(sp) {
            *ai = ki * spj;
        }
    }
}

/// `dF/dK_mn` from `G K_mn` in place: `u_ij = p_j u_ij + p_j r_j beta_i` (row-major).
#[inline(always)]
fn cotangent_rows(du: &mut [f64], p: &[f64], r: &[f64], beta: &[f64]) {
    let w = p.len();
    for (row, &b) in du.chunks_exact_mut(w).zip(beta) {
        for ((u, &pj), &rj) in row.iter_mut().zip(p).zip(r) {
            *u = *u * pj + pj * rj * b;
        }
    }
}

/// Result of the first pass: `A A^T` (full, symmetric) and `A (sqrt(p) . r)`.
pub(super) struct Pass1 {
    pub aat: Array2<f64>,
    pub c: Vec<f64>,
}

/// Fills `K_mn` and returns `A A^T` and `A (sqrt(p) . r)` with `A = L^-1 K_mn diag(sqrt(p))`,
/// without storing `A`. `xt` is `X` transposed (`D x N`, row-major).
#[allow(clippy::too_many_arguments)]
pub(super) fn pass1(
    kernel: &dyn Kernel,
    z: ArrayView2<f64>,
    xt: ArrayView2<f64>,
    sp: &[f64],
    spr: &[f64],
    lk: &Cholesky,
    layout: &Layout,
    bufs: &mut Buffers,
) -> Result<Pass1, GpError> {
    let (m, nb) = (layout.m, layout.nb);
    let partials = each_chunk(split(layout, bufs), |cb| {
        let mut aat = Array2::<f64>::zeros((m, m).f());
        let mut c = vec![0.0; m];
        let mut j0 = cb.cols.start;
        while j0 < cb.cols.end {
            let j1 = (j0 + nb).min(cb.cols.end);
            let w = j1 - j0;
            let off = (j0 - cb.cols.start) * m;
            let kb = &mut cb.kmn[off..off + m * w];
            kernel.matrix_into(z, xt.slice(s![.., j0..j1]).t(), nd_mut(kb, m, w))?;
            let a = &mut cb.scratch[..m * w];
            wide!(scale_rows(a, kb, &sp[j0..j1]));
            lk.solve_lower_in_place(nd_mut(a, m, w))?;
            let av = fa(a, m, w);
            tri_matmul(
                aat.view_mut().into_faer(),
                BlockStructure::TriangularLower,
                Accum::Add,
                av,
                BlockStructure::Rectangular,
                av.transpose(),
                BlockStructure::Rectangular,
                1.0,
                Par::Seq,
            );
            matmul(
                MatMut::from_column_major_slice_mut(&mut c, m, 1),
                Accum::Add,
                av,
                MatRef::from_column_major_slice(&spr[j0..j1], w, 1),
                1.0,
                Par::Seq,
            );
            j0 = j1;
        }
        Ok((aat, c))
    })?;
    let mut aat = Array2::<f64>::zeros((m, m));
    let mut c = vec![0.0; m];
    for (pa, pc) in &partials {
        aat += pa;
        for (ci, &v) in c.iter_mut().zip(pc) {
            *ci += v;
        }
    }
    for j in 0..m {
        for i in 0..j {
            aat[[i, j]] = aat[[j, i]];
        }
    }
    Ok(Pass1 { aat, c })
}

/// Result of the second pass.
pub(super) struct Pass2 {
    /// Kernel-parameter gradient through `K_mn`.
    pub gk: Vec<f64>,
    /// Pseudo-input gradient through `K_mn` (`M x D`).
    pub gz: Array2<f64>,
    /// `sum_i p_i (r_i - (K_nm beta)_i)^2`.
    pub sum_p_rs2: f64,
    /// `sum_i p_i (r_i - (K_nm beta)_i)`.
    pub d_mean: f64,
}

/// With `K_mn` from [`pass1`]: `dF/dK_mn = (G K_mn + beta r^T) P` block by block, carried to
/// the kernel parameters and `Z` by the kernel's fused VJP, and the residual sums. `xt` is `X`
/// transposed (`D x N`, row-major).
#[allow(clippy::too_many_arguments)]
pub(super) fn pass2(
    kernel: &dyn Kernel,
    z: ArrayView2<f64>,
    xt: ArrayView2<f64>,
    g: ArrayView2<f64>,
    beta: &[f64],
    p: &[f64],
    r: &[f64],
    layout: &Layout,
    bufs: &mut Buffers,
) -> Result<Pass2, GpError> {
    let (m, nb) = (layout.m, layout.nb);
    let d = z.ncols();
    let np = kernel.n_params();
    let gf = g.into_faer();
    let bf = MatRef::from_column_major_slice(beta, m, 1);
    let partials = each_chunk(split(layout, bufs), |cb| {
        let mut gk = vec![0.0; np];
        let mut gz = Array2::<f64>::zeros((m, d));
        let (mut sum_p_rs2, mut d_mean) = (0.0, 0.0);
        let mut j0 = cb.cols.start;
        while j0 < cb.cols.end {
            let j1 = (j0 + nb).min(cb.cols.end);
            let w = j1 - j0;
            let off = (j0 - cb.cols.start) * m;
            let kb = &cb.kmn[off..off + m * w];
            let kf = fa(kb, m, w);
            let du = &mut cb.scratch[..m * w];
            matmul(fa_mut(du, m, w), Accum::Replace, gf, kf, 1.0, Par::Seq);
            let sb = &mut cb.s[..w];
            matmul(
                MatMut::from_column_major_slice_mut(sb, w, 1),
                Accum::Replace,
                kf.transpose(),
                bf,
                1.0,
                Par::Seq,
            );
            let (pb, rb) = (&p[j0..j1], &r[j0..j1]);
            for ((&sj, &pj), &rj) in sb.iter().zip(pb).zip(rb) {
                let e = rj - sj;
                sum_p_rs2 += pj * e * e;
                d_mean += pj * e;
            }
            wide!(cotangent_rows(du, pb, rb, beta));
            let (bk, bz) =
                kernel.fused_vjp(z, xt.slice(s![.., j0..j1]).t(), nd(kb, m, w), nd(du, m, w))?;
            for (a, b) in gk.iter_mut().zip(&bk) {
                *a += b;
            }
            gz += &bz;
            j0 = j1;
        }
        Ok((gk, gz, sum_p_rs2, d_mean))
    })?;
    let mut out = Pass2 {
        gk: vec![0.0; np],
        gz: Array2::zeros((m, d)),
        sum_p_rs2: 0.0,
        d_mean: 0.0,
    };
    for (gk, gz, s2, dm) in &partials {
        for (a, b) in out.gk.iter_mut().zip(gk) {
            *a += b;
        }
        out.gz += gz;
        out.sum_p_rs2 += s2;
        out.d_mean += dm;
    }
    Ok(out)
}

use faer_ext::IntoFaer;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_covers_the_columns_in_whole_blocks() {
        for m in [1, 5, 20, 64, 200, 500, 5000] {
            let nb = block_cols(m);
            assert!(
                (64..=512).contains(&nb) && nb.is_multiple_of(8),
                "m {m}: {nb}"
            );
            for n in [0, 1, 63, 64, 65, 1000, 10_000, 100_003, 1_000_000] {
                let l = Layout::new(m, n);
                assert!(l.chunks.len() <= MAX_CHUNKS);
                assert_eq!(l.chunks.len(), n.div_ceil(nb).min(MAX_CHUNKS));
                let mut next = 0;
                for c in &l.chunks {
                    assert_eq!(c.start, next);
                    assert!(c.end > c.start);
                    assert!(c.start.is_multiple_of(nb));
                    next = c.end;
                }
                assert_eq!(next, n);
            }
        }
    }
}
