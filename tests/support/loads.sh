#!/usr/bin/env bash
# loads.sh yes|no LIB_REGEX OUT_REGEX -- COMMAND...: runs COMMAND with glibc's loader trace
# (LD_DEBUG=files, one file per process) and passes iff it exits 0, its output matches the
# extended regular expression OUT_REGEX (empty: no check) and some shared object whose name
# matches LIB_REGEX was loaded ("yes", by any process of COMMAND) or none was ("no"). Shows
# that PETSc is a plug-in loaded only when a profile update needs it.
set -u
want=$1; lib=$2; regex=$3; shift 3
[ "$1" = "--" ] && shift
dir=$(mktemp -d); trap 'rm -rf "$dir"' EXIT
out=$(LD_DEBUG=files LD_DEBUG_OUTPUT="$dir/ld" "$@" 2>&1); got=$?
printf '%s\n' "$out"
if [ "$got" -ne 0 ]; then echo "loads.sh: exit $got, wanted 0"; exit 1; fi
if [ -n "$regex" ] && ! printf '%s\n' "$out" | grep -Eq -- "$regex"; then
  echo "loads.sh: output does not match /$regex/"; exit 1
fi
if ! ls "$dir"/ld.* >/dev/null 2>&1; then echo "loads.sh: no loader trace written"; exit 1; fi
hits=$(grep -hE "file=[^ ]*($lib)[^ ]* " "$dir"/ld.* | grep -E "needed by|dynamically loaded by" | sort -u)
printf 'loaded, matching /%s/:\n%s\n' "$lib" "${hits:-  (none)}"
if [ "$want" = yes ] && [ -z "$hits" ]; then echo "loads.sh: nothing matching /$lib/ was loaded"; exit 1; fi
if [ "$want" = no ] && [ -n "$hits" ]; then echo "loads.sh: /$lib/ was loaded"; exit 1; fi
exit 0
