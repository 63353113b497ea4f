# The report: figure tables and scripts, the dashboard's convergence chart, WriteReport's files.
# Runs the real gnuplot (Debian package gnuplot-nox).
galimo_add_test(report_test
  SOURCES charts_test.cpp report_writer_test.cpp
  DEPS galimo_report galimo_metrics galimo_params galimo_common
  LABELS report)
