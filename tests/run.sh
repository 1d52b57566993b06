#!/bin/sh
# Runs every test program given, prints each one's summary, and ends with the
# total as its last line: "N passed, N failed". Exits non-zero on any failure,
# including a program that crashed or printed no summary. An argument
# script.sh:dir runs the shell script with dir (a build directory) as $1.
passed=0; failed=0; status=0
for t in "$@"; do
  log=$(mktemp)
  case $t in
    *.sh:*) sh "${t%%:*}" "${t#*:}" >"$log" 2>&1; rc=$? ;;
    *) "$t" >"$log" 2>&1; rc=$? ;;
  esac
  summary=$(grep -E '^[0-9]+ passed, [0-9]+ failed$' "$log" | tail -n 1)
  if [ -z "$summary" ]; then
    cat "$log"
    echo "$t: no summary (exit code $rc)"
    failed=$((failed + 1)); status=1
  else
    p=${summary%% passed*}; f=${summary#*passed, }; f=${f%% failed*}
    passed=$((passed + p)); failed=$((failed + f))
    if [ "$rc" -ne 0 ] || [ "$f" -ne 0 ]; then cat "$log"; status=1; fi
    echo "$(basename "$t"): $summary"
  fi
  rm -f "$log"
done
echo "$passed passed, $failed failed"
exit $status
