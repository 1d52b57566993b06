# esys_split.py - how much of Esys-Particle's worker time computes and how much waits,
# from a CPU-clock profile of bench/peers/esys_crush.sh (the shared machine's load makes
# the worker wait for its master far longer than on an idle one):
#   perf record -e cpu-clock -F 499 -o esys.perf -- sh bench/peers/esys_crush.sh build/bench_dem
#   perf script -i esys.perf -F pid,time,ip,sym,dso > esys.txt
#   python3 bench/peers/esys_split.py esys.txt [HZ]      (HZ: perf's -F, default 499)
# For each worker (an esysparticle process with CRotBondedInteraction::calcForces samples),
# in the order they ran: its samples between its first and last such sample (its
# stepping), those that wait (the kernel, libc but for malloc/free/mem*, Open MPI's
# libraries) and the seconds that compute. Divide those seconds by the run's
# particle-steps (disks x steps) for the worker's computing time per particle-step.
import collections
import re
import sys

hz = float(sys.argv[2]) if len(sys.argv) > 2 else 499.0
rows = []
with open(sys.argv[1]) as f:
    for line in f:
        m = re.match(r'\s*(\d+)\s+([\d.]+):\s+[0-9a-f]+\s+(.*?)\s+\((.*)\)\s*$', line)
        if m:
            rows.append((int(m.group(1)), float(m.group(2)), m.group(3), m.group(4)))
bonded = collections.defaultdict(list)
for pid, t, sym, dso in rows:
    if 'CRotBondedInteraction::calcForces' in sym:
        bonded[pid].append(t)
for pid in sorted(bonded, key=lambda p: min(bonded[p])):
    t0, t1 = min(bonded[pid]), max(bonded[pid])
    mine = [r for r in rows if r[0] == pid and t0 <= r[1] <= t1]
    wait = [r for r in mine if re.search(r'kernel|libc\.so|libopen-pal|libmpi|mca_|libevent', r[3])
            and not re.search(r'malloc|free|memcpy|memmove|memset', r[2])]
    print('worker %d: stepping %.2f s, %d samples (%.2f s), waiting %.1f %%, computing %.2f s'
          % (pid, t1 - t0, len(mine), len(mine) / hz, 100.0 * len(wait) / len(mine),
             (len(mine) - len(wait)) / hz))
