# Slurm and systemd deployment tests (label slurm): deploy/slurm/ on a real one-node Slurm cluster
# that the test starts and stops (SlurmLab: munged, slurmctld and slurmd as root, in a temporary
# directory), the failure messages of submit.sh and `galimo worker`, and `systemd-analyze verify`
# of deploy/systemd/. The cluster tests need root and Debian's slurm-wlm and munge; they skip with
# the reason elsewhere.

galimo_add_test(slurm_test
  SOURCES slurm_test.cpp slurm_lab.cpp
  DEPS galimo_wire nlohmann_json::nlohmann_json
  LABELS slurm)
# The test runs the `galimo` executable (GALIMO_BINARY) as the jobs' program.
add_dependencies(slurm_test galimo)
