#pragma once
// A fiber: a function run on a stack of its own that can stop midway (suspend) and go on later
// (resume), resumed by any thread, one at a time. The agent's command loop runs in one, so that the
// thread that has its next input runs it: Cyclone's receive thread when a command arrives, the main
// thread when a deadline passes (docs/testbed.md "Dispatch"). The loop's code stays the plain
// blocking code it is; only its waits suspend.
//
// On x86-64 a switch saves and restores the callee-saved registers and the stack pointer (~10 ns); on
// other architectures it is ucontext's swapcontext (a system call per switch). Under AddressSanitizer
// every switch is announced to it (__sanitizer_start_switch_fiber), so it knows which stack runs.
// ThreadSanitizer would need its own fiber calls: under it supported() is false and callers keep
// their thread.
//
// What code in a fiber must not do across a suspend: hold a lock, be inside a catch block, or keep
// the address of a thread_local (the next resume may come from another thread).
#include <cstddef>
#include <exception>
#include <functional>

namespace mrtb {

class Fiber {
 public:
  static bool supported();
  // The stack is mapped, not allocated (pages are committed as they are touched), with a guard page
  // below it: an overflow faults instead of writing over other memory.
  explicit Fiber(std::function<void()> body, std::size_t stack_bytes = std::size_t(8) << 20);
  // A body suspended midway is abandoned: its stack is unmapped without running the destructors of
  // what lives on it. Callers end the body first (the agent's loop ends at QUIT or with its error).
  ~Fiber();
  Fiber(const Fiber&) = delete;
  Fiber& operator=(const Fiber&) = delete;

  // Runs the body until it suspends or ends; returns whether it is suspended (false: it has ended, or
  // had before). An exception leaving the body ends it and is rethrown here, once.
  bool resume();
  // From the body: back to the resume() that runs it.
  void suspend();
  bool done() const { return done_; }
  // Whether the calling code runs in this fiber.
  bool running_inside() const;

  struct Impl;  // the switch (fiber.cpp; a nested class: it reaches the members below)

 private:
  std::function<void()> body_;
  void* map_ = nullptr;  // the mapping: guard page, then the stack
  std::size_t map_bytes_ = 0;
  char* stack_lo_ = nullptr;
  std::size_t stack_bytes_ = 0;
  void* sp_ = nullptr;         // the fiber's saved context while it is not running
  void* caller_sp_ = nullptr;  // the resumer's, while it runs
  const void* caller_lo_ = nullptr;  // the resumer's stack (AddressSanitizer's bookkeeping)
  std::size_t caller_bytes_ = 0;
  void* fake_stack_ = nullptr;       // AddressSanitizer's fake stack of the fiber while suspended
  bool done_ = false;
  std::exception_ptr error_;
};

}  // namespace mrtb
