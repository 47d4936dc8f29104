#include "mrtb/netem/channel.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace mrtb::netem {

namespace {
// Category names in mrtb::Category order (netem does not depend on the agents library).
const char* const kCategoryNames[] = {"state", "collision_intent", "acbba_entry",
                                      "pi_entry", "pi_clear_path", "hipc_entry"};
constexpr int kCategories = 6;

std::string py_float(double v) {
  // Python's repr for the simple levels used as labels (shortest round trip).
  char buf[64];
  for (int prec = 1; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  std::string s = buf;
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";
  return s;
}

class Ideal final : public LossModel {
 public:
  bool deliver(const LinkEvent&, PyRandom&) override { return true; }
};

class Bernoulli final : public LossModel {
 public:
  explicit Bernoulli(double p) : p_(p) {}
  bool deliver(const LinkEvent&, PyRandom& rng) override { return rng.random() >= p_; }

 private:
  double p_;
};

class FixedDelay final : public DelayModel {
 public:
  explicit FixedDelay(double d) : d_(d) {}
  double delay(const LinkEvent&, PyRandom&) override { return std::max(0.0, d_); }

 private:
  double d_;
};

// Reference: max(0, mean + uniform(-j, j)); the draw happens only when j != 0.
class UniformDelay final : public DelayModel {
 public:
  UniformDelay(double mean, double j) : mean_(mean), j_(j) {}
  double delay(const LinkEvent&, PyRandom& rng) override {
    double d = mean_;
    if (j_ != 0.0) d = mean_ + rng.uniform(-j_, j_);
    return std::max(0.0, d);
  }

 private:
  double mean_, j_;
};

// Normal jitter by Box-Muller on two draws (not a reference model).
class NormalDelay final : public DelayModel {
 public:
  NormalDelay(double mean, double sd) : mean_(mean), sd_(sd) {}
  double delay(const LinkEvent&, PyRandom& rng) override {
    if (sd_ == 0.0) return std::max(0.0, mean_);
    double u1 = rng.random(), u2 = rng.random();
    double z = std::sqrt(-2.0 * std::log(1.0 - u1)) * std::cos(2.0 * M_PI * u2);
    return std::max(0.0, mean_ + sd_ * z);
  }

 private:
  double mean_, sd_;
};
}  // namespace

std::string model_name(const LossConfig& c) {
  return std::visit(
      [](auto&& m) -> std::string {
        using T = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<T, IdealLoss>) return "ideal";
        else return "bernoulli";
      },
      c);
}

std::string level_label(const LossConfig& c) {
  return std::visit(
      [](auto&& m) -> std::string {
        using T = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<T, IdealLoss>) return "1.0";
        else return py_float(m.p);
      },
      c);
}

std::unique_ptr<LossModel> make_loss_model(const LossConfig& cfg, int /*robot_count*/) {
  return std::visit(
      [](auto&& m) -> std::unique_ptr<LossModel> {
        using T = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<T, IdealLoss>) return std::make_unique<Ideal>();
        else return std::make_unique<Bernoulli>(m.p);
      },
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

Channel::Channel(const ChannelConfig& cfg, int robot_count)
    : protected_(kCategories, false), loss_(make_loss_model(cfg.loss, robot_count)),
      delay_(make_delay_model(cfg.delay)) {
  for (auto& name : cfg.protected_categories) {
    auto it = std::find_if(std::begin(kCategoryNames), std::end(kCategoryNames),
                           [&](const char* n) { return name == n; });
    if (it == std::end(kCategoryNames))
      throw std::invalid_argument("unknown message category '" + name + "'");
    protected_[size_t(it - std::begin(kCategoryNames))] = true;
  }
}

}  // namespace mrtb::netem
