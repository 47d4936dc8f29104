#pragma once
// The testbed processes' main functions. mrtb-agent / mrtb-world call them from main(); mrtb-zygote
// (orchestrator/dds/src/zygote_main.cpp) links both and calls one in each child it forks, so a
// zygote-forked process runs exactly the code the exec'd one runs.
namespace mrtb::dds {
int agent_main(int argc, char** argv);  // agents/dds/src/agent_main.cpp
int world_main(int argc, char** argv);  // world/dds/src/world_main.cpp
}  // namespace mrtb::dds
