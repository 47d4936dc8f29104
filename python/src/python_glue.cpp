#include "python_glue.hpp"

#include <pybind11/embed.h>
#include <pybind11/stl.h>

#include <stdexcept>

namespace py = pybind11;
using mrtb::plugin::Cell;
using mrtb::plugin::Params;
using mrtb::plugin::Robot;

namespace mrtb_python {

namespace {

// One call's robot. `r` is cleared when the call returns.
struct RobotView {
  Robot* r = nullptr;
  Robot& get() const {
    if (!r) throw std::runtime_error("this robot object belongs to an allocator call that has returned");
    return *r;
  }
};

py::object cell(Cell c) { return py::make_tuple(c.x, c.y); }
py::object opt_cell(const std::optional<Cell>& c) { return c ? cell(*c) : py::none(); }
Cell to_cell(const py::handle& h) {
  auto t = py::reinterpret_borrow<py::sequence>(h);
  if (py::len(t) != 2) throw py::value_error("a cell is an (x, y) pair of ints");
  return Cell{t[0].cast<int>(), t[1].cast<int>()};
}

// The pure-Python part of mrtb_allocator: the base class, the loader and the error formatting.
const char* kPythonPart = R"PY(
import hashlib, importlib.machinery, importlib.util, sys, traceback

STATE, COLLISION_INTENT, ACBBA_ENTRY, PI_ENTRY, PI_CLEAR_PATH, HIPC_ENTRY = range(6)
CHANNEL_NAMES = ("state", "collision_intent", "acbba_entry", "pi_entry", "pi_clear_path", "hipc_entry")

class ParamError(Exception):
    """A configuration error: its message is shown as it is (no type, no traceback)."""

class Message:
    """A peer's message that the channel delivered: sender (robot id), category, data (bytes)."""
    __slots__ = ("sender", "category", "data")
    def __init__(self, sender, category, data):
        self.sender, self.category, self.data = sender, category, data
    def __repr__(self):
        return f"Message(sender={self.sender}, category={CHANNEL_NAMES[self.category]}, {len(self.data)} bytes)"

class Allocator:
    """Base class of a Python allocator; the calls and their rules are those of the C++ interface."""
    @classmethod
    def resolve_params(cls, params):
        if params:
            raise ValueError(f"params.{sorted(params)[0]}: unknown ({cls.__name__} takes no params)")
        return {}
    def __init__(self, params, bundle_length):
        self.params, self.bundle_length = params, bundle_length
    def choose_goal(self, robot):
        raise NotImplementedError(f"{type(self).__name__}.choose_goal")
    def outbound(self, robot):
        pass
    def receive(self, robot, message):
        pass
    def recover_stalled(self, robot):
        return False

def ymajor(cell):
    """The sort key of the C++ Cell order (y first, then x)."""
    return (cell[1], cell[0])

RESERVED = ("python.module", "python.class", "python.path", "python.module_sha256")
_loaded = {}

def _load(path, module):
    key = (path, module)
    if key not in _loaded:
        spec = importlib.machinery.PathFinder.find_spec(module, [path])
        if spec is None or not spec.origin or not spec.has_location:
            raise ModuleNotFoundError(f"no module named {module!r} in {path}")
        with open(spec.origin, "rb") as f:
            sha = hashlib.sha256(f.read()).hexdigest()
        if path not in sys.path:
            sys.path.insert(0, path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[module] = mod
        try:
            spec.loader.exec_module(mod)
        except BaseException:
            del sys.modules[module]
            raise
        _loaded[key] = (mod, sha, spec.origin)
    return _loaded[key]

def _scalar(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float, str)):
        return str(v)
    raise ParamError(f"resolve_params returned {v!r}, not a number, string or bool")

def _class(given):
    for k in ("python.module", "python.class", "python.path"):
        if not given.get(k):
            raise ParamError(f"{k}: is required")
    module, name, path = given["python.module"], given["python.class"], given["python.path"]
    try:
        mod, sha, origin = _load(path, module)
    except Exception as e:
        raise ParamError(f"python.module: cannot import {module!r} from {path}: {type(e).__name__}: {e}") from None
    pinned = given.get("python.module_sha256")
    if pinned and pinned != sha:
        raise ParamError(f"python.module_sha256: {origin} has sha256 {sha}, not {pinned} (the module changed since)")
    cls = getattr(mod, name, None)
    if not isinstance(cls, type):
        raise ParamError(f"python.class: module {module!r} ({origin}) has no class {name!r}")
    for m in ("choose_goal", "outbound", "receive", "recover_stalled"):
        if not callable(getattr(cls, m, None)):
            raise ParamError(f"python.class: {name} has no method {m} (derive it from mrtb_allocator.Allocator)")
    return cls, sha

def _resolve(given):
    cls, sha = _class(given)
    user = {k: v for k, v in given.items() if k not in RESERVED}
    rp = getattr(cls, "resolve_params", None)
    try:
        eff = rp(dict(user)) if rp is not None else Allocator.resolve_params.__func__(cls, user)
    except ValueError as e:
        raise ParamError(str(e)) from None
    except Exception as e:
        raise ParamError(f"{cls.__name__}.resolve_params: {type(e).__name__}: {e}") from None
    if not isinstance(eff, dict):
        raise ParamError(f"{cls.__name__}.resolve_params returned {type(eff).__name__}, not a dict")
    out = {}
    for k, v in eff.items():
        if str(k).startswith("python."):
            raise ParamError(f"params.{k}: the python. prefix is reserved")
        out[str(k)] = _scalar(v)
    for k in RESERVED[:3]:
        out[k] = given[k]
    out["python.module_sha256"] = sha
    return out

def _create(params, bundle_length):
    cls, _ = _class(params)
    return cls({k: v for k, v in params.items() if k not in RESERVED}, bundle_length)

def _describe(exc, tb):
    if isinstance(exc, ParamError):
        return str(exc)
    traceback.print_exception(type(exc), exc, tb if tb is not None else exc.__traceback__, file=sys.stderr)
    sys.stderr.flush()
    return f"{type(exc).__name__}: {exc}"
)PY";

}  // namespace

}  // namespace mrtb_python

PYBIND11_EMBEDDED_MODULE(mrtb_allocator, m) {
  using mrtb_python::RobotView;
  m.doc() = "The robot side of an mrtb allocator written in Python (docs/python.md).";
  m.attr("MSG_MAX_BYTES") = int(MRTB_PLUGIN_MSG_MAX_BYTES);
  py::class_<RobotView>(m, "Robot", "What the allocator may see and do during one call.")
      .def_property_readonly("rid", [](const RobotView& v) { return v.get().rid(); })
      .def_property_readonly("robot_count", [](const RobotView& v) { return v.get().robot_count(); })
      .def_property_readonly("grid_side", [](const RobotView& v) { return v.get().grid_side(); })
      .def_property_readonly("pos", [](const RobotView& v) { return mrtb_python::cell(v.get().pos()); })
      .def_property_readonly("heading", [](const RobotView& v) { return mrtb_python::cell(v.get().heading()); })
      .def_property_readonly("now", [](const RobotView& v) { return v.get().now(); })
      .def_property_readonly("current_goal",
                             [](const RobotView& v) { return mrtb_python::opt_cell(v.get().current_goal()); })
      .def_property_readonly("collision_avoidance_active",
                             [](const RobotView& v) { return v.get().collision_avoidance_active(); })
      .def_property_readonly("last_goal", [](const RobotView& v) { return mrtb_python::opt_cell(v.get().last_goal()); })
      .def("in_bounds", [](const RobotView& v, py::handle c) { return v.get().in_bounds(mrtb_python::to_cell(c)); })
      .def("is_active", [](const RobotView& v, py::handle c) { return v.get().is_active(mrtb_python::to_cell(c)); })
      .def("valid_task", [](const RobotView& v, py::handle c) { return v.get().valid_task(mrtb_python::to_cell(c)); })
      .def("searched", [](const RobotView& v, py::handle c) { return v.get().searched(mrtb_python::to_cell(c)); })
      .def("valid_tasks",
           [](const RobotView& v) {
             py::list out;
             for (Cell c : v.get().valid_tasks()) out.append(mrtb_python::cell(c));
             return out;
           })
      .def("peer", [](const RobotView& v, int i) { return mrtb_python::opt_cell(v.get().peer(i)); })
      .def("targets",
           [](const RobotView& v) {
             py::list out;
             for (Cell c : v.get().targets()) out.append(mrtb_python::cell(c));
             return out;
           })
      .def("publish",
           [](const RobotView& v, unsigned category, py::bytes data) {
             std::string s = data;
             if (category >= MRTB_CHANNEL_COUNT)
               throw py::value_error("publish: channel category " + std::to_string(category) + " is not one of 0..5");
             if (s.size() > MRTB_PLUGIN_MSG_MAX_BYTES)
               throw py::value_error("publish: " + std::to_string(s.size()) + " bytes, at most " +
                                     std::to_string(MRTB_PLUGIN_MSG_MAX_BYTES));
             v.get().publish(category, std::vector<uint8_t>(s.begin(), s.end()));
           })
      .def("random", [](const RobotView& v) { return v.get().random(); })
      .def("clear_current_goal", [](const RobotView& v) { v.get().clear_current_goal(); });
  py::exec(mrtb_python::kPythonPart, m.attr("__dict__"));
}

namespace mrtb_python {

namespace {
py::module_ glue() { return py::module_::import("mrtb_allocator"); }
}  // namespace

Params resolve(const Params& given) { return glue().attr("_resolve")(given).cast<Params>(); }

py::object create(const Params& resolved, int bundle_length) { return glue().attr("_create")(resolved, bundle_length); }

std::string describe(py::error_already_set& e) {
  std::string line = py::str(glue().attr("_describe")(e.value(), e.trace() ? py::object(e.trace()) : py::none()));
  for (auto& ch : line)
    if (ch == '\n' || ch == '\r') ch = ' ';
  return line;
}

std::optional<Cell> to_goal(const py::object& g) {
  if (g.is_none()) return std::nullopt;
  if (!py::isinstance<py::sequence>(g) || py::isinstance<py::str>(g) || py::len(g) != 2)
    throw py::type_error("choose_goal returned " + std::string(py::repr(g)) + ", not an (x, y) pair or None");
  return to_cell(g);
}

py::object message(const mrtb::plugin::Message& m) {
  return glue().attr("Message")(m.sender, m.channel_category, py::bytes(reinterpret_cast<const char*>(m.data), m.size));
}

RobotHandle::RobotHandle(Robot& r) { obj_ = py::cast(RobotView{&r}); }

RobotHandle::~RobotHandle() { obj_.cast<RobotView&>().r = nullptr; }

}  // namespace mrtb_python
