#include "mrtb/description/channel_yaml.hpp"

#include <cmath>
#include <filesystem>
#include <set>

#include "mrtb/core/format.hpp"
#include "mrtb/sim/tables.hpp"

namespace mrtb {

namespace {
namespace fs = std::filesystem;
using yamlx::Ctx;

const char* const kModels =
    "ideal, bernoulli, gilbert_elliott (alias gilbert_elliot), rayleigh_style, link_matrix, "
    "schedule, replay";

double prob(const Ctx& ctx, const YAML::Node& n, const std::string& path, const std::string& key, double def,
            bool required = false) {
  double v = required ? ctx.require<double>(n, path, key) : ctx.get<double>(n, path, key, def);
  ctx.check_range(v, 0.0, 1.0, Ctx::join(path, key));
  return v;
}

int robot_id(const Ctx& ctx, const YAML::Node& v, const std::string& key, int robots) {
  int r = ctx.as<int>(v, key);
  if (r < 0 || r >= robots)
    ctx.fail(key, "robot " + std::to_string(r) + " does not exist (robots are 0.." + std::to_string(robots - 1) + ")");
  return r;
}
int robot_key(const Ctx& ctx, const YAML::Node& n, const std::string& path, const std::string& key, int robots) {
  if (!n[key]) ctx.fail(Ctx::join(path, key), "is required");
  return robot_id(ctx, n[key], Ctx::join(path, key), robots);
}

// The model-specific keys of a base model (no schedule / replay). Adds the keys it reads to `keys`.
netem::BaseLossConfig parse_base(const Ctx& ctx, const YAML::Node& n, const std::string& path, const std::string& model,
                                 int robots, std::set<std::string>& keys) {
  if (model == "ideal") return netem::IdealLoss{};
  if (model == "bernoulli") {
    keys.insert("p");
    return netem::BernoulliLoss{prob(ctx, n, path, "p", 0.0, true)};
  }
  if (model == "gilbert_elliott" || model == "gilbert_elliot") {
    netem::GilbertElliottLoss g;
    keys.insert("form");
    const std::string form = ctx.get<std::string>(n, path, "form", "reference");
    if (form == "reference") {
      keys.insert({"p_gg", "p_bb", "initial_good"});
      g.form = netem::GeForm::Reference;
      g.p_gg = prob(ctx, n, path, "p_gg", 0.90);
      g.p_bb = prob(ctx, n, path, "p_bb", 1.0 - g.p_gg);
      g.initial_good = prob(ctx, n, path, "initial_good", 0.90);
    } else if (form == "netem") {
      keys.insert({"p", "r", "one_minus_h", "one_minus_k"});
      g.form = netem::GeForm::Netem;
      g.p = prob(ctx, n, path, "p", 0.0, true);
      g.r = prob(ctx, n, path, "r", 1.0 - g.p);
      g.one_minus_h = prob(ctx, n, path, "one_minus_h", 1.0);
      g.one_minus_k = prob(ctx, n, path, "one_minus_k", 0.0);
    } else {
      ctx.fail(Ctx::join(path, "form"), "must be reference or netem (got '" + form + "')");
    }
    return g;
  }
  if (model == "rayleigh_style") {
    keys.insert({"sensitivity_dbm", "tx_dbm", "pl_ref_db", "exponent", "d_ref_m", "cell_m"});
    netem::RayleighLoss r;
    r.sensitivity_dbm = ctx.get<double>(n, path, "sensitivity_dbm", r.sensitivity_dbm);
    r.tx_dbm = ctx.get<double>(n, path, "tx_dbm", r.tx_dbm);
    r.pl_ref_db = ctx.get<double>(n, path, "pl_ref_db", r.pl_ref_db);
    r.exponent = ctx.get<double>(n, path, "exponent", r.exponent);
    r.d_ref_m = ctx.get<double>(n, path, "d_ref_m", r.d_ref_m);
    r.cell_m = ctx.get<double>(n, path, "cell_m", r.cell_m);
    ctx.check_min(r.exponent, 0.0, Ctx::join(path, "exponent"));
    if (!(r.d_ref_m > 0)) ctx.fail(Ctx::join(path, "d_ref_m"), "must be > 0");
    if (!(r.cell_m > 0)) ctx.fail(Ctx::join(path, "cell_m"), "must be > 0");
    for (double v : {r.sensitivity_dbm, r.tx_dbm, r.pl_ref_db})
      if (!std::isfinite(v)) ctx.fail(path, "rayleigh_style parameters must be finite");
    return r;
  }
  if (model == "link_matrix") {
    keys.insert({"default_p", "links"});
    netem::LinkMatrixLoss m;
    m.default_p = prob(ctx, n, path, "default_p", 0.0);
    if (auto l = n["links"]) {
      const std::string lp = Ctx::join(path, "links");
      if (!l.IsSequence()) ctx.fail(lp, "must be a list of {from, to, p[, both]}");
      for (size_t i = 0; i < l.size(); ++i) {
        const std::string ep = lp + "[" + std::to_string(i) + "]";
        auto e = l[i];
        ctx.only_keys(e, ep, {"from", "to", "p", "both"});
        netem::LinkMatrixLoss::Entry en;
        en.from = robot_key(ctx, e, ep, "from", robots);
        en.to = robot_key(ctx, e, ep, "to", robots);
        if (en.from == en.to) ctx.fail(Ctx::join(ep, "to"), "a link joins two different robots");
        en.p = prob(ctx, e, ep, "p", 0.0, true);
        m.links.push_back(en);
        if (ctx.get<bool>(e, ep, "both", false)) m.links.push_back({en.to, en.from, en.p});
      }
    }
    return m;
  }
  ctx.fail(Ctx::join(path, "model"), "unknown loss model '" + model + "' (known: " + std::string(kModels) + ")");
}

netem::ScheduleLoss parse_schedule(const Ctx& ctx, const YAML::Node& n, const std::string& path, int robots) {
  netem::ScheduleLoss s;
  const std::string bp = Ctx::join(path, "base");
  if (auto b = n["base"]) {
    if (!b.IsMap()) ctx.fail(bp, "must be a mapping {model: NAME, ...}");
    const std::string bm = ctx.get<std::string>(b, bp, "model", "ideal");
    if (bm == "schedule" || bm == "replay")
      ctx.fail(Ctx::join(bp, "model"), "a schedule's base must be a plain model (not '" + bm + "')");
    std::set<std::string> keys{"model"};
    s.base = std::make_shared<netem::BaseLossConfig>(parse_base(ctx, b, bp, bm, robots, keys));
    ctx.only_keys(b, bp, keys);
  }
  const std::string ep = Ctx::join(path, "events");
  auto ev = n["events"];
  if (!ev) ctx.fail(ep, "is required (a list of {at, action, ...})");
  if (!ev.IsSequence()) ctx.fail(ep, "must be a list of {at, action, ...}");
  double prev = 0.0;
  for (size_t i = 0; i < ev.size(); ++i) {
    const std::string p = ep + "[" + std::to_string(i) + "]";
    auto e = ev[i];
    if (!e.IsMap()) ctx.fail(p, "must be a mapping {at, action, ...}");
    netem::ScheduleEvent x;
    x.at = ctx.require<double>(e, p, "at");
    ctx.check_min(x.at, 0.0, Ctx::join(p, "at"));
    if (i > 0 && x.at < prev)
      ctx.fail(Ctx::join(p, "at"), "schedule out of time order: " + Ctx::num(x.at) + " comes after " + Ctx::num(prev));
    prev = x.at;
    const std::string action = ctx.require<std::string>(e, p, "action");
    if (action == "set_link") {
      ctx.only_keys(e, p, {"at", "action", "from", "to", "p", "both"});
      x.kind = netem::ScheduleEvent::Kind::SetLink;
      x.from = robot_key(ctx, e, p, "from", robots);
      x.to = robot_key(ctx, e, p, "to", robots);
      if (x.from == x.to) ctx.fail(Ctx::join(p, "to"), "a link joins two different robots");
      x.p = prob(ctx, e, p, "p", 0.0, true);
      x.both = ctx.get<bool>(e, p, "both", false);
    } else if (action == "partition") {
      ctx.only_keys(e, p, {"at", "action", "robots"});
      x.kind = netem::ScheduleEvent::Kind::Partition;
      auto g = e["robots"];
      const std::string gp = Ctx::join(p, "robots");
      if (!g) ctx.fail(gp, "is required (the robots cut from the rest)");
      if (!g.IsSequence() || g.size() == 0) ctx.fail(gp, "must be a non-empty list of robot ids");
      std::set<int> seen;
      for (auto r : g) {
        int id = robot_id(ctx, r, gp, robots);
        if (!seen.insert(id).second) ctx.fail(gp, "robot " + std::to_string(id) + " listed twice");
        x.robots.push_back(id);
      }
      if (int(seen.size()) == robots) ctx.fail(gp, "names every robot: nothing is left to cut them from");
    } else if (action == "blackout") {
      ctx.only_keys(e, p, {"at", "action", "robot", "until", "duration"});
      x.kind = netem::ScheduleEvent::Kind::Blackout;
      x.robot = robot_key(ctx, e, p, "robot", robots);
      auto u = ctx.get_opt<double>(e, p, "until");
      auto d = ctx.get_opt<double>(e, p, "duration");
      if (u && d) ctx.fail(Ctx::join(p, "duration"), "give until or duration, not both");
      if (!u && !d) ctx.fail(Ctx::join(p, "until"), "is required (or duration)");
      x.until = u ? *u : x.at + *d;
      if (!(x.until > x.at)) ctx.fail(Ctx::join(p, u ? "until" : "duration"), "the blackout must end after it starts");
    } else if (action == "heal") {
      ctx.only_keys(e, p, {"at", "action"});
      x.kind = netem::ScheduleEvent::Kind::Heal;
    } else {
      ctx.fail(Ctx::join(p, "action"), "must be set_link, partition, blackout or heal (got '" + action + "')");
    }
    s.events.push_back(std::move(x));
  }
  return s;
}

// A drop_trace.csv written by `channel: {trace: true}`.
std::shared_ptr<const netem::ReplayTrace> load_trace(const Ctx& ctx, const std::string& key, const std::string& file,
                                                     int robots) {
  auto t = std::make_shared<netem::ReplayTrace>();
  t->file = file;
  Table tab;
  try {
    tab = Table::read_csv(file);
  } catch (const std::exception& e) {
    ctx.fail(key, e.what());
  }
  for (const char* col : {"trial_id", "sender_id", "receiver_id", "msg_seq", "fate", "delay_s", "stream_draws"})
    if (std::find(tab.columns().begin(), tab.columns().end(), col) == tab.columns().end())
      ctx.fail(key, file + ": not a drop trace (no column '" + col + "')");
  for (size_t i = 0; i < tab.size(); ++i) {
    const std::string where = file + ":" + std::to_string(i + 2) + ": ";
    netem::TraceRecord r;
    try {
      size_t pos;
      auto num_i = [&](const char* col) {
        std::string v = tab.get(i, col);
        long x = std::stol(v, &pos);
        if (pos != v.size()) throw std::invalid_argument(col);
        return x;
      };
      auto num_d = [&](const char* col) {
        std::string v = tab.get(i, col);
        double x = std::stod(v, &pos);
        if (pos != v.size()) throw std::invalid_argument(col);
        return x;
      };
      r.trial_id = int(num_i("trial_id"));
      r.sender = int(num_i("sender_id"));
      r.receiver = int(num_i("receiver_id"));
      r.msg_seq = uint32_t(num_i("msg_seq"));
      r.stream_draws = uint32_t(num_i("stream_draws"));
      r.delay = num_d("delay_s");
      if (!tab.get(i, "time_s").empty()) r.time = num_d("time_s");
    } catch (const std::exception&) {
      ctx.fail(key, where + "bad number");
    }
    const std::string fate = tab.get(i, "fate");
    if (fate == "delivered")
      r.delivered = true;
    else if (fate == "dropped")
      r.delivered = false;
    else
      ctx.fail(key, where + "fate must be delivered or dropped (got '" + fate + "')");
    r.is_protected = tab.get(i, "protected") == "True";
    r.category = netem::category_index(tab.get(i, "category"));
    if (r.sender < 0 || r.sender >= robots || r.receiver < 0 || r.receiver >= robots || r.sender == r.receiver)
      ctx.fail(key, where + "link " + std::to_string(r.sender) + "->" + std::to_string(r.receiver) +
                        " names a robot that does not exist in this run (" + std::to_string(robots) + " robots)");
    if (r.delay < 0) ctx.fail(key, where + "negative delay");
    t->records.push_back(r);
  }
  t->sort();
  try {
    t->check_unique();
  } catch (const std::exception& e) {
    ctx.fail(key, file + ": " + e.what());
  }
  return t;
}

const char* form_name(netem::GeForm f) { return f == netem::GeForm::Reference ? "reference" : "netem"; }

void emit_base(YAML::Emitter& out, const netem::BaseLossConfig& b) {
  out << YAML::Key << "model" << YAML::Value << netem::model_name(b);
  if (auto* m = std::get_if<netem::BernoulliLoss>(&b)) out << YAML::Key << "p" << YAML::Value << py_repr(m->p);
  if (auto* g = std::get_if<netem::GilbertElliottLoss>(&b)) {
    out << YAML::Key << "form" << YAML::Value << form_name(g->form);
    if (g->form == netem::GeForm::Reference) {
      out << YAML::Key << "p_gg" << YAML::Value << py_repr(g->p_gg);
      out << YAML::Key << "p_bb" << YAML::Value << py_repr(g->p_bb);
      out << YAML::Key << "initial_good" << YAML::Value << py_repr(g->initial_good);
    } else {
      out << YAML::Key << "p" << YAML::Value << py_repr(g->p);
      out << YAML::Key << "r" << YAML::Value << py_repr(g->r);
      out << YAML::Key << "one_minus_h" << YAML::Value << py_repr(g->one_minus_h);
      out << YAML::Key << "one_minus_k" << YAML::Value << py_repr(g->one_minus_k);
    }
  }
  if (auto* r = std::get_if<netem::RayleighLoss>(&b)) {
    out << YAML::Key << "sensitivity_dbm" << YAML::Value << py_repr(r->sensitivity_dbm);
    out << YAML::Key << "tx_dbm" << YAML::Value << py_repr(r->tx_dbm);
    out << YAML::Key << "pl_ref_db" << YAML::Value << py_repr(r->pl_ref_db);
    out << YAML::Key << "exponent" << YAML::Value << py_repr(r->exponent);
    out << YAML::Key << "d_ref_m" << YAML::Value << py_repr(r->d_ref_m);
    out << YAML::Key << "cell_m" << YAML::Value << py_repr(r->cell_m);
  }
  if (auto* m = std::get_if<netem::LinkMatrixLoss>(&b)) {
    out << YAML::Key << "default_p" << YAML::Value << py_repr(m->default_p);
    out << YAML::Key << "links" << YAML::Value << YAML::BeginSeq;
    for (auto& e : m->links)
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "from" << YAML::Value << e.from << YAML::Key << "to"
          << YAML::Value << e.to << YAML::Key << "p" << YAML::Value << py_repr(e.p) << YAML::EndMap;
    out << YAML::EndSeq;
  }
}
}  // namespace

netem::ChannelConfig parse_channel(const yamlx::Ctx& ctx, const YAML::Node& n, const std::string& path,
                                   int robot_count) {
  netem::ChannelConfig c;
  if (!n) return c;
  if (!n.IsMap()) ctx.fail(path, "must be a mapping {model: NAME, ...}");
  const std::string model = ctx.get<std::string>(n, path, "model", "ideal");
  std::set<std::string> keys{"model", "delay", "protected", "decisions", "trace", "rate"};
  if (model == "schedule") {
    keys.insert({"base", "events"});
    c.loss = parse_schedule(ctx, n, path, robot_count);
  } else if (model == "replay") {
    keys.insert({"trace_file", "missing"});
    const std::string tf = ctx.require<std::string>(n, path, "trace_file");
    fs::path tp(tf);
    if (!tp.is_absolute()) {
      fs::path base = fs::path(ctx.file()).parent_path();
      tp = (base.empty() ? fs::path(".") : base) / tp;
    }
    tp = tp.lexically_normal();
    netem::ReplayLoss r;
    const std::string miss = ctx.get<std::string>(n, path, "missing", "error");
    if (miss == "error")
      r.missing = netem::ReplayMissing::Error;
    else if (miss == "deliver")
      r.missing = netem::ReplayMissing::Deliver;
    else if (miss == "drop")
      r.missing = netem::ReplayMissing::Drop;
    else
      ctx.fail(Ctx::join(path, "missing"), "must be error, deliver or drop (got '" + miss + "')");
    if (!fs::exists(tp)) ctx.fail(Ctx::join(path, "trace_file"), "file not found: " + tp.string());
    r.trace = load_trace(ctx, Ctx::join(path, "trace_file"), tp.string(), robot_count);
    c.loss = r;
  } else {
    c.loss = netem::to_loss(parse_base(ctx, n, path, model, robot_count, keys));
  }
  ctx.only_keys(n, path, keys);
  {
    const std::string d = ctx.get<std::string>(n, path, "decisions", "sequenced");
    if (d == "sequenced")
      c.decisions = netem::DecisionSource::Sequenced;
    else if (d == "local")
      c.decisions = netem::DecisionSource::Local;
    else
      ctx.fail(Ctx::join(path, "decisions"), "must be sequenced or local (got '" + d + "')");
  }
  c.trace = ctx.get<bool>(n, path, "trace", false);
  if (auto d = n["delay"]) {
    const std::string dp = yamlx::Ctx::join(path, "delay");
    ctx.only_keys(d, dp, {"kind", "mean_s", "jitter_s"});
    std::string kind = ctx.get<std::string>(d, dp, "kind", "uniform");
    if (kind == "fixed")
      c.delay.kind = netem::DelayKind::Fixed;
    else if (kind == "uniform")
      c.delay.kind = netem::DelayKind::Uniform;
    else if (kind == "normal")
      c.delay.kind = netem::DelayKind::Normal;
    else
      ctx.fail(yamlx::Ctx::join(dp, "kind"), "must be fixed, uniform or normal (got '" + kind + "')");
    c.delay.mean_s = ctx.get<double>(d, dp, "mean_s", c.delay.mean_s);
    c.delay.jitter_s = ctx.get<double>(d, dp, "jitter_s", c.delay.jitter_s);
    ctx.check_min(c.delay.mean_s, 0.0, yamlx::Ctx::join(dp, "mean_s"));
    ctx.check_min(c.delay.jitter_s, 0.0, yamlx::Ctx::join(dp, "jitter_s"));
  }
  if (auto r = n["rate"]) {
    const std::string rp = yamlx::Ctx::join(path, "rate");
    if (!r.IsMap()) ctx.fail(rp, "must be a mapping {bytes_per_s: RATE, queue_limit: MESSAGES}");
    ctx.only_keys(r, rp, {"bytes_per_s", "queue_limit"});
    c.rate.bytes_per_s = ctx.require<double>(r, rp, "bytes_per_s");
    if (!(c.rate.bytes_per_s > 0.0) || !std::isfinite(c.rate.bytes_per_s))
      ctx.fail(yamlx::Ctx::join(rp, "bytes_per_s"), "must be a positive number of bytes per second");
    c.rate.queue_limit = ctx.get<int>(r, rp, "queue_limit", c.rate.queue_limit);
    if (c.rate.queue_limit < 1) ctx.fail(yamlx::Ctx::join(rp, "queue_limit"), "must be >= 1 (messages)");
  }
  if (auto p = n["protected"]) {
    const std::string pp = yamlx::Ctx::join(path, "protected");
    if (!p.IsSequence()) ctx.fail(pp, "must be a list of message categories");
    c.protected_categories.clear();
    for (auto e : p) {
      std::string s = ctx.as<std::string>(e, pp);
      if (netem::category_index(s) < 0)
        ctx.fail(pp, "unknown message category '" + s +
                         "' (known: state, collision_intent, acbba_entry, pi_entry, pi_clear_path, hipc_entry)");
      c.protected_categories.push_back(s);
    }
  }
  return c;
}

void emit_channel(YAML::Emitter& out, const netem::ChannelConfig& c) {
  out << YAML::BeginMap;
  if (auto* s = std::get_if<netem::ScheduleLoss>(&c.loss)) {
    out << YAML::Key << "model" << YAML::Value << "schedule";
    out << YAML::Key << "base" << YAML::Value << YAML::BeginMap;
    emit_base(out, *s->base);
    out << YAML::EndMap;
    out << YAML::Key << "events" << YAML::Value << YAML::BeginSeq;
    for (auto& e : s->events) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "at" << YAML::Value << py_repr(e.at);
      switch (e.kind) {
        case netem::ScheduleEvent::Kind::SetLink:
          out << YAML::Key << "action" << YAML::Value << "set_link" << YAML::Key << "from" << YAML::Value << e.from
              << YAML::Key << "to" << YAML::Value << e.to << YAML::Key << "p" << YAML::Value << py_repr(e.p)
              << YAML::Key << "both" << YAML::Value << e.both;
          break;
        case netem::ScheduleEvent::Kind::Partition:
          out << YAML::Key << "action" << YAML::Value << "partition" << YAML::Key << "robots" << YAML::Value
              << YAML::Flow << e.robots;
          break;
        case netem::ScheduleEvent::Kind::Blackout:
          out << YAML::Key << "action" << YAML::Value << "blackout" << YAML::Key << "robot" << YAML::Value << e.robot
              << YAML::Key << "until" << YAML::Value << py_repr(e.until);
          break;
        case netem::ScheduleEvent::Kind::Heal: out << YAML::Key << "action" << YAML::Value << "heal"; break;
      }
      out << YAML::EndMap;
    }
    out << YAML::EndSeq;
  } else if (auto* r = std::get_if<netem::ReplayLoss>(&c.loss)) {
    out << YAML::Key << "model" << YAML::Value << "replay";
    out << YAML::Key << "trace_file" << YAML::Value
        << (r->trace ? fs::absolute(r->trace->file).lexically_normal().string() : std::string());
    out << YAML::Key << "missing" << YAML::Value
        << (r->missing == netem::ReplayMissing::Error     ? "error"
            : r->missing == netem::ReplayMissing::Deliver ? "deliver"
                                                          : "drop");
  } else {
    emit_base(out, netem::to_base(c.loss));
  }
  out << YAML::Key << "decisions" << YAML::Value << netem::decisions_name(c.decisions);
  out << YAML::Key << "trace" << YAML::Value << c.trace;
  out << YAML::Key << "delay" << YAML::Value << YAML::BeginMap;
  const char* kind = c.delay.kind == netem::DelayKind::Fixed     ? "fixed"
                     : c.delay.kind == netem::DelayKind::Uniform ? "uniform"
                                                                 : "normal";
  out << YAML::Key << "kind" << YAML::Value << kind;
  out << YAML::Key << "mean_s" << YAML::Value << py_repr(c.delay.mean_s);
  out << YAML::Key << "jitter_s" << YAML::Value << py_repr(c.delay.jitter_s);
  out << YAML::EndMap;
  out << YAML::Key << "protected" << YAML::Value << YAML::Flow << c.protected_categories;
  if (c.rate.enabled())  // written only when configured: configs without it dump as before
    out << YAML::Key << "rate" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "bytes_per_s"
        << YAML::Value << py_repr(c.rate.bytes_per_s) << YAML::Key << "queue_limit" << YAML::Value << c.rate.queue_limit
        << YAML::EndMap;
  out << YAML::EndMap;
}

std::string channel_label(const netem::ChannelConfig& c) {
  std::string out = std::holds_alternative<netem::IdealLoss>(c.loss)
                        ? std::string("ideal")
                        : netem::model_name(c.loss) + "_" + netem::level_label(c.loss);
  if (c.rate.enabled()) out.append("_rate_").append(py_repr(c.rate.bytes_per_s));
  return out;
}

}  // namespace mrtb
