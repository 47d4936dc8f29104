#pragma once
// Where a testbed process runs (testbed.hosts): a launcher per host — `local` (fork/exec), `netns NAME`
// (`ip netns exec NAME ...`, same pid) or `ssh HOST` (the orchestrator's ssh client runs the process on
// HOST; teardown goes through ssh too) — and the Cyclone configuration of each host (its interface,
// unicast peers = every host's address, no multicast). Without hosts every process is local on
// loopback, exactly as before. The runner asks a Placement for each process's command line.
#include <sys/types.h>

#include <string>
#include <vector>

#include "mrtb/orchestrator/config.hpp"
#include "mrtb/testbed/runner.hpp"

namespace mrtb::dds {

struct Launcher {
  enum class Kind { Local, Netns, Ssh };
  Kind kind = Kind::Local;
  std::string target;                              // netns: namespace name; ssh: [user@]host
  static Launcher parse(const std::string& spec);  // "local" | "netns NAME" | "ssh HOST"; std::invalid_argument
};

// POSIX shell single-quoting ("it's" -> 'it'\''s').
std::string shell_quote(const std::string& s);

// ---- command lines (pure functions, unit-tested) ----
// `ip netns exec NS EXE ARGS...` (ip switches the network namespace and execs EXE: same pid).
std::vector<std::string> netns_argv(const std::string& ip_exe, const std::string& ns, const std::string& exe,
                                    const std::vector<std::string>& args);
// The ssh client's options: batch mode (never a password prompt), connect timeout, keep-alives.
std::vector<std::string> ssh_options();
// `ssh OPTIONS TARGET -- REMOTE_COMMAND`
std::vector<std::string> ssh_argv(const std::string& target, const std::string& remote_command);
// The remote shell command that runs EXE ARGS with the variables `env` ("K=V") in a process group of
// its own (setsid), after writing that group's id to `pidfile` (on the host), so teardown can signal it.
// `ctl_on_stdio`: the process's stdin / stdout carry the session's control channel (the ssh client's
// stdin / stdout are the orchestrator's control socket); they become its fds 3 (in) and 4 (out), and
// its stdout goes to its stderr (the ssh client's stderr: the local log).
std::string ssh_run_command(const std::vector<std::string>& env, const std::string& exe,
                            const std::vector<std::string>& args, const std::string& pidfile,
                            bool ctl_on_stdio = false);
// The fds a process launched with the control channel on stdio (ssh) reads and writes it on.
inline constexpr int kSshCtlInFd = 3, kSshCtlOutFd = 4;
// The remote command that sends `sig` to the process group recorded in `pidfile` (no-op when gone).
std::string ssh_signal_command(const std::string& pidfile, int sig);
// The remote command of the pre-flight check: both binaries' --version, and the work dir readable there.
std::string ssh_check_command(const std::string& bin_dir, const std::string& work_dir);

// What to exec for one process.
struct LaunchCmd {
  std::string exe;                // absolute path (ip, ssh, or the testbed binary)
  std::vector<std::string> args;  // argv[1..]
  std::vector<std::string> env;
  int cpu = -1;                            // pin (local and netns only)
  std::string ssh_target, remote_pidfile;  // ssh: for teardown through the same channel
  // The control socket of the session goes to the launched program's stdin and stdout (ssh forwards
  // them; the remote process reads fd kSshCtlInFd and writes kSshCtlOutFd), not to its fd 3.
  bool ctl_on_stdio = false;
};

// One run's (or session's) processes on hosts: world = process 0, agent r = process r + 1.
class Placement {
 public:
  Placement() = default;
  Placement(const TestbedConfig& tb, int robots, int domain, const std::string& discovery_tag,
            const std::string& local_bin_dir);
  bool multi_host() const { return !tb_.hosts.empty(); }
  // Writes the Cyclone config(s) into `wd`: cyclonedds.xml (every host's, one file per host
  // cyclonedds-HOST.xml as well with testbed.hosts).
  void write_xml(const std::string& wd) const;
  // Pre-flight, before anything is spawned: netns namespaces exist; ssh hosts answer, run the same
  // mrtb version and see `wd` (a shared filesystem). Throws std::runtime_error with a one-line reason.
  void check(const std::string& wd) const;
  std::string host_of(int k) const;  // "" without hosts
  // Process k's command: `exe_name` (mrtb-world / mrtb-agent) with `args`, `env` (the variables of
  // this process to pass on, CYCLONEDDS_URI pointing at wd/cyclonedds.xml), pinned to `cpu`. `ctl`:
  // the process takes the session's control socket (the world).
  LaunchCmd command(int k, const std::string& exe_name, const std::vector<std::string>& args,
                    const std::vector<std::string>& env, const std::string& wd, int cpu, bool ctl = false) const;
  // Process k's host is an ssh host: a control socket reaches it over the ssh client's stdio.
  bool over_ssh(int k) const;
  std::string xml_for_host(const std::string& host) const;  // "" = the single-host (loopback) config

 private:
  const TestbedConfig::Host* host_ptr(int k) const;
  TestbedConfig tb_;
  int robots_ = 0, domain_ = 0;
  std::string tag_, bin_dir_;
};

// A network interface and its addresses (numeric text, as inet_ntop writes them).
struct NetInterface {
  std::string name;
  std::vector<std::string> addresses;
};
// The interfaces of this process's network namespace (`netns` empty) or of the named one (entered in a
// child process; needs the rights `ip netns exec` needs). Throws std::runtime_error with the reason.
std::vector<NetInterface> network_interfaces(const std::string& netns = "");
// testbed.hosts against this machine, before anything runs: every host a process is placed on has its
// network namespace (netns), an interface `interface` (by name, or one holding that address) and the
// address `address`, there (local and netns hosts; an ssh host is checked through ssh before its
// run's first spawn, Placement::check). Throws InputError "SOURCE: key 'testbed.hosts[i].KEY': reason".
void check_hosts(const TestbedConfig& tb, const std::string& source);

// The process's per-trial retransmission figures (WD/<name>.transport.yaml, written by the process)
// into `r` (-1 when the process wrote none, e.g. a failed trial).
void read_transport_stats(const std::string& wd, ProcessRecord& r);

// Teardown of ssh-launched processes through ssh: the runner notes each one at spawn, signals it
// before signalling the local ssh client, and forgets it once reaped. No-ops for local processes.
void note_remote(pid_t local_pid, const LaunchCmd& c);
void signal_remote(pid_t local_pid, int sig);
void forget_remote(pid_t local_pid);

}  // namespace mrtb::dds
