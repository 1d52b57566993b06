# bench/bench_util.sh - the shell side of bench/bench_util.h, for the scripts of
# bench/ and for `make bench` (POSIX sh). The same line and the same CSV row:
#   bench: NAME VALUE UNIT [roofline=PCT%]
#   name,value,unit,roofline_pct          (appended to $BENCH_CSV when it is set
#                                          and not empty; the header row first if
#                                          the file is empty or new)
# Sourced (from the repository root: . bench/bench_util.sh) it defines
#   bench_line NAME VALUE UNIT [ROOFLINE_PCT]   print one figure (and append it)
#   bench_csv_filter                            copy stdin to stdout, appending each
#                                               "bench: NAME VALUE UNIT ..." line whose
#                                               VALUE is a number (for programs that
#                                               print such lines without bench_util.h)
#   bench_cc OUTPUT SOURCE...                   build a peer's driver: ${CC:-cc} -std=c99
#                                               ${CFLAGS:--O2} -I. -o OUTPUT SOURCE... -lm
#                                               (the compiler's messages on stderr if it
#                                               fails, status 1)
#   bench_median                                the median of the numbers on stdin, one
#                                               a line
# Run as a command, `sh bench/bench_util.sh filter` is bench_csv_filter.

bench__csv_row() {
    [ -n "${BENCH_CSV:-}" ] || return 0
    if [ ! -s "$BENCH_CSV" ]; then echo 'name,value,unit,roofline_pct' >>"$BENCH_CSV"; fi
    echo "$1,$2,$3,$4" >>"$BENCH_CSV"
}

bench_line() {
    if [ -n "${4:-}" ]; then
        echo "bench: $1 $2 $3 roofline=$4%"
    else
        echo "bench: $1 $2 $3"
    fi
    bench__csv_row "$1" "$2" "$3" "${4:-}"
}

bench_csv_filter() {
    awk -v csv="${BENCH_CSV:-}" '
        { print; fflush() }
        csv != "" && $1 == "bench:" && NF >= 4 && $3 ~ /^[-+]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][-+]?[0-9]+)?$/ {
            pct = ""
            for (k = 5; k <= NF; ++k)
                if ($k ~ /^roofline=[0-9.]+%$/) { pct = $k; sub(/^roofline=/, "", pct); sub(/%$/, "", pct) }
            if (!header) {
                if ((getline line < csv) <= 0) print "name,value,unit,roofline_pct" >> csv
                close(csv)
                header = 1
            }
            print $2 "," $3 "," $4 "," pct >> csv
            fflush(csv)
        }'
}

bench_cc() {
    bench__out=$1
    shift
    # CFLAGS is split into words on purpose
    if ! ${CC:-cc} -std=c99 ${CFLAGS:--O2} -I. -o "$bench__out" "$@" -lm 2>"$bench__out.log"; then
        cat "$bench__out.log" >&2
        return 1
    fi
}

bench_median() {
    sort -g | awk '{ v[NR] = $1 } END { print NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'
}

if [ "${1:-}" = filter ]; then
    bench_csv_filter
fi
