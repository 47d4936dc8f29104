// The loss model as one line of text with its parameters (model_text, mrtb/netem/channel.hpp), for
// the trajectory picture's title.
#include <charconv>
#include <string>
#include <variant>

#include "mrtb/core/overloaded.hpp"
#include "mrtb/netem/channel.hpp"

namespace mrtb::netem {

namespace {

// The shortest text that reads back to the same double ("10", "0.25").
std::string short_num(double v) {
  char b[32];
  auto r = std::to_chars(b, b + sizeof b, v);
  return std::string(b, r.ptr);
}
// A model's keys as `key=value` words, in its field list's order.
struct ParamText {
  std::string out;
  void word(const char* name, const std::string& v) {
    if (!out.empty()) out += ' ';
    out.append(name).append("=").append(v);
  }
  void Visit(NameValue<double> nv, Bound = {}) { word(nv.name, short_num(*nv.value)); }
  void Visit(NameValue<int> nv, Bound = {}) { word(nv.name, std::to_string(*nv.value)); }
  template <class E>
  void Visit(NameValue<E> nv, Bound = {}) {
    for (auto& [v, name] : names_of(E{}))
      if (v == *nv.value) word(nv.name, name);
  }
};
template <class M>
std::string params_of(M m) {
  ParamText t;
  m.Serialize(&t);
  return t.out;
}
std::string base_text(const BaseLossConfig& c) {
  return std::visit(Overloaded{[](const IdealLoss&) -> std::string { return "ideal"; },
                               [](const LinkMatrixLoss& m) {
                                 std::string out = "link_matrix " + params_of(m);
                                 for (auto& e : m.links)
                                   out.append(" ")
                                       .append(std::to_string(e.from))
                                       .append(">")
                                       .append(std::to_string(e.to))
                                       .append("=")
                                       .append(short_num(e.p));
                                 return out;
                               },
                               [&c](const auto& m) { return model_name(c) + " " + params_of(m); }},
                    c);
}
std::string robot_set(const std::vector<int>& rs) {
  std::string out = "{";
  for (size_t i = 0; i < rs.size(); ++i) out.append(i ? " " : "").append(std::to_string(rs[i]));
  return out + "}";
}
std::string schedule_event_text(const ScheduleEvent& e) {
  const std::string at = " at " + short_num(e.at) + " s";
  switch (e.kind) {
    case ScheduleEvent::Kind::SetLink:
      return "link " + std::to_string(e.from) + (e.both ? "<>" : ">") + std::to_string(e.to) + " p=" + short_num(e.p) + at;
    case ScheduleEvent::Kind::Partition: return "partition " + robot_set(e.robots) + at;
    case ScheduleEvent::Kind::Blackout:
      return "blackout " + std::to_string(e.robot) + " " + short_num(e.at) + "-" + short_num(e.until) + " s";
    case ScheduleEvent::Kind::Heal: return "heal" + at;
  }
  return "?";
}

}  // namespace

std::string model_text(const LossConfig& c) {
  return std::visit(Overloaded{[](const ScheduleLoss& m) {
                                 std::string out = "schedule over " + base_text(*m.base) + ":";
                                 for (size_t i = 0; i < m.events.size(); ++i)
                                   out.append(i ? "; " : " ").append(schedule_event_text(m.events[i]));
                                 return out;
                               },
                               [](const ReplayLoss& m) {
                                 return "replay of " + (m.trace ? m.trace->file : std::string("?")) + " " +
                                        params_of(m);
                               },
                               [](const auto& m) { return base_text(BaseLossConfig(m)); }},
                    c);
}

}  // namespace mrtb::netem
