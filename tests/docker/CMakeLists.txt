# docker/ built and run for real with Podman (container_test.sh, one part per test), and checked
# against the build without a container engine (files_test.sh). The Podman tests skip (exit 77,
# reason printed) where podman is missing or cannot run containers; scripts/install-deps.sh
# --test installs it.
find_program(DCA_BASH bash REQUIRED)

add_test(NAME Container.FilesMatchBuild
  COMMAND ${DCA_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/files_test.sh
          $<TARGET_FILE:dca-master> $<TARGET_FILE:dca-worker> ${PROJECT_SOURCE_DIR})
set_tests_properties(Container.FilesMatchBuild PROPERTIES TIMEOUT 60 LABELS container)

# The images of this build tree (tag DCA_IMAGE_TAG), which the tests after it and
# Slurm.ContainerRun use. The first time about 11 CPU-minutes and 21 minutes on a loaded 2-core
# machine (the base image from Debian's mirror, apt-get in the build stage, one compile of dca);
# 15 s when nothing changed.
add_test(NAME Container.Images
  COMMAND ${DCA_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/container_test.sh images ${PROJECT_SOURCE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR} ${DCA_IMAGE_TAG} ${PROJECT_BINARY_DIR})
set_tests_properties(Container.Images PROPERTIES
  FIXTURES_SETUP dca_images SKIP_RETURN_CODE 77 TIMEOUT 3600 LABELS container)

# compose.yaml's services, stopped and resumed; the rcss worker image playing for a master
# outside it.
add_test(NAME Container.Compose
  COMMAND ${DCA_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/container_test.sh compose ${PROJECT_SOURCE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR} ${DCA_IMAGE_TAG})
add_test(NAME Container.RcssWorker
  COMMAND ${DCA_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/container_test.sh rcss ${PROJECT_SOURCE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR} ${DCA_IMAGE_TAG} ${PROJECT_BINARY_DIR})
# One at a time with Slurm.ContainerRun, which fails on containers of the worker image left
# after its jobs: theirs, while they run, would be taken for its own.
set_tests_properties(Container.Compose Container.RcssWorker PROPERTIES
  FIXTURES_REQUIRED dca_images SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS container
  RESOURCE_LOCK dca_worker_image_containers)
