#!/bin/sh
# tests/test_examples_cells.sh BUILD_DIR - calibrate and laguerre (the sheet test on any
# packing, examples/cells_scene.h) against hostile input: an option out of range, an
# unknown part, a packing whose work estimate is above the limit are refused (exit 2) with
# one sentence on stderr naming the option and the value; a file that cannot be read gives
# exit 1 and names it; a write error on any output file or on stdout gives a message and a
# non-zero exit; --help gives every number its range; calibrate's CSV has the header row
# of issue 12, and on a shipped sample its Laguerre steady flux is the target D_m to 1e-12.
# The programs come from BUILD_DIR (make test builds them). Each case runs under a time
# limit (EXAMPLE_TIMEOUT seconds, default 60). Last line: "N passed, N failed"; exits
# non-zero on any failure.
b=${1:?usage: sh tests/test_examples_cells.sh BUILD_DIR}
. "$(dirname "$0")/examples_lib.sh"

here=$(dirname "$0")
small="$here/../examples/data/dem2d_r2_t10.cdg"
# a square lattice of 300 x 300 disks: its work estimate (about 7e10 particle-passes) is above the limit
awk 'BEGIN { n = 300; print "coaldiff-geometry 1"; print "dimension 2"; print "particles", n * n
             for (i = 0; i < n; i++) for (j = 0; j < n; j++) print 2 * i, 2 * j, 1; print "bonds 0" }' >"$tmp/big.cdg"
printf 'coaldiff-geometry 1\ndimension 2\nparticles 2\n0 0 1\n2 0 -1\nbonds 0\n' >"$tmp/neg.cdg"

echo "calibrate: options"
refuse "calibrate --dm 0" calibrate "--dm 0" --geometry "$small" --dm 0
refuse "calibrate --dm -1" calibrate "--dm -1" --geometry "$small" --dm -1
refuse "calibrate --dm 1e300 (out of range)" calibrate "--dm 1e300" --geometry "$small" --dm 1e300
refuse "calibrate --dm nan" calibrate "--dm nan" --geometry "$small" --dm nan
refuse "calibrate --touch 2" calibrate "--touch 2" --geometry "$small" --touch 2
refuse "calibrate: a 90000-disk lattice (work estimate)" calibrate "--geometry big.cdg --force" --geometry "$tmp/big.cdg"
help_ranges "calibrate --help: every number has a range" calibrate
fails "calibrate: a missing --geometry file (exit 1, named)" 1 "nonexistent.cdg" calibrate --geometry "$tmp/nonexistent.cdg"
fails "calibrate: a negative radius (exit 1, the line named)" 1 "neg.cdg radius" calibrate --geometry "$tmp/neg.cdg"

echo "calibrate: results"
run calibrate --geometry "$small" --dm 2.5
if [ "$rc" = 0 ] && [ "$(head -n 1 "$tmp/out/calibration_any.csv")" = "axis,conductance,method,D_m_target,D_m_measured,rel_error" ] &&
   [ "$(wc -l <"$tmp/out/calibration_any.csv")" = 9 ]; then ok "calibrate: calibration_any.csv, the issue's header and 8 rows"
else bad "calibrate: calibration_any.csv" "exit code $rc or header/rows differ"; fi
if awk -F, '$2 == "laguerre" && $3 == "steady_flux" { n++; e = $6 < 0 ? -$6 : $6; if (e > 1e-12) bad = 1 }
            END { exit !(n == 2 && !bad) }' "$tmp/out/calibration_any.csv"; then
  ok "calibrate: the Laguerre steady flux is --dm 2.5 to 1e-12 along x and y"
else bad "calibrate: Laguerre steady flux" "a rel_error above 1e-12"; fi
for f in cells_particles.csv cells_links.csv cells_boundary.csv; do
  if [ -s "$tmp/out/$f" ]; then ok "calibrate: $f written"; else bad "calibrate: $f" "missing or empty"; fi
done

echo "laguerre: options"
refuse "laguerre --part spiral" laguerre "spiral" --part spiral
refuse "laguerre --big 2" laguerre "--big 2" --big 2
refuse "laguerre --check-integrator 5" laguerre "--check-integrator 5" --check-integrator 5
help_ranges "laguerre --help: every number has a range" laguerre
fails "laguerre: a --data folder without the samples (exit 1, named)" 1 "dem2d_r2_t10.cdg" laguerre --part sheet --data "$tmp/nodata"

echo "output errors (a file or stdout on /dev/full)"
full_file "calibrate: full calibration_any.csv" calibrate calibration_any.csv --geometry "$small"
full_file "calibrate: full cells_links.csv" calibrate cells_links.csv --geometry "$small"
full_file "calibrate: full cells_boundary.csv" calibrate cells_boundary.csv --geometry "$small"
full_stdout "calibrate: stdout full" calibrate --geometry "$small"
full_file "laguerre: full laguerre_lattice.csv" laguerre laguerre_lattice.csv --part lattice
full_stdout "laguerre: stdout full" laguerre --part lattice

echo "$passed passed, $failed failed"
[ "$failed" = 0 ]
