// mrtb-world (see world_main.cpp).
#include "mrtb/dds/process_mains.hpp"

int main(int argc, char** argv) { return mrtb::dds::world_main(argc, argv); }
