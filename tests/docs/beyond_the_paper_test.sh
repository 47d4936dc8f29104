#!/usr/bin/env bash
# docs/figures/beyond-the-paper.md is what scripts/beyond-the-paper.py writes from the sweep tables
# stored beside it (ctest `beyond_the_paper_page`): the page as committed passes the check; a number
# typed into the page fails it; a table changed changes the sentences built from it (an overlap
# statement follows the intervals).
#   beyond_the_paper_test.sh SOURCE_DIR PYTHON
set -euo pipefail
SRC=$(realpath "${1:?source dir}")
PY=${2:?python}
GEN=$SRC/scripts/beyond-the-paper.py
tmp=$(mktemp -d "${TMPDIR:-/tmp}/mrtb-btp.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$PY" "$GEN" check "$SRC/docs/figures" || fail "the committed page differs from the generator's"

# A copy of the page and its tables.
copy() {
  rm -rf "$tmp/f"
  mkdir -p "$tmp/f"
  cp "$SRC/docs/figures/beyond-the-paper.md" "$tmp/f/"
  for s in loss burst delay rate; do
    mkdir -p "$tmp/f/beyond-the-paper/$s"
    cp "$SRC/docs/figures/beyond-the-paper/$s/"*.csv "$SRC/docs/figures/beyond-the-paper/$s/report.md" \
       "$tmp/f/beyond-the-paper/$s/"
  done
}

# A typed edit of one number in the page.
copy
flat() { tr '\n' ' ' < "$tmp/f/beyond-the-paper.md" | sed 's/  */ /g'; }
grep -qF 'R = +17.6 % [+15.3, +19.9]' <(flat) || fail "the page lacks ACBBA's 400 B/s cost"
perl -0pi -e 's/\[\+15\.3,(\s+)\+19\.9\]/[+15.3,$1+19.8]/' "$tmp/f/beyond-the-paper.md"
grep -qF 'R = +17.6 % [+15.3, +19.8]' <(flat) || fail "could not edit the page"
if "$PY" "$GEN" check "$tmp/f" 2>/dev/null; then fail "a typed number passed the check"; fi

# ACBBA's 100 B/s interval moved above its 200 B/s one: the two are then said to separate.
copy
want='200 B/s to 100 B/s ([+38.8, +44.8], [+34.0, +41.7])'
grep -qF "they overlap from $want" <(flat) ||
  fail "the page does not say ACBBA's 200 and 100 B/s intervals overlap"
sed -i 's/^\(t10,ACBBA,J_sum,rate_100,10,1,,95.83333333,0.998,12,\)37.85391304,34.04733461,41.74783767,/\150,46,54,/' \
  "$tmp/f/beyond-the-paper/rate/channel_sweep.csv"
grep -q '^t10,ACBBA,J_sum,rate_100,.*,50,46,54,' "$tmp/f/beyond-the-paper/rate/channel_sweep.csv" ||
  fail "could not change the 100 B/s row"
if "$PY" "$GEN" check "$tmp/f" 2>/dev/null; then fail "a changed table left the page as it was"; fi
"$PY" "$GEN" write "$tmp/f"
grep -qF '200 B/s to 100 B/s ([+38.8, +44.8], [+46.0, +54.0])' <(flat) || fail "no separation statement"
if grep -qF "$want" <(flat); then fail "the old overlap statement remains"; fi
echo "beyond-the-paper page: generated from its tables"
