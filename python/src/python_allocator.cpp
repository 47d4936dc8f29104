// PYTHON: the allocator plugin that runs a Python class as a robot's allocator (docs/python.md).
//
// Built with the project and installed beside the other plugins, it embeds the CPython of
// /usr/bin/python3 (libpython3.X, chosen at configure time) with pybind11. Every process that loads the
// plugin (the orchestrator at config load, the in-process runner's workers, every mrtb-agent) starts
// one interpreter and imports the module itself; each robot's allocator is one instance of the class.
//
// The reserved params (allocator.module / class / path in the config) arrive as python.module,
// python.class and python.path; resolve_params imports the module, checks the class, hands the other
// params to the class's resolve_params and emits the effective set with python.module_sha256 (the
// module file's SHA-256), so the module's build is recorded and pinned like a plugin library's.
// A Python exception becomes the call's error: "TYPE: message" (the traceback goes to stderr, the
// agent's log).
#include <dlfcn.h>
#include <pthread.h>

#include <pybind11/embed.h>
#include <pybind11/stl.h>
#include <mrtb/plugin/allocator_plugin.hpp>

#include <cstdio>
#include <mutex>
#include <stdexcept>
#include <string>

#include "python_glue.hpp"

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

namespace py = pybind11;
using namespace mrtb::plugin;

namespace {

// The interpreter is never finalized (instances and forked children may use it to the end of the
// process), so what CPython allocates lives until exit by design; under AddressSanitizer every Python
// call runs in a LeakSanitizer-disabled scope so that this is not reported as a leak of the process.
#if defined(__SANITIZE_ADDRESS__)
using PythonMemoryScope = __lsan::ScopedDisabler;
void lsan_off() { __lsan_disable(); }
void lsan_on() { __lsan_enable(); }
#else
struct PythonMemoryScope {};
void lsan_off() {}
void lsan_on() {}
#endif

// The interpreter, started once per process on first use with a fixed hash seed (str/bytes hashing,
// hence set and dict-of-str iteration order, is the same in every process), no signal handlers (the
// host owns SIGINT/SIGTERM), no bytecode files, and the environment ignored (PYTHONPATH and the user's
// site folder cannot change what runs). The GIL is released between calls; fork() (the in-process
// runner's worker processes) follows os.fork's protocol so a child's interpreter is usable.
PyGILState_STATE g_fork_gil;

void start_interpreter() {
  static std::once_flag once;
  std::call_once(once, [] {
    // libpython came in RTLD_LOCAL with this plugin; extension modules (lib-dynload) need its symbols.
    if (!::dlopen(MRTB_LIBPYTHON_SONAME, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL))
      throw std::runtime_error(std::string("cannot make ") + MRTB_LIBPYTHON_SONAME + " global: " + ::dlerror());
    PyConfig cfg;
    PyConfig_InitIsolatedConfig(&cfg);
    cfg.install_signal_handlers = 0;
    cfg.use_hash_seed = 1;
    cfg.hash_seed = 0;
    cfg.write_bytecode = 0;
    cfg.site_import = 1;
    PyStatus st = PyConfig_SetBytesString(&cfg, &cfg.program_name, MRTB_PYTHON_EXECUTABLE);
    if (!PyStatus_Exception(st)) st = Py_InitializeFromConfig(&cfg);
    PyConfig_Clear(&cfg);
    if (PyStatus_Exception(st))
      throw std::runtime_error(std::string("cannot start Python: ") + (st.err_msg ? st.err_msg : "unknown"));
    PyEval_SaveThread();
    ::pthread_atfork(
        [] {
          lsan_off();
          g_fork_gil = PyGILState_Ensure();
          PyOS_BeforeFork();
        },
        [] {
          PyOS_AfterFork_Parent();
          PyGILState_Release(g_fork_gil);
          lsan_on();
        },
        [] {
          PyOS_AfterFork_Child();
          PyGILState_Release(g_fork_gil);
          lsan_on();
        });
  });
}

// Runs f with the GIL held; a Python exception becomes std::runtime_error("TYPE: message") after its
// traceback is written to stderr.
template <class F>
auto with_python(F&& f) -> decltype(f()) {
  [[maybe_unused]] PythonMemoryScope lsan;
  start_interpreter();
  py::gil_scoped_acquire gil;
  try {
    return f();
  } catch (py::error_already_set& e) {
    std::string line = mrtb_python::describe(e);
    std::fflush(stdout);
    std::fflush(stderr);
    throw std::runtime_error(line);
  }
}

Params resolve(const Params& given) {
  return with_python([&] { return mrtb_python::resolve(given); });
}

class PythonAllocator final : public Allocator {
 public:
  PythonAllocator(const Params& p, int bundle_length) {
    with_python([&] {
      obj_ = new py::object(mrtb_python::create(p, bundle_length));
      return 0;
    });
  }
  ~PythonAllocator() override {
    if (!obj_ || !Py_IsInitialized()) return;
    [[maybe_unused]] PythonMemoryScope lsan;
    py::gil_scoped_acquire gil;
    delete obj_;
  }
  PythonAllocator(const PythonAllocator&) = delete;
  PythonAllocator& operator=(const PythonAllocator&) = delete;

  std::optional<Cell> choose_goal(Robot& r) override {
    return with_python([&]() -> std::optional<Cell> {
      mrtb_python::RobotHandle h(r);
      py::object g = obj_->attr("choose_goal")(h.object());
      return mrtb_python::to_goal(g);
    });
  }
  void outbound(Robot& r) override {
    with_python([&] {
      mrtb_python::RobotHandle h(r);
      obj_->attr("outbound")(h.object());
      return 0;
    });
  }
  void receive(Robot& r, const Message& m) override {
    with_python([&] {
      mrtb_python::RobotHandle h(r);
      obj_->attr("receive")(h.object(), mrtb_python::message(m));
      return 0;
    });
  }
  bool recover_stalled(Robot& r) override {
    return with_python([&] {
      mrtb_python::RobotHandle h(r);
      return py::bool_(obj_->attr("recover_stalled")(h.object())).cast<bool>();
    });
  }

 private:
  py::object* obj_ = nullptr;  // deleted under the GIL
};

}  // namespace

MRTB_ALLOCATOR_PLUGIN(PythonAllocator, "PYTHON", "1.0.0", resolve)
