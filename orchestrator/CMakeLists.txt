# Layers 5 and 6: the orchestrator (config, run folders, subcommands), the DDS testbed runner,
# campaigns, analysis, and the `mrtb` command-line tool.
add_subdirectory(core)
add_subdirectory(analysis)
add_subdirectory(campaign)
add_subdirectory(testbed)
add_subdirectory(cli)
