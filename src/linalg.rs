//! Small dense linear algebra on row-major slices.
//!
//! Written by hand rather than taken from a crate because every matrix here is
//! tiny (n ≤ ~10) and factored hundreds of thousands of times per run: the
//! routines work in caller-owned buffers and never allocate, which general
//! crates (e.g. `nalgebra`'s dynamic LU, which allocates its permutation and
//! consumes the matrix) do not offer for runtime-sized matrices.

/// LU factorisation with partial pivoting, `P A = L U`, stored in place.
#[derive(Debug, Clone)]
pub struct Lu {
    n: usize,
    /// `L` (unit lower, below the diagonal) and `U` (on and above), row-major.
    lu: Vec<f64>,
    /// Row permutation: row `i` of `P A` is row `perm[i]` of `A`.
    perm: Vec<usize>,
    /// `1 / U_ii`, so a solve multiplies instead of dividing.
    inv_diag: Vec<f64>,
}

impl Lu {
    /// Workspace for `n × n` matrices.
    pub fn new(n: usize) -> Self {
        Lu {
            n,
            lu: vec![0.0; n * n],
            perm: (0..n).collect(),
            inv_diag: vec![0.0; n],
        }
    }

    /// Factor `a` (row-major `n × n`). Returns `false` if `a` is singular to
    /// working precision (a zero or non-finite pivot).
    pub fn factor(&mut self, a: &[f64]) -> bool {
        let n = self.n;
        self.lu.copy_from_slice(&a[..n * n]);
        for (i, p) in self.perm.iter_mut().enumerate() {
            *p = i;
        }
        let lu = &mut self.lu;
        for k in 0..n {
            let mut piv = k;
            let mut best = lu[k * n + k].abs();
            for i in k + 1..n {
                let v = lu[i * n + k].abs();
                if v > best {
                    best = v;
                    piv = i;
                }
            }
            if best == 0.0 || !best.is_finite() {
                return false;
            }
            if piv != k {
                for j in 0..n {
                    lu.swap(k * n + j, piv * n + j);
                }
                self.perm.swap(k, piv);
            }
            let inv = 1.0 / lu[k * n + k];
            self.inv_diag[k] = inv;
            for i in k + 1..n {
                let l = lu[i * n + k] * inv;
                lu[i * n + k] = l;
                if l != 0.0 {
                    for j in k + 1..n {
                        lu[i * n + j] -= l * lu[k * n + j];
                    }
                }
            }
        }
        true
    }

    /// Solve `A x = b` in place (`b` becomes `x`), using the last factorisation.
    /// `scratch` must have length ≥ n.
    pub fn solve_in_place(&self, b: &mut [f64], scratch: &mut [f64]) {
        // The innermost kernel of the Rosenbrock stages (1 + k solves per stage):
        // sizes 2–6 are unrolled, with the same arithmetic in the same order.
        match self.n {
            2 => return self.solve_fixed::<2>(b),
            3 => return self.solve_fixed::<3>(b),
            4 => return self.solve_fixed::<4>(b),
            5 => return self.solve_fixed::<5>(b),
            6 => return self.solve_fixed::<6>(b),
            _ => {}
        }
        let n = self.n;
        let x = &mut scratch[..n];
        for (xi, &p) in x.iter_mut().zip(&self.perm) {
            *xi = b[p];
        }
        for i in 1..n {
            let (done, rest) = x.split_at_mut(i);
            let l = &self.lu[i * n..i * n + i];
            rest[0] -= l.iter().zip(done.iter()).map(|(a, v)| a * v).sum::<f64>();
        }
        for i in (0..n).rev() {
            let (head, tail) = x.split_at_mut(i + 1);
            let u = &self.lu[i * n + i + 1..(i + 1) * n];
            let s: f64 = u.iter().zip(tail.iter()).map(|(a, v)| a * v).sum();
            head[i] = (head[i] - s) * self.inv_diag[i];
        }
        b[..n].copy_from_slice(x);
    }

    #[inline(always)]
    fn solve_fixed<const N: usize>(&self, b: &mut [f64]) {
        let (lu, perm, inv_diag) = (&self.lu[..N * N], &self.perm[..N], &self.inv_diag[..N]);
        let mut x = [0.0; N];
        for (xi, &p) in x.iter_mut().zip(perm) {
            *xi = b[p];
        }
        for i in 1..N {
            let mut sum = 0.0;
            for j in 0..i {
                sum += lu[i * N + j] * x[j];
            }
            x[i] -= sum;
        }
        for i in (0..N).rev() {
            let mut sum = 0.0;
            for j in i + 1..N {
                sum += lu[i * N + j] * x[j];
            }
            x[i] = (x[i] - sum) * inv_diag[i];
        }
        b[..N].copy_from_slice(&x);
    }
}

/// The sizes whose [`Lu::solve_in_place`] and [`mat_vec`] accumulate from
/// `0.0` in an unrolled loop; other sizes use `Iterator::sum`, whose sum
/// starts from `−0.0`. The sized kernels below follow the same split, so that
/// they give the same bits as the runtime-sized routines, signed zeros included.
const UNROLLED: std::ops::RangeInclusive<usize> = 2..=6;

/// `Σ a_l x_l` accumulated in the order and from the start value of
/// [`mat_vec`] and [`Lu::solve_in_place`] for size `N`.
#[inline(always)]
fn dot_as_runtime<const N: usize>(a: &[f64], x: &[f64]) -> f64 {
    if *UNROLLED.start() <= N && N <= *UNROLLED.end() {
        let mut acc = 0.0;
        for (ai, xi) in a.iter().zip(x) {
            acc += ai * xi;
        }
        acc
    } else {
        a.iter().zip(x).map(|(ai, xi)| ai * xi).sum()
    }
}

/// [`Lu`] for a size `N` known at compile time, on the stack: the same
/// partial pivoting and the same arithmetic in the same order as
/// [`Lu::factor`] and [`Lu::solve_in_place`], so the results are bit-identical.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LuSized<const N: usize> {
    lu: [[f64; N]; N],
    perm: [usize; N],
    inv_diag: [f64; N],
}

impl<const N: usize> LuSized<N> {
    /// An empty factorisation (to [`LuSized::factor`] into).
    #[inline(always)]
    pub(crate) fn new() -> Self {
        LuSized {
            lu: [[0.0; N]; N],
            perm: [0; N],
            inv_diag: [0.0; N],
        }
    }

    /// Factor `a` (row-major, rows as arrays) into `self`; `false` if it is
    /// singular to working precision (a zero or non-finite pivot), as [`Lu::factor`].
    #[inline(always)]
    pub(crate) fn factor(&mut self, a: &[[f64; N]; N]) -> bool {
        let LuSized { lu, perm, inv_diag } = self;
        *lu = *a;
        for (i, p) in perm.iter_mut().enumerate() {
            *p = i;
        }
        for k in 0..N {
            let mut piv = k;
            let mut best = lu[k][k].abs();
            for (i, row) in lu.iter().enumerate().skip(k + 1) {
                let v = row[k].abs();
                if v > best {
                    best = v;
                    piv = i;
                }
            }
            if best == 0.0 || !best.is_finite() {
                return false;
            }
            if piv != k {
                lu.swap(k, piv);
                perm.swap(k, piv);
            }
            let inv = 1.0 / lu[k][k];
            inv_diag[k] = inv;
            let (top, below) = lu.split_at_mut(k + 1);
            let pivot_row = &top[k];
            for row in below.iter_mut() {
                let l = row[k] * inv;
                row[k] = l;
                if l != 0.0 {
                    for j in k + 1..N {
                        row[j] -= l * pivot_row[j];
                    }
                }
            }
        }
        true
    }

    /// Solve `A x = b` in place (`b` becomes `x`).
    #[inline(always)]
    pub(crate) fn solve(&self, b: &mut [f64; N]) {
        let mut x = [0.0; N];
        for (xi, &p) in x.iter_mut().zip(&self.perm) {
            *xi = b[p];
        }
        for i in 1..N {
            let s = dot_as_runtime::<N>(&self.lu[i][..i], &x[..i]);
            x[i] -= s;
        }
        for i in (0..N).rev() {
            let s = dot_as_runtime::<N>(&self.lu[i][i + 1..], &x[i + 1..]);
            x[i] = (x[i] - s) * self.inv_diag[i];
        }
        *b = x;
    }
}

/// `A x` for a row-major `N × N` matrix `a` (length `N²`), with the
/// arithmetic of [`mat_vec`] for size `N`.
#[inline(always)]
pub(crate) fn mat_vec_sized<const N: usize>(a: &[f64], x: &[f64; N]) -> [f64; N] {
    let a = &a[..N * N];
    let mut y = [0.0; N];
    for (i, yi) in y.iter_mut().enumerate() {
        *yi = dot_as_runtime::<N>(&a[i * N..(i + 1) * N], x);
    }
    y
}

/// `y = A x` for row-major `A` (`n × n`).
///
/// Sizes 2–6 (every model here) go through a copy with the size known at
/// compile time, which the compiler unrolls; the arithmetic and its order are
/// the same, so results are bit-identical.
#[inline]
pub fn mat_vec(n: usize, a: &[f64], x: &[f64], y: &mut [f64]) {
    match n {
        2 => mat_vec_fixed::<2>(a, x, y),
        3 => mat_vec_fixed::<3>(a, x, y),
        4 => mat_vec_fixed::<4>(a, x, y),
        5 => mat_vec_fixed::<5>(a, x, y),
        6 => mat_vec_fixed::<6>(a, x, y),
        _ => {
            for i in 0..n {
                let row = &a[i * n..(i + 1) * n];
                y[i] = row.iter().zip(x).map(|(r, v)| r * v).sum();
            }
        }
    }
}

#[inline(always)]
fn mat_vec_fixed<const N: usize>(a: &[f64], x: &[f64], y: &mut [f64]) {
    let (a, x) = (&a[..N * N], &x[..N]);
    for (i, yi) in y[..N].iter_mut().enumerate() {
        let mut acc = 0.0;
        for l in 0..N {
            acc += a[i * N + l] * x[l];
        }
        *yi = acc;
    }
}

/// `C = A B` for row-major `n × n` matrices (sizes 2–6 unrolled, as [`mat_vec`]).
#[inline]
pub fn mat_mul(n: usize, a: &[f64], b: &[f64], c: &mut [f64]) {
    match n {
        2 => mat_mul_fixed::<2>(a, b, c),
        3 => mat_mul_fixed::<3>(a, b, c),
        4 => mat_mul_fixed::<4>(a, b, c),
        5 => mat_mul_fixed::<5>(a, b, c),
        6 => mat_mul_fixed::<6>(a, b, c),
        _ => {
            c[..n * n].iter_mut().for_each(|x| *x = 0.0);
            for i in 0..n {
                for l in 0..n {
                    let ail = a[i * n + l];
                    let (row_b, row_c) = (&b[l * n..(l + 1) * n], &mut c[i * n..(i + 1) * n]);
                    for (cij, blj) in row_c.iter_mut().zip(row_b) {
                        *cij += ail * blj;
                    }
                }
            }
        }
    }
}

#[inline(always)]
fn mat_mul_fixed<const N: usize>(a: &[f64], b: &[f64], c: &mut [f64]) {
    let (a, b, c) = (&a[..N * N], &b[..N * N], &mut c[..N * N]);
    c.iter_mut().for_each(|x| *x = 0.0);
    for i in 0..N {
        for l in 0..N {
            let ail = a[i * N + l];
            for j in 0..N {
                c[i * N + j] += ail * b[l * N + j];
            }
        }
    }
}

/// Thin QR of an `n × k` matrix stored **column-major** (`q[c * n + i]`),
/// by modified Gram–Schmidt with one re-orthogonalisation pass
/// ("twice is enough", Giraud et al. 2005), so `Q` is orthonormal to working
/// precision even for the strongly graded columns a stiff tangent flow produces.
///
/// On return `q` holds `Q` (orthonormal columns) and `r_diag[c] = R_cc > 0`.
/// Returns `false` if a column is (numerically) dependent on the previous ones.
///
/// For `n ≤` [`MAX_SIZED_DIM`](crate::integrate::MAX_SIZED_DIM) (and
/// [`sized_kernels`](crate::integrate::sized_kernels)) the same loops run with
/// `n` known at compile time.
pub fn qr_mgs_in_place(n: usize, k: usize, q: &mut [f64], r_diag: &mut [f64]) -> bool {
    if crate::integrate::sized_kernels() {
        macro_rules! sized {
            ($($n:literal)*) => {
                match n {
                    $($n => return qr_mgs_sized::<$n>(k, q, r_diag),)*
                    _ => {}
                }
            };
        }
        sized!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
    }
    qr_mgs(n, k, q, r_diag)
}

/// [`qr_mgs_in_place`] for `n = N` known at compile time: the loops of
/// [`qr_mgs`], specialised (the same arithmetic in the same order).
#[inline(never)]
fn qr_mgs_sized<const N: usize>(k: usize, q: &mut [f64], r_diag: &mut [f64]) -> bool {
    qr_mgs(N, k, &mut q[..N * k], &mut r_diag[..k])
}

/// Modified Gram–Schmidt twice, the body of [`qr_mgs_in_place`].
#[inline(always)]
fn qr_mgs(n: usize, k: usize, q: &mut [f64], r_diag: &mut [f64]) -> bool {
    for c in 0..k {
        let mut norm_sq_before = 0.0;
        for i in 0..n {
            norm_sq_before += q[c * n + i] * q[c * n + i];
        }
        for _pass in 0..2 {
            for p in 0..c {
                let mut dot = 0.0;
                for i in 0..n {
                    dot += q[p * n + i] * q[c * n + i];
                }
                for i in 0..n {
                    q[c * n + i] -= dot * q[p * n + i];
                }
            }
        }
        let mut norm_sq = 0.0;
        for i in 0..n {
            norm_sq += q[c * n + i] * q[c * n + i];
        }
        let norm = norm_sq.sqrt();
        if !(norm > 0.0) || !norm.is_finite() || norm_sq < 1e-300 * norm_sq_before.max(1e-300) {
            return false;
        }
        r_diag[c] = norm;
        let inv = 1.0 / norm;
        for i in 0..n {
            q[c * n + i] *= inv;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lu_solves_a_pivoting_system() {
        // First pivot is zero: needs a row swap.
        let a = [0.0, 2.0, 1.0, 1.0, 1.0, 1.0, 2.0, 1.0, 3.0];
        let x_true = [1.0, -2.0, 0.5];
        let mut b = [0.0; 3];
        mat_vec(3, &a, &x_true, &mut b);
        let mut lu = Lu::new(3);
        assert!(lu.factor(&a));
        let mut s = [0.0; 3];
        lu.solve_in_place(&mut b, &mut s);
        for (x, t) in b.iter().zip(&x_true) {
            assert!((x - t).abs() < 1e-14, "{x} vs {t}");
        }
    }

    /// A matrix of size `N` with exact zeros and signed zeros in it (so that
    /// the start value of every sum shows in the sign of zero results),
    /// and entries of varied magnitude, from a small deterministic generator.
    fn awkward<const N: usize>(seed: u64) -> ([[f64; N]; N], [f64; N]) {
        let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            match state % 7 {
                0 => 0.0,
                1 => -0.0,
                _ => {
                    ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
                        * 10f64.powi((state % 5) as i32 - 2)
                }
            }
        };
        let mut a = [[0.0; N]; N];
        for (i, row) in a.iter_mut().enumerate() {
            for x in row.iter_mut() {
                *x = next();
            }
            // Diagonally dominant enough to be regular.
            row[i] += 50.0;
        }
        let mut b = [0.0; N];
        for x in b.iter_mut() {
            *x = next();
        }
        (a, b)
    }

    fn sized_matches_runtime<const N: usize>() {
        for seed in 0..40 {
            let (a, b) = awkward::<N>(seed);
            let flat: Vec<f64> = a.iter().flatten().copied().collect();
            let mut lu = Lu::new(N);
            assert!(lu.factor(&flat));
            let (mut x, mut scratch) = (b.to_vec(), vec![0.0; N]);
            lu.solve_in_place(&mut x, &mut scratch);
            let mut sized = LuSized::<N>::new();
            assert!(sized.factor(&a));
            let mut xs = b;
            sized.solve(&mut xs);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&xs), bits(&x), "LU solve, N = {N}, seed {seed}");
            // A right-hand side of signed zeros only.
            let zeros: [f64; N] = std::array::from_fn(|i| if i % 2 == 0 { -0.0 } else { 0.0 });
            let (mut z, mut zs) = (zeros.to_vec(), zeros);
            lu.solve_in_place(&mut z, &mut scratch);
            sized.solve(&mut zs);
            assert_eq!(bits(&zs), bits(&z), "LU solve of zeros, N = {N}");
            let mut y = vec![0.0; N];
            mat_vec(N, &flat, &b, &mut y);
            assert_eq!(
                bits(&mat_vec_sized::<N>(&flat, &b)),
                bits(&y),
                "A x, N = {N}"
            );
            let zero_rows = vec![-0.0; N * N];
            mat_vec(N, &zero_rows, &zeros, &mut y);
            assert_eq!(
                bits(&mat_vec_sized::<N>(&zero_rows, &zeros)),
                bits(&y),
                "A x of zeros, N = {N}"
            );
        }
    }

    #[test]
    fn sized_lu_and_products_give_the_runtime_bits() {
        sized_matches_runtime::<1>();
        sized_matches_runtime::<2>();
        sized_matches_runtime::<3>();
        sized_matches_runtime::<5>();
        sized_matches_runtime::<6>();
        sized_matches_runtime::<7>();
        sized_matches_runtime::<9>();
        sized_matches_runtime::<12>();
        sized_matches_runtime::<16>();
    }

    #[test]
    fn sized_lu_reports_singular_as_the_runtime_lu() {
        let mut lu = LuSized::<2>::new();
        assert!(!lu.factor(&[[1.0, 2.0], [2.0, 4.0]]));
        assert!(!lu.factor(&[[f64::NAN, 0.0], [0.0, 1.0]]));
        assert!(!Lu::new(2).factor(&[f64::NAN, 0.0, 0.0, 1.0]));
        // A zero first pivot is swapped, not refused.
        assert!(lu.factor(&[[0.0, 1.0], [1.0, 0.0]]));
        let mut b = [2.0, 3.0];
        lu.solve(&mut b);
        assert_eq!(b, [3.0, 2.0]);
    }

    #[test]
    fn lu_reports_singular() {
        let a = [1.0, 2.0, 2.0, 4.0];
        assert!(!Lu::new(2).factor(&a));
    }

    #[test]
    fn qr_is_orthonormal_and_reproduces_column_norms() {
        let n = 4;
        // Strongly graded columns (ratios 1e-8), as after a stiff tangent flow.
        let mut q = vec![
            1.0,
            2.0,
            3.0,
            4.0, //
            1.0,
            2.0,
            3.0,
            4.0 + 1e-8, //
            0.0,
            1.0,
            0.0,
            1.0,
        ];
        let first_norm = (1.0f64 + 4.0 + 9.0 + 16.0).sqrt();
        let mut r = vec![0.0; 3];
        assert!(qr_mgs_in_place(n, 3, &mut q, &mut r));
        assert!((r[0] - first_norm).abs() < 1e-13);
        for a in 0..3 {
            for b in 0..3 {
                let dot: f64 = (0..n).map(|i| q[a * n + i] * q[b * n + i]).sum();
                let expect = if a == b { 1.0 } else { 0.0 };
                assert!((dot - expect).abs() < 1e-12, "Q^T Q [{a},{b}] = {dot}");
            }
        }
    }
}
