#pragma once
// The machine a run ran on, as run.yaml and a campaign's manifest record it at the start and end.

namespace mrtb {

// The machine's 1-minute load average and online CPU count (recorded with 2 decimals, as uptime prints it).
struct MachineLoad {
  double load_1min = -1;  // -1: not available
  int cpus = 0;
};
MachineLoad machine_load();

}  // namespace mrtb
