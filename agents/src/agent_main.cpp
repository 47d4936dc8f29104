// mrtb-agent: one robot as its own process, the process around one dds::Agent (mrtb/agent/agent.hpp:
// the robot shell behind a DDS ShellHost and the netem shim).
//
//   mrtb-agent --config C --trial T --robot R --run-id HEX --domain D --log FILE
//              [--sample-timeout S] [--idle-timeout S] [--crash-at-event N] [--hang-at-event N]
// (CYCLONEDDS_URI names the run's XML; --crash/--hang exist for the teardown tests only.)
// agent_main is the whole process: mrtb-agent's main (agent_exe.cpp) and a zygote-forked child
// (mrtb-zygote, zygote/src/zygote_main.cpp) call it.
#include <fcntl.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>
#include <filesystem>

#include <CLI/CLI.hpp>
#include <cstdlib>
#include <deque>
#include <thread>
#include <unordered_map>
#include <unordered_set>

#include "mrtb/agent/agent.hpp"
#include "mrtb/agent/agent_main.hpp"
#include "mrtb/core/fatal_signal.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/link/trial_files.hpp"
#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/shell.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/testbed/run_files.hpp"

using namespace mrtb;
using namespace mrtb::dds;

int mrtb::dds::agent_main(int argc, char** argv) {
  install_fatal_signal_report("mrtb-agent");
  CLI::App app{"mrtb-agent: one robot of a DDS testbed run (started by mrtb run)"};
  app.set_version_flag("--version", mrtb::dds::testbed_version_line());
  std::string config, trial, log_path, run_id_s;
  int robot = -1, domain = 0;
  double sample_timeout = 10, idle_timeout = 300, match_timeout = 20;
  long crash_at = -1, hang_at = -1;
  bool session = false;
  app.add_option("--config", config)->required();
  app.add_option("--trial", trial);
  app.add_flag("--session", session, "session mode: trials come as BEGIN commands from the world");
  app.add_option("--robot", robot)->required();
  app.add_option("--run-id", run_id_s)->required();
  app.add_option("--domain", domain)->required();
  app.add_option("--log", log_path)->required();
  app.add_option("--sample-timeout", sample_timeout);
  app.add_option("--idle-timeout", idle_timeout);
  app.add_option("--match-timeout", match_timeout);
  app.add_option("--crash-at-event", crash_at)->group("");
  app.add_option("--hang-at-event", hang_at)->group("");
  CLI11_PARSE(app, argc, argv);
  install_fatal_signal_report(("mrtb-agent " + agent_process_name(robot)).c_str());

  auto log = session ? spdlog::stderr_logger_mt("agent") : spdlog::basic_logger_mt("agent", log_path, false);
  log->set_pattern("%H:%M:%S.%f %l " + agent_process_name(robot) + ": %v");
  log->flush_on(spdlog::level::warn);
  if (const char* lv = std::getenv("MRTB_DDS_LOG_LEVEL")) log->set_level(spdlog::level::from_str(lv));
  int rc = 0;
  std::unique_ptr<Agent> agent;
  log->debug("started");
  try {
    uint64_t run_id = parse_run_id(run_id_s);
    RunConfig session_cfg;
    if (session) {
      session_cfg = load_run_config(config);
      if (robot < 0 || robot >= session_cfg.mission.robots) throw std::invalid_argument("--robot out of range");
      log->info("pid {} session {} domain {} robot {} of {}, allocator {}", ::getpid(), run_id_s, domain, robot,
                session_cfg.mission.robots, session_cfg.allocator.name);
      batch_scheduling_for(session_cfg);
      agent =
          std::make_unique<Agent>(session_cfg.mission.robots, robot, run_id, domain, log, sample_timeout, idle_timeout);
      if (session_cfg.testbed.clock == "realtime") agent->set_realtime(session_cfg.testbed.realtime_scale);
      agent->set_session([&session_cfg](const std::string& p) { return trial_spec_from(session_cfg, p); },
                         agent_process_name(robot));
    } else {
      if (trial.empty()) throw std::invalid_argument("--trial is required without --session");
      RunConfig cfg;
      TrialSpec spec = read_trial_spec(config, trial, &cfg);
      if (robot < 0 || robot >= spec.robots) throw std::invalid_argument("--robot out of range");
      log->info("pid {} run {} domain {} robot {} of {}, allocator {}", ::getpid(), run_id_s, domain, robot,
                spec.robots, spec.allocator.name);
      batch_scheduling_for(cfg);
      agent = std::make_unique<Agent>(spec.robots, robot, run_id, domain, log, sample_timeout, idle_timeout);
      if (cfg.testbed.clock == "realtime") agent->set_realtime(cfg.testbed.realtime_scale);
      agent->begin_trial(spec, run_id);
      agent->set_stats_dir(std::filesystem::path(log_path).parent_path().string(), agent_process_name(robot));
    }
    log->debug("participant and endpoints created");
    agent->wait_matched(match_timeout);
    agent->run(crash_at, hang_at);
    // The world holds our counters and has told us to go: nothing of ours is needed any more, so skip
    // the participant's orderly deletion (tens of ms of lingering for acks on a loaded 2-core machine).
    log->info("quit: exit 0");
    log->flush();
    std::fflush(nullptr);
    ::_exit(0);
  } catch (const std::exception& e) {
    if (agent && agent->stopped() && !session) {  // counters delivered; the world's QUIT did not come
      log->warn("after stop: {}; exit 0", e.what());
      log->flush();
      ::_exit(0);
    }
    log->error("fatal: {}", e.what());
    if (agent) agent->report_fatal(e.what());
    rc = 3;
  }
  agent.reset();
  log->info("exit {}", rc);
  log->flush();
  return rc;
}
