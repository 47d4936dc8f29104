# Cluster tests (label cluster): scripts/slurm-campaign.sh against a private single-node Slurm cluster
# that the test starts itself (needs root; installs slurm-wlm and munge through scripts/install-slurm.sh;
# skipped, exit 77, without root). Runs alone (RUN_SERIAL): it starts daemons and four shards at once.
add_test(NAME slurm_campaign
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_campaign_test.sh $<TARGET_FILE:mrtb> ${CMAKE_SOURCE_DIR})
set_tests_properties(slurm_campaign PROPERTIES LABELS cluster TIMEOUT 600 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
