# cli/report/: the tuning report (index.html, SVG and PDF figures, CSV data) and the dashboard's
# convergence chart, one set of chart code for both (glue: runs gnuplot as a child process and
# writes files). gnuplot itself is a run-time dependency (Debian package gnuplot-nox).
galimo_add_library(galimo_report
  SOURCES charts.cpp child_process.cpp figures_ga.cpp figures_odometry.cpp report_writer.cpp
  DEPS galimo_common galimo_params galimo_metrics)
