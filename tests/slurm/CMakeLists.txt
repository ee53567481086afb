# slurm/dca.sbatch on a real Slurm cluster and its refusals without one. Shell scripts run by
# ctest; the cluster test skips (exit 77, reason printed) where no Slurm cluster can be had: run
# scripts/slurm-test-cluster.sh as root first.
find_program(DCA_BASH bash REQUIRED)

add_test(NAME Slurm.ClusterRun
  COMMAND ${DCA_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/slurm_cluster_test.sh
          $<TARGET_FILE:dca-master> $<TARGET_FILE:dca-worker> ${PROJECT_SOURCE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR})
# About 100 s on 2 cores: two interrupted and resumed runs of ~30 s, one requeue delay of ~11 s;
# and two chains of the drain check.
# The timeout leaves room for waiting on another run of the test (it takes a machine-wide lock).
set_tests_properties(Slurm.ClusterRun PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS slurm)

add_test(NAME Slurm.ScriptRefusals
  COMMAND ${DCA_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/sbatch_checks_test.sh
          $<TARGET_FILE:dca-master> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(Slurm.ScriptRefusals PROPERTIES TIMEOUT 60 LABELS slurm)

# The same chained runs with master and workers in this build tree's worker image (made by
# Container.Images, tests/docker).
add_test(NAME Slurm.ContainerRun
  COMMAND ${DCA_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/slurm_cluster_test.sh
          $<TARGET_FILE:dca-master> $<TARGET_FILE:dca-worker> ${PROJECT_SOURCE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR} localhost/dca-worker:${DCA_IMAGE_TAG})
set_tests_properties(Slurm.ContainerRun PROPERTIES
  FIXTURES_REQUIRED dca_images SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS "slurm;container"
  RESOURCE_LOCK dca_worker_image_containers)

# dca.sbatch across the three nodes of `scripts/slurm-test-cluster.sh --nodes 3` (network
# namespaces, real slurmds): a run, a node lost mid-run, the master's node lost mid-run, and a
# node that cannot reach the master. Skipped (with the reason) without root, namespaces or
# Slurm. They take turns (a machine-wide lock in the script: they kill and restart nodes), so
# each timeout leaves room for the others. On 2 cores: run 14 s, node-loss 63 s, master-loss
# 75 s, unreachable 17 s.
foreach(case run node-loss master-loss unreachable)
  add_test(NAME Slurm.Nodes.${case}
    COMMAND ${DCA_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/slurm_nodes_test.sh ${case}
            $<TARGET_FILE:dca-master> $<TARGET_FILE:dca-worker> ${PROJECT_SOURCE_DIR}
            ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(Slurm.Nodes.${case} PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS "slurm;nodes" RESOURCE_LOCK dca_slurm_nodes)
endforeach()

# The same run as Slurm.Nodes.run, submitted as the unprivileged user nobody with master and
# workers through Charliecloud's ch-run, from this build tree's worker image (Container.Images)
# converted with ch-convert. Skipped without charliecloud, podman or the image. 15 s (30 s
# when the image is new and converted first).
add_test(NAME Slurm.Nodes.charliecloud
  COMMAND ${DCA_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/slurm_nodes_test.sh charliecloud
          $<TARGET_FILE:dca-master> $<TARGET_FILE:dca-worker> ${PROJECT_SOURCE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR} localhost/dca-worker:${DCA_IMAGE_TAG})
set_tests_properties(Slurm.Nodes.charliecloud PROPERTIES
  FIXTURES_REQUIRED dca_images SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS "slurm;nodes;container"
  RESOURCE_LOCK "dca_slurm_nodes;dca_worker_image_containers")
