#!/usr/bin/env bash
# The docs' commands, run as written (ctest `doc_commands`, label docs): every command line of every
# ```sh block in README.md, docs/*.md and examples/*/README.md, in document order, in a fresh copy of
# the repository's files whose build/bin is this build's (what a user has after the README's two
# commands). tests/docs/commands.txt says how each command is run:
#
#   run SECONDS | COMMAND                  runs to the end within SECONDS, exit status 0
#   start SECONDS | COMMAND                a long job (a whole study): runs SECONDS, then Ctrl-C (SIGINT);
#                                          it must not have failed before (exit 0, or stopped by the signal)
#   skip | COMMAND | REASON                not run, for the reason given (printed)
#
# A command the table does not know, or an entry no doc has any more, fails the test: the docs and the
# table stay in step. `export` and `cd` lines apply to the commands after them, as in a user's shell.
# On a machine without root, commands starting with `sudo` are skipped (exit 77 if nothing else ran).
#   doc_commands_test.sh SOURCE_DIR BIN_DIR [FILTER]    (FILTER: run only the commands of files matching it)
set -uo pipefail
SRC=$(realpath "${1:?source dir}")
BIN=$(realpath "${2:?bin dir}")
FILTER=${3:-}
TABLE=$SRC/tests/docs/commands.txt

fail_count=0
fail() { echo "FAIL: $*" >&2; fail_count=$((fail_count + 1)); }

WORK=$(mktemp -d "${TMPDIR:-/tmp}/mrtb-doc-commands-XXXXXX")
cleanup() {
  local rc=$?
  # Whatever a command left running in the copy (a background job) ends with it.
  for p in $(pgrep -f "$WORK/" 2>/dev/null); do [[ $p != $$ ]] && kill -KILL "$p" 2>/dev/null; done
  [[ -n "${MRTB_DOC_KEEP:-}" ]] && echo "kept $WORK" >&2 || rm -rf "$WORK"
  exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# ---- the copy: the repository's files, build/bin = this build ----
COPY=$WORK/mrtb
mkdir -p "$COPY"
if git -C "$SRC" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  (cd "$SRC" && git ls-files -z | xargs -0 cp --parents -t "$COPY" 2>/dev/null)
else
  (cd "$SRC" && tar --exclude='./build*' --exclude='./runs' -cf - .) | (cd "$COPY" && tar -xf -)
fi
mkdir -p "$COPY/build"
ln -s "$BIN" "$COPY/build/bin"
# `sudo X` as root is X (Debian's base system has no sudo).
mkdir -p "$WORK/shim"
if ! command -v sudo >/dev/null; then
  printf '#!/bin/sh\n[ "$(id -u)" -eq 0 ] || { echo "sudo: not root" >&2; exit 1; }\nexec "$@"\n' > "$WORK/shim/sudo"
  chmod +x "$WORK/shim/sudo"
fi
export PATH=$WORK/shim:$PATH
# A package a script installs on first use is installed before the clock of a `start` command runs
# (stopping apt halfway would break the machine's package state).
command -v parallel >/dev/null || bash "$SRC/scripts/install-packages.sh" parallel >/dev/null 2>&1 || true
export HOME=$WORK/home   # ~/... in a command stays inside the copy's scratch
mkdir -p "$HOME"

# ---- the commands of the docs, in order: FILE:LINE <TAB> COMMAND (continuations joined) ----
docs=("$SRC/README.md")
for f in "$SRC"/docs/*.md "$SRC"/examples/*/README.md; do [[ -f "$f" ]] && docs+=("$f"); done
key_of() {  # the command without a trailing comment (two spaces or more, then #) and outer whitespace
  sed -E 's/[[:space:]]{2,}#.*$//; s/^[[:space:]]+//; s/[[:space:]]+$//' <<< "$1"
}
extract() {
  awk -v file="${1#"$SRC"/}" '
    /^```/ { if (inb) { inb = 0 } else { inb = 1; sh = ($0 ~ /^```(sh|bash)[[:space:]]*$/) } next }
    !inb || !sh { next }
    {
      line = $0
      if (cont != "") { sub(/^[ \t]+/, "", line); cmd = cmd " " line } else { cmd = line; at = NR }
      if (line ~ /\\$/) { sub(/\\$/, "", cmd); cont = "y"; next }
      cont = ""
      t = cmd; gsub(/^[ \t]+|[ \t]+$/, "", t)
      if (t == "" || t ~ /^#/) next
      print file ":" at "\t" cmd
    }' "$1"
}

declare -A mode secs reason used
while IFS= read -r l; do
  [[ -z "${l// /}" || "$l" == \#* ]] && continue
  IFS='|' read -r head cmd why <<< "$l"
  head=$(key_of "$head"); cmd=$(key_of "$cmd"); why=$(key_of "${why:-}")
  read -r m s <<< "$head"
  case "$m" in run | start) [[ "$s" =~ ^[0-9]+$ ]] || { fail "commands.txt: '$l': $m needs SECONDS"; continue; } ;;
    skip) [[ -n "$why" ]] || { fail "commands.txt: '$l': skip needs a reason"; continue; } ;;
    *) fail "commands.txt: '$l': mode must be run, start or skip"; continue ;;
  esac
  [[ -z "${mode[$cmd]:-}" ]] || fail "commands.txt: '$cmd' is listed twice"
  mode[$cmd]=$m; secs[$cmd]=${s:-0}; reason[$cmd]=$why
done < "$TABLE"

cd "$COPY" || exit 1
ran=0 skipped=0 n=0
while IFS=$'\t' read -r where cmd; do
  k=$(key_of "$cmd")
  used[$k]=1
  if [[ -n "$FILTER" && "$where" != *"$FILTER"* ]]; then
    # outside the filter: only a shell's own state (export, cd) still applies to what follows
    [[ "$k" =~ ^(export|cd)[[:space:]] && "${mode[$k]:-}" == run ]] && eval "$k"
    continue
  fi
  n=$((n + 1))
  m=${mode[$k]:-}
  if [[ -z "$m" ]]; then
    fail "$where: a command tests/docs/commands.txt does not know (add it with run, start or skip): $k"
    continue
  fi
  if [[ "$m" == skip ]]; then
    echo "skip   $where: $k  [${reason[$k]}]"
    skipped=$((skipped + 1))
    continue
  fi
  if [[ "$k" == sudo* && $(id -u) -ne 0 ]]; then
    echo "skip   $where: $k  [needs root]"
    skipped=$((skipped + 1))
    continue
  fi
  if [[ "$k" =~ ^(export|cd)[[:space:]] ]]; then  # a shell's own state: applies to what follows
    eval "$k" || fail "$where: '$k' failed"
    echo "ok     $where: $k"
    continue
  fi
  log=$WORK/cmd-$n.log
  t0=$SECONDS
  timeout -s INT -k 20 "${secs[$k]}" bash -c "$k" < /dev/null > "$log" 2>&1
  rc=$?
  dt=$((SECONDS - t0))
  ran=$((ran + 1))
  if [[ "$m" == run && $rc -ne 0 ]]; then
    fail "$where: exit $rc after ${dt}s (run, limit ${secs[$k]}s): $k"
    tail -n 15 "$log" | sed 's/^/    /' >&2
  elif [[ "$m" == start && $rc -ne 0 && $rc -ne 124 && $rc -ne 130 ]]; then
    fail "$where: exit $rc after ${dt}s before its ${secs[$k]}s were up (start): $k"
    tail -n 15 "$log" | sed 's/^/    /' >&2
  else
    echo "ok     $where: $k  (${dt}s$([[ $m == start && $rc -ne 0 ]] && echo ", stopped by Ctrl-C as planned"))"
  fi
done < <(for f in "${docs[@]}"; do extract "$f"; done)

if [[ -z "$FILTER" ]]; then
  for k in "${!mode[@]}"; do
    [[ -n "${used[$k]:-}" ]] || fail "commands.txt lists a command no doc has: $k"
  done
fi
echo "doc commands: $n, $ran run, $skipped skipped, $fail_count failed"
((fail_count == 0)) || exit 1
((ran > 0)) || exit 77
exit 0
