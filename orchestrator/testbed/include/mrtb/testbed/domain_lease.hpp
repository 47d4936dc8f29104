#pragma once
// DDS domain ids for this user's runs (docs/testbed.md, "Domain ids"): one lock file per id in a
// directory only this user can write, flock'ed for as long as the run's processes live. Ids avoid
// 102-214, whose ports (7400 + 250 id and up) fall in Linux's ephemeral port range, where another
// program's socket may hold them.
#include <string>
#include <vector>

namespace mrtb::dds {

// The lease directory: $XDG_RUNTIME_DIR/mrtb when XDG_RUNTIME_DIR is an absolute path to a directory
// owned by this user that no one else may write; else /tmp/mrtb-domains-<uid>.
std::string domain_lease_dir();
// Creates the lease directory (mode 0700) if it is absent and opens it (O_DIRECTORY | O_NOFOLLOW,
// close-on-exec): it must be a real directory, owned by this user, with no permission for group or
// others. Returns the descriptor; anything else throws InputError naming the path and the reason.
int open_domain_lease_dir();

// The domain ids a run may take: [base, base + 100) without 102-214, at most 232.
std::vector<int> domain_candidates(int base);

// One domain id, held while the lease (or a process it was handed to) lives. The lock file is opened
// close-on-exec: the DDS runner hands `fd` to the run's own processes (spawn's `lease_fd`), so a
// straggler of the run keeps its domain reserved, and no unrelated child inherits it.
struct DomainLease {
  int fd = -1;
  int domain = -1;
  DomainLease() = default;
  DomainLease(const DomainLease&) = delete;
  DomainLease& operator=(const DomainLease&) = delete;
  ~DomainLease();
  // A free id of domain_candidates(base), in an order that differs between processes and calls: its lock
  // file is flock'ed, and no process (of any user) has bound the id's first DDS discovery port (Cyclone's
  // unicast port of participant index 0: 7410 + 250 x id). Waits up to `timeout_s` for one.
  void acquire(int base, double timeout_s);
};

}  // namespace mrtb::dds
