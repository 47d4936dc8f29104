// mrtb-agent: one robot as its own process, the process around one dds::Agent (mrtb/agent/agent.hpp:
// the robot shell behind a DDS ShellHost and the netem shim).
//
//   mrtb-agent --trial T --robot R --run-id HEX --domain D [--sample-timeout S] [--idle-timeout S]
//              [--match-timeout S]
// T is a trial description (mrtb/description/trial_description.hpp): the session's first trial's, whose
// robots and clock the session keeps; the trials come as BEGIN commands naming their folders, and the
// process's output (stdout / stderr, the log) goes to each trial's agent_NN.log from its BEGIN on;
// each trial's description may hold test hooks (the teardown tests' faults).
// (CYCLONEDDS_URI names the run's XML.) agent_main is the whole process: mrtb-agent's main
// (agent_exe.cpp) and a zygote-forked child (mrtb-zygote, zygote/src/zygote_main.cpp) call it.
#include <fcntl.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>
#include <filesystem>

#include <cstdlib>
#include <deque>
#include <thread>
#include <unordered_map>
#include <unordered_set>

#include "mrtb/agent/agent.hpp"
#include "mrtb/agent/agent_main.hpp"
#include "mrtb/core/fatal_signal.hpp"
#include "mrtb/description/args.hpp"
#include "mrtb/description/trial_description.hpp"
#include "mrtb/description/version.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/shell.hpp"
#include "mrtb/sim/tables.hpp"

using namespace mrtb;
using namespace mrtb::dds;

int mrtb::dds::agent_main(int argc, char** argv) {
  install_fatal_signal_report("mrtb-agent");
  std::string trial, run_id_s;
  int robot = -1, domain = 0;
  double sample_timeout = 10, idle_timeout = 300, match_timeout = 20;
  ProcessArgs args("mrtb-agent",
                   "mrtb-agent: one robot of a DDS testbed session (started by mrtb run)\n"
                   "  mrtb-agent --trial DESCRIPTION --robot R --run-id HEX --domain D ...",
                   testbed_version_line());
  args.option("--trial", trial, true)
      .option("--robot", robot, true)
      .option("--run-id", run_id_s, true)
      .option("--domain", domain, true)
      .option("--sample-timeout", sample_timeout)
      .option("--idle-timeout", idle_timeout)
      .option("--match-timeout", match_timeout);
  if (int rc = args.parse(argc, argv); rc >= 0) return rc;
  const std::string name = agent_process_name(robot);
  install_fatal_signal_report(("mrtb-agent " + name).c_str());

  auto log = spdlog::stderr_logger_mt("agent");
  log->set_pattern("%H:%M:%S.%f %l " + name + ": %v");
  log->flush_on(spdlog::level::warn);
  if (const char* lv = std::getenv("MRTB_DDS_LOG_LEVEL")) log->set_level(spdlog::level::from_str(lv));
  int rc = 0;
  std::unique_ptr<Agent> agent;
  log->debug("started");
  try {
    uint64_t run_id = parse_run_id(run_id_s);
    // The session's first trial; its BEGIN reads the same file again, through the same reader.
    auto reader = std::make_shared<TrialDescriptionReader>();
    const TrialDescription desc = reader->load(trial);
    const TrialSpec& spec = desc.spec;
    if (robot < 0 || robot >= spec.robots) throw std::invalid_argument("--robot out of range");
    log->info("pid {} session {} domain {} robot {} of {}, allocator {}", ::getpid(), run_id_s, domain, robot,
              spec.robots, spec.allocator.name);
    // SCHED_BATCH for a virtual-clock process, before its participant (and so any Cyclone thread)
    // exists; a real-time process keeps the normal policy, its timers must wake it on time.
    if (desc.clock == ClockMode::Virtual) use_batch_scheduling();
    // A trial's BEGIN: from now on the output goes to the trial folder's log; the trial as this robot
    // takes it from the folder's trial.yaml: the spec and its own test hooks.
    auto load = [name, robot, reader](const std::string& dir) {
      redirect_output(dir + "/" + name + ".log");
      const TrialDescription d = reader->load(dir + "/" + kTrialDescriptionFile);
      return Agent::TrialSetup{d.spec, d.hooks.crash.at(robot), d.hooks.hang.at(robot)};
    };
    agent = std::make_unique<Agent>(spec.robots, robot, run_id, domain, log, sample_timeout, idle_timeout, load, name);
    if (desc.clock == ClockMode::Realtime) agent->set_realtime(desc.realtime_scale);
    agent->set_receive_dispatch(true);  // the world and the peers are processes of their own
    log->debug("participant and endpoints created");
    agent->wait_matched(match_timeout);
    agent->run();
    // The world holds our counters and has told us to go: nothing of ours is needed any more, so skip
    // the participant's orderly deletion (tens of ms of lingering for acks on a loaded 2-core machine).
    log->info("quit: exit 0");
    log->flush();
    std::fflush(nullptr);
    ::_exit(0);
  } catch (const std::exception& e) {
    log->error("fatal: {}", e.what());
    if (agent) agent->report_fatal(e.what());
    rc = 3;
  }
  agent.reset();
  log->info("exit {}", rc);
  log->flush();
  return rc;
}
