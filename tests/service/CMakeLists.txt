# Tests of the distributed evaluation service. Unit tests (job files, wire validation, store,
# fitness, analytic evaluator, in-process transport over inproc:// and tcp://) and the cluster
# tests that run real `galimo` processes on 127.0.0.1 (label service; each well under 60 s).

galimo_add_test(service_unit_test
  SOURCES job_spec_test.cpp wire_test.cpp store_test.cpp analytic_test.cpp
  DEPS galimo_coordinator galimo_worker_service galimo_wire galimo_common
  LABELS service)


galimo_add_test(service_transport_test
  SOURCES transport_test.cpp
  DEPS galimo_coordinator galimo_worker_service galimo_cli
  LABELS service)

galimo_add_test(service_cluster_test
  SOURCES cluster_test.cpp
  DEPS galimo_coordinator galimo_worker_service galimo_cli galimo_wire galimo_common
  LABELS service)

# Peers that are not ours and failures that belong to machines (real processes, label service).
galimo_add_test(service_robustness_test
  SOURCES security_test.cpp robustness_test.cpp
  DEPS galimo_coordinator galimo_worker_service galimo_limo galimo_cli galimo_wire galimo_common
       galimo_evaluation
  LABELS service)
add_dependencies(service_robustness_test galimo)
