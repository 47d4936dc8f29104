#include "mrtb/link/cyclone_xml.hpp"

#include <arpa/inet.h>

#include <algorithm>
#include <string>

#include "mrtb/link/common.hpp"

namespace mrtb::dds {

namespace {
bool is_ip_address(const std::string& s) {
  unsigned char buf[16];
  return inet_pton(AF_INET, s.c_str(), buf) == 1 || inet_pton(AF_INET6, s.c_str(), buf) == 1;
}
std::string attr_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '&')
      o += "&amp;";
    else if (c == '<')
      o += "&lt;";
    else if (c == '"')
      o += "&quot;";
    else
      o += c;
  }
  return o;
}
}  // namespace

std::string cyclone_xml(const CycloneXmlOptions& o) {
  const std::string d = std::to_string(o.domain_id);
  std::string x;
  x += "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n";
  x += "<CycloneDDS xmlns=\"https://cdds.io/config\">\n";
  x += "  <Domain id=\"" + d + "\">\n";
  x += "    <General>\n";
  x += "      <Interfaces><NetworkInterface " + std::string(is_ip_address(o.interface) ? "address" : "name") + "=\"" +
       attr_escape(o.interface) + "\" /></Interfaces>\n";
  x += "      <AllowMulticast>false</AllowMulticast>\n";
  x += "    </General>\n";
  x += "    <Discovery>\n";
  x += "      <ParticipantIndex>auto</ParticipantIndex>\n";
  x += "      <MaxAutoParticipantIndex>" + std::to_string(o.max_participants) + "</MaxAutoParticipantIndex>\n";
  x += "      <Peers>";
  for (auto& p : o.peers) x += "<Peer address=\"" + attr_escape(p) + "\" />";
  x += "</Peers>\n";
  x += "      <Tag>" + attr_escape(o.tag) + "</Tag>\n";
  x += "      <LeaseDuration>" + std::to_string(kLeaseDurationNs / 1000000000) + "s</LeaseDuration>\n";
  if (!o.across_hosts) x += "      <SPDPInterval>" + std::to_string(one_host_spdp_ms(o.robots)) + "ms</SPDPInterval>\n";
  x += "    </Discovery>\n";
  x += "    <Internal>\n";
  x += o.across_hosts ? "      <HeartbeatInterval min=\"5ms\" minsched=\"20ms\" max=\"8s\">100ms</HeartbeatInterval>\n"
                      : "      <HeartbeatInterval min=\"1ms\" minsched=\"5ms\" max=\"1s\">" +
                            std::to_string(one_host_heartbeat_ms(o.robots)) + "ms</HeartbeatInterval>\n";
  x += "      <NackDelay>0ms</NackDelay>\n";
  x += "      <PreEmptiveAckDelay>3ms</PreEmptiveAckDelay>\n";
  // Writes stay in the writer until dds_write_flush (every write site flushes: a step's data samples
  // leave as one packet per peer, then the report): fewer UDP sends and receive-thread wake-ups.
  x += "      <WriteBatch>true</WriteBatch>\n";
  // On one host the writers' history caches hold unacknowledged data up to a fixed 50 kB (Cyclone:
  // 30 kB at first, adaptive): above it dds_write blocks until acknowledgements arrive. Under
  // transport loss a lost heartbeat, acknowledgement or retransmission keeps data unacknowledged for
  // the next heartbeat (5-10 ms), and at 30 kB writes blocked that long (docs/testbed.md "Transport
  // loss"). Across hosts the adaptive watermark is the writers' answer to a congested link.
  if (!o.across_hosts)
    x += "      <Watermarks><WhcHigh>50kB</WhcHigh><WhcHighInit>50kB</WhcHighInit><WhcAdaptive>false</WhcAdaptive>"
         "</Watermarks>\n";
  x += "    </Internal>\n";
  x += "    <Tracing><Verbosity>none</Verbosity></Tracing>\n";
  x += "  </Domain>\n";
  if (!o.extra_xml.empty()) {
    x += "  <Domain id=\"" + d + "\">  <!-- testbed.cyclonedds_xml -->\n";
    x += o.extra_xml;
    if (o.extra_xml.back() != '\n') x += "\n";
    x += "  </Domain>\n";
  }
  x += "</CycloneDDS>\n";
  return x;
}

namespace {
// `base_ms` while a periodic traffic's count per round is at most what 8 robots have, then in
// proportion to it (rounded up), at most `cap_ms`: the traffic's rate stays at 8 robots'.
int grown_with_the_team(long per_round, long per_round_at_8, int base_ms, int cap_ms) {
  if (per_round <= per_round_at_8) return base_ms;
  return int(std::min<long>(cap_ms, (base_ms * per_round + per_round_at_8 - 1) / per_round_at_8));
}
}  // namespace

int one_host_heartbeat_ms(int robots) {  // robot-to-robot writer-reader pairs
  return grown_with_the_team(long(robots) * (robots - 1), 8 * 7, 10, 100);
}

int one_host_spdp_ms(int robots) {  // announcements: participants x participant-index ports
  return grown_with_the_team(long(robots + 1) * (robots + 3), (8 + 1) * (8 + 3), 100, 500);
}

std::string cyclone_xml(int domain_id, const std::string& tag, int max_participants) {
  CycloneXmlOptions o;
  o.domain_id = domain_id;
  o.tag = tag;
  o.max_participants = max_participants;
  return cyclone_xml(o);
}

}  // namespace mrtb::dds
