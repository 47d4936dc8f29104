#include "mrtb/robot/shell.hpp"

#include <algorithm>
#include <stdexcept>

namespace mrtb {

const char* reason_name(StepReason r) {
  switch (r) {
    case StepReason::Turn: return "turn";
    case StepReason::IntentSync: return "intent_sync";
    case StepReason::PathFailed: return "path_failed";
    case StepReason::NoGoal: return "no_goal";
    case StepReason::Idle: return "idle";
    case StepReason::Moved: return "moved";
    case StepReason::TargetVisited: return "target_visited";
    case StepReason::BlockedGoalBackoff: return "blocked_goal_backoff";
  }
  return "?";
}

RobotShell::RobotShell(int rid, int robot_count, Grid grid, Cell start, Cell heading, const std::vector<Cell>& targets,
                       const ShellConfig& cfg, std::unique_ptr<Allocator> allocator, ShellHost* host)
    : cfg_(cfg),
      alloc_(std::move(allocator)),
      host_(host),
      planner_(grid, cfg.planner),
      coll_pos_(size_t(robot_count)),
      coll_intent_(size_t(robot_count)),
      temp_blocked_next_(grid),
      blocked_scratch_(grid),
      prior_tbn_(grid) {
  if (!alloc_) throw std::invalid_argument("robot shell needs an allocator");
  st_.rid = rid;
  st_.robot_count = robot_count;
  st_.grid = grid;
  st_.pos = start;
  st_.heading = heading;
  st_.searched = CellSet(grid);
  st_.searched.insert(start);
  st_.active = CellSet(grid);
  for (Cell t : targets) st_.active.insert(t);
  st_.targets = targets;
  st_.peer_positions.assign(size_t(robot_count), std::nullopt);
}

void RobotShell::publish(Payload p) {
  Message m;
  m.sender = st_.rid;
  m.seq = ++seq_;
  m.sent_at = st_.now;
  m.payload = std::move(p);
  host_->publish(m);
}

void RobotShell::publish_state() {
  if (last_published_state_pos_ && *last_published_state_pos_ == st_.pos) return;
  last_published_state_pos_ = st_.pos;
  publish(StateMsg{st_.pos});
}

void RobotShell::start() {
  st_.now = 0.0;
  publish_state();
}

void RobotShell::set_intent(std::optional<Cell> c) {
  if (!c) {
    if (!communicated_intent_) return;
    communicated_intent_.reset();
    publish(IntentMsg{st_.pos, std::nullopt});
    return;
  }
  if (communicated_intent_ && *communicated_intent_ == *c) return;
  communicated_intent_ = c;
  publish(IntentMsg{st_.pos, c});
}

void RobotShell::publish_allocator_messages() {
  outbox_.clear();
  alloc_->outbound(st_, outbox_);
  for (auto& p : outbox_) publish(std::move(p));
  outbox_.clear();
}

void RobotShell::deliver(const Message& msg) {
  const int s = msg.sender;
  if (s == st_.rid || s < 0 || s >= st_.robot_count) return;
  switch (msg.category()) {
    case Category::State: {
      Cell loc = std::get<StateMsg>(msg.payload).loc;
      if (st_.grid.in_bounds(loc)) {
        st_.peer_positions[size_t(s)] = loc;
        complete_locally(loc);
      }
      return;
    }
    case Category::CollisionIntent: {
      const auto& im = std::get<IntentMsg>(msg.payload);
      if (im.intent && st_.grid.in_bounds(*im.intent)) {
        coll_pos_[size_t(s)] = *im.intent;
        coll_intent_[size_t(s)] = *im.intent;
      } else if (st_.grid.in_bounds(im.loc)) {
        coll_pos_[size_t(s)] = im.loc;
        coll_intent_[size_t(s)].reset();
      }
      return;
    }
    default: {
      auto cell = payload_cell(msg.payload);
      if (cell && !st_.is_active(*cell) && !payload_removed(msg.payload)) {
        ++ctr_.messages_ignored;
        return;
      }
      alloc_->receive(st_, s, msg.payload);
      return;
    }
  }
}

void RobotShell::expire_quarantines() {
  auto& q = st_.temp_invalid_until;
  q.erase(std::remove_if(q.begin(), q.end(), [&](auto& e) { return st_.now >= e.second; }), q.end());
}

void RobotShell::complete_locally(Cell c) {
  if (!st_.active.contains(c)) return;
  st_.active.erase(c);
  quarantine_level_.erase(
      std::remove_if(quarantine_level_.begin(), quarantine_level_.end(), [&](auto& e) { return e.first == c; }),
      quarantine_level_.end());
  auto& q = st_.temp_invalid_until;
  q.erase(std::remove_if(q.begin(), q.end(), [&](auto& e) { return e.first == c; }), q.end());
  st_.current_goal.reset();
  pending_.clear();
}

void RobotShell::capture_perception() {
  snap_peers_ = st_.peer_positions;
  snap_cp_ = coll_pos_;
  snap_ci_ = coll_intent_;
  snap_pending_ = true;
}

StepResult RobotShell::step(double now) {
  st_.now = now;
  expire_quarantines();
  if (!pending_.empty()) return execute_pending();
  return plan_next();
}

bool RobotShell::collision_blocked_by(Cell c, const std::vector<std::optional<Cell>>& cp, const IntentMap& ci) const {
  for (auto& v : cp)
    if (v && *v == c) return true;
  for (auto& v : ci)
    if (v && *v == c) return true;
  return false;
}

void RobotShell::record_collision_prevention(Cell c) {
  ctr_.path_replans += 1;
  if (!collision_counted_since_move_) {
    ctr_.collision_prevention_events += 1;
    collision_counted_since_move_ = true;
  }
  temp_blocked_next_.insert(c);
  st_.collision_avoidance_active = true;
}

std::optional<StepResult> RobotShell::blocked_goal_rule() {
  if (!st_.current_goal) return std::nullopt;
  const Cell g = *st_.current_goal;
  auto it =
      std::find_if(blocked_goal_failures_.begin(), blocked_goal_failures_.end(), [&](auto& e) { return e.first == g; });
  if (it == blocked_goal_failures_.end()) {
    blocked_goal_failures_.push_back({g, 1});
    it = blocked_goal_failures_.end() - 1;
  } else {
    it->second += 1;
  }
  if (it->second < 2) return std::nullopt;
  StepResult r;
  r.reason = StepReason::BlockedGoalBackoff;
  auto& q = st_.temp_invalid_until;
  auto set_until = [&](double until) {
    for (auto& e : q)
      if (e.first == g) {
        e.second = until;
        return;
      }
    q.push_back({g, until});
  };
  if (cfg_.blocked_goal_rule == BlockedGoalRule::Schedule) {
    auto lit = std::find_if(quarantine_level_.begin(), quarantine_level_.end(), [&](auto& e) { return e.first == g; });
    const int top = int(cfg_.quarantine_schedule_s.size()) - 1;
    int prior = lit == quarantine_level_.end() ? 0 : lit->second;
    int level = std::min(prior, top);
    double d = cfg_.quarantine_schedule_s[size_t(level)];
    int next_level = std::min(level + 1, top);
    if (lit == quarantine_level_.end())
      quarantine_level_.push_back({g, next_level});
    else
      lit->second = next_level;
    set_until(st_.now + d);
    ctr_.blocked_task_quarantines += 1;
    ctr_.blocked_task_quarantine_time_s += d;
    ctr_.maximum_quarantine_level = std::max(ctr_.maximum_quarantine_level, level + 1);
    r.time_cost_s = cfg_.replan_delay_s;
  } else {
    double w = host_->backoff_draw(cfg_.collision_goal_backoff_max_s);
    double wait = std::max(w, 1e-3);
    set_until(st_.now + wait);
    r.time_cost_s = wait;
  }
  blocked_goal_failures_.erase(std::find_if(blocked_goal_failures_.begin(), blocked_goal_failures_.end(),
                                            [&](auto& e) { return e.first == g; }));
  st_.current_goal.reset();
  set_intent(std::nullopt);
  return r;
}

void RobotShell::queue_actions(Cell next) {
  pending_.clear();
  Cell m{next.x - st_.pos.x, next.y - st_.pos.y};
  int want = dir_index(m);
  if (want < 0) throw std::logic_error("next cell is not adjacent");
  int cur = dir_index(st_.heading);
  if (cur != want) {
    int cw = ((want - cur) % 4 + 4) % 4, ccw = ((cur - want) % 4 + 4) % 4;
    int stepd = cw <= ccw ? 1 : -1;
    int turns = std::min(cw, ccw);
    for (int i = 0; i < turns; ++i) {
      cur = ((cur + stepd) % 4 + 4) % 4;
      pending_.push_back({Action::Turn, next, kDirs[size_t(cur)]});
    }
  }
  if (cfg_.collision_intent_settle_s > 0) pending_.push_back({Action::IntentSync, next, m});
  pending_.push_back({Action::Move, next, m});
}

StepResult RobotShell::execute_pending() {
  if (pending_.empty()) return {StepReason::Idle, false, cfg_.no_goal_delay_s};
  Action a = pending_.front();
  pending_.pop_front();
  switch (a.kind) {
    case Action::Turn: st_.heading = a.heading; return {StepReason::Turn, false, cfg_.turn_quarter_s};
    case Action::IntentSync: return {StepReason::IntentSync, false, cfg_.collision_intent_settle_s};
    case Action::Move: return complete_move(a);
  }
  return {StepReason::PathFailed, false, cfg_.replan_delay_s};
}

StepResult RobotShell::complete_move(const Action& a) {
  const Cell next = a.target;
  if (collision_blocked_by(next, coll_pos_, coll_intent_)) {
    pending_.clear();
    record_collision_prevention(next);
    if (auto b = blocked_goal_rule()) return *b;
    return plan_next();
  }
  const std::optional<Cell> goal_before = st_.current_goal;
  const Cell old = st_.pos;
  st_.heading = a.heading;
  st_.pos = next;
  if (goal_before && manhattan(st_.pos, *goal_before) < manhattan(old, *goal_before)) {
    quarantine_level_.erase(std::remove_if(quarantine_level_.begin(), quarantine_level_.end(),
                                           [&](auto& e) { return e.first == *goal_before; }),
                            quarantine_level_.end());
  }
  collision_counted_since_move_ = false;
  blocked_goal_failures_.clear();
  ctr_.steps_total += 1;
  host_->moved(st_.rid, st_.pos, st_.now);
  publish_state();
  st_.searched.insert(st_.pos);
  bool target = std::find(st_.targets.begin(), st_.targets.end(), st_.pos) != st_.targets.end();
  if (target) complete_locally(st_.pos);
  capture_perception();
  publish_allocator_messages();
  pending_.clear();
  return {target ? StepReason::TargetVisited : StepReason::Moved, true, 1.6};
}

StepResult RobotShell::plan_next() {
  // Promote perception (model.md §5.7).
  if (!snap_initialized_ && !snap_pending_) capture_perception();
  if (snap_pending_) {
    view_peers_ = snap_peers_;
    view_cp_ = snap_cp_;
    view_ci_ = snap_ci_;
    snap_pending_ = false;
    snap_initialized_ = true;
  } else {
    view_peers_ = st_.peer_positions;
    view_cp_ = coll_pos_;
    view_ci_ = coll_intent_;
  }

  const std::optional<Cell> prev = st_.current_goal;
  const bool prev_completed = prev && !st_.is_active(*prev);
  const bool prev_invalidated = (prev && !prev_completed) || (!prev && st_.last_goal && st_.is_active(*st_.last_goal));

  if (!st_.current_goal || !st_.is_active(*st_.current_goal)) {
    st_.current_goal.reset();
    st_.peer_view = &view_peers_;
    std::optional<Cell> decision;
    try {
      decision = alloc_->choose_goal(st_);
    } catch (...) {
      st_.peer_view = nullptr;
      st_.collision_avoidance_active = false;
      throw;
    }
    st_.peer_view = nullptr;
    st_.collision_avoidance_active = false;
    if (decision && !st_.is_active(*decision))
      throw std::logic_error(alloc_->name() + " selected inactive goal " + to_string(*decision));
    st_.current_goal = decision;
    if (!st_.current_goal && !st_.active.empty()) {
      if (!no_goal_since_) {
        no_goal_since_ = st_.now;
      } else if (st_.now - *no_goal_since_ >= cfg_.stalled_allocation_recovery_s) {
        if (alloc_->recover_stalled(st_)) {
          ctr_.stall_recovery_count += 1;
          no_goal_since_ = st_.now;
          decision = alloc_->choose_goal(st_);
          if (decision && !st_.is_active(*decision))
            throw std::logic_error(alloc_->name() + " selected inactive goal " + to_string(*decision));
          st_.current_goal = decision;
        }
      }
    }
    if (st_.current_goal || st_.active.empty()) no_goal_since_.reset();
    if (st_.current_goal && st_.current_goal != st_.last_goal) {
      if (prev_invalidated) ctr_.task_cell_replans += 1;
      st_.last_goal = st_.current_goal;
    }
    publish_allocator_messages();
  }

  if (!st_.current_goal) {
    set_intent(std::nullopt);
    return {StepReason::NoGoal, false, cfg_.no_goal_delay_s};
  }

  prior_tbn_ = temp_blocked_next_;
  CellSet& blocked = blocked_scratch_;
  blocked.clear();
  for (auto& p : view_peers_)
    if (p) blocked.insert(*p);
  if (!prior_tbn_.empty()) blocked.merge(prior_tbn_);
  temp_blocked_next_.clear();
  blocked.erase(st_.pos);

  const int max_replans = std::max(1, st_.grid.side * st_.grid.side);
  for (int i = 0; i < max_replans; ++i) {
    auto path = planner_.plan(st_.pos, st_.heading, *st_.current_goal, st_.active, st_.searched, blocked);
    if (path.size() < 2) {
      ctr_.path_replans += 1;
      if (st_.current_goal && prior_tbn_.contains(*st_.current_goal))
        if (auto b = blocked_goal_rule()) return *b;
      st_.current_goal.reset();
      set_intent(std::nullopt);
      return {StepReason::PathFailed, false, cfg_.replan_delay_s};
    }
    const Cell next = path[1];
    if (!collision_blocked_by(next, view_cp_, view_ci_)) {
      temp_blocked_next_.clear();
      last_path_ = std::move(path);
      queue_actions(next);
      set_intent(next);
      return execute_pending();
    }
    record_collision_prevention(next);
    if (auto b = blocked_goal_rule()) return *b;
    blocked.insert(next);
  }
  st_.current_goal.reset();
  set_intent(std::nullopt);
  return {StepReason::PathFailed, false, cfg_.replan_delay_s};
}

std::vector<Cell> RobotShell::planned_path() const {
  if (!st_.current_goal || last_path_.empty() || last_path_.back() != *st_.current_goal) return {};
  auto it = std::find(last_path_.begin(), last_path_.end(), st_.pos);
  if (it == last_path_.end()) return {};
  return std::vector<Cell>(it, last_path_.end());
}

}  // namespace mrtb
