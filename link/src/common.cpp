#include "mrtb/link/common.hpp"

#include <dds/ddsc/dds_statistics.h>
#include <fcntl.h>
#include <sched.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace mrtb::dds {

dds_return_t check(dds_return_t rc, const char* what) {
  if (rc < 0) throw DdsError(std::string(what) + ": " + dds_strretcode(rc));
  return rc;
}

int64_t mono_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

std::string run_id_hex(uint64_t id) {
  char b[32];
  std::snprintf(b, sizeof b, "%016llx", (unsigned long long)id);
  return b;
}

uint64_t parse_run_id(const std::string& s) {
  if (s.empty() || s.size() > 16) throw std::invalid_argument("bad run id '" + s + "'");
  char* end = nullptr;
  unsigned long long v = std::strtoull(s.c_str(), &end, 16);
  if (!end || *end) throw std::invalid_argument("bad run id '" + s + "'");
  return v;
}

std::string endpoint_tag(uint64_t run_id, const std::string& name) { return run_id_hex(run_id) + ":" + name; }

std::string agent_name(int rid) { return "agent/" + robot_name(rid); }

std::string agent_process_name(int rid) { return "agent_" + robot_name(rid); }

std::string cmd_partition(int rid) {
  char b[32];
  std::snprintf(b, sizeof b, "a%02d", rid);
  return b;
}

namespace {
dds_qos_t* base_qos(const std::string& tag) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  dds_qset_destination_order(q, DDS_DESTINATIONORDER_BY_RECEPTION_TIMESTAMP);
  dds_qset_userdata(q, tag.data(), tag.size());
  return q;
}
}  // namespace

dds_qos_t* data_qos(const std::string& tag) {
  dds_qos_t* q = base_qos(tag);
  dds_qset_ignorelocal(q, DDS_IGNORELOCAL_PARTICIPANT);
  return q;
}

dds_qos_t* control_qos(const std::string& tag) { return base_qos(tag); }

namespace {
dds_qos_t* best_effort_qos(const std::string& tag, dds_history_kind_t history, int32_t depth) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(q, history, depth);
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  dds_qset_userdata(q, tag.data(), tag.size());
  return q;
}
}  // namespace

dds_qos_t* nudge_qos(const std::string& tag) { return best_effort_qos(tag, DDS_HISTORY_KEEP_LAST, 1); }

dds_qos_t* retry_qos(const std::string& tag) { return best_effort_qos(tag, DDS_HISTORY_KEEP_ALL, 0); }

namespace {
std::string tag_of(const dds_builtintopic_endpoint_t* ep) {
  std::string t;
  void* v = nullptr;
  size_t sz = 0;
  if (ep && ep->qos && dds_qget_userdata(ep->qos, &v, &sz) && v) {
    t.assign(static_cast<const char*>(v), sz);
    dds_free(v);
  }
  return t;
}
}  // namespace

std::set<std::string> matched_tags_of_writer(dds_entity_t writer) {
  std::set<std::string> out;
  dds_instance_handle_t ih[256];
  dds_return_t n = dds_get_matched_subscriptions(writer, ih, 256);
  for (dds_return_t i = 0; i < n && i < 256; ++i) {
    dds_builtintopic_endpoint_t* ep = dds_get_matched_subscription_data(writer, ih[i]);
    if (!ep) continue;
    out.insert(tag_of(ep));
    dds_builtintopic_free_endpoint(ep);
  }
  return out;
}

std::set<std::string> matched_tags_of_reader(dds_entity_t reader) {
  std::set<std::string> out;
  dds_instance_handle_t ih[256];
  dds_return_t n = dds_get_matched_publications(reader, ih, 256);
  for (dds_return_t i = 0; i < n && i < 256; ++i) {
    dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader, ih[i]);
    if (!ep) continue;
    out.insert(tag_of(ep));
    dds_builtintopic_free_endpoint(ep);
  }
  return out;
}

bool covers(const std::set<std::string>& have, const std::set<std::string>& want) {
  for (auto& w : want)
    if (!have.count(w)) return false;
  return true;
}

bool wait_matched(dds_entity_t pp, const std::vector<MatchWant>& wants, double timeout_s) {
  dds_entity_t ws = check(dds_create_waitset(pp), "match waitset");
  for (auto& w : wants) {
    check(dds_set_status_mask(w.entity, w.is_writer ? DDS_PUBLICATION_MATCHED_STATUS : DDS_SUBSCRIPTION_MATCHED_STATUS),
          "status mask");
    check(dds_waitset_attach(ws, w.entity, w.entity), "attach endpoint");
  }
  const int64_t deadline = mono_ns() + int64_t(timeout_s * 1e9);
  bool ok = false;
  for (;;) {
    for (auto& w : wants) {  // reset the statuses before looking, so a later match triggers the waitset
      uint32_t st = 0;
      dds_take_status(w.entity, &st, w.is_writer ? DDS_PUBLICATION_MATCHED_STATUS : DDS_SUBSCRIPTION_MATCHED_STATUS);
    }
    ok = true;
    for (auto& w : wants)
      if (!covers(w.is_writer ? matched_tags_of_writer(w.entity) : matched_tags_of_reader(w.entity), w.peers)) {
        ok = false;
        break;
      }
    const int64_t now = mono_ns();
    if (ok || now >= deadline) break;
    dds_waitset_wait(ws, nullptr, 0, std::min<int64_t>(deadline - now, DDS_MSECS(50)));
  }
  for (auto& w : wants) {
    dds_waitset_detach(ws, w.entity);
    dds_set_status_mask(w.entity, 0);
  }
  dds_delete(ws);
  return ok;
}

// ---------------- payloads ----------------
namespace {
mrtb_dds_CellT c2i(Cell c) { return mrtb_dds_CellT{c.x, c.y}; }
Cell i2c(const mrtb_dds_CellT& c) { return Cell{c.x, c.y}; }

template <class Seq>
void set_seq(Seq& s, std::vector<mrtb_dds_CellT>& scratch, size_t first, size_t n) {
  s._maximum = uint32_t(n);
  s._length = uint32_t(n);
  s._buffer = n ? scratch.data() + first : nullptr;
  s._release = false;
}

template <class Seq>
std::vector<Cell> get_seq(const Seq& s) {
  std::vector<Cell> v;
  v.reserve(s._length);
  for (uint32_t i = 0; i < s._length; ++i) v.push_back(i2c(s._buffer[i]));
  return v;
}
}  // namespace

void to_idl(const Message& m, uint64_t run_id, mrtb_dds_DataMsg& out, std::vector<mrtb_dds_CellT>& scratch) {
  std::memset(&out, 0, sizeof out);
  out.sender = m.sender;
  out.run_id = run_id;
  out.seq = m.seq;
  out.sent_at = m.sent_at;
  auto& u = out.payload;
  u._d = uint8_t(m.category());
  scratch.clear();
  std::visit(
      [&](const auto& p) {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, StateMsg>) {
          u._u.state.loc = c2i(p.loc);
        } else if constexpr (std::is_same_v<T, IntentMsg>) {
          u._u.intent.loc = c2i(p.loc);
          u._u.intent.has_intent = p.intent.has_value();
          u._u.intent.intent = c2i(p.intent.value_or(Cell{}));
        } else if constexpr (std::is_same_v<T, AcbbaEntry>) {
          auto& a = u._u.acbba;
          a.sender = p.sender;
          a.cell = c2i(p.cell);
          a.has_winner = p.winner.has_value();
          a.winner = p.winner.value_or(-1);
          a.bid = p.bid;
          a.timestamp = p.timestamp;
          a.has_bundle = p.has_bundle;
          a.order = p.order;
          for (auto c : p.bundle_cells) scratch.push_back(c2i(c));
          set_seq(a.bundle_cells, scratch, 0, scratch.size());
        } else if constexpr (std::is_same_v<T, PiEntry>) {
          auto& a = u._u.pi_entry;
          a.sender = p.sender;
          a.cell = c2i(p.cell);
          a.has_owner = p.owner.has_value();
          a.owner = p.owner.value_or(-1);
          a.significance = p.significance;
          a.timestamp = p.timestamp;
          a.order = p.order;
          a.has_path = p.has_path;
          for (auto c : p.path_cells) scratch.push_back(c2i(c));
          set_seq(a.path_cells, scratch, 0, scratch.size());
        } else if constexpr (std::is_same_v<T, PiClearPath>) {
          u._u.pi_clear_path.sender = p.sender;
          u._u.pi_clear_path.timestamp = p.timestamp;
        } else if constexpr (std::is_same_v<T, HipcEntry>) {
          auto& a = u._u.hipc;
          a.sender = p.sender;
          a.cell = c2i(p.cell);
          a.has_winner = p.winner.has_value();
          a.winner = p.winner.value_or(-1);
          a.bid = p.bid;
          a.timestamp = p.timestamp;
          a.order = p.order;
          a.has_bundle = p.has_bundle;
          for (auto c : p.bundle_cells) scratch.push_back(c2i(c));
          set_seq(a.bundle_cells, scratch, 0, scratch.size());
          a.removed = p.removed;
        } else if constexpr (std::is_same_v<T, PluginMsg>) {
          auto& d = u._u.plugin.data;  // points into the message (valid while `m` lives)
          d._maximum = d._length = uint32_t(p.data.size());
          d._buffer = p.data.empty() ? nullptr : const_cast<uint8_t*>(p.data.data());
          d._release = false;
        }
      },
      m.payload);
}

namespace {
// One decoder per payload kind: each reads its member of the sample's union. A decoder that can
// refuse a sample names the defect in `why` and returns false; the others cannot fail.
bool decode_state(const mrtb_dds_StateP& a, const Grid& g, Payload& out, std::string& why) {
  if (!g.in_bounds(i2c(a.loc))) {
    why = "state cell off the grid";
    return false;
  }
  out = StateMsg{i2c(a.loc)};
  return true;
}

bool decode_intent(const mrtb_dds_IntentP& a, const Grid& g, Payload& out, std::string& why) {
  if (!g.in_bounds(i2c(a.loc))) {
    why = "intent cell off the grid";
    return false;
  }
  IntentMsg p{i2c(a.loc), std::nullopt};
  if (a.has_intent) p.intent = i2c(a.intent);
  out = p;
  return true;
}

AcbbaEntry decode_acbba(const mrtb_dds_AcbbaP& a) {
  AcbbaEntry p;
  p.sender = a.sender;
  p.cell = i2c(a.cell);
  if (a.has_winner) p.winner = a.winner;
  p.bid = a.bid;
  p.timestamp = a.timestamp;
  p.has_bundle = a.has_bundle;
  p.order = a.order;
  p.bundle_cells = get_seq(a.bundle_cells);
  return p;
}

PiEntry decode_pi_entry(const mrtb_dds_PiEntryP& a) {
  PiEntry p;
  p.sender = a.sender;
  p.cell = i2c(a.cell);
  if (a.has_owner) p.owner = a.owner;
  p.significance = a.significance;
  p.timestamp = a.timestamp;
  p.order = a.order;
  p.has_path = a.has_path;
  p.path_cells = get_seq(a.path_cells);
  return p;
}

PiClearPath decode_pi_clear_path(const mrtb_dds_PiClearPathP& a) {
  PiClearPath p;
  p.sender = a.sender;
  p.timestamp = a.timestamp;
  return p;
}

HipcEntry decode_hipc(const mrtb_dds_HipcP& a) {
  HipcEntry p;
  p.sender = a.sender;
  p.cell = i2c(a.cell);
  if (a.has_winner) p.winner = a.winner;
  p.bid = a.bid;
  p.timestamp = a.timestamp;
  p.order = a.order;
  p.has_bundle = a.has_bundle;
  p.bundle_cells = get_seq(a.bundle_cells);
  p.removed = a.removed;
  return p;
}

// `discriminator`: 6 + the channel category the plugin message travels as.
bool decode_plugin(const mrtb_dds_PluginP& a, uint8_t discriminator, Payload& out, std::string& why) {
  const auto& d = a.data;
  if (d._length > kPluginMsgMaxBytes) {
    why = "plugin message of " + std::to_string(d._length) + " bytes (at most " + std::to_string(kPluginMsgMaxBytes) +
          ")";
    return false;
  }
  if (d._length && !d._buffer) {
    why = "plugin message without bytes";
    return false;
  }
  PluginMsg p;
  p.channel_category = uint8_t(discriminator - uint8_t(Category::Plugin));
  if (d._length) p.data.assign(d._buffer, d._buffer + d._length);
  out = std::move(p);
  return true;
}

bool decode_payload(const mrtb_dds_PayloadU& pu, const Grid& g, Payload& out, std::string& why) {
  const auto& u = pu._u;
  switch (pu._d) {
    case 0: return decode_state(u.state, g, out, why);
    case 1: return decode_intent(u.intent, g, out, why);
    case 2: out = decode_acbba(u.acbba); return true;
    case 3: out = decode_pi_entry(u.pi_entry); return true;
    case 4: out = decode_pi_clear_path(u.pi_clear_path); return true;
    case 5: out = decode_hipc(u.hipc); return true;
    case 6:
    case 7:
    case 8:
    case 9:
    case 10:
    case 11: return decode_plugin(u.plugin, pu._d, out, why);
    default: why = "unknown payload discriminator " + std::to_string(int(pu._d)); return false;
  }
}
}  // namespace

std::optional<Message> from_idl(const mrtb_dds_DataMsg& s, int robots, int grid_side, std::string& why) {
  if (s.sender < 0 || s.sender >= robots) {
    why = "sender " + std::to_string(s.sender) + " out of range";
    return std::nullopt;
  }
  if (s.seq == 0) {
    why = "sequence number 0";
    return std::nullopt;
  }
  Message m;
  m.sender = s.sender;
  m.seq = s.seq;
  m.sent_at = s.sent_at;
  if (!decode_payload(s.payload, Grid{grid_side}, m.payload, why)) return std::nullopt;
  return m;
}

void to_idl(const ShellCounters& c, mrtb_dds_CountersT& o) {
  o.steps_total = c.steps_total;
  o.task_cell_replans = c.task_cell_replans;
  o.path_replans = c.path_replans;
  o.collision_prevention_events = c.collision_prevention_events;
  o.blocked_task_quarantines = c.blocked_task_quarantines;
  o.blocked_task_quarantine_time_s = c.blocked_task_quarantine_time_s;
  o.maximum_quarantine_level = c.maximum_quarantine_level;
  o.stall_recovery_count = c.stall_recovery_count;
  o.messages_ignored = c.messages_ignored;
}

ShellCounters from_idl(const mrtb_dds_CountersT& o) {
  ShellCounters c;
  c.steps_total = o.steps_total;
  c.task_cell_replans = o.task_cell_replans;
  c.path_replans = o.path_replans;
  c.collision_prevention_events = o.collision_prevention_events;
  c.blocked_task_quarantines = o.blocked_task_quarantines;
  c.blocked_task_quarantine_time_s = o.blocked_task_quarantine_time_s;
  c.maximum_quarantine_level = o.maximum_quarantine_level;
  c.stall_recovery_count = o.stall_recovery_count;
  c.messages_ignored = o.messages_ignored;
  return c;
}

namespace {
struct BlockedWrites {
  long long count = 0;
  int64_t max_ns = 0;
} g_blocked;  // this process's, since the last RexmitStats::take_yaml
}  // namespace

std::string RexmitStats::take_yaml() {
  uint64_t bytes = 0, time_ns = 0;
  for (dds_entity_t w : writers_) {
    dds_statistics* st = dds_create_statistics(w);
    if (!st) continue;
    auto val = [&](const char* k) -> uint64_t {
      const dds_stat_keyvalue* kv = dds_lookup_statistic(st, k);
      if (!kv) return 0;
      if (kv->kind == DDS_STAT_KIND_UINT32) return kv->u.u32;
      return kv->kind == DDS_STAT_KIND_UINT64 ? kv->u.u64 : kv->u.lengthtime;
    };
    bytes += val("rexmit_bytes");
    time_ns += val("time_rexmit");
    dds_delete_statistics(st);
  }
  char ms[32];
  std::snprintf(ms, sizeof ms, "%.3f", double(time_ns - time_ns_) / 1e6);
  std::string y = "rexmit_bytes: " + std::to_string(bytes - bytes_) + "\nrexmit_ms: " + ms + "\n";
  std::snprintf(ms, sizeof ms, "%.3f", double(g_blocked.max_ns) / 1e6);
  y += "blocked_writes: " + std::to_string(g_blocked.count) + "\nblocked_write_max_ms: " + ms + "\n";
  g_blocked = BlockedWrites{};
  bytes_ = bytes;
  time_ns_ = time_ns;
  return y;
}

namespace {
thread_local void (*t_write_wait)(void*) = nullptr;
thread_local void* t_write_wait_arg = nullptr;

// Out of line: the wait may go on on another thread (the agent's fiber), so the thread-local hook is
// read afresh each time, never from an address computed before the last wait.
[[gnu::noinline]] void wait_for_acks() {
  if (t_write_wait) {
    t_write_wait(t_write_wait_arg);
    return;
  }
  timespec ms{0, 1000000};
  ::nanosleep(&ms, nullptr);
}
}  // namespace

WriteWaitScope::WriteWaitScope(void (*wait)(void*), void* arg) : prev_wait_(t_write_wait), prev_arg_(t_write_wait_arg) {
  t_write_wait = wait;
  t_write_wait_arg = arg;
}
WriteWaitScope::~WriteWaitScope() {
  t_write_wait = prev_wait_;
  t_write_wait_arg = prev_arg_;
}

void reliable_write(dds_entity_t writer, const void* sample, const char* what) {
  const int64_t t0 = mono_ns();
  dds_return_t rc;
  while ((rc = dds_write(writer, sample)) == DDS_RETCODE_TIMEOUT && mono_ns() - t0 < kWriteGiveUpNs) wait_for_acks();
  check(rc, what);
  const int64_t ns = mono_ns() - t0;
  if (ns > kBlockedWriteNs) {
    ++g_blocked.count;
    g_blocked.max_ns = std::max(g_blocked.max_ns, ns);
  }
}

void write_flushed(dds_entity_t writer, const void* sample, const char* what) {
  reliable_write(writer, sample, what);
  dds_write_flush(writer);
}

bool use_batch_scheduling() {
  const char* e = std::getenv("MRTB_DDS_SCHED_BATCH");
  if (e && std::strcmp(e, "0") == 0) return false;  // off: for before / after measurements
  sched_param p{};
  p.sched_priority = 0;
  return sched_setscheduler(0, SCHED_BATCH, &p) == 0;
}

void redirect_output(const std::string& path) {
  std::fflush(nullptr);
  int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return;
  static const int launch_stdout = ::fcntl(1, F_DUPFD_CLOEXEC, 3), launch_stderr = ::fcntl(2, F_DUPFD_CLOEXEC, 3);
  (void)launch_stdout;
  (void)launch_stderr;
  ::dup2(fd, 1);
  ::dup2(fd, 2);
  ::close(fd);
}

}  // namespace mrtb::dds
