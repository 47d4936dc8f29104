// mrtb-world: the process around one dds::World (mrtb/world/world.hpp): world truth, the virtual clock and
// the channel decisions of a session's trials, which come as lines on its control channel. For each it
// writes the outcome (outcome.yaml, atomically), timing.yaml and world.transport.yaml in the trial's
// folder, publishes the outcome and replies `done RUNID`.
//
//   mrtb-world --trial T --session-ctl-fd FD [--session-ctl-out-fd FD] --run-id HEX --domain D
//              [--report-timeout S] [--match-timeout S]
// T is a trial description (mrtb/description/trial_description.hpp): the session's first trial's, whose
// robots and clock the session keeps; each `trial` line names the next trial's folder. Its output
// (stdout / stderr, the log) goes to each trial's world.log from the moment that trial begins.
// world_main is the whole process: mrtb-world's main (world_exe.cpp) and a zygote-forked child call it.
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <fcntl.h>
#include <signal.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <algorithm>
#include <cerrno>
#include <deque>
#include <fstream>
#include <optional>
#include <sstream>
#include <thread>

#include "mrtb/core/fatal_signal.hpp"
#include "mrtb/description/args.hpp"
#include "mrtb/description/trial_description.hpp"
#include "mrtb/description/version.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/sim/event_log.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/sim/trial.hpp"
#include "mrtb/world/outcome_io.hpp"
#include "mrtb/world/world.hpp"
#include "mrtb/world/world_main.hpp"

using namespace mrtb;
using namespace mrtb::dds;

namespace {

// The session's control channel (orchestrator <-> world): one line per request / reply. Locally one
// socket (`in` == `out`); through an ssh launcher the ssh session's stdin and stdout, moved to two fds.
struct CtlLine {
  int in, out;
  std::string buf;
  // false on EOF / error
  bool read_line(std::string& line) {
    for (;;) {
      auto nl = buf.find('\n');
      if (nl != std::string::npos) {
        line = buf.substr(0, nl);
        buf.erase(0, nl + 1);
        return true;
      }
      char b[4096];
      ssize_t n = ::read(in, b, sizeof b);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return false;
      buf.append(b, size_t(n));
    }
  }
  void write_line(const std::string& s) {
    std::string t = s + "\n";
    size_t off = 0;
    while (off < t.size()) {
      ssize_t n = ::write(out, t.data() + off, t.size() - off);  // SIGPIPE is ignored (world_main)
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) throw std::runtime_error("control channel closed");
      off += size_t(n);
    }
  }
};

// SCHED_BATCH for a virtual-clock process, before its participant (and so any Cyclone thread) exists;
// a real-time process keeps the normal policy, its timers must wake it on time.
void schedule_for(const TrialDescription& d) {
  if (d.clock == ClockMode::Virtual) use_batch_scheduling();
}

// The trial's event log writer (events.csv in `wd`), when the description asks for it.
void open_event_log(std::optional<EventLogWriter>& events, const TrialDescription& d, const std::string& wd) {
  if (d.event_log)
    events.emplace(wd + "/" + kEventLogFile, event_log_header(d.spec, clock_name(d.clock), d.realtime_scale),
                   view_writer_options(d.view));
}

// `reader` read `first` (the session's first trial), and reads every trial's description.
int run_session(TrialDescriptionReader& reader, const TrialDescription& first, uint64_t session_id, int domain,
                int ctl_in, int ctl_out, double timeout, double match_timeout, std::shared_ptr<spdlog::logger> log) {
  CtlLine ctl{ctl_in, ctl_out, {}};
  log->info("pid {} session {} domain {}: {} robots, allocator {}", ::getpid(), run_id_hex(session_id), domain,
            first.spec.robots, first.spec.allocator.name);
  schedule_for(first);
  World w(first.spec.robots, session_id, domain, log, timeout);
  if (first.clock == ClockMode::Realtime) w.set_realtime(first.realtime_scale);
  w.ready(match_timeout);
  ctl.write_line("ready");
  std::string line;
  long trials = 0;
  while (ctl.read_line(line)) {
    if (line == "quit") break;
    // trial RUNID WORK_DIR
    std::istringstream in(line);
    std::string kw, rid;
    in >> kw >> rid;
    std::string wd;
    std::getline(in >> std::ws, wd);
    if (kw != "trial" || wd.empty()) throw std::runtime_error("bad control line '" + line + "'");
    redirect_output(wd + "/world.log");
    const uint64_t run_id = parse_run_id(rid);
    const TrialDescription d = reader.load(wd + "/" + kTrialDescriptionFile);
    const TrialSpec& spec = d.spec;
    log->info("session {} trial #{}: run {} trial {} seed {}", run_id_hex(session_id), ++trials, rid,
              spec.scenario.trial_id, spec.seed);
    std::optional<EventLogWriter> events;
    open_event_log(events, d, wd);
    w.set_event_sink(events ? &*events : nullptr);
    w.begin_trial(spec, run_id);
    w.begin_agents(wd);
    if (d.clock == ClockMode::Realtime)
      w.run_realtime();
    else
      w.run();
    TrialOutcome out = w.finish();
    w.set_event_sink(nullptr);  // the trial's log writer ends with this iteration
    std::string text = outcome_to_yaml(out, w.truth_log());
    write_file_atomic(wd + "/outcome.yaml", text, kScratch);
    const int64_t t_outcome = mono_ns();
    w.publish_outcome(out, text);
    write_file_atomic(wd + "/timing.yaml", w.timing_yaml(t_outcome), kScratch);
    write_file_atomic(wd + "/world.transport.yaml", w.take_rexmit_yaml(), kScratch);
    log->info("outcome written: {}", status_name(out.status));
    log->flush();
    ctl.write_line("done " + rid);
  }
  w.quit_agents();
  log->info("session ends after {} trials", trials);
  log->flush();
  std::fflush(nullptr);
  ::_exit(0);
}

}  // namespace

int mrtb::dds::world_main(int argc, char** argv) {
  install_fatal_signal_report("mrtb-world");
  std::string trial, run_id_s;
  int domain = 0;
  double timeout = 300, match_timeout = 20;
  int ctl_fd = -1, ctl_out_fd = -1;
  ProcessArgs args("mrtb-world",
                   "mrtb-world: world truth, clock and channel of a DDS testbed session (started by mrtb run)\n"
                   "  mrtb-world --trial DESCRIPTION --session-ctl-fd FD --run-id HEX --domain D ...",
                   testbed_version_line());
  args.option("--trial", trial, true)
      .option("--session-ctl-fd", ctl_fd, true)    // the trials come as lines on it, the replies go back on it
      .option("--session-ctl-out-fd", ctl_out_fd)  // the replies' fd, when not --session-ctl-fd's
      .option("--run-id", run_id_s, true)
      .option("--domain", domain, true)
      .option("--report-timeout", timeout)
      .option("--match-timeout", match_timeout);
  if (int rc = args.parse(argc, argv); rc >= 0) return rc;

  auto log = spdlog::stderr_logger_mt("world");
  log->set_pattern("%H:%M:%S.%f %l world: %v");
  log->flush_on(spdlog::level::warn);
  if (const char* lv = std::getenv("MRTB_DDS_LOG_LEVEL")) log->set_level(spdlog::level::from_str(lv));
  int rc = 0;
  try {
    uint64_t run_id = parse_run_id(run_id_s);
    TrialDescriptionReader reader;
    const TrialDescription d = reader.load(trial);
    ::signal(SIGPIPE, SIG_IGN);  // a closed control channel is an error return of write, not a signal
    return run_session(reader, d, run_id, domain, ctl_fd, ctl_out_fd >= 0 ? ctl_out_fd : ctl_fd, timeout, match_timeout, log);
  } catch (const std::exception& e) {
    log->error("fatal: {}", e.what());
    rc = 3;
  }
  log->flush();
  return rc;
}
