#!/usr/bin/env bash
# `formation localize` on the committed excerpt of the real UWB data set: its three files, its figures
# against the truth, and a bad log refused at its line and column (a bad recording at its offset) with exit 1
# and nothing written.
# Usage: test_localize_cli.sh PATH/TO/formation SOURCE_DIR
source "$(dirname "$0")/common.sh"
source_dir=${2:?usage: $(basename "$0") PATH/TO/formation SOURCE_DIR}
data=$source_dir/tests/data/uwb-cuhk-planar

"$formation" localize "$source_dir/examples/uwb-cuhk/t1.yaml" --ranges "$data/ranges_t1.csv" \
  --truth "$data/truth_t1.csv" --out t1 >out.txt 2>err.txt || fail "localize exited $?: $(cat err.txt)"
for file in estimate.csv summary.json report.html; do
  [[ -s t1/$file ]] || fail "t1/$file was not written"
done
grep -q "against the truth: position RMSE" out.txt || fail "no RMSE printed: $(cat out.txt)"
grep -q '"position_rmse"' t1/summary.json || fail "summary.json has no position_rmse"
[[ $(head -n 1 t1/estimate.csv) == "t,x,y,heading,xx,xy,yy" ]] || fail "estimate.csv header: $(head -n 1 t1/estimate.csv)"

# All three tags, without a truth: no truth section.
"$formation" localize "$source_dir/examples/uwb-cuhk/three_tags.yaml" --ranges "$data/ranges.csv" --out three \
  --no-report >/dev/null 2>err.txt || fail "three tags exited $?: $(cat err.txt)"
[[ ! -e three/report.html ]] || fail "--no-report wrote report.html"
grep -q '"truth"' three/summary.json && fail "summary.json has a truth section without --truth"

# A tag index beyond the scenario's one tag: refused at its line and column.
{ echo "t,anchor,range,tag"; echo "0,1,2.5,0"; echo "0.1,1,2.5,2"; } >bad.csv
if "$formation" localize "$source_dir/examples/uwb-cuhk/t1.yaml" --ranges bad.csv --out bad >out.txt 2>err.txt; then
  fail "a bad tag index was accepted"
else
  code=$?
  [[ $code -eq 1 ]] || fail "exit $code, expected 1"
fi
grep -qxF "error: bad.csv:3: tag: 2 is not a tag index of uwb.tags (1 of them: 0 to 0)" err.txt ||
  fail "message: $(cat err.txt)"
[[ ! -e bad ]] || fail "a refused log left bad/"
"$formation" localize --ranges missing.csv --out missing >/dev/null 2>err.txt && fail "a missing file was accepted"
grep -qF "error: missing.csv: cannot be read" err.txt || fail "message: $(cat err.txt)"

# A recording that is not MCAP: refused at its offset, exit 1, nothing written; the measurements are
# either CSV logs or a recording, and --robot needs a recording.
if "$formation" localize --recording bad.csv --out bad >out.txt 2>err.txt; then fail "a CSV file was read as MCAP"; fi
grep -qxF "error: bad.csv: offset 0: not an MCAP file (it does not start with MCAP's magic)" err.txt ||
  fail "message: $(cat err.txt)"
[[ ! -e bad ]] || fail "a refused recording left bad/"
"$formation" localize --ranges bad.csv --recording bad.csv --out bad >/dev/null 2>err.txt && fail "both logs accepted"
grep -qF -- "--ranges excludes --recording" err.txt ||
  fail "message: $(cat err.txt)"
"$formation" localize --out bad >/dev/null 2>err.txt && fail "no log accepted"
grep -qF -- "--ranges or --recording is required" err.txt || fail "message: $(cat err.txt)"
"$formation" localize --ranges bad.csv --robot left --out bad >/dev/null 2>err.txt && fail "--robot without a recording"
grep -qF -- "--robot requires --recording" err.txt || fail "message: $(cat err.txt)"

# The robots run the same localization: a run with three tags fused range by range, biases estimated.
cat >tags.yaml <<'YAML'
uwb:
  tags: [[0.2, 0.15, 0.3], [0.2, -0.15, 0.3], [-0.2, 0.0, 0.3]]
  estimate_bias: true
ekf:
  update: ranges
YAML
"$formation" run tags.yaml --out run --no-report >out.txt 2>err.txt || fail "run with tags exited $?: $(cat err.txt)"
awk '/estimate RMSE/ { if ($(NF-1) + 0 > 0.05) bad = 1; n++ }
     END { exit (n == 3 && !bad) ? 0 : 1 }' out.txt || fail "estimate RMSE with tags: $(grep 'estimate RMSE' out.txt)"
exit $status
