#!/bin/sh
# Makes sure GSL's headers and libraries are there for the tests (the library
# itself never uses GSL). Installs libgsl-dev with apt-get when it is missing
# and we may (root, or passwordless sudo); otherwise says what to do.
if printf '#include <gsl/gsl_sf_bessel.h>\nint main(void){return 0;}\n' |
   ${CC:-cc} -x c - -o /dev/null -lgsl -lgslcblas -lm >/dev/null 2>&1; then
  exit 0
fi
echo "ensure-gsl: GSL not found; installing libgsl-dev" >&2
if [ "$(id -u)" = 0 ]; then SUDO=; elif sudo -n true 2>/dev/null; then SUDO=sudo; else
  echo "ensure-gsl: need libgsl-dev (e.g. 'sudo apt-get install libgsl-dev') to build the tests" >&2
  exit 1
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "ensure-gsl: no apt-get here; install GSL (libgsl-dev, gsl-devel or brew gsl) by hand" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq >/dev/null && $SUDO apt-get install -y -qq libgsl-dev >/dev/null || {
  echo "ensure-gsl: apt-get install libgsl-dev failed" >&2; exit 1; }
