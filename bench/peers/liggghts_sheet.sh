#!/bin/sh
# bench/peers/liggghts_sheet.sh - the plane-sheet calibration (examples/sheet.c)
# in LIGGGHTS, fix heat/gran/conduction, side by side with coaldiff.h in one
# run (POSIX sh; run from anywhere).
#   sh bench/peers/liggghts_sheet.sh
# Skips with a "# " line saying so (exit 0) when the liggghts binary is
# absent (Debian: apt-get install -y liggghts). Builds
# bench/peers/liggghts_ours.c with ${CC:-cc} -std=c99 ${CFLAGS:--O2} -I. into
# a temporary directory. Settings (environment):
#   LIGGGHTS_SIZES    "rows:cols:sides:liggghts_runs ..." (default
#                     "68:30:sealed:3 68:3000:periodic:1": the paper's sample,
#                     2006 disks, and 204000 disks with periodic x)
#   LIGGGHTS_DP       D_p, the conductance of every link (default 6)
#   LIGGGHTS_OVERLAP  overlap of touching disks in LIGGGHTS, in units of the
#                     radius r = 1 (default 1e-6)
# About 50-90 s on the shared 2-core machine (the 204000-disk LIGGGHTS run is
# 37-75 s of it).
# Prints "bench:" and "# " lines only (each bench: line is appended to
# $BENCH_CSV when it is set, through bench/bench_util.sh):
#   bench: liggghts_sheet_N<n> VALUE Mparticle-steps/s   (LIGGGHTS 3.8, 1 process)
#   bench: coaldiff_sheet_N<n> VALUE Mparticle-steps/s   (coaldiff.h, same steps)
#   bench: coaldiff_vs_liggghts_N<n> RATIO x             (LIGGGHTS time / ours)
#   bench: liggghts_sheet_N<n>_dm VALUE D_m/D_p
#   bench: liggghts_sheet_N<n>_dm_error VALUE %          (D_m/D_p against sqrt(3))
#   bench: coaldiff_sheet_N<n>_dm VALUE D_m/D_p
#   bench: coaldiff_sheet_N<n>_dm_error VALUE %
#   bench: coaldiff_vs_liggghts_N<n>_dm VALUE relative   ((LIGGGHTS - coaldiff) / coaldiff
#                                                         of D_m)
#   bench: coaldiff_vs_liggghts_N<n>_field VALUE absolute  (max |c - T| after the run)
# D_m is sheet.c's: the half time of the fractional loss M_t/M_inf (linear
# interpolation between the two steps around 1/2), D_m = tau_1/2 l^2 / t_1/2
# with tau_1/2 = 0.0491826849 and l = rows sqrt(3) r (l_cells; README.md,
# "Why the measurement differs from sqrt(3)": the paper's sealed sample reads
# -1.674 % from sqrt(3), almost all of it the sealed sides' (W-1)/(W-1/2);
# with periodic sides +0.057 %, the time step's first-order error at the
# stability limit). The l_centre figure is printed on the "# " lines.
#
# THE SAME SCENE, LINK FOR LINK (bench/peers/liggghts_sheet.in has the details)
# - Sample: liggghts_ours writes dem_hex_build's centres (z = 0) as the
#   LIGGGHTS data file; bottom row type 2 at T = 0.2, top row type 3 at 0.5,
#   interior type 1 at 0.6. Only type 1 is in the heat/gran group: LIGGGHTS
#   never updates the temperature of particles outside the group but still
#   lets them exchange with it, which is coaldiff's CD_FIXED.
# - Contacts: LIGGGHTS conducts only through pairs with r < r_i + r_j, so
#   the disks get radius R = r (1 + delta/2) on centres 2 r apart: every touching
#   pair overlaps by delta = LIGGGHTS_OVERLAP r (1e-6), no other pair comes
#   near (next neighbours are 2 sqrt(3) r apart). LIGGGHTS' contact count is
#   printed and checked against coaldiff's link count (with periodic x it
#   holds each wrap-around link twice, once per side, each adding to its own
#   particle only: newton off).
# - Conductance: per contact LIGGGHTS uses hc = 4 k_i k_j / (k_i + k_j)
#   sqrt(A_c) = 2 k sqrt(A_c), A_c the area of the spheres' intersection
#   circle (contact_area overlap, its default): A_c = pi (R delta - delta^2/4)
#   for equal radii, so hc = 2 k sqrt(pi R delta) (1 - delta/(8 R)) - it
#   grows as the square root of the overlap and vanishes when the disks just
#   touch. With thermal conductivity k = D_p / (2 sqrt(A_c)) (1692.57 for
#   D_p = 6, delta = 1e-6) every contact has hc = D_p; each particle's mass is
#   set to the cell area A = 2 sqrt(3) r^2 and its thermal capacity to 1, so
#   LIGGGHTS' explicit Euler T_i += dt sum_j hc (T_j - T_i) / (m c) is
#   coaldiff's c_i += dt sum_j D_p (c_j - c_i) / A, with the same dt (the
#   stability limit A / (6 D_p)). In LIGGGHTS' own terms a layer of equal
#   spheres on this lattice thus diffuses heat with D_m = sqrt(3) D_p,
#   D_p = hc A / (m c): D_m = 6 r^2 hc / (m c) ~ 12 k r^2 sqrt(pi r delta) / (m c).
#   Beyond that the overlap only matters through round-off: LIGGGHTS
#   recomputes d = |x_i - x_j| every step, and the rows sqrt(3) r apart are
#   not representable, so the diagonal pairs sit at 2 - 1.6e-16 on average
#   (-8e-15 .. +4e-15): their overlap is delta + 1.6e-16 and their hc
#   0.8e-16/delta relative above D_p (8e-11 at delta = 1e-6). Vertical flux
#   passes through the diagonal links only, so D_m follows them. Measured
#   on the paper's sample (relative D_m difference, largest |c - T|):
#   delta = 1e-3: 5.6e-14, 1.5e-14 (round-off: 13 digits); 1e-6 (default):
#   5.5e-11, 1.6e-11; 1e-9: ~5e-8, 1.5e-8.
# - Mechanics: nothing moves (no integrator fix), but LIGGGHTS requires a
#   granular pair style for heat/gran, so its Hertz pair loop (with tangential
#   history) runs every step; its neighbour list is built once.
# - Timing: LIGGGHTS' "Loop time" of the run minus its "Outpt" time (the
#   per-step thermo line with the sum of the free temperatures, which the
#   half time needs: O(N) per step), median of the runs; coaldiff's timed
#   loop (5 repeats before the LIGGGHTS runs and 5 after, median) is cd_step_euler
#   plus the O(1) read of the released amount, over the same number of
#   steps, from the same initial state, in the same process that wrote the
#   sample. The Pair / Other split of LIGGGHTS' time is printed: "Other"
#   (the heat fixes, no mechanics) bounds what LIGGGHTS would cost if its
#   pair loop were free.
#
# docs/PERFORMANCE.md and docs/VALIDATION.md have the measurements.
set -eu
cd "$(dirname "$0")/../.."
. bench/bench_util.sh
PATH=/usr/bin:$PATH
export PATH
if ! command -v liggghts >/dev/null 2>&1; then
    echo "# liggghts_sheet: LIGGGHTS is not installed (the liggghts binary; Debian: apt-get install -y liggghts): skipped"
    exit 0
fi
out=$(mktemp -d "${TMPDIR:-/tmp}/coaldiff-liggghts.XXXXXX")
trap 'rm -rf "$out"' EXIT INT TERM
bin=$out/liggghts_ours
bench_cc "$bin" bench/peers/liggghts_ours.c
sizes=${LIGGGHTS_SIZES:-"68:30:sealed:3 68:3000:periodic:1"}
dp=${LIGGGHTS_DP:-6}
overlap=${LIGGGHTS_OVERLAP:-1e-6}
LIGGGHTS_OVERLAP=$overlap
export LIGGGHTS_OVERLAP
if command -v stdbuf >/dev/null 2>&1; then unbuf="stdbuf -o0 -e0"; else unbuf=""; fi
echo "# liggghts_sheet: $(dpkg-query -W -f='liggghts ${Version}' liggghts 2>/dev/null || echo liggghts), 1 process (no mpirun); coaldiff.h: ${CC:-cc} -std=c99 ${CFLAGS:--O2}; D_p = $dp, overlap $overlap r; load average at start $(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown) (other jobs slow both codes)"
# value of key=... on the line in $1
field() { echo "$1" | tr ' ' '\n' | sed -n "s/^$2=//p"; }
for size in $sizes; do
    IFS=: read -r rows cols sides runs <<EOF
$size
EOF
    case $sides in periodic) per=1 xb=p ;; *) per=0 xb=f ;; esac
    ours_runs=5
    "$bin" "$rows" "$cols" "$per" "$dp" "$ours_runs" "$out/sample.data" "$out/ours.field" >"$out/ours.log"
    line=$(grep '^ours: ' "$out/ours.log")
    n=$(field "$line" n)
    links=$(field "$line" links)
    dt=$(field "$line" dt)
    steps=$(field "$line" steps)
    o_dm=$(field "$line" dm_cells)
    o_dmc=$(field "$line" dm_centre)
    o_th=$(field "$line" t_half)
    s_inf=$(field "$line" sum_free_inf)
    tau=$(field "$line" tau)
    # k such that 2 k sqrt(A_c) = D_p with A_c = (pi/4)(2R - d)(2R + d) at centre
    # distance d = 2: LIGGGHTS' formula, from the diameter 2R = 2 (1 + delta/2)
    # as the data file holds it (computed as liggghts_ours does, in double: the
    # overlap 2R - 2 is then exact, and differs from delta by up to ~2e-16,
    # 2e-10 relative for delta = 1e-6); the mass (cell area) A = 2 sqrt(3)
    k=$(awk -v d="$overlap" -v dp="$dp" 'BEGIN { D = 2 * (1 + 0.5 * d); pi = atan2(0, -1);
        printf "%.17g", dp / (2 * sqrt(pi / 4 * (D - 2) * (D + 2))) }')
    area=$(awk 'BEGIN { printf "%.17g", 2 * sqrt(3) }')
    : >"$out/lsec"
    : >"$out/lloop"
    r=0
    while [ "$r" -lt "$runs" ]; do
        r=$((r + 1))
        if ! $unbuf liggghts -in bench/peers/liggghts_sheet.in -log none \
            -var data "$out/sample.data" -var xb "$xb" -var dt "$dt" -var steps "$steps" \
            -var k "$k" -var area "$area" -var dump "$out/lig.dump" >"$out/lig.log" 2>&1 ||
            grep -q 'ERROR' "$out/lig.log"; then
            echo "# liggghts_sheet: LIGGGHTS failed on $rows x $cols (log follows)"
            sed 's/^/#   /' "$out/lig.log" | tail -20
            exit 1
        fi
        # the last run's "Loop time" and "Outpt time" (the run 0 before it has its own)
        awk '/^Loop time of/ { loop = $4 } /^Outpt +time/ { o = $5 } /^Pair +time/ { p = $5 }
             END { print loop - o, loop, p }' "$out/lig.log" >>"$out/lloop"
        if [ "$r" -eq 1 ]; then cp "$out/lig.log" "$out/lig1.log"; cp "$out/lig.dump" "$out/lig1.dump"; fi
    done
    # coaldiff timed again after LIGGGHTS (the load from other jobs changes
    # over a minute): the median of both sets of repeats
    "$bin" "$rows" "$cols" "$per" "$dp" "$ours_runs" "$out/sample2.data" "$out/ours2.field" >"$out/ours2.log"
    o_sec=$(cat "$out/ours.log" "$out/ours2.log" | sed -n 's/^ours_seconds: //p' | tr ' ' '\n' | bench_median)
    o_runs=$((2 * ours_runs))
    o_best=$(cat "$out/ours.log" "$out/ours2.log" | sed -n 's/^ours_seconds: //p' | tr ' ' '\n' | sort -g | head -1)
    l_best=$(awk '{ print $1 }' "$out/lloop" | sort -g | head -1)
    l_sec=$(awk '{ print $1 }' "$out/lloop" | bench_median)
    l_loop=$(awk '{ print $2 }' "$out/lloop" | bench_median)
    l_pair=$(awk '{ print $3 }' "$out/lloop" | bench_median)
    l_all=$(awk '{ printf "%s%.3f", (NR > 1 ? " " : ""), $2 }' "$out/lloop")
    contacts=$(awk '/^Total # of neighbors/ { c = $6 } END { print c }' "$out/lig1.log")
    # LIGGGHTS' fractional loss from the held sum after every step (the thermo
    # lines after the "Step held" header), half time as sheet.c reads it
    lres=$(awk -v dt="$dt" -v tau="$tau" -v sinf="$s_inf" -v rows="$rows" -v dp="$dp" '
        /^ *Step +held/ { on = 1; next }
        /^Loop time/ { on = 0 }
        on && NF == 2 && $1 ~ /^[0-9]+$/ {
            if ($1 == 0) { s0 = $2; prev = 0; next }
            loss = (s0 - $2) / (s0 - sinf)
            if (!th && loss >= 0.5) th = ($1 - 1) * dt + (0.5 - prev) / (loss - prev) * dt
            prev = loss; last = $1 }
        END { h = sqrt(3); lc = rows * h; le = (rows - 1) * h
              if (!th) { print "none"; exit }
              printf "%.17g %.17g %.17g %d\n", th, tau * lc * lc / th / dp, tau * le * le / th / dp, last }' "$out/lig1.log")
    if [ "$lres" = none ] || [ -z "$lres" ]; then
        echo "# liggghts_sheet: no half time in LIGGGHTS' output on $rows x $cols (log follows)"
        sed 's/^/#   /' "$out/lig1.log" | tail -20
        exit 1
    fi
    set -- $lres
    l_th=$1 l_dm=$2 l_dmc=$3
    fdiff=$(awk 'NR == FNR { c[$1] = $2; next }
        FNR > 9 && ($1 in c) { d = $2 - c[$1]; if (d < 0) d = -d; if (d > m) m = d; k++ }
        END { printf "%.3g %d\n", m, k }' "$out/ours.field" "$out/lig1.dump")
    set -- $fdiff
    fmax=$1 fcount=$2
    [ "$fcount" -eq "$n" ] || { echo "# liggghts_sheet: LIGGGHTS' dump holds $fcount of $n particles"; exit 1; }
    if [ "$per" -eq 1 ]; then want=$((links + 2 * rows - 1)); else want=$links; fi
    [ "$contacts" -eq "$want" ] || echo "# liggghts_sheet: WARNING: LIGGGHTS sees $contacts contacts, $want expected ($links links)"
    awk -v n="$n" -v s="$steps" -v rows="$rows" -v cols="$cols" -v sides="$sides" -v links="$links" \
        -v contacts="$contacts" -v lall="$l_all" -v l="$l_sec" -v loop="$l_loop" -v pair="$l_pair" -v runs="$runs" \
        -v o="$o_sec" -v ob="$o_best" -v lb="$l_best" -v oruns="$o_runs" -v k="$k" -v dt="$dt" \
        -v lth="$l_th" -v oth="$o_th" -v ldm="$l_dm" -v odm="$o_dm" -v ldmc="$l_dmc" -v odmc="$o_dmc" \
        -v fmax="$fmax" 'BEGIN {
        h = sqrt(3); lm = n * s / l / 1e6; om = n * s / o / 1e6
        printf "# liggghts_sheet_N%d: %d x %d, %s sides, %d links (LIGGGHTS contacts %d), %d steps of dt = %.6g (the stability limit) up to the half time, thermal conductivity k = %.10g\n", n, rows, cols, sides, links, contacts, s, dt, k
        printf "# liggghts_sheet_N%d: LIGGGHTS, loop times (s) %s; median of %d runs: loop %.3f s, %.1f ns per particle-step without the per-step output (%.1f with it); pair (Hertz) %.0f %%, the rest (heat fixes, no mechanics) %.1f ns per particle-step\n", n, lall, runs, loop, l / (n * s) * 1e9, loop / (n * s) * 1e9, 100 * pair / loop, (l - pair) / (n * s) * 1e9
        printf "# coaldiff_sheet_N%d: coaldiff.h median of %d runs (half before LIGGGHTS, half after; each >= 0.2 s of passes): %.4f s per pass, %.2f ns per particle-step (%.2f ns per link-step)\n", n, oruns, o, o / (n * s) * 1e9, o / (links * s) * 1e9
        printf "bench: liggghts_sheet_N%d %.4f Mparticle-steps/s\n", n, lm
        printf "bench: coaldiff_sheet_N%d %.3f Mparticle-steps/s\n", n, om
        printf "# coaldiff_vs_liggghts_N%d: medians %.1f x; fastest run of each: LIGGGHTS %.4f, coaldiff %.3f Mparticle-steps/s, %.1f x\n", n, om / lm, n * s / lb / 1e6, n * s / ob / 1e6, lb / ob
        printf "bench: coaldiff_vs_liggghts_N%d %.1f x\n", n, om / lm
        printf "# liggghts_sheet_N%d: t_1/2 = %.12f (LIGGGHTS), %.12f (coaldiff); D_m/D_p with l_centre = (rows-1) sqrt(3): %.12f and %.12f (%+.3f %% and %+.3f %% vs sqrt(3))\n", n, lth, oth, ldmc, odmc, 100 * (ldmc / h - 1), 100 * (odmc / h - 1)
        printf "bench: liggghts_sheet_N%d_dm %.12f D_m/D_p\n", n, ldm
        printf "bench: liggghts_sheet_N%d_dm_error %+.3f %%\n", n, 100 * (ldm / h - 1)
        printf "bench: coaldiff_sheet_N%d_dm %.12f D_m/D_p\n", n, odm
        printf "bench: coaldiff_sheet_N%d_dm_error %+.3f %%\n", n, 100 * (odm / h - 1)
        d = (ldm - odm) / odm
        printf "# coaldiff_vs_liggghts_N%d: relative difference of D_m (LIGGGHTS - coaldiff) / coaldiff, and max |c - T| after %d steps:\n", n, s
        printf "bench: coaldiff_vs_liggghts_N%d_dm %.2g relative\n", n, d
        printf "bench: coaldiff_vs_liggghts_N%d_field %.2g absolute\n", n, fmax }' | bench_csv_filter
done
