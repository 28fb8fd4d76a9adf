#!/usr/bin/env bash
# Peer comparison (on demand, not in CI):  bench/peers/run.sh
# Creates a venv in bench/peers/.venv, installs the peers (a package that fails
# to install is reported and left out), builds hybridsim's release binary, the
# peer_timing and reference_floor examples and the diffsol peer (its own crate,
# bench/peers/diffsol; a failing build is reported and left out), runs peers.py
# (work-precision on tau <= 1000 and tau <= 100, Lyapunov spectra) and writes
# bench/peers/RESULTS.md (with bench/peers/summary.md, hand-written, on top).
# Takes 15-20 minutes on 2 cores; run it on an otherwise idle machine.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="$here/.venv"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install -q --upgrade pip || true
for pkg in scipy numba numbalsoda sympy jitcode scikit-sundae; do
  "$venv/bin/pip" install -q "$pkg" || echo "WARNING: pip install $pkg failed; continuing without it" >&2
done
(cd "$root" && cargo build --release -j 2 --bin hybridsim --example peer_timing --example reference_floor)
diffsol_exe="$here/diffsol/target/release/peer-diffsol"
rm -f "$diffsol_exe"
(cd "$here/diffsol" && cargo build --release -j 2) \
  || echo "WARNING: the diffsol peer (bench/peers/diffsol) did not build; continuing without it" >&2
cd "$root"
target/release/examples/reference_floor json > "$here/results-floor.json"
py="$venv/bin/python"
# RK45 (pure-Python steps, stability-limited) is only run on the short horizon.
"$py" "$here/peers.py" --T 1000 --reps 2 --skip-lyap --skip "scipy solve_ivp RK45" --json "$here/results-T1000.json"
"$py" "$here/peers.py" --T 100 --reps 3 --skip-lyap --json "$here/results-T100.json"
"$py" "$here/peers.py" --skip-wp --json "$here/results-lyap.json"
"$py" "$here/report.py" --command "bench/peers/run.sh" --notes-file "$here/summary.md"
