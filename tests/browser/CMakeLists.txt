# What a person sees, in a real browser: headless Chromium (Debian chromium) loads the dashboard
# while a job runs and the report after a LIMO job; screenshots go to <build>/screenshots/.
# Without chromium or gnuplot the tests skip and say which is missing (label browser).

galimo_add_test(browser_test
  SOURCES browser_test.cpp
  DEPS galimo_cli galimo_wire galimo_kitti galimo_common PkgConfig::HTTPLIB
  LABELS browser)
# The tests run the `galimo` executable (GALIMO_BINARY).
add_dependencies(browser_test galimo)
