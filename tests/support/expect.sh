#!/usr/bin/env bash
# expect.sh EXIT REGEX -- COMMAND...: runs COMMAND, passes iff it exits with EXIT and its stderr
# (or stdout) matches the extended regular expression REGEX (empty REGEX: no check).
set -u
want=$1; regex=$2; shift 2
[ "$1" = "--" ] && shift
out=$("$@" 2>&1); got=$?
printf '%s\n' "$out"
if [ "$got" -ne "$want" ]; then echo "expect.sh: exit $got, wanted $want"; exit 1; fi
if [ -n "$regex" ] && ! printf '%s\n' "$out" | grep -Eq -- "$regex"; then
  echo "expect.sh: output does not match /$regex/"; exit 1
fi
exit 0
