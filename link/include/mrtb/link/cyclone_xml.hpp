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
  std::string interface = "lo";                 // NetworkInterface: a name, or an IP address
  std::vector<std::string> peers{"127.0.0.1"};  // Discovery/Peers, unicast addresses of every host
  // True when the processes run on several hosts (Placement with testbed.hosts). On one host
  // nothing congests and loss is emulated, so the file tunes for fast recovery: participants
  // re-announce every 100 ms (Discovery/SPDPInterval; a lost announcement otherwise delays discovery
  // by ~1-4 s under transport loss), writers heartbeat every 10 ms (Internal/HeartbeatInterval, min
  // 1 ms) and hold up to a fixed 50 kB unacknowledged (Internal/Watermarks). Across hosts a link can
  // congest, and that tuning feeds the congestion: Cyclone's own announcement interval and adaptive
  // watermarks, and heartbeats every 100 ms (min 5 ms, minsched 20 ms, max 8 s). Behind a 1 Mbit/s
  // link the fast heartbeats took discovery 6-102 s (docs/testbed.md "Across hosts").
  bool across_hosts = false;
  // Extra settings (testbed.cyclonedds_xml: children of <Domain>), emitted as a second
  // <Domain id="D"> element: Cyclone merges the two, the later value of a setting wins.
  std::string extra_xml;
};

std::string cyclone_xml(const CycloneXmlOptions& o);

}  // namespace mrtb::dds
