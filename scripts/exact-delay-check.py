#!/usr/bin/env python3
"""Independent check of the hybrid pendulum with an actuator delay (pure Python, no deps).

The paper's hybrid (SPEC §2: Eq. 24 for the computed piece; the servo loop
T0 = C G/(1 + C G) with the PI controller C = Kp + Ki/s and the spring-mass-damper
actuator G = (ga s + Ka)/(Ma s^2 + ga s + Ka)) driven by the command read td late,
r(t) = theta_c(t - td), written from the physics, not from hybridsim's realisations:

    e = r - theta_p,  u = Kp e + Ki I,  I' = e
    Ma theta_p'' = ga (u' - theta_p') + Ka (u - theta_p),  u' = Kp (r' - theta_p') + Ki e
    A theta_c'' = mu(t) - g theta_c' - (Lc^2/2) sin theta_c - (Lp Lc + Lp^2/2) sin theta_p - B theta_p''

with a history at rest at zero (theta_c = 0 for t <= 0, so r = r' = 0 for t <= td).
Two integrations, fixed-step RK4 (step h = td/M, so the delayed grid points are stored steps):

  (a) the delay exact, r(t - td) and r'(t - td) = theta_c'(t - td) from the stored steps by
      cubic Hermite interpolation (theta_c with theta_c', theta_c' with theta_c''): O(h^4);
  (b) the delay as a chain of N first-order lags (1 + s td/N)^-N (-> e^{-s td}, not a Padé
      approximant), all lag states zero at t = 0.

It then runs hybridsim (target/release/hybridsim) with --delay-model exact, the Padé
hybrid from its default (rigid) start, and the Padé hybrid from the zero state
(--hybrid-state 0,...,0, the Padé states of a command history at rest), and prints
max |difference| over (theta_c, omega_c, theta_p, omega_p) at t = 1, 2, 5, 10.

Usage: python3 scripts/exact-delay-check.py [--delay 0.02] [--steps-per-delay 100] [--lags 40]
"""
import argparse
import math
import os
import subprocess

LC, MU_BAR, OMEGA, GAMMA = 0.9, 0.7, 1.0, 0.1
MA, GA, KA, KP, KI = 0.5, 25.0, 12.5, 10.0, 3.0
LP = 1.0 - LC
A = LC**3 / 3.0
B = LP**3 / 3.0 + LC * LP
G0, G1 = LC * LC / 2.0, LP * LC + LP * LP / 2.0
TIMES = (1.0, 2.0, 5.0, 10.0)


def accelerations(t, x, r, rd):
    """(theta_c'', theta_p'', I') for state x = (tc, wc, tp, wp, I) and command r, r'."""
    tc, wc, tp, wp, integral = x
    e = r - tp
    u = KP * e + KI * integral
    du = KP * (rd - wp) + KI * e
    app = (GA * (du - wp) + KA * (u - tp)) / MA
    acc = (MU_BAR * math.cos(OMEGA * t) - GAMMA * wc - G0 * math.sin(tc) - G1 * math.sin(tp) - B * app) / A
    return acc, app, e


def rk4(f, t, x, h):
    k1 = f(t, x, 0)
    k2 = f(t + h / 2, [a + h / 2 * b for a, b in zip(x, k1)], 1)
    k3 = f(t + h / 2, [a + h / 2 * b for a, b in zip(x, k2)], 1)
    k4 = f(t + h, [a + h * b for a, b in zip(x, k3)], 2)
    return [a + h / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4)]


def exact_delay(td, m, t_end):
    """(a): method of steps, RK4, h = td/m, Hermite interpolation of the stored steps."""
    h = td / m
    steps = round(t_end / h)
    # stored (theta_c, theta_c', theta_c'') at grid k (k >= 0); before 0: zeros (history at rest)
    store = []
    x = [0.0] * 5
    out = {}

    def hist(k):
        return store[k] if k >= 0 else (0.0, 0.0, 0.0)

    def delayed(k, stage):
        # command at t_k + stage*h/2 - td = grid k - m + stage/2
        j = k - m
        if stage == 0:
            p = hist(j)
            return p[0], p[1]
        if stage == 2:
            p = hist(j + 1)
            return p[0], p[1]
        p0, p1 = hist(j), hist(j + 1)
        # cubic Hermite at the midpoint: (y0 + y1)/2 + h (y0' - y1')/8
        return (0.5 * (p0[0] + p1[0]) + h * (p0[1] - p1[1]) / 8,
                0.5 * (p0[1] + p1[1]) + h * (p0[2] - p1[2]) / 8)

    for k in range(steps + 1):
        t = k * h
        r, rd = delayed(k, 0)
        acc, _, _ = accelerations(t, x, r, rd)
        store.append((x[0], x[1], acc))
        for tt in TIMES:
            if abs(t - tt) < h / 2:
                out[tt] = tuple(x[:4])
        if k == steps:
            break

        def f(tau, y, stage, k=k):
            r, rd = delayed(k, stage)
            acc, app, e = accelerations(tau, y, r, rd)
            return [y[1], acc, y[3], app, e]

        x = rk4(f, t, x, h)
    return out


def lag_chain(td, n, h, t_end):
    """(b): the delay as n first-order lags, all at rest at t = 0, RK4 with step h."""
    rate = n / td
    steps = round(t_end / h)
    x = [0.0] * (5 + n)
    out = {}

    def f(tau, y, _stage):
        z = y[5:]
        r, rd = z[-1], rate * ((z[-2] if n > 1 else y[0]) - z[-1])
        acc, app, e = accelerations(tau, y[:5], r, rd)
        dz = [rate * ((z[i - 1] if i > 0 else y[0]) - z[i]) for i in range(n)]
        return [y[1], acc, y[3], app, e] + dz

    for k in range(steps + 1):
        t = k * h
        for tt in TIMES:
            if abs(t - tt) < h / 2:
                out[tt] = tuple(x[:4])
        if k < steps:
            x = rk4(f, t, x, h)
    return out


def hybridsim(root, args):
    exe = os.path.join(root, "target/release/hybridsim")
    base = ["simulate", "--system", "hybrid", "--l-c", str(LC), "--mu-bar", str(MU_BAR),
            "--t-end", "10", "--dt-out", "1", "--rtol", "1e-11", "--atol", "1e-11"]
    text = subprocess.run([exe] + base + args, check=True, capture_output=True, text=True).stdout
    rows = [list(map(float, line.split(",")[:5])) for line in text.splitlines()
            if line and line[0] not in "#t"]
    return {row[0]: tuple(row[1:5]) for row in rows if row[0] in TIMES}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--delay", type=float, default=0.02)
    ap.add_argument("--steps-per-delay", type=int, default=100)
    ap.add_argument("--lags", type=int, default=40)
    ap.add_argument("--pade-order", type=int, default=6)
    a = ap.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    td = a.delay
    ref = exact_delay(td, a.steps_per_delay, 10.0)
    half = exact_delay(td, a.steps_per_delay // 2, 10.0)
    lags = lag_chain(td, a.lags, min(td / a.steps_per_delay, 0.4 * td / a.lags), 10.0)
    delay = ["--delay", str(td)]
    zero = ",".join(["0"] * (5 + a.pade_order))
    runs = {
        "python RK4 exact delay, step h*2 (convergence)": half,
        f"python RK4 chain of {a.lags} lags": lags,
        "hybridsim --delay-model exact": hybridsim(root, delay + ["--delay-model", "exact"]),
        f"hybridsim Padé {a.pade_order}, default (rigid) start": hybridsim(root, delay + ["--pade-order", str(a.pade_order)]),
        f"hybridsim Padé {a.pade_order}, zero state": hybridsim(root, delay + ["--pade-order", str(a.pade_order), "--hybrid-state", zero]),
        "hybridsim no delay (the delay's own effect)": hybridsim(root, []),
    }
    print(f"td = {td}, Lc = {LC}, mu_bar = {MU_BAR}; reference: python RK4 exact delay, h = td/{a.steps_per_delay}")
    print("max |diff| over (theta_c, omega_c, theta_p, omega_p) vs the reference at t = " + ", ".join(f"{t:g}" for t in TIMES))
    for name, run in runs.items():
        diffs = [max(abs(p - q) for p, q in zip(run[t], ref[t])) for t in TIMES]
        print(f"  {name:55s} " + "  ".join(f"{d:8.1e}" for d in diffs))


if __name__ == "__main__":
    main()
