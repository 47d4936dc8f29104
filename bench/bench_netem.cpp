// mrtb-bench-netem: Channel::deliver decisions per second per model and decision source
// (4 robots, every message to the 3 others, positions changing, the delay draw after each delivery).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "mrtb/netem/channel.hpp"

using namespace mrtb;
using namespace mrtb::netem;

namespace {

struct Case {
  std::string name;
  LossConfig loss;
};

double bench(const ChannelConfig& cc, long messages, long& decisions, long& delivered) {
  Channel ch(cc, 4, 12345);
  PyRandom rng(12345);
  decisions = delivered = 0;
  auto t0 = std::chrono::steady_clock::now();
  for (long m = 0; m < messages; ++m) {
    const int s = int(m & 3);
    const double t = 0.4 * double(m);
    for (int r = 0; r < 4; ++r) {
      if (r == s) continue;
      LinkEvent ev{s, r, Cell{int(m % 19), s * 5}, Cell{r * 6, int((m / 7) % 19)}, t, 0, uint32_t(m / 4 + 1)};
      ++decisions;
      if (ch.deliver(ev, rng)) {
        ++delivered;
        volatile double d = ch.delay(ev, rng);
        (void)d;
      }
    }
  }
  auto t1 = std::chrono::steady_clock::now();
  return std::chrono::duration<double>(t1 - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  const long messages = argc > 1 ? std::atol(argv[1]) : 2000000;
  GilbertElliottLoss ge_ref;
  ge_ref.p_gg = 0.75;
  ge_ref.p_bb = 0.25;
  GilbertElliottLoss ge_net;
  ge_net.form = GeForm::Netem;
  ge_net.p = 0.0625;
  ge_net.r = 0.25;
  ge_net.one_minus_h = 0.9;
  ge_net.one_minus_k = 0.01;
  RayleighLoss ray;
  ray.sensitivity_dbm = -50.66;
  LinkMatrixLoss lm{0.1, {{0, 3, 0.6}, {3, 0, 0.6}}};
  ScheduleLoss sch;
  sch.base = std::make_shared<BaseLossConfig>(BernoulliLoss{0.1});
  for (int k = 0; k < 20; ++k) {
    ScheduleEvent e;
    e.at = 1000.0 * k;
    e.kind = k % 2 ? ScheduleEvent::Kind::Heal : ScheduleEvent::Kind::Partition;
    if (!(k % 2)) e.robots = {k % 4};
    sch.events.push_back(e);
  }
  std::vector<Case> cases{{"ideal", IdealLoss{}},
                          {"bernoulli(0.25)", BernoulliLoss{0.25}},
                          {"gilbert_elliott reference", ge_ref},
                          {"gilbert_elliott netem", ge_net},
                          {"rayleigh_style", ray},
                          {"link_matrix", lm},
                          {"schedule(20 events)", sch}};
  std::printf("%-28s %-10s %14s %14s %10s\n", "model", "decisions", "decisions/s", "ns/decision", "delivered");
  for (auto& c : cases)
    for (auto src : {DecisionSource::Sequenced, DecisionSource::Local})
      for (bool trace : {false, true}) {
        if (trace && src == DecisionSource::Local) continue;
        ChannelConfig cc;
        cc.loss = c.loss;
        cc.decisions = src;
        cc.trace = trace;
        long dec = 0, del = 0;
        const double secs = bench(cc, trace ? messages / 4 : messages, dec, del);
        std::string label = std::string(decisions_name(src)) + (trace ? "+trace" : "");
        std::printf("%-28s %-10s %14.3e %14.1f %9.3f\n", c.name.c_str(), label.c_str(), double(dec) / secs,
                    1e9 * secs / double(dec), double(del) / double(dec));
      }
  std::printf("(each decision includes the delay draw when delivered; %ld messages x 3 receivers)\n", messages);
  return 0;
}
