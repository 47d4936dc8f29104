// mrtb-world (see world_main.cpp).
#include "mrtb/world/world_main.hpp"

int main(int argc, char** argv) { return mrtb::dds::world_main(argc, argv); }
