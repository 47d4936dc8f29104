#include "mrtb/description/channel_yaml.hpp"

#include <cmath>
#include <filesystem>
#include <set>

#include "mrtb/core/format.hpp"
#include "mrtb/description/archive.hpp"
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

// Reads the fields of `x`'s field list from mapping `n` (the channel's, whose keys are checked by the
// caller against `keys`, to which the list's keys are added).
template <class T>
void read_fields(const Ctx& ctx, const YAML::Node& n, const std::string& path, T& x, std::set<std::string>& keys) {
  const auto k = archive::section_keys([&](auto* a) { x.Serialize(a); });
  keys.insert(k.begin(), k.end());
  archive::YamlLoader loader(ctx, n, path);
  x.Serialize(&loader);
}

void require(const Ctx& ctx, const YAML::Node& n, const std::string& path, const char* key) {
  if (!n[key]) ctx.fail(n, Ctx::join(path, key), "is required");
}

// The model-specific keys of a base model (no schedule / replay). Adds the keys it reads to `keys`.
netem::BaseLossConfig parse_base(const Ctx& ctx, const YAML::Node& n, const std::string& path, const std::string& model,
                                 int robots, std::set<std::string>& keys) {
  if (model == "ideal") return netem::IdealLoss{};
  if (model == "bernoulli") {
    require(ctx, n, path, "p");
    netem::BernoulliLoss b;
    read_fields(ctx, n, path, b, keys);
    return b;
  }
  if (model == "gilbert_elliott" || model == "gilbert_elliot") {
    netem::GilbertElliottLoss g;
    archive::YamlLoader form(ctx, n, path);  // the form decides the rest of the list
    form.Visit(NameValue<netem::GeForm>{"form", &g.form});
    keys.insert("form");
    if (g.form == netem::GeForm::Netem) require(ctx, n, path, "p");
    read_fields(ctx, n, path, g, keys);
    if (!n["p_bb"]) g.p_bb = 1.0 - g.p_gg;
    if (!n["r"]) g.r = 1.0 - g.p;
    return g;
  }
  if (model == "rayleigh_style") {
    netem::RayleighLoss r;
    read_fields(ctx, n, path, r, keys);
    for (double v : {r.sensitivity_dbm, r.tx_dbm, r.pl_ref_db})
      if (!std::isfinite(v)) ctx.fail(path, "rayleigh_style parameters must be finite");
    return r;
  }
  if (model == "link_matrix") {
    keys.insert("links");
    netem::LinkMatrixLoss m;
    read_fields(ctx, n, path, m, keys);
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

// Writes the fields of `x`'s field list into the open mapping of `out`.
template <class T>
void write_fields(YAML::Emitter& out, const T& x0) {
  T x = x0;
  archive::YamlDumper d(out);
  x.Serialize(&d);
}

void emit_base(YAML::Emitter& out, const netem::BaseLossConfig& b) {
  out << YAML::Key << "model" << YAML::Value << netem::model_name(b);
  if (auto* m = std::get_if<netem::BernoulliLoss>(&b)) write_fields(out, *m);
  if (auto* g = std::get_if<netem::GilbertElliottLoss>(&b)) write_fields(out, *g);
  if (auto* r = std::get_if<netem::RayleighLoss>(&b)) write_fields(out, *r);
  if (auto* m = std::get_if<netem::LinkMatrixLoss>(&b)) {
    write_fields(out, *m);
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
  std::set<std::string> keys{"model", "delay", "protected", "rate"};
  if (model == "schedule") {
    keys.insert({"base", "events"});
    c.loss = parse_schedule(ctx, n, path, robot_count);
  } else if (model == "replay") {
    keys.insert("trace_file");
    const std::string tf = ctx.require<std::string>(n, path, "trace_file");
    fs::path tp(tf);
    if (!tp.is_absolute()) {
      fs::path base = fs::path(ctx.file()).parent_path();
      tp = (base.empty() ? fs::path(".") : base) / tp;
    }
    tp = tp.lexically_normal();
    netem::ReplayLoss r;
    read_fields(ctx, n, path, r, keys);
    if (!fs::exists(tp)) ctx.fail(Ctx::join(path, "trace_file"), "file not found: " + tp.string());
    r.trace = load_trace(ctx, Ctx::join(path, "trace_file"), tp.string(), robot_count);
    c.loss = r;
  } else {
    c.loss = netem::to_loss(parse_base(ctx, n, path, model, robot_count, keys));
  }
  read_fields(ctx, n, path, c, keys);
  ctx.only_keys(n, path, keys);
  if (auto d = n["delay"])
    archive::load_section(ctx, d, Ctx::join(path, "delay"), [&](auto* a) { c.delay.Serialize(a); });
  if (auto r = n["rate"]) {
    const std::string rp = yamlx::Ctx::join(path, "rate");
    if (!r.IsMap()) ctx.fail(rp, "must be a mapping {bytes_per_s: RATE, queue_limit: MESSAGES}");
    require(ctx, r, rp, "bytes_per_s");
    archive::load_section(ctx, r, rp, [&](auto* a) { c.rate.Serialize(a); });
    if (!std::isfinite(c.rate.bytes_per_s))
      ctx.fail(yamlx::Ctx::join(rp, "bytes_per_s"), "must be a positive number of bytes per second");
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
    write_fields(out, *r);
  } else {
    emit_base(out, netem::to_base(c.loss));
  }
  write_fields(out, c);
  out << YAML::Key << "delay" << YAML::Value << YAML::BeginMap;
  write_fields(out, c.delay);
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
