#!/usr/bin/env bash
# Peer comparison (on demand, not in CI):  bench/peers/run.sh
# Creates a venv in bench/peers/.venv, installs the peers (a package that fails
# to install is reported and left out), builds hybridsim's release binary and
# the peer_timing example, runs peers.py (work-precision on tau <= 1000 and
# tau <= 100, Lyapunov spectra) and writes bench/peers/RESULTS.md.
# Takes about 10 minutes on 2 cores; run it on an otherwise idle machine.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="$here/.venv"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install -q --upgrade pip || true
for pkg in scipy numba numbalsoda sympy jitcode; do
  "$venv/bin/pip" install -q "$pkg" || echo "WARNING: pip install $pkg failed; continuing without it" >&2
done
(cd "$root" && cargo build --release --bin hybridsim --example peer_timing)
cd "$root"
py="$venv/bin/python"
# RK45 (pure-Python steps, stability-limited) is only run on the short horizon.
"$py" "$here/peers.py" --T 1000 --reps 2 --skip-lyap --skip "scipy solve_ivp RK45" --json "$here/results-T1000.json"
"$py" "$here/peers.py" --T 100 --reps 3 --skip-lyap --json "$here/results-T100.json"
"$py" "$here/peers.py" --skip-wp --json "$here/results-lyap.json"
"$py" "$here/report.py" --command "bench/peers/run.sh"
