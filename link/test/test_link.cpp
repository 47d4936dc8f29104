// What the testbed's processes share over DDS: the payload <-> IDL conversion, the processes'
// scheduling, the generated Cyclone configuration, the retry paths' dedup.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <thread>

#include <sched.h>

#include "mrtb/link/common.hpp"
#include "mrtb/link/cyclone_xml.hpp"
#include "mrtb/link/dedup.hpp"

using namespace mrtb;

TEST(Payload, ConversionRoundTrips) {
  std::vector<Payload> ps;
  ps.push_back(StateMsg{{3, 4}});
  ps.push_back(IntentMsg{{1, 2}, std::nullopt});
  ps.push_back(IntentMsg{{1, 2}, Cell{1, 3}});
  AcbbaEntry a;
  a.sender = 2;
  a.cell = {5, 6};
  a.winner = 1;
  a.bid = 0.1 + 0.2;
  a.timestamp = 12.75;
  a.has_bundle = true;
  a.order = 1;
  a.bundle_cells = {{5, 6}, {7, 8}};
  ps.push_back(a);
  ps.push_back(AcbbaEntry{});
  PiEntry p;
  p.sender = 1;
  p.cell = {2, 2};
  p.owner = 3;
  p.significance = -1.5e-7;
  p.path_cells = {{1, 1}};
  ps.push_back(p);
  ps.push_back(PiClearPath{3, 99.0});
  HipcEntry h;
  h.sender = 0;
  h.cell = {9, 9};
  h.removed = true;
  h.bundle_cells = {{9, 9}, {10, 9}, {11, 9}};
  ps.push_back(h);
  PluginMsg pm;
  pm.channel_category = 1;
  pm.data = {0, 1, 2, 250, 255};
  ps.push_back(pm);
  uint32_t seq = 1;
  for (auto& pl : ps) {
    Message m{1, seq++, 3.25, pl};
    mrtb_dds_DataMsg s;
    std::vector<mrtb_dds_CellT> scratch;
    dds::to_idl(m, 42, s, scratch);
    EXPECT_EQ(s.run_id, 42u);
    std::string why;
    auto back = dds::from_idl(s, 4, 19, why);
    ASSERT_TRUE(back) << why;
    EXPECT_EQ(back->sender, m.sender);
    EXPECT_EQ(back->seq, m.seq);
    EXPECT_EQ(back->sent_at, m.sent_at);
    EXPECT_EQ(back->payload.index(), m.payload.index());
    // re-encode and compare field by field through a second conversion
    mrtb_dds_DataMsg s2;
    std::vector<mrtb_dds_CellT> scratch2;
    dds::to_idl(*back, 42, s2, scratch2);
    ASSERT_EQ(scratch.size(), scratch2.size());
    for (size_t k = 0; k < scratch.size(); ++k) {
      EXPECT_EQ(scratch[k].x, scratch2[k].x);
      EXPECT_EQ(scratch[k].y, scratch2[k].y);
    }
    EXPECT_EQ(s.payload._d, s2.payload._d);
    EXPECT_EQ(back->category(), m.category());
    if (auto* q = std::get_if<PluginMsg>(&back->payload)) {  // bytes and channel category travel unchanged
      EXPECT_EQ(s.payload._d, 7);
      EXPECT_EQ(q->channel_category, 1);
      EXPECT_EQ(q->data, pm.data);
    }
  }
  // malformed samples are refused with a reason
  Message m{7, 1, 0, StateMsg{{1, 1}}};
  mrtb_dds_DataMsg s;
  std::vector<mrtb_dds_CellT> scratch;
  dds::to_idl(m, 1, s, scratch);
  std::string why;
  EXPECT_FALSE(dds::from_idl(s, 4, 19, why));
  EXPECT_NE(why.find("out of range"), std::string::npos);
  s.sender = 1;
  s.payload._d = 12;  // 6..11 are plugin messages
  EXPECT_FALSE(dds::from_idl(s, 4, 19, why));
  EXPECT_NE(why.find("unknown payload discriminator 12"), std::string::npos) << why;
  s.payload._d = 0;
  s.payload._u.state.loc.x = 40;
  EXPECT_FALSE(dds::from_idl(s, 4, 19, why));
  // a plugin message over the size bound, or with a length but no bytes, is malformed
  std::vector<uint8_t> big(kPluginMsgMaxBytes + 1, 7);
  s.payload._d = 6;
  s.payload._u.plugin.data._buffer = big.data();
  s.payload._u.plugin.data._length = s.payload._u.plugin.data._maximum = uint32_t(big.size());
  s.payload._u.plugin.data._release = false;
  EXPECT_FALSE(dds::from_idl(s, 4, 19, why));
  EXPECT_NE(why.find("plugin message of 1025 bytes"), std::string::npos) << why;
  s.payload._u.plugin.data._length = 3;
  EXPECT_TRUE(dds::from_idl(s, 4, 19, why)) << why;
  s.payload._u.plugin.data._buffer = nullptr;
  EXPECT_FALSE(dds::from_idl(s, 4, 19, why));
}

// The testbed processes' scheduling (mrtb-world / mrtb-agent call it first): the calling thread and the
// threads it creates afterwards (as Cyclone's are) run SCHED_BATCH. On a thread of its own, so the test
// process keeps its policy.
TEST(BatchScheduling, CallerAndLaterThreadsAreBatch) {
  int caller = -1, later = -1, before_call = -1, off = -1;
  bool ok = false, off_ok = true;
  std::thread([&] {  // MRTB_DDS_SCHED_BATCH=0: left alone
    ::setenv("MRTB_DDS_SCHED_BATCH", "0", 1);
    off_ok = dds::use_batch_scheduling();
    off = sched_getscheduler(0);
    ::unsetenv("MRTB_DDS_SCHED_BATCH");
  }).join();
  EXPECT_FALSE(off_ok);
  EXPECT_EQ(off, SCHED_OTHER);
  std::thread t([&] {
    before_call = sched_getscheduler(0);
    ok = dds::use_batch_scheduling();
    caller = sched_getscheduler(0);
    std::thread([&] { later = sched_getscheduler(0); }).join();
  });
  t.join();
  EXPECT_EQ(before_call, SCHED_OTHER);
  ASSERT_TRUE(ok);
  EXPECT_EQ(caller, SCHED_BATCH);
  EXPECT_EQ(later, SCHED_BATCH);
  EXPECT_EQ(sched_getscheduler(0), SCHED_OTHER);  // this thread untouched
}

TEST(CycloneXml, LoopbackOnly) {
  std::string x = dds::cyclone_xml(17, "mrtb-abc", 7);
  EXPECT_NE(x.find("<Domain id=\"17\">"), std::string::npos);
  EXPECT_NE(x.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos);
  EXPECT_NE(x.find("<Peer address=\"127.0.0.1\" />"), std::string::npos);
  EXPECT_NE(x.find("<Tag>mrtb-abc</Tag>"), std::string::npos);
  EXPECT_NE(x.find("name=\"lo\""), std::string::npos);
  EXPECT_NE(x.find("<WriteBatch>true</WriteBatch>"), std::string::npos);  // every write site flushes
  EXPECT_NE(x.find("<SPDPInterval>100ms</SPDPInterval>"), std::string::npos);  // one host: announce often
  // writers block only far above the acknowledgement threshold (transport loss)
  EXPECT_NE(x.find("<WhcHigh>50kB</WhcHigh><WhcHighInit>50kB</WhcHighInit><WhcAdaptive>false</WhcAdaptive>"),
            std::string::npos);
}

// The one-host heartbeat interval grows with the team's robot-to-robot pairs beyond 8 robots (their
// periodic heartbeats and acknowledgements took more than half of a 16-robot run's CPU at 10 ms), up to
// the across-hosts 100 ms; across hosts it stays 100 ms whatever the team.
TEST(CycloneXml, HeartbeatIntervalGrowsWithTheTeamBeyondEightRobots) {
  EXPECT_EQ(dds::one_host_heartbeat_ms(0), 10);
  EXPECT_EQ(dds::one_host_heartbeat_ms(2), 10);
  EXPECT_EQ(dds::one_host_heartbeat_ms(4), 10);
  EXPECT_EQ(dds::one_host_heartbeat_ms(8), 10);
  EXPECT_EQ(dds::one_host_heartbeat_ms(9), 13);   // 72 pairs
  EXPECT_EQ(dds::one_host_heartbeat_ms(16), 43);  // 240 pairs
  EXPECT_EQ(dds::one_host_heartbeat_ms(32), 100);
  dds::CycloneXmlOptions o;
  o.robots = 16;
  EXPECT_NE(dds::cyclone_xml(o).find(">43ms</HeartbeatInterval>"), std::string::npos) << dds::cyclone_xml(o);
  o.robots = 4;
  EXPECT_NE(dds::cyclone_xml(o).find(">10ms</HeartbeatInterval>"), std::string::npos);
  o.robots = 16;
  o.across_hosts = true;
  EXPECT_NE(dds::cyclone_xml(o).find(">100ms</HeartbeatInterval>"), std::string::npos);
}

// So does the announcement interval, by the announcements per round ((robots + 1) participants x
// (robots + 3) ports), up to a quarter of the 2 s lease; across hosts Cyclone's own interval stays.
TEST(CycloneXml, AnnouncementIntervalGrowsWithTheTeamBeyondEightRobots) {
  EXPECT_EQ(dds::one_host_spdp_ms(0), 100);
  EXPECT_EQ(dds::one_host_spdp_ms(4), 100);
  EXPECT_EQ(dds::one_host_spdp_ms(8), 100);
  EXPECT_EQ(dds::one_host_spdp_ms(9), 122);   // 120 per round
  EXPECT_EQ(dds::one_host_spdp_ms(16), 327);  // 323
  EXPECT_EQ(dds::one_host_spdp_ms(32), 500);
  EXPECT_LE(int64_t(dds::one_host_spdp_ms(1000)) * 1000000 * 4, dds::kLeaseDurationNs);
  dds::CycloneXmlOptions o;
  o.robots = 16;
  EXPECT_NE(dds::cyclone_xml(o).find("<SPDPInterval>327ms</SPDPInterval>"), std::string::npos);
  o.robots = 4;
  EXPECT_NE(dds::cyclone_xml(o).find("<SPDPInterval>100ms</SPDPInterval>"), std::string::npos);
  o.across_hosts = true;
  EXPECT_EQ(dds::cyclone_xml(o).find("SPDPInterval"), std::string::npos);
}

TEST(CycloneXml, ExtraSettingsFollowAsASecondDomainElement) {
  dds::CycloneXmlOptions o;
  o.domain_id = 5;
  o.tag = "t";
  o.extra_xml = "<Internal><Test><XmitLossiness>100</XmitLossiness></Test></Internal>";
  const std::string x = dds::cyclone_xml(o);
  const auto first = x.find("<Domain id=\"5\">"), second = x.find("<Domain id=\"5\">", first + 1);
  ASSERT_NE(second, std::string::npos) << x;
  EXPECT_GT(x.find("<XmitLossiness>100</XmitLossiness>"), second);
  EXPECT_GT(second, x.find("</Domain>"));  // after the generated settings: Cyclone lets the later one win
  EXPECT_EQ(dds::cyclone_xml(5, "t", 8), [] {
    dds::CycloneXmlOptions p;
    p.domain_id = 5;
    p.tag = "t";
    return dds::cyclone_xml(p);
  }());
}

// The retry paths' dedup (dedup.hpp): a stream item that arrives twice (reliable original and
// best-effort copy, either first) is released once, and items are released in sequence order even
// when a copy overtakes a gap.
TEST(Dedup, InOrderMergeReleasesEachOnceInOrder) {
  dds::InOrderMerge<std::string> m;
  std::vector<std::string> out;
  auto sink = [&](std::string&& v) { out.push_back(std::move(v)); };
  m.push(1, "wake1", sink);
  m.push(1, "wake1 (copy)", sink);  // the copy after the original
  m.push(3, "reply3 (copy)", sink);  // overtakes the lost 2: held
  EXPECT_EQ(out, (std::vector<std::string>{"wake1"}));
  EXPECT_EQ(m.held(), 1u);
  m.push(3, "reply3", sink);  // held already: a duplicate
  m.push(2, "draw2", sink);   // fills the gap: 2 then 3
  m.push(2, "draw2 (copy)", sink);
  EXPECT_EQ(out, (std::vector<std::string>{"wake1", "draw2", "reply3 (copy)"}));
  EXPECT_EQ(m.next(), 4u);
  EXPECT_EQ(m.held(), 0u);
  EXPECT_EQ(m.duplicates(), 3);
}

