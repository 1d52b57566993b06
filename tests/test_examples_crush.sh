#!/bin/sh
# tests/test_examples_crush.sh BUILD - issue 10's example faults in crush,
# crush_fluid and tradeoff_fluid (the programs in the build directory BUILD,
# default build): a value out of range, a constraint between options, or
# work above the documented limit is refused with exit code 2 and one
# sentence on stderr naming the option and the value; a write that fails (a
# file that is /dev/full, stdout to /dev/full) gives a message and exit code
# 1; --help gives every number option its range. Each case runs under a
# timeout. Last line: "N passed, N failed"; exits non-zero on a failure.
b=${1:-build}
to=${TEST_TIMEOUT:-120}
. "$(dirname "$0")/examples_lib.sh"

# refused NAME PROGRAM "ARGS" NEEDLE...: exit code 2, stderr holds every needle
refused() {
    name=$1; prog=$2; args=$3; shift 3
    rm -rf "$tmp/o"
    # shellcheck disable=SC2086
    timeout "$to" "$b/$prog" $args --out "$tmp/o" >"$tmp/out" 2>"$tmp/err"
    rc=$?
    if [ "$rc" -ne 2 ]; then fail "$name" "exit code $rc, expected 2"; return; fi
    for needle in "$@"; do
        if ! grep -qF -- "$needle" "$tmp/err"; then fail "$name" "stderr does not name '$needle'"; return; fi
    done
    pass "$name"
}

# write_error NAME PROGRAM "ARGS" FILE: FILE in the output folder is /dev/full
write_error() {
    name=$1; prog=$2; args=$3; file=$4
    rm -rf "$tmp/o"; mkdir "$tmp/o"; ln -s /dev/full "$tmp/o/$file"
    # shellcheck disable=SC2086
    timeout "$to" "$b/$prog" $args --out "$tmp/o" >"$tmp/out" 2>"$tmp/err"
    rc=$?
    if [ "$rc" -ne 1 ]; then fail "$name" "exit code $rc, expected 1"; return; fi
    if ! grep -qF -- "$file" "$tmp/err"; then fail "$name" "stderr does not name $file"; return; fi
    pass "$name"
}

# stdout_error NAME PROGRAM "ARGS": stdout is /dev/full
stdout_error() {
    name=$1; prog=$2; args=$3
    rm -rf "$tmp/o"
    # shellcheck disable=SC2086
    timeout "$to" "$b/$prog" $args --out "$tmp/o" >/dev/full 2>"$tmp/err"
    rc=$?
    if [ "$rc" -ne 1 ]; then fail "$name" "exit code $rc, expected 1"; return; fi
    if ! grep -qF stdout "$tmp/err"; then fail "$name" "stderr does not name stdout"; return; fi
    pass "$name"
}

# ranges NAME PROGRAM: every number option's line in --help shows its range
ranges() {
    name=$1; prog=$2
    timeout "$to" "$b/$prog" --help >"$tmp/out" 2>"$tmp/err"
    rc=$?
    if [ "$rc" -ne 0 ]; then fail "$name" "--help: exit code $rc"; return; fi
    if ! grep -qE '<(real|int)' "$tmp/out"; then fail "$name" "--help lists no number option"; return; fi
    missing=$(grep -E '^  --[a-z0-9-]+ <(real|int)' "$tmp/out" | grep -v 'value' | sed 's/^  \(--[a-z0-9-]*\).*/\1/' |
        tr '\n' ' ')
    if [ -n "$missing" ]; then fail "$name" "no range in --help for: $missing"; return; fi
    pass "$name"
}

for p in crush crush_fluid tradeoff_fluid; do
    if [ ! -x "$b/$p" ]; then echo "FAIL $b/$p is not built"; failed=$((failed + 1)); fi
done

short="--t-end 0.1"
# crush: the four of issue 10 (float-to-integer overflow, t = nan), then the rest
refused crush_t_end_huge crush "--t-end 1e300" --t-end 1e300
refused crush_kn_huge crush "--kn 1e300" --kn 1e300
refused crush_dt_frac_tiny crush "--dt-frac 1e-300" --dt-frac 1e-300
refused crush_kn_tiny crush "--kn 1e-300" --kn 1e-300
refused crush_exposure_unknown crush "--exposure voronoi" --exposure voronoi
refused crush_plates_meet crush "--speed 1 --t-end 100" "--speed 1" "--t-end 100"
refused crush_too_many_frames crush "--t-end 100 --vtk-every 0.01 --speed 0.01" "--vtk-every 0.01"
refused crush_too_many_rows crush "--t-end 100 --csv-every 0.00005 --speed 0.01" "--csv-every 5e-05"
refused crush_work_limit crush "--t-end 1000 --dt-frac 0.01 --speed 0.01" "--dt-frac 0.01" --force
for f in crush_gas.csv crush_particles_0000.vtu crush_bonds_0000.vtu crush.pvd fig6_snapshots.png crush_stress_strain.svg \
    crush_desorption.svg; do
    write_error "crush_full_$f" crush "$short" "$f"
done
for f in crush_0000.vtk crush.vtk.series; do
    write_error "crush_legacy_full_$f" crush "$short --vtk-format legacy" "$f"
done
refused crush_vtk_format_unknown crush "--vtk-format vtp" --vtk-format "'vtp'"
stdout_error crush_stdout_full crush "$short"
stdout_error crush_help_stdout_full crush "--help"
ranges crush_help_ranges crush

# crush_fluid: the same scene options, and the gas's
refused fluid_t_end_huge crush_fluid "--t-end 1e300" --t-end 1e300
refused fluid_kn_huge crush_fluid "--kn 1e300" --kn 1e300
refused fluid_dt_frac_tiny crush_fluid "--dt-frac 1e-300" --dt-frac 1e-300
refused fluid_kn_tiny crush_fluid "--kn 1e-300" --kn 1e-300
refused fluid_margin_huge crush_fluid "--margin 1e6" --margin 1e6
refused fluid_nu_tiny crush_fluid "--nu 1e-300" --nu 1e-300
refused fluid_lbm_every_above_steps crush_fluid "--lbm-every 1000 $short" "--lbm-every 1000"
refused fluid_lattice_limit crush_fluid "--margin 1000 --cell 0.2" "--margin 1000" --force
for f in crush_fluid_gas.csv crush_fluid_grid_0000.vti crush_fluid_particles_0000.vtu crush_fluid_bonds_0000.vtu \
    crush_fluid.pvd fig7_velocity.png; do
    write_error "fluid_full_$f" crush_fluid "$short" "$f"
done
for f in crush_fluid_grid_0000.vtk crush_fluid_particles_0000.vtk; do
    write_error "fluid_legacy_full_$f" crush_fluid "$short --vtk-format legacy" "$f"
done
stdout_error fluid_stdout_full crush_fluid "$short"
ranges fluid_help_ranges crush_fluid
refused fluid_boundary_unknown crush_fluid "--fluid-boundary lbm" --fluid-boundary "'lbm'"
# the amount budget with interpolated bounce-back disks: in particles + in fluid (a sum over
# the cells) + outflow - the gas the walls made or lost (g.ibb_mass, the disks' cells
# counted from the cell types) = initial, to round-off, on a short run
rm -rf "$tmp/o"
timeout "$to" "$b/crush_fluid" --t-end 0.3 --csv-every 0.05 --fluid-boundary ibb --out "$tmp/o" >"$tmp/out" 2>"$tmp/err"
rc=$?
worst=$(sed -n 's/^crush_fluid: worst .*output times: \([0-9.e+-]*\) (in fluid from lbm_get_stats. mass - initial mass: \([0-9.e+-]*\)).*/\1 \2/p' "$tmp/out")
made=$(sed -n 's/^crush_fluid: coal gas the interpolated walls made .* above: \([0-9.e+-]*\) at the end.*/\1/p' "$tmp/out")
if [ "$rc" -eq 0 ] && [ -n "$worst" ] && [ -n "$made" ] &&
    awk -v w="$worst" -v m="$made" 'BEGIN { split(w, a, " "); exit !(a[1] < 1e-12 && a[2] < 1e-12 && (m > 1e-9 || m < -1e-9)) }'; then
    pass "fluid_ibb_budget (worst $worst, the walls' gas $made of the initial)"
else fail fluid_ibb_budget "exit code $rc, worst '$worst', the walls' gas '$made'"; fi

# tradeoff_fluid: one small run for the output cases
one="--scenes poiseuille --n-poiseuille 8 --taus 1 --methods trt --precisions double"
refused tf_max_t1_huge tradeoff_fluid "$one --max-updates 0 --max-t1 1e300" --max-t1 1e300
refused tf_work_limit tradeoff_fluid "--scenes poiseuille --n-poiseuille 4096 --taus 0.51 --max-updates 0" \
    "--n-poiseuille 4096" "--taus 0.51" --force
refused tf_steps_uncountable tradeoff_fluid \
    "--scenes poiseuille --n-poiseuille 100000 --taus 0.5000000000001 --max-updates 0 --force" \
    "--n-poiseuille 100000" "--taus 0.5000000000001"
refused tf_repeats_above tradeoff_fluid "--repeats 99" --repeats 99
refused tf_scene_unknown tradeoff_fluid "--scenes couette" --scenes couette
for f in tradeoff_fluid.csv tradeoff_fluid.svg; do
    write_error "tf_full_$f" tradeoff_fluid "$one" "$f"
done
stdout_error tf_stdout_full tradeoff_fluid "$one"
ranges tf_help_ranges tradeoff_fluid

summary
