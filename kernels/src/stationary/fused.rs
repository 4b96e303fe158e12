//! The fused vector-Jacobian product of every stationary kernel (the sparse GP's hot path),
//! with its fast paths for row- and column-major arrays.

use super::layout::{coordinate_columns, coordinates, transpose};
use super::{check_dim, Profile, Stationary};
use crate::error::KernelError;
use ndarray::{Array2, ArrayView2};

impl Stationary {
    /// One pair's share of [`Stationary::fused_vjp`]: writes `a - b` into `diff` and adds
    /// `w dK/dtheta` to `g` and `w dK/da` to `row`, from `k = K(a, b)` (no exponential).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn add_pair_vjp<'a, P: Profile>(
        &self,
        a: impl IntoIterator<Item = &'a f64>,
        b: impl IntoIterator<Item = &'a f64>,
        k: f64,
        w: f64,
        diff: &mut [f64],
        g: &mut [f64],
        row: &mut [f64],
    ) {
        let mut s = 0.0;
        for (((e, &ad), &bd), &il) in diff.iter_mut().zip(a).zip(b).zip(&self.inv_l2) {
            *e = ad - bd;
            s += *e * *e * il;
        }
        // The terms of param_vjp and input_vjp, with g(s) = k / v.
        let v = self.variance;
        let c = w * P::vjp_factor(s, k, v);
        g[0] += w * k;
        for (((gd, r), &e), &il) in g[1..]
            .iter_mut()
            .zip(row.iter_mut())
            .zip(diff.iter())
            .zip(&self.inv_l2)
        {
            let t = c * e * il;
            *gd -= t * e;
            *r += t;
        }
    }

    /// [`Stationary::param_vjp`] and [`Stationary::input_vjp`] in one pass, reusing the
    /// values `K(x1, x2)` (no exponential; row-major inputs with column-major `values` and
    /// `dk` take the fastest path).
    pub fn fused_vjp<P: Profile>(
        &self,
        x1: ArrayView2<f64>,
        x2: ArrayView2<f64>,
        values: ArrayView2<f64>,
        dk: ArrayView2<f64>,
    ) -> Result<(Vec<f64>, Array2<f64>), KernelError> {
        self.check_inputs(&x1, &x2)?;
        check_dim("dk rows", x1.nrows(), dk.nrows())?;
        check_dim("dk columns", x2.nrows(), dk.ncols())?;
        check_dim("values rows", x1.nrows(), values.nrows())?;
        check_dim("values columns", x2.nrows(), values.ncols())?;
        let dim = self.input_dim();
        let n1 = x1.nrows();
        let mut g = vec![0.0; 1 + dim];
        let mut gx = Array2::zeros((n1, dim));
        let mut diff = vec![0.0; dim];
        let gxs = gx
            .as_slice_mut()
            .expect("a freshly allocated array is contiguous");
        let column_major = values.t().as_slice().is_some() && dk.t().as_slice().is_some();
        if let (false, Some(x1s), Some(cols), Some(vs), Some(dks)) = (
            column_major,
            x1.as_slice(),
            coordinate_columns(x2),
            values.as_slice(),
            dk.as_slice(),
        ) {
            // Row-major K(x1, x2) and cotangents with x2 stored by coordinate (the sparse
            // GP's blocks): as below, without transposing x2.
            self.fused_rows::<P>(x1s, &cols, x2.nrows(), vs, dks, &mut g, gxs);
            return Ok((g, gx));
        }
        // The paths below read x2 by row.
        let x2 = x2.as_standard_layout();
        if let (Some(x1s), Some(x2s), Some(vs), Some(dks)) = (
            x1.as_slice(),
            x2.as_slice(),
            values.t().as_slice(),
            dk.t().as_slice(),
        ) {
            // Column-major K(x1, x2) and cotangents (the sparse GP's K_mm term), so each
            // point of x2 has a contiguous column. The loops run over x1 (the
            // pseudo-inputs) with per-point partial sums, so they vectorise; the partial
            // sums are added in a fixed order at the end.
            self.fused_cols::<P>(x1s, n1, x2s, vs, dks, &mut g, gxs);
        } else if let (Some(x1s), Some(x2s), Some(vs), Some(dks)) = (
            x1.as_slice(),
            x2.as_slice(),
            values.as_slice(),
            dk.as_slice(),
        ) {
            // Row-major K(x1, x2) and cotangents: the loops run over x2 (long rows even when
            // x1 has few points).
            let n2 = x2.nrows();
            let xt = transpose(x2s, n2, dim);
            self.fused_rows::<P>(x1s, &coordinates(&xt, n2, dim), n2, vs, dks, &mut g, gxs);
        } else {
            for ((a, row), (vrow, dkrow)) in x1
                .rows()
                .into_iter()
                .zip(gxs.chunks_exact_mut(dim))
                .zip(values.rows().into_iter().zip(dk.rows()))
            {
                for ((b, &k), &w) in x2.rows().into_iter().zip(vrow).zip(dkrow) {
                    if w != 0.0 {
                        self.add_pair_vjp::<P>(a, b, k, w, &mut diff, &mut g, row);
                    }
                }
            }
        }
        Ok((g, gx))
    }
}

impl Stationary {
    /// The column-major fast path of [`Stationary::fused_vjp`]: `x1s` is `n1 x D` row-major,
    /// `vs` and `dks` hold one contiguous length-`n1` column per point of `x2s`. Adds the
    /// parameter gradient to `g` and writes the `x1` gradient (row-major) into `gxs`.
    #[allow(clippy::too_many_arguments)]
    fn fused_cols<P: Profile>(
        &self,
        x1s: &[f64],
        n1: usize,
        x2s: &[f64],
        vs: &[f64],
        dks: &[f64],
        g: &mut [f64],
        gxs: &mut [f64],
    ) {
        let dim = self.input_dim();
        if n1 == 0 {
            return;
        }
        let zt = transpose(x1s, n1, dim);
        let mut acc_v = vec![0.0; n1];
        let mut acc_l = vec![0.0; dim * n1];
        let mut gxt = vec![0.0; dim * n1];
        let mut s = vec![0.0; n1];
        let mut c = vec![0.0; n1];
        let v = self.variance;
        let il = &self.inv_l2[..];
        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        fn body<P: Profile>(
            zt: &[f64],
            n1: usize,
            x2s: &[f64],
            vs: &[f64],
            dks: &[f64],
            v: f64,
            il: &[f64],
            acc_v: &mut [f64],
            acc_l: &mut [f64],
            gxt: &mut [f64],
            s: &mut [f64],
            c: &mut [f64],
        ) {
            let dim = il.len();
            for ((b, vcol), dkcol) in x2s
                .chunks_exact(dim)
                .zip(vs.chunks_exact(n1))
                .zip(dks.chunks_exact(n1))
            {
                if P::USES_S {
                    s.fill(0.0);
                    for ((&bd, &ild), zd) in b.iter().zip(il).zip(zt.chunks_exact(n1)) {
                        for (si, &ad) in s.iter_mut().zip(zd) {
                            let e = ad - bd;
                            *si += e * e * ild;
                        }
                    }
                }
                // The terms of param_vjp and input_vjp, with g(s) = k / v; a zero cotangent
                // adds zeros (no branch, so that the loop vectorises).
                for ((((ci, av), &si), &k), &w) in c
                    .iter_mut()
                    .zip(acc_v.iter_mut())
                    .zip(s.iter())
                    .zip(vcol)
                    .zip(dkcol)
                {
                    *ci = w * P::vjp_factor(si, k, v);
                    *av += w * k;
                }
                for ((((&bd, &ild), zd), ld), gd) in b
                    .iter()
                    .zip(il)
                    .zip(zt.chunks_exact(n1))
                    .zip(acc_l.chunks_exact_mut(n1))
                    .zip(gxt.chunks_exact_mut(n1))
                {
                    for (((&ad, &ci), l), gx) in zd
                        .iter()
                        .zip(c.iter())
                        .zip(ld.iter_mut())
                        .zip(gd.iter_mut())
                    {
                        let e = ad - bd;
                        let t = ci * e * ild;
                        *l -= t * e;
                        *gx += t;
                    }
                }
            }
        }
        crate::simd::dispatch!(body::<P>(
            &zt, n1, x2s, vs, dks, v, il, &mut acc_v, &mut acc_l, &mut gxt, &mut s, &mut c
        ));
        g[0] += acc_v.iter().sum::<f64>();
        for (gd, ld) in g[1..].iter_mut().zip(acc_l.chunks_exact(n1)) {
            *gd += ld.iter().sum::<f64>();
        }
        for (i, row) in gxs.chunks_exact_mut(dim).enumerate() {
            for (d, r) in row.iter_mut().enumerate() {
                *r += gxt[d * n1 + i];
            }
        }
    }
}

impl Stationary {
    /// The row-major fast path of [`Stationary::fused_vjp`]: `vs` and `dks` hold one
    /// contiguous row of length `n2` per point of `x1s`, and `xt[d]` coordinate `d` of the
    /// `n2` points of `x2`. Sums over the row use eight fixed lanes (element `j` goes to lane
    /// `j % 8`), added in lane order at the end of the row, so they vectorise and their order
    /// does not depend on the vector unit.
    #[allow(clippy::too_many_arguments)]
    fn fused_rows<P: Profile>(
        &self,
        x1s: &[f64],
        xt: &[&[f64]],
        n2: usize,
        vs: &[f64],
        dks: &[f64],
        g: &mut [f64],
        gxs: &mut [f64],
    ) {
        if n2 == 0 {
            return;
        }
        let mut s = vec![0.0; n2];
        let mut c = vec![0.0; n2];
        let v = self.variance;
        let il = &self.inv_l2[..];
        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        fn body<P: Profile>(
            x1s: &[f64],
            xt: &[&[f64]],
            n2: usize,
            vs: &[f64],
            dks: &[f64],
            v: f64,
            il: &[f64],
            s: &mut [f64],
            c: &mut [f64],
            g: &mut [f64],
            gxs: &mut [f64],
        ) {
            let dim = il.len();
            for (((a, vrow), dkrow), gxrow) in x1s
                .chunks_exact(dim)
                .zip(vs.chunks_exact(n2))
                .zip(dks.chunks_exact(n2))
                .zip(gxs.chunks_exact_mut(dim))
            {
                if P::USES_S {
                    for (si, &b0) in s.iter_mut().zip(&xt[0][..n2]) {
                        let e = a[0] - b0;
                        *si = e * e * il[0];
                    }
                    for ((&ad, &ild), bt) in a[1..].iter().zip(&il[1..]).zip(&xt[1..]) {
                        for (si, &bd) in s.iter_mut().zip(&bt[..n2]) {
                            let e = ad - bd;
                            *si += e * e * ild;
                        }
                    }
                }
                for (((ci, &si), &k), &w) in c.iter_mut().zip(s.iter()).zip(vrow).zip(dkrow) {
                    *ci = w * P::vjp_factor(si, k, v);
                }
                let mut av = [0.0; 8];
                let (kc, kr) = vrow.as_chunks::<8>();
                let (wc, wr) = dkrow.as_chunks::<8>();
                for (k8, w8) in kc.iter().zip(wc) {
                    for l in 0..8 {
                        av[l] += w8[l] * k8[l];
                    }
                }
                for ((acc, &k), &w) in av.iter_mut().zip(kr).zip(wr) {
                    *acc += w * k;
                }
                g[0] += av.iter().sum::<f64>();
                let (cc, cr) = c.as_chunks::<8>();
                for (((&ad, &ild), bt), (gd, gx)) in a
                    .iter()
                    .zip(il)
                    .zip(xt)
                    .zip(g[1..].iter_mut().zip(gxrow.iter_mut()))
                {
                    let mut al = [0.0; 8];
                    let mut ax = [0.0; 8];
                    let (bc, br) = bt[..n2].as_chunks::<8>();
                    for (b8, c8) in bc.iter().zip(cc) {
                        for l in 0..8 {
                            let e = ad - b8[l];
                            let t = c8[l] * e * ild;
                            al[l] -= t * e;
                            ax[l] += t;
                        }
                    }
                    for (((l, x), &bd), &ci) in al.iter_mut().zip(ax.iter_mut()).zip(br).zip(cr) {
                        let e = ad - bd;
                        let t = ci * e * ild;
                        *l -= t * e;
                        *x += t;
                    }
                    *gd += al.iter().sum::<f64>();
                    *gx += ax.iter().sum::<f64>();
                }
            }
        }
        crate::simd::dispatch!(body::<P>(
            x1s, xt, n2, vs, dks, v, il, &mut s, &mut c, g, gxs
        ));
    }
}
