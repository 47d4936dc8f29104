#include "mrtb/core/truth.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace mrtb {

namespace {
// G * G must not overflow (the config loader refuses such sides first, with a message naming the key).
Grid checked(Grid g) {
  if (g.side < 1 || g.side > kMaxGridSide)
    throw std::invalid_argument("grid side " + std::to_string(g.side) + " is outside [1, " +
                                std::to_string(kMaxGridSide) + "]");
  return g;
}
}  // namespace

WorldTruth::WorldTruth(Grid grid, const std::vector<Cell>& targets, const std::vector<Cell>& starts)
    : grid_(checked(grid)),
      starts_(starts),
      positions_(starts),
      entries_(size_t(checked(grid).cells()), 0),
      target_at_(size_t(checked(grid).cells()), -1),
      credit_(starts.size()) {
  for (size_t i = 0; i < targets.size(); ++i) {
    TargetRecord r;
    r.index = int(i) + 1;
    r.cell = targets[i];
    targets_.push_back(r);
    target_at_[size_t(grid_.index(targets[i]))] = int(i);
  }
  // Each robot's start placement counts as one entry and credits a unique cell if new.
  for (size_t rid = 0; rid < starts.size(); ++rid)
    if (!record_visit(int(rid), starts[rid])) credit_[rid].unique_cells_contributed += 1;
}

bool WorldTruth::record_visit(int /*rid*/, Cell c) {
  int& e = entries_[size_t(grid_.index(c))];
  bool revisit = e > 0;
  if (!revisit) ++unique_cells_;
  ++e;
  return revisit;
}

bool WorldTruth::apply_move(int rid, Cell cell, double now) {
  auto& cr = credit_[size_t(rid)];
  positions_[size_t(rid)] = cell;
  cr.steps_total += 1;
  if (record_visit(rid, cell))
    cr.system_revisits_by_robot += 1;
  else
    cr.unique_cells_contributed += 1;
  int t = target_at_[size_t(grid_.index(cell))];
  if (t < 0) return false;
  auto& rec = targets_[size_t(t)];
  rec.total_visits += 1;
  if (!rec.completed()) {
    rec.first_completion_time = now;
    rec.first_finder = rid;
    ++completed_;
    cr.targets_found += 1;
  } else {
    cr.task_cell_revisits += 1;
  }
  return true;
}

int WorldTruth::system_revisits() const {
  int s = 0;
  for (int e : entries_) s += e > 1 ? e - 1 : 0;
  return s;
}

double gini(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !(x >= 0); }), v.end());
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  double sum = 0, weighted = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    sum += v[i];
    weighted += double(i + 1) * v[i];
  }
  if (sum == 0) return 0.0;
  double n = double(v.size());
  return 2.0 * weighted / (n * sum) - (n + 1.0) / n;
}

}  // namespace mrtb
