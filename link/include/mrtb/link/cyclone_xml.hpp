#pragma once
// The Cyclone DDS configuration a testbed process is started with (CYCLONEDDS_URI=file://...): one
// domain id and Discovery/Tag per run (or session), unicast discovery to fixed peers, no multicast,
// one network interface, and the recovery timing of docs/testbed.md (fast on one host, congestion-safe
// across hosts). Generated per run, per host.
#include <cstdint>
#include <string>
#include <vector>

namespace mrtb::dds {

// The participants' DDS lease (Discovery/LeaseDuration) and the agents' report-writer liveliness
// lease: a process that stopped or vanished is noticed within it.
inline constexpr int64_t kLeaseDurationNs = 2000000000;  // whole seconds (written as "Ns")

struct CycloneXmlOptions {
  int domain_id = 0;
  std::string tag;                              // Discovery/Tag, unique per run / session
  int max_participants = 8;                     // Discovery/MaxAutoParticipantIndex
  int robots = 0;                               // the team (agents): one-host heartbeat and SPDP intervals
  std::string interface = "lo";                 // NetworkInterface: a name, or an IP address
  std::vector<std::string> peers{"127.0.0.1"};  // Discovery/Peers, unicast addresses of every host
  // True when the processes run on several hosts (Placement with testbed.hosts). On one host
  // nothing congests and loss is emulated, so the file tunes for fast recovery: participants
  // re-announce every one_host_spdp_ms(robots) (100 ms up to 8 robots; Discovery/SPDPInterval; a
  // lost announcement otherwise delays discovery by ~1-4 s under transport loss), writers heartbeat
  // every one_host_heartbeat_ms(robots) (10 ms up to 8 robots; Internal/HeartbeatInterval, min 1 ms)
  // and hold up to a fixed 50 kB unacknowledged (Internal/Watermarks). Across hosts a link can
  // congest, and that tuning feeds the congestion: Cyclone's own announcement interval and adaptive
  // watermarks, and heartbeats every 100 ms (min 5 ms, minsched 20 ms, max 8 s). Behind a 1 Mbit/s
  // link the fast heartbeats took discovery 6-102 s (docs/testbed.md "Across hosts").
  bool across_hosts = false;
  // Extra settings (testbed.cyclonedds_xml: children of <Domain>), emitted as a second
  // <Domain id="D"> element: Cyclone merges the two, the later value of a setting wins.
  std::string extra_xml;
};

std::string cyclone_xml(const CycloneXmlOptions& o);

// The one-host heartbeat interval (ms) for a team of `robots`: 10 ms up to 8 robots, then growing with
// the robot-to-robot reliable pairs, robots x (robots - 1), so that their periodic heartbeats and
// acknowledgements stay at the rate 8 robots' 56 pairs have at 10 ms; at most 100 ms (the across-hosts
// value). All of a run's processes share one CPU, and at 16 robots heartbeats every 10 ms took more
// than half of it (docs/performance.md "Heartbeats and the team").
int one_host_heartbeat_ms(int robots);

// The one-host announcement interval (ms): 100 ms up to 8 robots, then growing with the announcements
// per round, (robots + 1) participants x (robots + 3) participant-index ports, so that they stay at 8
// robots' rate; at most 500 ms, a quarter of the participants' 2 s lease. At 32 robots, 500 ms instead
// of 100 ms took a third off a virtual-time run's CPU (docs/performance.md "Heartbeats and the team").
int one_host_spdp_ms(int robots);

}  // namespace mrtb::dds
