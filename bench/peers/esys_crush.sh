#!/bin/sh
# bench/peers/esys_crush.sh - bench_dem.c's crushing scene in Esys-Particle,
# side by side with dem.h in one run (POSIX sh; run from anywhere).
#   sh bench/peers/esys_crush.sh [BENCH_DEM_BINARY]
# Skips with a message (exit 0) when Esys-Particle is not installed
# (Debian: apt-get install -y esys-particle). Without BENCH_DEM_BINARY,
# bench/bench_dem.c is built with ${CC:-cc} -std=c99 ${CFLAGS:--O2} into a
# temporary directory. Settings (environment):
#   ESYS_SIZES    "rows:cols:steps ..." (default "68:30:1000 215:95:100":
#                 2006 disks, the paper's sample, and 20318 disks)
#   ESYS_REPEATS  runs per size, the median is reported (default 3)
# About 20 s on an idle 2-core machine (up to a minute when it is shared).
# Prints "bench:" and "# " lines only (bench/bench_util.sh's bench_line: each
# figure is appended to $BENCH_CSV when it is set; the bench_dem runs inside
# write none of their own):
#   bench: esys_crush_N<n> VALUE Mparticle-steps/s        (Esys-Particle, 1 worker)
#   bench: dem_crush_N<n> VALUE Mparticle-steps/s         (dem.h, same scene and steps)
#   bench: dem_crush_N<n>_diffusion VALUE Mparticle-steps/s  (with coaldiff.h on the bonds)
#   bench: esys_vs_coaldiff_N<n> RATIO x                  (Esys time / ours, per particle-step)
#
# THE SAME SCENE: bench/peers/esys_crush.py builds dem_hex_build's sample and
# bonds with bench_dem.c's parameters; its roof force after 400 .. 2000 steps
# matches dem.h's to 0.2 % (ESYS_CHECK=1 there, --check in bench_dem), and no
# bond breaks in dem.h's run over those steps: the sample is intact throughout
# the timed steps, as the issue asks.
#
# Esys-Particle's two processes busy-poll MPI by default: with other jobs on
# the 2 cores they slow down far more than dem.h's one process does, which
# inflates the ratio. The script therefore makes Open MPI yield when idle
# (ESYS_YIELD=0 restores the default) and warns when the Esys run times
# spread by > 20 % or its worker had a core for < 85 % of run(): trust
# figures from an idle machine. docs/PERFORMANCE.md has the measurements.
#
# WHAT THE TWO CODES DO PER STEP THAT DIFFERS
# - Processes: Esys runs a master (rank 0: this Python script, which calls
#   the wall-moving Runnable through Python every step and sends the wall
#   moves to the worker over MPI) and one worker (rank 1) that does all the
#   particle work; 2 processes on the 2 cores. dem.h is one thread, in-process.
# - Dimensionality: Esys is 3D code with 2D forced (force2dComputations):
#   Vec3 positions and forces, quaternion orientations, 3D rotational bonds
#   (normal, shear, torsion and bending, Wang et al. 2006) on every bond,
#   with the z parts projected out afterwards. dem.h's bond is the 2D
#   version of the same three-spring bond (no torsion), scalars throughout.
# - Organisation: Esys keeps particles in a sub-lattice with a grid and one
#   interaction group per interaction kind (bonds, friction, two walls, two
#   damping groups), each with its own pair list and force loop, and the
#   bonded pairs excluded from the friction group (createExclusion) when the
#   neighbour lists are updated. dem.h has one Verlet list (bonded pairs
#   listed and skipped while intact), one bond loop over struct-of-arrays
#   views, and the walls in the same contact loop.
# - Damping: Esys's viscous damping groups may iterate their velocity update
#   (up to maxIterations = 100 here); dem.h applies F -= gamma m v
#   explicitly in the force pass.
# - Each code uses its own explicit integrator; no field savers or output
#   in either during the timed steps.
set -eu
cd "$(dirname "$0")/../.."
. bench/bench_util.sh
PATH=/usr/bin:$PATH
export PATH
if ! command -v esysparticle >/dev/null 2>&1 || ! command -v mpirun >/dev/null 2>&1; then
    echo "# esys_crush: Esys-Particle is not installed (esysparticle or mpirun missing; Debian: apt-get install -y esys-particle): skipped"
    exit 0
fi
if ! /usr/bin/python3 -c 'import esys.lsm' >/dev/null 2>&1; then
    echo "# esys_crush: Esys-Particle's Python module esys.lsm does not import in /usr/bin/python3: skipped"
    exit 0
fi
out=$(mktemp -d "${TMPDIR:-/tmp}/coaldiff-esys.XXXXXX")
trap 'rm -rf "$out"' EXIT INT TERM
if [ $# -gt 0 ] && [ -f "$1" ] && [ -x "$1" ]; then
    bin=$1
else
    bin=$out/bench_dem
    bench_cc "$bin" bench/bench_dem.c
fi
sizes=${ESYS_SIZES:-"68:30:1000 215:95:100"}
repeats=${ESYS_REPEATS:-3}
# Both Esys ranks busy-poll MPI by default; on 2 shared cores that spinning
# competes with the worker and with other jobs. Yielding when idle is Open
# MPI's advice for oversubscribed nodes; ESYS_YIELD=0 restores the default.
OMPI_MCA_mpi_yield_when_idle=${ESYS_YIELD:-1}
export OMPI_MCA_mpi_yield_when_idle
echo "# esys_crush: $(dpkg-query -W -f='esys-particle ${Version}' esys-particle 2>/dev/null || echo esys-particle), mpirun -np 2 (1 master + 1 worker), mpi_yield_when_idle=$OMPI_MCA_mpi_yield_when_idle; dem.h: $bin; medians of $repeats runs"
# median and minimum of the numbers on stdin, one a line
stats() { sort -g | awk '{ v[NR] = $1 } END { m = NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2; print m, v[1] }'; }
# One size: the Esys run and the dem.h run alternate, so that both see the
# same load from other jobs; medians over the repeats.
for size in $sizes; do
    rows=${size%%:*}
    rest=${size#*:}
    cols=${rest%%:*}
    steps=${rest#*:}
    : >"$out/secs"
    : >"$out/wcpu"
    : >"$out/ours"
    : >"$out/oursd"
    secs=""
    n=""
    r=0
    while [ "$r" -lt "$repeats" ]; do
        r=$((r + 1))
        if ! ESYS_ROWS=$rows ESYS_COLS=$cols ESYS_STEPS=$steps \
            mpirun --allow-run-as-root -np 2 esysparticle bench/peers/esys_crush.py >"$out/esys.log" 2>&1; then
            echo "# esys_crush: Esys-Particle failed on $rows x $cols (log follows)"
            sed 's/^/#   /' "$out/esys.log" | tail -20
            exit 1
        fi
        line=$(grep '^esys: ' "$out/esys.log" || true)
        [ -n "$line" ] || { echo "# esys_crush: no timing from Esys-Particle"; exit 1; }
        if [ "$r" -eq 1 ]; then grep '^# esys' "$out/esys.log" || true; fi
        n=$(echo "$line" | sed 's/.*n=\([0-9]*\).*/\1/')
        t=$(echo "$line" | sed 's/.*seconds=\([0-9.eE+-]*\).*/\1/')
        echo "$t" >>"$out/secs"
        echo "$line" | sed 's/.*worker_cpu=\([0-9.eE+-]*\).*/\1/' >>"$out/wcpu"
        secs="$secs $t"
        BENCH_CSV= "$bin" --rows "$rows" --cols "$cols" --steps "$steps" --repeats 1 >"$out/dem.log"
        if [ "$r" -eq 1 ]; then grep -E '^# dem_crush' "$out/dem.log" | grep -v 'best repeat' || true; fi
        grep -E "^bench: dem_crush_N$n " "$out/dem.log" | awk '{ print $3 }' >>"$out/ours"
        grep -E "^bench: dem_crush_N${n}_diffusion " "$out/dem.log" | awk '{ print $3 }' >>"$out/oursd"
    done
    set -- $(stats <"$out/secs")
    e_med=$1 e_min=$2
    set -- $(stats <"$out/wcpu")
    e_cpu=$1
    # dem.h's figures are rates: the median rate, and the best (largest)
    set -- $(stats <"$out/ours")
    o_med=$1
    o_best=$(sort -g "$out/ours" | tail -1)
    set -- $(stats <"$out/oursd")
    d_med=$1
    e_max=$(sort -g "$out/secs" | tail -1)
    # idle, the worker is on a core all through run() (CPU = wall time); with
    # other jobs on the 2 cores it is not, and its time per step then grows
    # far more than dem.h's single process does
    awk -v a="$e_max" -v b="$e_min" -v c="$e_cpu" -v t="$e_med" 'BEGIN { if (a > 1.2 * b || (c >= 0 && c < 0.85 * t))
        printf "# esys_crush: WARNING: other jobs are using the cores (Esys run times spread %.2fx; its worker had a core %.0f %% of run()): they slow its two busy-polling processes far more than dem.h'"'"'s one, so the ratio below is inflated\n", a / b, 100 * c / t }'
    esys_m=$(awk -v n="$n" -v s="$steps" -v t="$e_med" 'BEGIN { printf "%.4f", n * s / t / 1e6 }')
    awk -v n="$n" -v s="$steps" -v t="$e_med" -v b="$e_min" -v c="$e_cpu" -v secs="$secs" 'BEGIN {
        printf "# esys_crush_N%s: %s steps, run() wall seconds:%s; ns per particle-step: median %.1f, best %.1f; worker CPU in run() (median) %.1f ns per particle-step (it includes its MPI polling)\n",
            n, s, secs, t / (n * s) * 1e9, b / (n * s) * 1e9, c / (n * s) * 1e9 }'
    bench_line "esys_crush_N$n" "$esys_m" Mparticle-steps/s
    echo "# dem_crush_N$n: $steps steps per run, Mparticle-steps/s per run: $(tr '\n' ' ' <"$out/ours")(with diffusion: $(tr '\n' ' ' <"$out/oursd"| sed 's/ $//'))"
    bench_line "dem_crush_N$n" "$o_med" Mparticle-steps/s
    bench_line "dem_crush_N${n}_diffusion" "$d_med" Mparticle-steps/s
    awk -v e="$esys_m" -v o="$o_med" -v d="$d_med" -v n="$n" -v s="$steps" -v b="$e_min" -v ob="$o_best" 'BEGIN {
        printf "# esys_vs_coaldiff_N%s: Esys-Particle time per particle-step / dem.h mechanics, medians: %.1f x; with coaldiff diffusion on the bonds as well: %.1f x; best run of each: %.1f x; the issue aims for >= 10 x\n",
            n, o / e, d / e, ob * b / (n * s) * 1e6 }'
    bench_line "esys_vs_coaldiff_N$n" "$(awk -v e="$esys_m" -v o="$o_med" 'BEGIN { printf "%.2f", o / e }')" x
done
