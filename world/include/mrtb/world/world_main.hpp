#pragma once
// The world process's main function. mrtb-world calls it from main() (world/src/world_exe.cpp);
// mrtb-zygote (zygote/src/zygote_main.cpp) calls it in each world child it forks, so a zygote-forked
// world runs exactly the code the exec'd one runs.
namespace mrtb::dds {
int world_main(int argc, char** argv);  // world/src/world_main.cpp
}  // namespace mrtb::dds
