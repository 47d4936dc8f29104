#pragma once
// Baseline allocator: go to the nearest valid task (Manhattan distance from the robot); ties go to the
// lower cell. It keeps no state and sends no messages.
#include "mrtb/robot/allocator.hpp"

namespace mrtb {

class NearestAllocator final : public Allocator {
 public:
  std::string name() const override { return "NEAREST"; }
  std::optional<Cell> choose_goal(RobotState& robot) override;
  void outbound(RobotState&, std::vector<Payload>&) override {}
  void receive(RobotState&, int, const Payload&) override {}
  bool recover_stalled(RobotState&) override { return false; }
};

}  // namespace mrtb
