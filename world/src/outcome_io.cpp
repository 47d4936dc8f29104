#include "mrtb/world/outcome_io.hpp"

#include <yaml-cpp/yaml.h>

#include <sstream>
#include <stdexcept>

#include "mrtb/description/text_forms.hpp"

namespace mrtb::dds {

namespace {
TrialStatus status_from(const std::string& s) {
  for (auto st : {TrialStatus::Completed, TrialStatus::EventCap, TrialStatus::Stagnation, TrialStatus::Error})
    if (s == status_name(st)) return st;
  throw std::runtime_error("outcome: unknown status '" + s + "'");
}
void longs(YAML::Emitter& o, const char* k, const std::vector<long>& v) {
  o << YAML::Key << k << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (long x : v) o << x;
  o << YAML::EndSeq;
}
std::vector<long> read_longs(const YAML::Node& n, const char* k) {
  if (!n[k]) throw std::runtime_error(std::string("outcome: missing bus.") + k);
  return n[k].as<std::vector<long>>();
}

#define MRTB_BUS_SCALARS(X)                                                                                 \
  X(sent_total)                                                                                             \
  X(delivered_total) X(dropped_total) X(protected_sent) X(unprotected_sent) X(core_sent) X(allocation_sent) \
      X(protected_delivered) X(unprotected_delivered)
#define MRTB_BUS_VECTORS(X)                                                                                        \
  X(sent_by_robot)                                                                                                 \
  X(core_sent_by_robot) X(allocation_sent_by_robot) X(delivered_to) X(dropped_to) X(sent_by_category) X(link_sent) \
      X(link_delivered) X(link_dropped) X(link_bytes) X(link_queue_dropped) X(link_rate_delay_us)
#define MRTB_SHELL_INTS(X)                                                                        \
  X(steps_total)                                                                                  \
  X(task_cell_replans) X(path_replans) X(collision_prevention_events) X(blocked_task_quarantines) \
      X(maximum_quarantine_level) X(stall_recovery_count) X(messages_ignored)
}  // namespace

std::string outcome_to_yaml(const TrialOutcome& o, const TruthLog& log) {
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "status" << YAML::Value << status_name(o.status);
  e << YAML::Key << "error" << YAML::Value << YAML::DoubleQuoted << o.error;
  e << YAML::Key << "events" << YAML::Value << o.events;
  e << YAML::Key << "clock" << YAML::Value << hexd(o.clock);
  e << YAML::Key << "algorithm" << YAML::Value << YAML::DoubleQuoted << o.algorithm;
  e << YAML::Key << "rng_draws" << YAML::Value << o.rng_draws;
  e << YAML::Key << "collisions" << YAML::Value << o.collisions;
  e << YAML::Key << "bus" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "robots" << YAML::Value << o.bus.robots;
#define X(f) e << YAML::Key << #f << YAML::Value << o.bus.f;
  MRTB_BUS_SCALARS(X)
#undef X
#define X(f) longs(e, #f, o.bus.f);
  MRTB_BUS_VECTORS(X)
#undef X
  e << YAML::EndMap;
  e << YAML::Key << "shell" << YAML::Value << YAML::BeginSeq;
  for (auto& c : o.shell) {
    e << YAML::Flow << YAML::BeginMap;
#define X(f) e << YAML::Key << #f << YAML::Value << c.f;
    MRTB_SHELL_INTS(X)
#undef X
    e << YAML::Key << "blocked_task_quarantine_time_s" << YAML::Value << hexd(c.blocked_task_quarantine_time_s);
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  // channel trace (channel.trace: true): [trial, time, sender, receiver, seq, category, protected,
  // delivered, delay, stream_draws]
  e << YAML::Key << "channel_trace" << YAML::Value << YAML::BeginSeq;
  for (auto& r : o.channel_trace)
    e << YAML::Flow << YAML::BeginSeq << r.trial_id << hexd(r.time) << r.sender << r.receiver << r.msg_seq << r.category
      << int(r.is_protected) << int(r.delivered) << hexd(r.delay) << r.stream_draws << YAML::EndSeq;
  e << YAML::EndSeq;
  if (o.realtime) {  // real time only: the trial's clock figures (absent in virtual time)
    const auto& f = *o.realtime;
    e << YAML::Key << "realtime" << YAML::Value << YAML::Flow << YAML::BeginMap;
    e << YAML::Key << "scale" << YAML::Value << hexd(f.scale);
    e << YAML::Key << "lateness_p50" << YAML::Value << hexd(f.lateness_p50);
    e << YAML::Key << "lateness_p99" << YAML::Value << hexd(f.lateness_p99);
    e << YAML::Key << "lateness_max" << YAML::Value << hexd(f.lateness_max);
    e << YAML::Key << "lateness_ms_p99" << YAML::Value << hexd(f.lateness_ms_p99);
    e << YAML::Key << "latency_ms_p50" << YAML::Value << hexd(f.latency_ms_p50);
    e << YAML::Key << "latency_ms_p99" << YAML::Value << hexd(f.latency_ms_p99);
    e << YAML::Key << "late_samples" << YAML::Value << f.late_samples;
    e << YAML::Key << "delivered_samples" << YAML::Value << f.delivered_samples;
    e << YAML::Key << "min_interval_s" << YAML::Value << hexd(f.min_interval_s);
    e << YAML::Key << "min_delay_s" << YAML::Value << hexd(f.min_delay_s);
    e << YAML::Key << "delivery_lateness_ms_p99" << YAML::Value << hexd(f.delivery_lateness_ms_p99);
    // per directed link: [sender, receiver, samples, late, lateness_ms p50, p99, max, emulated delay
    // mean, achieved delay mean, max]
    e << YAML::Key << "links" << YAML::Value << YAML::BeginSeq;
    for (const LinkDelivery& l : f.links)
      e << YAML::BeginSeq << l.sender << l.receiver << l.samples << l.late << hexd(l.lateness_ms_p50)
        << hexd(l.lateness_ms_p99) << hexd(l.lateness_ms_max) << hexd(l.emulated_delay_s_mean)
        << hexd(l.achieved_delay_s_mean) << hexd(l.achieved_delay_s_max) << YAML::EndSeq;
    e << YAML::EndSeq;
    e << YAML::EndMap;
  }
  e << YAML::Key << "truth" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "present" << YAML::Value << o.truth.has_value();
  e << YAML::Key << "grid_side" << YAML::Value << log.grid_side;
  e << YAML::Key << "starts" << YAML::Value;
  emit_cells(e, log.starts);
  e << YAML::Key << "targets" << YAML::Value;
  emit_cells(e, log.targets);
  e << YAML::Key << "moves" << YAML::Value << YAML::BeginSeq;
  for (auto& m : log.moves)
    e << YAML::Flow << YAML::BeginSeq << m.rid << m.cell.x << m.cell.y << hexd(m.t) << YAML::EndSeq;
  e << YAML::EndSeq;
  e << YAML::EndMap;
  e << YAML::EndMap;
  if (!e.good()) throw std::runtime_error(std::string("outcome: emit failed: ") + e.GetLastError());
  return std::string(e.c_str()) + "\n";
}

TrialOutcome outcome_from_yaml(const std::string& text) {
  TrialOutcome o;
  try {
    YAML::Node n = YAML::Load(text);
    if (!n || !n.IsMap()) throw std::runtime_error("not a map");
    o.status = status_from(n["status"].as<std::string>());
    o.error = n["error"].as<std::string>();
    o.events = n["events"].as<long>();
    o.clock = parse_hexd(n["clock"].as<std::string>());
    o.algorithm = n["algorithm"].as<std::string>();
    o.rng_draws = n["rng_draws"].as<uint64_t>();
    o.collisions = n["collisions"].as<long>();
    auto b = n["bus"];
    o.bus = BusCounters(b["robots"].as<int>());
#define X(f) o.bus.f = b[#f].as<long>();
    MRTB_BUS_SCALARS(X)
#undef X
#define X(f) o.bus.f = read_longs(b, #f);
    MRTB_BUS_VECTORS(X)
#undef X
    for (auto s : n["shell"]) {
      ShellCounters c;
#define X(f) c.f = s[#f].as<int>();
      MRTB_SHELL_INTS(X)
#undef X
      c.blocked_task_quarantine_time_s = parse_hexd(s["blocked_task_quarantine_time_s"].as<std::string>());
      o.shell.push_back(c);
    }
    for (auto r : n["channel_trace"]) {
      netem::TraceRecord x;
      x.trial_id = r[0].as<int>();
      x.time = parse_hexd(r[1].as<std::string>());
      x.sender = r[2].as<int>();
      x.receiver = r[3].as<int>();
      x.msg_seq = r[4].as<uint32_t>();
      x.category = r[5].as<int>();
      x.is_protected = r[6].as<int>() != 0;
      x.delivered = r[7].as<int>() != 0;
      x.delay = parse_hexd(r[8].as<std::string>());
      x.stream_draws = r[9].as<uint32_t>();
      o.channel_trace.push_back(x);
    }
    if (auto r = n["realtime"]) {
      RealtimeFigures f;
      f.scale = parse_hexd(r["scale"].as<std::string>());
      f.lateness_p50 = parse_hexd(r["lateness_p50"].as<std::string>());
      f.lateness_p99 = parse_hexd(r["lateness_p99"].as<std::string>());
      f.lateness_max = parse_hexd(r["lateness_max"].as<std::string>());
      f.lateness_ms_p99 = parse_hexd(r["lateness_ms_p99"].as<std::string>());
      f.latency_ms_p50 = parse_hexd(r["latency_ms_p50"].as<std::string>());
      f.latency_ms_p99 = parse_hexd(r["latency_ms_p99"].as<std::string>());
      f.late_samples = r["late_samples"].as<long>();
      f.delivered_samples = r["delivered_samples"].as<long>();
      f.min_interval_s = parse_hexd(r["min_interval_s"].as<std::string>());
      f.min_delay_s = parse_hexd(r["min_delay_s"].as<std::string>());
      f.delivery_lateness_ms_p99 = parse_hexd(r["delivery_lateness_ms_p99"].as<std::string>());
      for (auto x : r["links"]) {
        LinkDelivery l;
        l.sender = x[0].as<int>();
        l.receiver = x[1].as<int>();
        l.samples = x[2].as<long>();
        l.late = x[3].as<long>();
        l.lateness_ms_p50 = parse_hexd(x[4].as<std::string>());
        l.lateness_ms_p99 = parse_hexd(x[5].as<std::string>());
        l.lateness_ms_max = parse_hexd(x[6].as<std::string>());
        l.emulated_delay_s_mean = parse_hexd(x[7].as<std::string>());
        l.achieved_delay_s_mean = parse_hexd(x[8].as<std::string>());
        l.achieved_delay_s_max = parse_hexd(x[9].as<std::string>());
        f.links.push_back(l);
      }
      o.realtime = f;
    }
    auto t = n["truth"];
    if (t["present"].as<bool>()) {
      WorldTruth w(Grid{t["grid_side"].as<int>()}, read_cells(t["targets"]), read_cells(t["starts"]));
      for (auto m : t["moves"])
        w.apply_move(m[0].as<int>(), Cell{m[1].as<int>(), m[2].as<int>()}, parse_hexd(m[3].as<std::string>()));
      o.truth = std::move(w);
    }
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("outcome: ") + e.what());
  }
  return o;
}

bool outcomes_equal(const TrialOutcome& a, const TrialOutcome& b, std::string* why) {
  auto diff = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (a.status != b.status) return diff("status");
  if (a.error != b.error) return diff("error: '" + a.error + "' vs '" + b.error + "'");
  if (a.events != b.events) return diff("events " + std::to_string(a.events) + " vs " + std::to_string(b.events));
  if (a.clock != b.clock) return diff("clock");
  if (a.algorithm != b.algorithm) return diff("algorithm");
  if (a.rng_draws != b.rng_draws) return diff("rng_draws");
  if (a.bus.robots != b.bus.robots) return diff("bus.robots");
#define X(f) \
  if (a.bus.f != b.bus.f) return diff("bus." #f);
  MRTB_BUS_SCALARS(X)
  MRTB_BUS_VECTORS(X)
#undef X
  if (a.shell.size() != b.shell.size()) return diff("shell size");
  for (size_t i = 0; i < a.shell.size(); ++i) {
#define X(f) \
  if (a.shell[i].f != b.shell[i].f) return diff("shell[" + std::to_string(i) + "]." #f);
    MRTB_SHELL_INTS(X)
    X(blocked_task_quarantine_time_s)
#undef X
  }
  if (a.channel_trace.size() != b.channel_trace.size()) return diff("channel_trace size");
  for (size_t i = 0; i < a.channel_trace.size(); ++i) {
    const auto &p = a.channel_trace[i], &q = b.channel_trace[i];
    if (p.trial_id != q.trial_id || p.time != q.time || p.sender != q.sender || p.receiver != q.receiver ||
        p.msg_seq != q.msg_seq || p.category != q.category || p.is_protected != q.is_protected ||
        p.delivered != q.delivered || p.delay != q.delay || p.stream_draws != q.stream_draws)
      return diff("channel_trace[" + std::to_string(i) + "]");
  }
  if (a.truth.has_value() != b.truth.has_value()) return diff("truth presence");
  if (a.truth) {
    const auto &x = *a.truth, &y = *b.truth;
    if (x.positions() != y.positions()) return diff("truth.positions");
    if (x.starts() != y.starts()) return diff("truth.starts");
    if (x.completed_count() != y.completed_count()) return diff("truth.completed");
    if (x.unique_cells_visited() != y.unique_cells_visited()) return diff("truth.unique_cells");
    if (x.system_revisits() != y.system_revisits()) return diff("truth.system_revisits");
    if (x.targets().size() != y.targets().size()) return diff("truth.targets");
    for (size_t i = 0; i < x.targets().size(); ++i) {
      const auto &p = x.targets()[i], &q = y.targets()[i];
      if (p.index != q.index || p.cell != q.cell || p.first_completion_time != q.first_completion_time ||
          p.first_finder != q.first_finder || p.total_visits != q.total_visits)
        return diff("truth.targets[" + std::to_string(i) + "]");
    }
    if (x.credit().size() != y.credit().size()) return diff("truth.credit");
    for (size_t i = 0; i < x.credit().size(); ++i) {
      const auto &p = x.credit()[i], &q = y.credit()[i];
      if (p.steps_total != q.steps_total || p.unique_cells_contributed != q.unique_cells_contributed ||
          p.system_revisits_by_robot != q.system_revisits_by_robot || p.targets_found != q.targets_found ||
          p.task_cell_revisits != q.task_cell_revisits)
        return diff("truth.credit[" + std::to_string(i) + "]");
    }
  }
  return true;
}

}  // namespace mrtb::dds
