//! The Rosenbrock step and dense-output coefficients for a state dimension
//! `N ≤` [`MAX_SIZED_DIM`](super::MAX_SIZED_DIM) known at compile time.
//!
//! The state parts of the stages, the iteration matrix `W = I/(hγ) − J` and
//! its LU are arrays on the stack; the tangent columns are taken one
//! `N`-vector at a time from the caller's buffers. For [`RODAS5P`] the
//! coefficients are constants too and the eight stages are written out, so
//! the stage sums have no loops, no zero tests at run time and no bounds checks.
//!
//! Every value is computed from the same terms in the same order as in
//! `Rosenbrock::attempt_runtime` and `Rosenbrock::accept_runtime` (the stage
//! sums per component over `j < i` in increasing `j`, skipping zero
//! coefficients; the LU of [`LuSized`]; the products of [`mat_vec_sized`]),
//! and the model is called in the same order with the same buffers, so the
//! results have the same bits. The kernels take the model as `&dyn System`,
//! so they are compiled once, in this crate, for every size.

use super::rosenbrock_tableau::{RosenbrockTableau, MAX_STAGES, RODAS5P};
use super::{StepStats, MAX_SIZED_DIM};
use crate::error::IntegrationError;
use crate::linalg::{mat_vec_sized, LuSized};
use crate::system::System;

/// What a step reads: the model, the tableau, and the step start.
pub(super) struct StepStart<'a> {
    pub(super) system: &'a dyn System,
    pub(super) tableau: &'static RosenbrockTableau,
    /// Tangent columns.
    pub(super) k: usize,
    /// Augmented state `(y0, Y0)`.
    pub(super) z0: &'a [f64],
    pub(super) f0: &'a [f64],
    pub(super) jac0: &'a [f64],
    pub(super) dfdt0: &'a [f64],
    pub(super) djdt0: &'a [f64],
}

/// The buffers a step writes (the workspace of `Rosenbrock`).
pub(super) struct StepBuffers<'a> {
    /// Stage increments, `stages × n(1+k)`.
    pub(super) u: &'a mut [f64],
    pub(super) f_stage: &'a mut [f64],
    pub(super) jac_stage: &'a mut [f64],
    pub(super) dj: &'a mut [f64],
    /// Stage argument and right-hand side (the tangent parts are used).
    pub(super) z_stage: &'a mut [f64],
    pub(super) rhs: &'a mut [f64],
    pub(super) z_new: &'a mut [f64],
    pub(super) err: &'a mut [f64],
}

/// Where the coefficients come from: a tableau read at run time, or
/// [`RODAS5P`] as constants (then the stages are unrolled).
trait Coefficients: Copy {
    /// Whether the stage loop is written out (the tableau has `MAX_STAGES` stages).
    const UNROLLED: bool;
    fn tableau(self) -> &'static RosenbrockTableau;
}

#[derive(Clone, Copy)]
struct AnyTableau(&'static RosenbrockTableau);

impl Coefficients for AnyTableau {
    const UNROLLED: bool = false;
    #[inline(always)]
    fn tableau(self) -> &'static RosenbrockTableau {
        self.0
    }
}

#[derive(Clone, Copy)]
struct Rodas5PCoefficients;

// The unrolled stage sequence below has exactly MAX_STAGES stages.
const _: () = assert!(RODAS5P.stages == MAX_STAGES);

impl Coefficients for Rodas5PCoefficients {
    const UNROLLED: bool = true;
    #[inline(always)]
    fn tableau(self) -> &'static RosenbrockTableau {
        &RODAS5P
    }
}

/// One step attempt of signed size `h` from `t0` for a state of dimension
/// `n`; `None` if `n` has no compiled kernel. `rodas5p`: the tableau is
/// [`RODAS5P`] (its coefficients are then compiled in).
pub(super) fn attempt(
    n: usize,
    rodas5p: bool,
    start: &StepStart,
    out: &mut StepBuffers,
    t0: f64,
    h: f64,
    stats: &mut StepStats,
) -> Option<Result<bool, IntegrationError>> {
    macro_rules! sized {
        ($($n:literal)*) => {
            match n {
                $($n => Some(if rodas5p {
                    attempt_kernel::<$n, _>(Rodas5PCoefficients, start, out, t0, h, stats)
                } else {
                    attempt_kernel::<$n, _>(AnyTableau(start.tableau), start, out, t0, h, stats)
                }),)*
                _ => None,
            }
        };
    }
    const _: () = assert!(MAX_SIZED_DIM == 16);
    sized!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
}

/// Accept a step: the dense-output vectors `K_r = Σ_j H_rj u_j` (state
/// parts, `3 n`) of the stages `u` (rows of length `m = n(1+k)`) into
/// `dense`, and the trial state `z_new` into `z`; `false` (nothing done) if
/// `n` has no compiled kernel.
pub(super) fn accept(
    n: usize,
    rodas5p: bool,
    tableau: &'static RosenbrockTableau,
    u: &[f64],
    dense: &mut [f64],
    z_new: &[f64],
    z: &mut [f64],
) -> bool {
    macro_rules! sized {
        ($($n:literal)*) => {
            match n {
                $($n => {
                    if rodas5p {
                        accept_kernel::<$n, _>(Rodas5PCoefficients, u, dense, z_new, z)
                    } else {
                        accept_kernel::<$n, _>(AnyTableau(tableau), u, dense, z_new, z)
                    }
                    true
                })*
                _ => false,
            }
        };
    }
    sized!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
}

/// The first `N` entries of `v` as an array.
#[inline(always)]
pub(super) fn head<const N: usize>(v: &[f64]) -> [f64; N] {
    let mut out = [0.0; N];
    out.copy_from_slice(&v[..N]);
    out
}

/// What every stage of one attempt shares.
struct Attempt<'s, 'a, 'b, const N: usize> {
    start: &'s StepStart<'a>,
    out: &'s mut StepBuffers<'b>,
    lu: &'s LuSized<N>,
    y0: [f64; N],
    f0: [f64; N],
    dfdt0: [f64; N],
    /// State parts of the stage increments.
    u: [[f64; N]; MAX_STAGES],
    t0: f64,
    h: f64,
    /// Length of a stage row in `out.u`.
    m: usize,
}

#[inline(never)]
fn attempt_kernel<const N: usize, C: Coefficients>(
    coefficients: C,
    start: &StepStart,
    out: &mut StepBuffers,
    t0: f64,
    h: f64,
    stats: &mut StepStats,
) -> Result<bool, IntegrationError> {
    let tab = coefficients.tableau();
    let k = start.k;
    let y0: [f64; N] = head(start.z0);
    let jac0 = &start.jac0[..N * N];

    let inv_hg = 1.0 / (h * tab.gamma);
    let mut w = [[0.0; N]; N];
    for (i, row) in w.iter_mut().enumerate() {
        for (x, ji) in row.iter_mut().zip(&jac0[i * N..(i + 1) * N]) {
            *x = -ji;
        }
        row[i] += inv_hg;
    }
    stats.factorizations += 1;
    let mut lu = LuSized::<N>::new();
    if !lu.factor(&w) {
        return Err(IntegrationError::LinearSolveFailed {
            tau: t0,
            h,
            state: y0.to_vec(),
        });
    }
    let mut a = Attempt {
        start,
        out,
        lu: &lu,
        y0,
        f0: head(start.f0),
        dfdt0: head(start.dfdt0),
        u: [[0.0; N]; MAX_STAGES],
        t0,
        h,
        m: N * (1 + k),
    };
    if C::UNROLLED {
        stage(coefficients, &mut a, 0, stats);
        stage(coefficients, &mut a, 1, stats);
        stage(coefficients, &mut a, 2, stats);
        stage(coefficients, &mut a, 3, stats);
        stage(coefficients, &mut a, 4, stats);
        stage(coefficients, &mut a, 5, stats);
        stage(coefficients, &mut a, 6, stats);
        stage(coefficients, &mut a, 7, stats);
    } else {
        for i in 0..tab.stages {
            stage(coefficients, &mut a, i, stats);
        }
    }

    // y1 = y0 + Σ b_i u_i, err = Σ e_i u_i, per component in stage order.
    let mut yn = a.y0;
    let mut en = [0.0; N];
    for (i, ui) in a.u.iter().enumerate().take(tab.stages) {
        let (b, e) = (tab.b[i], tab.e[i]);
        if b != 0.0 {
            for (x, v) in yn.iter_mut().zip(ui) {
                *x += b * v;
            }
        }
        if e != 0.0 {
            for (x, v) in en.iter_mut().zip(ui) {
                *x += e * v;
            }
        }
    }
    let (m, out) = (a.m, a.out);
    out.z_new[..N].copy_from_slice(&yn);
    out.err[..N].copy_from_slice(&en);
    if k > 0 {
        let (zt, et) = (&mut out.z_new[N..m], &mut out.err[N..m]);
        zt.copy_from_slice(&start.z0[N..m]);
        et.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..tab.stages {
            let ui = &out.u[i * m + N..(i + 1) * m];
            let (b, e) = (tab.b[i], tab.e[i]);
            if b != 0.0 {
                for (x, v) in zt.iter_mut().zip(ui) {
                    *x += b * v;
                }
            }
            if e != 0.0 {
                for (x, v) in et.iter_mut().zip(ui) {
                    *x += e * v;
                }
            }
        }
    }
    Ok(true)
}

/// Stage `i`: `W u_i = f(τ_i, y0 + Σ a_ij u_j) + Σ (C_ij/h) u_j + h d_i ∂f/∂τ`,
/// and with tangent columns `W u^{Y_c}_i = J(τ_i, y_i) Y_{c,i} + Σ (C_ij/h) u^{Y_c}_j
/// + (D_i + h d_i J_τ) Y0_c` (see `Rosenbrock`).
#[inline(always)]
fn stage<const N: usize, C: Coefficients>(
    coefficients: C,
    a: &mut Attempt<'_, '_, '_, N>,
    i: usize,
    stats: &mut StepStats,
) {
    let tab = coefficients.tableau();
    let (start, k, m, t0, h) = (a.start, a.start.k, a.m, a.t0, a.h);
    let out = &mut *a.out;
    // Stage argument y0 + Σ a_ij u_j.
    let mut zs = a.y0;
    for (j, uj) in a.u.iter().enumerate().take(i) {
        let aij = tab.a[i][j];
        if aij != 0.0 {
            for (x, v) in zs.iter_mut().zip(uj) {
                *x += aij * v;
            }
        }
    }
    // c_i = 1 exactly for the stiffly accurate stages: land on τ0 + h.
    let ti = if tab.nodes[i] == 1.0 {
        t0 + h
    } else {
        t0 + tab.nodes[i] * h
    };
    let dh = tab.time_weights[i] * h;

    let f_i: [f64; N] = if i == 0 {
        a.f0
    } else {
        start.system.rhs(ti, &zs, &mut out.f_stage[..N]);
        stats.rhs_evals += 1;
        head(out.f_stage)
    };
    let mut r = [0.0; N];
    for ((x, f), d) in r.iter_mut().zip(&f_i).zip(&a.dfdt0) {
        *x = f + dh * d;
    }
    if k > 0 && i > 0 {
        start.system.jacobian(ti, &zs, &mut out.jac_stage[..N * N]);
        stats.jacobian_evals += 1;
    }
    for (j, uj) in a.u.iter().enumerate().take(i) {
        let cij = tab.c_coupling[i][j] / h;
        if cij != 0.0 {
            for (x, v) in r.iter_mut().zip(uj) {
                *x += cij * v;
            }
        }
    }
    a.lu.solve(&mut r);
    a.u[i] = r;
    out.u[i * m..i * m + N].copy_from_slice(&r);

    if k > 0 {
        let dj = &mut out.dj[..N * N];
        start.system.jacobian_directional(t0, &a.y0, &r, dj);
        if dh != 0.0 {
            for (d, jt) in dj.iter_mut().zip(start.djdt0) {
                *d += dh * jt;
            }
        }
        let j_i: &[f64] = if i == 0 {
            start.jac0
        } else {
            &out.jac_stage[..N * N]
        };
        // The tangent block (all columns at once, as the runtime path):
        // Y0 + Σ a_ij u^Y_j, then J_i times each column, then + Σ (C_ij/h) u^Y_j.
        let (u_done, u_rest) = out.u.split_at_mut(i * m);
        let tz = &mut out.z_stage[N..m];
        tz.copy_from_slice(&start.z0[N..m]);
        for j in 0..i {
            let aij = tab.a[i][j];
            if aij != 0.0 {
                for (x, v) in tz.iter_mut().zip(&u_done[j * m + N..(j + 1) * m]) {
                    *x += aij * v;
                }
            }
        }
        let tr = &mut out.rhs[N..m];
        for (rc, zc) in tr.chunks_exact_mut(N).zip(tz.chunks_exact(N)) {
            rc.copy_from_slice(&mat_vec_sized::<N>(j_i, &head(zc)));
        }
        for j in 0..i {
            let cij = tab.c_coupling[i][j] / h;
            if cij != 0.0 {
                for (x, v) in tr.iter_mut().zip(&u_done[j * m + N..(j + 1) * m]) {
                    *x += cij * v;
                }
            }
        }
        let dj = &out.dj[..N * N];
        let ui = &mut u_rest[N..m];
        for ((uc, rc), z0c) in ui
            .chunks_exact_mut(N)
            .zip(tr.chunks_exact(N))
            .zip(start.z0[N..m].chunks_exact(N))
        {
            let mut x = mat_vec_sized::<N>(dj, &head(z0c));
            for (xi, r) in x.iter_mut().zip(rc) {
                *xi += r;
            }
            a.lu.solve(&mut x);
            uc.copy_from_slice(&x);
        }
    }
    stats.linear_solves += 1 + k as u64;
}

#[inline(never)]
fn accept_kernel<const N: usize, C: Coefficients>(
    coefficients: C,
    u: &[f64],
    dense: &mut [f64],
    z_new: &[f64],
    z: &mut [f64],
) {
    let m = z.len();
    if m == N {
        z[..N].copy_from_slice(&z_new[..N]);
    } else {
        z.copy_from_slice(z_new);
    }
    let tab = coefficients.tableau();
    for (r, row) in tab.dense.iter().enumerate() {
        let mut kr = [0.0; N];
        for (j, &hj) in row.iter().enumerate().take(tab.stages) {
            let uj: [f64; N] = head(&u[j * m..]);
            for (x, v) in kr.iter_mut().zip(&uj) {
                *x += hj * v;
            }
        }
        dense[r * N..(r + 1) * N].copy_from_slice(&kr);
    }
}
