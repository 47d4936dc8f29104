#pragma once
// Header-only C++ side of the allocator plugin interface (allocator_plugin.h). A plugin author derives
// from mrtb::plugin::Allocator, writes a params resolver, and exports everything with
//
//   MRTB_ALLOCATOR_PLUGIN(MyAllocator, "MYALLOC", "1.0.0", my_resolve_params)
//
// where `Params my_resolve_params(const Params& given)` returns the effective parameters (defaults
// filled in) or throws std::exception with a one-line reason, and MyAllocator has a constructor
// MyAllocator(const Params& resolved, int bundle_length). Exceptions never cross the C boundary: the
// generated entry points catch them and hand the reason to the host (a failed trial, or a config error
// when resolving params).
#include <cstdint>
#include <cstring>
#include <exception>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "mrtb/plugin/allocator_plugin.h"

namespace mrtb::plugin {

using Params = std::map<std::string, std::string>;

struct Cell {
  int x = 0, y = 0;
  friend bool operator==(const Cell& a, const Cell& b) { return a.x == b.x && a.y == b.y; }
  friend bool operator<(const Cell& a, const Cell& b) { return a.y != b.y ? a.y < b.y : a.x < b.x; }  // y-major
};
inline int manhattan(Cell a, Cell b) {
  return (a.x > b.x ? a.x - b.x : b.x - a.x) + (a.y > b.y ? a.y - b.y : b.y - a.y);
}

// The robot as the allocator sees it during one call (a view; do not keep it).
class Robot {
 public:
  Robot(const mrtb_robot_view* v, const mrtb_host* h) : v_(v), h_(h) {}
  int rid() const { return v_->rid; }
  int robot_count() const { return v_->robot_count; }
  int grid_side() const { return v_->grid_side; }
  Cell pos() const { return {v_->pos.x, v_->pos.y}; }
  Cell heading() const { return {v_->heading.x, v_->heading.y}; }
  double now() const { return v_->now; }  // virtual seconds: the only clock
  bool in_bounds(Cell c) const { return c.x >= 0 && c.y >= 0 && c.x < v_->grid_side && c.y < v_->grid_side; }
  bool is_active(Cell c) const { return in_bounds(c) && v_->active[idx(c)]; }
  bool valid_task(Cell c) const { return in_bounds(c) && v_->valid[idx(c)]; }
  bool searched(Cell c) const { return in_bounds(c) && v_->searched[idx(c)]; }
  // Every valid task cell, y-major (for y, for x).
  std::vector<Cell> valid_tasks() const {
    std::vector<Cell> out;
    for (int y = 0; y < v_->grid_side; ++y)
      for (int x = 0; x < v_->grid_side; ++x)
        if (v_->valid[size_t(y * v_->grid_side + x)]) out.push_back({x, y});
    return out;
  }
  std::optional<Cell> peer(int i) const {
    if (i < 0 || i >= v_->robot_count || !v_->peer_known[i]) return std::nullopt;
    return Cell{v_->peers[i].x, v_->peers[i].y};
  }
  std::vector<Cell> targets() const {
    std::vector<Cell> t;
    for (int i = 0; i < v_->target_count; ++i) t.push_back({v_->targets[i].x, v_->targets[i].y});
    return t;
  }
  std::optional<Cell> current_goal() const {
    if (!v_->has_current_goal) return std::nullopt;
    return Cell{v_->current_goal.x, v_->current_goal.y};
  }
  std::optional<Cell> last_goal() const {
    if (!v_->has_last_goal) return std::nullopt;
    return Cell{v_->last_goal.x, v_->last_goal.y};
  }
  // A collision was prevented since the last choose_goal (the built-in allocators' collision trigger).
  bool collision_avoidance_active() const { return v_->collision_avoidance_active != 0; }
  // outbound only. Throws std::runtime_error when the host refuses (size, category, wrong call).
  void publish(uint32_t channel_category, const std::vector<uint8_t>& bytes) const {
    if (h_->publish(h_->ctx, channel_category, bytes.data(), uint32_t(bytes.size())) != 0)
      throw std::runtime_error("host refused a plugin message (" + std::to_string(bytes.size()) +
                               " bytes, channel category " + std::to_string(channel_category) + ")");
  }
  double random() const { return h_->random(h_->ctx); }                 // U[0, 1) from this robot's stream
  void clear_current_goal() const { h_->clear_current_goal(h_->ctx); }  // receive only

 private:
  size_t idx(Cell c) const { return size_t(c.y * v_->grid_side + c.x); }
  const mrtb_robot_view* v_;
  const mrtb_host* h_;
};

// A received plugin message.
struct Message {
  int sender = -1;
  uint32_t channel_category = 0;
  const uint8_t* data = nullptr;
  uint32_t size = 0;
};

class Allocator {
 public:
  virtual ~Allocator() = default;
  virtual std::optional<Cell> choose_goal(Robot& robot) = 0;
  virtual void outbound(Robot&) {}
  virtual void receive(Robot&, const Message&) {}
  virtual bool recover_stalled(Robot&) { return false; }
};

// ---- byte helpers for message payloads (little-endian, fixed width: identical on every host) ----
class Writer {
 public:
  Writer& u8(uint8_t v) {
    b_.push_back(v);
    return *this;
  }
  Writer& i32(int32_t v) { return raw(uint64_t(uint32_t(v)), 4); }
  Writer& f64(double v) {
    uint64_t u;
    std::memcpy(&u, &v, 8);
    return raw(u, 8);
  }
  const std::vector<uint8_t>& bytes() const { return b_; }

 private:
  Writer& raw(uint64_t u, int n) {
    for (int i = 0; i < n; ++i) b_.push_back(uint8_t(u >> (8 * i)));
    return *this;
  }
  std::vector<uint8_t> b_;
};

class Reader {
 public:
  Reader(const uint8_t* d, uint32_t n) : d_(d), n_(n) {}
  uint8_t u8() {
    need(1);
    return d_[p_++];
  }
  int32_t i32() { return int32_t(uint32_t(raw(4))); }
  double f64() {
    uint64_t u = raw(8);
    double v;
    std::memcpy(&v, &u, 8);
    return v;
  }
  bool done() const { return p_ == n_; }

 private:
  void need(uint32_t k) {
    if (n_ - p_ < k) throw std::runtime_error("plugin message too short");
  }
  uint64_t raw(int k) {
    need(uint32_t(k));
    uint64_t u = 0;
    for (int i = 0; i < k; ++i) u |= uint64_t(d_[p_++]) << (8 * i);
    return u;
  }
  const uint8_t* d_;
  uint32_t n_;
  uint32_t p_ = 0;
};

// ---- parameter helpers (throw std::invalid_argument with "params.KEY: reason") ----
inline double param_double(const Params& p, const std::string& key, double def) {
  auto it = p.find(key);
  if (it == p.end()) return def;
  try {
    size_t used = 0;
    double v = std::stod(it->second, &used);
    if (used == it->second.size()) return v;
  } catch (const std::exception&) {}
  throw std::invalid_argument("params." + key + ": must be a number (got '" + it->second + "')");
}

inline std::string param_string(const Params& p, const std::string& key, const std::string& def) {
  auto it = p.find(key);
  return it == p.end() ? def : it->second;
}

namespace detail {
inline void set_err(char* err, uint32_t cap, const char* what) {
  if (!err || cap == 0) return;
  std::strncpy(err, what, cap - 1);
  err[cap - 1] = '\0';
}
inline Params to_params(const mrtb_param* p, uint32_t n) {
  Params out;
  for (uint32_t i = 0; i < n; ++i) out[p[i].key] = p[i].value;
  return out;
}
template <class F>
int guarded(char* err, uint32_t cap, F&& f) {
  try {
    return f();
  } catch (const std::exception& e) {
    set_err(err, cap, e.what());
  } catch (...) {
    set_err(err, cap, "unknown exception");
  }
  return -1;
}
}  // namespace detail

}  // namespace mrtb::plugin

// Defines the plugin's exported entry point. CLASS: derived from mrtb::plugin::Allocator, constructible
// from (const Params&, int). NAME: the `algorithm` column. RESOLVE: Params(const Params&).
#define MRTB_ALLOCATOR_PLUGIN(CLASS, NAME, VERSION, RESOLVE)                                                       \
  namespace {                                                                                                      \
  namespace mrtb_plugin_impl {                                                                                     \
  using namespace ::mrtb::plugin;                                                                                  \
  int mrtb_resolve_(const mrtb_param* p, uint32_t n, mrtb_param_sink sink, void* sc, char* err, uint32_t cap) {    \
    return detail::guarded(err, cap, [&] {                                                                         \
      Params r = RESOLVE(detail::to_params(p, n));                                                                 \
      for (auto& kv : r) sink(sc, kv.first.c_str(), kv.second.c_str());                                            \
      return 0;                                                                                                    \
    });                                                                                                            \
  }                                                                                                                \
  void* mrtb_create_(const mrtb_param* p, uint32_t n, int32_t b, char* err, uint32_t cap) {                        \
    void* out = nullptr;                                                                                           \
    detail::guarded(err, cap, [&] {                                                                                \
      out = static_cast<Allocator*>(new CLASS(detail::to_params(p, n), int(b)));                                   \
      return 0;                                                                                                    \
    });                                                                                                            \
    return out;                                                                                                    \
  }                                                                                                                \
  void mrtb_destroy_(void* s) { delete static_cast<Allocator*>(s); }                                               \
  int mrtb_choose_(void* s, const mrtb_robot_view* v, const mrtb_host* h, mrtb_cell* g, char* err, uint32_t cap) { \
    return detail::guarded(err, cap, [&] {                                                                         \
      Robot r(v, h);                                                                                               \
      auto c = static_cast<Allocator*>(s)->choose_goal(r);                                                         \
      if (!c) return 0;                                                                                            \
      g->x = c->x;                                                                                                 \
      g->y = c->y;                                                                                                 \
      return 1;                                                                                                    \
    });                                                                                                            \
  }                                                                                                                \
  int mrtb_outbound_(void* s, const mrtb_robot_view* v, const mrtb_host* h, char* err, uint32_t cap) {             \
    return detail::guarded(err, cap, [&] {                                                                         \
      Robot r(v, h);                                                                                               \
      static_cast<Allocator*>(s)->outbound(r);                                                                     \
      return 0;                                                                                                    \
    });                                                                                                            \
  }                                                                                                                \
  int mrtb_receive_(void* s, const mrtb_robot_view* v, const mrtb_host* h, int32_t sender, uint32_t cat,           \
                    const uint8_t* d, uint32_t size, char* err, uint32_t cap) {                                    \
    return detail::guarded(err, cap, [&] {                                                                         \
      Robot r(v, h);                                                                                               \
      static_cast<Allocator*>(s)->receive(r, Message{int(sender), cat, d, size});                                  \
      return 0;                                                                                                    \
    });                                                                                                            \
  }                                                                                                                \
  int mrtb_recover_(void* s, const mrtb_robot_view* v, const mrtb_host* h, char* err, uint32_t cap) {              \
    return detail::guarded(err, cap, [&] {                                                                         \
      Robot r(v, h);                                                                                               \
      return static_cast<Allocator*>(s)->recover_stalled(r) ? 1 : 0;                                               \
    });                                                                                                            \
  }                                                                                                                \
  const mrtb_allocator_plugin kPlugin = {MRTB_ALLOCATOR_ABI_VERSION,                                               \
                                         uint32_t(sizeof(mrtb_allocator_plugin)),                                  \
                                         NAME,                                                                     \
                                         VERSION,                                                                  \
                                         mrtb_resolve_,                                                            \
                                         mrtb_create_,                                                             \
                                         mrtb_destroy_,                                                            \
                                         mrtb_choose_,                                                             \
                                         mrtb_outbound_,                                                           \
                                         mrtb_receive_,                                                            \
                                         mrtb_recover_};                                                           \
  }                                                                                                                \
  }                                                                                                                \
  extern "C" MRTB_PLUGIN_EXPORT const mrtb_allocator_plugin* mrtb_allocator_plugin_entry(void) {                   \
    return &mrtb_plugin_impl::kPlugin;                                                                             \
  }
