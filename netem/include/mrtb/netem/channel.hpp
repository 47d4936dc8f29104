#pragma once
// The channel model decides (model.md §7.2, 5.3): per (message, receiver) delivery decision and delay.
// No DDS, no threads, no YAML: a decision is a function of the link, the message and a draw source.
//
// Two decision sources (docs/netem.md):
//  * sequenced: every draw comes from the trial stream (PyRandom), in publish order, in the reference's
//    exact draw pattern (model.md §4.5, 5.3). The default; reproduces the Python reference bit for bit.
//  * local: every draw is a counter-based hash of (seed, sender, receiver, msg_seq, draw index), so a
//    decision does not depend on the order in which (message, receiver) pairs are decided (Gilbert-
//    Elliott: on the order of the links; each link's chain steps per decided message, in seq order),
//    and the trial stream is never touched by the channel.
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "mrtb/core/cell.hpp"
#include "mrtb/core/hash.hpp"
#include "mrtb/core/name_value.hpp"
#include "mrtb/core/pyrandom.hpp"

namespace mrtb::netem {

// One (message, receiver) pair at publish time.
struct LinkEvent {
  int sender = 0;
  int receiver = 0;
  Cell sender_pos;
  Cell receiver_pos;
  double time = 0.0;     // publish time
  int category = 0;      // mrtb::Category as int
  uint32_t msg_seq = 0;  // per-sender sequence number of the message
};

// ---- counter-based uniform draws (local decisions) ----
using mrtb::mix64;  // the splitmix64 finaliser (mrtb/core/hash.hpp)
// Key of a directed link under a trial seed (well mixed; computed once per link).
inline uint64_t link_key(uint64_t seed, int sender, int receiver) {
  uint64_t k = splitmix64(seed);
  k = mix64(k ^ ((uint64_t(uint32_t(sender)) << 32) | uint32_t(receiver)));
  return k;
}
// The uniform double in [0, 1) for draw `idx` of message `seq` on the link with key `key`: the
// splitmix64 output at counter position (seq << 16 | idx) of the link's stream (53 bits).
inline double counter_u01(uint64_t key, uint32_t seq, uint32_t idx) {
  const uint64_t ctr = (uint64_t(seq) << 16) | (idx & 0xFFFFu);
  return double(mix64(key + (ctr + 1) * kSplitmixGamma) >> 11) * 0x1.0p-53;
}
// Draw indices used by the local source (fixed; part of the reproducibility contract).
enum LocalDraw : uint32_t { kDrawLoss = 0, kDrawGeInit = 1, kDrawGeTransition = 2, kDrawDelay = 8 };

// Where a decision's draws come from: the trial stream (sequenced) or the counter hash (local).
class Draws {
 public:
  explicit Draws(PyRandom& rng) : rng_(&rng) {}
  Draws(uint64_t key, uint32_t seq, uint32_t first_idx) : key_(key), seq_(seq), idx_(first_idx) {}
  bool local() const { return rng_ == nullptr; }
  // Next uniform in [0, 1).
  double random() { return rng_ ? rng_->random() : counter_u01(key_, seq_, idx_++); }
  // expovariate(1) = -ln(1 - random()) (spec appendix A).
  double expovariate1() { return rng_ ? rng_->expovariate(1.0) : -std::log(1.0 - random()); }
  // Local only: draw `idx` of message `seq` on the same link.
  double at(uint32_t seq, uint32_t idx) const { return counter_u01(key_, seq, idx); }

 private:
  PyRandom* rng_ = nullptr;
  uint64_t key_ = 0;
  uint32_t seq_ = 0, idx_ = 0;
};

// ---- typed configs (chosen by `model:` in YAML) ----
struct IdealLoss {};
// Each model's keys are its field list (`Serialize`, mrtb/core/name_value.hpp), read from the channel's
// mapping by mrtb/description/channel_yaml.hpp, which also checks what a list cannot say (required
// keys, defaults that follow another key).
struct BernoulliLoss {
  double p = 0.0;  // drop probability (required)
  template <class A>
  void Serialize(A* a) {
    a->Visit(MRTB_NVP(p), Bound::probability());
  }
};
enum class GeForm { Reference, Netem };
inline EnumNames<GeForm> names_of(GeForm) {
  static constexpr std::pair<GeForm, const char*> k[] = {{GeForm::Reference, "reference"}, {GeForm::Netem, "netem"}};
  return k;
}
// Gilbert-Elliott: one two-state chain per directed link.
//  Reference form (model.md §7.3): initial state GOOD iff random() < initial_good (first use of the link);
//  per message: deliver iff GOOD (no loss draw), then transition: GOOD stays GOOD iff random() < p_gg,
//  BAD stays BAD iff random() < p_bb. Draws: 2 on a link's first message, then 1.
//  Netem form (tc-netem "loss gemodel p r 1-h 1-k"): the chain starts GOOD; per message: transition
//  (GOOD->BAD with p, BAD->GOOD with r), then loss in the new state with 1-k (GOOD) or 1-h (BAD).
//  Draws: 2 per message.
struct GilbertElliottLoss {
  GeForm form = GeForm::Reference;
  double p_gg = 0.90, p_bb = 0.10, initial_good = 0.90;           // reference form
  double p = 0.0, r = 1.0, one_minus_h = 1.0, one_minus_k = 0.0;  // netem form
  // The form's keys (p_bb defaults to 1 - p_gg, r to 1 - p; the netem form's p is required).
  template <class A>
  void Serialize(A* a) {
    a->Visit(MRTB_NVP(form));
    if (form == GeForm::Reference) {
      a->Visit(MRTB_NVP(p_gg), Bound::probability());
      a->Visit(MRTB_NVP(p_bb), Bound::probability());
      a->Visit(MRTB_NVP(initial_good), Bound::probability());
    } else {
      a->Visit(MRTB_NVP(p), Bound::probability());
      a->Visit(MRTB_NVP(r), Bound::probability());
      a->Visit(MRTB_NVP(one_minus_h), Bound::probability());
      a->Visit(MRTB_NVP(one_minus_k), Bound::probability());
    }
  }
  // Analytic stationary loss rate and mean bad-state sojourn (in messages).
  double stationary_loss() const;
  double mean_bad_burst() const;
};
// Distance, path loss and Rayleigh fading against a sensitivity (model.md §7.3, appendix B).
struct RayleighLoss {
  double sensitivity_dbm = -65.0;
  double tx_dbm = 30.0;
  double pl_ref_db = 40.0;
  double exponent = 3.0;
  double d_ref_m = 1.0;
  double cell_m = 1.0;
  // Analytic delivery probability at a distance in cells.
  double delivery_probability(double d_cells) const;
  // (The three levels in dB must also be finite.)
  template <class A>
  void Serialize(A* a) {
    a->Visit(MRTB_NVP(sensitivity_dbm));
    a->Visit(MRTB_NVP(tx_dbm));
    a->Visit(MRTB_NVP(pl_ref_db));
    a->Visit(MRTB_NVP(exponent), Bound::at_least(0));
    a->Visit(MRTB_NVP(d_ref_m), Bound::above(0));
    a->Visit(MRTB_NVP(cell_m), Bound::above(0));
  }
};
// A drop probability per ordered pair of robots, with a default (one random() per decision).
struct LinkMatrixLoss {
  double default_p = 0.0;
  struct Entry {
    int from = 0, to = 0;
    double p = 0.0;
  };
  std::vector<Entry> links;  // later entries override earlier ones (read by the loader itself)
  template <class A>
  void Serialize(A* a) {
    a->Visit(MRTB_NVP(default_p), Bound::probability());
  }
};
// Base model without schedule / replay (the schedule's underlying channel).
using BaseLossConfig = std::variant<IdealLoss, BernoulliLoss, GilbertElliottLoss, RayleighLoss, LinkMatrixLoss>;

// A time-stamped change. A change at time t applies to every message published at time >= t.
struct ScheduleEvent {
  enum class Kind { SetLink, Partition, Blackout, Heal };
  Kind kind = Kind::Heal;
  double at = 0.0;
  int from = 0, to = 0;  // SetLink: the directed link (both = also to -> from)
  bool both = false;
  double p = 0.0;           // SetLink: drop probability replacing the base model on that link
  std::vector<int> robots;  // Partition: this group is cut from the rest (both directions)
  int robot = 0;            // Blackout: every link to and from this robot is cut ...
  double until = 0.0;       // ... for at <= t < until
};
struct ScheduleLoss {
  std::shared_ptr<const BaseLossConfig> base = std::make_shared<BaseLossConfig>(IdealLoss{});
  std::vector<ScheduleEvent> events;  // non-decreasing `at`; equal times apply in list order
};

// One (message, receiver) fate, as written to drop_trace.csv and read back by the replay model.
struct TraceRecord {
  int trial_id = 0;
  double time = 0.0;
  int sender = 0, receiver = 0;
  uint32_t msg_seq = 0;
  int category = 0;
  bool is_protected = false;
  bool delivered = true;
  double delay = 0.0;         // meaningful when delivered
  uint32_t stream_draws = 0;  // 32-bit outputs taken from the trial stream by this decision + delay
};
struct ReplayTrace {
  std::string file;
  std::vector<TraceRecord> records;  // sorted by (trial_id, sender, receiver, msg_seq): call sort()
  void sort();
  // Throws std::invalid_argument naming the first duplicate (trial, sender, receiver, msg_seq).
  void check_unique() const;
};
enum class ReplayMissing { Error, Deliver, Drop };
inline EnumNames<ReplayMissing> names_of(ReplayMissing) {
  static constexpr std::pair<ReplayMissing, const char*> k[] = {
      {ReplayMissing::Error, "error"}, {ReplayMissing::Deliver, "deliver"}, {ReplayMissing::Drop, "drop"}};
  return k;
}
// Fates (and delays) come from a trace instead of a model (docs/netem.md, "Replay").
struct ReplayLoss {
  std::shared_ptr<const ReplayTrace> trace;
  ReplayMissing missing = ReplayMissing::Error;
  template <class A>
  void Serialize(A* a) {  // (trace_file, required, is read by the loader itself)
    a->Visit(MRTB_NVP(missing));
  }
};

using LossConfig =
    std::variant<IdealLoss, BernoulliLoss, GilbertElliottLoss, RayleighLoss, LinkMatrixLoss, ScheduleLoss, ReplayLoss>;

enum class DelayKind { Fixed, Uniform, Normal };
inline EnumNames<DelayKind> names_of(DelayKind) {
  static constexpr std::pair<DelayKind, const char*> k[] = {
      {DelayKind::Fixed, "fixed"}, {DelayKind::Uniform, "uniform"}, {DelayKind::Normal, "normal"}};
  return k;
}
struct DelayConfig {
  DelayKind kind = DelayKind::Uniform;  // reference: 0.04 s + U(-0.01, +0.01), floored at 0
  double mean_s = 0.04;
  double jitter_s = 0.01;  // uniform half-width, or normal standard deviation
  template <class A>
  void Serialize(A* a) {
    a->Visit(MRTB_NVP(kind));
    a->Visit(MRTB_NVP(mean_s), Bound::at_least(0));
    a->Visit(MRTB_NVP(jitter_s), Bound::at_least(0));
  }
};

enum class DecisionSource { Sequenced, Local };
inline EnumNames<DecisionSource> names_of(DecisionSource) {
  static constexpr std::pair<DecisionSource, const char*> k[] = {{DecisionSource::Sequenced, "sequenced"},
                                                                 {DecisionSource::Local, "local"}};
  return k;
}

// Bandwidth (tc-netem `rate` with a `limit`): one FIFO transmit queue per sender, drained at
// bytes_per_s. A message of S bytes published at time t starts transmitting when the sender's
// earlier messages have left (or at t) and has left at finish = max(t, previous finish) + S /
// bytes_per_s; every receiver gets it finish - t later than without the rate (before the delay
// model's own delay). The backlog at t is the number of the sender's messages with finish > t; a
// non-protected message arriving at a backlog >= queue_limit is dropped for every receiver (tail
// drop, no draw); a protected message is always queued. Off (bytes_per_s == 0) by default.
struct RateConfig {
  double bytes_per_s = 0.0;  // 0 = no rate limit
  int queue_limit = 1000;    // messages, as netem's default `limit`
  bool enabled() const { return bytes_per_s > 0.0; }
  template <class A>
  void Serialize(A* a) {  // (bytes_per_s is required, and finite)
    a->Visit(MRTB_NVP(bytes_per_s), Bound::above(0));
    a->Visit(MRTB_NVP(queue_limit), Bound::at_least(1));
  }
};

// The per-sender queues of one trial (a pure function of the publish sequence; no draws).
class RateQueues {
 public:
  RateQueues(const RateConfig& c, int robot_count) : c_(c), finish_(size_t(robot_count)) {}
  // nullopt: dropped at the full queue; else the added delay (waiting + transmission time), >= 0.
  std::optional<double> admit(int sender, double time, uint32_t bytes, bool is_protected);
  size_t backlog(int sender, double time);  // messages of the sender not yet transmitted at `time`

 private:
  RateConfig c_;
  std::vector<std::vector<double>> finish_;  // per sender: finish times, ascending (a FIFO)
};

struct ChannelConfig {
  LossConfig loss = IdealLoss{};
  DelayConfig delay{};
  std::vector<std::string> protected_categories{"collision_intent"};
  DecisionSource decisions = DecisionSource::Sequenced;
  bool trace = false;  // record every (message, receiver) fate (drop_trace.csv)
  RateConfig rate{};   // bandwidth limit per sender (off by default)
  // The channel's own plain keys (model, delay, protected, rate and the model's keys are read by the
  // loader: mrtb/description/channel_yaml.hpp).
  template <class A>
  void Serialize(A* a) {
    a->Visit(MRTB_NVP(decisions));
    a->Visit(MRTB_NVP(trace));
  }
};

std::string model_name(const LossConfig& c);   // "ideal", "bernoulli", "gilbert_elliott", ...
std::string level_label(const LossConfig& c);  // reference's comm_level label: "1.0", "0.25", ...
// The model with its parameters, one line: "bernoulli p=0.25", "schedule over bernoulli p=0.25:
// partition {0 1} at 30 s; heal at 90 s", "gilbert_elliott form=reference p_gg=0.9 p_bb=0.1 ...".
std::string model_text(const LossConfig& c);
std::string model_name(const BaseLossConfig& c);
std::string level_label(const BaseLossConfig& c);
BaseLossConfig to_base(const LossConfig& c);  // throws for schedule / replay
LossConfig to_loss(const BaseLossConfig& c);
const char* category_label(int category);      // "state", "collision_intent", ...
int category_index(const std::string& name);   // -1 if unknown
const char* decisions_name(DecisionSource d);  // "sequenced" | "local"

// ---- models ----
// Why a (message, receiver) pair was dropped (the event log's cause; the rate queue's tail drop is the
// bus's own, TrialEngine::publish).
enum class DropWhy : uint8_t { Model, Partition, Blackout };

class LossModel {
 public:
  virtual ~LossModel() = default;
  // True = deliver. May consume draws, in the reference's pattern for the model when sequenced.
  virtual bool deliver(const LinkEvent& ev, Draws& d) = 0;
  // Why `ev` was dropped, asked after deliver() said no (a pure query: no draw, no state change):
  // a schedule's partition or blackout cut, else the model's own decision.
  virtual DropWhy drop_why(const LinkEvent&) const { return DropWhy::Model; }
};

class DelayModel {
 public:
  virtual ~DelayModel() = default;
  virtual double delay(const LinkEvent& ev, Draws& d) = 0;
};

// A fresh model per trial (models may keep per-link state). Replay is not a model (the Channel does it).
std::unique_ptr<LossModel> make_loss_model(const LossConfig& cfg, int robot_count);
std::unique_ptr<LossModel> make_loss_model(const BaseLossConfig& cfg, int robot_count);
std::unique_ptr<DelayModel> make_delay_model(const DelayConfig& cfg);

// What the bus asks: protected? delivered? with which delay?
// Contract (TrialEngine::publish): for each (message, receiver), deliver() unless protected, then
// delay() for the same event if delivered. No allocation per decision unless tracing.
class Channel {
 public:
  Channel(const ChannelConfig& cfg, int robot_count, uint64_t seed = 0, int trial_id = 0);
  bool is_protected(int category) const { return protected_[size_t(category)]; }
  // Decision for a non-protected message; protected messages skip it (no draw).
  bool deliver(const LinkEvent& ev, PyRandom& rng) {
    if (plain_) {
      Draws d(rng);
      return loss_->deliver(ev, d);
    }
    return deliver_slow(ev, rng);
  }
  double delay(const LinkEvent& ev, PyRandom& rng) {
    if (plain_) {
      Draws d(rng);
      return delay_->delay(ev, d);
    }
    return delay_slow(ev, rng);
  }
  DecisionSource decisions() const { return decisions_; }
  // Bandwidth (RateConfig): consulted once per publish, before the per-receiver decisions.
  bool rate_limited() const { return rate_.has_value(); }
  std::optional<double> rate_admit(int sender, double time, uint32_t bytes, bool is_protected) {
    return rate_->admit(sender, time, bytes, is_protected);
  }
  bool tracing() const { return tracing_; }
  // Why deliver() just said no for `ev` (a pure query after the decision: no draw; replay: Model).
  DropWhy drop_why(const LinkEvent& ev) const { return replay_ ? DropWhy::Model : loss_->drop_why(ev); }
  const std::vector<TraceRecord>& trace() const { return trace_; }
  std::vector<TraceRecord> take_trace() { return std::move(trace_); }

 private:
  bool deliver_slow(const LinkEvent& ev, PyRandom& rng);
  double delay_slow(const LinkEvent& ev, PyRandom& rng);
  Draws draws_for(const LinkEvent& ev, PyRandom& rng, uint32_t first_idx) const {
    if (decisions_ == DecisionSource::Sequenced) return Draws(rng);
    return Draws(keys_[size_t(ev.sender * n_ + ev.receiver)], ev.msg_seq, first_idx);
  }
  const TraceRecord* replay_find(const LinkEvent& ev) const;
  static void discard(PyRandom& rng, uint32_t n) {
    for (uint32_t i = 0; i < n; ++i) rng.genrand_uint32();
  }

  int n_ = 0;
  int trial_id_ = 0;
  DecisionSource decisions_ = DecisionSource::Sequenced;
  bool plain_ = true;  // sequenced, no trace, no replay: the reference hot path
  bool tracing_ = false;
  std::vector<bool> protected_;
  std::unique_ptr<LossModel> loss_;
  std::unique_ptr<DelayModel> delay_;
  std::vector<uint64_t> keys_;      // local: link_key per [s * N + r]
  std::optional<RateQueues> rate_;  // bandwidth model, when configured
  // replay
  bool replay_ = false;
  ReplayMissing missing_ = ReplayMissing::Error;
  std::shared_ptr<const ReplayTrace> replay_trace_;
  const TraceRecord* rb_ = nullptr;  // this trial's records [rb_, re_), sorted by (sender, receiver, seq)
  const TraceRecord* re_ = nullptr;
  const TraceRecord* pending_ = nullptr;  // record found by deliver() for the following delay()
  bool await_delay_ = false;              // deliver() said yes; delay() for the same event follows
  int last_sender_ = -1, last_receiver_ = -1;
  uint32_t last_seq_ = 0;
  // trace
  std::vector<TraceRecord> trace_;
  uint64_t draws_before_ = 0;
};

}  // namespace mrtb::netem
