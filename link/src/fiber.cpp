#include "mrtb/link/fiber.hpp"

#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <utility>

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/asan_interface.h>
#include <sanitizer/common_interface_defs.h>
#endif

#if !defined(__x86_64__) || defined(MRTB_FIBER_UCONTEXT)
#define MRTB_FIBER_USE_UCONTEXT 1
#include <ucontext.h>
#endif

namespace mrtb {

namespace {
thread_local Fiber* t_current = nullptr;  // the fiber the calling thread runs, if any

// AddressSanitizer's fiber bookkeeping (no-ops without it).
void start_switch(void** fake_save, const void* lo, std::size_t bytes) {
#if defined(__SANITIZE_ADDRESS__)
  __sanitizer_start_switch_fiber(fake_save, lo, bytes);
#else
  (void)fake_save, (void)lo, (void)bytes;
#endif
}
void finish_switch(void* fake, const void** lo_old, std::size_t* bytes_old) {
#if defined(__SANITIZE_ADDRESS__)
  __sanitizer_finish_switch_fiber(fake, lo_old, bytes_old);
#else
  (void)fake, (void)lo_old, (void)bytes_old;
#endif
}
// A stack's memory as AddressSanitizer should see it when mapped or unmapped: the scopes of what last
// ran on it leave its shadow poisoned, and a later mapping at the same address would inherit that.
void unpoison(void* p, std::size_t bytes) {
#if defined(__SANITIZE_ADDRESS__)
  ASAN_UNPOISON_MEMORY_REGION(p, bytes);
#else
  (void)p, (void)bytes;
#endif
}
}  // namespace

#if !defined(MRTB_FIBER_USE_UCONTEXT)
// x86-64 System V: the callee-saved registers (rbp, rbx, r12-r15), the SSE control word and the x87
// control word are pushed on the running stack, its pointer stored in *save; then the other stack's
// pointer is loaded and the same frame popped from it. A new stack is given a frame whose return
// address is mrtb_fiber_start, which calls mrtb_fiber_entry with the Fiber (kept in the rbx slot).
extern "C" void mrtb_fiber_swap(void** save, void* to);
extern "C" void mrtb_fiber_entry(Fiber* f);
asm(R"(
  .text
  .p2align 4
  .globl mrtb_fiber_swap
  .hidden mrtb_fiber_swap
  .type mrtb_fiber_swap, @function
mrtb_fiber_swap:
  pushq %rbp
  pushq %rbx
  pushq %r12
  pushq %r13
  pushq %r14
  pushq %r15
  subq $8, %rsp
  stmxcsr (%rsp)
  fnstcw 4(%rsp)
  movq %rsp, (%rdi)
  movq %rsi, %rsp
  ldmxcsr (%rsp)
  fldcw 4(%rsp)
  addq $8, %rsp
  popq %r15
  popq %r14
  popq %r13
  popq %r12
  popq %rbx
  popq %rbp
  ret
  .size mrtb_fiber_swap, .-mrtb_fiber_swap

  .p2align 4
  .type mrtb_fiber_start, @function
mrtb_fiber_start:
  .cfi_startproc
  .cfi_undefined rip
  movq %rbx, %rdi
  call mrtb_fiber_entry
  ud2
  .cfi_endproc
  .size mrtb_fiber_start, .-mrtb_fiber_start
)");
extern "C" void mrtb_fiber_start();

struct Fiber::Impl {
  static void init(Fiber& f) {
    // The frame mrtb_fiber_swap pops: [0] MXCSR and x87 control word, [8] r15, r14, r13, r12, [40] rbx,
    // [48] rbp, [56] the return address; aligned so that mrtb_fiber_start's call sees a 16-byte
    // aligned stack, as the ABI wants at a call.
    auto top = reinterpret_cast<std::uintptr_t>(f.stack_lo_ + f.stack_bytes_) & ~std::uintptr_t(15);
    auto* frame = reinterpret_cast<std::uint64_t*>(top - 24 - 56);
    std::uint32_t mxcsr;
    std::uint16_t fpucw;
    asm volatile("stmxcsr %0" : "=m"(mxcsr));
    asm volatile("fnstcw %0" : "=m"(fpucw));
    frame[0] = std::uint64_t(mxcsr) | (std::uint64_t(fpucw) << 32);
    for (int i = 1; i <= 6; ++i) frame[i] = 0;
    frame[5] = reinterpret_cast<std::uint64_t>(&f);  // rbx
    frame[7] = reinterpret_cast<std::uint64_t>(&mrtb_fiber_start);
    f.sp_ = frame;
  }
  static void to_fiber(Fiber& f) { mrtb_fiber_swap(&f.caller_sp_, f.sp_); }
  static void to_caller(Fiber& f) { mrtb_fiber_swap(&f.sp_, f.caller_sp_); }
  static void destroy(Fiber&) {}
  static void run(Fiber& f);
};

extern "C" __attribute__((visibility("hidden"), used)) void mrtb_fiber_entry(Fiber* f) { Fiber::Impl::run(*f); }
#else
struct Fiber::Impl {
  struct Contexts {
    ucontext_t fiber, caller;
  };
  static void start(unsigned hi, unsigned lo) {
    run(*reinterpret_cast<Fiber*>((std::uintptr_t(hi) << 32) | std::uintptr_t(lo)));
  }
  static void init(Fiber& f) {
    auto* c = new Contexts{};
    f.sp_ = c;
    if (getcontext(&c->fiber) != 0) throw std::runtime_error("fiber: getcontext failed");
    c->fiber.uc_stack.ss_sp = f.stack_lo_;
    c->fiber.uc_stack.ss_size = f.stack_bytes_;
    c->fiber.uc_link = nullptr;
    const auto p = reinterpret_cast<std::uintptr_t>(&f);
    makecontext(&c->fiber, reinterpret_cast<void (*)()>(&start), 2, unsigned(p >> 32), unsigned(p & 0xffffffffu));
  }
  static Contexts& c(Fiber& f) { return *static_cast<Contexts*>(f.sp_); }
  static void to_fiber(Fiber& f) { swapcontext(&c(f).caller, &c(f).fiber); }
  static void to_caller(Fiber& f) { swapcontext(&c(f).fiber, &c(f).caller); }
  static void destroy(Fiber& f) { delete static_cast<Contexts*>(f.sp_); }
  static void run(Fiber& f);
};
#endif

bool Fiber::supported() {
#if defined(__SANITIZE_THREAD__)
  return false;
#else
  return true;
#endif
}

Fiber::Fiber(std::function<void()> body, std::size_t stack_bytes) : body_(std::move(body)) {
  const std::size_t page = std::size_t(::sysconf(_SC_PAGESIZE));
  stack_bytes_ = (stack_bytes + page - 1) / page * page;
  map_bytes_ = stack_bytes_ + page;
  map_ = ::mmap(nullptr, map_bytes_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE | MAP_STACK,
                -1, 0);
  if (map_ == MAP_FAILED) throw std::runtime_error("fiber: cannot map a stack of " + std::to_string(map_bytes_) + " bytes");
  if (::mprotect(map_, page, PROT_NONE) != 0) {
    ::munmap(map_, map_bytes_);
    throw std::runtime_error("fiber: cannot protect the stack's guard page");
  }
  stack_lo_ = static_cast<char*>(map_) + page;
  unpoison(stack_lo_, stack_bytes_);
  try {
    Impl::init(*this);
  } catch (...) {
    ::munmap(map_, map_bytes_);
    throw;
  }
}

Fiber::~Fiber() {
  Impl::destroy(*this);
  unpoison(stack_lo_, stack_bytes_);
  ::munmap(map_, map_bytes_);
}

bool Fiber::running_inside() const { return t_current == this; }

bool Fiber::resume() {
  if (done_) return false;
  if (t_current == this) throw std::logic_error("fiber: resumed from inside itself");
  Fiber* const outer = t_current;
  t_current = this;
  void* fake = nullptr;
  start_switch(&fake, stack_lo_, stack_bytes_);
  Impl::to_fiber(*this);
  finish_switch(fake, nullptr, nullptr);
  t_current = outer;
  if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  return !done_;
}

void Fiber::suspend() {
  if (t_current != this) throw std::logic_error("fiber: suspended from outside itself");
  start_switch(&fake_stack_, caller_lo_, caller_bytes_);
  Impl::to_caller(*this);
  finish_switch(fake_stack_, &caller_lo_, &caller_bytes_);
}

void Fiber::Impl::run(Fiber& f) {
  finish_switch(nullptr, &f.caller_lo_, &f.caller_bytes_);
  try {
    f.body_();
  } catch (...) {
    f.error_ = std::current_exception();
  }
  f.done_ = true;
  start_switch(nullptr, f.caller_lo_, f.caller_bytes_);  // this stack is left for good
  to_caller(f);
  std::abort();  // never resumed again (resume() returns at once when done)
}

}  // namespace mrtb
