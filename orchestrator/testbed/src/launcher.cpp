#include "mrtb/testbed/launcher.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <ifaddrs.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <stdexcept>

#include "mrtb/core/errors.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/link/cyclone_xml.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/testbed/run_files.hpp"

extern char** environ;

namespace mrtb::dds {

namespace fs = std::filesystem;

Launcher Launcher::parse(const std::string& spec) {
  Launcher l;
  const auto sp = spec.find(' ');
  const std::string kind = spec.substr(0, sp), arg = sp == std::string::npos ? "" : spec.substr(sp + 1);
  if (kind == "local" && arg.empty()) return l;
  if ((kind == "netns" || kind == "ssh") && !arg.empty() && arg.find(' ') == std::string::npos) {
    l.kind = kind == "netns" ? Kind::Netns : Kind::Ssh;
    l.target = arg;
    return l;
  }
  throw std::invalid_argument("launcher must be 'local', 'netns NAME' or 'ssh HOST' (got '" + spec + "')");
}

std::string shell_quote(const std::string& s) {
  std::string o = "'";
  for (char c : s) {
    if (c == '\'')
      o += "'\\''";
    else
      o += c;
  }
  return o + "'";
}

std::vector<std::string> netns_argv(const std::string& ip_exe, const std::string& ns, const std::string& exe,
                                    const std::vector<std::string>& args) {
  std::vector<std::string> v{ip_exe, "netns", "exec", ns, exe};
  v.insert(v.end(), args.begin(), args.end());
  return v;
}

std::vector<std::string> ssh_options() {
  return {"-o", "BatchMode=yes",         "-o", "ConnectTimeout=10", "-o", "ServerAliveInterval=5",
          "-o", "ServerAliveCountMax=3", "-T"};
}

std::vector<std::string> ssh_argv(const std::string& target, const std::string& remote_command) {
  std::vector<std::string> v{"ssh"};
  for (auto& o : ssh_options()) v.push_back(o);
  v.insert(v.end(), {target, "--", remote_command});
  return v;
}

std::string ssh_run_command(const std::vector<std::string>& env, const std::string& exe,
                            const std::vector<std::string>& args, const std::string& pidfile, bool ctl_on_stdio) {
  // setsid: a process group of its own on the host; the inner shell records it, then becomes the process.
  // -w: setsid forks (the ssh session's process leads its group) and waits, so the session's process
  // lives as long as the testbed process: sshd keeps its stdin open (the world's control channel) and
  // sends its exit status.
  std::string inner = "echo $$ > ";
  inner += shell_quote(pidfile);
  inner += " && exec env";
  auto word = [&](const std::string& w) {
    inner += ' ';
    inner += shell_quote(w);
  };
  for (auto& e : env) word(e);
  word(exe);
  for (auto& a : args) word(a);
  if (ctl_on_stdio)
    inner += " " + std::to_string(kSshCtlInFd) + "<&0 " + std::to_string(kSshCtlOutFd) + ">&1 1>&2 0</dev/null";
  std::string cmd = "exec setsid -w sh -c ";
  cmd += shell_quote(inner);
  return cmd;
}

std::string ssh_signal_command(const std::string& pidfile, int sig) {
  const std::string f = shell_quote(pidfile);
  return "test -r " + f + " && kill -" + std::to_string(sig) + " -- -\"$(cat " + f + ")\" 2>/dev/null; true";
}

std::string ssh_check_command(const std::string& bin_dir, const std::string& work_dir) {
  return shell_quote(bin_dir + "/mrtb-world") + " --version && " + shell_quote(bin_dir + "/mrtb-agent") +
         " --version && test -r " + shell_quote(work_dir + "/" + kTrialDescriptionFile) + " && echo work-dir-ok";
}

namespace {

std::string find_exe(const std::string& name, std::initializer_list<const char*> fallbacks) {
  if (const char* path = std::getenv("PATH")) {
    std::string p = path;
    size_t a = 0;
    while (a <= p.size()) {
      size_t b = p.find(':', a);
      if (b == std::string::npos) b = p.size();
      std::string cand = p.substr(a, b - a) + "/" + name;
      if (b > a && ::access(cand.c_str(), X_OK) == 0) return cand;
      a = b + 1;
    }
  }
  for (auto f : fallbacks)
    if (::access(f, X_OK) == 0) return f;
  throw std::runtime_error(name + " not found (install " + (name == "ip" ? "iproute2" : "openssh-client") + ")");
}

// find_exe, or the first fallback when it is not installed (check() reports that before any spawn).
std::string exe_path(const std::string& name, std::initializer_list<const char*> fallbacks) {
  try {
    return find_exe(name, fallbacks);
  } catch (const std::runtime_error&) {
    return *fallbacks.begin();
  }
}

// Runs argv (no shell), stdout captured, stdin /dev/null; killed after `timeout_s`. Returns the exit
// status (-1: did not exit normally or timed out).
int run_capture(const std::vector<std::string>& argv, double timeout_s, std::string& out) {
  int p[2];
  if (::pipe2(p, O_CLOEXEC) != 0) return -1;
  std::vector<char*> av;
  for (auto& a : argv) av.push_back(const_cast<char*>(a.c_str()));
  av.push_back(nullptr);
  pid_t pid = ::fork();
  if (pid < 0) {
    ::close(p[0]);
    ::close(p[1]);
    return -1;
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    int nul = ::open("/dev/null", O_RDWR);
    if (nul >= 0) {
      ::dup2(nul, 0);
      ::dup2(nul, 2);
    }
    ::dup2(p[1], 1);
    ::execve(av[0], av.data(), environ);
    ::_exit(127);
  }
  ::close(p[1]);
  const int64_t deadline = mono_ns() + int64_t(timeout_s * 1e9);
  bool timed_out = false;
  for (;;) {
    const int64_t left = deadline - mono_ns();
    if (left <= 0) {
      timed_out = true;
      break;
    }
    pollfd f{p[0], POLLIN, 0};
    int r = ::poll(&f, 1, int(left / 1000000 + 1));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) continue;
    char b[512];
    ssize_t n = ::read(p[0], b, sizeof b);
    if (n > 0)
      out.append(b, size_t(n));
    else if (n == 0 || errno != EINTR)
      break;
  }
  ::close(p[0]);
  if (timed_out) ::kill(-pid, SIGKILL);
  int st = 0;
  while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {}
  if (timed_out || !WIFEXITED(st)) return -1;
  return WEXITSTATUS(st);
}

std::mutex g_remote_mu;
std::map<pid_t, LaunchCmd> g_remote;

// "NAME ADDRESS" lines (ADDRESS empty for an interface's link entry) of this process's namespace.
std::string interface_lines() {
  ifaddrs* all = nullptr;
  if (::getifaddrs(&all) != 0) return "!getifaddrs: " + std::string(std::strerror(errno));
  std::string out;
  for (ifaddrs* i = all; i; i = i->ifa_next) {
    if (!i->ifa_name) continue;
    char b[INET6_ADDRSTRLEN] = "";
    if (i->ifa_addr && i->ifa_addr->sa_family == AF_INET)
      ::inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(i->ifa_addr)->sin_addr, b, sizeof b);
    else if (i->ifa_addr && i->ifa_addr->sa_family == AF_INET6)
      ::inet_ntop(AF_INET6, &reinterpret_cast<const sockaddr_in6*>(i->ifa_addr)->sin6_addr, b, sizeof b);
    out += std::string(i->ifa_name) + " " + b + "\n";
  }
  ::freeifaddrs(all);
  return out;
}

// The lines of interface_lines() in network namespace `ns`, from a child process that enters it.
std::string interface_lines_in(const std::string& ns) {
  int p[2];
  if (::pipe2(p, O_CLOEXEC) != 0) return "!pipe: " + std::string(std::strerror(errno));
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(p[0]);
    ::close(p[1]);
    return "!fork: " + std::string(std::strerror(errno));
  }
  if (pid == 0) {
    ::close(p[0]);
    std::string text;
    int fd = ::open(("/run/netns/" + ns).c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) fd = ::open(("/var/run/netns/" + ns).c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0)
      text = "!cannot open it: " + std::string(std::strerror(errno));
    else if (::setns(fd, CLONE_NEWNET) != 0)
      text = "!cannot enter it: " + std::string(std::strerror(errno));
    else
      text = interface_lines();
    for (size_t off = 0; off < text.size();) {
      const ssize_t n = ::write(p[1], text.data() + off, text.size() - off);
      if (n <= 0) break;
      off += size_t(n);
    }
    ::_exit(0);
  }
  ::close(p[1]);
  std::string text;
  char b[4096];
  for (;;) {
    const ssize_t n = ::read(p[0], b, sizeof b);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    text.append(b, size_t(n));
  }
  ::close(p[0]);
  while (::waitpid(pid, nullptr, 0) < 0 && errno == EINTR) {}
  return text;
}

// An address in inet_ntop's form (anything that is not an address: as given).
std::string canonical_address(const std::string& a) {
  unsigned char raw[16];
  char b[INET6_ADDRSTRLEN];
  if (::inet_pton(AF_INET, a.c_str(), raw) == 1 && ::inet_ntop(AF_INET, raw, b, sizeof b)) return b;
  if (::inet_pton(AF_INET6, a.c_str(), raw) == 1 && ::inet_ntop(AF_INET6, raw, b, sizeof b)) return b;
  return a;
}

}  // namespace

std::vector<NetInterface> network_interfaces(const std::string& netns) {
  const std::string text = netns.empty() ? interface_lines() : interface_lines_in(netns);
  if (!text.empty() && text[0] == '!') throw std::runtime_error(text.substr(1));
  std::vector<NetInterface> out;
  size_t a = 0;
  while (a < text.size()) {
    size_t e = text.find('\n', a);
    if (e == std::string::npos) e = text.size();
    const std::string line = text.substr(a, e - a);
    a = e + 1;
    const size_t sp = line.find(' ');
    if (sp == std::string::npos || sp == 0) continue;
    const std::string name = line.substr(0, sp), addr = line.substr(sp + 1);
    auto it = std::find_if(out.begin(), out.end(), [&](const NetInterface& i) { return i.name == name; });
    if (it == out.end()) it = out.insert(out.end(), NetInterface{name, {}});
    if (!addr.empty()) it->addresses.push_back(addr);
  }
  return out;
}

void check_hosts(const TestbedConfig& tb, const std::string& source) {
  std::vector<std::string> used{tb.world_host};
  used.insert(used.end(), tb.agent_hosts.begin(), tb.agent_hosts.end());
  for (size_t i = 0; i < tb.hosts.size(); ++i) {
    const TestbedConfig::Host& h = tb.hosts[i];
    if (std::find(used.begin(), used.end(), h.name) == used.end()) continue;
    auto fail = [&](const std::string& key, const std::string& why) {
      throw InputError(source + ": key 'testbed.hosts[" + std::to_string(i) + "]." + key + "': " + why);
    };
    const Launcher l = Launcher::parse(h.launcher);
    if (l.kind == Launcher::Kind::Ssh) continue;
    const bool netns = l.kind == Launcher::Kind::Netns;
    const std::string where = netns ? "network namespace '" + l.target + "'" : "this host";
    if (netns) {
      if (!fs::exists("/run/netns/" + l.target) && !fs::exists("/var/run/netns/" + l.target))
        fail("launcher", "network namespace '" + l.target + "' does not exist (`ip netns list` lists them)");
      try {
        (void)find_exe("ip", {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"});
      } catch (const std::runtime_error& e) {
        fail("launcher", e.what());
      }
    }
    std::vector<NetInterface> ifs;
    try {
      ifs = network_interfaces(netns ? l.target : "");
    } catch (const std::runtime_error& e) {
      fail("launcher", where + ": " + e.what());
    }
    const std::string want_if = canonical_address(h.interface), want_addr = canonical_address(h.address);
    bool has_if = false, has_addr = false;
    std::string names, addrs;
    for (auto& f : ifs) {
      has_if = has_if || f.name == h.interface;
      names += (names.empty() ? "" : ", ") + f.name;
      for (auto& ad : f.addresses) {
        has_if = has_if || ad == want_if;
        has_addr = has_addr || ad == want_addr;
        addrs += (addrs.empty() ? "" : ", ") + ad;
      }
    }
    if (!has_if) fail("interface", "no interface '" + h.interface + "' in " + where + " (there: " + names + ")");
    if (!has_addr)
      fail("address",
           h.address + " is not an address of " + where + " (there: " + (addrs.empty() ? "none" : addrs) + ")");
  }
}

Placement::Placement(const TestbedConfig& tb, int robots, int domain, const std::string& discovery_tag,
                     const std::string& local_bin_dir)
    : tb_(tb), robots_(robots), domain_(domain), tag_(discovery_tag), bin_dir_(local_bin_dir) {}

const TestbedConfig::Host* Placement::host_ptr(int k) const {
  if (tb_.hosts.empty()) return nullptr;
  const std::string& name = k == 0 ? tb_.world_host : tb_.agent_hosts[size_t(k - 1) % tb_.agent_hosts.size()];
  for (auto& h : tb_.hosts)
    if (h.name == name) return &h;
  throw std::logic_error("placement: unknown host " + name);
}

bool Placement::over_ssh(int k) const {
  const auto* h = host_ptr(k);
  return h && Launcher::parse(h->launcher).kind == Launcher::Kind::Ssh;
}

std::string Placement::host_of(int k) const {
  const auto* h = host_ptr(k);
  return h ? h->name : std::string();
}

std::string Placement::xml_for_host(const std::string& host) const {
  CycloneXmlOptions o;
  o.domain_id = domain_;
  o.tag = tag_;
  o.max_participants = robots_ + 3;
  o.robots = robots_;
  o.extra_xml = tb_.cyclonedds_xml;
  if (!tb_.hosts.empty()) {
    const TestbedConfig::Host* me = nullptr;
    o.peers.clear();
    std::vector<std::string> used{tb_.world_host};
    used.insert(used.end(), tb_.agent_hosts.begin(), tb_.agent_hosts.end());
    for (auto& h : tb_.hosts) {
      bool is_used = false;
      for (auto& u : used) is_used = is_used || u == h.name;
      if (!is_used) continue;
      if (h.name == host) me = &h;
      bool dup = false;
      for (auto& p : o.peers) dup = dup || p == h.address;
      if (!dup) o.peers.push_back(h.address);
    }
    if (!me) throw std::logic_error("placement: no host " + host);
    o.interface = me->interface;
    o.across_hosts = true;  // timing that does not feed a congested link (cyclone_xml.hpp)
  }
  return cyclone_xml(o);
}

void Placement::write_xml(const std::string& wd) const {
  if (tb_.hosts.empty()) {
    write_file_atomic(wd + "/cyclonedds.xml", xml_for_host(""), kScratch);
    return;
  }
  std::string all;  // cyclonedds.xml: which host got which file, for the record
  for (int k = 0; k <= robots_; ++k) {
    const std::string h = host_of(k);
    if (all.find("cyclonedds-" + h + ".xml") != std::string::npos) continue;
    write_file_atomic(wd + "/cyclonedds-" + h + ".xml", xml_for_host(h), kScratch);
    all += "<!-- host " + h + ": cyclonedds-" + h + ".xml -->\n";
  }
  write_file_atomic(wd + "/cyclonedds.xml", "<!-- testbed.hosts: one Cyclone configuration per host -->\n" + all,
                    kScratch);
}

void Placement::check(const std::string& wd) const {
  std::vector<std::string> done;
  for (int k = 0; k <= robots_; ++k) {
    const auto* h = host_ptr(k);
    if (!h) return;
    bool seen = false;
    for (auto& d : done) seen = seen || d == h->name;
    if (seen) continue;
    done.push_back(h->name);
    const Launcher l = Launcher::parse(h->launcher);
    if (l.kind == Launcher::Kind::Netns) {
      (void)find_exe("ip", {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"});
      if (!fs::exists("/var/run/netns/" + l.target) && !fs::exists("/run/netns/" + l.target))
        throw std::runtime_error("host " + h->name + ": network namespace '" + l.target + "' does not exist");
    } else if (l.kind == Launcher::Kind::Ssh) {
      const std::string ssh = find_exe("ssh", {"/usr/bin/ssh"});
      const std::string bin = h->bin_dir.empty() ? bin_dir_ : h->bin_dir;
      auto argv = ssh_argv(l.target, ssh_check_command(bin, wd));
      argv[0] = ssh;
      std::string out;
      const int rc = run_capture(argv, 30.0, out);
      const std::string want = testbed_version_line();
      if (rc == 255 || rc == -1)
        throw std::runtime_error("host " + h->name + ": ssh " + l.target + " failed (status " + std::to_string(rc) +
                                 "; needs key-based login, BatchMode)");
      size_t a = out.find('\n'), b = a == std::string::npos ? a : out.find('\n', a + 1);
      const std::string w = out.substr(0, a), ag = a == std::string::npos ? "" : out.substr(a + 1, b - a - 1);
      if (w != want || ag != want)
        throw std::runtime_error("host " + h->name + ": " + bin + "/mrtb-world or mrtb-agent is not '" + want +
                                 "' there (got '" + (w != want ? w : ag) + "')");
      if (out.find("work-dir-ok") == std::string::npos)
        throw std::runtime_error("host " + h->name + ": cannot read " + wd + "/" + kTrialDescriptionFile +
                                 " there (the run folder must be on a filesystem shared at the same path)");
    }
  }
}

LaunchCmd Placement::command(int k, const std::string& exe_name, const std::vector<std::string>& args,
                             const std::vector<std::string>& env, const std::string& wd, int cpu, bool ctl) const {
  LaunchCmd c;
  c.env = env;
  c.cpu = cpu;
  const auto* h = host_ptr(k);
  const std::string local_exe = bin_dir_ + "/" + exe_name;
  if (!h) {
    c.exe = local_exe;
    c.args = args;
    return c;
  }
  const std::string xml = wd + "/cyclonedds-" + h->name + ".xml";
  for (auto& e : c.env)
    if (e.rfind("CYCLONEDDS_URI=", 0) == 0) e = "CYCLONEDDS_URI=file://" + xml;
  const Launcher l = Launcher::parse(h->launcher);
  switch (l.kind) {
    case Launcher::Kind::Local:
      c.exe = local_exe;
      c.args = args;
      break;
    case Launcher::Kind::Netns: {
      c.exe = exe_path("ip", {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"});
      auto v = netns_argv(c.exe, l.target, local_exe, args);
      c.args.assign(v.begin() + 1, v.end());
      break;
    }
    case Launcher::Kind::Ssh: {
      std::vector<std::string> pass;  // only the testbed's own variables travel
      for (auto& e : c.env)
        if (e.rfind("CYCLONEDDS_URI=", 0) == 0 || e.rfind("MRTB_", 0) == 0) pass.push_back(e);
      const std::string bin = h->bin_dir.empty() ? bin_dir_ : h->bin_dir;
      c.remote_pidfile = wd + "/." + host_of(k) + "-" + std::to_string(k) + ".pgid";
      auto v = ssh_argv(l.target, ssh_run_command(pass, bin + "/" + exe_name, args, c.remote_pidfile, ctl));
      c.exe = exe_path("ssh", {"/usr/bin/ssh"});
      c.args.assign(v.begin() + 1, v.end());
      c.ssh_target = l.target;
      c.ctl_on_stdio = ctl;
      c.cpu = -1;  // the host schedules its own processes
      break;
    }
  }
  return c;
}

void read_transport_stats(const std::string& wd, ProcessRecord& r) {
  r.rexmit_bytes = -1;
  r.rexmit_ms = 0;
  r.blocked_writes = 0;
  r.blocked_write_max_ms = 0;
  std::ifstream f(wd + "/" + r.name + ".transport.yaml");
  std::string k;
  double v = 0;
  while (f >> k >> v) {
    if (k == "rexmit_bytes:")
      r.rexmit_bytes = long(v);
    else if (k == "rexmit_ms:")
      r.rexmit_ms = v;
    else if (k == "blocked_writes:")
      r.blocked_writes = long(v);
    else if (k == "blocked_write_max_ms:")
      r.blocked_write_max_ms = v;
  }
}

void note_remote(pid_t local_pid, const LaunchCmd& c) {
  if (c.ssh_target.empty()) return;
  std::lock_guard<std::mutex> l(g_remote_mu);
  g_remote[local_pid] = c;
}

void signal_remote(pid_t local_pid, int sig) {
  LaunchCmd c;
  {
    std::lock_guard<std::mutex> l(g_remote_mu);
    auto it = g_remote.find(local_pid);
    if (it == g_remote.end()) return;
    c = it->second;
  }
  auto argv = ssh_argv(c.ssh_target, ssh_signal_command(c.remote_pidfile, sig));
  argv[0] = c.exe;
  std::string out;
  (void)run_capture(argv, 15.0, out);
}

void forget_remote(pid_t local_pid) {
  std::lock_guard<std::mutex> l(g_remote_mu);
  g_remote.erase(local_pid);
}

}  // namespace mrtb::dds
