#include "mrtb/orchestrator/channel_yaml.hpp"

#include "mrtb/world/format.hpp"

namespace mrtb {

netem::ChannelConfig parse_channel(const yamlx::Ctx& ctx, const YAML::Node& n, const std::string& path,
                                   int /*robot_count*/) {
  netem::ChannelConfig c;
  if (!n) return c;
  const std::string model = ctx.get<std::string>(n, path, "model", "ideal");
  std::set<std::string> keys{"model", "delay", "protected"};
  if (model == "ideal") {
    c.loss = netem::IdealLoss{};
  } else if (model == "bernoulli") {
    keys.insert("p");
    netem::BernoulliLoss b;
    b.p = ctx.require<double>(n, path, "p");
    ctx.check_range(b.p, 0.0, 1.0, yamlx::Ctx::join(path, "p"));
    c.loss = b;
  } else {
    ctx.fail(yamlx::Ctx::join(path, "model"), "unknown loss model '" + model + "' (known: ideal, bernoulli)");
  }
  ctx.only_keys(n, path, keys);
  if (auto d = n["delay"]) {
    const std::string dp = yamlx::Ctx::join(path, "delay");
    ctx.only_keys(d, dp, {"kind", "mean_s", "jitter_s"});
    std::string kind = ctx.get<std::string>(d, dp, "kind", "uniform");
    if (kind == "fixed") c.delay.kind = netem::DelayKind::Fixed;
    else if (kind == "uniform") c.delay.kind = netem::DelayKind::Uniform;
    else if (kind == "normal") c.delay.kind = netem::DelayKind::Normal;
    else ctx.fail(yamlx::Ctx::join(dp, "kind"), "must be fixed, uniform or normal (got '" + kind + "')");
    c.delay.mean_s = ctx.get<double>(d, dp, "mean_s", c.delay.mean_s);
    c.delay.jitter_s = ctx.get<double>(d, dp, "jitter_s", c.delay.jitter_s);
    ctx.check_min(c.delay.mean_s, 0.0, yamlx::Ctx::join(dp, "mean_s"));
    ctx.check_min(c.delay.jitter_s, 0.0, yamlx::Ctx::join(dp, "jitter_s"));
  }
  if (auto p = n["protected"]) {
    const std::string pp = yamlx::Ctx::join(path, "protected");
    if (!p.IsSequence()) ctx.fail(pp, "must be a list of message categories");
    c.protected_categories.clear();
    static const std::set<std::string> known{"state", "collision_intent", "acbba_entry", "pi_entry",
                                             "pi_clear_path", "hipc_entry"};
    for (auto e : p) {
      std::string s = ctx.as<std::string>(e, pp);
      if (!known.count(s)) ctx.fail(pp, "unknown message category '" + s + "'");
      c.protected_categories.push_back(s);
    }
  }
  return c;
}

void emit_channel(YAML::Emitter& out, const netem::ChannelConfig& c) {
  out << YAML::BeginMap;
  out << YAML::Key << "model" << YAML::Value << netem::model_name(c.loss);
  if (auto* b = std::get_if<netem::BernoulliLoss>(&c.loss)) out << YAML::Key << "p" << YAML::Value << py_repr(b->p);
  out << YAML::Key << "delay" << YAML::Value << YAML::BeginMap;
  const char* kind = c.delay.kind == netem::DelayKind::Fixed ? "fixed"
                     : c.delay.kind == netem::DelayKind::Uniform ? "uniform" : "normal";
  out << YAML::Key << "kind" << YAML::Value << kind;
  out << YAML::Key << "mean_s" << YAML::Value << py_repr(c.delay.mean_s);
  out << YAML::Key << "jitter_s" << YAML::Value << py_repr(c.delay.jitter_s);
  out << YAML::EndMap;
  out << YAML::Key << "protected" << YAML::Value << YAML::Flow << c.protected_categories;
  out << YAML::EndMap;
}

std::string channel_label(const netem::ChannelConfig& c) {
  if (std::holds_alternative<netem::IdealLoss>(c.loss)) return "ideal";
  return netem::model_name(c.loss) + "_" + netem::level_label(c.loss);
}

}  // namespace mrtb
