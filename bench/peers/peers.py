"""Peer comparison for hybridsim (run by bench/peers/run.sh; not in CI).

Hybrid pendulum, paper Eqs 24-25 (SPEC section 2) at the baseline
(Lc=0.6, Lp=0.4, gamma=0.1, Ma=0.5, gamma_a=25, Ka=12.5, Kp=10, Ki=3, Omega=1),
mu_bar = 0.7 (periodic), from rest. State (thc, thc', thp, thp', thp'').

1. check the RHS against `hybridsim simulate` (CSV, tol 1e-12, tau <= 50);
2. reference: hybridsim Rodas5P at 1e-12, cross-checked with scipy ode('dop853') at 1e-12;
3. work-precision on tau in [0, T]: error = max over integer tau of the largest
   |delta| in (thc, thc', thp, thp'); wall time (best of REPS) of each peer;
4. Lyapunov spectrum: jitcode_lyap and SUNDIALS CVODE (BDF) on the variational equations
   vs hybridsim lyapunov_spectrum, transient 500, horizon 1e4.

Peers: SciPy (numba-njit RHS and analytic Jacobian), JiTCODE (C RHS), SUNDIALS CVODE
through scikit-sundae (BDF, dense LU, the same njit RHS and Jacobian) and the Rust
crate diffsol (bench/peers/diffsol, BDF / TR-BDF2 / ESDIRK34, analytic Jacobian).
"""
import argparse, json, math, os, platform, subprocess, sys, time
import numpy as np

Lc, gam, Ma, ga, Ka, Kp, Ki, Om = 0.6, 0.1, 0.5, 25.0, 12.5, 10.0, 3.0, 1.0
MU = 0.7
Lp = 1 - Lc
A = Lc**3 / 3
B = Lp**3 / 3 + Lc * Lp
GC = Lc**2 / 2
GP = Lp * Lc + Lp**2 / 2
C1 = Ka * Kp + ga * Ki
P2 = ga * (1 + Kp)
P1 = Ka * (1 + Kp) + ga * Ki
P0 = Ka * Ki
Y0 = np.zeros(5)


def rhs_py(t, x, out):
    thc, wc, thp, wp, ap = x[0], x[1], x[2], x[3], x[4]
    mu = MU * math.cos(Om * t)
    acc = (mu - B * ap - gam * wc - GC * math.sin(thc) - GP * math.sin(thp)) / A
    out[0] = wc
    out[1] = acc
    out[2] = wp
    out[3] = ap
    out[4] = (ga * Kp * acc + C1 * wc + Ka * Ki * thc - P2 * ap - P1 * wp - P0 * thp) / Ma


def jac_py(t, x, J):
    # d acc / dx
    da = np.array([-GC * math.cos(x[0]) / A, -gam / A, -GP * math.cos(x[2]) / A, 0.0, -B / A])
    J[:] = 0.0
    J[0, 1] = 1.0
    J[1, :] = da
    J[2, 3] = 1.0
    J[3, 4] = 1.0
    J[4, :] = ga * Kp * da / Ma
    J[4, 0] += Ka * Ki / Ma
    J[4, 1] += C1 / Ma
    J[4, 2] += -P0 / Ma
    J[4, 3] += -P1 / Ma
    J[4, 4] += -P2 / Ma


try:
    import numba
    rhs_nb = numba.njit(cache=True)(rhs_py)
    jac_nb = numba.njit(cache=True)(jac_py)
    HAVE_NUMBA = True
except Exception as e:  # pragma: no cover
    print("numba unavailable:", e, file=sys.stderr)
    rhs_nb, jac_nb, HAVE_NUMBA = rhs_py, jac_py, False


def f(t, x):
    out = np.empty(5)
    rhs_nb(t, x, out)
    return out


def jac(t, x):
    J = np.empty((5, 5))
    jac_nb(t, x, J)
    return J


def jac_cvode_py(t, x, xp, J):
    jac_nb(t, x, J)


def var_rhs_py(t, z, out):
    """Variational equations: z = (x, Q) with Q[i, j] = z[5 + 5 j + i];
    x' = f(x), Q' = J(x) Q (the tangent flow of x' = f, Oseledets/Benettin)."""
    rhs_nb(t, z[:5], out[:5])
    J = np.empty((5, 5))
    jac_nb(t, z[:5], J)
    for j in range(5):
        for i in range(5):
            acc = 0.0
            for l in range(5):
                acc += J[i, l] * z[5 + 5 * j + l]
            out[5 + 5 * j + i] = acc


def var_jac_py(t, z, zp, JJ):
    """Exact Jacobian of var_rhs: [[J, 0], [d(J Q)/dx, I (x) J]]. The only x-dependent
    entries of J are d acc/d thc = -GC cos(thc)/A and d acc/d thp = -GP cos(thp)/A (row 1,
    and row 4 times ga Kp / Ma); their x-derivatives GC sin(thc)/A, GP sin(thp)/A."""
    J = np.empty((5, 5))
    jac_nb(t, z[:5], J)
    JJ[:, :] = 0.0
    JJ[:5, :5] = J
    d0 = GC * math.sin(z[0]) / A
    d2 = GP * math.sin(z[2]) / A
    for j in range(5):
        base = 5 + 5 * j
        JJ[base:base + 5, base:base + 5] = J
        # d (J Q)_{1j} / d thc = d0 Q_0j, / d thp = d2 Q_2j
        JJ[base + 1, 0] = d0 * z[base + 0]
        JJ[base + 1, 2] = d2 * z[base + 2]
        JJ[base + 4, 0] = ga * Kp * d0 * z[base + 0] / Ma
        JJ[base + 4, 2] = ga * Kp * d2 * z[base + 2] / Ma


if HAVE_NUMBA:
    jac_cvode = numba.njit(cache=True)(jac_cvode_py)
    var_rhs = numba.njit(cache=True)(var_rhs_py)
    var_jac = numba.njit(cache=True)(var_jac_py)
else:  # pragma: no cover
    jac_cvode, var_rhs, var_jac = jac_cvode_py, var_rhs_py, var_jac_py

# compile the numba functions before anything is timed
f(0.0, Y0)
jac(0.0, Y0)


def err(samples, ref):
    return float(np.max(np.abs(np.asarray(samples)[:, :4] - ref[:, :4])))


def hs_traj(root, solver, tol, T, reps):
    exe = os.path.join(root, "target/release/examples/peer_timing")
    out = subprocess.run([exe, "traj", solver, repr(tol), repr(T), str(reps)],
                         check=True, capture_output=True, text=True).stdout
    d = json.loads(out)
    return np.array(d["samples"]), d["seconds"], d["accepted"]


HS_LABELS = {"stiff": "hybridsim stiff (Rodas5P)", "exp": "hybridsim exp (exponential RK4)",
             "exprb": "hybridsim exprb (exponential Rosenbrock exprb43)"}


def hs_label(name):
    return HS_LABELS.get(name, f"hybridsim {name}")


def hs_solvers(root):
    """Every solver hybridsim has (`peer_timing solvers`, from the Solver enum)."""
    exe = os.path.join(root, "target/release/examples/peer_timing")
    return json.loads(subprocess.run([exe, "solvers"], check=True, capture_output=True,
                                     text=True).stdout)


def best_of(reps, fn):
    best, res = math.inf, None
    for _ in range(reps):
        s = time.perf_counter()
        res = fn()
        best = min(best, time.perf_counter() - s)
    return res, best


def scipy_solve_ivp(method, tol, times, use_jac):
    from scipy.integrate import solve_ivp
    kw = dict(jac=jac) if use_jac else {}
    r = solve_ivp(f, (0.0, times[-1]), Y0, method=method, t_eval=times, rtol=tol, atol=tol, **kw)
    assert r.success, r.message
    return r.y.T, r.nfev


def scipy_ode(name, tol, times, nsteps=10**9):
    from scipy.integrate import ode
    o = ode(f).set_integrator(name, rtol=tol, atol=tol, nsteps=nsteps)
    o.set_initial_value(Y0, 0.0)
    out = [Y0.copy()]
    for t in times[1:]:
        out.append(o.integrate(t).copy())
        assert o.successful()
    return np.array(out), None


def cvode_traj(tol, times):
    """SUNDIALS CVODE (scikit-sundae): BDF orders 1-5, Newton with dense LU on the analytic
    Jacobian, output at `times` by CVODE's own interpolation (CVode in normal mode)."""
    from sksundae.cvode import CVODE
    s = CVODE(rhs_nb, method="BDF", rtol=tol, atol=tol, jacfn=jac_cvode, linsolver="dense",
              max_num_steps=10**7)
    r = s.solve(times, Y0)
    assert r.success, r.message
    return r.y


def cvode_lyap(tol, transient, horizon, dt=1.0, blocks=20):
    """Lyapunov spectrum with CVODE (BDF, exact 30 x 30 Jacobian) on the variational
    equations: state + 5 x 5 tangent from Q = I at tau = 0, integrated to the next multiple
    of dt, then Q = QR (Householder, numpy), R's log |diagonal| accumulated after the
    transient, CVODE re-initialised from (x, Q) (the tangent jumps). Same intervals as
    hybridsim's lyapunov_spectrum (dt = 1, transient integrated with every column)."""
    from sksundae.cvode import CVODE
    s = CVODE(var_rhs, method="BDF", rtol=tol, atol=tol, jacfn=var_jac, linsolver="dense",
              max_num_steps=10**7)
    z = np.concatenate([Y0, np.eye(5).reshape(-1)])  # identity: column-major = row-major
    n_tr = int(round(transient / dt))
    n = n_tr + int(round(horizon / dt))
    logs = np.empty((n - n_tr, 5))
    t = 0.0
    for k in range(n):
        s.init_step(t, z)
        t1 = (k + 1) * dt
        r = s.step(t1, tstop=t1)
        assert r.success, r.message
        z = np.array(r.y, dtype=float)
        Q = z[5:].reshape(5, 5).T  # Q[i, j] = z[5 + 5 j + i]
        q, R = np.linalg.qr(Q)
        sign = np.sign(np.diag(R))
        q = q * sign
        if k >= n_tr:
            logs[k - n_tr] = np.log(np.abs(np.diag(R))) / dt
        z[5:] = q.T.reshape(-1)
        t = t1
    blk = np.array([b.mean(axis=0) for b in np.array_split(logs, blocks)])
    return logs.mean(axis=0), blk.std(axis=0, ddof=1) / math.sqrt(blocks)


def diffsol_traj(root, method, tol, T, reps):
    exe = os.path.join(root, "bench/peers/diffsol/target/release/peer-diffsol")
    out = subprocess.run([exe, "traj", method, repr(tol), repr(T), str(reps)],
                         check=True, capture_output=True, text=True).stdout
    d = json.loads(out)
    return np.array(d["samples"]), d["seconds"]


def jitcode_traj_factory(tol):
    """jitcode: symbolic RHS compiled to C; integrators from scipy."""
    from jitcode import jitcode, y, t
    import symengine as se
    acc = (MU * se.cos(Om * t) - B * y(4) - gam * y(1) - GC * se.sin(y(0)) - GP * se.sin(y(2))) / A
    rhs = [y(1), acc, y(3), y(4),
           (ga * Kp * acc + C1 * y(1) + Ka * Ki * y(0) - P2 * y(4) - P1 * y(3) - P0 * y(2)) / Ma]
    return rhs


def main():
    ap_ = argparse.ArgumentParser()
    ap_.add_argument("--root", default=".")
    ap_.add_argument("--T", type=float, default=100.0, help="accuracy/work horizon")
    ap_.add_argument("--tols", default="1e-5,1e-6,1e-7,1e-8,1e-9")
    ap_.add_argument("--reps", type=int, default=2)
    ap_.add_argument("--lsoda-extra-tols", default="1e-10,1e-11,1e-12",
                     help="extra tolerances for the LSODA, CVODE and diffsol BDF/ESDIRK34 peers and "
                          "hybridsim exp (their error lags tol by ~100x)")
    ap_.add_argument("--lyap-horizon", type=float, default=1e4)
    ap_.add_argument("--skip-lyap", action="store_true")
    ap_.add_argument("--skip-wp", action="store_true", help="skip the work-precision part")
    ap_.add_argument("--skip", default="", help="comma list of peers to skip")
    ap_.add_argument("--json", default="bench/peers/results.json")
    a = ap_.parse_args()
    root = a.root
    tols = [float(s) for s in a.tols.split(",")]
    skip = set(a.skip.split(",")) if a.skip else set()
    res = {"T": a.T, "tols": tols, "reps": a.reps}
    load_start = os.getloadavg()

    # 1. RHS check against hybridsim's CSV.
    exe = os.path.join(root, "target/release/hybridsim")
    csv = subprocess.run([exe, "simulate", "--system", "hybrid", "--mu-bar", "0.7", "--t-end", "50",
                          "--dt-out", "1", "--rtol", "1e-12", "--atol", "1e-12"],
                         check=True, capture_output=True, text=True).stdout
    rows = np.array([[float(v) for v in l.split(",")] for l in csv.splitlines()
                     if l and not l.startswith("#") and not l.startswith("tau")])
    t50 = rows[:, 0]
    mine, _ = scipy_ode("dop853", 1e-12, t50)
    res["rhs_check_max_diff_tau50"] = float(np.max(np.abs(mine - rows[:, 1:])))
    print("RHS check (scipy dop853 1e-12 vs hybridsim CSV, tau<=50): max |diff| =",
          res["rhs_check_max_diff_tau50"], flush=True)

    # 2. reference.
    times = np.arange(0.0, a.T + 0.5, 1.0)
    ref, ref_s, ref_steps = hs_traj(root, "stiff", 1e-12, a.T, 1)
    s = time.perf_counter()
    chk, _ = scipy_ode("dop853", 1e-12, times)
    res["reference"] = {"hybridsim_stiff_1e-12_seconds": ref_s,
                        "scipy_dop853_1e-12_seconds": time.perf_counter() - s,
                        "disagreement": err(chk, ref)}
    print("reference: hybridsim stiff 1e-12 vs scipy dop853 1e-12: max diff",
          res["reference"]["disagreement"], flush=True)

    # 3. work-precision.
    peers = {hs_label(n): (lambda n: lambda tol: hs_traj(root, n, tol, a.T, a.reps)[:2])(n)
             for n in hs_solvers(root)}
    peers.update({
        "scipy solve_ivp RK45": lambda tol: best_of(a.reps, lambda: scipy_solve_ivp("RK45", tol, times, False)[0]),
        "scipy solve_ivp Radau (jac)": lambda tol: best_of(a.reps, lambda: scipy_solve_ivp("Radau", tol, times, True)[0]),
        "scipy solve_ivp LSODA (jac)": lambda tol: best_of(a.reps, lambda: scipy_solve_ivp("LSODA", tol, times, True)[0]),
        "scipy ode dopri5": lambda tol: best_of(a.reps, lambda: scipy_ode("dopri5", tol, times)[0]),
    })
    try:
        cvode_traj(1e-5, times[:3])  # compile the njit functions for CVODE's read-only arrays
        peers["SUNDIALS CVODE BDF (jac)"] = lambda tol: best_of(a.reps, lambda: cvode_traj(tol, times))
    except Exception as e:
        print("CVODE (scikit-sundae) unavailable:", e, file=sys.stderr)
    dexe = os.path.join(root, "bench/peers/diffsol/target/release/peer-diffsol")
    if os.path.exists(dexe):
        with open(os.path.join(os.path.dirname(a.json) or ".", "hybridsim-tau50.csv"), "w") as fh:
            fh.write(csv)
        chk_d = json.loads(subprocess.run([dexe, "check", fh.name], check=True,
                                          capture_output=True, text=True).stdout)
        os.remove(fh.name)
        res["diffsol_rhs_check_max_diff_tau50"] = chk_d["rhs_check_max_diff_tau50"]
        print("RHS check (diffsol TSIT45 1e-12 vs hybridsim CSV, tau<=50): max |diff| =",
              res["diffsol_rhs_check_max_diff_tau50"], flush=True)
        for m, label in [("bdf", "diffsol BDF (jac)"), ("esdirk34", "diffsol ESDIRK34 (jac)"),
                         ("tr_bdf2", "diffsol TR-BDF2 (jac)")]:
            peers[label] = (lambda m: lambda tol: diffsol_traj(root, m, tol, a.T, a.reps))(m)
    else:
        print("diffsol peer not built (bench/peers/diffsol); left out", file=sys.stderr)
    try:
        from jitcode import jitcode
        rhs_sym = jitcode_traj_factory(None)
        s = time.perf_counter()
        J = jitcode(rhs_sym, verbose=False)
        J.compile_C()
        res["jitcode_compile_seconds"] = time.perf_counter() - s

        def jit_run(name, tol):
            def go():
                J.set_integrator(name, rtol=tol, atol=tol, **({"nsteps": 10**9} if name in ("dopri5", "dop853", "lsoda") else {}))
                J.set_initial_value(Y0, 0.0)
                out = [Y0.copy()]
                for tt in times[1:]:
                    out.append(np.array(J.integrate(tt)))
                return np.array(out)
            return best_of(a.reps, go)
        peers["jitcode (C RHS) + ode dopri5"] = lambda tol: jit_run("dopri5", tol)
        peers["jitcode (C RHS) + ode lsoda"] = lambda tol: jit_run("lsoda", tol)
    except Exception as e:
        print("jitcode trajectories unavailable:", e, file=sys.stderr)
    wp = {}
    for name, fn in peers.items():
        if name in skip or a.skip_wp:
            continue
        wp[name] = []
        # codes whose error runs ~100x above tol here get the extra tolerances
        # (TR-BDF2, order 2, would take minutes at 1e-12)
        lagging = any(k in name for k in ("lsoda", "LSODA", "hybridsim exp (", "CVODE", "diffsol BDF",
                                          "ESDIRK34"))
        extra = [float(x) for x in a.lsoda_extra_tols.split(",") if x] if lagging else []
        if "ESDIRK34" in name:  # its error stops falling below tol 1e-11 (8 s at 1e-12, tau <= 1000)
            extra = [t for t in extra if t >= 1e-11]
        for tol in tols + extra:
            try:
                samples, secs = fn(tol)
                e = err(samples, ref)
            except Exception as ex:
                print(f"{name} tol {tol}: FAILED {ex}", flush=True)
                continue
            wp[name].append({"tol": tol, "err": e, "seconds": secs})
            print(f"{name:32s} tol {tol:.0e}  err {e:.2e}  {secs*1e3:9.1f} ms", flush=True)
    res["work_precision"] = wp

    # 4. Lyapunov.
    if not a.skip_lyap:
        ly = {}
        exe = os.path.join(root, "target/release/examples/peer_timing")
        # DP5 is stability-limited by the -2365 mode: minutes on tau = 1e4, left out.
        for solver in [n for n in hs_solvers(root) if n != "dp5"]:
            label = f"hybridsim {solver}"
            out = subprocess.run([exe, "lyap", solver, "1e-7", "500", repr(a.lyap_horizon)],
                                 check=True, capture_output=True, text=True).stdout
            ly[label] = json.loads(out)
            print(label, "lyapunov:", ly[label], flush=True)
        try:
            cvode_lyap(1e-7, 1.0, 20.0)  # compile
            s = time.perf_counter()
            ex, se = cvode_lyap(1e-7, 500.0, a.lyap_horizon)
            secs = time.perf_counter() - s
            ly["SUNDIALS CVODE BDF variational"] = {"seconds": secs, "exponents": ex.tolist(),
                                                    "stderr": se.tolist()}
            print("CVODE lyapunov:", ly["SUNDIALS CVODE BDF variational"], flush=True)
        except Exception as e:
            print("CVODE (scikit-sundae) Lyapunov unavailable:", e, file=sys.stderr)
        try:
            from jitcode import jitcode_lyap
            s = time.perf_counter()
            L = jitcode_lyap(jitcode_traj_factory(None), n_lyap=5, verbose=False)
            L.compile_C()
            comp = time.perf_counter() - s
            L.set_integrator("dopri5", rtol=1e-7, atol=1e-7)
            L.set_initial_value(Y0, 0.0)
            s = time.perf_counter()
            for tt in np.arange(1.0, 500.5, 1.0):
                L.integrate(tt)
            lyaps = []
            for tt in np.arange(501.0, 500.0 + a.lyap_horizon + 0.5, 1.0):
                lyaps.append(L.integrate(tt)[1])
            secs = time.perf_counter() - s
            lyaps = np.array(lyaps)
            nb = 20
            blocks = np.array([b.mean(axis=0) for b in np.array_split(lyaps, nb)])
            ly["jitcode_lyap dopri5"] = {"seconds": secs, "compile_seconds": comp,
                                         "exponents": lyaps.mean(axis=0).tolist(),
                                         "stderr": (blocks.std(axis=0, ddof=1) / math.sqrt(nb)).tolist()}
            print("jitcode_lyap:", ly["jitcode_lyap dopri5"], flush=True)
        except Exception as e:
            print("jitcode_lyap unavailable:", e, file=sys.stderr)
        res["lyapunov"] = ly

    res["machine"] = {"nproc": os.cpu_count(), "platform": platform.platform(),
                      "python": sys.version.split()[0],
                      "loadavg_start": list(load_start), "loadavg_end": list(os.getloadavg())}
    with open(a.json, "w") as fh:
        json.dump(res, fh, indent=1)


if __name__ == "__main__":
    main()
