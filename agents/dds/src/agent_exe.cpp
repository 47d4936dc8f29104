// mrtb-agent (see agent_main.cpp).
#include "mrtb/dds/process_mains.hpp"

int main(int argc, char** argv) { return mrtb::dds::agent_main(argc, argv); }
