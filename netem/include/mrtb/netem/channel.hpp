#pragma once
// The channel model decides (spec 5.2, 5.3): per (message, receiver) delivery decision and delay,
// drawn from a seeded stream. No DDS, no threads: a decision is a function of the link, the message
// and the stream.
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "mrtb/world/cell.hpp"
#include "mrtb/world/pyrandom.hpp"

namespace mrtb::netem {

// One (message, receiver) pair at publish time.
struct LinkEvent {
  int sender = 0;
  int receiver = 0;
  Cell sender_pos;
  Cell receiver_pos;
  double time = 0.0;       // publish time
  int category = 0;        // mrtb::Category as int
  uint32_t msg_seq = 0;    // per-sender sequence number of the message
};

// ---- typed configs (chosen by tag in YAML) ----
struct IdealLoss {};
struct BernoulliLoss {
  double p = 0.0;  // drop probability
};
using LossConfig = std::variant<IdealLoss, BernoulliLoss>;

enum class DelayKind { Fixed, Uniform, Normal };
struct DelayConfig {
  DelayKind kind = DelayKind::Uniform;  // reference: 0.04 s + U(-0.01, +0.01), floored at 0
  double mean_s = 0.04;
  double jitter_s = 0.01;               // uniform half-width, or normal standard deviation
};

struct ChannelConfig {
  LossConfig loss = IdealLoss{};
  DelayConfig delay{};
  std::vector<std::string> protected_categories{"collision_intent"};
};

std::string model_name(const LossConfig& c);    // "ideal", "bernoulli", ...
std::string level_label(const LossConfig& c);   // reference's comm_level label: "1.0", "0.25", ...

// ---- models ----
class LossModel {
 public:
  virtual ~LossModel() = default;
  // True = deliver. May consume draws from rng, in the reference's pattern for the model.
  virtual bool deliver(const LinkEvent& ev, PyRandom& rng) = 0;
};

class DelayModel {
 public:
  virtual ~DelayModel() = default;
  virtual double delay(const LinkEvent& ev, PyRandom& rng) = 0;
};

// A fresh model per trial (models may keep per-link state).
std::unique_ptr<LossModel> make_loss_model(const LossConfig& cfg, int robot_count);
std::unique_ptr<DelayModel> make_delay_model(const DelayConfig& cfg);

// What the bus asks: protected? delivered? with which delay?
class Channel {
 public:
  Channel(const ChannelConfig& cfg, int robot_count);
  bool is_protected(int category) const { return protected_[size_t(category)]; }
  // Decision for a non-protected message; protected messages skip it (no draw).
  bool deliver(const LinkEvent& ev, PyRandom& rng) { return loss_->deliver(ev, rng); }
  double delay(const LinkEvent& ev, PyRandom& rng) { return delay_->delay(ev, rng); }

 private:
  std::vector<bool> protected_;
  std::unique_ptr<LossModel> loss_;
  std::unique_ptr<DelayModel> delay_;
};

}  // namespace mrtb::netem
