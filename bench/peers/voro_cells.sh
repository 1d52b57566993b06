#!/bin/sh
# bench/peers/voro_cells.sh - coaldiff.h's Laguerre cells against Voro++'s radical
# tessellation (voro++ -r) of the same random polydisperse sets (POSIX sh; run from
# anywhere).
#   sh bench/peers/voro_cells.sh
# Skips with a "# " line saying so (exit 0) when the voro++ binary is absent (Debian: apt-get install -y voro++). Builds bench/peers/voro_cells.c with
# ${CC:-cc} -std=c99 ${CFLAGS:--O2} -I. into a temporary directory.
# The sets (random sequential addition, radii uniform in [1/ratio, 1]):
#   3D  2000 spheres, packing fraction 0.30, ratio 2 and ratio 4, in a cube;
#   2D  3000 disks at z = 1/2 in a square slab of thickness 1 (voro++ sees a 3D set
#       whose radical cells are our 2D cells x [0, 1]), fraction 0.45, ratio 2 and 4.
# For each: the largest relative difference of the cell volumes and of the face areas
# (faces above 1e-3 of the mean), and both in units of voro++'s print resolution
# (6 significant digits: 1.00 is as close as its output can show), the faces voro++
# lists that we have not, and the time of each code (voro++: wall time of the run,
# file output included; ours: CPU time of pairs + cells).
# Prints "# " lines and, per set (D = 2 or 3, R = 2 or 4; bench/bench_util.sh's
# bench_line, appended to $BENCH_CSV when it is set):
#   bench: voro_Dd_1toR_volume_maxrel VALUE relative
#   bench: voro_Dd_1toR_face_maxrel VALUE relative
#   bench: voro_Dd_1toR_time_voro VALUE s        (voro++ -r, its file output included)
#   bench: voro_Dd_1toR_time_coaldiff VALUE s    (CPU time of pairs + cells)
# Exits 1 if a comparison exceeds the print resolution. About 10 s.
set -eu
cd "$(dirname "$0")/../.."
. bench/bench_util.sh
if ! command -v voro++ >/dev/null 2>&1; then
    echo "# voro_cells: voro++ is not installed (Debian: apt-get install -y voro++): skipped"
    exit 0
fi
out=$(mktemp -d "${TMPDIR:-/tmp}/coaldiff-voro.XXXXXX")
trap 'rm -rf "$out"' EXIT INT TERM
bench_cc "$out/voro_cells" bench/peers/voro_cells.c
echo "# $(voro++ --version 2>&1 | head -n 1)"
status=0
for set in "3 2000 0.30 2 11" "3 2000 0.30 4 12" "2 3000 0.45 2 13" "2 3000 0.45 4 14"; do
    # shellcheck disable=SC2086
    set -- $set
    dim=$1 n=$2 phi=$3 ratio=$4 seed=$5
    L=$("$out/voro_cells" gen${dim}d "$n" "$phi" "$ratio" "$seed" "$out/pts")
    zmax=$L
    [ "$dim" = 2 ] && zmax=1
    t0=$(date +%s.%N)
    voro++ -r -o -c "%i %v %s %n %f" 0 "$L" 0 "$L" 0 "$zmax" "$out/pts"
    t1=$(date +%s.%N)
    line=$("$out/voro_cells" compare "$dim" "$L" "$out/pts" "$out/pts.vol") || status=1
    echo "# ${dim}D ratio 1:$ratio: $line"
    # the volume and face differences and our time, from the compare line
    set -- $(echo "$line" | awk '{
        for (i = 1; i <= NF; ++i) {
            if ($i == "volumes:") vol = $(i + 4);
            if ($i == "faces" && $(i + 1) ~ /^\(/) face = $(i + 5);
            if ($i == "ours") ours = $(i + 1);
        }
        print vol, face, ours }')
    name=voro_${dim}d_1to$ratio
    bench_line "${name}_volume_maxrel" "$1" relative
    bench_line "${name}_face_maxrel" "$2" relative
    bench_line "${name}_time_voro" "$(echo "$t1 - $t0" | bc | awk '{ printf "%.3f", $1 }')" s
    bench_line "${name}_time_coaldiff" "$3" s
done
exit $status
