#!/usr/bin/env python3
"""Where the time goes: charge each `perf script` sample to the innermost
stack frame of a known kind (integrator, models, φ-functions, LU, QR,
section detection, correlation sums, tracking, L2 errors, plotting,
JSON/journal) and print the shares.

Usage (README "Performance"):
  perf record --call-graph dwarf,16384 -F 150 -o perf.data \
      target/release/hybridsim reproduce --quick --out /tmp/q
  perf script -i perf.data | python3 scripts/perf-breakdown.py
"""
import sys,re,collections
cats=[('tracking (J1–J3)',r'analysis::tracking'),('correlation sums',r'analysis::correlation'),
('plotting/PNG/SVG',r'output::plot|plotters|png|image::|deflate|miniz|ab_glyph|output::figures'),
('QR (Lyapunov)',r'qr_mgs|linalg::qr'),('classification',r'analysis::classify|detect_period'),
('L2 errors',r'analysis::norms'),('φ-functions',r'integrate::phi'),('LU',r'linalg::Lu'),
('RHS/Jacobian (models)',r'models::|System>::rhs|System>::jacobian|::rhs$|time_derivative'),
('integrator (other)',r'integrate::|linalg::mat_|step_with_trace'),
('section detection',r'analysis::poincare'),('lyapunov (other)',r'analysis::lyapunov'),
('JSON/journal',r'serde|checkpoint|journal'),('memcpy/alloc',r'memmove|memset|malloc|_int_free|alloc::')]
cnt=collections.Counter();tot=0
stack=[]
def flush():
    global tot
    if not stack: return
    tot+=1
    for fr in stack:
        for name,pat in cats:
            if re.search(pat,fr):
                cnt[name]+=1;return
    cnt['other ('+stack[0][:40]+')']+=1
for line in sys.stdin:
    if not line.strip():
        flush();stack=[];continue
    if line.startswith((' ','\t')):
        parts=line.strip().split(None,1)
        if len(parts)==2: stack.append(parts[1])
    else:
        stack=[]
flush()
for k,v in cnt.most_common(25): print('%6.2f%%  %s'%(100*v/tot,k))
print(tot,'samples')
