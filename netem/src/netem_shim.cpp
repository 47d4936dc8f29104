#include "mrtb/netem/netem_shim.hpp"

namespace mrtb::netem {

bool SeenSamples::first(int sender, uint32_t seq) {
  Per& p = per_[sender];
  if (seq <= p.upto || !p.above.insert(seq).second) return false;
  while (p.above.erase(p.upto + 1)) ++p.upto;
  return true;
}

namespace {
ChannelConfig local_untraced(ChannelConfig cfg) {
  cfg.decisions = DecisionSource::Local;
  cfg.trace = false;
  return cfg;
}
}  // namespace

RealtimeDecider::RealtimeDecider(ChannelConfig cfg, int robots, int receiver, uint64_t seed, int trial_id)
    : channel_(local_untraced(std::move(cfg)), robots, seed, trial_id), receiver_(receiver) {}

// A protected category skips the loss decision (no draw); every delivered sample draws its delay.
RealtimeDecider::Fate RealtimeDecider::decide(int sender, uint32_t seq, int category, double sent_at) {
  const LinkEvent ev{sender, receiver_, Cell{}, Cell{}, sent_at, category, seq};
  Fate f;
  if (!channel_.is_protected(category) && !channel_.deliver(ev, unused_)) {
    f.why = channel_.drop_why(ev);
    return f;
  }
  f.delivered = true;
  f.due = sent_at + channel_.delay(ev, unused_);
  return f;
}

}  // namespace mrtb::netem
