#pragma once
// The robot agent process's main function. mrtb-agent calls it from main() (agents/src/agent_exe.cpp);
// mrtb-zygote (zygote/src/zygote_main.cpp) calls it in each agent child it forks, so a zygote-forked
// agent runs exactly the code the exec'd one runs.
namespace mrtb::dds {
int agent_main(int argc, char** argv);  // agents/src/agent_main.cpp
}  // namespace mrtb::dds
