#include "mrtb/world/outcome_io.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <sstream>
#include <string_view>
#include <stdexcept>

#include "mrtb/description/text_forms.hpp"

namespace mrtb::dds {

namespace {
TrialStatus status_from(const std::string& s) {
  for (auto st : {TrialStatus::Completed, TrialStatus::EventCap, TrialStatus::Stagnation, TrialStatus::Error})
    if (s == status_name(st)) return st;
  throw std::runtime_error("outcome: unknown status '" + s + "'");
}
// Numbers as text: the move log, the channel trace and the counter vectors are written as lines of
// space-separated numbers, far cheaper to write and read than YAML lists of them (hundreds of records
// per trial; docs/performance.md).

// A field: field<T> a decimal integer in T's range, field_hexd a double in the exact form hexd()
// writes; anything else throws.
template <typename T>
T field(std::string_view s) {
  T v{};
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || end != s.data() + s.size())
    throw std::runtime_error("bad integer '" + std::string(s) + "'");
  return v;
}
double field_hexd(std::string_view s) { return parse_hexd(std::string(s)); }
// Calls `each(field)` for every space-separated field of `line` (none if it is empty); their count.
template <typename F>
size_t each_field(std::string_view line, F&& each) {
  size_t n = 0;
  for (size_t a = 0; !line.empty() && a <= line.size(); ++n) {
    const size_t b = std::min(line.find(' ', a), line.size());
    each(n, line.substr(a, b - a));
    a = b + 1;
  }
  return n;
}

void longs(YAML::Emitter& o, const char* k, const std::vector<long>& v) {
  std::string line;
  for (long x : v) line += (line.empty() ? "" : " ") + std::to_string(x);
  o << YAML::Key << k << YAML::Value << YAML::DoubleQuoted << line;
}
std::vector<long> read_longs(const YAML::Node& n, const char* k) {
  if (!n[k]) throw std::runtime_error(std::string("missing bus.") + k);
  std::vector<long> v;
  each_field(n[k].as<std::string>(), [&](size_t, std::string_view f) { v.push_back(field<long>(f)); });
  return v;
}

// Records as a literal block, a line each.
void record_lines(YAML::Emitter& e, const char* k, const std::string& lines) {
  e << YAML::Key << k << YAML::Value;
  if (lines.empty())
    e << YAML::DoubleQuoted << "";
  else
    e << YAML::Literal << lines;
}
// Calls `each(fields)` for every line of the record block `k` of `parent` with its `N` fields; throws
// naming `k` and the line when one has another count.
template <size_t N, typename F>
void read_record_lines(const YAML::Node& parent, const char* k, F&& each) {
  const YAML::Node node = parent[k];
  if (!node) throw std::runtime_error(std::string("missing ") + k);
  const std::string text = node.as<std::string>();
  std::array<std::string_view, N> f;
  size_t line = 0;
  for (size_t pos = 0; pos < text.size(); ++line) {
    const size_t end = std::min(text.find('\n', pos), text.size());
    const size_t n = each_field(std::string_view(text).substr(pos, end - pos), [&](size_t i, std::string_view x) {
      if (i < N) f[i] = x;
    });
    if (n != N)
      throw std::runtime_error(std::string(k) + ": line " + std::to_string(line + 1) + " has " + std::to_string(n) +
                               " fields, not " + std::to_string(N));
    each(f);
    pos = end + 1;
  }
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
  {
    std::string lines;
    for (auto& r : o.channel_trace)
      lines += std::to_string(r.trial_id) + ' ' + hexd(r.time) + ' ' + std::to_string(r.sender) + ' ' +
               std::to_string(r.receiver) + ' ' + std::to_string(r.msg_seq) + ' ' + std::to_string(r.category) + ' ' +
               std::to_string(int(r.is_protected)) + ' ' + std::to_string(int(r.delivered)) + ' ' + hexd(r.delay) +
               ' ' + std::to_string(r.stream_draws) + '\n';
    record_lines(e, "channel_trace", lines);
  }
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
  {
    std::string lines;
    for (auto& m : log.moves)
      lines += std::to_string(m.rid) + ' ' + std::to_string(m.cell.x) + ' ' + std::to_string(m.cell.y) + ' ' +
               hexd(m.t) + '\n';
    record_lines(e, "moves", lines);
  }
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
    read_record_lines<10>(n, "channel_trace", [&](const auto& r) {
      netem::TraceRecord x;
      x.trial_id = field<int>(r[0]);
      x.time = field_hexd(r[1]);
      x.sender = field<int>(r[2]);
      x.receiver = field<int>(r[3]);
      x.msg_seq = field<uint32_t>(r[4]);
      x.category = field<int>(r[5]);
      x.is_protected = field<int>(r[6]) != 0;
      x.delivered = field<int>(r[7]) != 0;
      x.delay = field_hexd(r[8]);
      x.stream_draws = field<uint32_t>(r[9]);
      o.channel_trace.push_back(x);
    });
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
      read_record_lines<4>(t, "moves", [&](const auto& m) {
        w.apply_move(field<int>(m[0]), Cell{field<int>(m[1]), field<int>(m[2])}, field_hexd(m[3]));
      });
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
