"""Peer comparison for hybridsim (run by bench/peers/run.sh; not in CI).

Hybrid pendulum, paper Eqs 24-25 (SPEC section 2) at the baseline
(Lc=0.6, Lp=0.4, gamma=0.1, Ma=0.5, gamma_a=25, Ka=12.5, Kp=10, Ki=3, Omega=1),
mu_bar = 0.7 (periodic), from rest. State (thc, thc', thp, thp', thp'').

1. check the RHS against `hybridsim simulate` (CSV, tol 1e-12, tau <= 50);
2. reference: hybridsim Rodas5P at 1e-12, cross-checked with scipy ode('dop853') at 1e-12;
3. work-precision on tau in [0, T]: error = max over integer tau of the largest
   |delta| in (thc, thc', thp, thp'); wall time (best of REPS) of each peer;
4. Lyapunov spectrum: jitcode_lyap vs hybridsim lyapunov_spectrum (exp and stiff solvers),
   transient 500, horizon 1e4.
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
                     help="extra tolerances for the LSODA peers and hybridsim exp "
                          "(their error lags tol by ~100x)")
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
    peers = {
        "hybridsim stiff (Rodas5P)": lambda tol: hs_traj(root, "stiff", tol, a.T, a.reps)[:2],
        "hybridsim exp (exponential RK4)": lambda tol: hs_traj(root, "exp", tol, a.T, a.reps)[:2],
        "hybridsim dp5": lambda tol: hs_traj(root, "dp5", tol, a.T, a.reps)[:2],
        "scipy solve_ivp RK45": lambda tol: best_of(a.reps, lambda: scipy_solve_ivp("RK45", tol, times, False)[0]),
        "scipy solve_ivp Radau (jac)": lambda tol: best_of(a.reps, lambda: scipy_solve_ivp("Radau", tol, times, True)[0]),
        "scipy solve_ivp LSODA (jac)": lambda tol: best_of(a.reps, lambda: scipy_solve_ivp("LSODA", tol, times, True)[0]),
        "scipy ode dopri5": lambda tol: best_of(a.reps, lambda: scipy_ode("dopri5", tol, times)[0]),
    }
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
        lagging = "lsoda" in name.lower() or name.startswith("hybridsim exp")
        extra = [float(x) for x in a.lsoda_extra_tols.split(",") if x] if lagging else []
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
        for solver, label in [("exp", "hybridsim exp"), ("stiff", "hybridsim stiff")]:
            out = subprocess.run([exe, "lyap", solver, "1e-7", "500", repr(a.lyap_horizon)],
                                 check=True, capture_output=True, text=True).stdout
            ly[label] = json.loads(out)
            print(label, "lyapunov:", ly[label], flush=True)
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
                      "python": sys.version.split()[0]}
    with open(a.json, "w") as fh:
        json.dump(res, fh, indent=1)


if __name__ == "__main__":
    main()
