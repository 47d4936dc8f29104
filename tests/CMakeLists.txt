# System tests: several processes, or the `mrtb` tool end to end, across modules. Each module's own
# tests sit beside it (<folder>/test).
# test_faults: world, agent and orchestrator killed at random points (label faults).
if(MRTB_SOAK_TESTS)
  mrtb_gtest(test_faults faults LINK mrtb_campaign SOURCES faults/test_faults.cpp DEPENDS mrtb)
endif()
# test_safety: every writer refuses what it did not make and never loses a user's file (label safety).
mrtb_gtest(test_safety safety LINK mrtb_sim SOURCES safety/test_output_safety.cpp safety/test_writers.cpp
           DEPENDS mrtb)
# test_campaign_dds: campaigns and runs over DDS, interrupted and crashed (label campaign).
mrtb_gtest(test_campaign_dds campaign LINK mrtb_campaign mrtb_testbed SOURCES campaign/test_campaign_dds.cpp
           DEPENDS mrtb)

# The testbed processes link nothing of the orchestrator (its libraries, CLI11, ncurses): their shared
# libraries and symbols, against the tool's as the control (the link graph itself is checked at
# configure time, mrtb_forbid_links in cmake/layers.cmake).
add_test(NAME process_links COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/links/process_links_test.sh $<TARGET_FILE:mrtb>
                                    $<TARGET_FILE:mrtb-world> $<TARGET_FILE:mrtb-agent> $<TARGET_FILE:mrtb-zygote>)
set_tests_properties(process_links PROPERTIES LABELS unit TIMEOUT 60)

# docs/figures/beyond-the-paper.md is what scripts/beyond-the-paper.py writes from the sweep tables beside
# it (a number typed into the page fails; a table changed changes the sentences built from it).
add_test(NAME beyond_the_paper_page COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/docs/beyond_the_paper_test.sh
                                            ${CMAKE_SOURCE_DIR} ${MRTB_PYTHON})
set_tests_properties(beyond_the_paper_page PROPERTIES LABELS unit TIMEOUT 120)

# Test programs remove the scratch folders they made when every test passed (support/scratch_cleanup.cpp).
add_test(NAME scratch_folders_removed COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/support/scratch_cleanup_test.sh
                                              ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(scratch_folders_removed PROPERTIES LABELS unit TIMEOUT 120)

add_subdirectory(integration)
if(MRTB_SOAK_TESTS)
  add_subdirectory(cluster)
endif()
add_subdirectory(plugin)
add_subdirectory(python)

if(MRTB_SOAK_TESTS)
  # The whole stored study (10,800 trials, ~15 s): `ctest -L oracle_full`.
  add_test(NAME oracle_full_10800 COMMAND mrtb oracle --show 5)
  set_tests_properties(oracle_full_10800 PROPERTIES LABELS "oracle_full" TIMEOUT 900
                       PASS_REGULAR_EXPRESSION "total: 10800/10800 trials match")

  # Testbed processes on three emulated hosts (network namespaces, veth, bridge; 10 % loss on one host in
  # the second case, that host behind a 1 Mbit/s link in the third; in the fourth a real sshd on one host
  # and its agents started by the ssh launcher, in the fifth the world started by it): `ctest -L netns`.
  # Needs root and iproute2 (skipped otherwise); removes everything it made.
  foreach(case plain netem slowlink ssh ssh_world)
    add_test(NAME netns_${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/netns/netns_test.sh $<TARGET_FILE:mrtb>
                                        ${CMAKE_SOURCE_DIR} ${case})
    set_tests_properties(netns_${case} PROPERTIES LABELS netns TIMEOUT 900 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
  endforeach()

  # Every command of the docs' ```sh blocks, run as written in a fresh copy of the repository with this
  # build's programs (tests/docs/commands.txt says how each is run): `ctest -L docs`.
  add_test(NAME doc_commands COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/docs/doc_commands_test.sh ${CMAKE_SOURCE_DIR}
                                     $<TARGET_FILE_DIR:mrtb>)
  # COST: the longest test starts first, so the others fill the second core beside it.
  set_tests_properties(doc_commands PROPERTIES LABELS docs TIMEOUT 3600 SKIP_RETURN_CODE 77 COST 1000)
endif()
