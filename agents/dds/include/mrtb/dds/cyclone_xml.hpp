#pragma once
// The Cyclone DDS configuration a testbed process is started with (CYCLONEDDS_URI=file://...): one
// domain id and Discovery/Tag per run (or session), unicast discovery to fixed peers, no multicast,
// one network interface, and the fast-recovery timing of docs/testbed.md. Generated per run, per host.
#include <string>
#include <vector>

namespace mrtb::dds {

struct CycloneXmlOptions {
  int domain_id = 0;
  std::string tag;                              // Discovery/Tag, unique per run / session
  int max_participants = 8;                     // Discovery/MaxAutoParticipantIndex
  std::string interface = "lo";                 // NetworkInterface: a name, or an IP address
  std::vector<std::string> peers{"127.0.0.1"};  // Discovery/Peers, unicast addresses of every host
  // Discovery/SPDPInterval: how often a participant re-announces itself to every peer address and
  // participant index; empty = Cyclone's own. A lost announcement otherwise delays discovery by
  // ~1-4 s under transport loss. Short only on one host: across hosts each announcement goes to
  // every port of every peer, which a rate-limited link pays for (Placement decides).
  std::string spdp_interval = "100ms";
  // Extra settings (testbed.cyclonedds_xml: children of <Domain>), emitted as a second
  // <Domain id="D"> element: Cyclone merges the two, the later value of a setting wins.
  std::string extra_xml;
};

std::string cyclone_xml(const CycloneXmlOptions& o);

}  // namespace mrtb::dds
