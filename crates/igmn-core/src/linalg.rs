//! Small dense kernels on row-major `n × n` slices.
//!
//! These are the per-sample hot loops of the fast engine. They are plain scalar loops (which the
//! compiler vectorises) rather than faer calls because at the robot dimensions (D = 2…11) a call
//! into a general matrix library costs more than the arithmetic; `docs/bench/core.md` shows both.
//! They also use no fused multiply-add and no runtime CPU dispatch, so results are bit-identical
//! across machines, which faer does not promise for its SIMD paths.

/// Runs `$body` with the const `$N` bound to the dimension `$n` when it is 1…12 (the kernels'
/// fixed-size versions, whose sums stay in registers), `$fallback` otherwise.
macro_rules! small_dim {
    ($n:expr, $N:ident => $body:expr, _ => $fallback:expr) => {
        small_dim!(@arms $n, $N, $body, $fallback, 1 2 3 4 5 6 7 8 9 10 11 12)
    };
    (@arms $n:expr, $N:ident, $body:expr, $fallback:expr, $($k:literal)*) => {
        match $n {
            $($k => {
                const $N: usize = $k;
                $body
            })*
            _ => $fallback,
        }
    };
}

/// `out = m · x` for a symmetric `n × n` matrix `m` (row-major), as a sum of scaled rows
/// (row j = column j by symmetry): no horizontal reductions, so it vectorises along the rows
/// even at small n. Fixed order: out_i = Σ_j m_ji x_j, j ascending.
#[inline]
pub(crate) fn sym_matvec(m: &[f64], x: &[f64], out: &mut [f64]) {
    let n = x.len();
    debug_assert_eq!(m.len(), n * n);
    if n == 0 {
        return;
    }
    small_dim!(n, N => out[..N].copy_from_slice(&matvec_n::<N>(m, &array(x))), _ => {
        let out = &mut out[..n];
        out.iter_mut().for_each(|o| *o = 0.0);
        for (row, &xj) in m.chunks_exact(n).zip(x) {
            for (o, &a) in out.iter_mut().zip(row) {
                *o += a * xj;
            }
        }
    });
}

/// `out = Σ_k coef_k · m_{rows_k, ·}` for a row-major matrix `m` with rows of `n` values: a
/// combination of rows (for a symmetric `m`, the product of its columns `rows` with `coef`),
/// vectorised along the row, with the sums in registers for n ≤ 12.
#[inline]
pub(crate) fn row_combination(m: &[f64], n: usize, rows: &[usize], coef: &[f64], out: &mut [f64]) {
    small_dim!(n, N => {
        let mut acc = [0.0f64; N];
        for (&r, &c) in rows.iter().zip(coef) {
            for (o, &a) in acc.iter_mut().zip(&m[r * N..(r + 1) * N]) {
                *o += a * c;
            }
        }
        out[..N].copy_from_slice(&acc);
    }, _ => {
        let out = &mut out[..n];
        out.iter_mut().for_each(|o| *o = 0.0);
        for (&r, &c) in rows.iter().zip(coef) {
            for (o, &a) in out.iter_mut().zip(&m[r * n..(r + 1) * n]) {
                *o += a * c;
            }
        }
    })
}

/// [`sym_matvec`] at a dimension known at compile time: the sums stay in registers (the general
/// loop stores and reloads `out` between rows, a chain of store-to-load latencies that dominates
/// at D = 2…12). The same operations in the same order, so the same bits.
#[inline(always)]
fn matvec_n<const N: usize>(m: &[f64], x: &[f64; N]) -> [f64; N] {
    let mut acc = [0.0f64; N];
    for (row, &xj) in m[..N * N].chunks_exact(N).zip(x) {
        for (o, &a) in acc.iter_mut().zip(row) {
            *o += a * xj;
        }
    }
    acc
}

/// [`rank_one_scaled_matvec`] at a compile-time dimension (sums in registers, same bits).
#[inline(always)]
fn rank_one_matvec_n<const N: usize>(
    m: &mut [f64],
    (sigma, scale, v): (f64, f64, &[f64]),
    x: &[f64; N],
) -> [f64; N] {
    let v = &v[..N];
    let mut acc = [0.0f64; N];
    for ((row, &vi), &xi) in m[..N * N].chunks_exact_mut(N).zip(v).zip(x) {
        let svi = sigma * vi;
        for ((a, &vj), o) in row.iter_mut().zip(v).zip(acc.iter_mut()) {
            *a = (*a - svi * vj) * scale;
            *o += *a * xi;
        }
    }
    acc
}

/// The first N values of `x` as an array.
#[inline(always)]
fn array<const N: usize>(x: &[f64]) -> [f64; N] {
    let x = &x[..N];
    std::array::from_fn(|i| x[i])
}

/// Fused scoring at small dimension: `e = z − μ`, `u = Λ·e` ([`sym_matvec`]) and returns
/// `eᵀu` ([`dot`]), with e and u written out — the same operations in the same order as the
/// separate loops, so the same bits, with e and u kept in registers between them. `None` when
/// the dimension is above 12 (the caller runs the loops).
#[inline]
pub(crate) fn score_small(
    z: &[f64],
    mean: &[f64],
    m: &[f64],
    e: &mut [f64],
    u: &mut [f64],
) -> Option<f64> {
    small_dim!(z.len(), N => {
        let ev = diff_n::<N>(z, mean);
        Some(write_and_dot(&ev, &matvec_n::<N>(m, &ev), e, u))
    }, _ => None)
}

/// [`score_small`] after the deferred step `Λ ← (Λ − σ·v vᵀ)·scale`, taken in the same pass
/// ([`rank_one_scaled_matvec`]'s arithmetic).
#[inline]
pub(crate) fn score_small_pending(
    z: &[f64],
    mean: &[f64],
    m: &mut [f64],
    pending: (f64, f64, &[f64]),
    e: &mut [f64],
    u: &mut [f64],
) -> Option<f64> {
    small_dim!(z.len(), N => {
        let ev = diff_n::<N>(z, mean);
        Some(write_and_dot(&ev, &rank_one_matvec_n::<N>(m, pending, &ev), e, u))
    }, _ => None)
}

/// Writes e and u out and returns eᵀu in [`dot`]'s order.
#[inline(always)]
fn write_and_dot<const N: usize>(
    ev: &[f64; N],
    uv: &[f64; N],
    e: &mut [f64],
    u: &mut [f64],
) -> f64 {
    e[..N].copy_from_slice(ev);
    u[..N].copy_from_slice(uv);
    dot_n(ev, uv)
}

/// `z − μ` as an array.
#[inline(always)]
fn diff_n<const N: usize>(z: &[f64], mean: &[f64]) -> [f64; N] {
    // One length check each, not one per element.
    let (z, mean) = (&z[..N], &mean[..N]);
    std::array::from_fn(|i| z[i] - mean[i])
}

/// [`dot`] at a compile-time length, in `dot`'s order: eight lanes over the full chunks of 8,
/// a tail, then the fixed tree (same bits).
#[inline(always)]
fn dot_n<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    let mut s = [0.0f64; 8];
    for c in 0..N / 8 {
        for l in 0..8 {
            s[l] += a[c * 8 + l] * b[c * 8 + l];
        }
    }
    let mut tail = 0.0;
    for i in N / 8 * 8..N {
        tail += a[i] * b[i];
    }
    ((s[0] + s[4]) + (s[1] + s[5])) + ((s[2] + s[6]) + (s[3] + s[7])) + tail
}

/// `acc = Σ_j w_j · v_j` over the pairs in order (`acc` zeroed first; v_j at least `acc.len()`
/// long): the posterior-weighted mean of the components' means. Fixed order, j ascending, with
/// the sums kept in registers at D ≤ 12 (same bits as the general loop).
#[inline]
pub(crate) fn weighted_sum<'a>(pairs: impl Iterator<Item = (&'a [f64], f64)>, acc: &mut [f64]) {
    small_dim!(acc.len(), N => {
        let mut sum = [0.0f64; N];
        for (v, w) in pairs {
            for (a, &x) in sum.iter_mut().zip(&v[..N]) {
                *a += w * x;
            }
        }
        acc.copy_from_slice(&sum);
    }, _ => {
        acc.iter_mut().for_each(|a| *a = 0.0);
        for (v, w) in pairs {
            for (a, &x) in acc.iter_mut().zip(v) {
                *a += w * x;
            }
        }
    });
}

/// Dot product with eight independent accumulators (two AVX2 registers in flight, so the loop is
/// not bound by the latency of one add chain). The summation order is fixed, so the result does
/// not depend on the machine.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0f64; 8];
    let mut ca = a.chunks_exact(8);
    let mut cb = b.chunks_exact(8);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for l in 0..8 {
            s[l] += x[l] * y[l];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        tail += x * y;
    }
    ((s[0] + s[4]) + (s[1] + s[5])) + ((s[2] + s[6]) + (s[3] + s[7])) + tail
}

/// `m ← (m − σ · v vᵀ) · scale` with σ = ±1. Exactly symmetric: element (i, j) is
/// `(m_ij − (σv_i)·v_j)·scale`, and σv_i is an exact sign flip, so (σv_i)·v_j and (σv_j)·v_i are
/// the same double. (A general `s·u uᵀ` is not: (s·u_i)·u_j ≠ (s·u_j)·u_i in floating point, which
/// let precisions drift out of symmetry; callers pass v = √|s|·u.)
#[inline]
pub(crate) fn rank_one_scaled(m: &mut [f64], v: &[f64], sigma: f64, scale: f64) {
    let n = v.len();
    debug_assert_eq!(m.len(), n * n);
    debug_assert!(sigma == 1.0 || sigma == -1.0);
    for (i, row) in m.chunks_exact_mut(n).enumerate() {
        let svi = sigma * v[i];
        for (x, &vj) in row.iter_mut().zip(v) {
            *x = (*x - svi * vj) * scale;
        }
    }
}

/// Fused: `m ← (m − σ · v vᵀ) · scale`, then `out = m · x`, in one pass over `m` (the same
/// arithmetic, element for element, as [`rank_one_scaled`] followed by [`sym_matvec`]).
#[inline]
pub(crate) fn rank_one_scaled_matvec(
    m: &mut [f64],
    v: &[f64],
    sigma: f64,
    scale: f64,
    x: &[f64],
    out: &mut [f64],
) {
    let n = v.len();
    debug_assert_eq!(m.len(), n * n);
    small_dim!(n, N => {
        out[..N].copy_from_slice(&rank_one_matvec_n::<N>(m, (sigma, scale, v), &array(x)))
    }, _ => {
        let out = &mut out[..n];
        out.iter_mut().for_each(|o| *o = 0.0);
        for ((row, &vi), &xi) in m.chunks_exact_mut(n).zip(v).zip(x) {
            let svi = sigma * vi;
            for ((a, &vj), o) in row.iter_mut().zip(v).zip(out.iter_mut()) {
                *a = (*a - svi * vj) * scale;
                *o += *a * xi;
            }
        }
    });
}

/// In-place lower Cholesky factorisation of a symmetric positive-definite matrix (row-major).
/// Returns `false` (and leaves garbage) when the matrix is not numerically positive definite.
/// The upper triangle is zeroed so the slice holds exactly `L`.
pub(crate) fn cholesky_in_place(m: &mut [f64], n: usize) -> bool {
    debug_assert_eq!(m.len(), n * n);
    for j in 0..n {
        let mut d = m[j * n + j];
        for k in 0..j {
            d -= m[j * n + k] * m[j * n + k];
        }
        if d.is_nan() || d <= 0.0 || d.is_infinite() {
            return false;
        }
        let d = d.sqrt();
        m[j * n + j] = d;
        for i in j + 1..n {
            let mut s = m[i * n + j];
            for k in 0..j {
                s -= m[i * n + k] * m[j * n + k];
            }
            m[i * n + j] = s / d;
        }
        for k in j + 1..n {
            m[j * n + k] = 0.0;
        }
    }
    true
}

/// bᵀM⁻¹b for a small symmetric positive-definite `m` (n × n, row-major, n ≤ 4), by LDLᵀ
/// without square roots. `None` when a pivot is not positive (not numerically definite).
pub(crate) fn inv_quad(m: &[f64], b: &[f64], n: usize) -> Option<f64> {
    debug_assert!(n <= 4 && m.len() >= n * n && b.len() >= n);
    let pos = |d: f64| d > 0.0 && d.is_finite();
    if n == 3 {
        // Unrolled (two actions and the target: the usual case).
        let (a00, a10, a11, a20, a21, a22) = (m[0], m[3], m[4], m[6], m[7], m[8]);
        if !pos(a00) {
            return None;
        }
        let i0 = 1.0 / a00;
        let (l10, l20) = (a10 * i0, a20 * i0);
        let p1 = a11 - l10 * a10;
        if !pos(p1) {
            return None;
        }
        let i1 = 1.0 / p1;
        let l21 = (a21 - l20 * a10) * i1;
        let p2 = a22 - l20 * a20 - l21 * l21 * p1;
        if !pos(p2) {
            return None;
        }
        let z0 = b[0];
        let z1 = b[1] - l10 * z0;
        let z2 = b[2] - l20 * z0 - l21 * z1;
        return Some(z0 * z0 * i0 + z1 * z1 * i1 + z2 * z2 / p2);
    }
    // l[i][k] (k < i) and the pivots; z = L⁻¹b as it goes.
    let mut l = [[0.0f64; 4]; 4];
    let mut piv = [0.0f64; 4];
    let mut z = [0.0f64; 4];
    let mut q = 0.0;
    for i in 0..n {
        for k in 0..i {
            let mut s = m[i * n + k];
            for t in 0..k {
                s -= l[i][t] * l[k][t] * piv[t];
            }
            l[i][k] = s / piv[k];
        }
        let mut d = m[i * n + i];
        let mut zi = b[i];
        for k in 0..i {
            d -= l[i][k] * l[i][k] * piv[k];
            zi -= l[i][k] * z[k];
        }
        if !pos(d) {
            return None;
        }
        piv[i] = d;
        z[i] = zi;
        q += zi * zi / d;
    }
    Some(q)
}

/// `log|A|` from its Cholesky factor `L` (A = L Lᵀ).
#[inline]
pub(crate) fn chol_logdet(l: &[f64], n: usize) -> f64 {
    let mut s = 0.0;
    for i in 0..n {
        s += l[i * n + i].ln();
    }
    2.0 * s
}

/// Solves `L Lᵀ x = b` in place.
pub(crate) fn chol_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

/// `out = (L Lᵀ)⁻¹`, symmetric, from the Cholesky factor.
pub(crate) fn chol_inverse(l: &[f64], n: usize, out: &mut [f64]) {
    let mut col = vec![0.0; n * n];
    chol_inverse_with(l, n, out, &mut col);
}

/// [`chol_inverse`] with a caller-supplied buffer of `n²` values: W = L⁻¹ (a triangular
/// inverse, n³/6 multiply-adds), then A⁻¹ = WᵀW on the lower triangle only (n³/6), mirrored:
/// a third of the work of solving for each of the n columns, and exactly symmetric.
pub(crate) fn chol_inverse_with(l: &[f64], n: usize, out: &mut [f64], w: &mut [f64]) {
    let w = &mut w[..n * n];
    w.iter_mut().for_each(|v| *v = 0.0);
    // Column j of W solves L·w = e_j; w is zero above j.
    for j in 0..n {
        w[j * n + j] = 1.0 / l[j * n + j];
        for i in j + 1..n {
            let mut s = 0.0;
            for k in j..i {
                s -= l[i * n + k] * w[k * n + j];
            }
            w[i * n + j] = s / l[i * n + i];
        }
    }
    // (WᵀW)_ij = Σ_{k ≥ max(i,j)} W_ki W_kj.
    for i in 0..n {
        for j in 0..=i {
            let mut s = 0.0;
            for k in i..n {
                s += w[k * n + i] * w[k * n + j];
            }
            out[i * n + j] = s;
            out[j * n + i] = s;
        }
    }
}

/// Inverse and determinant of a general square matrix by LU with partial pivoting, or `None`
/// for a singular (or non-finite) one. For the small maps of [`crate::Igmn::transform_region`].
pub(crate) fn lu_inverse(m: &[f64], n: usize) -> Option<(Vec<f64>, f64)> {
    let mut a = m.to_vec();
    let mut inv = vec![0.0; n * n];
    for i in 0..n {
        inv[i * n + i] = 1.0;
    }
    let scale = m.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    let mut det = 1.0;
    for c in 0..n {
        let p = (c..n).max_by(|&x, &y| a[x * n + c].abs().total_cmp(&a[y * n + c].abs()))?;
        if a[p * n + c].abs() <= 1e-14 * scale {
            return None;
        }
        if p != c {
            for k in 0..n {
                a.swap(p * n + k, c * n + k);
                inv.swap(p * n + k, c * n + k);
            }
            det = -det;
        }
        let piv = a[c * n + c];
        det *= piv;
        for k in 0..n {
            a[c * n + k] /= piv;
            inv[c * n + k] /= piv;
        }
        for r in 0..n {
            if r != c {
                let f = a[r * n + c];
                if f != 0.0 {
                    for k in 0..n {
                        a[r * n + k] -= f * a[c * n + k];
                        inv[r * n + k] -= f * inv[c * n + k];
                    }
                }
            }
        }
    }
    det.is_finite().then_some((inv, det))
}

/// Copies the sub-matrix `m[rows, cols]` of an `n × n` row-major matrix into `out`.
#[inline]
pub(crate) fn gather(m: &[f64], n: usize, rows: &[usize], cols: &[usize], out: &mut [f64]) {
    let nc = cols.len();
    for (r, &i) in rows.iter().enumerate() {
        for (c, &j) in cols.iter().enumerate() {
            out[r * nc + c] = m[i * n + j];
        }
    }
}

/// Inverse of a symmetric positive-definite matrix, or `None`.
pub(crate) fn spd_inverse(m: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut l = m.to_vec();
    if !cholesky_in_place(&mut l, n) {
        return None;
    }
    let mut out = vec![0.0; n * n];
    chol_inverse(&l, n, &mut out);
    Some(out)
}

/// `true` when `m` is exactly symmetric (bit for bit: every matrix this crate keeps is, by
/// construction), finite, and admits a Cholesky factorisation.
pub(crate) fn is_spd(m: &[f64], n: usize) -> bool {
    if m.len() != n * n || m.iter().any(|v| !v.is_finite()) {
        return false;
    }
    for i in 0..n {
        for j in i + 1..n {
            if m[i * n + j].to_bits() != m[j * n + i].to_bits() {
                return false;
            }
        }
    }
    let mut l = m.to_vec();
    cholesky_in_place(&mut l, n)
}

/// faer versions of the two fast-engine kernels, kept for the benchmark's comparison.
pub(crate) mod faer_kernels {
    use faer::{Accum, MatMut, MatRef, Par};

    /// `out = m · x` through faer's matrix–vector product.
    pub(crate) fn sym_matvec(m: &[f64], x: &[f64], out: &mut [f64]) {
        let n = x.len();
        let a = MatRef::from_column_major_slice(m, n, n);
        let xv = MatRef::from_column_major_slice(x, n, 1);
        let o = MatMut::from_column_major_slice_mut(out, n, 1);
        faer::linalg::matmul::matmul(o, Accum::Replace, a, xv, 1.0, Par::Seq);
    }

    /// `m ← (m − σ · v vᵀ) · scale` through faer's rank-one (outer-product) accumulation, then
    /// the lower triangle copied onto the upper one (faer's SIMD order does not promise symmetry).
    pub(crate) fn rank_one_scaled(m: &mut [f64], v: &[f64], sigma: f64, scale: f64) {
        let n = v.len();
        let uv = MatRef::from_column_major_slice(v, n, 1);
        let ut = MatRef::from_row_major_slice(v, 1, n);
        let mut a = MatMut::from_column_major_slice_mut(m, n, n);
        faer::linalg::matmul::matmul(a.as_mut(), Accum::Add, uv, ut, -sigma, Par::Seq);
        for j in 0..n {
            for i in 0..n {
                a[(i, j)] *= scale;
            }
        }
        for j in 0..n {
            for i in j + 1..n {
                a[(j, i)] = a[(i, j)];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inv_quad_is_b_m_inverse_b_and_refuses_an_indefinite_matrix() {
        for n in 1..=4 {
            let m = spd(n);
            let b: Vec<f64> = (0..n).map(|i| 0.5 - i as f64).collect();
            let inv = spd_inverse(&m, n).unwrap();
            let want: f64 = (0..n)
                .map(|i| (0..n).map(|j| b[i] * inv[i * n + j] * b[j]).sum::<f64>())
                .sum();
            let got = inv_quad(&m, &b, n).unwrap();
            assert!(
                (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                "n {n}: {got} vs {want}"
            );
            // A negative diagonal entry makes it indefinite.
            let mut bad = m.clone();
            bad[(n - 1) * n + n - 1] = -1.0;
            assert_eq!(inv_quad(&bad, &b, n), None, "n {n}");
        }
    }

    fn spd(n: usize) -> Vec<f64> {
        // A = B Bᵀ + n I with a fixed B.
        let b: Vec<f64> = (0..n * n)
            .map(|k| ((k * 7 + 3) % 11) as f64 / 5.0 - 1.0)
            .collect();
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let mut s = 0.0;
                for k in 0..n {
                    s += b[i * n + k] * b[j * n + k];
                }
                a[i * n + j] = s + if i == j { n as f64 } else { 0.0 };
            }
        }
        a
    }

    #[test]
    fn cholesky_reconstructs_and_inverts() {
        for n in 1..8 {
            let a = spd(n);
            let mut l = a.clone();
            assert!(cholesky_in_place(&mut l, n));
            for i in 0..n {
                for j in 0..n {
                    let s: f64 = (0..n).map(|k| l[i * n + k] * l[j * n + k]).sum();
                    assert!((s - a[i * n + j]).abs() < 1e-10);
                }
            }
            let inv = spd_inverse(&a, n).unwrap();
            for i in 0..n {
                for j in 0..n {
                    let s: f64 = (0..n).map(|k| a[i * n + k] * inv[k * n + j]).sum();
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((s - want).abs() < 1e-10, "n={n} ({i},{j}) {s}");
                }
            }
        }
    }

    #[test]
    fn cholesky_rejects_indefinite() {
        let mut m = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_in_place(&mut m, 2));
        assert!(!is_spd(&[1.0, 0.0, 0.0, -1.0], 2));
        assert!(!is_spd(&[1.0, 0.5, 0.4, 1.0], 2), "asymmetric");
    }

    #[test]
    fn scalar_and_faer_kernels_agree() {
        let n = 9;
        let a = spd(n);
        let x: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let (mut y1, mut y2) = (vec![0.0; n], vec![0.0; n]);
        sym_matvec(&a, &x, &mut y1);
        faer_kernels::sym_matvec(&a, &x, &mut y2);
        for (p, q) in y1.iter().zip(&y2) {
            assert!((p - q).abs() < 1e-12);
        }
        let (mut m1, mut m2) = (a.clone(), a.clone());
        rank_one_scaled(&mut m1, &x, -1.0, 1.7);
        faer_kernels::rank_one_scaled(&mut m2, &x, -1.0, 1.7);
        for (p, q) in m1.iter().zip(&m2) {
            assert!((p - q).abs() < 1e-12);
        }
    }

    #[test]
    fn fused_update_and_matvec_is_bit_identical_to_the_two_passes() {
        for n in [1, 3, 8, 13] {
            let a = spd(n);
            let u: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).cos()).collect();
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 1.3).sin()).collect();
            let (mut m1, mut m2) = (a.clone(), a.clone());
            let (mut y1, mut y2) = (vec![0.0; n], vec![0.0; n]);
            rank_one_scaled(&mut m1, &u, 1.0, 1.3);
            sym_matvec(&m1, &x, &mut y1);
            rank_one_scaled_matvec(&mut m2, &u, 1.0, 1.3, &x, &mut y2);
            assert_eq!(m1, m2);
            assert_eq!(y1, y2);
        }
    }

    #[test]
    fn rank_one_steps_keep_exact_symmetry() {
        for n in [2, 5, 24] {
            let mut m = spd(n);
            for t in 0..50 {
                let v: Vec<f64> = (0..n)
                    .map(|i| ((i * 31 + t * 7) as f64).sin() * 0.1)
                    .collect();
                let sigma = if t % 3 == 0 { -1.0 } else { 1.0 };
                rank_one_scaled(&mut m, &v, sigma, 1.0 + 1e-3 * t as f64);
                let mut f = m.clone();
                faer_kernels::rank_one_scaled(&mut f, &v, sigma, 1.01);
                for i in 0..n {
                    for j in 0..n {
                        assert_eq!(m[i * n + j].to_bits(), m[j * n + i].to_bits());
                        assert_eq!(f[i * n + j].to_bits(), f[j * n + i].to_bits());
                    }
                }
            }
        }
    }

    #[test]
    fn lu_inverse_inverts_and_gives_the_determinant() {
        let m = [0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0];
        let (inv, det) = lu_inverse(&m, 3).unwrap();
        // det = 0·(1·1 − 0) − 2·(1·1 − 0·3) + 1·(0 − 3) = −5.
        assert!((det + 5.0).abs() < 1e-12);
        for i in 0..3 {
            for j in 0..3 {
                let s: f64 = (0..3).map(|k| m[i * 3 + k] * inv[k * 3 + j]).sum();
                assert!((s - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        assert!(lu_inverse(&[1.0, 2.0, 2.0, 4.0], 2).is_none());
    }

    #[test]
    fn solve_matches_inverse() {
        let n = 5;
        let a = spd(n);
        let mut l = a.clone();
        assert!(cholesky_in_place(&mut l, n));
        let mut b: Vec<f64> = (0..n).map(|i| i as f64 - 2.0).collect();
        let orig = b.clone();
        chol_solve(&l, n, &mut b);
        let mut back = vec![0.0; n];
        sym_matvec(&a, &b, &mut back);
        for (p, q) in back.iter().zip(&orig) {
            assert!((p - q).abs() < 1e-12);
        }
        let det_direct = chol_logdet(&l, n);
        assert!(det_direct.is_finite());
    }
}

/// √(a² + b²) without overflow or underflow in the squares, from IEEE operations only (libm's
/// `hypot` may round differently between C libraries; this keeps [`sym_eigen`] bit-identical
/// across machines).
fn hypot_det(a: f64, b: f64) -> f64 {
    let (a, b) = (a.abs(), b.abs());
    let (big, small) = if a >= b { (a, b) } else { (b, a) };
    if big == 0.0 || !big.is_finite() {
        return big + small;
    }
    let t = small / big;
    big * (1.0 + t * t).sqrt()
}

/// Eigen-decomposition of a symmetric `n × n` matrix (its lower triangle is read): Householder
/// reduction to tridiagonal form and the implicit QL iteration (the EISPACK `tred2` / `tql2`
/// pair), plain scalar loops in a fixed order, so bit-identical across machines. About
/// (4/3 + 3)·n³ operations against cyclic Jacobi's ≈ 6n³ per sweep times 6–10 sweeps. Returns
/// (eigenvalues, row-major V with the eigenvectors as columns), `m = V diag(λ) Vᵀ`. Should an
/// eigenvalue take more than 30 QL iterations (EISPACK's limit; not met in practice), cyclic
/// Jacobi rotations, slower but convergent for any finite symmetric matrix, decide instead, so
/// a floor is never skipped for want of a decomposition. `None` only for a non-finite value.
pub(crate) fn sym_eigen(m: &[f64], n: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    sym_eigen_capped(m, n, 30)
}

/// [`sym_eigen`] with the QL iterations per eigenvalue capped at `cap` before the Jacobi
/// fallback (a cap of 0 forces the fallback: its test).
fn sym_eigen_capped(m: &[f64], n: usize, cap: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    if n > 0 && m[..n * n].iter().any(|x| !x.is_finite()) {
        return None;
    }
    householder_ql(m, n, cap).or_else(|| jacobi_eigen(m, n))
}

/// Cyclic Jacobi rotations on a symmetric `n × n` matrix (read whole) until the off-diagonal
/// norm is 10⁻¹⁵ of the matrix's (at most 100 sweeps): (eigenvalues, V), as [`sym_eigen`];
/// `None` if the result is not finite.
fn jacobi_eigen(m: &[f64], n: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    let mut a = m[..n * n].to_vec();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    let scale: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    for _ in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i * n + j] * a[i * n + j])
            .sum::<f64>()
            .sqrt();
        if off <= 1e-15 * scale || off == 0.0 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[k * n + p], a[k * n + q]);
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p * n + k], a[q * n + k]);
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let (vkp, vkq) = (v[k * n + p], v[k * n + q]);
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let d: Vec<f64> = (0..n).map(|i| a[i * n + i]).collect();
    d.iter().chain(&v).all(|x| x.is_finite()).then_some((d, v))
}

/// The Householder + QL decomposition of [`sym_eigen`]; `None` when an eigenvalue takes more
/// than `cap` iterations or the result is not finite.
fn householder_ql(m: &[f64], n: usize, cap: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    if n == 0 {
        return Some((Vec::new(), Vec::new()));
    }
    let mut v = m[..n * n].to_vec();
    let mut d = vec![0.0; n];
    let mut e = vec![0.0; n];
    // tred2: V ← the accumulated Householder transformations, d / e ← the tridiagonal.
    d.copy_from_slice(&v[(n - 1) * n..n * n]);
    for i in (1..n).rev() {
        let scale: f64 = d[..i].iter().map(|x| x.abs()).sum();
        let mut h = 0.0;
        if scale == 0.0 {
            e[i] = d[i - 1];
            for j in 0..i {
                d[j] = v[(i - 1) * n + j];
                v[i * n + j] = 0.0;
                v[j * n + i] = 0.0;
            }
        } else {
            for dk in &mut d[..i] {
                *dk /= scale;
                h += *dk * *dk;
            }
            let f = d[i - 1];
            let g = if f > 0.0 { -h.sqrt() } else { h.sqrt() };
            e[i] = scale * g;
            h -= f * g;
            d[i - 1] = f - g;
            e[..i].iter_mut().for_each(|x| *x = 0.0);
            for j in 0..i {
                let f = d[j];
                v[j * n + i] = f;
                let mut g = e[j] + v[j * n + j] * f;
                for k in j + 1..i {
                    g += v[k * n + j] * d[k];
                    e[k] += v[k * n + j] * f;
                }
                e[j] = g;
            }
            let mut f = 0.0;
            for j in 0..i {
                e[j] /= h;
                f += e[j] * d[j];
            }
            let hh = f / (h + h);
            for j in 0..i {
                e[j] -= hh * d[j];
            }
            for j in 0..i {
                let (f, g) = (d[j], e[j]);
                for k in j..i {
                    v[k * n + j] -= f * e[k] + g * d[k];
                }
                d[j] = v[(i - 1) * n + j];
                v[i * n + j] = 0.0;
            }
        }
        d[i] = h;
    }
    for i in 0..n - 1 {
        v[(n - 1) * n + i] = v[i * n + i];
        v[i * n + i] = 1.0;
        let h = d[i + 1];
        if h != 0.0 {
            for k in 0..=i {
                d[k] = v[k * n + i + 1] / h;
            }
            for j in 0..=i {
                let mut g = 0.0;
                for k in 0..=i {
                    g += v[k * n + i + 1] * v[k * n + j];
                }
                for k in 0..=i {
                    v[k * n + j] -= g * d[k];
                }
            }
        }
        for k in 0..=i {
            v[k * n + i + 1] = 0.0;
        }
    }
    for j in 0..n {
        d[j] = v[(n - 1) * n + j];
        v[(n - 1) * n + j] = 0.0;
    }
    v[n * n - 1] = 1.0;
    e[0] = 0.0;
    // tql2: the eigenvalues of the tridiagonal by implicit QL with Wilkinson-like shifts, the
    // rotations accumulated into V.
    for i in 1..n {
        e[i - 1] = e[i];
    }
    e[n - 1] = 0.0;
    let (mut f, mut tst1) = (0.0f64, 0.0f64);
    let eps = f64::EPSILON;
    for l in 0..n {
        tst1 = tst1.max(d[l].abs() + e[l].abs());
        let mut m = l;
        while m < n - 1 && e[m].abs() > eps * tst1 {
            m += 1;
        }
        if m > l {
            let mut iter = 0;
            loop {
                iter += 1;
                if iter > cap {
                    return None;
                }
                let g = d[l];
                let mut p = (d[l + 1] - g) / (2.0 * e[l]);
                let mut r = hypot_det(p, 1.0);
                if p < 0.0 {
                    r = -r;
                }
                d[l] = e[l] / (p + r);
                d[l + 1] = e[l] * (p + r);
                let dl1 = d[l + 1];
                let h = g - d[l];
                for di in &mut d[l + 2..] {
                    *di -= h;
                }
                f += h;
                p = d[m];
                let (mut c, mut c2, mut c3) = (1.0, 1.0, 1.0);
                let el1 = e[l + 1];
                let (mut s, mut s2) = (0.0, 0.0);
                for i in (l..m).rev() {
                    c3 = c2;
                    c2 = c;
                    s2 = s;
                    let g = c * e[i];
                    let h = c * p;
                    r = hypot_det(p, e[i]);
                    e[i + 1] = s * r;
                    s = e[i] / r;
                    c = p / r;
                    p = c * d[i] - s * g;
                    d[i + 1] = h + s * (c * g + s * d[i]);
                    for row in v.chunks_exact_mut(n) {
                        let h = row[i + 1];
                        row[i + 1] = s * row[i] + c * h;
                        row[i] = c * row[i] - s * h;
                    }
                }
                p = -s * s2 * c3 * el1 * e[l] / dl1;
                e[l] = s * p;
                d[l] = c * p;
                // Converged (a NaN stops too: the final check refuses it).
                if e[l].abs() <= eps * tst1 || e[l].is_nan() {
                    break;
                }
            }
        }
        d[l] += f;
        e[l] = 0.0;
    }
    if d.iter().chain(&v).any(|x| !x.is_finite()) {
        return None;
    }
    Some((d, v))
}

/// [`floor_covariance`] in the precision form: with F = diag(`floor`) and Λ = C⁻¹, every
/// eigenvalue of F^(½)·Λ·F^(½) above 1 is set to 1 — the same C ⪰ F, without inverting Λ to C
/// and back. Returns whether Λ changed; leaves it unchanged when the decomposition fails.
pub(crate) fn floor_precision(p: &mut [f64], n: usize, floor: &[f64]) -> bool {
    // A floor entry that underflowed to 0 (or is not a number) floors nothing, as in
    // [`floor_covariance`], whose decomposition then fails.
    if !floor.iter().all(|&f| f > 0.0 && f.is_finite()) {
        return false;
    }
    let r: Vec<f64> = floor.iter().map(|f| f.sqrt()).collect();
    let mut s = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            s[i * n + j] = p[i * n + j] * (r[i] * r[j]);
        }
    }
    let Some((mu, v)) = sym_eigen(&s, n) else {
        return false;
    };
    let high: Vec<(usize, f64)> = (0..n)
        .filter(|&k| mu[k] > 1.0)
        .map(|k| (k, mu[k] - 1.0))
        .collect();
    if high.is_empty() {
        return false;
    }
    // Λ −= F^(−½)·V·diag(μ − 1)₊·Vᵀ·F^(−½), over the lifted directions only.
    low_rank_update(p, n, &v, &high, |i, j, x, y| x - y / (r[i] * r[j]));
    true
}

/// `m_ij ← apply(i, j, m_ij, Σ_k v_ik·w_k·v_jk)` over the (direction k, weight w_k) pairs `dirs`
/// of the eigenvectors V (columns, row-major), on the lower triangle, mirrored to the upper:
/// the floors' correction along the directions they lift.
fn low_rank_update(
    m: &mut [f64],
    n: usize,
    v: &[f64],
    dirs: &[(usize, f64)],
    apply: impl Fn(usize, usize, f64, f64) -> f64,
) {
    for i in 0..n {
        for j in 0..=i {
            let mut y = 0.0;
            for &(k, w) in dirs {
                y += v[i * n + k] * w * v[j * n + k];
            }
            m[i * n + j] = apply(i, j, m[i * n + j], y);
            if j != i {
                m[j * n + i] = m[i * n + j];
            }
        }
    }
}

/// Raises the eigenvalues of a covariance below a floor, in the metric of the floor: with
/// F = diag(`floor`), every eigenvalue of F^(−½)·C·F^(−½) below 1 is set to 1, so that
/// C ⪰ F afterwards (no direction, axis-aligned or not, is narrower than the floor there).
/// Returns whether C changed; leaves it unchanged when the decomposition fails.
pub(crate) fn floor_covariance(c: &mut [f64], n: usize, floor: &[f64]) -> bool {
    let r: Vec<f64> = floor.iter().map(|f| f.sqrt()).collect();
    let mut s = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            s[i * n + j] = c[i * n + j] / (r[i] * r[j]);
        }
    }
    let Some((lam, v)) = sym_eigen(&s, n) else {
        return false;
    };
    if lam.iter().all(|&l| l >= 1.0) {
        return false;
    }
    // C += R·V·diag(1 − λ)₊·Vᵀ·R over the directions below the floor only: C is kept as it was
    // along every other direction (no round trip through V diag(λ) Vᵀ), and the cost is
    // O(n²) per lifted direction.
    let low: Vec<(usize, f64)> = (0..n)
        .filter(|&k| lam[k] < 1.0)
        .map(|k| (k, 1.0 - lam[k]))
        .collect();
    low_rank_update(c, n, &v, &low, |i, j, x, y| x + y * r[i] * r[j]);
    true
}

#[cfg(test)]
pub(crate) mod small_kernel_tests {
    use super::*;

    /// Values with all kinds of rounding (no exact sums), signs mixed.
    pub(crate) fn vals(n: usize, seed: u64) -> Vec<f64> {
        let mut x = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        (0..n)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x >> 11) as f64 / (1u64 << 53) as f64 * 6.0 - 3.0
            })
            .collect()
    }

    /// The general loop of [`sym_matvec`], the reference the fixed-size versions must match.
    fn sym_matvec_any(m: &[f64], x: &[f64], out: &mut [f64]) {
        let n = x.len();
        let out = &mut out[..n];
        out.iter_mut().for_each(|o| *o = 0.0);
        for (row, &xj) in m.chunks_exact(n).zip(x) {
            for (o, &a) in out.iter_mut().zip(row) {
                *o += a * xj;
            }
        }
    }

    fn same(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    #[test]
    fn the_fixed_size_kernels_give_the_general_loops_bits() {
        for n in 1..=14 {
            for seed in 0..20u64 {
                let m = vals(n * n, seed);
                let (z, mean, v) = (
                    vals(n, seed + 100),
                    vals(n, seed + 200),
                    vals(n, seed + 300),
                );
                // u = Λe.
                let e: Vec<f64> = z.iter().zip(&mean).map(|(a, b)| a - b).collect();
                let (mut u1, mut u2) = (vec![0.0; n], vec![0.0; n]);
                sym_matvec(&m, &e, &mut u1);
                sym_matvec_any(&m, &e, &mut u2);
                assert!(same(&u1, &u2), "sym_matvec, n = {n}");
                // The fused score: e, u and eᵀu.
                let (mut e3, mut u3) = (vec![0.0; n], vec![0.0; n]);
                match score_small(&z, &mean, &m, &mut e3, &mut u3) {
                    Some(q) => {
                        assert!(same(&e3, &e) && same(&u3, &u2), "score_small, n = {n}");
                        assert_eq!(q.to_bits(), dot(&e, &u2).to_bits(), "q, n = {n}");
                    }
                    None => assert!(n > 12),
                }
                // The fused score after the deferred rank-one step.
                let (mut m1, mut m2) = (m.clone(), m.clone());
                let (sigma, scale) = (if seed % 2 == 0 { 1.0 } else { -1.0 }, 1.0 / 0.97);
                rank_one_scaled(&mut m1, &v, sigma, scale);
                let mut u4 = vec![0.0; n];
                sym_matvec_any(&m1, &e, &mut u4);
                let (mut e5, mut u5) = (vec![0.0; n], vec![0.0; n]);
                match score_small_pending(&z, &mean, &mut m2, (sigma, scale, &v), &mut e5, &mut u5)
                {
                    Some(q) => {
                        assert!(same(&m1, &m2) && same(&u5, &u4), "pending, n = {n}");
                        assert_eq!(q.to_bits(), dot(&e, &u4).to_bits());
                    }
                    None => assert!(n > 12),
                }
                let (mut m6, mut u6) = (m.clone(), vec![0.0; n]);
                rank_one_scaled_matvec(&mut m6, &v, sigma, scale, &e, &mut u6);
                assert!(
                    same(&m6, &m1) && same(&u6, &u4),
                    "rank_one_scaled_matvec, n = {n}"
                );
                // The posterior-weighted mean.
                let rows: Vec<Vec<f64>> = (0..7).map(|j| vals(n, seed * 7 + j)).collect();
                let w = vals(7, seed + 400);
                let mut acc = vec![0.0; n];
                weighted_sum(
                    rows.iter().map(|r| r.as_slice()).zip(w.iter().copied()),
                    &mut acc,
                );
                let mut want = vec![0.0; n];
                for (r, &wj) in rows.iter().zip(&w) {
                    for (a, &x) in want.iter_mut().zip(r) {
                        *a += wj * x;
                    }
                }
                assert!(same(&acc, &want), "weighted_sum, n = {n}");
            }
        }
    }
}

#[cfg(test)]
mod floor_tests {
    use super::*;

    /// The reference [`sym_eigen`] is checked against.
    fn jacobi(m: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
        jacobi_eigen(m, n).expect("finite")
    }

    /// X·diag(w)·Xᵀ for an n × n X of the kernels' test values: symmetric, positive
    /// semi-definite.
    fn gram(n: usize, seed: u64, w: impl Fn(usize) -> f64) -> Vec<f64> {
        let x = small_kernel_tests::vals(n * n, seed);
        let mut m = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                m[i * n + j] = (0..n)
                    .map(|k| x[i * n + k] * x[j * n + k] * w(k))
                    .sum::<f64>();
            }
        }
        m
    }

    #[test]
    fn householder_ql_agrees_with_jacobi_and_reconstructs() {
        for n in 1..=14 {
            for seed in 0..10u64 {
                // A symmetric matrix with spread eigenvalues, one with a repeated one.
                let mut m = gram(n, seed + 7, |_| 1.0);
                if seed == 9 {
                    m.iter_mut().for_each(|a| *a = 0.0);
                    (0..n).for_each(|i| m[i * n + i] = if i % 2 == 0 { 2.0 } else { 1.0 });
                }
                let norm = m.iter().map(|a| a * a).sum::<f64>().sqrt();
                let (lam, v) = sym_eigen(&m, n).expect("converges");
                for i in 0..n {
                    for j in 0..n {
                        let back: f64 = (0..n).map(|k| v[i * n + k] * lam[k] * v[j * n + k]).sum();
                        assert!(
                            (back - m[i * n + j]).abs() < 1e-12 * norm,
                            "n {n} seed {seed}"
                        );
                        let vtv: f64 = (0..n).map(|k| v[k * n + i] * v[k * n + j]).sum();
                        let id = if i == j { 1.0 } else { 0.0 };
                        assert!(
                            (vtv - id).abs() < 1e-12,
                            "n {n} seed {seed}: V not orthogonal"
                        );
                    }
                }
                let (mut a, mut b) = (lam.clone(), jacobi(&m, n).0);
                a.sort_by(f64::total_cmp);
                b.sort_by(f64::total_cmp);
                for (p, q) in a.iter().zip(&b) {
                    assert!(
                        (p - q).abs() < 1e-12 * norm,
                        "n {n} seed {seed}: {p} vs {q}"
                    );
                }
            }
        }
        assert!(sym_eigen(&[1.0, f64::NAN, f64::NAN, 1.0], 2).is_none());
    }

    #[test]
    fn when_ql_gives_up_the_jacobi_fallback_decomposes() {
        for n in 2..=11 {
            let m = gram(n, n as u64 + 3, |k| 1.0 + k as f64);
            let norm = m.iter().map(|a| a * a).sum::<f64>().sqrt();
            assert!(
                householder_ql(&m, n, 0).is_none(),
                "n {n}: QL needs iterations"
            );
            let (lam, v) = sym_eigen_capped(&m, n, 0).expect("the fallback");
            for i in 0..n {
                for j in 0..n {
                    let back: f64 = (0..n).map(|k| v[i * n + k] * lam[k] * v[j * n + k]).sum();
                    assert!((back - m[i * n + j]).abs() < 1e-12 * norm, "n {n}");
                }
            }
        }
        assert!(sym_eigen_capped(&[1.0, f64::NAN, f64::NAN, 1.0], 2, 0).is_none());
    }

    #[test]
    fn the_decomposition_reconstructs_and_the_floor_lifts_only_the_thin_direction() {
        let m = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let (lam, v) = sym_eigen(&m, 3).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let x: f64 = (0..3).map(|k| v[i * 3 + k] * lam[k] * v[j * 3 + k]).sum();
                assert!((x - m[i * 3 + j]).abs() < 1e-12);
            }
        }
        // Two perfectly correlated values: variance 1 along (1, 1), 0 along (1, −1).
        let mut c = [0.5, 0.5, 0.5, 0.5];
        assert!(floor_covariance(&mut c, 2, &[0.01, 0.01]));
        // Along (1, −1)/√2 the variance is now the floor; along (1, 1)/√2 it is unchanged.
        let along = |c: &[f64], u: [f64; 2]| {
            (u[0] * (c[0] * u[0] + c[1] * u[1]) + u[1] * (c[2] * u[0] + c[3] * u[1])) / 2.0
        };
        assert!((along(&c, [1.0, -1.0]) - 0.01).abs() < 1e-12);
        assert!((along(&c, [1.0, 1.0]) - 1.0).abs() < 1e-12);
        let mut wide = [1.0, 0.0, 0.0, 1.0];
        assert!(!floor_covariance(&mut wide, 2, &[0.5, 0.5]));
        assert!(!floor_precision(&mut wide, 2, &[0.5, 0.5]));
    }

    #[test]
    fn the_precision_form_floors_the_same_covariance() {
        for n in 1..=12 {
            for seed in 0..8u64 {
                // A covariance thin along some directions, a floor per dimension.
                let mut c = gram(n, seed + 40, |k| 0.1f64.powi(k as i32 % 4));
                (0..n).for_each(|i| c[i * n + i] += 1e-6);
                let floor: Vec<f64> = (0..n).map(|i| 0.05 * (1.0 + i as f64 / n as f64)).collect();
                let mut lam = spd_inverse(&c, n).expect("positive definite");
                let mut by_cov = c.clone();
                let changed = floor_covariance(&mut by_cov, n, &floor);
                assert_eq!(
                    floor_precision(&mut lam, n, &floor),
                    changed,
                    "n {n} seed {seed}"
                );
                let by_prec = spd_inverse(&lam, n).expect("still positive definite");
                let norm = by_cov.iter().map(|a| a * a).sum::<f64>().sqrt();
                for (a, b) in by_cov.iter().zip(&by_prec) {
                    assert!((a - b).abs() < 1e-9 * norm, "n {n} seed {seed}: {a} vs {b}");
                }
                // C ⪰ F afterwards: C − F factors.
                let mut cf = by_prec.clone();
                (0..n).for_each(|i| cf[i * n + i] -= floor[i] * (1.0 - 1e-9));
                assert!(cholesky_in_place(&mut cf, n), "n {n} seed {seed}");
            }
        }
    }
}
