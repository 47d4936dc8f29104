#!/usr/bin/env bash
# The testbed processes carry nothing of the orchestrator: neither their shared libraries (ldd) nor their
# symbols (nm) show ncurses, CLI11 or the run config's loader.
#   process_links_test.sh MRTB MRTB-WORLD MRTB-AGENT MRTB-ZYGOTE
# MRTB (the tool, which has all of them) is the control: the same checks must find them there.
set -u
tool=$1
shift
libs='libncurses|libcurses|libform|libtinfo|libpanel'
syms='CLI::|mrtb::load_run_config|mrtb::parse_run_config|mrtb::dump_run_config|mrtb::dds::session_key'
findings() {  # what of the orchestrator binary $1 carries, one line each
  ldd "$1" | grep -E "$libs"
  nm -C "$1" | grep -E "$syms" | head -3
}
[ -n "$(nm -C "$tool" | grep -E "$syms")" ] || { echo "control: no orchestrator symbols found in $tool"; exit 1; }
[ -n "$(ldd "$tool" | grep -E "$libs")" ] || { echo "control: no curses library found in $tool"; exit 1; }
rc=0
for exe in "$@"; do
  found=$(findings "$exe")
  if [ -n "$found" ]; then
    echo "$exe carries the orchestrator's:"
    echo "$found"
    rc=1
  else
    echo "$exe: none of $libs, none of $syms"
  fi
done
exit $rc
