#!/usr/bin/env bash
# The DDS domain lease directory (docs/testbed.md, "Domain ids"), as a user meets it through `mrtb run`:
# leases live in $XDG_RUNTIME_DIR/mrtb (else /tmp/mrtb-domains-<uid>), a real directory owned by the
# user with mode 0700. A symbolic link planted there (to a decoy folder), a directory of mode 0777, a
# directory owned by another user (root only: chown to nobody) and a plain file are each refused with
# exit 2 and one line naming the path, before any process starts, and the planted thing is left as it
# was (its target too). A fresh XDG_RUNTIME_DIR gets mrtb/ with mode 0700 and lock files of mode 0600.
# As root, the same in /tmp itself, inside a private mount namespace with its own tmpfs on /tmp (the
# real /tmp is never touched): symbolic links planted at both /tmp/mrtb-domains (the shared directory
# of earlier versions) and /tmp/mrtb-domains-0 are refused and the decoy is untouched; and another
# user (nobody) holding the lock of every domain id, in that old shared directory and in a directory
# of its own, does not keep root's run from its domain.
#   lease_dir_test.sh MRTB_EXE SOURCE_DIR
set -euo pipefail
MRTB=${1:?mrtb executable}
SRC=${2:?source dir}
MRTB=$(realpath "$MRTB")
SRC=$(realpath "$SRC")

WORK=$(mktemp -d "${TMPDIR:-/tmp}/mrtb-lease-XXXXXX")
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  chmod -R u+rwx "$WORK" 2>/dev/null || true
  rm -rf "$WORK"
  exit $rc
}
trap cleanup EXIT INT TERM
fail() { echo "FAIL: $*" >&2; exit 1; }

sed -e "s#scenarios/#$SRC/configs/scenarios/#" -e 's/num_trials: 2/num_trials: 1/' -e 's/wall_clock_limit_s: 60/wall_clock_limit_s: 120/' \
  "$SRC/configs/smoke-2robots.yaml" >"$WORK/c.yaml"

# The state of a path, for "left as it was": type, mode, owner, and what a folder holds / a file says.
state() {
  local p=$1
  if [ -L "$p" ]; then echo "link -> $(readlink "$p")"; return; fi
  stat -c '%F %a %u' "$p"
  if [ -d "$p" ]; then (cd "$p" && ls -A); elif [ -f "$p" ]; then cat "$p"; fi
}

# refused XDG NAME PATH WHAT...: `mrtb run` with XDG_RUNTIME_DIR=XDG exits 2 with one line naming PATH,
# writes no output folder, and leaves every WHAT path as it was.
refused() {
  local xdg=$1 name=$2 path=$3
  shift 3
  local before=() w
  for w in "$@"; do before+=("$(state "$w")"); done
  local rc=0
  XDG_RUNTIME_DIR=$xdg "$MRTB" run "$WORK/c.yaml" --out "$WORK/out-$name" --quiet >"$WORK/$name.out" 2>"$WORK/$name.err" || rc=$?
  [ "$rc" = 2 ] || fail "$name: exit $rc, expected 2; stderr: $(cat "$WORK/$name.err")"
  [ "$(wc -l <"$WORK/$name.err")" = 1 ] || fail "$name: expected one line on stderr, got: $(cat "$WORK/$name.err")"
  grep -qF "lease directory $path:" "$WORK/$name.err" || fail "$name: the message does not name $path: $(cat "$WORK/$name.err")"
  [ ! -e "$WORK/out-$name" ] || fail "$name: an output folder was written"
  local i=0
  for w in "$@"; do
    [ "$(state "$w")" = "${before[$i]}" ] || fail "$name: $w changed: '${before[$i]}' -> '$(state "$w")'"
    i=$((i + 1))
  done
  echo "ok: $name refused: $(cat "$WORK/$name.err")"
}

# A planted symbolic link to a decoy folder (0700, one file).
X=$WORK/xdg-link && mkdir -m 700 "$X" "$WORK/decoy" && echo keep >"$WORK/decoy/file"
ln -s "$WORK/decoy" "$X/mrtb"
refused "$X" symlink "$X/mrtb" "$X/mrtb" "$WORK/decoy" "$WORK/decoy/file"
# A dangling one: nothing is created at its target.
X=$WORK/xdg-dangling && mkdir -m 700 "$X" && ln -s "$WORK/nowhere" "$X/mrtb"
refused "$X" dangling "$X/mrtb" "$X/mrtb"
[ ! -e "$WORK/nowhere" ] || fail "dangling: its target was created"
# A directory others may write.
X=$WORK/xdg-0777 && mkdir -m 700 "$X" && mkdir "$X/mrtb" && chmod 0777 "$X/mrtb"
refused "$X" mode0777 "$X/mrtb" "$X/mrtb"
# A plain file.
X=$WORK/xdg-file && mkdir -m 700 "$X" && echo mine >"$X/mrtb"
refused "$X" file "$X/mrtb" "$X/mrtb"
# Another user's directory.
if [ "$(id -u)" -eq 0 ]; then
  X=$WORK/xdg-foreign && mkdir -m 700 "$X" && mkdir -m 700 "$X/mrtb" && chown nobody "$X/mrtb"
  refused "$X" foreign "$X/mrtb" "$X/mrtb"
else
  echo "note: not root, so no directory of another user can be made: that case is not run"
fi

# A fresh XDG_RUNTIME_DIR: the run takes a domain there.
X=$WORK/xdg-fresh && mkdir -m 700 "$X"
XDG_RUNTIME_DIR=$X "$MRTB" run "$WORK/c.yaml" --out "$WORK/out-fresh" --quiet >"$WORK/fresh.out" 2>&1 ||
  fail "fresh: mrtb run failed: $(cat "$WORK/fresh.out")"
[ "$(stat -c %a "$X/mrtb")" = 700 ] || fail "fresh: $X/mrtb has mode $(stat -c %a "$X/mrtb")"
locks=$(find "$X/mrtb" -name '*.lock' | wc -l)
[ "$locks" -ge 1 ] || fail "fresh: no lock file in $X/mrtb"
[ -z "$(find "$X/mrtb" -name '*.lock' ! -perm 600)" ] || fail "fresh: a lock file not of mode 0600"
echo "ok: a fresh XDG_RUNTIME_DIR got mrtb/ (0700) and $locks lock file(s) (0600)"

if [ "$(id -u)" -ne 0 ]; then
  echo "note: not root, so the /tmp cases (private mount namespace) are not run"
  exit 0
fi
if ! unshare -m --propagation private true 2>/dev/null; then
  echo "note: no private mount namespace here (unshare -m refused), so the /tmp cases are not run"
  exit 0
fi

# /tmp itself, in a private mount namespace on a tmpfs of its own. The tmpfs hides whatever lives in
# /tmp ($WORK, and the source and build folders when the repository was cloned there), so the
# programs, the config and its scenarios are copied in after the mount, through directory descriptors
# opened before it.
unshare -m --propagation private env -u XDG_RUNTIME_DIR MRTB="$MRTB" SRC="$SRC" bash -euo pipefail -c '
  fail() { echo "FAIL: $*" >&2; exit 1; }
  exec 7<"$SRC" 8<"$(dirname "$MRTB")"
  mount -t tmpfs -o mode=1777 mrtb-lease-test /tmp
  cd /tmp
  mkdir -m 700 /tmp/bin /tmp/scenarios
  for p in mrtb mrtb-world mrtb-agent mrtb-zygote; do cp /proc/self/fd/8/$p /tmp/bin/; done
  MRTB=/tmp/bin/mrtb
  cp /proc/self/fd/7/configs/scenarios/* /tmp/scenarios/
  sed -e "s#scenarios/#/tmp/scenarios/#" -e "s/num_trials: 2/num_trials: 1/" /proc/self/fd/7/configs/smoke-2robots.yaml >c.yaml
  exec 7<&- 8<&-
  mkdir -m 700 /tmp/decoy && echo keep >/tmp/decoy/file
  ln -s /tmp/decoy /tmp/mrtb-domains && ln -s /tmp/decoy /tmp/mrtb-domains-0
  rc=0
  "$MRTB" run c.yaml --out /tmp/out-link --quiet >/tmp/link.out 2>/tmp/link.err || rc=$?
  [ "$rc" = 2 ] || fail "/tmp symlink: exit $rc, expected 2: $(cat /tmp/link.err)"
  grep -qF "lease directory /tmp/mrtb-domains-0: is a symbolic link" /tmp/link.err || fail "/tmp symlink: $(cat /tmp/link.err)"
  [ "$(stat -c "%a %u" /tmp/decoy)" = "700 0" ] || fail "/tmp symlink: the decoy is now $(stat -c "%a %u" /tmp/decoy)"
  [ "$(ls -A /tmp/decoy)" = file ] || fail "/tmp symlink: the decoy now holds $(ls -A /tmp/decoy)"
  echo "ok: /tmp symlink refused: $(cat /tmp/link.err)"
  rm /tmp/mrtb-domains /tmp/mrtb-domains-0
  # nobody holds every lock, in the old shared directory and in one of its own
  setpriv --reuid=65534 --regid=65534 --clear-groups /usr/bin/python3 -c "
import fcntl, os, time
os.umask(0)
held = []
for d in (\"/tmp/mrtb-domains\", \"/tmp/mrtb-domains-65534\"):
    os.mkdir(d, 0o1777 if d.endswith(\"domains\") else 0o700)
    for i in range(0, 233):
        f = os.open(\"%s/%d.lock\" % (d, i), os.O_RDWR | os.O_CREAT, 0o666)
        fcntl.flock(f, fcntl.LOCK_EX)
        held.append(f)
open(\"/tmp/held\", \"w\").close()
time.sleep(600)
" &
  holder=$!
  for _ in $(seq 1 500); do [ -e /tmp/held ] && break; sleep 0.1; done
  [ -e /tmp/held ] || fail "the lock holder did not start"
  rc=0
  "$MRTB" run c.yaml --out /tmp/out-held --quiet >/tmp/held.out 2>&1 || rc=$?
  kill "$holder"; wait "$holder" 2>/dev/null || true
  [ "$rc" = 0 ] || fail "another user holding every lock kept root from a domain: exit $rc: $(cat /tmp/held.out)"
  echo "ok: another user holding every lock (old shared directory and its own) did not block root: $(cat /tmp/held.out)"
'
echo "PASS"
