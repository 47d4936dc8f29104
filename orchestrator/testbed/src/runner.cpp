#include "mrtb/testbed/runner.hpp"

#include "internal.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <atomic>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "mrtb/core/errors.hpp"
#include "mrtb/description/text_forms.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/orchestrator/signals.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/testbed/launcher.hpp"
#include "mrtb/testbed/run_files.hpp"
#include "mrtb/testbed/zygote.hpp"
#include "mrtb/world/outcome_io.hpp"

extern char** environ;

namespace mrtb::dds {

namespace fs = std::filesystem;

int64_t now_ns() { return mono_ns(); }

// A stop request (first SIGINT / SIGTERM) aborts the trial in flight; its processes are torn down.
std::string interrupted_text() { return "interrupted by signal " + std::to_string(stop_signal()); }

uint64_t fresh_run_id() {
  std::random_device rd;
  uint64_t v = (uint64_t(rd()) << 32) ^ rd() ^ uint64_t(now_ns()) ^ (uint64_t(::getpid()) << 16);
  return v ? v : 1;
}

std::string self_dir() {
  std::error_code ec;
  fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : p.parent_path().string();
}

std::string processes_yaml(const std::vector<Child>& cs, uint64_t run_id, int domain, int cpu, uint64_t session_id,
                           long session_trial) {
  auto fixed3 = [](double v) {
    char b[64];
    std::snprintf(b, sizeof b, "%.3f", v);
    return std::string(b);
  };
  YAML::Emitter o;
  o << YAML::BeginMap;
  o << YAML::Key << "run_id" << YAML::Value << YAML::DoubleQuoted << run_id_hex(run_id);
  o << YAML::Key << "session_id" << YAML::Value << YAML::DoubleQuoted << run_id_hex(session_id)
    << YAML::Comment("the processes' --run-id");
  o << YAML::Key << "session_trial" << YAML::Value << session_trial
    << YAML::Comment("1 = the processes were spawned for this trial");
  o << YAML::Key << "domain_id" << YAML::Value << domain;
  o << YAML::Key << "cpu" << YAML::Value << cpu;
  o << YAML::Key << "processes" << YAML::Value << YAML::BeginSeq;
  for (auto& c : cs) {
    const auto& r = c.rec;
    o << YAML::BeginMap;
    o << YAML::Key << "name" << YAML::Value << r.name;
    o << YAML::Key << "pid" << YAML::Value << r.pid;
    if (r.alive) {
      o << YAML::Key << "state" << YAML::Value << "alive"
        << YAML::Comment("kept for the session's next trial; cpu / rss / wall so far");
    } else if (r.exited) {
      o << YAML::Key << "exit_status" << YAML::Value << r.exit_code;
    } else {
      o << YAML::Key << "signal" << YAML::Value << r.signal;
      o << YAML::Key << "signal_name" << YAML::Value << strsignal(r.signal);
    }
    if (!r.launch.empty()) o << YAML::Key << "launch" << YAML::Value << r.launch;
    o << YAML::Key << "terminated_by_orchestrator" << YAML::Value << r.terminated_by_us;
    o << YAML::Key << "peak_rss_kb" << YAML::Value << r.maxrss_kb;
    o << YAML::Key << "wall_ms" << YAML::Value << fixed3(r.wall_ms);
    o << YAML::Key << "cpu_ms" << YAML::Value << fixed3(r.cpu_ms);
    if (r.rexmit_bytes >= 0) {  // Cyclone: what its writers retransmitted in this trial
      o << YAML::Key << "rexmit_bytes" << YAML::Value << r.rexmit_bytes;
      o << YAML::Key << "rexmit_ms" << YAML::Value << fixed3(r.rexmit_ms);
      o << YAML::Key << "blocked_writes" << YAML::Value << r.blocked_writes;
      o << YAML::Key << "blocked_write_max_ms" << YAML::Value << fixed3(r.blocked_write_max_ms);
    }
    o << YAML::EndMap;
  }
  o << YAML::EndSeq << YAML::EndMap;
  return std::string(o.c_str()) + "\n";
}

std::string read_text(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + p);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

// Fills the timing figures of `st` from the world's timing.yaml (monotonic stamps): spawn and discovery
// when the trial started processes (t_spawn != 0), mission, post (= teardown: mission end to run()
// returning), pre (run() call to time 0) and total (run() call to return).
void read_timing(const std::string& wd, int64_t t_call, int64_t t_spawn, int64_t t_ret, DdsRunStats& st) {
  st.total_ms = double(t_ret - t_call) / 1e6;
  try {
    if (!fs::exists(wd + "/timing.yaml")) return;
    YAML::Node t = YAML::LoadFile(wd + "/timing.yaml");
    const int64_t ready = t["t_ready_ns"].as<int64_t>(), end = t["t_end_ns"].as<int64_t>();
    if (t_spawn) {
      int64_t last_pp = t["t_participant_ns"].as<int64_t>();
      for (auto v : t["agent_t_participant_ns"]) last_pp = std::max(last_pp, v.as<int64_t>());
      st.spawn_ms = double(last_pp - t_spawn) / 1e6;
      st.discovery_ms = double(ready - last_pp) / 1e6;
    }
    st.mission_ms = double(end - ready) / 1e6;
    st.teardown_ms = st.post_ms = double(t_ret - end) / 1e6;
    st.pre_ms = double(ready - t_call) / 1e6;
    st.events = t["events"].as<long>();
    st.event_rtt_us_p50 = t["event_rtt_us_p50"].as<double>();
    if (t["retries"]) st.retries = t["retries"].as<long>();
    if (t["copies_from_event"]) st.copies_from_event = t["copies_from_event"].as<long>();
    if (t["duplicate_reports"]) st.duplicate_reports = t["duplicate_reports"].as<long>();
    if (t["agent_retries_served"]) st.agent_retries_served = t["agent_retries_served"].as<long>();
    if (t["agent_duplicates"]) st.agent_duplicates = t["agent_duplicates"].as<long>();
  } catch (const std::exception&) {
    // timing is informational; an unreadable file leaves the figures at zero
  }
}

// Seconds as the shortest text that reads back to the same double ("2", "0.5", "1234567").
std::string fmt_s(double v) {
  char b[64];
  auto r = std::to_chars(b, b + sizeof b, v);
  return std::string(b, r.ptr);
}

int choose_cpu(const std::string& pin, int domain) {
  if (pin == "off") return -1;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (::sched_getaffinity(0, sizeof set, &set) != 0) return -1;
  std::vector<int> cpus;
  for (int i = 0; i < CPU_SETSIZE; ++i)
    if (CPU_ISSET(i, &set)) cpus.push_back(i);
  if (cpus.empty()) return -1;
  if (pin == "auto" || pin.empty()) return cpus[size_t(domain) % cpus.size()];
  try {
    return std::stoi(pin);
  } catch (...) {
    throw InputError("MRTB_DDS_PIN: must be auto, off or a CPU number (got '" + pin + "')");
  }
}

DdsRunner::DdsRunner(DdsRunnerOptions o) : opt_(std::move(o)) {
  if (opt_.bin_dir.empty()) {
    const char* b = std::getenv("MRTB_BIN_DIR");
    opt_.bin_dir = b && *b ? b : self_dir();
  }
  if (opt_.pin.empty()) {
    const char* p = std::getenv("MRTB_DDS_PIN");
    opt_.pin = p && *p ? p : "auto";
  }
  ::close(open_domain_lease_dir());  // a lease directory that is not safe to use stops the run before it starts
}

// Real time: the processes run concurrently on their own clocks; `auto` pinning (all on one CPU) would
// make them queue for it, so it means no pinning there (an explicit CPU is honoured).
std::string realtime_pin(const RunConfig& cfg, const std::string& pin) {
  return cfg.testbed.clock == ClockMode::Realtime && (pin == "auto" || pin.empty()) ? std::string("off") : pin;
}

void DdsRunner::preflight(const RunConfig& cfg) {
  std::string hosts;
  for (auto& h : cfg.testbed.hosts) hosts += h.name + "|" + h.launcher + "|" + h.interface + "|" + h.address + "\n";
  if (hosts.empty()) return;
  hosts += cfg.testbed.world_host;
  for (auto& a : cfg.testbed.agent_hosts) hosts += "|" + a;
  if (hosts == checked_hosts_) return;
  check_hosts(cfg.testbed, cfg.source_file);
  checked_hosts_ = hosts;
}

TrialOutcome DdsRunner::run(const RunConfig& cfg, const TrialSpec& spec, const std::string& work_dir) {
  const int64_t t_call = now_ns();
  if (auto [key, why] = realtime_problem(cfg); !key.empty())
    throw InputError(cfg.source_file + ": key '" + key + "': " + why);
  preflight(cfg);
  (void)zygote_enabled();  // MRTB_ZYGOTE is checked before anything runs
  const std::string world_exe = opt_.bin_dir + "/mrtb-world", agent_exe = opt_.bin_dir + "/mrtb-agent";
  for (auto& e : {world_exe, agent_exe})
    if (::access(e.c_str(), X_OK) != 0)
      throw std::runtime_error("DDS transport: " + e + " not found (build mrtb-world and mrtb-agent)");
  stats_ = DdsRunStats{};
  fs::create_directories(work_dir);
  const std::string wd = fs::absolute(work_dir).lexically_normal().string();
  write_trial_files(cfg, spec, wd, opt_.test_hooks());
  fs::remove(wd + "/outcome.yaml");
  fs::remove(wd + "/timing.yaml");
  return run_in_session(cfg, spec, wd, t_call);
}

void register_dds_runner() {
  register_runner("dds", [] { return std::make_unique<DdsRunner>(); });
}

std::vector<std::string> find_testbed_processes(const std::string& run_id_hex) {
  std::vector<std::string> out;
  std::error_code ec;
  for (auto& d : fs::directory_iterator("/proc", ec)) {
    const std::string pid = d.path().filename().string();
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    std::error_code e2;
    fs::path exe = fs::read_symlink(d.path() / "exe", e2);
    std::string name = e2 ? std::string() : exe.filename().string();
    std::string args;
    {
      std::ifstream f(d.path() / "cmdline", std::ios::binary);
      std::string a;
      while (std::getline(f, a, '\0')) args += (args.empty() ? "" : " ") + a;
    }
    while (!args.empty() && args.back() == ' ') args.pop_back();  // a zygote child's padded argv area
    if (name.empty() || name == "mrtb-zygote") {  // not ours to read, a zombie, or forked by the zygote: argv[0]
      name = fs::path(args.substr(0, args.find(' '))).filename().string();
    }
    if (name != "mrtb-world" && name != "mrtb-agent") continue;
    if (!run_id_hex.empty() && args.find(run_id_hex) == std::string::npos) continue;
    out.push_back(pid + " " + name + " " + args);
  }
  return out;
}

}  // namespace mrtb::dds
