galimo_add_test(params_test SOURCES params_test.cpp DEPS galimo_params)
