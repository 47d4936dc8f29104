#include "mrtb/netem/channel.hpp"

#include "mrtb/core/format.hpp"
#include "mrtb/core/overloaded.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace mrtb::netem {

namespace {
// Category names in mrtb::Category order (netem does not depend on the agents library).
const char* const kCategoryNames[] = {"state",    "collision_intent", "acbba_entry",
                                      "pi_entry", "pi_clear_path",    "hipc_entry"};
constexpr int kCategories = 6;

class Ideal final : public LossModel {
 public:
  bool deliver(const LinkEvent&, Draws&) override { return true; }
};

class Bernoulli final : public LossModel {
 public:
  explicit Bernoulli(double p) : p_(p) {}
  bool deliver(const LinkEvent&, Draws& d) override { return d.random() >= p_; }

 private:
  double p_;
};

// Per-directed-link two-state chain; state: -1 = link not used yet, 0 = GOOD, 1 = BAD (local source:
// last_seq_ is the seq of the link's latest decision).
class GilbertElliott final : public LossModel {
 public:
  GilbertElliott(const GilbertElliottLoss& c, int n)
      : c_(c), n_(n), state_(size_t(n * n), int8_t(-1)), last_seq_(size_t(n * n), 0) {
    loss_in_[0] = c.one_minus_k;
    loss_in_[1] = c.one_minus_h;
  }
  bool deliver(const LinkEvent& ev, Draws& d) override {
    const size_t li = size_t(ev.sender * n_ + ev.receiver);
    if (d.local()) return deliver_local(li, ev, d);
    int8_t& s = state_[li];
    if (c_.form == GeForm::Reference) {
      if (s < 0) s = d.random() < c_.initial_good ? 0 : 1;
      const bool good = s == 0;
      if (good)
        s = d.random() < c_.p_gg ? 0 : 1;
      else
        s = d.random() < c_.p_bb ? 1 : 0;
      return good;
    }
    // netem (sch_netem.c loss_gilb_ell): transition draw, then loss draw with the entry state's rate.
    if (s < 0) s = 0;
    const int entry = s;
    if (entry == 0) {
      if (d.random() < c_.p) s = 1;
    } else {
      if (d.random() < c_.r) s = 0;
    }
    return !(d.random() < loss_in_[entry]);
  }

 private:
  // Local source: the same chain and draw pattern as the sequenced one, stepping once per decided
  // (unprotected) message of the link, with the draws keyed by that message's seq instead of taken
  // from the trial stream: S starts from draw (0, init) (reference form; netem starts GOOD; seqs
  // start at 1); each decision at seq n uses S (and, netem form, draw (n, loss)), then
  // S = T(S, draw (n, transition)). A protected message is never decided, so it does not step the
  // chain and the unprotected messages see the configured transitions. A fate is a function of
  // (seed, link, seq) and the link's earlier decided seqs; each link's decisions must come in
  // increasing seq order (publish order in process, per-writer order over DDS), links in any order.
  bool deliver_local(size_t li, const LinkEvent& ev, Draws& d) {
    const uint32_t seq = ev.msg_seq;
    int8_t& s = state_[li];
    uint32_t& last = last_seq_[li];
    if (s < 0) {
      s = c_.form == GeForm::Reference ? (d.at(0, kDrawGeInit) < c_.initial_good ? 0 : 1) : 0;
    } else if (seq <= last) {
      throw std::logic_error("gilbert_elliott (local decisions): link " + std::to_string(ev.sender) + " -> " +
                             std::to_string(ev.receiver) + " decides msg_seq " + std::to_string(seq) +
                             " after msg_seq " + std::to_string(last) + " (a link's decisions come in seq order)");
    }
    last = seq;
    const int entry = s;
    const double u = d.at(seq, kDrawGeTransition);
    if (c_.form == GeForm::Reference) {
      s = int8_t(entry == 0 ? (u < c_.p_gg ? 0 : 1) : (u < c_.p_bb ? 1 : 0));
      return entry == 0;
    }
    s = int8_t(entry == 0 ? (u < c_.p ? 1 : 0) : (u < c_.r ? 0 : 1));
    return !(d.at(seq, kDrawLoss) < loss_in_[entry]);
  }

  GilbertElliottLoss c_;
  int n_;
  double loss_in_[2];
  std::vector<int8_t> state_;
  std::vector<uint32_t> last_seq_;
};

class Rayleigh final : public LossModel {
 public:
  explicit Rayleigh(const RayleighLoss& c) : c_(c), ten_n_(10.0 * c.exponent) {}
  bool deliver(const LinkEvent& ev, Draws& d) override {
    const double dx = double(ev.sender_pos.x - ev.receiver_pos.x), dy = double(ev.sender_pos.y - ev.receiver_pos.y);
    const double dist = std::max(1e-6, std::sqrt(dx * dx + dy * dy));
    const double dm = std::max(c_.d_ref_m, dist * c_.cell_m);
    const double pl = c_.pl_ref_db + ten_n_ * std::log10(dm / c_.d_ref_m);
    const double gain = std::max(1e-12, d.expovariate1());
    const double fade = -10.0 * std::log10(gain);
    return c_.tx_dbm - pl - fade >= c_.sensitivity_dbm;
  }

 private:
  RayleighLoss c_;
  double ten_n_;
};

class LinkMatrix final : public LossModel {
 public:
  LinkMatrix(const LinkMatrixLoss& c, int n) : n_(n), p_(size_t(n * n), c.default_p) {
    for (auto& e : c.links) {
      if (e.from < 0 || e.from >= n || e.to < 0 || e.to >= n)
        throw std::invalid_argument("link_matrix: link names a robot outside 0.." + std::to_string(n - 1));
      p_[size_t(e.from * n + e.to)] = e.p;
    }
  }
  bool deliver(const LinkEvent& ev, Draws& d) override {
    return d.random() >= p_[size_t(ev.sender * n_ + ev.receiver)];
  }

 private:
  int n_;
  std::vector<double> p_;
};

// A piecewise-constant overlay on a base model: segment k holds for starts_[k] <= t < starts_[k+1].
// Before the first change time the base model decides alone.
class Schedule final : public LossModel {
 public:
  Schedule(const ScheduleLoss& c, int n) : n_(n), base_(make_loss_model(*c.base, n)) {
    const size_t nn = size_t(n * n);
    auto check = [&](int r) {
      if (r < 0 || r >= n) throw std::invalid_argument("schedule: robot " + std::to_string(r) + " does not exist");
    };
    std::vector<double> bounds;
    double prev = -INFINITY;
    for (auto& e : c.events) {
      if (!(e.at >= prev)) throw std::invalid_argument("schedule: events out of time order");
      prev = e.at;
      bounds.push_back(e.at);
      if (e.kind == ScheduleEvent::Kind::Blackout) {
        check(e.robot);
        if (!(e.until > e.at)) throw std::invalid_argument("schedule: blackout must end after it starts");
        bounds.push_back(e.until);
      }
      if (e.kind == ScheduleEvent::Kind::SetLink) {
        check(e.from);
        check(e.to);
      }
      for (int r : e.robots) check(r);
    }
    std::sort(bounds.begin(), bounds.end());
    bounds.erase(std::unique(bounds.begin(), bounds.end()), bounds.end());
    std::vector<uint8_t> part(nn, 0);
    std::vector<double> pov(nn, -1.0);
    struct Active {
      int robot;
      double until;
    };
    std::vector<Active> blackouts;
    size_t next = 0;
    for (double t : bounds) {
      for (; next < c.events.size() && c.events[next].at <= t; ++next) {
        const auto& e = c.events[next];
        switch (e.kind) {
          case ScheduleEvent::Kind::SetLink:
            pov[size_t(e.from * n + e.to)] = e.p;
            if (e.both) pov[size_t(e.to * n + e.from)] = e.p;
            break;
          case ScheduleEvent::Kind::Partition: {
            std::vector<bool> in(size_t(n), false);
            for (int r : e.robots) in[size_t(r)] = true;
            for (int a = 0; a < n; ++a)
              for (int b = 0; b < n; ++b)
                if (in[size_t(a)] != in[size_t(b)]) part[size_t(a * n + b)] = 1;
            break;
          }
          case ScheduleEvent::Kind::Blackout: blackouts.push_back({e.robot, e.until}); break;
          case ScheduleEvent::Kind::Heal:
            std::fill(part.begin(), part.end(), 0);
            std::fill(pov.begin(), pov.end(), -1.0);
            blackouts.clear();
            break;
        }
      }
      blackouts.erase(std::remove_if(blackouts.begin(), blackouts.end(), [&](const Active& a) { return a.until <= t; }),
                      blackouts.end());
      starts_.push_back(t);
      size_t off = cut_.size();
      cut_.insert(cut_.end(), part.begin(), part.end());
      pov_.insert(pov_.end(), pov.begin(), pov.end());
      for (auto& a : blackouts)  // a blackout overrides a partition as the named cause
        for (int o = 0; o < n; ++o) {
          cut_[off + size_t(a.robot * n + o)] = 2;
          cut_[off + size_t(o * n + a.robot)] = 2;
        }
    }
  }
  bool deliver(const LinkEvent& ev, Draws& d) override {
    const auto it = std::upper_bound(starts_.begin(), starts_.end(), ev.time);
    if (it == starts_.begin()) return base_->deliver(ev, d);
    const size_t k = size_t(it - starts_.begin() - 1);
    const size_t li = k * size_t(n_ * n_) + size_t(ev.sender * n_ + ev.receiver);
    if (cut_[li]) return false;  // cut: dropped, no draw
    if (pov_[li] >= 0.0) return d.random() >= pov_[li];
    return base_->deliver(ev, d);
  }
  DropWhy drop_why(const LinkEvent& ev) const override {
    const auto it = std::upper_bound(starts_.begin(), starts_.end(), ev.time);
    if (it == starts_.begin()) return DropWhy::Model;
    const size_t k = size_t(it - starts_.begin() - 1);
    const uint8_t c = cut_[k * size_t(n_ * n_) + size_t(ev.sender * n_ + ev.receiver)];
    return c == 2 ? DropWhy::Blackout : c == 1 ? DropWhy::Partition : DropWhy::Model;
  }

 private:
  int n_;
  std::unique_ptr<LossModel> base_;
  std::vector<double> starts_;
  std::vector<uint8_t> cut_;  // per segment and link: 0 open, 1 partitioned, 2 blacked out
  std::vector<double> pov_;
};

class FixedDelay final : public DelayModel {
 public:
  explicit FixedDelay(double d) : d_(d) {}
  double delay(const LinkEvent&, Draws&) override { return std::max(0.0, d_); }

 private:
  double d_;
};

// Reference: max(0, mean + uniform(-j, j)); the draw happens only when j != 0.
class UniformDelay final : public DelayModel {
 public:
  UniformDelay(double mean, double j) : mean_(mean), j_(j) {}
  double delay(const LinkEvent&, Draws& d) override {
    double v = mean_;
    if (j_ != 0.0) v = mean_ + (-j_ + (j_ - -j_) * d.random());  // == PyRandom::uniform(-j, j)
    return std::max(0.0, v);
  }

 private:
  double mean_, j_;
};

// Normal jitter by Box-Muller on two draws (not a reference model).
class NormalDelay final : public DelayModel {
 public:
  NormalDelay(double mean, double sd) : mean_(mean), sd_(sd) {}
  double delay(const LinkEvent&, Draws& d) override {
    if (sd_ == 0.0) return std::max(0.0, mean_);
    double u1 = d.random(), u2 = d.random();
    double z = std::sqrt(-2.0 * std::log(1.0 - u1)) * std::cos(2.0 * M_PI * u2);
    return std::max(0.0, mean_ + sd_ * z);
  }

 private:
  double mean_, sd_;
};

std::string base_name(const BaseLossConfig& c) {
  return std::visit(Overloaded{[](const IdealLoss&) -> std::string { return "ideal"; },
                               [](const BernoulliLoss&) -> std::string { return "bernoulli"; },
                               [](const GilbertElliottLoss&) -> std::string { return "gilbert_elliott"; },
                               [](const RayleighLoss&) -> std::string { return "rayleigh_style"; },
                               [](const LinkMatrixLoss&) -> std::string { return "link_matrix"; }},
                    c);
}
std::string base_level(const BaseLossConfig& c) {
  return std::visit(Overloaded{[](const IdealLoss&) -> std::string { return "1.0"; },
                               [](const BernoulliLoss& m) { return py_repr(m.p); },
                               [](const GilbertElliottLoss& m) {
                                 if (m.form == GeForm::Reference) return py_repr(m.p_gg);
                                 std::string out = "netem";
                                 for (double v : {m.p, m.r, m.one_minus_h, m.one_minus_k})
                                   out.append("_").append(py_repr(v));
                                 return out;
                               },
                               [](const RayleighLoss& m) { return py_repr(m.sensitivity_dbm); },
                               [](const LinkMatrixLoss& m) {
                                 std::string out = py_repr(m.default_p);
                                 if (!m.links.empty())
                                   out.append("_").append(std::to_string(m.links.size())).append("links");
                                 return out;
                               }},
                    c);
}
}  // namespace

double GilbertElliottLoss::stationary_loss() const {
  if (form == GeForm::Reference) {
    const double gb = 1.0 - p_gg, bg = 1.0 - p_bb;
    return gb + bg > 0 ? gb / (gb + bg) : 1.0 - initial_good;
  }
  if (p + r <= 0) return one_minus_k;  // never leaves GOOD
  const double pib = p / (p + r);
  return (1.0 - pib) * one_minus_k + pib * one_minus_h;
}

double GilbertElliottLoss::mean_bad_burst() const {
  const double leave = form == GeForm::Reference ? 1.0 - p_bb : r;
  return leave > 0 ? 1.0 / leave : INFINITY;
}

double RayleighLoss::delivery_probability(double d_cells) const {
  const double dist = std::max(1e-6, d_cells);
  const double dm = std::max(d_ref_m, dist * cell_m);
  const double pl = pl_ref_db + 10.0 * exponent * std::log10(dm / d_ref_m);
  const double margin = tx_dbm - pl - sensitivity_dbm;  // deliver iff fade <= margin
  return std::exp(-std::pow(10.0, -margin / 10.0));     // P(gain >= 10^(-margin/10)), gain ~ Exp(1)
}

void ReplayTrace::sort() {
  std::stable_sort(records.begin(), records.end(), [](const TraceRecord& a, const TraceRecord& b) {
    return std::tie(a.trial_id, a.sender, a.receiver, a.msg_seq) <
           std::tie(b.trial_id, b.sender, b.receiver, b.msg_seq);
  });
}

void ReplayTrace::check_unique() const {
  for (size_t i = 1; i < records.size(); ++i) {
    const auto& a = records[i - 1];
    const auto& b = records[i];
    if (std::tie(a.trial_id, a.sender, a.receiver, a.msg_seq) == std::tie(b.trial_id, b.sender, b.receiver, b.msg_seq))
      throw std::invalid_argument("duplicate entry for trial " + std::to_string(a.trial_id) + ", sender " +
                                  std::to_string(a.sender) + ", receiver " + std::to_string(a.receiver) + ", msg_seq " +
                                  std::to_string(a.msg_seq));
  }
}

const char* category_label(int c) { return c >= 0 && c < kCategories ? kCategoryNames[c] : "?"; }
int category_index(const std::string& name) {
  for (int i = 0; i < kCategories; ++i)
    if (name == kCategoryNames[i]) return i;
  return -1;
}
const char* decisions_name(DecisionSource d) { return d == DecisionSource::Sequenced ? "sequenced" : "local"; }

std::string model_name(const BaseLossConfig& c) { return base_name(c); }
std::string level_label(const BaseLossConfig& c) { return base_level(c); }

BaseLossConfig to_base(const LossConfig& c) {
  return std::visit(Overloaded{[](const ScheduleLoss&) -> BaseLossConfig {
                                 throw std::invalid_argument("a schedule cannot be a base model");
                               },
                               [](const ReplayLoss&) -> BaseLossConfig {
                                 throw std::invalid_argument("replay cannot be a base model");
                               },
                               [](const auto& m) -> BaseLossConfig { return m; }},
                    c);
}
LossConfig to_loss(const BaseLossConfig& c) {
  return std::visit([](const auto& m) -> LossConfig { return m; }, c);
}

std::string model_name(const LossConfig& c) {
  return std::visit(Overloaded{[](const ScheduleLoss&) -> std::string { return "schedule"; },
                               [](const ReplayLoss&) -> std::string { return "replay"; },
                               [](const auto& m) { return base_name(BaseLossConfig(m)); }},
                    c);
}

std::string level_label(const LossConfig& c) {
  return std::visit(Overloaded{[](const ScheduleLoss& m) {
                                 std::string out = base_name(*m.base);
                                 return out.append("_").append(base_level(*m.base));
                               },
                               [](const ReplayLoss&) -> std::string { return "trace"; },
                               [](const auto& m) { return base_level(BaseLossConfig(m)); }},
                    c);
}

std::unique_ptr<LossModel> make_loss_model(const BaseLossConfig& cfg, int n) {
  return std::visit(
      Overloaded{
          [](const IdealLoss&) -> std::unique_ptr<LossModel> { return std::make_unique<Ideal>(); },
          [](const BernoulliLoss& m) -> std::unique_ptr<LossModel> { return std::make_unique<Bernoulli>(m.p); },
          [n](const GilbertElliottLoss& m) -> std::unique_ptr<LossModel> {
            return std::make_unique<GilbertElliott>(m, n);
          },
          [](const RayleighLoss& m) -> std::unique_ptr<LossModel> { return std::make_unique<Rayleigh>(m); },
          [n](const LinkMatrixLoss& m) -> std::unique_ptr<LossModel> { return std::make_unique<LinkMatrix>(m, n); }},
      cfg);
}

std::unique_ptr<LossModel> make_loss_model(const LossConfig& cfg, int n) {
  return std::visit(
      Overloaded{[n](const ScheduleLoss& m) -> std::unique_ptr<LossModel> { return std::make_unique<Schedule>(m, n); },
                 [](const ReplayLoss&) -> std::unique_ptr<LossModel> {
                   // The Channel answers from the trace; the model only serves `missing: deliver`.
                   return std::make_unique<Ideal>();
                 },
                 [n](const auto& m) { return make_loss_model(BaseLossConfig(m), n); }},
      cfg);
}

std::unique_ptr<DelayModel> make_delay_model(const DelayConfig& cfg) {
  switch (cfg.kind) {
    case DelayKind::Fixed: return std::make_unique<FixedDelay>(cfg.mean_s);
    case DelayKind::Uniform: return std::make_unique<UniformDelay>(cfg.mean_s, cfg.jitter_s);
    case DelayKind::Normal: return std::make_unique<NormalDelay>(cfg.mean_s, cfg.jitter_s);
  }
  throw std::invalid_argument("unknown delay kind");
}

Channel::Channel(const ChannelConfig& cfg, int robot_count, uint64_t seed, int trial_id)
    : n_(robot_count),
      trial_id_(trial_id),
      decisions_(cfg.decisions),
      tracing_(cfg.trace),
      protected_(kCategories, false),
      loss_(make_loss_model(cfg.loss, robot_count)),
      delay_(make_delay_model(cfg.delay)) {
  for (auto& name : cfg.protected_categories) {
    int i = category_index(name);
    if (i < 0) throw std::invalid_argument("unknown message category '" + name + "'");
    protected_[size_t(i)] = true;
  }
  if (decisions_ == DecisionSource::Local) {
    keys_.resize(size_t(n_ * n_));
    for (int s = 0; s < n_; ++s)
      for (int r = 0; r < n_; ++r) keys_[size_t(s * n_ + r)] = link_key(seed, s, r);
  }
  if (auto* rp = std::get_if<ReplayLoss>(&cfg.loss)) {
    replay_ = true;
    missing_ = rp->missing;
    replay_trace_ = rp->trace;
    if (replay_trace_) {
      const auto& v = replay_trace_->records;
      auto lo =
          std::lower_bound(v.begin(), v.end(), trial_id, [](const TraceRecord& a, int t) { return a.trial_id < t; });
      auto hi = std::upper_bound(lo, v.end(), trial_id, [](int t, const TraceRecord& a) { return t < a.trial_id; });
      rb_ = v.data() + (lo - v.begin());
      re_ = v.data() + (hi - v.begin());
    }
  }
  if (cfg.rate.enabled()) rate_.emplace(cfg.rate, robot_count);
  plain_ = decisions_ == DecisionSource::Sequenced && !tracing_ && !replay_;
}

std::optional<double> RateQueues::admit(int sender, double time, uint32_t bytes, bool is_protected) {
  const size_t b = backlog(sender, time);
  auto& q = finish_[size_t(sender)];
  if (!is_protected && b >= size_t(std::max(0, c_.queue_limit))) return std::nullopt;
  const double start = q.empty() ? time : std::max(time, q.back());
  const double finish = start + double(bytes) / c_.bytes_per_s;
  q.push_back(finish);
  return finish - time;
}

size_t RateQueues::backlog(int sender, double time) {
  auto& q = finish_[size_t(sender)];
  // finish times are ascending: drop the transmitted prefix
  const auto done = std::upper_bound(q.begin(), q.end(), time);
  q.erase(q.begin(), done);
  return q.size();
}

const TraceRecord* Channel::replay_find(const LinkEvent& ev) const {
  auto key = std::make_tuple(ev.sender, ev.receiver, ev.msg_seq);
  auto it = std::lower_bound(
      rb_, re_, key, [](const TraceRecord& a, const auto& k) { return std::tie(a.sender, a.receiver, a.msg_seq) < k; });
  if (it == re_ || std::tie(it->sender, it->receiver, it->msg_seq) != key) return nullptr;
  return &*it;
}

[[noreturn]] static void replay_missing(int trial, const LinkEvent& ev, const char* what) {
  std::ostringstream m;
  m << "replay: no trace entry for trial " << trial << ", sender " << ev.sender << ", receiver " << ev.receiver
    << ", msg_seq " << ev.msg_seq << what;
  throw std::runtime_error(m.str());
}

bool Channel::deliver_slow(const LinkEvent& ev, PyRandom& rng) {
  draws_before_ = rng.draws();
  bool ok;
  pending_ = nullptr;
  if (replay_) {
    pending_ = replay_find(ev);
    if (pending_) {
      discard(rng, pending_->stream_draws);
      ok = pending_->delivered;
    } else {
      if (missing_ == ReplayMissing::Error) replay_missing(trial_id_, ev, "");
      ok = missing_ == ReplayMissing::Deliver;
    }
  } else {
    Draws d = draws_for(ev, rng, kDrawLoss);
    ok = loss_->deliver(ev, d);
  }
  await_delay_ = ok;
  last_sender_ = ev.sender;
  last_receiver_ = ev.receiver;
  last_seq_ = ev.msg_seq;
  if (tracing_)
    trace_.push_back(TraceRecord{trial_id_, ev.time, ev.sender, ev.receiver, ev.msg_seq, ev.category, false, ok, 0.0,
                                 uint32_t(rng.draws() - draws_before_)});
  return ok;
}

double Channel::delay_slow(const LinkEvent& ev, PyRandom& rng) {
  // Was this event just decided by deliver() (unprotected), or is it a protected message (no decision)?
  const bool decided =
      await_delay_ && last_sender_ == ev.sender && last_receiver_ == ev.receiver && last_seq_ == ev.msg_seq;
  await_delay_ = false;
  if (!decided) {
    draws_before_ = rng.draws();
    pending_ = nullptr;
    if (replay_) {
      pending_ = replay_find(ev);
      if (pending_)
        discard(rng, pending_->stream_draws);
      else if (missing_ == ReplayMissing::Error)
        replay_missing(trial_id_, ev, " (protected message)");
    }
  }
  double v;
  if (pending_) {
    v = pending_->delay;
  } else {
    Draws d = draws_for(ev, rng, kDrawDelay);
    v = delay_->delay(ev, d);
  }
  pending_ = nullptr;
  if (tracing_) {
    const uint32_t used = uint32_t(rng.draws() - draws_before_);
    if (decided) {
      trace_.back().delay = v;
      trace_.back().stream_draws = used;
    } else {
      trace_.push_back(
          TraceRecord{trial_id_, ev.time, ev.sender, ev.receiver, ev.msg_seq, ev.category, true, true, v, used});
    }
  }
  return v;
}

}  // namespace mrtb::netem
