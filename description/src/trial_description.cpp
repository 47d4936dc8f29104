#include "mrtb/description/trial_description.hpp"

#include <cctype>
#include <cmath>
#include <filesystem>
#include <string_view>
#include <utility>

#include "mrtb/core/format.hpp"
#include "mrtb/description/channel_yaml.hpp"
#include "mrtb/description/sections.hpp"
#include "mrtb/description/text_forms.hpp"
#include "mrtb/description/yaml_util.hpp"

namespace mrtb {

using yamlx::Ctx;

const char* clock_name(ClockMode c) { return c == ClockMode::Realtime ? "realtime" : "virtual"; }

std::string parse_clock(const std::string& s, ClockMode& c) {
  if (s == "virtual")
    c = ClockMode::Virtual;
  else if (s == "realtime")
    c = ClockMode::Realtime;
  else
    return "must be virtual or realtime (got '" + s + "')";
  return "";
}

namespace {

// A list of [x, y] cells inside the grid.
std::vector<Cell> parse_cells(const Ctx& ctx, const YAML::Node& n, const std::string& key, int side) {
  if (!n) ctx.fail(key, "is required");
  if (!n.IsSequence()) ctx.fail(key, "must be a list of [x, y] cells");
  std::vector<Cell> v;
  for (auto e : n) {
    if (!e.IsSequence() || e.size() != 2) ctx.fail(key, "must be a list of [x, y] cells");
    Cell c{ctx.as<int>(e[0], key), ctx.as<int>(e[1], key)};
    if (c.x < 0 || c.y < 0 || c.x >= side || c.y >= side)
      ctx.fail(key, "cell [" + std::to_string(c.x) + ", " + std::to_string(c.y) + "] is outside the " +
                        std::to_string(side) + "x" + std::to_string(side) + " grid");
    v.push_back(c);
  }
  return v;
}

void parse_trial(const Ctx& ctx, const YAML::Node& n, TrialSpec& s) {
  const std::string p = "trial";
  if (!n) ctx.fail(p, "is required");
  ctx.only_keys(n, p, {"trial_id", "seed", "grid_side", "robots", "heading", "starts", "targets"});
  s.scenario.trial_id = ctx.require<int>(n, p, "trial_id");
  s.seed = ctx.require<uint64_t>(n, p, "seed");
  s.grid_side = ctx.require<int>(n, p, "grid_side");
  if (s.grid_side < 2 || s.grid_side > kMaxGridSide)
    ctx.fail("trial.grid_side", "must be in [2, " + std::to_string(kMaxGridSide) + "]");
  s.robots = ctx.require<int>(n, p, "robots");
  if (s.robots < 1) ctx.fail("trial.robots", "must be >= 1");
  auto hd = n["heading"];
  if (!hd || !hd.IsSequence() || hd.size() != 2) ctx.fail("trial.heading", "must be [dx, dy]");
  s.heading = Cell{ctx.as<int>(hd[0], "trial.heading"), ctx.as<int>(hd[1], "trial.heading")};
  s.starts = parse_cells(ctx, n["starts"], "trial.starts", s.grid_side);
  if (int(s.starts.size()) != s.robots) ctx.fail("trial.starts", "one start per robot needed");
  s.scenario.targets = parse_cells(ctx, n["targets"], "trial.targets", s.grid_side);
}

void parse_run(const Ctx& ctx, const YAML::Node& n, TrialDescription& d) {
  const std::string p = "run";
  if (!n) ctx.fail(p, "is required");
  ctx.only_keys(n, p, {"clock", "realtime_scale", "event_log", "view_pace", "view_control"});
  if (std::string why = parse_clock(ctx.require<std::string>(n, p, "clock"), d.clock); !why.empty())
    ctx.fail("run.clock", why);
  d.realtime_scale = ctx.require<double>(n, p, "realtime_scale");
  if (!(d.realtime_scale > 0) || !std::isfinite(d.realtime_scale)) ctx.fail("run.realtime_scale", "must be > 0");
  d.event_log = ctx.require<bool>(n, p, "event_log");
  d.view.pace = ctx.get<double>(n, p, "view_pace", 0.0);
  if (!(d.view.pace >= 0) || !std::isfinite(d.view.pace)) ctx.fail("run.view_pace", "must be >= 0");
  d.view.control_file = ctx.get<std::string>(n, p, "view_control", "");
}

// test_hooks: {crash: {robot: R, at_event: N}, hang: {...}}, each hook optional.
void parse_hooks(const Ctx& ctx, const YAML::Node& n, int robots, TestHooks& h) {
  const std::string p = "test_hooks";
  if (!n) return;
  ctx.only_keys(n, p, {"crash", "hang"});
  const std::pair<const char*, FaultHook*> hooks[] = {{"crash", &h.crash}, {"hang", &h.hang}};
  for (auto& [key, hook] : hooks) {
    const YAML::Node x = n[key];
    if (!x) continue;
    const std::string q = p + "." + key;
    ctx.only_keys(x, q, {"robot", "at_event"});
    hook->robot = ctx.require<int>(x, q, "robot");
    if (hook->robot < 0 || hook->robot >= robots)
      ctx.fail(q + ".robot", "must be a robot of the trial, in [0, " + std::to_string(robots - 1) + "]");
    hook->at_event = ctx.require<long>(x, q, "at_event");
    if (hook->at_event < 1) ctx.fail(q + ".at_event", "must be >= 1 (got " + std::to_string(hook->at_event) + ")");
  }
}

}  // namespace

std::string dump_trial_description(const TrialDescription& d) {
  const TrialSpec& s = d.spec;
  YAML::Emitter o;
  o << YAML::BeginMap;
  o << YAML::Key << "trial" << YAML::Value << YAML::BeginMap;
  o << YAML::Key << "trial_id" << YAML::Value << s.scenario.trial_id;
  o << YAML::Key << "seed" << YAML::Value << s.seed;
  o << YAML::Key << "grid_side" << YAML::Value << s.grid_side;
  o << YAML::Key << "robots" << YAML::Value << s.robots;
  o << YAML::Key << "heading" << YAML::Value << YAML::Flow << YAML::BeginSeq << s.heading.x << s.heading.y
    << YAML::EndSeq;
  o << YAML::Key << "starts" << YAML::Value;
  emit_cells(o, s.starts);
  o << YAML::Key << "targets" << YAML::Value;
  emit_cells(o, s.scenario.targets);
  o << YAML::EndMap;
  emit_settings(o, s);
  o << YAML::Key << "run" << YAML::Value << YAML::BeginMap;
  o << YAML::Key << "clock" << YAML::Value << clock_name(d.clock);
  o << YAML::Key << "realtime_scale" << YAML::Value << py_repr(d.realtime_scale);
  o << YAML::Key << "event_log" << YAML::Value << d.event_log;
  if (d.view.pace > 0) o << YAML::Key << "view_pace" << YAML::Value << py_repr(d.view.pace);
  if (!d.view.control_file.empty()) o << YAML::Key << "view_control" << YAML::Value << d.view.control_file;
  o << YAML::EndMap;
  if (d.hooks.any()) {
    o << YAML::Key << "test_hooks" << YAML::Value << YAML::BeginMap;
    const std::pair<const char*, const FaultHook*> hooks[] = {{"crash", &d.hooks.crash}, {"hang", &d.hooks.hang}};
    for (auto& [key, hook] : hooks)
      if (hook->set())
        o << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "robot" << YAML::Value
          << hook->robot << YAML::Key << "at_event" << YAML::Value << hook->at_event << YAML::EndMap;
    o << YAML::EndMap;
  }
  o << YAML::EndMap;
  return std::string(o.c_str()) + "\n";
}

TrialDescription parse_trial_description(const YAML::Node& root, const std::string& file) {
  Ctx ctx(file, root);
  if (!root || root.IsNull()) throw InputError(file + ": empty trial description");
  std::set<std::string> keys = kSettingsSections;
  keys.insert({"trial", "run", "test_hooks"});
  ctx.only_keys(root, "", keys);
  TrialDescription d;
  TrialSpec& s = d.spec;
  parse_trial(ctx, root["trial"], s);
  const std::string base = std::filesystem::path(file).parent_path().string();
  parse_settings(ctx, root, s.robots, base.empty() ? "." : base, s);
  parse_run(ctx, root["run"], d);
  parse_hooks(ctx, root["test_hooks"], s.robots, d.hooks);
  return d;
}

TrialDescription load_trial_description(const std::string& path) {
  return parse_trial_description(yamlx::load_file(path), path);
}

namespace {
// The `trial:` block a description written by dump_trial_description starts with (up to the next
// top-level key), or "" when the text does not start so.
std::string_view trial_block(std::string_view text) {
  static constexpr std::string_view head = "trial:\n";
  if (text.substr(0, head.size()) != head) return {};
  for (size_t nl = text.find('\n'); nl != std::string_view::npos && nl + 1 < text.size(); nl = text.find('\n', nl + 1))
    if (text[nl + 1] != ' ' && text[nl + 1] != '\n')  // the next top-level line: a key, or no block
      return std::islower(static_cast<unsigned char>(text[nl + 1])) ? text.substr(0, nl + 1) : std::string_view();
  return {};
}
}  // namespace

TrialDescription TrialDescriptionReader::load(const std::string& path) {
  const std::string text = yamlx::read_file(path);
  const std::string_view block = trial_block(text);
  const std::string_view rest = std::string_view(text).substr(block.size());
  if (!rest_.empty() && !block.empty() && block.find_first_of("&*") == std::string_view::npos && rest == rest_) {
    const YAML::Node root = yamlx::load_text(std::string(block), path);
    Ctx ctx(path, root);
    ctx.only_keys(root, "", {"trial"});
    TrialDescription d = last_;
    parse_trial(ctx, root["trial"], d.spec);
    if (d.spec.robots == last_.spec.robots) return d;  // else the settings' checks depend on it: read all
  }
  TrialDescription d = parse_trial_description(yamlx::load_text(text, path), path);
  // Settings that name a plugin are read against the file's folder and load the library (and check
  // its pinned hash): those are read every time.
  rest_.clear();
  if (!block.empty() && d.spec.allocator.plugin.empty()) {
    rest_.assign(rest);
    last_ = d;
  }
  ++full_reads_;
  return d;
}

}  // namespace mrtb
