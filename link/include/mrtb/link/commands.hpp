#pragma once
// The world's commands to an agent as typed messages (idl/mrtb_types.idl: the Command header and the
// CommandU body, one branch per kind): plain C++ values the agent holds and serves, and their IDL
// form. Each kind carries only its own fields; the test hooks (crash / hang at an event) are not part
// of the protocol, they come with the trial description (mrtb/description/trial_description.hpp).
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "mrtb_types.h"

namespace mrtb::dds {

namespace cmd {
using Ref = std::pair<int, uint32_t>;  // (sender, seq) of a data sample
// Publish the initial state; in real time, run the own clock from t0_ns.
struct Start {
  bool details = false;  // step reports carry the step's details (the world writes an event log)
  int64_t t0_ns = 0;     // real time: the trial's time 0 (CLOCK_MONOTONIC); 0 in virtual time
};
// Deliver `deliver` in order, discard `drop`, then step at `clock`.
struct Wake {
  long long event = 0;
  double clock = 0;
  std::vector<Ref> deliver, drop;
};
// The value drawn for the step's pending draw request.
struct DrawReply {
  long long event = 0;
  double value = 0;
};
struct Stop {};  // report the trial's counters
struct Quit {};  // answer BYE, then exit at FIN
// Session: the next trial (its run id is the header's), described in trial_dir/trial.yaml.
struct Begin {
  std::string trial_dir;
};
struct Fin {};  // exit now
}  // namespace cmd

using CommandBody = std::variant<cmd::Start, cmd::Wake, cmd::DrawReply, cmd::Stop, cmd::Quit, cmd::Begin, cmd::Fin>;

struct Command {
  uint64_t run_id = 0;
  int robot = -1;  // -1: every agent
  uint64_t cseq = 0;
  bool copies = false;
  CommandBody body;
};

// The kind's name (START, WAKE, ...), for messages.
const char* command_name(const CommandBody& b);

// A command as written: the IDL sample and the storage it points into (kept by the control link and
// re-sent as is). sample() is what the DDS writer takes.
struct CommandSample {
  mrtb_dds_Command c{};
  std::vector<mrtb_dds_Ref> deliver, drop;
  std::string text;
  const void* sample() const { return &c; }
};

// Fills `out` with `c` (the storage reused).
void to_idl(const Command& c, CommandSample& out);
// The sample's command; nullopt and `why` for a discriminator no command has.
std::optional<Command> from_idl(const mrtb_dds_Command& s, std::string& why);

}  // namespace mrtb::dds
