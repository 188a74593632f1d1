# Sourced by the recording tests. expect_error TEXT COMMAND...: the command fails and its stderr says TEXT
# ($work holds its output).
expect_error() {
  local text=$1
  shift
  if "$@" > "$work/out.txt" 2> "$work/err.txt"; then
    echo "expected a failure: $*" >&2
    exit 1
  fi
  grep -qF -- "$text" "$work/err.txt" || { echo "expected '$text' in:" >&2; cat "$work/err.txt" >&2; exit 1; }
}
