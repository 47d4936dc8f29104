// The raw DDS ping-pong of mrtb-bench-testbed: the reference its event round trip is compared with.
#include "bench_testbed.hpp"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "mrtb/core/scenario.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/testbed/domain_lease.hpp"
#include "mrtb/testbed/runner.hpp"
#include "mrtb/world/outcome_io.hpp"

using namespace mrtb;
namespace fs = std::filesystem;

namespace bench_testbed {

void pin_self(int cpu) {
  if (cpu < 0) return;
  cpu_set_t s;
  CPU_ZERO(&s);
  CPU_SET(cpu, &s);
  sched_setaffinity(0, sizeof s, &s);
}

// Raw ping-pong: Command (ping) -> Report (pong), control-plane QoS, waitsets, two processes.
std::vector<double> ping_pong(int cpu, int iters) {
  dds::DomainLease lease;  // the runner's leases: a free id of this user's lease directory
  lease.acquire(0, 30.0);
  const int domain = lease.domain;
  const std::string dir = (fs::temp_directory_path() / ("mrtb-bench-pp-" + std::to_string(::getpid()))).string();
  fs::create_directories(dir);
  const std::string xml = dir + "/cyclonedds.xml";
  std::ofstream(xml) << dds::cyclone_xml(domain, "mrtb-bench-pp-" + std::to_string(::getpid()), 4);
  ::setenv("CYCLONEDDS_URI", ("file://" + xml).c_str(), 1);
  cpu_set_t old;
  sched_getaffinity(0, sizeof old, &old);
  const uint64_t rid = 0xbe4c4;
  pid_t child = ::fork();
  if (child == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    pin_self(cpu);
    dds_entity_t pp = dds_create_participant(dds_domainid_t(domain), nullptr, nullptr);
    dds_entity_t tc = dds_create_topic(pp, &mrtb_dds_Command_desc, dds::kCmdTopic, nullptr, nullptr);
    dds_entity_t tr = dds_create_topic(pp, &mrtb_dds_Report_desc, dds::kReportTopic, nullptr, nullptr);
    dds_qos_t* q = dds::control_qos(dds::endpoint_tag(rid, "pong"));
    dds_entity_t rd = dds_create_reader(pp, tc, q, nullptr), wr = dds_create_writer(pp, tr, q, nullptr);
    dds_entity_t ws = dds_create_waitset(pp), rc = dds_create_readcondition(rd, DDS_ANY_STATE);
    dds_waitset_attach(ws, rc, 0);
    mrtb_dds_Report rep{};
    rep.run_id = rid;
    rep.body._d = mrtb_dds_REP_STEP;  // an empty step report
    for (;;) {
      dds_waitset_wait(ws, nullptr, 0, DDS_SECS(10));
      void* buf[8] = {nullptr};
      dds_sample_info_t info[8];
      int n = dds_take(rd, buf, info, 8, 8);
      if (n <= 0) continue;
      bool quit = false;
      for (int i = 0; i < n; ++i) {
        if (!info[i].valid_data) continue;
        auto* c = static_cast<mrtb_dds_Command*>(buf[i]);
        if (c->body._d == mrtb_dds_CMD_STOP) quit = true;
        rep.event = c->body._d == mrtb_dds_CMD_WAKE ? c->body._u.wake.event : -1;
        dds_write(wr, &rep);
        dds_write_flush(wr);  // the testbed's XML batches writes (Internal/WriteBatch): flushed as the testbed does
      }
      dds_return_loan(rd, buf, n);
      if (quit) break;
    }
    dds_delete(pp);
    ::_exit(0);
  }
  pin_self(cpu);
  dds_entity_t pp = dds_create_participant(dds_domainid_t(domain), nullptr, nullptr);
  dds_entity_t tc = dds_create_topic(pp, &mrtb_dds_Command_desc, dds::kCmdTopic, nullptr, nullptr);
  dds_entity_t tr = dds_create_topic(pp, &mrtb_dds_Report_desc, dds::kReportTopic, nullptr, nullptr);
  dds_qos_t* q = dds::control_qos(dds::endpoint_tag(rid, "ping"));
  dds_entity_t wr = dds_create_writer(pp, tc, q, nullptr), rd = dds_create_reader(pp, tr, q, nullptr);
  dds_entity_t ws = dds_create_waitset(pp), rc = dds_create_readcondition(rd, DDS_ANY_STATE);
  dds_waitset_attach(ws, rc, 0);
  const std::set<std::string> peer{dds::endpoint_tag(rid, "pong")};
  for (int k = 0; k < 20000; ++k) {  // both ways matched (the pong's reader also sees us: it replies)
    if (dds::covers(dds::matched_tags_of_writer(wr), peer) && dds::covers(dds::matched_tags_of_reader(rd), peer)) break;
    ::usleep(200);
  }
  ::usleep(50000);
  std::vector<double> rtt;
  mrtb_dds_Command c{};
  c.run_id = rid;
  c.body._d = mrtb_dds_CMD_WAKE;  // an empty wake
  for (int i = 0; i < iters + 200; ++i) {
    c.body._u.wake.event = i;
    const int64_t t0 = dds::mono_ns();
    dds_write(wr, &c);
    dds_write_flush(wr);
    bool got = false;
    while (!got) {
      dds_waitset_wait(ws, nullptr, 0, DDS_SECS(2));
      void* buf[8] = {nullptr};
      dds_sample_info_t info[8];
      int n = dds_take(rd, buf, info, 8, 8);
      for (int k = 0; k < n; ++k)
        if (info[k].valid_data && static_cast<mrtb_dds_Report*>(buf[k])->event == i) got = true;
      if (n > 0) dds_return_loan(rd, buf, n);
      if (n <= 0 && dds::mono_ns() - t0 > 2000000000LL) break;
    }
    if (i >= 200) rtt.push_back(double(dds::mono_ns() - t0) / 1e3);
  }
  c.body._d = mrtb_dds_CMD_STOP;
  dds_write(wr, &c);
  dds_write_flush(wr);
  int st;
  ::waitpid(child, &st, 0);
  dds_delete(pp);
  sched_setaffinity(0, sizeof old, &old);
  ::unsetenv("CYCLONEDDS_URI");
  fs::remove_all(dir);
  return rtt;
}

}  // namespace bench_testbed
