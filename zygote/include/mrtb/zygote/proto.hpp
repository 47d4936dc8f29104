#pragma once
// The wire format between the orchestrator (zygote.cpp) and mrtb-zygote (zygote_main.cpp): one
// SOCK_SEQPACKET message per request and per reply, on the socketpair that is the zygote's fd 3.
//
//   zygote -> orchestrator, once at start:  "ok" | "unsupported: REASON"
//   request:  ZygoteRequest, then NUL-terminated strings: cwd, argv[0..argc), envp[0..envc);
//             SCM_RIGHTS: nfds descriptors, descriptor i becomes fd targets[i] in the child
//   reply:    ZygoteReply {pid of the child (the orchestrator's own child: CLONE_PARENT), or -1 and errno}
#include <signal.h>

#include <cstdint>

namespace mrtb::dds::zygote_proto {

constexpr uint32_t kMagic = 0x6d7a7931;  // "mzy1"
constexpr int kMaxFds = 64;
constexpr size_t kMaxMessage = 256 * 1024;

enum class Kind : int32_t { Agent = 1, World = 2 };

struct ZygoteRequest {
  uint32_t magic = kMagic;
  Kind kind = Kind::Agent;
  int32_t cpu = -1;  // sched_setaffinity to this CPU (-1: inherit)
  uint32_t nfds = 0;
  int32_t targets[kMaxFds] = {};
  sigset_t sigmask{};  // the requesting thread's signal mask (what a forked child would inherit)
  uint32_t argc = 0, envc = 0;
};

struct ZygoteReply {
  int32_t pid = -1;
  int32_t err = 0;
};

}  // namespace mrtb::dds::zygote_proto
