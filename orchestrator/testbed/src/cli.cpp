#include "mrtb/testbed/cli.hpp"

#include <pwd.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "mrtb/testbed/runner.hpp"

namespace mrtb::dds {

namespace {
// The parent pid and real uid of a live process from /proc/PID/status; false when it is gone.
bool process_owner(const std::string& pid, long* ppid, long* uid) {
  std::ifstream f("/proc/" + pid + "/status");
  bool have_ppid = false, have_uid = false;
  for (std::string line; std::getline(f, line);) {
    if (line.rfind("PPid:", 0) == 0) have_ppid = static_cast<bool>(std::istringstream(line.substr(5)) >> *ppid);
    if (line.rfind("Uid:", 0) == 0) have_uid = static_cast<bool>(std::istringstream(line.substr(4)) >> *uid);
  }
  return have_ppid && have_uid;
}

std::string user_name(long uid) {
  if (const passwd* pw = ::getpwuid(static_cast<uid_t>(uid))) return pw->pw_name;
  return std::to_string(uid);
}
}  // namespace

void add_dds_commands(CLI::App& app) {
  register_dds_runner();
  auto run_id = std::make_shared<std::string>();
  auto all_users = std::make_shared<bool>(false);
  auto* ps = app.add_subcommand("dds-ps", "List live DDS testbed processes (mrtb-world / mrtb-agent) of this user");
  ps->add_option("--run-id", *run_id, "Only the processes of this run (16 hex digits)");
  ps->add_flag("--all-users", *all_users, "Every user's testbed processes, not only this user's");
  ps->callback([run_id, all_users] {
    const long me = static_cast<long>(::getuid());
    std::cout << "PID PPID USER PROGRAM ARGS\n";
    for (auto& l : find_testbed_processes(*run_id)) {  // "pid name args"
      const std::string pid = l.substr(0, l.find(' '));
      long ppid = 0, uid = 0;
      if (!process_owner(pid, &ppid, &uid)) continue;  // ended meanwhile
      if (!*all_users && uid != me) continue;
      std::cout << pid << " " << ppid << " " << user_name(uid) << l.substr(pid.size()) << "\n";
    }
  });
}

}  // namespace mrtb::dds
