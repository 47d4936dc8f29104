#pragma once
// The orchestrator's side of mrtb-zygote (zygote/src/zygote_main.cpp; docs/testbed.md,
// "Process launch"): local mrtb-agent / mrtb-world processes are forked from one pre-loaded zygote
// instead of fork+exec, keeping every supervision guarantee of supervision.cpp's spawn (the child is
// the orchestrator's own child, own process group, PDEATHSIG, descriptors, environment, argv, CPU).
// On by default; MRTB_ZYGOTE=off (or 0) turns it off. If the zygote cannot start or dies, spawns fall
// back to fork+exec for the rest of the process, with one warning on stderr.
#include <sys/types.h>

#include <string>
#include <vector>

namespace mrtb::dds {

// MRTB_ZYGOTE: unset / on / 1 -> true; off / 0 -> false; anything else: InputError.
bool zygote_enabled();
// Forks `argv` (argv[0] = .../mrtb-agent or .../mrtb-world) from the zygote next to it, with `env`,
// fd 1 and 2 = `log_fd`, fd 3 = `ctl_fd` (if >= 0), `keep_fd` (if > 3) under its own number, pinned to
// `cpu` (-1: not). Returns the child's pid (the caller's child), or -1: not done (not a testbed binary,
// zygote off or unavailable): fork+exec.
pid_t zygote_spawn(const std::vector<std::string>& argv, const std::vector<std::string>& env, int log_fd, int ctl_fd,
                   int cpu, int keep_fd = -1);
// The running zygote's pid (-1: none), and whether it has failed (spawns fall back); for tests.
pid_t zygote_pid();
bool zygote_failed();

}  // namespace mrtb::dds
