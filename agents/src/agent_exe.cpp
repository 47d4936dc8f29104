// mrtb-agent (see agent_main.cpp).
#include "mrtb/agent/agent_main.hpp"

int main(int argc, char** argv) { return mrtb::dds::agent_main(argc, argv); }
