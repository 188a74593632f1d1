# Sourced by the command-line tests: `formation` from $1, a scratch folder as the working folder
# (removed on exit), and fail MESSAGE, which prints it and makes the test's `exit $status` fail.
formation=${1:?usage: $(basename "$0") PATH/TO/formation}
[[ "$formation" == /* ]] || formation=$PWD/$formation  # the tests run it from other folders too
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1

status=0
fail() {
  echo "FAIL: $*"
  status=1
}
