#pragma once
// The Python side of the PYTHON plugin: the embedded module mrtb_allocator (the robot view, messages,
// channel categories, the Allocator base class) and the calls the plugin makes into it. Every function
// here runs with the GIL held.
#include <pybind11/pybind11.h>
#include <mrtb/plugin/allocator_plugin.hpp>

#include <optional>
#include <string>

namespace mrtb_python {

// The effective params (module imported, class checked, the class's own resolve_params applied,
// python.module_sha256 added); throws py::error_already_set.
mrtb::plugin::Params resolve(const mrtb::plugin::Params& given);
// A new instance of the class for one robot of one trial.
pybind11::object create(const mrtb::plugin::Params& resolved, int bundle_length);
// "TYPE: message" of a Python exception (a configuration error's message alone); the traceback of a
// non-configuration error goes to stderr.
std::string describe(pybind11::error_already_set& e);
// choose_goal's result: None or an (x, y) pair of ints.
std::optional<mrtb::plugin::Cell> to_goal(const pybind11::object& g);
// A received message as an mrtb_allocator.Message.
pybind11::object message(const mrtb::plugin::Message& m);

// The Python robot object of one call; it refuses to be used after the call returns.
class RobotHandle {
 public:
  explicit RobotHandle(mrtb::plugin::Robot& r);
  ~RobotHandle();
  RobotHandle(const RobotHandle&) = delete;
  RobotHandle& operator=(const RobotHandle&) = delete;
  const pybind11::object& object() const { return obj_; }

 private:
  pybind11::object obj_;
};

}  // namespace mrtb_python
