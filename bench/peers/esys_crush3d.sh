#!/bin/sh
# bench/peers/esys_crush3d.sh - examples/crush3d's bonded core in Esys-Particle
# (3D), side by side with dem.h on the same spheres, bonds and loading, while
# the core is intact (POSIX sh; run from anywhere; NOT part of make bench: the
# packing alone takes minutes at 20,000 spheres).
#   sh bench/peers/esys_crush3d.sh [CRUSH3D_BINARY]
# Skips with a message (exit 0) when Esys-Particle is not installed. Without
# CRUSH3D_BINARY, examples/crush3d.c is built with ${CC:-cc} -std=c99 -O2 into
# a temporary directory. Settings (environment):
#   ESYS_N       spheres wanted in the core (crush3d --n; default 20000)
#   ESYS_STEPS   steps, about (default 200: crush3d's step that divides the time)
#   ESYS_SEED    crush3d --seed (default 1)
#   ESYS_KN, ESYS_R_MIN, ESYS_R_MAX, ESYS_DT_FRAC, ESYS_SPEED, ESYS_DAMPING
#                crush3d's --kn, --r-min, --r-max, --dt-frac, --speed, --damping
#                (default crush3d's 1e4, 0.5, 1, 0.15, 0.05, 0.7), passed to both codes
# Prints "# " lines and
#   bench: esys_crush3d_N<n> VALUE Mparticle-steps/s   (Esys-Particle, 1 worker)
#   bench: dem_crush3d_N<n> VALUE Mparticle-steps/s    (dem.h's dem_step3d alone)
#   bench: esys_vs_coaldiff3d_N<n> RATIO x             (Esys time / dem.h's, per sphere-step)
#
# THE SAME SCENE: crush3d builds the core (packing, cut, a bond per Laguerre
# face) and writes it with --write-geometry; bench/peers/esys_crush3d.py builds
# it in Esys with crush3d's stiffnesses, damping, step and platen speed. Both
# with unbreakable bonds (crush3d --tensile 1e12 --shear 1e12): intact
# throughout. dem.h's figure is the time in dem_step3d (crush3d's "mechanics"
# line), without the diffusion. One difference the codes impose: Esys'
# rotational bond (RotBondedInteraction) rests at r_i + r_j, dem.h's at the
# distance at bonding, and a bond per Laguerre face joins neighbours a gap
# apart, so Esys' core draws its gapped pairs together while dem.h's stays at
# rest until the platens reach it: the same spheres, bonds, contacts and
# neighbour search per step, not the same motion.
set -eu
cd "$(dirname "$0")/../.."
. bench/bench_util.sh
PATH=/usr/bin:$PATH
export PATH
if ! command -v esysparticle >/dev/null 2>&1 || ! command -v mpirun >/dev/null 2>&1; then
    echo "# esys_crush3d: Esys-Particle is not installed (esysparticle or mpirun missing; Debian: apt-get install -y esys-particle): skipped"
    exit 0
fi
out=$(mktemp -d "${TMPDIR:-/tmp}/coaldiff-esys3d.XXXXXX")
trap 'rm -rf "$out"' EXIT INT TERM
if [ $# -gt 0 ] && [ -f "$1" ] && [ -x "$1" ]; then
    bin=$1
else
    bin=$out/crush3d
    ${CC:-cc} -std=c99 -O2 -I. examples/crush3d.c -o "$bin" -lm
fi
n=${ESYS_N:-20000}
steps=${ESYS_STEPS:-200}
seed=${ESYS_SEED:-1}
OMPI_MCA_mpi_yield_when_idle=${ESYS_YIELD:-1}
export OMPI_MCA_mpi_yield_when_idle
# crush3d's options that set the step and the loading, passed to both codes
# (crush3d's defaults unless set): the end time of about $steps steps follows
# from them, dt_frac x dem_critical_dt3d, whose smallest value is the rotation
# of the smallest sphere, sqrt(I / (kn r^2 + kr)) with m = 4/3 pi r^3 (density 1),
# I = 2/5 m r^2, r = r_min and kr = 0.2 kn r_mean^2 (r_mean about (r_min + r_max) / 2;
# the translation, sqrt(m / kn), when it is smaller)
kn=${ESYS_KN:-1e4}
r_min=${ESYS_R_MIN:-0.5}
r_max=${ESYS_R_MAX:-1}
dt_frac=${ESYS_DT_FRAC:-0.15}
speed=${ESYS_SPEED:-0.05}
damping=${ESYS_DAMPING:-0.7}
t_end=$(awk -v s="$steps" -v kn="$kn" -v r="$r_min" -v R="$r_max" -v f="$dt_frac" 'BEGIN {
    m = 4 / 3 * 3.141592653589793 * r * r * r; rm = 0.5 * (r + R)
    a = sqrt(m / kn); b = sqrt(0.4 * m * r * r / (kn * r * r + 0.2 * kn * rm * rm))
    printf "%.6g", s * f * (a < b ? a : b) }')
common="--n $n --seed $seed --kn $kn --r-min $r_min --r-max $r_max --dt-frac $dt_frac --speed $speed --damping $damping --tensile 1e12 --shear 1e12 --vtk-every 1e5 --csv-every 1e5"
# crush3d's stderr (its progress and any refusal) kept, and shown on a failure
if ! "$bin" $common --t-end "$t_end" --out "$out/ours" >"$out/ours.log" 2>"$out/ours.err"; then
    echo "esys_crush3d: crush3d failed:" >&2; tail -n 5 "$out/ours.err" >&2; exit 1
fi
if ! "$bin" $common --write-geometry "$out/core.geo" 2>"$out/geo.err"; then
    echo "esys_crush3d: crush3d --write-geometry failed:" >&2; tail -n 5 "$out/geo.err" >&2; exit 1
fi
nsph=$(sed -n 's/^crush3d: \([0-9]*\) spheres.*/\1/p' "$out/ours.log")
dt=$(sed -n 's/^crush3d: dt \([0-9.eE+-]*\) .*/\1/p' "$out/ours.log")
nst=$(sed -n 's/^crush3d: dt .*), \([0-9]*\) steps;.*/\1/p' "$out/ours.log")
ours_ns=$(sed -n 's/^crush3d: mechanics [^,]*, \([0-9.eE+-]*\) ns per sphere-step;.*/\1/p' "$out/ours.log")
ours_cpu=$(sed -n 's/^crush3d: mechanics .*CPU [0-9.]* s, \([0-9.eE+-]*\) ns per sphere-step).*/\1/p' "$out/ours.log")
grep -E '^crush3d: [0-9]+ spheres|^crush3d: mechanics|^crush3d: [0-9]+ steps' "$out/ours.log" | sed 's/^/# /'
echo "# esys_crush3d: $(dpkg-query -W -f='esys-particle ${Version}' esys-particle 2>/dev/null || echo esys-particle), mpirun -np 2 (1 master + 1 worker), $nst steps of dt $dt"
if ! ESYS_GEOMETRY=$out/core.geo ESYS_DT=$dt ESYS_STEPS=$nst ESYS_KN=$kn ESYS_SPEED=$speed ESYS_DAMPING=$damping mpirun --allow-run-as-root -np 2 esysparticle \
    bench/peers/esys_crush3d.py >"$out/esys.log" 2>&1; then
    echo "# esys_crush3d: Esys-Particle failed (log follows)"; sed 's/^/#   /' "$out/esys.log" | tail -20; exit 1
fi
grep '^# esys' "$out/esys.log" || true
line=$(grep '^esys: ' "$out/esys.log")
secs=$(echo "$line" | sed 's/.*seconds=\([0-9.eE+-]*\).*/\1/')
wcpu=$(echo "$line" | sed 's/.*worker_cpu=\([0-9.eE+-]*\).*/\1/')
awk -v n="$nsph" -v s="$nst" -v t="$secs" -v c="$wcpu" -v o="$ours_ns" 'BEGIN {
    printf "# esys_crush3d_N%s: run() %.2f s wall, worker CPU %.2f s: %.1f ns per sphere-step wall, %.1f CPU; dem.h %.1f ns\n",
        n, t, c, t / (n * s) * 1e9, c / (n * s) * 1e9, o }'
bench_line "esys_crush3d_N$nsph" "$(awk -v n="$nsph" -v s="$nst" -v t="$secs" 'BEGIN { printf "%.4f", n * s / t / 1e6 }')" Mparticle-steps/s
bench_line "dem_crush3d_N$nsph" "$(awk -v o="$ours_ns" 'BEGIN { printf "%.4f", 1e3 / o }')" Mparticle-steps/s
bench_line "esys_vs_coaldiff3d_N$nsph" "$(awk -v n="$nsph" -v s="$nst" -v t="$secs" -v o="$ours_ns" 'BEGIN { printf "%.2f", t / (n * s) * 1e9 / o }')" x
awk -v n="$nsph" -v s="$nst" -v c="$wcpu" -v o="$ours_cpu" 'BEGIN { if (c > 0 && o > 0)
    printf "# esys_vs_coaldiff3d_N%s_cpu: CPU time per sphere-step: Esys worker %.1f ns (its MPI waiting included), dem.h %.1f ns: %.1f x\n", n, c / (n * s) * 1e9, o, c / (n * s) * 1e9 / o }'
