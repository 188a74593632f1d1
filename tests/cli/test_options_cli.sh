#!/usr/bin/env bash
# Every number option of every subcommand refuses NaN, infinities and values out of its range with
# exit status 1 (never CLI11's own codes) and one line naming the option, before any work; the help
# exits 0; a standard output that cannot be written is an error. Usage: test_options_cli.sh PATH/TO/formation
set -uo pipefail

# shellcheck source=common.sh
source "$(dirname "$0")/common.sh"

# refused EXPECTED-MESSAGE ARGS...: exit 1, the message on stderr, no output folder made.
refused() {
  local expected=$1
  shift
  local rc=0
  "$formation" "$@" >out.log 2>err.log || rc=$?
  (( rc == 1 )) || fail "formation $*: exit $rc, expected 1"
  grep -qF -- "$expected" err.log || fail "formation $*: stderr does not say \"$expected\": $(cat err.log)"
  [[ -e formation-out || -e unused ]] && fail "formation $*: an output folder was made"
  rm -rf formation-out unused
}

for command in plan run; do
  refused "--max-samples: nan is not a finite number" "$command" --max-samples nan
  refused "--max-samples: inf is not a finite number" "$command" --max-samples inf
  refused "--max-samples: 0.5 must be at least 1" "$command" --max-samples 0.5
  refused "--max-samples: 1e13 must be at most 1e+12" "$command" --max-samples 1e13
  refused "--max-samples: many is not a number" "$command" --max-samples many
  refused "--threads" "$command" --threads -1
  refused "The following argument was not expected: --bogus" "$command" --bogus
done
refused "A subcommand is required" --out unused

if "$formation" launch --help >/dev/null 2>&1; then
  for command in "launch" "node world"; do
    # shellcheck disable=SC2086
    refused "--rate: nan is not a finite number" $command --rate nan
    # shellcheck disable=SC2086
    refused "--rate: -1 must be at least 0" $command --rate -1
    # shellcheck disable=SC2086
    refused "--rate: 1e7 must be at most 1000000" $command --rate 1e7
    # shellcheck disable=SC2086
    refused "--reply-timeout: nan is not a finite number" $command --reply-timeout nan
    # shellcheck disable=SC2086
    refused "--reply-timeout: -inf is not a finite number" $command --reply-timeout -inf
    # shellcheck disable=SC2086
    refused "--reply-timeout: 0 must be greater than 0" $command --reply-timeout 0
    # shellcheck disable=SC2086
    refused "--reply-timeout: 3601 must be at most 3600 s" $command --reply-timeout 3601
    # shellcheck disable=SC2086
    refused "error: --link loss: 1.5 must be within [0, 1]" $command --link loss=1.5
    # shellcheck disable=SC2086
    refused "error: --link: unknown key \"los\"" $command --link los=0.1
    # shellcheck disable=SC2086
    refused "error: --link latency + jitter: 12 s must be at most 10 s" $command --link latency=9,jitter=3
  done
  refused "--start-timeout: nan is not a finite number" node world --start-timeout nan
  refused "--start-timeout: 1e400 is not a" node world --start-timeout 1e400
  refused "--domain" launch --domain -1
  # No message prints a bound of 309 digits (CLI11's PositiveNumber prints DBL_MAX in full).
  for command in "launch" "node world"; do
    # shellcheck disable=SC2086
    "$formation" $command --help >help.log 2>&1
    grep -qE '[0-9]{40}' help.log && fail "formation $command --help prints a bound of 40 digits or more"
  done
fi

rc=0
"$formation" --help >/dev/null 2>&1 || rc=$?
(( rc == 0 )) || fail "formation --help exited $rc"
rc=0
"$formation" plan --help >/dev/null 2>&1 || rc=$?
(( rc == 0 )) || fail "formation plan --help exited $rc"

# A full disk behind the standard output: exit 1 and a message, not exit 0 with an empty file.
if [[ -w /dev/full ]]; then
  for args in "scenario" "scenario --markdown"; do
    rc=0
    # shellcheck disable=SC2086
    "$formation" $args >/dev/full 2>err.log || rc=$?
    (( rc == 1 )) || fail "formation $args > /dev/full exited $rc"
    grep -q "error: could not write the standard output" err.log || fail "formation $args > /dev/full: $(cat err.log)"
  done
fi

exit $status
