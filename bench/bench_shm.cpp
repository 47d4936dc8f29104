// mrtb-bench-shm: does Cyclone DDS shared memory (iceoryx) pay for the testbed's traffic?
//   Separate processes on loopback reproduce the testbed's per-event pattern: a coordinator and A agents
//   (default 4); each event the coordinator writes a WAKE to one agent (round robin, a partition per
//   agent), the agent waits until it has every data sample published before the event (the testbed's
//   `deliver` list), writes M data samples (fixed size, 152 bytes) that the other agents receive, flushes
//   and writes a report back. Types: bench/bench_shm.idl (fixed size, as iceoryx needs).
//   Configurations, alternated run by run so that they see the same machine load:
//     udp    the testbed's XML (mrtb::dds::cyclone_xml: WriteBatch + flush) and QoS (reliable keep-all,
//            volatile, data ignorelocal participant: link/src/common.cpp)
//     udpq   the same XML with the QoS shared memory needs (keep-last depth D, ignorelocal none)
//     shm    udpq + <SharedMemory><Enable>true</Enable></SharedMemory> with iox-roudi running
//   Per run: CPU per event of all processes (CLOCK_PROCESS_CPUTIME_ID of every process over the
//   measured events, plus RouDi's from /proc/PID/schedstat), context switches per event, the event
//   round trip (WAKE written -> report taken, median and p90), whether every data sample arrived
//   (lossless) and whether Cyclone reports shared memory on the writers (dds_is_shared_memory_available).
//   Then the same with one agent and no data (a 2-process ping-pong: command -> report).
//   First, with RouDi running, a probe: is shared memory available for the testbed's own types
//   (idl/mrtb_types.idl, not fixed size), and does a DataMsg travel between two processes whose
//   partitions do not match (possible only through iceoryx, which ignores partitions in 0.10.2)?
//   Medians over the runs per configuration are printed last. RouDi is started and stopped here (by
//   pid); without iox-roudi on PATH only the UDP configurations run.
//   mrtb-bench-shm [--runs R] [--events N] [--warmup W] [--msgs M] [--agents A] [--depth D]
//                  [--cpu C|-1] [--modes udp,udpq,shm] [--pingpong 0|1] [--xml FRAGMENT]
#include <dds/dds.h>
#include <dds/ddsc/dds_loan_api.h>
#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bench_shm.h"
#include "bench_shm.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/link/cyclone_xml.hpp"
#include "mrtb_types.h"
#include "scratch_dir.hpp"

using namespace bench_shm;

namespace {

// ---------------------------------------------------------------- launcher

struct Opts {
  int runs = 5;
  long events = 20000;
  long warmup = 500;
  int msgs = 2;
  int agents = 4;
  int depth = 64;
  int cpu = 0;
  bool pingpong = true;
  std::string xml;  // --xml: more children of <Domain> (e.g. to try other Cyclone settings)
  std::vector<std::string> modes{"udp", "udpq", "shm", "shmt"};
};

std::string self_exe() {
  char b[4096];
  const ssize_t n = readlink("/proc/self/exe", b, sizeof b - 1);
  if (n <= 0) die("readlink /proc/self/exe");
  b[n] = 0;
  return b;
}

bool on_path(const std::string& exe) {
  const char* p = std::getenv("PATH");
  std::stringstream ss(p ? p : "");
  std::string d;
  while (std::getline(ss, d, ':'))
    if (!d.empty() && access((d + "/" + exe).c_str(), X_OK) == 0) return true;
  return false;
}

// Sum of every thread's run time (/proc/PID/task/*/schedstat): RouDi has several threads.
int64_t process_ns(pid_t pid) {
  int64_t sum = 0;
  std::error_code ec;
  for (auto& e : std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec)) {
    std::ifstream f(e.path() / "schedstat");
    int64_t run = 0;
    if (f >> run) sum += run;
  }
  return sum;
}

std::set<std::string> dev_shm() {
  std::set<std::string> s;
  std::error_code ec;
  for (auto& e : std::filesystem::directory_iterator("/dev/shm", ec)) s.insert(e.path().filename().string());
  return s;
}

struct Roudi {
  pid_t pid = -1;
  std::string config;

  // Small memory pools: a sample chunk is the 152..224-byte payload plus iceoryx's and Cyclone's headers.
  bool start(const std::string& dir) {
    config = dir + "/roudi.toml";
    std::ofstream(config) << "[general]\nversion = 1\n\n[[segment]]\n\n[[segment.mempool]]\nsize = 512\ncount = 4096\n\n"
                             "[[segment.mempool]]\nsize = 4096\ncount = 256\n";
    int fd[2];
    if (pipe(fd) != 0) die("pipe");
    pid = fork();
    if (pid < 0) die("fork");
    if (pid == 0) {
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      dup2(fd[1], 1);
      dup2(fd[1], 2);
      close(fd[0]);
      close(fd[1]);
      execlp("iox-roudi", "iox-roudi", "-c", config.c_str(), "-l", "warning", (char*)nullptr);
      _exit(127);
    }
    close(fd[1]);
    // RouDi's "ready for clients" is logged at info level, which -l warn hides: wait for its management
    // segment instead (and for RouDi still being alive).
    const int64_t deadline = now_ns() + 10'000'000'000LL;
    for (;;) {
      int st = 0;
      if (waitpid(pid, &st, WNOHANG) == pid) {
        char buf[2048];
        const ssize_t n = read(fd[0], buf, sizeof buf - 1);
        std::fprintf(stderr, "iox-roudi exited at start: %.*s\n", int(n > 0 ? n : 0), buf);
        close(fd[0]);
        pid = -1;
        return false;
      }
      if (dev_shm().count("iceoryx_mgmt")) break;
      if (now_ns() > deadline) {
        stop();
        close(fd[0]);
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    // Keep draining its output so that it never blocks on a full pipe.
    std::thread([r = fd[0]] {
      char b[4096];
      while (read(r, b, sizeof b) > 0) {
      }
      close(r);
    }).detach();
    return true;
  }
  void stop() {
    if (pid <= 0) return;
    kill(pid, SIGTERM);
    int st = 0;
    for (int i = 0; i < 500; ++i) {
      if (waitpid(pid, &st, WNOHANG) == pid) {
        pid = -1;
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    kill(pid, SIGKILL);
    waitpid(pid, &st, 0);
    pid = -1;
  }
};

Roudi g_roudi;
std::vector<pid_t> g_children;

void on_signal(int) {
  for (pid_t p : g_children) kill(p, SIGKILL);
  if (g_roudi.pid > 0) kill(g_roudi.pid, SIGTERM);
  _exit(130);
}

struct RunResult {
  std::map<std::string, double> v;
  bool ok = false;
};

RunResult run_once(const Opts& o, const std::string& mode, int agents, int msgs, const std::string& dir, int seq) {
  RunResult res;
  mrtb::dds::CycloneXmlOptions xo;
  xo.domain_id = 221;
  xo.tag = "bench-shm-" + std::to_string(getpid()) + "-" + std::to_string(seq);
  xo.max_participants = agents + 2;
  const bool shm = mode == "shm" || mode == "shmt";
  if (shm) xo.extra_xml = "    <SharedMemory><Enable>true</Enable><LogLevel>warn</LogLevel></SharedMemory>\n";
  if (!o.xml.empty()) xo.extra_xml += o.xml + "\n";
  const std::string xml = dir + "/cyclonedds-" + mode + ".xml";
  std::ofstream(xml) << mrtb::dds::cyclone_xml(xo);

  const bool shm_qos = mode != "udp";
  auto argv_of = [&](const std::string& role, int id) {
    return std::vector<std::string>{self_exe(), "--role", role, "--id", std::to_string(id), "--agents",
                                    std::to_string(agents), "--msgs", std::to_string(msgs), "--events",
                                    std::to_string(o.events), "--warmup", std::to_string(o.warmup), "--depth",
                                    std::to_string(o.depth), "--shm-qos", shm_qos ? "1" : "0", "--cmd-topics",
                                    mode == "shmt" ? "1" : "0"};
  };
  int out[2];
  if (pipe(out) != 0) die("pipe");
  auto spawn = [&](const std::vector<std::string>& args, bool capture) {
    const pid_t p = fork();
    if (p < 0) die("fork");
    if (p == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (o.cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET(o.cpu, &set);
        sched_setaffinity(0, sizeof set, &set);
      }
      setenv("CYCLONEDDS_URI", ("file://" + xml).c_str(), 1);
      if (capture) dup2(out[1], 1);
      close(out[0]);
      close(out[1]);
      std::vector<char*> av;
      for (auto& s : args) av.push_back(const_cast<char*>(s.c_str()));
      av.push_back(nullptr);
      execv(av[0], av.data());
      _exit(127);
    }
    g_children.push_back(p);
    return p;
  };
  const int64_t roudi0 = (shm && g_roudi.pid > 0) ? process_ns(g_roudi.pid) : 0;
  const pid_t coord = spawn(argv_of("coord", 0), true);
  for (int i = 0; i < agents; ++i) spawn(argv_of("agent", i), false);
  close(out[1]);
  std::string text;
  char buf[1024];
  ssize_t n;
  while ((n = read(out[0], buf, sizeof buf)) > 0) text.append(buf, size_t(n));
  close(out[0]);
  bool all_ok = true;
  const int64_t deadline = now_ns() + 120'000'000'000LL;
  for (pid_t p : g_children) {
    int st = 0;
    for (;;) {
      const pid_t r = waitpid(p, &st, WNOHANG);
      if (r == p) break;
      if (now_ns() > deadline) {
        kill(p, SIGKILL);
        waitpid(p, &st, 0);
        all_ok = false;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) all_ok = false;
  }
  g_children.clear();
  (void)coord;
  const int64_t roudi1 = (shm && g_roudi.pid > 0) ? process_ns(g_roudi.pid) : 0;
  const auto pos = text.find("RESULT ");
  if (std::getenv("MRTB_BENCH_SHM_VERBOSE")) std::fprintf(stderr, "%s", text.c_str());
  if (pos == std::string::npos || !all_ok) {
    std::fprintf(stderr, "run %s failed%s\n", mode.c_str(), all_ok ? " (no result line)" : " (a process failed)");
    return res;
  }
  std::stringstream ss(text.substr(pos + 7));
  std::string kv;
  while (ss >> kv) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) continue;
    const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    if (k == "shm_writers") {
      res.v["shm_writers"] = std::atof(v.substr(0, v.find('/')).c_str());
      res.v["endpoints"] = std::atof(v.substr(v.find('/') + 1).c_str());
    } else {
      res.v[k] = std::atof(v.c_str());
    }
  }
  // RouDi's CPU over the whole run (start-up and discovery included: an upper bound per event).
  res.v["roudi_us_ev"] = double(roudi1 - roudi0) / double(o.events) / 1e3;
  res.ok = true;
  return res;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}

double loadavg1() {
  std::ifstream f("/proc/loadavg");
  double l = 0;
  f >> l;
  return l;
}

void probe(const std::string& dir) {
  mrtb::dds::CycloneXmlOptions xo;
  xo.domain_id = 221;
  xo.tag = "bench-shm-probe-" + std::to_string(getpid());
  xo.extra_xml = "    <SharedMemory><Enable>true</Enable><LogLevel>warn</LogLevel></SharedMemory>\n";
  const std::string xml = dir + "/cyclonedds-probe.xml";
  std::ofstream(xml) << mrtb::dds::cyclone_xml(xo);
  // This program again in `role`, with the probe's Cyclone config; it dies with us.
  auto start = [&](const char* role) {
    const pid_t c = fork();
    if (c < 0) die("fork");
    if (c == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      setenv("CYCLONEDDS_URI", ("file://" + xml).c_str(), 1);
      const std::string self = self_exe();
      execl(self.c_str(), self.c_str(), "--role", role, (char*)nullptr);
      _exit(127);
    }
    return c;
  };
  int st = 0;
  waitpid(start("probe"), &st, 0);
  std::vector<pid_t> ps;
  for (const char* role : {"probe-r", "probe-w"}) ps.push_back(start(role));
  for (pid_t c : ps) waitpid(c, &st, 0);
}

struct Case {
  std::string name;
  int agents, msgs;
};

// The runs of one case, every mode alternated run by run, then the medians per mode.
void run_case(const Opts& o, const std::vector<std::string>& modes, const Case& c, const std::string& dir, int& seq) {
  const char* cols[] = {"cpu_us_ev", "coord_us_ev", "agents_us_ev", "roudi_us_ev", "ctx_ev", "rtt_med_us", "rtt_p90_us",
                        "wall_us_ev", "dup_ev", "foreign_ev"};
  std::map<std::string, std::vector<RunResult>> by_mode;
  std::map<std::string, int> failed;
  std::printf("\n== %s (%d agent%s, %d data samples per event) ==\n", c.name.c_str(), c.agents, c.agents == 1 ? "" : "s",
              c.msgs);
  std::printf("%-5s %4s %5s %9s %8s %9s %8s %7s %8s %8s %8s %6s %7s %8s %5s\n", "mode", "run", "load", "cpu/ev", "coord",
              "agents", "roudi", "ctx/ev", "rtt_med", "rtt_p90", "wall/ev", "dup/ev", "foreign", "lossless", "shm");
  for (int r = 0; r < o.runs; ++r) {
    for (const auto& m : modes) {
      const double load = loadavg1();
      RunResult res = run_once(o, m, c.agents, c.msgs, dir, seq++);
      if (!res.ok) {
        ++failed[m];
        continue;
      }
      std::printf("%-5s %4d %5.2f %9.1f %8.1f %9.1f %8.2f %7.2f %8.1f %8.1f %8.1f %6.2f %7.2f %8s %2.0f/%-2.0f\n", m.c_str(),
                  r + 1, load, res.v["cpu_us_ev"], res.v["coord_us_ev"], res.v["agents_us_ev"], res.v["roudi_us_ev"],
                  res.v["ctx_ev"], res.v["rtt_med_us"], res.v["rtt_p90_us"], res.v["wall_us_ev"], res.v["dup_ev"], res.v["foreign_ev"],
                  res.v["lossless"] > 0 ? "yes" : "NO", res.v["shm_writers"], res.v["endpoints"]);
      std::fflush(stdout);
      by_mode[m].push_back(res);
    }
  }
  std::printf("medians (%s):\n", c.name.c_str());
  std::printf("%-5s %5s %6s %9s %8s %9s %8s %7s %8s %8s %8s %6s\n", "mode", "runs", "failed", "cpu/ev", "coord", "agents",
              "roudi", "ctx/ev", "rtt_med", "rtt_p90", "wall/ev", "dup/ev");
  std::map<std::string, std::map<std::string, double>> med;
  for (const auto& m : modes) {
    auto& rs = by_mode[m];
    if (rs.empty()) continue;
    for (const char* col : cols) {
      std::vector<double> v;
      for (auto& r : rs) v.push_back(r.v[col]);
      med[m][col] = median(v);
    }
    std::printf("%-5s %5zu %6d %9.1f %8.1f %9.1f %8.2f %7.2f %8.1f %8.1f %8.1f %6.2f\n", m.c_str(), rs.size(), failed[m],
                med[m]["cpu_us_ev"], med[m]["coord_us_ev"], med[m]["agents_us_ev"], med[m]["roudi_us_ev"],
                med[m]["ctx_ev"], med[m]["rtt_med_us"], med[m]["rtt_p90_us"], med[m]["wall_us_ev"], med[m]["dup_ev"]);
  }
  for (const char* sm : {"shm", "shmt"})
    if (med.count(sm) && med.count("udp"))
      std::printf("%s / udp: CPU per event %.2fx (with RouDi %.2fx), round trip %.2fx\n", sm, med[sm]["cpu_us_ev"] / med["udp"]["cpu_us_ev"],
                  (med[sm]["cpu_us_ev"] + med[sm]["roudi_us_ev"]) / med["udp"]["cpu_us_ev"],
                  med[sm]["rtt_med_us"] / med["udp"]["rtt_med_us"]);
}

int launcher(const Opts& o) {
  const auto shm_before = dev_shm();
  std::string dir;
  try {
    dir = mrtb::bench::make_scratch_dir("mrtb-bench-shm");
  } catch (const std::exception&) {
    die("mkdtemp");
  }
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);

  std::vector<std::string> modes = o.modes;
  auto wants_shm = [&] {
    return std::find(modes.begin(), modes.end(), "shm") != modes.end() ||
           std::find(modes.begin(), modes.end(), "shmt") != modes.end();
  };
  if (wants_shm()) {
    std::string why;
    if (!on_path("iox-roudi"))
      why = "iox-roudi is missing (Debian: apt-get install iceoryx)";
    else if (shm_before.count("iceoryx_mgmt"))
      why = "another RouDi seems to be running (/dev/shm/iceoryx_mgmt exists)";
    else if (!g_roudi.start(dir))
      why = "iox-roudi did not start";
    if (!why.empty()) {
      std::printf("shared memory: %s; running the UDP configurations only\n", why.c_str());
      modes.erase(std::remove_if(modes.begin(), modes.end(), [](const std::string& m) { return m.rfind("shm", 0) == 0; }),
                  modes.end());
    } else {
      std::printf("iox-roudi started (pid %d, config %s)\n", int(g_roudi.pid), g_roudi.config.c_str());
      std::fflush(stdout);
      probe(dir);
    }
  }

  std::vector<Case> cases{{"4 agents", o.agents, o.msgs}};
  if (o.pingpong) cases.push_back({"ping-pong", 1, 0});
  std::printf("events per run %ld (+%ld warm-up), data samples per event %d, QoS depth %d, CPU %s, runs %d\n",
              o.events, o.warmup, o.msgs, o.depth, o.cpu >= 0 ? std::to_string(o.cpu).c_str() : "unpinned", o.runs);
  int seq = 0;
  for (const auto& c : cases) run_case(o, modes, c, dir, seq);
  g_roudi.stop();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::set<std::string> left;
  for (auto& s : dev_shm())
    if (!shm_before.count(s)) left.insert(s);
  std::printf("\n/dev/shm entries left by this run: %zu", left.size());
  for (auto& s : left) std::printf(" %s", s.c_str());
  std::printf("\n");
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  RoleArgs ra;
  Opts o;
  std::string modes;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (i + 1 >= argc) die("missing value after " + k);
    const std::string v = argv[++i];
    try {
      if (k == "--role") ra.role = v;
      else if (k == "--id") ra.id = std::stoi(v);
      else if (k == "--agents") ra.agents = o.agents = std::stoi(v);
      else if (k == "--msgs") ra.msgs = o.msgs = std::stoi(v);
      else if (k == "--events") ra.events = o.events = std::stol(v);
      else if (k == "--warmup") ra.warmup = o.warmup = std::stol(v);
      else if (k == "--depth") ra.depth = o.depth = std::stoi(v);
      else if (k == "--shm-qos") ra.shm_qos = v == "1";
      else if (k == "--cmd-topics") ra.cmd_topics = v == "1";
      else if (k == "--runs") o.runs = std::stoi(v);
      else if (k == "--cpu") o.cpu = std::stoi(v);
      else if (k == "--pingpong") o.pingpong = v == "1";
      else if (k == "--modes") modes = v;
      else if (k == "--xml") o.xml = v;
      else die("unknown option " + k);
    } catch (const std::exception&) {
      die("bad value '" + v + "' for " + k);
    }
  }
  if (o.agents < 1 || o.agents > 8) die("--agents must be 1..8");
  if (o.events < 1 || o.runs < 1 || o.msgs < 0 || o.depth < 1) die("--events, --runs, --depth >= 1, --msgs >= 0");
  if (!modes.empty()) {
    o.modes.clear();
    std::stringstream ss(modes);
    std::string m;
    while (std::getline(ss, m, ','))
      if (m == "udp" || m == "udpq" || m == "shm" || m == "shmt") o.modes.push_back(m);
      else die("--modes: udp, udpq, shm or shmt (got '" + m + "')");
  }
  if (ra.role == "agent") return run_agent(ra);
  if (ra.role == "coord") return run_coord(ra);
  if (ra.role == "probe") return run_probe(ra);
  if (ra.role == "probe-w" || ra.role == "probe-r") return run_probe_e2e(ra.role == "probe-w");
  if (!ra.role.empty()) die("unknown role " + ra.role);
  return launcher(o);
}
