# The config, run folders and `mrtb run` / `mrtb scenarios` (label orchestrator), the channel's keys and
# runs through the orchestrator (label netem), the event log, replay and the terminal view (label
# observe; the view driven in tmux).
mrtb_gtest(test_orchestrator orchestrator MODULE mrtb_orchestrator SOURCES test_config.cpp test_run_command.cpp test_oracle.cpp DEPENDS mrtb)
mrtb_gtest(test_orchestrator_netem netem MODULE mrtb_orchestrator SOURCES test_netem_rate.cpp test_netem_runs.cpp)
mrtb_gtest(test_observe observe MODULE mrtb_orchestrator SOURCES test_event_log.cpp test_replay.cpp test_view.cpp
           DEPENDS mrtb)
